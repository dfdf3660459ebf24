//! A DQN in candle for tsd: Q-network, replay buffer, ε schedule, the training loop of the
//! paper's Algorithm 1 (and of the `fast` preset), checkpoints and models (safetensors +
//! metadata).
//!
//! The trainer is generic over [`tsd_sim::Environment`]; it is tested on the toy MDPs of
//! [`toy`] and trains the pushing environment of `tsd-sim` unchanged.

mod actor;
pub mod adam;
pub mod bench;
pub mod checkpoint;
pub mod config;
pub mod counters;
pub mod error;
pub mod greedy_eval;
pub mod learner;
pub mod model;
pub mod network;
mod nstep;
pub mod onnx;
pub mod replay;
pub mod report;
pub mod resolve;
pub mod run;
pub mod run_folder;
pub mod safetensors_io;
pub mod schedule;
pub mod seeds;
mod sink;
pub mod sle_eval;
pub mod toy;
pub mod train;

pub use adam::Adam;
pub use bench::{bench_act, bench_update, bench_update_with, ActBench, UpdateBench};
pub use config::{ConfigLayer, DqnConfig, ExplorationUnit, TrainUnit};
pub use counters::Counters;
pub use error::{DqnError, Result};
pub use greedy_eval::evaluate_greedy;
pub use learner::{Learner, UpdateStats};
pub use model::{GreedyPolicy, Interpolation, Model, ModelMeta, SoupMember};
pub use network::QNetwork;
pub use replay::{Batch, ReplayBuffer, Transition};
pub use report::{EvalKind, EvalRecord, EvalResult, Progress, StopReason, Timings, TrainReport};
pub use schedule::linear_schedule;
pub use sle_eval::{evaluate_sle, SleEvalReport, SleEvalRequest, SleGif};
pub use train::{train, NoHooks, TrainHooks, Trainer};

/// Make candle's thread count a cheap lookup; call it once at program start, before other
/// threads run (the CLI's `main` and the Python module's import do).
///
/// candle asks for its thread count on every matrix product, and without `RAYON_NUM_THREADS`
/// it reads /proc/cpuinfo each time (about 70 times per gradient step; the update took 10 %
/// less CPU without it, `tsd bench dqn`). This sets the variable to candle's own answer (the
/// physical cores). With `build_pool_first`, rayon's global pool is built before, with its
/// own default (the logical CPUs), so that both keep the thread counts they would have chosen;
/// without it (a library, whose user may still size the pool), the pool is left unbuilt and
/// will take the variable's value. A `RAYON_NUM_THREADS` already set is left alone. Child
/// processes inherit the variable; [`PINNED_THREADS_VAR`] (set to the same value) tells them
/// it was not the user's choice.
pub fn pin_matmul_threads(build_pool_first: bool) {
    if std::env::var_os("RAYON_NUM_THREADS").is_none() {
        let matmul = candle_core::utils::get_num_threads().to_string();
        if build_pool_first {
            let _ = rayon::current_num_threads();
        }
        std::env::set_var("RAYON_NUM_THREADS", &matmul);
        std::env::set_var(PINNED_THREADS_VAR, &matmul);
    }
}

/// Set beside `RAYON_NUM_THREADS` by [`pin_matmul_threads`]: while the two are equal, the
/// thread count is tsd's default, not the user's, and may be changed (`tsd.ray` sizes its
/// workers by it).
pub const PINNED_THREADS_VAR: &str = "TSD_PINNED_RAYON_NUM_THREADS";
