//! Realistic sensing and actuation: the conditions a real robot adds to the simulator's ideal
//! lidar, poses and velocity tracking. All are off by default, drawn from the episode's seed
//! (reproducible), and apply in training as at evaluation.
//!
//! `tsd eval --perturb NAME|FILE` and Python's `perturb=` take a named set ([`SENSING_SETS`]:
//! `none`, `realistic`) or a TOML file of [`SensingConfig`]'s fields.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::{Result, SimError};

/// The named sets of conditions, in the order `tsd eval --help` lists them.
pub const SENSING_SETS: [&str; 2] = ["none", "realistic"];

/// Sensing and actuation conditions (all off by default).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensingConfig {
    /// Lidar range noise: σ = max(`range_noise_floor_m`, `range_noise_fraction` · range), m.
    pub range_noise_floor_m: f32,
    /// Lidar range noise as a fraction of the range.
    pub range_noise_fraction: f32,
    /// Probability that a beam returns nothing (it reads as the maximum range).
    pub dropout_prob: f32,
    /// Angular jitter of each beam: uniform in ±this, rad.
    pub angle_jitter_rad: f32,
    /// The delay between the observation and the action: uniform in 0..=this many control
    /// periods (at most 1), during which the previous command is still executed.
    pub max_delay_periods: f32,
    /// Velocity tracking: the executed velocity is the command times a factor uniform in
    /// `velocity_scale_min..=velocity_scale_max`, drawn each step.
    pub velocity_scale_min: f32,
    /// See [`SensingConfig::velocity_scale_min`].
    pub velocity_scale_max: f32,
    /// Noise of the box's position estimate (Gaussian σ per axis), m.
    pub box_position_noise_m: f32,
    /// Noise of the box's yaw estimate (Gaussian σ), rad.
    pub box_yaw_noise_rad: f32,
}

impl Default for SensingConfig {
    fn default() -> Self {
        SensingConfig {
            range_noise_floor_m: 0.0,
            range_noise_fraction: 0.0,
            dropout_prob: 0.0,
            angle_jitter_rad: 0.0,
            max_delay_periods: 0.0,
            velocity_scale_min: 1.0,
            velocity_scale_max: 1.0,
            box_position_noise_m: 0.0,
            box_yaw_noise_rad: 0.0,
        }
    }
}

fn bad(name: &str, value: impl ToString, problem: &str) -> SimError {
    SimError::BadConfig {
        name: name.to_string(),
        value: value.to_string(),
        problem: problem.to_string(),
    }
}

impl SensingConfig {
    /// The `realistic` set for a TurtleBot3: σ = max(1 cm, 2 % of range), 3 % lost returns,
    /// ±1° jitter, 0–1 control period of delay, velocity 0.8–1.0 of the command, box pose
    /// σ 2 cm and 0.05 rad (an AprilTag or motion-capture estimate).
    pub fn realistic() -> SensingConfig {
        SensingConfig {
            range_noise_floor_m: 0.01,
            range_noise_fraction: 0.02,
            dropout_prob: 0.03,
            angle_jitter_rad: 1f32.to_radians(),
            max_delay_periods: 1.0,
            velocity_scale_min: 0.8,
            velocity_scale_max: 1.0,
            box_position_noise_m: 0.02,
            box_yaw_noise_rad: 0.05,
        }
    }

    /// A named set (`none`, `realistic`), or `None`.
    pub fn named(name: &str) -> Option<SensingConfig> {
        match name {
            "none" => Some(SensingConfig::default()),
            "realistic" => Some(SensingConfig::realistic()),
            _ => None,
        }
    }

    /// `NAME` (a named set) or `FILE` (TOML of the fields; missing fields are off): a value
    /// with a path separator or ending in `.toml` is a file.
    pub fn resolve(spec: &str) -> Result<SensingConfig> {
        let looks_like_file = spec.contains(['/', '\\']) || spec.ends_with(".toml");
        let cfg = if looks_like_file {
            let path = Path::new(spec);
            let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
                path: path.to_path_buf(),
                source,
            })?;
            toml::from_str::<SensingConfig>(&text).map_err(|e| bad("perturb", spec, e.message()))?
        } else {
            SensingConfig::named(spec).ok_or_else(|| {
                bad(
                    "perturb",
                    spec,
                    &format!(
                        "no named set of sensing conditions (named: {}; or give a TOML file)",
                        SENSING_SETS.join(", ")
                    ),
                )
            })?
        };
        cfg.validate()?;
        Ok(cfg)
    }

    /// Whether every condition is off.
    pub fn is_off(&self) -> bool {
        *self == SensingConfig::default()
    }

    /// Check the ranges: non-negative finite noises, probabilities in 0..=1, a delay in 0..=1
    /// periods, velocity factors with `0 < min <= max <= 1.5`.
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("sensing.range_noise_floor_m", self.range_noise_floor_m),
            ("sensing.range_noise_fraction", self.range_noise_fraction),
            ("sensing.angle_jitter_rad", self.angle_jitter_rad),
            ("sensing.box_position_noise_m", self.box_position_noise_m),
            ("sensing.box_yaw_noise_rad", self.box_yaw_noise_rad),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(name, v, "must be finite and not negative"));
            }
        }
        for (name, v) in [
            ("sensing.dropout_prob", self.dropout_prob),
            ("sensing.max_delay_periods", self.max_delay_periods),
        ] {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                return Err(bad(name, v, "must be in 0..=1"));
            }
        }
        let (lo, hi) = (self.velocity_scale_min, self.velocity_scale_max);
        if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo <= hi && hi <= 1.5) {
            return Err(bad(
                "sensing.velocity_scale_min",
                format!("{lo}..={hi}"),
                "the velocity factors need 0 < min <= max <= 1.5",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn named_sets_resolve_and_validate() {
        assert!(SensingConfig::resolve("none").unwrap().is_off());
        assert!(!SensingConfig::resolve("realistic").unwrap().is_off());
        let e = SensingConfig::resolve("noisy").unwrap_err().to_string();
        assert!(e.contains("noisy") && e.contains("realistic"), "{e}");
        let bad = SensingConfig {
            dropout_prob: 1.5,
            ..SensingConfig::default()
        };
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .contains("dropout_prob"));
    }
}
