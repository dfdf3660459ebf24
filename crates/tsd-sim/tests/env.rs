//! The MDP: rewards, terminations, truncation, errors and the configuration.

use tsd_decomp::Map;
use tsd_sim::{EndReason, EnvConfig, Environment, PushEnv, SimError, Vec2};

const EPS: f32 = 1e-5;

fn env() -> PushEnv {
    PushEnv::sle(6.0, EnvConfig::default()).expect("the SLE builds")
}

/// The shaping reward the env must give between two infos.
fn shaping(cfg: &EnvConfig, before: &tsd_sim::StepInfo, after: &tsd_sim::StepInfo) -> f32 {
    cfg.w_o * (before.d_og_m - after.d_og_m) + cfg.w_r * (before.d_ro_m - after.d_ro_m)
}

#[test]
fn pushing_the_box_toward_the_goal_gives_a_positive_box_term() {
    let mut env = env();
    // The robot touching the box from behind, facing +x; the goal ahead.
    env.set_state(
        Vec2::new(2.0, 3.0),
        0.0,
        Vec2::new(1.69, 3.0),
        0.0,
        Vec2::new(5.0, 3.0),
    )
    .unwrap();
    let mut moved = 0.0;
    for _ in 0..5 {
        let before = env.info();
        let r = env.step(0).unwrap();
        assert!(!r.terminated && !r.truncated);
        let want = shaping(env.config(), &before, &r.info);
        assert!(
            (r.reward - want).abs() < EPS,
            "reward {} is not Eq. 5's {want}",
            r.reward
        );
        moved += before.d_og_m - r.info.d_og_m;
    }
    assert!(
        moved > 0.15,
        "the box moved only {moved} m toward the goal in 5 pushes"
    );
    let info = env.info();
    assert!(
        info.box_travel_m > 0.15 && info.robot_travel_m > 0.15,
        "travel {info:?}"
    );
}

#[test]
fn approaching_the_box_gives_the_small_robot_term() {
    let mut env = env();
    // The robot 1.5 m from the box, facing it; the goal such that the box will not move.
    env.set_state(
        Vec2::new(4.0, 3.0),
        0.0,
        Vec2::new(2.5, 3.0),
        0.0,
        Vec2::new(4.0, 5.0),
    )
    .unwrap();
    let r = env.step(0).unwrap();
    // The robot advanced 0.06 m toward the box: w_r * 0.06 = 0.006; the box did not move.
    assert!(
        (r.reward - 0.1 * 0.06).abs() < 2e-4,
        "approach reward {}",
        r.reward
    );
    // Turning away and driving off gives the opposite sign.
    for _ in 0..40 {
        env.step(3).unwrap();
        if env.info().robot_heading_rad.abs() > 3.0 {
            break;
        }
    }
    let r = env.step(0).unwrap();
    assert!(
        r.reward < -0.004,
        "driving away from the box gives {}",
        r.reward
    );
}

#[test]
fn touching_a_wall_terminates_with_exactly_the_collision_reward() {
    let mut env = env();
    env.set_state(
        Vec2::new(3.0, 3.0),
        0.0,
        Vec2::new(0.5, 1.0),
        std::f32::consts::PI,
        Vec2::new(5.0, 5.0),
    )
    .unwrap();
    let mut last = None;
    for _ in 0..20 {
        let r = env.step(0).unwrap();
        if r.terminated {
            last = Some(r);
            break;
        }
    }
    let r = last.expect("the robot reaches the wall within 20 steps");
    assert_eq!(r.reward, -0.05, "the collision reward is exactly -0.05");
    assert!(!r.truncated);
    assert_eq!(r.info.end, EndReason::Collision);
    assert!(
        r.info.robot_pos.x > 0.105 - 0.01,
        "the wall stopped the robot at x = {}",
        r.info.robot_pos.x
    );
    assert!(
        matches!(env.step(0), Err(SimError::ResetNeeded)),
        "stepping after the end is an error"
    );
}

#[test]
fn pushing_the_box_onto_a_wall_does_not_terminate() {
    let mut env = env();
    // The box 0.5 m from the wall at x = 6, the robot behind it, pushing toward the wall.
    env.set_state(
        Vec2::new(5.3, 3.0),
        0.0,
        Vec2::new(4.99, 3.0),
        0.0,
        Vec2::new(1.0, 1.0),
    )
    .unwrap();
    for i in 0..40 {
        let r = env.step(0).unwrap();
        assert!(
            !r.terminated,
            "step {i}: pushing the box on a wall ended the episode: {:?}",
            r.info
        );
    }
    let info = env.info();
    assert!(
        (info.box_pos.x - 5.8).abs() < 0.02,
        "the box rests against the wall (centre x = {}, want 5.8)",
        info.box_pos.x
    );
    assert!(
        info.robot_pos.x < 5.8 - 0.2,
        "the robot stays behind the box"
    );
}

#[test]
fn bringing_the_box_to_the_goal_succeeds_with_exactly_the_success_reward() {
    let mut env = env();
    env.set_state(
        Vec2::new(2.0, 3.0),
        0.0,
        Vec2::new(1.69, 3.0),
        0.0,
        Vec2::new(2.6, 3.0),
    )
    .unwrap();
    let mut end = None;
    for _ in 0..30 {
        let r = env.step(0).unwrap();
        if r.terminated {
            end = Some(r);
            break;
        }
    }
    let r = end.expect("the box reaches a goal 0.6 m ahead");
    assert_eq!(r.reward, 1.0);
    assert_eq!(r.info.end, EndReason::Success);
    assert!(r.info.d_og_m <= 0.25);
}

#[test]
fn the_step_limit_truncates_without_terminating() {
    let cfg = EnvConfig {
        max_steps: 7,
        ..EnvConfig::default()
    };
    let mut env = PushEnv::sle(6.0, cfg).unwrap();
    env.reset(3).unwrap();
    for i in 1..=7 {
        let r = env.step(3).unwrap();
        assert!(!r.terminated, "spinning in place never terminates");
        assert_eq!(
            r.truncated,
            i == 7,
            "truncation exactly at the limit (step {i})"
        );
    }
    assert_eq!(env.info().end, EndReason::Truncated);
    assert!(matches!(env.step(3), Err(SimError::ResetNeeded)));
}

#[test]
fn bad_actions_and_steps_before_reset_are_errors() {
    let mut env = env();
    assert!(
        matches!(env.step(0), Err(SimError::ResetNeeded)),
        "step before reset"
    );
    env.reset(0).unwrap();
    match env.step(5) {
        Err(SimError::BadAction {
            action: 5,
            n_actions: 5,
        }) => {}
        other => panic!("expected BadAction, got {other:?}"),
    }
    let mut short = vec![0.0; 3];
    assert!(matches!(
        Environment::step(&mut env, 0, &mut short),
        Err(SimError::BadLength { .. })
    ));
    assert!(
        env.set_goal(Vec2::new(f32::NAN, 1.0)).is_err(),
        "a NaN goal is refused"
    );
    // A goal outside the walls was accepted: never reachable, its distance outside the
    // observation's declared bounds.
    let goal_before = env.goal();
    for g in [
        Vec2::new(100.0, 100.0),
        Vec2::new(-0.1, 3.0),
        Vec2::new(3.0, 6.5),
    ] {
        match env.set_goal(g) {
            Err(SimError::Placement { what, problem }) => {
                assert_eq!(what, "goal");
                assert!(problem.contains("outside the boundary"), "{problem}");
            }
            other => panic!("a goal at {g:?} gave {other:?}"),
        }
        let placed = env.set_state(Vec2::new(3.0, 3.0), 0.0, Vec2::new(1.5, 3.0), 0.0, g);
        assert!(placed.is_err(), "set_state took the goal {g:?}");
    }
    assert_eq!(env.goal(), goal_before, "a refused goal moved the goal");
}

#[test]
fn invalid_configurations_are_refused_with_the_field_name() {
    let cases: Vec<(&str, EnvConfig)> = vec![
        (
            "lidar_range_m",
            EnvConfig {
                lidar_range_m: f32::NAN,
                ..EnvConfig::default()
            },
        ),
        (
            "n_rays",
            EnvConfig {
                n_rays: 0,
                ..EnvConfig::default()
            },
        ),
        (
            "control_period_s",
            EnvConfig {
                control_period_s: -0.2,
                ..EnvConfig::default()
            },
        ),
        (
            "success_radius_m",
            EnvConfig {
                success_radius_m: 0.0,
                ..EnvConfig::default()
            },
        ),
        (
            "w_o",
            EnvConfig {
                w_o: f32::INFINITY,
                ..EnvConfig::default()
            },
        ),
        (
            "actions",
            EnvConfig {
                actions: vec![],
                ..EnvConfig::default()
            },
        ),
        (
            "actions[1].v",
            EnvConfig {
                actions: vec![(0.3, 0.0), (f32::NAN, 0.0)],
                ..EnvConfig::default()
            },
        ),
        (
            "lidar_noise_std_m",
            EnvConfig {
                lidar_noise_std_m: -1.0,
                ..EnvConfig::default()
            },
        ),
    ];
    for (field, cfg) in cases {
        match PushEnv::sle(6.0, cfg) {
            Err(SimError::BadConfig { name, .. }) => assert_eq!(name, field),
            other => panic!("{field}: expected BadConfig, got {other:?}"),
        }
    }
    assert!(
        PushEnv::sle(2.0, EnvConfig::default()).is_err(),
        "an SLE below 3 m is refused"
    );
}

#[test]
fn the_configuration_round_trips_through_json_and_toml_and_refuses_unknown_fields() {
    let cfg = EnvConfig {
        n_rays: 36,
        ..EnvConfig::default()
    };
    let json = serde_json::to_string(&cfg).unwrap();
    let back: EnvConfig = serde_json::from_str(&json).unwrap();
    assert_eq!(back, cfg);
    let text = toml::to_string(&cfg).unwrap();
    let back: EnvConfig = toml::from_str(&text).unwrap();
    assert_eq!(back, cfg);
    let partial: EnvConfig =
        toml::from_str("max_steps = 50\n[physics]\nrobot_mass_kg = 2.0\n").unwrap();
    assert_eq!(partial.max_steps, 50);
    assert_eq!(partial.physics.robot_mass_kg, 2.0);
    assert_eq!(partial.n_rays, 24, "missing fields take their defaults");
    assert!(
        toml::from_str::<EnvConfig>("n_rayz = 3\n").is_err(),
        "unknown fields are refused"
    );
    assert_eq!(cfg.obs_dim(), 44);
    assert!(cfg.obs_layout().starts_with("lidar36/3.5m+"));
}

#[test]
fn the_observation_describes_box_goal_and_yaw_in_the_robot_frame() {
    let mut env = env();
    // Robot at (2, 3) facing +y; box at (2, 4) (straight ahead); goal at (1, 4) (left of the box
    // in the map = +x... in the robot's frame, -x of the map is to the robot's left).
    env.set_state(
        Vec2::new(2.0, 4.0),
        0.3,
        Vec2::new(2.0, 3.0),
        std::f32::consts::FRAC_PI_2,
        Vec2::new(1.0, 4.0),
    )
    .unwrap();
    let obs = env.obs();
    assert_eq!(obs.len(), 32);
    let t = &obs[24..];
    assert!(
        (t[0] - 0.1).abs() < EPS && (t[1] - 1.0).abs() < EPS && t[2].abs() < EPS,
        "box ahead at 1 m: {t:?}"
    );
    assert!(
        (t[3] - 0.1).abs() < EPS && t[4].abs() < EPS && (t[5] - 1.0).abs() < EPS,
        "goal to the left: {t:?}"
    );
    let psi = 4.0 * (0.3 - std::f32::consts::FRAC_PI_2);
    assert!(
        (t[6] - psi.cos()).abs() < 1e-4 && (t[7] - psi.sin()).abs() < 1e-4,
        "yaw term {t:?}"
    );
    assert!(
        obs[..24].iter().all(|x| (0.0..=1.0).contains(x)),
        "lidar part normalised"
    );
    // Beam 0 looks at the box's near face, 0.8 m ahead.
    assert!(
        (obs[0] * 3.5 - 0.8).abs() < 0.02,
        "beam 0 reads {}",
        obs[0] * 3.5
    );
}

#[test]
fn moving_the_goal_changes_the_observation_but_gives_no_reward_jump() {
    let mut env = env();
    env.set_state(
        Vec2::new(3.0, 3.0),
        0.0,
        Vec2::new(1.5, 3.0),
        0.0,
        Vec2::new(5.0, 3.0),
    )
    .unwrap();
    let before = env.obs().to_vec();
    env.set_goal(Vec2::new(3.0, 1.0)).unwrap();
    assert_ne!(
        before[27..30],
        env.obs()[27..30],
        "the goal part follows the new goal"
    );
    let r = env.step(3).unwrap();
    assert!(
        r.reward.abs() < 1e-3,
        "turning in place after a goal move gives {}",
        r.reward
    );
}

#[test]
fn placements_on_a_map_refuse_walls_and_overlaps() {
    let mut env = PushEnv::on_map(Map::square(6.0), EnvConfig::default()).unwrap();
    let g = Vec2::new(3.0, 3.0);
    assert!(
        env.set_state(Vec2::new(0.1, 3.0), 0.0, Vec2::new(2.0, 2.0), 0.0, g)
            .is_err(),
        "box in a wall"
    );
    assert!(
        env.set_state(Vec2::new(3.0, 3.0), 0.0, Vec2::new(0.05, 2.0), 0.0, g)
            .is_err(),
        "robot in a wall"
    );
    assert!(
        env.set_state(Vec2::new(3.0, 3.0), 0.0, Vec2::new(3.2, 3.0), 0.0, g)
            .is_err(),
        "robot in the box"
    );
    assert!(
        env.set_state(Vec2::new(3.0, 3.0), f32::NAN, Vec2::new(2.0, 2.0), 0.0, g)
            .is_err(),
        "NaN yaw"
    );
    env.set_state(Vec2::new(3.0, 3.0), 0.0, Vec2::new(2.0, 2.0), 0.0, g)
        .unwrap();
}

#[test]
fn transport_placement_puts_the_robot_behind_the_box() {
    let mut env = PushEnv::on_map(Map::square(12.0), EnvConfig::default()).unwrap();
    let start = Vec2::new(4.0, 6.0);
    let sub = Vec2::new(8.0, 6.0);
    for seed in 0..200 {
        env.place_for_transport(start, sub, seed).unwrap();
        let info = env.info();
        let jitter = info.box_pos - start;
        assert!(
            jitter.x.abs() <= 0.25 + 1e-5 && jitter.y.abs() <= 0.25 + 1e-5,
            "seed {seed}: jitter {jitter:?}"
        );
        let rel = info.robot_pos - info.box_pos;
        let d = rel.length();
        assert!(
            (0.4 - 1e-4..=0.8 + 1e-4).contains(&d),
            "seed {seed}: robot {d} m from the box"
        );
        let behind = -(sub - info.box_pos).normalize();
        let angle = behind.angle_to(rel).abs();
        assert!(
            angle <= std::f32::consts::FRAC_PI_4 + 1e-4,
            "seed {seed}: robot {angle} rad off behind"
        );
        assert_eq!(info.goal, sub);
        assert_eq!(info.steps, 0);
    }
    // A start inside a wall cannot be placed.
    assert!(matches!(
        env.place_for_transport(Vec2::new(-3.0, 6.0), sub, 0),
        Err(SimError::Placement { .. })
    ));
}
