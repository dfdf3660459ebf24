//! The observation of [`crate::PushEnv`], element by element: what each value is, its scaling
//! and its bounds (the source of the ONNX export's metadata and of the Python package's
//! observation space).
//!
//! Two layouts ([`EnvConfig::obs_layout`] names them):
//!
//! - **v1** (the paper's, the default; `n_rays + 8`): the lidar, the box seen from the robot,
//!   the goal seen from the box, and `cos 4ψ, sin 4ψ` of the box's yaw ψ relative to the
//!   robot's heading — the yaw of a *square* modulo 90°. It is computed so for any object (a
//!   model of layout v1 run with another object sees a yaw it was not trained on; the front
//!   ends warn).
//! - **v2** ([`EnvConfig::object_descriptor`]; `n_rays + 13`): the same first `n_rays + 6`
//!   elements; then the yaw pair of the object's symmetry ([`yaw_pair`]): `cos 4ψ, sin 4ψ` for a
//!   square (90°), `cos 2ψ, sin 2ψ` for a rectangle (180°: its long axis), and `0, 0` for a
//!   cylinder, whose yaw cannot be seen (a point off the unit circle that no real yaw gives, so
//!   "no yaw" cannot be mistaken for one); then the object's descriptor ([`object_descriptor`]):
//!   the shape one-hot `(square, rect, cylinder)` and its length and width divided by
//!   [`OBJECT_SCALE_M`] (a square: its side twice; a rectangle: L ≥ W; a cylinder: its
//!   diameter twice).

use serde::Serialize;
use tsd_decomp::object::{MAX_EXTENT_M, MIN_EXTENT_M};

use crate::EnvConfig;

pub use crate::obs_object::{object_descriptor, yaw_pair, OBJECT_DESCRIPTOR_LEN, OBJECT_SCALE_M};

/// One element of the observation vector, as the environment computes it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ObsElement {
    /// Position in the observation.
    pub index: usize,
    /// Short name (`lidar_0`, `box_dist`, …).
    pub name: String,
    /// What the value is: the quantity, its frame, its scaling.
    pub meaning: String,
    /// The divisor applied to a length, m (`None` for cosines and sines).
    pub scale_m: Option<f32>,
    /// Smallest value the element can take.
    pub min: f32,
    /// Largest value the element can take (`None`: unbounded, distances are not clipped).
    pub max: Option<f32>,
}

/// Angle of lidar beam `i` of `n` relative to the robot's heading, rad (counter-clockwise,
/// beam 0 straight ahead), as `tsd_sim::Lidar` casts it.
pub fn beam_angle_rad(i: usize, n: usize) -> f32 {
    std::f32::consts::TAU * i as f32 / n as f32
}

/// Every element of the observation of an environment of configuration `cfg`, in order
/// (`cfg.obs_dim()` of them): the layout of `tsd_sim::PushEnv`'s observation, whose
/// descriptor is `cfg.obs_layout()`. All directions are in the robot's frame (x forward, y to
/// the left, angles counter-clockwise from the heading).
pub fn observation_elements(cfg: &EnvConfig) -> Vec<ObsElement> {
    let n = cfg.n_rays;
    let r = cfg.lidar_range_m;
    let d = cfg.distance_scale_m;
    let mut out = Vec::with_capacity(cfg.obs_dim());
    for i in 0..n {
        let a = beam_angle_rad(i, n);
        out.push(ObsElement {
            index: i,
            name: format!("lidar_{i}"),
            meaning: format!(
                "lidar range of beam {i} at {:.4} rad ({:.2} deg) counter-clockwise from the robot's heading, from the robot's centre, divided by the maximum range {r} m; readings clamp to [{}, {r}] m, no return within range reads as the maximum (1.0)",
                a,
                a.to_degrees(),
                cfg.lidar_min_range_m
            ),
            scale_m: Some(r),
            min: cfg.lidar_min_range_m / r,
            max: Some(1.0),
        });
    }
    let mut push = |name: &str, meaning: String, scale: Option<f32>, min: f32, max: Option<f32>| {
        out.push(ObsElement {
            index: out.len(),
            name: name.to_string(),
            meaning,
            scale_m: scale,
            min,
            max,
        });
    };
    push(
        "box_dist",
        format!("distance from the robot's centre to the box's centre, m, divided by D = {d} m (not clipped)"),
        Some(d),
        0.0,
        None,
    );
    push(
        "box_cos",
        "cos of the bearing of the box's centre seen from the robot, in the robot's frame (1: straight ahead)".into(),
        None,
        -1.0,
        Some(1.0),
    );
    push(
        "box_sin",
        "sin of the bearing of the box's centre seen from the robot, in the robot's frame (positive: to the left)".into(),
        None,
        -1.0,
        Some(1.0),
    );
    push(
        "goal_dist",
        format!(
            "distance from the box's centre to the goal, m, divided by D = {d} m (not clipped)"
        ),
        Some(d),
        0.0,
        None,
    );
    push(
        "goal_cos",
        "cos of the direction from the box's centre to the goal, rotated into the robot's frame (the goal exactly at the box's centre reads as cos 1, sin 0)".into(),
        None,
        -1.0,
        Some(1.0),
    );
    push(
        "goal_sin",
        "sin of the direction from the box's centre to the goal, rotated into the robot's frame"
            .into(),
        None,
        -1.0,
        Some(1.0),
    );
    if !cfg.object_descriptor {
        push(
            "yaw4_cos",
            "cos(4 (box yaw - robot heading)): the box's yaw relative to the robot modulo 90 deg (the box is square)".into(),
            None,
            -1.0,
            Some(1.0),
        );
        push(
            "yaw4_sin",
            "sin(4 (box yaw - robot heading))".into(),
            None,
            -1.0,
            Some(1.0),
        );
        return out;
    }
    push(
        "yaw_sym_cos",
        "cos(k (object yaw - robot heading)) with k the object's symmetry: 4 for a square box (its yaw modulo 90 deg), 2 for a rectangle (modulo 180 deg, the long axis); 0 for a cylinder, whose yaw cannot be seen".into(),
        None,
        -1.0,
        Some(1.0),
    );
    push(
        "yaw_sym_sin",
        "sin(k (object yaw - robot heading)), k as for yaw_sym_cos; 0 for a cylinder".into(),
        None,
        -1.0,
        Some(1.0),
    );
    for (name, kind) in [
        ("object_is_square", "a square box"),
        ("object_is_rect", "a rectangular box"),
        ("object_is_cylinder", "a cylinder"),
    ] {
        push(
            name,
            format!("1 when the object is {kind}, else 0 (the shape one-hot)"),
            None,
            0.0,
            Some(1.0),
        );
    }
    let (lo, hi) = (MIN_EXTENT_M / OBJECT_SCALE_M, MAX_EXTENT_M / OBJECT_SCALE_M);
    push(
        "object_length",
        format!("the object's length, m, divided by {OBJECT_SCALE_M} m: a square's side, a rectangle's length (the longer side, along its x axis), a cylinder's diameter"),
        Some(OBJECT_SCALE_M),
        lo,
        Some(hi),
    );
    push(
        "object_width",
        format!("the object's width, m, divided by {OBJECT_SCALE_M} m: a square's side, a rectangle's width (the shorter side), a cylinder's diameter"),
        Some(OBJECT_SCALE_M),
        lo,
        Some(hi),
    );
    out
}
