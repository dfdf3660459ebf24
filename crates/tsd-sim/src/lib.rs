//! The pushing world of tsd: a rapier2d simulation of a differential-drive robot pushing a box
//! among walls, a parry2d lidar, the paper's MDP (Eq. 4 and 5) on top of it, the standard
//! learning environment (SLE), a batch of environments stepped in parallel, and the sub-goal
//! runner of Algorithm 5.

pub mod batch;
pub mod bench;
pub mod building_sle;
pub mod cell;
pub mod controller;
mod crew;
pub mod env;
pub mod error;
pub mod eval;
pub mod fsio;
pub mod gif_out;
pub mod lidar;
#[cfg(feature = "mcap")]
pub mod mcap_out;
pub mod object_draw;
pub mod obs;
pub mod obs_object;
pub mod pair;
pub mod placement;
pub mod render;
pub mod replay;
pub mod robot;
pub mod runner;
pub mod sensing;
pub mod soak;
pub mod traits;
pub mod wall_rays;
pub mod world;

pub use batch::{AutoReset, BatchEnv, EnvStep};
pub use bench::{bench_sim, SimBench, SimBenchConfig};
pub use building_sle::SleRegime;
pub use controller::{Command, Controller, Observed};
pub use env::{
    EndReason, EnvConfig, PushEnv, StepInfo, StepResult, MAX_SLE_SIDE_M, MIN_SLE_SIDE_M,
    PAPER_ACTIONS,
};
pub use error::{Result, SimError};
pub use eval::{
    check_trials, evaluate, evaluate_plan, evaluate_sle_runner, EvalConfig, EvalReport, EvalTask,
    SleRunReport, TrialResult, MAX_TRIALS,
};
pub use lidar::Lidar;
pub use object_draw::{ObjectDraw, OBJECT_DRAWS};
pub use pair::Pair;
pub use robot::{LidarSpec, NoReturn, RobotProfile, BUILTIN_ROBOTS, DEFAULT_ROBOT};
pub use runner::{
    run_transport, run_transport_observed, run_transport_with, FailureCause, GreedyPusher,
    Replanner, RunnerConfig, Transport, TransportOutcome, TransportStep,
};
pub use sensing::{SensingConfig, SENSING_SETS};
pub use soak::{soak, soak_with, SoakReport};
pub use traits::{Environment, Policy, StepOutcome};
pub use tsd_decomp::Vec2;
pub use tsd_decomp::{Footprint, ObjectSpec, Shape};
pub use world::{ObjectShape, PhysicsConfig, World};
