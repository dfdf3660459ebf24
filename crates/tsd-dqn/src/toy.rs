//! Toy MDPs for testing and benchmarking the DQN without the physics: [`ChainEnv`], a
//! deterministic chain whose optimal policy is known.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tsd_sim::{Environment, SimError, StepOutcome};

/// A chain of `n` states `0..n`; action 0 moves left (state 0 is a wall: stay), action 1 moves
/// right; reaching state `n − 1` gives +1 and terminates (a success). Every other step gives 0.
/// The episode is truncated after `max_steps` steps. The start state is uniform in
/// `0..n − 1`, drawn from the reset seed. Observations are one-hot over the states, padded with
/// `extra_dims` zeros; actions beyond the first two (`n_actions > 2`) stay put.
///
/// The optimal policy is "always right", with `Q*(s, right) = γ^(n − 2 − s)`.
#[derive(Clone, Debug)]
pub struct ChainEnv {
    n: usize,
    n_actions: usize,
    extra_dims: usize,
    max_steps: u32,
    state: usize,
    steps: u32,
    live: bool,
}

impl ChainEnv {
    /// A chain of `n ≥ 2` states with two actions and episodes of at most `max_steps`.
    pub fn new(n: usize, max_steps: u32) -> Self {
        ChainEnv {
            n: n.max(2),
            n_actions: 2,
            extra_dims: 0,
            max_steps: max_steps.max(1),
            state: 0,
            steps: 0,
            live: false,
        }
    }

    /// The same chain with `n_actions ≥ 2` actions (the extra ones do nothing) and
    /// `extra_dims` constant-zero observation entries.
    pub fn with_shape(mut self, n_actions: usize, extra_dims: usize) -> Self {
        self.n_actions = n_actions.max(2);
        self.extra_dims = extra_dims;
        self
    }

    /// Current state index.
    pub fn state(&self) -> usize {
        self.state
    }

    /// Number of states.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Never true: a chain has at least two states.
    pub fn is_empty(&self) -> bool {
        false
    }

    fn write_obs(&self, obs: &mut [f32]) {
        obs.fill(0.0);
        obs[self.state] = 1.0;
    }

    fn check_len(&self, obs: &[f32]) -> tsd_sim::Result<()> {
        if obs.len() != self.obs_dim() {
            return Err(SimError::BadLength {
                what: "chain observation".into(),
                expected: self.obs_dim(),
                got: obs.len(),
            });
        }
        Ok(())
    }
}

impl Environment for ChainEnv {
    fn obs_dim(&self) -> usize {
        self.n + self.extra_dims
    }

    fn n_actions(&self) -> usize {
        self.n_actions
    }

    fn reset(&mut self, seed: u64, obs: &mut [f32]) -> tsd_sim::Result<()> {
        self.check_len(obs)?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        self.state = rng.random_range(0..self.n - 1);
        self.steps = 0;
        self.live = true;
        self.write_obs(obs);
        Ok(())
    }

    fn step(&mut self, action: usize, obs: &mut [f32]) -> tsd_sim::Result<StepOutcome> {
        self.check_len(obs)?;
        if !self.live {
            return Err(SimError::ResetNeeded);
        }
        if action >= self.n_actions {
            return Err(SimError::BadAction {
                action: action as i64,
                n_actions: self.n_actions,
            });
        }
        match action {
            0 => self.state = self.state.saturating_sub(1),
            1 => self.state += 1,
            _ => {}
        }
        self.steps += 1;
        let success = self.state == self.n - 1;
        let truncated = !success && self.steps >= self.max_steps;
        self.live = !(success || truncated);
        self.write_obs(obs);
        Ok(StepOutcome {
            reward: if success { 1.0 } else { 0.0 },
            terminated: success,
            truncated,
            success,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chain_always_right_succeeds_within_n_steps() {
        let mut env = ChainEnv::new(8, 50);
        let mut obs = vec![0.0; 8];
        env.reset(5, &mut obs).unwrap();
        let start = env.state();
        let mut steps = 0;
        loop {
            let out = env.step(1, &mut obs).unwrap();
            steps += 1;
            if out.terminated {
                assert!(
                    out.success && out.reward == 1.0,
                    "right end must be a success"
                );
                break;
            }
            assert!(steps < 8, "did not reach the end");
        }
        assert_eq!(steps, 7 - start, "one step per state to the right");
        assert!(matches!(env.step(1, &mut obs), Err(SimError::ResetNeeded)));
    }

    #[test]
    fn chain_truncates_at_max_steps() {
        let mut env = ChainEnv::new(8, 3);
        let mut obs = vec![0.0; 8];
        env.reset(0, &mut obs).unwrap();
        let outs: Vec<_> = (0..3).map(|_| env.step(0, &mut obs).unwrap()).collect();
        assert!(
            outs[2].truncated && !outs[2].terminated,
            "third step must truncate"
        );
    }
}
