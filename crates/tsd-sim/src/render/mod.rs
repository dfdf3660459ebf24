//! Pictures of maps, plans and runs: an SVG writer and a raster (RGB / PNG) renderer.
//!
//! A [`Scene`] borrows plain data — a [`Map`](tsd_decomp::Map), optionally a
//! [`Plan`](tsd_decomp::Plan), finished box [`Trajectory`]s and a [`LiveState`] (robot, box,
//! goal, lidar beams) — and draws it the same way in both back ends:
//!
//! - the free space white, the outside of the boundary and the obstacles dark grey;
//! - the plan's sub-task spaces as translucent outlined squares, their free-space polygons
//!   lightly filled, the midpoint chain as a thin polyline, the sub-goals as numbered dots
//!   (numbers in the SVG only), the goal as a star inside a ring of the goal tolerance;
//! - trajectories green (success) or red (failure), translucent so that many overlapping runs
//!   read as a density, each failure's last point marked;
//! - the live state: lidar beams from the robot, the object (a square or a rectangle at its
//!   yaw, or a circle for a cylinder), the robot (a disc or a rectangle at its heading, with a
//!   heading tick) and the current goal as a ring.
//!
//! Body shapes and sizes (the robot's footprint, the object's shape, the goal tolerance) come
//! from the environment's configuration through [`BodySizes`]; [`Scene::new`] uses the default
//! configuration's.
//!
//! World coordinates are metres, y up. The SVG keeps them (x unchanged, y negated, so its
//! `viewBox` reads in metres) and adds a title line and a legend line above the map. The raster
//! output has no text (tiny-skia draws none); its height follows the aspect ratio of the view.
//! Stroke widths are in metres with a floor of a pixel or two, so that thin lines stay visible
//! on big maps.
//!
//! The module is split by concern: `scene` holds what is drawn and in which order, `canvas` the
//! drawing surface both back ends implement, `svg` and `raster` the two back ends, and `anim`
//! the animated GIF of a recorded run ([`save_gif`]: raster frames on a fixed palette).

mod anim;
mod canvas;
mod raster;
mod scene;
mod svg;

use std::path::PathBuf;

use tsd_decomp::{Footprint, Shape};

use crate::{EnvConfig, Vec2};

pub use anim::{auto_every, frame_steps, gif_bytes, save_gif, GifOptions, GifSummary};
pub use scene::Scene;

/// The largest side of a raster image, px; larger requests are scaled down to fit.
pub const MAX_SIDE_PX: u32 = 8192;
/// Nominal width of the SVG picture, px (its `width` attribute); the SVG itself is in metres.
pub const SVG_WIDTH_PX: f32 = 1000.0;

/// Colour of the free space.
pub const FREE_RGB: [u8; 3] = [255, 255, 255];
/// Colour of walls: the outside of the boundary and the obstacles.
pub const WALL_RGB: [u8; 3] = [60, 60, 60];
/// Colour of the box.
pub const BOX_RGB: [u8; 3] = [205, 133, 63];
/// Colour of the robot.
pub const ROBOT_RGB: [u8; 3] = [30, 90, 200];
/// Colour of successful trajectories.
pub const SUCCESS_RGB: [u8; 3] = [0, 150, 70];
/// Colour of failed trajectories.
pub const FAILURE_RGB: [u8; 3] = [215, 40, 40];
/// Colour of the sub-goal dots.
pub const SUBGOAL_RGB: [u8; 3] = [240, 130, 0];
/// Fill colour of the goal star.
pub const GOAL_RGB: [u8; 3] = [255, 200, 0];

const OUTLINE_RGB: [u8; 3] = [30, 30, 30];
const MIDPOINT_RGB: [u8; 3] = [70, 70, 160];
const BEAM_RGB: [u8; 3] = [230, 50, 50];
const TRAIL_RGB: [u8; 3] = [120, 70, 20];
const CURRENT_GOAL_RGB: [u8; 3] = [200, 0, 160];
/// Colour of a narrow passage's marker (below the comfortable clearance: [`TIGHT_RGB`]).
const PASSAGE_RGB: [u8; 3] = [230, 150, 0];
/// Colour of a passage where the plan keeps less than the comfortable clearance.
const TIGHT_RGB: [u8; 3] = [200, 0, 0];
/// Outline colours of consecutive sub-task squares (cycled), so that overlaps stay readable.
const SQUARE_PALETTE: [[u8; 3]; 4] = [[40, 100, 220], [150, 60, 190], [0, 150, 150], [220, 110, 0]];

/// Everything that can go wrong while writing a picture.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The file could not be written or moved into place.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file asked for.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The path does not name a file.
    #[error("cannot write {path}: {problem}")]
    BadPath {
        /// The path given.
        path: PathBuf,
        /// What is wrong with it.
        problem: String,
    },
    /// An option of a picture is out of its range.
    #[error("invalid {name} = {value}: {problem}")]
    BadOption {
        /// The option's name.
        name: String,
        /// The value, as text.
        value: String,
        /// What is wrong with it.
        problem: String,
    },
    /// The PNG or GIF encoder failed.
    #[error("cannot encode the image for {path}: {message}")]
    Encode {
        /// The file asked for.
        path: PathBuf,
        /// The encoder's message.
        message: String,
    },
}

/// One finished run: the box's centre over time, and whether it reached the goal.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trajectory {
    /// The box's centre at each step, m.
    pub points: Vec<Vec2>,
    /// Whether the run succeeded.
    pub success: bool,
}

/// A position and a heading in the map frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pose {
    /// Centre, m.
    pub position: Vec2,
    /// Heading (robot) or yaw (box), rad, counter-clockwise from +x.
    pub yaw_rad: f32,
}

impl Pose {
    /// A pose from its centre and heading.
    pub fn new(position: Vec2, yaw_rad: f32) -> Self {
        Pose { position, yaw_rad }
    }
}

/// The state of one moment of an episode, for a live frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LiveState<'a> {
    /// The robot's pose.
    pub robot: Pose,
    /// The box's pose.
    pub box_pose: Pose,
    /// The goal the robot is pushing toward now (a sub-goal or the goal), drawn as a ring.
    pub goal: Option<Vec2>,
    /// Lidar beam endpoints in the map frame; each beam is drawn from the robot's centre.
    pub lidar_endpoints: &'a [Vec2],
    /// The box's path so far in this episode (may be empty).
    pub box_trail: &'a [Vec2],
}

/// A raster image: row-major RGB, `height × width × 3` bytes, the top row first.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RgbImage {
    /// Width, px.
    pub width: u32,
    /// Height, px.
    pub height: u32,
    /// The pixels, `[r, g, b]` per pixel, row after row from the top.
    pub data: Vec<u8>,
}

impl RgbImage {
    /// The colour at column `x`, row `y` (from the top), or `None` outside the image.
    pub fn pixel(&self, x: u32, y: u32) -> Option<[u8; 3]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let i = (y as usize * self.width as usize + x as usize) * 3;
        Some([self.data[i], self.data[i + 1], self.data[i + 2]])
    }
}

/// The sizes of the bodies drawn, m: read from an environment's configuration so that the
/// picture matches the simulated world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodySizes {
    /// Radius of the robot's disc, m (the circumradius of [`crate::PhysicsConfig::robot_footprint`]).
    pub robot_radius_m: f32,
    /// Side of the square box, m (the length of [`crate::PhysicsConfig::object`]).
    pub box_side_m: f32,
    /// Radius of the ring drawn around goals, m: the success tolerance ε_g
    /// ([`EnvConfig::success_radius_m`]).
    pub goal_tolerance_m: f32,
    /// The object's shape, drawn as it is: a square, a rectangle or a circle
    /// ([`crate::PhysicsConfig::object`]).
    pub object: Shape,
    /// The robot's footprint, drawn as it is: a disc or a rectangle
    /// ([`crate::PhysicsConfig::robot_footprint`]).
    pub robot: Footprint,
}

impl BodySizes {
    /// The sizes of `config`'s robot, box and success tolerance.
    pub fn from_config(config: &EnvConfig) -> Self {
        BodySizes {
            robot_radius_m: config.physics.robot_footprint.circumradius(),
            box_side_m: 2.0 * config.physics.object.shape.half_extents().0,
            goal_tolerance_m: config.success_radius_m,
            object: config.physics.object.shape,
            robot: config.physics.robot_footprint,
        }
    }
}

impl Default for BodySizes {
    /// The sizes of the default [`EnvConfig`].
    fn default() -> Self {
        BodySizes::from_config(&EnvConfig::default())
    }
}

fn v2(p: [f32; 2]) -> Vec2 {
    Vec2::new(p[0], p[1])
}

fn is_finite(p: Vec2) -> bool {
    p.x.is_finite() && p.y.is_finite()
}
