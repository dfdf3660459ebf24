//! The native vector environment (`tsd._tsd.VectorPushEnv`): `num_envs` pushing environments
//! stepped together in Rust with the GIL released, with Gymnasium's next-step autoreset.

use numpy::ndarray::Array2;
use numpy::{PyArray1, PyArray2, PyArray3, PyReadonlyArray1};
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use rayon::prelude::*;
use tsd_sim::{EndReason, PushEnv, StepInfo};

use crate::env::{copy_obs, env_config, make_env, render_env};
use crate::errors::{config_err, sim_err, ActionError, ConfigError};
use crate::map::MapArg;

/// The most sub-environments one vector environment holds.
const MAX_ENVS: usize = 4096;

/// Sub-environments per rayon task: below this, threads cost more than they save.
const MIN_ENVS_PER_TASK: usize = 4;

/// Batches smaller than this are stepped on the calling thread: handing work to the rayon pool
/// from a thread outside it costs a wake-up that a few sub-environments do not repay.
const MIN_PARALLEL_ENVS: usize = 8;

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
    // Every key is present for every sub-environment: one all-true mask serves every key.
    let mask = PyArray1::from_slice(py, &vec![true; n]);
    let put = |key: &Bound<'py, PyString>, v: Bound<'py, PyAny>| -> PyResult<()> {
        d.set_item(key, v)?;
        d.set_item(format!("_{key}"), &mask)
    };
    let pairs = |f: fn(&StepInfo) -> [f32; 2]| -> Bound<'py, PyAny> {
        let flat: Vec<f32> = slots.iter().flat_map(|s| f(&s.info)).collect();
        let arr = Array2::from_shape_vec((n, 2), flat).expect("n pairs fill an (n, 2) array");
        PyArray2::from_array(py, &arr).into_any()
    };
    let scalars = |f: fn(&StepInfo) -> f32| -> Bound<'py, PyAny> {
        let v: Vec<f32> = slots.iter().map(|s| f(&s.info)).collect();
        PyArray1::from_slice(py, &v).into_any()
    };
    put(
        intern!(py, "robot_pos"),
        pairs(|i| [i.robot_pos.x, i.robot_pos.y]),
    )?;
    put(
        intern!(py, "box_pos"),
        pairs(|i| [i.box_pos.x, i.box_pos.y]),
    )?;
    put(intern!(py, "goal"), pairs(|i| [i.goal.x, i.goal.y]))?;
    put(intern!(py, "box_goal_distance_m"), scalars(|i| i.d_og_m))?;
    put(intern!(py, "box_travel_m"), scalars(|i| i.box_travel_m))?;
    put(intern!(py, "robot_travel_m"), scalars(|i| i.robot_travel_m))?;
    let steps: Vec<u32> = slots.iter().map(|s| s.info.steps).collect();
    put(
        intern!(py, "steps"),
        PyArray1::from_slice(py, &steps).into_any(),
    )?;
    let names = [
        intern!(py, "none"),
        intern!(py, "success"),
        intern!(py, "collision"),
        intern!(py, "truncated"),
    ];
    let ends: Vec<Py<PyAny>> = slots
        .iter()
        .map(|s| {
            let i = match s.info.end {
                EndReason::None => 0,
                EndReason::Success => 1,
                EndReason::Collision => 2,
                EndReason::Truncated => 3,
            };
            names[i].clone().into_any().unbind()
        })
        .collect();
    put(
        intern!(py, "end_reason"),
        PyArray1::from_vec(py, ends).into_any(),
    )?;
    let success: Vec<bool> = slots
        .iter()
        .map(|s| s.info.end == EndReason::Success)
        .collect();
    put(
        intern!(py, "is_success"),
        PyArray1::from_slice(py, &success).into_any(),
    )?;
    put(
        intern!(py, "autoreset"),
        PyArray1::from_slice(py, reset).into_any(),
    )?;
    Ok(d)
}

/// Reset `s` from `seed` (its first observation into `obs`).
fn reset_slot(s: &mut Slot, seed: u64, obs: &mut [f32]) -> tsd_sim::Result<()> {
    copy_obs(s.env.reset(seed)?, obs);
    s.reward = 0.0;
    s.terminated = false;
    s.truncated = false;
    s.info = s.env.info();
    Ok(())
}

/// Step `s` with `action`, or reset it from `seed` when its episode ended; whether it reset.
fn step_slot(s: &mut Slot, action: usize, seed: u64, obs: &mut [f32]) -> tsd_sim::Result<bool> {
    if s.env.needs_reset() {
        reset_slot(s, seed, obs)?;
        return Ok(true);
    }
    let r = s.env.step(action)?;
    copy_obs(s.env.obs(), obs);
    s.reward = f64::from(r.reward);
    s.terminated = r.terminated;
    s.truncated = r.truncated;
    s.info = r.info;
    Ok(false)
}

/// Run `f(i, slot, obs row, flag)` over every sub-environment, in parallel for large batches.
fn for_each_slot<F>(
    slots: &mut [Slot],
    obs: &mut [f32],
    flags: &mut [bool],
    dim: usize,
    f: F,
) -> tsd_sim::Result<()>
where
    F: Fn(usize, &mut Slot, &mut [f32], &mut bool) -> tsd_sim::Result<()> + Sync,
{
    if slots.len() < MIN_PARALLEL_ENVS {
        for (i, ((s, o), flag)) in slots
            .iter_mut()
            .zip(obs.chunks_mut(dim))
            .zip(flags.iter_mut())
            .enumerate()
        {
            f(i, s, o, flag)?;
        }
        Ok(())
    } else {
        slots
            .par_iter_mut()
            .zip(obs.par_chunks_mut(dim))
            .zip(flags.par_iter_mut())
            .enumerate()
            .with_min_len(MIN_ENVS_PER_TASK)
            .try_for_each(|(i, ((s, o), flag))| f(i, s, o, flag))
    }
}

impl PyVectorPushEnv {
    fn obs_array<'py>(
        &self,
        py: Python<'py>,
        obs: Vec<f32>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let arr = Array2::from_shape_vec((self.slots.len(), self.obs_dim), obs)
            .map_err(|e| ConfigError::new_err(format!("bad observation buffer: {e}")))?;
        Ok(PyArray2::from_array(py, &arr))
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
        let n = slots.len();
        let result: tsd_sim::Result<Vec<f32>> = py.detach(|| {
            let mut obs = vec![0.0f32; n * dim];
            let mut flags = vec![true; n];
            for_each_slot(slots, &mut obs, &mut flags, dim, |i, s, o, _| {
                reset_slot(s, seeds[i], o)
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
        let result: tsd_sim::Result<BatchOut> = py.detach(|| {
            let mut obs = vec![0.0f32; n * dim];
            let mut reset = vec![false; n];
            for_each_slot(slots, &mut obs, &mut reset, dim, |i, s, o, was_reset| {
                let seed = seeds.as_ref().map_or(0, |v| v[i]);
                *was_reset = step_slot(s, acts[i], seed, o)?;
                Ok(())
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
            PyArray1::from_slice(py, &out.reward),
            PyArray1::from_slice(py, &out.terminated),
            PyArray1::from_slice(py, &out.truncated),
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
