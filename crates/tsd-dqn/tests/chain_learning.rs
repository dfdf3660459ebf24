//! The DQN learns the optimal policy of a toy chain MDP, deterministically.

mod common;

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use tsd_dqn::toy::ChainEnv;
use tsd_dqn::{train, DqnConfig, NoHooks, StopReason, TrainHooks, TrainUnit, Trainer};

fn chain(_: usize) -> tsd_sim::Result<ChainEnv> {
    Ok(ChainEnv::new(8, 40))
}

fn one_hot(s: usize) -> Vec<f32> {
    let mut o = vec![0.0; 8];
    o[s] = 1.0;
    o
}

#[test]
fn dqn_learns_to_always_go_right_on_the_chain() {
    let cfg = common::chain_config(1);
    let report = train(chain, &cfg, &mut NoHooks).expect("training runs");
    assert_eq!(
        report.stop_reason,
        StopReason::Solved,
        "not solved: {:?}",
        report.evals
    );
    let test = report.test.expect("a final test runs after solving");
    assert_eq!(
        test.success_rate, 1.0,
        "greedy test must always succeed: {test:?}"
    );
    for s in 0..7 {
        let mut q = vec![0.0; 2];
        report.network.q_values(&one_hot(s), &mut q).unwrap();
        assert!(q[1] > q[0], "state {s}: right must beat left, q = {q:?}");
    }
    // Q*(6, right) = 1 (reward on arrival, terminal).
    let mut q = vec![0.0; 2];
    report.network.q_values(&one_hot(6), &mut q).unwrap();
    assert!(
        (q[1] - 1.0).abs() < 0.2,
        "Q(6, right) should be near 1, got {}",
        q[1]
    );
}

#[test]
fn paper_style_episode_loop_learns_the_chain() {
    let cfg = DqnConfig {
        num_envs: 1,
        train_unit: TrainUnit::Episode,
        train_frequency: 1,
        gradient_steps: 20,
        target_network_frequency: 32,
        exploration_unit: tsd_dqn::ExplorationUnit::Episodes,
        max_episodes: 400,
        total_timesteps: 0,
        exploration_fraction: 0.25,
        ..common::chain_config(2)
    };
    let report = train(chain, &cfg, &mut NoHooks).expect("training runs");
    assert_eq!(
        report.stop_reason,
        StopReason::Solved,
        "not solved: {:?}",
        report.evals
    );
    assert!(report.gradient_steps > 0, "no gradient step ran");
    assert_eq!(
        report.gradient_steps % 20,
        0,
        "gradient steps must come in blocks of 20 per episode"
    );
}

#[test]
fn same_seed_gives_the_same_network() {
    let cfg = DqnConfig {
        total_timesteps: 1_500,
        test_episodes: 0,
        ..common::chain_config(5)
    };
    let a = train(chain, &cfg, &mut NoHooks).unwrap();
    let b = train(chain, &cfg, &mut NoHooks).unwrap();
    assert_eq!(a.env_steps, b.env_steps);
    assert_eq!(
        a.network.params(),
        b.network.params(),
        "two runs with one seed must end with identical weights"
    );
    let c = train(
        chain,
        &DqnConfig {
            seed: 6,
            ..cfg.clone()
        },
        &mut NoHooks,
    )
    .unwrap();
    assert_ne!(
        a.network.params(),
        c.network.params(),
        "another seed must differ"
    );
}

#[derive(Default)]
struct Recorder {
    episodes: Vec<u64>,
    epsilons: Vec<(u64, f32)>,
    evals: usize,
}

impl TrainHooks for Recorder {
    fn on_episode(&mut self, p: &tsd_dqn::Progress) {
        self.episodes.push(p.episodes);
        self.epsilons.push((p.env_steps, p.epsilon));
    }
    fn on_eval(&mut self, _r: &tsd_dqn::EvalRecord) {
        self.evals += 1;
    }
}

#[test]
fn hooks_see_every_episode_and_epsilon_follows_its_schedule() {
    let cfg = DqnConfig {
        total_timesteps: 2_000,
        test_episodes: 0,
        success_threshold: 1.0,
        eval_every_episodes: 10_000,
        ..common::chain_config(3)
    };
    let mut rec = Recorder::default();
    let report = train(chain, &cfg, &mut rec).unwrap();
    assert_eq!(report.stop_reason, StopReason::Budget);
    assert_eq!(
        rec.episodes.len() as u64,
        report.episodes,
        "one hook call per episode"
    );
    assert!(
        rec.episodes.windows(2).all(|w| w[1] == w[0] + 1),
        "episodes counted in order"
    );
    let duration = 0.3 * 2_000.0;
    for &(steps, eps) in &rec.epsilons {
        let expected = (1.0 - (steps as f32 / duration).min(1.0) * 0.95).max(0.05);
        assert!(
            (eps - expected).abs() < 1e-4,
            "at {steps} steps epsilon {eps}, expected {expected}"
        );
    }
    assert_eq!(rec.evals, 0, "no evaluation was due");
}

#[test]
fn stop_flag_interrupts_training_without_a_test() {
    let cfg = common::chain_config(4);
    let mut t = Trainer::new(chain, &cfg).unwrap();
    let flag = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(true));
    t.set_stop_flag(flag);
    let report = t.run(&mut NoHooks).unwrap();
    assert_eq!(report.stop_reason, StopReason::Interrupted);
    assert_eq!(
        report.env_steps, 0,
        "a raised flag stops before the first step"
    );
    assert!(report.test.is_none(), "an interrupted run skips the test");
}

#[test]
fn parallel_env_stepping_gives_the_same_run_as_sequential() {
    let cfg = DqnConfig {
        num_envs: 4,
        total_timesteps: 1_200,
        test_episodes: 0,
        ..common::chain_config(8)
    };
    let seq = train(chain, &cfg, &mut NoHooks).unwrap();
    let par = train(
        chain,
        &DqnConfig {
            parallel_envs: true,
            ..cfg.clone()
        },
        &mut NoHooks,
    )
    .unwrap();
    assert_eq!(
        seq.episodes, par.episodes,
        "parallel stepping changed the episodes"
    );
    assert_eq!(
        seq.network.params(),
        par.network.params(),
        "parallel stepping must not change the run"
    );
}

/// The chain, whose successes do not count (the reward and the end stay) in episodes with a
/// seed divisible by 10 (so that no evaluation of 10 episodes reaches the 1.0 threshold and
/// the run goes on) and in every episode once all envs together have started `until`
/// (so that later evaluations report 0 and the run ends below its best).
struct Fading {
    inner: ChainEnv,
    seed: u64,
    started: Arc<AtomicU64>,
    until: u64,
}

impl tsd_sim::Environment for Fading {
    fn obs_dim(&self) -> usize {
        self.inner.obs_dim()
    }
    fn n_actions(&self) -> usize {
        self.inner.n_actions()
    }
    fn reset(&mut self, seed: u64, obs: &mut [f32]) -> tsd_sim::Result<()> {
        self.started.fetch_add(1, Ordering::Relaxed);
        self.seed = seed;
        self.inner.reset(seed, obs)
    }
    fn step(&mut self, action: usize, obs: &mut [f32]) -> tsd_sim::Result<tsd_sim::StepOutcome> {
        let mut o = self.inner.step(action, obs)?;
        o.success &=
            !self.seed.is_multiple_of(10) && self.started.load(Ordering::Relaxed) < self.until;
        Ok(o)
    }
}

#[test]
fn with_keep_best_the_report_names_the_evaluation_of_the_kept_network() {
    let started = Arc::new(AtomicU64::new(0));
    let cfg = DqnConfig {
        keep_best: true,
        total_timesteps: 4_000,
        eval_every_episodes: 20,
        test_episodes: 0,
        ..common::chain_config(0)
    };
    let make = |_| {
        Ok(Fading {
            inner: ChainEnv::new(8, 40),
            seed: 0,
            started: Arc::clone(&started),
            until: 150,
        })
    };
    let report = train(make, &cfg, &mut NoHooks).expect("training runs");
    let evals: Vec<_> = report
        .evals
        .iter()
        .filter(|e| e.kind == tsd_dqn::EvalKind::Eval)
        .map(|e| e.result.clone())
        .collect();
    // The kept network is the first one with the best success rate (a later tie does not
    // replace it).
    let best = evals
        .iter()
        .fold(None::<&tsd_dqn::EvalResult>, |b, e| match b {
            Some(b) if b.success_rate >= e.success_rate => Some(b),
            _ => Some(e),
        })
        .expect("evaluations ran");
    assert!(best.success_rate > 0.0, "nothing to keep: {evals:?}");
    assert_eq!(
        evals.last().map(|e| e.success_rate),
        Some(0.0),
        "the last evaluation must be below the best for the test to mean anything: {evals:?}"
    );
    assert_eq!(
        report.final_eval.as_ref(),
        Some(best),
        "all evaluations: {evals:?}"
    );
}

/// One constant observation; action 0 ends the episode, action 1 goes on (to the step limit).
/// A fixed network acting greedily therefore gives every episode the same length (1 or the
/// limit), where random actions give lengths 1, 2, 3, … with probabilities ½, ¼, ⅛, …
struct StopOrGo;

impl tsd_sim::Environment for StopOrGo {
    fn obs_dim(&self) -> usize {
        1
    }
    fn n_actions(&self) -> usize {
        2
    }
    fn reset(&mut self, _seed: u64, obs: &mut [f32]) -> tsd_sim::Result<()> {
        obs[0] = 1.0;
        Ok(())
    }
    fn step(&mut self, action: usize, obs: &mut [f32]) -> tsd_sim::Result<tsd_sim::StepOutcome> {
        obs[0] = 1.0;
        Ok(tsd_sim::StepOutcome {
            reward: 0.0,
            terminated: action == 0,
            truncated: false,
            success: false,
        })
    }
}

#[derive(Default)]
struct Lengths(Vec<u64>);

impl TrainHooks for Lengths {
    fn on_episode(&mut self, p: &tsd_dqn::Progress) {
        self.0.push(p.episode_length);
    }
}

#[test]
fn greedy_episodes_act_greedily_where_the_rest_explore() {
    // ε = 1 throughout and no learning (the memory never reaches `learning_starts`): only the
    // greedy episodes follow the (fixed) network.
    let modal_share = |share: f32| {
        let cfg = DqnConfig {
            start_e: 1.0,
            end_e: 1.0,
            learning_starts: 1_000_000,
            max_episode_steps: 20,
            exploration_unit: tsd_dqn::ExplorationUnit::Episodes,
            total_timesteps: 0,
            max_episodes: 400,
            eval_every_episodes: 100_000,
            test_episodes: 0,
            num_envs: 1,
            greedy_episodes: share,
            ..common::chain_config(5)
        };
        let mut lengths = Lengths::default();
        train(|_| Ok(StopOrGo), &cfg, &mut lengths).expect("training runs");
        assert_eq!(lengths.0.len(), 400);
        let mut counts = std::collections::BTreeMap::new();
        for l in &lengths.0 {
            *counts.entry(*l).or_insert(0usize) += 1;
        }
        *counts.values().max().unwrap() as f64 / 400.0
    };
    let (none, most) = (modal_share(0.0), modal_share(0.95));
    assert!(
        none < 0.7,
        "without greedy episodes the lengths vary: modal share {none}"
    );
    assert!(
        most > 0.9,
        "with 95 % greedy episodes they repeat: modal share {most}"
    );
}
