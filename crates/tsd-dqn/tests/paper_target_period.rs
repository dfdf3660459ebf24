//! The cause of the `paper` preset's divergence (docs/results.md, "The paper preset"): with the
//! target network copied every 32 gradient *iterations*, the paper's update (MSE, lr 1e-3,
//! γ = 0.99, batch 512, no double DQN, no clipping) drives Q far above anything the SLE's
//! rewards allow, on a fixed memory of random-policy transitions; copied every 32 *training
//! rounds* (the reading the preset now uses) it stays within the bound. The same happens in
//! PyTorch (scripts/dqn_reference.py), so it is the recipe, not a defect of the update.
//!
//! Scaled to run in seconds: 20 iterations per round instead of 200 and a 2 × 64 network.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tsd_dqn::{DqnConfig, Learner, QNetwork, ReplayBuffer};
use tsd_sim::{EnvConfig, Environment, PushEnv};

/// No policy's return in the SLE exceeds this: +1 for success plus at most
/// (0.3 m/s · 0.2 s) · (w_o + w_r) = 0.066 of progress per step, summed with γ = 0.99.
const Q_BOUND: f32 = 1.0 + 0.066 / (1.0 - 0.99);

fn random_memory(steps: usize) -> ReplayBuffer {
    let mut env = PushEnv::sle(6.0, EnvConfig::default()).expect("the 6 m SLE");
    let d = Environment::obs_dim(&env);
    let mut rb = ReplayBuffer::new(steps, d).expect("a replay memory");
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let (mut obs, mut next) = (vec![0.0; d], vec![0.0; d]);
    let mut episode = 0;
    Environment::reset(&mut env, episode, &mut obs).unwrap();
    for _ in 0..steps {
        let a = rng.random_range(0..Environment::n_actions(&env));
        let out = Environment::step(&mut env, a, &mut next).unwrap();
        rb.push(&obs, a, out.reward, &next, out.terminated).unwrap();
        if out.terminated || out.truncated {
            episode += 1;
            Environment::reset(&mut env, episode, &mut obs).unwrap();
        } else {
            obs.copy_from_slice(&next);
        }
    }
    rb
}

/// The largest mean Q of the minibatch's chosen actions over `steps` gradient steps of the
/// paper's update with the target copied every `period` steps.
fn peak_mean_q(rb: &ReplayBuffer, period: u64, steps: u64) -> f32 {
    let cfg = DqnConfig {
        hidden: vec![64, 64],
        target_network_frequency: period,
        ..DqnConfig::paper()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let net = QNetwork::new(rb.obs_dim(), &cfg.hidden, 5, &mut rng).unwrap();
    let mut learner = Learner::new(net, &cfg);
    let mut batch = Default::default();
    let mut peak = f32::NEG_INFINITY;
    for step in 0..steps {
        rb.sample_into(cfg.batch_size, &mut rng, &mut batch)
            .unwrap();
        let s = learner.update(&batch).unwrap();
        if std::env::var_os("TSD_TRACE").is_some() && step % 200 == 0 {
            eprintln!(
                "period {period} step {step}: loss {} mean Q {}",
                s.loss, s.mean_q
            );
        }
        peak = peak.max(s.mean_q);
        if !s.mean_q.is_finite() {
            return f32::INFINITY;
        }
    }
    peak
}

#[test]
fn a_target_period_of_32_iterations_diverges_and_32_rounds_does_not() {
    let rb = random_memory(3_000);
    // 6 copies of the slow target; 125 of the fast one.
    let (per_round, steps) = (20, 4_000);
    let fast = peak_mean_q(&rb, 32, steps);
    let slow = peak_mean_q(&rb, 32 * per_round, steps);
    eprintln!(
        "peak mean Q: period 32 → {fast}, period {} → {slow} (bound {Q_BOUND})",
        32 * per_round
    );
    assert!(
        fast > Q_BOUND,
        "a target copied every 32 iterations should drive Q past {Q_BOUND}, peaked at {fast}"
    );
    assert!(
        slow < Q_BOUND,
        "a target copied every 32 rounds should keep Q below {Q_BOUND}, peaked at {slow}"
    );
}
