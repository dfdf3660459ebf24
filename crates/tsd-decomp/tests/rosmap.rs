//! ROS occupancy grids (map_server YAML + PGM / PNG) imported as tsd maps: the real
//! turtlebot3_world SLAM map, small synthetic grids written to a temporary folder, and every
//! error case of the loader.

use std::path::{Path, PathBuf};

use tsd_decomp::rosmap::{check_task, Cell, OccupancyGrid, RosImportConfig};
use tsd_decomp::{load_ros_map, DecompError, Map, Vec2};

const BUNDLED_TB3: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../maps/ros/turtlebot3_world.yaml"
);

fn existing(path: &str) -> PathBuf {
    let p = PathBuf::from(path);
    assert!(p.exists(), "test data missing: {}", p.display());
    p
}

/// The map_server YAML of turtlebot3_world as ROS writes it (maps/ros/SOURCE.md): the bundled
/// copy's keys without tsd's `tsd:` section.
const PLAIN_TB3_YAML: &str = "image: turtlebot3_world.pgm
resolution: 0.050000
origin: [-10.000000, -10.000000, 0.000000]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
";

/// turtlebot3_world as map_server saves it, in a temporary folder: [`PLAIN_TB3_YAML`] and the
/// bundled image beside it. Returns the folder (removed when dropped) and the YAML's path.
fn plain_turtlebot3_world() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().expect("tempdir");
    let pgm = existing(BUNDLED_TB3).with_extension("pgm");
    std::fs::copy(&pgm, dir.path().join("turtlebot3_world.pgm")).expect("copy the image");
    let yaml = dir.path().join("turtlebot3_world.yaml");
    std::fs::write(&yaml, PLAIN_TB3_YAML).expect("write the yaml");
    (dir, yaml)
}

fn default_cfg() -> RosImportConfig {
    RosImportConfig::default()
}

/// Checks shared by both copies of turtlebot3_world.
fn check_turtlebot3_world(yaml: &Path) {
    let grid = OccupancyGrid::load(yaml).expect("turtlebot3_world loads");
    assert_eq!((grid.width(), grid.height()), (384, 384), "image size");
    assert!((grid.resolution_m() - 0.05).abs() < 1e-7, "resolution");
    assert_eq!(grid.origin(), Vec2::new(-10.0, -10.0), "origin");
    assert_eq!(grid.count(Cell::Free), 7939, "free pixels (254)");
    assert_eq!(grid.count(Cell::Occupied), 795, "occupied pixels (0)");
    assert_eq!(grid.count(Cell::Unknown), 138722, "unknown pixels (205)");

    let cfg = default_cfg();
    let region = grid.free_region(&cfg, None).expect("a free region");
    let map = grid.to_map(&cfg, None).expect("turtlebot3_world converts");
    map.validate().expect("the converted map is valid");
    assert_eq!(map.obstacles.len(), 9, "exactly nine pillars");
    let (min, max) = map.bounds();
    let size = max - min;
    assert!(
        size.x > 4.5 && size.x < 6.5 && size.y > 4.5 && size.y < 6.5,
        "the arena is about 5.5 m across, got {size:?}"
    );
    for (i, o) in map.obstacles.iter().enumerate() {
        let a = o.area();
        assert!(
            (0.03..0.3).contains(&a),
            "pillar {i} has area {a} m², not a pillar's"
        );
    }
    let pixel_area = region.area_m2() as f32;
    let rel = (map.free_area() - pixel_area).abs() / pixel_area;
    assert!(
        rel < 0.05,
        "free area {} m² differs from the region's pixel area {pixel_area} m² by {:.1} %",
        map.free_area(),
        rel * 100.0
    );
    // Every free cell centre of the region that is well inside it is free in the map.
    let mut checked = 0;
    for r in 1..grid.height() - 1 {
        for c in 1..grid.width() - 1 {
            let core = (-1i32..=1).all(|dr| {
                (-1i32..=1)
                    .all(|dc| region.contains((c as i32 + dc) as usize, (r as i32 + dr) as usize))
            });
            if core {
                let p = grid.cell_center(c, r);
                assert!(
                    map.is_free(p),
                    "cell ({c}, {r}) at {p:?} is free in the grid but not in the map"
                );
                checked += 1;
            }
        }
    }
    assert!(checked > 5000, "only {checked} core cells checked");
}

#[test]
fn plain_map_server_turtlebot3_world_converts_to_one_boundary_and_nine_pillars() {
    let (_dir, yaml) = plain_turtlebot3_world();
    check_turtlebot3_world(&yaml);
    let map = load_ros_map(&yaml, &default_cfg(), None).expect("the plain YAML loads");
    assert_eq!(map.name, "turtlebot3_world", "named after the file");
    assert!(map.task.is_none(), "no tsd section, no default task");
}

#[test]
fn bundled_turtlebot3_world_converts_and_has_a_valid_task() {
    let yaml = existing(BUNDLED_TB3);
    check_turtlebot3_world(&yaml);
    let map = load_ros_map(&yaml, &default_cfg(), None).expect("bundled map loads");
    let task = map.task.expect("the bundled map has a default task");
    assert!(
        map.is_free(task.box_start) && map.is_free(task.goal),
        "task in free space"
    );
    assert_eq!(map.name, "turtlebot3_world");
    let resolved = Map::resolve(yaml.to_str().expect("utf-8 path")).expect("resolve a .yaml path");
    assert_eq!(
        resolved.obstacles.len(),
        9,
        "Map::resolve sends .yaml files to the ROS loader"
    );
}

#[test]
fn turtlebot3_world_task_points_are_checked_against_the_region() {
    let (_dir, yaml) = plain_turtlebot3_world();
    let grid = OccupancyGrid::load(&yaml).expect("loads");
    let cfg = default_cfg();
    let map = grid.to_map(&cfg, None).expect("converts");
    let (min, max) = map.bounds();
    let centre = (min + max) * 0.5;
    // Somewhere free near the centre, between the pillars.
    let start = [0.55f32, -0.55, 0.0]
        .iter()
        .flat_map(|&dx| [0.55f32, -0.55].map(move |dy| centre + Vec2::new(dx, dy)))
        .find(|p| map.is_free(*p))
        .expect("a free point between the pillars");
    check_task(&grid, &cfg, start, centre + Vec2::new(-1.8, 0.0)).expect("both in the arena");
    let e =
        check_task(&grid, &cfg, start, Vec2::new(-9.0, -9.0)).expect_err("goal in unknown space");
    let msg = e.to_string();
    assert!(
        msg.contains("goal") && msg.contains("turtlebot3_world.yaml"),
        "message: {msg}"
    );
    assert!(msg.contains("unknown"), "the message says why: {msg}");
}

// ---------------------------------------------------------------------------------------------
// Synthetic grids

/// A grid drawn with characters, top row first: `.` free (254), `#` occupied (0), `?` unknown
/// (205); each character becomes `scale` × `scale` pixels.
fn draw(rows: &[&str], scale: usize) -> (usize, usize, Vec<u8>) {
    let h = rows.len() * scale;
    let w = rows[0].len() * scale;
    let mut px = Vec::with_capacity(w * h);
    for row in rows {
        assert_eq!(row.len() * scale, w, "ragged drawing");
        for _ in 0..scale {
            for ch in row.chars() {
                let v = match ch {
                    '.' => 254,
                    '#' => 0,
                    '?' => 205,
                    other => panic!("unknown drawing character {other:?}"),
                };
                px.extend(std::iter::repeat_n(v, scale));
            }
        }
    }
    (w, h, px)
}

fn write_pgm(path: &Path, w: usize, h: usize, px: &[u8]) {
    let mut data = format!("P5\n# test\n{w} {h}\n255\n").into_bytes();
    data.extend_from_slice(px);
    std::fs::write(path, data).expect("write pgm");
}

fn write_yaml(dir: &Path, name: &str, body: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, body).expect("write yaml");
    p
}

fn yaml_for(image: &str, res: f64) -> String {
    format!(
        "image: {image}\nresolution: {res}\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
}

const CORRIDOR: &[&str] = &[
    "??????????????????????",
    "?####################?",
    "?#..................#?",
    "?#..................#?",
    "?####################?",
    "??????????????????????",
];

const ROOM: &[&str] = &[
    "##########",
    "#........#",
    "#...##...#",
    "#...##...#",
    "#........#",
    "#........#",
    "#........#",
    "##########",
];

#[test]
fn corridor_becomes_a_rectangle_in_metres() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (w, h, px) = draw(CORRIDOR, 5);
    write_pgm(&dir.path().join("c.pgm"), w, h, &px);
    let yaml = write_yaml(dir.path(), "corridor.yaml", &yaml_for("c.pgm", 0.1));
    let map = load_ros_map(&yaml, &default_cfg(), None).expect("corridor loads");
    assert!(map.obstacles.is_empty(), "a corridor has no obstacles");
    // Free cells: columns 2..20 and rows 2..4 of the drawing, 5 px each, 0.1 m per pixel.
    let (min, max) = map.bounds();
    assert!(
        (min - Vec2::new(1.0, 1.0)).abs().max_element() < 0.06,
        "min corner {min:?}"
    );
    assert!(
        (max - Vec2::new(10.0, 2.0)).abs().max_element() < 0.06,
        "max corner {max:?}"
    );
    assert!(
        (map.free_area() - 9.0).abs() < 0.01,
        "area {} m², 9 expected",
        map.free_area()
    );
    assert!(
        map.boundary.points().len() <= 8,
        "a rectangle, got {:?}",
        map.boundary.points()
    );
    assert!(map.is_free(Vec2::new(5.5, 1.5)));
    assert!(
        !map.is_free(Vec2::new(5.5, 2.3)),
        "image row 0 is the top (largest y)"
    );
}

#[test]
fn room_with_a_pillar_has_one_obstacle_where_the_pillar_is() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (w, h, px) = draw(ROOM, 4);
    write_pgm(&dir.path().join("room.pgm"), w, h, &px);
    let body = "image: room.pgm\nresolution: 0.25\norigin: [-5.0, 2.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n";
    let yaml = write_yaml(dir.path(), "room.yaml", body);
    let map = load_ros_map(&yaml, &default_cfg(), None).expect("room loads");
    map.validate().expect("valid");
    assert_eq!(map.obstacles.len(), 1, "one pillar");
    // The pillar covers drawing columns 4..6 and rows 2..4 (top first): 8 x 8 px of 0.25 m,
    // grid rows 16..24 counted from the bottom.
    let (pmin, pmax) = map.obstacles[0].bounds();
    let expect_min = Vec2::new(-5.0 + 16.0 * 0.25, 2.0 + 16.0 * 0.25);
    let expect_max = expect_min + Vec2::splat(2.0);
    assert!(
        (pmin - expect_min).abs().max_element() < 0.13,
        "pillar min {pmin:?}, expected {expect_min:?}"
    );
    assert!(
        (pmax - expect_max).abs().max_element() < 0.13,
        "pillar max {pmax:?}, expected {expect_max:?}"
    );
    assert!(
        !map.is_free(expect_min + Vec2::splat(1.0)),
        "pillar centre is not free"
    );
    let pixel_area = (32.0 * 24.0 - 64.0) * 0.25 * 0.25;
    assert!(
        (map.free_area() - pixel_area).abs() / pixel_area < 0.02,
        "area {}",
        map.free_area()
    );
}

#[test]
fn negate_swaps_black_and_white() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (w, h, px) = draw(ROOM, 4);
    let inverted: Vec<u8> = px.iter().map(|&v| 255 - v).collect();
    write_pgm(&dir.path().join("neg.pgm"), w, h, &inverted);
    let body = yaml_for("neg.pgm", 0.25).replace("negate: 0", "negate: 1");
    let yaml = write_yaml(dir.path(), "neg.yaml", &body);
    let grid = OccupancyGrid::load(&yaml).expect("loads");
    assert_eq!(
        grid.count(Cell::Occupied),
        32 * 16 + 4 * 16,
        "walls and pillar are occupied"
    );
    let map = grid.to_map(&default_cfg(), None).expect("converts");
    assert_eq!(map.obstacles.len(), 1, "the pillar survives negation");
}

fn write_png(path: &Path, w: usize, h: usize, color: png::ColorType, data: &[u8]) {
    let file = std::fs::File::create(path).expect("create png");
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w as u32, h as u32);
    enc.set_color(color);
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc.write_header().expect("png header");
    writer.write_image_data(data).expect("png data");
}

#[test]
fn png_gray_rgb_and_gray_alpha_images_read_like_the_pgm() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (w, h, px) = draw(ROOM, 4);
    write_pgm(&dir.path().join("room.pgm"), w, h, &px);
    let reference = OccupancyGrid::load(write_yaml(
        dir.path(),
        "ref.yaml",
        &yaml_for("room.pgm", 0.25),
    ))
    .expect("pgm loads");
    let rgb: Vec<u8> = px.iter().flat_map(|&v| [v, v, v]).collect();
    let ga: Vec<u8> = px.iter().flat_map(|&v| [v, 255]).collect();
    for (name, color, data) in [
        ("gray.png", png::ColorType::Grayscale, px.clone()),
        ("rgb.png", png::ColorType::Rgb, rgb),
        ("ga.png", png::ColorType::GrayscaleAlpha, ga),
    ] {
        write_png(&dir.path().join(name), w, h, color, &data);
        let yaml = write_yaml(dir.path(), &format!("{name}.yaml"), &yaml_for(name, 0.25));
        let grid = OccupancyGrid::load(&yaml).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(grid.cells(), reference.cells(), "{name} reads like the PGM");
        let map = grid
            .to_map(&default_cfg(), None)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(map.obstacles.len(), 1, "{name}: one pillar");
    }
}

#[test]
fn scale_mode_makes_translucent_pixels_unknown() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (w, h, px) = draw(ROOM, 4);
    // Alpha 0 on the first image row (the top wall): in scale mode those pixels are unknown.
    let ga: Vec<u8> = px
        .iter()
        .enumerate()
        .flat_map(|(i, &v)| [v, if i < w { 0 } else { 255 }])
        .collect();
    write_png(
        &dir.path().join("ga.png"),
        w,
        h,
        png::ColorType::GrayscaleAlpha,
        &ga,
    );
    let body = format!("{}mode: scale\n", yaml_for("ga.png", 0.25));
    let grid = OccupancyGrid::load(write_yaml(dir.path(), "s.yaml", &body)).expect("loads");
    assert_eq!(grid.count(Cell::Unknown), w, "the top row is unknown");
    assert_eq!(
        grid.cell(0, h - 1),
        Some(Cell::Unknown),
        "image row 0 is grid row h - 1"
    );
}

#[test]
fn sixteen_bit_and_ascii_pgm_are_read() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (w, h, px) = draw(ROOM, 2);
    let mut p16 = format!("P5\n{w} {h}\n65535\n").into_bytes();
    for &v in &px {
        p16.extend_from_slice(&(u16::from(v) * 257).to_be_bytes());
    }
    std::fs::write(dir.path().join("r16.pgm"), p16).expect("write");
    let mut p2 = format!("P2\n# ascii\n{w} {h}\n255\n");
    for row in px.chunks(w) {
        let line: Vec<String> = row.iter().map(|v| v.to_string()).collect();
        p2.push_str(&line.join(" "));
        p2.push('\n');
    }
    std::fs::write(dir.path().join("r2.pgm"), p2).expect("write");
    write_pgm(&dir.path().join("r8.pgm"), w, h, &px);
    let load = |img: &str| {
        OccupancyGrid::load(write_yaml(
            dir.path(),
            &format!("{img}.yaml"),
            &yaml_for(img, 0.5),
        ))
        .unwrap_or_else(|e| panic!("{img}: {e}"))
    };
    let reference = load("r8.pgm");
    assert_eq!(load("r16.pgm").cells(), reference.cells(), "16-bit PGM");
    assert_eq!(load("r2.pgm").cells(), reference.cells(), "P2 PGM");
}

#[test]
fn yaw_rotates_the_map_about_the_origin() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (w, h, px) = draw(CORRIDOR, 5);
    write_pgm(&dir.path().join("c.pgm"), w, h, &px);
    let body = yaml_for("c.pgm", 0.1).replace("[0.0, 0.0, 0.0]", "[1.0, 2.0, 1.5707963267948966]");
    let grid = OccupancyGrid::load(write_yaml(dir.path(), "c.yaml", &body)).expect("loads");
    let map = grid.to_map(&default_cfg(), None).expect("converts");
    // Unrotated the corridor spans x 1..10, y 1..2; rotated by +90° about (1, 2): x = 1 - y', y = 2 + x'.
    let (min, max) = map.bounds();
    assert!(
        (min - Vec2::new(-1.0, 3.0)).abs().max_element() < 0.06,
        "min {min:?}"
    );
    assert!(
        (max - Vec2::new(0.0, 12.0)).abs().max_element() < 0.06,
        "max {max:?}"
    );
    let p = Vec2::new(-0.5, 7.0);
    assert!(map.is_free(p), "a point of the rotated corridor is free");
    let (c, r) = grid.cell_at(p).expect("inside the grid");
    assert_eq!(
        grid.cell(c, r),
        Some(Cell::Free),
        "cell_at inverts the rotation"
    );
}

#[test]
fn specks_are_filled_and_unknown_can_count_as_free() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (w, h, mut px) = draw(ROOM, 4);
    // A single occupied pixel in the free space (SLAM noise), and an unknown blob.
    px[6 * w + 6] = 0;
    for r in 20..24 {
        for c in 20..24 {
            px[r * w + c] = 205;
        }
    }
    write_pgm(&dir.path().join("n.pgm"), w, h, &px);
    let yaml = write_yaml(dir.path(), "n.yaml", &yaml_for("n.pgm", 0.25));
    let grid = OccupancyGrid::load(&yaml).expect("loads");
    let strict = RosImportConfig {
        min_obstacle_area_m2: 0.0,
        ..default_cfg()
    };
    let map = grid.to_map(&strict, None).expect("converts");
    assert_eq!(
        map.obstacles.len(),
        3,
        "pillar, speck and unknown blob kept without cleaning"
    );
    let cleaned = grid
        .to_map(
            &RosImportConfig {
                min_obstacle_area_m2: 0.5,
                ..default_cfg()
            },
            None,
        )
        .expect("converts");
    assert_eq!(
        cleaned.obstacles.len(),
        2,
        "the 0.0625 m² speck is filled, the 1 m² blob kept"
    );
    let region = grid
        .free_region(
            &RosImportConfig {
                min_obstacle_area_m2: 0.5,
                ..default_cfg()
            },
            None,
        )
        .expect("region");
    assert_eq!(region.filled_specks(), 1);
    let lax = RosImportConfig {
        unknown_is_free: true,
        min_obstacle_area_m2: 0.5,
        ..default_cfg()
    };
    assert_eq!(
        grid.to_map(&lax, None).expect("converts").obstacles.len(),
        1,
        "unknown as free"
    );
}

#[test]
fn the_hint_picks_the_free_region_and_pockets_are_obstacles() {
    let dir = tempfile::tempdir().expect("tempdir");
    let rows = &[
        "############",
        "#....#.....#",
        "#....#.....#",
        "#....#.....#",
        "############",
    ];
    let (w, h, px) = draw(rows, 4);
    write_pgm(&dir.path().join("two.pgm"), w, h, &px);
    let yaml = write_yaml(dir.path(), "two.yaml", &yaml_for("two.pgm", 0.25));
    let big = load_ros_map(&yaml, &default_cfg(), None).expect("largest region");
    assert!(
        big.is_free(Vec2::new(8.5, 2.5)) && !big.is_free(Vec2::new(2.5, 2.5)),
        "the 5-wide room"
    );
    let small =
        load_ros_map(&yaml, &default_cfg(), Some(Vec2::new(2.5, 2.5))).expect("hinted region");
    assert!(
        small.is_free(Vec2::new(2.5, 2.5)) && !small.is_free(Vec2::new(8.5, 2.5)),
        "the 4-wide room"
    );
}

// ---------------------------------------------------------------------------------------------
// Errors

fn room_dir() -> tempfile::TempDir {
    let dir = tempfile::tempdir().expect("tempdir");
    let (w, h, px) = draw(ROOM, 4);
    write_pgm(&dir.path().join("room.pgm"), w, h, &px);
    dir
}

fn load_err(dir: &Path, body: &str) -> String {
    let yaml = write_yaml(dir, "bad.yaml", body);
    let e = OccupancyGrid::load(&yaml).expect_err("the YAML is invalid");
    let msg = e.to_string();
    assert!(
        msg.contains("bad.yaml") || matches!(e, DecompError::Io { .. }),
        "names the file: {msg}"
    );
    msg
}

#[test]
fn a_missing_image_is_an_io_error_naming_it() {
    let dir = room_dir();
    let yaml = write_yaml(dir.path(), "m.yaml", &yaml_for("nothere.pgm", 0.25));
    let e = OccupancyGrid::load(&yaml).expect_err("image missing");
    assert!(
        matches!(e, DecompError::Io { .. }),
        "an Io error, got {e:?}"
    );
    assert!(
        e.to_string().contains("nothere.pgm"),
        "names the image: {e}"
    );
}

#[test]
fn a_missing_yaml_is_an_io_error() {
    let e = OccupancyGrid::load("/nonexistent/dir/map.yaml").expect_err("no file");
    assert!(matches!(e, DecompError::Io { .. }), "got {e:?}");
}

#[test]
fn an_unknown_yaml_key_is_refused_by_name() {
    let dir = room_dir();
    let msg = load_err(
        dir.path(),
        &format!("{}colour: red\n", yaml_for("room.pgm", 0.25)),
    );
    assert!(msg.contains("colour"), "names the key: {msg}");
    let typo = yaml_for("room.pgm", 0.25).replace("occupied_thresh", "ocupied_thresh");
    let msg = load_err(dir.path(), &typo);
    assert!(
        msg.contains("ocupied_thresh"),
        "names the misspelt key: {msg}"
    );
}

#[test]
fn bad_values_are_refused_naming_the_field() {
    let dir = room_dir();
    let base = yaml_for("room.pgm", 0.25);
    let cases = [
        (
            base.replace("resolution: 0.25", "resolution: -0.25"),
            "resolution",
        ),
        (
            base.replace("resolution: 0.25", "resolution: .nan"),
            "resolution",
        ),
        (
            base.replace("occupied_thresh: 0.65", "occupied_thresh: 1.5"),
            "occupied_thresh",
        ),
        (
            base.replace("free_thresh: 0.196", "free_thresh: -0.1"),
            "free_thresh",
        ),
        (
            base.replace("free_thresh: 0.196", "free_thresh: 0.65"),
            "free_thresh",
        ),
        (
            base.replace("free_thresh: 0.196", "free_thresh: 0.7"),
            "free_thresh",
        ),
        (base.replace("[0.0, 0.0, 0.0]", "[0.0, 0.0]"), "origin"),
        (
            base.replace("[0.0, 0.0, 0.0]", "[0.0, .inf, 0.0]"),
            "origin",
        ),
        (base.replace("negate: 0", "negate: 2"), "negate"),
        (format!("{base}mode: fancy\n"), "mode"),
    ];
    for (body, field) in cases {
        let msg = load_err(dir.path(), &body);
        assert!(
            msg.contains(&format!(": {field}: ")),
            "expected field {field} in: {msg}"
        );
    }
}

#[test]
fn a_corrupt_image_is_an_error_not_a_panic() {
    let dir = room_dir();
    std::fs::write(dir.path().join("junk.pgm"), b"P5\n10 10\n255\nabc").expect("write");
    std::fs::write(dir.path().join("junk.png"), b"\x89PNG\r\n\x1a\nnot really").expect("write");
    std::fs::write(dir.path().join("junk.txt"), b"hello").expect("write");
    for img in ["junk.pgm", "junk.png", "junk.txt"] {
        let yaml = write_yaml(dir.path(), "j.yaml", &yaml_for(img, 0.25));
        let e = OccupancyGrid::load(&yaml).expect_err("corrupt image");
        assert!(
            e.to_string().contains(img) && e.to_string().contains("image"),
            "{img}: {e}"
        );
    }
}

#[test]
fn a_start_outside_the_free_space_is_refused() {
    let dir = room_dir();
    let yaml = write_yaml(dir.path(), "room.yaml", &yaml_for("room.pgm", 0.25));
    let grid = OccupancyGrid::load(&yaml).expect("loads");
    let cfg = default_cfg();
    let free = Vec2::new(1.5, 1.5);
    for (start, why) in [
        (Vec2::new(5.0, 5.0), "occupied"), // the pillar
        (Vec2::new(0.1, 0.1), "occupied"), // the wall
        (Vec2::new(-3.0, 1.0), "outside"),
    ] {
        let e = check_task(&grid, &cfg, start, free).expect_err("start not free");
        let msg = e.to_string();
        assert!(
            msg.contains("room.yaml: start:") && msg.contains(why),
            "{start:?}: {msg}"
        );
        let e = load_ros_map(&yaml, &cfg, Some(start)).expect_err("hint not free");
        assert!(e.to_string().contains("start"), "{e}");
    }
    let e = check_task(&grid, &cfg, free, Vec2::new(5.0, 5.0)).expect_err("goal in the pillar");
    assert!(e.to_string().contains("room.yaml: goal:"), "{e}");
    check_task(&grid, &cfg, free, Vec2::new(4.5, 1.5)).expect("both free, same room");
}

#[test]
fn a_start_and_goal_in_different_regions_are_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    let rows = &["#########", "#...#...#", "#...#...#", "#########"];
    let (w, h, px) = draw(rows, 4);
    write_pgm(&dir.path().join("two.pgm"), w, h, &px);
    let yaml = write_yaml(dir.path(), "two.yaml", &yaml_for("two.pgm", 0.25));
    let grid = OccupancyGrid::load(&yaml).expect("loads");
    let e = check_task(
        &grid,
        &default_cfg(),
        Vec2::new(2.0, 2.0),
        Vec2::new(6.5, 2.0),
    )
    .expect_err("two rooms");
    let msg = e.to_string();
    assert!(
        msg.contains("goal") && msg.contains("different free region"),
        "{msg}"
    );
}

#[test]
fn a_yaml_task_in_a_wall_is_refused_naming_the_field() {
    let dir = room_dir();
    let body = format!(
        "{}tsd:\n  name: room\n  task:\n    box_start: [1.5, 1.5]\n    goal: [5.0, 5.0]\n",
        yaml_for("room.pgm", 0.25)
    );
    let yaml = write_yaml(dir.path(), "t.yaml", &body);
    let e = load_ros_map(&yaml, &default_cfg(), None).expect_err("goal in the pillar");
    assert!(e.to_string().contains("t.yaml: tsd.task.goal:"), "{e}");
}

#[test]
fn bad_import_options_are_refused() {
    let dir = room_dir();
    let yaml = write_yaml(dir.path(), "room.yaml", &yaml_for("room.pgm", 0.25));
    let cfg = RosImportConfig {
        min_obstacle_area_m2: f32::NAN,
        ..default_cfg()
    };
    let e = load_ros_map(&yaml, &cfg, None).expect_err("NaN option");
    assert!(e.to_string().contains("min_obstacle_area_m2"), "{e}");
    let tiny = RosImportConfig {
        min_free_area_m2: 1000.0,
        ..default_cfg()
    };
    let e = load_ros_map(&yaml, &tiny, None).expect_err("region below the minimum");
    assert!(e.to_string().contains("min_free_area_m2"), "{e}");
}

#[test]
fn a_plan_across_the_turtlebot3_arena_exists_and_stays_in_free_space() {
    use tsd_decomp::decompose::{decompose, DecompConfig};
    let map =
        load_ros_map(&existing(BUNDLED_TB3), &default_cfg(), None).expect("bundled map loads");
    let task = map.task.expect("the bundled map has a task");
    // The arena's passages (0.75 m between pillars) are narrower than twice the default
    // clearance (0.38 m), and the midpoint search adds a two-cell (0.1 m) safety margin to the
    // clearance: 0.25 m passes, 0.28 m does not.
    let cfg = DecompConfig {
        clearance_m: 0.25,
        ..DecompConfig::new(6.0, 2.0)
    };
    let plan = decompose(&map, task.box_start, task.goal, &cfg).expect("a plan across the arena");
    let straight = (task.goal - task.box_start).length();
    assert!(
        plan.path_length_m >= straight - 1e-3 && plan.path_length_m < 2.0 * straight,
        "path length {} m for a straight distance of {straight} m",
        plan.path_length_m
    );
    assert!(!plan.subgoals.is_empty(), "at least the goal is a sub-goal");
    for p in plan
        .midpoint_points()
        .into_iter()
        .chain(plan.subgoal_points())
    {
        assert!(map.is_free(p), "plan point {p:?} is not in the free space");
        let d = map.distance_to_walls(p);
        assert!(
            d >= cfg.clearance_m - 0.05,
            "plan point {p:?} is {d} m from a wall, the clearance is {} m",
            cfg.clearance_m
        );
    }
}

#[test]
fn random_noisy_grids_always_convert_to_valid_maps() {
    // Salt-and-pepper grids are the worst case for contours: diagonal pinches, one-cell
    // corridors, specks next to walls. Every one must give a valid map, never an error.
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    for trial in 0..60 {
        let (w, h) = (20 + trial % 7 * 5, 18 + trial % 5 * 6);
        let density = [10u64, 25, 35, 45][trial % 4];
        let cells: Vec<Cell> = (0..w * h)
            .map(|_| match next() % 100 {
                x if x < density => Cell::Occupied,
                x if x < density + 5 => Cell::Unknown,
                _ => Cell::Free,
            })
            .collect();
        let yaw = (trial % 3) as f32 * 0.4;
        let grid = OccupancyGrid::from_cells(w, h, 0.1, Vec2::new(-1.0, 2.0), yaw, cells, "random")
            .expect("valid grid");
        for cfg in [
            RosImportConfig {
                min_free_area_m2: 0.0,
                min_obstacle_area_m2: 0.0,
                ..default_cfg()
            },
            RosImportConfig {
                min_free_area_m2: 0.0,
                min_obstacle_area_m2: 0.05,
                ..default_cfg()
            },
            RosImportConfig {
                min_free_area_m2: 0.0,
                simplify_tolerance_m: Some(0.3),
                unknown_is_free: true,
                ..default_cfg()
            },
        ] {
            let region = grid.free_region(&cfg, None).expect("a region");
            let map = grid
                .to_map(&cfg, None)
                .unwrap_or_else(|e| panic!("trial {trial} ({w} x {h}, {density} %), {cfg:?}: {e}"));
            map.validate().expect("valid map");
            if cfg.simplify_tolerance_m.is_some() {
                // A 3-cell tolerance may reshape a region this ragged by much: validity only.
                continue;
            }
            let pixel = region.area_m2() as f32;
            assert!(
                (map.free_area() - pixel).abs() <= 0.5 * pixel + 0.05,
                "trial {trial}: free area {} far from the pixel area {pixel}",
                map.free_area()
            );
        }
    }
}

#[test]
fn integer_origin_boolean_negate_and_an_absolute_image_path_are_accepted() {
    let dir = room_dir();
    let image = dir.path().join("room.pgm");
    let body = format!(
        "image: {}\nresolution: 1\norigin: [-5, 2, 0]\nnegate: false\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
        image.display()
    );
    let grid = OccupancyGrid::load(write_yaml(dir.path(), "int.yaml", &body)).expect("loads");
    assert_eq!(grid.origin(), Vec2::new(-5.0, 2.0));
    assert_eq!(grid.resolution_m(), 1.0);
    assert_eq!(grid.image_path(), Some(image.as_path()));
}

#[test]
fn malformed_yaml_documents_are_refused_not_half_read() {
    let dir = room_dir();
    let base = yaml_for("room.pgm", 0.25);
    for (body, words) in [
        (String::new(), "missing field `image`"),
        ("- a\n- b\n".to_string(), "invalid type: sequence"),
        (
            format!("{base}image: other.pgm\n"),
            "duplicate field `image`",
        ),
        ("a: &a [*a]\n".to_string(), "unknown field `a`"),
        (
            format!("{base}tsd:\n  task: {{box_start: [1.0, 1.0, 9.0], goal: [2.0, 2.0]}}\n"),
            "invalid length 3",
        ),
        (base.replace("0.25", "\"0.25\""), "invalid type: string"),
        ("image: [\n".to_string(), "bad.yaml"),
    ] {
        let msg = load_err(dir.path(), &body);
        assert!(msg.contains(words), "{body:?}: expected {words:?} in {msg}");
    }
}
