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
