//! `tsd.evaluate_sle`: a model's evaluation in its standard learning environment, the same
//! function (`tsd_dqn::evaluate_sle`) and the same fields as `tsd eval` without `--map`.

use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::PyDict;
use tsd_dqn::sle_eval::DEFAULT_SLE_TRIALS;
use tsd_dqn::{evaluate_sle as run_sle_eval, SleEvalRequest, SleGif};
use tsd_sim::cell::CellArgs;
use tsd_sim::render::GifOptions;
use tsd_sim::{RunnerConfig, SleRegime};

use crate::errors::{config_err, sim_err, ConfigError};
use crate::policy::{check_gif_args, dqn_err, load_policy, warn_pair, ModelArg};

/// The runner of an SLE evaluation: `None` without `runner` and `runner_config` (the plain
/// greedy policy); else the cell's runner `base` (the one named, `buildings` when only
/// `runner_config` is given) with the dict's fields over it, by name (an unknown field or a
/// bad value is a `ConfigError`).
fn sle_runner(
    runner: Option<&str>,
    runner_config: Option<&Bound<'_, PyDict>>,
    base: &RunnerConfig,
) -> PyResult<Option<(String, RunnerConfig)>> {
    if runner.is_none() && runner_config.is_none() {
        return Ok(None);
    }
    let name = runner.unwrap_or("buildings");
    let base = base.clone();
    let Some(dict) = runner_config else {
        return Ok(Some((name.to_string(), base)));
    };
    let serde_json::Value::Object(over) = crate::train::table_of(dict, None)? else {
        return Err(ConfigError::new_err(
            "invalid runner_config: expected a dict",
        ));
    };
    let Ok(serde_json::Value::Object(base)) = serde_json::to_value(&base) else {
        return Err(ConfigError::new_err(
            "cannot serialise the runner's settings",
        ));
    };
    // One field at a time over the runner, so that the error names the field it is about.
    let with = |fields: &[(&String, &serde_json::Value)]| {
        let mut table = base.clone();
        table.extend(fields.iter().map(|(k, v)| ((*k).clone(), (*v).clone())));
        serde_json::from_value::<RunnerConfig>(serde_json::Value::Object(table))
    };
    for (k, v) in &over {
        with(&[(k, v)]).map_err(|e| {
            ConfigError::new_err(format!("invalid runner_config field `{k}` = {v}: {e}"))
        })?;
    }
    let all: Vec<_> = over.iter().collect();
    let cfg =
        with(&all).map_err(|e| ConfigError::new_err(format!("invalid runner_config: {e}")))?;
    Ok(Some((name.to_string(), cfg)))
}

// The signature's literal default (so that `help()` and stubtest read it) is the CLI's.
const _: () = assert!(DEFAULT_SLE_TRIALS == 100);

/// Evaluate a model in its SLE (the paper's Table 3 protocol, `tsd eval` without `--map`):
/// `trials` fresh episodes, episode `j` reset with seed `2_000_000_000 + seed + j` (above the
/// seeds a training run evaluates and tests on), in the SLE of side `sle_size` (default: the
/// model's own) with the regime `sle_regime` (`empty` or `buildings`; default: the model's).
/// Without `runner` and `runner_config` the plain greedy policy drives; with `runner`
/// (`buildings` or `paper`) and/or `runner_config` (a dict of `RunnerConfig` fields over it,
/// over `buildings` when `runner` is not given) each episode goes through the runner's step
/// rules (the safety mask and the recovery bursts; `tsd eval --runner`). `model`, `models`,
/// `object`, `robot`, `perturb` and `substeps` are `tsd.evaluate`'s. With `gif`, episode
/// `gif_trial` is replayed (through the runner, if any) and written there as an animated GIF
/// (a frame every `gif_every` steps; `tsd eval --gif`), the report's `gif` entry saying
/// whether the replay ended as the evaluated episode. Returns the report as a dict with the
/// fields of `tsd eval --json`.
#[pyfunction]
#[pyo3(
    signature = (model = None, sle_size = None, trials = 100, seed = 0, runner = None, runner_config = None, models = None, sle_regime = None, object = None, robot = None, perturb = None, substeps = None, gif = None, gif_trial = 0, gif_every = None)
)]
#[allow(clippy::too_many_arguments)] // keyword arguments of a Python function
pub fn evaluate_sle<'py>(
    py: Python<'py>,
    model: Option<ModelArg>,
    sle_size: Option<f64>,
    trials: usize,
    seed: u64,
    runner: Option<String>,
    runner_config: Option<Bound<'py, PyDict>>,
    models: Option<String>,
    sle_regime: Option<String>,
    object: Option<String>,
    robot: Option<String>,
    perturb: Option<String>,
    substeps: Option<usize>,
    gif: Option<PathBuf>,
    gif_trial: usize,
    gif_every: Option<u32>,
) -> PyResult<Bound<'py, PyAny>> {
    if trials == 0 {
        return Err(config_err("trials", trials, "must be at least 1"));
    }
    check_gif_args(gif.as_deref(), gif_trial, gif_every, trials)?;
    if let (Some(_), Some(m)) = (&model, &models) {
        return Err(config_err(
            "models",
            m,
            "picks a shipped model when model is not given: drop one of the two",
        ));
    }
    let regime = match &sle_regime {
        Some(s) => Some(
            s.parse::<SleRegime>()
                .map_err(|e| config_err("sle_regime", format!("{s:?}"), &e))?,
        ),
        None => None,
    };
    let cell_args = CellArgs {
        sle_size: match sle_size {
            Some(s) => Some(crate::plan::sle_side_arg("sle_size", s)? as f32),
            None => None,
        },
        max_subgoal_distance: None,
        no_tsd: false,
        paper: false,
        models,
        runner: runner.clone(),
        object,
        robot,
        perturb,
        substeps,
    };
    let model = match model {
        Some(m) => m,
        None => ModelArg::Path(PathBuf::from(cell_args.default_model().map_err(sim_err)?)),
    };
    let (model, mut model_env) = load_policy(py, model)?;
    if let Some(r) = regime {
        model_env.sle_regime = r;
    }
    let settings = cell_args
        .settings(model.meta.sle_size_m, &model_env)
        .map_err(sim_err)?;
    let runner = sle_runner(runner.as_deref(), runner_config.as_ref(), &settings.runner)?;
    let req = SleEvalRequest {
        model: &model,
        settings: &settings,
        trials,
        seed,
        runner,
        gif: gif.as_deref().map(|path| SleGif {
            path,
            trial: gif_trial,
            options: GifOptions {
                every: gif_every,
                ..GifOptions::default()
            },
        }),
    };
    let report = py.detach(|| run_sle_eval(&req)).map_err(dqn_err)?;
    warn_pair(py, settings.pair_warning.as_deref())?;
    // Through a `Value`, as `tsd eval --json` (an f32 reads as the f64 it widens to there).
    let text = serde_json::to_value(&report)
        .map_err(|e| ConfigError::new_err(format!("cannot serialise the report: {e}")))?
        .to_string();
    py.import("json")?.call_method1("loads", (text,))
}
