//! What a training run reports: its [`Progress`] after each episode, the results of its
//! evaluations ([`EvalResult`], [`EvalRecord`]), why it stopped, the [`TrainReport`] and where
//! its wall time went ([`Timings`]).

use serde::{Deserialize, Serialize};

use crate::QNetwork;

/// Episodes in the moving window of [`Progress`].
pub const RECENT_WINDOW: usize = 100;

/// A snapshot of training, given to [`crate::TrainHooks::on_episode`] (and serialisable as a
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
    pub(crate) fn close(&mut self, wall_s: f64) {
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
    pub(crate) fn add(&mut self, other: &Timings) {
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
