//! Narrow passages at the default settings: doorways plan, with sub-goals on their axis; a gap
//! the box cannot pass is an error naming where it is; narrow corridors get sensibly spaced
//! sub-goals; the paper's planner keeps its clearance everywhere.

use std::path::PathBuf;

use tsd_decomp::{
    decompose, load_ros_map, DecompConfig, DecompError, Map, Plan, Polygon, RosImportConfig,
    SubgoalRole, Vec2,
};

fn building(name: &str) -> Map {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../maps/buildings")
        .join(format!("{name}.yaml"));
    load_ros_map(&path, &RosImportConfig::default(), None).expect("a bundled building floor loads")
}

fn plan_default(map: &Map) -> Result<Plan, DecompError> {
    let t = map.task.expect("the floor has a task");
    decompose(map, t.box_start, t.goal, &DecompConfig::new(12.0, 4.0))
}

/// Two 4 m rooms side by side, joined by a door of `width` in a 0.15 m wall (a TOML-style map).
fn two_rooms(width: f32) -> Map {
    let (y0, y1) = (2.0 - width / 2.0, 2.0 + width / 2.0);
    let pts = [
        (0.0, 0.0),
        (4.0, 0.0),
        (4.0, y0),
        (4.15, y0),
        (4.15, 0.0),
        (8.15, 0.0),
        (8.15, 4.0),
        (4.15, 4.0),
        (4.15, y1),
        (4.0, y1),
        (4.0, 4.0),
        (0.0, 4.0),
    ];
    let mut m = Map::square(1.0);
    m.name = format!("two_rooms_{width}");
    m.boundary = Polygon::new(pts.iter().map(|&(x, y)| Vec2::new(x, y)).collect());
    m.validate().expect("a valid two-room map");
    m
}

#[test]
fn an_eighty_centimetre_door_plans_at_the_defaults_with_subgoals_on_its_axis() {
    let map = two_rooms(0.8);
    let (s, g) = (Vec2::new(1.5, 1.0), Vec2::new(6.5, 3.0));
    let plan = decompose(&map, s, g, &DecompConfig::new(8.0, 4.0)).expect("a 0.8 m door plans");
    let door = plan
        .passages
        .iter()
        .find(|p| p.doorway)
        .expect("the door is reported as a doorway");
    assert!(
        (door.width_m - 0.8).abs() < 0.06,
        "door width {}",
        door.width_m
    );
    assert!(door.aligned, "the doorway got no axis sub-goals");
    assert!(
        door.axis[0].abs() > 0.99,
        "the door's axis {:?} is not across the wall",
        door.axis
    );
    let entry = plan
        .subgoal_roles
        .iter()
        .position(|r| *r == SubgoalRole::PassageEntry)
        .expect("an entry sub-goal");
    assert_eq!(
        plan.subgoal_roles[entry + 1],
        SubgoalRole::PassageExit,
        "the exit follows the entry"
    );
    for k in [entry, entry + 1] {
        let p = plan.subgoals[k];
        assert!(
            (p[1] - 2.0).abs() < 0.05,
            "axis sub-goal {k} at {p:?} is off the door's axis y = 2"
        );
    }
    assert!(
        plan.subgoals[entry][0] < 4.0 && plan.subgoals[entry + 1][0] > 4.15,
        "the entry and the exit are not on either side of the wall"
    );
    // Every midpoint keeps the minimum clearance; the paper's planner closes the door.
    let min = plan
        .midpoint_clearance_m
        .iter()
        .copied()
        .fold(f32::INFINITY, f32::min);
    assert!(
        min >= tsd_decomp::MIN_CLEARANCE_M - 1e-3,
        "min clearance {min}"
    );
    let paper = decompose(&map, s, g, &DecompConfig::paper(8.0, 4.0));
    assert!(
        matches!(paper, Err(DecompError::TooNarrow { .. })),
        "the paper's planner should refuse the door: {paper:?}"
    );
}

#[test]
fn a_gap_the_box_cannot_pass_is_an_error_naming_where_it_is() {
    let map = building("too_narrow");
    match plan_default(&map) {
        Err(DecompError::TooNarrow { x, y, width_m, .. }) => {
            assert!(
                (4.0..=4.5).contains(&x) && (1.85..=2.4).contains(&y),
                "the gap is at about (4.2, 2.1), reported at ({x}, {y})"
            );
            assert!(width_m < 0.6, "gap width {width_m}");
        }
        other => panic!("expected TooNarrow, got {other:?}"),
    }
}

#[test]
fn floors_with_doors_corridors_and_turns_plan_at_the_defaults() {
    for name in [
        "door_turn",
        "door080",
        "corridor_1m",
        "spiral",
        "switchback",
    ] {
        let map = building(name);
        let plan = plan_default(&map).unwrap_or_else(|e| panic!("{name}: {e}"));
        // Sub-goals at sensible spacing: hardly a hop shorter than 0.3 m (the sight rule used to
        // put one every 0.25 m in a narrow corridor), none longer than d_max.
        let sg = plan.subgoal_points();
        let mut prev = Vec2::new(plan.start[0], plan.start[1]);
        let mut short = 0;
        for (i, p) in sg.iter().enumerate() {
            let hop = (*p - prev).length();
            assert!(hop <= 4.0 + 1e-3, "{name}: hop {i} is {hop} m");
            let axis = plan.subgoal_role(i) != SubgoalRole::Path
                || (i > 0 && plan.subgoal_role(i - 1) != SubgoalRole::Path);
            if hop < 0.3 && !axis && i + 1 != sg.len() {
                short += 1;
            }
            prev = *p;
        }
        // A corner may need a split hop; a sub-goal every 0.25 m would make most hops short.
        assert!(
            short <= (sg.len() / 8).max(2),
            "{name}: {short} of {} hops shorter than 0.3 m",
            sg.len()
        );
        assert!(
            (sg.len() as f32) < plan.path_length_m / 0.75 + 3.0,
            "{name}: {} sub-goals for a {} m path",
            sg.len(),
            plan.path_length_m
        );
    }
}

#[test]
fn the_paper_planner_keeps_the_clearance_everywhere_on_the_bundled_maps() {
    for name in Map::bundled_names() {
        let map = Map::bundled(name).unwrap();
        let t = map.task.unwrap();
        let cfg = DecompConfig::paper(12.0, 4.0);
        let plan = decompose(&map, t.box_start, t.goal, &cfg).unwrap();
        assert!(
            plan.passages.is_empty(),
            "{name}: the paper's plan has passages"
        );
        assert!(
            plan.subgoal_roles.iter().all(|r| *r == SubgoalRole::Path),
            "{name}: the paper's plan has axis sub-goals"
        );
        let min = plan
            .midpoint_clearance_m
            .iter()
            .copied()
            .fold(f32::INFINITY, f32::min);
        assert!(min >= cfg.clearance_m - 1e-3, "{name}: clearance {min}");
    }
}
