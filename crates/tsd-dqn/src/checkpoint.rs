//! The checkpoint format: the JSON state under the safetensors metadata key
//! `tsd_checkpoint` (configuration, counters, Adam's step, the RNG streams, the episodes in
//! flight, the recent episodes and the evaluations) beside the tensors `online`, `target`,
//! `adam.m`, `adam.v` and, with `checkpoint_replay`, the replay memory (`replay.obs`,
//! `replay.next_obs`, `replay.actions`, `replay.rewards`, `replay.dones`). The safetensors
//! plumbing itself is in [`crate::safetensors_io`].

use std::collections::HashMap;
use std::path::Path;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::safetensors_io::{save_safetensors, LoadedFile, OwnedTensor};
use crate::{Counters, DqnConfig, DqnError, EvalRecord, ReplayBuffer, Result};

pub use crate::safetensors_io::write_atomic;

/// Metadata key of a checkpoint's JSON state.
const CHECKPOINT_KEY: &str = "tsd_checkpoint";

/// A ChaCha stream's position, to restore it exactly.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct RngState {
    seed: [u8; 32],
    stream: u64,
    /// `u128` as decimal text (JSON numbers are not that wide everywhere).
    word_pos: String,
}

impl RngState {
    pub(crate) fn of(rng: &ChaCha8Rng) -> Self {
        RngState {
            seed: rng.get_seed(),
            stream: rng.get_stream(),
            word_pos: rng.get_word_pos().to_string(),
        }
    }

    pub(crate) fn restore(&self, path: &Path, field: &str) -> Result<ChaCha8Rng> {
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
pub(crate) struct ReplayMeta {
    capacity: usize,
    obs_dim: usize,
    pos: usize,
    len: usize,
}

/// The JSON part of a checkpoint.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct CheckpointMeta {
    pub(crate) version: String,
    pub(crate) config: DqnConfig,
    pub(crate) sizes: Vec<usize>,
    pub(crate) counters: Counters,
    pub(crate) gradient_steps: u64,
    pub(crate) adam_t: u64,
    pub(crate) act_rng: RngState,
    pub(crate) replay_rng: RngState,
    pub(crate) replay: Option<ReplayMeta>,
    pub(crate) episode_seeds: Vec<u64>,
    pub(crate) recent: Vec<(f64, bool, u64)>,
    pub(crate) evals: Vec<EvalRecord>,
    pub(crate) last_loss: f32,
    pub(crate) last_mean_q: f32,
}

/// A checkpoint to write: its JSON state (whose `replay` is filled in here), the four
/// parameter vectors and, with `checkpoint_replay`, the replay memory.
pub(crate) struct CheckpointData<'a> {
    pub(crate) meta: CheckpointMeta,
    pub(crate) online: &'a [f32],
    pub(crate) target: &'a [f32],
    pub(crate) adam_m: &'a [f32],
    pub(crate) adam_v: &'a [f32],
    pub(crate) replay: Option<&'a ReplayBuffer>,
}

/// Write `data` to `path` atomically.
pub(crate) fn write(path: &Path, data: CheckpointData<'_>) -> Result<()> {
    let CheckpointData {
        mut meta,
        online,
        target,
        adam_m,
        adam_v,
        replay,
    } = data;
    let n = online.len();
    let mut tensors = vec![
        OwnedTensor::f32("online", vec![n], online),
        OwnedTensor::f32("target", vec![n], target),
        OwnedTensor::f32("adam.m", vec![n], adam_m),
        OwnedTensor::f32("adam.v", vec![n], adam_v),
    ];
    meta.replay = replay.map(|replay| {
        let arr = replay.arrays();
        let (o, no, a, r, d) = (arr.obs, arr.next_obs, arr.actions, arr.rewards, arr.dones);
        let cap = replay.capacity();
        let od = replay.obs_dim();
        tensors.push(OwnedTensor::f32("replay.obs", vec![cap, od], o));
        tensors.push(OwnedTensor::f32("replay.next_obs", vec![cap, od], no));
        tensors.push(OwnedTensor::u32("replay.actions", vec![cap], a));
        tensors.push(OwnedTensor::f32("replay.rewards", vec![cap], r));
        tensors.push(OwnedTensor::f32("replay.dones", vec![cap], d));
        ReplayMeta {
            capacity: cap,
            obs_dim: od,
            pos: replay.position(),
            len: replay.len(),
        }
    });
    let json = serde_json::to_string(&meta)
        .map_err(|e| DqnError::bad_model(path, CHECKPOINT_KEY, e.to_string()))?;
    let mut md = HashMap::new();
    md.insert(CHECKPOINT_KEY.to_string(), json);
    save_safetensors(path, &tensors, md)
}

/// A checkpoint read from its file: the JSON state, and the tensors on demand.
pub(crate) struct LoadedCheckpoint {
    file: LoadedFile,
    pub(crate) meta: CheckpointMeta,
}

impl LoadedCheckpoint {
    /// Read the checkpoint at `path` and parse its JSON state.
    pub(crate) fn read(path: &Path) -> Result<Self> {
        let file = LoadedFile::read(path)?;
        let text = file.metadata_string(CHECKPOINT_KEY)?;
        let meta: CheckpointMeta = serde_json::from_str(&text)
            .map_err(|e| DqnError::bad_model(path, CHECKPOINT_KEY, e.to_string()))?;
        Ok(LoadedCheckpoint { file, meta })
    }

    /// The online and target parameters and Adam's two moments, `n` values each.
    pub(crate) fn parameters(&self, n: usize) -> Result<[Vec<f32>; 4]> {
        let st = self.file.tensors()?;
        Ok([
            self.file.f32_tensor(&st, "online", n)?,
            self.file.f32_tensor(&st, "target", n)?,
            self.file.f32_tensor(&st, "adam.m", n)?,
            self.file.f32_tensor(&st, "adam.v", n)?,
        ])
    }

    /// The saved replay memory (`None` when the checkpoint has none), checked against
    /// `obs_dim`, in a memory of `buffer_size` transitions (copied transition by transition
    /// when the run continues with another `buffer_size`).
    pub(crate) fn replay(
        &self,
        obs_dim: usize,
        buffer_size: usize,
    ) -> Result<Option<ReplayBuffer>> {
        let Some(r) = &self.meta.replay else {
            return Ok(None);
        };
        let file = &self.file;
        let st = file.tensors()?;
        let cap_d = r.capacity * r.obs_dim;
        let rb = ReplayBuffer::from_arrays(
            r.capacity,
            r.obs_dim,
            r.pos,
            r.len,
            file.f32_tensor(&st, "replay.obs", cap_d)?,
            file.f32_tensor(&st, "replay.next_obs", cap_d)?,
            file.u32_tensor(&st, "replay.actions", r.capacity)?,
            file.f32_tensor(&st, "replay.rewards", r.capacity)?,
            file.f32_tensor(&st, "replay.dones", r.capacity)?,
        )
        .ok_or_else(|| DqnError::bad_model(&file.path, "replay", "inconsistent ring state"))?;
        if rb.obs_dim() != obs_dim {
            return Err(DqnError::bad_model(&file.path, "replay", "obs_dim differs"));
        }
        if rb.capacity() == buffer_size {
            return Ok(Some(rb));
        }
        let mut replay = ReplayBuffer::new(buffer_size, obs_dim)?;
        for i in 0..rb.len() {
            let tr = rb.get(i).expect("i < len");
            replay.push(
                tr.obs,
                tr.action as usize,
                tr.reward,
                tr.next_obs,
                tr.terminated,
            )?;
        }
        Ok(Some(replay))
    }
}
