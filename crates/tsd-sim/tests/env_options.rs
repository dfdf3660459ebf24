//! The environment's options beyond the paper: the cost of turning in place and binned lidar
//! beams; both off by default, and left out of the serialised configuration then.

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

#[test]
fn the_options_are_serialised_only_when_set_and_bad_values_are_named() {
    let json = serde_json::to_string(&EnvConfig::default()).unwrap();
    assert!(!json.contains("reward_turn_in_place"), "{json}");
    assert!(!json.contains("lidar_sector_samples"), "{json}");
    let set = EnvConfig {
        reward_turn_in_place: -0.01,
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
