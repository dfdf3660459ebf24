//! A DQN in candle for tsd: Q-network, replay buffer, ε schedule, agent, the training loop of
//! Algorithm 1 and models (safetensors + metadata).
//!
//! The trainer is generic over [`tsd_sim::Environment`]; it is tested on the toy MDPs of
//! [`toy`] and trains the pushing environment of `tsd-sim` unchanged.

pub mod adam;
pub mod config;
pub mod error;
pub mod learner;
pub mod network;
pub mod replay;
pub mod schedule;

pub use adam::Adam;
pub use config::{DqnConfig, ExplorationUnit, TrainUnit};
pub use error::{DqnError, Result};
pub use learner::{Learner, UpdateStats};
pub use network::QNetwork;
pub use replay::{Batch, ReplayBuffer};
pub use schedule::linear_schedule;
