//! The native vector environment (`tsd._tsd.VectorPushEnv`): `num_envs` pushing environments
//! stepped together in Rust with the GIL released, with Gymnasium's next-step autoreset.

use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use rayon::prelude::*;
use tsd_sim::{EndReason, PushEnv, StepInfo};

use crate::env::{copy_obs, end_name, env_config, make_env, render_env};
use crate::errors::{config_err, sim_err, ActionError, ConfigError};
use crate::map::MapArg;

/// The most sub-environments one vector environment holds.
const MAX_ENVS: usize = 4096;

/// Sub-environments per rayon task: below this, threads cost more than they save.
const MIN_ENVS_PER_TASK: usize = 4;

/// One sub-environment and the outcome of its last step.
struct Slot {
    env: PushEnv,
    reward: f64,
    terminated: bool,
    truncated: bool,
    info: StepInfo,
}

/// `num_envs` pushing environments stepped together; the Gymnasium class
/// `tsd.PushBoxVectorEnv` owns one.
///
/// Autoreset is Gymnasium's next-step mode: the step after a sub-environment terminates or
/// truncates resets it (from the seed given for it), ignores its action and reports reward 0,
/// not terminated, not truncated.
#[pyclass(name = "VectorPushEnv", module = "tsd._tsd")]
pub struct PyVectorPushEnv {
    slots: Vec<Slot>,
    obs_dim: usize,
    n_actions: usize,
}

/// Arrays of a batch of steps, built without the GIL.
struct BatchOut {
    obs: Vec<f32>,
    reward: Vec<f64>,
    terminated: Vec<bool>,
    truncated: Vec<bool>,
    reset: Vec<bool>,
}

fn info_arrays<'py>(
    py: Python<'py>,
    slots: &[Slot],
    reset: &[bool],
) -> PyResult<Bound<'py, PyDict>> {
    let n = slots.len();
    let d = PyDict::new(py);
    let mask = |d: &Bound<'py, PyDict>, key: &str| -> PyResult<()> {
        d.set_item(format!("_{key}"), PyArray1::from_vec(py, vec![true; n]))
    };
    let pairs = |f: &dyn Fn(&StepInfo) -> [f32; 2]| -> PyResult<Bound<'py, PyArray2<f32>>> {
        let flat: Vec<f32> = slots.iter().flat_map(|s| f(&s.info)).collect();
        PyArray1::from_vec(py, flat).reshape([n, 2])
    };
    let scalars = |f: &dyn Fn(&StepInfo) -> f32| -> Bound<'py, PyArray1<f32>> {
        PyArray1::from_vec(py, slots.iter().map(|s| f(&s.info)).collect())
    };
    d.set_item("robot_pos", pairs(&|i| [i.robot_pos.x, i.robot_pos.y])?)?;
    mask(&d, "robot_pos")?;
    d.set_item("box_pos", pairs(&|i| [i.box_pos.x, i.box_pos.y])?)?;
    mask(&d, "box_pos")?;
    d.set_item("goal", pairs(&|i| [i.goal.x, i.goal.y])?)?;
    mask(&d, "goal")?;
    d.set_item("box_goal_distance_m", scalars(&|i| i.d_og_m))?;
    mask(&d, "box_goal_distance_m")?;
    d.set_item("box_travel_m", scalars(&|i| i.box_travel_m))?;
    mask(&d, "box_travel_m")?;
    d.set_item("robot_travel_m", scalars(&|i| i.robot_travel_m))?;
    mask(&d, "robot_travel_m")?;
    let steps: Vec<u32> = slots.iter().map(|s| s.info.steps).collect();
    d.set_item("steps", PyArray1::from_vec(py, steps))?;
    mask(&d, "steps")?;
    let ends: Vec<&str> = slots.iter().map(|s| end_name(s.info.end)).collect();
    d.set_item("end_reason", numpy_str_array(py, &ends)?)?;
    mask(&d, "end_reason")?;
    let success: Vec<bool> = slots
        .iter()
        .map(|s| s.info.end == EndReason::Success)
        .collect();
    d.set_item("is_success", PyArray1::from_vec(py, success))?;
    mask(&d, "is_success")?;
    d.set_item("autoreset", PyArray1::from_slice(py, reset))?;
    mask(&d, "autoreset")?;
    Ok(d)
}

/// A numpy array of Python strings (dtype object), as Gymnasium batches string infos.
fn numpy_str_array<'py>(py: Python<'py>, items: &[&str]) -> PyResult<Bound<'py, PyAny>> {
    let objs: Vec<Py<PyAny>> = items
        .iter()
        .map(|s| PyString::new(py, s).into_any().unbind())
        .collect();
    Ok(PyArray1::from_vec(py, objs).into_any())
}

impl PyVectorPushEnv {
    fn obs_array<'py>(&self, py: Python<'py>, obs: Vec<f32>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        PyArray1::from_vec(py, obs).reshape([self.slots.len(), self.obs_dim])
    }

    fn check_seeds(&self, seeds: &[u64]) -> PyResult<()> {
        if seeds.len() != self.slots.len() {
            return Err(ConfigError::new_err(format!(
                "expected {} seeds (one per sub-environment), got {}",
                self.slots.len(),
                seeds.len()
            )));
        }
        Ok(())
    }
}

#[pymethods]
impl PyVectorPushEnv {
    /// `num_envs` environments on the SLE of side `sle_size` (or on `map`), each configured by
    /// `config` (a JSON object of `EnvConfig` fields).
    #[new]
    #[pyo3(signature = (num_envs, sle_size = 6.0, map = None, config = None))]
    fn new(
        num_envs: usize,
        sle_size: f64,
        map: Option<MapArg>,
        config: Option<&str>,
    ) -> PyResult<Self> {
        if num_envs == 0 || num_envs > MAX_ENVS {
            return Err(config_err(
                "num_envs",
                num_envs,
                &format!("must be in 1..={MAX_ENVS}"),
            ));
        }
        let cfg = env_config(config)?;
        let map = map.map(MapArg::into_map).transpose()?;
        let mut slots = Vec::with_capacity(num_envs);
        for _ in 0..num_envs {
            let env = make_env(sle_size, map.clone(), cfg.clone())?;
            let info = env.info();
            slots.push(Slot {
                env,
                reward: 0.0,
                terminated: false,
                truncated: false,
                info,
            });
        }
        Ok(PyVectorPushEnv {
            slots,
            obs_dim: cfg.obs_dim(),
            n_actions: cfg.n_actions(),
        })
    }

    /// Reset every sub-environment, sub-environment `i` from `seeds[i]`: `(obs (N, D), info)`.
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seeds: PyReadonlyArray1<'py, u64>,
    ) -> PyResult<(Bound<'py, PyArray2<f32>>, Bound<'py, PyDict>)> {
        let seeds = seeds.as_slice()?.to_vec();
        self.check_seeds(&seeds)?;
        let dim = self.obs_dim;
        let slots = &mut self.slots;
        let result: Result<Vec<f32>, tsd_sim::SimError> = py.detach(|| {
            let mut obs = vec![0.0f32; slots.len() * dim];
            slots
                .par_iter_mut()
                .zip(obs.par_chunks_mut(dim))
                .zip(seeds.par_iter())
                .with_min_len(MIN_ENVS_PER_TASK)
                .try_for_each(|((s, o), seed)| {
                    copy_obs(s.env.reset(*seed)?, o);
                    s.reward = 0.0;
                    s.terminated = false;
                    s.truncated = false;
                    s.info = s.env.info();
                    Ok::<(), tsd_sim::SimError>(())
                })?;
            Ok(obs)
        });
        let obs = result.map_err(sim_err)?;
        let reset = vec![true; self.slots.len()];
        let info = info_arrays(py, &self.slots, &reset)?;
        Ok((self.obs_array(py, obs)?, info))
    }

    /// Step every sub-environment: `(obs, rewards, terminated, truncated, info)`.
    ///
    /// A sub-environment whose previous step ended its episode is reset instead, from
    /// `reset_seeds[i]` (required when any sub-environment needs a reset).
    #[pyo3(signature = (actions, reset_seeds = None))]
    #[allow(clippy::type_complexity)] // the Gymnasium step tuple
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray1<'py, i64>,
        reset_seeds: Option<PyReadonlyArray1<'py, u64>>,
    ) -> PyResult<(
        Bound<'py, PyArray2<f32>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyDict>,
    )> {
        let n = self.slots.len();
        let actions = actions.as_slice()?;
        if actions.len() != n {
            return Err(ConfigError::new_err(format!(
                "expected {n} actions (one per sub-environment), got {}",
                actions.len()
            )));
        }
        let mut acts = Vec::with_capacity(n);
        for (i, a) in actions.iter().enumerate() {
            match usize::try_from(*a) {
                Ok(a) if a < self.n_actions => acts.push(a),
                _ => {
                    return Err(ActionError::new_err(format!(
                        "action {a} of sub-environment {i} is outside the action space Discrete({})",
                        self.n_actions
                    )))
                }
            }
        }
        let seeds: Option<Vec<u64>> = match &reset_seeds {
            Some(s) => Some(s.as_slice()?.to_vec()),
            None => None,
        };
        if let Some(s) = &seeds {
            self.check_seeds(s)?;
        }
        if seeds.is_none() {
            if let Some(i) = self.slots.iter().position(|s| s.env.needs_reset()) {
                return Err(ConfigError::new_err(format!(
                    "sub-environment {i} needs a reset and no reset_seeds were given"
                )));
            }
        }
        let dim = self.obs_dim;
        let slots = &mut self.slots;
        let result: Result<BatchOut, tsd_sim::SimError> = py.detach(|| {
            let mut obs = vec![0.0f32; n * dim];
            let mut reset = vec![false; n];
            slots
                .par_iter_mut()
                .zip(obs.par_chunks_mut(dim))
                .zip(reset.par_iter_mut())
                .enumerate()
                .with_min_len(MIN_ENVS_PER_TASK)
                .try_for_each(|(i, ((s, o), was_reset))| {
                    if s.env.needs_reset() {
                        let seed = seeds.as_ref().map_or(0, |v| v[i]);
                        copy_obs(s.env.reset(seed)?, o);
                        s.reward = 0.0;
                        s.terminated = false;
                        s.truncated = false;
                        s.info = s.env.info();
                        *was_reset = true;
                    } else {
                        let r = s.env.step(acts[i])?;
                        copy_obs(s.env.obs(), o);
                        s.reward = f64::from(r.reward);
                        s.terminated = r.terminated;
                        s.truncated = r.truncated;
                        s.info = r.info;
                    }
                    Ok::<(), tsd_sim::SimError>(())
                })?;
            Ok(BatchOut {
                obs,
                reward: slots.iter().map(|s| s.reward).collect(),
                terminated: slots.iter().map(|s| s.terminated).collect(),
                truncated: slots.iter().map(|s| s.truncated).collect(),
                reset,
            })
        });
        let out = result.map_err(sim_err)?;
        let info = info_arrays(py, &self.slots, &out.reset)?;
        Ok((
            self.obs_array(py, out.obs)?,
            PyArray1::from_vec(py, out.reward),
            PyArray1::from_vec(py, out.terminated),
            PyArray1::from_vec(py, out.truncated),
            info,
        ))
    }

    /// Which sub-environments will be reset by the next `step` (their episode ended).
    fn needs_reset<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        PyArray1::from_vec(py, self.slots.iter().map(|s| s.env.needs_reset()).collect())
    }

    /// Draw sub-environment `index` as an `(H, W, 3)` uint8 RGB array.
    #[pyo3(signature = (index, width = 480))]
    fn render<'py>(
        &self,
        py: Python<'py>,
        index: usize,
        width: u32,
    ) -> PyResult<Bound<'py, PyArray3<u8>>> {
        let Some(s) = self.slots.get(index) else {
            return Err(config_err(
                "index",
                index,
                &format!("there are {} sub-environments", self.slots.len()),
            ));
        };
        render_env(py, &s.env, &[], None, width)
    }

    /// Number of sub-environments.
    #[getter]
    fn num_envs(&self) -> usize {
        self.slots.len()
    }

    /// Length of an observation.
    #[getter]
    fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// Number of discrete actions.
    #[getter]
    fn n_actions(&self) -> usize {
        self.n_actions
    }
}
