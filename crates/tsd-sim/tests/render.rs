//! Pictures: the SVG and raster renderings of maps, plans, runs and live states.

use std::path::PathBuf;

use tsd_decomp::{Map, Plan, SubTaskSpace};
use tsd_sim::render::{
    BodySizes, LiveState, Pose, RenderError, RgbImage, Scene, Trajectory, BOX_RGB, FAILURE_RGB,
    FREE_RGB, MAX_SIDE_PX, ROBOT_RGB, SUBGOAL_RGB, SUCCESS_RGB, WALL_RGB,
};
use tsd_sim::Vec2;

/// A fresh, empty folder under the system's temporary folder.
fn temp_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tsd-render-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("the temporary folder can be created");
    dir
}

/// The pixel of world point `p` in an image rendered from `scene`.
fn pixel_at(scene: &Scene, img: &RgbImage, p: Vec2) -> [u8; 3] {
    let (min, max) = scene.view_bounds();
    let scale = img.width as f32 / (max.x - min.x);
    let x = ((p.x - min.x) * scale).floor() as u32;
    let y = ((max.y - p.y) * scale).floor() as u32;
    img.pixel(x, y)
        .unwrap_or_else(|| panic!("world point {p:?} maps outside the image ({x}, {y})"))
}

/// Parse the `viewBox` attribute of the root element.
fn view_box(svg: &str) -> [f32; 4] {
    let start = svg.find("viewBox=\"").expect("the svg has a viewBox") + 9;
    let end = start + svg[start..].find('"').expect("the viewBox is closed");
    let v: Vec<f32> = svg[start..end]
        .split_whitespace()
        .map(|s| s.parse().expect("viewBox numbers parse"))
        .collect();
    assert_eq!(v.len(), 4, "viewBox has 4 numbers: {}", &svg[start..end]);
    [v[0], v[1], v[2], v[3]]
}

/// A hand-made plan in a 12 m × 4 m room: two 4 m sub-task spaces, the second one rotated.
fn room_and_plan() -> (Map, Plan) {
    let map = Map::from_toml_str(
        r#"
name = "room"
boundary = [[0.0, 0.0], [12.0, 0.0], [12.0, 4.0], [0.0, 4.0]]
[[obstacles]]
name = "pillar"
points = [[5.0, 3.0], [7.0, 3.0], [7.0, 3.8], [5.0, 3.8]]
"#,
        "<test>",
    )
    .expect("the test room is a valid map");
    let rotated = |c: [f32; 2], yaw: f32, side: f32| -> Vec<[f32; 2]> {
        let (s, co) = yaw.sin_cos();
        [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
            .iter()
            .map(|(a, b)| {
                let (x, y) = (a * side / 2.0, b * side / 2.0);
                [c[0] + co * x - s * y, c[1] + s * x + co * y]
            })
            .collect()
    };
    let sts = |c: [f32; 2], yaw: f32, mids: [usize; 2], goals: [usize; 2]| SubTaskSpace {
        center: c,
        yaw_rad: yaw,
        side_m: 4.0,
        square: rotated(c, yaw, 4.0),
        polygons: vec![rotated(c, yaw, 3.6)],
        // A hole in the first piece (as an obstacle inside the square would make), clockwise.
        holes: if yaw == 0.0 {
            vec![vec![[1.5, 0.5], [1.5, 1.0], [2.0, 1.0], [2.0, 0.5]]]
        } else {
            vec![]
        },
        midpoint_range: mids,
        subgoal_range: goals,
    };
    let plan = Plan {
        map: "room".into(),
        sle_size_m: 4.0,
        max_subgoal_distance_m: 2.0,
        clearance_m: 0.38,
        start: [1.0, 1.5],
        goal: [11.0, 1.5],
        midpoints: vec![[1.0, 1.5], [4.0, 1.5], [7.0, 1.5], [11.0, 1.5]],
        midpoint_clearance_m: vec![1.0, 1.5, 1.5, 1.0],
        subtask_spaces: vec![
            sts([3.0, 2.0], 0.0, [0, 1], [0, 1]),
            sts([8.5, 2.0], 0.3, [1, 3], [2, 3]),
        ],
        subgoals: vec![[3.0, 1.5], [5.0, 1.5], [7.0, 1.5], [11.0, 1.5]],
        subgoal_roles: Vec::new(),
        passages: Vec::new(),
        path_length_m: 10.0,
        planned_for: None,
    };
    (map, plan)
}

#[test]
fn svg_of_a_square_map_has_an_svg_root_the_boundary_polygon_and_a_fitted_view_box() {
    let map = Map::square(6.0);
    let svg = Scene::new(&map).to_svg();
    assert!(
        svg.starts_with("<svg "),
        "the document starts with an <svg root: {}",
        &svg[..60]
    );
    assert!(
        svg.contains(r#"xmlns="http://www.w3.org/2000/svg""#),
        "the svg namespace is set"
    );
    assert!(svg.trim_end().ends_with("</svg>"), "the root is closed");
    assert!(
        svg.contains(r#"class="boundary" points="0,0 6,0 6,-6 0,-6""#),
        "the boundary is drawn as a polygon in metres with y negated:\n{svg}"
    );
    let [x, y, w, h] = view_box(&svg);
    // The viewBox covers the map (x from 0 to 6, SVG y from -6 to 0) with a small margin and a
    // title band above (more negative y), and no more.
    assert!(
        x < 0.0 && x > -0.6,
        "left margin is small and positive: x = {x}"
    );
    assert!(
        x + w > 6.0 && x + w < 6.6,
        "right edge just past the map: {}",
        x + w
    );
    assert!(
        y < -6.0 && y > -8.0,
        "top edge above the map, title band included: y = {y}"
    );
    assert!(
        y + h > 0.0 && y + h < 0.6,
        "bottom edge just below the map: {}",
        y + h
    );
    assert!(
        svg.contains("<title>sle6</title>"),
        "the title names the map"
    );
    assert!(svg.contains("<text "), "a title/legend line is written");
}

#[test]
fn svg_draws_obstacles_dark_and_the_free_space_white() {
    let (map, _) = room_and_plan();
    let svg = Scene::new(&map).to_svg();
    let wall = format!("#{:02x}{:02x}{:02x}", WALL_RGB[0], WALL_RGB[1], WALL_RGB[2]);
    let obstacle_line = svg
        .lines()
        .find(|l| l.contains(r#"class="obstacle""#))
        .expect("the obstacle is drawn");
    assert!(
        obstacle_line.contains(&wall),
        "the obstacle is wall-coloured: {obstacle_line}"
    );
    let boundary_line = svg
        .lines()
        .find(|l| l.contains(r#"class="boundary""#))
        .expect("the boundary is drawn");
    assert!(
        boundary_line.contains("#ffffff"),
        "the free space is white: {boundary_line}"
    );
}

#[test]
fn rgb_image_has_the_requested_width_and_the_height_of_the_map_aspect_ratio() {
    let (map, _) = room_and_plan();
    let scene = Scene::new(&map);
    let img = scene.to_rgb(600);
    let (min, max) = scene.view_bounds();
    let expected_h = (600.0 * (max.y - min.y) / (max.x - min.x)).round() as u32;
    assert_eq!(img.width, 600, "the width is the one asked for");
    assert_eq!(
        img.height, expected_h,
        "the height follows the aspect ratio"
    );
    assert_eq!(
        img.data.len(),
        (img.width * img.height * 3) as usize,
        "the buffer is height x width x 3 bytes"
    );
    let square = Map::square(6.0);
    let img = Scene::new(&square).to_rgb(400);
    assert_eq!(
        (img.width, img.height),
        (400, 400),
        "a square map gives a square image"
    );
}

#[test]
fn rgb_pixels_are_white_in_free_space_dark_in_walls_and_box_and_robot_coloured_on_them() {
    let map = Map::square(6.0);
    let beams: Vec<Vec2> = (0..24)
        .map(|i| {
            let a = i as f32 * std::f32::consts::TAU / 24.0;
            Vec2::new(4.5, 1.5) + Vec2::new(a.cos(), a.sin()) * 1.0
        })
        .collect();
    let state = LiveState {
        robot: Pose::new(Vec2::new(4.5, 1.5), 0.0),
        box_pose: Pose::new(Vec2::new(2.0, 4.0), 0.5),
        goal: Some(Vec2::new(5.0, 5.0)),
        lidar_endpoints: &beams,
        box_trail: &[],
    };
    let scene = Scene::new(&map).with_state(state);
    let img = scene.to_rgb(400);
    assert_eq!(
        pixel_at(&scene, &img, Vec2::new(1.0, 1.0)),
        FREE_RGB,
        "free space away from everything is white"
    );
    assert_eq!(
        pixel_at(&scene, &img, Vec2::new(-0.1, 3.0)),
        WALL_RGB,
        "outside the boundary is wall-coloured"
    );
    assert_eq!(
        pixel_at(&scene, &img, Vec2::new(2.0, 4.0)),
        BOX_RGB,
        "the box's centre"
    );
    // A corner region of the rotated box: 0.15 m along its local diagonal.
    let (s, c) = 0.5f32.sin_cos();
    let inside = Vec2::new(2.0, 4.0) + (Vec2::new(c, s) + Vec2::new(-s, c)) * 0.1;
    assert_eq!(
        pixel_at(&scene, &img, inside),
        BOX_RGB,
        "inside the rotated box"
    );
    // Beside the robot's centre, off its heading tick (which points along +x).
    assert_eq!(
        pixel_at(&scene, &img, Vec2::new(4.5, 1.45)),
        ROBOT_RGB,
        "the robot's disc"
    );
    let tick = pixel_at(&scene, &img, Vec2::new(4.5 + 0.07, 1.5));
    assert!(
        tick.iter().all(|&v| v > 150),
        "the heading tick is light on the robot: {tick:?}"
    );
    let beam = pixel_at(&scene, &img, Vec2::new(4.5 - 0.6, 1.5));
    assert_ne!(beam, FREE_RGB, "a lidar beam crosses free space");
}

#[test]
fn png_written_to_a_temp_dir_decodes_back_with_the_right_size() {
    let dir = temp_dir("png");
    let (map, plan) = room_and_plan();
    let scene = Scene::new(&map).with_plan(&plan);
    let path = dir.join("room.png");
    scene.save_png(&path, 480).expect("the png is written");
    let (w, h) = scene.raster_size(480);
    let file = std::fs::File::open(&path).expect("the png exists");
    let decoder = png::Decoder::new(std::io::BufReader::new(file));
    let mut reader = decoder.read_info().expect("the png header decodes");
    let mut buf = vec![0; reader.output_buffer_size().expect("the png has a size")];
    let info = reader.next_frame(&mut buf).expect("the png pixels decode");
    assert_eq!(
        (info.width, info.height),
        (w, h),
        "the png has the raster size"
    );
    assert_eq!(w, 480, "the png is as wide as asked");
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .expect("the folder lists")
        .map(|e| e.expect("an entry").file_name())
        .filter(|n| n != "room.png")
        .collect();
    assert!(
        leftovers.is_empty(),
        "no temporary file is left: {leftovers:?}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn svg_is_saved_atomically_and_rewritten_in_place() {
    let dir = temp_dir("svg");
    let map = Map::square(8.0);
    let path = dir.join("sle.svg");
    Scene::new(&map)
        .save_svg(&path)
        .expect("the svg is written");
    Scene::new(&map)
        .with_title("second")
        .save_svg(&path)
        .expect("the svg is rewritten");
    let text = std::fs::read_to_string(&path).expect("the svg reads back");
    assert!(
        text.contains("<title>second</title>"),
        "the file holds the second write"
    );
    let n = std::fs::read_dir(&dir).expect("the folder lists").count();
    assert_eq!(n, 1, "only the svg itself is in the folder");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn saving_into_a_missing_folder_is_an_error_that_names_the_path() {
    let map = Map::square(6.0);
    let path = std::env::temp_dir()
        .join(format!("tsd-render-missing-{}", std::process::id()))
        .join("nope")
        .join("x.png");
    let err = Scene::new(&map)
        .save_png(&path, 100)
        .expect_err("a missing folder cannot be written into");
    assert!(
        matches!(err, RenderError::Io { .. }),
        "an io error: {err:?}"
    );
    let msg = err.to_string();
    assert!(msg.contains("x.png"), "the message names the file: {msg}");
    let err = Scene::new(&map)
        .save_svg("")
        .expect_err("an empty path is refused");
    assert!(
        matches!(err, RenderError::BadPath { .. }),
        "a bad path: {err:?}"
    );
}

#[test]
fn an_empty_trajectory_list_and_empty_trajectories_are_fine() {
    let map = Map::square(6.0);
    let svg = Scene::new(&map).with_trajectories(&[]).to_svg();
    assert!(
        !svg.contains(r#"id="trajectories""#),
        "no trajectory group without runs"
    );
    let runs = vec![
        Trajectory::default(),
        Trajectory {
            points: vec![Vec2::new(3.0, 3.0)],
            success: false,
        },
    ];
    let scene = Scene::new(&map).with_trajectories(&runs);
    let svg = scene.to_svg();
    assert!(svg.contains("2 runs"), "the legend counts the runs: {svg}");
    let img = scene.to_rgb(200);
    assert_eq!(img.width, 200, "an image is still produced");
}

#[test]
fn trajectories_are_drawn_green_for_successes_and_red_for_failures() {
    let map = Map::square(6.0);
    let runs = vec![
        Trajectory {
            points: (0..=40)
                .map(|i| Vec2::new(1.0 + i as f32 * 0.1, 1.0))
                .collect(),
            success: true,
        },
        Trajectory {
            points: (0..=40)
                .map(|i| Vec2::new(1.0 + i as f32 * 0.1, 5.0))
                .collect(),
            success: false,
        },
    ];
    let scene = Scene::new(&map).with_trajectories(&runs);
    let img = scene.to_rgb(600);
    let g = pixel_at(&scene, &img, Vec2::new(3.0, 1.0));
    let r = pixel_at(&scene, &img, Vec2::new(3.0, 5.0));
    assert!(
        g[1] > g[0] && g[1] > g[2] && g != FREE_RGB,
        "a success is green-ish: {g:?} (success colour {SUCCESS_RGB:?})"
    );
    assert!(
        r[0] > r[1] && r[0] > r[2] && r != FREE_RGB,
        "a failure is red-ish: {r:?} (failure colour {FAILURE_RGB:?})"
    );
    let svg = scene.to_svg();
    assert!(
        svg.contains(r#"class="success""#) && svg.contains(r#"class="failure""#),
        "both kinds appear in the svg"
    );
}

#[test]
fn many_overlapping_runs_read_as_a_density() {
    let map = Map::square(6.0);
    let line = |y: f32, success| Trajectory {
        points: vec![Vec2::new(1.0, y), Vec2::new(5.0, y)],
        success,
    };
    // 200 runs: 174 elsewhere, 20 along one line, 5 along another, 1 alone; busier is darker.
    let mut runs: Vec<_> = (0..174).map(|_| line(1.0, true)).collect();
    runs.extend((0..20).map(|_| line(2.0, true)));
    runs.extend((0..5).map(|_| line(4.0, true)));
    runs.push(line(5.0, true));
    let scene = Scene::new(&map).with_trajectories(&runs);
    let img = scene.to_rgb(400);
    let busy = pixel_at(&scene, &img, Vec2::new(3.0, 2.0));
    let quiet = pixel_at(&scene, &img, Vec2::new(3.0, 4.0));
    let single = pixel_at(&scene, &img, Vec2::new(3.0, 5.0));
    let lum = |p: [u8; 3]| p.iter().map(|&v| v as u32).sum::<u32>();
    assert!(
        lum(busy) < lum(quiet) && lum(quiet) < lum(single),
        "more runs make a darker line: 20 runs {busy:?}, 5 runs {quiet:?}, 1 run {single:?}"
    );
    assert_ne!(single, FREE_RGB, "a single run among 200 is still visible");
}

#[test]
fn a_plan_is_drawn_with_its_squares_midpoints_and_numbered_subgoals() {
    let (map, plan) = room_and_plan();
    let scene = Scene::new(&map).with_plan(&plan);
    let svg = scene.to_svg();
    assert_eq!(
        svg.matches(r#"class="subtask-square""#).count(),
        2,
        "one square per sub-task space"
    );
    assert_eq!(
        svg.matches(r#"class="subgoal""#).count(),
        plan.subgoals.len(),
        "one dot per sub-goal"
    );
    for (i, g) in plan.subgoals.iter().enumerate() {
        assert!(
            svg.contains(&format!(r#"cx="{}" cy="{}""#, g[0], -g[1])),
            "sub-goal {i} at {g:?} is drawn"
        );
        assert!(
            svg.contains(&format!(">{}</text>", i + 1)),
            "sub-goal {i} is numbered {}",
            i + 1
        );
    }
    assert!(
        svg.contains(r#"class="midpoints""#),
        "the midpoint chain is drawn"
    );
    assert!(svg.contains(r#"class="goal""#), "the goal is drawn");
    assert!(
        svg.contains("2 sub-task spaces, 4 sub-goals"),
        "the legend sums up the plan"
    );
    let img = scene.to_rgb(800);
    assert_eq!(
        pixel_at(&scene, &img, Vec2::new(5.0, 1.5)),
        SUBGOAL_RGB,
        "a sub-goal dot is sub-goal coloured in the raster"
    );
    let tinted = pixel_at(&scene, &img, Vec2::new(2.0, 3.0));
    assert!(
        tinted != FREE_RGB && tinted.iter().all(|&v| v > 180),
        "the sub-task space polygon is lightly filled: {tinted:?}"
    );
    assert_eq!(
        pixel_at(&scene, &img, Vec2::new(1.75, 0.75)),
        FREE_RGB,
        "a hole of the sub-task space is not filled"
    );
}

#[test]
fn a_view_crops_the_picture_to_a_world_rectangle() {
    let (map, _) = room_and_plan();
    let scene = Scene::new(&map).with_view(Vec2::new(2.0, 0.0), Vec2::new(6.0, 2.0));
    assert_eq!(
        scene.raster_size(400),
        (400, 200),
        "the raster follows the view's aspect ratio"
    );
    let [x, _, w, _] = view_box(&scene.to_svg());
    assert_eq!((x, w), (2.0, 4.0), "the svg viewBox is the view");
}

#[test]
fn odd_sizes_and_non_finite_inputs_do_not_panic() {
    let map = Map::square(6.0);
    let nan = Vec2::new(f32::NAN, 1.0);
    let beams = [nan, Vec2::new(1.0, 1.0)];
    let runs = [Trajectory {
        points: vec![Vec2::new(1.0, 1.0), nan, Vec2::new(2.0, 2.0)],
        success: true,
    }];
    let state = LiveState {
        robot: Pose::new(nan, f32::NAN),
        box_pose: Pose::new(Vec2::new(f32::INFINITY, 0.0), 0.0),
        goal: Some(nan),
        lidar_endpoints: &beams,
        box_trail: &beams,
    };
    let scene = Scene::new(&map).with_trajectories(&runs).with_state(state);
    let svg = scene.to_svg();
    assert!(
        !svg.contains("NaN") && !svg.contains("inf"),
        "no non-finite number in the svg"
    );
    let img = scene.to_rgb(0);
    assert_eq!(
        (img.width, img.height),
        (1, 1),
        "width 0 is raised to one pixel"
    );
    let (w, h) = Scene::new(&map).raster_size(u32::MAX);
    assert!(
        w <= MAX_SIDE_PX && h <= MAX_SIDE_PX,
        "huge widths are capped: {w}x{h}"
    );
    let corridor = Map::from_toml_str(
        "name = \"tall\"\nboundary = [[0.0, 0.0], [1.0, 0.0], [1.0, 40.0], [0.0, 40.0]]\n",
        "<test>",
    )
    .expect("a tall map is valid");
    let (w, h) = Scene::new(&corridor).raster_size(4000);
    assert!(
        h <= MAX_SIDE_PX && w < 4000,
        "a tall map keeps its ratio under the cap: {w}x{h}"
    );
    let broken = Map {
        boundary: tsd_decomp::Polygon::new(vec![]),
        ..Map::square(1.0)
    };
    let img = Scene::new(&broken).to_rgb(50);
    assert_eq!(img.width, 50, "an invalid map still renders something");
}

#[test]
fn every_bundled_map_renders_to_svg_and_png() {
    // Set TSD_RENDER_OUT to a folder to keep the pictures for a look.
    let keep = std::env::var_os("TSD_RENDER_OUT").map(PathBuf::from);
    let dir = keep.clone().unwrap_or_else(|| temp_dir("bundled"));
    for name in Map::bundled_names() {
        let map = Map::bundled(name).unwrap_or_else(|e| panic!("bundled map {name}: {e}"));
        let scene = Scene::new(&map);
        let svg = scene.to_svg();
        assert!(
            svg.contains(r#"class="boundary""#),
            "{name}: the boundary is drawn"
        );
        assert_eq!(
            svg.matches(r#"class="obstacle""#).count(),
            map.obstacles.len(),
            "{name}: every obstacle is drawn"
        );
        scene
            .save_png(dir.join(format!("render_{name}.png")), 1000)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        scene
            .save_svg(dir.join(format!("render_{name}.svg")))
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        if let Some(t) = map.task {
            let img = scene.to_rgb(1000);
            let p = pixel_at(&scene, &img, t.box_start + Vec2::new(0.0, 0.3));
            assert_ne!(
                p, WALL_RGB,
                "{name}: the start lies in the drawn free space"
            );
        }
    }
    if keep.is_none() {
        std::fs::remove_dir_all(&dir).ok();
    }
}

#[test]
fn body_sizes_come_from_the_environment_config() {
    let map = Map::square(6.0);
    let state = LiveState {
        robot: Pose::new(Vec2::new(4.5, 1.5), 0.0),
        box_pose: Pose::new(Vec2::new(2.0, 3.0), 0.0),
        goal: None,
        lidar_endpoints: &[],
        box_trail: &[],
    };
    let mut config = tsd_sim::EnvConfig::default();
    config.physics.object = tsd_decomp::ObjectSpec::square(1.2);
    config.physics.robot_footprint = tsd_decomp::Footprint::Disc { radius_m: 0.4 };
    let default = Scene::new(&map).with_state(state);
    let big = Scene::new(&map)
        .with_state(state)
        .with_bodies(BodySizes::from_config(&config));
    let (img_default, img_big) = (default.to_rgb(600), big.to_rgb(600));
    // 0.45 m from the box's centre: outside the default 0.4 m box, inside a 1.2 m one.
    let beside_box = Vec2::new(2.45, 3.0);
    assert_eq!(pixel_at(&default, &img_default, beside_box), FREE_RGB);
    assert_eq!(
        pixel_at(&big, &img_big, beside_box),
        BOX_RGB,
        "the box is drawn at the config's side"
    );
    // 0.3 m below the robot's centre: outside a 0.105 m disc, inside a 0.4 m one.
    let below_robot = Vec2::new(4.5, 1.2);
    assert_eq!(pixel_at(&default, &img_default, below_robot), FREE_RGB);
    assert_eq!(
        pixel_at(&big, &img_big, below_robot),
        ROBOT_RGB,
        "the robot is drawn at the config's radius"
    );
}
