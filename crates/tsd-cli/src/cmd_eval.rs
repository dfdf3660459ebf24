//! `tsd eval`: greedy evaluation of a model, in the SLE (the paper's Table 3) or on a map with
//! or without task space decomposition (the paper's Tables 4 and 5).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use tsd_decomp::{decompose, DecompConfig, Map, Plan, Vec2};
use tsd_dqn::{evaluate_greedy, Model};
use tsd_sim::eval::defaults;
use tsd_sim::render::{Scene, Trajectory};
use tsd_sim::replay::SleWatch;
use tsd_sim::{evaluate_plan, EnvConfig, EvalConfig, EvalReport, PushEnv, RunnerConfig};

use crate::common::{
    check_outputs, load_decomp_config, load_map_and_task, load_model_of, parse_point,
    parse_positive, parse_trials,
};
use crate::eval_gif::{map_gif, sle_gif, sle_watch_seed, GifArgs, GifNote};

/// Arguments of `tsd eval`.
#[derive(Args)]
pub struct EvalArgs {
    /// A bundled map name (corridor, simple_polygon, complex_polygon, maze), a map file
    /// (TOML) or a ROS map_server YAML; without it the model is evaluated in its SLE.
    #[arg(long)]
    map: Option<String>,
    /// The model (safetensors); default: the shipped models/sle<L>.safetensors.
    #[arg(long)]
    model: Option<PathBuf>,
    /// SLE side L, m: picks the shipped model and the sub-task square size (default: the
    /// model's own, else 12).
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
    /// Seed of the first trial (trial i is seeded seed + i).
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
    /// out/eval_<map>.png (pass --no-picture to skip).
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
    /// re-planning, wall-safe actions) or `paper` (Algorithm 5 as published).
    #[arg(long, value_parser = ["paper", "buildings"], requires = "map")]
    runner: Option<String>,
    /// Runner settings (a TOML file of `RunnerConfig` fields, e.g. entry_radius_m, recovery,
    /// stall_steps, safety_margin_m) over the chosen runner.
    #[arg(long, requires = "map")]
    runner_config: Option<PathBuf>,
    /// Which shipped models: `buildings` (trained in the SLE's building regime,
    /// models/buildings<L>.safetensors) or `paper` (the empty SLE, models/sle<L>.safetensors).
    /// Default: see `tsd eval --help` in the README ("which model by default").
    #[arg(long, value_parser = ["paper", "buildings"], conflicts_with = "model")]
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
    gif: GifArgs,
}

/// Run `tsd eval`.
pub fn run(args: &EvalArgs) -> Result<()> {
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
        ],
        &inputs,
    )?;
    let default_trials = if args.map.is_some() { 200 } else { 100 };
    args.gif.check(args.trials.unwrap_or(default_trials))?;
    let sle_guess = args.sle_size.unwrap_or(defaults::SLE_SIZE_M);
    let family = if args.paper {
        "paper"
    } else {
        args.models.as_deref().unwrap_or(defaults::MODEL_FAMILY)
    };
    let (model, mut env_cfg) = load_model_of(args.model.as_deref(), family, sle_guess)?;
    if let Some(r) = args.sle_regime {
        env_cfg.sle_regime = r;
    }
    let sle = args.sle_size.unwrap_or(model.meta.sle_size_m);
    let warning = sle_warning(&model, sle);
    if let (Some(w), false) = (&warning, args.json) {
        eprintln!("warning: {w}");
    }
    match &args.map {
        None => eval_sle(args, &model, &env_cfg, sle, warning),
        Some(spec) => {
            let report = eval_map(args, spec, &model, &env_cfg, sle)?;
            if args.json {
                println!("{}", report_json(&report, &model, warning)?);
            } else {
                println!("model trained for L = {} m", model.meta.sle_size_m);
                print_table(std::slice::from_ref(&report.0));
                if let Some(p) = &report.1 {
                    println!("picture: {}", p.display());
                }
                if let Some(g) = &report.2 {
                    println!("{}", g.line());
                }
            }
            report.2.as_ref().map_or(Ok(()), GifNote::ensure_matches)
        }
    }
}

/// A model run at an L it was not trained for is a fair experiment, but the output says so.
fn sle_warning(model: &Model, sle: f32) -> Option<String> {
    (model.meta.sle_size_m != sle).then(|| {
        format!(
            "the model was trained for L = {} m and is run at L = {sle} m",
            model.meta.sle_size_m
        )
    })
}

fn report_json(report: &MapEval, model: &Model, warning: Option<String>) -> Result<String> {
    let mut v = serde_json::to_value(&report.0)?;
    if let Some(obj) = v.as_object_mut() {
        obj.remove("trial_results");
        obj.insert("model_sle_size".into(), model.meta.sle_size_m.into());
        obj.insert("warning".into(), warning.into());
        obj.insert(
            "picture".into(),
            serde_json::to_value(report.1.as_ref().map(|p| p.display().to_string()))?,
        );
        if let Some(g) = &report.2 {
            obj.insert("gif".into(), g.json());
        }
    }
    Ok(serde_json::to_string_pretty(&v)?)
}

/// The first seed of `tsd eval`'s SLE episodes (plus `--seed`): above the training run's
/// evaluation and test seeds.
const SLE_SEED_BASE: u64 = 2_000_000_000;

fn eval_sle(
    args: &EvalArgs,
    model: &Model,
    env_cfg: &EnvConfig,
    sle: f32,
    warning: Option<String>,
) -> Result<()> {
    let trials = args.trials.unwrap_or(100);
    if env_cfg.max_steps == 0 {
        anyhow::bail!(
            "model {}: its env_config has max_steps = 0 (no step limit), which an SLE evaluation needs",
            model.path.as_deref().map(|p| p.display().to_string()).unwrap_or_default()
        );
    }
    let seed_base = SLE_SEED_BASE
        .checked_add(args.seed)
        .filter(|b| b.checked_add(trials as u64 - 1).is_some())
        .with_context(|| {
            format!(
                "--seed {}: SLE episode j is seeded {SLE_SEED_BASE} + seed + j, so with {trials} trials the seed must be at most {}",
                args.seed,
                u64::MAX - SLE_SEED_BASE - (trials as u64 - 1)
            )
        })?;
    let n = trials.clamp(1, 16);
    let watch = sle_watch_seed(&args.gif, seed_base);
    let mut envs = (0..n)
        .map(|_| PushEnv::sle(sle, env_cfg.clone()).map(|e| SleWatch::new(e, watch, false)))
        .collect::<Result<Vec<_>, _>>()?;
    let t0 = std::time::Instant::now();
    let r = evaluate_greedy(
        &model.network,
        &mut envs,
        trials as u64,
        seed_base,
        env_cfg.max_steps as u64,
        true,
    )?;
    let wall_time_s = t0.elapsed().as_secs_f64();
    let evaluated = envs.iter().find_map(SleWatch::outcome);
    let gif = sle_gif(&args.gif, model, env_cfg, sle, seed_base, evaluated)?;
    let mut out = serde_json::json!({
        "sle_size": sle,
        "sle_regime": env_cfg.sle_regime.name(),
        "model_sle_size": model.meta.sle_size_m,
        "warning": warning,
        "model": model.path,
        "trials": r.episodes,
        "successes": r.successes,
        "success_rate": r.success_rate,
        "mean_return": r.mean_return,
        "mean_steps": r.mean_length,
        "seed_base": seed_base,
        "training_episodes": model.meta.episodes,
        "training_env_steps": model.meta.env_steps,
        "wall_time_s": wall_time_s,
    });
    if let (Some(g), Some(obj)) = (&gif, out.as_object_mut()) {
        obj.insert("gif".into(), g.json());
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!("model trained for L = {} m", model.meta.sle_size_m);
        println!(
            "| SLE | regime | successes / trials | success rate | training episodes | mean steps |"
        );
        println!("|---|---|---|---|---|---|");
        println!(
            "| {sle} m × {sle} m | {} | {}/{} | {:.2} | {} | {:.1} |",
            env_cfg.sle_regime.name(),
            r.successes,
            r.episodes,
            r.success_rate,
            model.meta.episodes,
            r.mean_length
        );
        if let Some(g) = &gif {
            println!("{}", g.line());
        }
    }
    gif.as_ref().map_or(Ok(()), GifNote::ensure_matches)
}

/// A map evaluation's report, the picture written (if any) and the GIF (with `--gif`).
pub type MapEval = (EvalReport, Option<PathBuf>, Option<GifNote>);

/// Evaluate on a map; returns the report, the picture written and the GIF, if any.
pub fn eval_map(
    args: &EvalArgs,
    spec: &str,
    model: &Model,
    env_cfg: &EnvConfig,
    sle: f32,
) -> Result<MapEval> {
    tsd_sim::check_trials(args.trials.unwrap_or(200), args.seed).context("--trials / --seed")?;
    let (map, start, goal) = load_map_and_task(spec, args.start, args.goal)?;
    let dmax = if args.no_tsd {
        None
    } else {
        Some(
            args.max_subgoal_distance
                .unwrap_or_else(|| defaults::max_subgoal_distance(sle)),
        )
    };
    let picture = if args.no_picture {
        None
    } else if args.png.is_some() || args.svg.is_some() {
        args.png.clone()
    } else {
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
        Some(PathBuf::from(format!("out/eval_{stem}.png")))
    };
    let base = if args.paper {
        DecompConfig::paper(sle, defaults::max_subgoal_distance(sle))
    } else {
        DecompConfig::default()
    };
    let decomp = load_decomp_config(args.decomp_config.as_deref(), base)?;
    let runner = if args.paper {
        RunnerConfig::paper()
    } else {
        RunnerConfig::named(args.runner.as_deref().unwrap_or("buildings"))?
    };
    let runner: RunnerConfig =
        crate::common::overlay_toml(args.runner_config.as_deref(), runner, "runner config")?;
    runner
        .validate()
        .context("the runner settings are invalid")?;
    let cell = EvalCell {
        map: &map,
        start,
        goal,
        sle,
        dmax,
        decomp: &decomp,
        runner: &runner,
    };
    let cfg = EvalConfig {
        trials: args.trials.unwrap_or(200),
        seed: args.seed,
        ..EvalConfig::default()
    };
    let (report, plan) = run_cell(&cell, model, env_cfg, &cfg)?;
    if let Some(svg) = &args.svg {
        picture_of(&map, &plan, &report, dmax.is_some())
            .save_svg(svg)
            .with_context(|| format!("writing {}", svg.display()))?;
    }
    if let Some(png) = &picture {
        picture_of(&map, &plan, &report, dmax.is_some())
            .save_png(png, 1400)
            .with_context(|| format!("writing {}", png.display()))?;
    }
    let gif = map_gif(&args.gif, &cell, &plan, model, env_cfg, &cfg, &report)?;
    Ok((report, picture, gif))
}

/// One cell of the paper's tables: a map and task, L, and d_max (`None`: without TSD).
pub struct EvalCell<'a> {
    /// The map.
    pub map: &'a Map,
    /// The box's start.
    pub start: Vec2,
    /// The goal.
    pub goal: Vec2,
    /// SLE side, m.
    pub sle: f32,
    /// d_max, m; `None` without decomposition.
    pub dmax: Option<f32>,
    /// The other decomposition settings.
    pub decomp: &'a DecompConfig,
    /// The sub-goal runner.
    pub runner: &'a RunnerConfig,
}

/// Decompose (always: the plan gives the shortest path, and the picture) and evaluate.
pub fn run_cell(
    cell: &EvalCell<'_>,
    model: &Model,
    env_cfg: &EnvConfig,
    cfg: &EvalConfig,
) -> Result<(EvalReport, Plan)> {
    let dcfg = cell_decomp(cell);
    let plan = decompose(cell.map, cell.start, cell.goal, &dcfg)
        .with_context(|| format!("decomposing map {}", cell.map.name))?;
    let net = model.network.clone();
    let cfg = EvalConfig {
        runner: cell.runner.clone(),
        ..cfg.clone()
    };
    let report = evaluate_plan(
        cell.map,
        &plan,
        &dcfg,
        cell.sle,
        cell.dmax,
        env_cfg,
        || tsd_dqn::GreedyPolicy::new(net.clone()),
        &cfg,
    )
    .with_context(|| format!("evaluating on map {}", cell.map.name))?;
    Ok((report, plan))
}

/// The decomposition settings of a cell: its L and d_max (L/2 without TSD, for the plan that
/// gives the shortest path and the picture) over its other settings.
pub fn cell_decomp(cell: &EvalCell<'_>) -> DecompConfig {
    DecompConfig {
        sle_size_m: cell.sle,
        max_subgoal_distance_m: cell.dmax.unwrap_or(cell.sle / 2.0),
        ..cell.decomp.clone()
    }
}

/// The picture of an evaluation: the map, the plan (with TSD), the box's trajectories.
pub fn picture_of<'a>(
    map: &'a Map,
    plan: &'a Plan,
    report: &EvalReport,
    with_plan: bool,
) -> SceneOwned<'a> {
    let trajectories = report
        .trial_results
        .iter()
        .map(|t| Trajectory {
            points: t.trajectory.clone(),
            success: t.success,
        })
        .collect();
    let title = format!(
        "{}: L = {} m, {}; {}/{} successes",
        map.name,
        report.sle_size,
        match report.max_subgoal_distance {
            Some(d) => format!("d_max = {d} m"),
            None => "without TSD".to_string(),
        },
        report.successes,
        report.trials
    );
    SceneOwned {
        map,
        plan: with_plan.then_some(plan),
        trajectories,
        title,
    }
}

/// A scene that owns its trajectories.
pub struct SceneOwned<'a> {
    map: &'a Map,
    plan: Option<&'a Plan>,
    trajectories: Vec<Trajectory>,
    title: String,
}

impl SceneOwned<'_> {
    fn scene(&self) -> Scene<'_> {
        let mut s = Scene::new(self.map)
            .with_trajectories(&self.trajectories)
            .with_title(self.title.clone());
        if let Some(p) = self.plan {
            s = s.with_plan(p);
        }
        s
    }

    /// Write the SVG.
    pub fn save_svg(&self, path: &Path) -> Result<()> {
        self.scene().save_svg(path)?;
        Ok(())
    }

    /// Write the PNG (its folder must exist).
    pub fn save_png(&self, path: &Path, width_px: u32) -> Result<()> {
        self.scene().save_png(path, width_px)?;
        Ok(())
    }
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
