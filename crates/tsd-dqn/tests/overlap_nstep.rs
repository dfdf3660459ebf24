//! The overlapped mode (`async_actor`) and n-step returns: both learn the chain, both are
//! deterministic, and the overlapped mode checkpoints, resumes and stops like the synchronous
//! one.

mod common;

use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use tsd_dqn::toy::ChainEnv;
use tsd_dqn::{train, DqnConfig, DqnError, NoHooks, StopReason, TrainUnit, Trainer};

fn chain(_: usize) -> tsd_sim::Result<ChainEnv> {
    Ok(ChainEnv::new(8, 40))
}

fn overlapped(seed: u64) -> DqnConfig {
    DqnConfig {
        async_actor: true,
        train_frequency: 2,
        gradient_steps: 2,
        ..common::chain_config(seed)
    }
}

#[test]
fn overlapped_mode_learns_the_chain() {
    let report = train(chain, &overlapped(1), &mut NoHooks).unwrap();
    assert_eq!(report.stop_reason, StopReason::Solved, "{:?}", report.evals);
    assert_eq!(report.test.unwrap().success_rate, 1.0);
    assert!(report.timings.overlapped_s > 0.0, "{:?}", report.timings);
}

#[test]
fn overlapped_mode_is_deterministic_and_differs_from_the_synchronous_run() {
    let cfg = DqnConfig {
        total_timesteps: 1_500,
        test_episodes: 0,
        parallel_envs: true,
        num_envs: 4,
        ..overlapped(3)
    };
    let a = train(chain, &cfg, &mut NoHooks).unwrap();
    let b = train(chain, &cfg, &mut NoHooks).unwrap();
    assert_eq!(a.env_steps, b.env_steps);
    assert_eq!(a.gradient_steps, b.gradient_steps);
    assert_eq!(
        a.network.params(),
        b.network.params(),
        "two overlapped runs of one seed must give the same weights"
    );
    let sync = train(
        chain,
        &DqnConfig {
            async_actor: false,
            ..cfg.clone()
        },
        &mut NoHooks,
    )
    .unwrap();
    assert_ne!(
        sync.network.params(),
        a.network.params(),
        "the overlapped schedule is not the synchronous one"
    );
}

#[test]
fn overlapped_run_resumes_from_its_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let ckpt = dir.path().join("ckpt.safetensors");
    let budget = |t| DqnConfig {
        total_timesteps: t,
        test_episodes: 0,
        eval_every_episodes: 1_000_000,
        ..overlapped(5)
    };
    let mut first = Trainer::new(chain, &budget(800)).unwrap();
    first.set_checkpoint_path(&ckpt);
    let half = first.run(&mut NoHooks).unwrap();
    assert_eq!(half.stop_reason, StopReason::Budget);
    assert_eq!(half.env_steps, 800, "the budget is met exactly");
    let mut resumed = Trainer::resume(chain, &ckpt, Some(&budget(1_600))).unwrap();
    assert_eq!(resumed.counters(), first.counters());
    assert_eq!(resumed.network().params(), first.network().params());
    assert_eq!(resumed.replay(), first.replay());
    let rest = resumed.run(&mut NoHooks).unwrap();
    assert_eq!(rest.stop_reason, StopReason::Budget);
    assert_eq!(rest.env_steps, 1_600);
    assert!(rest.gradient_steps > half.gradient_steps);
}

#[test]
fn overlapped_run_stops_on_the_flag_with_a_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let ckpt = dir.path().join("ckpt.safetensors");
    let mut t = Trainer::new(chain, &overlapped(4)).unwrap();
    t.set_stop_flag(Arc::new(AtomicBool::new(true)));
    t.set_checkpoint_path(&ckpt);
    let report = t.run(&mut NoHooks).unwrap();
    assert_eq!(report.stop_reason, StopReason::Interrupted);
    assert_eq!(report.env_steps, 0);
    assert!(report.test.is_none());
    assert!(ckpt.exists(), "stopping writes a checkpoint");
}

#[test]
fn overlapped_mode_needs_step_unit_training() {
    let cfg = DqnConfig {
        train_unit: TrainUnit::Episode,
        ..overlapped(1)
    };
    match Trainer::new(chain, &cfg) {
        Err(DqnError::Config { field, .. }) => assert_eq!(field, "async_actor"),
        other => panic!("expected a config error, got {:?}", other.err()),
    }
}

#[test]
fn n_step_returns_learn_the_chain_deterministically() {
    let cfg = DqnConfig {
        n_step: 3,
        ..common::chain_config(2)
    };
    let a = train(chain, &cfg, &mut NoHooks).unwrap();
    assert_eq!(a.stop_reason, StopReason::Solved, "{:?}", a.evals);
    assert_eq!(a.test.as_ref().unwrap().success_rate, 1.0);
    let b = train(chain, &cfg, &mut NoHooks).unwrap();
    assert_eq!(a.network.params(), b.network.params());
}

#[test]
fn n_step_out_of_range_names_its_field() {
    for text in ["n_step = 0", "n_step = 1000"] {
        match DqnConfig::from_toml_str(text) {
            Err(DqnError::Config { field, .. }) => assert_eq!(field, "n_step", "{text}"),
            other => panic!("{text}: expected a config error, got {other:?}"),
        }
    }
}
