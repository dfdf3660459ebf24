//! Where an env step's time goes on a map: the whole step, the physics alone, the lidar scan
//! alone, and a reset, each timed on its own with the same random actions (a diagnostic for
//! `tsd bench sim`; no test times anything).
//!
//! Times are this thread's CPU time (`/proc/thread-self/schedstat`), so other processes' load
//! on a shared machine does not count.
//!
//!     cargo run --release -p tsd-sim --example step_parts -- [sle6|MAP.toml] [STEPS] [OBJECT] [ROBOT]

/// This thread's CPU time, s (`/proc/thread-self/schedstat`: immune to other processes' load).
fn cpu() -> f64 {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").unwrap_or_default();
    s.split_whitespace()
        .next()
        .and_then(|x| x.parse::<f64>().ok())
        .unwrap_or(0.0)
        * 1e-9
}

/// A stopwatch of CPU time.
struct Instant(f64);

impl Instant {
    fn now() -> Instant {
        Instant(cpu())
    }
    fn elapsed(&self) -> Elapsed {
        Elapsed(cpu() - self.0)
    }
}

struct Elapsed(f64);

impl Elapsed {
    fn as_secs_f64(&self) -> f64 {
        self.0
    }
}

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tsd_decomp::Map;
use tsd_sim::{EnvConfig, Lidar, PushEnv};

#[allow(clippy::print_stdout)] // the example's output is its measurement
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let map = match args.get(1).map(String::as_str) {
        Some("sle6") | None => Map::square(6.0),
        Some(p) => Map::resolve(p).expect("a map"),
    };
    let steps: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(50_000);
    let mut cfg = EnvConfig::default();
    let pair = tsd_sim::Pair::resolve(
        args.get(3).map(String::as_str),
        args.get(4).map(String::as_str),
        None,
    )
    .expect("an object and a robot");
    pair.apply_env(&mut cfg);
    let mut env = PushEnv::on_map(map, cfg.clone()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let (mut resets, mut seed, mut wall_steps) = (0u64, 0u64, 0usize);
    env.reset(seed).unwrap();
    let t = Instant::now();
    for _ in 0..steps {
        let r = env.step(rng.random_range(0..5)).unwrap();
        wall_steps += usize::from(env.world().last_substeps() != env.world().substeps());
        if r.terminated || r.truncated {
            seed += 1;
            env.reset(seed).unwrap();
            resets += 1;
        }
    }
    let t_all = t.elapsed().as_secs_f64();
    let t = Instant::now();
    for k in 0..2000 {
        env.reset(1_000_000 + k).unwrap();
    }
    let t_reset = t.elapsed().as_secs_f64() * resets as f64 / 2000.0;
    let t_step = t_all - t_reset;
    // The physics alone: the same number of world steps from a fresh episode's state.
    env.reset(7).unwrap();
    let mut w =
        tsd_sim::World::new(env.map(), &cfg.physics, cfg.control_period_s, cfg.substeps).unwrap();
    let t = Instant::now();
    for k in 0..steps {
        if k % 50 == 0 {
            w.rebuild(env.world().robot_pose(), env.world().box_pose());
        }
        let (v, om) = cfg.actions[rng.random_range(0..5)];
        std::hint::black_box(w.step(v, om));
    }
    let t_physics = t.elapsed().as_secs_f64();
    // The lidar alone, from the last state, many times.
    let mut lidar = Lidar::new(cfg.n_rays, cfg.lidar_min_range_m, cfg.lidar_range_m, 0.0).unwrap();
    let mut out = vec![0.0; cfg.n_rays];
    let t = Instant::now();
    for _ in 0..steps {
        lidar.scan(env.world(), &mut out);
    }
    let t_lidar = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let mut near = 0;
    for _ in 0..steps {
        near += usize::from(env.world().box_near_wall());
        std::hint::black_box(env.world().robot_touches_wall());
    }
    let t_queries = t.elapsed().as_secs_f64();
    let us = |s: f64, n: f64| 1e6 * s / n.max(1.0);
    println!(
        "{} {}: {} segments; all {:.2} µs/step; step {:.2} µs (physics alone {:.2}); {:.1} % of steps near a wall; reset {:.1} µs ({} resets, one per {:.0} steps: {:.2} µs/step); lidar alone {:.2} µs; wall queries {:.2} µs ({near})",
        env.map().name,
        cfg.physics.object.spec_string(),
        env.map().wall_segments().len(),
        us(t_all, steps as f64),
        us(t_step, steps as f64),
        us(t_physics, steps as f64),
        100.0 * wall_steps as f64 / steps as f64,
        us(t_reset, resets as f64),
        resets,
        steps as f64 / resets.max(1) as f64,
        us(t_reset, steps as f64),
        us(t_lidar, steps as f64),
        us(t_queries, steps as f64),
    );
}
