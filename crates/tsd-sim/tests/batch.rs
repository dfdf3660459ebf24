//! A batch of envs equals the same envs stepped one by one.

use tsd_sim::{AutoReset, BatchEnv, EnvConfig, Environment, PushEnv};

fn cfg() -> EnvConfig {
    EnvConfig {
        max_steps: 40,
        ..EnvConfig::default()
    }
}

#[test]
fn a_batch_equals_n_single_envs_with_next_step_autoreset() {
    let n = 5;
    let envs: Vec<_> = (0..n).map(|_| PushEnv::sle(6.0, cfg()).unwrap()).collect();
    let mut batch = BatchEnv::new(envs, AutoReset::NextStep).unwrap();
    let mut singles: Vec<_> = (0..n).map(|_| PushEnv::sle(6.0, cfg()).unwrap()).collect();
    let base = 1000;
    batch.reset(base).unwrap();
    let dim = batch.obs_dim();
    let mut obs = vec![vec![0.0; dim]; n];
    let mut episode = vec![0u64; n];
    let mut ended = vec![false; n];
    for (i, e) in singles.iter_mut().enumerate() {
        Environment::reset(e, base + i as u64, &mut obs[i]).unwrap();
        assert_eq!(
            batch.obs()[i * dim..(i + 1) * dim],
            obs[i][..],
            "env {i}: first observation"
        );
    }
    let mut resets_seen = 0;
    for t in 0..150 {
        let actions: Vec<usize> = (0..n).map(|i| (t * 3 + i * 5 + t / 4) % 5).collect();
        batch.step(&actions).unwrap();
        for i in 0..n {
            let (reward, term, trunc, reset) = if ended[i] {
                episode[i] += 1;
                let seed = base + i as u64 + episode[i] * n as u64;
                Environment::reset(&mut singles[i], seed, &mut obs[i]).unwrap();
                ended[i] = false;
                (0.0, false, false, true)
            } else {
                let o = Environment::step(&mut singles[i], actions[i], &mut obs[i]).unwrap();
                ended[i] = o.terminated || o.truncated;
                (o.reward, o.terminated, o.truncated, false)
            };
            resets_seen += usize::from(reset);
            assert_eq!(
                batch.obs()[i * dim..(i + 1) * dim],
                obs[i][..],
                "step {t} env {i}: observation"
            );
            assert_eq!(batch.rewards()[i], reward, "step {t} env {i}: reward");
            assert_eq!(batch.terminated()[i], term, "step {t} env {i}: terminated");
            assert_eq!(batch.truncated()[i], trunc, "step {t} env {i}: truncated");
            assert_eq!(batch.was_reset()[i], reset, "step {t} env {i}: was_reset");
        }
    }
    assert!(
        resets_seen >= n,
        "every env was reset at least once ({resets_seen} resets)"
    );
}

#[test]
fn a_batch_refuses_the_wrong_number_of_actions() {
    let envs: Vec<_> = (0..2).map(|_| PushEnv::sle(6.0, cfg()).unwrap()).collect();
    let mut batch = BatchEnv::new(envs, AutoReset::Disabled).unwrap();
    batch.reset(0).unwrap();
    assert!(batch.step(&[0]).is_err());
    assert!(
        BatchEnv::<PushEnv>::new(vec![], AutoReset::NextStep).is_err(),
        "an empty batch is refused"
    );
}

/// Step `batch` with a fixed action pattern for `steps` steps, recording every observation and
/// outcome.
fn trace(batch: &mut BatchEnv<PushEnv>, steps: usize) -> Vec<(Vec<f32>, Vec<tsd_sim::EnvStep>)> {
    let n = batch.len();
    batch.reset(7).unwrap();
    (0..steps)
        .map(|t| {
            let actions: Vec<usize> = (0..n).map(|i| (t * 7 + i * 3 + t / 5) % 5).collect();
            batch.step(&actions).unwrap();
            (batch.obs().to_vec(), batch.outcomes().to_vec())
        })
        .collect()
}

#[test]
fn the_number_of_threads_does_not_change_a_batch_run() {
    let make = |threads| {
        let envs: Vec<_> = (0..12).map(|_| PushEnv::sle(6.0, cfg()).unwrap()).collect();
        let mut b = BatchEnv::new(envs, AutoReset::NextStep).unwrap();
        b.set_threads(threads);
        b
    };
    let one = trace(&mut make(1), 120);
    let three = trace(&mut make(3), 120);
    assert!(
        one.iter().flat_map(|(_, o)| o).any(|o| o.was_reset),
        "the run includes automatic resets"
    );
    assert_eq!(one, three, "1 and 3 threads differ");
}

#[test]
fn with_autoreset_disabled_an_ended_env_sits_out_until_the_caller_resets_it() {
    let envs: Vec<_> = (0..3).map(|_| PushEnv::sle(6.0, cfg()).unwrap()).collect();
    let mut batch = BatchEnv::new(envs, AutoReset::Disabled).unwrap();
    batch.set_step_limit(Some(5));
    batch.reset_envs(&[Some(1), Some(2), None]).unwrap();
    assert!(batch.needs_reset(2), "env 2 was never reset");
    let mut single = PushEnv::sle(6.0, cfg()).unwrap();
    let mut obs = vec![0.0; batch.obs_dim()];
    Environment::reset(&mut single, 1, &mut obs).unwrap();
    for t in 1..=5u64 {
        batch.step(&[1, 1, 1]).unwrap();
        let o = Environment::step(&mut single, 1, &mut obs).unwrap();
        let out = batch.outcomes();
        assert!(!out[2].active, "step {t}: the unreset env 2 sat out");
        assert_eq!(out[0].episode_steps, t);
        assert_eq!(out[0].reward, o.reward, "step {t}: env 0 is the single env");
        assert_eq!(batch.obs()[..obs.len()], obs[..], "step {t}: observation");
        assert!(
            !o.terminated,
            "step {t}: seed 1 must run 5 steps without ending"
        );
    }
    let out = batch.outcomes()[0];
    assert!(
        out.truncated && out.ended(),
        "the batch's step limit cut the episode"
    );
    let kept = batch.obs().to_vec();
    batch.step(&[0, 0, 0]).unwrap();
    assert!(!batch.outcomes()[0].active, "an ended env sits out");
    assert_eq!(batch.obs(), &kept[..], "nothing moved");
    let before_1 = batch.obs()[batch.obs_dim()..].to_vec();
    batch.reset_envs(&[Some(9), None, None]).unwrap();
    assert!(batch.was_reset()[0] && !batch.needs_reset(0));
    assert_eq!(
        batch.obs()[batch.obs_dim()..],
        before_1[..],
        "reset_envs leaves the other envs as they are"
    );
    Environment::reset(&mut single, 9, &mut obs).unwrap();
    assert_eq!(
        batch.obs()[..obs.len()],
        obs[..],
        "env 0 restarted from seed 9"
    );
}

#[test]
fn next_step_resets_use_the_callers_seeds_when_given() {
    let envs: Vec<_> = (0..2).map(|_| PushEnv::sle(6.0, cfg()).unwrap()).collect();
    let mut batch = BatchEnv::new(envs, AutoReset::NextStep).unwrap();
    // A fresh batch has not started: its first step resets every env.
    batch.step_seeded(&[0, 0], &[40, 41]).unwrap();
    assert_eq!(batch.was_reset(), &[true, true]);
    let mut single = PushEnv::sle(6.0, cfg()).unwrap();
    let mut obs = vec![0.0; batch.obs_dim()];
    Environment::reset(&mut single, 41, &mut obs).unwrap();
    assert_eq!(
        batch.obs()[batch.obs_dim()..],
        obs[..],
        "env 1 from seed 41"
    );
    assert!(
        batch.step_seeded(&[0, 0], &[1]).is_err(),
        "one seed per env is required"
    );
}
