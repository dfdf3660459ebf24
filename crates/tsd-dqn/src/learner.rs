//! [`Learner`]: the online and target networks, Adam, and one DQN gradient step.
//!
//! A step: Q(s) through the online network (activations kept), Q(s′) through the target
//! network and, for double DQN, through the online network as well (the two run side by side
//! on the rayon pool); the TD target `y = r + γ (1 − done) Q_target(s′, a*)`; the loss gradient
//! for the chosen action only (a one-hot δ built in a `Vec<f32>`, no gather); the hand-written
//! backward pass; optional global-norm clipping; Adam. The target network is updated every
//! `target_network_frequency` gradient steps (a copy when `tau = 1`, else a blend).

use candle_core::{Device, Tensor};

use crate::adam::{clip_grad_norm, grad_norm, Adam};
use crate::network::{argmax, with_slice, QNetwork};
use crate::replay::Batch;
use crate::{DqnConfig, DqnError, Result};

/// What one gradient step measured.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct UpdateStats {
    /// The TD loss (mean over the batch; squared error or Huber).
    pub loss: f32,
    /// Mean Q(s, a) of the chosen actions.
    pub mean_q: f32,
    /// Global gradient norm before clipping.
    pub grad_norm: f32,
}

/// The learning state of a DQN: online and target networks, Adam and the step counter.
#[derive(Clone, Debug)]
pub struct Learner {
    online: QNetwork,
    target: QNetwork,
    adam: Adam,
    grads: Vec<f32>,
    gamma: f32,
    double_dqn: bool,
    huber: bool,
    max_grad_norm: Option<f32>,
    tau: f32,
    target_network_frequency: u64,
    gradient_steps: u64,
}

impl Learner {
    /// A learner starting from `online`, whose copy becomes the target network.
    pub fn new(online: QNetwork, cfg: &DqnConfig) -> Self {
        let n = online.num_params();
        Learner {
            target: online.clone(),
            online,
            adam: Adam::new(
                n,
                cfg.learning_rate,
                cfg.adam_beta1,
                cfg.adam_beta2,
                cfg.adam_eps,
            ),
            grads: vec![0.0; n],
            gamma: cfg.gamma,
            double_dqn: cfg.double_dqn,
            huber: cfg.huber,
            max_grad_norm: cfg.max_grad_norm,
            tau: cfg.tau,
            target_network_frequency: cfg.target_network_frequency.max(1),
            gradient_steps: 0,
        }
    }

    /// The online network (the one being trained and acted with).
    pub fn online(&self) -> &QNetwork {
        &self.online
    }

    /// Start from `net`'s weights: the online and the target network both become copies of
    /// it (fine-tuning a trained model). Errors when the sizes differ.
    pub fn set_weights(&mut self, net: &QNetwork) -> Result<()> {
        self.online.copy_from(net)?;
        self.target.copy_from(net)
    }

    /// The target network.
    pub fn target(&self) -> &QNetwork {
        &self.target
    }

    /// Adam's state.
    pub fn adam(&self) -> &Adam {
        &self.adam
    }

    /// Gradient steps taken so far.
    pub fn gradient_steps(&self) -> u64 {
        self.gradient_steps
    }

    /// The gradients of the last step (flat, the layout of [`QNetwork::params`]).
    pub fn last_gradients(&self) -> &[f32] {
        &self.grads
    }

    /// Restore checkpointed state; sizes are checked.
    pub(crate) fn restore(
        &mut self,
        online: &[f32],
        target: &[f32],
        adam_m: Vec<f32>,
        adam_v: Vec<f32>,
        adam_t: u64,
        gradient_steps: u64,
    ) -> Result<()> {
        let n = self.online.num_params();
        for (what, len) in [("adam.m", adam_m.len()), ("adam.v", adam_v.len())] {
            if len != n {
                return Err(DqnError::Shape {
                    what: what.into(),
                    expected: n,
                    got: len,
                });
            }
        }
        self.online.set_params(online)?;
        self.target.set_params(target)?;
        self.adam.m = adam_m;
        self.adam.v = adam_v;
        self.adam.t = adam_t;
        self.gradient_steps = gradient_steps;
        Ok(())
    }

    /// Copy (or blend, when `tau < 1`) the online network into the target network now.
    pub fn sync_target(&mut self) -> Result<()> {
        if self.tau >= 1.0 {
            self.target.copy_from(&self.online)
        } else {
            self.target.soft_update_from(&self.online, self.tau)
        }
    }

    /// TD targets, loss and the output gradient δ (`[batch, n_actions]`, one-hot per row).
    fn td_delta(
        &self,
        batch: &Batch,
        q: &[f32],
        q_next_target: &[f32],
        q_next_online: Option<&[f32]>,
    ) -> Result<(Vec<f32>, f32, f32)> {
        let b = batch.size;
        let na = self.online.n_actions();
        let mut delta = vec![0.0f32; b * na];
        let (mut loss, mut sum_q) = (0.0f64, 0.0f64);
        let scale = 1.0 / b as f32;
        for i in 0..b {
            let a = batch.actions[i] as usize;
            if a >= na {
                return Err(DqnError::Shape {
                    what: format!("action in replay row {i} (number of actions)"),
                    expected: na,
                    got: a,
                });
            }
            let next_t = &q_next_target[i * na..(i + 1) * na];
            let next_v = match q_next_online {
                Some(qo) => next_t[argmax(&qo[i * na..(i + 1) * na])],
                None => next_t.iter().copied().fold(f32::NEG_INFINITY, f32::max),
            };
            let y = batch.rewards[i] + self.gamma * (1.0 - batch.dones[i]) * next_v;
            let qa = q[i * na + a];
            let err = qa - y;
            sum_q += f64::from(qa);
            let (l, g) = if self.huber {
                if err.abs() <= 1.0 {
                    (0.5 * err * err, err)
                } else {
                    (err.abs() - 0.5, err.signum())
                }
            } else {
                (err * err, 2.0 * err)
            };
            loss += f64::from(l);
            delta[i * na + a] = g * scale;
        }
        Ok((delta, (loss / b as f64) as f32, (sum_q / b as f64) as f32))
    }

    /// Loss and gradients of `batch` into [`Learner::last_gradients`], without changing the
    /// parameters; returns (loss, mean Q).
    pub fn compute_gradients(&mut self, batch: &Batch) -> Result<(f32, f32)> {
        let d = self.online.obs_dim();
        let b = batch.size;
        if b == 0 || batch.obs.len() != b * d || batch.next_obs.len() != b * d {
            return Err(DqnError::Shape {
                what: "batch observations".into(),
                expected: b * d,
                got: batch.obs.len(),
            });
        }
        let x = Tensor::from_slice(&batch.obs, (b, d), &Device::Cpu)?;
        let xn = Tensor::from_slice(&batch.next_obs, (b, d), &Device::Cpu)?;
        let online = &self.online;
        let target = &self.target;
        let double = self.double_dqn;
        let (acts, next) = rayon::join(
            || online.forward_train(&x),
            || -> Result<(Tensor, Option<Tensor>)> {
                if double {
                    let (t, o) = rayon::join(|| target.forward(&xn), || online.forward(&xn));
                    Ok((t?, Some(o?)))
                } else {
                    Ok((target.forward(&xn)?, None))
                }
            },
        );
        let acts = acts?;
        let (q_next_t, q_next_o) = next?;
        let q_out = acts
            .last()
            .expect("forward_train returns at least the output");
        // The outputs are `batch × n_actions`, small: copying them out is cheaper than holding
        // three storage locks at once.
        let q = with_slice(q_out, <[f32]>::to_vec)?;
        let qt = with_slice(&q_next_t, <[f32]>::to_vec)?;
        let qo = match &q_next_o {
            Some(t) => Some(with_slice(t, <[f32]>::to_vec)?),
            None => None,
        };
        let (delta, loss, mean_q) = self.td_delta(batch, &q, &qt, qo.as_deref())?;
        let na = self.online.n_actions();
        let delta = Tensor::from_vec(delta, (b, na), &Device::Cpu)?;
        self.online.backward(&acts, delta, &mut self.grads)?;
        Ok((loss, mean_q))
    }

    /// One gradient step on `batch`, then the target update when it is due.
    pub fn update(&mut self, batch: &Batch) -> Result<UpdateStats> {
        let (loss, mean_q) = self.compute_gradients(batch)?;
        let norm = match self.max_grad_norm {
            Some(c) => clip_grad_norm(&mut self.grads, c),
            None => grad_norm(&self.grads),
        };
        let (adam, grads) = (&mut self.adam, &self.grads);
        self.online.update_params(|p| adam.step(p, grads))?;
        self.gradient_steps += 1;
        if self
            .gradient_steps
            .is_multiple_of(self.target_network_frequency)
        {
            self.sync_target()?;
        }
        Ok(UpdateStats {
            loss,
            mean_q,
            grad_norm: norm,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn small_setup(huber: bool, double_dqn: bool) -> (Learner, Batch) {
        let mut rng = ChaCha8Rng::seed_from_u64(42);
        let cfg = DqnConfig {
            hidden: vec![5, 4],
            gamma: 0.9,
            huber,
            double_dqn,
            ..DqnConfig::paper()
        };
        let online = QNetwork::new(3, &cfg.hidden, 2, &mut rng).unwrap();
        let mut learner = Learner::new(online, &cfg);
        // A target network different from the online one, so the TD target is not trivial.
        let other = QNetwork::new(3, &cfg.hidden, 2, &mut rng).unwrap();
        learner.target.copy_from(&other).unwrap();
        let b = 6;
        let batch = Batch {
            size: b,
            obs: (0..b * 3).map(|_| rng.random_range(-1.0..1.0)).collect(),
            next_obs: (0..b * 3).map(|_| rng.random_range(-1.0..1.0)).collect(),
            actions: (0..b).map(|i| (i % 2) as u32).collect(),
            rewards: (0..b).map(|_| rng.random_range(-3.0..3.0)).collect(),
            dones: (0..b).map(|i| if i == 4 { 1.0 } else { 0.0 }).collect(),
        };
        (learner, batch)
    }

    fn loss_at(learner: &Learner, params: &[f32], batch: &Batch) -> f64 {
        let mut l = learner.clone();
        l.online.set_params(params).unwrap();
        l.compute_gradients(batch).unwrap().0 as f64
    }

    fn check_gradients(huber: bool, double_dqn: bool) {
        let (mut learner, batch) = small_setup(huber, double_dqn);
        learner.compute_gradients(&batch).unwrap();
        let analytic = learner.last_gradients().to_vec();
        let p0 = learner.online().params().to_vec();
        // Small enough not to cross a ReLU kink, large enough for f32 differences.
        let h = 1e-3f32;
        let mut worst = 0.0f64;
        for i in 0..p0.len() {
            let mut plus = p0.clone();
            plus[i] += h;
            let mut minus = p0.clone();
            minus[i] -= h;
            let numeric = (loss_at(&learner, &plus, &batch) - loss_at(&learner, &minus, &batch))
                / (2.0 * f64::from(h));
            let err = (numeric - f64::from(analytic[i])).abs() / (5e-2 + numeric.abs());
            worst = worst.max(err);
            assert!(
                err < 3e-2,
                "parameter {i}: analytic {} vs finite difference {numeric} (huber {huber}, double {double_dqn})",
                analytic[i]
            );
        }
        assert!(
            analytic.iter().any(|g| g.abs() > 1e-4),
            "all gradients vanished"
        );
        assert!(worst.is_finite());
    }

    #[test]
    fn backward_matches_finite_differences_for_squared_loss() {
        check_gradients(false, false);
    }

    #[test]
    fn backward_matches_finite_differences_for_huber_double_dqn() {
        check_gradients(true, true);
    }

    #[test]
    fn target_equals_online_after_sync_and_differs_after_updates() {
        let (mut learner, batch) = small_setup(false, false);
        learner.sync_target().unwrap();
        assert_eq!(
            learner.target().params(),
            learner.online().params(),
            "target must equal online right after a sync"
        );
        learner.target_network_frequency = 3;
        learner.update(&batch).unwrap();
        learner.update(&batch).unwrap();
        assert_ne!(
            learner.target().params(),
            learner.online().params(),
            "target must lag the online network between syncs"
        );
        learner.update(&batch).unwrap();
        assert_eq!(
            learner.target().params(),
            learner.online().params(),
            "the third gradient step must sync (target_network_frequency = 3)"
        );
    }

    #[test]
    fn soft_update_blends_by_tau() {
        let (mut learner, _) = small_setup(false, false);
        learner.tau = 0.25;
        let before_t = learner.target().params().to_vec();
        let online = learner.online().params().to_vec();
        learner.sync_target().unwrap();
        for ((t, o), b) in learner.target().params().iter().zip(&online).zip(&before_t) {
            assert!(
                (t - (0.25 * o + 0.75 * b)).abs() < 1e-6,
                "soft update is not a blend"
            );
        }
    }

    #[test]
    fn gradient_steps_reduce_the_loss_on_a_fixed_batch() {
        let (mut learner, batch) = small_setup(false, false);
        learner.target_network_frequency = 1_000_000;
        let first = learner.update(&batch).unwrap().loss;
        let mut last = first;
        for _ in 0..300 {
            last = learner.update(&batch).unwrap().loss;
        }
        assert!(last < 0.5 * first, "loss went from {first} to {last}");
    }
}
