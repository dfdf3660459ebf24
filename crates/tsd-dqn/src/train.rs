//! The training loop: [`Trainer`] over any [`Environment`], and [`train`], its one-call form.
//!
//! One loop serves both presets. Each iteration is one *vector step*: every training
//! environment takes one ε-greedy action (one batched forward for the greedy ones), the
//! environments step together through [`tsd_sim::BatchEnv`] (on the calling thread and the
//! batch's helper threads when `parallel_envs` and not `async_actor`, else on the calling
//! thread alone), the transitions go to the replay
//! memory in environment order, finished episodes are reset with fresh seeds. Then,
//! when due ([`crate::TrainUnit`]), `gradient_steps` gradient steps run; every
//! `eval_every_episodes` finished episodes the greedy policy runs `eval_episodes` fresh
//! episodes, and training stops once their success rate reaches `success_threshold`.
//!
//! With `async_actor` (the `fast` preset) collection and learning overlap: the loop runs in
//! *rounds* of `train_frequency` vector steps; the round's vector steps act with a copy of the
//! online network taken at the round's start, while, side by side (`rayon::join`), the
//! learner takes the round's `gradient_steps` on the replay memory as it was at the round's
//! start; the round's transitions then enter the memory in order, and episodes, evaluations
//! and checkpoints are handled at the round's end. The policy lag is the synchronous loop's
//! (a round acts with the weights of the previous round's gradient steps); the gradient steps
//! miss the current round's transitions. `n_step` > 1 turns the transitions into n-step
//! returns (see `NStep`) before they reach the memory.
//!
//! Seeds: training episode k uses `train_seed(seed, k)` (top bit set); evaluation round r
//! uses seeds `1_000_000 + r·eval_episodes + j`, the final test `2_000_000 + j`, so the three
//! never overlap and evaluations are always on fresh episodes.
//!
//! Determinism: a run is a function of its configuration and seed: two runs on one machine
//! give bitwise the same weights (tested, with the environments stepped sequentially or on
//! several threads, synchronous or overlapped: both halves of an overlapped round read only
//! the state at the round's start, so which finishes first does not matter). The overlapped
//! run is not the synchronous run of the same configuration (its gradient steps see one round
//! less of data). Whether another thread count or CPU gives the same bits is not tested
//! (gemm picks its kernels at run time). A resumed run continues the
//! counters, networks, Adam, replay memory and RNG streams; the episodes in flight when the
//! checkpoint was written restart from their seeds (their pending n-step steps are dropped). With one environment and episode-unit
//! training (the paper preset), checkpoints fall between episodes, so the resumed run is
//! step for step the uninterrupted one.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tsd_sim::{AutoReset, BatchEnv, Environment};

use crate::actor::{start_episodes, Actor, Finished};
use crate::checkpoint::{self, CheckpointData, CheckpointMeta, LoadedCheckpoint, RngState};
use crate::counters::{epsilon_at, next_train_seed};
use crate::nstep::NStep;
use crate::replay::Batch;
use crate::seeds::splitmix64;
use crate::sink::{Sink, Staged};
use crate::{DqnConfig, DqnError, Learner, QNetwork, ReplayBuffer, Result, TrainUnit, UpdateStats};

// The public paths of these items before they got modules of their own.
pub use crate::counters::Counters;
pub use crate::greedy_eval::evaluate_greedy;
pub use crate::report::{
    EvalKind, EvalRecord, EvalResult, Progress, StopReason, Timings, TrainReport, RECENT_WINDOW,
};
pub use crate::seeds::{train_seed, EVAL_SEED_BASE, TEST_SEED_BASE};

/// Callbacks of the training loop (progress bars, metrics files). Every method has an empty
/// default.
pub trait TrainHooks {
    /// After each finished training episode.
    fn on_episode(&mut self, _progress: &Progress) {}
    /// After each evaluation and after the final test.
    fn on_eval(&mut self, _record: &EvalRecord) {}
    /// After a checkpoint was written.
    fn on_checkpoint(&mut self, _path: &Path) {}
}

/// Hooks that do nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoHooks;

impl TrainHooks for NoHooks {}

/// A DQN training run over environments of type `E`.
pub struct Trainer<E: Environment + 'static> {
    cfg: DqnConfig,
    /// The training environments; ended episodes are reset by the trainer with its seeds.
    envs: BatchEnv<E>,
    eval_envs: Vec<E>,
    obs_dim: usize,
    n_actions: usize,
    /// The observations the current actions are chosen from (the batch's before its step).
    obs: Vec<f32>,
    actions: Vec<usize>,
    /// Reset seeds of the envs whose episode ended in this vector step.
    reset_seeds: Vec<Option<u64>>,
    episode_seeds: Vec<u64>,
    learner: Learner,
    replay: ReplayBuffer,
    batch: Batch,
    act_rng: ChaCha8Rng,
    replay_rng: ChaCha8Rng,
    counters: Counters,
    recent: VecDeque<(f64, bool, u64)>,
    evals: Vec<EvalRecord>,
    last_loss: f32,
    last_mean_q: f32,
    stop: Option<Arc<AtomicBool>>,
    checkpoint_path: Option<PathBuf>,
    timings: Timings,
    /// The transitions of the current overlapped round (`async_actor`).
    staged: Staged,
    /// The n-step returns in the making (`n_step`).
    nstep: NStep,
}

impl<E: Environment + 'static> Trainer<E> {
    /// A fresh run: `num_envs` training environments `make_env(0..num_envs)` and as many
    /// evaluation environments `make_env(num_envs..2·num_envs)`; the network is initialised
    /// from `cfg.seed`.
    pub fn new<F>(make_env: F, cfg: &DqnConfig) -> Result<Self>
    where
        F: FnMut(usize) -> tsd_sim::Result<E>,
    {
        cfg.validate()?;
        let mut t = Self::build(make_env, cfg)?;
        let seeds: Vec<Option<u64>> = (0..t.envs.len()).map(|_| Some(t.next_seed())).collect();
        t.start_episodes(&seeds)?;
        Ok(t)
    }

    /// Everything but the first resets.
    fn build<F>(mut make_env: F, cfg: &DqnConfig) -> Result<Self>
    where
        F: FnMut(usize) -> tsd_sim::Result<E>,
    {
        let n = cfg.num_envs;
        let envs = (0..n)
            .map(&mut make_env)
            .collect::<tsd_sim::Result<Vec<E>>>()?;
        let eval_envs = (n..2 * n)
            .map(&mut make_env)
            .collect::<tsd_sim::Result<Vec<E>>>()?;
        let obs_dim = envs[0].obs_dim();
        let n_actions = envs[0].n_actions();
        for (i, e) in envs.iter().chain(&eval_envs).enumerate() {
            if e.obs_dim() != obs_dim || e.n_actions() != n_actions {
                return Err(DqnError::Shape {
                    what: format!("environment {i} (obs_dim, must match environment 0)"),
                    expected: obs_dim,
                    got: e.obs_dim(),
                });
            }
        }
        let mut init_rng = ChaCha8Rng::seed_from_u64(cfg.seed);
        let net = QNetwork::new(obs_dim, &cfg.hidden, n_actions, &mut init_rng)?;
        let mut envs = BatchEnv::new(envs, AutoReset::Disabled)?;
        envs.set_step_limit(Some(cfg.max_episode_steps));
        // Overlapped, the actor's envs step on its own thread: the learner keeps the other
        // core (a batch helper beside the learner's matmul threads only slowed both).
        if !cfg.parallel_envs || cfg.async_actor {
            envs.set_threads(1);
        }
        Ok(Trainer {
            // With n-step returns the bootstrap is discounted by γⁿ.
            learner: Learner::new(
                net,
                &DqnConfig {
                    gamma: cfg.gamma.powi(cfg.n_step as i32),
                    ..cfg.clone()
                },
            ),
            replay: ReplayBuffer::new(cfg.buffer_size, obs_dim)?,
            batch: Batch::default(),
            act_rng: ChaCha8Rng::seed_from_u64(splitmix64(cfg.seed ^ 0xA5A5_0001)),
            replay_rng: ChaCha8Rng::seed_from_u64(splitmix64(cfg.seed ^ 0xA5A5_0002)),
            counters: Counters {
                next_eval_at: cfg.eval_every_episodes,
                next_checkpoint_at: cfg.checkpoint_every_episodes,
                ..Counters::default()
            },
            obs: vec![0.0; n * obs_dim],
            actions: vec![0; n],
            reset_seeds: vec![None; n],
            episode_seeds: vec![0; n],
            recent: VecDeque::with_capacity(RECENT_WINDOW),
            evals: Vec::new(),
            last_loss: 0.0,
            last_mean_q: 0.0,
            stop: None,
            checkpoint_path: None,
            timings: Timings::default(),
            staged: Staged::default(),
            nstep: NStep::new(cfg.n_step, cfg.gamma, n),
            cfg: cfg.clone(),
            envs,
            eval_envs,
            obs_dim,
            n_actions,
        })
    }

    /// Continue the run saved in the checkpoint at `path`. With `cfg` the run continues under
    /// that configuration (e.g. a larger budget; the network shape and `num_envs` must be the
    /// same), else under the saved one.
    pub fn resume<F>(make_env: F, path: &Path, cfg: Option<&DqnConfig>) -> Result<Self>
    where
        F: FnMut(usize) -> tsd_sim::Result<E>,
    {
        let ck = LoadedCheckpoint::read(path)?;
        let meta = &ck.meta;
        let cfg = cfg.cloned().unwrap_or_else(|| meta.config.clone());
        cfg.validate()?;
        if cfg.hidden != meta.config.hidden || cfg.num_envs != meta.config.num_envs {
            return Err(DqnError::bad_model(
                path,
                "config",
                "hidden and num_envs of a resumed run must match the checkpoint",
            ));
        }
        let mut t = Self::build(make_env, &cfg)?;
        if t.learner.online().sizes() != meta.sizes.as_slice() {
            return Err(DqnError::bad_model(
                path,
                "sizes",
                format!(
                    "checkpoint network {:?} does not fit the environment {:?}",
                    meta.sizes,
                    t.learner.online().sizes()
                ),
            ));
        }
        if meta.episode_seeds.len() != t.envs.len() {
            return Err(DqnError::bad_model(
                path,
                "episode_seeds",
                format!(
                    "{} seeds for {} environments",
                    meta.episode_seeds.len(),
                    t.envs.len()
                ),
            ));
        }
        let n = t.learner.online().num_params();
        let [online, target, m, v] = ck.parameters(n)?;
        t.learner
            .restore(&online, &target, m, v, meta.adam_t, meta.gradient_steps)?;
        if let Some(replay) = ck.replay(t.obs_dim, t.cfg.buffer_size)? {
            t.replay = replay;
        }
        t.act_rng = meta.act_rng.restore(path, "act_rng")?;
        t.replay_rng = meta.replay_rng.restore(path, "replay_rng")?;
        t.counters = meta.counters.clone();
        t.recent = meta.recent.iter().copied().collect();
        t.evals = meta.evals.clone();
        t.last_loss = meta.last_loss;
        t.last_mean_q = meta.last_mean_q;
        let seeds: Vec<Option<u64>> = meta.episode_seeds.iter().copied().map(Some).collect();
        t.start_episodes(&seeds)?;
        Ok(t)
    }

    /// Raise this flag (e.g. from a Ctrl-C handler) to stop at the end of the current vector
    /// step; a checkpoint is written first when the trainer has a checkpoint path.
    pub fn set_stop_flag(&mut self, flag: Arc<AtomicBool>) {
        self.stop = Some(flag);
    }

    /// Write checkpoints to `path` (every `checkpoint_every_episodes` and when stopping).
    pub fn set_checkpoint_path(&mut self, path: impl Into<PathBuf>) {
        self.checkpoint_path = Some(path.into());
    }

    /// The configuration of the run.
    pub fn config(&self) -> &DqnConfig {
        &self.cfg
    }

    /// The counters.
    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// The learner (online and target networks, Adam).
    pub fn learner(&self) -> &Learner {
        &self.learner
    }

    /// The replay memory.
    pub fn replay(&self) -> &ReplayBuffer {
        &self.replay
    }

    /// The online network.
    pub fn network(&self) -> &QNetwork {
        self.learner.online()
    }

    /// ε now.
    pub fn epsilon(&self) -> f32 {
        epsilon_at(&self.cfg, &self.counters)
    }

    /// The seed of the next training episode to start.
    fn next_seed(&mut self) -> u64 {
        next_train_seed(&self.cfg, &mut self.counters)
    }

    /// Reset environment `i` into a new training episode from `seeds[i]` where it is `Some`
    /// (together, on the batch's threads).
    fn start_episodes(&mut self, seeds: &[Option<u64>]) -> Result<()> {
        start_episodes(&mut self.envs, &mut self.episode_seeds, seeds)
    }

    fn budget_spent(&self) -> bool {
        let c = &self.cfg;
        (c.total_timesteps > 0 && self.counters.env_steps >= c.total_timesteps)
            || (c.max_episodes > 0 && self.counters.episodes >= c.max_episodes)
    }

    fn stop_requested(&self) -> bool {
        self.stop
            .as_ref()
            .is_some_and(|f| f.load(Ordering::Relaxed))
    }

    /// One step of every training environment, its transitions pushed straight into the
    /// replay memory; returns the episodes that finished.
    fn vector_step(&mut self) -> Result<Vec<Finished>> {
        let (mut actor, mut sink) = self.split_actor();
        actor.step(&mut sink)
    }

    /// The actor's half of the trainer (and the replay memory as its sink).
    fn split_actor(&mut self) -> (Actor<'_, E>, Sink<'_>) {
        (
            Actor {
                cfg: &self.cfg,
                envs: &mut self.envs,
                obs: &mut self.obs,
                actions: &mut self.actions,
                reset_seeds: &mut self.reset_seeds,
                episode_seeds: &mut self.episode_seeds,
                act_rng: &mut self.act_rng,
                counters: &mut self.counters,
                timings: &mut self.timings,
                obs_dim: self.obs_dim,
                n_actions: self.n_actions,
                net: self.learner.online(),
                nstep: &mut self.nstep,
            },
            Sink::Replay(&mut self.replay),
        )
    }

    /// `k` gradient steps.
    fn train_steps(&mut self, k: u64) -> Result<()> {
        if let Some(stats) = learn_steps(
            &mut self.learner,
            &self.replay,
            &mut self.replay_rng,
            &mut self.batch,
            self.cfg.batch_size,
            k,
            &mut self.timings,
        )? {
            self.last_loss = stats.loss;
            self.last_mean_q = stats.mean_q;
        }
        Ok(())
    }

    /// One round of the overlapped mode (`async_actor`): the vector steps up to the next
    /// training step (`train_frequency`, fewer when the budget ends first) collected with a
    /// copy of the online network as it is now, while the learner takes the round's
    /// `gradient_steps` on the replay memory as it is now (when learning has started); then
    /// the round's transitions enter the replay memory in order. Both halves are functions of
    /// the state at the start of the round, so the run does not depend on which half finishes
    /// first.
    fn overlapped_round(&mut self) -> Result<Vec<Finished>> {
        let c = &self.cfg;
        let learning = self.counters.env_steps >= c.learning_starts && !self.replay.is_empty();
        let k = if learning { c.gradient_steps } else { 0 };
        let mut steps = c.train_frequency - self.counters.vector_steps % c.train_frequency;
        if c.total_timesteps > 0 {
            let n = self.envs.len() as u64;
            let left = c.total_timesteps.saturating_sub(self.counters.env_steps);
            steps = steps.min(left.div_ceil(n).max(1));
        }
        let net = self.learner.online().clone();
        let mut actor_t = Timings::default();
        let mut learner_t = Timings::default();
        let Trainer {
            cfg,
            envs,
            obs,
            actions,
            reset_seeds,
            episode_seeds,
            act_rng,
            counters,
            learner,
            replay,
            batch,
            replay_rng,
            staged,
            nstep,
            obs_dim,
            n_actions,
            ..
        } = self;
        let mut actor = Actor {
            cfg,
            envs,
            obs,
            actions,
            reset_seeds,
            episode_seeds,
            act_rng,
            counters,
            timings: &mut actor_t,
            obs_dim: *obs_dim,
            n_actions: *n_actions,
            net: &net,
            nstep,
        };
        let t0 = Instant::now();
        let (collected, learned) = rayon::join(
            || {
                let t = Instant::now();
                let mut sink = Sink::Stage(staged);
                let mut finished = Vec::new();
                for _ in 0..steps {
                    finished.extend(actor.step(&mut sink)?);
                }
                Ok::<_, DqnError>((finished, t.elapsed().as_secs_f64()))
            },
            || {
                let t = Instant::now();
                let stats = learn_steps(
                    learner,
                    replay,
                    replay_rng,
                    batch,
                    cfg.batch_size,
                    k,
                    &mut learner_t,
                )?;
                Ok::<_, DqnError>((stats, t.elapsed().as_secs_f64()))
            },
        );
        let wall = t0.elapsed().as_secs_f64();
        let (finished, actor_s) = collected?;
        let (stats, learner_s) = learned?;
        let t1 = Instant::now();
        self.staged.drain_into(&mut self.replay, self.obs_dim)?;
        let tm = &mut self.timings;
        tm.replay_push_s += t1.elapsed().as_secs_f64();
        tm.add(&actor_t);
        tm.add(&learner_t);
        tm.actor_busy_s += actor_s;
        tm.learner_busy_s += learner_s;
        tm.overlapped_s += wall;
        if let Some(stats) = stats {
            self.last_loss = stats.loss;
            self.last_mean_q = stats.mean_q;
        }
        Ok(finished)
    }

    fn maybe_train(&mut self) -> Result<()> {
        let learning =
            self.counters.env_steps >= self.cfg.learning_starts && !self.replay.is_empty();
        match self.cfg.train_unit {
            TrainUnit::Step => {
                if learning
                    && self
                        .counters
                        .vector_steps
                        .is_multiple_of(self.cfg.train_frequency)
                {
                    self.train_steps(self.cfg.gradient_steps)?;
                }
            }
            TrainUnit::Episode => {
                if !learning {
                    self.counters.episodes_since_train = 0;
                }
                while self.counters.episodes_since_train >= self.cfg.train_frequency {
                    self.counters.episodes_since_train -= self.cfg.train_frequency;
                    self.train_steps(self.cfg.gradient_steps)?;
                }
            }
        }
        Ok(())
    }

    /// Run `episodes` greedy episodes with seeds `seed_base + j` on the evaluation
    /// environments (in lockstep, one batched forward per step).
    pub fn evaluate(&mut self, episodes: u64, seed_base: u64) -> Result<EvalResult> {
        let t0 = Instant::now();
        let result = evaluate_greedy(
            self.learner.online(),
            &mut self.eval_envs,
            episodes,
            seed_base,
            self.cfg.max_episode_steps,
            self.cfg.parallel_envs,
        );
        self.timings.eval_s += t0.elapsed().as_secs_f64();
        result
    }

    /// Where this run's wall time went so far (`other_s` and `wall_s` are filled in at the
    /// end of [`Trainer::run`]).
    pub fn timings(&self) -> &Timings {
        &self.timings
    }

    fn progress(&self, last: (f64, bool, u64), start: &Instant, steps0: u64) -> Progress {
        let k = self.recent.len().max(1) as f64;
        let elapsed = start.elapsed().as_secs_f64();
        Progress {
            episodes: self.counters.episodes,
            env_steps: self.counters.env_steps,
            gradient_steps: self.learner.gradient_steps(),
            epsilon: self.epsilon(),
            episode_return: last.0,
            episode_success: last.1,
            episode_length: last.2,
            recent_return: self.recent.iter().map(|r| r.0).sum::<f64>() / k,
            recent_success: self.recent.iter().filter(|r| r.1).count() as f64 / k,
            recent_length: self.recent.iter().map(|r| r.2 as f64).sum::<f64>() / k,
            loss: self.last_loss,
            mean_q: self.last_mean_q,
            last_eval_success: self
                .evals
                .iter()
                .rev()
                .find(|e| e.kind == EvalKind::Eval)
                .map(|e| e.result.success_rate),
            steps_per_s: (self.counters.env_steps - steps0) as f64 / elapsed.max(1e-9),
            elapsed_s: elapsed,
        }
    }

    fn record(&mut self, kind: EvalKind, round: u64, result: EvalResult) -> EvalRecord {
        let rec = EvalRecord {
            kind,
            round,
            episodes: self.counters.episodes,
            env_steps: self.counters.env_steps,
            gradient_steps: self.learner.gradient_steps(),
            result,
        };
        self.evals.push(rec.clone());
        rec
    }

    /// Start from `net`'s weights (online and target): fine-tuning a trained model. Call it
    /// before [`Trainer::run`]; the sizes must match the configuration's.
    pub fn init_weights(&mut self, net: &QNetwork) -> Result<()> {
        let want = self.learner.online().sizes();
        if net.sizes() != want {
            return Err(DqnError::Config {
                field: "hidden".into(),
                value: format!("{:?}", &want[1..want.len() - 1]),
                problem: format!(
                    "the initial model's network has layer sizes {:?}, this configuration's are {want:?}",
                    net.sizes()
                ),
            });
        }
        self.learner.set_weights(net)
    }

    /// The evaluation due after this many episodes, if any (keeping the best network with
    /// `keep_best`); whether it reached `success_threshold`.
    fn periodic_eval(
        &mut self,
        best: &mut Option<(EvalResult, QNetwork)>,
        hooks: &mut dyn TrainHooks,
    ) -> Result<bool> {
        if self.counters.episodes < self.counters.next_eval_at {
            return Ok(false);
        }
        while self.counters.next_eval_at <= self.counters.episodes {
            self.counters.next_eval_at += self.cfg.eval_every_episodes;
        }
        let round = self.counters.eval_rounds;
        self.counters.eval_rounds += 1;
        let base = EVAL_SEED_BASE + round * self.cfg.eval_episodes;
        let result = self.evaluate(self.cfg.eval_episodes, base)?;
        let solved = result.success_rate >= self.cfg.success_threshold;
        if self.cfg.keep_best
            && best
                .as_ref()
                .is_none_or(|b| result.success_rate > b.0.success_rate)
        {
            *best = Some((result.clone(), self.learner.online().clone()));
        }
        let rec = self.record(EvalKind::Eval, round, result);
        hooks.on_eval(&rec);
        Ok(solved)
    }

    /// The checkpoint due after this many episodes (`checkpoint_every_episodes`), if any.
    fn periodic_checkpoint(&mut self, hooks: &mut dyn TrainHooks) -> Result<()> {
        if self.cfg.checkpoint_every_episodes > 0
            && self.counters.episodes >= self.counters.next_checkpoint_at
        {
            while self.counters.next_checkpoint_at <= self.counters.episodes {
                self.counters.next_checkpoint_at += self.cfg.checkpoint_every_episodes;
            }
            if let Some(p) = self.checkpoint_path.clone() {
                self.timed_checkpoint(&p)?;
                hooks.on_checkpoint(&p);
            }
        }
        Ok(())
    }

    /// Train until solved, out of budget or stopped; then (unless stopped) run the final test.
    pub fn run(&mut self, hooks: &mut dyn TrainHooks) -> Result<TrainReport> {
        let start = Instant::now();
        self.timings = Timings::default();
        let steps0 = self.counters.env_steps;
        let mut best: Option<(EvalResult, QNetwork)> = None;
        let reason = loop {
            if self.stop_requested() {
                break StopReason::Interrupted;
            }
            if self.budget_spent() {
                break StopReason::Budget;
            }
            let finished = if self.cfg.async_actor {
                self.overlapped_round()?
            } else {
                let finished = self.vector_step()?;
                self.maybe_train()?;
                finished
            };
            for Finished {
                summary: f,
                episode,
            } in finished
            {
                if self.recent.len() == RECENT_WINDOW {
                    self.recent.pop_front();
                }
                self.recent.push_back(f);
                let mut p = self.progress(f, &start, steps0);
                p.episodes = episode;
                hooks.on_episode(&p);
            }
            let solved = self.periodic_eval(&mut best, hooks)?;
            self.periodic_checkpoint(hooks)?;
            if solved {
                break StopReason::Solved;
            }
        };
        if let Some(p) = self.checkpoint_path.clone() {
            self.timed_checkpoint(&p)?;
            hooks.on_checkpoint(&p);
        }
        if let Some((_, net)) = &best {
            // The run ends with the best evaluated network (after the checkpoint, which keeps
            // the latest one so that a resume continues where training was).
            self.learner.set_weights(net)?;
        }
        let mut test = None;
        if reason != StopReason::Interrupted && self.cfg.test_episodes > 0 {
            let result = self.evaluate(self.cfg.test_episodes, TEST_SEED_BASE)?;
            let rec = self.record(EvalKind::Test, 0, result.clone());
            hooks.on_eval(&rec);
            test = Some(result);
        }
        self.timings.close(start.elapsed().as_secs_f64());
        Ok(TrainReport {
            timings: self.timings.clone(),
            stop_reason: reason,
            episodes: self.counters.episodes,
            env_steps: self.counters.env_steps,
            gradient_steps: self.learner.gradient_steps(),
            wall_s: start.elapsed().as_secs_f64(),
            final_eval: match best {
                Some((result, _)) => Some(result),
                None => self
                    .evals
                    .iter()
                    .rev()
                    .find(|e| e.kind == EvalKind::Eval)
                    .map(|e| e.result.clone()),
            },
            test,
            evals: self.evals.clone(),
            network: self.learner.online().clone(),
        })
    }

    /// [`Trainer::run`] on a thread of rayon's global pool rather than the calling thread:
    /// the gradient step's parallel matmuls and the batch stepper then split their work from
    /// inside the pool instead of handing every call over from outside it (a wake-up and a
    /// blocking wait each time). Same run, bit for bit; the hooks must be [`Send`].
    pub fn run_in_pool(&mut self, hooks: &mut (dyn TrainHooks + Send)) -> Result<TrainReport>
    where
        E: Send,
    {
        rayon::scope(|_| self.run(hooks))
    }

    fn timed_checkpoint(&mut self, path: &Path) -> Result<()> {
        let t0 = Instant::now();
        let r = self.save_checkpoint(path);
        self.timings.checkpoint_s += t0.elapsed().as_secs_f64();
        r
    }

    /// Write a checkpoint to `path` atomically: online and target weights, Adam's moments,
    /// the replay memory (when `checkpoint_replay`), the RNG streams and the counters.
    pub fn save_checkpoint(&self, path: &Path) -> Result<()> {
        let meta = CheckpointMeta {
            version: env!("CARGO_PKG_VERSION").to_string(),
            config: self.cfg.clone(),
            sizes: self.learner.online().sizes().to_vec(),
            counters: self.counters.clone(),
            gradient_steps: self.learner.gradient_steps(),
            adam_t: self.learner.adam().t,
            act_rng: RngState::of(&self.act_rng),
            replay_rng: RngState::of(&self.replay_rng),
            replay: None,
            episode_seeds: self.episode_seeds.clone(),
            recent: self.recent.iter().copied().collect(),
            evals: self.evals.clone(),
            last_loss: self.last_loss,
            last_mean_q: self.last_mean_q,
        };
        checkpoint::write(
            path,
            CheckpointData {
                meta,
                online: self.learner.online().params(),
                target: self.learner.target().params(),
                adam_m: &self.learner.adam().m,
                adam_v: &self.learner.adam().v,
                replay: self.cfg.checkpoint_replay.then_some(&self.replay),
            },
        )
    }
}

/// `k` gradient steps of `learner` on minibatches of `batch_size` from `replay`; the stats of
/// the last one (`None` when `k = 0`).
fn learn_steps(
    learner: &mut Learner,
    replay: &ReplayBuffer,
    rng: &mut ChaCha8Rng,
    batch: &mut Batch,
    batch_size: usize,
    k: u64,
    timings: &mut Timings,
) -> Result<Option<UpdateStats>> {
    let mut last = None;
    for _ in 0..k {
        let t0 = Instant::now();
        replay.sample_into(batch_size, rng, batch)?;
        let t1 = Instant::now();
        let stats = learner.update(batch)?;
        timings.replay_sample_s += (t1 - t0).as_secs_f64();
        timings.update_s += t1.elapsed().as_secs_f64();
        last = Some(stats);
    }
    Ok(last)
}

/// Train a fresh run of `cfg` on environments `make_env(i)` (see [`Trainer::new`]) to the end.
pub fn train<E, F>(make_env: F, cfg: &DqnConfig, hooks: &mut dyn TrainHooks) -> Result<TrainReport>
where
    E: Environment + 'static,
    F: FnMut(usize) -> tsd_sim::Result<E>,
{
    Trainer::new(make_env, cfg)?.run(hooks)
}
