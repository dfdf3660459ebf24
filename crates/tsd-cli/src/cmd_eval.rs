//! `tsd eval`: greedy evaluation of a model, in the SLE (the paper's Table 3) or on a map with
//! or without task space decomposition (the paper's Tables 4 and 5).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use tsd_decomp::{Map, Vec2};
use tsd_dqn::sle_eval::DEFAULT_SLE_TRIALS;
use tsd_dqn::{evaluate_sle, Model, SleEvalReport, SleEvalRequest};
use tsd_sim::cell::{CellArgs, CellReport, CellSettings};
use tsd_sim::{EnvConfig, EvalConfig, EvalReport, RunnerConfig};

use crate::common::{
    check_outputs, load_decomp_config, load_map_and_task, load_model, overlay_toml, parse_point,
    parse_positive, parse_trials, PairFlags,
};
use crate::eval_gif::{ensure_matches, map_gif, GifArgs};
use crate::eval_mcap::{map_mcap, McapArgs};
use crate::picture::picture_of;

/// Arguments of `tsd eval`.
#[derive(Args)]
pub struct EvalArgs {
    /// A bundled map name (corridor, simple_polygon, complex_polygon, maze), a map file
    /// (TOML) or a ROS map_server YAML; without it the model is evaluated in its SLE.
    #[arg(long)]
    map: Option<String>,
    /// The model: a path (with a folder or the .safetensors suffix, e.g.
    /// ./model.safetensors) or a shipped model's name (sle6, buildings12, ...), looked up in
    /// $TSD_MODELS_DIR, then among the models built into tsd; the working directory's
    /// models/ is not searched. Default: buildings<L> (with --models paper or --paper: sle<L>;
    /// with --models any: any_<robot>12), L from --sle-size, else 12.
    #[arg(long)]
    model: Option<PathBuf>,
    /// SLE side L, m: picks the shipped model and the sub-task square size (default: the
    /// model's own; without --model, 12).
    #[arg(long, value_parser = parse_positive)]
    sle_size: Option<f32>,
    /// Maximum distance between sub-goals d_max, m (at most L/2; default L/2 capped at 4 m).
    #[arg(long, value_parser = parse_positive, conflicts_with = "no_tsd", requires = "map")]
    max_subgoal_distance: Option<f32>,
    /// Drive straight to the goal without decomposition (the paper's Table 4 baseline).
    #[arg(long, requires = "map")]
    no_tsd: bool,
    /// Trials (map: the paper's 200; SLE: 100 fresh episodes); at most 100000.
    #[arg(long, value_parser = parse_trials)]
    trials: Option<usize>,
    /// Seed of the first trial. On a map, trial i is seeded seed + i (as `tsd reproduce`). In
    /// the SLE (no --map), episode i is seeded 2000000000 + seed + i, above the seeds training
    /// evaluates and tests on, so that the episodes are fresh ones (the report's seed_base).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// The box's start (X,Y in metres) instead of the map's default task.
    #[arg(long, value_parser = parse_point, allow_hyphen_values = true, requires = "map")]
    start: Option<Vec2>,
    /// The goal (X,Y in metres) instead of the map's default task.
    #[arg(long, value_parser = parse_point, allow_hyphen_values = true, requires = "map")]
    goal: Option<Vec2>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    json: bool,
    /// Write a picture of the plan and the box's trajectories (SVG).
    #[arg(long, requires = "map")]
    svg: Option<PathBuf>,
    /// Write a picture of the plan and the box's trajectories (PNG). Default for a map:
    /// out/eval_<map>.png, with --no-tsd out/eval_<map>_no_tsd.png (pass --no-picture to
    /// skip).
    #[arg(long, requires = "map")]
    png: Option<PathBuf>,
    /// Write no picture.
    #[arg(long, requires = "map", conflicts_with_all = ["png", "svg"])]
    no_picture: bool,
    /// Decomposition settings (a TOML file of `DecompConfig` fields, e.g. clearance_m,
    /// min_clearance_m, margin_m, visible_subgoals) over the defaults (with --paper: over the
    /// paper's planner); L and d_max come from the flags.
    #[arg(long, requires = "map")]
    decomp_config: Option<PathBuf>,
    /// The sub-goal runner on a map: `buildings` (default: doorway entries, recovery by
    /// re-planning, wall-safe actions) or `paper` (Algorithm 5 as published). In the SLE (no
    /// --map) the plain greedy policy is the default (the paper's Table 3); `--runner
    /// buildings` drives each episode through that runner's step rules instead (the safety
    /// mask and the recovery bursts, as on a floor and on the robot; nothing is re-planned).
    #[arg(long, value_parser = ["paper", "buildings"])]
    runner: Option<String>,
    /// Runner settings (a TOML file of `RunnerConfig` fields, e.g. entry_radius_m, recovery,
    /// stall_steps, safety_margin_m) over the chosen runner (in the SLE: over `buildings`
    /// unless --runner says otherwise).
    #[arg(long)]
    runner_config: Option<PathBuf>,
    /// Rapier steps per 0.2 s control period away from walls, 1..=100 (default: the model's
    /// own, which `tsd train --substeps` recorded; 1 for the shipped models). A check of how a
    /// policy carries over to finer physics; another count than the model's is warned about.
    #[arg(long, value_name = "N")]
    substeps: Option<usize>,
    /// Which shipped model when --model is not given: `buildings` (the default: buildings<L>,
    /// trained in the SLE's building regime, the better on building floors), `paper`
    /// (sle<L>, trained in the empty SLE as in the paper; the models of Tables 3 to 5) or
    /// `any` (any_<robot>12, one per robot profile, trained with objects of every shape and
    /// size, clutter and realistic sensing by the recipe in models/README.md; not shipped
    /// yet: looked up in $TSD_MODELS_DIR; at another L, buildings<L>). L is --sle-size,
    /// else 12.
    #[arg(long, value_parser = ["paper", "buildings", "any"], conflicts_with = "model")]
    models: Option<String>,
    /// The paper's pipeline exactly, as `tsd reproduce` runs it: its planner (the clearance
    /// everywhere), its runner (Algorithm 5) and the empty-SLE models.
    #[arg(long, conflicts_with_all = ["runner", "models"])]
    paper: bool,
    /// In the SLE (no --map): what the resets draw, `empty` or `buildings` (default: the
    /// regime the model was trained in).
    #[arg(long, value_parser = crate::cmd_train::parse_regime, conflicts_with = "map")]
    sle_regime: Option<tsd_sim::SleRegime>,
    #[command(flatten)]
    pair: PairFlags,
    #[command(flatten)]
    gif: GifArgs,
    #[command(flatten)]
    mcap: McapArgs,
}

/// Run `tsd eval`.
pub fn run(args: &EvalArgs) -> Result<()> {
    check_files(args)?;
    let cell_args = CellArgs {
        sle_size: args.sle_size,
        max_subgoal_distance: args.max_subgoal_distance,
        no_tsd: args.no_tsd,
        paper: args.paper,
        models: args.models.clone(),
        runner: args.runner.clone(),
        object: args.pair.object.clone(),
        robot: args.pair.robot.clone(),
        perturb: args.pair.perturb.clone(),
        substeps: args.substeps,
    };
    let (model, mut env_cfg) = match &args.model {
        Some(p) => load_model("--model", p)?,
        None => {
            let sle = args.sle_size.unwrap_or(tsd_sim::eval::defaults::SLE_SIZE_M);
            let what = format!(
                "the default model for L = {sle} m (give one with --model, or train one with `tsd train --sle-size {sle}`)"
            );
            load_model(&what, Path::new(&cell_args.default_model()?))?
        }
    };
    if let Some(r) = args.sle_regime {
        env_cfg.sle_regime = r;
    }
    let settings = cell_args.settings(model.meta.sle_size_m, &env_cfg)?;
    if let (Some(w), false) = (&settings.warning, args.json) {
        eprintln!("warning: {w}");
    }
    let env_cfg = settings.env.clone();
    match &args.map {
        None => eval_sle(args, &model, &settings),
        Some(spec) => {
            let out = eval_map(args, spec, &model, &env_cfg, settings)?;
            if args.json {
                println!("{}", report_json(&out, &model)?);
            } else {
                println!("model trained for L = {} m", model.meta.sle_size_m);
                print_pair(&out.settings);
                print_table(std::slice::from_ref(&out.report));
                if let Some(p) = &out.picture {
                    println!("picture: {}", p.display());
                }
                if let Some(g) = &out.gif {
                    println!("{}", g.line());
                }
                if let Some(m) = &out.mcap {
                    println!("{}", crate::eval_mcap::line(m));
                }
            }
            out.gif.as_ref().map_or(Ok(()), ensure_matches)?;
            out.mcap
                .as_ref()
                .map_or(Ok(()), crate::eval_mcap::ensure_matches)
        }
    }
}

/// Refuse, before anything runs, output files that cannot be written or would overwrite an
/// input, and a GIF trial out of range.
fn check_files(args: &EvalArgs) -> Result<()> {
    let mut inputs = Vec::new();
    for (what, path) in [
        ("map file", args.map.as_deref().map(Path::new)),
        ("model file", args.model.as_deref()),
        ("decomposition config", args.decomp_config.as_deref()),
        ("runner config", args.runner_config.as_deref()),
    ] {
        inputs.extend(path.map(|p| (what, p)));
    }
    check_outputs(
        &[
            ("--svg", args.svg.as_deref()),
            ("--png", args.png.as_deref()),
            ("--gif", args.gif.gif.as_deref()),
            ("--mcap", args.mcap.mcap.as_deref()),
        ],
        &inputs,
    )?;
    let default_trials = if args.map.is_some() { 200 } else { 100 };
    args.gif.check(args.trials.unwrap_or(default_trials))
}

/// `tsd eval --json` on a map: the cell's report (tsd-sim's [`CellReport`], the fields
/// `tsd.evaluate` returns too), with the GIF's entry.
fn report_json(out: &MapEval, model: &Model) -> Result<String> {
    let report = CellReport::new(
        out.report.clone(),
        &out.settings,
        model.path.as_ref().map(|p| p.display().to_string()),
        out.picture.as_ref().map(|p| p.display().to_string()),
        false,
    );
    let mut v = serde_json::to_value(&report)?;
    if let (Some(g), Some(obj)) = (&out.gif, v.as_object_mut()) {
        obj.insert("gif".into(), serde_json::to_value(g)?);
    }
    if let (Some(m), Some(obj)) = (&out.mcap, v.as_object_mut()) {
        obj.insert("mcap".into(), m.json());
    }
    Ok(serde_json::to_string_pretty(&v)?)
}

fn eval_sle(args: &EvalArgs, model: &Model, settings: &CellSettings) -> Result<()> {
    let runner = if args.runner.is_some() || args.runner_config.is_some() {
        // Validated by evaluate_sle, with the SLE's budget in it.
        let runner: RunnerConfig = overlay_toml(
            args.runner_config.as_deref(),
            settings.runner.clone(),
            "runner config",
        )?;
        let name = args.runner.as_deref().unwrap_or("buildings").to_string();
        Some((name, runner))
    } else {
        None
    };
    let trials = args.trials.unwrap_or(DEFAULT_SLE_TRIALS);
    let what = if runner.is_some() {
        "evaluating in the SLE with the runner"
    } else {
        "evaluating in the SLE"
    };
    let r = evaluate_sle(&SleEvalRequest {
        model,
        settings,
        trials,
        seed: args.seed,
        runner,
        gif: args.gif.sle_gif(),
    })
    .map_err(|e| match e {
        // A seed whose episodes would overflow, named as the flag.
        tsd_dqn::DqnError::Config { field, problem, .. } if field == "seed" => {
            anyhow::anyhow!("--seed {}: {problem}", args.seed)
        }
        other => anyhow::Error::from(other).context(what),
    })?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::to_value(&r)?)?
        );
    } else {
        println!("model trained for L = {} m", model.meta.sle_size_m);
        print_pair(settings);
        print_sle_row(&r);
        if let Some(g) = &r.gif {
            println!("{}", g.line());
        }
    }
    r.gif.as_ref().map_or(Ok(()), ensure_matches)
}

/// The table row of an SLE evaluation (with a runner: its name and the failures by cause).
fn print_sle_row(r: &SleEvalReport) {
    let sle = r.sle_size;
    match (&r.runner, &r.failures) {
        (Some(runner), Some(failures)) => {
            println!(
                "| SLE | regime | runner | successes / trials | success rate | collisions | budget spent | mean steps |"
            );
            println!("|---|---|---|---|---|---|---|---|");
            println!(
                "| {sle} m × {sle} m | {} | {runner} | {}/{} | {:.2} | {} | {} | {:.1} |",
                r.sle_regime,
                r.successes,
                r.trials,
                r.success_rate,
                failures.get("collision").copied().unwrap_or(0),
                failures.get("budget").copied().unwrap_or(0),
                r.mean_steps
            );
        }
        _ => {
            println!(
                "| SLE | regime | successes / trials | success rate | training episodes | mean steps |"
            );
            println!("|---|---|---|---|---|---|");
            println!(
                "| {sle} m × {sle} m | {} | {}/{} | {:.2} | {} | {:.1} |",
                r.sle_regime,
                r.successes,
                r.trials,
                r.success_rate,
                r.training_episodes,
                r.mean_steps
            );
        }
    }
}

/// The object, the robot and the sensing conditions of the run, on one line, unless they are
/// the paper's box and robot with ideal sensing.
fn print_pair(settings: &CellSettings) {
    let l = &settings.labels;
    if l != &tsd_sim::pair::labels_of(&EnvConfig::default()) {
        println!(
            "object {}, robot {}, sensing {}",
            l.object, l.robot, l.perturb
        );
    }
}

/// A map evaluation: the report, the cell's settings, the picture written (if any) and the
/// GIF (with `--gif`).
pub struct MapEval {
    /// The evaluation's report.
    pub report: EvalReport,
    /// The settings it ran with (the files of --decomp-config and --runner-config laid over).
    pub settings: CellSettings,
    /// The picture written.
    pub picture: Option<PathBuf>,
    /// The GIF written.
    pub gif: Option<tsd_sim::gif_out::GifNote>,
    /// The MCAP file written (with `--mcap`).
    pub mcap: Option<tsd_sim::mcap_out::McapRecord>,
}

/// Evaluate on a map with the cell's `settings` (the TOML files of `--decomp-config` and
/// `--runner-config` laid over them); writes the pictures and the GIF asked for.
pub fn eval_map(
    args: &EvalArgs,
    spec: &str,
    model: &Model,
    env_cfg: &EnvConfig,
    mut settings: CellSettings,
) -> Result<MapEval> {
    tsd_sim::check_trials(args.trials.unwrap_or(200), args.seed).context("--trials / --seed")?;
    let (map, start, goal) = load_map_and_task(spec, args.start, args.goal)?;
    let picture = picture_path(args, &map)?;
    settings.decomp = load_decomp_config(args.decomp_config.as_deref(), settings.decomp)?;
    let runner: RunnerConfig = overlay_toml(
        args.runner_config.as_deref(),
        settings.runner,
        "runner config",
    )?;
    runner
        .validate()
        .context("the runner settings are invalid")?;
    settings.runner = runner;
    let cell = settings.cell(&map, start, goal);
    let cfg = EvalConfig {
        trials: args.trials.unwrap_or(200),
        seed: args.seed,
        ..EvalConfig::default()
    };
    let plan = cell
        .plan()
        .with_context(|| format!("decomposing map {}", map.name))?;
    let net = &model.network;
    let report = cell
        .evaluate(
            &plan,
            env_cfg,
            || tsd_dqn::GreedyPolicy::new(net.clone()),
            &cfg,
        )
        .with_context(|| format!("evaluating on map {}", map.name))?;
    let with_plan = cell.dmax.is_some();
    if let Some(svg) = &args.svg {
        picture_of(&map, &plan, &report, with_plan)
            .save_svg(svg)
            .with_context(|| format!("writing {}", svg.display()))?;
    }
    if let Some(png) = &picture {
        picture_of(&map, &plan, &report, with_plan)
            .save_png(png, 1400)
            .with_context(|| format!("writing {}", png.display()))?;
    }
    let gif = map_gif(&args.gif, &cell, &plan, model, env_cfg, &cfg, &report)?;
    let mcap = map_mcap(&args.mcap, &cell, &plan, model, env_cfg, &cfg, &report)?;
    Ok(MapEval {
        report,
        settings,
        picture,
        gif,
        mcap,
    })
}

/// The PNG to write: `--png`; none with `--no-picture` or when only `--svg` is given; else
/// `out/eval_<map>.png` (`out/eval_<map>_no_tsd.png` with `--no-tsd`, so that the run without
/// decomposition does not overwrite the picture of the run with it), the folder out created.
fn picture_path(args: &EvalArgs, map: &Map) -> Result<Option<PathBuf>> {
    if args.no_picture {
        return Ok(None);
    }
    if args.png.is_some() || args.svg.is_some() {
        return Ok(args.png.clone());
    }
    // The default picture's folder is tsd's own: it is created, unlike a folder given.
    std::fs::create_dir_all("out").context("creating the folder out")?;
    // A map's name is free text: only its letters, digits, '-' and '_' make the file name.
    let stem: String = map
        .name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect();
    let suffix = if args.no_tsd { "_no_tsd" } else { "" };
    Ok(Some(PathBuf::from(format!("out/eval_{stem}{suffix}.png"))))
}

fn fmt_opt(v: Option<f64>) -> String {
    v.map(|x| format!("{x:.2} m")).unwrap_or_else(|| "-".into())
}

/// Print reports as the paper's table rows.
pub fn print_table(reports: &[EvalReport]) {
    println!("| map | L | d_max | successes / trials (rate) | object travel | robot travel | shortest path | mean steps | failures (collision / budget) |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for r in reports {
        println!(
            "| {} | {} m | {} | {}/{} ({:.2}) | {} | {} | {:.2} m | {:.0} | {} / {} |",
            r.map,
            r.sle_size,
            r.max_subgoal_distance
                .map(|d| format!("{d} m"))
                .unwrap_or_else(|| "no TSD".into()),
            r.successes,
            r.trials,
            r.success_rate,
            fmt_opt(r.mean_object_travel_m),
            fmt_opt(r.mean_robot_travel_m),
            r.shortest_path_m,
            r.mean_steps,
            r.failures.get("collision").copied().unwrap_or(0),
            r.failures.get("budget").copied().unwrap_or(0),
        );
    }
}
