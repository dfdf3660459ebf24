//! The run folder of a training run, shared by `tsd train` and Python's `tsd.train` (one path
//! for both front ends): its files, how a configuration is layered (preset, then a table of
//! settings, then single overrides), the resolved `config.toml`, the model's metadata, the
//! summary and the timings line.
//!
//! ```text
//! <out>/config.toml          the resolved configuration (SLE side, init model, DQN, env)
//! <out>/metrics.jsonl        one JSON line per episode, evaluation, and the run's timings
//! <out>/checkpoint.safetensors
//! <out>/model.safetensors
//! <out>/summary.json
//! ```

use std::path::Path;

use serde_json::Value;
use tsd_sim::EnvConfig;

use crate::{DqnConfig, DqnError, ModelMeta, Result, TrainReport};

/// The files of a run folder besides its checkpoint.
pub const RUN_FILES: [&str; 4] = [
    "metrics.jsonl",
    "config.toml",
    "model.safetensors",
    "summary.json",
];

/// The checkpoint's file name in a run folder.
pub const CHECKPOINT_FILE: &str = "checkpoint.safetensors";

/// Why a folder cannot take a fresh run.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum FolderInUse {
    /// It holds a checkpoint: the run can be resumed.
    Checkpoint,
    /// It holds `file` of an earlier run but no checkpoint (nothing to resume).
    Stale(&'static str),
}

/// Whether `out` can take a fresh run: no checkpoint, and none of [`RUN_FILES`] (appending a
/// new run's metrics to an old run's would mix two learning curves in one file).
pub fn check_fresh(out: &Path) -> std::result::Result<(), FolderInUse> {
    if out.join(CHECKPOINT_FILE).exists() {
        return Err(FolderInUse::Checkpoint);
    }
    match RUN_FILES.iter().find(|f| out.join(f).exists()) {
        Some(f) => Err(FolderInUse::Stale(f)),
        None => Ok(()),
    }
}

/// `over` into `base`, table by table (a settings file over a preset).
pub fn merge(base: &mut Value, over: Value) {
    match (base, over) {
        (Value::Object(b), Value::Object(o)) => {
            for (k, v) in o {
                match b.get_mut(&k) {
                    Some(slot) => merge(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
}

/// TOML has no null: leave unset options out.
pub fn strip_nulls(v: &mut Value) {
    match v {
        Value::Object(m) => {
            m.retain(|_, x| !x.is_null());
            m.values_mut().for_each(strip_nulls);
        }
        Value::Array(a) => a.iter_mut().for_each(strip_nulls),
        _ => {}
    }
}

/// `preset`'s configuration with the table `over` (JSON of the TOML/dict settings) laid over it
/// field by field ([`DqnConfig::overlay`]: an error names its field); `origin` names where
/// `over` came from. Not yet validated (the caller applies its single overrides, then
/// [`DqnConfig::validate`]).
pub fn layered_config(preset: &str, over: Option<(Value, &str)>) -> Result<DqnConfig> {
    let cfg = DqnConfig::preset(preset)?;
    let Some((over, origin)) = over else {
        return Ok(cfg);
    };
    if !over.is_object() {
        return Err(DqnError::config(
            "config",
            origin,
            "expected a table of DQN settings",
        ));
    }
    // A `preset` key names the base, it does not choose it: a file saying another preset than
    // the one it is layered over would silently train with the other preset's values.
    if let Some(named) = over.get("preset") {
        if named.as_str() != Some(cfg.preset.as_str()) {
            return Err(DqnError::config(
                "preset",
                named,
                format!(
                    "{origin} is layered over the preset {:?}, so its values would be trained \
                     under another name: choose the preset with --preset (Python: preset=) or \
                     remove the key",
                    cfg.preset
                ),
            ));
        }
    }
    cfg.overlay(&over, origin)
}

/// The text of `config.toml`: the SLE side, the init model, the DQN and env configurations.
pub fn resolved_config_toml(
    sle: f32,
    init_model: Option<String>,
    cfg: &DqnConfig,
    env_cfg: &EnvConfig,
) -> Result<String> {
    let mut resolved = serde_json::json!({
        "sle_size_m": sle,
        "init_model": init_model,
        "dqn": cfg,
        "env": env_cfg,
    });
    strip_nulls(&mut resolved);
    toml::to_string(&resolved)
        .map_err(|e| DqnError::config("config.toml", "the resolved config", e.to_string()))
}

/// The SLE side a run folder's `config.toml` names (`None` when the file has none).
pub fn run_sle_size(config_toml: &str) -> Option<f64> {
    toml::from_str::<toml::Value>(config_toml)
        .ok()
        .and_then(|v| v.get("sle_size_m").and_then(toml::Value::as_float))
}

/// The metadata of the model a run produced.
pub fn model_meta(
    sle: f32,
    cfg: &DqnConfig,
    env_cfg: &EnvConfig,
    report: &TrainReport,
) -> Result<ModelMeta> {
    Ok(ModelMeta {
        obs_layout: env_cfg.obs_layout(),
        obs_dim: env_cfg.obs_dim(),
        actions: env_cfg.actions.clone(),
        sle_size_m: sle,
        preset: cfg.preset.clone(),
        config: cfg.clone(),
        seed: cfg.seed,
        episodes: report.episodes,
        env_steps: report.env_steps,
        eval_success_rate: report.final_eval.as_ref().map(|e| e.success_rate),
        test_success_rate: report.test.as_ref().map(|e| e.success_rate),
        version: env!("CARGO_PKG_VERSION").to_string(),
        env_config: Some(
            serde_json::to_value(env_cfg)
                .map_err(|e| DqnError::config("env", "the env config", e.to_string()))?,
        ),
        sizes: Vec::new(),
        soup_of: Vec::new(),
        interpolation_of: None,
    })
}

/// `summary.json`: the stop reason, counters, wall time, final evaluation and test, timings
/// and the model's path.
pub fn summary(report: &TrainReport, model_path: Option<&Path>) -> Value {
    serde_json::json!({
        "stop_reason": report.stop_reason,
        "episodes": report.episodes,
        "env_steps": report.env_steps,
        "gradient_steps": report.gradient_steps,
        "wall_s": report.wall_s,
        "final_eval": report.final_eval,
        "test": report.test,
        "timings": report.timings,
        "model": model_path,
    })
}

/// The last line of `metrics.jsonl`: where the run's wall time went, with its counters.
pub fn timings_line(report: &TrainReport) -> Value {
    let mut line = serde_json::to_value(&report.timings).unwrap_or_default();
    line["type"] = "timings".into();
    line["episodes"] = report.episodes.into();
    line["env_steps"] = report.env_steps.into();
    line["gradient_steps"] = report.gradient_steps.into();
    line
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_naming_another_preset_is_refused() {
        let over = serde_json::json!({ "preset": "paper", "exploration_fraction": 0.025 });
        let err = layered_config("fast", Some((over, "eps.toml"))).unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("eps.toml") && msg.contains("paper") && msg.contains("--preset"),
            "{msg}"
        );
        let same = serde_json::json!({ "preset": "paper", "exploration_fraction": 0.025 });
        let cfg = layered_config("paper", Some((same, "eps.toml"))).unwrap();
        assert_eq!(cfg.preset, "paper");
        assert_eq!(cfg.exploration_fraction, 0.025);
        assert_eq!(
            cfg.batch_size,
            DqnConfig::preset("paper").unwrap().batch_size
        );
    }

    #[test]
    fn a_table_overrides_the_preset_field_by_field() {
        let over = serde_json::json!({"learning_rate": 0.002, "hidden": [8, 8]});
        let cfg = layered_config("fast", Some((over, "test"))).unwrap();
        assert_eq!(cfg.learning_rate, 0.002);
        assert_eq!(cfg.hidden, vec![8, 8]);
        assert_eq!(
            cfg.batch_size,
            DqnConfig::fast().batch_size,
            "the rest stays"
        );
        let err = layered_config(
            "fast",
            Some((serde_json::json!({"batch_size": "x"}), "f.toml")),
        )
        .unwrap_err()
        .to_string();
        assert!(
            err.contains("`batch_size` = \"x\"") && err.contains("a non-negative integer"),
            "{err}"
        );
        assert!(layered_config("fast", Some((serde_json::json!(3), "s"))).is_err());
    }

    #[test]
    fn a_folder_with_stale_files_is_not_fresh() {
        let dir = tempfile::tempdir().unwrap();
        assert_eq!(check_fresh(dir.path()), Ok(()));
        std::fs::write(dir.path().join("metrics.jsonl"), "").unwrap();
        assert_eq!(
            check_fresh(dir.path()),
            Err(FolderInUse::Stale("metrics.jsonl"))
        );
        std::fs::write(dir.path().join(CHECKPOINT_FILE), "").unwrap();
        assert_eq!(check_fresh(dir.path()), Err(FolderInUse::Checkpoint));
    }

    #[test]
    fn the_resolved_config_names_its_sle_and_drops_nulls() {
        let text =
            resolved_config_toml(6.0, None, &DqnConfig::paper(), &EnvConfig::default()).unwrap();
        assert_eq!(run_sle_size(&text), Some(6.0));
        assert!(
            !text.contains("init_model"),
            "an absent init model is left out"
        );
    }
}
