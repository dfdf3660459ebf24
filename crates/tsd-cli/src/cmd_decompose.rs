//! `tsd decompose`: task space decomposition of a map (Algorithms 2–4).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use tsd_decomp::{
    decompose, default_max_subgoal_distance, DecompConfig, Map, Plan, Vec2, DEFAULT_SLE_SIZE_M,
};
use tsd_sim::render::Scene;

use crate::common::{
    check_outputs, load_decomp_config, load_map_and_task, parse_object, parse_point,
    parse_positive, parse_robot, write_atomic,
};

/// Arguments of `tsd decompose`.
#[derive(Args)]
pub struct DecomposeArgs {
    /// A bundled map name, a map file (TOML) or a ROS map_server YAML.
    #[arg(long)]
    map: String,
    /// SLE side L, m: the size of the sub-task squares (default 12 m, as `tsd eval` and
    /// `tsd.decompose`).
    #[arg(long, value_parser = parse_positive)]
    sle_size: Option<f32>,
    /// Maximum distance between consecutive sub-goals d_max, m (at most L/2; default
    /// min(L/2, 4), as `tsd eval` and `tsd.decompose`).
    #[arg(long, value_parser = parse_positive)]
    max_subgoal_distance: Option<f32>,
    /// The box's start (X,Y in metres) instead of the map's default task.
    #[arg(long, value_parser = parse_point, allow_hyphen_values = true)]
    start: Option<Vec2>,
    /// The goal (X,Y in metres) instead of the map's default task.
    #[arg(long, value_parser = parse_point, allow_hyphen_values = true)]
    goal: Option<Vec2>,
    /// The comfortable clearance the box's centre keeps from walls where there is room, m
    /// (default: half-diagonal + 0.1 m); below `min_clearance_m` (0.25 m) it is the minimum
    /// too, so the plan keeps it everywhere.
    #[arg(long, value_parser = parse_positive)]
    clearance: Option<f32>,
    /// The object the plan is for, whose size sets the clearances: box:SIDE, rect:LxW or
    /// cylinder:DIAMETER (m), optionally ,mass=KG,friction=MU (default: the paper's box:0.4).
    #[arg(long, value_name = "SPEC", value_parser = parse_object)]
    object: Option<String>,
    /// The robot pushing it: a built-in profile (paper, tb3_burger, tb3_waffle_pi) or a
    /// profile file (TOML); its footprint enters the clearances (default: paper).
    #[arg(long, value_name = "NAME|FILE", value_parser = parse_robot)]
    robot: Option<String>,
    /// Decomposition settings (a TOML file of `DecompConfig` fields); the flags override it.
    #[arg(long)]
    decomp_config: Option<PathBuf>,
    /// Print the plan as JSON.
    #[arg(long)]
    json: bool,
    /// Write the plan to this JSON file.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write a picture of the plan (SVG).
    #[arg(long)]
    svg: Option<PathBuf>,
    /// Write a picture of the plan (PNG).
    #[arg(long)]
    png: Option<PathBuf>,
}

/// Run `tsd decompose`.
pub fn run(args: &DecomposeArgs) -> Result<()> {
    let mut inputs = vec![("map file", Path::new(&args.map))];
    if let Some(c) = &args.decomp_config {
        inputs.push(("decomposition config", c.as_path()));
    }
    check_outputs(
        &[
            ("--out", args.out.as_deref()),
            ("--svg", args.svg.as_deref()),
            ("--png", args.png.as_deref()),
        ],
        &inputs,
    )?;
    let (map, start, goal) = load_map_and_task(&args.map, args.start, args.goal)?;
    let cfg = decomp_config(args)?;
    let t0 = std::time::Instant::now();
    let plan = decompose(&map, start, goal, &cfg)
        .with_context(|| format!("decomposing map {}", args.map))?;
    let ms = t0.elapsed().as_secs_f64() * 1e3;
    let json = serde_json::to_string_pretty(&plan)?;
    if let Some(out) = &args.out {
        write_atomic(out, json.as_bytes())?;
    }
    write_pictures(args, &map, &plan)?;
    if args.json {
        println!("{json}");
    } else {
        print_summary(&map, &plan, (start, goal), ms);
    }
    Ok(())
}

/// The decomposition settings: the clearances of `--object` and `--robot` (tsd-sim's
/// `PairArgs::decomp_config`), the file's (if any) over them, then L and d_max from the flags
/// or tsd-decomp's defaults (`DEFAULT_SLE_SIZE_M`, `default_max_subgoal_distance`), then
/// `--clearance`.
fn decomp_config(args: &DecomposeArgs) -> Result<DecompConfig> {
    let sle = args.sle_size.unwrap_or(DEFAULT_SLE_SIZE_M);
    let d_max = args
        .max_subgoal_distance
        .unwrap_or_else(|| default_max_subgoal_distance(sle));
    let pair = tsd_sim::pair::PairArgs {
        object: args.object.clone(),
        robot: args.robot.clone(),
        perturb: None,
    };
    let base = pair.decomp_config(DecompConfig {
        sle_size_m: sle,
        max_subgoal_distance_m: d_max,
        ..DecompConfig::default()
    })?;
    let mut cfg = DecompConfig {
        sle_size_m: sle,
        max_subgoal_distance_m: d_max,
        ..load_decomp_config(args.decomp_config.as_deref(), base)?
    };
    if let Some(c) = args.clearance {
        cfg.clearance_m = c;
        if c < cfg.min_clearance_m {
            cfg.min_clearance_m = c;
        }
    }
    Ok(cfg)
}

/// The `--svg` and `--png` pictures of the plan.
fn write_pictures(args: &DecomposeArgs, map: &Map, plan: &Plan) -> Result<()> {
    let scene = Scene::new(map).with_plan(plan).with_title(format!(
        "{}: L = {} m, d_max = {} m, {} sub-task spaces, {} sub-goals, path {:.1} m",
        map.name,
        plan.sle_size_m,
        plan.max_subgoal_distance_m,
        plan.subtask_spaces.len(),
        plan.subgoals.len(),
        plan.path_length_m
    ));
    if let Some(svg) = &args.svg {
        scene
            .save_svg(svg)
            .with_context(|| format!("writing {}", svg.display()))?;
    }
    if let Some(png) = &args.png {
        scene
            .save_png(png, 1400)
            .with_context(|| format!("writing {}", png.display()))?;
    }
    Ok(())
}

/// The plan of the task `start → goal` in words: one line, then the sub-goals.
fn print_summary(map: &Map, plan: &Plan, (start, goal): (Vec2, Vec2), ms: f64) {
    println!(
        "map {}: path {:.2} m from ({:.2}, {:.2}) to ({:.2}, {:.2}); {} midpoints, {} sub-task spaces, {} sub-goals (d_max {} m, L {} m); {:.1} ms",
        map.name,
        plan.path_length_m,
        start.x,
        start.y,
        goal.x,
        goal.y,
        plan.midpoints.len(),
        plan.subtask_spaces.len(),
        plan.subgoals.len(),
        plan.max_subgoal_distance_m,
        plan.sle_size_m,
        ms
    );
    for (i, g) in plan.subgoals.iter().enumerate() {
        println!("  sub-goal {:>2}: ({:.2}, {:.2})", i + 1, g[0], g[1]);
    }
}
