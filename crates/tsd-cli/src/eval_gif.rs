//! `tsd eval --gif`: one trial of the evaluation replayed from its seed and drawn as an
//! animated GIF (tsd_sim::render::save_gif), with a check that the replay ended as the
//! evaluated trial did.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Args;
use tsd_decomp::Plan;
use tsd_dqn::{evaluate_greedy, GreedyPolicy, Model};
use tsd_sim::render::{save_gif, GifOptions, GifSummary};
use tsd_sim::replay::{replay_plan_trial, replay_sle_runner_episode, SleOutcome, SleWatch};
use tsd_sim::{EnvConfig, EvalConfig, EvalReport, PushEnv, RunnerConfig, TrialResult};

use tsd_sim::cell::EvalCell;

use crate::common::check_output_file;

/// The `--gif` flags of `tsd eval`.
#[derive(Args, Clone, Debug)]
pub struct GifArgs {
    /// Write an animated GIF of one trial: the map, the plan's sub-task squares and sub-goals,
    /// the robot, the box and its trail, the lidar beams and the current sub-goal; the trial
    /// is replayed from its seed and checked against the evaluation.
    #[arg(long)]
    pub gif: Option<PathBuf>,
    /// The trial the GIF shows, 0-based (below --trials).
    #[arg(long, default_value_t = 0, requires = "gif")]
    pub gif_trial: usize,
    /// A frame every N control steps (default: the trial's steps / 240, rounded up, so at most
    /// 241 frames); the last step is always drawn.
    #[arg(long, value_parser = parse_every, requires = "gif")]
    pub gif_every: Option<u32>,
    /// The GIF's width, px (16..=4096); the height follows the map's aspect ratio.
    #[arg(long, default_value_t = GifOptions::default().width_px, requires = "gif",
          value_parser = clap::value_parser!(u32).range(16..=4096))]
    pub gif_width: u32,
}

/// Parse `--gif-every`: a whole number of control steps, at least 1.
fn parse_every(s: &str) -> Result<u32, String> {
    let n: u32 = s
        .parse()
        .map_err(|_| format!("{s:?} is not a whole number of control steps"))?;
    if n == 0 {
        return Err("must be at least 1 (a frame every N control steps)".into());
    }
    Ok(n)
}

impl GifArgs {
    /// Refuse, before anything runs, a path that cannot be written and a trial out of range.
    pub fn check(&self, trials: usize) -> Result<()> {
        let Some(path) = &self.gif else {
            return Ok(());
        };
        check_output_file("--gif", path)?;
        if self.gif_trial >= trials {
            bail!(
                "--gif-trial {}: there are {trials} trials (0..={})",
                self.gif_trial,
                trials - 1
            );
        }
        Ok(())
    }

    fn options(&self) -> GifOptions {
        GifOptions {
            every: self.gif_every,
            width_px: self.gif_width,
            ..GifOptions::default()
        }
    }
}

/// What `--gif` wrote and how the replay compared with the evaluation.
pub struct GifNote {
    path: PathBuf,
    summary: GifSummary,
    trial: usize,
    seed: u64,
    outcome: String,
    /// Whether the replayed trial ended as the evaluated one did.
    pub matches: bool,
}

impl GifNote {
    /// The line `tsd eval` prints.
    pub fn line(&self) -> String {
        let s = &self.summary;
        format!(
            "gif: {} ({} frames, a frame every {} steps, {}×{} px, {:.1} MB); trial {} (seed {}) replayed: {}, {}",
            self.path.display(),
            s.frames,
            s.every,
            s.width,
            s.height,
            s.bytes as f64 / 1e6,
            self.trial,
            self.seed,
            self.outcome,
            if self.matches {
                "the same outcome as in the evaluation"
            } else {
                "NOT the outcome of the evaluation (the replay is not deterministic)"
            }
        )
    }

    /// The `gif` entry of `tsd eval --json`.
    pub fn json(&self) -> serde_json::Value {
        let s = &self.summary;
        serde_json::json!({
            "path": self.path.display().to_string(),
            "frames": s.frames,
            "every": s.every,
            "width": s.width,
            "height": s.height,
            "bytes": s.bytes,
            "trial": self.trial,
            "seed": self.seed,
            "outcome": self.outcome,
            "replay_matches_evaluation": self.matches,
        })
    }

    /// An error when the replay did not match (after the note has been shown).
    pub fn ensure_matches(&self) -> Result<()> {
        if !self.matches {
            bail!(
                "the replay of trial {} (seed {}) did not end as the evaluated trial did",
                self.trial,
                self.seed
            );
        }
        Ok(())
    }
}

/// Replay the chosen trial of a map evaluation (`report`, run by [`EvalCell::evaluate`] with `cfg`) and
/// write its GIF; `None` without `--gif`.
pub fn map_gif(
    args: &GifArgs,
    cell: &EvalCell<'_>,
    plan: &Plan,
    model: &Model,
    env_cfg: &EnvConfig,
    cfg: &EvalConfig,
    report: &EvalReport,
) -> Result<Option<GifNote>> {
    let Some(path) = &args.gif else {
        return Ok(None);
    };
    let k = args.gif_trial;
    let evaluated = report
        .trial_results
        .get(k)
        .with_context(|| format!("--gif-trial {k}: the evaluation has no such trial"))?;
    let cfg = EvalConfig {
        runner: cell.runner.clone(),
        ..cfg.clone()
    };
    let mut policy = GreedyPolicy::new(model.network.clone());
    let replay = replay_plan_trial(
        cell.map,
        plan,
        &cell.decomp_config(),
        cell.dmax,
        env_cfg,
        &mut policy,
        &cfg,
        k,
    )
    .with_context(|| format!("replaying trial {k}"))?;
    let drawn_plan = cell.dmax.is_some().then_some(plan);
    let summary = save_gif(path, &replay.recording, drawn_plan, &args.options())
        .with_context(|| format!("writing {}", path.display()))?;
    let o = &replay.outcome;
    let outcome = match o.failure {
        None if o.success => format!("success in {} steps", o.steps),
        f => format!(
            "failure ({}) after {} steps, {}/{} sub-goals",
            f.map(|c| format!("{c:?}").to_lowercase())
                .unwrap_or_else(|| "unfinished".into()),
            o.steps,
            o.subgoals_reached,
            o.n_subgoals
        ),
    };
    Ok(Some(GifNote {
        path: path.clone(),
        summary,
        trial: k,
        seed: replay.seed,
        outcome,
        matches: replay.matches(evaluated),
    }))
}

/// The SLE episode seed that `--gif` watches during the evaluation (`None` without `--gif`).
pub fn sle_watch_seed(args: &GifArgs, seed_base: u64) -> Option<u64> {
    args.gif.as_ref().map(|_| seed_base + args.gif_trial as u64)
}

/// Run the watched SLE episode again on its own, recording it, and write its GIF; `evaluated`
/// is how it ended in the evaluation (noted by the evaluation's [`SleWatch`]es).
pub fn sle_gif(
    args: &GifArgs,
    model: &Model,
    env_cfg: &EnvConfig,
    sle: f32,
    seed_base: u64,
    evaluated: Option<SleOutcome>,
) -> Result<Option<GifNote>> {
    let (Some(path), Some(seed)) = (&args.gif, sle_watch_seed(args, seed_base)) else {
        return Ok(None);
    };
    let evaluated =
        evaluated.context("the evaluation did not run the episode --gif-trial picks")?;
    let env = PushEnv::sle(sle, env_cfg.clone())?;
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
        .context("the replayed episode's environment did not come back")?;
    let replayed = watch
        .outcome()
        .context("the replay did not run the episode")?;
    let rec = watch
        .into_recording()
        .context("the replay recorded nothing")?;
    let summary = save_gif(path, &rec, None, &args.options())
        .with_context(|| format!("writing {}", path.display()))?;
    let outcome = if replayed.success {
        format!("success in {} steps", replayed.steps)
    } else {
        format!(
            "failure ({:?}) after {} steps",
            replayed.end, replayed.steps
        )
        .to_lowercase()
    };
    Ok(Some(GifNote {
        path: path.clone(),
        summary,
        trial: args.gif_trial,
        seed,
        outcome,
        matches: replayed == evaluated,
    }))
}

/// Replay the watched episode of an SLE evaluation with a runner (`evaluated`: its row in the
/// evaluation) through the same runner, and write its GIF; `None` without `--gif`.
pub fn sle_runner_gif(
    args: &GifArgs,
    model: &Model,
    env_cfg: &EnvConfig,
    sle: f32,
    runner: &RunnerConfig,
    evaluated: Option<&TrialResult>,
) -> Result<Option<GifNote>> {
    let Some(path) = &args.gif else {
        return Ok(None);
    };
    let evaluated =
        evaluated.context("the evaluation did not run the episode --gif-trial picks")?;
    let mut policy = GreedyPolicy::new(model.network.clone());
    let replay = replay_sle_runner_episode(sle, env_cfg, &mut policy, evaluated.seed, runner)
        .with_context(|| format!("replaying episode {}", args.gif_trial))?;
    let summary = save_gif(path, &replay.recording, None, &args.options())
        .with_context(|| format!("writing {}", path.display()))?;
    let o = &replay.outcome;
    let outcome = match o.failure {
        None if o.success => format!("success in {} steps", o.steps),
        f => format!(
            "failure ({}) after {} steps",
            f.map(|c| format!("{c:?}").to_lowercase())
                .unwrap_or_else(|| "unfinished".into()),
            o.steps
        ),
    };
    Ok(Some(GifNote {
        path: path.clone(),
        summary,
        trial: args.gif_trial,
        seed: replay.seed,
        outcome,
        matches: replay.matches(evaluated),
    }))
}
