//! `tsd import-map`: convert a ROS map_server occupancy grid (YAML + PGM/PNG) to a map file.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use tsd_decomp::{load_ros_map, RosImportConfig, Vec2};

use crate::common::{check_outputs, parse_point, write_atomic};

/// Arguments of `tsd import-map`.
#[derive(Args)]
pub struct ImportArgs {
    /// The map_server YAML file (its `image` is read relative to it).
    input: PathBuf,
    /// The map file (TOML) to write.
    #[arg(long)]
    out: PathBuf,
    /// The box's start (X,Y in metres, map frame): picks the free region and becomes the
    /// map's default task with --goal.
    #[arg(long, value_parser = parse_point, allow_hyphen_values = true)]
    start: Option<Vec2>,
    /// The goal (X,Y in metres, map frame).
    #[arg(long, value_parser = parse_point, allow_hyphen_values = true, requires = "start")]
    goal: Option<Vec2>,
    /// Treat unknown cells as free (default: as obstacles).
    #[arg(long)]
    unknown_is_free: bool,
}

/// Run `tsd import-map`.
pub fn run(args: &ImportArgs) -> Result<()> {
    check_outputs(
        &[("--out", Some(args.out.as_path()))],
        &[("map_server YAML", args.input.as_path())],
    )?;
    let cfg = RosImportConfig {
        unknown_is_free: args.unknown_is_free,
        ..RosImportConfig::default()
    };
    let t0 = std::time::Instant::now();
    let mut map = load_ros_map(&args.input, &cfg, args.start)
        .with_context(|| format!("importing {}", args.input.display()))?;
    let ms = t0.elapsed().as_secs_f64() * 1e3;
    if let (Some(s), Some(g)) = (args.start, args.goal) {
        map.task = Some(tsd_decomp::Task {
            box_start: s,
            goal: g,
        });
        map.validate()
            .with_context(|| format!("the task --start/--goal in {}", args.input.display()))?;
    }
    write_atomic(&args.out, map.to_toml_string().as_bytes())?;
    println!(
        "{} -> {}: boundary of {} points, {} obstacles, free area {:.2} m² ({:.0} ms)",
        args.input.display(),
        args.out.display(),
        map.boundary.points().len(),
        map.obstacles.len(),
        map.free_area(),
        ms
    );
    Ok(())
}
