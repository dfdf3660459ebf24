//! The step cost of each object shape and robot footprint, and the cost of the robot–wall
//! query alone:
//! `cargo run --release -p tsd-sim --example bench_pairs -- [SINGLE_STEPS] [OBJECT;...] [ROBOT;...]`.
//!
//! For each pair: `tsd_sim::bench_sim` on one thread (the default 6 m SLE, the pair applied to
//! the default `EnvConfig` with `tsd_sim::Pair`), its single-env steps per second; then the
//! time of one `World::robot_touches_wall` with the robot at 400 poses across a 6 m square
//! (a 20 × 20 grid from 0.1 to 5.61 m; a fifth of them within 0.2 m of a wall). Figures on a shared machine move
//! by several per cent between runs: compare pairs within one run.

use tsd_decomp::Map;
use tsd_sim::{bench_sim, EnvConfig, Pair, SimBenchConfig, Vec2, World};

#[allow(clippy::print_stdout)] // the example's output is its measurement
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let steps: u64 = args.first().map_or(Ok(20_000), |s| s.parse())?;
    let objects = args
        .get(1)
        .map_or("box:0.4;rect:0.6x0.3;cylinder:0.4", String::as_str);
    let robots = args.get(2).map_or("paper;tb3_waffle_pi", String::as_str);
    println!("object               robot          steps/s (1 env)  ns per robot_touches_wall");
    for object in objects.split(';') {
        for robot in robots.split(';') {
            let pair = Pair::resolve(Some(object), Some(robot), None)?;
            let mut env = EnvConfig::default();
            pair.apply_env(&mut env);
            let cfg = SimBenchConfig {
                single_steps: steps,
                batch_steps: 1_000,
                n_envs: 1,
                threads: 1,
                rounds: 3,
                resets: 10,
                env: env.clone(),
                ..SimBenchConfig::default()
            };
            let b = bench_sim(&cfg)?;
            let mut w = World::new(&Map::square(6.0), &env.physics, 0.2, 1)?;
            w.set_box_pose(Vec2::new(5.5, 5.5), 0.0);
            let poses: Vec<(Vec2, f32)> = (0..400)
                .map(|i| {
                    let x = 0.1 + 0.29 * (i % 20) as f32;
                    let y = 0.1 + 0.29 * (i / 20) as f32;
                    (Vec2::new(x, y), i as f32 * 0.37)
                })
                .collect();
            let reps = 500;
            let mut touching = 0usize;
            let t = std::time::Instant::now();
            for _ in 0..reps {
                for &(p, h) in &poses {
                    w.set_robot_pose(p, h);
                    touching += usize::from(std::hint::black_box(w.robot_touches_wall()));
                }
            }
            let ns = t.elapsed().as_secs_f64() * 1e9 / (reps * poses.len()) as f64;
            println!(
                "{object:20} {robot:14} {:15.0}  {ns:8.1} ({} of {} poses touching)",
                b.steps_per_s_single,
                touching / reps,
                poses.len()
            );
        }
    }
    Ok(())
}
