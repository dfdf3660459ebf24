//! One training run in the standard learning environment, for both front ends (`tsd train`
//! and `tsd.train`): they translate their arguments into a [`RunRequest`], and print or return
//! the [`RunOutcome`].
//!
//! [`prepare`] checks everything that can be refused, in this order: the arguments that
//! exclude each other, the settings ([`Settings`]: a preset, then a file or a table, then the
//! single overrides), the regime ([`default_regime`] unless given), the run to resume, the SLE
//! side (given, or the initial model's, or the resumed run's; a mismatch is refused), the
//! environment, the initial model, whether the run folder can take the run; then it builds the
//! trainer. Only then does it create the run folder ([`crate::run_folder`]) and write its
//! `config.toml`: a refused run leaves no folder behind. [`PreparedRun::train`] trains (or
//! continues the checkpoint's run), writes every episode, evaluation and the timings to
//! `metrics.jsonl`, and finishes: the checkpoint, `model.safetensors`, the `--model-out` copy
//! and `summary.json`.

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use serde_json::Value;
use tsd_sim::pair::PairArgs;
use tsd_sim::{EnvConfig, PushEnv, SleRegime};

use crate::run_folder::{self, FolderInUse, CHECKPOINT_FILE};
use crate::{
    ConfigLayer, DqnConfig, DqnError, EvalRecord, Model, Progress, QNetwork, TrainHooks,
    TrainReport, Trainer,
};

/// How a front end spells its arguments, for the messages of the errors.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ArgNames {
    /// The SLE side.
    pub sle_size: &'static str,
    /// The initial model.
    pub init_model: &'static str,
    /// Resuming.
    pub resume: &'static str,
    /// The run folder.
    pub out: &'static str,
}

impl ArgNames {
    /// The names of the object, the robot and the sensing conditions' arguments.
    pub fn pair_names(&self) -> &'static str {
        if self.out == "--out" {
            "--object, --robot and --perturb"
        } else {
            "object, robot and perturb"
        }
    }

    /// `tsd train`'s flags.
    pub const CLI: ArgNames = ArgNames {
        sle_size: "--sle-size",
        init_model: "--init-model",
        resume: "--resume",
        out: "--out",
    };
    /// `tsd.train`'s keyword arguments.
    pub const PYTHON: ArgNames = ArgNames {
        sle_size: "sle_size",
        init_model: "init_model",
        resume: "resume=True",
        out: "out",
    };
}

/// The DQN settings of a run: a preset, then a layer of settings over it, then the single
/// overrides.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// `paper`, `fast` or `buildings`.
    pub preset: String,
    /// Settings over the preset, field by field.
    pub layer: Option<ConfigLayer>,
    /// Overrides `seed`.
    pub seed: Option<u64>,
    /// Overrides `total_timesteps` (0: unlimited).
    pub total_timesteps: Option<u64>,
    /// Overrides `max_episodes` (0: unlimited).
    pub max_episodes: Option<u64>,
}

impl Settings {
    /// The preset alone.
    pub fn preset(name: &str) -> Self {
        Settings {
            preset: name.to_string(),
            layer: None,
            seed: None,
            total_timesteps: None,
            max_episodes: None,
        }
    }

    /// The resolved configuration, validated.
    pub fn resolve(&self) -> Result<DqnConfig, DqnError> {
        let over = self.layer.as_ref().map(ConfigLayer::table).transpose()?;
        let mut cfg = run_folder::layered_config(
            &self.preset,
            over.as_ref()
                .map(|(t, origin)| (t.clone(), origin.as_str())),
        )?;
        if let Some(s) = self.seed {
            cfg.seed = s;
        }
        if let Some(t) = self.total_timesteps {
            cfg.total_timesteps = t;
        }
        if let Some(e) = self.max_episodes {
            cfg.max_episodes = e;
        }
        cfg.validate()?;
        Ok(cfg)
    }
}

/// The SLE regime of a run whose request names none: `buildings` with the `buildings` preset,
/// else `empty`.
pub fn default_regime(preset: &str) -> SleRegime {
    if preset == "buildings" {
        SleRegime::Buildings
    } else {
        SleRegime::Empty
    }
}

/// The model a run starts from (fine-tuning), with how the user named it (recorded in
/// `config.toml`).
#[derive(Clone, Debug)]
pub struct InitModel {
    /// The model.
    pub model: Model,
    /// Its name or path as given (`None`: a loaded model without a file); recorded in
    /// `config.toml`.
    pub label: Option<String>,
}

/// Everything a front end asks of a run.
#[derive(Clone, Debug)]
pub struct RunRequest {
    /// The DQN settings.
    pub settings: Settings,
    /// Side of the SLE, m (`None`: the initial model's, or the resumed run's).
    pub sle_size: Option<f64>,
    /// What the SLE's resets draw (`None`: [`default_regime`]).
    pub sle_regime: Option<SleRegime>,
    /// The object, the robot and the sensing conditions to train with (each `None`: the
    /// paper's box, the `paper` robot, no perturbation), laid over the default environment
    /// ([`PairArgs::apply_env`]); recorded in `config.toml` and the model's metadata through
    /// the environment configuration.
    pub pair: PairArgs,
    /// The observation layout and the object distribution ([`ObjectArgs`]).
    pub objects: ObjectArgs,
    /// The run folder (`None`: nothing is written, no checkpoint kept).
    pub out: Option<PathBuf>,
    /// Continue the run in `out` from its checkpoint.
    pub resume: bool,
    /// Start from this model's weights.
    pub init_model: Option<InitModel>,
    /// Also save the trained model here.
    pub model_out: Option<PathBuf>,
    /// Raised (Ctrl-C), it stops the run at the end of the current vector step.
    pub stop: Option<Arc<AtomicBool>>,
    /// The front end's names of its arguments.
    pub names: ArgNames,
}

/// How a run sees and draws its objects, beyond the pair: the observation layout (`v1`, the
/// paper's; `v2`, with the object's descriptor), a distribution the SLE's resets draw the
/// object from (a built-in name such as `mixed`, or a TOML file;
/// [`tsd_sim::ObjectDraw::resolve`]), the lidar's rays per beam, the cost of turning in
/// place and the weight of the box's alignment, and the physics substeps. All `None`: layout v1, the one object of the pair, one
/// ray per beam, the paper's reward, one rapier step per control period away from walls.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ObjectArgs {
    /// `v1` or `v2` (`None`: `v2` with a distribution, else `v1`).
    pub obs_layout: Option<String>,
    /// The object distribution's name or file.
    pub object_draw: Option<String>,
    /// Rays per lidar beam, the beam reading their minimum (`EnvConfig::lidar_sector_samples`;
    /// `None`: 1, the beam's centre).
    pub lidar_sector_samples: Option<usize>,
    /// The reward added to each step that turns in place (`EnvConfig::reward_turn_in_place`;
    /// `None`: 0, the paper's).
    pub reward_turn_in_place: Option<f32>,
    /// The weight of the box's alignment with its way to the goal
    /// (`EnvConfig::reward_box_align`; `None`: 0, the paper's: no term).
    pub reward_box_align: Option<f32>,
    /// Rapier steps per control period away from walls (`EnvConfig::substeps`; `None`: 1, the
    /// paper's). Recorded in the model, whose evaluations use it.
    pub substeps: Option<usize>,
}

impl ObjectArgs {
    /// Whether nothing was asked.
    pub fn is_empty(&self) -> bool {
        self.obs_layout.is_none()
            && self.object_draw.is_none()
            && self.lidar_sector_samples.is_none()
            && self.reward_turn_in_place.is_none()
            && self.reward_box_align.is_none()
            && self.substeps.is_none()
    }

    /// Put the layout, the distribution, the rays per beam and the turn cost into `cfg`
    /// (validated with the rest of the environment). A distribution with layout `v1`, a
    /// distribution beside a fixed object (`object_given`), an unknown layout or distribution
    /// are refused.
    fn apply(&self, cfg: &mut EnvConfig, object_given: bool) -> Result<(), RunError> {
        let v2 = match self.obs_layout.as_deref() {
            None => self.object_draw.is_some(),
            Some("v1") => false,
            Some("v2") => true,
            Some(other) => {
                return Err(RunError::Refused(format!(
                    "unknown observation layout `{other}` (expected v1, the paper's, or v2, with the object's descriptor)"
                )))
            }
        };
        if let Some(spec) = &self.object_draw {
            if !v2 {
                return Err(RunError::Refused(format!(
                    "the object distribution `{spec}` needs observation layout v2 (the object's descriptor): a layout v1 policy cannot tell the objects apart"
                )));
            }
            if object_given {
                return Err(RunError::Refused(format!(
                    "the object distribution `{spec}` draws the object of every episode: leave out the fixed object"
                )));
            }
            cfg.object_draw = Some(tsd_sim::ObjectDraw::resolve(spec).map_err(DqnError::from)?);
        }
        cfg.object_descriptor = v2;
        if let Some(k) = self.lidar_sector_samples {
            cfg.lidar_sector_samples = k;
        }
        if let Some(r) = self.reward_turn_in_place {
            cfg.reward_turn_in_place = r;
        }
        if let Some(w) = self.reward_box_align {
            cfg.reward_box_align = w;
        }
        if let Some(n) = self.substeps {
            cfg.substeps = n;
        }
        Ok(())
    }
}

/// Why a run was refused or failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// A configuration, model, environment or trainer error.
    #[error(transparent)]
    Dqn(#[from] DqnError),
    /// Arguments that cannot go together, or an SLE side out of range.
    #[error("{0}")]
    Refused(String),
    /// The run folder holds another run.
    #[error("{message}")]
    FolderInUse {
        /// The folder.
        folder: PathBuf,
        /// What is in it, and what to do.
        message: String,
    },
    /// `resume` without a checkpoint to resume.
    #[error("{message}")]
    NoCheckpoint {
        /// Where the checkpoint should be.
        path: PathBuf,
        /// The message.
        message: String,
    },
    /// A file of the run folder could not be read or written.
    #[error("{message}: {error}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What was being done.
        message: String,
        /// The error.
        error: std::io::Error,
    },
}

impl RunError {
    fn io(path: &Path, what: &str, error: std::io::Error) -> Self {
        RunError::Io {
            path: path.to_path_buf(),
            message: format!("{what} {}", path.display()),
            error,
        }
    }
}

/// What a finished run gives back.
#[derive(Debug)]
pub struct RunOutcome {
    /// The trainer's report.
    pub report: TrainReport,
    /// The trained model (saved as `model.safetensors` when the run has a folder).
    pub model: Model,
    /// `summary.json`'s content.
    pub summary: Value,
    /// The configuration the run trained with.
    pub config: DqnConfig,
    /// The run folder.
    pub out: Option<PathBuf>,
}

/// The front end's part of a run: shown progress, a callback. The metrics lines are written
/// before each call.
pub trait RunHooks {
    /// After each finished training episode, with its metrics line.
    fn on_episode(&mut self, _progress: &Progress, _line: &Value) {}
    /// After each evaluation and the final test, with its metrics line.
    fn on_eval(&mut self, _record: &EvalRecord, _line: &Value) {}
    /// After a checkpoint was written.
    fn on_checkpoint(&mut self, _path: &Path) {}
    /// Once the trainer has stopped, with the last metrics line (where the time went).
    fn on_timings(&mut self, _line: &Value) {}
}

/// A run that passed every check, with its folder made and its trainer built.
pub struct PreparedRun {
    trainer: Trainer<PushEnv>,
    cfg: DqnConfig,
    env_cfg: EnvConfig,
    sle: f32,
    out: Option<PathBuf>,
    metrics: Option<File>,
    model_out: Option<PathBuf>,
}

/// Check `req` and build its trainer; then make the run folder and write its `config.toml`.
pub fn prepare(req: RunRequest) -> Result<PreparedRun, RunError> {
    let n = req.names;
    if req.resume && req.init_model.is_some() {
        return Err(RunError::Refused(format!(
            "{}: {} continues a run from its checkpoint: drop {}",
            n.init_model, n.resume, n.init_model
        )));
    }
    let cfg = req.settings.resolve()?;
    let mut env_cfg = EnvConfig {
        sle_regime: req
            .sle_regime
            .unwrap_or_else(|| default_regime(&req.settings.preset)),
        ..EnvConfig::default()
    };
    let resumed = if req.resume {
        let (sle, text) = resumed_run(req.out.as_deref(), n)?;
        if !req.pair.is_empty() || !req.objects.is_empty() {
            return Err(RunError::Refused(format!(
                "{}: the run keeps the object, the robot and the sensing conditions it was \
                 started with: drop {}",
                n.resume,
                n.pair_names()
            )));
        }
        if let Some(run_env) = run_env_config(&text) {
            keep_pair(&run_env, &mut env_cfg);
        }
        Some(sle)
    } else {
        req.pair.apply_env(&mut env_cfg).map_err(DqnError::from)?;
        req.objects.apply(&mut env_cfg, req.pair.object.is_some())?;
        None
    };
    let sle = sle_side(&req, resumed)?;
    // A bad environment is refused before any folder is touched.
    PushEnv::sle(sle, env_cfg.clone()).map_err(DqnError::from)?;
    let init_net = req
        .init_model
        .as_ref()
        .map(|init| init_network(&init.model, &env_cfg))
        .transpose()?;
    if let (false, Some(out)) = (req.resume, &req.out) {
        check_fresh(out, n)?;
    }
    let mut trainer = build_trainer(&req, &cfg, &env_cfg, sle, init_net.as_ref())?;
    trainer.set_stop_flag(req.stop.clone().unwrap_or_default());
    let label = req.init_model.as_ref().and_then(|m| m.label.clone());
    let metrics = match &req.out {
        Some(out) => {
            let metrics = make_folder(
                out,
                &run_folder::resolved_config_toml(sle, label, &cfg, &env_cfg)?,
            )?;
            trainer.set_checkpoint_path(out.join(CHECKPOINT_FILE));
            Some(metrics)
        }
        None => None,
    };
    Ok(PreparedRun {
        trainer,
        cfg,
        env_cfg,
        sle,
        out: req.out,
        metrics,
        model_out: req.model_out,
    })
}

/// The network a run of `env_cfg` starts from, given the initial model: its own when the model
/// fits the environment ([`Model::check_compatible`]); widened when the model is of layout v1
/// and the run of layout v2 (the v2 observation keeps v1's first elements and its yaw pair
/// for a square, so the model's input weights are kept and the descriptor's are zero: the
/// widened network computes for a square box what the model did); and a model of another
/// robot's action set of as many actions (the same five motions at another speed) is
/// fine-tuned to the run's.
fn init_network(model: &Model, env_cfg: &EnvConfig) -> Result<QNetwork, DqnError> {
    let same_count = model.meta.actions.len() == env_cfg.actions.len();
    let actions: &[(f32, f32)] = if same_count {
        &model.meta.actions
    } else {
        &env_cfg.actions
    };
    let as_v1 = EnvConfig {
        object_descriptor: false,
        object_draw: None,
        ..env_cfg.clone()
    };
    if env_cfg.object_descriptor
        && model.meta.obs_layout == as_v1.obs_layout()
        && model.meta.obs_dim == as_v1.obs_dim()
    {
        model.check_compatible(as_v1.obs_dim(), &as_v1.obs_layout(), actions)?;
        return model.network.widen_inputs(env_cfg.obs_dim());
    }
    model.check_compatible(env_cfg.obs_dim(), &env_cfg.obs_layout(), actions)?;
    Ok(model.network.clone())
}

/// The interpolation of a fine-tune with the model it started from ("WiSE-FT", Wortsman et al.
/// 2022, "Robust fine-tuning of zero-shot models"): the weights
/// `alpha * fine_tune + (1 - alpha) * base`. A fine-tune for a new robot or new objects learns
/// what its regime asks and forgets some of what the base could do elsewhere; the weights
/// between the two often keep both.
///
/// The base is first taken to the fine-tune's network as the fine-tune's run took it (the
/// network `tsd train --init-model base` would start from in the fine-tune's environment: a
/// model of layout v1 widened with zero weights for the object descriptor, another robot's
/// five actions at another speed fine); anything else that differs is refused, the error naming
/// the field. The result keeps the fine-tune's metadata and environment, records both models
/// and `alpha` in `interpolation_of`, and has no evaluation figures (it was not evaluated in
/// training). `alpha` 1 is the fine-tune's network, 0 the base's.
pub fn interpolate(base: &Model, fine_tune: &Model, alpha: f64) -> Result<Model, DqnError> {
    if !(0.0..=1.0).contains(&alpha) {
        return Err(DqnError::config(
            "alpha",
            alpha,
            "the fine-tune's weight must be a number in [0, 1]",
        ));
    }
    let env_cfg = crate::resolve::env_config_of(fine_tune)?;
    let base_path = base.shown_path();
    if base.meta.sle_size_m != fine_tune.meta.sle_size_m {
        return Err(DqnError::bad_model(
            &base_path,
            "sle_size_m",
            format!(
                "the base's SLE side {} m differs from the fine-tune's {} m: only models of \
                 one SLE side can be interpolated",
                base.meta.sle_size_m, fine_tune.meta.sle_size_m
            ),
        ));
    }
    let from = init_network(base, &env_cfg)?;
    let to = &fine_tune.network;
    if from.sizes() != to.sizes() {
        return Err(DqnError::bad_model(
            &base_path,
            "sizes",
            format!(
                "the base's layers {:?} differ from the fine-tune's {:?}: only models of one \
                 network can be interpolated",
                base.meta.sizes,
                to.sizes()
            ),
        ));
    }
    let params: Vec<f32> = from
        .params()
        .iter()
        .zip(to.params())
        .map(|(&b, &f)| (alpha * f64::from(f) + (1.0 - alpha) * f64::from(b)) as f32)
        .collect();
    let network = QNetwork::from_params(to.sizes(), params)?;
    let mut meta = fine_tune.meta.clone();
    meta.eval_success_rate = None;
    meta.test_success_rate = None;
    meta.version = env!("CARGO_PKG_VERSION").to_string();
    meta.interpolation_of = Some(crate::Interpolation {
        base: crate::SoupMember::of(base),
        fine_tune: crate::SoupMember::of(fine_tune),
        alpha,
    });
    Model::new(network, meta)
}

/// The environment configuration a run folder's `config.toml` records (its `env` table),
/// if it has a readable one.
fn run_env_config(config_toml: &str) -> Option<EnvConfig> {
    let v: toml::Value = toml::from_str(config_toml).ok()?;
    v.get("env")?.clone().try_into().ok()
}

/// Copy the object, the robot's settings and the sensing conditions of `from` into `to`.
fn keep_pair(from: &EnvConfig, to: &mut EnvConfig) {
    to.physics.object = from.physics.object;
    to.physics.robot_footprint = from.physics.robot_footprint;
    to.physics.robot_mass_kg = from.physics.robot_mass_kg;
    to.actions = from.actions.clone();
    to.n_rays = from.n_rays;
    to.lidar_min_range_m = from.lidar_min_range_m;
    to.lidar_range_m = from.lidar_range_m;
    to.control_period_s = from.control_period_s;
    to.sensing = from.sensing.clone();
    to.object_descriptor = from.object_descriptor;
    to.object_draw = from.object_draw.clone();
    to.lidar_sector_samples = from.lidar_sector_samples;
    to.reward_turn_in_place = from.reward_turn_in_place;
    to.reward_box_align = from.reward_box_align;
    to.substeps = from.substeps;
}

/// The SLE side of the run in `out` that `resume` continues (its `config.toml`'s), once its
/// checkpoint is known to exist, with the text of that `config.toml`.
fn resumed_run(out: Option<&Path>, n: ArgNames) -> Result<(f64, String), RunError> {
    let Some(out) = out else {
        return Err(RunError::Refused(format!(
            "{} needs {}: the run folder to continue",
            n.resume, n.out
        )));
    };
    let ckpt = out.join(CHECKPOINT_FILE);
    if !ckpt.exists() {
        return Err(RunError::NoCheckpoint {
            message: format!("{}: no checkpoint at {}", n.resume, ckpt.display()),
            path: ckpt,
        });
    }
    let path = out.join("config.toml");
    let text = tsd_sim::fsio::read_regular_to_string(&path).map_err(|e| {
        RunError::io(
            &path,
            &format!("{}: to check the run's {}, reading", n.resume, n.sle_size),
            e,
        )
    })?;
    let sle = run_folder::run_sle_size(&text).ok_or_else(|| {
        RunError::Refused(format!(
            "{}: {} has no sle_size_m: the SLE side of the run is unknown",
            n.resume,
            path.display()
        ))
    })?;
    Ok((sle, text))
}

/// The SLE side: the request's, else the initial model's, else the resumed run's; a request
/// that names another side than its model or its run is refused.
fn sle_side(req: &RunRequest, resumed: Option<f64>) -> Result<f32, RunError> {
    let n = req.names;
    let model = req.init_model.as_ref();
    if let (Some(l), Some(init)) = (req.sle_size, model) {
        let trained = init.model.meta.sle_size_m;
        if l as f32 != trained {
            return Err(RunError::Refused(format!(
                "{} {l} does not match {} {}, trained in an SLE of {trained} m: leave out {} \
                 to fine-tune it at {trained} m",
                n.sle_size,
                n.init_model,
                init.label.as_deref().unwrap_or("(a loaded model)"),
                n.sle_size
            )));
        }
    }
    if let (Some(l), Some(r), Some(out)) = (req.sle_size, resumed, &req.out) {
        if l as f32 != r as f32 {
            return Err(RunError::Refused(format!(
                "{}: the run in {} was trained with {} {r}, not {l}",
                n.resume,
                out.display(),
                n.sle_size
            )));
        }
    }
    let (sle, from) = match (req.sle_size, model, resumed) {
        (Some(l), _, _) => (l, n.sle_size.to_string()),
        (None, Some(init), _) => (
            f64::from(init.model.meta.sle_size_m),
            format!("{}'s sle_size_m", n.init_model),
        ),
        (None, None, Some(r)) => (r, "the resumed run's sle_size_m".to_string()),
        (None, None, None) => {
            return Err(RunError::Refused(format!(
                "{} is needed: the side of the SLE to train in, m (without it, the side of \
                 {} or of the run {} continues)",
                n.sle_size, n.init_model, n.resume
            )))
        }
    };
    if !sle.is_finite() || sle < 3.0 {
        return Err(RunError::Refused(format!(
            "invalid {from} = {sle}: the SLE side must be a finite number of at least 3 m"
        )));
    }
    Ok(sle as f32)
}

/// Refuse a folder that holds another run (see [`run_folder::check_fresh`]).
fn check_fresh(out: &Path, n: ArgNames) -> Result<(), RunError> {
    let message = match run_folder::check_fresh(out) {
        Ok(()) => return Ok(()),
        Err(FolderInUse::Checkpoint) => format!(
            "{} already holds a run (checkpoint.safetensors): pass {} to continue it or choose \
             another {}",
            out.display(),
            n.resume,
            n.out
        ),
        Err(FolderInUse::Stale(f)) => format!(
            "{} holds {f} of an earlier run but no checkpoint to resume: remove the folder or \
             choose another {}",
            out.display(),
            n.out
        ),
    };
    Err(RunError::FolderInUse {
        folder: out.to_path_buf(),
        message,
    })
}

/// The trainer: the checkpoint's run continued, or a fresh run (from the initial model's
/// weights when given).
fn build_trainer(
    req: &RunRequest,
    cfg: &DqnConfig,
    env_cfg: &EnvConfig,
    sle: f32,
    init: Option<&QNetwork>,
) -> Result<Trainer<PushEnv>, DqnError> {
    let make_env = {
        let env_cfg = env_cfg.clone();
        move |_i: usize| PushEnv::sle(sle, env_cfg.clone())
    };
    match (&req.out, req.resume) {
        (Some(out), true) => Trainer::resume(make_env, &out.join(CHECKPOINT_FILE), Some(cfg)),
        _ => {
            let mut t = Trainer::new(make_env, cfg)?;
            if let Some(init) = init {
                t.init_weights(init)?;
            }
            Ok(t)
        }
    }
}

/// Make the run folder `out`, write its `config.toml` and open its `metrics.jsonl` (appended
/// to when resuming).
fn make_folder(out: &Path, config_toml: &str) -> Result<File, RunError> {
    std::fs::create_dir_all(out).map_err(|e| RunError::io(out, "creating run folder", e))?;
    let path = out.join("config.toml");
    tsd_sim::fsio::write_atomic(&path, config_toml.as_bytes())
        .map_err(|e| RunError::io(&path, "writing", e))?;
    let path = out.join("metrics.jsonl");
    OpenOptions::new()
        .create(true)
        .append(true)
        .open(&path)
        .map_err(|e| RunError::io(&path, "opening", e))
}

/// The trainer's hooks: each event's metrics line, then the front end's hooks.
struct Recorder<'a, H: ?Sized> {
    metrics: Option<&'a mut File>,
    hooks: &'a mut H,
}

impl<H: RunHooks + ?Sized> Recorder<'_, H> {
    fn line(&mut self, value: impl serde::Serialize, kind: &str, flush: bool) -> Value {
        let mut line = serde_json::to_value(value).unwrap_or_default();
        line["type"] = kind.into();
        if let Some(f) = &mut self.metrics {
            // Metrics are for the learning curve: a lost line does not stop the run.
            let _ = writeln!(f, "{line}");
            if flush {
                let _ = f.flush();
            }
        }
        line
    }
}

impl<H: RunHooks + ?Sized> TrainHooks for Recorder<'_, H> {
    fn on_episode(&mut self, p: &Progress) {
        let line = self.line(p, "episode", false);
        self.hooks.on_episode(p, &line);
    }

    fn on_eval(&mut self, r: &EvalRecord) {
        let line = self.line(r, "eval", true);
        self.hooks.on_eval(r, &line);
    }

    fn on_checkpoint(&mut self, path: &Path) {
        self.hooks.on_checkpoint(path);
    }
}

impl PreparedRun {
    /// The configuration the run trains with.
    pub fn config(&self) -> &DqnConfig {
        &self.cfg
    }

    /// The SLE side the run trains in, m.
    pub fn sle_size(&self) -> f32 {
        self.sle
    }

    /// The environment configuration the run trains with (the object, the robot and the
    /// sensing conditions in it).
    pub fn env_config(&self) -> &EnvConfig {
        &self.env_cfg
    }

    /// Train on the calling thread until solved, out of budget or stopped, then finish.
    pub fn train(mut self, hooks: &mut dyn RunHooks) -> Result<RunOutcome, RunError> {
        let mut rec = Recorder {
            metrics: self.metrics.as_mut(),
            hooks: &mut *hooks,
        };
        let report = self.trainer.run(&mut rec)?;
        self.finish(report, hooks)
    }

    /// [`PreparedRun::train`] on a thread of rayon's pool ([`Trainer::run_in_pool`]: the same
    /// run, bit for bit).
    pub fn train_in_pool(
        mut self,
        hooks: &mut (dyn RunHooks + Send),
    ) -> Result<RunOutcome, RunError> {
        let mut rec = Recorder {
            metrics: self.metrics.as_mut(),
            hooks: &mut *hooks,
        };
        let report = self.trainer.run_in_pool(&mut rec)?;
        self.finish(report, hooks)
    }

    /// The timings line, the model (in the folder and at `model_out`) and the summary.
    fn finish(
        mut self,
        report: TrainReport,
        hooks: &mut dyn RunHooks,
    ) -> Result<RunOutcome, RunError> {
        let line = run_folder::timings_line(&report);
        if let (Some(f), Some(out)) = (&mut self.metrics, &self.out) {
            let path = out.join("metrics.jsonl");
            writeln!(f, "{line}")
                .and_then(|()| f.flush())
                .map_err(|e| RunError::io(&path, "writing", e))?;
        }
        hooks.on_timings(&line);
        let meta = run_folder::model_meta(self.sle, &self.cfg, &self.env_cfg, &report)?;
        let mut model = Model::new(report.network.clone(), meta)?;
        let model_path = self.out.as_ref().map(|o| o.join("model.safetensors"));
        if let Some(path) = &model_path {
            model.save(path)?;
        }
        if let Some(dst) = &self.model_out {
            model.save(dst)?;
        }
        let summary = run_folder::summary(&report, model_path.as_deref());
        if let Some(out) = &self.out {
            let path = out.join("summary.json");
            let text = serde_json::to_string_pretty(&summary)
                .map_err(|e| DqnError::config("summary", "summary.json", e.to_string()))?;
            tsd_sim::fsio::write_atomic(&path, text.as_bytes())
                .map_err(|e| RunError::io(&path, "writing", e))?;
        }
        Ok(RunOutcome {
            report,
            model,
            summary,
            config: self.cfg,
            out: self.out,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn request(pair: PairArgs) -> RunRequest {
        RunRequest {
            settings: Settings::preset("fast"),
            sle_size: Some(6.0),
            sle_regime: None,
            pair,
            objects: ObjectArgs::default(),
            out: None,
            resume: false,
            init_model: None,
            model_out: None,
            stop: None,
            names: ArgNames::PYTHON,
        }
    }

    #[test]
    fn the_pair_enters_the_training_environment() {
        let run = prepare(request(PairArgs::default())).unwrap();
        assert_eq!(run.env_config(), &EnvConfig::default());
        let pair = PairArgs::new(
            Some("rect:0.6x0.3"),
            Some("tb3_waffle_pi"),
            Some("realistic"),
        );
        let run = prepare(request(pair.clone())).unwrap();
        let mut want = EnvConfig::default();
        pair.apply_env(&mut want).unwrap();
        assert_eq!(run.env_config(), &want);
        assert_eq!(
            run.env_config().actions,
            tsd_sim::robot::RobotProfile::builtin("tb3_waffle_pi")
                .unwrap()
                .actions()
        );
    }

    #[test]
    fn a_bad_pair_is_refused_naming_the_value() {
        for (pair, words) in [
            (PairArgs::new(Some("box:-1"), None, None), "box:-1"),
            (PairArgs::new(None, Some("roomba"), None), "roomba"),
            (PairArgs::new(None, None, Some("stormy")), "stormy"),
        ] {
            let e = prepare(request(pair)).err().expect("refused").to_string();
            assert!(e.contains(words), "{e}");
        }
    }

    #[test]
    fn the_default_pair_leaves_every_built_in_models_environment_alone() {
        // A robot's own building model (`buildings_<robot><L>`) was trained with its robot:
        // that robot's pair leaves it alone; every other shipped model is the paper pair's.
        for name in crate::resolve::built_in_names() {
            let (_, env) = crate::resolve::load_with_env(Path::new(name)).unwrap();
            let robot = tsd_sim::cell::ROBOT_BUILDINGS_MODELS
                .iter()
                .map(|(r, _)| *r)
                .find(|r| name.starts_with(&format!("buildings_{r}")));
            let mut cfg = env.clone();
            tsd_sim::Pair::resolve(None, robot, None)
                .unwrap()
                .apply_env(&mut cfg);
            assert_eq!(cfg, env, "{name}: the pair is the shipped model's own");
        }
    }
}
