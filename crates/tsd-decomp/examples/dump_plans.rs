//! Prints every midpoint and sub-goal of plans on the bundled maps (and on synthetic floors
//! large enough to be planned coarse-to-fine) as f32 bit patterns, for checking that a change
//! leaves the planner's output bit-for-bit the same: run it before and after, and `diff`.
//!
//! ```text
//! cargo run --release -p tsd-decomp --example dump_plans -- [REPO_ROOT] > plans.txt
//! ```
//!
//! Per map: its default task and a few deterministic random tasks, with the default and the
//! paper's configuration, through [`Decomposer::plan`]; and the coarse-to-fine chain
//! ([`coarse::coarse_chain`], 0.2 m coarse cells) of the same tasks, so the coarse route is
//! exercised on small maps too. `TSD_DUMP_NO_FLOORS=1` skips the synthetic floors (slow).

// An example's job is to print what it found.
#![allow(clippy::print_stdout)]

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use tsd_decomp::{
    coarse, load_ros_map, DecompConfig, Decomposer, Map, Plan, RosImportConfig, Vec2,
};

#[path = "../tests/support/floor.rs"]
mod floor;

/// The bits of a point.
fn bits(p: [f32; 2]) -> String {
    format!("{:08x},{:08x}", p[0].to_bits(), p[1].to_bits())
}

/// One plan (or its error) as text.
fn plan_text(r: &tsd_decomp::Result<Plan>) -> String {
    let mut s = String::new();
    match r {
        Ok(p) => {
            let _ = writeln!(s, "  length {:08x}", p.path_length_m.to_bits());
            let _ = writeln!(s, "  midpoints {}", p.midpoints.len());
            for m in &p.midpoints {
                let _ = writeln!(s, "   m {}", bits(*m));
            }
            for c in &p.midpoint_clearance_m {
                let _ = write!(s, " {:08x}", c.to_bits());
            }
            let _ = writeln!(s);
            let _ = writeln!(s, "  subgoals {}", p.subgoals.len());
            for (i, g) in p.subgoals.iter().enumerate() {
                let _ = writeln!(s, "   g {} {:?}", bits(*g), p.subgoal_role(i));
            }
            let _ = writeln!(s, "  spaces {}", p.subtask_spaces.len());
            for t in &p.subtask_spaces {
                let _ = writeln!(
                    s,
                    "   s {} {:08x} {:?} {:?}",
                    bits(t.center),
                    t.yaw_rad.to_bits(),
                    t.midpoint_range,
                    t.subgoal_range
                );
            }
            let _ = writeln!(s, "  passages {:?}", p.passages);
        }
        Err(e) => {
            let _ = writeln!(s, "  error {e:?}");
        }
    }
    s
}

/// A deterministic pseudo-random number in [0, 1).
fn lcg(state: &mut u64) -> f32 {
    *state = state
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*state >> 40) as f32) / (1u64 << 24) as f32
}

/// The default task of `map` (if any) and `extra` random tasks between free points with some
/// clearance.
fn tasks(map: &Map, extra: usize, seed: u64) -> Vec<(Vec2, Vec2)> {
    let mut out: Vec<(Vec2, Vec2)> = map.task.iter().map(|t| (t.box_start, t.goal)).collect();
    let (lo, hi) = map.bounds();
    let mut state = seed;
    let free_point = |state: &mut u64| -> Option<Vec2> {
        for _ in 0..2000 {
            let p = lo + (hi - lo) * Vec2::new(lcg(state), lcg(state));
            if map.is_free(p) && map.distance_to_walls(p) >= 0.45 {
                return Some(p);
            }
        }
        None
    };
    for _ in 0..extra {
        if let (Some(a), Some(b)) = (free_point(&mut state), free_point(&mut state)) {
            out.push((a, b));
        }
    }
    out
}

/// Print the plans of `map` at 0.05 m cells: its tasks ([`tasks`], `extra` random ones) with
/// three configurations (the default, the paper's, a smaller L), and with `coarse_too` the
/// coarse-to-fine chain of each on a map that is not coarse already.
fn dump_map(label: &str, map: &Map, extra: usize, coarse_too: bool) {
    let configs = [
        ("default", DecompConfig::new(12.0, 4.0)),
        ("paper", DecompConfig::paper(12.0, 4.0)),
        ("small", DecompConfig::new(8.0, 2.0)),
    ];
    let d = match Decomposer::new(map, 0.05) {
        Ok(d) => d,
        Err(e) => {
            println!("map {label}: decomposer error {e:?}");
            return;
        }
    };
    println!("map {label} coarse={}", d.is_coarse());
    let seed = label
        .bytes()
        .fold(17u64, |h, b| h.wrapping_mul(31) ^ b as u64);
    for (k, (start, goal)) in tasks(map, extra, seed).into_iter().enumerate() {
        for (name, cfg) in &configs {
            println!(
                " task {k} {} -> {} cfg {name}",
                bits([start.x, start.y]),
                bits([goal.x, goal.y])
            );
            print!("{}", plan_text(&d.plan(start, goal, cfg)));
        }
        if coarse_too && !d.is_coarse() {
            let Some(cm) = coarse::coarse_cell_m(map) else {
                continue;
            };
            let cf = coarse::coarse_field(map, 0.2f32.max(cm));
            for (name, cfg) in &configs {
                let mc = cfg.midpoint_config();
                let r = coarse::coarse_chain(map, &cf, d.walls(), 0.05, start, goal, &mc);
                println!(" task {k} coarse_chain cfg {name}");
                match r {
                    Ok(c) => {
                        for p in &c.points {
                            println!("   c {}", bits([p.x, p.y]));
                        }
                        println!("   len {:08x}", c.length_m.to_bits());
                    }
                    Err(e) => println!("  error {e:?}"),
                }
            }
        }
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| ".".into()));
    let mut files: Vec<PathBuf> = Vec::new();
    for dir in ["maps", "maps/test", "maps/buildings", "maps/ros"] {
        let mut here: Vec<PathBuf> = std::fs::read_dir(root.join(dir))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
                let ext = p.extension().and_then(|e| e.to_str()).unwrap_or("");
                (ext == "yaml" || (ext == "toml" && !name.ends_with(".decomp.toml")))
                    && !name.starts_with("invalid_")
            })
            .collect();
        here.sort();
        files.extend(here);
    }
    for f in &files {
        let label = f.strip_prefix(&root).unwrap_or(f).display().to_string();
        let map = if f.extension().and_then(|e| e.to_str()) == Some("yaml") {
            load_ros_map(Path::new(f), &RosImportConfig::default(), None)
        } else {
            Map::load(f)
        };
        match map {
            Ok(map) => dump_map(&label, &map, 6, true),
            Err(e) => println!("map {label}: load error {e:?}"),
        }
    }
    if std::env::var("TSD_DUMP_NO_FLOORS").is_err() {
        let floors = [
            (
                "floor25",
                floor::synthetic_floor(25, &[1.0, 0.8, 1.2, 0.9], 1),
            ),
            ("floor21_doors", floor::synthetic_floor(21, &[0.8], 3)),
            ("floor21_gaps", floor::synthetic_floor(21, &[0.45], 3)),
            (
                "floor50",
                floor::synthetic_floor(50, &[1.0, 0.8, 1.2, 0.9], 1),
            ),
        ];
        for (label, map) in &floors {
            dump_map(label, map, 1, false);
        }
        let mut map = Map::square(260.0);
        map.name = "gap_and_door".into();
        map.obstacles = vec![
            tsd_decomp::Polygon::rect(Vec2::new(129.9, 0.3), Vec2::new(130.1, 129.775)),
            tsd_decomp::Polygon::rect(Vec2::new(129.9, 130.225), Vec2::new(130.1, 169.5)),
            tsd_decomp::Polygon::rect(Vec2::new(129.9, 170.5), Vec2::new(130.1, 259.7)),
        ];
        map.obstacle_names = vec!["a".into(), "b".into(), "c".into()];
        map.task = Some(tsd_decomp::Task {
            box_start: Vec2::new(20.0, 130.0),
            goal: Vec2::new(240.0, 130.0),
        });
        dump_map("gap_and_door", &map, 0, false);
    }
    Ok(())
}
