//! What lockstep costs on this machine, with no batch code at all: two threads, each with 8 SLE
//! envs of its own (random actions, resets as episodes end), first free-running, then held
//! together by a spin barrier after every step of their 8 envs (what any batch that returns all
//! observations at once must do). Their ratio is the ceiling of a lockstep batch of 16 on two
//! threads with a static split and no hand-off: the difference is the time one thread waits for
//! the other every step (its envs' slower steps, the host's jitter).
//!
//! ```sh
//! cargo run --release -p tsd-sim --example lockstep_probe -- [ITERATIONS]
//! ```
//!
//! Prints three rounds of `free N  lockstep M` (env steps per second, both threads together).
//! docs/results.md ("One batch stepper") compares them with `tsd bench sim`'s batch.
#![allow(clippy::print_stdout)]
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;
use tsd_sim::{EnvConfig, PushEnv};

fn run(lockstep: bool, iters: u64) -> f64 {
    let counter = AtomicU64::new(0);
    let t = Instant::now();
    std::thread::scope(|s| {
        for k in 0..2u64 {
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
            });
        }
    });
    (16 * iters) as f64 / t.elapsed().as_secs_f64()
}

fn main() {
    let iters = std::env::args()
        .nth(1)
        .map_or(20_000, |a| a.parse().expect("ITERATIONS: a whole number"));
    for _ in 0..3 {
        println!(
            "free {:.0}  lockstep {:.0}",
            run(false, iters),
            run(true, iters)
        );
    }
}
