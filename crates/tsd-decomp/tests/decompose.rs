//! Task space decomposition end to end: the midpoint chain, the sub-task spaces and the
//! sub-goals of every bundled map under the paper's six (L, d_max) settings, and the errors.

use std::path::PathBuf;

use tsd_decomp::map::DEFAULT_CLEARANCE_M;
use tsd_decomp::{
    decompose, default_max_subgoal_distance, DecompConfig, DecompError, Decomposer, Map, Plan,
    Vec2, DEFAULT_SLE_SIZE_M,
};

/// The paper's Table 5 settings `(L, d_max)`.
const PAPER: [(f32, f32); 6] = [
    (6.0, 2.0),
    (8.0, 2.0),
    (8.0, 4.0),
    (12.0, 2.0),
    (12.0, 4.0),
    (12.0, 6.0),
];

fn test_map(name: &str) -> Map {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../maps/test")
        .join(name);
    Map::load(path).unwrap()
}

fn v(p: [f32; 2]) -> Vec2 {
    Vec2::new(p[0], p[1])
}

/// Every plan of every bundled map under every paper setting, with its config.
fn all_plans() -> Vec<(Map, DecompConfig, Plan)> {
    plans_with(true)
}

/// [`all_plans`] with sub-goal visibility on or off.
fn plans_with(visible_subgoals: bool) -> Vec<(Map, DecompConfig, Plan)> {
    let mut out = Vec::new();
    for name in Map::bundled_names() {
        let map = Map::bundled(name).unwrap();
        let task = map.task.unwrap();
        let d = Decomposer::new(&map, DecompConfig::default().cell_m).unwrap();
        for (l, dmax) in PAPER {
            let cfg = DecompConfig {
                visible_subgoals,
                ..DecompConfig::new(l, dmax)
            };
            let plan = d
                .plan(task.box_start, task.goal, &cfg)
                .unwrap_or_else(|e| panic!("{name} L={l} d={dmax}: {e}"));
            out.push((map.clone(), cfg, plan));
        }
    }
    out
}

#[test]
fn midpoints_run_from_start_to_goal_in_free_space_with_clearance() {
    for (map, cfg, plan) in all_plans() {
        let who = format!("{} L={}", map.name, cfg.sle_size_m);
        let pts = plan.midpoint_points();
        assert_eq!(
            pts.first().copied(),
            Some(v(plan.start)),
            "{who}: chain does not start at the start"
        );
        assert_eq!(
            pts.last().copied(),
            Some(v(plan.goal)),
            "{who}: chain does not end at the goal"
        );
        assert_eq!(
            pts.len(),
            plan.midpoint_clearance_m.len(),
            "{who}: one clearance per midpoint"
        );
        let mut length = 0.0f64;
        for w in pts.windows(2) {
            let (a, b) = (w[0], w[1]);
            assert!(
                (b - a).length() <= cfg.spacing_m + 1e-4,
                "{who}: midpoints {a} and {b} too far apart"
            );
            length += (b - a).length() as f64;
            // Sample the segment: every point of the chain keeps the clearance.
            for k in 0..=10 {
                let p = a.lerp(b, k as f32 / 10.0);
                assert!(map.is_free(p), "{who}: chain point {p} is not free");
                let d = map.distance_to_walls(p);
                assert!(
                    d >= DEFAULT_CLEARANCE_M - 1e-4,
                    "{who}: chain point {p} is {d} m from a wall"
                );
            }
        }
        assert!(
            (length as f32 - plan.path_length_m).abs() < 1e-3,
            "{who}: path_length_m {} is not the chain's arc length {length}",
            plan.path_length_m
        );
        for (p, c) in pts.iter().zip(&plan.midpoint_clearance_m) {
            assert!(
                (map.distance_to_walls(*p) - c).abs() < 1e-4,
                "{who}: wrong clearance at {p}"
            );
        }
    }
}

#[test]
fn pieces_chain_along_the_midpoints_and_lie_inside_their_squares() {
    for (map, cfg, plan) in all_plans() {
        let who = format!(
            "{} L={} d={}",
            map.name, cfg.sle_size_m, cfg.max_subgoal_distance_m
        );
        let spaces = &plan.subtask_spaces;
        assert!(!spaces.is_empty(), "{who}: no sub-task space");
        assert_eq!(
            spaces[0].midpoint_range[0], 0,
            "{who}: the first piece misses the start"
        );
        assert_eq!(
            spaces.last().unwrap().midpoint_range[1],
            plan.midpoints.len() - 1,
            "{who}: the last piece misses the goal"
        );
        for w in spaces.windows(2) {
            assert_eq!(
                w[0].midpoint_range[1], w[1].midpoint_range[0],
                "{who}: pieces do not share a joint"
            );
            assert_eq!(
                w[0].subgoal_range[1] + 1,
                w[1].subgoal_range[0],
                "{who}: sub-goal ranges not contiguous"
            );
        }
        for (k, s) in spaces.iter().enumerate() {
            assert_eq!(
                s.side_m, cfg.sle_size_m,
                "{who}: space {k} has the wrong side"
            );
            assert_eq!(
                s.square.len(),
                4,
                "{who}: space {k}'s square is not 4 corners"
            );
            let c = v(s.center);
            let half = cfg.sle_size_m / 2.0;
            for q in &s.square {
                let d = (v(*q) - c).abs();
                assert!(
                    (d.x - half).abs() < 1e-3 && (d.y - half).abs() < 1e-3,
                    "{who}: space {k}'s corner {q:?}"
                );
            }
            // Every midpoint of the piece keeps the margin from the square's sides.
            for i in s.midpoint_range[0]..=s.midpoint_range[1] {
                let d = (v(plan.midpoints[i]) - c).abs();
                let room = half - cfg.margin_m + 1e-3;
                assert!(
                    d.x <= room && d.y <= room,
                    "{who}: midpoint {i} leaves space {k}'s square"
                );
            }
            // The free polygons lie inside the square and contain the piece's midpoints.
            for ring in s.polygons.iter().chain(&s.holes) {
                for q in ring {
                    let d = (v(*q) - c).abs();
                    assert!(
                        d.x <= half + 1e-3 && d.y <= half + 1e-3,
                        "{who}: space {k} polygon leaves the square"
                    );
                }
            }
            for i in s.midpoint_range[0]..=s.midpoint_range[1] {
                let p = v(plan.midpoints[i]);
                let inside = s.polygons.iter().any(|r| contains(r, p))
                    && !s.holes.iter().any(|r| contains(r, p));
                assert!(
                    inside,
                    "{who}: midpoint {i} is not in space {k}'s free polygons"
                );
            }
        }
        // Consecutive spaces overlap at the joint.
        for w in spaces.windows(2) {
            let j = v(plan.midpoints[w[0].midpoint_range[1]]);
            for s in w {
                assert!(
                    s.polygons.iter().any(|r| contains(r, j)),
                    "{who}: the joint {j} is not in both spaces"
                );
            }
        }
    }
}

fn contains(ring: &[[f32; 2]], p: Vec2) -> bool {
    let mut inside = false;
    let n = ring.len();
    let mut j = n - 1;
    for i in 0..n {
        let (a, b) = (v(ring[i]), v(ring[j]));
        if (a.y > p.y) != (b.y > p.y) && p.x < (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x {
            inside = !inside;
        }
        j = i;
    }
    inside
}

fn ring_area(ring: &[[f32; 2]]) -> f64 {
    let n = ring.len();
    (0..n)
        .map(|i| {
            let (p, q) = (ring[i], ring[(i + 1) % n]);
            p[0] as f64 * q[1] as f64 - q[0] as f64 * p[1] as f64
        })
        .sum::<f64>()
        * 0.5
}

#[test]
fn subtask_space_polygons_have_the_free_area_of_the_square() {
    // Check the clipped polygons against a Monte-Carlo-free estimate: a fine point lattice.
    for (map, cfg, plan) in all_plans()
        .into_iter()
        .filter(|(_, c, _)| c.max_subgoal_distance_m == 2.0)
    {
        for (k, s) in plan.subtask_spaces.iter().enumerate() {
            let outer: f64 = s.polygons.iter().map(|r| ring_area(r)).sum();
            let holes: f64 = s.holes.iter().map(|r| ring_area(r)).sum();
            assert!(
                outer > 0.0,
                "{}: space {k} outer rings are not counter-clockwise",
                map.name
            );
            assert!(
                holes <= 0.0,
                "{}: space {k} holes are not clockwise",
                map.name
            );
            let area = outer + holes;
            let c = v(s.center);
            let step = 0.05f32;
            let n = (cfg.sle_size_m / step) as i32;
            let mut free = 0usize;
            for iy in 0..n {
                for ix in 0..n {
                    let p = c - Vec2::splat(cfg.sle_size_m / 2.0)
                        + Vec2::new(ix as f32 + 0.5, iy as f32 + 0.5) * step;
                    free += map.is_free(p) as usize;
                }
            }
            let lattice = free as f64 * (step as f64).powi(2);
            assert!(
                (area - lattice).abs() < 0.02 * lattice.max(1.0) + 0.1,
                "{} L={}: space {k} polygons cover {area:.2} m², the free space in the square is {lattice:.2} m²",
                map.name,
                cfg.sle_size_m
            );
        }
    }
}

#[test]
fn subgoals_are_at_most_d_max_apart_and_the_last_is_the_goal() {
    for (map, cfg, plan) in plans_with(false).into_iter().chain(all_plans()) {
        let who = format!(
            "{} L={} d={}",
            map.name, cfg.sle_size_m, cfg.max_subgoal_distance_m
        );
        let dmax = cfg.max_subgoal_distance_m;
        assert_eq!(
            plan.subgoals.last().copied(),
            Some(plan.goal),
            "{who}: the last sub-goal is not the goal"
        );
        assert_eq!(
            plan.subtask_spaces.last().unwrap().subgoal_range[1],
            plan.subgoals.len() - 1,
            "{who}: sub-goal ranges do not cover every sub-goal"
        );
        // Arc positions of the sub-goals along the chain.
        let pts = plan.midpoint_points();
        let mut arc = vec![0.0f32];
        for w in pts.windows(2) {
            arc.push(arc.last().unwrap() + (w[1] - w[0]).length());
        }
        let arc_of = |g: Vec2| -> f32 {
            let mut best = (f32::INFINITY, 0.0);
            for (i, w) in pts.windows(2).enumerate() {
                let ab = w[1] - w[0];
                let t = if ab.length_squared() > 0.0 {
                    ((g - w[0]).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let d = (w[0] + ab * t - g).length();
                if d < best.0 {
                    best = (d, arc[i] + t * ab.length());
                }
            }
            assert!(best.0 < 1e-3, "{who}: sub-goal {g} is not on the chain");
            best.1
        };
        let mut prev_arc = 0.0;
        let mut prev = v(plan.start);
        for g in plan.subgoal_points() {
            let s = arc_of(g);
            assert!(
                s - prev_arc <= dmax + 1e-3,
                "{who}: sub-goals {:.3} m apart along the chain",
                s - prev_arc
            );
            assert!(s > prev_arc, "{who}: sub-goals go backwards");
            assert!(
                (g - prev).length() <= dmax + 1e-3,
                "{who}: sub-goals {} m apart",
                (g - prev).length()
            );
            prev_arc = s;
            prev = g;
        }
        // Each piece ends in a sub-goal, spread evenly within the piece.
        for s in &plan.subtask_spaces {
            let end = plan.midpoints[s.midpoint_range[1]];
            assert_eq!(
                plan.subgoals[s.subgoal_range[1]], end,
                "{who}: a piece does not end in a sub-goal"
            );
            let len = arc[s.midpoint_range[1]] - arc[s.midpoint_range[0]];
            let n = (s.subgoal_range[1] - s.subgoal_range[0] + 1) as f32;
            assert!(
                cfg.visible_subgoals || len / n > dmax / 2.0 - 1e-3 || n == 1.0,
                "{who}: {n} sub-goals for {len} m, more than needed"
            );
        }
    }
}

#[test]
fn visible_subgoals_see_each_other_and_only_add_sub_goals() {
    let hidden = plans_with(false);
    for ((map, cfg, plan), (_, _, plain)) in all_plans().into_iter().zip(hidden) {
        let who = format!(
            "{} L={} d={}",
            map.name, cfg.sle_size_m, cfg.max_subgoal_distance_m
        );
        let mut prev = Vec2::from(plan.start);
        for g in plan.subgoal_points() {
            for k in 0..=50 {
                let p = prev.lerp(g, k as f32 / 50.0);
                assert!(
                    map.is_free(p) && map.distance_to_walls(p) >= cfg.clearance_m - 1e-3,
                    "{who}: sub-goal {g} is not in sight of {prev} (blocked at {p})"
                );
            }
            prev = g;
        }
        assert!(
            plan.subgoals.len() >= plain.subgoals.len(),
            "{who}: visibility removed sub-goals"
        );
        assert_eq!(
            plan.midpoints, plain.midpoints,
            "{who}: visibility changed the chain"
        );
    }
}

#[test]
fn d_max_beyond_half_the_sle_side_is_refused() {
    let map = Map::bundled("corridor").unwrap();
    let t = map.task.unwrap();
    match decompose(&map, t.box_start, t.goal, &DecompConfig::new(8.0, 4.5)) {
        Err(DecompError::BadParameter { name, value, .. }) => {
            assert_eq!(name, "max_subgoal_distance_m");
            assert_eq!(value, 4.5);
        }
        other => panic!("d_max 4.5 with L 8 gave {other:?}"),
    }
}

#[test]
fn out_of_range_parameters_are_refused_with_their_name() {
    let map = Map::bundled("corridor").unwrap();
    let t = map.task.unwrap();
    let cases: Vec<(DecompConfig, &str)> = vec![
        (DecompConfig::new(2.5, 1.0), "sle_size_m"),
        (DecompConfig::new(f32::NAN, 1.0), "sle_size_m"),
        (DecompConfig::new(f32::INFINITY, 1.0), "sle_size_m"),
        (DecompConfig::new(8.0, 0.0), "max_subgoal_distance_m"),
        (DecompConfig::new(8.0, -1.0), "max_subgoal_distance_m"),
        (DecompConfig::new(8.0, f32::NAN), "max_subgoal_distance_m"),
        (
            DecompConfig {
                clearance_m: -0.1,
                ..DecompConfig::new(8.0, 2.0)
            },
            "clearance_m",
        ),
        (
            DecompConfig {
                cell_m: 0.0,
                ..DecompConfig::new(8.0, 2.0)
            },
            "cell_m",
        ),
        (
            DecompConfig {
                margin_m: 3.9,
                ..DecompConfig::new(8.0, 2.0)
            },
            "margin_m",
        ),
        (
            DecompConfig {
                spacing_m: f32::NAN,
                ..DecompConfig::new(8.0, 2.0)
            },
            "spacing_m",
        ),
    ];
    for (cfg, field) in cases {
        match decompose(&map, t.box_start, t.goal, &cfg) {
            Err(DecompError::BadParameter { name, .. }) => {
                assert_eq!(name, field, "wrong parameter named for {cfg:?}")
            }
            other => panic!("{cfg:?} gave {other:?}"),
        }
    }
}

#[test]
fn a_goal_behind_a_slot_too_narrow_for_the_box_is_unreachable_and_the_slot_is_named() {
    let map = test_map("two_rooms.toml");
    let t = map.task.unwrap();
    for cfg in [DecompConfig::new(8.0, 2.0), DecompConfig::paper(8.0, 2.0)] {
        let r = decompose(&map, t.box_start, t.goal, &cfg);
        match r {
            Err(e @ DecompError::TooNarrow { x, y, width_m, .. }) => {
                let msg = e.to_string();
                assert!(msg.contains("no path"), "unexpected message {msg}");
                // The slot: x in [4, 5], y in [1.7, 2.3], 0.6 m wide (on a 5 cm grid).
                assert!(
                    (3.9..=5.1).contains(&x) && (1.7..=2.3).contains(&y),
                    "the slot is not named: {msg}"
                );
                assert!(
                    (0.5..=0.65).contains(&width_m),
                    "slot width {width_m}: {msg}"
                );
            }
            other => panic!("two rooms gave {other:?}"),
        }
    }
}

#[test]
fn a_start_inside_a_wall_or_too_close_to_one_is_a_bad_point() {
    let map = test_map("room.toml");
    let cfg = DecompConfig::new(8.0, 2.0);
    let goal = Vec2::new(5.0, 5.0);
    for (start, words) in [
        (Vec2::new(3.0, 3.0), "inside a wall"),
        (Vec2::new(-1.0, 3.0), "outside the boundary"),
        (Vec2::new(0.2, 3.0), "closer than the clearance"),
        (Vec2::new(f32::NAN, 3.0), "not finite"),
    ] {
        match decompose(&map, start, goal, &cfg) {
            Err(e @ DecompError::BadPoint { .. }) => {
                assert!(
                    e.to_string().contains("box start"),
                    "message does not name the start: {e}"
                );
                assert!(
                    e.to_string().contains(words),
                    "message for {start} does not say {words:?}: {e}"
                );
            }
            other => panic!("start {start} gave {other:?}"),
        }
    }
    match decompose(&map, Vec2::new(1.0, 1.0), Vec2::new(3.0, 3.7), &cfg) {
        Err(e @ DecompError::BadPoint { .. }) => assert!(e.to_string().contains("goal"), "{e}"),
        other => panic!("a goal beside the pillar gave {other:?}"),
    }
}

#[test]
fn decomposing_twice_gives_identical_plans() {
    for name in Map::bundled_names() {
        let map = Map::bundled(name).unwrap();
        let t = map.task.unwrap();
        let cfg = DecompConfig::new(12.0, 4.0);
        let a = decompose(&map, t.box_start, t.goal, &cfg).unwrap();
        let b = decompose(&map, t.box_start, t.goal, &cfg).unwrap();
        assert_eq!(a, b, "{name}: two decompositions differ");
    }
}

#[test]
fn plans_round_trip_through_json() {
    for (map, _, plan) in all_plans().into_iter().step_by(5) {
        let text = serde_json::to_string(&plan).unwrap();
        let back: Plan = serde_json::from_str(&text).unwrap();
        assert_eq!(back, plan, "{}: the plan changed through JSON", map.name);
    }
}

#[test]
fn a_room_with_a_pillar_goes_around_it() {
    let map = test_map("room.toml");
    let t = map.task.unwrap();
    let plan = decompose(&map, t.box_start, t.goal, &DecompConfig::new(6.0, 2.0)).unwrap();
    // Around the pillar: longer than the straight 5.66 m, shorter than along the walls.
    assert!(
        plan.path_length_m > 5.7 && plan.path_length_m < 8.0,
        "path around the pillar is {} m",
        plan.path_length_m
    );
    assert_eq!(
        plan.subtask_spaces.len(),
        1,
        "the path from (1, 1) to (5, 5) fits one 6 m sub-task space with a 1 m margin"
    );
}

#[test]
fn the_default_configuration_has_the_entry_points_default_l_and_d_max() {
    let d = DecompConfig::default();
    assert_eq!(DEFAULT_SLE_SIZE_M, 12.0);
    assert_eq!(
        (d.sle_size_m, d.max_subgoal_distance_m),
        (DEFAULT_SLE_SIZE_M, 4.0)
    );
    d.validate().expect("the default configuration is valid");
    // min(L / 2, 4 m), and every default is accepted.
    for (l, want) in [
        (3.0, 1.5),
        (6.0, 3.0),
        (7.0, 3.5),
        (8.0, 4.0),
        (12.0, 4.0),
        (30.0, 4.0),
    ] {
        assert_eq!(default_max_subgoal_distance(l), want, "L = {l}");
        let c = DecompConfig::for_sle(l);
        assert_eq!(c, DecompConfig::new(l, want));
        c.validate()
            .unwrap_or_else(|e| panic!("the default for L = {l} is refused: {e}"));
    }
}

#[test]
fn decomp_config_reads_from_toml_with_defaults_and_refuses_unknown_keys() {
    let cfg: DecompConfig =
        toml::from_str("sle_size_m = 12.0\nmax_subgoal_distance_m = 6.0\n").unwrap();
    assert_eq!(cfg, DecompConfig::new(12.0, 6.0));
    let e = toml::from_str::<DecompConfig>("sle_size = 12.0\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("unknown field"), "unknown key accepted: {e}");
}

#[test]
fn a_decomposer_refuses_a_config_with_another_cell() {
    let map = Map::bundled("corridor").unwrap();
    let t = map.task.unwrap();
    let d = Decomposer::new(&map, 0.05).unwrap();
    let cfg = DecompConfig {
        cell_m: 0.1,
        ..DecompConfig::new(8.0, 2.0)
    };
    assert!(matches!(
        d.plan(t.box_start, t.goal, &cfg),
        Err(DecompError::BadParameter { .. })
    ));
}

#[test]
fn a_start_at_the_goal_gives_one_sub_goal_at_the_goal() {
    // A chain of one point (start and goal closer than the chain's merge distance) once
    // panicked in `point_at` (`clamp(1, 0)`), from every front end that decomposes.
    for name in ["corridor", "maze", "complex_polygon"] {
        let map = Map::bundled(name).unwrap();
        let s = map.task.unwrap().box_start;
        for goal in [s, s + Vec2::new(1e-7, 0.0), s + Vec2::new(1e-6, 0.0)] {
            let plan = decompose(&map, s, goal, &DecompConfig::new(8.0, 2.0))
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(plan.subgoals.len(), 1, "{name}: {:?}", plan.subgoals);
            assert!(v(plan.subgoals[0]).distance(goal) < 1e-5, "{name}");
            assert_eq!(plan.subtask_spaces.len(), 1, "{name}");
        }
    }
}

#[test]
fn every_plan_validates_and_a_broken_one_names_its_field() {
    for (map, cfg, plan) in plans_with(false).into_iter().chain(all_plans()) {
        if let Err(e) = plan.validate() {
            panic!("{} L={}: {e}", map.name, cfg.sle_size_m);
        }
    }
    let (_, _, good) = all_plans().swap_remove(0);
    type Break = fn(&mut Plan);
    let cases: [(Break, &str); 8] = [
        (|p| p.sle_size_m = -8.0, "sle_size_m"),
        (
            |p| p.max_subgoal_distance_m = f32::NAN,
            "max_subgoal_distance_m",
        ),
        (|p| p.subgoals.clear(), "subgoals: empty"),
        (|p| p.subtask_spaces.clear(), "subtask_spaces: empty"),
        (|p| p.goal = [f32::INFINITY, 0.0], "goal"),
        (
            |p| p.midpoint_clearance_m.pop().map(|_| ()).unwrap(),
            "midpoint_clearance_m",
        ),
        (
            |p| p.subtask_spaces[0].subgoal_range = [0, 999],
            "subgoal_range",
        ),
        (
            |p| p.subtask_spaces[0].polygons = vec![vec![[0.0, 0.0]]],
            "polygons",
        ),
    ];
    for (f, field) in cases {
        let mut p = good.clone();
        f(&mut p);
        match p.validate() {
            Err(e) => assert!(e.contains(field), "{field}: {e}"),
            Ok(()) => panic!("a plan broken at {field} validated"),
        }
    }
}
