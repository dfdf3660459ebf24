//! n-step returns (`n_step`): the transitions of each environment held back until their
//! n-step return is known.

use std::collections::VecDeque;

use crate::sink::Sink;
use crate::Result;

/// n-step returns (`n_step`): each environment's last `n - 1` steps wait until the n-th
/// step or the episode's end, then leave as transitions `(s_t, a_t, Σ_{j<m} γʲ r_{t+j},
/// s_{t+m}, terminated)` with m = n, or m < n at the episode's end. The learner bootstraps
/// with γⁿ: exact for m = n and for terminated episodes (no bootstrap); an episode cut by its
/// step limit bootstraps its last m < n transitions with γⁿ instead of γᵐ. With n = 1 the
/// transitions pass straight through.
#[derive(Debug)]
pub(crate) struct NStep {
    n: usize,
    gamma: f32,
    /// Per environment: (observation, action, reward) of the waiting steps, oldest first.
    pending: Vec<VecDeque<(Vec<f32>, usize, f32)>>,
}

impl NStep {
    pub(crate) fn new(n: u64, gamma: f32, envs: usize) -> Self {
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
    pub(crate) fn push(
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
