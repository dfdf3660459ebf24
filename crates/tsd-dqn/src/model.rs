//! A trained model: a safetensors file of the Q-network's weights (`layers.{i}.weight` as
//! `[in, out]`, `layers.{i}.bias`) whose header `__metadata__` holds one JSON string under the
//! key `tsd`: a [`ModelMeta`]. [`GreedyPolicy`] acts with a loaded network.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::network::argmax;
use crate::safetensors_io::{save_safetensors, LoadedFile, OwnedTensor};
use crate::{DqnConfig, DqnError, QNetwork, Result};

/// Metadata key of a model's JSON.
pub const MODEL_KEY: &str = "tsd";

/// What a model file says about itself.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelMeta {
    /// Observation layout, as the environment describes it (e.g. `tsd_sim::EnvConfig::obs_layout`).
    pub obs_layout: String,
    /// Length of an observation.
    pub obs_dim: usize,
    /// The action set, `(v m/s, ω rad/s)` per action index.
    pub actions: Vec<(f32, f32)>,
    /// Side of the SLE the model was trained in, in metres.
    pub sle_size_m: f32,
    /// Training preset (`paper`, `fast`, `custom`).
    pub preset: String,
    /// The full training configuration.
    pub config: DqnConfig,
    /// The run's seed.
    pub seed: u64,
    /// Training episodes.
    pub episodes: u64,
    /// Training environment steps.
    pub env_steps: u64,
    /// Success rate of the last periodic evaluation.
    pub eval_success_rate: Option<f64>,
    /// Success rate of the final test (100 fresh episodes by default).
    pub test_success_rate: Option<f64>,
    /// Version of tsd that trained the model.
    pub version: String,
    /// The environment configuration, as JSON, if the trainer had one.
    #[serde(default)]
    pub env_config: Option<serde_json::Value>,
    /// Layer sizes `[obs_dim, hidden…, n_actions]`.
    pub sizes: Vec<usize>,
    /// The models this one is the weight average of ([`Model::average`], `tsd soup`); empty
    /// for a trained model.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub soup_of: Vec<SoupMember>,
    /// The base and the fine-tune this model interpolates ([`crate::run::interpolate`], `tsd
    /// interpolate`); none for a trained model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub interpolation_of: Option<Interpolation>,
}

/// What an interpolated model is made of ("WiSE-FT", Wortsman et al. 2022): the weights
/// `alpha * fine_tune + (1 - alpha) * base`, the base taken to the fine-tune's network as the
/// fine-tune's run took it ([`crate::run::interpolate`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Interpolation {
    /// The model the fine-tune started from (or another of its network).
    pub base: SoupMember,
    /// The fine-tuned model, whose metadata and environment the interpolation keeps.
    pub fine_tune: SoupMember,
    /// The fine-tune's weight, in [0, 1].
    pub alpha: f64,
}

/// One model of a weight average ("model soup", [`Model::average`]) or of an interpolation
/// ([`Interpolation`]): where it came from and what its training said of it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SoupMember {
    /// The member's file, as given.
    pub file: String,
    /// Its training preset.
    pub preset: String,
    /// Its run's seed.
    pub seed: u64,
    /// Its training episodes.
    pub episodes: u64,
    /// Its training environment steps.
    pub env_steps: u64,
    /// The success rate of its last periodic evaluation.
    pub eval_success_rate: Option<f64>,
}

impl SoupMember {
    /// `model` as a member: its file (`<unsaved model>` without one) and its training figures.
    pub fn of(model: &Model) -> SoupMember {
        SoupMember {
            file: model.shown_path().display().to_string(),
            preset: model.meta.preset.clone(),
            seed: model.meta.seed,
            episodes: model.meta.episodes,
            env_steps: model.meta.env_steps,
            eval_success_rate: model.meta.eval_success_rate,
        }
    }
}

/// A Q-network with its metadata.
#[derive(Clone, Debug)]
pub struct Model {
    /// The network.
    pub network: QNetwork,
    /// Its metadata.
    pub meta: ModelMeta,
    /// The file it was loaded from or last saved to (named in errors).
    pub path: Option<PathBuf>,
}

impl Model {
    /// A model of `network`; `meta.sizes` and `meta.obs_dim` are set from the network.
    pub fn new(network: QNetwork, mut meta: ModelMeta) -> Result<Self> {
        meta.sizes = network.sizes().to_vec();
        meta.obs_dim = network.obs_dim();
        if meta.actions.len() != network.n_actions() {
            return Err(DqnError::Shape {
                what: "model actions (the network's outputs)".into(),
                expected: network.n_actions(),
                got: meta.actions.len(),
            });
        }
        Ok(Model {
            network,
            meta,
            path: None,
        })
    }

    /// Write the model to `path` atomically.
    pub fn save(&mut self, path: &Path) -> Result<()> {
        let mut tensors = Vec::new();
        for i in 0..self.network.n_layers() {
            let (w, b) = self.network.layer(i).expect("i < n_layers");
            let (n_in, n_out) = (self.meta.sizes[i], self.meta.sizes[i + 1]);
            tensors.push(OwnedTensor::f32(
                format!("layers.{i}.weight"),
                vec![n_in, n_out],
                w,
            ));
            tensors.push(OwnedTensor::f32(format!("layers.{i}.bias"), vec![n_out], b));
        }
        let json = serde_json::to_string(&self.meta)
            .map_err(|e| DqnError::bad_model(path, MODEL_KEY, e.to_string()))?;
        let mut md = HashMap::new();
        md.insert(MODEL_KEY.to_string(), json);
        save_safetensors(path, &tensors, md)?;
        self.path = Some(path.to_path_buf());
        Ok(())
    }

    /// Read a model written by [`Model::save`].
    pub fn load(path: &Path) -> Result<Self> {
        Model::from_file(&LoadedFile::read(path)?)
    }

    /// A model from the bytes of a safetensors file written by [`Model::save`] (e.g. one
    /// embedded in a binary); `name` stands for its path in errors and in [`Model::path`].
    pub fn from_bytes(bytes: Vec<u8>, name: &str) -> Result<Self> {
        Model::from_file(&LoadedFile {
            path: std::path::PathBuf::from(name),
            bytes,
        })
    }

    fn from_file(file: &LoadedFile) -> Result<Self> {
        let path = file.path.as_path();
        let text = file.metadata_string(MODEL_KEY)?;
        let meta: ModelMeta = serde_json::from_str(&text)
            .map_err(|e| DqnError::bad_model(path, MODEL_KEY, e.to_string()))?;
        let sizes = &meta.sizes;
        if sizes.len() < 2 || sizes.contains(&0) {
            return Err(DqnError::bad_model(
                path,
                "sizes",
                format!("{sizes:?} is not a network"),
            ));
        }
        if sizes[0] != meta.obs_dim {
            return Err(DqnError::bad_model(
                path,
                "obs_dim",
                format!("{} but the network's input is {}", meta.obs_dim, sizes[0]),
            ));
        }
        if sizes[sizes.len() - 1] != meta.actions.len() {
            return Err(DqnError::bad_model(
                path,
                "actions",
                format!(
                    "{} actions but the network has {} outputs",
                    meta.actions.len(),
                    sizes[sizes.len() - 1]
                ),
            ));
        }
        let sle_range = tsd_sim::MIN_SLE_SIDE_M..=tsd_sim::MAX_SLE_SIDE_M;
        if !sle_range.contains(&meta.sle_size_m) {
            return Err(DqnError::bad_model(
                path,
                "sle_size_m",
                format!(
                    "{} is not an SLE side ({} to {} m)",
                    meta.sle_size_m,
                    sle_range.start(),
                    sle_range.end()
                ),
            ));
        }
        let st = file.tensors()?;
        let mut params = Vec::new();
        for i in 0..sizes.len() - 1 {
            let (n_in, n_out) = (sizes[i], sizes[i + 1]);
            let n = n_in.checked_mul(n_out).ok_or_else(|| {
                DqnError::bad_model(
                    path,
                    "sizes",
                    format!("layer {i} of {n_in} x {n_out} is too large"),
                )
            })?;
            params.extend(file.f32_tensor(&st, &format!("layers.{i}.weight"), n)?);
            params.extend(file.f32_tensor(&st, &format!("layers.{i}.bias"), n_out)?);
        }
        if params.iter().any(|p| !p.is_finite()) {
            return Err(DqnError::bad_model(
                path,
                "layers",
                "a weight is not finite",
            ));
        }
        let network = QNetwork::from_params(sizes, params)?;
        Ok(Model {
            network,
            meta,
            path: Some(path.to_path_buf()),
        })
    }

    /// The model's file for messages (`<unsaved model>` when it has none).
    pub(crate) fn shown_path(&self) -> PathBuf {
        self.path
            .clone()
            .unwrap_or_else(|| PathBuf::from("<unsaved model>"))
    }

    /// The uniform average of the weights of `models` (a "model soup", Wortsman et al. 2022):
    /// meant for networks fine-tuned from one initial model, whose weights stay in one basin,
    /// where the average is often better than each member. Every member must have the same
    /// layer sizes, observation layout, action set, SLE side and environment configuration;
    /// the error names the first member that differs and how. The result takes the first
    /// member's metadata, with `soup_of` listing the members, `episodes` and `env_steps`
    /// summed over them, and no evaluation figures (the average was not evaluated in training).
    pub fn average(models: &[Model]) -> Result<Model> {
        let name = |m: &Model| m.shown_path().display().to_string();
        let first = match models {
            [first, _, ..] => first,
            _ => {
                return Err(DqnError::config(
                    "models",
                    models.first().map_or_else(|| "[]".into(), name),
                    "a weight average needs at least two models",
                ))
            }
        };
        let m0 = &first.meta;
        for m in &models[1..] {
            check_soup_member(first, m)?;
        }
        let n = first.network.num_params();
        let mut sum = vec![0f64; n];
        for m in models {
            for (s, p) in sum.iter_mut().zip(m.network.params()) {
                *s += f64::from(*p);
            }
        }
        let k = models.len() as f64;
        let params: Vec<f32> = sum.iter().map(|s| (s / k) as f32).collect();
        let network = QNetwork::from_params(&m0.sizes, params)?;
        let mut meta = m0.clone();
        meta.episodes = models.iter().map(|m| m.meta.episodes).sum();
        meta.env_steps = models.iter().map(|m| m.meta.env_steps).sum();
        meta.eval_success_rate = None;
        meta.test_success_rate = None;
        meta.version = env!("CARGO_PKG_VERSION").to_string();
        meta.soup_of = models
            .iter()
            .flat_map(|m| {
                // A soup of soups lists the original members.
                if m.meta.soup_of.is_empty() {
                    vec![SoupMember::of(m)]
                } else {
                    m.meta.soup_of.clone()
                }
            })
            .collect();
        Model::new(network, meta)
    }

    /// Refuse the model unless it was trained on this observation dimension, layout and action
    /// set; the error names the model's file and the field that differs.
    pub fn check_compatible(
        &self,
        obs_dim: usize,
        obs_layout: &str,
        actions: &[(f32, f32)],
    ) -> Result<()> {
        let path = self.shown_path();
        let bad = |field: &str, problem: String| Err(DqnError::bad_model(&path, field, problem));
        if self.meta.obs_dim != obs_dim {
            return bad(
                "obs_dim",
                format!(
                    "the model takes {} inputs, the environment gives {obs_dim}",
                    self.meta.obs_dim
                ),
            );
        }
        if self.meta.obs_layout != obs_layout {
            return bad(
                "obs_layout",
                format!(
                    "the model was trained on `{}`, the environment's is `{obs_layout}`",
                    self.meta.obs_layout
                ),
            );
        }
        let same = self.meta.actions.len() == actions.len()
            && self
                .meta
                .actions
                .iter()
                .zip(actions)
                .all(|(a, b)| (a.0 - b.0).abs() <= 1e-6 && (a.1 - b.1).abs() <= 1e-6);
        if !same {
            return bad(
                "actions",
                format!(
                    "the model's action set {:?} differs from the environment's {actions:?}",
                    self.meta.actions
                ),
            );
        }
        Ok(())
    }

    /// A greedy policy acting with this model's network.
    pub fn policy(&self) -> GreedyPolicy {
        GreedyPolicy::new(self.network.clone())
    }
}

/// Refuse `m` as a member of a weight average with `first` unless it has the same network and
/// environment; the error names the first field that differs.
fn check_soup_member(first: &Model, m: &Model) -> Result<()> {
    let name = |m: &Model| m.shown_path().display().to_string();
    let m0 = &first.meta;
    let path = m.shown_path();
    let differs = |field: &str, a: String, b: String| {
        Err(DqnError::bad_model(
            &path,
            field,
            format!(
                "{b} where {} has {a}: only models of one network and one environment can be \
                 averaged",
                name(first)
            ),
        ))
    };
    // Shown as text: equal text is equal value for these fields.
    let checks = [
        (
            "sizes",
            format!("{:?}", m0.sizes),
            format!("{:?}", m.meta.sizes),
        ),
        (
            "obs_layout",
            m0.obs_layout.clone(),
            m.meta.obs_layout.clone(),
        ),
        (
            "actions",
            format!("{:?}", m0.actions),
            format!("{:?}", m.meta.actions),
        ),
        (
            "sle_size_m",
            format!("{} m", m0.sle_size_m),
            format!("{} m", m.meta.sle_size_m),
        ),
    ];
    if let Some((field, a, b)) = checks.into_iter().find(|(_, a, b)| a != b) {
        return differs(field, a, b);
    }
    if m.meta.env_config != m0.env_config {
        let (a, b) = (m0.env_config.as_ref(), m.meta.env_config.as_ref());
        let show = |v: Option<&serde_json::Value>| {
            v.map(|v| v.to_string()).unwrap_or_else(|| "none".into())
        };
        // Name the first setting that differs.
        let key = match (a.and_then(|v| v.as_object()), b.and_then(|v| v.as_object())) {
            (Some(x), Some(y)) => x
                .keys()
                .chain(y.keys())
                .find(|k| x.get(*k) != y.get(*k))
                .cloned(),
            _ => None,
        };
        return match key {
            Some(k) => differs(
                &format!("env_config.{k}"),
                show(a.and_then(|v| v.get(&k))),
                show(b.and_then(|v| v.get(&k))),
            ),
            None => differs("env_config", show(a), show(b)),
        };
    }
    Ok(())
}

/// The greedy policy of a Q-network: `argmax_a Q(obs, a)`.
///
/// `act` uses plain `f32` loops (no candle overhead for one row); `act_batch` runs one batched
/// forward (candle's matmul for batches of [`crate::network::SMALL_BATCH`] rows or more).
#[derive(Clone, Debug)]
pub struct GreedyPolicy {
    network: QNetwork,
    q: Vec<f32>,
    buf_a: Vec<f32>,
    buf_b: Vec<f32>,
}

impl GreedyPolicy {
    /// The greedy policy of `network`.
    pub fn new(network: QNetwork) -> Self {
        let width = network.sizes().iter().copied().max().unwrap_or(1);
        GreedyPolicy {
            q: vec![0.0; network.n_actions()],
            buf_a: vec![0.0; width],
            buf_b: vec![0.0; width],
            network,
        }
    }

    /// The network.
    pub fn network(&self) -> &QNetwork {
        &self.network
    }

    /// Q-values of one observation. An observation of the wrong length gives NaN values (and
    /// [`tsd_sim::Policy::act`] then picks action 0), never a panic.
    pub fn q_values(&mut self, obs: &[f32]) -> &[f32] {
        if obs.len() == self.network.obs_dim() {
            self.network
                .forward_row_into(obs, &mut self.buf_a, &mut self.buf_b, &mut self.q);
        } else {
            self.q.fill(f32::NAN);
        }
        &self.q
    }
}

impl tsd_sim::Policy for GreedyPolicy {
    fn act(&mut self, obs: &[f32]) -> usize {
        argmax(self.q_values(obs))
    }

    /// The allowed action of the largest Q-value, ties to the lowest index as in
    /// [`argmax`] (NaN never wins; all NaN: the first allowed action); no action allowed:
    /// the unmasked choice.
    fn act_masked(&mut self, obs: &[f32], allowed: &[bool]) -> usize {
        let q = self.q_values(obs);
        let mut best: Option<usize> = None;
        for (a, &v) in q.iter().enumerate() {
            if !allowed.get(a).copied().unwrap_or(false) {
                continue;
            }
            match best {
                Some(b) if !(v > q[b] || (q[b].is_nan() && !v.is_nan())) => {}
                _ => best = Some(a),
            }
        }
        best.unwrap_or_else(|| argmax(q))
    }

    fn act_batch(&mut self, obs: &[f32], out: &mut [usize]) {
        if self.network.greedy_actions(obs, out).is_err() {
            // Wrong lengths: fall back to row by row, which never panics.
            let d = self.network.obs_dim();
            for (i, a) in out.iter_mut().enumerate() {
                *a = match obs.get(i * d..(i + 1) * d) {
                    Some(row) => argmax(self.q_values(row)),
                    None => 0,
                };
            }
        }
    }
}

/// The default place of a run's model inside its folder.
pub fn model_path(run_dir: &Path) -> PathBuf {
    run_dir.join("model.safetensors")
}
