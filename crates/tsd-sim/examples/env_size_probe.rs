//! The resident memory of one SLE env: builds 1000 envs of the 6 m SLE, then resets each and
//! steps it 50 times, and prints the growth of the process's resident set per env after each
//! phase (Linux: `/proc/self/statm`).
//!
//! ```sh
//! cargo run --release -p tsd-sim --example env_size_probe
//! ```
#![allow(clippy::print_stdout)]

use tsd_sim::{EnvConfig, PushEnv};

fn resident_kb() -> u64 {
    let statm = std::fs::read_to_string("/proc/self/statm").expect("/proc/self/statm (Linux)");
    let pages: u64 = statm
        .split_whitespace()
        .nth(1)
        .and_then(|p| p.parse().ok())
        .expect("the resident field of statm");
    pages * 4
}

fn main() {
    const N: u64 = 1000;
    let before = resident_kb();
    let mut envs: Vec<PushEnv> = (0..N)
        .map(|_| PushEnv::sle(6.0, EnvConfig::default()).expect("the SLE builds"))
        .collect();
    let built = resident_kb();
    for (i, env) in (0u64..).zip(envs.iter_mut()) {
        env.reset(i).expect("reset");
        for a in 0..50 {
            let r = env.step(a % 5).expect("step");
            if r.terminated || r.truncated {
                env.reset(i + N).expect("reset");
            }
        }
    }
    let stepped = resident_kb();
    println!(
        "per env: {} KB built, {} KB after a reset and 50 steps",
        (built - before) / N,
        (stepped - before) / N
    );
}
