//! `tsd eval --mcap FILE`: the evaluation's first trial replayed from its seed and written as
//! MCAP (tsd_sim::mcap_out: Foxglove's schemas, JSON messages, sim time), with a check that
//! the replay ended as the evaluated trial did. The replay runs after the evaluation, on its
//! own env, so the evaluation's trials are the same with or without `--mcap`.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Args;
use tsd_decomp::Plan;
use tsd_dqn::{GreedyPolicy, Model};
use tsd_sim::cell::EvalCell;
use tsd_sim::mcap_out::{record_first_trial, McapRecord, PlannedMap};
use tsd_sim::{EnvConfig, EvalConfig, EvalReport};

/// The `--mcap` flag of `tsd eval`.
#[derive(Args, Clone, Debug)]
pub struct McapArgs {
    /// Write the FIRST trial (trial 0, seeded --seed) as an MCAP file for Foxglove: the map,
    /// the plan and its sub-goals, the lidar, the robot and box poses at every control step
    /// (log times = sim time); the trial is replayed from its seed and checked against the
    /// evaluation. Needs --map.
    #[arg(long, requires = "map")]
    pub mcap: Option<PathBuf>,
}

/// The line `tsd eval` prints for `rec`.
pub fn line(rec: &McapRecord) -> String {
    let s = &rec.summary;
    format!(
        "mcap: {} ({} messages on {} topics, {:.1} s of sim time, {:.1} MB); trial 0 (seed {}) replayed: {} in {} steps, {}",
        rec.path.display(),
        s.messages(),
        s.topics.len(),
        s.duration_s,
        s.bytes as f64 / 1e6,
        rec.seed,
        if rec.success { "success" } else { "failure" },
        rec.steps,
        if rec.matches {
            "the same outcome as in the evaluation"
        } else {
            "NOT the outcome of the evaluation (the replay is not deterministic)"
        }
    )
}

/// An error when the replay did not match (after the line has been shown).
pub fn ensure_matches(rec: &McapRecord) -> Result<()> {
    if !rec.matches {
        bail!(
            "the replay of trial 0 (seed {}) written to {} did not end as the evaluated trial did",
            rec.seed,
            rec.path.display()
        );
    }
    Ok(())
}

/// Replay trial 0 of a map evaluation (`report`, run by [`EvalCell::evaluate`] with `cfg`) and
/// write it as MCAP; `None` without `--mcap`.
pub fn map_mcap(
    args: &McapArgs,
    cell: &EvalCell<'_>,
    plan: &Plan,
    model: &Model,
    env_cfg: &EnvConfig,
    cfg: &EvalConfig,
    report: &EvalReport,
) -> Result<Option<McapRecord>> {
    let Some(path) = &args.mcap else {
        return Ok(None);
    };
    let evaluated = report
        .trial_results
        .first()
        .context("--mcap: the evaluation has no trial 0")?;
    let cfg = EvalConfig {
        runner: cell.runner.clone(),
        ..cfg.clone()
    };
    let task = PlannedMap {
        map: cell.map,
        plan,
        decomp: &cell.decomp_config(),
        dmax: cell.dmax,
    };
    let mut policy = GreedyPolicy::new(model.network.clone());
    let rec = record_first_trial(path, &task, env_cfg, &mut policy, &cfg, evaluated)
        .with_context(|| format!("--mcap {}", path.display()))?;
    Ok(Some(rec))
}
