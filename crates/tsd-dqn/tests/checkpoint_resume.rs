//! Checkpoints: resuming continues the run, and for the paper's episode loop it continues it
//! exactly.

mod common;

use tsd_dqn::toy::ChainEnv;
use tsd_dqn::{DqnConfig, DqnError, ExplorationUnit, NoHooks, StopReason, TrainUnit, Trainer};

fn chain(_: usize) -> tsd_sim::Result<ChainEnv> {
    Ok(ChainEnv::new(8, 40))
}

fn paper_style(max_episodes: u64) -> DqnConfig {
    DqnConfig {
        num_envs: 1,
        train_unit: TrainUnit::Episode,
        train_frequency: 1,
        gradient_steps: 10,
        exploration_unit: ExplorationUnit::Steps,
        total_timesteps: 1_000_000,
        exploration_fraction: 0.001,
        max_episodes,
        eval_every_episodes: 1_000_000,
        test_episodes: 0,
        ..common::chain_config(9)
    }
}

#[test]
fn resumed_paper_loop_matches_the_uninterrupted_run_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let ckpt = dir.path().join("ckpt.safetensors");

    let mut whole = Trainer::new(chain, &paper_style(60)).unwrap();
    let full = whole.run(&mut NoHooks).unwrap();

    let mut first = Trainer::new(chain, &paper_style(30)).unwrap();
    first.set_checkpoint_path(&ckpt);
    let half = first.run(&mut NoHooks).unwrap();
    assert_eq!(half.stop_reason, StopReason::Budget);
    assert!(ckpt.exists(), "stopping must leave a checkpoint");

    let mut resumed = Trainer::resume(chain, &ckpt, Some(&paper_style(60))).unwrap();
    assert_eq!(
        resumed.counters(),
        first.counters(),
        "counters must survive the checkpoint"
    );
    assert_eq!(
        resumed.network().params(),
        first.network().params(),
        "online weights must survive the checkpoint"
    );
    assert_eq!(
        resumed.learner().target().params(),
        first.learner().target().params(),
        "target weights must survive the checkpoint"
    );
    assert_eq!(
        resumed.replay(),
        first.replay(),
        "replay memory must survive"
    );
    let rest = resumed.run(&mut NoHooks).unwrap();
    assert_eq!(rest.episodes, 60);
    assert_eq!(
        rest.env_steps, full.env_steps,
        "resumed run took other steps"
    );
    assert_eq!(rest.gradient_steps, full.gradient_steps);
    assert_eq!(
        rest.network.params(),
        full.network.params(),
        "resumed run must end with the uninterrupted run's weights"
    );
}

#[test]
fn checkpoint_round_trip_gives_identical_q_values() {
    let dir = tempfile::tempdir().unwrap();
    let ckpt = dir.path().join("c.safetensors");
    let cfg = DqnConfig {
        total_timesteps: 800,
        test_episodes: 0,
        checkpoint_replay: false,
        ..common::chain_config(4)
    };
    let mut t = Trainer::new(chain, &cfg).unwrap();
    t.run(&mut NoHooks).unwrap();
    t.save_checkpoint(&ckpt).unwrap();
    let back = Trainer::resume(chain, &ckpt, None).unwrap();
    let obs: Vec<f32> = (0..8 * 8)
        .map(|i| if i % 9 == 0 { 1.0 } else { 0.0 })
        .collect();
    let (mut qa, mut qb) = (vec![0.0; 16], vec![0.0; 16]);
    t.network().q_values(&obs, &mut qa).unwrap();
    back.network().q_values(&obs, &mut qb).unwrap();
    assert_eq!(qa, qb, "loaded checkpoint must give the same Q-values");
    assert_eq!(
        back.counters(),
        t.counters(),
        "counters continue from the checkpoint"
    );
    assert_eq!(
        back.replay().len(),
        0,
        "replay was not saved, so it restarts empty"
    );
}

#[test]
fn resuming_into_another_network_shape_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let ckpt = dir.path().join("c.safetensors");
    let cfg = DqnConfig {
        total_timesteps: 100,
        test_episodes: 0,
        ..common::chain_config(4)
    };
    let mut t = Trainer::new(chain, &cfg).unwrap();
    t.run(&mut NoHooks).unwrap();
    t.save_checkpoint(&ckpt).unwrap();
    let bigger = |_: usize| Ok(ChainEnv::new(10, 40));
    let err = match Trainer::resume(bigger, &ckpt, None) {
        Err(e) => e,
        Ok(_) => panic!("a checkpoint of an 8-state chain must not resume on 10 states"),
    };
    assert!(
        matches!(err, DqnError::BadModel { ref field, .. } if field == "sizes"),
        "wrong error: {err}"
    );
    assert!(
        err.to_string().contains("c.safetensors"),
        "error must name the file: {err}"
    );
}
