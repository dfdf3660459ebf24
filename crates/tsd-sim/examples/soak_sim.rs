//! Soak the simulator over the SLE and the bundled maps:
//! `cargo run --release -p tsd-sim --example soak_sim -- [STEPS] [SUBSTEPS] [SOLVER_ITERATIONS] [PREDICTION_M] [CONTACT_HZ] [DAMPING_RATIO]
//! [WALL_ZONE_M] [WALL_SUBSTEPS]`.

use tsd_decomp::Map;
use tsd_sim::{soak_with, EnvConfig};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let steps: u64 = args.first().map_or(Ok(1_000_000), |s| s.parse())?;
    let mut cfg = EnvConfig::default();
    if let Some(s) = args.get(1) {
        cfg.substeps = s.parse()?;
    }
    if let Some(s) = args.get(2) {
        cfg.physics.solver_iterations = s.parse()?;
    }
    if let Some(s) = args.get(3) {
        cfg.physics.prediction_distance_m = s.parse()?;
    }
    if let Some(s) = args.get(4) {
        cfg.physics.contact_frequency_hz = s.parse()?;
    }
    if let Some(s) = args.get(5) {
        cfg.physics.contact_damping_ratio = s.parse()?;
    }
    if let Some(s) = args.get(6) {
        cfg.physics.wall_zone_m = s.parse()?;
    }
    if let Some(s) = args.get(7) {
        cfg.physics.wall_substeps = s.parse()?;
    }
    let maps = Map::bundled_names()
        .into_iter()
        .map(Map::bundled)
        .collect::<Result<Vec<_>, _>>()?;
    let t = std::time::Instant::now();
    let report = soak_with(&maps, steps, 1, &cfg);
    #[allow(clippy::print_stdout)] // the example's output is its report
    {
        println!(
            "{} steps, {} episodes, {} violations in {:.1} s (substeps {}, solver iterations {})",
            report.steps,
            report.episodes,
            report.violation_count,
            t.elapsed().as_secs_f64(),
            cfg.substeps,
            cfg.physics.solver_iterations
        );
        for m in &report.maps {
            println!(
                "  {:16} steps {:8} episodes {:6} collisions {:6} successes {:4} truncations {:4} max robot overlap {:.4} m, max box overlap {:.4} m, violations {}",
                m.map, m.steps, m.episodes, m.collisions, m.successes, m.truncations,
                m.max_robot_overlap_m, m.max_box_overlap_m, m.violations
            );
        }
        for v in &report.violations {
            println!("  {v:?}");
        }
    }
    Ok(())
}
