//! Soak the simulator with every object and robot of issue 24's list, over the SLE and the
//! bundled maps:
//! `cargo run --release -p tsd-sim --example soak_pairs -- [STEPS_PER_PAIR] [SEED] [OBJECT,...] [ROBOT,...]`.
//!
//! Defaults: 1,000,000 steps per pair, seed 1, the objects `box:0.3`, `box:0.4`, `box:0.55`,
//! `rect:0.6x0.3`, `cylinder:0.4`, `box:0.5,mass=2.0` and the robots `paper`, `tb3_burger`,
//! `tb3_waffle_pi` (lists separated by `;`). Each pair's configuration is the default
//! `EnvConfig` with `tsd_sim::Pair::resolve(object, robot)` applied. One line per pair (and
//! one per map of it) is printed as soon as the pair is done, so a run cut short still reports
//! what it did.

use tsd_decomp::Map;
use tsd_sim::{soak_with, EnvConfig, Pair};

const OBJECTS: &str = "box:0.3;box:0.4;box:0.55;rect:0.6x0.3;cylinder:0.4;box:0.5,mass=2.0";
const ROBOTS: &str = "paper;tb3_burger;tb3_waffle_pi";

#[allow(clippy::print_stdout)] // the example's output is its report
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let steps: u64 = args.first().map_or(Ok(1_000_000), |s| s.parse())?;
    let seed: u64 = args.get(1).map_or(Ok(1), |s| s.parse())?;
    let objects = args.get(2).map_or(OBJECTS, String::as_str);
    let robots = args.get(3).map_or(ROBOTS, String::as_str);
    let maps = Map::bundled_names()
        .into_iter()
        .map(Map::bundled)
        .collect::<Result<Vec<_>, _>>()?;
    let mut failed = 0;
    for object in objects.split(';') {
        for robot in robots.split(';') {
            let pair = Pair::resolve(Some(object), Some(robot), None)?;
            let mut cfg = EnvConfig::default();
            pair.apply_env(&mut cfg);
            let t = std::time::Instant::now();
            let report = soak_with(&maps, steps, seed, &cfg);
            let secs = t.elapsed().as_secs_f64();
            let deepest = |f: fn(&tsd_sim::soak::MapSoak) -> f32| {
                report.maps.iter().map(f).fold(f32::MIN, f32::max)
            };
            println!(
                "{object:20} {robot:14} steps {} episodes {} violations {} max robot overlap {:.4} m max object overlap {:.4} m in {secs:.1} s ({:.0} steps/s) {}",
                report.steps,
                report.episodes,
                report.violation_count,
                deepest(|m| m.max_robot_overlap_m),
                deepest(|m| m.max_box_overlap_m),
                report.steps as f64 / secs,
                if report.passed() { "PASS" } else { "FAIL" },
            );
            for m in &report.maps {
                println!(
                    "    {:16} steps {:8} episodes {:6} collisions {:6} successes {:4} truncations {:4} robot overlap {:.4} m object overlap {:.4} m violations {}",
                    m.map, m.steps, m.episodes, m.collisions, m.successes, m.truncations,
                    m.max_robot_overlap_m, m.max_box_overlap_m, m.violations
                );
            }
            for v in &report.violations {
                println!("    {v:?}");
            }
            failed += usize::from(!report.passed());
        }
    }
    if failed > 0 {
        return Err(format!("{failed} pair(s) had violations").into());
    }
    Ok(())
}
