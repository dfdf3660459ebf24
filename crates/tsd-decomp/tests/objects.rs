//! Planning for the object: for every object of issue 24's list and every shipped floor, a plan
//! is made or the refusal is [`DecompError::TooNarrow`] naming the object and the gap, and the
//! geometry is checked both ways against the map itself, not against the planner's clearance
//! field:
//!
//! - the widest way between the start and the goal is measured here, independently: the exact
//!   distance to the walls ([`Map::distance_to_walls`], brute force over every wall edge) on a
//!   grid of [`S`] = 2.5 cm over the free space, and a maximin (bottleneck) flood fill over it;
//! - a **refused** task's widest way really is narrower than what the refusal says the object
//!   needs, the width it reports is that bottleneck's, and the point it names is a narrow one;
//! - an **accepted** plan keeps the object's least clearance ([`DecompConfig::min_clearance_m`]
//!   after [`DecompConfig::for_object`]) along its whole chain and along every straight hop
//!   between consecutive sub-goals, sampled every centimetre;
//! - no plan's sub-goals turn back on themselves (more than 135 degrees at one sub-goal): a
//!   pushed box cannot reverse.
//!
//! Tolerances, from how the planner and this test measure:
//! - [`S`]: the test's own grid. A 4-connected route of grid points is a polyline whose
//!   clearance dips at most `S / 2` below its points' between two of them, and any route of the
//!   plane has a grid route within `S / √2` of it: the grid bottleneck is the true one within
//!   `S`.
//! - `h` (the planner's cell, 5 cm): its field is within `[-h/2, +h]` of the true distance, and
//!   its refusal threshold (`needed_m`, twice `min_clearance_m` plus two cells for the paper
//!   pair; twice `min_clearance_m` with the exact gaps of every other pair, see the door test
//!   below for their tight bounds) is met cell by cell, so a refused way may be up to `h` wider than `needed_m / 2` per side (one cell of
//!   field error), plus half a diagonal cell (0.71 h) between cell centres.
//! - The chain's and the hops' segments are checked by the planner every half cell, so between
//!   two checked points the distance may dip by a quarter cell: an accepted plan must keep
//!   `min_clearance_m - h / 2` at every centimetre (half a cell, twice the worst dip).
//!
//! The table of object × floor (planned, with the least clearance kept, or refused, with the
//! width of the gap) is printed; `cargo test --release -p tsd-decomp --test objects --
//! --nocapture` shows it.

use std::collections::BinaryHeap;
use std::path::PathBuf;

use tsd_decomp::{
    load_ros_map, DecompConfig, DecompError, Decomposer, Map, ObjectSpec, RosImportConfig, Vec2,
};

/// The objects of issue 24's acceptance list.
const OBJECTS: [&str; 6] = [
    "box:0.3",
    "box:0.4",
    "box:0.55",
    "rect:0.6x0.3",
    "cylinder:0.4",
    "box:0.5,mass=2.0",
];

/// The paper robot's radius, m.
const ROBOT_RADIUS_M: f32 = 0.105;

/// The test's own sampling grid for the widest way, m.
const S: f32 = 0.025;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn yamls(dir: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(repo().join(dir))
        .unwrap_or_else(|e| panic!("{dir}: {e}"))
        .map(|e| e.expect("dir entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "yaml"))
        .collect();
    v.sort();
    v
}

/// Every floor with the base configuration it is planned with: maps/buildings and
/// maps/floors at L = 12 m, d_max = 4 m (the issue's buildings runs), the TurtleBot3 world at
/// L = 6 m, d_max = 2 m with its own decomposition file (the README's settings).
fn floors() -> Vec<(String, Map, DecompConfig)> {
    let mut out = Vec::new();
    for p in yamls("maps/buildings")
        .into_iter()
        .chain(yamls("maps/floors"))
    {
        let map = load_ros_map(&p, &RosImportConfig::default(), None)
            .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        let name = format!(
            "{}/{}",
            p.parent().unwrap().file_name().unwrap().to_string_lossy(),
            p.file_stem().unwrap().to_string_lossy()
        );
        out.push((name, map, DecompConfig::new(12.0, 4.0)));
    }
    let tb3 = repo().join("maps/ros/turtlebot3_world.yaml");
    let map = load_ros_map(&tb3, &RosImportConfig::default(), None).expect("tb3 world loads");
    let text = std::fs::read_to_string(repo().join("maps/ros/turtlebot3_world.decomp.toml"))
        .expect("tb3 decomposition settings");
    let cfg: DecompConfig = toml::from_str(&text).expect("tb3 decomposition settings parse");
    let cfg = DecompConfig {
        sle_size_m: 6.0,
        max_subgoal_distance_m: 2.0,
        ..cfg
    };
    out.push(("ros/turtlebot3_world".into(), map, cfg));
    out
}

/// The widest way from `start` to `goal`, measured on the test's own grid: the largest `B`
/// such that a 4-connected route of grid points, each with exact distance to the walls at
/// least `B`, joins the grid points nearest the start and the goal (their own distances
/// included). `None` when no route of free points joins them.
fn widest_way(map: &Map, start: Vec2, goal: Vec2) -> Option<f32> {
    let (lo, hi) = map.bounds();
    let nx = ((hi.x - lo.x) / S).ceil() as usize + 1;
    let ny = ((hi.y - lo.y) / S).ceil() as usize + 1;
    let at = |ix: usize, iy: usize| lo + Vec2::new(ix as f32, iy as f32) * S;
    let mut d = vec![-1.0f32; nx * ny];
    for iy in 0..ny {
        for ix in 0..nx {
            let p = at(ix, iy);
            if map.is_free(p) {
                d[iy * nx + ix] = map.distance_to_walls(p);
            }
        }
    }
    let cell = |p: Vec2| {
        let ix = ((p.x - lo.x) / S).round() as usize;
        let iy = ((p.y - lo.y) / S).round() as usize;
        iy * nx + ix
    };
    let (s, g) = (cell(start), cell(goal));
    if d[s] < 0.0 || d[g] < 0.0 {
        return None;
    }
    let mut best = vec![f32::NEG_INFINITY; nx * ny];
    let mut heap = BinaryHeap::new();
    best[s] = d[s];
    heap.push((d[s].to_bits(), s));
    while let Some((b, i)) = heap.pop() {
        let b = f32::from_bits(b);
        if b < best[i] {
            continue;
        }
        if i == g {
            return Some(b);
        }
        let (ix, iy) = (i % nx, i / nx);
        let mut next = |j: usize| {
            let v = b.min(d[j]);
            if d[j] >= 0.0 && v > best[j] {
                best[j] = v;
                heap.push((v.to_bits(), j));
            }
        };
        if ix > 0 {
            next(i - 1);
        }
        if ix + 1 < nx {
            next(i + 1);
        }
        if iy > 0 {
            next(i - nx);
        }
        if iy + 1 < ny {
            next(i + nx);
        }
    }
    None
}

/// The least exact distance to the walls along the polyline `pts`, sampled every centimetre.
fn least_clearance(map: &Map, pts: &[Vec2]) -> (f32, Vec2) {
    let mut worst = (f32::INFINITY, pts[0]);
    for w in pts.windows(2) {
        let n = ((w[1] - w[0]).length() / 0.01).ceil().max(1.0) as usize;
        for k in 0..=n {
            let p = w[0].lerp(w[1], k as f32 / n as f32);
            let c = map.distance_to_walls(p);
            if c < worst.0 {
                worst = (c, p);
            }
        }
    }
    worst
}

/// One cell of the table.
enum Outcome {
    Planned { kept_m: f32, min_m: f32 },
    Refused { width_m: f32, needed_m: f32 },
}

#[test]
fn every_object_on_every_floor_plans_or_is_refused_for_a_gap_really_too_narrow() {
    let floors = floors();
    assert!(
        floors.len() >= 12,
        "the shipped floors are missing: {}",
        floors.len()
    );
    let mut table: Vec<(String, Vec<Outcome>)> = Vec::new();
    let mut failures: Vec<String> = Vec::new();
    for (name, map, base) in &floors {
        let task = map.task.unwrap_or_else(|| panic!("{name} has no task"));
        let (start, goal) = (task.box_start, task.goal);
        let widest = widest_way(map, start, goal)
            .unwrap_or_else(|| panic!("{name}: start and goal are not joined by free space"));
        let dec = Decomposer::new(map, base.cell_m).expect("a decomposer");
        let h = base.cell_m;
        let mut row = Vec::new();
        for spec in OBJECTS {
            let object = ObjectSpec::parse(spec).expect("a valid object");
            let cfg = base.clone().for_object(&object, ROBOT_RADIUS_M);
            let what = format!("{name}, {spec}");
            match dec.plan(start, goal, &cfg) {
                Ok(plan) => {
                    let chain: Vec<Vec2> = plan
                        .midpoints
                        .iter()
                        .map(|p| Vec2::new(p[0], p[1]))
                        .collect();
                    let mut hops = vec![start];
                    hops.extend(plan.subgoals.iter().map(|p| Vec2::new(p[0], p[1])));
                    let (c_chain, at_chain) = least_clearance(map, &chain);
                    let (c_hops, at_hops) = least_clearance(map, &hops);
                    let floor = cfg.min_clearance_m - 0.5 * h;
                    if c_chain < floor {
                        failures.push(format!(
                            "{what}: the chain keeps only {c_chain:.3} m at {at_chain} \
                             (min_clearance_m {:.3} m)",
                            cfg.min_clearance_m
                        ));
                    }
                    if c_hops < floor {
                        failures.push(format!(
                            "{what}: a sub-goal hop keeps only {c_hops:.3} m at {at_hops} \
                             (min_clearance_m {:.3} m)",
                            cfg.min_clearance_m
                        ));
                    }
                    // The plan cannot keep more than the widest way allows.
                    if c_chain.min(c_hops) > widest + S {
                        failures.push(format!(
                            "{what}: the plan keeps {:.3} m but the widest way is {widest:.3} m",
                            c_chain.min(c_hops)
                        ));
                    }
                    // And it keeps what the object physically needs, squarely: its half-width.
                    assert!(
                        c_chain >= object.shape.half_width(),
                        "{what}: the object would touch a wall at {at_chain}"
                    );
                    row.push(Outcome::Planned {
                        kept_m: c_chain.min(c_hops),
                        min_m: cfg.min_clearance_m,
                    });
                }
                Err(e @ DecompError::TooNarrow { .. }) => {
                    let msg = e.to_string();
                    let DecompError::TooNarrow {
                        object: named,
                        x,
                        y,
                        width_m,
                        needed_m,
                        min_clearance_m,
                        sx,
                        sy,
                        gx,
                        gy,
                        ..
                    } = e
                    else {
                        unreachable!()
                    };
                    let shape = object.shape.to_string();
                    if !named.contains(&shape) || !msg.contains(&shape) {
                        failures.push(format!("{what}: the refusal does not name {shape}: {msg}"));
                    }
                    if !msg.contains(&format!("{width_m:.2} m at ({x:.2}, {y:.2})"))
                        || !msg.contains(&format!("at least {needed_m:.2} m"))
                    {
                        failures.push(format!("{what}: the refusal does not name the gap: {msg}"));
                    }
                    assert_eq!(
                        [sx, sy, gx, gy],
                        [start.x, start.y, goal.x, goal.y],
                        "{msg}"
                    );
                    assert!(
                        (min_clearance_m - cfg.min_clearance_m).abs() < 1e-6,
                        "{what}: {msg}"
                    );
                    // The widest way really is narrower than the refusal says is needed
                    // (within the planner's field error and cell step, and our grid's).
                    if 2.0 * widest > needed_m + 2.0 * (1.71 * h + S) {
                        failures.push(format!(
                            "{what}: refused, but a way {:.3} m wide joins start and goal \
                             (needs {needed_m:.3} m): {msg}",
                            2.0 * widest
                        ));
                    }
                    // The reported width is that bottleneck's.
                    if (width_m - 2.0 * widest).abs() > 2.0 * h + 2.0 * S {
                        failures.push(format!(
                            "{what}: reports a gap of {width_m:.3} m, the widest way's \
                             bottleneck measures {:.3} m: {msg}",
                            2.0 * widest
                        ));
                    }
                    // The named point is in a gap that narrow.
                    let here = 2.0 * map.distance_to_walls(Vec2::new(x, y));
                    if here > needed_m + 2.0 * h {
                        failures.push(format!(
                            "{what}: the named point is {here:.3} m across, not a narrow gap: {msg}"
                        ));
                    }
                    row.push(Outcome::Refused { width_m, needed_m });
                }
                Err(other) => {
                    failures.push(format!("{what}: neither a plan nor TooNarrow: {other}"))
                }
            }
        }
        table.push((name.clone(), row));
    }
    print_table(&table);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Print the table (the test's output shows it with `--nocapture`).
#[allow(clippy::print_stdout)] // the table is what the test reports
fn print_table(table: &[(String, Vec<Outcome>)]) {
    use std::fmt::Write as _;
    let mut out = String::from(
        "object × floor (planned: least clearance kept ≥ the object's least clearance; \
         refused: the gap < the width needed)\n| floor |",
    );
    for o in OBJECTS {
        let _ = write!(out, " {o} |");
    }
    let _ = writeln!(out, "\n|---|{}", "---|".repeat(OBJECTS.len()));
    for (name, row) in table {
        let _ = write!(out, "| {name} |");
        for c in row {
            let _ = match c {
                Outcome::Planned { kept_m, min_m } => {
                    write!(out, " planned, keeps {kept_m:.2} ≥ {min_m:.2} m |")
                }
                Outcome::Refused { width_m, needed_m } => {
                    write!(out, " refused: {width_m:.2} m < {needed_m:.2} m |")
                }
            };
        }
        out.push('\n');
    }
    println!("{out}");
}

#[test]
fn a_refusal_for_a_big_box_names_it_and_the_default_box_is_named_too() {
    // A 0.75 m door between two rooms: the 0.4 m box and the 0.6 m box pass it (the 0.6 m
    // box needs 0.70 m); a 0.65 m door refuses the 0.6 m box.
    let map = Map::from_toml_str(
        r#"
name = "door075"
boundary = [[0.0, 0.0], [4.0, 0.0], [4.0, 1.625], [4.15, 1.625], [4.15, 0.0], [8.15, 0.0],
            [8.15, 4.0], [4.15, 4.0], [4.15, 2.375], [4.0, 2.375], [4.0, 4.0], [0.0, 4.0]]
"#,
        "<door075>",
    )
    .expect("a valid map");
    let (s, g) = (Vec2::new(2.0, 2.0), Vec2::new(6.0, 2.0));
    let base = DecompConfig::new(8.0, 2.0);
    let big = ObjectSpec::parse("box:0.6").unwrap();
    let big_cfg = base.clone().for_object(&big, ROBOT_RADIUS_M);
    tsd_decomp::decompose(&map, s, g, &big_cfg).expect("a 0.6 m box passes a 0.75 m door");
    let e = tsd_decomp::decompose(&door_map(0.65, 2.0), s, g, &big_cfg)
        .expect_err("a 0.6 m box does not pass a 0.65 m door");
    let msg = e.to_string();
    assert!(
        msg.starts_with("no path for the box 0.60 × 0.60 m from (2.00, 2.00) to (6.00, 2.00)"),
        "{msg}"
    );
    assert!(
        msg.contains("it needs a gap of at least 0.70 m (its width 0.60 m plus 0.050 m on each side: min_clearance_m 0.350 m)"),
        "{msg}"
    );
    assert!(msg.contains("the widest way passes about 0.6"), "{msg}");
    tsd_decomp::decompose(&map, s, g, &base).expect("the paper's box passes a 0.75 m door");
    // The paper's planner closes it for the paper's box too, and says which box.
    let e = tsd_decomp::decompose(&map, s, g, &DecompConfig::paper(8.0, 2.0)).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("no path for the box 0.40 × 0.40 m"),
        "{e}"
    );
}

#[test]
fn for_object_leaves_the_paper_pair_alone_and_scales_the_rest() {
    for base in [
        DecompConfig::new(12.0, 4.0),
        DecompConfig::paper(8.0, 2.0),
        DecompConfig {
            clearance_m: 0.25,
            ..DecompConfig::new(6.0, 2.0)
        },
    ] {
        let same = base
            .clone()
            .for_object(&ObjectSpec::default(), ROBOT_RADIUS_M);
        assert_eq!(same, base, "the paper pair must not move the configuration");
    }
    let base = DecompConfig::new(12.0, 4.0);
    let big = ObjectSpec::parse("box:0.6").unwrap();
    let c = base.clone().for_object(&big, ROBOT_RADIUS_M);
    assert!((c.clearance_m - big.comfort_clearance_m()).abs() < 1e-6);
    assert!((c.min_clearance_m - big.min_clearance_m()).abs() < 1e-6);
    assert!(c.narrow_width_m > base.narrow_width_m);
    assert!(c.passage_approach_m > base.passage_approach_m);
    assert!(c.passage_subgoal_distance_m > base.passage_subgoal_distance_m);
    assert!(c.doorway_max_length_m > base.doorway_max_length_m);
    assert!(c.margin_m > base.margin_m);
    c.validate().expect("a valid configuration");
    // A bigger robot needs more room behind the box before a doorway and in the square.
    let c2 = base.clone().for_object(&ObjectSpec::default(), 0.21);
    assert!(c2.passage_approach_m > base.passage_approach_m);
    assert!(c2.margin_m > base.margin_m);
    assert_eq!(
        c2.clearance_m, base.clearance_m,
        "the robot does not change the box's clearance"
    );
    // The paper planner keeps closing narrow passages for any object.
    let p = DecompConfig::paper(8.0, 2.0).for_object(&big, ROBOT_RADIUS_M);
    assert_eq!(p.min_clearance_m, p.clearance_m);
    assert_eq!(p.narrow_width_m, 0.0);
    // A tuned clearance stays tuned: the TurtleBot3 world's 0.25 m (the paper box's least
    // clearance) becomes the object's least clearance.
    let tb3 = DecompConfig {
        clearance_m: 0.25,
        ..DecompConfig::new(6.0, 2.0)
    }
    .for_object(&ObjectSpec::parse("cylinder:0.4").unwrap(), ROBOT_RADIUS_M);
    assert!((tb3.clearance_m - 0.25).abs() < 1e-6, "{}", tb3.clearance_m);
    for spec in OBJECTS {
        let o = ObjectSpec::parse(spec).unwrap();
        for base in [DecompConfig::new(12.0, 4.0), DecompConfig::paper(6.0, 2.0)] {
            let c = base.for_object(&o, 0.2);
            c.validate().unwrap_or_else(|e| panic!("{spec}: {e}"));
            assert!(c.min_clearance_m >= o.shape.half_width(), "{spec}");
        }
    }
}

#[test]
fn erasing_specks_is_explicit_and_says_what_it_erased() {
    use tsd_decomp::OccupancyGrid;
    let grid = OccupancyGrid::load(repo().join("maps/floors/dining_room.yaml")).expect("loads");
    let kept = grid.free_region(&RosImportConfig::default(), None).unwrap();
    assert!(
        kept.erased_specks().is_empty(),
        "nothing is erased by default"
    );
    assert_eq!(kept.erased_report(5), None);
    // A configuration written before, with the old default spelled out, keeps its meaning;
    // the new name reads the same field.
    for text in [
        "min_obstacle_area_m2 = 0.01",
        "erase_specks_below_m2 = 0.01",
    ] {
        let cfg: RosImportConfig = toml::from_str(text).expect(text);
        let region = grid.free_region(&cfg, None).unwrap();
        let specks = region.erased_specks();
        assert_eq!(specks.len(), 28, "{text}: the 28 legs are erased");
        for s in specks {
            assert!(
                (1..=4).contains(&s.cells),
                "a leg is one to four cells: {s:?}"
            );
            assert!((s.area_m2 - s.cells as f64 * 0.0025).abs() < 1e-9);
            // Every leg stands around the table, in x 1.8..4.6, y 1.4..3.5.
            assert!(
                (1.7..=4.7).contains(&s.at.x) && (1.3..=3.6).contains(&s.at.y),
                "{s:?}"
            );
        }
        let report = region.erased_report(3).unwrap();
        assert!(
            report.starts_with("erased 28 obstacle speck(s)"),
            "{report}"
        );
        assert!(report.ends_with("and 25 more"), "{report}");
    }
    // Kept legs are valid map polygons (the import validates the map).
    let map = grid.to_map(&RosImportConfig::default(), None).unwrap();
    map.validate().expect("a valid map");
    let tiny = map.obstacles.iter().filter(|o| o.area() < 0.01).count();
    assert_eq!(tiny, 28);
}

/// Two 4 × 4 m rooms joined through a 0.15 m thick wall by a door `width` wide centred at
/// `y_mid`.
fn door_map(width: f32, y_mid: f32) -> Map {
    let (lo, hi) = (y_mid - 0.5 * width, y_mid + 0.5 * width);
    let text = format!(
        "name = \"door\"\nboundary = [[0.0, 0.0], [4.0, 0.0], [4.0, {lo}], [4.15, {lo}], \
         [4.15, 0.0], [8.15, 0.0], [8.15, 4.0], [4.15, 4.0], [4.15, {hi}], [4.0, {hi}], \
         [4.0, 4.0], [0.0, 4.0]]\n"
    );
    Map::from_toml_str(&text, "<door>").expect("a valid door map")
}

/// The objects of the door test and the robot radius each is planned with: squares,
/// rectangles (written length × width, length ≥ width: the planner plans them pushed long side
/// first, so the width is what must pass), cylinders; the paper's box with a heavier mass and with the Burger's
/// footprint (the paper pair itself keeps the paper's grid planner, see the next test).
const DOOR_OBJECTS: [(&str, f32); 13] = [
    ("box:0.3", ROBOT_RADIUS_M),
    ("box:0.35", ROBOT_RADIUS_M),
    ("box:0.4,mass=2.0", ROBOT_RADIUS_M),
    ("box:0.4", 0.113),
    ("box:0.45", ROBOT_RADIUS_M),
    ("box:0.5", ROBOT_RADIUS_M),
    ("box:0.55", ROBOT_RADIUS_M),
    ("box:0.6", ROBOT_RADIUS_M),
    ("rect:0.6x0.3", ROBOT_RADIUS_M),
    ("rect:0.5x0.35", ROBOT_RADIUS_M),
    ("cylinder:0.3", ROBOT_RADIUS_M),
    ("cylinder:0.4", ROBOT_RADIUS_M),
    ("cylinder:0.5", ROBOT_RADIUS_M),
];

/// How much wider than the need a door must be for the planner to be required to pass it, m.
/// Narrower than the need it must always refuse (its chain keeps the least clearance,
/// checked against the real walls); in between either is right. The planner's exact gaps look
/// for the best point of a cell to 1.25 mm and check steps every 5 mm; refusals measure the
/// gap on a 1 cm lattice (within 0.71 cm of its half-width, so 2 cm is asked of the width).
const DOOR_TOLERANCE_M: f32 = 0.005;

/// The rule: an object passes a door when the door is at least its least width (the side of
/// a box, the narrower side of a rectangle, pushed long side first, the diameter of a
/// cylinder) plus 2 × 0.05 m (`2 · ObjectSpec::min_clearance_m`). For doors from 0.30 to
/// 1.00 m (0.05 m steps, and 10 and 2 mm below, 5 and 10 mm above each object's need), centred on a cell
/// boundary of the planner's grid and off it: the planner accepts every door at least
/// [`DOOR_TOLERANCE_M`] wider than the need and refuses every door narrower than the need; a
/// refusal names the door within 2 cm of its true width, at the door; an accepted plan's
/// chain and sub-goal hops keep the object's least clearance within 5 mm.
#[test]
fn doors_pass_every_object_at_least_its_width_plus_the_margin_and_refuse_the_rest() {
    let (s, g) = (Vec2::new(2.0, 2.0), Vec2::new(6.15, 2.0));
    let base = DecompConfig::new(8.0, 2.0);
    let mut failures = Vec::new();
    let mut checked = (0, 0);
    for (spec, robot_r) in DOOR_OBJECTS {
        let object = ObjectSpec::parse(spec).expect("a valid object");
        let cfg = base.clone().for_object(&object, robot_r);
        let need = object.shape.min_width() + 2.0 * 0.05;
        assert!((need - 2.0 * cfg.min_clearance_m).abs() < 1e-5, "{spec}");
        let mut widths: Vec<f32> = (6..=20).map(|k| k as f32 * 0.05).collect();
        widths.extend([need - 0.01, need - 0.002, need + 0.005, need + 0.01]);
        for width in widths {
            for y_mid in [2.0, 2.017] {
                let map = door_map(width, y_mid);
                let what = format!("{spec} at a {width:.3} m door centred at y = {y_mid}");
                match tsd_decomp::decompose(&map, s, g, &cfg) {
                    Ok(plan) => {
                        checked.0 += 1;
                        if width < need - 1e-4 {
                            failures.push(format!("{what}: planned, needs {need:.3} m"));
                        }
                        let chain = plan.midpoint_points();
                        let mut hops = vec![s];
                        hops.extend(plan.subgoal_points());
                        for (line, pts) in [("chain", chain), ("hop", hops)] {
                            let (kept, at) = least_clearance(&map, &pts);
                            if kept < cfg.min_clearance_m - 0.005 {
                                failures.push(format!(
                                    "{what}: the {line} keeps {kept:.4} m at {at} (needs {:.4})",
                                    cfg.min_clearance_m
                                ));
                            }
                        }
                    }
                    Err(e @ DecompError::TooNarrow { .. }) => {
                        checked.1 += 1;
                        let msg = e.to_string();
                        let DecompError::TooNarrow {
                            x,
                            y,
                            width_m,
                            needed_m,
                            ..
                        } = e
                        else {
                            unreachable!()
                        };
                        if width >= need + DOOR_TOLERANCE_M {
                            failures.push(format!("{what}: refused, needs {need:.3} m: {msg}"));
                        }
                        if (width_m - width).abs() > 0.02 {
                            failures.push(format!("{what}: reports a {width_m:.3} m gap: {msg}"));
                        }
                        if !((3.95..=4.2).contains(&x) && (y - y_mid).abs() < 0.5 * width) {
                            failures.push(format!("{what}: names ({x}, {y}), not the door"));
                        }
                        if (needed_m - need).abs() > 1e-4
                            || !msg.contains(&format!("at least {need:.2} m (its width"))
                        {
                            failures.push(format!("{what}: does not state the need: {msg}"));
                        }
                    }
                    Err(other) => failures.push(format!("{what}: {other}")),
                }
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert!(
        checked.0 > 100 && checked.1 > 50,
        "planned {}, refused {}: the doors do not test both ways",
        checked.0,
        checked.1
    );
}

/// The paper pair (the 0.4 m box, the paper robot) keeps the paper's grid planner and its
/// plans: it still needs its least clearance plus two grid cells a side (0.70 m), and says so.
#[test]
fn the_paper_pair_keeps_the_grid_planner_and_its_message() {
    let (s, g) = (Vec2::new(2.0, 2.0), Vec2::new(6.15, 2.0));
    let cfg = DecompConfig::new(8.0, 2.0).for_object(&ObjectSpec::default(), ROBOT_RADIUS_M);
    assert!(!cfg.midpoint_config().exact_gaps);
    let e = tsd_decomp::decompose(&door_map(0.6, 2.0), s, g, &cfg).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("it needs a gap of at least 0.70 m (min_clearance_m 0.250 m plus two 0.050 m grid cells on each side)"),
        "{msg}"
    );
    // With another robot the same box gets exact gaps, and passes.
    let burger = DecompConfig::new(8.0, 2.0).for_object(&ObjectSpec::default(), 0.113);
    assert!(burger.midpoint_config().exact_gaps);
    tsd_decomp::decompose(&door_map(0.6, 2.0), s, g, &burger)
        .expect("the 0.4 m box passes a 0.60 m door (needs 0.50 m)");
}

#[test]
fn a_robot_wider_than_the_object_sets_the_least_gap_and_the_refusal_names_it() {
    // A 0.3 m box needs a 0.40 m door; a robot 0.40 m wide (a custom base) that keeps 4 cm
    // from the walls needs 0.48 m. Doors of 0.45 m: the box alone passes, the box with that
    // robot is refused, and the refusal names the robot's width; a 0.50 m door passes both.
    // A robot narrower than the object changes nothing.
    let (s, g) = (Vec2::new(2.0, 2.0), Vec2::new(6.0, 2.0));
    let small = ObjectSpec::parse("box:0.3").unwrap();
    let base = DecompConfig::new(8.0, 2.0).for_object(&small, 0.25);
    let narrow = base.clone().for_robot_width(0.28, 0.04);
    assert_eq!(
        narrow, base,
        "a robot narrower than the box changes the planner"
    );
    let wide = base.clone().for_robot_width(0.40, 0.04);
    assert!((wide.min_clearance_m - 0.24).abs() < 1e-6, "{wide:?}");
    assert_eq!(wide.robot_width_m, Some(0.40));
    tsd_decomp::decompose(&door_map(0.45, 2.0), s, g, &base)
        .expect("a 0.3 m box passes a 0.45 m door");
    let e = tsd_decomp::decompose(&door_map(0.45, 2.0), s, g, &wide)
        .expect_err("a 0.40 m robot does not follow it through a 0.45 m door");
    let msg = e.to_string();
    assert!(
        msg.contains("it needs a gap of at least 0.48 m (the robot's width 0.40 m, wider than the object's 0.30 m, plus 0.040 m on each side: min_clearance_m 0.240 m)"),
        "{msg}"
    );
    assert!(msg.contains("the widest way passes about 0.4"), "{msg}");
    tsd_decomp::decompose(&door_map(0.50, 2.0), s, g, &wide)
        .expect("a 0.40 m robot follows the box through a 0.50 m door");
}

/// The sharpest turn of a plan's sub-goal chain (start, sub-goals, goal), degrees, and the
/// sub-goal it turns at.
fn sharpest_turn(start: Vec2, subgoals: &[[f32; 2]]) -> (f32, Vec2) {
    let mut pts = vec![start];
    pts.extend(subgoals.iter().map(|p| Vec2::new(p[0], p[1])));
    let mut worst = (0.0f32, start);
    for w in pts.windows(3) {
        let (a, b) = (w[1] - w[0], w[2] - w[1]);
        if a.length() < 1e-4 || b.length() < 1e-4 {
            continue;
        }
        let turn = a.angle_to(b).abs().to_degrees();
        if turn > worst.0 {
            worst = (turn, w[1]);
        }
    }
    worst
}

#[test]
#[allow(clippy::print_stdout)] // each plan's sharpest turn is what the test reports
fn no_plan_sends_the_box_back_the_way_it_came() {
    // A pushed box cannot reverse: the robot would have to get round it first. A sub-goal
    // chain that turns back on itself (more than 135 degrees at one sub-goal) is a plan the
    // policy cannot follow; the switchback's corridors with a 0.3 m box had one at every
    // U-turn (doorway axis sub-goals of short "passages" where the corridor's clearance
    // wavered around the narrow limit).
    let mut failures = Vec::new();
    for (name, map, base) in &floors() {
        let task = map.task.unwrap_or_else(|| panic!("{name} has no task"));
        let dec = Decomposer::new(map, base.cell_m).expect("a decomposer");
        for spec in OBJECTS {
            let object = ObjectSpec::parse(spec).expect("a valid object");
            let cfg = base.clone().for_object(&object, ROBOT_RADIUS_M);
            let Ok(plan) = dec.plan(task.box_start, task.goal, &cfg) else {
                continue;
            };
            let (turn, at) = sharpest_turn(task.box_start, &plan.subgoals);
            println!("{name:32} {spec:18} sharpest turn {turn:6.1} deg at {at}");
            if turn > 135.0 {
                failures.push(format!(
                    "{name}, {spec}: the sub-goals turn {turn:.0} deg at {at}"
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
