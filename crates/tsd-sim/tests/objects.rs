//! The world, the lidar, the placements, the observation and the pictures for every object
//! shape and robot footprint (issue 24): each checked against the shapes' own geometry.

use parry2d::query::{distance, intersection_test};
use parry2d::shape::{Ball, Cuboid, Shape as ParryShape};
use rapier2d::math::Pose as Iso;
use tsd_decomp::{Footprint, Map, ObjectSpec, Shape};
use tsd_sim::obs::{observation_elements, OBJECT_DESCRIPTOR_LEN};
use tsd_sim::render::{BodySizes, LiveState, Pose, RgbImage, Scene, BOX_RGB, FREE_RGB, ROBOT_RGB};
use tsd_sim::{EnvConfig, Lidar, Pair, PhysicsConfig, PushEnv, SleRegime, Vec2, World};

const OBJECTS: [&str; 6] = [
    "box:0.3",
    "box:0.4",
    "box:0.55",
    "rect:0.6x0.3",
    "cylinder:0.4",
    "box:0.5,mass=2.0",
];
const ROBOTS: [&str; 3] = ["paper", "tb3_burger", "tb3_waffle_pi"];

fn physics_with(object: &str) -> PhysicsConfig {
    PhysicsConfig {
        object: ObjectSpec::parse(object).expect("a valid object"),
        ..PhysicsConfig::default()
    }
}

fn pair_config(object: &str, robot: &str) -> EnvConfig {
    let pair = Pair::resolve(Some(object), Some(robot), None).expect("a valid pair");
    let mut cfg = EnvConfig::default();
    pair.apply_env(&mut cfg);
    cfg
}

/// The range of beam `i` of a 360-beam scan from (1, 3), heading +x, with the object at
/// (3, 3) and `yaw`, in an empty 6 m square.
fn scan_object(object: &str, yaw: f32) -> Vec<f32> {
    let map = Map::square(6.0);
    let mut w = World::new(&map, &physics_with(object), 0.2, 1).unwrap();
    w.set_box_pose(Vec2::new(3.0, 3.0), yaw);
    let mut lidar = Lidar::new(360, 0.12, 3.5, 0.0).unwrap();
    let mut out = vec![0.0; 360];
    lidar.scan_from(&w, Vec2::new(1.0, 3.0), 0.0, &mut out);
    out
}

fn close(got: f32, want: f32, what: &str) {
    assert!((got - want).abs() < 1e-4, "{what}: got {got}, want {want}");
}

#[test]
fn the_lidar_sees_a_square_box_at_its_real_yaw() {
    let flat = scan_object("box:0.4", 0.0);
    close(flat[0], 2.0 - 0.2, "square face on");
    // Beam 3°: still on the near face x = 2.8.
    close(flat[3], 1.8 / 3f32.to_radians().cos(), "square face, 3 deg");
    let turned = scan_object("box:0.4", std::f32::consts::FRAC_PI_4);
    close(turned[0], 2.0 - 0.2 * 2f32.sqrt(), "square corner on");
}

#[test]
fn the_lidar_sees_a_rectangle_by_its_length_and_width() {
    let along = scan_object("rect:0.6x0.3", 0.0);
    close(along[0], 2.0 - 0.3, "rect end on");
    close(along[4], 1.7 / 4f32.to_radians().cos(), "rect end, 4 deg");
    // Beam 6°: passes the end face (tan 6° · 1.7 > 0.15) and misses the rectangle.
    close(along[6], 3.5, "beside the rect");
    let across = scan_object("rect:0.6x0.3", std::f32::consts::FRAC_PI_2);
    close(across[0], 2.0 - 0.15, "rect side on");
    // Beam 8°: within the long side's half length 0.3 at x ≈ 2.85.
    close(
        across[8],
        1.85 / 8f32.to_radians().cos(),
        "rect side, 8 deg",
    );
}

#[test]
fn the_lidar_sees_a_cylinder_as_a_circle() {
    for yaw in [0.0, 0.7, 2.0] {
        let scan = scan_object("cylinder:0.4", yaw);
        let (d, r) = (2.0f32, 0.2f32);
        for beam in [0usize, 3, 5] {
            let t = (beam as f32).to_radians();
            // A ray from the origin at angle t meets the circle of radius r at distance d.
            let want = d * t.cos() - (r * r - (d * t.sin()).powi(2)).sqrt();
            close(
                scan[beam],
                want,
                &format!("cylinder beam {beam} at yaw {yaw}"),
            );
        }
        // Beam 5.5° would graze a square's corner region; 6° misses the circle (d sin 6° > r).
        close(scan[6], 3.5, "beside the cylinder");
    }
    // Where a 0.4 m square's corner is (beam 5 at 45°), the cylinder is farther.
    let square = scan_object("box:0.4", std::f32::consts::FRAC_PI_4);
    let cyl = scan_object("cylinder:0.4", std::f32::consts::FRAC_PI_4);
    assert!(
        cyl[0] > square[0] + 0.05,
        "the cylinder is not seen as a square"
    );
}

/// A world of `footprint` in an empty 6 m square, the box far away.
fn world_with_robot(footprint: Footprint) -> World {
    let cfg = PhysicsConfig {
        robot_footprint: footprint,
        ..PhysicsConfig::default()
    };
    let mut w = World::new(&Map::square(6.0), &cfg, 0.2, 1).unwrap();
    w.set_box_pose(Vec2::new(4.5, 4.5), 0.0);
    w
}

#[test]
fn a_rectangular_robot_touches_a_wall_with_its_corner_where_its_incircle_would_not() {
    let waffle = Footprint::Rect {
        length_m: 0.281,
        width_m: 0.306,
    };
    let mut w = world_with_robot(waffle);
    // 0.18 m from the wall x = 0, heading along x: its end face is 0.0395 m from the wall.
    w.set_robot_pose(Vec2::new(0.18, 3.0), 0.0);
    close(w.robot_wall_gap(), 0.18 - 0.1405, "face on gap");
    assert!(!w.robot_touches_wall());
    // Turned 45°: its corner reaches (0.1405 + 0.153) / √2 = 0.2075 m toward the wall.
    w.set_robot_pose(Vec2::new(0.18, 3.0), std::f32::consts::FRAC_PI_4);
    let reach = (0.1405 + 0.153) * std::f32::consts::FRAC_1_SQRT_2;
    assert!(w.robot_touches_wall(), "the corner is in the wall");
    assert!(
        (w.robot_wall_gap() - (0.18 - reach)).abs() < 2e-3,
        "overlap depth {} (want {})",
        w.robot_wall_gap(),
        0.18 - reach
    );
    // A disc of the rectangle's inradius at the same spot does not touch.
    let mut disc = world_with_robot(Footprint::Disc { radius_m: 0.1405 });
    disc.set_robot_pose(Vec2::new(0.18, 3.0), std::f32::consts::FRAC_PI_4);
    assert!(!disc.robot_touches_wall());
    // And the rectangle face on at 0.16 m (centre nearer than its circumradius 0.208) is clear.
    w.set_robot_pose(Vec2::new(0.16, 3.0), 0.0);
    assert!(
        !w.robot_touches_wall(),
        "a flat side 2 cm off is no collision"
    );
    close(w.robot_wall_gap(), 0.16 - 0.1405, "face on gap at 0.16 m");
}

#[test]
fn the_paper_disc_gap_is_its_centre_distance_less_its_radius() {
    let mut w = world_with_robot(Footprint::default());
    for (x, heading) in [(0.3f32, 0.0f32), (0.2, 1.0), (0.11, -2.0)] {
        w.set_robot_pose(Vec2::new(x, 3.0), heading);
        assert_eq!(w.robot_wall_gap(), x - 0.105, "at x = {x}");
        assert_eq!(w.robot_touches_wall(), x - 0.105 <= 0.01, "at x = {x}");
    }
}

#[test]
fn a_rectangular_robot_driven_into_a_wall_is_stopped_and_touches_it() {
    let cfg = pair_config("box:0.4", "tb3_waffle_pi");
    let mut w = World::new(&Map::square(6.0), &cfg.physics, 0.2, 1).unwrap();
    w.set_box_pose(Vec2::new(4.5, 4.5), 0.0);
    w.set_robot_pose(Vec2::new(1.0, 3.0), std::f32::consts::PI);
    let mut touched = false;
    for _ in 0..60 {
        touched |= w.step(0.26, 0.0);
    }
    assert!(touched, "the robot reached the wall");
    let (p, _) = w.robot_pose();
    assert!(
        p.x > 0.1405 - 0.02,
        "the rectangle's face stops at the wall (centre x = {})",
        p.x
    );
}

fn object_parry(shape: &Shape) -> Box<dyn ParryShape> {
    match *shape {
        Shape::Cylinder { diameter_m } => Box::new(Ball::new(diameter_m * 0.5)),
        s => {
            let (hx, hy) = s.half_extents();
            Box::new(Cuboid::new(Vec2::new(hx, hy)))
        }
    }
}

fn robot_parry(fp: &Footprint) -> Box<dyn ParryShape> {
    match *fp {
        Footprint::Disc { radius_m } => Box::new(Ball::new(radius_m)),
        Footprint::Rect { length_m, width_m } => {
            Box::new(Cuboid::new(Vec2::new(length_m * 0.5, width_m * 0.5)))
        }
    }
}

/// Nothing overlaps in the env's current state: the robot and the object clear of the walls
/// and of each other, checked with the shapes themselves.
fn assert_clear(env: &PushEnv, what: &str) {
    let cfg = env.config();
    let info = env.info();
    let object = object_parry(&cfg.physics.object.shape);
    let robot = robot_parry(&cfg.physics.robot_footprint);
    let box_iso = Iso::new(info.box_pos, info.box_yaw_rad);
    let robot_iso = Iso::new(info.robot_pos, info.robot_heading_rad);
    let walls = env.world().walls();
    let map = env.map();
    assert!(
        map.is_free(info.box_pos) && map.is_free(info.robot_pos),
        "{what}: a centre outside the free space"
    );
    let d = |a: &Iso, g: &dyn ParryShape, b: &Iso, h: &dyn ParryShape| {
        distance(a, g, b, h).expect("supported").distance
    };
    assert!(
        d(&box_iso, &*object, &Iso::IDENTITY, walls) > 0.0,
        "{what}: the object overlaps a wall"
    );
    assert!(
        d(&robot_iso, &*robot, &Iso::IDENTITY, walls) > 0.0,
        "{what}: the robot overlaps a wall"
    );
    assert!(
        !intersection_test(&robot_iso, &*robot, &box_iso, &*object)
            .expect("supported")
            .intersecting,
        "{what}: the robot overlaps the object"
    );
    assert!(
        d(&robot_iso, &*robot, &box_iso, &*object) >= 0.009,
        "{what}: the robot is within 1 cm of the object"
    );
}

#[test]
fn placements_never_overlap_for_any_object_and_robot() {
    let maze = Map::bundled("maze").unwrap();
    for object in OBJECTS {
        for robot in ROBOTS {
            let cfg = pair_config(object, robot);
            let mut sle = PushEnv::sle(6.0, cfg.clone()).unwrap();
            let mut buildings = PushEnv::sle(
                8.0,
                EnvConfig {
                    sle_regime: SleRegime::Buildings,
                    ..cfg.clone()
                },
            )
            .unwrap();
            let mut on_maze = PushEnv::on_map(maze.clone(), cfg.clone()).unwrap();
            for seed in 0..60 {
                sle.reset(seed).unwrap();
                assert_clear(&sle, &format!("{object} {robot} SLE seed {seed}"));
                buildings.reset(seed).unwrap();
                assert_clear(
                    &buildings,
                    &format!("{object} {robot} buildings seed {seed}"),
                );
                on_maze.reset(seed).unwrap();
                assert_clear(&on_maze, &format!("{object} {robot} maze seed {seed}"));
            }
            // The map protocol's placement: the box near a start, the robot behind it.
            let mut placed = 0;
            for seed in 0..40 {
                if on_maze
                    .place_for_transport(Vec2::new(1.0, 1.0), Vec2::new(2.5, 1.0), seed)
                    .is_ok()
                {
                    placed += 1;
                    assert_clear(&on_maze, &format!("{object} {robot} transport seed {seed}"));
                }
            }
            assert!(placed > 0, "{object} {robot}: no transport placement");
        }
    }
}

/// The robot can turn in place where it starts: its footprint's circumscribed circle clears
/// the walls by the collision margin.
fn assert_can_turn(env: &PushEnv, what: &str) {
    let cfg = env.config();
    let info = env.info();
    let need = cfg.physics.robot_footprint.circumradius() + cfg.physics.collision_margin_m;
    let got = env.map().distance_to_walls(info.robot_pos);
    assert!(
        got >= need,
        "{what}: the robot starts {got:.3} m from a wall, it needs {need:.3} m to turn in place"
    );
}

#[test]
fn every_robot_starts_where_it_can_turn_in_place() {
    let corridor = Map::resolve(&format!(
        "{}/../../maps/buildings/corridor_1m.yaml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .expect("corridor_1m loads");
    for robot in ROBOTS {
        let cfg = pair_config("box:0.4", robot);
        for (regime, size) in [
            (SleRegime::Empty, 6.0),
            (SleRegime::Buildings, 8.0),
            (SleRegime::BuildingsClutter, 8.0),
        ] {
            let mut env = PushEnv::sle(
                size,
                EnvConfig {
                    sle_regime: regime,
                    ..cfg.clone()
                },
            )
            .unwrap();
            for seed in 0..100 {
                env.reset(seed).unwrap();
                assert_can_turn(&env, &format!("{robot} {} seed {seed}", regime.name()));
            }
        }
        // The case that showed it: the box starts 0.5 m from the corridor's end wall and the
        // robot behind it, between the box and the wall. A Waffle Pi placed by its rectangle
        // alone started there facing the wall in 9 of 40 trials and collided at its first turn.
        let mut env = PushEnv::on_map(corridor.clone(), cfg.clone()).unwrap();
        let start = corridor.task.expect("corridor_1m has a task").box_start;
        let towards = start + Vec2::new(2.5, 0.0);
        for seed in 0..40 {
            env.place_for_transport(start, towards, seed).unwrap();
            let what = format!("{robot} corridor_1m transport seed {seed}");
            assert_can_turn(&env, &what);
            for k in 0..32 {
                let r = env.step(3).unwrap();
                assert!(
                    !r.terminated,
                    "{what}: turning in place ended the episode at turn {k}"
                );
            }
        }
        // Where no start leaves a rectangle room to turn (the 0.55 m box there, the Waffle Pi
        // between it and the wall), the start is still placed, by the rectangle at its heading.
        for object in OBJECTS {
            let mut env = PushEnv::on_map(corridor.clone(), pair_config(object, robot)).unwrap();
            for seed in 0..20 {
                env.place_for_transport(start, towards, seed)
                    .unwrap_or_else(|e| panic!("{object} {robot} corridor_1m seed {seed}: {e}"));
                assert_clear(&env, &format!("{object} {robot} corridor_1m seed {seed}"));
            }
        }
    }
}

#[test]
fn the_paper_pair_places_as_the_default_config_does() {
    let mut a = PushEnv::sle(6.0, EnvConfig::default()).unwrap();
    let mut b = PushEnv::sle(6.0, pair_config("box:0.4", "paper")).unwrap();
    for seed in 0..50 {
        a.reset(seed).unwrap();
        b.reset(seed).unwrap();
        assert_eq!(a.info(), b.info(), "seed {seed}");
        assert_eq!(a.obs(), b.obs(), "seed {seed}");
    }
}

#[test]
fn set_state_refuses_a_rectangular_robot_whose_corner_is_in_the_box() {
    let mut env = PushEnv::sle(6.0, pair_config("box:0.4", "tb3_waffle_pi")).unwrap();
    let goal = Vec2::new(5.0, 5.0);
    // Centre 0.36 m from the box's centre: face on (0.2 + 0.1405 = 0.3405) it is clear...
    env.set_state(Vec2::new(3.0, 3.0), 0.0, Vec2::new(2.64, 3.0), 0.0, goal)
        .expect("face on, clear of the box");
    // ...turned 45° its corner (0.2075 m) reaches into the box.
    let err = env
        .set_state(
            Vec2::new(3.0, 3.0),
            0.0,
            Vec2::new(2.64, 3.0),
            std::f32::consts::FRAC_PI_4,
            goal,
        )
        .unwrap_err();
    assert!(err.to_string().contains("overlaps the box"), "{err}");
    // A cylinder is a circle: a robot at its bounding square's corner is clear of it.
    let mut env = PushEnv::sle(6.0, pair_config("cylinder:0.4", "paper")).unwrap();
    env.set_state(Vec2::new(3.0, 3.0), 0.0, Vec2::new(2.75, 2.75), 0.0, goal)
        .expect("outside the circle, inside its bounding square's reach");
}

fn v2_env(object: &str) -> PushEnv {
    let mut cfg = pair_config(object, "paper");
    cfg.object_descriptor = true;
    PushEnv::sle(6.0, cfg).unwrap()
}

fn obs_at(env: &mut PushEnv, box_yaw: f32) -> Vec<f32> {
    env.set_state(
        Vec2::new(3.0, 3.0),
        box_yaw,
        Vec2::new(2.0, 2.5),
        0.3,
        Vec2::new(4.5, 4.0),
    )
    .unwrap();
    env.obs().to_vec()
}

fn assert_obs_eq(a: &[f32], b: &[f32], what: &str) {
    assert_eq!(a.len(), b.len());
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!((x - y).abs() < 2e-5, "{what}: element {i}: {x} vs {y}");
    }
}

#[test]
fn layout_v2_has_the_descriptor_and_describes_every_element() {
    for object in ["box:0.4", "rect:0.6x0.3", "cylinder:0.4"] {
        let mut env = v2_env(object);
        let cfg = env.config().clone();
        assert_eq!(cfg.obs_dim(), cfg.n_rays + 8 + 5);
        assert_eq!(OBJECT_DESCRIPTOR_LEN, 5);
        assert!(
            cfg.obs_layout().starts_with("v2:lidar24/3.5m+"),
            "{}",
            cfg.obs_layout()
        );
        assert_ne!(cfg.obs_layout(), EnvConfig::default().obs_layout());
        let elems = observation_elements(&cfg);
        assert_eq!(elems.len(), cfg.obs_dim());
        assert!(elems.iter().enumerate().all(|(i, e)| e.index == i));
        let names: Vec<&str> = elems[cfg.n_rays + 6..]
            .iter()
            .map(|e| e.name.as_str())
            .collect();
        assert_eq!(
            names,
            [
                "yaw_sym_cos",
                "yaw_sym_sin",
                "object_is_square",
                "object_is_rect",
                "object_is_cylinder",
                "object_length",
                "object_width"
            ]
        );
        let obs = obs_at(&mut env, 0.4);
        assert_eq!(obs.len(), cfg.obs_dim());
        for (e, x) in elems.iter().zip(&obs) {
            assert!(
                *x >= e.min - 1e-6 && e.max.is_none_or(|m| *x <= m + 1e-6),
                "{object}: {} = {x} outside [{}, {:?}]",
                e.name,
                e.min,
                e.max
            );
        }
        let tail = &obs[cfg.n_rays + 8..];
        let want: [f32; 5] = match object {
            "box:0.4" => [1.0, 0.0, 0.0, 0.4, 0.4],
            "rect:0.6x0.3" => [0.0, 1.0, 0.0, 0.6, 0.3],
            _ => [0.0, 0.0, 1.0, 0.4, 0.4],
        };
        assert_obs_eq(tail, &want, object);
    }
    // The layout does not name the object: one model runs with any object.
    assert_eq!(
        v2_env("rect:0.6x0.3").config().obs_layout(),
        v2_env("cylinder:0.4").config().obs_layout()
    );
}

#[test]
fn layout_v2_yaw_follows_each_shapes_symmetry() {
    let pi = std::f32::consts::PI;
    let n = EnvConfig::default().n_rays;
    let mut rect = v2_env("rect:0.6x0.3");
    assert_obs_eq(
        &obs_at(&mut rect, 0.4),
        &obs_at(&mut rect, 0.4 + pi),
        "rect by 180 deg",
    );
    let (a, b) = (obs_at(&mut rect, 0.4), obs_at(&mut rect, 0.4 + pi / 2.0));
    assert!(
        (a[n + 6] - b[n + 6]).abs() > 0.1,
        "a rect turned by 90 deg reads differently: {} vs {}",
        a[n + 6],
        b[n + 6]
    );
    let mut square = v2_env("box:0.4");
    assert_obs_eq(
        &obs_at(&mut square, 0.4),
        &obs_at(&mut square, 0.4 + pi / 2.0),
        "square by 90 deg",
    );
    let mut cyl = v2_env("cylinder:0.4");
    let c0 = obs_at(&mut cyl, 0.0);
    for yaw in [0.3, 1.1, 2.5, -2.0] {
        assert_obs_eq(
            &c0,
            &obs_at(&mut cyl, yaw),
            &format!("cylinder at yaw {yaw}"),
        );
    }
    assert_eq!((c0[n + 6], c0[n + 7]), (0.0, 0.0), "no yaw for a cylinder");
}

#[test]
fn layout_v1_is_the_default_and_keeps_yaw4_for_any_object() {
    let cfg = EnvConfig::default();
    assert!(!cfg.object_descriptor);
    let json = serde_json::to_string(&cfg).unwrap();
    assert!(
        !json.contains("object_descriptor"),
        "the default configuration serialises as before"
    );
    let back: EnvConfig = serde_json::from_str(&json).unwrap();
    assert_eq!(back, cfg);
    let mut on = cfg.clone();
    on.object_descriptor = true;
    let back: EnvConfig = serde_json::from_str(&serde_json::to_string(&on).unwrap()).unwrap();
    assert!(back.object_descriptor);
    // v1 with a rectangle: the yaw pair is cos 4ψ, sin 4ψ as for the paper's box.
    let mut env = PushEnv::sle(6.0, pair_config("rect:0.6x0.3", "paper")).unwrap();
    assert_eq!(env.config().obs_dim(), 32);
    let obs = obs_at(&mut env, 0.4);
    let psi = 0.4f32 - 0.3;
    close(obs[30], (4.0 * psi).cos(), "yaw4 cos");
    close(obs[31], (4.0 * psi).sin(), "yaw4 sin");
}

fn pixel_at(scene: &Scene, img: &RgbImage, p: Vec2) -> [u8; 3] {
    let (min, max) = scene.view_bounds();
    let scale = img.width as f32 / (max.x - min.x);
    let x = ((p.x - min.x) * scale).floor() as u32;
    let y = ((max.y - p.y) * scale).floor() as u32;
    img.pixel(x, y).expect("inside the image")
}

#[test]
fn pictures_draw_cylinders_rectangles_and_rectangular_robots() {
    let map = Map::square(6.0);
    let state = LiveState {
        robot: Pose::new(Vec2::new(4.5, 1.5), 0.0),
        box_pose: Pose::new(Vec2::new(2.0, 3.0), 0.0),
        goal: None,
        lidar_endpoints: &[],
        box_trail: &[],
    };
    let draw = |object: &str, robot: &str| {
        let scene = Scene::new(&map)
            .with_state(state)
            .with_bodies(BodySizes::from_config(&pair_config(object, robot)));
        let img = scene.to_rgb(1200);
        move |p: Vec2| pixel_at(&scene, &img, p)
    };
    // The cylinder's bounding square's corner region is empty, its centre is drawn.
    let cyl = draw("cylinder:0.4", "paper");
    assert_eq!(cyl(Vec2::new(2.0, 3.0)), BOX_RGB);
    assert_eq!(cyl(Vec2::new(2.17, 3.17)), FREE_RGB, "outside the circle");
    let square = draw("box:0.4", "paper");
    assert_eq!(square(Vec2::new(2.17, 3.17)), BOX_RGB, "inside the square");
    // A 0.6 × 0.3 rectangle along x: drawn 0.25 m along its length, not across it.
    let rect = draw("rect:0.6x0.3", "paper");
    assert_eq!(rect(Vec2::new(2.25, 3.0)), BOX_RGB);
    assert_eq!(rect(Vec2::new(2.0, 3.25)), FREE_RGB);
    // Waffle Pi's rectangle (0.281 × 0.306) reaches its corner, outside its incircle's reach.
    let waffle = draw("box:0.4", "tb3_waffle_pi");
    let corner = Vec2::new(4.5 - 0.12, 1.5 - 0.13);
    assert_eq!(waffle(corner), ROBOT_RGB, "the rectangle's corner");
    let paper = draw("box:0.4", "paper");
    assert_eq!(paper(corner), FREE_RGB, "outside the paper's disc");
}
