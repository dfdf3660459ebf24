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

use std::collections::{HashMap, VecDeque};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tsd_sim::{AutoReset, BatchEnv, Environment};

use crate::checkpoint::{save_safetensors, LoadedFile, OwnedTensor};
use crate::network::argmax;
use crate::replay::Batch;
use crate::{
    linear_schedule, DqnConfig, DqnError, ExplorationUnit, Learner, QNetwork, ReplayBuffer, Result,
    TrainUnit, UpdateStats,
};

/// First seed of the evaluation episodes.
pub const EVAL_SEED_BASE: u64 = 1_000_000;
/// First seed of the final test episodes.
pub const TEST_SEED_BASE: u64 = 2_000_000;
/// Episodes in the moving window of [`Progress`].
pub const RECENT_WINDOW: usize = 100;
/// Metadata key of a checkpoint's JSON state.
const CHECKPOINT_KEY: &str = "tsd_checkpoint";

/// SplitMix64: a well-mixed 64-bit function of `x`.
fn splitmix64(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

/// The reset seed of training episode `k` of a run seeded `seed` (top bit set, so it never
/// equals an evaluation or test seed).
pub fn train_seed(seed: u64, k: u64) -> u64 {
    splitmix64(splitmix64(seed) ^ k) | (1 << 63)
}

/// A snapshot of training, given to [`TrainHooks::on_episode`] (and serialisable as a
/// metrics line).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Progress {
    /// Training episodes finished.
    pub episodes: u64,
    /// Environment steps taken (all environments).
    pub env_steps: u64,
    /// Gradient steps taken.
    pub gradient_steps: u64,
    /// Current ε.
    pub epsilon: f32,
    /// Return of the episode that just finished.
    pub episode_return: f64,
    /// Length of the episode that just finished.
    pub episode_length: u64,
    /// Whether it succeeded.
    pub episode_success: bool,
    /// Mean return of the last [`RECENT_WINDOW`] episodes.
    pub recent_return: f64,
    /// Success rate of the last [`RECENT_WINDOW`] episodes.
    pub recent_success: f64,
    /// Mean length of the last [`RECENT_WINDOW`] episodes.
    pub recent_length: f64,
    /// TD loss of the last gradient step.
    pub loss: f32,
    /// Mean Q of the chosen actions in the last gradient step.
    pub mean_q: f32,
    /// Success rate of the last evaluation, if any.
    pub last_eval_success: Option<f64>,
    /// Environment steps per second of wall time since this run (or resume) started.
    pub steps_per_s: f64,
    /// Wall time since this run (or resume) started, in seconds.
    pub elapsed_s: f64,
}

/// The outcome of a batch of greedy episodes.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EvalResult {
    /// Episodes run.
    pub episodes: u64,
    /// Episodes that ended in success.
    pub successes: u64,
    /// `successes / episodes`.
    pub success_rate: f64,
    /// Mean undiscounted return.
    pub mean_return: f64,
    /// Mean episode length in steps.
    pub mean_length: f64,
}

/// Which kind of greedy run an [`EvalRecord`] is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EvalKind {
    /// A periodic evaluation (the stopping criterion).
    Eval,
    /// The final test (the paper's Table 3).
    Test,
}

/// One evaluation or test, with when it happened.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalRecord {
    /// Evaluation or final test.
    pub kind: EvalKind,
    /// Index of the evaluation round (0 for the test).
    pub round: u64,
    /// Training episodes finished at the time.
    pub episodes: u64,
    /// Environment steps taken at the time.
    pub env_steps: u64,
    /// Gradient steps taken at the time.
    pub gradient_steps: u64,
    /// The result.
    pub result: EvalResult,
}

/// Why training stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// An evaluation reached `success_threshold`.
    Solved,
    /// `total_timesteps` or `max_episodes` was spent.
    Budget,
    /// The stop flag was raised (Ctrl-C).
    Interrupted,
}

/// What a training run produced.
#[derive(Clone, Debug)]
pub struct TrainReport {
    /// Why it stopped.
    pub stop_reason: StopReason,
    /// Training episodes finished.
    pub episodes: u64,
    /// Environment steps taken.
    pub env_steps: u64,
    /// Gradient steps taken.
    pub gradient_steps: u64,
    /// Wall time of this run (since start or resume), in seconds.
    pub wall_s: f64,
    /// Every evaluation of the run (and of the runs it resumed), the test last.
    pub evals: Vec<EvalRecord>,
    /// The periodic evaluation of the network the run ends with: the last one, or with
    /// `keep_best` the best one (whose network is kept).
    pub final_eval: Option<EvalResult>,
    /// The final test over `test_episodes` fresh episodes (skipped when interrupted).
    pub test: Option<EvalResult>,
    /// The trained online network.
    pub network: QNetwork,
    /// Where this run's wall time went.
    pub timings: Timings,
}

/// Where a run's wall time went, in seconds (since the start or resume of this run). The
/// parts are measured around the loop's phases; `other` is the rest of the wall time (hooks,
/// metrics, bookkeeping).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Timings {
    /// Stepping the training environments (the physics) and resetting ended episodes.
    pub env_step_s: f64,
    /// Choosing actions: ε draws and the online network's forward pass.
    pub act_s: f64,
    /// Writing transitions into the replay memory.
    pub replay_push_s: f64,
    /// Drawing minibatches from the replay memory.
    pub replay_sample_s: f64,
    /// Gradient steps (forward, backward, Adam, target copies).
    pub update_s: f64,
    /// Periodic evaluations and the final test.
    pub eval_s: f64,
    /// Writing checkpoints.
    pub checkpoint_s: f64,
    /// The rest of the wall time.
    pub other_s: f64,
    /// Wall time of the run.
    pub wall_s: f64,
    /// Overlapped mode (`async_actor`): wall time of the rounds in which the actor (acting,
    /// stepping, staging; counted above) and the learner (sampling, gradient steps; counted
    /// above) ran side by side. The parts above then add up to more than the wall time.
    #[serde(default)]
    pub overlapped_s: f64,
    /// Overlapped mode: the actor's busy time within the overlapped rounds.
    #[serde(default)]
    pub actor_busy_s: f64,
    /// Overlapped mode: the learner's busy time within the overlapped rounds.
    #[serde(default)]
    pub learner_busy_s: f64,
}

impl Timings {
    /// `other_s` and `wall_s` from the run's total wall time.
    fn close(&mut self, wall_s: f64) {
        let parts = self.env_step_s
            + self.act_s
            + self.replay_push_s
            + self.replay_sample_s
            + self.update_s
            + self.eval_s
            + self.checkpoint_s;
        // Time the two halves of an overlapped round spent side by side counts once.
        let serial = parts - self.actor_busy_s - self.learner_busy_s + self.overlapped_s;
        self.wall_s = wall_s;
        self.other_s = (wall_s - serial).max(0.0);
    }

    /// Add `other`'s measured parts (not `other_s`, `wall_s` or the overlap fields).
    fn add(&mut self, other: &Timings) {
        self.env_step_s += other.env_step_s;
        self.act_s += other.act_s;
        self.replay_push_s += other.replay_push_s;
        self.replay_sample_s += other.replay_sample_s;
        self.update_s += other.update_s;
        self.eval_s += other.eval_s;
        self.checkpoint_s += other.checkpoint_s;
    }

    /// One line per part with its share of the wall time, for people.
    pub fn table(&self) -> String {
        let w = self.wall_s.max(1e-9);
        let rows = [
            ("env stepping", self.env_step_s),
            ("action selection", self.act_s),
            ("replay push", self.replay_push_s),
            ("replay sampling", self.replay_sample_s),
            ("gradient steps", self.update_s),
            ("evaluations", self.eval_s),
            ("checkpoints", self.checkpoint_s),
            ("other", self.other_s),
        ];
        let mut out = String::new();
        for (name, v) in rows {
            out.push_str(&format!(
                "{name:>17}: {v:9.2} s ({:5.1} %)\n",
                100.0 * v / w
            ));
        }
        if self.overlapped_s > 0.0 {
            out.push_str(&format!(
                "{:>17}: {:9.2} s ({:5.1} %) of rounds with the actor (busy {:.2} s) beside the learner (busy {:.2} s)\n",
                "overlapped",
                self.overlapped_s,
                100.0 * self.overlapped_s / w,
                self.actor_busy_s,
                self.learner_busy_s
            ));
        }
        out.push_str(&format!("{:>17}: {:9.2} s", "wall", self.wall_s));
        out
    }
}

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

/// The loop's counters (all saved in checkpoints).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Counters {
    /// Training episodes finished.
    pub episodes: u64,
    /// Training episodes started (the index of the next training seed).
    pub episodes_started: u64,
    /// Environment steps taken.
    pub env_steps: u64,
    /// Vector steps taken.
    pub vector_steps: u64,
    /// Evaluation rounds run.
    pub eval_rounds: u64,
    /// Episodes finished since training last ran (episode-unit training).
    pub episodes_since_train: u64,
    /// Evaluate when `episodes` reaches this.
    pub next_eval_at: u64,
    /// Checkpoint when `episodes` reaches this.
    pub next_checkpoint_at: u64,
}

/// A ChaCha stream's position, to restore it exactly.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct RngState {
    seed: [u8; 32],
    stream: u64,
    /// `u128` as decimal text (JSON numbers are not that wide everywhere).
    word_pos: String,
}

impl RngState {
    fn of(rng: &ChaCha8Rng) -> Self {
        RngState {
            seed: rng.get_seed(),
            stream: rng.get_stream(),
            word_pos: rng.get_word_pos().to_string(),
        }
    }

    fn restore(&self, path: &Path, field: &str) -> Result<ChaCha8Rng> {
        let pos: u128 = self
            .word_pos
            .parse()
            .map_err(|_| DqnError::bad_model(path, field, "word_pos is not an integer"))?;
        let mut rng = ChaCha8Rng::from_seed(self.seed);
        rng.set_stream(self.stream);
        rng.set_word_pos(pos);
        Ok(rng)
    }
}

/// Replay ring state of a checkpoint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct ReplayMeta {
    capacity: usize,
    obs_dim: usize,
    pos: usize,
    len: usize,
}

/// The JSON part of a checkpoint.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct CheckpointMeta {
    version: String,
    config: DqnConfig,
    sizes: Vec<usize>,
    counters: Counters,
    gradient_steps: u64,
    adam_t: u64,
    act_rng: RngState,
    replay_rng: RngState,
    replay: Option<ReplayMeta>,
    episode_seeds: Vec<u64>,
    recent: Vec<(f64, bool, u64)>,
    evals: Vec<EvalRecord>,
    last_loss: f32,
    last_mean_q: f32,
}

/// An episode that ended in a vector step.
struct Finished {
    /// (return, success, length).
    summary: (f64, bool, u64),
    /// Training episodes finished, this one included.
    episode: u64,
}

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
        let file = LoadedFile::read(path)?;
        let text = file.metadata_string(CHECKPOINT_KEY)?;
        let meta: CheckpointMeta = serde_json::from_str(&text)
            .map_err(|e| DqnError::bad_model(path, CHECKPOINT_KEY, e.to_string()))?;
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
        let st = file.tensors()?;
        let n = t.learner.online().num_params();
        let online = file.f32_tensor(&st, "online", n)?;
        let target = file.f32_tensor(&st, "target", n)?;
        let m = file.f32_tensor(&st, "adam.m", n)?;
        let v = file.f32_tensor(&st, "adam.v", n)?;
        t.learner
            .restore(&online, &target, m, v, meta.adam_t, meta.gradient_steps)?;
        if let Some(r) = &meta.replay {
            t.restore_replay(&file, &st, r)?;
        }
        t.act_rng = meta.act_rng.restore(path, "act_rng")?;
        t.replay_rng = meta.replay_rng.restore(path, "replay_rng")?;
        t.counters = meta.counters;
        t.recent = meta.recent.into_iter().collect();
        t.evals = meta.evals;
        t.last_loss = meta.last_loss;
        t.last_mean_q = meta.last_mean_q;
        let seeds: Vec<Option<u64>> = meta.episode_seeds.iter().copied().map(Some).collect();
        t.start_episodes(&seeds)?;
        Ok(t)
    }

    /// Put the checkpoint's replay memory `r` into the trainer (copied transition by
    /// transition when the run continues with another `buffer_size`).
    fn restore_replay(
        &mut self,
        file: &LoadedFile,
        st: &safetensors::SafeTensors<'_>,
        r: &ReplayMeta,
    ) -> Result<()> {
        let cap_d = r.capacity * r.obs_dim;
        let rb = ReplayBuffer::from_arrays(
            r.capacity,
            r.obs_dim,
            r.pos,
            r.len,
            file.f32_tensor(st, "replay.obs", cap_d)?,
            file.f32_tensor(st, "replay.next_obs", cap_d)?,
            file.u32_tensor(st, "replay.actions", r.capacity)?,
            file.f32_tensor(st, "replay.rewards", r.capacity)?,
            file.f32_tensor(st, "replay.dones", r.capacity)?,
        )
        .ok_or_else(|| DqnError::bad_model(&file.path, "replay", "inconsistent ring state"))?;
        if rb.obs_dim() != self.obs_dim {
            return Err(DqnError::bad_model(&file.path, "replay", "obs_dim differs"));
        }
        if rb.capacity() == self.cfg.buffer_size {
            self.replay = rb;
        } else {
            for i in 0..rb.len() {
                let tr = rb.get(i).expect("i < len");
                self.replay.push(
                    tr.obs,
                    tr.action as usize,
                    tr.reward,
                    tr.next_obs,
                    tr.terminated,
                )?;
            }
        }
        Ok(())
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
                if learning && self.counters.vector_steps % self.cfg.train_frequency == 0 {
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
            let mut solved = false;
            if self.counters.episodes >= self.counters.next_eval_at {
                while self.counters.next_eval_at <= self.counters.episodes {
                    self.counters.next_eval_at += self.cfg.eval_every_episodes;
                }
                let round = self.counters.eval_rounds;
                self.counters.eval_rounds += 1;
                let base = EVAL_SEED_BASE + round * self.cfg.eval_episodes;
                let result = self.evaluate(self.cfg.eval_episodes, base)?;
                solved = result.success_rate >= self.cfg.success_threshold;
                if self.cfg.keep_best
                    && best
                        .as_ref()
                        .is_none_or(|b| result.success_rate > b.0.success_rate)
                {
                    best = Some((result.clone(), self.learner.online().clone()));
                }
                let rec = self.record(EvalKind::Eval, round, result);
                hooks.on_eval(&rec);
            }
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
        let n = self.learner.online().num_params();
        let mut tensors = vec![
            OwnedTensor::f32("online", vec![n], self.learner.online().params()),
            OwnedTensor::f32("target", vec![n], self.learner.target().params()),
            OwnedTensor::f32("adam.m", vec![n], &self.learner.adam().m),
            OwnedTensor::f32("adam.v", vec![n], &self.learner.adam().v),
        ];
        let replay = if self.cfg.checkpoint_replay {
            let arr = self.replay.arrays();
            let (o, no, a, r, d) = (arr.obs, arr.next_obs, arr.actions, arr.rewards, arr.dones);
            let cap = self.replay.capacity();
            let od = self.replay.obs_dim();
            tensors.push(OwnedTensor::f32("replay.obs", vec![cap, od], o));
            tensors.push(OwnedTensor::f32("replay.next_obs", vec![cap, od], no));
            tensors.push(OwnedTensor::u32("replay.actions", vec![cap], a));
            tensors.push(OwnedTensor::f32("replay.rewards", vec![cap], r));
            tensors.push(OwnedTensor::f32("replay.dones", vec![cap], d));
            Some(ReplayMeta {
                capacity: cap,
                obs_dim: od,
                pos: self.replay.position(),
                len: self.replay.len(),
            })
        } else {
            None
        };
        let meta = CheckpointMeta {
            version: env!("CARGO_PKG_VERSION").to_string(),
            config: self.cfg.clone(),
            sizes: self.learner.online().sizes().to_vec(),
            counters: self.counters.clone(),
            gradient_steps: self.learner.gradient_steps(),
            adam_t: self.learner.adam().t,
            act_rng: RngState::of(&self.act_rng),
            replay_rng: RngState::of(&self.replay_rng),
            replay,
            episode_seeds: self.episode_seeds.clone(),
            recent: self.recent.iter().copied().collect(),
            evals: self.evals.clone(),
            last_loss: self.last_loss,
            last_mean_q: self.last_mean_q,
        };
        let json = serde_json::to_string(&meta)
            .map_err(|e| DqnError::bad_model(path, CHECKPOINT_KEY, e.to_string()))?;
        let mut md = HashMap::new();
        md.insert(CHECKPOINT_KEY.to_string(), json);
        save_safetensors(path, &tensors, md)
    }
}

/// ε of the configuration `c` at the counters `k`.
fn epsilon_at(c: &DqnConfig, k: &Counters) -> f32 {
    let duration = f64::from(c.exploration_fraction) * c.exploration_budget() as f64;
    let t = match c.exploration_unit {
        ExplorationUnit::Steps => k.env_steps,
        ExplorationUnit::Episodes => k.episodes,
    };
    linear_schedule(c.start_e, c.end_e, duration, t as f64)
}

/// Whether the training episode of seed `seed` acts greedily, for a share `share` of the
/// episodes (`DqnConfig::greedy_episodes`): a function of the seed alone, so resuming keeps it.
fn greedy_episode(share: f32, seed: u64) -> bool {
    // Uniform in [0, 1) from the seed's hash; not computed at all when the share is 0.
    share > 0.0
        && ((splitmix64(seed ^ 0x6772_6565_6479_2121) >> 11) as f64 / (1u64 << 53) as f64)
            < f64::from(share)
}

/// The seed of the next training episode to start (and count it as started).
fn next_train_seed(c: &DqnConfig, k: &mut Counters) -> u64 {
    let seed = train_seed(c.seed, k.episodes_started);
    k.episodes_started += 1;
    seed
}

/// Reset environment `i` of `envs` into a new training episode from `seeds[i]` where it is
/// `Some`, and remember the seed.
fn start_episodes<E: Environment + 'static>(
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

/// Transitions of an overlapped round, held until the round's gradient steps are done (they
/// sample the replay memory as it was when the round began).
#[derive(Debug, Default)]
struct Staged {
    obs: Vec<f32>,
    next_obs: Vec<f32>,
    actions: Vec<usize>,
    rewards: Vec<f32>,
    terminated: Vec<bool>,
}

impl Staged {
    fn clear(&mut self) {
        self.obs.clear();
        self.next_obs.clear();
        self.actions.clear();
        self.rewards.clear();
        self.terminated.clear();
    }

    /// Push every staged transition into `replay`, in order, and empty the stage.
    fn drain_into(&mut self, replay: &mut ReplayBuffer, d: usize) -> Result<()> {
        for (i, &a) in self.actions.iter().enumerate() {
            replay.push(
                &self.obs[i * d..(i + 1) * d],
                a,
                self.rewards[i],
                &self.next_obs[i * d..(i + 1) * d],
                self.terminated[i],
            )?;
        }
        self.clear();
        Ok(())
    }
}

/// n-step returns (`n_step`): each environment's last `n - 1` steps wait until the n-th
/// step or the episode's end, then leave as transitions `(s_t, a_t, Σ_{j<m} γʲ r_{t+j},
/// s_{t+m}, terminated)` with m = n, or m < n at the episode's end. The learner bootstraps
/// with γⁿ: exact for m = n and for terminated episodes (no bootstrap); an episode cut by its
/// step limit bootstraps its last m < n transitions with γⁿ instead of γᵐ. With n = 1 the
/// transitions pass straight through.
#[derive(Debug)]
struct NStep {
    n: usize,
    gamma: f32,
    /// Per environment: (observation, action, reward) of the waiting steps, oldest first.
    pending: Vec<VecDeque<(Vec<f32>, usize, f32)>>,
}

impl NStep {
    fn new(n: u64, gamma: f32, envs: usize) -> Self {
        NStep {
            n: n.max(1) as usize,
            gamma,
            pending: (0..envs).map(|_| VecDeque::new()).collect(),
        }
    }

    /// The discounted sum of env `i`'s waiting rewards.
    fn ret(&self, i: usize) -> f32 {
        let mut g = 0.0f32;
        for &(_, _, r) in self.pending[i].iter().rev() {
            g = r + self.gamma * g;
        }
        g
    }

    /// Environment `i` took `action` in `obs`, got `reward` and `next_obs`; `ended` when its
    /// episode ended (terminated or cut).
    #[allow(clippy::too_many_arguments)]
    fn push(
        &mut self,
        i: usize,
        obs: &[f32],
        action: usize,
        reward: f32,
        next_obs: &[f32],
        terminated: bool,
        ended: bool,
        sink: &mut Sink<'_>,
    ) -> Result<()> {
        if self.n == 1 {
            return sink.push(obs, action, reward, next_obs, terminated);
        }
        self.pending[i].push_back((obs.to_vec(), action, reward));
        if self.pending[i].len() == self.n || ended {
            while !self.pending[i].is_empty() {
                let g = self.ret(i);
                let (o, a, _) = self.pending[i].pop_front().expect("not empty");
                sink.push(&o, a, g, next_obs, terminated)?;
                if !ended {
                    break;
                }
            }
        }
        Ok(())
    }
}

/// Where a vector step's transitions go.
enum Sink<'a> {
    /// Straight into the replay memory (synchronous mode).
    Replay(&'a mut ReplayBuffer),
    /// Onto the stage of an overlapped round.
    Stage(&'a mut Staged),
}

impl Sink<'_> {
    fn push(
        &mut self,
        obs: &[f32],
        action: usize,
        reward: f32,
        next_obs: &[f32],
        terminated: bool,
    ) -> Result<()> {
        match self {
            Sink::Replay(r) => r.push(obs, action, reward, next_obs, terminated),
            Sink::Stage(s) => {
                s.obs.extend_from_slice(obs);
                s.next_obs.extend_from_slice(next_obs);
                s.actions.push(action);
                s.rewards.push(reward);
                s.terminated.push(terminated);
                Ok(())
            }
        }
    }
}

/// The acting half of a trainer: the training environments, the exploration stream and the
/// counters, borrowed so that it can run beside the learner.
struct Actor<'a, E: Environment + 'static> {
    cfg: &'a DqnConfig,
    envs: &'a mut BatchEnv<E>,
    obs: &'a mut Vec<f32>,
    actions: &'a mut Vec<usize>,
    reset_seeds: &'a mut Vec<Option<u64>>,
    episode_seeds: &'a mut Vec<u64>,
    act_rng: &'a mut ChaCha8Rng,
    counters: &'a mut Counters,
    timings: &'a mut Timings,
    obs_dim: usize,
    n_actions: usize,
    /// The network acting (the online network, or in overlapped mode its copy from the
    /// start of the round).
    net: &'a QNetwork,
    /// The n-step returns in the making.
    nstep: &'a mut NStep,
}

impl<E: Environment + 'static> Actor<'_, E> {
    /// One step of every training environment with the ε-greedy actions of `self.net`; the transitions
    /// go to `sink` in environment order; returns the episodes that finished.
    fn step(&mut self, sink: &mut Sink<'_>) -> Result<Vec<Finished>> {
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

/// Train a fresh run of `cfg` on environments `make_env(i)` (see [`Trainer::new`]) to the end.
pub fn train<E, F>(make_env: F, cfg: &DqnConfig, hooks: &mut dyn TrainHooks) -> Result<TrainReport>
where
    E: Environment + 'static,
    F: FnMut(usize) -> tsd_sim::Result<E>,
{
    Trainer::new(make_env, cfg)?.run(hooks)
}

#[cfg(test)]
mod greedy_episode_tests {
    use super::greedy_episode;

    #[test]
    fn the_greedy_share_of_training_episodes_is_the_configured_one() {
        for share in [0.0f32, 0.1, 0.25, 0.5, 0.9] {
            let n = 100_000u64;
            let greedy = (0..n)
                .filter(|&k| greedy_episode(share, super::train_seed(7, k)))
                .count() as f64;
            let got = greedy / n as f64;
            assert!(
                (got - f64::from(share)).abs() < 0.01,
                "share {share}: {got} of the episodes acted greedily"
            );
        }
    }
}
