//! The one batch stepper: `n` environments stepped together, on the calling thread and, when
//! asked for more than one thread, on helper threads of its own beside it. The trainer, the greedy
//! evaluator, the Python vector environment and `tsd bench sim` all step through it.
//!
//! Observations are written into one flat buffer `[n_envs * obs_dim]` (row `i` is env `i`);
//! [`BatchEnv::outcomes`] holds each env's [`EnvStep`] of the last call (reward, flags, episode
//! length and return), with per-field slices beside it.
//!
//! **Resets.** Two modes ([`AutoReset`]):
//! - `NextStep` follows Gymnasium 1.x's default `AutoresetMode.NEXT_STEP`: the step that ends
//!   an episode returns its final observation, reward and `terminated`/`truncated` flags; the
//!   *next* step ignores that env's action, resets it, and returns the first observation of
//!   the new episode with reward 0 and both flags false, marking it `was_reset`. The reset
//!   seed is the one the caller passes to [`BatchEnv::step_seeded`], or with
//!   [`BatchEnv::step`] the batch's own: after [`BatchEnv::reset`]`(base)` (env `i` seeded
//!   `base + i`) the `k`-th automatic reset of env `i` uses `base + i + k * n_envs` (wrapping).
//! - `Disabled`: the caller resets ended envs with the seeds it chooses
//!   ([`BatchEnv::reset_envs`]), right after the step that ended them. An ended env that is not
//!   reset sits out the following steps (`active` false), which is how an evaluator parks envs
//!   it has no more episodes for.
//!
//! An optional step limit ([`BatchEnv::set_step_limit`]) ends an episode as truncated after
//! that many steps, whatever the env's own limit.
//!
//! **Threads.** With one thread every env steps on the calling thread: no pool, no hand-off,
//! so a batch costs what its envs cost one by one. With `t > 1` threads the calling thread
//! and the batch's own `t - 1` helper threads (`crew::Crew`, started at the first
//! call that uses them; between calls they spin briefly, then park, so back-to-back steps
//! cost no context switch) take envs one at a time, each first from its own queue (the envs it
//! stepped last time, so that an env stays on one core) and then from the back of another's,
//! so resets and near-wall steps (slower) balance out by
//! themselves and the calling thread works instead of waiting; a call with fewer than
//! [`MIN_ENVS_PER_THREAD`] envs to run per thread uses fewer threads. The results do not depend on
//! the number of threads: each env's step depends on that env alone. The envs move between
//! the threads (boxed, with their own observation row), so a batch's envs are `'static`.

use crate::crew::Crew;
use crate::{Environment, Result, SimError};

/// Envs per thread below which a call uses fewer threads: waking a helper costs about as much
/// as a few env steps, so a helper is only worth it with this much work for it.
pub const MIN_ENVS_PER_THREAD: usize = 4;

/// What a batch does with an env whose episode has ended.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum AutoReset {
    /// Gymnasium's `NEXT_STEP`: reset on the next step (see the module documentation).
    #[default]
    NextStep,
    /// No automatic reset: the caller resets ended envs with [`BatchEnv::reset_envs`]; until
    /// then they sit out.
    Disabled,
}

/// One env's outcome of the last call to the batch.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EnvStep {
    /// The reward of the transition (0 after a reset).
    pub reward: f32,
    /// The episode ended in a terminal state (success or collision).
    pub terminated: bool,
    /// The episode was cut by the env's step limit or the batch's.
    pub truncated: bool,
    /// The episode ended in success.
    pub success: bool,
    /// The env was reset (not stepped) by this call.
    pub was_reset: bool,
    /// The env took part in this call (it was stepped or reset).
    pub active: bool,
    /// Steps of the current episode so far, this one included.
    pub episode_steps: u64,
    /// Sum of the episode's rewards so far, this one included.
    pub episode_return: f64,
}

impl EnvStep {
    /// Whether the episode ended with this step (terminated or truncated).
    pub fn ended(&self) -> bool {
        self.terminated || self.truncated
    }
}

/// What one env does in the next call.
#[derive(Clone, Copy, Debug)]
enum Op {
    /// Step with this action.
    Step(usize),
    /// Reset with this seed.
    Reset(u64),
    /// Sit out a step (an ended env under `Disabled`).
    Idle,
    /// Leave everything as it is (an env not reset by [`BatchEnv::reset_envs`]).
    Keep,
}

/// An env with its outcome, its episode count, its pending operation and its observation.
struct Slot<E> {
    env: E,
    /// The env's latest observation.
    row: Vec<f32>,
    /// The batch's step limit, for the next operation.
    limit: Option<u64>,
    out: EnvStep,
    /// The current episode needs a reset before it can step.
    ended: bool,
    /// Episodes started since the last [`BatchEnv::reset`] (for the batch's own seeds).
    episode: u64,
    op: Op,
}

impl<E: Environment> Slot<E> {
    /// Carry out the pending operation, writing the observation into `row`.
    fn run(&mut self) -> Result<()> {
        let (obs, step_limit) = (&mut self.row, self.limit);
        match self.op {
            Op::Keep => {}
            Op::Idle => {
                self.out = EnvStep {
                    episode_steps: self.out.episode_steps,
                    episode_return: self.out.episode_return,
                    ..EnvStep::default()
                };
            }
            Op::Reset(seed) => {
                self.env.reset(seed, obs)?;
                self.ended = false;
                self.out = EnvStep {
                    was_reset: true,
                    active: true,
                    ..EnvStep::default()
                };
            }
            Op::Step(action) => {
                let o = self.env.step(action, obs)?;
                let episode_steps = self.out.episode_steps + 1;
                let cut = step_limit.is_some_and(|l| episode_steps >= l);
                let truncated = !o.terminated && (o.truncated || cut);
                self.ended = o.terminated || truncated;
                self.out = EnvStep {
                    reward: o.reward,
                    terminated: o.terminated,
                    truncated,
                    success: o.success,
                    was_reset: false,
                    active: true,
                    episode_steps,
                    episode_return: self.out.episode_return + f64::from(o.reward),
                };
            }
        }
        Ok(())
    }
}

/// `n` environments of the same observation and action spaces, stepped together.
pub struct BatchEnv<E> {
    slots: Vec<Box<Slot<E>>>,
    obs: Vec<f32>,
    outcomes: Vec<EnvStep>,
    rewards: Vec<f32>,
    terminated: Vec<bool>,
    truncated: Vec<bool>,
    success: Vec<bool>,
    was_reset: Vec<bool>,
    dim: usize,
    n_actions: usize,
    base_seed: u64,
    autoreset: AutoReset,
    threads: usize,
    step_limit: Option<u64>,
    /// The helper threads (`threads - 1` of them), started by the first call that uses them.
    crew: Option<Crew<Slot<E>, Result<()>>>,
}

impl<E: Environment + 'static> BatchEnv<E> {
    /// A batch of `envs` (at least one; all of the same `obs_dim` and `n_actions`), stepped
    /// on as many threads as rayon's current pool has (the calling thread and that many less
    /// one helpers of the batch's own; see [`BatchEnv::set_threads`]).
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
        let slots = envs
            .into_iter()
            .map(|env| {
                Box::new(Slot {
                    env,
                    row: vec![0.0; dim],
                    limit: None,
                    out: EnvStep::default(),
                    ended: true,
                    episode: 0,
                    op: Op::Idle,
                })
            })
            .collect();
        Ok(BatchEnv {
            slots,
            obs: vec![0.0; n * dim],
            outcomes: vec![EnvStep::default(); n],
            rewards: vec![0.0; n],
            terminated: vec![false; n],
            truncated: vec![false; n],
            success: vec![false; n],
            was_reset: vec![false; n],
            dim,
            n_actions,
            base_seed: 0,
            autoreset,
            threads: rayon::current_num_threads().max(1),
            step_limit: None,
            crew: None,
        })
    }

    /// Step on `threads` threads: the calling thread and `threads - 1` helper threads of the
    /// batch's own; 1 steps every env on the calling thread. Values below 1 count as 1.
    pub fn set_threads(&mut self, threads: usize) {
        self.threads = threads.max(1);
        if self
            .crew
            .as_ref()
            .is_some_and(|c| c.helpers() + 1 != self.threads)
        {
            self.crew = None;
        }
    }

    /// The threads a call uses at most.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// End an episode as truncated once it has taken `limit` steps (`None`: only the envs'
    /// own limits).
    pub fn set_step_limit(&mut self, limit: Option<u64>) {
        self.step_limit = limit;
    }

    /// Number of environments.
    pub fn len(&self) -> usize {
        self.slots.len()
    }

    /// Whether the batch is empty (never: a batch has at least one env).
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// Length of one observation.
    pub fn obs_dim(&self) -> usize {
        self.dim
    }

    /// Number of actions.
    pub fn n_actions(&self) -> usize {
        self.n_actions
    }

    /// Env `i`, if there is one (e.g. to read its state for an info dict or a picture).
    pub fn env(&self, i: usize) -> Option<&E> {
        self.slots.get(i).map(|s| &s.env)
    }

    /// Env `i`, mutably (e.g. to move its goal).
    pub fn env_mut(&mut self, i: usize) -> Option<&mut E> {
        self.slots.get_mut(i).map(|s| &mut s.env)
    }

    /// The envs back, in order (their episodes as they are).
    pub fn into_envs(self) -> Vec<E> {
        self.slots.into_iter().map(|s| s.env).collect()
    }

    /// The envs, in order.
    pub fn envs(&self) -> impl ExactSizeIterator<Item = &E> + '_ {
        self.slots.iter().map(|s| &s.env)
    }

    /// Whether env `i`'s episode has ended (or never started), so that its next step is a
    /// reset (`NextStep`) or needs [`BatchEnv::reset_envs`] (`Disabled`).
    pub fn needs_reset(&self, i: usize) -> bool {
        self.slots.get(i).is_some_and(|s| s.ended)
    }

    /// The seed of episode `k` (0-based) of env `i` for the current base seed.
    pub fn episode_seed(&self, i: usize, k: u64) -> u64 {
        self.base_seed
            .wrapping_add(i as u64)
            .wrapping_add(k.wrapping_mul(self.slots.len() as u64))
    }

    /// Reset every env: env `i` with seed `base_seed + i`; later automatic resets follow from
    /// it (see the module documentation). Returns the observations.
    pub fn reset(&mut self, base_seed: u64) -> Result<&[f32]> {
        self.base_seed = base_seed;
        for (i, s) in self.slots.iter_mut().enumerate() {
            s.episode = 0;
            s.op = Op::Reset(base_seed.wrapping_add(i as u64));
        }
        self.run()?;
        Ok(&self.obs)
    }

    /// Reset env `i` with `seeds[i]` where it is `Some` (all of them in parallel); the others,
    /// their observations and outcomes are left as they are. `seeds.len()` must be `len()`.
    pub fn reset_envs(&mut self, seeds: &[Option<u64>]) -> Result<&[f32]> {
        self.check_len("reset seeds", seeds.len())?;
        for (s, seed) in self.slots.iter_mut().zip(seeds) {
            s.op = match seed {
                Some(seed) => Op::Reset(*seed),
                None => Op::Keep,
            };
        }
        self.run()?;
        Ok(&self.obs)
    }

    /// Step every env with its action (`actions.len() == len()`); with `NextStep`, ended envs
    /// are reset with the batch's own seeds instead.
    pub fn step(&mut self, actions: &[usize]) -> Result<()> {
        self.step_with(actions, None)
    }

    /// [`BatchEnv::step`], with `NextStep` resets seeded `reset_seeds[i]` (the caller's seeds;
    /// entries of envs that do not reset are ignored).
    pub fn step_seeded(&mut self, actions: &[usize], reset_seeds: &[u64]) -> Result<()> {
        self.check_len("reset seeds", reset_seeds.len())?;
        self.step_with(actions, Some(reset_seeds))
    }

    fn step_with(&mut self, actions: &[usize], reset_seeds: Option<&[u64]>) -> Result<()> {
        self.check_len("actions", actions.len())?;
        let n = self.slots.len() as u64;
        let base = self.base_seed;
        for (i, (s, &a)) in self.slots.iter_mut().zip(actions).enumerate() {
            s.op = match (s.ended, self.autoreset) {
                (false, _) => Op::Step(a),
                (true, AutoReset::Disabled) => Op::Idle,
                (true, AutoReset::NextStep) => {
                    s.episode += 1;
                    Op::Reset(match reset_seeds {
                        Some(seeds) => seeds[i],
                        None => base
                            .wrapping_add(i as u64)
                            .wrapping_add(s.episode.wrapping_mul(n)),
                    })
                }
            };
        }
        self.run()
    }

    fn check_len(&self, what: &str, got: usize) -> Result<()> {
        if got == self.slots.len() {
            Ok(())
        } else {
            Err(SimError::BadLength {
                what: what.into(),
                expected: self.slots.len(),
                got,
            })
        }
    }

    /// Carry out every slot's pending operation, then publish the outcomes.
    fn run(&mut self) -> Result<()> {
        let mut busy = 0;
        for s in &mut self.slots {
            s.limit = self.step_limit;
            busy += usize::from(matches!(s.op, Op::Step(_) | Op::Reset(_)));
        }
        let threads = self.threads.min(busy / MIN_ENVS_PER_THREAD).max(1);
        let result = if threads <= 1 {
            self.slots.iter_mut().try_for_each(|s| s.run())
        } else {
            let crew = match &mut self.crew {
                Some(c) => c,
                None => self
                    .crew
                    .insert(Crew::new(self.threads - 1, Slot::run).map_err(|e| {
                        SimError::BadConfig {
                            name: "threads".into(),
                            value: self.threads.to_string(),
                            problem: format!("could not start a batch helper thread: {e}"),
                        }
                    })?),
            };
            // The first error by env index wins.
            crew.run(threads - 1, &mut self.slots)
                .into_iter()
                .collect::<Result<()>>()
        };
        self.publish();
        result
    }

    fn publish(&mut self) {
        let dim = self.dim;
        for (i, s) in self.slots.iter().enumerate() {
            self.obs[i * dim..(i + 1) * dim].copy_from_slice(&s.row);
            let o = s.out;
            self.outcomes[i] = o;
            self.rewards[i] = o.reward;
            self.terminated[i] = o.terminated;
            self.truncated[i] = o.truncated;
            self.success[i] = o.success;
            self.was_reset[i] = o.was_reset;
        }
    }

    /// The observations, row after row (`len() * obs_dim()`).
    pub fn obs(&self) -> &[f32] {
        &self.obs
    }

    /// Each env's outcome of the last call.
    pub fn outcomes(&self) -> &[EnvStep] {
        &self.outcomes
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

    /// Which envs were reset (not stepped) by the last call.
    pub fn was_reset(&self) -> &[bool] {
        &self.was_reset
    }
}
