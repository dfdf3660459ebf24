//! [`evaluate_greedy`]: a network's greedy episodes from given seeds, on a batch of
//! environments in lockstep (the trainer's evaluations and final test, `tsd eval`'s SLE
//! evaluation).

use tsd_sim::{AutoReset, BatchEnv, Environment};

use crate::{DqnError, EvalResult, QNetwork, Result};

/// Run `episodes` greedy episodes of `net` with seeds `seed_base + j` over `envs` in lockstep
/// (one batched forward per step, the envs stepped through [`BatchEnv`], with its helper
/// threads when `parallel`); an episode longer than `max_episode_steps` is cut. The envs are
/// lent to the batch and come back into `envs` in their order.
pub fn evaluate_greedy<E: Environment + 'static>(
    net: &QNetwork,
    envs: &mut Vec<E>,
    episodes: u64,
    seed_base: u64,
    max_episode_steps: u64,
    parallel: bool,
) -> Result<EvalResult> {
    let d = net.obs_dim();
    let n = envs.len().min(episodes.max(1) as usize);
    if n == 0 {
        return Err(DqnError::config(
            "num_envs",
            0,
            "evaluation needs an environment",
        ));
    }
    let a = envs[0].n_actions();
    if let Some(i) = envs[..n]
        .iter()
        .position(|e| e.obs_dim() != d || e.n_actions() != a)
    {
        return Err(DqnError::config(
            "envs",
            i,
            "an evaluation env differs from the network in obs_dim or from envs[0] in n_actions",
        ));
    }
    // The batch owns the envs while it runs (it moves them between threads); they go back
    // into `envs`, in order, whatever happens.
    let rest = envs.split_off(n);
    let mut batch = BatchEnv::new(std::mem::take(envs), AutoReset::Disabled)?;
    batch.set_step_limit(Some(max_episode_steps));
    if !parallel {
        batch.set_threads(1);
    }
    let result = run_greedy(net, &mut batch, episodes, seed_base);
    envs.extend(batch.into_envs());
    envs.extend(rest);
    result
}

/// [`evaluate_greedy`]'s episodes on a batch of `n ≤ episodes` envs.
fn run_greedy<E: Environment + 'static>(
    net: &QNetwork,
    batch: &mut BatchEnv<E>,
    episodes: u64,
    seed_base: u64,
) -> Result<EvalResult> {
    let d = net.obs_dim();
    let n = batch.len();
    let mut next_ep = 0u64;
    let mut next_seed = || {
        (next_ep < episodes).then(|| {
            next_ep += 1;
            seed_base + next_ep - 1
        })
    };
    let mut seeds: Vec<Option<u64>> = (0..n).map(|_| next_seed()).collect();
    let mut running: Vec<bool> = seeds.iter().map(Option::is_some).collect();
    batch.reset_envs(&seeds)?;
    let (mut done, mut successes, mut sum_ret, mut sum_len) = (0u64, 0u64, 0.0f64, 0u64);
    let mut actions = vec![0usize; n];
    let mut rows = Vec::with_capacity(n * d);
    let mut acts = Vec::with_capacity(n);
    while done < episodes {
        rows.clear();
        for i in (0..n).filter(|&i| running[i]) {
            rows.extend_from_slice(&batch.obs()[i * d..(i + 1) * d]);
        }
        acts.clear();
        acts.resize(rows.len() / d.max(1), 0);
        net.greedy_actions(&rows, &mut acts)?;
        for (i, &a) in (0..n).filter(|&i| running[i]).zip(&acts) {
            actions[i] = a;
        }
        batch.step(&actions)?;
        let mut any = false;
        for (i, out) in batch.outcomes().iter().enumerate() {
            seeds[i] = None;
            if !(out.active && out.ended()) {
                continue;
            }
            done += 1;
            successes += u64::from(out.success);
            sum_ret += out.episode_return;
            sum_len += out.episode_steps;
            seeds[i] = next_seed();
            running[i] = seeds[i].is_some();
            any |= running[i];
        }
        if any {
            batch.reset_envs(&seeds)?;
        }
    }
    let k = episodes.max(1) as f64;
    Ok(EvalResult {
        episodes,
        successes,
        success_rate: successes as f64 / k,
        mean_return: sum_ret / k,
        mean_length: sum_len as f64 / k,
    })
}
