//! The bundled maps and the map validation: every bundled map loads and has the shortest path
//! of the "shortest path" column of docs/tables.md (the paper's Tables 4 and 5); every invalid test map gives its own error naming the file and the item.

use std::path::PathBuf;

use tsd_decomp::{decompose, DecompConfig, DecompError, Map, Polygon, Vec2};

fn test_map(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../maps/test")
        .join(name)
}

/// The shortest box path of each bundled map, m: a range about the "shortest path" column of
/// docs/tables.md (the paper's Tables 4 and 5).
const SHORTEST_PATH_M: &[(&str, f32, f32)] = &[
    ("corridor", 19.0, 21.0),
    ("simple_polygon", 16.0, 18.0),
    ("complex_polygon", 45.0, 50.0),
    ("maze", 95.0, 100.0),
];

#[test]
fn every_bundled_map_loads_with_a_default_task() {
    let names = Map::bundled_names();
    assert_eq!(
        names,
        ["corridor", "simple_polygon", "complex_polygon", "maze"],
        "the bundled maps changed"
    );
    for name in names {
        let map = Map::bundled(name).unwrap_or_else(|e| panic!("bundled {name}: {e}"));
        assert_eq!(
            map.name, name,
            "bundled map {name} has the name {}",
            map.name
        );
        assert!(map.task.is_some(), "bundled map {name} has no default task");
        assert!(
            !map.description.is_empty(),
            "bundled map {name} has no description"
        );
    }
}

#[test]
fn bundled_maps_have_the_tables_shortest_path_lengths() {
    for &(name, lo, hi) in SHORTEST_PATH_M {
        let map = Map::bundled(name).unwrap();
        let task = map.task.unwrap();
        let plan = decompose(
            &map,
            task.box_start,
            task.goal,
            &DecompConfig::new(8.0, 2.0),
        )
        .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(
            (lo..=hi).contains(&plan.path_length_m),
            "{name}: shortest box path {:.2} m, the tables have {lo}..{hi} m",
            plan.path_length_m
        );
    }
}

#[test]
fn bundled_tasks_have_passages_at_least_one_and_a_half_metres_wide() {
    // With a clearance of 0.75 m the box's centre needs passages of 1.5 m (and the grid, with
    // its two-cell safety margin, 1.7 m): the default path must still exist, about as long.
    let cfg = DecompConfig {
        clearance_m: 0.75,
        ..DecompConfig::new(8.0, 2.0)
    };
    for &(name, lo, hi) in SHORTEST_PATH_M {
        let map = Map::bundled(name).unwrap();
        let task = map.task.unwrap();
        let plan = decompose(&map, task.box_start, task.goal, &cfg)
            .unwrap_or_else(|e| panic!("{name} has a passage narrower than 1.5 m: {e}"));
        assert!(
            plan.path_length_m <= hi + 1.0 && plan.path_length_m >= lo - 1.0,
            "{name}: with 1.5 m passages the path is {:.2} m, outside {lo}..{hi}",
            plan.path_length_m
        );
    }
}

#[test]
fn bundled_maps_round_trip_through_toml() {
    for name in Map::bundled_names() {
        let map = Map::bundled(name).unwrap();
        let again = Map::from_toml_str(&map.to_toml_string(), "<round trip>")
            .unwrap_or_else(|e| panic!("{name} does not re-read: {e}"));
        assert_eq!(again.boundary, map.boundary, "{name}: boundary changed");
        assert_eq!(again.obstacles, map.obstacles, "{name}: obstacles changed");
        assert_eq!(again.task, map.task, "{name}: task changed");
    }
}

#[test]
fn good_test_maps_load() {
    for name in ["room.toml", "lcorridor.toml", "two_rooms.toml"] {
        let map = Map::load(test_map(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(map.task.is_some(), "{name} has no task");
    }
    let room = Map::load(test_map("room.toml")).unwrap();
    assert_eq!(room.obstacles.len(), 1, "the room's pillar is missing");
    assert_eq!(room.obstacle_names, ["pillar"]);
}

/// What kind of error a bad map must give.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    Parse,
    Invalid,
}

/// `(file, kind, item named in the message, words of the problem)`.
const INVALID: &[(&str, Kind, &str, &str)] = &[
    (
        "invalid_few_points.toml",
        Kind::Invalid,
        "boundary",
        "at least 3 points, got 2",
    ),
    (
        "invalid_obstacle_few_points.toml",
        Kind::Invalid,
        "obstacle 0 (\"stick\")",
        "at least 3 points",
    ),
    (
        "invalid_self_intersection.toml",
        Kind::Invalid,
        "boundary",
        "intersects itself",
    ),
    (
        "invalid_zero_area.toml",
        Kind::Invalid,
        "boundary",
        "zero area",
    ),
    (
        "invalid_obstacle_outside.toml",
        Kind::Invalid,
        "obstacle 1 (\"outside\")",
        "outside the boundary",
    ),
    (
        "invalid_obstacle_crossing_boundary.toml",
        Kind::Invalid,
        "obstacle 0 (\"bay\")",
        "outside the boundary",
    ),
    (
        "invalid_overlapping_obstacles.toml",
        Kind::Invalid,
        "obstacle 0 (\"left\")",
        "overlaps obstacle 1 (\"right\")",
    ),
    (
        "invalid_start_in_wall.toml",
        Kind::Invalid,
        "task.box_start",
        "inside a wall",
    ),
    (
        "invalid_goal_outside.toml",
        Kind::Invalid,
        "task.goal",
        "outside the boundary",
    ),
    (
        "invalid_start_too_close.toml",
        Kind::Invalid,
        "task.box_start",
        "closer than the clearance",
    ),
    (
        "invalid_goal_too_close.toml",
        Kind::Invalid,
        "task.goal",
        "closer than the clearance",
    ),
    (
        "invalid_nan.toml",
        Kind::Invalid,
        "boundary",
        "point 2 is not finite",
    ),
    ("invalid_inf.toml", Kind::Invalid, "task.goal", "not finite"),
    (
        "invalid_unknown_key.toml",
        Kind::Parse,
        "obstacle",
        "unknown field",
    ),
    (
        "invalid_unknown_task_key.toml",
        Kind::Parse,
        "robot_start",
        "unknown field",
    ),
    (
        "invalid_point_three_values.toml",
        Kind::Parse,
        "boundary",
        "invalid length 3, expected a point: exactly two numbers [x, y]",
    ),
    (
        "invalid_obstacle_point_three_values.toml",
        Kind::Parse,
        "points",
        "invalid length 3, expected a point: exactly two numbers [x, y]",
    ),
    (
        "invalid_goal_junk.toml",
        Kind::Parse,
        "goal",
        "invalid length 3, expected a point: exactly two numbers [x, y]",
    ),
    (
        "invalid_point_one_value.toml",
        Kind::Parse,
        "boundary",
        "invalid length 1, expected a point: exactly two numbers [x, y]",
    ),
    (
        "invalid_point_string.toml",
        Kind::Parse,
        "boundary",
        "invalid type: string",
    ),
    (
        "invalid_huge_coordinate.toml",
        Kind::Invalid,
        "boundary",
        "point 1 is not finite (inf, 0)",
    ),
    (
        "invalid_far_coordinate.toml",
        Kind::Invalid,
        "boundary",
        "more than 1000000 m from the origin",
    ),
];

#[test]
fn each_invalid_map_gives_its_own_error_naming_the_file_and_the_item() {
    let mut messages = Vec::new();
    for &(file, kind, item, problem) in INVALID {
        let path = test_map(file);
        let err = match Map::load(&path) {
            Ok(_) => panic!("{file} was accepted"),
            Err(e) => e,
        };
        let got = match &err {
            DecompError::Parse { .. } => Kind::Parse,
            DecompError::InvalidMap { .. } => Kind::Invalid,
            other => panic!("{file}: unexpected error kind {other:?}"),
        };
        assert_eq!(got, kind, "{file}: wrong kind of error: {err}");
        let msg = err.to_string();
        assert!(
            msg.contains(&path.display().to_string()),
            "{file}: the message does not name the file: {msg}"
        );
        assert!(
            msg.contains(item),
            "{file}: the message does not name {item}: {msg}"
        );
        assert!(
            msg.contains(problem),
            "{file}: the message does not say {problem:?}: {msg}"
        );
        if let DecompError::InvalidMap { item: it, .. } = &err {
            assert_eq!(it, item, "{file}: the error is about the wrong item");
        }
        messages.push(msg);
    }
    let mut unique = messages.clone();
    unique.sort();
    unique.dedup();
    assert_eq!(
        unique.len(),
        messages.len(),
        "two bad maps gave the same message"
    );
}

#[test]
fn a_missing_map_file_is_an_io_error_naming_it() {
    let path = test_map("no_such_map.toml");
    match Map::load(&path) {
        Err(DecompError::Io { path: p, .. }) => assert_eq!(p, path),
        other => panic!("expected an io error, got {other:?}"),
    }
}

#[test]
fn spikes_and_touching_obstacles_are_refused() {
    // An edge that doubles back along the previous one.
    let spike = r#"
        name = "spike"
        boundary = [[0.0, 0.0], [6.0, 0.0], [6.0, 6.0], [3.0, 6.0], [3.0, 8.0], [3.0, 7.0], [0.0, 6.0]]
    "#;
    let e = Map::from_toml_str(spike, "<spike>")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("intersects itself"),
        "a spike was not refused: {e}"
    );
    // An obstacle touching the boundary.
    let touching = r#"
        name = "touching"
        boundary = [[0.0, 0.0], [6.0, 0.0], [6.0, 6.0], [0.0, 6.0]]
        [[obstacles]]
        points = [[0.0, 2.0], [1.0, 2.0], [1.0, 3.0], [0.0, 3.0]]
    "#;
    let e = Map::from_toml_str(touching, "<touching>")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("obstacle 0"),
        "a touching obstacle was not refused: {e}"
    );
    // Two obstacles sharing an edge.
    let sharing = r#"
        name = "sharing"
        boundary = [[0.0, 0.0], [6.0, 0.0], [6.0, 6.0], [0.0, 6.0]]
        [[obstacles]]
        points = [[1.0, 1.0], [2.0, 1.0], [2.0, 2.0], [1.0, 2.0]]
        [[obstacles]]
        points = [[2.0, 1.0], [3.0, 1.0], [3.0, 2.0], [2.0, 2.0]]
    "#;
    let e = Map::from_toml_str(sharing, "<sharing>")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("overlaps"),
        "obstacles sharing an edge were accepted: {e}"
    );
}

#[test]
fn an_empty_boundary_is_an_error_not_a_panic() {
    let e = Map::from_toml_str("name = \"empty\"\nboundary = []\n", "<empty>")
        .unwrap_err()
        .to_string();
    assert!(e.contains("at least 3 points"), "unexpected message: {e}");
}

/// A star polygon of `n` vertices: sorted angles, radii in `[0.5, 1] × r`, centred on `c`.
fn star(n: usize, r: f32, c: Vec2, seed: u64) -> Vec<Vec2> {
    let mut s = seed;
    let mut next = move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 40) as f32 / (1u64 << 24) as f32
    };
    (0..n)
        .map(|i| {
            let a = std::f32::consts::TAU * (i as f32 + 0.1 + 0.8 * next()) / n as f32;
            let rad = r * (0.5 + 0.5 * next());
            c + Vec2::new(a.cos(), a.sin()) * rad
        })
        .collect()
}

/// The pairwise crossing test the sweep replaced: every pair of non-adjacent edges.
fn crosses_somewhere(points: &[Vec2]) -> bool {
    let n = points.len();
    let e = |i: usize| (points[i], points[(i + 1) % n]);
    (0..n).any(|i| {
        ((i + 2)..n).any(|j| {
            !(i == 0 && j == n - 1) && {
                let ((a, b), (c, d)) = (e(i), e(j));
                tsd_decomp::geometry::segments_intersect(a, b, c, d)
            }
        })
    })
}

#[test]
fn random_star_outlines_of_many_points_validate_like_the_pairwise_test() {
    for seed in 0..20 {
        let n = 500 + 100 * seed as usize;
        let mut pts = star(n, 50.0, Vec2::new(60.0, 60.0), seed);
        assert!(!crosses_somewhere(&pts), "a star polygon is simple");
        Polygon::new(pts.clone())
            .validate("<star>", "boundary")
            .unwrap_or_else(|e| panic!("seed {seed}: a simple star was refused: {e}"));
        // Swapping two vertices usually makes a bow tie; the answer must match the old test.
        let k = (seed as usize * 37) % (n - 2);
        pts.swap(k, k + 1);
        let refused = Polygon::new(pts.clone()).validate("<star>", "boundary");
        assert_eq!(
            refused.is_err(),
            crosses_somewhere(&pts),
            "seed {seed}: the sweep and the pairwise test disagree: {refused:?}"
        );
    }
}

#[test]
fn outlines_touching_themselves_at_a_vertex_or_along_an_edge_are_refused() {
    // Two non-adjacent vertices at the centre: the outline pinches at one point.
    let mut pts = star(3000, 50.0, Vec2::ZERO, 3);
    pts[100] = Vec2::ZERO;
    pts[2100] = Vec2::ZERO;
    let e = Polygon::new(pts)
        .validate("<pinch>", "boundary")
        .unwrap_err();
    assert!(e.to_string().contains("intersects itself"), "{e}");
    // A vertex on a non-adjacent edge (a T-junction) of a 2000-point staircase.
    let mut stairs = vec![Vec2::new(0.0, 0.0), Vec2::new(1000.0, 0.0)];
    for i in (0..1000).rev() {
        let x = i as f32 + 1.0;
        stairs.push(Vec2::new(x, (i + 1) as f32));
        stairs.push(Vec2::new(x - 1.0, (i + 1) as f32));
    }
    Polygon::new(stairs.clone())
        .validate("<stairs>", "boundary")
        .expect("the staircase is simple");
    let mut t = stairs.clone();
    t[1000] = Vec2::new(t[1000].x, 0.0);
    assert!(
        crosses_somewhere(&t),
        "the moved vertex touches the bottom edge"
    );
    let e = Polygon::new(t).validate("<t>", "boundary").unwrap_err();
    assert!(e.to_string().contains("intersects itself"), "{e}");
    // Two non-adjacent edges overlapping along a line: a notch whose floor lies on the
    // bottom edge.
    let notch = [
        (0.0, 0.0),
        (10.0, 0.0),
        (10.0, 5.0),
        (6.0, 5.0),
        (6.0, 0.0),
        (4.0, 0.0),
        (4.0, 5.0),
        (0.0, 5.0),
    ];
    let pts: Vec<Vec2> = notch.iter().map(|&(x, y)| Vec2::new(x, y)).collect();
    let e = Polygon::new(pts)
        .validate("<notch>", "boundary")
        .unwrap_err();
    assert!(e.to_string().contains("intersects itself"), "{e}");
}

#[test]
fn many_obstacles_inside_a_many_point_boundary_validate_and_an_overlap_is_named() {
    let boundary = star(20_000, 500.0, Vec2::ZERO, 9);
    let mut text = String::from("name = \"big\"\nboundary = [");
    for p in &boundary {
        text.push_str(&format!("[{}, {}],", p.x, p.y));
    }
    text.push_str("]\n");
    let mut squares = Vec::new();
    for gx in -10..10 {
        for gy in -10..10 {
            squares.push((gx as f32 * 12.0, gy as f32 * 12.0));
        }
    }
    for (x, y) in &squares {
        text.push_str(&format!(
            "[[obstacles]]\npoints = [[{x}, {y}], [{}, {y}], [{}, {}], [{x}, {}]]\n",
            x + 4.0,
            x + 4.0,
            y + 4.0,
            y + 4.0
        ));
    }
    let map = Map::from_toml_str(&text, "<big>").expect("400 obstacles in a 20,000-point boundary");
    assert_eq!(map.obstacles.len(), 400);
    // A 401st obstacle overlapping obstacle 0 is named.
    let (x, y) = squares[0];
    let bad = format!(
        "{text}[[obstacles]]\npoints = [[{}, {}], [{}, {}], [{}, {}]]\n",
        x + 2.0,
        y + 2.0,
        x + 7.0,
        y + 2.0,
        x + 2.0,
        y + 7.0
    );
    let e = Map::from_toml_str(&bad, "<big>").unwrap_err().to_string();
    assert!(e.contains("obstacle 0: overlaps obstacle 400"), "{e}");
    // Nested without touching: also an overlap.
    let nested = format!(
        "{text}[[obstacles]]\npoints = [[{}, {}], [{}, {}], [{}, {}]]\n",
        x + 1.0,
        y + 1.0,
        x + 2.0,
        y + 1.0,
        x + 1.0,
        y + 2.0
    );
    let e = Map::from_toml_str(&nested, "<big>")
        .unwrap_err()
        .to_string();
    assert!(e.contains("obstacle 0: overlaps obstacle 400"), "{e}");
}

#[test]
fn containment_of_many_points_matches_the_single_point_test() {
    let outline = Polygon::new(star(5000, 100.0, Vec2::ZERO, 5));
    let pts: Vec<Vec2> = star(4000, 120.0, Vec2::new(3.0, -2.0), 6)
        .into_iter()
        .chain(star(4000, 60.0, Vec2::ZERO, 8))
        .chain([Vec2::new(0.0, 500.0), Vec2::new(f32::NAN, 0.0)])
        .collect();
    let all = outline.contains_all(&pts);
    let one: Vec<bool> = pts.iter().map(|&p| outline.contains(p)).collect();
    assert_eq!(all, one, "the slab index changed an answer");
    assert!(
        all.iter().filter(|&&b| b).count() > 4000,
        "many points are inside"
    );
}
