//! The simulator benchmark: env steps per second of one env, and of the batch stepper the
//! trainer uses ([`BatchEnv`]) on one thread and on several, measured in the same run; and what
//! building an env and resetting it cost.
//!
//! Every run uses the SLE (or the given map: random placements over the whole map, as the
//! soak's) and random actions, and resets episodes as they end (their cost is included). The
//! batch runs are the trainer's loop without the learning: step every env, then reset the envs
//! whose episode ended with fresh seeds ([`AutoReset::Disabled`] and [`BatchEnv::reset_envs`]).
//! A fourth run gives the ceiling of the batch in the same sitting: the same number of envs,
//! split into `threads` groups, each group stepped by its own thread with no hand-off and no
//! wait between the threads (what independent processes get; on a shared VM the second vCPU
//! is not always a whole core). With `n_envs == threads` it is one env per thread, the
//! cores' own ceiling; with more envs per thread it also holds their caches' share. The four runs alternate for
//! `rounds` rounds and the fastest round of each is reported, so that a burst of load on a
//! shared machine hits all four alike. Resets are also timed on
//! their own, one by one on the single env: a reset draws a placement (with the map's
//! geometry) and rebuilds the rapier world, whose rebuild alone is timed too. A benchmark
//! measures; no test times anything.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use tsd_decomp::Map;

use crate::{AutoReset, BatchEnv, EnvConfig, PushEnv, Result, World};

/// Parameters of [`bench_sim`].
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimBenchConfig {
    /// Side of the SLE, m (when no map is given).
    pub sle_size_m: f32,
    /// The map the envs run on instead of the SLE (not part of the serialised form: a map is
    /// given by the caller, e.g. `tsd bench sim --map`).
    #[serde(skip)]
    pub map: Option<Map>,
    /// Steps of the single-env run, in total over the rounds.
    pub single_steps: u64,
    /// Envs of the batch runs.
    pub n_envs: usize,
    /// Env steps of each batch run, in total over the envs and the rounds.
    pub batch_steps: u64,
    /// Threads of the parallel batch run (the calling thread included); 0: rayon's pool
    /// size, at least 2.
    pub threads: usize,
    /// Rounds of the four runs (at least 1); the fastest round of each is reported.
    pub rounds: u32,
    /// Resets timed on their own (and as many world rebuilds).
    pub resets: u64,
    /// The environment.
    pub env: EnvConfig,
    /// Seed of the actions and the episodes.
    pub seed: u64,
}

impl Default for SimBenchConfig {
    fn default() -> Self {
        SimBenchConfig {
            sle_size_m: 6.0,
            map: None,
            single_steps: 200_000,
            n_envs: 16,
            batch_steps: 400_000,
            threads: 0,
            rounds: 3,
            resets: 1000,
            env: EnvConfig::default(),
            seed: 0,
        }
    }
}

/// The figures of [`bench_sim`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimBench {
    /// The map the envs ran on (`sle6` for the 6 m SLE).
    pub map: String,
    /// Wall segments of the map (the edges of its boundary and obstacles).
    pub wall_segments: usize,
    /// Obstacles of the map (at a building regime's SLE: of the last layout drawn).
    pub obstacles: usize,
    /// The pushed object (its spec string, e.g. `cylinder:0.4`).
    pub object: String,
    /// The robot's footprint.
    pub robot_footprint: String,
    /// Whether every sensing condition was off.
    pub sensing_off: bool,
    /// Milliseconds to build one env on the map (map validation, the wall polyline and its
    /// tree, the rapier world).
    pub ms_env_build: f64,
    /// Resets timed on their own.
    pub resets: u64,
    /// Mean microseconds per reset (placement drawn, world rebuilt, first observation).
    pub us_per_reset_mean: f64,
    /// Median microseconds per reset.
    pub us_per_reset_median: f64,
    /// The slowest reset, microseconds.
    pub us_per_reset_max: f64,
    /// Median microseconds of a rapier world rebuild alone (what every reset does after its
    /// placement is drawn).
    pub us_per_world_rebuild_median: f64,
    /// Env steps per second, one env on one thread.
    pub steps_per_s_single: f64,
    /// Microseconds per env step, one env on one thread.
    pub us_per_step_single: f64,
    /// Env steps per second, the batch on one thread.
    pub steps_per_s_batch_1_thread: f64,
    /// Microseconds per env step, the batch on one thread.
    pub us_per_step_batch_1_thread: f64,
    /// Env steps per second, the batch on `threads` threads.
    pub steps_per_s_batch: f64,
    /// Microseconds per batch step (all envs), the batch on `threads` threads.
    pub us_per_batch_step: f64,
    /// The batch on one thread against the single env (1: the same cost per env step).
    pub ratio_1_thread: f64,
    /// The batch on `threads` threads against the single env.
    pub speedup: f64,
    /// Env steps per second of the batch's envs split into `threads` groups, each stepped by
    /// its own thread with no hand-off or wait between them: the ceiling of the batch now.
    pub steps_per_s_independent: f64,
    /// That ceiling against the single env (2.0 on two whole cores with one env each).
    pub speedup_independent: f64,
    /// The batch on `threads` threads against that ceiling (`speedup / speedup_independent`):
    /// what stepping in lockstep costs (the hand-offs, and the wait for the last env).
    pub batch_efficiency: f64,
    /// Envs in the batch.
    pub n_envs: usize,
    /// Threads of the parallel batch run.
    pub threads: usize,
    /// Rounds run (the fastest of each run is reported).
    pub rounds: u32,
    /// Steps of the single run.
    pub single_steps: u64,
    /// Episodes of the single run.
    pub single_episodes: u64,
    /// Fraction of the single run's steps taken with the box near a wall (`wall_substeps`).
    pub wall_step_fraction: f64,
    /// Env steps of each batch run.
    pub batch_steps: u64,
    /// Lidar beams.
    pub n_rays: usize,
    /// SLE side, m (the configuration's; unused when the envs ran on a map).
    pub sle_size_m: f32,
}

/// What the reset round measured, microseconds.
struct ResetTimes {
    mean: f64,
    median: f64,
    max: f64,
    rebuild_median: f64,
}

fn median(xs: &mut [f64]) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs.get(xs.len() / 2).copied().unwrap_or(0.0)
}

/// Time `n` resets of `env` one by one, then `n` rebuilds of a world of the same map with the
/// bodies where the last reset put them.
fn reset_round(env: &mut PushEnv, n: u64, next_seed: &mut u64) -> Result<ResetTimes> {
    let n = n.max(1);
    let mut times = Vec::with_capacity(n as usize);
    for _ in 0..n {
        let t = Instant::now();
        env.reset(*next_seed)?;
        times.push(t.elapsed().as_secs_f64() * 1e6);
        *next_seed += 1;
    }
    let mean = times.iter().sum::<f64>() / times.len() as f64;
    let max = times.iter().copied().fold(0.0, f64::max);
    let median_reset = median(&mut times);
    let cfg = env.config();
    let mut world = World::new(env.map(), &cfg.physics, cfg.control_period_s, cfg.substeps)?;
    let robot = env.world().robot_pose();
    let object = env.world().box_pose();
    let mut rebuilds = Vec::with_capacity(n as usize);
    for _ in 0..n {
        let t = Instant::now();
        world.rebuild(robot, object);
        rebuilds.push(t.elapsed().as_secs_f64() * 1e6);
    }
    Ok(ResetTimes {
        mean,
        median: median_reset,
        max,
        rebuild_median: median(&mut rebuilds),
    })
}

/// What one round of single envs counted.
struct SingleRound {
    seconds: f64,
    episodes: u64,
    wall_steps: u64,
}

/// `sweeps` steps of every env of `envs` in turn (random actions, resets as episodes end) on
/// the calling thread, with no batch code: the single-env run is this with one env.
fn single_round(
    envs: &mut [PushEnv],
    rng: &mut ChaCha8Rng,
    sweeps: u64,
    next_seed: &mut u64,
) -> Result<SingleRound> {
    let n_actions = envs.first().map_or(1, |e| e.config().n_actions());
    let (mut episodes, mut wall_steps) = (0, 0u64);
    for env in envs.iter_mut() {
        env.reset(*next_seed)?;
        *next_seed += 1;
    }
    let t = Instant::now();
    for _ in 0..sweeps {
        for env in envs.iter_mut() {
            let r = env.step(rng.random_range(0..n_actions))?;
            wall_steps += u64::from(env.world().last_substeps() != env.world().substeps());
            if r.terminated || r.truncated {
                env.reset(*next_seed)?;
                *next_seed += 1;
                episodes += 1;
            }
        }
    }
    Ok(SingleRound {
        seconds: t.elapsed().as_secs_f64().max(1e-9),
        episodes,
        wall_steps,
    })
}

/// The batch's envs split into `threads` groups, each stepped by its own thread for `sweeps`
/// sweeps with no hand-off or wait between the threads, started together; the env steps per
/// second of all of them, each thread's steps over its own time (so a slower core counts for
/// what it did, as with independent processes).
fn independent_round(envs: &mut [PushEnv], threads: usize, seed: u64, sweeps: u64) -> Result<f64> {
    let per = envs.len().div_ceil(threads.max(1)).max(1);
    let results: Vec<(usize, Result<f64>)> = std::thread::scope(|scope| {
        let handles: Vec<_> = envs
            .chunks_mut(per)
            .enumerate()
            .map(|(k, group)| {
                scope.spawn(move || {
                    let stream = seed ^ 0x9E37_79B9_7F4A_7C15u64.wrapping_mul(k as u64 + 1);
                    let mut rng = ChaCha8Rng::seed_from_u64(stream);
                    let mut next_seed = stream;
                    let round = single_round(group, &mut rng, sweeps, &mut next_seed);
                    (group.len(), round.map(|r| r.seconds))
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
            .collect()
    });
    let mut rate = 0.0;
    for (n, r) in results {
        rate += (n as u64 * sweeps) as f64 / r?;
    }
    Ok(rate)
}

/// One round of the trainer's loop over `batch` without learning; its seconds.
fn batch_round(
    batch: &mut BatchEnv<PushEnv>,
    rng: &mut ChaCha8Rng,
    iterations: u64,
    next_seed: &mut u64,
) -> Result<f64> {
    let n = batch.len();
    let n_actions = batch.n_actions();
    let mut actions = vec![0usize; n];
    let mut seeds = vec![None; n];
    let first: Vec<Option<u64>> = (0..n as u64).map(|i| Some(*next_seed + i)).collect();
    *next_seed += n as u64;
    batch.reset_envs(&first)?;
    let t = Instant::now();
    for _ in 0..iterations {
        for a in &mut actions {
            *a = rng.random_range(0..n_actions);
        }
        batch.step(&actions)?;
        let mut any = false;
        for (s, o) in seeds.iter_mut().zip(batch.outcomes()) {
            *s = o.ended().then(|| {
                *next_seed += 1;
                *next_seed
            });
            any |= s.is_some();
        }
        if any {
            batch.reset_envs(&seeds)?;
        }
    }
    Ok(t.elapsed().as_secs_f64().max(1e-9))
}

/// The most threads [`bench_sim`] starts (the calling thread included).
pub const MAX_BENCH_THREADS: usize = 256;

/// Run the benchmark. A zero round, env or step count, or more than [`MAX_BENCH_THREADS`]
/// threads, is a [`crate::SimError::BadConfig`].
pub fn bench_sim(cfg: &SimBenchConfig) -> Result<SimBench> {
    let bad = |name: &str, value: String, problem: String| crate::SimError::BadConfig {
        name: name.into(),
        value,
        problem,
    };
    for (name, n) in [
        ("rounds", u64::from(cfg.rounds)),
        ("n_envs", cfg.n_envs as u64),
        ("single_steps", cfg.single_steps),
        ("batch_steps", cfg.batch_steps),
    ] {
        if n == 0 {
            return Err(bad(name, "0".into(), "must be at least 1".into()));
        }
    }
    if cfg.threads > MAX_BENCH_THREADS {
        return Err(bad(
            "threads",
            cfg.threads.to_string(),
            format!("at most {MAX_BENCH_THREADS} threads (0: rayon's pool size)"),
        ));
    }
    let rounds = cfg.rounds;
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let make_env = || match &cfg.map {
        Some(map) => PushEnv::on_map(map.clone(), cfg.env.clone()),
        None => PushEnv::sle(cfg.sle_size_m, cfg.env.clone()),
    };
    let t = Instant::now();
    let mut env = make_env()?;
    let ms_env_build = t.elapsed().as_secs_f64() * 1e3;
    let n_envs = cfg.n_envs;
    let threads = match cfg.threads {
        0 => rayon::current_num_threads().max(2),
        t => t,
    };
    let make_batch = |threads: usize| -> Result<BatchEnv<PushEnv>> {
        let envs = (0..n_envs)
            .map(|_| make_env())
            .collect::<Result<Vec<_>>>()?;
        let mut b = BatchEnv::new(envs, AutoReset::Disabled)?;
        b.set_threads(threads);
        Ok(b)
    };
    let mut lone = (0..n_envs)
        .map(|_| make_env())
        .collect::<Result<Vec<_>>>()?;
    let mut serial = make_batch(1)?;
    let mut parallel = make_batch(threads)?;
    let single_per_round = cfg.single_steps.div_ceil(u64::from(rounds)).max(1);
    let iterations = (cfg.batch_steps.div_ceil(n_envs as u64)).div_ceil(u64::from(rounds));
    let iterations = iterations.max(1);
    let mut seed = cfg.seed;
    let resets = reset_round(&mut env, cfg.resets, &mut seed)?;
    let (mut single_s, mut serial_s, mut parallel_s) = (f64::MAX, f64::MAX, f64::MAX);
    let mut independent_rate = 0.0f64;
    let (mut episodes, mut wall_steps) = (0, 0);
    for _ in 0..rounds {
        let r = single_round(
            std::slice::from_mut(&mut env),
            &mut rng,
            single_per_round,
            &mut seed,
        )?;
        single_s = single_s.min(r.seconds);
        episodes += r.episodes;
        wall_steps += r.wall_steps;
        serial_s = serial_s.min(batch_round(&mut serial, &mut rng, iterations, &mut seed)?);
        parallel_s = parallel_s.min(batch_round(&mut parallel, &mut rng, iterations, &mut seed)?);
        let round_seed = rng.random::<u64>();
        independent_rate = independent_rate.max(independent_round(
            &mut lone, threads, round_seed, iterations,
        )?);
    }
    let batch_steps = iterations * n_envs as u64;
    let single_rate = single_per_round as f64 / single_s;
    let serial_rate = batch_steps as f64 / serial_s;
    let parallel_rate = batch_steps as f64 / parallel_s;
    let single_steps = single_per_round * u64::from(rounds);
    Ok(SimBench {
        map: env.map().name.clone(),
        wall_segments: env.map().wall_segments().len(),
        obstacles: env.map().obstacles.len(),
        object: cfg.env.physics.object.spec_string(),
        robot_footprint: cfg.env.physics.robot_footprint.to_string(),
        sensing_off: cfg.env.sensing.is_off(),
        ms_env_build,
        resets: cfg.resets.max(1),
        us_per_reset_mean: resets.mean,
        us_per_reset_median: resets.median,
        us_per_reset_max: resets.max,
        us_per_world_rebuild_median: resets.rebuild_median,
        steps_per_s_single: single_rate,
        us_per_step_single: 1e6 / single_rate,
        steps_per_s_batch_1_thread: serial_rate,
        us_per_step_batch_1_thread: 1e6 / serial_rate,
        steps_per_s_batch: parallel_rate,
        us_per_batch_step: parallel_s * 1e6 / iterations as f64,
        ratio_1_thread: serial_rate / single_rate,
        speedup: parallel_rate / single_rate,
        steps_per_s_independent: independent_rate,
        speedup_independent: independent_rate / single_rate,
        batch_efficiency: parallel_rate / independent_rate,
        n_envs,
        threads,
        rounds,
        single_steps,
        single_episodes: episodes,
        wall_step_fraction: wall_steps as f64 / single_steps as f64,
        batch_steps: batch_steps * u64::from(rounds),
        n_rays: cfg.env.n_rays,
        sle_size_m: cfg.sle_size_m,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each bad count is refused by name before any env is built; none is clamped.
    #[test]
    fn zero_counts_and_too_many_threads_are_refused_by_name() {
        let with = |edit: fn(&mut SimBenchConfig)| {
            let mut c = SimBenchConfig::default();
            edit(&mut c);
            c
        };
        let cases = [
            ("rounds", with(|c| c.rounds = 0)),
            ("n_envs", with(|c| c.n_envs = 0)),
            ("single_steps", with(|c| c.single_steps = 0)),
            ("batch_steps", with(|c| c.batch_steps = 0)),
            ("threads", with(|c| c.threads = MAX_BENCH_THREADS + 1)),
        ];
        for (name, cfg) in cases {
            match bench_sim(&cfg) {
                Err(crate::SimError::BadConfig { name: got, .. }) => assert_eq!(got, name),
                other => panic!("{name}: expected a BadConfig error, got {other:?}"),
            }
        }
    }
}
