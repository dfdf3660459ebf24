//! The acting half of the trainer ([`Actor`]): one ε-greedy step of every training
//! environment, its transitions through the n-step returns into a [`Sink`], and the resets of
//! the episodes that ended.

use std::time::Instant;

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use tsd_sim::{BatchEnv, Environment};

use crate::counters::{epsilon_at, next_train_seed};
use crate::network::argmax;
use crate::nstep::NStep;
use crate::seeds::greedy_episode;
use crate::sink::Sink;
use crate::{Counters, DqnConfig, QNetwork, Result, Timings};

/// An episode that ended in a vector step.
pub(crate) struct Finished {
    /// (return, success, length).
    pub(crate) summary: (f64, bool, u64),
    /// Training episodes finished, this one included.
    pub(crate) episode: u64,
}

/// Reset environment `i` of `envs` into a new training episode from `seeds[i]` where it is
/// `Some`, and remember the seed.
pub(crate) fn start_episodes<E: Environment + 'static>(
    envs: &mut BatchEnv<E>,
    episode_seeds: &mut [u64],
    seeds: &[Option<u64>],
) -> Result<()> {
    envs.reset_envs(seeds)?;
    for (kept, seed) in episode_seeds.iter_mut().zip(seeds) {
        if let Some(seed) = seed {
            *kept = *seed;
        }
    }
    Ok(())
}

/// The acting half of a trainer: the training environments, the exploration stream and the
/// counters, borrowed so that it can run beside the learner.
pub(crate) struct Actor<'a, E: Environment + 'static> {
    pub(crate) cfg: &'a DqnConfig,
    pub(crate) envs: &'a mut BatchEnv<E>,
    pub(crate) obs: &'a mut Vec<f32>,
    pub(crate) actions: &'a mut Vec<usize>,
    pub(crate) reset_seeds: &'a mut Vec<Option<u64>>,
    pub(crate) episode_seeds: &'a mut Vec<u64>,
    pub(crate) act_rng: &'a mut ChaCha8Rng,
    pub(crate) counters: &'a mut Counters,
    pub(crate) timings: &'a mut Timings,
    pub(crate) obs_dim: usize,
    pub(crate) n_actions: usize,
    /// The network acting (the online network, or in overlapped mode its copy from the
    /// start of the round).
    pub(crate) net: &'a QNetwork,
    /// The n-step returns in the making.
    pub(crate) nstep: &'a mut NStep,
}

impl<E: Environment + 'static> Actor<'_, E> {
    /// One step of every training environment with the ε-greedy actions of `self.net`; the transitions
    /// go to `sink` in environment order; returns the episodes that finished.
    pub(crate) fn step(&mut self, sink: &mut Sink<'_>) -> Result<Vec<Finished>> {
        let n = self.envs.len();
        let d = self.obs_dim;
        let t0 = Instant::now();
        let eps = epsilon_at(self.cfg, self.counters);
        self.obs.copy_from_slice(self.envs.obs());
        let mut greedy = vec![false; n];
        for ((g, a), &seed) in greedy
            .iter_mut()
            .zip(self.actions.iter_mut())
            .zip(self.episode_seeds.iter())
        {
            let eps = if greedy_episode(self.cfg.greedy_episodes, seed) {
                0.0
            } else {
                eps
            };
            if self.act_rng.random::<f32>() < eps {
                *a = self.act_rng.random_range(0..self.n_actions);
            } else {
                *g = true;
            }
        }
        if greedy.iter().any(|&g| g) {
            let mut q = vec![0.0f32; n * self.n_actions];
            self.net.q_values(self.obs, &mut q)?;
            for i in (0..n).filter(|&i| greedy[i]) {
                self.actions[i] = argmax(&q[i * self.n_actions..(i + 1) * self.n_actions]);
            }
        }
        let t1 = Instant::now();
        self.envs.step(self.actions)?;
        let t2 = Instant::now();
        let mut finished = Vec::new();
        let mut any_ended = false;
        for i in 0..n {
            let out = self.envs.outcomes()[i];
            self.counters.env_steps += 1;
            self.nstep.push(
                i,
                &self.obs[i * d..(i + 1) * d],
                self.actions[i],
                out.reward,
                &self.envs.obs()[i * d..(i + 1) * d],
                out.terminated,
                out.ended(),
                sink,
            )?;
            self.reset_seeds[i] = None;
            if out.ended() {
                self.counters.episodes += 1;
                finished.push(Finished {
                    summary: (out.episode_return, out.success, out.episode_steps),
                    episode: self.counters.episodes,
                });
                self.counters.episodes_since_train += 1;
                self.reset_seeds[i] = Some(next_train_seed(self.cfg, self.counters));
                any_ended = true;
            }
        }
        let t3 = Instant::now();
        if any_ended {
            start_episodes(self.envs, self.episode_seeds, self.reset_seeds)?;
        }
        let t4 = Instant::now();
        self.timings.act_s += (t1 - t0).as_secs_f64();
        self.timings.env_step_s += ((t2 - t1) + (t4 - t3)).as_secs_f64();
        self.timings.replay_push_s += (t3 - t2).as_secs_f64();
        self.counters.vector_steps += 1;
        Ok(finished)
    }
}
