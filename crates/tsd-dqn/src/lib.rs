//! A DQN in candle for tsd: Q-network, replay buffer, ε schedule, the training loop of the
//! paper's Algorithm 1 (and of the `fast` preset), checkpoints and models (safetensors +
//! metadata).
//!
//! The trainer is generic over [`tsd_sim::Environment`]; it is tested on the toy MDPs of
//! [`toy`] and trains the pushing environment of `tsd-sim` unchanged.

pub mod adam;
pub mod bench;
pub mod checkpoint;
pub mod config;
pub mod error;
pub mod learner;
pub mod model;
pub mod network;
pub mod onnx;
pub mod replay;
pub mod schedule;
pub mod toy;
pub mod train;

pub use adam::Adam;
pub use bench::{bench_act, bench_update, bench_update_with, ActBench, UpdateBench};
pub use config::{DqnConfig, ExplorationUnit, TrainUnit};
pub use error::{DqnError, Result};
pub use learner::{Learner, UpdateStats};
pub use model::{GreedyPolicy, Model, ModelMeta};
pub use network::QNetwork;
pub use replay::{Batch, ReplayBuffer, Transition};
pub use schedule::linear_schedule;
pub use train::{
    evaluate_greedy, train, Counters, EvalKind, EvalRecord, EvalResult, NoHooks, Progress,
    StopReason, Timings, TrainHooks, TrainReport, Trainer,
};
