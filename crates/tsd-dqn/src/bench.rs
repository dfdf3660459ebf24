//! Speed measurements of the DQN, for `tsd bench dqn` and the docs: one gradient update at
//! the paper's shape ([`bench_update`]) and greedy acting ([`bench_act`]).
//!
//! Run them on a release build; figures are medians over `iters` repetitions after a warm-up.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tsd_sim::Policy;

use crate::model::GreedyPolicy;
use crate::replay::Batch;
use crate::{DqnConfig, Learner, QNetwork, ReplayBuffer, Result};

/// Observation length of the paper's environment (24 lidar rays + 8).
pub const PAPER_OBS_DIM: usize = 32;
/// Actions of the paper's environment.
pub const PAPER_N_ACTIONS: usize = 5;

/// Timing of one gradient update.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct UpdateBench {
    /// Updates timed (after warm-up).
    pub iters: usize,
    /// Minibatch size.
    pub batch_size: usize,
    /// Layer sizes `[obs_dim, hidden…, n_actions]`.
    pub sizes: Vec<usize>,
    /// Whether the update included the double-DQN forward of s′ through the online network.
    pub double_dqn: bool,
    /// Threads of the rayon pool (candle's matmul and the update's parallel parts).
    pub threads: usize,
    /// Median milliseconds per update (forward s, s′; TD loss; backward; Adam; target check).
    pub ms_per_update_median: f64,
    /// Mean milliseconds per update.
    pub ms_per_update_mean: f64,
    /// Fastest update, in milliseconds.
    pub ms_per_update_min: f64,
    /// Median milliseconds to sample one minibatch from the replay memory.
    pub ms_per_sample_median: f64,
    /// Median milliseconds of the backward + loss part alone (gradients, no Adam).
    pub ms_per_gradient_median: f64,
    /// CPU milliseconds (all threads, sampling included) per update: the work of one update,
    /// which other load on the machine does not inflate (Linux only; rayon's spinning
    /// threads count too, so with several threads it is an upper bound).
    pub cpu_ms_per_update: Option<f64>,
}

/// Timing of greedy acting.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ActBench {
    /// Layer sizes `[obs_dim, hidden…, n_actions]`.
    pub sizes: Vec<usize>,
    /// Median microseconds of one `act` (one observation).
    pub us_per_act: f64,
    /// Rows of the batched call.
    pub batch: usize,
    /// Median microseconds of one `act_batch` over `batch` observations.
    pub us_per_act_batch: f64,
    /// `us_per_act_batch / batch`.
    pub us_per_obs_in_batch: f64,
}

/// On-CPU time of every thread of this process so far, in milliseconds (Linux: the sum of
/// `/proc/self/task/*/schedstat`; `None` elsewhere). Unlike wall time it does not grow when
/// other processes take the cores, so it measures the work of an update on a shared machine.
pub fn process_cpu_ms() -> Option<f64> {
    let dir = std::fs::read_dir("/proc/self/task").ok()?;
    let mut ns = 0u64;
    for entry in dir.flatten() {
        let text = std::fs::read_to_string(entry.path().join("schedstat")).ok()?;
        ns += text.split_whitespace().next()?.parse::<u64>().ok()?;
    }
    Some(ns as f64 / 1e6)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        0.0
    } else {
        v[v.len() / 2]
    }
}

fn random_replay(cfg: &DqnConfig, obs_dim: usize, n_actions: usize) -> Result<ReplayBuffer> {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let n = cfg.buffer_size.min(20_000).max(cfg.batch_size);
    let mut rb = ReplayBuffer::new(n, obs_dim)?;
    let mut o = vec![0.0f32; obs_dim];
    let mut no = vec![0.0f32; obs_dim];
    for _ in 0..n {
        o.iter_mut().for_each(|x| *x = rng.random_range(0.0..1.0));
        no.iter_mut().for_each(|x| *x = rng.random_range(0.0..1.0));
        let a = rng.random_range(0..n_actions);
        let r = rng.random_range(-0.1..0.1);
        rb.push(&o, a, r, &no, rng.random_bool(0.01))?;
    }
    Ok(rb)
}

/// Time `iters` gradient updates at the paper's shape (32 → 4 × 256 → 5, batch 512) with
/// double DQN on (the more expensive variant) and the `paper` preset otherwise.
pub fn bench_update(iters: usize) -> Result<UpdateBench> {
    let cfg = DqnConfig {
        double_dqn: true,
        ..DqnConfig::paper()
    };
    bench_update_with(&cfg, PAPER_OBS_DIM, PAPER_N_ACTIONS, iters)
}

/// Time `iters` gradient updates of `cfg`'s network and batch size.
pub fn bench_update_with(
    cfg: &DqnConfig,
    obs_dim: usize,
    n_actions: usize,
    iters: usize,
) -> Result<UpdateBench> {
    cfg.validate()?;
    let iters = iters.max(1);
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let net = QNetwork::new(obs_dim, &cfg.hidden, n_actions, &mut rng)?;
    let mut learner = Learner::new(net, cfg);
    let rb = random_replay(cfg, obs_dim, n_actions)?;
    let mut batch = Batch::default();
    let warmup = 5.min(iters);
    let (mut upd, mut smp, mut grad) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..warmup {
        rb.sample_into(cfg.batch_size, &mut rng, &mut batch)?;
        learner.update(&batch)?;
    }
    let cpu0 = process_cpu_ms();
    for _ in 0..iters {
        rb.sample_into(cfg.batch_size, &mut rng, &mut batch)?;
        learner.update(&batch)?;
    }
    let cpu_ms_per_update = match (cpu0, process_cpu_ms()) {
        (Some(a), Some(b)) => Some((b - a) / iters as f64),
        _ => None,
    };
    for k in 0..warmup + iters {
        let t = Instant::now();
        rb.sample_into(cfg.batch_size, &mut rng, &mut batch)?;
        let ts = t.elapsed().as_secs_f64() * 1e3;
        let t = Instant::now();
        learner.update(&batch)?;
        let tu = t.elapsed().as_secs_f64() * 1e3;
        let t = Instant::now();
        learner.compute_gradients(&batch)?;
        let tg = t.elapsed().as_secs_f64() * 1e3;
        if k >= warmup {
            upd.push(tu);
            smp.push(ts);
            grad.push(tg);
        }
    }
    let mean = upd.iter().sum::<f64>() / upd.len() as f64;
    let min = upd.iter().copied().fold(f64::INFINITY, f64::min);
    Ok(UpdateBench {
        iters,
        batch_size: cfg.batch_size,
        sizes: learner.online().sizes().to_vec(),
        double_dqn: cfg.double_dqn,
        threads: rayon::current_num_threads(),
        ms_per_update_median: median(upd),
        ms_per_update_mean: mean,
        ms_per_update_min: min,
        ms_per_sample_median: median(smp),
        ms_per_gradient_median: median(grad),
        cpu_ms_per_update,
    })
}

/// Time greedy acting at the paper's shape: `act` on one observation and `act_batch` on
/// `batch` observations.
pub fn bench_act(iters: usize, batch: usize) -> Result<ActBench> {
    let iters = iters.max(1);
    let batch = batch.max(1);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let net = QNetwork::new(PAPER_OBS_DIM, &[256; 4], PAPER_N_ACTIONS, &mut rng)?;
    let sizes = net.sizes().to_vec();
    let mut policy = GreedyPolicy::new(net);
    let obs: Vec<f32> = (0..batch * PAPER_OBS_DIM)
        .map(|_| rng.random_range(0.0..1.0))
        .collect();
    let mut out = vec![0usize; batch];
    let mut one = Vec::with_capacity(iters);
    let mut many = Vec::with_capacity(iters);
    let mut sink = 0usize;
    for k in 0..iters + 5 {
        let row = &obs[(k % batch) * PAPER_OBS_DIM..(k % batch + 1) * PAPER_OBS_DIM];
        let t = Instant::now();
        sink = sink.wrapping_add(policy.act(row));
        let t1 = t.elapsed().as_secs_f64() * 1e6;
        let t = Instant::now();
        policy.act_batch(&obs, &mut out);
        let t2 = t.elapsed().as_secs_f64() * 1e6;
        sink = sink.wrapping_add(out[0]);
        if k >= 5 {
            one.push(t1);
            many.push(t2);
        }
    }
    std::hint::black_box(sink);
    let us_batch = median(many);
    Ok(ActBench {
        sizes,
        us_per_act: median(one),
        batch,
        us_per_act_batch: us_batch,
        us_per_obs_in_batch: us_batch / batch as f64,
    })
}

/// Where the time of one update goes (medians, milliseconds), each part timed alone.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct UpdateParts {
    /// Forward of s through the online network, activations kept (batch rows).
    pub ms_forward_train: f64,
    /// Forward of s′ through one network (no activations kept).
    pub ms_forward: f64,
    /// The hand-written backward pass (all layers).
    pub ms_backward: f64,
    /// One Adam step over all parameters, weight tensors rebuilt.
    pub ms_adam: f64,
    /// One matmul `[batch, 256] × [256, 256]`.
    pub ms_matmul_256: f64,
}

/// Time the parts of an update at the paper's shape and batch 512.
pub fn bench_update_parts(iters: usize) -> Result<UpdateParts> {
    use candle_core::{Device, Tensor};
    let cfg = DqnConfig::paper();
    let b = cfg.batch_size;
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut net = QNetwork::new(PAPER_OBS_DIM, &cfg.hidden, PAPER_N_ACTIONS, &mut rng)?;
    let obs: Vec<f32> = (0..b * PAPER_OBS_DIM)
        .map(|_| rng.random_range(0.0..1.0))
        .collect();
    let x = Tensor::from_slice(&obs, (b, PAPER_OBS_DIM), &Device::Cpu)?;
    let h = Tensor::ones((b, 256), candle_core::DType::F32, &Device::Cpu)?;
    let w = Tensor::ones((256, 256), candle_core::DType::F32, &Device::Cpu)?;
    let delta: Vec<f32> = (0..b * PAPER_N_ACTIONS)
        .map(|_| rng.random_range(-0.01..0.01))
        .collect();
    let mut grads = vec![0.0f32; net.num_params()];
    let mut adam = crate::Adam::new(net.num_params(), 1e-3, 0.9, 0.999, 1e-8);
    let (mut ft, mut f, mut bw, mut ad, mut mm) = (vec![], vec![], vec![], vec![], vec![]);
    for k in 0..iters.max(1) + 3 {
        let t = Instant::now();
        let acts = net.forward_train(&x)?;
        let t_ft = t.elapsed().as_secs_f64() * 1e3;
        let t = Instant::now();
        let _q = net.forward(&x)?;
        let t_f = t.elapsed().as_secs_f64() * 1e3;
        let d = Tensor::from_slice(&delta, (b, PAPER_N_ACTIONS), &Device::Cpu)?;
        let t = Instant::now();
        net.backward(&acts, d, &mut grads)?;
        let t_b = t.elapsed().as_secs_f64() * 1e3;
        let t = Instant::now();
        net.update_params(|p| adam.step(p, &grads))?;
        let t_a = t.elapsed().as_secs_f64() * 1e3;
        let t = Instant::now();
        let _m = h.matmul(&w)?;
        let t_m = t.elapsed().as_secs_f64() * 1e3;
        if k >= 3 {
            ft.push(t_ft);
            f.push(t_f);
            bw.push(t_b);
            ad.push(t_a);
            mm.push(t_m);
        }
    }
    Ok(UpdateParts {
        ms_forward_train: median(ft),
        ms_forward: median(f),
        ms_backward: median(bw),
        ms_adam: median(ad),
        ms_matmul_256: median(mm),
    })
}
