//! Where the actor's transitions go ([`Sink`]): straight into the replay memory (the
//! synchronous loop), or onto the stage of an overlapped round ([`Staged`], `async_actor`),
//! which enters the memory after the round's gradient steps.

use crate::{ReplayBuffer, Result};

/// Transitions of an overlapped round, held until the round's gradient steps are done (they
/// sample the replay memory as it was when the round began).
#[derive(Debug, Default)]
pub(crate) struct Staged {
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
    pub(crate) fn drain_into(&mut self, replay: &mut ReplayBuffer, d: usize) -> Result<()> {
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

/// Where a vector step's transitions go.
pub(crate) enum Sink<'a> {
    /// Straight into the replay memory (synchronous mode).
    Replay(&'a mut ReplayBuffer),
    /// Onto the stage of an overlapped round.
    Stage(&'a mut Staged),
}

impl Sink<'_> {
    pub(crate) fn push(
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
