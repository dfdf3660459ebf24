//! Realistic sensing and actuation (`EnvConfig.sensing`): each condition changes what it
//! should and nothing else, is drawn from the episode's seed (same seed, same observations),
//! and with every condition off the env is today's, bit for bit (a hash recorded from the code
//! before the conditions were applied).

use tsd_sim::{EnvConfig, PushEnv, SensingConfig};

/// FNV-1a over 32-bit words.
fn fnv(words: impl IntoIterator<Item = u32>) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for w in words {
        for b in w.to_le_bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x100_0000_01b3);
        }
    }
    h
}

/// Observations and rewards of a few episodes with a fixed action pattern, as words.
fn trajectory_words(cfg: EnvConfig, seeds: std::ops::Range<u64>, steps: usize) -> Vec<u32> {
    let mut env = PushEnv::sle(6.0, cfg).unwrap();
    let mut words = Vec::new();
    for seed in seeds {
        env.reset(seed).unwrap();
        words.extend(env.obs().iter().map(|x| x.to_bits()));
        for k in 0..steps {
            if env.needs_reset() {
                break;
            }
            let r = env.step((k * 7 + seed as usize) % 5).unwrap();
            words.push(r.reward.to_bits());
            words.extend(env.obs().iter().map(|x| x.to_bits()));
        }
    }
    words
}

/// The hash of [`trajectory_words`] at the default configuration, and with the legacy lidar
/// noise, as the code before sensing conditions were applied gave it (main at a2f3b06).
const TRAJECTORY_HASH_BEFORE: [u64; 2] = [8_493_128_738_427_582_339, 7_084_627_255_619_492_690];

#[test]
fn with_every_condition_off_the_env_is_todays() {
    let noisy = EnvConfig {
        lidar_noise_std_m: 0.02,
        ..EnvConfig::default()
    };
    let got = [
        fnv(trajectory_words(EnvConfig::default(), 0..6, 120)),
        fnv(trajectory_words(noisy, 0..6, 120)),
    ];
    assert_eq!(
        got, TRAJECTORY_HASH_BEFORE,
        "the env moved with sensing off"
    );
    assert!(SensingConfig::default().is_off());
}

use tsd_sim::{Vec2, World};

/// An env in the 6 m SLE with `sensing`, the robot at `robot` heading +x, the box out of the
/// way in a corner and the goal at the centre.
fn placed(sensing: SensingConfig, robot: Vec2) -> PushEnv {
    let cfg = EnvConfig {
        sensing,
        ..EnvConfig::default()
    };
    let mut env = PushEnv::sle(6.0, cfg).unwrap();
    env.set_state(Vec2::new(0.6, 0.6), 0.0, robot, 0.0, Vec2::new(3.0, 5.0))
        .unwrap();
    env
}

/// `scans` scans of the standing env (each goal move re-observes).
fn scans(env: &mut PushEnv, scans: usize) -> Vec<Vec<f32>> {
    let goal = env.goal();
    (0..scans)
        .map(|_| {
            env.set_goal(goal).unwrap();
            env.lidar_ranges().to_vec()
        })
        .collect()
}

fn mean_std(xs: &[f32]) -> (f32, f32) {
    let n = xs.len() as f32;
    let m = xs.iter().sum::<f32>() / n;
    let v = xs.iter().map(|x| (x - m) * (x - m)).sum::<f32>() / n;
    (m, v.sqrt())
}

#[test]
fn range_noise_has_the_stated_sigma_and_stays_in_the_lidar_range() {
    let cond = SensingConfig {
        range_noise_floor_m: 0.01,
        range_noise_fraction: 0.02,
        ..SensingConfig::default()
    };
    // Near the left wall: ranges from 0.4 m (σ = 1 cm, the floor) to 3.5 m (σ = 2 %).
    let robot = Vec2::new(0.4, 2.5);
    let ideal = placed(SensingConfig::default(), robot)
        .lidar_ranges()
        .to_vec();
    let mut env = placed(cond, robot);
    let all = scans(&mut env, 600);
    let (lo, hi) = (0.12, 3.5);
    let mut checked = 0;
    for (i, &r) in ideal.iter().enumerate() {
        let beam: Vec<f32> = all.iter().map(|s| s[i]).collect();
        assert!(
            beam.iter().all(|x| (lo..=hi).contains(x)),
            "beam {i} left the range"
        );
        if r >= hi {
            assert!(
                beam.iter().all(|&x| x == hi),
                "beam {i} with no hit must read the maximum"
            );
            continue;
        }
        if r > hi - 0.3 {
            continue; // the clamp at the maximum would cut the spread
        }
        let sigma = (0.01f32).max(0.02 * r);
        let (m, s) = mean_std(&beam);
        assert!(
            (m - r).abs() < 4.0 * sigma / (beam.len() as f32).sqrt() + 1e-4,
            "beam {i}: mean {m}, true {r}"
        );
        assert!(
            (s / sigma - 1.0).abs() < 0.12,
            "beam {i} at {r} m: σ {s}, want {sigma}"
        );
        checked += 1;
    }
    assert!(checked >= 10, "only {checked} beams checked");
    // Both regimes of the formula were seen: the floor and the fraction.
    assert!(ideal.iter().any(|&r| r < 0.5) && ideal.iter().any(|&r| (1.5..3.0).contains(&r)));
}

#[test]
fn lost_returns_read_the_maximum_range_at_the_stated_rate() {
    let p = 0.1;
    let cond = SensingConfig {
        dropout_prob: p,
        ..SensingConfig::default()
    };
    let robot = Vec2::new(1.0, 2.5);
    let ideal = placed(SensingConfig::default(), robot)
        .lidar_ranges()
        .to_vec();
    let mut env = placed(cond, robot);
    let (mut lost, mut hits) = (0usize, 0usize);
    for s in scans(&mut env, 2000) {
        for (got, want) in s.iter().zip(&ideal) {
            if *want < 3.5 {
                hits += 1;
                if *got == 3.5 {
                    lost += 1;
                } else {
                    assert_eq!(got, want, "a kept return must be the ideal one");
                }
            }
        }
    }
    let rate = lost as f64 / hits as f64;
    // Binomial: σ = sqrt(p(1−p)/n) ≈ 0.0015 at n ≈ 40 000.
    assert!(
        (rate - p as f64).abs() < 0.01,
        "lost {rate} of {hits} returns, want {p}"
    );
}

#[test]
fn angular_jitter_casts_each_beam_within_the_stated_angle() {
    let j = 0.3f32;
    let cond = SensingConfig {
        angle_jitter_rad: j,
        ..SensingConfig::default()
    };
    // At the centre of the 6 m square, beams 0, 6, 12 and 18 (±x, ±y) meet walls 3 m away
    // head on: a beam cast δ off reads 3 / cos δ.
    let mut env = placed(cond, Vec2::new(3.0, 3.0));
    let mut deltas = Vec::new();
    for s in scans(&mut env, 500) {
        for i in [0, 6, 12, 18] {
            let d = (3.0 / s[i]).clamp(-1.0, 1.0).acos();
            deltas.push(d);
        }
    }
    let max = deltas.iter().copied().fold(0.0, f32::max);
    let (m, _) = mean_std(&deltas);
    assert!(max <= j + 0.01, "a beam was cast {max} rad off, jitter {j}");
    assert!(max > 0.9 * j, "the jitter never reached its bound: {max}");
    // |δ| with δ ~ U(±j) has mean j/2.
    assert!((m - 0.5 * j).abs() < 0.02, "mean |δ| {m}, want {}", 0.5 * j);
    // Without jitter these beams read 3 m.
    let ideal = placed(SensingConfig::default(), Vec2::new(3.0, 3.0));
    assert!((ideal.lidar_ranges()[0] - 3.0).abs() < 1e-4);
}

/// The robot's displacement and turn over one step of `action` from the centre of the SLE.
fn one_step(cond: &SensingConfig, action: usize) -> (f32, f32) {
    let mut env = placed(cond.clone(), Vec2::new(3.0, 3.0));
    env.step(action).unwrap();
    let i = env.info();
    (
        (i.robot_pos - Vec2::new(3.0, 3.0)).length(),
        i.robot_heading_rad,
    )
}

#[test]
fn velocity_tracking_executes_less_than_the_command() {
    let cond = SensingConfig {
        velocity_scale_min: 0.5,
        velocity_scale_max: 0.8,
        ..SensingConfig::default()
    };
    let (full_d, _) = one_step(&SensingConfig::default(), 0);
    let (_, full_turn) = one_step(&SensingConfig::default(), 3);
    assert!((full_d - 0.06).abs() < 2e-3 && (full_turn - 0.2).abs() < 2e-3);
    let mut env = placed(cond, Vec2::new(3.0, 3.0));
    let mut factors = Vec::new();
    for k in 0..40 {
        let before = env.info();
        let action = if k % 2 == 0 { 0 } else { 3 };
        env.step(action).unwrap();
        let after = env.info();
        let f = if action == 0 {
            (after.robot_pos - before.robot_pos).length() / full_d
        } else {
            (after.robot_heading_rad - before.robot_heading_rad) / full_turn
        };
        assert!(
            (0.5 - 0.02..=0.8 + 0.02).contains(&f),
            "step {k}: executed {f} of the command"
        );
        factors.push(f);
    }
    let (m, s) = mean_std(&factors);
    assert!(s > 0.03, "the factor is drawn each step: σ {s}");
    assert!((m - 0.65).abs() < 0.05, "mean factor {m}");
}

#[test]
fn a_delay_keeps_the_previous_command_for_the_first_part_of_the_period() {
    // The world's split step: half a period turning left, half turning right, is no turn;
    // a split of 0 is the plain step, bit for bit.
    let map = tsd_decomp::Map::square(6.0);
    for substeps in [1, 3] {
        let mut w = World::new(&map, &tsd_sim::PhysicsConfig::default(), 0.2, substeps).unwrap();
        let mut plain =
            World::new(&map, &tsd_sim::PhysicsConfig::default(), 0.2, substeps).unwrap();
        for x in [&mut w, &mut plain] {
            x.set_robot_pose(Vec2::new(3.0, 3.0), 0.0);
            x.set_box_pose(Vec2::new(1.0, 1.0), 0.0);
        }
        w.step_split((0.0, 1.0), 0.5, (0.0, -1.0));
        assert!(
            w.robot_pose().1.abs() < 1e-4,
            "{substeps} substeps: turned {}",
            w.robot_pose().1
        );
        w.step_split((0.0, 1.0), 0.25, (0.0, 0.0));
        assert!(
            (w.robot_pose().1 - 0.05).abs() < 1e-4,
            "a quarter period at 1 rad/s: {}",
            w.robot_pose().1
        );
        w.step_split((0.3, 0.0), 0.0, (0.0, 1.0));
        plain.step_split((0.0, 1.0), 0.5, (0.0, -1.0));
        plain.step_split((0.0, 1.0), 0.25, (0.0, 0.0));
        plain.step(0.0, 1.0);
        assert_eq!(
            w.robot_pose(),
            plain.robot_pose(),
            "split 0 is not the plain step"
        );
    }
    // In the env: the first step of an episode starts from a standstill, and after turning left
    // a command to turn right first keeps turning left.
    let cond = SensingConfig {
        max_delay_periods: 1.0,
        ..SensingConfig::default()
    };
    let (mut first, mut switched) = (Vec::new(), Vec::new());
    for seed in 0..60u64 {
        let mut env = PushEnv::sle(
            6.0,
            EnvConfig {
                sensing: cond.clone(),
                ..EnvConfig::default()
            },
        )
        .unwrap();
        env.reset(seed).unwrap();
        let h0 = env.info().robot_heading_rad;
        if env.step(3).unwrap().terminated {
            continue;
        }
        let h1 = env.info().robot_heading_rad;
        first.push(wrap(h1 - h0));
        if env.step(4).unwrap().terminated {
            continue;
        }
        switched.push(wrap(env.info().robot_heading_rad - h1));
    }
    // Turn of the first step: (1 − d) · 0.2 rad, d ~ U(0, 1): in [0, 0.2], mean 0.1.
    let (m1, _) = mean_std(&first);
    assert!(
        first.iter().all(|t| (-1e-3..=0.2 + 1e-3).contains(t)),
        "{first:?}"
    );
    assert!((m1 - 0.1).abs() < 0.025, "mean first turn {m1}");
    // The switching step: d · 0.2 − (1 − d) · 0.2 in [−0.2, 0.2], mean 0 (not −0.2).
    let (m2, s2) = mean_std(&switched);
    assert!(
        switched
            .iter()
            .all(|t| (-0.2 - 1e-3..=0.2 + 1e-3).contains(t)),
        "{switched:?}"
    );
    assert!(
        m2.abs() < 0.05 && s2 > 0.05,
        "switching turns: mean {m2}, σ {s2}"
    );
}

fn wrap(a: f32) -> f32 {
    let t = std::f32::consts::TAU;
    (a + std::f32::consts::PI).rem_euclid(t) - std::f32::consts::PI
}

#[test]
fn box_pose_noise_is_in_the_observation_only() {
    let cond = SensingConfig {
        box_position_noise_m: 0.05,
        box_yaw_noise_rad: 0.02,
        ..SensingConfig::default()
    };
    let cfg = |s: SensingConfig| EnvConfig {
        sensing: s,
        ..EnvConfig::default()
    };
    let mut ideal = PushEnv::sle(6.0, cfg(SensingConfig::default())).unwrap();
    let mut noisy = PushEnv::sle(6.0, cfg(cond)).unwrap();
    let n = ideal.config().n_rays;
    let (mut ex, mut ey, mut eyaw) = (Vec::new(), Vec::new(), Vec::new());
    for seed in 0..20u64 {
        ideal.reset(seed).unwrap();
        noisy.reset(seed).unwrap();
        for k in 0..60 {
            assert_eq!(
                ideal.info(),
                noisy.info(),
                "seed {seed} step {k}: the physics moved"
            );
            assert_eq!(ideal.obs()[..n], noisy.obs()[..n], "the lidar moved");
            let info = noisy.info();
            let o = &noisy.obs()[n..];
            let d = o[0] * 10.0;
            let a = info.robot_heading_rad + o[2].atan2(o[1]);
            let est = info.robot_pos + Vec2::new(a.cos(), a.sin()) * d;
            ex.push(est.x - info.box_pos.x);
            ey.push(est.y - info.box_pos.y);
            let psi4_true = 4.0 * (info.box_yaw_rad - info.robot_heading_rad);
            let psi4 = o[7].atan2(o[6]);
            eyaw.push(wrap(psi4 - psi4_true) / 4.0);
            let action = (k * 3 + seed as usize) % 5;
            let (ra, rb) = (ideal.step(action).unwrap(), noisy.step(action).unwrap());
            assert_eq!(ra.reward, rb.reward, "the reward uses the true pose");
            if ra.terminated || ra.truncated {
                break;
            }
        }
    }
    for (name, e, want) in [("x", &ex, 0.05), ("y", &ey, 0.05), ("yaw", &eyaw, 0.02)] {
        let (m, s) = mean_std(e);
        assert!((s / want - 1.0).abs() < 0.15, "{name}: σ {s}, want {want}");
        assert!(m.abs() < 0.2 * want, "{name}: biased by {m}");
    }
}

#[test]
fn every_condition_is_seeded_and_reproducible_and_the_placements_do_not_move() {
    let real = SensingConfig::realistic();
    let words = |s: SensingConfig, seeds| {
        trajectory_words(
            EnvConfig {
                sensing: s,
                ..EnvConfig::default()
            },
            seeds,
            80,
        )
    };
    assert_eq!(
        words(real.clone(), 0..4),
        words(real.clone(), 0..4),
        "same seed, other observations"
    );
    assert_ne!(words(real.clone(), 0..2), words(real.clone(), 2..4));
    assert_ne!(
        words(real.clone(), 0..4),
        words(SensingConfig::default(), 0..4)
    );
    // The placement's stream is apart from the sensing one.
    let mut a = PushEnv::sle(6.0, EnvConfig::default()).unwrap();
    let mut b = PushEnv::sle(
        6.0,
        EnvConfig {
            sensing: real,
            ..EnvConfig::default()
        },
    )
    .unwrap();
    for seed in 0..20 {
        a.reset(seed).unwrap();
        b.reset(seed).unwrap();
        assert_eq!(
            a.info(),
            b.info(),
            "seed {seed}: the placement moved with sensing on"
        );
    }
}

#[test]
fn each_example_file_is_one_condition_and_together_they_are_realistic() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/sensing");
    let real = SensingConfig::realistic();
    let mut merged = SensingConfig::default();
    for name in [
        "range_noise",
        "dropout",
        "jitter",
        "delay",
        "velocity",
        "box_pose",
    ] {
        let path = dir.join(format!("{name}.toml"));
        let c = SensingConfig::resolve(path.to_str().unwrap()).unwrap();
        assert!(!c.is_off(), "{name} turns nothing on");
        // The box filter belongs to the box-pose condition.
        let on = [c.lidar_on(), c.actuation_on(), c.box_pose_on()];
        assert!(
            !c.box_filter_on() || c.box_pose_on(),
            "{name}: a filter alone"
        );
        assert_eq!(on.iter().filter(|x| **x).count(), 1, "{name}: {c:?}");
        let d = SensingConfig::default();
        macro_rules! take {
            ($($f:ident),*) => {$(
                if c.$f != d.$f {
                    assert_eq!(merged.$f, d.$f, "{name} sets {} again", stringify!($f));
                    merged.$f = c.$f;
                }
            )*};
        }
        take!(
            range_noise_floor_m,
            range_noise_fraction,
            dropout_prob,
            angle_jitter_rad,
            max_delay_periods,
            velocity_scale_min,
            velocity_scale_max,
            box_position_noise_m,
            box_yaw_noise_rad,
            box_filter_alpha,
            box_filter_beta
        );
    }
    assert_eq!(
        merged, real,
        "the six files together are not the realistic set"
    );
}

/// One episode's words of [`trajectory_words`].
fn episode_words(cfg: &EnvConfig, seed: u64) -> Vec<u32> {
    trajectory_words(cfg.clone(), seed..seed + 1, 60)
}

#[test]
fn mixed_runs_half_of_the_episodes_clean_and_the_others_realistic() {
    let with = |s: SensingConfig| EnvConfig {
        sensing: s,
        ..EnvConfig::default()
    };
    let (clean, real, mixed) = (
        with(SensingConfig::default()),
        with(SensingConfig::realistic()),
        with(SensingConfig::resolve("mixed").unwrap()),
    );
    let mut off = 0;
    for seed in 0..40u64 {
        let m = episode_words(&mixed, seed);
        let c = episode_words(&clean, seed);
        if m == c {
            off += 1;
        } else {
            // A perturbed episode is not the clean one (and the stream it draws from is the
            // episode's: the same seed gives the same episode).
            assert_eq!(m, episode_words(&mixed, seed), "seed {seed}");
            assert_ne!(m, c);
        }
    }
    assert!((10..=30).contains(&off), "{off} of 40 episodes clean");
    // Every episode off, or never off: the clean env and `realistic`'s conditions.
    let always_off = with(SensingConfig {
        episode_off_prob: 1.0,
        ..SensingConfig::realistic()
    });
    for seed in 0..5u64 {
        assert_eq!(
            episode_words(&always_off, seed),
            episode_words(&clean, seed)
        );
    }
    assert_ne!(episode_words(&real, 1), episode_words(&clean, 1));
    let bad = SensingConfig {
        episode_off_prob: 1.5,
        ..SensingConfig::default()
    };
    assert!(bad
        .validate()
        .unwrap_err()
        .to_string()
        .contains("episode_off_prob"));
}

/// The box's estimated position error (estimate − truth, m) and its position, from the
/// observation (robot frame, distance scale 10 m).
fn box_error(env: &PushEnv) -> Vec2 {
    let n = env.config().n_rays;
    let info = env.info();
    let o = &env.obs()[n..];
    let a = info.robot_heading_rad + o[2].atan2(o[1]);
    info.robot_pos + Vec2::new(a.cos(), a.sin()) * (o[0] * 10.0) - info.box_pos
}

#[test]
fn the_box_filter_smooths_the_estimate_once_per_period() {
    let raw = SensingConfig {
        box_position_noise_m: 0.05,
        ..SensingConfig::default()
    };
    let filtered = SensingConfig {
        box_filter_alpha: 0.3,
        box_filter_beta: 0.05,
        ..raw.clone()
    };
    let spread = |s: SensingConfig| {
        let mut env = PushEnv::sle(
            6.0,
            EnvConfig {
                sensing: s,
                ..EnvConfig::default()
            },
        )
        .unwrap();
        let mut e = Vec::new();
        for seed in 0..20u64 {
            env.reset(seed).unwrap();
            let start = env.info().box_pos;
            for _ in 0..80 {
                // Turning in place: the box stands still.
                env.step(3).unwrap();
                e.push(box_error(&env).x);
                // Observing again in the same period (the runner moving the goal) shows the
                // same estimate and does not update the filter.
                let before = env.obs().to_vec();
                let goal = env.info().goal;
                env.set_goal(goal).unwrap();
                assert_eq!(env.obs(), &before[..], "seed {seed}: a second estimate");
            }
            assert_eq!(env.info().box_pos, start, "seed {seed}: the box moved");
        }
        mean_std(&e)
    };
    let (m_raw, s_raw) = spread(raw);
    let (m_f, s_f) = spread(filtered);
    assert!((s_raw / 0.05 - 1.0).abs() < 0.15, "raw σ {s_raw}");
    // The steady-state σ of an α-β filter with α 0.3, β 0.05 on white noise is about 0.5 of
    // the noise's (the first periods of each episode, before it settles, add a little).
    assert!(
        s_f < 0.65 * s_raw && s_f > 0.35 * s_raw,
        "filtered σ {s_f}, raw {s_raw}"
    );
    assert!(
        m_raw.abs() < 0.01 && m_f.abs() < 0.01,
        "biased: {m_raw}, {m_f}"
    );
}

#[test]
fn a_filter_without_its_position_gain_or_out_of_range_is_refused() {
    for (c, field) in [
        (
            SensingConfig {
                box_filter_beta: 0.05,
                ..SensingConfig::default()
            },
            "box_filter_beta",
        ),
        (
            SensingConfig {
                box_filter_alpha: 1.5,
                ..SensingConfig::default()
            },
            "box_filter_alpha",
        ),
        (
            SensingConfig {
                box_filter_alpha: 0.3,
                box_filter_beta: f32::NAN,
                ..SensingConfig::default()
            },
            "box_filter_beta",
        ),
    ] {
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains(field), "{e}");
        assert!(PushEnv::sle(
            6.0,
            EnvConfig {
                sensing: c,
                ..EnvConfig::default()
            }
        )
        .is_err());
    }
    // Configurations without the filter read and write as before (a model's metadata).
    let text = toml::to_string(&SensingConfig::default()).unwrap();
    assert!(!text.contains("box_filter"), "{text}");
    assert!(toml::to_string(&SensingConfig::realistic())
        .unwrap()
        .contains("box_filter_alpha = 0.3"));
}
