//! A model's evaluation in its standard learning environment (the paper's Table 3 protocol on
//! fresh episodes): `tsd eval` without `--map` and Python's `tsd.evaluate_sle` both run
//! [`evaluate_sle`], so the two front ends report the same episodes with the same fields.
//!
//! Episode `j` is reset with seed [`SLE_SEED_BASE`] + `seed` + `j`, above the seeds a training
//! run evaluates and tests on. Without a runner the plain greedy policy drives (the paper's
//! protocol); with one, each episode goes through its step rules
//! ([`tsd_sim::evaluate_sle_runner`]: the safety mask and the recovery bursts of the buildings
//! runner), the same episodes.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Serialize;
use tsd_sim::cell::{CellSettings, RunLabels};
use tsd_sim::gif_out::{write_sle_recording_gif, write_sle_runner_gif, GifNote};
use tsd_sim::render::GifOptions;
use tsd_sim::replay::{SleOutcome, SleWatch};
use tsd_sim::{FailureCause, PushEnv, RunnerConfig};

use crate::error::{DqnError, Result};
use crate::greedy_eval::evaluate_greedy;
use crate::model::{GreedyPolicy, Model};

/// The first seed of the SLE evaluation's episodes (plus the caller's `seed`): above the
/// training run's evaluation and test seeds, so that the episodes are fresh ones.
pub const SLE_SEED_BASE: u64 = 2_000_000_000;

/// The default number of episodes of an SLE evaluation.
pub const DEFAULT_SLE_TRIALS: usize = 100;

/// What to evaluate: the model, the cell's settings (its SLE side, environment, object,
/// robot, sensing; [`CellSettings`]), the episodes and how they are driven.
pub struct SleEvalRequest<'a> {
    /// The model.
    pub model: &'a Model,
    /// The settings (`settings.env` is the environment the episodes run in).
    pub settings: &'a CellSettings,
    /// Episodes (at least 1).
    pub trials: usize,
    /// Added to [`SLE_SEED_BASE`] for the first episode's seed.
    pub seed: u64,
    /// `None`: the plain greedy policy (the paper's Table 3); `Some((name, config))`: each
    /// episode through that runner's step rules, `name` as reported.
    pub runner: Option<(String, RunnerConfig)>,
    /// An episode to replay and write as an animated GIF, checked against the evaluation
    /// (the report's `gif` entry).
    pub gif: Option<SleGif<'a>>,
}

/// The GIF an SLE evaluation writes: episode `trial` (below the trials) replayed, drawn with
/// `options` into `path`.
pub struct SleGif<'a> {
    /// The file.
    pub path: &'a Path,
    /// The episode, 0-based.
    pub trial: usize,
    /// Frame interval and size.
    pub options: GifOptions,
}

/// One failed episode of a runner's SLE evaluation.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FailedEpisode {
    /// Its index, 0-based.
    pub episode: u64,
    /// Its seed.
    pub seed: u64,
    /// Why it failed.
    pub failure: Option<FailureCause>,
    /// Steps taken.
    pub steps: u64,
    /// Recovery bursts taken.
    pub bursts: u32,
}

/// The report of an SLE evaluation: the fields of `tsd eval --json` without `--map`, and of
/// the dict `tsd.evaluate_sle` returns. The runner's fields are present with a runner only;
/// `mean_return` without one only.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SleEvalReport {
    /// SLE side L, m.
    pub sle_size: f32,
    /// What the resets drew (`empty` or `buildings`).
    pub sle_regime: String,
    /// What ran: the model, the object, robot and sensing conditions, the substeps.
    #[serde(flatten)]
    pub labels: RunLabels,
    /// The first episode's seed.
    pub seed_base: u64,
    /// The model's training episodes (its metadata).
    pub training_episodes: u64,
    /// The model's training env steps (its metadata).
    pub training_env_steps: u64,
    /// Wall time of the evaluation, s.
    pub wall_time_s: f64,
    /// Episodes run.
    pub trials: u64,
    /// Episodes whose box reached the goal.
    pub successes: u64,
    /// `successes / trials`.
    pub success_rate: f64,
    /// Mean steps per episode.
    pub mean_steps: f64,
    /// Mean undiscounted return (the greedy evaluation only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mean_return: Option<f64>,
    /// The runner's name.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub runner: Option<String>,
    /// The runner's settings.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub runner_config: Option<RunnerConfig>,
    /// Failed episodes by cause (`collision`, `budget`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub failures: Option<BTreeMap<String, usize>>,
    /// Episodes in which the safety mask masked at least one action.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub masked_episodes: Option<usize>,
    /// Recovery bursts taken, in all.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bursts: Option<u64>,
    /// The failed episodes (to replay one: `tsd eval --gif --gif-trial EPISODE`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub failed_episodes: Option<Vec<FailedEpisode>>,
    /// The GIF written ([`SleEvalRequest::gif`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gif: Option<GifNote>,
}

/// The seed of the first SLE episode: [`SLE_SEED_BASE`] + `seed`, refused when episode
/// `trials - 1` would overflow, or with no trials.
pub fn sle_seed_base(seed: u64, trials: usize) -> Result<u64> {
    if trials == 0 {
        return Err(DqnError::config("trials", trials, "must be at least 1"));
    }
    SLE_SEED_BASE
        .checked_add(seed)
        .filter(|b| b.checked_add(trials as u64 - 1).is_some())
        .ok_or_else(|| {
            DqnError::config(
                "seed",
                seed,
                format!(
                    "SLE episode j is seeded {SLE_SEED_BASE} + seed + j, so with {trials} trials the seed must be at most {}",
                    u64::MAX - SLE_SEED_BASE - (trials as u64 - 1)
                ),
            )
        })
}

/// Evaluate `req.model` in its SLE as `req` says (the module's doc), and write the GIF asked
/// for.
///
/// Errors: no trials, a seed that overflows, a GIF episode not below the trials, an
/// environment without a step limit (`max_steps = 0`), a bad SLE side or configuration, a bad
/// runner configuration, a GIF that cannot be written.
pub fn evaluate_sle(req: &SleEvalRequest<'_>) -> Result<SleEvalReport> {
    let settings = req.settings;
    let env_cfg = &settings.env;
    let seed_base = sle_seed_base(req.seed, req.trials)?;
    if let Some(g) = req.gif.as_ref().filter(|g| g.trial >= req.trials) {
        return Err(DqnError::config(
            "gif_trial",
            g.trial,
            format!("must be below the number of trials, {}", req.trials),
        ));
    }
    let watch = req.gif.as_ref().map(|g| seed_base + g.trial as u64);
    if env_cfg.max_steps == 0 {
        return Err(DqnError::config(
            "max_steps",
            0,
            format!(
                "model {}: its env_config has no step limit, which an SLE evaluation needs",
                req.model
                    .path
                    .as_deref()
                    .map(|p| p.display().to_string())
                    .unwrap_or_default()
            ),
        ));
    }
    let model = req.model;
    let mut report = SleEvalReport {
        sle_size: settings.sle,
        sle_regime: env_cfg.sle_regime.name().to_string(),
        labels: RunLabels::new(
            settings,
            model.path.as_ref().map(|p| p.display().to_string()),
        ),
        seed_base,
        training_episodes: model.meta.episodes,
        training_env_steps: model.meta.env_steps,
        wall_time_s: 0.0,
        trials: 0,
        successes: 0,
        success_rate: 0.0,
        mean_steps: 0.0,
        mean_return: None,
        runner: None,
        runner_config: None,
        failures: None,
        masked_episodes: None,
        bursts: None,
        failed_episodes: None,
        gif: None,
    };
    let t0 = std::time::Instant::now();
    let mut watched = None;
    let mut watched_trial = None;
    let net = &model.network;
    match &req.runner {
        None => {
            let n = req.trials.clamp(1, 16);
            let mut envs = (0..n)
                .map(|_| {
                    PushEnv::sle(settings.sle, env_cfg.clone())
                        .map(|e| SleWatch::new(e, watch, false))
                })
                .collect::<std::result::Result<Vec<_>, _>>()?;
            let r = evaluate_greedy(
                &model.network,
                &mut envs,
                req.trials as u64,
                seed_base,
                env_cfg.max_steps as u64,
                true,
            )?;
            watched = envs.iter().find_map(SleWatch::outcome);
            report.trials = r.episodes;
            report.successes = r.successes;
            report.success_rate = r.success_rate;
            report.mean_steps = r.mean_length;
            report.mean_return = Some(r.mean_return);
        }
        Some((name, runner)) => {
            let r = tsd_sim::evaluate_sle_runner(
                settings.sle,
                env_cfg,
                || GreedyPolicy::new(net.clone()),
                req.trials,
                seed_base,
                runner,
            )?;
            report.trials = r.episodes as u64;
            report.successes = r.successes as u64;
            report.success_rate = r.success_rate;
            report.mean_steps = r.mean_steps;
            report.runner = Some(name.clone());
            report.runner_config = Some(runner.clone());
            report.masked_episodes = Some(r.masked_episodes);
            report.bursts = Some(r.bursts);
            report.failed_episodes = Some(
                r.trial_results
                    .iter()
                    .filter(|t| !t.success)
                    .map(|t| FailedEpisode {
                        episode: t.seed - seed_base,
                        seed: t.seed,
                        failure: t.failure,
                        steps: t.steps,
                        bursts: t.bursts,
                    })
                    .collect(),
            );
            report.failures = Some(r.failures);
            watched_trial = watch.and_then(|s| r.trial_results.into_iter().find(|t| t.seed == s));
        }
    }
    report.wall_time_s = t0.elapsed().as_secs_f64();
    if let Some(g) = &req.gif {
        let mut policy = GreedyPolicy::new(net.clone());
        let note = match (&req.runner, watched_trial) {
            (Some((_, runner)), Some(row)) => write_sle_runner_gif(
                g.path,
                settings.sle,
                env_cfg,
                &mut policy,
                runner,
                g.trial,
                &row,
                &g.options,
            )
            .map_err(DqnError::from)?,
            (None, _) => greedy_gif(model, settings, g, seed_base, watched)?,
            (Some(_), None) => {
                return Err(DqnError::config(
                    "gif_trial",
                    g.trial,
                    "the evaluation did not run the episode",
                ))
            }
        };
        report.gif = Some(note);
    }
    Ok(report)
}

/// Run episode `g.trial` of a greedy SLE evaluation again on its own, recording it, and write
/// its GIF; `evaluated` is how it ended in the evaluation.
fn greedy_gif(
    model: &Model,
    settings: &CellSettings,
    g: &SleGif<'_>,
    seed_base: u64,
    evaluated: Option<SleOutcome>,
) -> Result<GifNote> {
    let missing = |what: &str| DqnError::config("gif_trial", g.trial, what.to_string());
    let evaluated = evaluated.ok_or_else(|| missing("the evaluation did not run the episode"))?;
    let env_cfg = &settings.env;
    let seed = seed_base + g.trial as u64;
    let env = PushEnv::sle(settings.sle, env_cfg.clone())?;
    let mut watch = vec![SleWatch::new(env, Some(seed), true)];
    evaluate_greedy(
        &model.network,
        &mut watch,
        1,
        seed,
        env_cfg.max_steps as u64,
        false,
    )?;
    let watch = watch
        .pop()
        .ok_or_else(|| missing("the replayed episode's environment did not come back"))?;
    let replayed = watch
        .outcome()
        .ok_or_else(|| missing("the replay did not run the episode"))?;
    let rec = watch
        .into_recording()
        .ok_or_else(|| missing("the replay recorded nothing"))?;
    Ok(write_sle_recording_gif(
        g.path, &rec, g.trial, seed, replayed, evaluated, &g.options,
    )?)
}
