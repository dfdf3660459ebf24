//! `tsd eval --gif`: one trial of the evaluation replayed from its seed and drawn as an
//! animated GIF (tsd_sim::render::save_gif), with a check that the replay ended as the
//! evaluated trial did.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Args;
use tsd_decomp::Plan;
use tsd_dqn::{GreedyPolicy, Model, SleGif};
use tsd_sim::cell::EvalCell;
use tsd_sim::gif_out::{write_plan_trial_gif, GifNote};
use tsd_sim::render::GifOptions;
use tsd_sim::replay::PlannedMap;
use tsd_sim::{EnvConfig, EvalConfig, EvalReport};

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

    /// The GIF an SLE evaluation writes (`None` without `--gif`).
    pub fn sle_gif(&self) -> Option<SleGif<'_>> {
        self.gif.as_deref().map(|path| SleGif {
            path,
            trial: self.gif_trial,
            options: self.options(),
        })
    }
}

/// An error when the replay did not end as the evaluated trial (after the note has been shown).
pub fn ensure_matches(note: &GifNote) -> Result<()> {
    if !note.replay_matches_evaluation {
        bail!(
            "the replay of trial {} (seed {}) did not end as the evaluated trial did",
            note.trial,
            note.seed
        );
    }
    Ok(())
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
    let decomp = cell.decomp_config();
    let task = PlannedMap {
        map: cell.map,
        plan,
        decomp: &decomp,
        dmax: cell.dmax,
    };
    let mut policy = GreedyPolicy::new(model.network.clone());
    let note = write_plan_trial_gif(
        path,
        &task,
        env_cfg,
        &mut policy,
        &cfg,
        k,
        evaluated,
        &args.options(),
    )
    .with_context(|| format!("replaying trial {k} into {}", path.display()))?;
    Ok(Some(note))
}
