//! Large floors: a map too large for one 0.05 m grid is planned coarse-to-fine, keeping the
//! fine planner's clearance semantics (a 0.8 m door passes, a 0.45 m gap does not).

mod support;

use support::floor::synthetic_floor;
use tsd_decomp::{decompose, ClearanceField, DecompConfig, DecompError, Decomposer, Map};

fn task(map: &Map) -> (tsd_decomp::Vec2, tsd_decomp::Vec2) {
    let t = map.task.expect("the floor has a task");
    (t.box_start, t.goal)
}

#[test]
fn a_250_m_floor_plans_coarse_to_fine_where_one_grid_is_refused() {
    let map = synthetic_floor(25, &[1.0, 0.8, 1.2, 0.9], 1);
    map.validate().expect("the floor is valid");
    assert!(
        matches!(
            ClearanceField::new(&map, 0.05),
            Err(DecompError::BadParameter { .. })
        ),
        "a 250 m floor fits one 0.05 m grid: the test no longer tests the large case"
    );
    let d = Decomposer::new(&map, 0.05).expect("the decomposer is built");
    assert!(
        d.is_coarse(),
        "the 250 m floor is not planned coarse-to-fine"
    );
    let (start, goal) = task(&map);
    let cfg = DecompConfig::new(12.0, 4.0);
    let plan = decompose(&map, start, goal, &cfg).expect("the 250 m floor plans");
    assert_eq!(
        plan.midpoints[0],
        [start.x, start.y],
        "the chain starts at the start"
    );
    assert_eq!(
        *plan.subgoals.last().expect("sub-goals"),
        [goal.x, goal.y],
        "the last sub-goal is the goal"
    );
    let straight = (goal - start).length();
    assert!(
        plan.path_length_m >= straight && plan.path_length_m < 1.6 * straight,
        "path {} m for a straight distance of {straight} m",
        plan.path_length_m
    );
    // The chain is continuous and keeps the least clearance from every wall (exactly).
    for (w, c) in plan.midpoints.windows(2).zip(&plan.midpoint_clearance_m) {
        let step = ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt();
        assert!(step <= cfg.spacing_m + 1e-3, "a chain step of {step} m");
        assert!(
            *c >= cfg.min_clearance_m - 1e-4,
            "a midpoint {c} m from a wall"
        );
    }
    for (p, c) in plan.midpoints.iter().zip(&plan.midpoint_clearance_m) {
        let exact = map.distance_to_walls(tsd_decomp::Vec2::new(p[0], p[1]));
        assert!(
            (exact - c).abs() < 1e-3,
            "clearance {c} but the wall is {exact} m away"
        );
        assert!(
            map.is_free(tsd_decomp::Vec2::new(p[0], p[1])),
            "a midpoint in a wall"
        );
    }
    // Deterministic, as every plan.
    let again = decompose(&map, start, goal, &cfg).expect("plans again");
    assert_eq!(
        plan.midpoints, again.midpoints,
        "two plans of the same task differ"
    );
}

#[test]
fn on_a_coarse_to_fine_floor_a_080_m_door_passes_and_a_045_m_gap_does_not() {
    // 21 x 21 rooms (210 m): just over the one-grid budget; the start's room is closed by walls
    // whose only openings are their doors (and 0.2 m gaps where walls meet).
    let doors = synthetic_floor(21, &[0.8], 3);
    let d = Decomposer::new(&doors, 0.05).expect("the decomposer is built");
    assert!(
        d.is_coarse(),
        "the 210 m floor is not planned coarse-to-fine"
    );
    let (start, goal) = task(&doors);
    let cfg = DecompConfig::new(8.0, 2.0);
    let plan = decompose(&doors, start, goal, &cfg).expect("0.8 m doors are passable");
    assert!(
        !plan.passages.is_empty(),
        "the plan names no narrow passage though it goes through 0.8 m doors"
    );

    let gaps = synthetic_floor(21, &[0.45], 3);
    match decompose(&gaps, start, goal, &cfg) {
        Err(DecompError::TooNarrow {
            sx,
            sy,
            gx,
            gy,
            width_m,
            ..
        }) => {
            assert_eq!([sx, sy, gx, gy], [start.x, start.y, goal.x, goal.y]);
            assert!(width_m < 0.7, "the refused gap is {width_m} m wide");
        }
        Err(DecompError::Unreachable { .. }) => {}
        other => panic!(
            "0.45 m gaps were not refused: {:?}",
            other.map(|p| p.path_length_m)
        ),
    }
}

#[test]
fn a_coarse_route_through_a_too_narrow_gap_is_replaced_by_one_through_a_door() {
    use tsd_decomp::{Polygon, Vec2};
    // A 260 m hall split by a wall with a 0.45 m gap on the straight line from the start to the
    // goal and a 1.0 m door 40 m away (beyond any window of the straight route).
    let mut map = Map::square(260.0);
    map.name = "gap_and_door".into();
    map.obstacles = vec![
        Polygon::rect(Vec2::new(129.9, 0.3), Vec2::new(130.1, 129.775)),
        Polygon::rect(Vec2::new(129.9, 130.225), Vec2::new(130.1, 169.5)),
        Polygon::rect(Vec2::new(129.9, 170.5), Vec2::new(130.1, 259.7)),
    ];
    map.obstacle_names = vec!["a".into(), "b".into(), "c".into()];
    map.validate().expect("the test map is valid");
    let (start, goal) = (Vec2::new(20.0, 130.0), Vec2::new(240.0, 130.0));
    let plan = decompose(&map, start, goal, &DecompConfig::new(12.0, 4.0))
        .expect("the door 40 m away is found");
    let door = plan
        .midpoints
        .iter()
        .find(|p| (p[0] - 130.0).abs() < 0.2)
        .expect("the chain crosses the wall");
    assert!(
        (door[1] - 170.0).abs() < 0.4,
        "the chain crosses the wall at y = {}, not through the door",
        door[1]
    );
}
