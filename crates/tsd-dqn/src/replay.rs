//! [`ReplayBuffer`]: a ring buffer of transitions over flat `f32` arrays, sampled uniformly
//! with a caller-supplied (seeded) RNG into a reusable [`Batch`].
//!
//! `done` stores only *termination* (success, collision): a truncated episode's last
//! transition keeps bootstrapping from its next observation, as Gymnasium intends.

use rand::Rng;

use crate::{DqnError, Result};

/// The transitions of one minibatch, row after row.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Batch {
    /// Rows in the batch.
    pub size: usize,
    /// Observations, `size × obs_dim`.
    pub obs: Vec<f32>,
    /// Next observations, `size × obs_dim`.
    pub next_obs: Vec<f32>,
    /// Actions taken.
    pub actions: Vec<u32>,
    /// Rewards received.
    pub rewards: Vec<f32>,
    /// 1.0 where the episode terminated (no bootstrap), else 0.0.
    pub dones: Vec<f32>,
}

/// One stored transition, borrowed from a [`ReplayBuffer`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transition<'a> {
    /// Observation.
    pub obs: &'a [f32],
    /// Action taken.
    pub action: u32,
    /// Reward received.
    pub reward: f32,
    /// Next observation.
    pub next_obs: &'a [f32],
    /// The episode terminated (no bootstrap).
    pub terminated: bool,
}

/// The raw arrays of a [`ReplayBuffer`], for checkpoints.
pub(crate) struct ReplayArrays<'a> {
    pub obs: &'a [f32],
    pub next_obs: &'a [f32],
    pub actions: &'a [u32],
    pub rewards: &'a [f32],
    pub dones: &'a [f32],
}

/// A fixed-capacity ring buffer of transitions; the oldest are overwritten first.
#[derive(Clone, Debug, PartialEq)]
pub struct ReplayBuffer {
    capacity: usize,
    obs_dim: usize,
    pos: usize,
    len: usize,
    obs: Vec<f32>,
    next_obs: Vec<f32>,
    actions: Vec<u32>,
    rewards: Vec<f32>,
    dones: Vec<f32>,
}

impl ReplayBuffer {
    /// An empty buffer of `capacity` transitions of `obs_dim`-long observations.
    pub fn new(capacity: usize, obs_dim: usize) -> Result<Self> {
        if capacity == 0 {
            return Err(DqnError::config("buffer_size", capacity, "must be > 0"));
        }
        if obs_dim == 0 {
            return Err(DqnError::config("obs_dim", obs_dim, "must be > 0"));
        }
        Ok(ReplayBuffer {
            capacity,
            obs_dim,
            pos: 0,
            len: 0,
            obs: vec![0.0; capacity * obs_dim],
            next_obs: vec![0.0; capacity * obs_dim],
            actions: vec![0; capacity],
            rewards: vec![0.0; capacity],
            dones: vec![0.0; capacity],
        })
    }

    /// Maximum number of transitions held.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Length of one observation.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// Transitions currently held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// No transition held yet.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Slot the next transition goes to.
    pub fn position(&self) -> usize {
        self.pos
    }

    /// Store one transition; `terminated` is the no-bootstrap flag.
    pub fn push(
        &mut self,
        obs: &[f32],
        action: usize,
        reward: f32,
        next_obs: &[f32],
        terminated: bool,
    ) -> Result<()> {
        let d = self.obs_dim;
        for (what, buf) in [("obs", obs), ("next_obs", next_obs)] {
            if buf.len() != d {
                return Err(DqnError::Shape {
                    what: format!("replay {what}"),
                    expected: d,
                    got: buf.len(),
                });
            }
        }
        let action = u32::try_from(action)
            .map_err(|_| DqnError::config("action", action, "does not fit in u32"))?;
        let i = self.pos;
        self.obs[i * d..(i + 1) * d].copy_from_slice(obs);
        self.next_obs[i * d..(i + 1) * d].copy_from_slice(next_obs);
        self.actions[i] = action;
        self.rewards[i] = reward;
        self.dones[i] = if terminated { 1.0 } else { 0.0 };
        self.pos = (self.pos + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
        Ok(())
    }

    /// The transition in slot `i` (`i < len`).
    pub fn get(&self, i: usize) -> Option<Transition<'_>> {
        if i >= self.len {
            return None;
        }
        let d = self.obs_dim;
        Some(Transition {
            obs: &self.obs[i * d..(i + 1) * d],
            action: self.actions[i],
            reward: self.rewards[i],
            next_obs: &self.next_obs[i * d..(i + 1) * d],
            terminated: self.dones[i] != 0.0,
        })
    }

    /// Fill `batch` with `size` transitions drawn uniformly with replacement.
    pub fn sample_into<R: Rng + ?Sized>(
        &self,
        size: usize,
        rng: &mut R,
        batch: &mut Batch,
    ) -> Result<()> {
        if self.len == 0 {
            return Err(DqnError::Shape {
                what: "replay buffer (sampling an empty buffer)".into(),
                expected: size,
                got: 0,
            });
        }
        let d = self.obs_dim;
        batch.size = size;
        batch.obs.resize(size * d, 0.0);
        batch.next_obs.resize(size * d, 0.0);
        batch.actions.resize(size, 0);
        batch.rewards.resize(size, 0.0);
        batch.dones.resize(size, 0.0);
        for k in 0..size {
            let i = rng.random_range(0..self.len);
            batch.obs[k * d..(k + 1) * d].copy_from_slice(&self.obs[i * d..(i + 1) * d]);
            batch.next_obs[k * d..(k + 1) * d].copy_from_slice(&self.next_obs[i * d..(i + 1) * d]);
            batch.actions[k] = self.actions[i];
            batch.rewards[k] = self.rewards[i];
            batch.dones[k] = self.dones[i];
        }
        Ok(())
    }

    /// The raw arrays, for checkpoints.
    pub(crate) fn arrays(&self) -> ReplayArrays<'_> {
        ReplayArrays {
            obs: &self.obs,
            next_obs: &self.next_obs,
            actions: &self.actions,
            rewards: &self.rewards,
            dones: &self.dones,
        }
    }

    /// Rebuild a buffer from checkpointed arrays; sizes are checked.
    #[allow(clippy::too_many_arguments)] // mirrors the five arrays of `arrays` plus the ring state
    pub(crate) fn from_arrays(
        capacity: usize,
        obs_dim: usize,
        pos: usize,
        len: usize,
        obs: Vec<f32>,
        next_obs: Vec<f32>,
        actions: Vec<u32>,
        rewards: Vec<f32>,
        dones: Vec<f32>,
    ) -> Option<Self> {
        let ok = capacity > 0
            && obs_dim > 0
            && pos < capacity
            && len <= capacity
            && obs.len() == capacity * obs_dim
            && next_obs.len() == capacity * obs_dim
            && actions.len() == capacity
            && rewards.len() == capacity
            && dones.len() == capacity;
        ok.then_some(ReplayBuffer {
            capacity,
            obs_dim,
            pos,
            len,
            obs,
            next_obs,
            actions,
            rewards,
            dones,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn replay_buffer_wraps_and_overwrites_the_oldest() {
        let mut rb = ReplayBuffer::new(3, 1).unwrap();
        for k in 0..5 {
            rb.push(&[k as f32], k, k as f32, &[k as f32 + 0.5], k == 4)
                .unwrap();
        }
        assert_eq!(rb.len(), 3, "length must stop at capacity");
        assert_eq!(rb.position(), 2, "next slot after 5 pushes into 3");
        let rewards: Vec<f32> = (0..3).map(|i| rb.get(i).unwrap().reward).collect();
        assert_eq!(
            rewards,
            vec![3.0, 4.0, 2.0],
            "slots 0 and 1 must hold the newest"
        );
        assert!(rb.get(1).unwrap().terminated, "termination flag kept");
        assert!(rb.get(3).is_none());
    }

    #[test]
    fn sampling_is_reproducible_and_only_returns_stored_transitions() {
        let mut rb = ReplayBuffer::new(10, 2).unwrap();
        for k in 0..4 {
            rb.push(
                &[k as f32, 0.0],
                k,
                10.0 + k as f32,
                &[0.0, k as f32],
                false,
            )
            .unwrap();
        }
        let (mut b1, mut b2) = (Batch::default(), Batch::default());
        rb.sample_into(32, &mut ChaCha8Rng::seed_from_u64(1), &mut b1)
            .unwrap();
        rb.sample_into(32, &mut ChaCha8Rng::seed_from_u64(1), &mut b2)
            .unwrap();
        assert_eq!(b1, b2, "same seed must give the same batch");
        for k in 0..32 {
            let a = b1.actions[k] as f32;
            assert!(a < 4.0, "sampled an empty slot");
            assert_eq!(b1.rewards[k], 10.0 + a, "row {k} mixes transitions");
            assert_eq!(b1.obs[2 * k], a);
            assert_eq!(b1.next_obs[2 * k + 1], a);
        }
    }

    #[test]
    fn pushing_a_wrong_length_observation_is_an_error() {
        let mut rb = ReplayBuffer::new(4, 3).unwrap();
        let err = rb.push(&[0.0; 2], 0, 0.0, &[0.0; 3], false).unwrap_err();
        assert!(
            matches!(
                err,
                DqnError::Shape {
                    expected: 3,
                    got: 2,
                    ..
                }
            ),
            "{err}"
        );
    }
}
