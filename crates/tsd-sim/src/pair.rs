//! The object and the robot of a run, resolved once from what a front end was given
//! (`--object`, `--robot`, `--perturb`; Python's `object=`, `robot=`, `perturb=`), and how they
//! enter the environment's configuration and the planner's.
//!
//! Every front end (the CLI's eval, train and decompose, the Python envs, `tsd.evaluate`,
//! `tsd.train`, `tsd.decompose`) goes through [`Pair::resolve`], so the text forms are parsed in
//! one place and mean the same thing everywhere.

use tsd_decomp::{DecompConfig, ObjectSpec};

use crate::robot::{RobotProfile, DEFAULT_ROBOT};
use crate::sensing::SensingConfig;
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
        Ok(Pair {
            object: match object {
                Some(s) => ObjectSpec::parse(s)?,
                None => d.object,
            },
            robot: match robot {
                Some(s) => RobotProfile::resolve(s)?,
                None => d.robot,
            },
            sensing: match perturb {
                Some(s) => SensingConfig::resolve(s)?,
                None => d.sensing,
            },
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
    /// (see `DecompConfig::for_object`).
    pub fn decomp_config(&self, base: DecompConfig) -> DecompConfig {
        base.for_object(&self.object, self.robot.footprint.circumradius())
    }
}
