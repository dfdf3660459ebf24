//! `tsd import-map`: convert a ROS map_server occupancy grid (YAML + PGM/PNG) to a map file.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use tsd_decomp::{load_ros_map, OccupancyGrid, RosImportConfig, Vec2};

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
    /// Erase obstacle specks smaller than this many m² (fill them as free) and list what was
    /// erased. Default: every occupied cell stays an obstacle (table and chair legs are one or
    /// two cells at 5 cm); 0.01 erases what the importer erased before (SLAM noise and legs).
    #[arg(long, value_name = "M2")]
    erase_specks_below: Option<f32>,
}

/// Run `tsd import-map`.
pub fn run(args: &ImportArgs) -> Result<()> {
    check_outputs(
        &[("--out", Some(args.out.as_path()))],
        &[("map_server YAML", args.input.as_path())],
    )?;
    let cfg = RosImportConfig {
        unknown_is_free: args.unknown_is_free,
        min_obstacle_area_m2: args.erase_specks_below.unwrap_or(0.0),
        ..RosImportConfig::default()
    };
    if let Some(a) = args.erase_specks_below {
        if !a.is_finite() || a < 0.0 {
            anyhow::bail!("--erase-specks-below {a}: must be an area in m², finite and >= 0");
        }
    }
    let erased_report = if cfg.min_obstacle_area_m2 > 0.0 {
        let grid = OccupancyGrid::load(&args.input)
            .with_context(|| format!("importing {}", args.input.display()))?;
        let hint = args.start.or(grid.task().map(|t| t.box_start));
        let region = grid
            .free_region(&cfg, hint)
            .with_context(|| format!("importing {}", args.input.display()))?;
        Some(region.erased_report(20).unwrap_or_else(|| {
            format!(
                "erased no obstacle speck (none below {} m²)",
                cfg.min_obstacle_area_m2
            )
        }))
    } else {
        None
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
    if let Some(r) = erased_report {
        println!("{r}");
    }
    Ok(())
}
