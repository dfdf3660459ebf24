//! Realistic sensing and actuation: the conditions a real robot adds to the simulator's ideal
//! lidar, poses and velocity tracking. All are off by default, drawn from the episode's seed
//! (reproducible), and apply in training as at evaluation.
//!
//! `tsd eval --perturb NAME|FILE` and Python's `perturb=` take a named set ([`SENSING_SETS`]:
//! `none`, `realistic`) or a TOML file of [`SensingConfig`]'s fields (one file per condition
//! at the realistic level is in `examples/sensing/`).
//!
//! [`Sensing`] applies them in [`crate::PushEnv`]. It draws from its own stream, a ChaCha
//! seeded from the episode's seed at each reset, apart from the placement's and the lidar's
//! streams: with every condition off it draws nothing and the env is bit for bit what it is
//! without it. Per step, in this order:
//!
//! 1. **Actuation.** The command `(v, ω)` is executed as `s · (v, ω)` with one factor
//!    `s ~ U(velocity_scale_min, velocity_scale_max)` drawn for the step (a constant when the
//!    two are equal). A delay `d ~ U(0, max_delay_periods)` control periods is drawn: for the
//!    first `d` of the period the previous step's executed command is still executed, then the
//!    new one ([`crate::World::step_split`]). The command before the first step of an episode
//!    is a standstill.
//! 2. **Lidar** (every scan, the first observation's included). With angular jitter each beam
//!    `i` is cast at `heading + 2π i / n + U(±angle_jitter_rad)`. A reading that is a hit
//!    (below the maximum range) gets Gaussian noise of σ = max(`range_noise_floor_m`,
//!    `range_noise_fraction` · range) and is clamped to the lidar's `[min, max]` range (the
//!    sensor's physical range, as the lidar's own noise is); a beam with no hit keeps reading
//!    the maximum. Then each beam is lost with probability `dropout_prob` and reads the
//!    maximum range.
//! 3. **Box pose.** The observation's box position gets Gaussian noise of σ =
//!    `box_position_noise_m` per axis and its yaw σ = `box_yaw_noise_rad`, drawn anew for each
//!    observation; the physics, the reward, the success test and [`crate::StepInfo`] keep the
//!    true pose. With [`SensingConfig::box_filter_alpha`] > 0 the robot runs an α-β filter
//!    (a constant-velocity tracker, one update per control period) on the estimated position,
//!    as a robot's estimator does on a tag or motion-capture pose; the policy sees the
//!    filtered position. The `realistic` set has the filter (α 0.3, β 0.05); a file with the
//!    noise alone (`box_filter_alpha` left out) is the raw estimate.
//!
//! The box's pose is estimated once per control period (at the start of an episode and after
//! each step): an observation made again in the same period (the runner moving the goal, an
//! observed scan) reuses it.

use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::{Lidar, Result, SimError, Vec2, World};

/// Mixed into the reset seed for the sensing stream (apart from the placement's and the
/// lidar's streams).
const SENSING_STREAM: u64 = 0x5e75_1e6b_a5ed_c0de;

/// The named sets of conditions, in the order `tsd eval --help` lists them.
pub const SENSING_SETS: [&str; 3] = ["none", "realistic", "mixed"];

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
    /// The probability that an episode runs with every condition off (drawn at each reset
    /// from the episode's sensing stream; 0, the default, draws nothing): a policy trained
    /// with it sees clean and perturbed episodes both (the `mixed` set).
    #[serde(skip_serializing_if = "is_zero")]
    pub episode_off_prob: f32,
    /// The gain of the robot's α-β filter on the box's estimated position, in 0..=1 (0, the
    /// default: no filter, the policy sees each estimate as it comes). Per control period:
    /// predict `x + v`, take the residual `r = z − (x + v)` of the estimate `z`, and set
    /// `x += v + α r`, `v += β r`. The yaw is not filtered.
    #[serde(skip_serializing_if = "is_zero")]
    pub box_filter_alpha: f32,
    /// The velocity gain β of the α-β filter, in 0..=1 (0 with the filter off). `realistic`'s
    /// 0.05 is about the critically damped β = α² / (2 − α) for α = 0.3.
    #[serde(skip_serializing_if = "is_zero")]
    pub box_filter_beta: f32,
}

fn is_zero(x: &f32) -> bool {
    *x == 0.0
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
            episode_off_prob: 0.0,
            box_filter_alpha: 0.0,
            box_filter_beta: 0.0,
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
    /// σ 2 cm and 0.05 rad (an AprilTag or motion-capture estimate), its position filtered by
    /// the robot's α-β filter (α 0.3, β 0.05).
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
            episode_off_prob: 0.0,
            box_filter_alpha: 0.3,
            box_filter_beta: 0.05,
        }
    }

    /// The `mixed` set, for training: `realistic` in half of the episodes, every condition off
    /// in the other half ([`SensingConfig::episode_off_prob`] 0.5), so that a policy trained
    /// with it runs both with and without the conditions.
    pub fn mixed() -> SensingConfig {
        SensingConfig {
            episode_off_prob: 0.5,
            ..SensingConfig::realistic()
        }
    }

    /// A named set (`none`, `realistic`), or `None`.
    pub fn named(name: &str) -> Option<SensingConfig> {
        match name {
            "none" => Some(SensingConfig::default()),
            "realistic" => Some(SensingConfig::realistic()),
            "mixed" => Some(SensingConfig::mixed()),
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
            ("sensing.episode_off_prob", self.episode_off_prob),
            ("sensing.box_filter_alpha", self.box_filter_alpha),
            ("sensing.box_filter_beta", self.box_filter_beta),
        ] {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                return Err(bad(name, v, "must be in 0..=1"));
            }
        }
        if self.box_filter_beta > 0.0 && self.box_filter_alpha == 0.0 {
            return Err(bad(
                "sensing.box_filter_beta",
                self.box_filter_beta,
                "the filter's velocity gain needs its position gain: set box_filter_alpha > 0 \
                 (or leave both out for no filter)",
            ));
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

impl SensingConfig {
    /// Whether a condition of the lidar (noise, dropout, jitter) is on.
    pub fn lidar_on(&self) -> bool {
        self.range_noise_floor_m > 0.0
            || self.range_noise_fraction > 0.0
            || self.dropout_prob > 0.0
            || self.angle_jitter_rad > 0.0
    }

    /// Whether a condition of the actuation (delay, velocity tracking) is on.
    pub fn actuation_on(&self) -> bool {
        self.max_delay_periods > 0.0
            || self.velocity_scale_min != 1.0
            || self.velocity_scale_max != 1.0
    }

    /// Whether the box-pose estimate is noisy.
    pub fn box_pose_on(&self) -> bool {
        self.box_position_noise_m > 0.0 || self.box_yaw_noise_rad > 0.0
    }

    /// Whether the robot filters the box's estimated position.
    pub fn box_filter_on(&self) -> bool {
        self.box_filter_alpha > 0.0
    }
}

/// The command of one control period as [`Sensing::actuate`] has it executed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Actuation {
    /// The command still executed at the start of the period (the previous step's), m/s and
    /// rad/s.
    pub previous: (f32, f32),
    /// The fraction of the period (0..=1) during which `previous` is executed.
    pub delay_periods: f32,
    /// The command executed for the rest of the period (this step's, velocity-scaled).
    pub executed: (f32, f32),
}

/// The sensing conditions of one env at run time: the configuration, the stream it draws
/// from and the command being executed (see the module documentation).
#[derive(Clone, Debug)]
pub struct Sensing {
    cfg: SensingConfig,
    /// This episode's conditions: `cfg`'s, or all off in an episode drawn off
    /// ([`SensingConfig::episode_off_prob`]).
    now: SensingConfig,
    rng: ChaCha8Rng,
    previous: (f32, f32),
    /// A one-beam lidar cast at each jittered angle (made when jitter is on).
    beam: Option<Lidar>,
    /// The legacy lidar noise σ (`EnvConfig::lidar_noise_std_m`), added to jittered beams.
    base_noise_m: f32,
    /// The box filter's state: the filtered position and its velocity per control period
    /// (`None` until the episode's first estimate).
    filter: Option<(Vec2, Vec2)>,
}

impl Sensing {
    /// The conditions `cfg` for a lidar with maximum range `max_range_m` and the legacy
    /// Gaussian noise `base_noise_m` (the env's `lidar_noise_std_m`). Errors when `cfg` does
    /// not validate.
    pub fn new(cfg: &SensingConfig, max_range_m: f32, base_noise_m: f32) -> Result<Sensing> {
        cfg.validate()?;
        let beam = if cfg.angle_jitter_rad > 0.0 {
            Some(Lidar::new(1, 0.0, max_range_m, 0.0)?)
        } else {
            None
        };
        Ok(Sensing {
            cfg: cfg.clone(),
            now: cfg.clone(),
            rng: ChaCha8Rng::seed_from_u64(SENSING_STREAM),
            previous: (0.0, 0.0),
            beam,
            base_noise_m,
            filter: None,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &SensingConfig {
        &self.cfg
    }

    /// Restart the stream from the episode's `seed`; with an
    /// [`SensingConfig::episode_off_prob`], draw whether this episode runs with the
    /// conditions off (the first draw of the stream).
    pub fn reseed(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed ^ SENSING_STREAM);
        let off =
            self.cfg.episode_off_prob > 0.0 && self.rng.random::<f32>() < self.cfg.episode_off_prob;
        self.now = if off {
            SensingConfig::default()
        } else {
            self.cfg.clone()
        };
    }

    /// The conditions of the current episode (all off in an episode drawn off).
    pub fn episode_config(&self) -> &SensingConfig {
        &self.now
    }

    /// A new episode: the robot stands still (the command before its first step is `(0, 0)`).
    pub fn start_episode(&mut self) {
        self.previous = (0.0, 0.0);
        self.filter = None;
    }

    /// What is executed in this period for the command `(v, ω)`; draws the velocity factor and
    /// the delay. With the actuation conditions off: `(v, ω)` with no delay, nothing drawn.
    pub fn actuate(&mut self, v: f32, omega: f32) -> Actuation {
        if !self.now.actuation_on() {
            return Actuation {
                previous: (v, omega),
                delay_periods: 0.0,
                executed: (v, omega),
            };
        }
        let (lo, hi) = (self.now.velocity_scale_min, self.now.velocity_scale_max);
        let s = if lo < hi {
            self.rng.random_range(lo..=hi)
        } else {
            lo
        };
        let delay = if self.now.max_delay_periods > 0.0 {
            self.rng.random_range(0.0..=self.now.max_delay_periods)
        } else {
            0.0
        };
        let executed = (v * s, omega * s);
        let a = Actuation {
            previous: self.previous,
            delay_periods: delay,
            executed,
        };
        self.previous = executed;
        a
    }

    /// Scan `world` with `lidar` into `ranges` (m) under the lidar conditions. With them off
    /// this is `lidar.scan(world, ranges)`, nothing drawn.
    pub fn scan(&mut self, lidar: &mut Lidar, world: &World, ranges: &mut [f32]) {
        if !self.now.lidar_on() {
            lidar.scan(world, ranges);
            return;
        }
        let (min, max) = (lidar.min_range_m(), lidar.max_range_m());
        if let Some(beam) = &mut self.beam {
            // Beam i at heading + 2πi/n (the lidar's convention), jittered.
            let (origin, heading) = world.robot_pose();
            let n = ranges.len();
            let j = self.now.angle_jitter_rad;
            for (i, r) in ranges.iter_mut().enumerate() {
                let a = heading
                    + std::f32::consts::TAU * i as f32 / n as f32
                    + self.rng.random_range(-j..=j);
                let mut one = [0.0f32];
                beam.scan_from(world, origin, a, &mut one);
                let mut d = one[0];
                if self.base_noise_m > 0.0 {
                    let z: f32 = StandardNormal.sample(&mut self.rng);
                    d += self.base_noise_m * z;
                }
                *r = d.clamp(min, max);
            }
        } else {
            lidar.scan(world, ranges);
        }
        let (floor, frac) = (self.now.range_noise_floor_m, self.now.range_noise_fraction);
        let noisy = floor > 0.0 || frac > 0.0;
        let p = self.now.dropout_prob;
        for r in ranges.iter_mut() {
            if noisy && *r < max {
                let sigma = floor.max(frac * *r);
                let z: f32 = StandardNormal.sample(&mut self.rng);
                *r = (*r + sigma * z).clamp(min, max);
            }
            if p > 0.0 && self.rng.random::<f32>() < p {
                *r = max;
            }
        }
    }

    /// The observation's estimate of the box's pose `(position, yaw)` for this control
    /// period: the true pose with the box-pose noise, its position through the robot's α-β
    /// filter when that is on (returned unchanged, nothing drawn, when both are off). Call it
    /// once per period: each call is a new estimate and a filter update.
    pub fn box_estimate(&mut self, (pos, yaw): (Vec2, f32)) -> (Vec2, f32) {
        let (mut pos, mut yaw) = (pos, yaw);
        if self.now.box_pose_on() {
            let mut z = || -> f32 { StandardNormal.sample(&mut self.rng) };
            let (zx, zy, zy2) = (z(), z(), z());
            let sp = self.now.box_position_noise_m;
            pos += Vec2::new(sp * zx, sp * zy);
            yaw += self.now.box_yaw_noise_rad * zy2;
        }
        if self.now.box_filter_on() {
            let (a, b) = (self.now.box_filter_alpha, self.now.box_filter_beta);
            let (x, v) = match self.filter {
                None => (pos, Vec2::ZERO),
                Some((x, v)) => {
                    let r = pos - (x + v);
                    (x + v + a * r, v + b * r)
                }
            };
            self.filter = Some((x, v));
            pos = x;
        }
        (pos, yaw)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_box_filter_follows_a_box_moving_at_constant_speed() {
        let cfg = SensingConfig {
            box_filter_alpha: 0.3,
            box_filter_beta: 0.05,
            ..SensingConfig::default()
        };
        let mut s = Sensing::new(&cfg, 3.5, 0.0).unwrap();
        s.reseed(1);
        s.start_episode();
        // A box pushed at 4 cm a period, from standing: the filter lags at first, then has
        // the velocity and no lag (and no noise to smooth: the estimate is the truth).
        let truth = |k: usize| Vec2::new(1.0 + 0.04 * k as f32, 2.0);
        let mut worst_early = 0.0f32;
        for k in 0..150 {
            let (p, yaw) = s.box_estimate((truth(k), 0.25));
            assert_eq!(yaw, 0.25, "the yaw is not filtered");
            let e = (p - truth(k)).length();
            if k == 0 {
                assert_eq!(p, truth(0), "the first estimate starts the filter");
            } else if k < 20 {
                worst_early = worst_early.max(e);
            } else if k >= 120 {
                assert!(e < 1e-3, "period {k}: {e} m behind");
            }
        }
        assert!(worst_early > 0.01, "no lag at the start: {worst_early}");
        // A new episode starts the filter again.
        s.start_episode();
        let far = Vec2::new(5.0, 5.0);
        assert_eq!(s.box_estimate((far, 0.0)).0, far);
        // With the filter off the estimate is the pose, nothing drawn.
        let mut off = Sensing::new(&SensingConfig::default(), 3.5, 0.0).unwrap();
        assert_eq!(off.box_estimate((far, 0.5)), (far, 0.5));
    }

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
