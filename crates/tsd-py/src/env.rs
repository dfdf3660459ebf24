//! The native pushing environment (`tsd._tsd.PushEnv`), wrapped by `tsd.PushBoxEnv` and
//! `tsd.TransportEnv`, and the helpers shared with the vector environment.

use std::sync::Arc;

use numpy::{PyArray1, PyArray3, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use tsd_decomp::{Map, SubgoalRole, WallIndex};
use tsd_sim::render::{BodySizes, LiveState, Pose, Scene};
use tsd_sim::{EndReason, EnvConfig, PushEnv, StepInfo, Vec2};

use crate::errors::{config_err, sim_err, ActionError, ConfigError};
use crate::map::{finite_point, point_array, MapArg, PyMap};
use crate::plan::PyPlan;

/// What `step_info` returns: Gymnasium's `(obs, reward, terminated, truncated, info)`.
type StepTuple<'py> = (
    Bound<'py, PyArray1<f32>>,
    f32,
    bool,
    bool,
    Bound<'py, PyDict>,
);

/// The largest raster side `render` accepts, px.
const MAX_RENDER_PX: u32 = 4096;

/// The configuration from an optional JSON object (missing fields take their defaults).
pub fn env_config(config_json: Option<&str>) -> PyResult<EnvConfig> {
    let cfg: EnvConfig = match config_json {
        None => EnvConfig::default(),
        Some(text) => serde_json::from_str(text)
            .map_err(|e| ConfigError::new_err(format!("invalid environment config: {e}")))?,
    };
    cfg.validate().map_err(sim_err)?;
    Ok(cfg)
}

/// The environment configuration (JSON text) of `config` (JSON of `EnvConfig` fields, missing
/// fields taking their defaults) with the object, the robot and the sensing conditions given
/// laid over it (tsd-sim's `PairArgs::apply_env`: `object` `box:0.55`, `rect:0.6x0.3`,
/// `cylinder:0.4`, optionally `,mass=KG,friction=MU`; `robot` a profile's name or TOML file;
/// `perturb` a named set of sensing conditions or a TOML file; None keeps `config`'s) and the
/// SLE regime (`empty` or `buildings`). What the Gymnasium environments build their native
/// environments and spaces from.
#[pyfunction]
#[pyo3(signature = (config = None, object = None, robot = None, perturb = None, sle_regime = None))]
pub fn resolve_env_config(
    config: Option<&str>,
    object: Option<String>,
    robot: Option<String>,
    perturb: Option<String>,
    sle_regime: Option<&str>,
) -> PyResult<String> {
    let mut cfg = env_config(config)?;
    tsd_sim::pair::PairArgs {
        object,
        robot,
        perturb,
    }
    .apply_env(&mut cfg)
    .map_err(sim_err)?;
    if let Some(r) = sle_regime {
        cfg.sle_regime = r
            .parse()
            .map_err(|e: String| config_err("sle_regime", format!("{r:?}"), &e))?;
    }
    cfg.validate().map_err(sim_err)?;
    serde_json::to_string(&cfg)
        .map_err(|e| ConfigError::new_err(format!("cannot serialise the config: {e}")))
}

/// The observation of an environment of configuration `config` (JSON of `EnvConfig` fields, as
/// `PushEnv(config=...)` takes), element by element, as JSON text: a list of objects with
/// `index`, `name`, `meaning`, `scale_m` (the divisor of a length, or null), `min` and `max`
/// (null: unbounded, distances are not clipped). The Gymnasium spaces are built from it.
#[pyfunction]
#[pyo3(signature = (config=None))]
pub fn observation_elements(config: Option<&str>) -> PyResult<String> {
    let cfg = env_config(config)?;
    serde_json::to_string(&tsd_sim::obs::observation_elements(&cfg))
        .map_err(|e| ConfigError::new_err(format!("the observation's elements: {e}")))
}

/// A new environment on `map`, or on the SLE of side `sle_size` when `map` is None.
pub fn make_env(sle_size: f64, map: Option<Map>, cfg: EnvConfig) -> PyResult<PushEnv> {
    match map {
        Some(m) => PushEnv::on_map(m, cfg).map_err(sim_err),
        None => {
            let side = crate::plan::sle_side_arg("sle_size", sle_size)?;
            PushEnv::sle(side as f32, cfg).map_err(sim_err)
        }
    }
}

/// The action index from a Python integer, checked against the action set.
pub fn checked_action(action: i64, n_actions: usize) -> PyResult<usize> {
    match usize::try_from(action) {
        Ok(a) if a < n_actions => Ok(a),
        _ => Err(ActionError::new_err(format!(
            "action {action} is outside the action space Discrete({n_actions})"
        ))),
    }
}

/// Copy `obs` into `out`, the cosines and sines (every entry after the lidar but the two
/// distances) clamped to [-1, 1]: rotating a unit vector in f32 can overshoot by one ulp
/// (-1.0000001 was seen), which would put the observation outside its declared space.
pub fn copy_obs(obs: &[f32], out: &mut [f32]) {
    out.copy_from_slice(obs);
    let n = obs.len().saturating_sub(8);
    for (i, x) in out[n..].iter_mut().enumerate() {
        if i != 0 && i != 3 {
            *x = x.clamp(-1.0, 1.0);
        }
    }
}

/// The name of an end reason, as `info["end_reason"]` spells it.
pub fn end_name(end: EndReason) -> &'static str {
    match end {
        EndReason::None => "none",
        EndReason::Success => "success",
        EndReason::Collision => "collision",
        EndReason::Truncated => "truncated",
    }
}

/// The info dict of a step or a reset.
pub fn info_dict<'py>(py: Python<'py>, info: &StepInfo) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("robot_pos", point_array(py, info.robot_pos))?;
    d.set_item("robot_heading_rad", info.robot_heading_rad)?;
    d.set_item("box_pos", point_array(py, info.box_pos))?;
    d.set_item("box_yaw_rad", info.box_yaw_rad)?;
    d.set_item("goal", point_array(py, info.goal))?;
    d.set_item("box_goal_distance_m", info.d_og_m)?;
    d.set_item("robot_box_distance_m", info.d_ro_m)?;
    d.set_item("box_travel_m", info.box_travel_m)?;
    d.set_item("robot_travel_m", info.robot_travel_m)?;
    d.set_item("steps", info.steps)?;
    d.set_item("end_reason", end_name(info.end))?;
    d.set_item("is_success", info.end == EndReason::Success)?;
    Ok(d)
}

/// Lidar beam endpoints in the map frame (beam `i` at `heading + 2π i / n`).
fn beam_endpoints(env: &PushEnv) -> Vec<Vec2> {
    let (p, heading) = env.world().robot_pose();
    let ranges = env.lidar_ranges();
    let n = ranges.len().max(1) as f32;
    ranges
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let a = heading + std::f32::consts::TAU * i as f32 / n;
            p + Vec2::new(a.cos(), a.sin()) * *r
        })
        .collect()
}

/// Draw the environment's state (and `plan`, if any) as an `(H, W, 3)` uint8 array.
pub fn render_env<'py>(
    py: Python<'py>,
    env: &PushEnv,
    trail: &[Vec2],
    plan: Option<&tsd_decomp::Plan>,
    width_px: u32,
) -> PyResult<Bound<'py, PyArray3<u8>>> {
    if width_px == 0 || width_px > MAX_RENDER_PX {
        return Err(config_err(
            "width",
            width_px,
            &format!("the image width must be in 1..={MAX_RENDER_PX} px"),
        ));
    }
    let info = env.info();
    let beams = if env.needs_reset() && info.steps == 0 {
        Vec::new()
    } else {
        beam_endpoints(env)
    };
    let state = LiveState {
        robot: Pose::new(info.robot_pos, info.robot_heading_rad),
        box_pose: Pose::new(info.box_pos, info.box_yaw_rad),
        goal: Some(info.goal),
        lidar_endpoints: &beams,
        box_trail: trail,
    };
    let mut scene = Scene::new(env.map())
        .with_bodies(BodySizes::from_config(env.config()))
        .with_state(state);
    if let Some(side) = env.sle_size() {
        // The SLE's square, not the layout's bounds: every frame of an env is the same size.
        scene = scene.with_framed_view(Vec2::ZERO, Vec2::splat(side));
    }
    if let Some(p) = plan {
        scene = scene.with_plan(p);
    }
    let img = py.detach(|| scene.to_rgb(width_px));
    let (h, w) = (img.height as usize, img.width as usize);
    PyArray1::from_vec(py, img.data)
        .reshape([h, w, 3])
        .map_err(|e| crate::errors::SimError::new_err(format!("bad image buffer: {e}")))
}

/// The native pushing environment: a rapier2d world with a robot, a box and a goal.
///
/// The Gymnasium classes `tsd.PushBoxEnv` and `tsd.TransportEnv` own one; use them unless
/// you need the raw calls.
#[pyclass(name = "PushEnv", module = "tsd._tsd")]
pub struct PyPushEnv {
    env: PushEnv,
    trail: Vec<Vec2>,
    /// What every transport episode starts from (`transport_setup`).
    setup: Option<TransportSetup>,
    /// The transport in progress (`transport_start` … `transport_step`).
    transport: Option<tsd_sim::Transport>,
    /// Whether the last transport step planned again.
    replanned: bool,
}

/// The fixed part of a transport (`PushEnv.transport_setup`): the task, the runner, and the
/// replanner or the walls, built once for every episode.
struct TransportSetup {
    box_start: Vec2,
    subgoals: Vec<Vec2>,
    roles: Vec<SubgoalRole>,
    cfg: tsd_sim::RunnerConfig,
    replanner: Option<Arc<tsd_sim::Replanner>>,
    walls: Option<Arc<WallIndex>>,
}

impl TransportSetup {
    /// Through `plan` (its sub-goals, roles, and its decomposition for re-plans), or without
    /// one from `start` to `goal` (no re-plans; the safety mask still has the walls).
    fn new(
        map: &Map,
        plan: Option<&tsd_decomp::Plan>,
        start: Option<(f64, f64)>,
        goal: Option<(f64, f64)>,
        cfg: tsd_sim::RunnerConfig,
    ) -> PyResult<TransportSetup> {
        let (box_start, subgoals, roles) = match (plan, start, goal) {
            (Some(p), None, None) => {
                if p.map != map.name {
                    return Err(config_err(
                        "plan",
                        &p.map,
                        &format!("a plan of another map (the env's is {:?})", map.name),
                    ));
                }
                let roles = (0..p.subgoals.len()).map(|i| p.subgoal_role(i)).collect();
                (Vec2::new(p.start[0], p.start[1]), p.subgoal_points(), roles)
            }
            (None, Some(s), Some(g)) => (
                finite_point("start", s)?,
                vec![finite_point("goal", g)?],
                Vec::new(),
            ),
            _ => {
                return Err(ConfigError::new_err(
                    "invalid transport: give a plan, or a start and a goal without a plan",
                ))
            }
        };
        let wants_walls = cfg.recovery || cfg.safety_margin_m.is_some();
        let replanner = match plan {
            Some(p) if wants_walls => Some(Arc::new(
                tsd_sim::Replanner::for_plan(map, p).map_err(sim_err)?,
            )),
            _ => None,
        };
        let walls = (replanner.is_none() && cfg.safety_margin_m.is_some())
            .then(|| Arc::new(WallIndex::new(map)));
        Ok(TransportSetup {
            box_start,
            subgoals,
            roles,
            cfg,
            replanner,
            walls,
        })
    }
}

impl PyPushEnv {
    /// The environment's configuration.
    pub fn env_config(&self) -> &EnvConfig {
        self.env.config()
    }

    fn step_raw(&mut self, action: usize) -> PyResult<tsd_sim::StepResult> {
        let r = self.env.step(action).map_err(sim_err)?;
        self.trail.push(r.info.box_pos);
        Ok(r)
    }

    fn obs_array<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        let mut out = vec![0.0; self.env.obs().len()];
        copy_obs(self.env.obs(), &mut out);
        PyArray1::from_vec(py, out)
    }

    fn started(&mut self) {
        self.trail.clear();
        self.trail.push(self.env.info().box_pos);
        // A reset or a placement by hand ends the transport in progress.
        self.transport = None;
    }

    /// `info` as a dict with the transport's keys.
    fn transport_info_of<'py>(
        &self,
        py: Python<'py>,
        info: &StepInfo,
    ) -> PyResult<Bound<'py, PyDict>> {
        let Some(t) = self.transport.as_ref() else {
            return Err(crate::errors::ResetNeeded::new_err(
                "no transport in progress: call transport_start",
            ));
        };
        let d = info_dict(py, info)?;
        let k = t.subgoal_index();
        d.set_item("subgoal_index", k)?;
        d.set_item("num_subgoals", t.subgoals().len())?;
        d.set_item("subgoal", point_array(py, t.subgoals()[k]))?;
        d.set_item("replans", t.replans())?;
        d.set_item("replanned", self.replanned)?;
        d.set_item("bursts", t.bursts())?;
        d.set_item("in_burst", t.in_burst())?;
        Ok(d)
    }
}

#[pymethods]
impl PyPushEnv {
    /// An environment on the SLE of side `sle_size` (m), or on `map` (a `Map`, a bundled name
    /// or a path) when given. `config` is a JSON object of `EnvConfig` fields (missing fields
    /// take their defaults).
    #[new]
    #[pyo3(signature = (sle_size = 6.0, map = None, config = None))]
    fn new(sle_size: f64, map: Option<MapArg>, config: Option<&str>) -> PyResult<Self> {
        let cfg = env_config(config)?;
        let map = map.map(MapArg::into_map).transpose()?;
        Ok(PyPushEnv {
            env: make_env(sle_size, map, cfg)?,
            trail: Vec::new(),
            setup: None,
            transport: None,
            replanned: false,
        })
    }

    /// Start an episode with random placements drawn from `seed`; the first observation.
    fn reset<'py>(&mut self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, PyArray1<f32>>> {
        self.env.reset(seed).map_err(sim_err)?;
        self.started();
        Ok(self.obs_array(py))
    }

    /// Apply `action`: `(observation, reward, terminated, truncated)`.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: i64,
    ) -> PyResult<(Bound<'py, PyArray1<f32>>, f32, bool, bool)> {
        let a = checked_action(action, self.env.config().n_actions())?;
        let r = self.step_raw(a)?;
        Ok((self.obs_array(py), r.reward, r.terminated, r.truncated))
    }

    /// Apply `action`: `(observation, reward, terminated, truncated, info)`.
    fn step_info<'py>(&mut self, py: Python<'py>, action: i64) -> PyResult<StepTuple<'py>> {
        let a = checked_action(action, self.env.config().n_actions())?;
        let r = self.step_raw(a)?;
        Ok((
            self.obs_array(py),
            r.reward,
            r.terminated,
            r.truncated,
            info_dict(py, &r.info)?,
        ))
    }

    /// Execute the velocity command `(v, omega)` (m/s, rad/s) for one control period, as an
    /// action's command is executed (the simulated robot of `tsd.ros.sim` follows `cmd_vel`
    /// with it; the robot profile's limits are the caller's to apply): `(observation, reward,
    /// terminated, truncated, info)`.
    fn step_command<'py>(
        &mut self,
        py: Python<'py>,
        v: f64,
        omega: f64,
    ) -> PyResult<StepTuple<'py>> {
        let r = self
            .env
            .step_command(v as f32, omega as f32)
            .map_err(sim_err)?;
        self.trail.push(r.info.box_pos);
        Ok((
            self.obs_array(py),
            r.reward,
            r.terminated,
            r.truncated,
            info_dict(py, &r.info)?,
        ))
    }

    /// A noiseless lidar scan of `n` evenly spaced beams from the robot's centre (beam 0 along
    /// the heading, counter-clockwise), m, within the env's lidar range; no return reads as
    /// the maximum range.
    fn scan_beams<'py>(&self, py: Python<'py>, n: usize) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let out = self.env.scan_beams(n).map_err(sim_err)?;
        Ok(PyArray1::from_vec(py, out))
    }

    /// The state of the episode as a dict (poses, distances, travel, steps, end reason).
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        info_dict(py, &self.env.info())
    }

    /// A copy of the current observation.
    fn observation<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        self.obs_array(py)
    }

    /// Move the goal; the observation and the progress reward follow it from now on.
    fn set_goal(&mut self, x: f64, y: f64) -> PyResult<()> {
        let g = finite_point("goal", (x, y))?;
        self.env.set_goal(g).map_err(sim_err)
    }

    /// Place the box, the robot and the goal explicitly and start an episode.
    fn set_state(
        &mut self,
        box_pos: (f64, f64),
        box_yaw_rad: f64,
        robot_pos: (f64, f64),
        robot_heading_rad: f64,
        goal: (f64, f64),
    ) -> PyResult<()> {
        let b = finite_point("box_pos", box_pos)?;
        let r = finite_point("robot_pos", robot_pos)?;
        let g = finite_point("goal", goal)?;
        self.env
            .set_state(b, box_yaw_rad as f32, r, robot_heading_rad as f32, g)
            .map_err(sim_err)?;
        self.started();
        Ok(())
    }

    /// The evaluation protocol's placement: the box at `box_start` jittered by ±0.25 m, the
    /// robot 0.4–0.8 m behind it (away from `first_subgoal`), the goal at `first_subgoal`.
    fn place_for_transport(
        &mut self,
        box_start: (f64, f64),
        first_subgoal: (f64, f64),
        seed: u64,
    ) -> PyResult<()> {
        let b = finite_point("box_start", box_start)?;
        let g = finite_point("first_subgoal", first_subgoal)?;
        self.env.place_for_transport(b, g, seed).map_err(sim_err)?;
        self.started();
        Ok(())
    }

    /// Fix the transport every episode runs (paper Algorithm 5, `tsd_sim::Transport`): through
    /// `plan`'s sub-goals with their roles, or, without a plan, from `start` straight to `goal`
    /// (the "without TSD" baseline). `runner` is `paper` (Algorithm 5) or `buildings`
    /// (passage entries, recovery by re-planning with the plan's own decomposition, wall-safe
    /// actions); `subgoal_radius` is ε_s and `subgoal_budget` the step budget of each sub-goal
    /// (None: `SUBGOAL_RADIUS_M` and `SUBGOAL_BUDGET`). The replanner and the walls are built
    /// here, once; each `transport_start` starts from this setup, never from an earlier episode.
    #[pyo3(signature = (plan = None, start = None, goal = None, runner = "paper", subgoal_radius = None, subgoal_budget = None))]
    #[allow(clippy::too_many_arguments)] // keyword arguments of a Python method
    fn transport_setup(
        &mut self,
        py: Python<'_>,
        plan: Option<PyRef<'_, PyPlan>>,
        start: Option<(f64, f64)>,
        goal: Option<(f64, f64)>,
        runner: &str,
        subgoal_radius: Option<f64>,
        subgoal_budget: Option<u32>,
    ) -> PyResult<()> {
        let base = tsd_sim::RunnerConfig::named(runner).map_err(sim_err)?;
        let mut cfg = tsd_sim::RunnerConfig {
            trajectory_every: 0,
            ..base
        };
        if let Some(r) = subgoal_radius {
            cfg.subgoal_radius_m = crate::plan::positive_arg("subgoal_radius", r)?;
        }
        if let Some(b) = subgoal_budget {
            cfg.budget_per_subgoal = b;
        }
        cfg.validate().map_err(sim_err)?;
        let plan = plan.as_ref().map(|p| &p.inner);
        let setup = py.detach(|| TransportSetup::new(self.env.map(), plan, start, goal, cfg))?;
        self.transport = None;
        self.setup = Some(setup);
        Ok(())
    }

    /// Start an episode of the transport fixed by `transport_setup`: the evaluation
    /// protocol's placement from `seed` (`place_for_transport`: the box at the start jittered by
    /// ±0.25 m, the robot behind it) and a fresh runner at the first sub-goal.
    fn transport_start(&mut self, seed: u64) -> PyResult<()> {
        let Some(setup) = self.setup.as_ref() else {
            return Err(crate::errors::ResetNeeded::new_err(
                "no transport is set up: call transport_setup first",
            ));
        };
        self.transport = None;
        self.env
            .place_for_transport(setup.box_start, setup.subgoals[0], seed)
            .map_err(sim_err)?;
        self.trail.clear();
        self.trail.push(self.env.info().box_pos);
        let mut t =
            tsd_sim::Transport::new(&mut self.env, &setup.subgoals, &setup.roles, &setup.cfg)
                .map_err(sim_err)?;
        if let Some(rp) = &setup.replanner {
            t = t.with_replanner(rp.clone());
        } else if let Some(w) = &setup.walls {
            t = t.with_walls(w.clone());
        }
        self.transport = Some(t);
        self.replanned = false;
        Ok(())
    }

    /// One step of the transport: `(observation, reward, terminated, truncated, info)`, `info`
    /// as `transport_info` gives it; terminated on success or collision, truncated when a budget
    /// is spent (`end_reason` `"truncated"`). The reward is the runner's: +1.0 once for each
    /// sub-goal the step moves past (the final goal included), else the SLE reward's progress
    /// terms toward the current sub-goal, or -0.05 on a collision.
    fn transport_step<'py>(&mut self, py: Python<'py>, action: i64) -> PyResult<StepTuple<'py>> {
        let a = checked_action(action, self.env.config().n_actions())?;
        let Some(t) = self.transport.as_mut() else {
            return Err(crate::errors::ResetNeeded::new_err(
                "no transport in progress: call transport_start",
            ));
        };
        if t.is_done() {
            return Err(crate::errors::ResetNeeded::new_err(
                "the transport has ended: start another",
            ));
        }
        // With the buildings runner's safety mask, a masked action becomes the first allowed
        // one (a policy that can rank its actions asks `transport_allowed_actions` first).
        let allowed = t.allowed_actions(&self.env);
        let a = if allowed[a] {
            a
        } else {
            allowed.iter().position(|x| *x).unwrap_or(a)
        };
        let s = t.step(&mut self.env, a).map_err(sim_err)?;
        self.trail.push(s.info.box_pos);
        self.replanned = s.replanned;
        let terminated =
            s.done && (s.success || s.failure == Some(tsd_sim::FailureCause::Collision));
        let truncated = s.done && s.failure == Some(tsd_sim::FailureCause::Budget);
        let info = self.transport_info_of(py, &s.info)?;
        Ok((self.obs_array(py), s.reward, terminated, truncated, info))
    }

    /// The transport's state as a dict: the keys of `info()` (the end reason as the runner
    /// sees it) plus `subgoal_index`, `num_subgoals`, `subgoal` (the current sub-goal),
    /// `replans` (plans made after the first) and `replanned` (during the last step).
    fn transport_info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let mut info = self.env.info();
        if let Some(t) = self.transport.as_ref() {
            // Before the first step, the env's own end reason is the runner's (none, or a
            // success when the start already reaches the goal).
            if t.is_done() && t.steps() == 0 {
                info.end = EndReason::Success;
            }
        }
        self.transport_info_of(py, &info)
    }

    /// The actions the transport's safety mask allows now (all with the paper's runner).
    fn transport_allowed_actions(&mut self) -> Vec<bool> {
        match self.transport.as_mut() {
            Some(t) => t.allowed_actions(&self.env).to_vec(),
            None => vec![true; self.env.config().n_actions()],
        }
    }

    /// The transport's current sub-goals (they change when the buildings runner re-plans);
    /// before the first `transport_start`, those of the setup.
    fn transport_subgoals(&self) -> Vec<(f32, f32)> {
        let pts: &[Vec2] = match (&self.transport, &self.setup) {
            (Some(t), _) => t.subgoals(),
            (None, Some(s)) => &s.subgoals,
            (None, None) => &[],
        };
        pts.iter().map(|p| (p.x, p.y)).collect()
    }

    /// Override the step limit (None: unlimited) until the next reset.
    fn set_step_limit(&mut self, limit: Option<u32>) {
        self.env.set_step_limit(limit);
    }

    /// Draw the current state as an `(H, W, 3)` uint8 RGB array `width` px wide.
    #[pyo3(signature = (width = 480, plan = None))]
    fn render<'py>(
        &self,
        py: Python<'py>,
        width: u32,
        plan: Option<PyRef<'py, PyPlan>>,
    ) -> PyResult<Bound<'py, PyArray3<u8>>> {
        render_env(
            py,
            &self.env,
            &self.trail,
            plan.as_ref().map(|p| &p.inner),
            width,
        )
    }

    /// Length of an observation.
    #[getter]
    fn obs_dim(&self) -> usize {
        self.env.config().obs_dim()
    }

    /// Number of discrete actions.
    #[getter]
    fn n_actions(&self) -> usize {
        self.env.config().n_actions()
    }

    /// The observation layout descriptor (part of a model's metadata).
    #[getter]
    fn obs_layout(&self) -> String {
        self.env.config().obs_layout()
    }

    /// The full configuration as JSON text.
    #[getter]
    fn config(&self) -> PyResult<String> {
        serde_json::to_string(self.env.config())
            .map_err(|e| ConfigError::new_err(format!("cannot serialise the config: {e}")))
    }

    /// The map.
    #[getter]
    fn map(&self) -> PyMap {
        PyMap {
            inner: self.env.map().clone(),
        }
    }

    /// Whether the episode has ended (or none was started): `step` needs a `reset` first.
    #[getter]
    fn needs_reset(&self) -> bool {
        self.env.needs_reset()
    }

    /// The last lidar scan, m, `(n_rays,)` float32.
    #[getter]
    fn lidar_ranges<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        PyArray1::from_slice(py, self.env.lidar_ranges())
    }

    /// The `(v m/s, ω rad/s)` command of each action.
    #[getter]
    fn actions(&self) -> Vec<(f32, f32)> {
        self.env.config().actions.clone()
    }

    fn __repr__(&self) -> String {
        format!(
            "PushEnv(map={:?}, obs_dim={}, n_actions={})",
            self.env.map().name,
            self.env.config().obs_dim(),
            self.env.config().n_actions()
        )
    }
}

#[cfg(test)]
mod tests {
    use super::copy_obs;

    #[test]
    fn copy_obs_clamps_only_the_cosines_and_sines() {
        let mut obs = vec![1.0f32; 4];
        obs.extend([
            2.5,
            -1.000_000_1,
            1.000_000_1,
            3.0,
            0.5,
            -0.5,
            1.000_000_1,
            -1.0,
        ]);
        let mut out = vec![0.0; obs.len()];
        copy_obs(&obs, &mut out);
        assert_eq!(&out[..4], &[1.0; 4], "the lidar part was changed");
        assert_eq!(out[4], 2.5, "the box distance must not be clamped");
        assert_eq!(out[7], 3.0, "the goal distance must not be clamped");
        assert_eq!(out[5], -1.0, "a cosine below -1 was not clamped");
        assert_eq!(out[6], 1.0, "a sine above 1 was not clamped");
        assert_eq!(out[10], 1.0, "cos 4ψ above 1 was not clamped");
        assert_eq!(&out[8..10], &[0.5, -0.5]);
    }
}
