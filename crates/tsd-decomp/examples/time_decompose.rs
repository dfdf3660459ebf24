//! Times task space decomposition of maps' default tasks and prints the plan's figures.
//!
//! ```text
//! cargo run --release -p tsd-decomp --example time_decompose -- [--sle L] [--dmax D]
//!     [--runs N] [--plan-out DIR] [MAP ...]
//! ```
//!
//! `MAP` is a bundled name or a path (default: every bundled map). With `--plan-out`, each
//! plan is written as `DIR/NAME.json`.

// An example's job is to print its measurements.
#![allow(clippy::print_stdout)]

use std::time::Instant;

use tsd_decomp::{DecompConfig, Decomposer, Map};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut cfg = DecompConfig::default();
    let mut runs = 20usize;
    let mut out: Option<String> = None;
    let mut maps: Vec<String> = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--sle" => cfg.sle_size_m = args.next().ok_or("--sle needs a value")?.parse()?,
            "--dmax" => {
                cfg.max_subgoal_distance_m = args.next().ok_or("--dmax needs a value")?.parse()?
            }
            "--runs" => runs = args.next().ok_or("--runs needs a value")?.parse()?,
            "--plan-out" => out = Some(args.next().ok_or("--plan-out needs a value")?),
            _ => maps.push(a),
        }
    }
    if maps.is_empty() {
        maps = Map::bundled_names().iter().map(|s| s.to_string()).collect();
    }
    for name in &maps {
        let map = Map::resolve(name)?;
        let task = map.task.ok_or("the map has no default task")?;
        let mut times = Vec::with_capacity(runs);
        let mut grid_times = Vec::with_capacity(runs);
        let mut plan = None;
        for _ in 0..runs.max(1) {
            let t = Instant::now();
            let d = Decomposer::new(&map, cfg.cell_m)?;
            grid_times.push(t.elapsed().as_secs_f64() * 1e3);
            let p = d.plan(task.box_start, task.goal, &cfg)?;
            times.push(t.elapsed().as_secs_f64() * 1e3);
            plan = Some(p);
        }
        grid_times.sort_by(f64::total_cmp);
        let plan = plan.expect("at least one run");
        times.sort_by(f64::total_cmp);
        let min_clearance = plan
            .midpoint_clearance_m
            .iter()
            .cloned()
            .fold(f32::INFINITY, f32::min);
        println!(
            "{:<16} path {:7.2} m  midpoints {:4}  spaces {:3}  subgoals {:3}  min clearance {:.3} m  \
             decompose median {:6.2} ms (min {:.2}, max {:.2}, {} runs; grid median {:.2} ms)",
            map.name,
            plan.path_length_m,
            plan.midpoints.len(),
            plan.subtask_spaces.len(),
            plan.subgoals.len(),
            min_clearance,
            times[times.len() / 2],
            times[0],
            times[times.len() - 1],
            times.len(),
            grid_times[grid_times.len() / 2]
        );
        if let Some(dir) = &out {
            std::fs::create_dir_all(dir)?;
            let path = format!("{dir}/{}.json", map.name);
            std::fs::write(&path, serde_json::to_string(&plan)?)?;
        }
    }
    Ok(())
}
