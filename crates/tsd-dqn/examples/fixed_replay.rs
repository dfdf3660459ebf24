//! The paper preset's update on a fixed replay memory, for comparison with another framework
//! (`scripts/dqn_reference.py` does the same in PyTorch).
//!
//! ```sh
//! cargo run --release -p tsd-dqn --example fixed_replay -- CHECKPOINT STEPS TARGET_PERIOD [huber]
//! ```
//!
//! Reads a training checkpoint (its online network and replay memory), then runs `STEPS`
//! gradient steps of the `paper` preset's update (batch 512, MSE, lr 1e-3, γ 0.99, no double
//! DQN) with the target copied every `TARGET_PERIOD` steps; a fourth argument `huber` uses the
//! Huber loss (the Nature DQN's error clipping) instead of MSE. Minibatch row `k` of step `t` is
//! replay row `splitmix64(t · 512 + k) mod len`, so both frameworks see the same minibatches.
//! Prints one JSON line every 100 steps: step, loss, mean Q, and the parameters' sum and norm.
#![allow(clippy::print_stdout)]

use safetensors::SafeTensors;
use tsd_dqn::{Batch, DqnConfig, Learner, QNetwork};

fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn f32s(st: &SafeTensors<'_>, name: &str) -> Vec<f32> {
    let t = st.tensor(name).expect("tensor in the checkpoint");
    t.data()
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    assert!(
        args.len() == 4 || (args.len() == 5 && args[4] == "huber"),
        "usage: fixed_replay CHECKPOINT STEPS TARGET_PERIOD [huber]"
    );
    let bytes = std::fs::read(&args[1]).expect("read the checkpoint");
    let steps: u64 = args[2].parse().expect("STEPS");
    let period: u64 = args[3].parse().expect("TARGET_PERIOD");
    let (_, meta) = SafeTensors::read_metadata(&bytes).expect("header");
    let info: serde_json::Value = serde_json::from_str(
        meta.metadata().as_ref().expect("metadata")["tsd_checkpoint"].as_str(),
    )
    .expect("checkpoint JSON");
    let sizes: Vec<usize> = serde_json::from_value(info["sizes"].clone()).expect("sizes");
    let len = info["replay"]["len"].as_u64().expect("replay length") as usize;
    let st = SafeTensors::deserialize(&bytes).expect("tensors");
    let (obs, next_obs) = (f32s(&st, "replay.obs"), f32s(&st, "replay.next_obs"));
    let (rewards, dones) = (f32s(&st, "replay.rewards"), f32s(&st, "replay.dones"));
    let t = st.tensor("replay.actions").expect("actions");
    let actions: Vec<u32> = t
        .data()
        .chunks_exact(4)
        .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    let online = QNetwork::from_params(&sizes, f32s(&st, "online")).expect("network");
    let cfg = DqnConfig {
        target_network_frequency: period,
        huber: args.len() == 5,
        ..DqnConfig::paper()
    };
    let mut learner = Learner::new(online, &cfg);
    let (d, b) = (sizes[0], cfg.batch_size);
    let mut batch = Batch {
        size: b,
        obs: vec![0.0; b * d],
        next_obs: vec![0.0; b * d],
        actions: vec![0; b],
        rewards: vec![0.0; b],
        dones: vec![0.0; b],
    };
    for step in 0..steps {
        for k in 0..b {
            let i = (splitmix64(step * b as u64 + k as u64) % len as u64) as usize;
            batch.obs[k * d..(k + 1) * d].copy_from_slice(&obs[i * d..(i + 1) * d]);
            batch.next_obs[k * d..(k + 1) * d].copy_from_slice(&next_obs[i * d..(i + 1) * d]);
            batch.actions[k] = actions[i];
            batch.rewards[k] = rewards[i];
            batch.dones[k] = dones[i];
        }
        let s = learner.update(&batch).expect("update");
        if step % 100 == 99 || step == 0 {
            let p = learner.online().params();
            let sum: f64 = p.iter().map(|&x| f64::from(x)).sum();
            let norm: f64 = p
                .iter()
                .map(|&x| f64::from(x) * f64::from(x))
                .sum::<f64>()
                .sqrt();
            println!(
                "{{\"step\": {}, \"loss\": {}, \"mean_q\": {}, \"param_sum\": {sum}, \"param_norm\": {norm}}}",
                step + 1,
                s.loss,
                s.mean_q
            );
        }
    }
}
