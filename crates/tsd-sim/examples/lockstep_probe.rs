//! What lockstep costs on this machine, with no batch code at all: two threads, each with 8 SLE
//! envs of its own (random actions, resets as episodes end), first free-running, then held
//! together by a spin barrier after every step of their 8 envs (what any batch that returns all
//! observations at once must do). Free-running, each thread's steps count over its own time,
//! as two processes' would: the ceiling of 16 envs on the two cores. In lockstep, with a
//! static split and no hand-off, the difference is the time one thread waits for the other
//! every step (its envs' slower steps, the host's jitter); `BatchEnv` balances that by
//! stealing envs.
//!
//! ```sh
//! cargo run --release -p tsd-sim --example lockstep_probe -- [ITERATIONS]
//! ```
//!
//! Prints five rounds of `free N  lockstep M  batch B` (env steps per second, both threads
//! together; `batch` is the same 16 envs through `BatchEnv` on 2 threads).
//! docs/results.md ("One batch stepper") compares them with `tsd bench sim`'s batch.
#![allow(clippy::print_stdout)]
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;
use tsd_sim::{AutoReset, BatchEnv, EnvConfig, PushEnv};

/// The same 16 envs through `BatchEnv` on 2 threads (the trainer's loop without learning).
fn batch(iters: u64) -> f64 {
    let envs: Vec<PushEnv> = (0..16)
        .map(|_| PushEnv::sle(6.0, EnvConfig::default()).unwrap())
        .collect();
    let mut b = BatchEnv::new(envs, AutoReset::Disabled).unwrap();
    b.set_threads(2);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut seed = 5_000_000u64;
    let first: Vec<Option<u64>> = (0..16).map(|i| Some(seed + i)).collect();
    seed += 16;
    b.reset_envs(&first).unwrap();
    let mut actions = vec![0usize; 16];
    let mut seeds = vec![None; 16];
    let t = Instant::now();
    for _ in 0..iters {
        for a in &mut actions {
            *a = rng.random_range(0..5);
        }
        b.step(&actions).unwrap();
        let mut any = false;
        for (s, o) in seeds.iter_mut().zip(b.outcomes()) {
            *s = o.ended().then(|| {
                seed += 1;
                seed
            });
            any |= s.is_some();
        }
        if any {
            b.reset_envs(&seeds).unwrap();
        }
    }
    (16 * iters) as f64 / t.elapsed().as_secs_f64()
}

/// Env steps per second of two threads with 8 envs each: free-running, each thread's steps
/// over its own time (as two processes); in lockstep, all steps over the slower one's time.
fn run(lockstep: bool, iters: u64) -> f64 {
    let counter = AtomicU64::new(0);
    let times: Vec<f64> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..2u64)
            .map(|k| {
                let counter = &counter;
                s.spawn(move || {
                    let mut envs: Vec<PushEnv> = (0..8)
                        .map(|_| PushEnv::sle(6.0, EnvConfig::default()).unwrap())
                        .collect();
                    let mut rng = ChaCha8Rng::seed_from_u64(k);
                    let mut seed = k * 1_000_000;
                    for e in &mut envs {
                        e.reset(seed).unwrap();
                        seed += 1;
                    }
                    let t = Instant::now();
                    for it in 0..iters {
                        for e in &mut envs {
                            let r = e.step(rng.random_range(0..5)).unwrap();
                            if r.terminated || r.truncated {
                                e.reset(seed).unwrap();
                                seed += 1;
                            }
                        }
                        if lockstep {
                            counter.fetch_add(1, Ordering::AcqRel);
                            while counter.load(Ordering::Acquire) < 2 * (it + 1) {
                                std::hint::spin_loop();
                            }
                        }
                    }
                    t.elapsed().as_secs_f64()
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    if lockstep {
        (16 * iters) as f64 / times.iter().copied().fold(0.0, f64::max)
    } else {
        times.iter().map(|t| (8 * iters) as f64 / t).sum()
    }
}

fn main() {
    let iters = std::env::args()
        .nth(1)
        .map_or(20_000, |a| a.parse().expect("ITERATIONS: a whole number"));
    for _ in 0..5 {
        println!(
            "free {:.0}  lockstep {:.0}  batch {:.0}",
            run(false, iters),
            run(true, iters),
            batch(iters)
        );
    }
}
