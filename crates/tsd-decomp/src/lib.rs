//! Geometry of task spaces for tsd: maps and their free space, the clearance field, the
//! midpoint chain (Algorithm 2), sub-task spaces (Algorithm 3) and sub-goals (Algorithm 4).
//!
//! All coordinates are metres in the map frame, `f32`, as [`Vec2`] (glam's, re-exported by
//! parry2d): the one math type of the project's public API.

pub mod box_clearance;
pub mod clearance;
pub mod clip;
pub mod coarse;
pub mod config;
pub mod decompose;
pub mod error;
pub mod fsio;
pub mod geometry;
mod grid_astar;
pub mod map;
pub mod map_index;
pub mod midpoints;
pub mod object;
pub mod passages;
pub mod plan;
pub mod rosmap;
pub mod sweep;

pub use clearance::{ClearanceField, WallIndex};
pub use clip::{free_space_in_square, ClippedSquare};
pub use decompose::{
    decompose, default_max_subgoal_distance, DecompConfig, Decomposer, DEFAULT_SLE_SIZE_M,
};
pub use error::{toml_error_line, DecompError, Result};
pub use map::{Map, Polygon, Task};
pub use map_index::MapIndex;
pub use midpoints::{midpoint_chain, MidpointChain, MidpointConfig, MIN_CLEARANCE_M};
pub use object::{Footprint, ObjectSpec, Shape};
pub use passages::{Passage, SubgoalRole, DOORWAY_MAX_LENGTH_M, PASSAGE_HYSTERESIS_M};
pub use plan::{Plan, PlannedFor, SubTaskSpace};
pub use rosmap::{load_ros_map, ErasedSpeck, OccupancyGrid, RosImportConfig};

/// The project's 2D vector type: glam's `Vec2`, as parry2d and rapier2d use it.
pub use parry2d::math::Vector as Vec2;
