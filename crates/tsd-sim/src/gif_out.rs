//! An evaluation's animated GIF (`tsd eval --gif`, `tsd.evaluate(gif=)`,
//! `tsd.evaluate_sle(gif=)`): one trial replayed from its seed, drawn by
//! [`crate::render::save_gif`], and described by a [`GifNote`] that says whether the replay
//! ended as the evaluated trial did. Both front ends call these functions and report the note's
//! fields, so their `gif` entries are the same.

use std::path::Path;

use serde::Serialize;

use crate::render::{save_gif, GifOptions, GifSummary, RenderError};
use crate::replay::{
    replay_plan_trial, replay_sle_runner_episode, PlannedMap, Recording, SleOutcome, TrialReplay,
};
use crate::{EnvConfig, EvalConfig, Policy, RunnerConfig, TransportOutcome, TrialResult};

/// Why a GIF was not written.
#[derive(Debug, thiserror::Error)]
pub enum GifWriteError {
    /// The trial could not be replayed.
    #[error("replaying the trial for the GIF: {0}")]
    Replay(#[from] crate::SimError),
    /// The file could not be written.
    #[error(transparent)]
    Write(#[from] RenderError),
}

/// What a GIF shows and how its replay compared with the evaluation (the `gif` entry of the
/// reports).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GifNote {
    /// The file written.
    pub path: String,
    /// Frames in the animation.
    pub frames: usize,
    /// Control steps between frames.
    pub every: u32,
    /// Width, px.
    pub width: u32,
    /// Height, px.
    pub height: u32,
    /// Size of the file, bytes.
    pub bytes: usize,
    /// The trial shown, 0-based.
    pub trial: usize,
    /// Its seed.
    pub seed: u64,
    /// Steps the replay took.
    pub steps: u64,
    /// Whether the replayed box reached the goal.
    pub success: bool,
    /// How the replay ended, in words (`success in 312 steps`, `failure (budget) after …`).
    pub outcome: String,
    /// Whether the replay ended as the evaluated trial did.
    pub replay_matches_evaluation: bool,
}

impl GifNote {
    #[allow(clippy::too_many_arguments)] // the note's facts
    fn new(
        path: &Path,
        s: &GifSummary,
        trial: usize,
        seed: u64,
        steps: u64,
        success: bool,
        outcome: String,
        matches: bool,
    ) -> GifNote {
        GifNote {
            path: path.display().to_string(),
            frames: s.frames,
            every: s.every,
            width: s.width,
            height: s.height,
            bytes: s.bytes,
            trial,
            seed,
            steps,
            success,
            outcome,
            replay_matches_evaluation: matches,
        }
    }

    /// The line `tsd eval` prints.
    pub fn line(&self) -> String {
        format!(
            "gif: {} ({} frames, a frame every {} steps, {}×{} px, {:.1} MB); trial {} (seed {}) replayed: {}, {}",
            self.path,
            self.frames,
            self.every,
            self.width,
            self.height,
            self.bytes as f64 / 1e6,
            self.trial,
            self.seed,
            self.outcome,
            if self.replay_matches_evaluation {
                "the same outcome as in the evaluation"
            } else {
                "NOT the outcome of the evaluation (the replay is not deterministic)"
            }
        )
    }
}

/// A runner's outcome in words; `with_subgoals` adds the sub-goals reached (on a map).
fn transport_outcome(o: &TransportOutcome, with_subgoals: bool) -> String {
    match o.failure {
        None if o.success => format!("success in {} steps", o.steps),
        f => {
            let cause = f
                .map(|c| format!("{c:?}").to_lowercase())
                .unwrap_or_else(|| "unfinished".into());
            let mut s = format!("failure ({cause}) after {} steps", o.steps);
            if with_subgoals {
                s += &format!(", {}/{} sub-goals", o.subgoals_reached, o.n_subgoals);
            }
            s
        }
    }
}

/// The note of a runner's replay written to `path` (`with_subgoals`: on a map).
fn replay_note(
    path: &Path,
    summary: &GifSummary,
    trial: usize,
    replay: &TrialReplay,
    evaluated: &TrialResult,
    with_subgoals: bool,
) -> GifNote {
    let o = &replay.outcome;
    GifNote::new(
        path,
        summary,
        trial,
        replay.seed,
        o.steps,
        o.success,
        transport_outcome(o, with_subgoals),
        replay.matches(evaluated),
    )
}

/// Replay trial `trial` of the map evaluation [`crate::evaluate_plan`] ran on `task` with
/// `env_cfg` and `cfg` (`evaluated`: its row there) with `policy`, and write its GIF to `path`
/// (the plan drawn when there is decomposition).
#[allow(clippy::too_many_arguments)] // the evaluation's arguments, the trial and the file
pub fn write_plan_trial_gif(
    path: &Path,
    task: &PlannedMap<'_>,
    env_cfg: &EnvConfig,
    policy: &mut dyn Policy,
    cfg: &EvalConfig,
    trial: usize,
    evaluated: &TrialResult,
    opts: &GifOptions,
) -> Result<GifNote, GifWriteError> {
    let replay = replay_plan_trial(
        task.map,
        task.plan,
        task.decomp,
        task.dmax,
        env_cfg,
        policy,
        cfg,
        trial,
    )?;
    let drawn_plan = task.dmax.is_some().then_some(task.plan);
    let summary = save_gif(path, &replay.recording, drawn_plan, opts)?;
    Ok(replay_note(path, &summary, trial, &replay, evaluated, true))
}

/// Replay episode `trial` of an SLE evaluation through `runner`
/// ([`crate::evaluate_sle_runner`]; `evaluated`: its row there, whose seed is replayed) with
/// `policy`, and write its GIF to `path`.
#[allow(clippy::too_many_arguments)] // the evaluation's arguments, the episode and the file
pub fn write_sle_runner_gif(
    path: &Path,
    sle_size: f32,
    env_cfg: &EnvConfig,
    policy: &mut dyn Policy,
    runner: &RunnerConfig,
    trial: usize,
    evaluated: &TrialResult,
    opts: &GifOptions,
) -> Result<GifNote, GifWriteError> {
    let replay = replay_sle_runner_episode(sle_size, env_cfg, policy, evaluated.seed, runner)?;
    let summary = save_gif(path, &replay.recording, None, opts)?;
    Ok(replay_note(
        path, &summary, trial, &replay, evaluated, false,
    ))
}

/// Write the GIF of a greedy SLE episode recorded on its own (`rec`, ended `replayed`), episode
/// `trial` seeded `seed`, which ended `evaluated` in the evaluation.
pub fn write_sle_recording_gif(
    path: &Path,
    rec: &Recording,
    trial: usize,
    seed: u64,
    replayed: SleOutcome,
    evaluated: SleOutcome,
    opts: &GifOptions,
) -> Result<GifNote, GifWriteError> {
    let summary = save_gif(path, rec, None, opts)?;
    let outcome = if replayed.success {
        format!("success in {} steps", replayed.steps)
    } else {
        format!(
            "failure ({:?}) after {} steps",
            replayed.end, replayed.steps
        )
        .to_lowercase()
    };
    Ok(GifNote::new(
        path,
        &summary,
        trial,
        seed,
        replayed.steps,
        replayed.success,
        outcome,
        replayed == evaluated,
    ))
}
