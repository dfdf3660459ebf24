//! The pushing world of tsd: a rapier2d simulation of a differential-drive robot pushing a box
//! among walls, a parry2d lidar, the paper's MDP (Eq. 4 and 5) on top of it, the standard
//! learning environment (SLE), a batch of environments stepped in parallel, and the sub-goal
//! runner of Algorithm 5.

pub mod env;
pub mod error;
pub mod lidar;
pub mod render;
pub mod traits;
pub mod world;

pub use env::{EndReason, EnvConfig, PushEnv, StepInfo, StepResult, PAPER_ACTIONS};
pub use error::{Result, SimError};
pub use traits::{Environment, Policy, StepOutcome};
pub use tsd_decomp::Vec2;
pub use lidar::Lidar;
pub use world::{PhysicsConfig, World};
