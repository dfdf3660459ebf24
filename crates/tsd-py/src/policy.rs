//! `tsd.Policy`: a trained model (safetensors + metadata) acting greedily, and `tsd.evaluate`,
//! the map evaluation protocol of `tsd eval`.

use std::path::{Path, PathBuf};

use numpy::{
    PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyTuple};
use tsd_dqn::{DqnError, GreedyPolicy, Model};
use tsd_sim::cell::{CellArgs, CellReport, CellSettings};
use tsd_sim::{EnvConfig, EvalConfig, Policy, RunnerConfig};

use crate::errors::{config_err, io_error, sim_err, ConfigError, ModelError};
use crate::map::MapArg;
use crate::plan::{positive_arg, task_points};

/// Each [`DqnError`] variant to its exception class.
pub fn dqn_err(err: DqnError) -> PyErr {
    let message = err.to_string();
    match err {
        DqnError::Io { path, source } => io_error(&source, &path.display().to_string(), message),
        DqnError::Sim(e) => sim_err(e),
        DqnError::Gif(e) => gif_err(e),
        DqnError::Candle(_)
        | DqnError::Safetensors { .. }
        | DqnError::BadModel { .. }
        | DqnError::Shape { .. } => ModelError::new_err(message),
        DqnError::Config { .. } | DqnError::ConfigFile { .. } => ConfigError::new_err(message),
    }
}

/// The environment configuration a model was trained with (its metadata), else the default,
/// checked against the model (`tsd_dqn::resolve::env_config_of`).
fn env_config_of(model: &Model) -> PyResult<EnvConfig> {
    tsd_dqn::resolve::env_config_of(model).map_err(dqn_err)
}

/// A trained Q-network acting greedily: `argmax_a Q(obs, a)`.
#[pyclass(name = "Policy", module = "tsd._tsd")]
pub struct PyPolicy {
    model: Model,
    policy: GreedyPolicy,
    env_config: EnvConfig,
}

/// An observation batch converted to float32 (any array-like is accepted).
enum Obs<'py> {
    One(PyReadonlyArray1<'py, f32>),
    Many(PyReadonlyArray2<'py, f32>),
}

fn extract_obs<'py>(obs: &Bound<'py, PyAny>) -> PyResult<Obs<'py>> {
    let py = obs.py();
    let arr = if obs.cast::<PyArray1<f32>>().is_ok() || obs.cast::<PyArray2<f32>>().is_ok() {
        obs.clone()
    } else {
        let np = py.import("numpy")?;
        np.call_method1("asarray", (obs, "float32"))?
    };
    if let Ok(a) = arr.cast::<PyArray1<f32>>() {
        return Ok(Obs::One(a.readonly()));
    }
    if let Ok(a) = arr.cast::<PyArray2<f32>>() {
        return Ok(Obs::Many(a.readonly()));
    }
    let ndim: usize = arr.getattr("ndim")?.extract()?;
    Err(ConfigError::new_err(format!(
        "invalid obs: expected one observation (1-D) or a batch (2-D), got {ndim}-D"
    )))
}

impl PyPolicy {
    /// The policy of a model built in memory (e.g. by `tsd.train`).
    pub(crate) fn from_model(model: Model) -> PyResult<PyPolicy> {
        let env_config = env_config_of(&model)?;
        Ok(PyPolicy {
            policy: model.policy(),
            model,
            env_config,
        })
    }

    fn check_dim(&self, got: usize) -> PyResult<()> {
        let want = self.model.meta.obs_dim;
        if got != want {
            return Err(ModelError::new_err(format!(
                "{}: the model takes observations of {want} floats, got {got}",
                self.path_text()
            )));
        }
        Ok(())
    }

    fn path_text(&self) -> String {
        self.model
            .path
            .as_deref()
            .map(|p| p.display().to_string())
            .unwrap_or_else(|| "<model>".into())
    }
}

/// A model from a path or a name, by the resolver of both front ends (`tsd_dqn::resolve`):
/// a path (a separator or the `.safetensors` suffix) is that file; a name is
/// `$TSD_MODELS_DIR/<name>.safetensors`, else the model of that name built into the extension
/// (named `<built-in>/NAME.safetensors`). A missing file or unknown name is
/// `FileNotFoundError` listing the models there are; a folder is `ModelError`.
fn load_model(spec: &Path) -> PyResult<Model> {
    tsd_dqn::resolve::load(spec).map_err(dqn_err)
}

/// The names of the models built into the extension (the shipped `models/` at build time).
#[pyfunction]
pub fn builtin_models() -> Vec<&'static str> {
    tsd_dqn::resolve::built_in_names()
}

/// The name of the shipped model `tsd.evaluate` and `tsd eval` use when no model is given:
/// the family's model for the SLE side `sle_size` (default 12) and the robot `robot` (a
/// built-in profile's name or a profile file; default `paper`), e.g. `buildings12`, or
/// `buildings_tb3_waffle_pi12` for the Waffle Pi at 12 m; `models` picks the family
/// (`buildings`, the default, `paper` or `any`); `paper=True` is the paper's pipeline (its
/// `sle<L>` models). One rule for every front end (`tsd_sim::cell::CellArgs::default_model`).
#[pyfunction]
#[pyo3(signature = (sle_size = None, robot = None, models = None, paper = false))]
pub fn default_model(
    sle_size: Option<f64>,
    robot: Option<String>,
    models: Option<String>,
    paper: bool,
) -> PyResult<String> {
    let cell_args = CellArgs {
        sle_size: match sle_size {
            Some(s) => Some(crate::plan::sle_side_arg("sle_size", s)? as f32),
            None => None,
        },
        paper,
        models,
        robot,
        ..CellArgs::default()
    };
    cell_args.default_model().map_err(sim_err)
}

/// A policy from a model argument: a `Policy`, a name or a path.
#[derive(FromPyObject)]
pub enum ModelArg {
    /// A loaded `tsd.Policy`.
    Policy(Py<PyPolicy>),
    /// A name (`sle6`) or a path.
    Path(PathBuf),
}

/// An array's values in row-major order: borrowed when it is contiguous (a single
/// observation is not copied), collected from a strided view otherwise.
fn values<'a, D: numpy::ndarray::Dimension>(
    a: &'a numpy::PyReadonlyArray<'_, f32, D>,
) -> std::borrow::Cow<'a, [f32]> {
    match a.as_slice() {
        Ok(s) => std::borrow::Cow::Borrowed(s),
        Err(_) => std::borrow::Cow::Owned(a.as_array().iter().copied().collect()),
    }
}

/// Refuse a NaN or infinite observation value (`d` values a row), naming where it is: the
/// network would give an arbitrary action for it.
fn check_finite(values: &[f32], d: usize) -> PyResult<()> {
    match values.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(i) => Err(ConfigError::new_err(format!(
            "invalid obs: {} at row {}, element {}: observations must be finite",
            values[i],
            i / d.max(1),
            i % d.max(1)
        ))),
    }
}

#[pymethods]
impl PyPolicy {
    /// Load a model: a path (with a folder or the `.safetensors` suffix) or the name of a
    /// shipped model (`sle6`, `buildings12`, … `tsd.builtin_models()`), looked up in
    /// `$TSD_MODELS_DIR`, then among the models built into the extension; the working
    /// directory is not searched for a name. A missing file or unknown name is
    /// `FileNotFoundError`, a bad file `ModelError`.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<PyPolicy> {
        let model = load_model(&path)?;
        let env_config = env_config_of(&model)?;
        Ok(PyPolicy {
            policy: model.policy(),
            model,
            env_config,
        })
    }

    /// The greedy action: an `int` for one observation `(obs_dim,)`, an int64 array for a batch
    /// `(n, obs_dim)`.
    fn act<'py>(&mut self, py: Python<'py>, obs: &Bound<'py, PyAny>) -> PyResult<Py<PyAny>> {
        match extract_obs(obs)? {
            Obs::One(a) => {
                let row = values(&a);
                self.check_dim(row.len())?;
                check_finite(&row, row.len())?;
                let action = self.policy.act(&row);
                Ok(action.into_pyobject(py)?.into_any().unbind())
            }
            Obs::Many(a) => {
                let shape = a.shape();
                let (n, d) = (shape[0], shape[1]);
                self.check_dim(d)?;
                // Owned: the GIL is released while the batch runs.
                let flat: Vec<f32> = values(&a).into_owned();
                check_finite(&flat, d)?;
                let policy = &mut self.policy;
                let out = py.detach(|| {
                    let mut out = vec![0usize; n];
                    policy.act_batch(&flat, &mut out);
                    out
                });
                let ints: Vec<i64> = out.into_iter().map(|a| a as i64).collect();
                Ok(PyArray1::from_vec(py, ints).into_any().unbind())
            }
        }
    }

    /// The Q-values of one observation, `(n_actions,)` float32.
    fn q_values<'py>(
        &mut self,
        py: Python<'py>,
        obs: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        match extract_obs(obs)? {
            Obs::One(a) => {
                let row = values(&a);
                self.check_dim(row.len())?;
                check_finite(&row, row.len())?;
                Ok(PyArray1::from_slice(py, self.policy.q_values(&row)))
            }
            Obs::Many(_) => Err(ConfigError::new_err(
                "invalid obs: q_values takes one observation (1-D)",
            )),
        }
    }

    /// Refuse an environment whose observation layout or action set differs from the model's
    /// (`ModelError` naming the field); accepts a `tsd.PushEnv` or an environment of the
    /// package (anything whose `unwrapped.native` is one).
    fn check_compatible(&self, env: &Bound<'_, PyAny>) -> PyResult<()> {
        let native = match env.cast::<crate::env::PyPushEnv>() {
            Ok(e) => e.clone(),
            Err(_) => env
                .getattr("unwrapped")
                .and_then(|u| u.getattr("native"))
                .and_then(|n| Ok(n.cast_into::<crate::env::PyPushEnv>()?))
                .map_err(|_| {
                    ConfigError::new_err(
                        "invalid env: expected a tsd environment (tsd.PushEnv, PushBoxEnv or TransportEnv)",
                    )
                })?,
        };
        let env = native.borrow();
        let cfg = env.env_config();
        self.model
            .check_compatible(cfg.obs_dim(), &cfg.obs_layout(), &cfg.actions)
            .map_err(dqn_err)
    }

    /// Length of an observation.
    #[getter]
    fn obs_dim(&self) -> usize {
        self.model.meta.obs_dim
    }

    /// Number of actions.
    #[getter]
    fn n_actions(&self) -> usize {
        self.model.meta.actions.len()
    }

    /// The observation layout the model was trained on.
    #[getter]
    fn obs_layout(&self) -> &str {
        &self.model.meta.obs_layout
    }

    /// The `(v m/s, ω rad/s)` command of each action.
    #[getter]
    fn actions(&self) -> Vec<(f32, f32)> {
        self.model.meta.actions.clone()
    }

    /// Side of the SLE the model was trained in, m.
    #[getter]
    fn sle_size(&self) -> f32 {
        self.model.meta.sle_size_m
    }

    /// The file the model was loaded from.
    #[getter]
    fn path(&self) -> Option<PathBuf> {
        self.model.path.clone()
    }

    /// The model's metadata as JSON text.
    #[getter]
    fn metadata(&self) -> PyResult<String> {
        serde_json::to_string(&self.model.meta)
            .map_err(|e| ModelError::new_err(format!("cannot serialise the metadata: {e}")))
    }

    /// The environment configuration the model was trained with, as JSON text (pass it as
    /// `config=json.loads(...)` to the environments).
    #[getter]
    fn env_config(&self) -> PyResult<String> {
        serde_json::to_string(&self.env_config)
            .map_err(|e| ModelError::new_err(format!("cannot serialise the config: {e}")))
    }

    /// Write the Q-network as an ONNX file at `path` (input `obs` float32 `[N, obs_dim]`,
    /// output `q` float32 `[N, n_actions]`, opset 13; the observation layout, the action table
    /// and the training facts in its `metadata_props`); written atomically, the folder must
    /// exist. See docs/deploy.md.
    fn export_onnx(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        write_onnx(py, &self.model, &self.env_config, &path)
    }

    /// Pickling: the metadata (JSON), the weights (little-endian float32 bytes) and the path;
    /// the policy travels without its file (e.g. to Ray workers).
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let this = slf.borrow();
        let meta = this.metadata()?;
        let params: Vec<u8> = this
            .model
            .network
            .params()
            .iter()
            .flat_map(|x| x.to_le_bytes())
            .collect();
        let path = this.model.path.as_ref().map(|p| p.display().to_string());
        let ctor = py.get_type::<PyPolicy>().getattr("_from_state")?;
        let args = (meta, PyBytes::new(py, &params), path).into_pyobject(py)?;
        PyTuple::new(py, [ctor.into_any(), args.into_any()])
    }

    /// The inverse of `__reduce__`.
    #[staticmethod]
    fn _from_state(metadata: &str, params: &[u8], path: Option<PathBuf>) -> PyResult<PyPolicy> {
        let meta: tsd_dqn::ModelMeta = serde_json::from_str(metadata)
            .map_err(|e| ModelError::new_err(format!("unpickling a Policy: metadata: {e}")))?;
        if !params.len().is_multiple_of(4) {
            return Err(ModelError::new_err(
                "unpickling a Policy: the weights are not float32",
            ));
        }
        let params: Vec<f32> = params
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        let network = tsd_dqn::QNetwork::from_params(&meta.sizes, params).map_err(dqn_err)?;
        let mut model = Model::new(network, meta).map_err(dqn_err)?;
        model.path = path;
        PyPolicy::from_model(model)
    }

    fn __repr__(&self) -> String {
        format!(
            "Policy(path={:?}, sle_size={}, obs_dim={}, n_actions={})",
            self.path_text(),
            self.model.meta.sle_size_m,
            self.model.meta.obs_dim,
            self.model.meta.actions.len()
        )
    }
}

/// `model`'s ONNX file at `path` (`tsd_dqn::onnx`), the GIL released while it is written.
fn write_onnx(py: Python<'_>, model: &Model, cfg: &EnvConfig, path: &Path) -> PyResult<()> {
    if path.as_os_str().is_empty() || path.file_name().is_none() || path.is_dir() {
        return Err(config_err(
            "path",
            path.display(),
            "must name a file (not a folder)",
        ));
    }
    let bytes = tsd_dqn::onnx::to_onnx(model, cfg).map_err(dqn_err)?;
    py.detach(|| tsd_sim::fsio::write_atomic(path, &bytes))
        .map_err(|e| {
            let p = path.display().to_string();
            io_error(&e, &p, format!("{p}: cannot write the ONNX file: {e}"))
        })
}

/// Write a model's Q-network as an ONNX file at `path` (see `Policy.export_onnx`); `model` is
/// a `Policy`, a model name (`sle6`) or a path.
#[pyfunction]
pub fn export_onnx(py: Python<'_>, model: ModelArg, path: PathBuf) -> PyResult<()> {
    let (model, cfg) = load_policy(py, model)?;
    write_onnx(py, &model, &cfg, &path)
}

/// The weight average of two or more models fine-tuned from one model (a "model soup",
/// `tsd soup`): written to `path` and returned as a `Policy`. The members (each a `Policy`, a
/// model name or a path) must share the network, the observation, the actions, the SLE side
/// and the environment configuration (else `ModelError`, naming the field).
#[pyfunction]
pub fn soup(py: Python<'_>, models: Vec<ModelArg>, path: PathBuf) -> PyResult<PyPolicy> {
    let members = models
        .into_iter()
        .map(|m| load_policy(py, m).map(|(model, _)| model))
        .collect::<PyResult<Vec<_>>>()?;
    refuse_output_over(&members.iter().collect::<Vec<_>>(), &path)?;
    let model = Model::average(&members).map_err(dqn_err)?;
    save_as_policy(py, model, &path)
}

/// Refuse an output `path` that is the file of one of `members`.
fn refuse_output_over(members: &[&Model], path: &Path) -> PyResult<()> {
    match members
        .iter()
        .filter_map(|m| m.path.as_deref())
        .find(|p| tsd_sim::fsio::same_file(p, path))
    {
        Some(member) => Err(ConfigError::new_err(format!(
            "path {} is the member {} itself: choose another output path",
            path.display(),
            member.display()
        ))),
        None => Ok(()),
    }
}

/// Write `model` to `path` and return it as a `Policy` of its environment.
fn save_as_policy(py: Python<'_>, mut model: Model, path: &Path) -> PyResult<PyPolicy> {
    py.detach(|| model.save(path)).map_err(dqn_err)?;
    let env_config = env_config_of(&model)?;
    Ok(PyPolicy {
        policy: model.policy(),
        model,
        env_config,
    })
}

/// A fine-tune's weights interpolated with those of the model it started from (WiSE-FT,
/// `tsd interpolate`): `alpha * fine_tune + (1 - alpha) * base`, written to `path` and returned
/// as a `Policy` of the fine-tune's environment. `base` and `fine_tune` are each a `Policy`, a
/// model name or a path; a base of layout v1 or of another robot's five actions is taken to
/// the fine-tune's network as its training did. `alpha` outside [0, 1], or models that do not
/// fit, raise `ModelError` or `ConfigError` naming the field.
#[pyfunction]
pub fn interpolate(
    py: Python<'_>,
    base: ModelArg,
    fine_tune: ModelArg,
    alpha: f64,
    path: PathBuf,
) -> PyResult<PyPolicy> {
    let (base, _) = load_policy(py, base)?;
    let (fine_tune, _) = load_policy(py, fine_tune)?;
    refuse_output_over(&[&base, &fine_tune], &path)?;
    let model = tsd_dqn::run::interpolate(&base, &fine_tune, alpha).map_err(dqn_err)?;
    save_as_policy(py, model, &path)
}

pub(crate) fn load_policy(py: Python<'_>, model: ModelArg) -> PyResult<(Model, EnvConfig)> {
    match model {
        ModelArg::Policy(p) => {
            let p = p.bind(py).borrow();
            Ok((p.model.clone(), p.env_config.clone()))
        }
        ModelArg::Path(path) => {
            let model = load_model(&path)?;
            let cfg = env_config_of(&model)?;
            Ok((model, cfg))
        }
    }
}

/// Run the map evaluation protocol (the paper's Tables 4 and 5, `tsd eval --json`): `trials`
/// transports of the box from the task's start to its goal, trial `i` seeded `seed + i`,
/// through the sub-goals of a decomposition with `sle_size` (default: the model's own L;
/// without a model, 12) and `max_subgoal_distance` (default: L/2 capped at 4 m, as the CLI),
/// driven by the `runner` (`buildings`, the default, or `paper`); `tsd=False` drives straight
/// to the goal (the "without TSD" baseline, no `max_subgoal_distance`). Without `model`, the
/// shipped model of `models` (`buildings`, the default: `buildings<L>`; `paper`: `sle<L>`).
/// With `paper=True`, the paper's pipeline exactly (its planner, its runner, the empty-SLE
/// models), as `tsd reproduce`. With `gif`, trial `gif_trial` is replayed from its seed and
/// written there as an animated GIF (a frame every `gif_every` steps; `tsd eval --gif`), the
/// report's `gif` entry saying whether the replay ended as the evaluated trial. `object`,
/// `robot` and `perturb` are `tsd eval`'s `--object`, `--robot` and `--perturb` (default: the
/// model's object and robot, no perturbation). With `mcap`, the first trial (trial 0) is
/// replayed and written there as MCAP (`tsd eval --mcap`: Foxglove's schemas, JSON
/// messages, log times = sim time), described by the report's `mcap` entry. `substeps` is
/// `tsd eval --substeps` (default: the model's own). Returns the report as a dict, with the fields
/// of `tsd eval --json` (`model`, `model_sle_size`, `object`, `robot`, `perturb`, and
/// `warning` when L, the object or the robot is not the model's own; `picture` is always
/// None).
#[pyfunction]
#[pyo3(
    signature = (map, model = None, sle_size = None, max_subgoal_distance = None, trials = 200, seed = 0, start = None, goal = None, subgoal_radius = tsd_sim::runner::DEFAULT_SUBGOAL_RADIUS_M as f64, subgoal_budget = tsd_sim::runner::DEFAULT_BUDGET_PER_SUBGOAL, keep_trials = false, runner = None, models = None, paper = false, tsd = true, gif = None, gif_trial = 0, gif_every = None, object = None, robot = None, perturb = None, mcap = None, substeps = None)
)]
#[allow(clippy::too_many_arguments)] // keyword arguments of a Python function
pub fn evaluate<'py>(
    py: Python<'py>,
    map: MapArg,
    model: Option<ModelArg>,
    sle_size: Option<f64>,
    max_subgoal_distance: Option<f64>,
    trials: usize,
    seed: u64,
    start: Option<(f64, f64)>,
    goal: Option<(f64, f64)>,
    subgoal_radius: f64,
    subgoal_budget: u32,
    keep_trials: bool,
    runner: Option<String>,
    models: Option<String>,
    paper: bool,
    tsd: bool,
    gif: Option<PathBuf>,
    gif_trial: usize,
    gif_every: Option<u32>,
    object: Option<String>,
    robot: Option<String>,
    perturb: Option<String>,
    mcap: Option<PathBuf>,
    substeps: Option<usize>,
) -> PyResult<Bound<'py, PyAny>> {
    if trials == 0 {
        return Err(config_err("trials", trials, "must be at least 1"));
    }
    check_gif_args(gif.as_deref(), gif_trial, gif_every, trials)?;
    check_out_file("mcap", mcap.as_deref())?;
    if subgoal_budget == 0 {
        return Err(config_err(
            "subgoal_budget",
            subgoal_budget,
            "must be at least 1",
        ));
    }
    if let (Some(_), Some(m)) = (&model, &models) {
        return Err(config_err(
            "models",
            m,
            "picks a shipped model when model is not given: drop one of the two",
        ));
    }
    let cell_args = CellArgs {
        // Checked before it names a shipped model (NaN would round to `buildings0`).
        sle_size: match sle_size {
            Some(s) => Some(crate::plan::sle_side_arg("sle_size", s)? as f32),
            None => None,
        },
        max_subgoal_distance: max_subgoal_distance.map(|d| d as f32),
        no_tsd: !tsd,
        paper,
        models,
        runner,
        object,
        robot,
        perturb,
        substeps,
    };
    let subgoal_radius = positive_arg("subgoal_radius", subgoal_radius)?;
    let map = map.into_map()?;
    let model = match model {
        Some(m) => m,
        None => ModelArg::Path(PathBuf::from(cell_args.default_model().map_err(sim_err)?)),
    };
    let (model, model_env) = load_policy(py, model)?;
    let settings = cell_args
        .settings(model.meta.sle_size_m, &model_env)
        .map_err(sim_err)?;
    let env_cfg = settings.env.clone();
    let (start, goal) = task_points(&map, start, goal)?;
    let cfg = EvalConfig {
        trials,
        seed,
        runner: RunnerConfig {
            subgoal_radius_m: subgoal_radius,
            budget_per_subgoal: subgoal_budget,
            ..settings.runner.clone()
        },
        keep_trajectories: false,
    };
    let run = MapRun {
        map: &map,
        start,
        goal,
        settings: &settings,
        cfg: &cfg,
        model: &model,
        env_cfg: &env_cfg,
    };
    let gif = gif.as_deref().map(|p| (p, gif_trial, gif_every));
    let value = py.detach(|| run.report(keep_trials, gif, mcap.as_deref()))?;
    warn_pair(py, settings.pair_warning.as_deref())?;
    let text = value.to_string();
    let json = py.import("json")?;
    json.call_method1("loads", (text,))
}

/// An object or a robot other than the model's, as a Python `UserWarning` (besides the
/// report's `warning`).
pub(crate) fn warn_pair(py: Python<'_>, warning: Option<&str>) -> PyResult<()> {
    if let Some(w) = warning {
        let category = py.get_type::<pyo3::exceptions::PyUserWarning>();
        py.import("warnings")?
            .call_method1("warn", (w, category, 2))?;
    }
    Ok(())
}

/// One `evaluate` call's cell, its settings and its model.
struct MapRun<'a> {
    map: &'a tsd_decomp::Map,
    start: tsd_decomp::Vec2,
    goal: tsd_decomp::Vec2,
    settings: &'a CellSettings,
    cfg: &'a EvalConfig,
    model: &'a Model,
    env_cfg: &'a EnvConfig,
}

impl MapRun<'_> {
    /// Plan, evaluate, and write the GIF (path, trial, frame interval) and the MCAP file asked
    /// for: the report (tsd-sim's `CellReport`, the fields of `tsd eval --json`), with its
    /// `gif` and `mcap` entries.
    fn report(
        &self,
        keep_trials: bool,
        gif: Option<(&Path, usize, Option<u32>)>,
        mcap: Option<&Path>,
    ) -> PyResult<serde_json::Value> {
        let cell = tsd_sim::cell::EvalCell {
            runner: &self.cfg.runner,
            ..self.settings.cell(self.map, self.start, self.goal)
        };
        let plan = cell.plan().map_err(sim_err)?;
        let report = cell
            .evaluate(&plan, self.env_cfg, || self.model.policy(), self.cfg)
            .map_err(sim_err)?;
        let decomp = cell.decomp_config();
        let gc = GifCell {
            map: self.map,
            plan: &plan,
            decomp: &decomp,
            dmax: cell.dmax,
            env_cfg: self.env_cfg,
            cfg: self.cfg,
        };
        let entry = match gif {
            Some((path, trial, every)) => {
                Some(gif_entry(&gc, self.model, &report, path, trial, every)?)
            }
            None => None,
        };
        let mcap_entry = match mcap {
            Some(path) => Some(mcap_entry(&gc, self.model, &report, path)?),
            None => None,
        };
        let model_path = self.model.path.as_ref().map(|p| p.display().to_string());
        let out = CellReport::new(report, self.settings, model_path, None, keep_trials);
        let mut value = serde_json::to_value(&out)
            .map_err(|e| ConfigError::new_err(format!("cannot serialise the report: {e}")))?;
        if let Some(obj) = value.as_object_mut() {
            for (k, e) in [("gif", entry), ("mcap", mcap_entry)] {
                if let Some(e) = e {
                    obj.insert(k.into(), e);
                }
            }
        }
        Ok(value)
    }
}

/// `evaluate`'s GIF arguments, checked before anything runs: a file in an existing folder, a
/// trial below `trials`, a frame interval of at least 1.
pub(crate) fn check_gif_args(
    gif: Option<&Path>,
    trial: usize,
    every: Option<u32>,
    trials: usize,
) -> PyResult<()> {
    let Some(path) = gif else {
        return Ok(());
    };
    if path.file_name().is_none() || path.is_dir() {
        return Err(config_err("gif", path.display(), "not a file path"));
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        if !dir.is_dir() {
            return Err(config_err(
                "gif",
                path.display(),
                "its folder does not exist",
            ));
        }
    }
    if trial >= trials {
        return Err(config_err(
            "gif_trial",
            trial,
            &format!("must be below trials = {trials}"),
        ));
    }
    if every == Some(0) {
        return Err(config_err("gif_every", 0, "must be at least 1"));
    }
    Ok(())
}

/// An output file argument (`mcap`), checked before anything runs: a file path in an
/// existing folder.
fn check_out_file(name: &str, path: Option<&Path>) -> PyResult<()> {
    let Some(path) = path else {
        return Ok(());
    };
    if path.file_name().is_none() || path.is_dir() {
        return Err(config_err(name, path.display(), "not a file path"));
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        if !dir.is_dir() {
            return Err(config_err(
                name,
                path.display(),
                "its folder does not exist",
            ));
        }
    }
    Ok(())
}

/// Replay trial 0 of the evaluation `report` of `cell` and write it to `path` as MCAP
/// (`tsd eval --mcap`); the report's `mcap` entry.
fn mcap_entry(
    cell: &GifCell<'_>,
    model: &Model,
    report: &tsd_sim::EvalReport,
    path: &Path,
) -> PyResult<serde_json::Value> {
    let task = tsd_sim::mcap_out::PlannedMap {
        map: cell.map,
        plan: cell.plan,
        decomp: cell.decomp,
        dmax: cell.dmax,
    };
    let evaluated = &report.trial_results[0];
    let mut policy = model.policy();
    let rec = tsd_sim::mcap_out::record_first_trial(
        path,
        &task,
        cell.env_cfg,
        &mut policy,
        cell.cfg,
        evaluated,
    )
    .map_err(|e| match e {
        tsd_sim::mcap_out::McapWriteError::Replay(e) => sim_err(e),
        e => pyo3::exceptions::PyOSError::new_err(e.to_string()),
    })?;
    Ok(rec.json())
}

/// What `evaluate(gif=...)` replays: the evaluation's map, plan, settings.
struct GifCell<'a> {
    map: &'a tsd_decomp::Map,
    plan: &'a tsd_decomp::Plan,
    decomp: &'a tsd_decomp::DecompConfig,
    dmax: Option<f32>,
    env_cfg: &'a EnvConfig,
    cfg: &'a EvalConfig,
}

/// Replay trial `trial` of the evaluation `report` of `cell`, write its GIF to `path` (a frame
/// every `every` steps), and describe it (the report's `gif` entry).
fn gif_entry(
    cell: &GifCell<'_>,
    model: &Model,
    report: &tsd_sim::EvalReport,
    path: &Path,
    trial: usize,
    every: Option<u32>,
) -> PyResult<serde_json::Value> {
    let opts = tsd_sim::render::GifOptions {
        every,
        ..Default::default()
    };
    let task = tsd_sim::replay::PlannedMap {
        map: cell.map,
        plan: cell.plan,
        decomp: cell.decomp,
        dmax: cell.dmax,
    };
    let mut policy = model.policy();
    let note = tsd_sim::gif_out::write_plan_trial_gif(
        path,
        &task,
        cell.env_cfg,
        &mut policy,
        cell.cfg,
        trial,
        &report.trial_results[trial],
        &opts,
    )
    .map_err(gif_err)?;
    serde_json::to_value(&note)
        .map_err(|e| ConfigError::new_err(format!("cannot serialise the GIF's entry: {e}")))
}

/// A GIF that could not be replayed (the simulator's exception) or written (`OSError`).
pub(crate) fn gif_err(e: tsd_sim::gif_out::GifWriteError) -> PyErr {
    match e {
        tsd_sim::gif_out::GifWriteError::Replay(e) => sim_err(e),
        e => pyo3::exceptions::PyOSError::new_err(e.to_string()),
    }
}

/// The built-in robot profiles (`robot=` names, `tsd robots --json`), each a dict of every
/// field of the profile (`name`, `description`, `footprint`, `mass_kg`, `max_v_mps`,
/// `max_omega_radps`, `action_v_mps`, `action_omega_radps`, `lidar`, `control_period_s`),
/// with the five `actions` as `[v, ω]` pairs and `footprint_text` in words.
#[pyfunction]
pub fn robots(py: Python<'_>) -> PyResult<Bound<'_, PyAny>> {
    let list: Vec<tsd_sim::pair::RobotSummary> = tsd_sim::robot::RobotProfile::builtins()
        .iter()
        .map(tsd_sim::pair::RobotSummary::of)
        .collect();
    let text = serde_json::to_string(&list)
        .map_err(|e| ConfigError::new_err(format!("cannot serialise the profiles: {e}")))?;
    py.import("json")?.call_method1("loads", (text,))
}
