//! The observation of [`crate::PushEnv`], element by element: what each value is, its scaling
//! and its bounds (the source of the ONNX export's metadata and of the Python package's
//! observation space).

use serde::Serialize;

use crate::EnvConfig;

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
    out
}
