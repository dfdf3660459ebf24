//! `tsd._tsd.Controller`: the transport controller of the ROS nodes (`tsd_sim::Controller`),
//! set up as `tsd eval` sets up an evaluation cell (the same model resolver, defaults of L and
//! d_max, planner and runner), driven by observed poses and lidar beams.

use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::PyDict;
use tsd_dqn::GreedyPolicy;
use tsd_sim::cell::CellArgs;
use tsd_sim::{Controller, Observed, Vec2};

use crate::errors::{config_err, sim_err};
use crate::map::MapArg;
use crate::plan::PyPlan;
use crate::policy::{load_policy, ModelArg};

fn point(name: &str, p: (f64, f64)) -> PyResult<Vec2> {
    if p.0.is_finite() && p.1.is_finite() {
        Ok(Vec2::new(p.0 as f32, p.1 as f32))
    } else {
        Err(config_err(
            name,
            format!("({}, {})", p.0, p.1),
            "must be finite",
        ))
    }
}

fn pose(name: &str, p: (f64, f64, f64)) -> PyResult<(Vec2, f32)> {
    if p.2.is_finite() {
        Ok((point(name, (p.0, p.1))?, p.2 as f32))
    } else {
        Err(config_err(
            name,
            format!("({}, {}, {})", p.0, p.1, p.2),
            "must be finite",
        ))
    }
}

/// The transport controller: plans from `start` to `goal` on `map` as `tsd eval` does (the
/// model's L, d_max L/2 capped at 4 m, the `buildings` runner unless `runner` says otherwise),
/// then `act(robot, box, lidar)` once per control period returns the command to publish.
/// `robot` and `object` are `tsd eval --robot` / `--object`. `box_filter = (alpha, beta)`
/// passes the box's observed position through an α-β filter before the policy sees it (a tag
/// estimate's noise; `(0.3, 0.05)` is the `realistic` set's); `None`, the default: the pose as
/// observed.
#[pyclass(name = "Controller", module = "tsd._tsd")]
pub struct PyController {
    inner: Controller<GreedyPolicy>,
    plan: tsd_decomp::Plan,
    robot: String,
}

#[pymethods]
impl PyController {
    #[new]
    #[pyo3(signature = (map, start, goal, model = None, robot = None, object = None, sle_size = None, max_subgoal_distance = None, runner = None, box_filter = None))]
    #[allow(clippy::too_many_arguments)] // keyword arguments of a Python class
    fn new(
        py: Python<'_>,
        map: MapArg,
        start: (f64, f64),
        goal: (f64, f64),
        model: Option<ModelArg>,
        robot: Option<String>,
        object: Option<String>,
        sle_size: Option<f64>,
        max_subgoal_distance: Option<f64>,
        runner: Option<String>,
        box_filter: Option<(f64, f64)>,
    ) -> PyResult<Self> {
        let cell_args = CellArgs {
            sle_size: match sle_size {
                Some(s) => Some(crate::map::sle_side_arg("sle_size", s)? as f32),
                None => None,
            },
            max_subgoal_distance: max_subgoal_distance.map(|d| d as f32),
            runner: Some(runner.unwrap_or_else(|| "buildings".into())),
            object,
            robot,
            ..CellArgs::default()
        };
        cell_args.check().map_err(sim_err)?;
        let map = map.into_map()?;
        let model = match model {
            Some(m) => m,
            None => ModelArg::Path(PathBuf::from(cell_args.default_model().map_err(sim_err)?)),
        };
        let (model, model_env) = load_policy(py, model)?;
        let robot_name = tsd_sim::RobotProfile::resolve(
            cell_args.robot.as_deref().unwrap_or(tsd_sim::DEFAULT_ROBOT),
        )
        .map_err(sim_err)?
        .name;
        let settings = cell_args
            .settings(model.meta.sle_size_m, &model_env)
            .map_err(sim_err)?;
        crate::policy::warn_pair(py, settings.pair_warning.as_deref())?;
        let mut env_cfg = settings.env.clone();
        if let Some((alpha, beta)) = box_filter {
            // The robot's α-β filter on the box's observed position (the sensing module's, as
            // in `--perturb realistic`), checked here, before the plan is made.
            env_cfg.sensing.box_filter_alpha = alpha as f32;
            env_cfg.sensing.box_filter_beta = beta as f32;
            env_cfg.sensing.validate().map_err(sim_err)?;
        }
        let (start, goal) = (point("start", start)?, point("goal", goal)?);
        let cell = settings.cell(&map, start, goal);
        let plan = cell.plan().map_err(sim_err)?;
        let inner = Controller::new(
            &map,
            &plan,
            &settings.decomp,
            settings.dmax,
            &settings.runner,
            &env_cfg,
            model.policy(),
        )
        .map_err(sim_err)?;
        Ok(PyController {
            inner,
            plan,
            robot: robot_name,
        })
    }

    /// The decision for the control period that starts with this observation: `robot` and
    /// `box` as `(x, y, yaw)` in the map frame, `lidar` the model's beams (ranges / max range,
    /// `n_beams` of them; `None`: cast in the map). Returns a dict: `action` (None once ended),
    /// `v`, `omega`, `subgoal_index`, `replanned`, `replans`, `steps`, `outcome` (None while
    /// running, else `"success"` or `"failed: <reason>"`).
    #[pyo3(signature = (robot, r#box, lidar = None))]
    fn act<'py>(
        &mut self,
        py: Python<'py>,
        robot: (f64, f64, f64),
        r#box: (f64, f64, f64),
        lidar: Option<Vec<f32>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let seen = Observed {
            robot: pose("robot", robot)?,
            object: pose("box", r#box)?,
            lidar,
        };
        let cmd = self.inner.act(&seen).map_err(sim_err)?;
        let d = PyDict::new(py);
        d.set_item("action", cmd.action)?;
        d.set_item("v", cmd.v)?;
        d.set_item("omega", cmd.omega)?;
        d.set_item("subgoal_index", cmd.subgoal_index)?;
        d.set_item("replanned", cmd.replanned)?;
        d.set_item("replans", cmd.replans)?;
        d.set_item("burst", cmd.burst)?;
        d.set_item("steps", cmd.steps)?;
        d.set_item("outcome", cmd.outcome)?;
        Ok(d)
    }

    /// The plan made at construction.
    #[getter]
    fn plan(&self) -> PyPlan {
        PyPlan {
            inner: self.plan.clone(),
        }
    }

    /// The sub-goals in force (they change when the runner plans again), `[(x, y), ...]`.
    #[getter]
    fn subgoals(&self) -> Vec<(f32, f32)> {
        self.inner.subgoals().iter().map(|p| (p.x, p.y)).collect()
    }

    /// Beams of the model's lidar observation.
    #[getter]
    fn n_beams(&self) -> usize {
        self.inner.env_config().n_rays
    }

    /// The model's lidar range `(min, max)`, m.
    #[getter]
    fn lidar_range(&self) -> (f32, f32) {
        let c = self.inner.env_config();
        (c.lidar_min_range_m, c.lidar_range_m)
    }

    /// The control period, s.
    #[getter]
    fn control_period(&self) -> f32 {
        self.inner.env_config().control_period_s
    }

    /// The robot profile's name.
    #[getter]
    fn robot(&self) -> &str {
        &self.robot
    }

    /// The action set, `[(v, omega), ...]`.
    #[getter]
    fn actions(&self) -> Vec<(f32, f32)> {
        self.inner.env_config().actions.clone()
    }

    /// `None` while running, else `"success"` or `"failed: <reason>"`.
    #[getter]
    fn outcome(&self) -> Option<&str> {
        self.inner.outcome()
    }

    /// The last observation handed to the policy.
    #[getter]
    fn obs(&self) -> Vec<f32> {
        self.inner.obs().to_vec()
    }
}

/// A robot profile by name (`paper`, `tb3_burger`, `tb3_waffle_pi`; default `paper`) or TOML
/// file, as a dict of its fields (what the ROS nodes read their lidar and limits from).
#[pyfunction]
#[pyo3(signature = (spec = None))]
pub fn robot_profile<'py>(py: Python<'py>, spec: Option<&str>) -> PyResult<Bound<'py, PyAny>> {
    let profile =
        tsd_sim::RobotProfile::resolve(spec.unwrap_or(tsd_sim::DEFAULT_ROBOT)).map_err(sim_err)?;
    let text = serde_json::to_string(&profile)
        .map_err(|e| config_err("robot", spec.unwrap_or_default(), &e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}
