//! Prints the start of episodes (the placement after a reset, the observation, and the state
//! after a few fixed steps) as f32 bit patterns, for checking that a change leaves the
//! placement rules and the episodes bit-for-bit the same: run it before and after, and `diff`.
//!
//! ```text
//! cargo run --release -p tsd-sim --example dump_resets -- [REPO_ROOT] > resets.txt
//! ```
//!
//! Covers the SLE's empty and building regimes at several sides, random resets on the bundled
//! maps and the building floors, and the transport placement of each map's task.

// An example's job is to print what it found.
#![allow(clippy::print_stdout)]

use std::fmt::Write as _;
use std::path::PathBuf;

use tsd_decomp::{Map, RosImportConfig};
use tsd_sim::{EnvConfig, PushEnv, SleRegime, StepInfo, Vec2};

/// The bits of an f32.
fn b(x: f32) -> String {
    format!("{:08x}", x.to_bits())
}

/// The bits of a point.
fn p(v: Vec2) -> String {
    format!("{},{}", b(v.x), b(v.y))
}

/// An episode's state as text.
fn info_text(i: &StepInfo) -> String {
    format!(
        "robot {} {} box {} {} goal {} steps {} end {:?}",
        p(i.robot_pos),
        b(i.robot_heading_rad),
        p(i.box_pos),
        b(i.box_yaw_rad),
        p(i.goal),
        i.steps,
        i.end
    )
}

/// The episode after a reset (or its error), its observation and 12 fixed steps.
fn episode_text(env: &mut PushEnv, started: tsd_sim::Result<()>) -> String {
    let mut s = String::new();
    if let Err(e) = started {
        let _ = writeln!(s, "  error {e}");
        return s;
    }
    let _ = writeln!(s, "  start {}", info_text(&env.info()));
    let obs: Vec<String> = env.obs().iter().map(|x| b(*x)).collect();
    let _ = writeln!(s, "  obs {}", obs.join(" "));
    for k in 0..12 {
        if env.needs_reset() {
            break;
        }
        match env.step([0, 0, 1, 0, 2, 3][k % 6]) {
            Ok(r) => {
                let _ = writeln!(s, "  step {} {}", b(r.reward), info_text(&r.info));
            }
            Err(e) => {
                let _ = writeln!(s, "  step error {e}");
                break;
            }
        }
    }
    s
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| ".".into()));
    for regime in [SleRegime::Empty, SleRegime::Buildings] {
        for size in [3.0f32, 6.0, 8.0, 12.0] {
            let cfg = EnvConfig {
                sle_regime: regime,
                ..EnvConfig::default()
            };
            let mut env = PushEnv::sle(size, cfg)?;
            for seed in 0..40u64 {
                println!("sle {} {size} seed {seed}", regime.name());
                let r = env.reset(seed).map(|_| ());
                print!("{}", episode_text(&mut env, r));
            }
        }
    }
    let mut maps: Vec<Map> = Map::bundled_names()
        .into_iter()
        .map(Map::bundled)
        .collect::<Result<_, _>>()?;
    let mut floors: Vec<PathBuf> = std::fs::read_dir(root.join("maps/buildings"))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|f| f.extension().and_then(|e| e.to_str()) == Some("yaml"))
        .collect();
    floors.sort();
    for f in &floors {
        match tsd_decomp::load_ros_map(f, &RosImportConfig::default(), None) {
            Ok(m) => maps.push(m),
            Err(e) => println!("floor {}: load error {e}", f.display()),
        }
    }
    for map in maps {
        let name = map.name.clone();
        let task = map.task;
        let mut env = PushEnv::on_map(map, EnvConfig::default())?;
        for seed in 0..8u64 {
            println!("map {name} reset seed {seed}");
            let r = env.reset(seed).map(|_| ());
            print!("{}", episode_text(&mut env, r));
        }
        if let Some(t) = task {
            // Toward the goal and toward a point 1 m off the start (the first sub-goal).
            for (k, first) in [t.goal, t.box_start + Vec2::new(1.0, 0.3)]
                .into_iter()
                .enumerate()
            {
                for seed in 0..8u64 {
                    println!("map {name} transport {k} seed {seed}");
                    let r = env.place_for_transport(t.box_start, first, seed);
                    print!("{}", episode_text(&mut env, r));
                }
            }
        }
    }
    Ok(())
}
