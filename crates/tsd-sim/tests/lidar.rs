//! The lidar against analytic distances.

use std::f32::consts::TAU;

use tsd_decomp::{Map, Polygon};
use tsd_sim::{Lidar, PhysicsConfig, Vec2, World};

/// Distance from `p` along `dir` to the inside of the square `[0, s]²`.
fn square_distance(p: Vec2, dir: Vec2, s: f32) -> f32 {
    let mut t = f32::INFINITY;
    if dir.x > 1e-9 {
        t = t.min((s - p.x) / dir.x);
    } else if dir.x < -1e-9 {
        t = t.min(-p.x / dir.x);
    }
    if dir.y > 1e-9 {
        t = t.min((s - p.y) / dir.y);
    } else if dir.y < -1e-9 {
        t = t.min(-p.y / dir.y);
    }
    t
}

#[test]
fn lidar_reports_the_walls_of_the_square_at_their_analytic_distance() {
    let map = Map::square(6.0);
    let mut world = World::new(&map, &PhysicsConfig::default(), 0.2, 1).unwrap();
    // The box out of the way in a corner no beam below reaches before a wall.
    world.set_box_pose(Vec2::new(5.7, 5.7), 0.0);
    let mut lidar = Lidar::new(72, 0.12, 3.5, 0.0).unwrap();
    let mut out = vec![0.0; 72];
    for (p, heading) in [
        (Vec2::new(1.0, 1.0), 0.0),
        (Vec2::new(2.0, 3.0), 0.7),
        (Vec2::new(0.5, 4.0), -2.0),
        (Vec2::new(3.0, 0.3), 3.0),
    ] {
        lidar.scan_from(&world, p, heading, &mut out);
        for (i, got) in out.iter().enumerate() {
            let a = heading + TAU * i as f32 / 72.0;
            let dir = Vec2::new(a.cos(), a.sin());
            let want = square_distance(p, dir, 6.0).clamp(0.12, 3.5);
            // Beams that could graze the box are skipped.
            let to_box = Vec2::new(5.7, 5.7) - p;
            if to_box.perp_dot(dir).abs() < 0.3 && to_box.dot(dir) > 0.0 && to_box.length() < 3.6 {
                continue;
            }
            assert!(
                (got - want).abs() < 1e-3,
                "from {p:?} heading {heading}, beam {i}: got {got}, want {want}"
            );
        }
    }
}

#[test]
fn lidar_sees_the_box_and_not_the_robot() {
    let map = Map::square(6.0);
    let mut world = World::new(&map, &PhysicsConfig::default(), 0.2, 1).unwrap();
    world.set_robot_pose(Vec2::new(2.0, 3.0), 0.0);
    world.set_box_pose(Vec2::new(3.0, 3.0), 0.0);
    let mut lidar = Lidar::new(4, 0.12, 3.5, 0.0).unwrap();
    let mut out = [0.0; 4];
    lidar.scan(&world, &mut out);
    // Ahead: the box's near face at x = 2.8, 0.8 m away. Left: wall at y = 6 (3 m).
    // Behind: wall at x = 0 (2 m). Right: wall at y = 0 (3 m). The robot's own disc is invisible.
    let want = [0.8, 3.0, 2.0, 3.0];
    for (i, (a, b)) in out.iter().zip(want).enumerate() {
        assert!((a - b).abs() < 1e-3, "beam {i}: got {a}, want {b}");
    }
}

#[test]
fn lidar_sees_obstacles_and_reports_max_range_when_nothing_is_hit() {
    let mut map = Map::square(20.0);
    map.obstacles
        .push(Polygon::rect(Vec2::new(5.0, 9.0), Vec2::new(6.0, 11.0)));
    map.obstacle_names.push("pillar".into());
    map.validate().unwrap();
    let mut world = World::new(&map, &PhysicsConfig::default(), 0.2, 1).unwrap();
    world.set_box_pose(Vec2::new(15.0, 15.0), 0.0);
    let mut lidar = Lidar::new(4, 0.12, 3.5, 0.0).unwrap();
    let mut out = [0.0; 4];
    lidar.scan_from(&world, Vec2::new(4.0, 10.0), 0.0, &mut out);
    assert!(
        (out[0] - 1.0).abs() < 1e-3,
        "the pillar's face is 1 m ahead, got {}",
        out[0]
    );
    assert_eq!(out[2], 3.5, "nothing within range behind: max range");
    assert_eq!(out[1], 3.5);
    assert_eq!(out[3], 3.5);
}

#[test]
fn lidar_noise_is_seeded_and_off_by_default() {
    let map = Map::square(6.0);
    let world = World::new(&map, &PhysicsConfig::default(), 0.2, 1).unwrap();
    let mut a = Lidar::new(24, 0.12, 3.5, 0.05).unwrap();
    let mut b = Lidar::new(24, 0.12, 3.5, 0.05).unwrap();
    let mut clean = Lidar::new(24, 0.12, 3.5, 0.0).unwrap();
    a.reseed(7);
    b.reseed(7);
    let (mut oa, mut ob, mut oc) = (vec![0.0; 24], vec![0.0; 24], vec![0.0; 24]);
    a.scan_from(&world, Vec2::new(1.0, 1.0), 0.0, &mut oa);
    b.scan_from(&world, Vec2::new(1.0, 1.0), 0.0, &mut ob);
    clean.scan_from(&world, Vec2::new(1.0, 1.0), 0.0, &mut oc);
    assert_eq!(oa, ob, "same seed, same noise");
    assert_ne!(oa, oc, "noise changes the readings");
    assert!(
        oa.iter().all(|r| (0.12..=3.5).contains(r)),
        "noisy readings stay clamped"
    );
}
