//! The simulator benchmark: env steps per second, single-threaded and batched on all cores.
//!
//! Both runs use the SLE, random actions and resets on episode end (their cost is included);
//! the batch runs `n_envs` envs with NEXT_STEP autoreset through [`BatchEnv`] on rayon's global
//! pool. A benchmark measures; no test times anything.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::{AutoReset, BatchEnv, EnvConfig, PushEnv, Result};

/// Parameters of [`bench_sim`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimBenchConfig {
    /// Side of the SLE, m.
    pub sle_size_m: f32,
    /// Steps of the single-env run.
    pub single_steps: u64,
    /// Envs of the batch run.
    pub n_envs: usize,
    /// Env steps of the batch run, in total over the envs.
    pub batch_steps: u64,
    /// The environment.
    pub env: EnvConfig,
    /// Seed of the actions and the episodes.
    pub seed: u64,
}

impl Default for SimBenchConfig {
    fn default() -> Self {
        SimBenchConfig {
            sle_size_m: 6.0,
            single_steps: 200_000,
            n_envs: 16,
            batch_steps: 400_000,
            env: EnvConfig::default(),
            seed: 0,
        }
    }
}

/// The figures of [`bench_sim`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimBench {
    /// Env steps per second, one env on one thread.
    pub steps_per_s_single: f64,
    /// Microseconds per env step, one env on one thread.
    pub us_per_step_single: f64,
    /// Env steps per second, the batch on all threads.
    pub steps_per_s_batch: f64,
    /// Envs in the batch.
    pub n_envs: usize,
    /// Rayon threads used by the batch.
    pub threads: usize,
    /// Steps of the single run.
    pub single_steps: u64,
    /// Episodes of the single run.
    pub single_episodes: u64,
    /// Fraction of the single run's steps taken with the box near a wall (`wall_substeps`).
    pub wall_step_fraction: f64,
    /// Env steps of the batch run.
    pub batch_steps: u64,
    /// Lidar beams.
    pub n_rays: usize,
    /// SLE side, m.
    pub sle_size_m: f32,
}

/// Run the benchmark.
pub fn bench_sim(cfg: &SimBenchConfig) -> Result<SimBench> {
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut env = PushEnv::sle(cfg.sle_size_m, cfg.env.clone())?;
    let n_actions = cfg.env.n_actions();
    let mut episodes = 1;
    env.reset(cfg.seed)?;
    let mut wall_steps = 0u64;
    let t = Instant::now();
    for _ in 0..cfg.single_steps {
        let r = env.step(rng.random_range(0..n_actions))?;
        wall_steps += u64::from(env.world().last_substeps() != env.world().substeps());
        if r.terminated || r.truncated {
            env.reset(cfg.seed.wrapping_add(episodes))?;
            episodes += 1;
        }
    }
    let single_s = t.elapsed().as_secs_f64().max(1e-9);

    let n_envs = cfg.n_envs.max(1);
    let envs = (0..n_envs)
        .map(|_| PushEnv::sle(cfg.sle_size_m, cfg.env.clone()))
        .collect::<Result<Vec<_>>>()?;
    let mut batch = BatchEnv::new(envs, AutoReset::NextStep)?;
    batch.reset(cfg.seed)?;
    let iterations = cfg.batch_steps.div_ceil(n_envs as u64);
    let mut actions = vec![0usize; n_envs];
    let t = Instant::now();
    for _ in 0..iterations {
        for a in &mut actions {
            *a = rng.random_range(0..n_actions);
        }
        batch.step(&actions)?;
    }
    let batch_s = t.elapsed().as_secs_f64().max(1e-9);
    let batch_steps = iterations * n_envs as u64;
    Ok(SimBench {
        steps_per_s_single: cfg.single_steps as f64 / single_s,
        us_per_step_single: single_s * 1e6 / cfg.single_steps.max(1) as f64,
        steps_per_s_batch: batch_steps as f64 / batch_s,
        n_envs,
        threads: rayon::current_num_threads(),
        single_steps: cfg.single_steps,
        single_episodes: episodes,
        wall_step_fraction: wall_steps as f64 / cfg.single_steps.max(1) as f64,
        batch_steps,
        n_rays: cfg.env.n_rays,
        sle_size_m: cfg.sle_size_m,
    })
}
