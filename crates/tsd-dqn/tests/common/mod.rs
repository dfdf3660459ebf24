//! Shared configuration of the toy-MDP integration tests.

use tsd_dqn::{DqnConfig, ExplorationUnit, TrainUnit};

/// A small, quick configuration that solves an 8-state chain in a few thousand steps.
pub fn chain_config(seed: u64) -> DqnConfig {
    DqnConfig {
        preset: "custom".into(),
        seed,
        hidden: vec![32, 32],
        learning_rate: 2e-3,
        buffer_size: 5_000,
        gamma: 0.9,
        target_network_frequency: 50,
        batch_size: 64,
        start_e: 1.0,
        end_e: 0.05,
        exploration_fraction: 0.3,
        exploration_unit: ExplorationUnit::Steps,
        learning_starts: 200,
        train_frequency: 1,
        train_unit: TrainUnit::Step,
        gradient_steps: 1,
        double_dqn: true,
        huber: true,
        max_grad_norm: Some(10.0),
        num_envs: 2,
        parallel_envs: false,
        total_timesteps: 6_000,
        max_episodes: 0,
        max_episode_steps: 40,
        eval_every_episodes: 25,
        eval_episodes: 10,
        success_threshold: 1.0,
        test_episodes: 20,
        checkpoint_every_episodes: 0,
        checkpoint_replay: true,
        ..DqnConfig::paper()
    }
}
