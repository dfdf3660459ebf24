//! `tsd train`: train a DQN in the standard learning environment (Algorithm 1).

use std::fs::OpenOptions;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use tsd_dqn::run_folder::{self, FolderInUse};
use tsd_dqn::{DqnConfig, EvalRecord, Model, Progress, TrainHooks, Trainer};
use tsd_sim::{EnvConfig, PushEnv, SleRegime};

use crate::common::{check_output_file, parse_positive, write_atomic};

/// Arguments of `tsd train`.
#[derive(Args)]
pub struct TrainArgs {
    /// Side of the standard learning environment, m (the paper's are 6, 8 and 12; at least 3).
    #[arg(long, value_parser = parse_positive)]
    sle_size: f32,
    /// Training preset: `paper` (Algorithm 1 as published), `fast` (this project's, tuned for
    /// two CPU cores) or `buildings` (`fast`'s recipe for the SLE's building regime).
    #[arg(long, default_value = "fast")]
    preset: String,
    /// What the SLE's resets draw: `empty` (the paper's square) or `buildings` (doors,
    /// corridors, turns, pillars, walls close to the box). Default: `buildings` with the
    /// `buildings` preset, else `empty`.
    #[arg(long, value_parser = parse_regime)]
    sle_regime: Option<SleRegime>,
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
    metrics: std::fs::File,
    last_log: std::time::Instant,
}

impl TrainHooks for CliHooks {
    fn on_episode(&mut self, p: &Progress) {
        // Metrics are for the learning curve: one line per episode is cheap next to a step.
        let mut line = serde_json::to_value(p).unwrap_or_default();
        line["type"] = "episode".into();
        let _ = writeln!(self.metrics, "{line}");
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

    fn on_eval(&mut self, r: &EvalRecord) {
        let mut line = serde_json::to_value(r).unwrap_or_default();
        line["type"] = "eval".into();
        let _ = writeln!(self.metrics, "{line}");
        let _ = self.metrics.flush();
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

/// Parse `--sle-regime`.
pub fn parse_regime(s: &str) -> std::result::Result<SleRegime, String> {
    match s {
        "empty" => Ok(SleRegime::Empty),
        "buildings" => Ok(SleRegime::Buildings),
        other => Err(format!(
            "unknown SLE regime {other:?} (expected `empty` or `buildings`)"
        )),
    }
}

/// The resolved configuration: preset, then the file, then the flags.
fn resolve_config(args: &TrainArgs) -> Result<DqnConfig> {
    let mut cfg = DqnConfig::preset(&args.preset)?;
    if let Some(path) = &args.config {
        let text = tsd_sim::fsio::read_regular_to_string(path)
            .with_context(|| format!("reading config {}", path.display()))?;
        // The file overrides the preset field by field.
        let over: toml::Value = toml::from_str(&text).map_err(|e| {
            anyhow::anyhow!(
                "config {}: {}",
                path.display(),
                tsd_decomp::toml_error_line(&text, &e)
            )
        })?;
        let over = serde_json::to_value(over).context("reading the config's table")?;
        let origin = path.display().to_string();
        cfg = run_folder::layered_config(&args.preset, Some((over, &origin)))?;
    }
    if let Some(s) = args.seed {
        cfg.seed = s;
    }
    if let Some(t) = args.total_timesteps {
        cfg.total_timesteps = t;
    }
    if let Some(e) = args.max_episodes {
        cfg.max_episodes = e;
    }
    cfg.validate()
        .context("the resolved DQN configuration is invalid")?;
    Ok(cfg)
}

/// A resumed run keeps its SLE: the checkpoint's replay memory and network were made in the
/// square its resolved `config.toml` names.
fn check_resumed_sle(out: &Path, sle: f32) -> Result<()> {
    let path = out.join("config.toml");
    let text = tsd_sim::fsio::read_regular_to_string(&path).with_context(|| {
        format!(
            "--resume: reading {} to check the run's --sle-size",
            path.display()
        )
    })?;
    match run_folder::run_sle_size(&text) {
        Some(l) if l as f32 == sle => Ok(()),
        Some(l) => bail!(
            "--resume: the run in {} was trained with --sle-size {l}, not {sle}",
            out.display()
        ),
        None => bail!(
            "--resume: {} has no sle_size_m to check --sle-size {sle} against",
            path.display()
        ),
    }
}

/// Run `tsd train`.
pub fn run(args: &TrainArgs) -> Result<()> {
    if args.sle_size < 3.0 {
        bail!(
            "--sle-size {} is too small: the SLE side must be at least 3 m",
            args.sle_size
        );
    }
    if let Some(dst) = &args.model_out {
        check_output_file("--model-out", dst)?;
    }
    let cfg = resolve_config(args)?;
    let env_cfg = EnvConfig {
        sle_regime: args.sle_regime.unwrap_or(if args.preset == "buildings" {
            SleRegime::Buildings
        } else {
            SleRegime::Empty
        }),
        ..EnvConfig::default()
    };
    let sle = args.sle_size;
    // Fail early on a bad environment before any folder is touched.
    PushEnv::sle(sle, env_cfg.clone())?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating run folder {}", args.out.display()))?;
    let ckpt = args.out.join(run_folder::CHECKPOINT_FILE);
    let make_env = {
        let env_cfg = env_cfg.clone();
        move |_i: usize| PushEnv::sle(sle, env_cfg.clone())
    };
    let mut trainer = if args.resume {
        if !ckpt.exists() {
            bail!("--resume: no checkpoint at {}", ckpt.display());
        }
        check_resumed_sle(&args.out, sle)?;
        Trainer::resume(make_env, &ckpt, Some(&cfg))
            .with_context(|| format!("resuming from {}", ckpt.display()))?
    } else {
        match run_folder::check_fresh(&args.out) {
            Ok(()) => {}
            Err(FolderInUse::Checkpoint) => bail!(
                "{} already holds a run (checkpoint.safetensors): pass --resume to continue it or choose another --out",
                args.out.display()
            ),
            Err(FolderInUse::Stale(f)) => bail!(
                "{} holds {f} of an earlier run but no checkpoint to resume: remove the folder or choose another --out",
                args.out.display()
            ),
        }
        let mut t = Trainer::new(make_env, &cfg)?;
        if let Some(spec) = &args.init_model {
            let init = crate::common::load_model_arg("--init-model", spec)?;
            let path = spec;
            init.check_compatible(env_cfg.obs_dim(), &env_cfg.obs_layout(), &env_cfg.actions)
                .with_context(|| format!("--init-model {}", path.display()))?;
            t.init_weights(&init.network).with_context(|| {
                format!("--init-model {}: its network does not fit", path.display())
            })?;
        }
        t
    };
    let resolved_toml = run_folder::resolved_config_toml(
        sle,
        args.init_model.as_ref().map(|p| p.display().to_string()),
        &cfg,
        &env_cfg,
    )?;
    write_atomic(&args.out.join("config.toml"), resolved_toml.as_bytes())?;
    if !args.quiet {
        eprintln!("{}", cfg.exploration_summary());
    }

    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        ctrlc::set_handler(move || {
            stop.store(true, Ordering::SeqCst);
        })
        .context("installing the Ctrl-C handler")?;
    }
    trainer.set_stop_flag(stop);
    trainer.set_checkpoint_path(&ckpt);

    let metrics = OpenOptions::new()
        .create(true)
        .append(true)
        .open(args.out.join("metrics.jsonl"))
        .with_context(|| format!("opening {}/metrics.jsonl", args.out.display()))?;
    let bar = (!args.quiet).then(|| {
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
    });
    let mut hooks = CliHooks {
        bar,
        metrics,
        last_log: std::time::Instant::now(),
    };
    // On a thread of the rayon pool: the update's parallel parts then start from inside it.
    let report = trainer.run_in_pool(&mut hooks)?;
    if let Some(bar) = &hooks.bar {
        bar.finish_and_clear();
    }
    let line = run_folder::timings_line(&report);
    writeln!(hooks.metrics, "{line}")
        .with_context(|| format!("writing {}/metrics.jsonl", args.out.display()))?;
    eprintln!("where the time went:\n{}", report.timings.table());
    let meta = run_folder::model_meta(sle, &cfg, &env_cfg, &report)?;
    let mut model = Model::new(report.network.clone(), meta)?;
    let model_path = args.out.join("model.safetensors");
    model.save(&model_path)?;
    if let Some(dst) = &args.model_out {
        model.save(dst)?;
    }
    let summary = run_folder::summary(&report, Some(&model_path));
    write_atomic(
        &args.out.join("summary.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    println!("{}", serde_json::to_string_pretty(&summary)?);
    Ok(())
}
