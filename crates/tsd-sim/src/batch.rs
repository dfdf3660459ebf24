//! A batch of environments stepped together on all cores with rayon.
//!
//! Observations are written into one flat buffer `[n_envs * obs_dim]` (row `i` is env `i`), with
//! rewards, `terminated`, `truncated` and `success` arrays beside it.
//!
//! **Seeds.** [`BatchEnv::reset`]`(base)` resets env `i` with seed `base + i`; the `k`-th
//! automatic reset of env `i` (k = 1, 2, ...) uses seed `base + i + k * n_envs` (wrapping), so
//! every episode of a batch has its own seed and a batch run is reproducible.
//!
//! **Autoreset** follows Gymnasium 1.x's default `AutoresetMode.NEXT_STEP`: the step that ends
//! an episode returns its final observation, reward and `terminated`/`truncated` flags; the
//! *next* call to [`BatchEnv::step`] ignores that env's action, resets it, and returns the first
//! observation of the new episode with reward 0 and both flags false, marking it in
//! [`BatchEnv::was_reset`] (a learner must not store that transition). With
//! [`AutoReset::Disabled`] an ended env is left as it is and stepping it is an error.

use rayon::prelude::*;

use crate::{Environment, Result, SimError};

/// What a batch does with an env whose episode has ended.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum AutoReset {
    /// Gymnasium's `NEXT_STEP`: reset on the next step (see the module documentation).
    #[default]
    NextStep,
    /// No automatic reset: the caller resets ended envs with [`BatchEnv::reset_one`].
    Disabled,
}

#[derive(Clone, Copy, Debug, Default)]
struct Lane {
    reward: f32,
    terminated: bool,
    truncated: bool,
    success: bool,
    was_reset: bool,
    ended: bool,
    episode: u64,
}

/// `n` environments of the same observation and action spaces.
pub struct BatchEnv<E> {
    envs: Vec<E>,
    lanes: Vec<Lane>,
    obs: Vec<f32>,
    rewards: Vec<f32>,
    terminated: Vec<bool>,
    truncated: Vec<bool>,
    success: Vec<bool>,
    was_reset: Vec<bool>,
    dim: usize,
    n_actions: usize,
    base_seed: u64,
    autoreset: AutoReset,
}

impl<E: Environment> BatchEnv<E> {
    /// A batch of `envs` (at least one; all of the same `obs_dim` and `n_actions`).
    pub fn new(envs: Vec<E>, autoreset: AutoReset) -> Result<BatchEnv<E>> {
        let Some(first) = envs.first() else {
            return Err(SimError::BadConfig {
                name: "n_envs".into(),
                value: "0".into(),
                problem: "a batch needs at least one environment".into(),
            });
        };
        let (dim, n_actions) = (first.obs_dim(), first.n_actions());
        if let Some(i) = envs
            .iter()
            .position(|e| e.obs_dim() != dim || e.n_actions() != n_actions)
        {
            return Err(SimError::BadConfig {
                name: format!("envs[{i}]"),
                value: format!(
                    "obs_dim {}, n_actions {}",
                    envs[i].obs_dim(),
                    envs[i].n_actions()
                ),
                problem: format!("differs from envs[0] (obs_dim {dim}, n_actions {n_actions})"),
            });
        }
        let n = envs.len();
        Ok(BatchEnv {
            envs,
            lanes: vec![
                Lane {
                    ended: true,
                    ..Lane::default()
                };
                n
            ],
            obs: vec![0.0; n * dim],
            rewards: vec![0.0; n],
            terminated: vec![false; n],
            truncated: vec![false; n],
            success: vec![false; n],
            was_reset: vec![false; n],
            dim,
            n_actions,
            base_seed: 0,
            autoreset,
        })
    }

    /// Number of environments.
    pub fn len(&self) -> usize {
        self.envs.len()
    }

    /// Whether the batch is empty (never: a batch has at least one env).
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// Length of one observation.
    pub fn obs_dim(&self) -> usize {
        self.dim
    }

    /// Number of actions.
    pub fn n_actions(&self) -> usize {
        self.n_actions
    }

    /// The envs.
    pub fn envs(&self) -> &[E] {
        &self.envs
    }

    /// The envs, mutably (e.g. to move goals).
    pub fn envs_mut(&mut self) -> &mut [E] {
        &mut self.envs
    }

    /// The seed of episode `k` (0-based) of env `i` for the current base seed.
    pub fn episode_seed(&self, i: usize, k: u64) -> u64 {
        self.base_seed
            .wrapping_add(i as u64)
            .wrapping_add(k.wrapping_mul(self.envs.len() as u64))
    }

    /// Reset every env: env `i` with seed `base_seed + i`. Returns the observations.
    pub fn reset(&mut self, base_seed: u64) -> Result<&[f32]> {
        self.base_seed = base_seed;
        let n = self.envs.len();
        let dim = self.dim;
        self.envs
            .par_iter_mut()
            .zip(self.obs.par_chunks_mut(dim))
            .enumerate()
            .with_min_len(min_len(n))
            .try_for_each(|(i, (env, obs))| env.reset(base_seed.wrapping_add(i as u64), obs))?;
        for lane in &mut self.lanes {
            *lane = Lane::default();
        }
        self.publish();
        Ok(&self.obs)
    }

    /// Reset env `i` alone with `seed` (for [`AutoReset::Disabled`]).
    pub fn reset_one(&mut self, i: usize, seed: u64) -> Result<&[f32]> {
        let dim = self.dim;
        let Some(env) = self.envs.get_mut(i) else {
            return Err(SimError::BadLength {
                what: "env index".into(),
                expected: self.lanes.len(),
                got: i,
            });
        };
        env.reset(seed, &mut self.obs[i * dim..(i + 1) * dim])?;
        self.lanes[i].ended = false;
        Ok(&self.obs[i * dim..(i + 1) * dim])
    }

    /// Step every env with its action (`actions.len() == len()`).
    pub fn step(&mut self, actions: &[usize]) -> Result<()> {
        let n = self.envs.len();
        if actions.len() != n {
            return Err(SimError::BadLength {
                what: "actions".into(),
                expected: n,
                got: actions.len(),
            });
        }
        let dim = self.dim;
        let base = self.base_seed;
        let autoreset = self.autoreset;
        self.envs
            .par_iter_mut()
            .zip(self.obs.par_chunks_mut(dim))
            .zip(self.lanes.par_iter_mut())
            .zip(actions.par_iter())
            .enumerate()
            .with_min_len(min_len(n))
            .try_for_each(|(i, (((env, obs), lane), &action))| -> Result<()> {
                if lane.ended && autoreset == AutoReset::NextStep {
                    lane.episode += 1;
                    let seed = base
                        .wrapping_add(i as u64)
                        .wrapping_add(lane.episode.wrapping_mul(n as u64));
                    env.reset(seed, obs)?;
                    *lane = Lane {
                        was_reset: true,
                        episode: lane.episode,
                        ..Lane::default()
                    };
                    return Ok(());
                }
                let out = env.step(action, obs)?;
                *lane = Lane {
                    reward: out.reward,
                    terminated: out.terminated,
                    truncated: out.truncated,
                    success: out.success,
                    was_reset: false,
                    ended: out.terminated || out.truncated,
                    episode: lane.episode,
                };
                Ok(())
            })?;
        self.publish();
        Ok(())
    }

    fn publish(&mut self) {
        for (i, lane) in self.lanes.iter().enumerate() {
            self.rewards[i] = lane.reward;
            self.terminated[i] = lane.terminated;
            self.truncated[i] = lane.truncated;
            self.success[i] = lane.success;
            self.was_reset[i] = lane.was_reset;
        }
    }

    /// The observations, row after row (`len() * obs_dim()`).
    pub fn obs(&self) -> &[f32] {
        &self.obs
    }

    /// The rewards of the last step.
    pub fn rewards(&self) -> &[f32] {
        &self.rewards
    }

    /// Which envs reached a terminal state in the last step.
    pub fn terminated(&self) -> &[bool] {
        &self.terminated
    }

    /// Which envs were truncated in the last step.
    pub fn truncated(&self) -> &[bool] {
        &self.truncated
    }

    /// Which envs ended in success in the last step.
    pub fn successes(&self) -> &[bool] {
        &self.success
    }

    /// Which envs were reset (not stepped) by the last step (NEXT_STEP autoreset).
    pub fn was_reset(&self) -> &[bool] {
        &self.was_reset
    }
}

/// Items per rayon task: a quarter of a thread's share, so that work stealing evens out
/// envs whose step is slower (a reset rebuilds the world; a box near a wall takes 6 substeps).
fn min_len(n: usize) -> usize {
    n.div_ceil(4 * rayon::current_num_threads().max(1)).max(1)
}
