//! `tsd train`: train a DQN in the standard learning environment (Algorithm 1).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::{Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::Value;
use tsd_dqn::run::{self, ArgNames, InitModel, ObjectArgs, RunHooks, RunRequest, Settings};
use tsd_dqn::{ConfigLayer, DqnConfig, EvalRecord, Progress};
use tsd_sim::SleRegime;

use crate::common::{check_output_file, parse_positive, PairFlags};

/// Arguments of `tsd train`.
#[derive(Args)]
pub struct TrainArgs {
    /// Side of the standard learning environment, m (the paper's are 6, 8 and 12; at least 3).
    /// Default: the side of the --init-model, or of the run --resume continues (another side
    /// than theirs is refused).
    #[arg(long, value_parser = parse_positive)]
    sle_size: Option<f32>,
    /// Training preset: `paper` (Algorithm 1 as published), `fast` (this project's, tuned for
    /// two CPU cores) or `buildings` (`fast`'s recipe for the SLE's building regime).
    #[arg(long, default_value = "fast")]
    preset: String,
    /// What the SLE's resets draw: `empty` (the paper's square) or `buildings` (doors,
    /// corridors, turns, pillars, walls close to the box). Default: `buildings` with the
    /// `buildings` preset, else `empty`.
    #[arg(long, value_parser = parse_regime)]
    sle_regime: Option<SleRegime>,
    #[command(flatten)]
    pair: PairFlags,
    /// The observation layout: `v1` (the paper's, `n_rays + 8`) or `v2` (with the object's
    /// shape and extents, `n_rays + 13`). Default: `v2` with --object-draw, else `v1`. A `v1`
    /// --init-model is widened to `v2` (its weights kept, the descriptor's zero).
    #[arg(long)]
    obs_layout: Option<String>,
    /// Draw each SLE episode's object from a distribution: `mixed` (squares 0.3–0.6 m,
    /// rectangles up to 2:1 within that, cylinders 0.3–0.5 m, mass 0.25–2 kg, friction
    /// 0.3–0.9) or a TOML file of its fields. Needs layout v2; not with --object.
    #[arg(long)]
    object_draw: Option<String>,
    /// Rays cast per lidar beam, the beam reading their minimum over its sector, as the ROS
    /// nodes bin a real scan (15: a TurtleBot3's 360-sample LDS-01 as 24 beams; thin
    /// obstacles between two beams' centres are seen). Default 1, the paper's: one ray per
    /// beam. Recorded in the model; `tsd eval` uses the model's.
    #[arg(long, value_name = "K")]
    lidar_sector_samples: Option<usize>,
    /// A reward added to every step that turns in place (v = 0), e.g. -0.01: a cost that
    /// keeps the greedy policy out of the turn-left, turn-right cycle (models/README.md).
    /// Default 0, the paper's reward. Recorded in the model.
    #[arg(long, value_name = "R", allow_hyphen_values = true)]
    reward_turn_in_place: Option<f32>,
    /// The weight w_a of a reward term for the box's alignment with its way to the goal
    /// (potential-based: a square turned 45° off its way, or a rectangle broadside, costs w_a,
    /// earned back when straightened; e.g. 0.5). Default 0, the paper's reward. Recorded in
    /// the model.
    #[arg(long, value_name = "W", allow_hyphen_values = true)]
    reward_box_align: Option<f32>,
    /// Rapier steps per 0.2 s control period away from walls (1..=100; near a wall the
    /// world takes its 6 wall substeps either way). Default 1, the paper's: pushed straight
    /// with one long step, the box travels 70–80 % as far as with 32; 4 steps end within
    /// 3–12 cm of 32 after about 1 m (docs/results.md, "part 4"). Recorded in the model;
    /// `tsd eval` uses the model's.
    #[arg(long, value_name = "N")]
    substeps: Option<usize>,
    /// A TOML file of DQN settings (cleanrl names) over the preset; flags override it.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Seed of the run (network initialisation, exploration, episodes).
    #[arg(long)]
    seed: Option<u64>,
    /// Budget in environment steps (overrides the preset; 0 = unlimited).
    #[arg(long)]
    total_timesteps: Option<u64>,
    /// Budget in training episodes (overrides the preset; 0 = unlimited).
    #[arg(long)]
    max_episodes: Option<u64>,
    /// Run folder (resolved config.toml, metrics.jsonl, checkpoint, model.safetensors).
    #[arg(long, default_value = "runs/sle")]
    out: PathBuf,
    /// Continue the run in --out from its checkpoint.
    #[arg(long)]
    resume: bool,
    /// Start from this model's weights (fine-tuning; e.g. the `buildings` preset from
    /// models/sle12.safetensors, or the shipped model's name `sle12`). Its network must match
    /// the configuration's.
    #[arg(long, conflicts_with = "resume")]
    init_model: Option<PathBuf>,
    /// Also copy the trained model to this path (e.g. models/sle6.safetensors).
    #[arg(long)]
    model_out: Option<PathBuf>,
    /// No progress bar (log lines to stderr every few seconds instead).
    #[arg(long)]
    quiet: bool,
}

struct CliHooks {
    bar: Option<ProgressBar>,
    last_log: std::time::Instant,
}

impl RunHooks for CliHooks {
    fn on_episode(&mut self, p: &Progress, _line: &Value) {
        let msg = format!(
            "ep {} | steps {} | ε {:.3} | return {:.3} | succ {:.2} | loss {:.4} | eval {} | {:.0} steps/s",
            p.episodes,
            p.env_steps,
            p.epsilon,
            p.recent_return,
            p.recent_success,
            p.loss,
            p.last_eval_success
                .map(|s| format!("{s:.2}"))
                .unwrap_or_else(|| "-".into()),
            p.steps_per_s
        );
        match &self.bar {
            Some(bar) => {
                bar.set_position(p.env_steps);
                bar.set_message(msg);
            }
            None => {
                if self.last_log.elapsed().as_secs_f64() > 10.0 {
                    eprintln!("{msg}");
                    self.last_log = std::time::Instant::now();
                }
            }
        }
    }

    fn on_eval(&mut self, r: &EvalRecord, _line: &Value) {
        let text = format!(
            "{:?} round {} after {} episodes / {} steps: {}/{} successes ({:.2})",
            r.kind,
            r.round,
            r.episodes,
            r.env_steps,
            r.result.successes,
            r.result.episodes,
            r.result.success_rate
        );
        match &self.bar {
            Some(bar) => bar.println(text),
            None => eprintln!("{text}"),
        }
    }

    fn on_checkpoint(&mut self, path: &Path) {
        if self.bar.is_none() {
            eprintln!("checkpoint {}", path.display());
        }
    }
}

/// Parse `--sle-regime` (`empty` or `buildings`).
pub fn parse_regime(s: &str) -> std::result::Result<SleRegime, String> {
    s.parse()
}

/// The `--init-model` (a file or a shipped model's name), loaded.
fn init_model(spec: &Path) -> Result<InitModel> {
    let model = crate::common::load_model_arg("--init-model", spec)?;
    Ok(InitModel {
        model,
        label: Some(spec.display().to_string()),
    })
}

/// The progress bar over the run's budget (none with `--quiet`).
fn progress_bar(cfg: &DqnConfig, quiet: bool) -> Option<ProgressBar> {
    (!quiet).then(|| {
        let len = if cfg.total_timesteps > 0 {
            cfg.total_timesteps
        } else {
            cfg.max_episodes * cfg.max_episode_steps
        };
        let bar = ProgressBar::new(len);
        bar.set_style(
            ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {msg}")
                .expect("a valid template")
                .progress_chars("=> "),
        );
        bar
    })
}

/// Run `tsd train`: the arguments to a [`RunRequest`] for the run driver ([`run::prepare`]
/// checks them all before it makes the run folder), then the progress and the summary.
pub fn run(args: &TrainArgs) -> Result<()> {
    if let Some(dst) = &args.model_out {
        check_output_file("--model-out", dst)?;
    }
    let stop = Arc::new(AtomicBool::new(false));
    let request = RunRequest {
        settings: Settings {
            preset: args.preset.clone(),
            layer: args.config.clone().map(ConfigLayer::File),
            seed: args.seed,
            total_timesteps: args.total_timesteps,
            max_episodes: args.max_episodes,
        },
        sle_size: args.sle_size.map(f64::from),
        sle_regime: args.sle_regime,
        pair: args.pair.args(),
        objects: ObjectArgs {
            obs_layout: args.obs_layout.clone(),
            object_draw: args.object_draw.clone(),
            lidar_sector_samples: args.lidar_sector_samples,
            reward_turn_in_place: args.reward_turn_in_place,
            reward_box_align: args.reward_box_align,
            substeps: args.substeps,
        },
        out: Some(args.out.clone()),
        resume: args.resume,
        init_model: args.init_model.as_deref().map(init_model).transpose()?,
        model_out: args.model_out.clone(),
        stop: Some(stop.clone()),
        names: ArgNames::CLI,
    };
    let prepared = run::prepare(request)?;
    if !args.quiet {
        eprintln!("{}", prepared.config().exploration_summary());
    }
    ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst))
        .context("installing the Ctrl-C handler")?;
    let mut hooks = CliHooks {
        bar: progress_bar(prepared.config(), args.quiet),
        last_log: std::time::Instant::now(),
    };
    // On a thread of the rayon pool: the update's parallel parts then start from inside it.
    let outcome = prepared.train_in_pool(&mut hooks)?;
    if let Some(bar) = &hooks.bar {
        bar.finish_and_clear();
    }
    eprintln!("where the time went:\n{}", outcome.report.timings.table());
    println!("{}", serde_json::to_string_pretty(&outcome.summary)?);
    Ok(())
}
