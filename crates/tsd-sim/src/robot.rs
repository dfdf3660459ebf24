//! Robot profiles: the footprint, mass, velocity limits, lidar and control period of a
//! differential-drive base, and how they enter an [`EnvConfig`].
//!
//! Three profiles are built in ([`RobotProfile::builtin`]):
//!
//! | profile | footprint | mass | v, ω limits | lidar |
//! |---|---|---|---|---|
//! | `paper` | disc r 0.105 m | 1 kg | 0.3 m/s, 1.0 rad/s | LDS-01, noiseless |
//! | `tb3_burger` | 138 × 178 mm | 1 kg | 0.22 m/s, 2.84 rad/s | LDS-01 |
//! | `tb3_waffle_pi` | 281 × 306 mm | 1.8 kg | 0.26 m/s, 1.82 rad/s | LDS-01 |
//!
//! (TurtleBot3 figures from the ROBOTIS e-manual.) Any other base is a TOML file of the same
//! fields ([`RobotProfile::from_toml`]); `--robot NAME|FILE` and Python's `robot=` take either
//! ([`RobotProfile::resolve`]).
//!
//! The paper's five actions are the robot's: `(v, 0), (v, +ω), (v, −ω), (0, +ω), (0, −ω)` with
//! `v = min(0.3, v_max)` and `ω = min(1.0, ω_max)` unless the profile sets `action_v_mps` /
//! `action_omega_radps` (a TurtleBot3's firmware clamps `cmd_vel` to its limits, so a command
//! above them is executed slower than the policy expects).

use std::path::Path;

use serde::{Deserialize, Serialize};
use tsd_decomp::Footprint;

use crate::{EnvConfig, Result, SimError};

/// What a lidar reports for a beam with no return.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NoReturn {
    /// The maximum range (the simulator's own convention).
    MaxRange,
    /// 0.0 (LDS-01).
    Zero,
    /// NaN or inf (LDS-02).
    NotFinite,
}

/// The robot's lidar as a real scan reports it, and the beams the model uses.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LidarSpec {
    /// The sensor's name (`LDS-01`, `ideal`, ...).
    pub model: String,
    /// Beams the model's observation uses (evenly spaced, beam 0 straight ahead).
    pub beams: usize,
    /// Samples in one real scan (360 for LDS-01; the ROS nodes publish this many).
    pub samples_per_scan: usize,
    /// Minimum range, m.
    pub min_range_m: f32,
    /// Maximum range, m.
    pub max_range_m: f32,
    /// Scans per second, Hz.
    pub rate_hz: f32,
    /// Range noise: standard deviation `max(noise_floor_m, noise_fraction · range)`, m.
    pub noise_floor_m: f32,
    /// Range noise as a fraction of the range.
    pub noise_fraction: f32,
    /// What a beam with no return reads.
    pub no_return: NoReturn,
    /// The laser's mounting offset from the robot's centre, m (x forward, y left).
    pub mount_xy_m: (f32, f32),
    /// The laser's mounting yaw relative to the heading, rad.
    pub mount_yaw_rad: f32,
}

/// A differential-drive base: footprint, mass, limits, lidar, control period.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotProfile {
    /// The profile's name (`paper`, `tb3_burger`, ... or the file's `name`).
    pub name: String,
    /// One line on what it is.
    #[serde(default)]
    pub description: String,
    /// The footprint the physics and the planner use.
    pub footprint: Footprint,
    /// Mass, kg.
    pub mass_kg: f32,
    /// Maximum linear velocity, m/s (the firmware's clamp).
    pub max_v_mps: f32,
    /// Maximum angular velocity, rad/s (the firmware's clamp).
    pub max_omega_radps: f32,
    /// The forward speed of the driving actions, m/s (default `min(0.3, max_v_mps)`).
    #[serde(default)]
    pub action_v_mps: Option<f32>,
    /// The turn rate of the turning actions, rad/s (default `min(1.0, max_omega_radps)`).
    #[serde(default)]
    pub action_omega_radps: Option<f32>,
    /// The lidar.
    pub lidar: LidarSpec,
    /// One action is held this long, s.
    pub control_period_s: f32,
}

/// The names of the built-in profiles, in the order `tsd robots` lists them.
pub const BUILTIN_ROBOTS: [&str; 3] = ["paper", "tb3_burger", "tb3_waffle_pi"];

/// The default profile: the paper's robot.
pub const DEFAULT_ROBOT: &str = "paper";

fn lds01() -> LidarSpec {
    LidarSpec {
        model: "LDS-01".into(),
        beams: 24,
        samples_per_scan: 360,
        min_range_m: 0.12,
        max_range_m: 3.5,
        rate_hz: 5.0,
        noise_floor_m: 0.015,
        noise_fraction: 0.05,
        no_return: NoReturn::Zero,
        mount_xy_m: (0.0, 0.0),
        mount_yaw_rad: 0.0,
    }
}

fn bad(name: &str, value: impl ToString, problem: &str) -> SimError {
    SimError::BadConfig {
        name: name.to_string(),
        value: value.to_string(),
        problem: problem.to_string(),
    }
}

impl RobotProfile {
    /// A built-in profile by name, or `None`.
    pub fn builtin(name: &str) -> Option<RobotProfile> {
        let p = match name {
            "paper" => RobotProfile {
                name: "paper".into(),
                description: "the paper's robot: a disc of r = 0.105 m at 0.3 m/s and 1.0 rad/s, an ideal LDS-01 lidar (0.12-3.5 m)".into(),
                footprint: Footprint::default(),
                mass_kg: 1.0,
                max_v_mps: 0.3,
                max_omega_radps: 1.0,
                action_v_mps: None,
                action_omega_radps: None,
                // An ideal LDS-01: its range, samples and "no return" reading, no noise.
                lidar: LidarSpec {
                    model: "LDS-01 (ideal)".into(),
                    noise_floor_m: 0.0,
                    noise_fraction: 0.0,
                    ..lds01()
                },
                control_period_s: 0.2,
            },
            "tb3_burger" => RobotProfile {
                name: "tb3_burger".into(),
                description: "ROBOTIS TurtleBot3 Burger: 138 x 178 mm, 1 kg, 0.22 m/s, 2.84 rad/s, LDS-01".into(),
                footprint: Footprint::Rect {
                    length_m: 0.138,
                    width_m: 0.178,
                },
                mass_kg: 1.0,
                max_v_mps: 0.22,
                max_omega_radps: 2.84,
                action_v_mps: None,
                action_omega_radps: None,
                lidar: lds01(),
                control_period_s: 0.2,
            },
            "tb3_waffle_pi" => RobotProfile {
                name: "tb3_waffle_pi".into(),
                description: "ROBOTIS TurtleBot3 Waffle Pi: 281 x 306 mm, 1.8 kg, 0.26 m/s, 1.82 rad/s, LDS-01".into(),
                footprint: Footprint::Rect {
                    length_m: 0.281,
                    width_m: 0.306,
                },
                mass_kg: 1.8,
                max_v_mps: 0.26,
                max_omega_radps: 1.82,
                action_v_mps: None,
                action_omega_radps: None,
                lidar: lds01(),
                control_period_s: 0.2,
            },
            _ => return None,
        };
        Some(p)
    }

    /// Every built-in profile, in [`BUILTIN_ROBOTS`] order.
    pub fn builtins() -> Vec<RobotProfile> {
        BUILTIN_ROBOTS
            .iter()
            .map(|n| RobotProfile::builtin(n).expect("every BUILTIN_ROBOTS name is built in"))
            .collect()
    }

    /// A profile from TOML text (`origin` names it in errors), validated.
    pub fn from_toml(text: &str, origin: &str) -> Result<RobotProfile> {
        let p: RobotProfile = toml::from_str(text).map_err(|e| SimError::BadConfig {
            name: "robot".into(),
            value: origin.to_string(),
            problem: e.message().to_string(),
        })?;
        p.validate()?;
        Ok(p)
    }

    /// `NAME` (a built-in profile) or `FILE` (a TOML profile): a value with a path separator
    /// or ending in `.toml` is a file, anything else a built-in name.
    pub fn resolve(spec: &str) -> Result<RobotProfile> {
        let looks_like_file = spec.contains(['/', '\\']) || spec.ends_with(".toml");
        if !looks_like_file {
            return RobotProfile::builtin(spec).ok_or_else(|| {
                bad(
                    "robot",
                    spec,
                    &format!(
                        "no built-in robot profile of that name (built in: {}; or give a TOML file)",
                        BUILTIN_ROBOTS.join(", ")
                    ),
                )
            });
        }
        let path = Path::new(spec);
        let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        RobotProfile::from_toml(&text, spec)
    }

    /// Check every field: finite and positive sizes and limits, a lidar with beams and
    /// `0 < min < max`, a positive control period.
    pub fn validate(&self) -> Result<()> {
        let pos = |name: &str, v: f32| -> Result<()> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(bad(
                    &format!("robot.{name}"),
                    v,
                    "must be finite and positive",
                ))
            }
        };
        if self.name.trim().is_empty() {
            return Err(bad("robot.name", "\"\"", "a profile needs a name"));
        }
        self.footprint
            .validate()
            .map_err(|e| bad("robot.footprint", self.footprint, &e.to_string()))?;
        pos("mass_kg", self.mass_kg)?;
        pos("max_v_mps", self.max_v_mps)?;
        pos("max_omega_radps", self.max_omega_radps)?;
        pos("control_period_s", self.control_period_s)?;
        if let Some(v) = self.action_v_mps {
            pos("action_v_mps", v)?;
            if v > self.max_v_mps {
                return Err(bad(
                    "robot.action_v_mps",
                    v,
                    &format!(
                        "exceeds max_v_mps {} (the firmware would clamp it)",
                        self.max_v_mps
                    ),
                ));
            }
        }
        if let Some(w) = self.action_omega_radps {
            pos("action_omega_radps", w)?;
            if w > self.max_omega_radps {
                return Err(bad(
                    "robot.action_omega_radps",
                    w,
                    &format!(
                        "exceeds max_omega_radps {} (the firmware would clamp it)",
                        self.max_omega_radps
                    ),
                ));
            }
        }
        let l = &self.lidar;
        if l.beams == 0 || l.samples_per_scan == 0 {
            return Err(bad(
                "robot.lidar.beams",
                l.beams,
                "a lidar needs beams and samples",
            ));
        }
        pos("lidar.min_range_m", l.min_range_m)?;
        pos("lidar.max_range_m", l.max_range_m)?;
        pos("lidar.rate_hz", l.rate_hz)?;
        if l.min_range_m >= l.max_range_m {
            return Err(bad(
                "robot.lidar.min_range_m",
                l.min_range_m,
                &format!("must be below max_range_m {}", l.max_range_m),
            ));
        }
        for (name, v) in [
            ("lidar.noise_floor_m", l.noise_floor_m),
            ("lidar.noise_fraction", l.noise_fraction),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(
                    &format!("robot.{name}"),
                    v,
                    "must be finite and not negative",
                ));
            }
        }
        if !(l.mount_xy_m.0.is_finite()
            && l.mount_xy_m.1.is_finite()
            && l.mount_yaw_rad.is_finite())
        {
            return Err(bad(
                "robot.lidar.mount",
                format!("{:?}", l.mount_xy_m),
                "must be finite",
            ));
        }
        Ok(())
    }

    /// The forward speed of the driving actions, m/s.
    pub fn action_v(&self) -> f32 {
        self.action_v_mps.unwrap_or(self.max_v_mps.min(0.3))
    }

    /// The turn rate of the turning actions, rad/s.
    pub fn action_omega(&self) -> f32 {
        self.action_omega_radps
            .unwrap_or(self.max_omega_radps.min(1.0))
    }

    /// The paper's five actions at this robot's speeds.
    pub fn actions(&self) -> Vec<(f32, f32)> {
        let (v, w) = (self.action_v(), self.action_omega());
        vec![(v, 0.0), (v, w), (v, -w), (0.0, w), (0.0, -w)]
    }

    /// Put the profile into `cfg`: the actions, the footprint and mass, the lidar's beams and
    /// minimum range, the control period. The observation's lidar scale (`lidar_range_m`) is
    /// the smaller of the lidar's maximum range and the configuration's (a model's layout
    /// fixes it), and the lidar's noise model is not switched on here: realistic sensing is a
    /// condition of its own, off by default.
    ///
    /// With the `paper` profile and a default `cfg`, `cfg` is unchanged.
    pub fn apply(&self, cfg: &mut EnvConfig) {
        cfg.actions = self.actions();
        cfg.physics.robot_footprint = self.footprint;
        cfg.physics.robot_mass_kg = self.mass_kg;
        cfg.n_rays = self.lidar.beams;
        cfg.lidar_min_range_m = self.lidar.min_range_m;
        cfg.lidar_range_m = cfg.lidar_range_m.min(self.lidar.max_range_m);
        cfg.control_period_s = self.control_period_s;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_profile_leaves_the_default_config_alone() {
        let mut cfg = EnvConfig::default();
        RobotProfile::builtin("paper").unwrap().apply(&mut cfg);
        assert_eq!(cfg, EnvConfig::default());
    }

    #[test]
    fn every_builtin_validates_and_round_trips_through_toml() {
        for p in RobotProfile::builtins() {
            p.validate().unwrap();
            let text = toml::to_string(&p).unwrap();
            assert_eq!(RobotProfile::from_toml(&text, "test").unwrap(), p);
        }
    }

    #[test]
    fn turtlebot_actions_are_within_the_firmware_limits() {
        for name in ["tb3_burger", "tb3_waffle_pi"] {
            let p = RobotProfile::builtin(name).unwrap();
            for (v, w) in p.actions() {
                assert!(v <= p.max_v_mps && w.abs() <= p.max_omega_radps, "{name}");
            }
        }
        assert_eq!(
            RobotProfile::builtin("tb3_burger").unwrap().action_v(),
            0.22
        );
    }

    #[test]
    fn the_example_profiles_load() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/robots");
        let mut n = 0;
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "toml") {
                let p = RobotProfile::resolve(path.to_str().unwrap()).unwrap();
                assert!(!p.name.is_empty());
                n += 1;
            }
        }
        assert!(n >= 2, "expected the example profiles in {dir}");
        let lds02 = RobotProfile::resolve(&format!("{dir}/tb3_burger_lds02.toml")).unwrap();
        assert_eq!(lds02.lidar.no_return, NoReturn::NotFinite);
        let mut cfg = EnvConfig::default();
        lds02.apply(&mut cfg);
        // The observation keeps the model's 3.5 m scale; the sensor's minimum is LDS-02's.
        assert_eq!((cfg.lidar_range_m, cfg.lidar_min_range_m), (3.5, 0.16));
    }

    #[test]
    fn unknown_names_and_bad_files_are_named_errors() {
        let e = RobotProfile::resolve("roomba").unwrap_err().to_string();
        assert!(e.contains("roomba") && e.contains("tb3_burger"), "{e}");
        let e = RobotProfile::resolve("/nonexistent/robot.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("/nonexistent/robot.toml"), "{e}");
        let mut p = RobotProfile::builtin("paper").unwrap();
        p.lidar.min_range_m = 5.0;
        assert!(p
            .validate()
            .unwrap_err()
            .to_string()
            .contains("min_range_m"));
        let e = RobotProfile::from_toml("name = \"x\"\n", "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("x.toml"), "{e}");
    }
}
