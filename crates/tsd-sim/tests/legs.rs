//! Thin obstacles are real: on the dining room floor (maps/floors/dining_room.yaml, a box under
//! a table among six chairs), imported with its table and chair legs kept (the default), no
//! transport pushes the box through a leg.
//!
//! - The plan is made on the floor imported the old way (specks below 0.01 m² erased, so the
//!   legs are gone and the planner routes the box straight out from under the table), and the
//!   transport runs in the world with the legs: the box meets them, and at no step does a leg
//!   enter the box.
//! - The box pushed straight at a single leg stops at it or slides round it; it never passes
//!   through it.
//!
//! Overlap is measured from the leg polygon's vertices in the box's frame: a vertex deeper
//! inside the box's square than [`PENETRATION_TOL_M`] is a leg inside the box. The tolerance is
//! the contact solver's allowed penetration (rapier's default 5 mm linear slop, with the 1 cm
//! collision margin the env keeps) rounded up to 1 cm; a leg that the box passed through
//! would reach 2 cm or more (half a leg) inside.

use std::path::PathBuf;

use tsd_decomp::{load_ros_map, DecompConfig, Decomposer, Map, RosImportConfig};
use tsd_sim::{EnvConfig, GreedyPusher, Policy, PushEnv, RunnerConfig, Transport, Vec2};

/// How deep a leg's vertex may be inside the box's square before it counts as passing
/// through it, m (see the module doc).
const PENETRATION_TOL_M: f32 = 0.01;

fn dining_room(cfg: &RosImportConfig) -> Map {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../maps/floors/dining_room.yaml");
    load_ros_map(&p, cfg, None).expect("the dining room imports")
}

/// The legs: every obstacle of less than 0.01 m² (the cabinet is 0.64 m²).
fn legs(map: &Map) -> Vec<Vec<Vec2>> {
    map.obstacles
        .iter()
        .filter(|o| o.area() < 0.01)
        .map(|o| o.points().to_vec())
        .collect()
}

/// The deepest any leg vertex is inside the box (positive: inside), m, and whether a leg is
/// within `near` of the box's square (the box met a leg).
fn deepest(legs: &[Vec<Vec2>], box_pos: Vec2, yaw: f32, half: f32, near: f32) -> (f32, bool) {
    let (s, c) = yaw.sin_cos();
    let mut worst = f32::NEG_INFINITY;
    let mut met = false;
    for leg in legs {
        for p in leg {
            let d = *p - box_pos;
            let (lx, ly) = (c * d.x + s * d.y, -s * d.x + c * d.y);
            let depth = (half - lx.abs()).min(half - ly.abs());
            worst = worst.max(depth);
            met |= depth > -near;
        }
    }
    (worst, met)
}

#[test]
fn the_dining_room_keeps_all_28_legs_and_the_cabinet() {
    let kept = dining_room(&RosImportConfig::default());
    assert_eq!(kept.obstacles.len(), 29, "28 legs and the cabinet");
    assert_eq!(legs(&kept).len(), 28);
    let erased = dining_room(&RosImportConfig {
        min_obstacle_area_m2: 0.01,
        ..RosImportConfig::default()
    });
    assert_eq!(
        erased.obstacles.len(),
        1,
        "the old import keeps only the cabinet"
    );
}

#[test]
fn a_transport_planned_without_the_legs_never_pushes_the_box_through_one() {
    let kept = dining_room(&RosImportConfig::default());
    let erased = dining_room(&RosImportConfig {
        min_obstacle_area_m2: 0.01,
        ..RosImportConfig::default()
    });
    let legs = legs(&kept);
    let task = kept.task.expect("the floor has a task");
    // With the legs kept, the planner refuses: no gap between the legs lets the box out.
    let dcfg = DecompConfig::new(12.0, 4.0);
    let refused =
        Decomposer::new(&kept, dcfg.cell_m)
            .unwrap()
            .plan(task.box_start, task.goal, &dcfg);
    assert!(
        matches!(refused, Err(tsd_decomp::DecompError::TooNarrow { .. })),
        "the legs should close the way out from under the table: {refused:?}"
    );
    let plan = Decomposer::new(&erased, dcfg.cell_m)
        .unwrap()
        .plan(task.box_start, task.goal, &dcfg)
        .expect("without the legs the way is open");
    let subgoals = plan.subgoal_points();
    let cfg = EnvConfig::default();
    let half = cfg.physics.object.shape.half_extents().0;
    let mut env = PushEnv::on_map(kept.clone(), cfg).unwrap();
    let runner = RunnerConfig {
        budget_per_subgoal: 600,
        ..RunnerConfig::default()
    };
    let mut met_any = false;
    let mut steps = 0u64;
    for seed in 0..3u64 {
        env.place_for_transport(task.box_start, subgoals[0], seed)
            .unwrap();
        let mut policy = GreedyPusher::for_config(env.config()).unwrap();
        let mut tr = Transport::new(&mut env, &subgoals, &[], &runner).unwrap();
        while !tr.is_done() {
            let a = policy.act(env.obs());
            let s = tr.step(&mut env, a).unwrap();
            steps += 1;
            let (depth, met) = deepest(&legs, s.info.box_pos, s.info.box_yaw_rad, half, 0.03);
            met_any |= met;
            assert!(
                depth <= PENETRATION_TOL_M,
                "seed {seed}, step {}: a leg is {depth:.3} m inside the box at {:?}",
                s.info.steps,
                s.info.box_pos
            );
        }
        let out = tr.finish(&mut env);
        assert!(
            !out.success,
            "seed {seed}: the box reached the goal through the legs ({} steps)",
            out.steps
        );
    }
    assert!(steps > 100, "the transports hardly ran ({steps} steps)");
    assert!(
        met_any,
        "the box never came near a leg: the test shows nothing"
    );
}

#[test]
fn a_box_pushed_straight_at_a_leg_does_not_pass_through_it() {
    // A 4 m square room with one 4 cm leg in it, on the box's way.
    let mut map = Map::square(4.0);
    let leg = tsd_decomp::Polygon::rect(Vec2::new(2.98, 1.98), Vec2::new(3.02, 2.02));
    map.obstacles.push(leg.clone());
    map.validate().expect("a valid map");
    let legs = vec![leg.points().to_vec()];
    let cfg = EnvConfig::default();
    let half = cfg.physics.object.shape.half_extents().0;
    let mut env = PushEnv::on_map(map, cfg).unwrap();
    let forward = env
        .config()
        .actions
        .iter()
        .position(|&(v, w)| v > 0.0 && w == 0.0)
        .expect("a forward action");
    // Box at (1.5, 2), robot just behind it, both facing +x: straight at the leg.
    env.set_state(
        Vec2::new(1.5, 2.0),
        0.0,
        Vec2::new(1.5 - half - 0.12, 2.0),
        0.0,
        Vec2::new(3.6, 2.0),
    )
    .unwrap();
    let mut met = false;
    for _ in 0..300 {
        let r = env.step(forward).unwrap();
        let (depth, near) = deepest(&legs, r.info.box_pos, r.info.box_yaw_rad, half, 0.02);
        met |= near;
        assert!(
            depth <= PENETRATION_TOL_M,
            "step {}: the leg is {depth:.3} m inside the box at {:?}",
            r.info.steps,
            r.info.box_pos
        );
        if r.terminated || r.truncated {
            break;
        }
    }
    assert!(met, "the box never reached the leg");
}
