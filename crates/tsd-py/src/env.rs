//! The native pushing environment (`tsd._tsd.PushEnv`), wrapped by `tsd.PushBoxEnv` and
//! `tsd.TransportEnv`, and the helpers shared with the vector environment.

use numpy::{PyArray1, PyArray3, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use tsd_decomp::Map;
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
    /// The transport in progress (`transport_start` … `transport_step`).
    transport: Option<tsd_sim::Transport>,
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
            transport: None,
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

    /// Start a transport (Algorithm 5, one step at a time: `tsd_sim::Transport`) through
    /// `subgoals` from the current state (after `place_for_transport`). `roles` are the plan's
    /// sub-goal roles (None: all on the path); `runner` is `paper` (Algorithm 5) or
    /// `buildings` (entry radius, recovery by re-planning with `sle_size` and
    /// `max_subgoal_distance`, wall-safe actions); `subgoal_radius` is ε_s and `subgoal_budget`
    /// the step budget of each sub-goal.
    #[pyo3(signature = (subgoals, roles = None, runner = "paper", sle_size = 8.0, max_subgoal_distance = None, subgoal_radius = 0.5, subgoal_budget = 1000))]
    #[allow(clippy::too_many_arguments)] // keyword arguments of a Python method
    fn transport_start(
        &mut self,
        subgoals: Vec<(f64, f64)>,
        roles: Option<Vec<String>>,
        runner: &str,
        sle_size: f64,
        max_subgoal_distance: Option<f64>,
        subgoal_radius: f64,
        subgoal_budget: u32,
    ) -> PyResult<()> {
        let pts = subgoals
            .iter()
            .map(|p| finite_point("subgoal", *p))
            .collect::<PyResult<Vec<_>>>()?;
        let roles = roles
            .unwrap_or_default()
            .iter()
            .map(|r| match r.as_str() {
                "path" => Ok(tsd_decomp::SubgoalRole::Path),
                "passage_entry" => Ok(tsd_decomp::SubgoalRole::PassageEntry),
                "passage_exit" => Ok(tsd_decomp::SubgoalRole::PassageExit),
                other => Err(config_err(
                    "roles",
                    other,
                    "expected \"path\", \"passage_entry\" or \"passage_exit\"",
                )),
            })
            .collect::<PyResult<Vec<_>>>()?;
        let base = tsd_sim::RunnerConfig::named(runner).map_err(sim_err)?;
        let cfg = tsd_sim::RunnerConfig {
            subgoal_radius_m: subgoal_radius as f32,
            budget_per_subgoal: subgoal_budget,
            trajectory_every: 0,
            ..base
        };
        let mut t = tsd_sim::Transport::new(&mut self.env, &pts, &roles, &cfg).map_err(sim_err)?;
        if let (true, Some(d), Some(goal)) = (
            cfg.recovery || cfg.safety_margin_m.is_some(),
            max_subgoal_distance,
            pts.last(),
        ) {
            let dcfg = tsd_decomp::DecompConfig::new(sle_size as f32, d as f32);
            let rp = tsd_sim::Replanner::new(self.env.map(), &dcfg, *goal).map_err(sim_err)?;
            t = t.with_replanner(std::sync::Arc::new(rp));
        }
        self.transport = Some(t);
        Ok(())
    }

    /// One step of the transport: `(observation, reward, terminated, truncated, info)`, with
    /// `subgoal_index`, `replans` and `replanned` in `info`; terminated on success or
    /// collision, truncated when a budget is spent.
    fn transport_step<'py>(&mut self, py: Python<'py>, action: i64) -> PyResult<StepTuple<'py>> {
        let a = checked_action(action, self.env.config().n_actions())?;
        let Some(t) = self.transport.as_mut() else {
            return Err(crate::errors::ResetNeeded::new_err(
                "no transport in progress: call transport_start after place_for_transport",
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
        let info = info_dict(py, &s.info)?;
        info.set_item("subgoal_index", t.subgoal_index())?;
        info.set_item("replans", t.replans())?;
        info.set_item("replanned", s.replanned)?;
        if s.success {
            info.set_item("end_reason", "success")?;
            info.set_item("is_success", true)?;
        }
        let terminated =
            s.done && (s.success || s.failure == Some(tsd_sim::FailureCause::Collision));
        let truncated = s.done && s.failure == Some(tsd_sim::FailureCause::Budget);
        Ok((self.obs_array(py), s.reward, terminated, truncated, info))
    }

    /// The actions the transport's safety mask allows now (all with the paper's runner).
    fn transport_allowed_actions(&mut self) -> Vec<bool> {
        match self.transport.as_mut() {
            Some(t) => t.allowed_actions(&self.env).to_vec(),
            None => vec![true; self.env.config().n_actions()],
        }
    }

    /// The transport's current sub-goals (they change when the buildings runner re-plans).
    fn transport_subgoals(&self) -> Vec<(f32, f32)> {
        self.transport
            .as_ref()
            .map(|t| t.subgoals().iter().map(|p| (p.x, p.y)).collect())
            .unwrap_or_default()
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
