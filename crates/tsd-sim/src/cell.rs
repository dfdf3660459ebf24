//! One evaluation cell, built the same way for `tsd eval` and `tsd.evaluate`: which shipped
//! model by default, the L and d_max defaults, the `paper` override (the paper's planner,
//! runner and empty-SLE models), the runner and when it plans again, the object, the robot
//! and the sensing conditions (laid over the model's environment, [`crate::pair`]), and the
//! report's fields.
//! The front ends only translate their arguments into [`CellArgs`] and print or return the
//! [`CellReport`]; loading the model is tsd-dqn's (`tsd_dqn::resolve`).

use serde::Serialize;
use tsd_decomp::{decompose, DecompConfig, Map, Plan};

use crate::eval::{defaults, evaluate_plan, EvalConfig, EvalReport};
pub use crate::eval::{needs_replanner, replanner_for};
use crate::pair::{decomp_config_of, pair_warning, PairArgs, PairLabels};
use crate::sensing::SensingConfig;
use crate::{EnvConfig, Policy, Result, RunnerConfig, SimError, Vec2};

/// The shipped model families: `paper` (`sle<L>`, trained in the empty SLE as the paper),
/// `buildings` (`buildings<L>`, trained in the SLE's building regime with the paper's box and
/// robot) and `any` (`any_<robot><L>`, one per built-in robot profile: layout v2, trained in
/// the building regime with clutter, objects drawn from `mixed` and realistic sensing;
/// shipped at L = 12 m only, [`ANY_FAMILY_SLE_M`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModelFamily {
    /// `sle<L>`: the empty SLE, as the paper.
    Paper,
    /// `buildings<L>`: the SLE's building regime.
    Buildings,
    /// `any_<robot><L>`: any object, per robot.
    Any,
}

/// The SLE sides the `any` family is shipped at, m.
pub const ANY_FAMILY_SLE_M: &[f32] = &[12.0];

/// The robot profiles with a `buildings` model of their own, `buildings_<robot><L>`, and the
/// SLE sides it is shipped at, m: fine-tuned from `buildings<L>` in the building regime with
/// that robot and objects drawn from `mixed` (layout v2), then interpolated with
/// `buildings<L>` (`tsd interpolate`; models/README.md has the recipe and its figures).
/// `tsd eval --robot` picks it in the `buildings` family; the other robots and sides keep
/// `buildings<L>`.
pub const ROBOT_BUILDINGS_MODELS: &[(&str, &[f32])] =
    &[("tb3_burger", &[12.0]), ("tb3_waffle_pi", &[12.0])];

impl ModelFamily {
    /// The family called `name` (`paper`, `buildings` or `any`).
    pub fn named(name: &str) -> Result<ModelFamily> {
        match name {
            "paper" => Ok(ModelFamily::Paper),
            "buildings" => Ok(ModelFamily::Buildings),
            "any" => Ok(ModelFamily::Any),
            other => Err(bad(
                "models",
                other,
                "unknown model family (expected `paper`, `buildings` or `any`)",
            )),
        }
    }

    /// The family's shipped model for SLE side `sle_m`: `sle<L>` or `buildings<L>`, L rounded
    /// to whole metres; for `any`, the paper robot's (`any_paper<L>`; see
    /// [`ModelFamily::model_name_for`]).
    pub fn model_name(self, sle_m: f32) -> String {
        self.model_name_for(sle_m, crate::robot::DEFAULT_ROBOT)
    }

    /// The family's shipped model for SLE side `sle_m` and the built-in robot profile
    /// `robot`: `any_<robot><L>` for `any` at a side it is shipped at, else (another side,
    /// or a robot with no family of its own) `buildings<L>`, or `any_paper<L>` for a robot
    /// that is not built in; for `buildings`, `buildings_<robot><L>` where
    /// [`ROBOT_BUILDINGS_MODELS`] has one, else `buildings<L>`; `paper` does not depend on the
    /// robot.
    pub fn model_name_for(self, sle_m: f32, robot: &str) -> String {
        let family = match self {
            ModelFamily::Paper => "paper",
            ModelFamily::Buildings => {
                let l = sle_m.round();
                if ROBOT_BUILDINGS_MODELS
                    .iter()
                    .any(|(r, sides)| *r == robot && sides.contains(&l))
                {
                    return format!("buildings_{robot}{}", l as i64);
                }
                "buildings"
            }
            ModelFamily::Any => {
                let l = sle_m.round();
                if !ANY_FAMILY_SLE_M.contains(&l) {
                    return ModelFamily::Buildings.model_name(sle_m);
                }
                let robot = if crate::robot::BUILTIN_ROBOTS.contains(&robot) {
                    robot
                } else {
                    crate::robot::DEFAULT_ROBOT
                };
                return format!("any_{robot}{}", l as i64);
            }
        };
        defaults::model_name(family, sle_m).expect("both families are known to model_name")
    }
}

fn bad(name: &str, value: impl ToString, problem: &str) -> SimError {
    SimError::BadConfig {
        name: name.into(),
        value: value.to_string(),
        problem: problem.into(),
    }
}

/// What a front end asks of an evaluation, its arguments translated; `None` is the default.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CellArgs {
    /// SLE side L, m (default: the model's own; without a model, [`defaults::SLE_SIZE_M`]).
    pub sle_size: Option<f32>,
    /// d_max, m (default: [`defaults::max_subgoal_distance`] of L).
    pub max_subgoal_distance: Option<f32>,
    /// Drive straight to the goal, without decomposition (the paper's Table 4).
    pub no_tsd: bool,
    /// The paper's pipeline: its planner, its runner and the `paper` models.
    pub paper: bool,
    /// The shipped model family (default: [`defaults::MODEL_FAMILY`]; `paper` with `paper`).
    pub models: Option<String>,
    /// The runner, `buildings` (default) or `paper`.
    pub runner: Option<String>,
    /// The object (`box:0.55`, `rect:0.6x0.3`, `cylinder:0.4`, with an optional
    /// `,mass=KG,friction=MU`; default: the model's own).
    pub object: Option<String>,
    /// The robot profile, a name or a TOML file (default: the model's own).
    pub robot: Option<String>,
    /// The sensing conditions, a named set or a TOML file (default: none, whatever the model
    /// was trained with).
    pub perturb: Option<String>,
    /// Rapier steps per control period away from walls (`EnvConfig::substeps`, validated as
    /// the environment validates it; default: the model's own). Another count than the
    /// model's is warned about.
    pub substeps: Option<usize>,
}

impl CellArgs {
    /// Refuse contradictory or unknown settings: `paper` with a runner or a model family, a
    /// d_max without decomposition, an unknown family or runner, a non-positive L or d_max.
    pub fn check(&self) -> Result<()> {
        if self.paper && (self.runner.is_some() || self.models.is_some()) {
            return Err(bad(
                "paper",
                true,
                "the paper's pipeline fixes the runner and the models: drop runner and models",
            ));
        }
        if let (true, Some(d)) = (self.no_tsd, self.max_subgoal_distance) {
            return Err(bad(
                "max_subgoal_distance",
                d,
                "given without decomposition (no TSD): drop one of the two",
            ));
        }
        for (name, v) in [
            ("sle_size", self.sle_size),
            ("max_subgoal_distance", self.max_subgoal_distance),
        ] {
            if let Some(v) = v.filter(|v| !(v.is_finite() && *v > 0.0)) {
                return Err(bad(name, v, "must be a finite number greater than 0"));
            }
        }
        if let Some(m) = &self.models {
            ModelFamily::named(m)?;
        }
        if let Some(r) = &self.runner {
            RunnerConfig::named(r)?;
        }
        Ok(())
    }

    /// The model family: `paper` with the paper's pipeline, else the one asked for, else
    /// [`defaults::MODEL_FAMILY`].
    pub fn family(&self) -> Result<ModelFamily> {
        if self.paper {
            return Ok(ModelFamily::Paper);
        }
        if let Some(m) = &self.models {
            return ModelFamily::named(m);
        }
        // A robot or an object keeps the default family (with the robot's own building
        // model where one is shipped): the `any` models are not shipped (models/README.md
        // has what was tried), so `any` is asked for by name.
        ModelFamily::named(defaults::MODEL_FAMILY)
    }

    /// The shipped model used when the caller gives none: the family's model for L (the given
    /// L, else [`defaults::SLE_SIZE_M`]) and the robot, e.g. `buildings12`, or
    /// `buildings_tb3_waffle_pi12` for the Waffle Pi ([`ROBOT_BUILDINGS_MODELS`]); with the `any`
    /// family asked for, that family's model of the robot, e.g. `any_tb3_burger12`
    /// ([`ModelFamily::model_name_for`]; a profile file's robot takes its `name` when it is a
    /// built-in's, else `any_paper12`), looked up like any other name (`$TSD_MODELS_DIR`).
    pub fn default_model(&self) -> Result<String> {
        self.check()?;
        let sle = self.sle_size.unwrap_or(defaults::SLE_SIZE_M);
        let robot = match &self.robot {
            Some(r) => crate::robot::RobotProfile::resolve(r)?.name,
            None => crate::robot::DEFAULT_ROBOT.to_string(),
        };
        Ok(self.family()?.model_name_for(sle, &robot))
    }

    /// The object, the robot and the sensing conditions asked for (each optional).
    pub fn pair_args(&self) -> PairArgs {
        PairArgs {
            object: self.object.clone(),
            robot: self.robot.clone(),
            perturb: self.perturb.clone(),
        }
    }

    /// The cell's settings for a model trained at SLE side `model_sle_m` with the environment
    /// `model_env` (its metadata's): L (the given one, else the model's own), d_max (the
    /// given one, else L/2 capped at 4 m; `None` without TSD), the environment (the model's,
    /// the object, robot and sensing conditions given laid over it, the conditions off when
    /// none are given), the planner (the paper's with `paper`, else the default; with the
    /// clearances of the object and the robot) and the runner.
    pub fn settings(&self, model_sle_m: f32, model_env: &EnvConfig) -> Result<CellSettings> {
        self.check()?;
        let mut env = EnvConfig {
            sensing: SensingConfig::default(),
            ..model_env.clone()
        };
        let labels = self.pair_args().apply_env(&mut env)?;
        let mismatch = pair_warning(model_env, &env);
        let mut physics = None;
        if let Some(n) = self.substeps {
            // The environment's own rule (1..=100) refuses a bad count.
            env.substeps = n;
            env.validate()?;
            if n != model_env.substeps {
                physics = Some(format!(
                    "the model was trained at substeps = {} and is run at substeps = {n} (rapier steps per control period)",
                    model_env.substeps
                ));
            }
        }
        let sle = self.sle_size.unwrap_or(model_sle_m);
        let dmax = (!self.no_tsd).then(|| {
            self.max_subgoal_distance
                .unwrap_or_else(|| defaults::max_subgoal_distance(sle))
        });
        let plan_dmax = dmax.unwrap_or(sle / 2.0);
        let decomp = decomp_config_of(
            &env,
            if self.paper {
                DecompConfig::paper(sle, plan_dmax)
            } else {
                DecompConfig::new(sle, plan_dmax)
            },
        );
        let runner = if self.paper {
            RunnerConfig::paper()
        } else {
            RunnerConfig::named(self.runner.as_deref().unwrap_or("buildings"))?
        };
        Ok(CellSettings {
            sle,
            dmax,
            decomp,
            runner,
            model_sle_size: model_sle_m,
            warning: join_warnings(
                join_warnings(sle_warning(model_sle_m, sle), mismatch.clone()),
                physics,
            ),
            pair_warning: mismatch,
            env,
            labels,
        })
    }
}

/// A model run at an L it was not trained for is a fair experiment, but the report says so.
pub fn sle_warning(model_sle_m: f32, sle_m: f32) -> Option<String> {
    (model_sle_m != sle_m).then(|| {
        format!("the model was trained for L = {model_sle_m} m and is run at L = {sle_m} m")
    })
}

/// Two optional warnings as one (`; ` between them).
fn join_warnings(a: Option<String>, b: Option<String>) -> Option<String> {
    match (a, b) {
        (Some(a), Some(b)) => Some(format!("{a}; {b}")),
        (a, b) => a.or(b),
    }
}

/// The settings of a cell ([`CellArgs::settings`]); a front end may lay its own files or
/// arguments over `decomp` and `runner` (L and d_max stay the cell's: [`EvalCell::decomp_config`]).
#[derive(Clone, Debug, PartialEq)]
pub struct CellSettings {
    /// SLE side L, m.
    pub sle: f32,
    /// d_max, m; `None` without decomposition.
    pub dmax: Option<f32>,
    /// The planner's settings (L and d_max set: d_max is L/2 without TSD, for the plan that
    /// gives the shortest path and the picture).
    pub decomp: DecompConfig,
    /// The runner.
    pub runner: RunnerConfig,
    /// The SLE side the model was trained at, m.
    pub model_sle_size: f32,
    /// Set when L is not the model's own ([`sle_warning`]), or the object or the robot not
    /// the model's ([`crate::pair::pair_warning`]).
    pub warning: Option<String>,
    /// The part of `warning` on the object or the robot ([`crate::pair::pair_warning`]),
    /// which Python also raises as a `UserWarning`.
    pub pair_warning: Option<String>,
    /// The environment of the cell: the model's, with the object, robot and sensing
    /// conditions asked for.
    pub env: EnvConfig,
    /// The names of the cell's object, robot and sensing conditions.
    pub labels: PairLabels,
}

impl CellSettings {
    /// The cell of these settings on `map` from `start` to `goal`.
    pub fn cell<'a>(&'a self, map: &'a Map, start: Vec2, goal: Vec2) -> EvalCell<'a> {
        EvalCell {
            map,
            start,
            goal,
            sle: self.sle,
            dmax: self.dmax,
            decomp: &self.decomp,
            runner: &self.runner,
        }
    }
}

/// One cell of the paper's tables: a map and task, L, and d_max (`None`: without TSD).
#[derive(Clone, Copy, Debug)]
pub struct EvalCell<'a> {
    /// The map.
    pub map: &'a Map,
    /// The box's start.
    pub start: Vec2,
    /// The goal.
    pub goal: Vec2,
    /// SLE side, m.
    pub sle: f32,
    /// d_max, m; `None` without decomposition.
    pub dmax: Option<f32>,
    /// The other decomposition settings.
    pub decomp: &'a DecompConfig,
    /// The sub-goal runner.
    pub runner: &'a RunnerConfig,
}

impl EvalCell<'_> {
    /// The decomposition settings of the cell: its L and d_max (L/2 without TSD, for the plan
    /// that gives the shortest path and the picture) over its other settings.
    pub fn decomp_config(&self) -> DecompConfig {
        DecompConfig {
            sle_size_m: self.sle,
            max_subgoal_distance_m: self.dmax.unwrap_or(self.sle / 2.0),
            ..self.decomp.clone()
        }
    }

    /// The cell's plan (always made: it gives the shortest path, and the picture).
    pub fn plan(&self) -> Result<Plan> {
        Ok(decompose(
            self.map,
            self.start,
            self.goal,
            &self.decomp_config(),
        )?)
    }

    /// Evaluate the cell along `plan` (its [`EvalCell::plan`]) with `cfg`'s trials and seed
    /// and the cell's runner.
    pub fn evaluate<P, F>(
        &self,
        plan: &Plan,
        env_cfg: &EnvConfig,
        make_policy: F,
        cfg: &EvalConfig,
    ) -> Result<EvalReport>
    where
        P: Policy,
        F: Fn() -> P + Sync,
    {
        let cfg = EvalConfig {
            runner: self.runner.clone(),
            ..cfg.clone()
        };
        evaluate_plan(
            self.map,
            plan,
            &self.decomp_config(),
            self.sle,
            self.dmax,
            env_cfg,
            make_policy,
            &cfg,
        )
    }

    /// Plan and evaluate ([`EvalCell::plan`], [`EvalCell::evaluate`]).
    pub fn run<P, F>(
        &self,
        env_cfg: &EnvConfig,
        make_policy: F,
        cfg: &EvalConfig,
    ) -> Result<(EvalReport, Plan)>
    where
        P: Policy,
        F: Fn() -> P + Sync,
    {
        let plan = self.plan()?;
        let report = self.evaluate(&plan, env_cfg, make_policy, cfg)?;
        Ok((report, plan))
    }
}

/// What every evaluation report says about what ran, on a map ([`CellReport`]) and in the SLE
/// (`tsd_dqn::SleEvalReport`): the model and its L, the warning, the object, robot and sensing
/// conditions, the physics substeps.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunLabels {
    /// The model's path (`<built-in>/NAME.safetensors` for a built-in model).
    pub model: Option<String>,
    /// The SLE side the model was trained at, m.
    pub model_sle_size: f32,
    /// Set when the cell's L, object or robot is not the model's own.
    pub warning: Option<String>,
    /// The object, its canonical text form (`box:0.4,mass=0.5,friction=0.5`).
    pub object: String,
    /// The robot profile's name (`custom` for settings no built-in profile has).
    pub robot: String,
    /// The sensing conditions (`none`, `realistic`, the file given, or `custom`).
    pub perturb: String,
    /// Rapier steps per control period away from walls (the model's, or the one asked for).
    pub substeps: usize,
}

impl RunLabels {
    /// The labels of a run with `settings` and the model at `model`.
    pub fn new(settings: &CellSettings, model: Option<String>) -> RunLabels {
        RunLabels {
            model,
            model_sle_size: settings.model_sle_size,
            warning: settings.warning.clone(),
            object: settings.labels.object.clone(),
            robot: settings.labels.robot.clone(),
            perturb: settings.labels.perturb.clone(),
            substeps: settings.env.substeps,
        }
    }
}

/// The report of a map evaluation, the same fields from `tsd eval --json` and
/// `tsd.evaluate`: the [`EvalReport`]'s (its `trial_results` only when kept), the
/// [`RunLabels`], and the picture written.
#[derive(Clone, Debug, Serialize)]
pub struct CellReport {
    /// The evaluation's summary.
    #[serde(flatten)]
    pub report: EvalReport,
    /// What ran.
    #[serde(flatten)]
    pub labels: RunLabels,
    /// The picture written, if any.
    pub picture: Option<String>,
}

impl CellReport {
    /// The report of `report` run with `settings`; its per-trial results are dropped unless
    /// `keep_trials`.
    pub fn new(
        mut report: EvalReport,
        settings: &CellSettings,
        model: Option<String>,
        picture: Option<String>,
        keep_trials: bool,
    ) -> CellReport {
        if !keep_trials {
            report.trial_results.clear();
        }
        CellReport {
            report,
            labels: RunLabels::new(settings, model),
            picture,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn l_is_the_models_own_unless_given_and_d_max_follows_it() {
        let s = CellArgs::default()
            .settings(6.0, &EnvConfig::default())
            .unwrap();
        assert_eq!(
            (s.sle, s.dmax, s.warning.as_deref()),
            (6.0, Some(3.0), None)
        );
        assert_eq!(s.decomp, DecompConfig::new(6.0, 3.0));
        assert_eq!(s.runner, RunnerConfig::buildings());
        let args = CellArgs {
            sle_size: Some(12.0),
            ..CellArgs::default()
        };
        let s = args.settings(6.0, &EnvConfig::default()).unwrap();
        assert_eq!((s.sle, s.dmax), (12.0, Some(4.0)), "d_max is capped at 4 m");
        assert!(s.warning.unwrap().contains("trained for L = 6 m"));
        let args = CellArgs {
            no_tsd: true,
            ..CellArgs::default()
        };
        let s = args.settings(8.0, &EnvConfig::default()).unwrap();
        assert_eq!(s.dmax, None);
        assert_eq!(s.decomp.max_subgoal_distance_m, 4.0, "L/2 for the plan");
    }

    #[test]
    fn the_pair_is_laid_over_the_models_environment_and_named_in_the_report() {
        let d = EnvConfig::default();
        let s = CellArgs::default().settings(12.0, &d).unwrap();
        assert_eq!(s.env, d, "nothing given: the model's environment");
        assert_eq!(s.decomp, DecompConfig::new(12.0, 4.0));
        assert_eq!(
            (s.labels.robot.as_str(), s.labels.perturb.as_str()),
            ("paper", "none")
        );
        let args = CellArgs {
            object: Some("box:0.6".into()),
            robot: Some("tb3_burger".into()),
            perturb: Some("realistic".into()),
            ..CellArgs::default()
        };
        let s = args.settings(12.0, &d).unwrap();
        assert_eq!(s.env.physics.object, tsd_decomp::ObjectSpec::square(0.6));
        assert_eq!(s.env.sensing, SensingConfig::realistic());
        assert!(s.decomp.min_clearance_m > DecompConfig::new(12.0, 4.0).min_clearance_m);
        let w = s.warning.clone().unwrap();
        assert!(w.contains("box:0.6") && w.contains("tb3_burger"), "{w}");
        let plan = tsd_decomp::decompose(
            &Map::square(12.0),
            Vec2::new(2.0, 6.0),
            Vec2::new(10.0, 6.0),
            &s.decomp,
        )
        .unwrap();
        let report = EvalReport {
            map: "m".into(),
            sle_size: 12.0,
            max_subgoal_distance: Some(4.0),
            trials: 0,
            successes: 0,
            success_rate: 0.0,
            mean_object_travel_m: None,
            mean_robot_travel_m: None,
            shortest_path_m: f64::from(plan.path_length_m),
            mean_steps: 0.0,
            mean_steps_success: None,
            n_subgoals: plan.subgoals.len(),
            failures: Default::default(),
            wall_time_s: 0.0,
            trial_results: Vec::new(),
        };
        let r = CellReport::new(report, &s, None, None, false);
        assert_eq!(
            (
                r.labels.object.as_str(),
                r.labels.robot.as_str(),
                r.labels.perturb.as_str()
            ),
            ("box:0.6,mass=0.5,friction=0.5", "tb3_burger", "realistic")
        );
        // A model trained with realistic sensing is evaluated without it unless asked.
        let trained = EnvConfig {
            sensing: SensingConfig::realistic(),
            ..EnvConfig::default()
        };
        let s = CellArgs::default().settings(12.0, &trained).unwrap();
        assert!(s.env.sensing.is_off() && s.warning.is_none());
    }

    #[test]
    fn substeps_are_the_models_unless_asked_and_another_count_is_warned_about() {
        let trained = EnvConfig {
            substeps: 4,
            ..EnvConfig::default()
        };
        let s = CellArgs::default().settings(12.0, &trained).unwrap();
        assert_eq!(s.env.substeps, 4);
        assert!(s.warning.is_none());
        let asked = |n| CellArgs {
            substeps: Some(n),
            ..CellArgs::default()
        };
        let s = asked(4).settings(12.0, &trained).unwrap();
        assert_eq!(s.env.substeps, 4);
        assert!(s.warning.is_none(), "{:?}", s.warning);
        let s = asked(1).settings(12.0, &trained).unwrap();
        assert_eq!(s.env.substeps, 1);
        let w = s.warning.expect("a warning");
        assert!(
            w.contains("trained at substeps = 4 and is run at substeps = 1"),
            "{w}"
        );
        for bad in [0, 101] {
            let err = asked(bad).settings(12.0, &trained).unwrap_err().to_string();
            assert!(
                err.contains("substeps") && err.contains(&bad.to_string()),
                "{err}"
            );
        }
    }

    #[test]
    fn the_paper_pipeline_fixes_planner_runner_and_models() {
        let args = CellArgs {
            paper: true,
            ..CellArgs::default()
        };
        assert_eq!(args.default_model().unwrap(), "sle12");
        let s = args.settings(12.0, &EnvConfig::default()).unwrap();
        assert_eq!(s.decomp, DecompConfig::paper(12.0, 4.0));
        assert_eq!(s.runner, RunnerConfig::paper());
        assert_eq!(CellArgs::default().default_model().unwrap(), "buildings12");
        let args = CellArgs {
            sle_size: Some(6.4),
            models: Some("paper".into()),
            ..CellArgs::default()
        };
        assert_eq!(args.default_model().unwrap(), "sle6");
    }

    #[test]
    fn the_any_family_is_picked_by_name_per_robot_and_a_robot_alone_keeps_the_default() {
        let with = |robot: Option<&str>, object: Option<&str>, sle: Option<f32>| CellArgs {
            robot: robot.map(str::to_string),
            object: object.map(str::to_string),
            sle_size: sle,
            models: Some("any".into()),
            ..CellArgs::default()
        };
        let name = |a: CellArgs| a.default_model().unwrap();
        assert_eq!(
            name(with(Some("tb3_burger"), None, None)),
            "any_tb3_burger12"
        );
        assert_eq!(
            name(with(Some("tb3_waffle_pi"), Some("box:0.55"), None)),
            "any_tb3_waffle_pi12"
        );
        assert_eq!(name(with(None, Some("cylinder:0.4"), None)), "any_paper12");
        assert_eq!(name(with(Some("paper"), None, None)), "any_paper12");
        // The family is made at 12 m only: another side keeps the building models.
        assert_eq!(
            name(with(Some("tb3_burger"), None, Some(8.0))),
            "buildings8"
        );
        // Without a family, a robot takes its own building model (an object alone changes
        // nothing); the paper's pipeline keeps its models.
        let plain = CellArgs {
            models: None,
            ..with(Some("tb3_burger"), Some("box:0.55"), None)
        };
        assert_eq!(name(plain.clone()), "buildings_tb3_burger12");
        let paper_robot = CellArgs {
            models: None,
            ..with(None, Some("box:0.55"), None)
        };
        assert_eq!(name(paper_robot), "buildings12");
        let paper = CellArgs {
            paper: true,
            ..plain
        };
        assert_eq!(name(paper), "sle12");
        assert!(with(Some("roomba"), None, None).default_model().is_err());
    }

    #[test]
    fn a_robot_with_a_building_model_of_its_own_gets_it_at_the_sides_it_is_shipped_at() {
        let with = |robot: Option<&str>, sle: Option<f32>, models: Option<&str>| CellArgs {
            robot: robot.map(str::to_string),
            sle_size: sle,
            models: models.map(str::to_string),
            object: Some("box:0.55".into()),
            ..CellArgs::default()
        };
        let name = |a: CellArgs| a.default_model().unwrap();
        assert_eq!(
            name(with(Some("tb3_waffle_pi"), None, None)),
            "buildings_tb3_waffle_pi12"
        );
        assert_eq!(
            name(with(Some("tb3_waffle_pi"), None, Some("buildings"))),
            "buildings_tb3_waffle_pi12"
        );
        assert_eq!(
            name(with(Some("tb3_waffle_pi"), Some(8.0), None)),
            "buildings8"
        );
        assert_eq!(
            name(with(Some("tb3_burger"), None, None)),
            "buildings_tb3_burger12"
        );
        assert_eq!(
            name(with(Some("tb3_burger"), Some(6.0), None)),
            "buildings6"
        );
        assert_eq!(name(with(None, None, None)), "buildings12");
        assert_eq!(
            name(with(Some("tb3_waffle_pi"), None, Some("paper"))),
            "sle12"
        );
        let paper = CellArgs {
            paper: true,
            ..with(Some("tb3_waffle_pi"), None, None)
        };
        assert_eq!(name(paper), "sle12");
    }

    #[test]
    fn contradictions_and_unknown_names_are_refused() {
        for (args, words) in [
            (
                CellArgs {
                    paper: true,
                    runner: Some("paper".into()),
                    ..CellArgs::default()
                },
                "fixes the runner",
            ),
            (
                CellArgs {
                    no_tsd: true,
                    max_subgoal_distance: Some(2.0),
                    ..CellArgs::default()
                },
                "without decomposition",
            ),
            (
                CellArgs {
                    models: Some("x".into()),
                    ..CellArgs::default()
                },
                "unknown model family",
            ),
            (
                CellArgs {
                    runner: Some("x".into()),
                    ..CellArgs::default()
                },
                "unknown runner",
            ),
            (
                CellArgs {
                    sle_size: Some(f32::NAN),
                    ..CellArgs::default()
                },
                "sle_size",
            ),
        ] {
            let e = args
                .settings(12.0, &EnvConfig::default())
                .unwrap_err()
                .to_string();
            assert!(e.contains(words), "{args:?}: {e}");
        }
    }

    #[test]
    fn a_replanner_only_with_tsd_and_a_runner_that_needs_one() {
        let map = Map::square(6.0);
        let d = DecompConfig::new(6.0, 3.0);
        let g = Vec2::new(4.0, 3.0);
        let b = RunnerConfig::buildings();
        assert!(replanner_for(&map, &d, g, &b, true).unwrap().is_some());
        assert!(replanner_for(&map, &d, g, &b, false).unwrap().is_none());
        let p = RunnerConfig::paper();
        assert!(replanner_for(&map, &d, g, &p, true).unwrap().is_none());
    }
}
