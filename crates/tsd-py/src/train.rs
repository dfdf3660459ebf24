//! `tsd._tsd.train`: `tsd train` from Python. The arguments go to the run driver of tsd-dqn
//! (`tsd_dqn::run`, which `tsd train` calls too): the same configuration resolution (preset,
//! then a TOML file/text or a dict, then the keyword arguments), the same checks before the
//! run folder is made, the same run folder (`config.toml`, `metrics.jsonl`,
//! `checkpoint.safetensors`, `model.safetensors`, `summary.json`); `tests/test_train_py.py`
//! checks that both give the same report. This file translates the arguments, the errors and
//! the report.
//!
//! The GIL is released while the trainer runs; the hooks take it back at every finished
//! episode and evaluation, to run the user's callback and `py.check_signals()`. A
//! `KeyboardInterrupt` (Ctrl-C, or raised by the callback) raises the trainer's stop flag: the
//! run stops at the end of the current vector step, writes its checkpoint and returns with
//! stop reason `interrupted`. Any other exception of the callback stops the run the same way
//! and is raised once the run folder is written.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use pyo3::exceptions::{PyFileExistsError, PyKeyboardInterrupt};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use serde_json::Value;
use tsd_dqn::config::NOT_FINITE;
use tsd_dqn::run::{self, ArgNames, InitModel, RunError, RunHooks, RunOutcome, RunRequest};
use tsd_dqn::run::{PreparedRun, Settings};
use tsd_dqn::{ConfigLayer, DqnError, EvalRecord, Progress};
use tsd_sim::SleRegime;

use crate::errors::{config_err, io_error, not_found, ConfigError};
use crate::policy::{dqn_err, load_policy, ModelArg, PyPolicy};

/// `value` (an entry of the `config` dict, under its top-level key `field`) as JSON: numbers
/// (numpy's too), booleans, strings, None, lists and dicts; a NaN or an infinity names its
/// field.
fn json_of(value: &Bound<'_, PyAny>, field: &str) -> PyResult<Value> {
    let bad = |problem: String| dqn_err(DqnError::config(field, repr(value), problem));
    if value.is_none() {
        return Ok(Value::Null);
    }
    if let Ok(b) = value.cast::<PyBool>() {
        return Ok(Value::Bool(b.is_true()));
    }
    if value.is_instance_of::<PyInt>() || value.hasattr("__index__")? {
        let i = value
            .py()
            .import("operator")?
            .call_method1("index", (value,))?;
        if let Ok(i) = i.extract::<i64>() {
            return Ok(Value::from(i));
        }
        return match i.extract::<u64>() {
            Ok(u) => Ok(Value::from(u)),
            Err(_) => Err(bad("an integer out of the 64-bit range".into())),
        };
    }
    if value.is_instance_of::<PyFloat>() || value.hasattr("__float__")? {
        let f: f64 = value.extract()?;
        return serde_json::Number::from_f64(f)
            .map(Value::Number)
            .ok_or_else(|| bad(NOT_FINITE.into()));
    }
    if let Ok(s) = value.cast::<PyString>() {
        return Ok(Value::String(s.to_str()?.to_string()));
    }
    if let Ok(d) = value.cast::<PyDict>() {
        return table_of(d, Some(field));
    }
    if value.is_instance_of::<PyList>() || value.is_instance_of::<PyTuple>() {
        let items = value.try_iter()?;
        return items.map(|v| json_of(&v?, field)).collect();
    }
    Err(bad(format!(
        "expected a number, true or false, a string or a list, got {}",
        value.get_type().name()?
    )))
}

fn repr(value: &Bound<'_, PyAny>) -> String {
    value
        .repr()
        .map(|r| r.to_string())
        .unwrap_or_else(|_| "…".into())
}

/// A dict as a JSON table; its keys are the fields, unless it is the value of `field`.
pub(crate) fn table_of(dict: &Bound<'_, PyDict>, field: Option<&str>) -> PyResult<Value> {
    let mut table = serde_json::Map::new();
    for (k, v) in dict.iter() {
        let Ok(key) = k.cast::<PyString>() else {
            return Err(ConfigError::new_err(format!(
                "invalid config: its keys are the names of settings, got the key {}",
                repr(&k)
            )));
        };
        let key = key.to_str()?.to_string();
        let value = json_of(&v, field.unwrap_or(&key))?;
        table.insert(key, value);
    }
    Ok(Value::Object(table))
}

/// The `config=` argument: a dict of DQN settings, or TOML (a path, or the text itself).
fn config_layer(config: &Bound<'_, PyAny>) -> PyResult<ConfigLayer> {
    if let Ok(d) = config.cast::<PyDict>() {
        return Ok(ConfigLayer::Table {
            table: table_of(d, None)?,
            origin: "config".into(),
        });
    }
    if let Ok(s) = config.cast::<PyString>() {
        let s = s.to_str()?.to_string();
        return Ok(if s.contains('=') || s.contains('\n') {
            ConfigLayer::Toml {
                text: s,
                origin: "<string>".into(),
            }
        } else {
            ConfigLayer::File(PathBuf::from(s))
        });
    }
    if let Ok(p) = config.extract::<PathBuf>() {
        return Ok(ConfigLayer::File(p));
    }
    Err(ConfigError::new_err(format!(
        "invalid config: expected a dict, a TOML path or TOML text, got {}",
        config.get_type().name()?
    )))
}

/// The settings: preset, then `config`, then the keyword arguments.
fn settings(
    preset: &str,
    config: Option<&Bound<'_, PyAny>>,
    seed: Option<u64>,
    total_timesteps: Option<u64>,
    max_episodes: Option<u64>,
) -> PyResult<Settings> {
    Ok(Settings {
        preset: preset.to_string(),
        layer: config.map(config_layer).transpose()?,
        seed,
        total_timesteps,
        max_episodes,
    })
}

/// Each [`RunError`] to its exception class.
fn run_err(e: RunError) -> PyErr {
    let message = e.to_string();
    let shown = |p: &Path| p.display().to_string();
    match e {
        RunError::Dqn(e) => dqn_err(e),
        RunError::Refused(_) => ConfigError::new_err(message),
        RunError::FolderInUse { folder, .. } => {
            PyFileExistsError::new_err((17, message, shown(&folder)))
        }
        RunError::NoCheckpoint { path, .. } => not_found(&shown(&path), message),
        RunError::Io { path, error, .. } => io_error(&error, &shown(&path), message),
    }
}

/// The hooks: the user's callback and the signal check, with the GIL taken back.
struct PyHooks {
    callback: Option<Py<PyAny>>,
    stop: Arc<AtomicBool>,
    /// The first exception of the callback other than `KeyboardInterrupt`.
    error: Option<PyErr>,
}

impl PyHooks {
    /// One event (its metrics line): the signal check and the callback (none once stopping).
    fn event(&mut self, line: &Value) {
        if self.stop.load(Ordering::SeqCst) {
            return;
        }
        Python::attach(|py| {
            if let Err(e) = py.check_signals() {
                self.fail(py, e);
                return;
            }
            if let Some(cb) = &self.callback {
                let called = py
                    .import("json")
                    .and_then(|j| j.call_method1("loads", (line.to_string(),)))
                    .and_then(|d| cb.call1(py, (d,)));
                if let Err(e) = called {
                    self.fail(py, e);
                }
            }
        });
    }

    fn fail(&mut self, py: Python<'_>, e: PyErr) {
        if !e.is_instance_of::<PyKeyboardInterrupt>(py) && self.error.is_none() {
            self.error = Some(e);
        }
        self.stop.store(true, Ordering::SeqCst);
    }
}

impl RunHooks for PyHooks {
    fn on_episode(&mut self, _p: &Progress, line: &Value) {
        self.event(line);
    }

    fn on_eval(&mut self, _r: &EvalRecord, line: &Value) {
        self.event(line);
    }

    fn on_timings(&mut self, line: &Value) {
        self.event(line);
    }
}

/// The initial model, loaded (a `Policy`, a path or a shipped name), and how it was given.
fn init_model(py: Python<'_>, arg: ModelArg) -> PyResult<InitModel> {
    let given = match &arg {
        ModelArg::Path(p) => Some(p.display().to_string()),
        ModelArg::Policy(_) => None,
    };
    let (model, _) = load_policy(py, arg)?;
    let label = given.or_else(|| model.path.as_ref().map(|p| p.display().to_string()));
    Ok(InitModel { model, label })
}

/// `(Policy, report dict)` of a finished run: `summary.json` with the evaluations, the
/// configuration and the run folder.
fn returned<'py>(py: Python<'py>, outcome: RunOutcome) -> PyResult<(PyPolicy, Bound<'py, PyAny>)> {
    let RunOutcome {
        report,
        model,
        mut summary,
        config,
        out,
    } = outcome;
    summary["evals"] = serde_json::to_value(&report.evals).unwrap_or_default();
    summary["config"] = serde_json::to_value(&config).unwrap_or_default();
    summary["run_dir"] = serde_json::to_value(&out).unwrap_or_default();
    let policy = PyPolicy::from_model(model)?;
    let dict = py
        .import("json")?
        .call_method1("loads", (summary.to_string(),))?;
    Ok((policy, dict))
}

/// Train a DQN in the standard learning environment, as `tsd train`; returns
/// `(Policy, report dict)`. See `tsd.train` (python/tsd/training.py) for the arguments.
#[pyfunction]
#[pyo3(
    signature = (sle_size = None, preset = "fast", config = None, seed = None, total_timesteps = None, max_episodes = None, out = None, resume = false, init_model = None, sle_regime = None, callback = None, object = None, robot = None, perturb = None, obs_layout = None, object_draw = None, lidar_sector_samples = None, reward_turn_in_place = None, reward_box_align = None, substeps = None),
    text_signature = "(sle_size=None, preset='fast', config=None, seed=None, total_timesteps=None, max_episodes=None, out=None, resume=False, init_model=None, sle_regime=None, callback=None, object=None, robot=None, perturb=None, obs_layout=None, object_draw=None, lidar_sector_samples=None, reward_turn_in_place=None, reward_box_align=None, substeps=None)"
)]
#[allow(clippy::too_many_arguments)] // keyword arguments of a Python function
pub fn train<'py>(
    py: Python<'py>,
    sle_size: Option<f64>,
    preset: &str,
    config: Option<Bound<'py, PyAny>>,
    seed: Option<u64>,
    total_timesteps: Option<u64>,
    max_episodes: Option<u64>,
    out: Option<PathBuf>,
    resume: bool,
    init_model: Option<ModelArg>,
    sle_regime: Option<String>,
    callback: Option<Py<PyAny>>,
    object: Option<String>,
    robot: Option<String>,
    perturb: Option<String>,
    obs_layout: Option<String>,
    object_draw: Option<String>,
    lidar_sector_samples: Option<usize>,
    reward_turn_in_place: Option<f32>,
    reward_box_align: Option<f32>,
    substeps: Option<usize>,
) -> PyResult<(PyPolicy, Bound<'py, PyAny>)> {
    if let Some(cb) = &callback {
        if !cb.bind(py).is_callable() {
            return Err(config_err("callback", "…", "must be callable"));
        }
    }
    let sle_regime = match &sle_regime {
        Some(s) => Some(
            s.parse::<SleRegime>()
                .map_err(|e| config_err("sle_regime", format!("{s:?}"), &e))?,
        ),
        None => None,
    };
    let stop = Arc::new(AtomicBool::new(false));
    let request = RunRequest {
        settings: settings(preset, config.as_ref(), seed, total_timesteps, max_episodes)?,
        sle_size,
        sle_regime,
        pair: tsd_sim::pair::PairArgs {
            object,
            robot,
            perturb,
        },
        objects: tsd_dqn::run::ObjectArgs {
            obs_layout,
            object_draw,
            lidar_sector_samples,
            reward_turn_in_place,
            reward_box_align,
            substeps,
        },
        out,
        resume,
        init_model: init_model.map(|m| self::init_model(py, m)).transpose()?,
        model_out: None,
        stop: Some(stop.clone()),
        names: ArgNames::PYTHON,
    };
    let prepared: PreparedRun = py.detach(|| run::prepare(request)).map_err(run_err)?;
    let mut hooks = PyHooks {
        callback,
        stop,
        error: None,
    };
    let outcome = py.detach(|| prepared.train(&mut hooks)).map_err(run_err)?;
    if let Some(e) = hooks.error.take() {
        return Err(e);
    }
    returned(py, outcome)
}

/// The DQN configuration `train` would run with (preset, then `config`, then the keyword
/// arguments), validated, as a dict.
#[pyfunction]
#[pyo3(
    signature = (preset = "fast", config = None, seed = None, total_timesteps = None, max_episodes = None),
    text_signature = "(preset='fast', config=None, seed=None, total_timesteps=None, max_episodes=None)"
)]
pub fn train_config<'py>(
    py: Python<'py>,
    preset: &str,
    config: Option<Bound<'py, PyAny>>,
    seed: Option<u64>,
    total_timesteps: Option<u64>,
    max_episodes: Option<u64>,
) -> PyResult<Bound<'py, PyAny>> {
    let cfg = settings(preset, config.as_ref(), seed, total_timesteps, max_episodes)?
        .resolve()
        .map_err(dqn_err)?;
    let text = serde_json::to_string(&cfg)
        .map_err(|e| ConfigError::new_err(format!("serialising the configuration: {e}")))?;
    py.import("json")?.call_method1("loads", (text,))
}
