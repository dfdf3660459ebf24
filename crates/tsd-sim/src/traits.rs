//! The two traits that connect the simulator to learning: an [`Environment`] that a DQN can
//! train on, and a [`Policy`] that the sub-goal runner can drive.

use crate::Result;

/// What one step of an [`Environment`] returns besides the observation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOutcome {
    /// The reward of this transition.
    pub reward: f32,
    /// The episode ended in a terminal state (success or collision): no bootstrap.
    pub terminated: bool,
    /// The episode was cut by the step limit (bootstrap from the next observation).
    pub truncated: bool,
    /// The episode ended in success.
    pub success: bool,
}

/// A discrete-action episodic environment writing observations into caller buffers.
///
/// Implemented by the pushing env and by the toy MDPs of the DQN tests.
pub trait Environment: Send {
    /// Length of an observation.
    fn obs_dim(&self) -> usize;
    /// Number of discrete actions.
    fn n_actions(&self) -> usize;
    /// Start an episode from `seed`; write the first observation into `obs` (`obs_dim` long).
    fn reset(&mut self, seed: u64, obs: &mut [f32]) -> Result<()>;
    /// Apply `action`; write the next observation into `obs`.
    fn step(&mut self, action: usize, obs: &mut [f32]) -> Result<StepOutcome>;
}

/// A borrowed environment is an environment (so that a batch can step envs it does not own).
impl<E: Environment + ?Sized> Environment for &mut E {
    fn obs_dim(&self) -> usize {
        (**self).obs_dim()
    }
    fn n_actions(&self) -> usize {
        (**self).n_actions()
    }
    fn reset(&mut self, seed: u64, obs: &mut [f32]) -> Result<()> {
        (**self).reset(seed, obs)
    }
    fn step(&mut self, action: usize, obs: &mut [f32]) -> Result<StepOutcome> {
        (**self).step(action, obs)
    }
}

/// Maps an observation to an action.
pub trait Policy {
    /// The action for one observation.
    fn act(&mut self, obs: &[f32]) -> usize;
    /// The action for one observation among the `allowed` ones (`allowed[a]` for action `a`;
    /// at least one is true). The default takes [`Policy::act`]'s choice when it is allowed,
    /// else the first allowed action; a value-based policy picks its best allowed action.
    fn act_masked(&mut self, obs: &[f32], allowed: &[bool]) -> usize {
        let a = self.act(obs);
        if allowed.get(a).copied().unwrap_or(false) {
            a
        } else {
            allowed.iter().position(|x| *x).unwrap_or(a)
        }
    }
    /// Actions for `out.len()` observations stored row after row in `obs`.
    fn act_batch(&mut self, obs: &[f32], out: &mut [usize]) {
        let dim = obs.len() / out.len().max(1);
        for (i, a) in out.iter_mut().enumerate() {
            *a = self.act(&obs[i * dim..(i + 1) * dim]);
        }
    }
}
