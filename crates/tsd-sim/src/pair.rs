//! The object and the robot of a run, resolved once from what a front end was given
//! (`--object`, `--robot`, `--perturb`; Python's `object=`, `robot=`, `perturb=`), and how they
//! enter the environment's configuration and the planner's.
//!
//! Every front end (the CLI's eval, train and decompose, the Python envs, `tsd.evaluate`,
//! `tsd.train`, `tsd.decompose`) goes through [`Pair::resolve`], so the text forms are parsed in
//! one place and mean the same thing everywhere.

use serde::Serialize;
use tsd_decomp::{DecompConfig, Footprint, ObjectSpec};

use crate::robot::{RobotProfile, DEFAULT_ROBOT};
use crate::sensing::{SensingConfig, SENSING_SETS};
use crate::{EnvConfig, Result};

/// The object, the robot and the sensing conditions of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct Pair {
    /// The pushed object.
    pub object: ObjectSpec,
    /// The robot.
    pub robot: RobotProfile,
    /// The sensing and actuation conditions (off unless asked for).
    pub sensing: SensingConfig,
}

impl Default for Pair {
    /// The paper's box and robot, ideal sensing.
    fn default() -> Self {
        Pair {
            object: ObjectSpec::default(),
            robot: RobotProfile::builtin(DEFAULT_ROBOT).expect("the default robot is built in"),
            sensing: SensingConfig::default(),
        }
    }
}

impl Pair {
    /// Resolve the text forms; `None` is the default (the paper's box, the `paper` robot, no
    /// perturbation). Errors name the flag's value and what is wrong with it.
    pub fn resolve(
        object: Option<&str>,
        robot: Option<&str>,
        perturb: Option<&str>,
    ) -> Result<Pair> {
        let d = Pair::default();
        let given = PairArgs::new(object, robot, perturb).resolve()?;
        Ok(Pair {
            object: given.object.unwrap_or(d.object),
            robot: given.robot.unwrap_or(d.robot),
            sensing: given.sensing.unwrap_or(d.sensing),
        })
    }

    /// Whether this is the default pair (the paper's box and robot, ideal sensing).
    pub fn is_default(&self) -> bool {
        *self == Pair::default()
    }

    /// Put the pair into an environment's configuration: the robot's profile
    /// ([`RobotProfile::apply`]), the object, the sensing conditions.
    pub fn apply_env(&self, cfg: &mut EnvConfig) {
        self.robot.apply(cfg);
        cfg.physics.object = self.object;
        cfg.sensing = self.sensing.clone();
    }

    /// The planner's configuration for the pair: `base` with the clearances of the object
    /// (see `DecompConfig::for_object`), and of the robot where it is wider than the object
    /// (`DecompConfig::for_robot_width`).
    pub fn decomp_config(&self, base: DecompConfig) -> DecompConfig {
        planner_config(
            base,
            &self.object,
            &self.robot.footprint,
            crate::PhysicsConfig::default().collision_margin_m,
        )
    }
}

/// The text forms a front end was given for the pair, each optional: `object` (`box:0.55`,
/// `rect:0.6x0.3`, `cylinder:0.4`, each with an optional `,mass=KG,friction=MU`), `robot`
/// (a profile's name or a TOML file) and `perturb` (a named set of sensing conditions or a
/// TOML file). A part left out keeps what the configuration it is laid over holds: the
/// default configuration's (the paper's box and robot, ideal sensing) for a new environment
/// or a training run, the model's own for an evaluation.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct PairArgs {
    /// The object's text form.
    pub object: Option<String>,
    /// The robot profile's name or file.
    pub robot: Option<String>,
    /// The sensing conditions' name or file.
    pub perturb: Option<String>,
}

/// The parts of a pair a front end gave, resolved ([`PairArgs::resolve`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GivenPair {
    /// The object, if given.
    pub object: Option<ObjectSpec>,
    /// The robot, if given.
    pub robot: Option<RobotProfile>,
    /// The sensing conditions, if given.
    pub sensing: Option<SensingConfig>,
    /// The `perturb` text as given (a named set's name or a file's path).
    pub perturb: Option<String>,
}

/// How a report names a run's pair: the object's canonical text form, the robot profile's
/// name and the sensing conditions' name (a named set's, else the file given, else
/// `custom`).
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct PairLabels {
    /// The object, e.g. `box:0.4,mass=0.5,friction=0.5`.
    pub object: String,
    /// The robot: a built-in profile's name, a profile file's `name`, or `custom` when the
    /// configuration matches no built-in profile.
    pub robot: String,
    /// The sensing conditions: `none`, `realistic`, the file given, or `custom`.
    pub perturb: String,
}

impl PairArgs {
    /// The text forms from borrowed strings.
    pub fn new(object: Option<&str>, robot: Option<&str>, perturb: Option<&str>) -> PairArgs {
        PairArgs {
            object: object.map(str::to_string),
            robot: robot.map(str::to_string),
            perturb: perturb.map(str::to_string),
        }
    }

    /// Whether nothing was given.
    pub fn is_empty(&self) -> bool {
        self.object.is_none() && self.robot.is_none() && self.perturb.is_none()
    }

    /// Parse the given parts: [`ObjectSpec::parse`], [`RobotProfile::resolve`],
    /// [`SensingConfig::resolve`]. Errors name the value and what is wrong with it (a missing
    /// profile or conditions file is [`crate::SimError::Io`], naming the file).
    pub fn resolve(&self) -> Result<GivenPair> {
        Ok(GivenPair {
            object: self.object.as_deref().map(parse_object).transpose()?,
            robot: self
                .robot
                .as_deref()
                .map(RobotProfile::resolve)
                .transpose()?,
            sensing: self
                .perturb
                .as_deref()
                .map(SensingConfig::resolve)
                .transpose()?,
            perturb: self.perturb.clone(),
        })
    }

    /// Resolve the given parts and put them into `cfg` ([`GivenPair::apply_env`]); the labels
    /// of the resulting pair.
    pub fn apply_env(&self, cfg: &mut EnvConfig) -> Result<PairLabels> {
        Ok(self.resolve()?.apply_env(cfg))
    }

    /// The planner's configuration for the object and the robot given (the paper's box and
    /// robot for a part left out): `base` with their clearances ([`Pair::decomp_config`]).
    /// `perturb` plays no part in planning and is not read.
    pub fn decomp_config(&self, base: DecompConfig) -> Result<DecompConfig> {
        let pair = Pair::resolve(self.object.as_deref(), self.robot.as_deref(), None)?;
        Ok(pair.decomp_config(base))
    }
}

impl GivenPair {
    /// Put the given parts into `cfg` (the robot's profile with [`RobotProfile::apply`], the
    /// object, the sensing conditions); the parts left out keep `cfg`'s. The labels of the
    /// resulting pair ([`labels_of`], the given robot's and conditions' names).
    pub fn apply_env(&self, cfg: &mut EnvConfig) -> PairLabels {
        if let Some(r) = &self.robot {
            r.apply(cfg);
        }
        if let Some(o) = self.object {
            cfg.physics.object = o;
        }
        if let Some(s) = &self.sensing {
            cfg.sensing = s.clone();
        }
        let mut labels = labels_of(cfg);
        if let Some(r) = &self.robot {
            labels.robot = r.name.clone();
        }
        if let (Some(p), Some(s)) = (&self.perturb, &self.sensing) {
            if sensing_name(s).is_none() {
                labels.perturb = p.clone();
            }
        }
        labels
    }
}

/// [`ObjectSpec::parse`], its error naming the text given when it names only the part at
/// fault (`object `side_m 0``: ... for `box:0`).
fn parse_object(spec: &str) -> Result<ObjectSpec> {
    ObjectSpec::parse(spec).map_err(|e| {
        let text = e.to_string();
        if text.contains(spec) {
            e.into()
        } else {
            crate::SimError::BadConfig {
                name: "object".into(),
                value: spec.into(),
                problem: text,
            }
        }
    })
}

/// The built-in robot profile whose settings `cfg` holds (its actions, footprint, mass,
/// beams, minimum range and control period, as [`RobotProfile::apply`] puts them), if any.
pub fn robot_name_of(cfg: &EnvConfig) -> Option<String> {
    RobotProfile::builtins().into_iter().find_map(|p| {
        let mut c = cfg.clone();
        p.apply(&mut c);
        (c == *cfg).then_some(p.name)
    })
}

/// The named set of sensing conditions equal to `s` (`none`, `realistic`), if any.
pub fn sensing_name(s: &SensingConfig) -> Option<&'static str> {
    SENSING_SETS
        .into_iter()
        .find(|n| SensingConfig::named(n).as_ref() == Some(s))
}

/// How a report names the pair of `cfg`: its object's canonical text form, its robot's
/// built-in profile ([`robot_name_of`], else `custom`), its conditions' named set
/// ([`sensing_name`], else `custom`).
pub fn labels_of(cfg: &EnvConfig) -> PairLabels {
    PairLabels {
        object: cfg.physics.object.spec_string(),
        robot: robot_name_of(cfg).unwrap_or_else(|| "custom".into()),
        perturb: sensing_name(&cfg.sensing).unwrap_or("custom").into(),
    }
}

/// The planner's configuration for the object and the robot of `cfg`: `base` with their
/// clearances (`DecompConfig::for_object` with the object and the robot footprint's
/// circumradius, then `DecompConfig::for_robot_width` with its width; the paper's box and
/// robot leave `base` unchanged).
pub fn decomp_config_of(cfg: &EnvConfig, base: DecompConfig) -> DecompConfig {
    planner_config(
        base,
        &cfg.physics.object,
        &cfg.physics.robot_footprint,
        cfg.physics.collision_margin_m,
    )
}

/// `base` for pushing `object` with a robot of footprint `robot` that keeps
/// `collision_margin_m` plus the buildings runner's safety margin from the walls.
fn planner_config(
    base: DecompConfig,
    object: &ObjectSpec,
    robot: &Footprint,
    collision_margin_m: f32,
) -> DecompConfig {
    base.for_object(object, robot.circumradius())
        .for_robot_width(
            robot.width_m(),
            collision_margin_m + crate::runner::BUILDINGS_SAFETY_MARGIN_M,
        )
}

/// The warnings of a model trained with `model_env` run with `run_env`: a different object
/// (when the model's observation has no object descriptor: it cannot tell the objects
/// apart), a different robot (footprint, actions or control period). `None` when both match.
pub fn pair_warning(model_env: &EnvConfig, run_env: &EnvConfig) -> Option<String> {
    let mut out = Vec::new();
    if model_env.physics.object != run_env.physics.object && !has_object_descriptor(model_env) {
        out.push(format!(
            "the model was trained with the object {} and is run with {} (its observation has no object descriptor)",
            model_env.physics.object.spec_string(),
            run_env.physics.object.spec_string()
        ));
    }
    let robot = |c: &EnvConfig| {
        (
            c.physics.robot_footprint,
            c.actions.clone(),
            c.control_period_s,
        )
    };
    if robot(model_env) != robot(run_env) {
        out.push(format!(
            "the model was trained with the robot {} and is run with {}",
            robot_text(model_env),
            robot_text(run_env)
        ));
    }
    (!out.is_empty()).then(|| out.join("; "))
}

/// A robot in words: its profile's name (when built in), footprint, actions' v and ω and
/// control period.
fn robot_text(cfg: &EnvConfig) -> String {
    let name = robot_name_of(cfg).unwrap_or_else(|| "custom".into());
    let v = cfg.actions.iter().map(|a| a.0.abs()).fold(0.0f32, f32::max);
    let w = cfg.actions.iter().map(|a| a.1.abs()).fold(0.0f32, f32::max);
    format!(
        "{name} ({}, actions at {v} m/s and {w} rad/s, {} s per action)",
        cfg.physics.robot_footprint, cfg.control_period_s
    )
}

/// A robot profile as `tsd robots --json` and Python's `tsd.robots()` give it: the profile's
/// fields, the actions' v and ω resolved and the five actions as `(v, ω)` pairs.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RobotSummary {
    /// The profile's name.
    pub name: String,
    /// One line on what it is.
    pub description: String,
    /// The footprint.
    pub footprint: tsd_decomp::Footprint,
    /// The footprint in words (`disc r 0.105 m`, `rect 0.281 × 0.306 m`).
    pub footprint_text: String,
    /// Mass, kg.
    pub mass_kg: f32,
    /// Maximum linear velocity, m/s.
    pub max_v_mps: f32,
    /// Maximum angular velocity, rad/s.
    pub max_omega_radps: f32,
    /// The driving actions' forward speed, m/s.
    pub action_v_mps: f32,
    /// The turning actions' turn rate, rad/s.
    pub action_omega_radps: f32,
    /// The five actions, `(v, ω)`.
    pub actions: Vec<(f32, f32)>,
    /// The lidar.
    pub lidar: crate::robot::LidarSpec,
    /// One action is held this long, s.
    pub control_period_s: f32,
}

impl RobotSummary {
    /// The summary of `p`.
    pub fn of(p: &RobotProfile) -> RobotSummary {
        RobotSummary {
            name: p.name.clone(),
            description: p.description.clone(),
            footprint: p.footprint,
            footprint_text: p.footprint.to_string(),
            mass_kg: p.mass_kg,
            max_v_mps: p.max_v_mps,
            max_omega_radps: p.max_omega_radps,
            action_v_mps: p.action_v(),
            action_omega_radps: p.action_omega(),
            actions: p.actions(),
            lidar: p.lidar.clone(),
            control_period_s: p.control_period_s,
        }
    }
}

/// Whether `cfg`'s observation carries the object's descriptor (an `object_descriptor: true`
/// setting, in configurations that have one).
fn has_object_descriptor(cfg: &EnvConfig) -> bool {
    toml::Table::try_from(cfg)
        .ok()
        .and_then(|t| t.get("object_descriptor").and_then(toml::Value::as_bool))
        .unwrap_or(false)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nothing_given_leaves_the_configuration_and_names_the_paper_pair() {
        let mut cfg = EnvConfig::default();
        let labels = PairArgs::default().apply_env(&mut cfg).unwrap();
        assert_eq!(cfg, EnvConfig::default());
        assert_eq!(
            labels,
            PairLabels {
                object: "box:0.4,mass=0.5,friction=0.5".into(),
                robot: "paper".into(),
                perturb: "none".into(),
            }
        );
        let mut d = EnvConfig::default();
        Pair::default().apply_env(&mut d);
        assert_eq!(
            d,
            EnvConfig::default(),
            "the default pair is the default config"
        );
    }

    #[test]
    fn given_parts_are_applied_and_named_the_rest_kept() {
        let mut cfg = EnvConfig::default();
        let args = PairArgs::new(Some("cylinder:0.4"), Some("tb3_burger"), Some("realistic"));
        let labels = args.apply_env(&mut cfg).unwrap();
        assert_eq!(labels.object, "cylinder:0.4,mass=0.5,friction=0.5");
        assert_eq!(
            (labels.robot.as_str(), labels.perturb.as_str()),
            ("tb3_burger", "realistic")
        );
        let mut want = EnvConfig::default();
        Pair::resolve(Some("cylinder:0.4"), Some("tb3_burger"), Some("realistic"))
            .unwrap()
            .apply_env(&mut want);
        assert_eq!(
            cfg, want,
            "the same as Pair::resolve + apply_env over the default"
        );
        // Over that, only the object: the robot and the conditions stay.
        let labels = PairArgs::new(Some("box:0.55"), None, None)
            .apply_env(&mut cfg)
            .unwrap();
        assert_eq!(
            cfg.actions,
            RobotProfile::builtin("tb3_burger").unwrap().actions()
        );
        assert_eq!(
            (labels.robot.as_str(), labels.perturb.as_str()),
            ("tb3_burger", "realistic")
        );
    }

    #[test]
    fn warnings_name_the_object_and_the_robot_that_differ() {
        let model = EnvConfig::default();
        assert_eq!(pair_warning(&model, &model), None);
        let mut run = model.clone();
        PairArgs::new(Some("rect:0.6x0.3"), None, None)
            .apply_env(&mut run)
            .unwrap();
        let w = pair_warning(&model, &run).unwrap();
        assert!(w.contains("box:0.4") && w.contains("rect:0.6x0.3"), "{w}");
        assert!(!w.contains("robot"), "{w}");
        let mut run = model.clone();
        PairArgs::new(None, Some("tb3_waffle_pi"), Some("realistic"))
            .apply_env(&mut run)
            .unwrap();
        let w = pair_warning(&model, &run).unwrap();
        assert!(w.contains("paper") && w.contains("tb3_waffle_pi"), "{w}");
        assert!(!w.contains("object"), "sensing is no mismatch: {w}");
    }

    #[test]
    fn bad_values_are_named_errors() {
        for (args, words) in [
            (PairArgs::new(Some("sphere:0.4"), None, None), "sphere"),
            (PairArgs::new(Some("box:0"), None, None), "box:0"),
            (PairArgs::new(None, Some("roomba"), None), "roomba"),
            (PairArgs::new(None, None, Some("stormy")), "stormy"),
            (
                PairArgs::new(None, Some("/nonexistent/r.toml"), None),
                "/nonexistent/r.toml",
            ),
        ] {
            let e = args.resolve().unwrap_err().to_string();
            assert!(e.contains(words), "{args:?}: {e}");
        }
    }

    #[test]
    fn the_planner_follows_the_object() {
        let base = DecompConfig::new(12.0, 4.0);
        assert_eq!(
            PairArgs::default().decomp_config(base.clone()).unwrap(),
            base
        );
        let big = PairArgs::new(Some("box:0.6"), None, None)
            .decomp_config(base.clone())
            .unwrap();
        assert!(big.min_clearance_m > base.min_clearance_m, "{big:?}");
    }
}

#[cfg(test)]
mod descriptor_tests {
    use super::*;

    #[test]
    fn todays_configurations_have_no_object_descriptor() {
        assert!(toml::Table::try_from(EnvConfig::default()).is_ok());
        assert!(!has_object_descriptor(&EnvConfig::default()));
    }
}
