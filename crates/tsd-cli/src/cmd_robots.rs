//! `tsd robots`: the built-in robot profiles (`--robot NAME`).

use anyhow::Result;
use clap::Args;
use tsd_sim::robot::RobotProfile;

/// Arguments of `tsd robots`.
#[derive(Args)]
pub struct RobotsArgs {
    /// Print one JSON object per profile (every field, with the five actions) instead of a
    /// table.
    #[arg(long)]
    json: bool,
}

/// Run `tsd robots`.
pub fn run(args: &RobotsArgs) -> Result<()> {
    let profiles = RobotProfile::builtins();
    if args.json {
        for p in &profiles {
            println!(
                "{}",
                serde_json::to_string(&tsd_sim::pair::RobotSummary::of(p))?
            );
        }
        return Ok(());
    }
    println!("| robot | footprint | mass | v / ω limits | actions' v / ω | lidar | range | beams (of samples) | control period |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for p in &profiles {
        let l = &p.lidar;
        println!(
            "| {} | {} | {} kg | {} m/s, {} rad/s | {} m/s, {} rad/s | {} ({} Hz) | {}–{} m | {} (of {}) | {} s |",
            p.name,
            p.footprint,
            p.mass_kg,
            p.max_v_mps,
            p.max_omega_radps,
            p.action_v(),
            p.action_omega(),
            l.model,
            l.rate_hz,
            l.min_range_m,
            l.max_range_m,
            l.beams,
            l.samples_per_scan,
            p.control_period_s
        );
    }
    println!("Any other base: a TOML profile file of the same fields, `--robot FILE.toml` (tsd robots --json shows them).");
    Ok(())
}
