//! The environment's options beyond the paper: the cost of turning in place, the box's
//! alignment term and binned lidar beams; all off by default, and left out of the serialised
//! configuration then.

use tsd_decomp::{Map, Polygon};
use tsd_sim::{EnvConfig, PushEnv, Vec2};

/// An env in a 6 m square with the box ahead of the robot.
fn placed(cfg: EnvConfig) -> PushEnv {
    let mut env = PushEnv::on_map(Map::square(6.0), cfg).expect("an env");
    env.set_state(
        Vec2::new(3.0, 3.0),
        0.0,
        Vec2::new(2.2, 3.0),
        0.0,
        Vec2::new(5.0, 3.0),
    )
    .expect("a placement");
    env
}

#[test]
fn turning_in_place_costs_what_the_config_says_and_nothing_else_does() {
    let costly = EnvConfig {
        reward_turn_in_place: -0.01,
        ..EnvConfig::default()
    };
    for action in 0..5 {
        let mut plain = placed(EnvConfig::default());
        let mut with = placed(costly.clone());
        let a = plain.step(action).unwrap();
        let b = with.step(action).unwrap();
        let turns = EnvConfig::default().actions[action].0 == 0.0;
        let want = if turns { -0.01 } else { 0.0 };
        assert!(
            (b.reward - a.reward - want).abs() < 1e-6,
            "action {action}: {} vs {}",
            b.reward,
            a.reward
        );
        // The physics is the same.
        assert_eq!(a.info.robot_pos, b.info.robot_pos, "action {action}");
    }
}

/// The alignment potential of a step's state, computed from what the env reports: the box's
/// yaw against the direction from its centre to the goal, with the shape's symmetry `k`.
fn potential(info: &tsd_sim::StepInfo, k: f32) -> f32 {
    let to_goal = info.goal - info.box_pos;
    let psi = info.box_yaw_rad - to_goal.y.atan2(to_goal.x);
    -(1.0 - (k * psi).cos()) / 2.0
}

#[test]
fn the_alignment_term_pays_the_change_of_its_potential_and_leaves_the_physics_alone() {
    use tsd_sim::{ObjectSpec, Shape};
    let w = 0.5;
    let objects = [
        (Shape::Square { side_m: 0.4 }, 4.0),
        (
            Shape::Rect {
                length_m: 0.6,
                width_m: 0.3,
            },
            2.0,
        ),
        (Shape::Cylinder { diameter_m: 0.4 }, 0.0),
    ];
    for (shape, k) in objects {
        let mut plain_cfg = EnvConfig::default();
        plain_cfg.physics.object = ObjectSpec {
            shape,
            ..plain_cfg.physics.object
        };
        let with_cfg = EnvConfig {
            reward_box_align: w,
            ..plain_cfg.clone()
        };
        let mut plain = placed(plain_cfg);
        let mut with = placed(with_cfg);
        let first = with.info();
        let mut paid = 0.0;
        let mut last = first;
        // Push and turn so that the box turns: forward, left arcs, forward again.
        for (t, action) in [0, 0, 0, 1, 1, 1, 1, 1, 0, 0, 2, 2, 0, 0, 0]
            .into_iter()
            .enumerate()
        {
            let a = plain.step(action).unwrap();
            let b = with.step(action).unwrap();
            assert_eq!(a.info.box_pos, b.info.box_pos, "{shape:?} step {t}");
            assert_eq!(a.info.box_yaw_rad, b.info.box_yaw_rad, "{shape:?} step {t}");
            if b.terminated || b.truncated {
                break;
            }
            paid += b.reward - a.reward;
            last = b.info;
        }
        let want = w * (potential(&last, k) - potential(&first, k));
        assert!(
            (paid - want).abs() < 1e-4,
            "{shape:?}: paid {paid}, the potential's change {want}"
        );
        if k > 0.0 {
            assert!(
                (last.box_yaw_rad - first.box_yaw_rad).abs() > 0.05,
                "{shape:?}: the box did not turn, the test shows nothing"
            );
        } else {
            assert_eq!(paid, 0.0, "a cylinder has no alignment term");
        }
        // Moving the goal resets the potential: the next step pays only its own change.
        let before = with.info();
        with.set_goal(Vec2::new(3.0, 5.5)).unwrap();
        plain.set_goal(Vec2::new(3.0, 5.5)).unwrap();
        let moved = with.info();
        let a = plain.step(3).unwrap();
        let b = with.step(3).unwrap();
        let want = w * (potential(&b.info, k) - potential(&moved, k));
        assert!(
            (b.reward - a.reward - want).abs() < 1e-4,
            "{shape:?} after set_goal: {} vs {want} (before: {:?})",
            b.reward - a.reward,
            before.goal
        );
    }
}

#[test]
fn the_options_are_serialised_only_when_set_and_bad_values_are_named() {
    let json = serde_json::to_string(&EnvConfig::default()).unwrap();
    assert!(!json.contains("reward_turn_in_place"), "{json}");
    assert!(!json.contains("lidar_sector_samples"), "{json}");
    assert!(!json.contains("reward_box_align"), "{json}");
    let set = EnvConfig {
        reward_turn_in_place: -0.01,
        reward_box_align: 0.5,
        lidar_sector_samples: 15,
        ..EnvConfig::default()
    };
    let json = serde_json::to_string(&set).unwrap();
    let back: EnvConfig = serde_json::from_str(&json).unwrap();
    assert_eq!(back, set);
    let nan = EnvConfig {
        reward_turn_in_place: f32::NAN,
        ..EnvConfig::default()
    };
    let e = nan.validate().unwrap_err().to_string();
    assert!(e.contains("reward_turn_in_place"), "{e}");
    let inf = EnvConfig {
        reward_box_align: f32::INFINITY,
        ..EnvConfig::default()
    };
    let e = inf.validate().unwrap_err().to_string();
    assert!(e.contains("reward_box_align"), "{e}");
    let zero = EnvConfig {
        lidar_sector_samples: 0,
        ..EnvConfig::default()
    };
    let e = zero.validate().unwrap_err().to_string();
    assert!(e.contains("lidar_sector_samples"), "{e}");
}

#[test]
fn binned_beams_see_a_leg_between_two_beam_centres() {
    // A 4 cm leg 1 m ahead-left at 5°, between beams 0 and 1 (15° apart).
    let mut map = Map::square(6.0);
    let a = 5f32.to_radians();
    let c = Vec2::new(1.5 + a.cos(), 4.5 + a.sin());
    let h = 0.02;
    map.obstacles
        .push(Polygon::rect(c - Vec2::splat(h), c + Vec2::splat(h)));
    let beam0 = |k: usize| {
        let cfg = EnvConfig {
            lidar_sector_samples: k,
            ..EnvConfig::default()
        };
        let mut env = PushEnv::on_map(map.clone(), cfg).unwrap();
        env.set_state(
            Vec2::new(4.5, 1.5),
            0.0,
            Vec2::new(1.5, 4.5),
            0.0,
            Vec2::new(5.0, 1.0),
        )
        .unwrap();
        // Beam 0 of the observation (range / 3.5 m).
        env.obs()[0] * 3.5
    };
    // One ray: the wall 4.5 m ahead (read as the 3.5 m maximum); binned: the leg.
    assert!((beam0(1) - 3.5).abs() < 1e-4, "{}", beam0(1));
    assert!((beam0(15) - 0.98).abs() < 0.02, "{}", beam0(15));
}
