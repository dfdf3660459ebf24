//! A re-plan plans for the same object as the plan it replaces: [`Replanner::for_plan`] (the
//! Python `Transport-v0` runner's re-planner) takes the decomposition the plan records for
//! another object or robot than the paper pair, the same one `tsd eval`'s re-planner is built
//! with ([`Replanner::new`] with the pair's configuration), so both entry points re-plan alike.

use tsd_decomp::{DecompConfig, Map, ObjectSpec, Vec2};
use tsd_sim::Replanner;

/// The paper robot's radius, m.
const ROBOT_RADIUS_M: f32 = 0.105;

/// Two 4 × 14 m rooms through a 0.15 m wall, joined by a 0.80 m door low down (y 0.6–1.4)
/// and by a 1.4 m opening at the top (y 12.6–14): from (2, 1) to (6.15, 1) the door is the
/// short way (4 m), the opening the long one (about 28 m).
fn two_ways() -> Map {
    Map::from_toml_str(
        r#"
name = "two_ways"
boundary = [[0.0, 0.0], [4.0, 0.0], [4.0, 0.6], [4.15, 0.6], [4.15, 0.0], [8.15, 0.0],
            [8.15, 14.0], [0.0, 14.0]]

[[obstacles]]
name = "wall"
points = [[4.0, 1.4], [4.15, 1.4], [4.15, 12.6], [4.0, 12.6]]
"#,
        "<two_ways>",
    )
    .expect("a valid map")
}

/// Whether a chain goes through the low door.
fn through_the_door(chain: &[[f32; 2]]) -> bool {
    chain
        .iter()
        .any(|p| (3.95..=4.2).contains(&p[0]) && p[1] < 2.0)
}

/// The places a drifted box is re-planned from.
const DRIFTS: [Vec2; 4] = [
    Vec2::new(1.5, 1.0),
    Vec2::new(2.5, 2.0),
    Vec2::new(3.3, 1.0),
    Vec2::new(3.0, 3.5),
];

#[test]
fn a_replan_for_a_big_box_never_takes_the_door_its_plan_refused() {
    let map = two_ways();
    map.validate().expect("a valid map");
    let (start, goal) = (Vec2::new(2.0, 1.0), Vec2::new(6.15, 1.0));
    // The 0.75 m box needs 0.85 m: the door is refused, the plan goes round.
    let big = ObjectSpec::parse("box:0.75").unwrap();
    let cfg = DecompConfig::new(8.0, 2.0).for_object(&big, ROBOT_RADIUS_M);
    let plan = tsd_decomp::decompose(&map, start, goal, &cfg).expect("the long way is open");
    assert!(
        !through_the_door(&plan.midpoints),
        "the plan takes the door"
    );
    let replanner = Replanner::for_plan(&map, &plan).expect("a replanner");
    assert_eq!(
        replanner.config(),
        &cfg,
        "the re-planner does not plan for the plan's object"
    );
    // `tsd eval` builds its re-planner from the pair's configuration: the same one.
    let eval_side = Replanner::new(&map, &cfg, goal).expect("a replanner");
    for p in DRIFTS {
        let again = replanner.plan_from(p).expect("a re-plan");
        assert!(
            !through_the_door(&again.midpoints),
            "the re-plan from {p} takes the 0.80 m door the 0.75 m box cannot pass"
        );
        assert_eq!(
            again,
            eval_side.plan_from(p).expect("a re-plan"),
            "Transport-v0's and tsd eval's re-plans from {p} differ"
        );
    }
    // What the re-planner did before: the paper box's least clearance with the plan's L, d_max
    // and clearance takes the door (so this test tells the two apart).
    let paper_side = DecompConfig {
        sle_size_m: plan.sle_size_m,
        max_subgoal_distance_m: plan.max_subgoal_distance_m,
        clearance_m: plan.clearance_m,
        ..DecompConfig::default()
    };
    let old = Replanner::new(&map, &paper_side, goal).expect("a replanner");
    let old_plan = old.plan_from(DRIFTS[0]).expect("a re-plan");
    assert!(
        through_the_door(&old_plan.midpoints),
        "the paper box's clearances do not take the door: the test tells nothing apart"
    );
}

#[test]
fn a_replan_for_the_055_box_keeps_its_clearance_and_old_plans_still_load() {
    let map = two_ways();
    let (start, goal) = (Vec2::new(2.0, 1.0), Vec2::new(6.15, 1.0));
    let object = ObjectSpec::parse("box:0.55").unwrap();
    let cfg = DecompConfig::new(8.0, 2.0).for_object(&object, ROBOT_RADIUS_M);
    let plan = tsd_decomp::decompose(&map, start, goal, &cfg).expect("a plan");
    // The plan records what it was made for, and it survives the JSON round trip.
    let text = serde_json::to_string(&plan).unwrap();
    assert!(text.contains("\"planned_for\""), "{text}");
    let back: tsd_decomp::Plan = serde_json::from_str(&text).unwrap();
    assert_eq!(back, plan);
    let replanner = Replanner::for_plan(&map, &back).expect("a replanner");
    assert_eq!(replanner.config(), &cfg);
    for p in DRIFTS {
        let again = replanner.plan_from(p).expect("a re-plan");
        let least = again
            .midpoint_clearance_m
            .iter()
            .copied()
            .fold(f32::INFINITY, f32::min);
        assert!(
            least >= object.min_clearance_m() - 1e-4,
            "the re-plan from {p} keeps {least} m, less than the 0.55 m box's {}",
            object.min_clearance_m()
        );
    }
    // The paper pair's plan records nothing (its JSON is as before) and re-plans as before;
    // a plan written before `planned_for` existed loads and re-plans the same way.
    let paper = tsd_decomp::decompose(&map, start, goal, &DecompConfig::new(8.0, 2.0)).unwrap();
    assert!(paper.planned_for.is_none());
    let text = serde_json::to_string(&paper).unwrap();
    assert!(!text.contains("planned_for"), "{text}");
    let r = Replanner::for_plan(&map, &paper).unwrap();
    assert_eq!(r.config(), &DecompConfig::new(8.0, 2.0));
}
