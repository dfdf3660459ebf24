//! `tsd._tsd.train`: `tsd train` from Python. The same configuration resolution (preset, then a
//! TOML file/text or a dict, then the keyword arguments), the same run folder (`config.toml`,
//! `metrics.jsonl`, `checkpoint.safetensors`, `model.safetensors`, `summary.json`) and the same
//! resume / init-model rules as `crates/tsd-cli/src/cmd_train.rs`; `tests/test_train_py.py`
//! checks that both give the same report.
//!
//! The GIL is released while the trainer runs; the hooks take it back at every finished
//! episode and evaluation, to run the user's callback and `py.check_signals()`. A
//! `KeyboardInterrupt` (Ctrl-C, or raised by the callback) raises the trainer's stop flag: the
//! run stops at the end of the current vector step, writes its checkpoint and returns with
//! stop reason `interrupted`. Any other exception of the callback stops the run the same way
//! and is raised once the run folder is written.

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use pyo3::exceptions::{PyFileExistsError, PyKeyboardInterrupt};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use tsd_dqn::run_folder::{self, FolderInUse};
use tsd_dqn::{DqnConfig, EvalRecord, Model, Progress, TrainHooks, Trainer};
use tsd_sim::{EnvConfig, PushEnv, SleRegime};

use crate::errors::{config_err, io_error, not_found, sim_err, ConfigError};
use crate::policy::{dqn_err, load_policy, ModelArg, PyPolicy};

/// The `config=` argument: a dict of DQN settings, or TOML (a path, or the text itself).
fn config_overrides(py: Python<'_>, config: &Bound<'_, PyAny>) -> PyResult<serde_json::Value> {
    if config.cast::<PyDict>().is_ok() {
        let text: String = py
            .import("json")?
            .call_method1("dumps", (config,))
            .map_err(|e| {
                ConfigError::new_err(format!("config: the dict is not JSON-serialisable: {e}"))
            })?
            .extract()?;
        return serde_json::from_str(&text)
            .map_err(|e| ConfigError::new_err(format!("config: {e}")));
    }
    let (text, origin) = if let Ok(s) = config.cast::<PyString>() {
        let s = s.to_str()?.to_string();
        if s.contains('=') || s.contains('\n') {
            (s, "<string>".to_string())
        } else {
            read_config_file(Path::new(&s))?
        }
    } else if let Ok(p) = config.extract::<PathBuf>() {
        read_config_file(&p)?
    } else {
        return Err(ConfigError::new_err(format!(
            "invalid config: expected a dict, a TOML path or TOML text, got {}",
            config.get_type().name()?
        )));
    };
    let value: toml::Value = toml::from_str(&text).map_err(|e| {
        ConfigError::new_err(format!(
            "config {origin}: {}",
            tsd_decomp::toml_error_line(&text, &e)
        ))
    })?;
    serde_json::to_value(value).map_err(|e| ConfigError::new_err(format!("config {origin}: {e}")))
}

fn read_config_file(path: &Path) -> PyResult<(String, String)> {
    let shown = path.display().to_string();
    match tsd_sim::fsio::read_regular_to_string(path) {
        Ok(t) => Ok((t, shown)),
        Err(e) => Err(io_error(&e, &shown, format!("reading config {shown}: {e}"))),
    }
}

/// The resolved configuration: preset, then `config`, then the keyword arguments.
fn resolve_config(
    py: Python<'_>,
    preset: &str,
    config: Option<&Bound<'_, PyAny>>,
    seed: Option<u64>,
    total_timesteps: Option<u64>,
    max_episodes: Option<u64>,
) -> PyResult<DqnConfig> {
    let over = match config {
        Some(config) => Some(config_overrides(py, config)?),
        None => None,
    };
    let mut cfg =
        run_folder::layered_config(preset, over.map(|o| (o, "config"))).map_err(dqn_err)?;
    if let Some(s) = seed {
        cfg.seed = s;
    }
    if let Some(t) = total_timesteps {
        cfg.total_timesteps = t;
    }
    if let Some(e) = max_episodes {
        cfg.max_episodes = e;
    }
    cfg.validate().map_err(dqn_err)?;
    Ok(cfg)
}

fn parse_regime(s: &str) -> PyResult<SleRegime> {
    match s {
        "empty" => Ok(SleRegime::Empty),
        "buildings" => Ok(SleRegime::Buildings),
        other => Err(config_err(
            "sle_regime",
            format!("{other:?}"),
            "expected \"empty\" or \"buildings\"",
        )),
    }
}

/// A resumed run keeps its SLE (the CLI's check).
fn check_resumed_sle(out: &Path, sle: f32) -> PyResult<()> {
    let path = out.join("config.toml");
    let shown = path.display().to_string();
    let text = tsd_sim::fsio::read_regular_to_string(&path).map_err(|e| {
        io_error(
            &e,
            &shown,
            format!("resume: reading {shown} to check the run's sle_size: {e}"),
        )
    })?;
    match run_folder::run_sle_size(&text) {
        Some(l) if l as f32 == sle => Ok(()),
        Some(l) => Err(ConfigError::new_err(format!(
            "resume: the run in {} was trained with sle_size {l}, not {sle}",
            out.display()
        ))),
        None => Err(ConfigError::new_err(format!(
            "resume: {shown} has no sle_size_m to check sle_size {sle} against"
        ))),
    }
}

fn write_file(path: &Path, bytes: &[u8]) -> PyResult<()> {
    tsd_sim::fsio::write_atomic(path, bytes).map_err(|e| {
        let shown = path.display().to_string();
        io_error(&e, &shown, format!("writing {shown}: {e}"))
    })
}

/// The hooks: metrics lines, the user's callback and the signal check, with the GIL taken back.
struct PyHooks {
    metrics: Option<File>,
    callback: Option<Py<PyAny>>,
    stop: Arc<AtomicBool>,
    /// The first exception of the callback other than `KeyboardInterrupt`.
    error: Option<PyErr>,
}

impl PyHooks {
    /// One event: the metrics line (`type` = `episode` or `eval`), then the signal check and
    /// the callback (none once stopping).
    fn event(&mut self, line: serde_json::Value, flush: bool) {
        if let Some(f) = &mut self.metrics {
            let _ = writeln!(f, "{line}");
            if flush {
                let _ = f.flush();
            }
        }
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

impl TrainHooks for PyHooks {
    fn on_episode(&mut self, p: &Progress) {
        let mut line = serde_json::to_value(p).unwrap_or_default();
        line["type"] = "episode".into();
        self.event(line, false);
    }

    fn on_eval(&mut self, r: &EvalRecord) {
        let mut line = serde_json::to_value(r).unwrap_or_default();
        line["type"] = "eval".into();
        self.event(line, true);
    }
}

/// Train a DQN in the standard learning environment, as `tsd train`; returns
/// `(Policy, report dict)`. See `tsd.train` (python/tsd/training.py) for the arguments.
#[pyfunction]
#[pyo3(
    signature = (sle_size, preset = "fast", config = None, seed = None, total_timesteps = None, max_episodes = None, out = None, resume = false, init_model = None, sle_regime = None, callback = None),
    text_signature = "(sle_size, preset='fast', config=None, seed=None, total_timesteps=None, max_episodes=None, out=None, resume=False, init_model=None, sle_regime=None, callback=None)"
)]
#[allow(clippy::too_many_arguments)] // keyword arguments of a Python function
pub fn train<'py>(
    py: Python<'py>,
    sle_size: f64,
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
) -> PyResult<(PyPolicy, Bound<'py, PyAny>)> {
    if !sle_size.is_finite() || sle_size < 3.0 {
        return Err(config_err(
            "sle_size",
            sle_size,
            "the SLE side must be a finite number of at least 3 m",
        ));
    }
    if let Some(cb) = &callback {
        if !cb.bind(py).is_callable() {
            return Err(config_err("callback", "…", "must be callable"));
        }
    }
    if resume && init_model.is_some() {
        return Err(config_err(
            "init_model",
            "…",
            "resume=True continues a run from its checkpoint: drop init_model",
        ));
    }
    let sle = sle_size as f32;
    let cfg = resolve_config(
        py,
        preset,
        config.as_ref(),
        seed,
        total_timesteps,
        max_episodes,
    )?;
    let env_cfg = EnvConfig {
        sle_regime: match &sle_regime {
            Some(s) => parse_regime(s)?,
            None if preset == "buildings" => SleRegime::Buildings,
            None => SleRegime::Empty,
        },
        ..EnvConfig::default()
    };
    // Fail early on a bad environment before any folder is touched.
    PushEnv::sle(sle, env_cfg.clone()).map_err(sim_err)?;
    let init = match init_model {
        Some(arg) => {
            let (model, _) = load_policy(py, arg)?;
            model
                .check_compatible(env_cfg.obs_dim(), &env_cfg.obs_layout(), &env_cfg.actions)
                .map_err(dqn_err)?;
            Some(model)
        }
        None => None,
    };
    if resume && out.is_none() {
        return Err(config_err(
            "resume",
            "True",
            "needs out=, the run folder to continue",
        ));
    }
    let ckpt = out.as_ref().map(|o| o.join(run_folder::CHECKPOINT_FILE));
    if let Some(out) = &out {
        let shown = out.display().to_string();
        if resume {
            let ckpt = ckpt.as_ref().expect("out is set");
            if !ckpt.exists() {
                let c = ckpt.display().to_string();
                return Err(not_found(&c, format!("resume: no checkpoint at {c}")));
            }
            check_resumed_sle(out, sle)?;
        } else {
            let problem = match run_folder::check_fresh(out) {
                Ok(()) => None,
                Err(FolderInUse::Checkpoint) => Some(format!("{shown} already holds a run (checkpoint.safetensors): pass resume=True to continue it or choose another out")),
                Err(FolderInUse::Stale(f)) => Some(format!("{shown} holds {f} of an earlier run but no checkpoint to resume: remove the folder or choose another out")),
            };
            if let Some(problem) = problem {
                return Err(PyFileExistsError::new_err((17, problem, shown.clone())));
            }
        }
    }
    let make_env = {
        let env_cfg = env_cfg.clone();
        move |_i: usize| PushEnv::sle(sle, env_cfg.clone())
    };
    let mut trainer = py.detach(|| -> PyResult<Trainer<PushEnv>> {
        if resume {
            let ckpt = ckpt.as_ref().expect("resume needs out");
            Trainer::resume(make_env, ckpt, Some(&cfg)).map_err(dqn_err)
        } else {
            let mut t = Trainer::new(make_env, &cfg).map_err(dqn_err)?;
            if let Some(init) = &init {
                t.init_weights(&init.network).map_err(dqn_err)?;
            }
            Ok(t)
        }
    })?;
    let init_path = init
        .as_ref()
        .and_then(|m| m.path.as_ref().map(|p| p.display().to_string()));
    let mut metrics = None;
    if let Some(out) = &out {
        // Made only now that the trainer is built: a refused configuration or initial model
        // leaves no folder behind.
        let shown = out.display().to_string();
        std::fs::create_dir_all(out)
            .map_err(|e| io_error(&e, &shown, format!("creating run folder {shown}: {e}")))?;
        let text =
            run_folder::resolved_config_toml(sle, init_path, &cfg, &env_cfg).map_err(dqn_err)?;
        write_file(&out.join("config.toml"), text.as_bytes())?;
        let path = out.join("metrics.jsonl");
        let shown = path.display().to_string();
        metrics = Some(
            OpenOptions::new()
                .create(true)
                .append(true)
                .open(&path)
                .map_err(|e| io_error(&e, &shown, format!("opening {shown}: {e}")))?,
        );
        trainer.set_checkpoint_path(ckpt.clone().expect("out is set"));
    }
    let stop = Arc::new(AtomicBool::new(false));
    trainer.set_stop_flag(stop.clone());
    let mut hooks = PyHooks {
        metrics,
        callback,
        stop,
        error: None,
    };
    let report = py.detach(|| trainer.run(&mut hooks)).map_err(dqn_err)?;
    let line = run_folder::timings_line(&report);
    hooks.event(line, true);
    let meta = run_folder::model_meta(sle, &cfg, &env_cfg, &report).map_err(dqn_err)?;
    let mut model = Model::new(report.network.clone(), meta).map_err(dqn_err)?;
    let model_path = out.as_ref().map(|o| o.join("model.safetensors"));
    let mut summary = run_folder::summary(&report, model_path.as_deref());
    if let (Some(out), Some(mp)) = (&out, &model_path) {
        model.save(mp).map_err(dqn_err)?;
        let text = serde_json::to_string_pretty(&summary)
            .map_err(|e| ConfigError::new_err(format!("serialising the summary: {e}")))?;
        write_file(&out.join("summary.json"), text.as_bytes())?;
    }
    if let Some(e) = hooks.error.take() {
        return Err(e);
    }
    summary["evals"] = serde_json::to_value(&report.evals).unwrap_or_default();
    summary["config"] = serde_json::to_value(&cfg).unwrap_or_default();
    summary["run_dir"] = serde_json::to_value(&out).unwrap_or_default();
    let policy = PyPolicy::from_model(model)?;
    let dict = py
        .import("json")?
        .call_method1("loads", (summary.to_string(),))?;
    Ok((policy, dict))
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
    let cfg = resolve_config(
        py,
        preset,
        config.as_ref(),
        seed,
        total_timesteps,
        max_episodes,
    )?;
    let text = serde_json::to_string(&cfg)
        .map_err(|e| ConfigError::new_err(format!("serialising the configuration: {e}")))?;
    py.import("json")?.call_method1("loads", (text,))
}
