//! The native vector environment (`tsd._tsd.VectorPushEnv`): `num_envs` pushing environments
//! stepped together by tsd-sim's batch stepper ([`BatchEnv`]) with the GIL released, with
//! Gymnasium's next-step autoreset.

use numpy::ndarray::Array2;
use numpy::{PyArray1, PyArray2, PyArray3, PyReadonlyArray1};
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use tsd_sim::{AutoReset, BatchEnv, EndReason, PushEnv, StepInfo};

use crate::env::{env_config, make_env, render_env};
use crate::errors::{config_err, sim_err, ActionError, ConfigError};
use crate::map::MapArg;

/// The most sub-environments one vector environment holds.
const MAX_ENVS: usize = 4096;

/// `num_envs` pushing environments stepped together; the Gymnasium class
/// `tsd.PushBoxVectorEnv` owns one.
///
/// Autoreset is Gymnasium's next-step mode: the step after a sub-environment terminates or
/// truncates resets it (from the seed given for it), ignores its action and reports reward 0,
/// not terminated, not truncated.
#[pyclass(name = "VectorPushEnv", module = "tsd._tsd")]
pub struct PyVectorPushEnv {
    batch: BatchEnv<PushEnv>,
    obs_dim: usize,
    n_actions: usize,
}

/// The `info` dict: each key an array over the sub-environments, with its all-true mask.
fn info_arrays<'py>(
    py: Python<'py>,
    batch: &BatchEnv<PushEnv>,
    reset: &[bool],
) -> PyResult<Bound<'py, PyDict>> {
    let infos: Vec<StepInfo> = batch.envs().map(PushEnv::info).collect();
    let n = infos.len();
    let d = PyDict::new(py);
    // Every key is present for every sub-environment: one all-true mask serves every key.
    let mask = PyArray1::from_slice(py, &vec![true; n]);
    let put = |key: &Bound<'py, PyString>, v: Bound<'py, PyAny>| -> PyResult<()> {
        d.set_item(key, v)?;
        d.set_item(format!("_{key}"), &mask)
    };
    let pairs = |f: fn(&StepInfo) -> [f32; 2]| -> Bound<'py, PyAny> {
        let flat: Vec<f32> = infos.iter().flat_map(f).collect();
        let arr = Array2::from_shape_vec((n, 2), flat).expect("n pairs fill an (n, 2) array");
        PyArray2::from_array(py, &arr).into_any()
    };
    let scalars = |f: fn(&StepInfo) -> f32| -> Bound<'py, PyAny> {
        let v: Vec<f32> = infos.iter().map(f).collect();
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
    put(
        intern!(py, "robot_heading_rad"),
        scalars(|i| i.robot_heading_rad),
    )?;
    put(intern!(py, "box_yaw_rad"), scalars(|i| i.box_yaw_rad))?;
    put(intern!(py, "box_goal_distance_m"), scalars(|i| i.d_og_m))?;
    put(intern!(py, "robot_box_distance_m"), scalars(|i| i.d_ro_m))?;
    put(intern!(py, "box_travel_m"), scalars(|i| i.box_travel_m))?;
    put(intern!(py, "robot_travel_m"), scalars(|i| i.robot_travel_m))?;
    let steps: Vec<u32> = infos.iter().map(|i| i.steps).collect();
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
    let ends: Vec<Py<PyAny>> = infos
        .iter()
        .map(|info| {
            let i = match info.end {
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
    let success: Vec<bool> = infos.iter().map(|i| i.end == EndReason::Success).collect();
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

impl PyVectorPushEnv {
    /// A new `(N, D)` array of the batch's observations.
    fn obs_array<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let obs = self.batch.obs().to_vec();
        let arr = Array2::from_shape_vec((self.batch.len(), self.obs_dim), obs)
            .map_err(|e| ConfigError::new_err(format!("bad observation buffer: {e}")))?;
        Ok(PyArray2::from_array(py, &arr))
    }

    fn check_seeds(&self, seeds: &[u64]) -> PyResult<()> {
        if seeds.len() != self.batch.len() {
            return Err(ConfigError::new_err(format!(
                "expected {} seeds (one per sub-environment), got {}",
                self.batch.len(),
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
        let envs = (0..num_envs)
            .map(|_| make_env(sle_size, map.clone(), cfg.clone()))
            .collect::<PyResult<Vec<_>>>()?;
        Ok(PyVectorPushEnv {
            batch: BatchEnv::new(envs, AutoReset::NextStep).map_err(sim_err)?,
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
        let seeds: Vec<Option<u64>> = seeds.as_slice()?.iter().copied().map(Some).collect();
        if seeds.len() != self.batch.len() {
            return Err(ConfigError::new_err(format!(
                "expected {} seeds (one per sub-environment), got {}",
                self.batch.len(),
                seeds.len()
            )));
        }
        let batch = &mut self.batch;
        py.detach(|| batch.reset_envs(&seeds).map(|_| ()))
            .map_err(sim_err)?;
        let reset = vec![true; self.batch.len()];
        let info = info_arrays(py, &self.batch, &reset)?;
        Ok((self.obs_array(py)?, info))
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
        let n = self.batch.len();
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
            if let Some(i) = (0..n).find(|&i| self.batch.needs_reset(i)) {
                return Err(ConfigError::new_err(format!(
                    "sub-environment {i} needs a reset and no reset_seeds were given"
                )));
            }
        }
        let batch = &mut self.batch;
        py.detach(|| match &seeds {
            Some(s) => batch.step_seeded(&acts, s),
            None => batch.step(&acts),
        })
        .map_err(sim_err)?;
        let reward: Vec<f64> = self.batch.rewards().iter().map(|&r| f64::from(r)).collect();
        let info = info_arrays(py, &self.batch, self.batch.was_reset())?;
        Ok((
            self.obs_array(py)?,
            PyArray1::from_vec(py, reward),
            PyArray1::from_slice(py, self.batch.terminated()),
            PyArray1::from_slice(py, self.batch.truncated()),
            info,
        ))
    }

    /// Which sub-environments will be reset by the next `step` (their episode ended).
    fn needs_reset<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        PyArray1::from_vec(
            py,
            (0..self.batch.len())
                .map(|i| self.batch.needs_reset(i))
                .collect(),
        )
    }

    /// Draw sub-environment `index` as an `(H, W, 3)` uint8 RGB array.
    #[pyo3(signature = (index, width = 480))]
    fn render<'py>(
        &self,
        py: Python<'py>,
        index: usize,
        width: u32,
    ) -> PyResult<Bound<'py, PyArray3<u8>>> {
        let Some(env) = self.batch.env(index) else {
            return Err(config_err(
                "index",
                index,
                &format!("there are {} sub-environments", self.batch.len()),
            ));
        };
        render_env(py, env, &[], None, width)
    }

    /// Number of sub-environments.
    #[getter]
    fn num_envs(&self) -> usize {
        self.batch.len()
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
