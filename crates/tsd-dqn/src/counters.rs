//! The training loop's [`Counters`] and what follows from them: ε now and the seed of the next
//! training episode.

use serde::{Deserialize, Serialize};

use crate::seeds::train_seed;
use crate::{linear_schedule, DqnConfig, ExplorationUnit};

/// The loop's counters (all saved in checkpoints).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Counters {
    /// Training episodes finished.
    pub episodes: u64,
    /// Training episodes started (the index of the next training seed).
    pub episodes_started: u64,
    /// Environment steps taken.
    pub env_steps: u64,
    /// Vector steps taken.
    pub vector_steps: u64,
    /// Evaluation rounds run.
    pub eval_rounds: u64,
    /// Episodes finished since training last ran (episode-unit training).
    pub episodes_since_train: u64,
    /// Evaluate when `episodes` reaches this.
    pub next_eval_at: u64,
    /// Checkpoint when `episodes` reaches this.
    pub next_checkpoint_at: u64,
}

/// ε of the configuration `c` at the counters `k`.
pub(crate) fn epsilon_at(c: &DqnConfig, k: &Counters) -> f32 {
    let duration = f64::from(c.exploration_fraction) * c.exploration_budget() as f64;
    let t = match c.exploration_unit {
        ExplorationUnit::Steps => k.env_steps,
        ExplorationUnit::Episodes => k.episodes,
    };
    linear_schedule(c.start_e, c.end_e, duration, t as f64)
}

/// The seed of the next training episode to start (and count it as started).
pub(crate) fn next_train_seed(c: &DqnConfig, k: &mut Counters) -> u64 {
    let seed = train_seed(c.seed, k.episodes_started);
    k.episodes_started += 1;
    seed
}
