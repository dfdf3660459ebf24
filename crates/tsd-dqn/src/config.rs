//! [`DqnConfig`]: every hyperparameter of the DQN and of its training loop, with cleanrl's
//! names, and the two presets `paper` (Algorithm 1 of the paper) and `fast` (this project's,
//! tuned for wall time on two CPU cores). Both presets run through the same training loop.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::{DqnError, Result};

/// Upper limits of [`DqnConfig::validate`]: far beyond any useful run on a workstation, low
/// enough that a typo (an extra zero or ten) is an error instead of an allocation that aborts
/// the process or a loop that never ends.
pub mod limits {
    /// Hidden layers (the paper's network has 4).
    pub const MAX_HIDDEN_LAYERS: usize = 16;
    /// Width of one hidden layer (the paper's is 256); a 4096 × 4096 layer with Adam's two
    /// moments is 200 MB.
    pub const MAX_HIDDEN_WIDTH: usize = 4096;
    /// Replay memory capacity, transitions (the presets use 100,000 and 200,000): about
    /// 1.3 GB at the default observation.
    pub const MAX_BUFFER_SIZE: usize = 5_000_000;
    /// Minibatch size.
    pub const MAX_BATCH_SIZE: usize = 65_536;
    /// Training environments (each a physics world).
    pub const MAX_NUM_ENVS: usize = 256;
    /// Gradient steps per training round (the paper's is 200).
    pub const MAX_GRADIENT_STEPS: u64 = 100_000;
    /// Steps of one episode (the paper's is 1000).
    pub const MAX_EPISODE_STEPS: u64 = 1_000_000;
    /// Episodes of one evaluation or of the final test (the paper's are 30 and 100).
    pub const MAX_EVAL_EPISODES: u64 = 100_000;
    /// Steps of an n-step return.
    pub const MAX_N_STEP: u64 = 100;
}

/// When the ε of ε-greedy decays: over environment steps (cleanrl) or over episodes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ExplorationUnit {
    /// ε falls linearly over `exploration_fraction × total_timesteps` environment steps.
    Steps,
    /// ε falls linearly over `exploration_fraction × max_episodes` finished episodes.
    Episodes,
}

/// What `train_frequency` counts (stable-baselines3's `TrainFreq` unit).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrainUnit {
    /// Train every `train_frequency` vector steps (one step of every environment).
    Step,
    /// Train every `train_frequency` finished episodes (the paper's Algorithm 1).
    Episode,
}

/// The DQN's hyperparameters and the training loop's settings.
///
/// Units: `target_network_frequency` counts gradient steps; `train_frequency` counts vector
/// steps or episodes (see [`TrainUnit`]); `learning_starts` and `total_timesteps` count
/// environment steps (summed over all environments).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DqnConfig {
    /// Name of the preset this configuration started from (`paper`, `fast` or `custom`).
    pub preset: String,
    /// Seed of everything random: network initialisation, exploration, replay sampling and
    /// the training episodes' seeds.
    pub seed: u64,
    /// Widths of the hidden layers (ReLU after each); the paper's network is `[256; 4]`.
    pub hidden: Vec<usize>,
    /// Adam's learning rate.
    pub learning_rate: f32,
    /// Adam's β₁.
    pub adam_beta1: f32,
    /// Adam's β₂.
    pub adam_beta2: f32,
    /// Adam's ε (added to the square root of the second moment).
    pub adam_eps: f32,
    /// Capacity of the replay memory, in transitions.
    pub buffer_size: usize,
    /// Discount factor γ.
    pub gamma: f32,
    /// n-step returns: a transition's reward is the discounted sum of the next `n_step`
    /// rewards (fewer at the episode's end) and its bootstrap is discounted by γ^`n_step`; 1 is
    /// the one-step DQN.
    pub n_step: u64,
    /// Target network update rate: 1.0 copies the online network, less than 1 blends
    /// `target ← τ·online + (1 − τ)·target` (cleanrl).
    pub tau: f32,
    /// Update the target network every this many gradient steps.
    pub target_network_frequency: u64,
    /// Minibatch size of one gradient step.
    pub batch_size: usize,
    /// ε at the start of training.
    pub start_e: f32,
    /// ε at the end of the exploration period, and after it.
    pub end_e: f32,
    /// Fraction of the budget (`total_timesteps` or `max_episodes`, see `exploration_unit`)
    /// over which ε falls linearly from `start_e` to `end_e`.
    pub exploration_fraction: f32,
    /// What the exploration period is measured in.
    pub exploration_unit: ExplorationUnit,
    /// Environment steps collected before the first gradient step.
    pub learning_starts: u64,
    /// Train every this many vector steps or episodes (see `train_unit`).
    pub train_frequency: u64,
    /// What `train_frequency` counts.
    pub train_unit: TrainUnit,
    /// Gradient steps each time training runs.
    pub gradient_steps: u64,
    /// Double DQN: the online network picks the next action, the target network values it.
    pub double_dqn: bool,
    /// Huber (smooth L1, δ = 1) TD loss instead of the squared error.
    pub huber: bool,
    /// Clip the gradient's global L2 norm to this value (`None`: no clipping).
    pub max_grad_norm: Option<f32>,
    /// Number of training environments stepped together.
    pub num_envs: usize,
    /// Step the training environments on the rayon pool (worth it when a step is expensive).
    pub parallel_envs: bool,
    /// Overlap collection and learning (`train_unit = "step"` only): each round of
    /// `train_frequency` vector steps is collected with a copy of the online network from the
    /// round's start while the learner takes the round's `gradient_steps` on the replay memory
    /// as it was at the round's start; the round's transitions enter the memory after both.
    /// Still deterministic (a function of the configuration, bit for bit on one machine), but
    /// not the same run as `false` (the synchronous loop, whose gradient steps also see the
    /// round's own transitions).
    pub async_actor: bool,
    /// Budget in environment steps (0: unlimited).
    pub total_timesteps: u64,
    /// Budget in training episodes (0: unlimited).
    pub max_episodes: u64,
    /// The trainer truncates an episode after this many steps if the environment has not.
    pub max_episode_steps: u64,
    /// Evaluate the greedy policy every this many training episodes.
    pub eval_every_episodes: u64,
    /// Fresh greedy episodes per evaluation.
    pub eval_episodes: u64,
    /// Stop training when an evaluation's success rate reaches this value.
    pub success_threshold: f64,
    /// Fresh greedy episodes of the final test (the paper's Table 3), 0 to skip it.
    pub test_episodes: u64,
    /// Write a checkpoint every this many training episodes (0: only on stop), when the
    /// trainer has a checkpoint path.
    pub checkpoint_every_episodes: u64,
    /// Include the replay memory in checkpoints (about `2 × buffer_size × obs_dim × 4` bytes).
    pub checkpoint_replay: bool,
    /// Keep the network of the best evaluation so far and end the run with it (its final test
    /// and model); DQN's greedy success can fall again after a peak. Within one process: a
    /// resumed run starts a new best.
    pub keep_best: bool,
    /// The share of training episodes that act greedily (ε = 0) instead of ε-greedily, in
    /// [0, 1); 0 (every preset): none. Which episodes is a function of the episode's seed, so
    /// a resumed run keeps it. An ablation of the greedy policy's own states in the memory
    /// (docs/results.md, "The paper preset"): the ε-greedy data rarely holds the greedy
    /// policy's loops. Left out of the serialised form when 0, so that models and run
    /// folders of the presets read the same as before the field existed.
    #[serde(skip_serializing_if = "is_zero")]
    pub greedy_episodes: f32,
}

/// serde's complaint about one field's value, in the words of a configuration file:
/// `invalid value: integer `-3`, expected usize` becomes `expected a non-negative integer, got
/// integer `-3``.
fn type_problem(serde_message: &str) -> String {
    let plain = |t: &str| match t {
        "usize" | "u64" | "u32" => "a non-negative integer".to_string(),
        "f32" | "f64" => "a number".to_string(),
        "a sequence" => "a list".to_string(),
        "a boolean" => "true or false".to_string(),
        other => other.to_string(),
    };
    for lead in ["invalid type: ", "invalid value: "] {
        if let Some(rest) = serde_message.strip_prefix(lead) {
            if let Some((got, expected)) = rest.rsplit_once(", expected ") {
                return format!("expected {}, got {got}", plain(expected));
            }
        }
    }
    serde_message.to_string()
}

/// Settings laid over a preset, field by field (`tsd train --config`, the `config` of
/// `tsd.train`): a TOML file, TOML text, or a table (a JSON object, e.g. from a Python dict).
#[derive(Clone, Debug, PartialEq)]
pub enum ConfigLayer {
    /// A TOML file.
    File(PathBuf),
    /// TOML text; `origin` names it in errors.
    Toml {
        /// The document.
        text: String,
        /// Where it came from (`<string>`).
        origin: String,
    },
    /// A table of settings; `origin` names it in errors.
    Table {
        /// A JSON object of settings.
        table: Value,
        /// Where it came from (`config`).
        origin: String,
    },
}

impl ConfigLayer {
    /// The layer as a JSON table of settings, and where it came from.
    pub fn table(&self) -> Result<(Value, String)> {
        match self {
            ConfigLayer::File(path) => {
                let text = tsd_sim::fsio::read_regular_to_string(path)
                    .map_err(|e| DqnError::io(path, e))?;
                let origin = path.display().to_string();
                Ok((toml_table(&text, &origin)?, origin))
            }
            ConfigLayer::Toml { text, origin } => Ok((toml_table(text, origin)?, origin.clone())),
            ConfigLayer::Table { table, origin } => Ok((table.clone(), origin.clone())),
        }
    }

    /// `base` with this layer over it ([`DqnConfig::overlay`]); not validated.
    pub fn over(&self, base: &DqnConfig) -> Result<DqnConfig> {
        let (table, origin) = self.table()?;
        base.overlay(&table, &origin)
    }
}

/// A TOML document as a JSON table: a syntax error gives its line and column; a NaN or an
/// infinity names its field (neither is a valid setting, and JSON has neither).
pub fn toml_table(text: &str, origin: &str) -> Result<Value> {
    let value: toml::Value = toml::from_str(text).map_err(|e| DqnError::ConfigFile {
        path: origin.into(),
        problem: format!(
            "not a valid TOML configuration: {}",
            tsd_decomp::toml_error_line(text, &e)
        ),
    })?;
    toml_to_json(value, "config")
}

/// `value` as JSON; `field` names it in errors.
fn toml_to_json(value: toml::Value, field: &str) -> Result<Value> {
    Ok(match value {
        toml::Value::String(s) => Value::String(s),
        toml::Value::Integer(i) => Value::from(i),
        toml::Value::Float(f) => match serde_json::Number::from_f64(f) {
            Some(n) => Value::Number(n),
            None => return Err(DqnError::config(field, f, NOT_FINITE)),
        },
        toml::Value::Boolean(b) => Value::Bool(b),
        toml::Value::Datetime(d) => Value::String(d.to_string()),
        toml::Value::Array(a) => Value::Array(
            a.into_iter()
                .map(|v| toml_to_json(v, field))
                .collect::<Result<_>>()?,
        ),
        toml::Value::Table(t) => Value::Object(
            t.into_iter()
                .map(|(k, v)| {
                    // The fields are the top-level keys: they name what is wrong below them.
                    let f = if field == "config" {
                        k.clone()
                    } else {
                        field.to_string()
                    };
                    Ok((k, toml_to_json(v, &f)?))
                })
                .collect::<Result<_>>()?,
        ),
    })
}

/// The problem of a NaN or infinite setting (a front end's conversion of a dict says the same).
pub const NOT_FINITE: &str = "must be a finite number (NaN and infinity are not valid settings)";

/// Whether `x` is 0 (serde's `skip_serializing_if`).
fn is_zero(x: &f32) -> bool {
    *x == 0.0
}

impl Default for DqnConfig {
    fn default() -> Self {
        DqnConfig::paper()
    }
}

impl DqnConfig {
    /// The paper's Algorithm 1: one environment; collect one episode (at most 1000 steps)
    /// ε-greedily, then 200 gradient iterations on minibatches of 512; the target network is
    /// copied every 32 episodes (6400 gradient iterations); every 500 episodes the greedy policy runs 30 fresh
    /// episodes and training stops at a success rate of at least 0.98.
    ///
    /// Choices the paper leaves open: the target period counts **episodes**, as Algorithm 1's
    /// loop reads: the target network is copied after every 32 training rounds of 200
    /// iterations, i.e. every 6400 gradient steps (a period of 32 *iterations* makes the
    /// bootstrapped values grow without bound — mean Q 3e3 after 4400 steps at L = 6, with
    /// rewards below 1.1 per step: docs/results.md, "The paper preset"); ε falls linearly from 1.0
    /// to 0.1 over the first 10% of `max_episodes` = 20000 episodes (2000 episodes, the number
    /// the paper needed for L = 6); the squared TD error (no Huber), no double DQN, no clipping;
    /// a replay memory of 100 000 transitions.
    pub fn paper() -> Self {
        DqnConfig {
            preset: "paper".to_string(),
            seed: 0,
            hidden: vec![256; 4],
            learning_rate: 1e-3,
            adam_beta1: 0.9,
            adam_beta2: 0.999,
            adam_eps: 1e-8,
            buffer_size: 100_000,
            gamma: 0.99,
            n_step: 1,
            tau: 1.0,
            target_network_frequency: 32 * 200,
            batch_size: 512,
            start_e: 1.0,
            end_e: 0.1,
            exploration_fraction: 0.1,
            exploration_unit: ExplorationUnit::Episodes,
            learning_starts: 512,
            train_frequency: 1,
            train_unit: TrainUnit::Episode,
            gradient_steps: 200,
            double_dqn: false,
            huber: false,
            max_grad_norm: None,
            num_envs: 1,
            parallel_envs: false,
            async_actor: false,
            total_timesteps: 0,
            max_episodes: 20_000,
            max_episode_steps: 1000,
            eval_every_episodes: 500,
            eval_episodes: 30,
            success_threshold: 0.98,
            test_episodes: 100,
            checkpoint_every_episodes: 500,
            checkpoint_replay: true,
            keep_best: false,
            greedy_episodes: 0.0,
        }
    }

    /// This project's preset for wall time on two cores: the same network, 16 environments
    /// stepped together, one gradient step (batch 256) every 4 vector steps (a replay ratio of
    /// one gradient step per 64 environment steps), collected beside the learner
    /// (`async_actor`), 3-step returns, double DQN, Huber loss, gradient clipping at 10, a hard
    /// target copy every 100 gradient steps, ε from 1 to 0.1 over the first 2.5 % of 4 million
    /// environment steps (100,000), and an evaluation every 200 episodes over **100** fresh
    /// greedy episodes with the paper's ≥ 0.98 threshold (the paper's 30 episodes let models
    /// of 93–97/100 through: docs/results.md, "Training speed"). (Issue 14's ablation: the
    /// 3-step returns and the target period of 100 instead of 250 cut the 6 m run from about
    /// 480,000 steps and 80 s to about 140,000 steps and 20 s.)
    pub fn fast() -> Self {
        DqnConfig {
            preset: "fast".to_string(),
            learning_rate: 5e-4,
            buffer_size: 200_000,
            n_step: 3,
            target_network_frequency: 100,
            batch_size: 256,
            exploration_fraction: 0.025,
            exploration_unit: ExplorationUnit::Steps,
            learning_starts: 5_000,
            train_frequency: 4,
            train_unit: TrainUnit::Step,
            gradient_steps: 1,
            double_dqn: true,
            huber: true,
            max_grad_norm: Some(10.0),
            num_envs: 16,
            parallel_envs: true,
            async_actor: true,
            total_timesteps: 4_000_000,
            max_episodes: 0,
            eval_every_episodes: 200,
            eval_episodes: 100,
            checkpoint_every_episodes: 1000,
            checkpoint_replay: false,
            ..DqnConfig::paper()
        }
    }

    /// The preset for the SLE's building regime (`tsd_sim::SleRegime::Buildings`: doors,
    /// corridors, turns, pillars, walls close to the box), made to **fine-tune** a model of the
    /// empty SLE (`tsd train --init-model models/sle12.safetensors`): `fast`'s recipe with half
    /// its learning rate, ε from 0.3 to 0.05 over the first 25 % of 2 million steps,
    /// evaluations over 100 fresh episodes of the regime every 200 episodes, a stop at 0.95,
    /// and the best evaluated network kept. (From scratch, `fast`'s recipe in this regime
    /// peaked at 0.79–0.91 after about a million steps and then fell to 0.26–0.72:
    /// docs/results.md.) It keeps the recipe `fast` had before issue 14 (one-step returns, a
    /// target copy every 250 gradient steps, the synchronous loop): the faster recipe was not
    /// measured in this regime.
    pub fn buildings() -> Self {
        DqnConfig {
            preset: "buildings".to_string(),
            n_step: 1,
            target_network_frequency: 250,
            async_actor: false,
            learning_rate: 2.5e-4,
            buffer_size: 300_000,
            total_timesteps: 2_000_000,
            start_e: 0.3,
            end_e: 0.05,
            exploration_fraction: 0.25,
            learning_starts: 20_000,
            eval_episodes: 100,
            success_threshold: 0.95,
            keep_best: true,
            ..DqnConfig::fast()
        }
    }

    /// The preset called `name` (`paper`, `fast` or `buildings`).
    pub fn preset(name: &str) -> Result<Self> {
        match name {
            "paper" => Ok(DqnConfig::paper()),
            "fast" => Ok(DqnConfig::fast()),
            "buildings" => Ok(DqnConfig::buildings()),
            other => Err(DqnError::config(
                "preset",
                other,
                "unknown preset (expected `paper`, `fast` or `buildings`)",
            )),
        }
    }

    /// Parse a TOML document; absent fields take the [`Default`] (paper) values. The result is
    /// validated. Errors name the field (see [`DqnConfig::overlay`]).
    pub fn from_toml_str(text: &str) -> Result<Self> {
        ConfigLayer::Toml {
            text: text.to_string(),
            origin: "<string>".to_string(),
        }
        .over(&DqnConfig::default())
        .and_then(DqnConfig::validated)
    }

    /// Read and parse a TOML file (see [`DqnConfig::from_toml_str`]).
    pub fn from_toml_file(path: &Path) -> Result<Self> {
        ConfigLayer::File(path.to_path_buf())
            .over(&DqnConfig::default())
            .and_then(DqnConfig::validated)
    }

    /// `self` once [`DqnConfig::validate`] accepts it.
    fn validated(self) -> Result<Self> {
        self.validate()?;
        Ok(self)
    }

    /// This configuration with the table of settings `over` (a file's or a dict's, as JSON)
    /// laid over it field by field; `origin` names `over` in errors. Each field of `over` is
    /// tried on its own, so that an error names it: an unknown field, or a value of the wrong
    /// type, with the type the field expects (`batch_size = -3`: a non-negative integer). Not
    /// validated: the ranges are [`DqnConfig::validate`]'s.
    pub fn overlay(&self, over: &Value, origin: &str) -> Result<DqnConfig> {
        let Some(table) = over.as_object() else {
            return Err(DqnError::config(
                "config",
                origin,
                "expected a table of DQN settings",
            ));
        };
        let base = serde_json::to_value(self)
            .map_err(|e| DqnError::config("config", origin, e.to_string()))?;
        let mut merged = base.clone();
        for (key, value) in table {
            let mut one = base.clone();
            one[key] = value.clone();
            if let Err(e) = serde_json::from_value::<DqnConfig>(one) {
                return Err(DqnError::config(
                    key,
                    value,
                    format!("{} (in {origin})", type_problem(&e.to_string())),
                ));
            }
            merged[key] = value.clone();
        }
        serde_json::from_value(merged).map_err(|e| {
            DqnError::config(
                "config",
                origin,
                format!("not a valid DQN configuration: {e}"),
            )
        })
    }

    /// The configuration as a TOML document.
    pub fn to_toml_string(&self) -> Result<String> {
        toml::to_string(self).map_err(|e| DqnError::ConfigFile {
            path: "<string>".into(),
            problem: e.to_string(),
        })
    }

    /// The budget the exploration period is a fraction of, in its unit.
    pub fn exploration_budget(&self) -> u64 {
        match self.exploration_unit {
            ExplorationUnit::Steps => self.total_timesteps,
            ExplorationUnit::Episodes => self.max_episodes,
        }
    }

    /// The ε schedule in words, e.g. `ε 1 → 0.1 over the first 500 episodes (exploration_fraction
    /// 0.025 of max_episodes 20000)`: the period is a fraction of a budget, so a changed budget
    /// (`--max-episodes`) changes it; `tsd train` prints this line.
    pub fn exploration_summary(&self) -> String {
        let (unit, budget_name) = match self.exploration_unit {
            ExplorationUnit::Steps => ("env steps", "total_timesteps"),
            ExplorationUnit::Episodes => ("episodes", "max_episodes"),
        };
        let period = (f64::from(self.exploration_fraction) * self.exploration_budget() as f64)
            .round() as u64;
        format!(
            "ε {} → {} over the first {period} {unit} (exploration_fraction {} of {budget_name} {})",
            self.start_e,
            self.end_e,
            self.exploration_fraction,
            self.exploration_budget()
        )
    }

    /// Check every value's range (upper bounds in [`limits`]); the error names the field.
    pub fn validate(&self) -> Result<()> {
        self.validate_network()?;
        self.validate_learning()?;
        self.validate_loop()
    }

    /// The network, Adam and the replay memory.
    fn validate_network(&self) -> Result<()> {
        use limits::*;
        check(
            !self.hidden.is_empty() && self.hidden.iter().all(|&h| h > 0),
            "hidden",
            format!("{:?}", self.hidden),
            "needs at least one layer, every width > 0",
        )?;
        check(
            self.hidden.len() <= MAX_HIDDEN_LAYERS
                && self.hidden.iter().all(|&h| h <= MAX_HIDDEN_WIDTH),
            "hidden",
            format!("{:?}", self.hidden),
            &format!("at most {MAX_HIDDEN_LAYERS} layers of at most {MAX_HIDDEN_WIDTH} units"),
        )?;
        check(
            self.greedy_episodes.is_finite() && (0.0..1.0).contains(&self.greedy_episodes),
            "greedy_episodes",
            self.greedy_episodes,
            "must be in [0, 1): the share of training episodes acted greedily",
        )?;
        check(
            self.learning_rate.is_finite() && self.learning_rate > 0.0 && self.learning_rate <= 1.0,
            "learning_rate",
            self.learning_rate,
            "must be in (0, 1]",
        )?;
        check(
            unit(self.adam_beta1) && self.adam_beta1 < 1.0,
            "adam_beta1",
            self.adam_beta1,
            "must be in [0, 1)",
        )?;
        check(
            unit(self.adam_beta2) && self.adam_beta2 < 1.0,
            "adam_beta2",
            self.adam_beta2,
            "must be in [0, 1)",
        )?;
        check(
            self.adam_eps.is_finite() && self.adam_eps > 0.0,
            "adam_eps",
            self.adam_eps,
            "must be finite and > 0",
        )?;
        check(
            self.batch_size > 0 && self.batch_size <= MAX_BATCH_SIZE,
            "batch_size",
            self.batch_size,
            &format!("must be in 1..={MAX_BATCH_SIZE}"),
        )?;
        check(
            self.buffer_size <= MAX_BUFFER_SIZE,
            "buffer_size",
            self.buffer_size,
            &format!("must be at most {MAX_BUFFER_SIZE} transitions"),
        )?;
        check(
            self.buffer_size >= self.batch_size,
            "buffer_size",
            self.buffer_size,
            "must be at least batch_size",
        )?;
        Ok(())
    }

    /// The TD targets, exploration and training rounds.
    fn validate_learning(&self) -> Result<()> {
        use limits::*;
        check(unit(self.gamma), "gamma", self.gamma, "must be in [0, 1]")?;
        check(
            (1..=MAX_N_STEP).contains(&self.n_step),
            "n_step",
            self.n_step,
            &format!("must be in 1..={MAX_N_STEP}"),
        )?;
        check(
            unit(self.tau) && self.tau > 0.0,
            "tau",
            self.tau,
            "must be in (0, 1]",
        )?;
        check(
            self.target_network_frequency > 0,
            "target_network_frequency",
            self.target_network_frequency,
            "must be > 0",
        )?;
        check(
            unit(self.start_e),
            "start_e",
            self.start_e,
            "must be in [0, 1]",
        )?;
        check(unit(self.end_e), "end_e", self.end_e, "must be in [0, 1]")?;
        check(
            unit(self.exploration_fraction),
            "exploration_fraction",
            self.exploration_fraction,
            "must be in [0, 1]",
        )?;
        check(
            self.train_frequency > 0,
            "train_frequency",
            self.train_frequency,
            "must be > 0",
        )?;
        if let Some(c) = self.max_grad_norm {
            check(
                c.is_finite() && c > 0.0,
                "max_grad_norm",
                c,
                "must be finite and > 0",
            )?;
        }
        Ok(())
    }

    /// Environments, budgets, episodes and evaluations.
    fn validate_loop(&self) -> Result<()> {
        use limits::*;
        check(
            self.num_envs > 0 && self.num_envs <= MAX_NUM_ENVS,
            "num_envs",
            self.num_envs,
            &format!("must be in 1..={MAX_NUM_ENVS}"),
        )?;
        check(
            !self.async_actor || self.train_unit == TrainUnit::Step,
            "async_actor",
            self.async_actor,
            "overlapped collection needs train_unit = \"step\"",
        )?;
        check(
            (1..=MAX_GRADIENT_STEPS).contains(&self.gradient_steps),
            "gradient_steps",
            self.gradient_steps,
            &format!("must be in 1..={MAX_GRADIENT_STEPS} (0 would never train)"),
        )?;
        check(
            self.total_timesteps > 0 || self.max_episodes > 0,
            "total_timesteps",
            self.total_timesteps,
            "total_timesteps and max_episodes cannot both be 0 (unlimited)",
        )?;
        check(
            self.exploration_budget() > 0 || self.exploration_fraction == 0.0,
            "exploration_unit",
            format!("{:?}", self.exploration_unit),
            "the exploration period is a fraction of a budget that is 0 (unlimited)",
        )?;
        check(
            self.max_episode_steps > 0 && self.max_episode_steps <= MAX_EPISODE_STEPS,
            "max_episode_steps",
            self.max_episode_steps,
            &format!("must be in 1..={MAX_EPISODE_STEPS}"),
        )?;
        check(
            self.eval_every_episodes > 0,
            "eval_every_episodes",
            self.eval_every_episodes,
            "must be > 0",
        )?;
        check(
            self.eval_episodes > 0 && self.eval_episodes <= MAX_EVAL_EPISODES,
            "eval_episodes",
            self.eval_episodes,
            &format!("must be in 1..={MAX_EVAL_EPISODES}"),
        )?;
        check(
            self.test_episodes <= MAX_EVAL_EPISODES,
            "test_episodes",
            self.test_episodes,
            &format!("must be at most {MAX_EVAL_EPISODES}"),
        )?;
        check(
            self.success_threshold.is_finite() && (0.0..=1.0).contains(&self.success_threshold),
            "success_threshold",
            self.success_threshold,
            "must be in [0, 1]",
        )?;
        Ok(())
    }
}

/// `Ok` when `ok`, else the configuration error of `field`.
fn check(ok: bool, field: &str, value: impl ToString, problem: &str) -> Result<()> {
    if ok {
        Ok(())
    } else {
        Err(DqnError::config(field, value, problem))
    }
}

/// Whether `x` is a finite number in [0, 1].
fn unit(x: f32) -> bool {
    x.is_finite() && (0.0..=1.0).contains(&x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_exploration_summary_names_the_period_and_its_budget() {
        let mut c = DqnConfig::paper();
        assert_eq!(
            c.exploration_summary(),
            "ε 1 → 0.1 over the first 2000 episodes (exploration_fraction 0.1 of max_episodes 20000)"
        );
        c.max_episodes = 1000;
        assert!(c
            .exploration_summary()
            .contains("over the first 100 episodes"));
        let f = DqnConfig::fast();
        assert!(
            f.exploration_summary().contains("env steps"),
            "{}",
            f.exploration_summary()
        );
    }

    #[test]
    fn presets_are_valid_and_round_trip_through_toml() {
        for cfg in [
            DqnConfig::paper(),
            DqnConfig::fast(),
            DqnConfig::buildings(),
        ] {
            cfg.validate().expect("preset must validate");
            let text = cfg.to_toml_string().expect("serialise");
            let back = DqnConfig::from_toml_str(&text).expect("parse back");
            assert_eq!(back, cfg, "toml round trip changed preset {}", cfg.preset);
        }
    }

    #[test]
    fn issue_14_options_leave_paper_and_buildings_as_they_were() {
        for cfg in [DqnConfig::paper(), DqnConfig::buildings()] {
            assert_eq!(cfg.n_step, 1, "{}", cfg.preset);
            assert!(!cfg.async_actor, "{}", cfg.preset);
        }
        assert_eq!(DqnConfig::paper().target_network_frequency, 32 * 200);
        assert_eq!(DqnConfig::buildings().target_network_frequency, 250);
        let fast = DqnConfig::fast();
        assert!(fast.async_actor && fast.n_step == 3 && fast.target_network_frequency == 100);
    }

    #[test]
    fn unknown_config_field_is_refused() {
        let err = DqnConfig::from_toml_str("learning_rat = 0.1").unwrap_err();
        assert!(
            err.to_string().contains("learning_rat"),
            "error should name the unknown field: {err}"
        );
    }

    #[test]
    fn out_of_range_value_names_its_field() {
        let err = DqnConfig::from_toml_str("gamma = 1.5").unwrap_err();
        assert!(
            matches!(err, DqnError::Config { ref field, .. } if field == "gamma"),
            "{err}"
        );
    }

    #[test]
    fn sizes_that_would_exhaust_memory_are_refused_naming_the_field() {
        for (text, field) in [
            ("buffer_size = 10000000000", "buffer_size"),
            ("hidden = [1000000000]", "hidden"),
            (
                "hidden = [8, 8, 8, 8, 8, 8, 8, 8, 8, 8, 8, 8, 8, 8, 8, 8, 8]",
                "hidden",
            ),
            (
                "batch_size = 100000000\nbuffer_size = 100000000",
                "batch_size",
            ),
            ("num_envs = 100000000", "num_envs"),
            ("gradient_steps = 1000000000", "gradient_steps"),
            ("max_episode_steps = 1000000000000", "max_episode_steps"),
            ("eval_episodes = 1000000000000", "eval_episodes"),
            ("test_episodes = 1000000000000", "test_episodes"),
            ("learning_rate = 1e38", "learning_rate"),
        ] {
            match DqnConfig::from_toml_str(text) {
                Err(DqnError::Config { field: f, .. }) => assert_eq!(f, field, "{text}"),
                other => panic!("{text}: expected a config error, got {other:?}"),
            }
        }
    }

    /// The field and the type it expects, for a value of the wrong type, from TOML and from a
    /// table (a Python dict); `batch_size = -3` once gave serde's words about `config`.
    #[test]
    fn a_value_of_the_wrong_type_names_its_field_and_the_type_it_expects() {
        let cases = [
            ("batch_size = -3", "batch_size", "a non-negative integer"),
            ("batch_size = 2.5", "batch_size", "a non-negative integer"),
            ("learning_rate = \"fast\"", "learning_rate", "a number"),
            ("hidden = [64, -1]", "hidden", "a non-negative integer"),
            ("hidden = 64", "hidden", "a list"),
            ("double_dqn = 1", "double_dqn", "true or false"),
            ("max_grad_norm = \"x\"", "max_grad_norm", "a number"),
            (
                "exploration_unit = \"days\"",
                "exploration_unit",
                "`steps` or `episodes`",
            ),
        ];
        for (text, field, expected) in cases {
            match DqnConfig::from_toml_str(text) {
                Err(e @ DqnError::Config { .. }) => {
                    let msg = e.to_string();
                    assert!(
                        matches!(&e, DqnError::Config { field: f, .. } if f == field)
                            && msg.contains(&format!("expected {expected}")),
                        "{text}: {msg}"
                    );
                }
                other => panic!("{text}: expected a config error naming {field}, got {other:?}"),
            }
            // The same value in a table.
            let table: Value =
                serde_json::to_value(toml::from_str::<toml::Value>(text).unwrap()).unwrap();
            let e = DqnConfig::fast().overlay(&table, "config").unwrap_err();
            assert!(
                matches!(&e, DqnError::Config { field: f, .. } if f == field),
                "{text} as a table: {e}"
            );
        }
    }

    #[test]
    fn a_nan_or_infinite_setting_names_its_field() {
        for (text, field) in [
            ("learning_rate = nan", "learning_rate"),
            ("max_grad_norm = inf", "max_grad_norm"),
            ("hidden = [8]\ngamma = -inf", "gamma"),
        ] {
            match DqnConfig::from_toml_str(text) {
                Err(e @ DqnError::Config { .. }) => assert!(
                    matches!(&e, DqnError::Config { field: f, .. } if f == field)
                        && e.to_string().contains("finite"),
                    "{text}: {e}"
                ),
                other => panic!("{text}: expected a config error naming {field}, got {other:?}"),
            }
        }
    }

    #[test]
    fn a_toml_syntax_error_gives_its_line() {
        let err = DqnConfig::from_toml_str("hidden = [8]\nlearning_rate = ")
            .unwrap_err()
            .to_string();
        assert!(err.contains("line 2"), "{err}");
    }

    #[test]
    fn partial_toml_keeps_paper_defaults() {
        let cfg = DqnConfig::from_toml_str("batch_size = 64\nbuffer_size = 1000").unwrap();
        assert_eq!(cfg.batch_size, 64);
        assert_eq!(
            cfg.gradient_steps, 200,
            "absent field must keep the paper value"
        );
    }
}
