//! [`Adam`] over a flat `f32` parameter buffer (PyTorch's algorithm, no weight decay), and the
//! global-norm gradient clipping of `max_grad_norm`.

use rayon::prelude::*;

/// Elements per rayon task in [`Adam::step`]: large enough that a task outweighs its overhead.
const CHUNK: usize = 16 * 1024;

/// Adam's state: the first and second moments of every parameter and the step count.
#[derive(Clone, Debug, PartialEq)]
pub struct Adam {
    /// Learning rate.
    pub learning_rate: f32,
    /// Decay of the first moment.
    pub beta1: f32,
    /// Decay of the second moment.
    pub beta2: f32,
    /// Added to the root of the second moment.
    pub eps: f32,
    /// First moments.
    pub m: Vec<f32>,
    /// Second moments.
    pub v: Vec<f32>,
    /// Steps taken so far.
    pub t: u64,
}

impl Adam {
    /// Fresh state for `n` parameters.
    pub fn new(n: usize, learning_rate: f32, beta1: f32, beta2: f32, eps: f32) -> Self {
        Adam {
            learning_rate,
            beta1,
            beta2,
            eps,
            m: vec![0.0; n],
            v: vec![0.0; n],
            t: 0,
        }
    }

    /// One Adam step: `params -= lr · m̂ / (√v̂ + eps)` with bias-corrected moments.
    ///
    /// `params`, `grads` and the moments must have the same length (checked by the caller,
    /// the learner, which owns all four).
    pub fn step(&mut self, params: &mut [f32], grads: &[f32]) {
        self.t += 1;
        let (b1, b2, eps) = (self.beta1, self.beta2, self.eps);
        let bc1 = 1.0 - b1.powi(self.t.min(i32::MAX as u64) as i32);
        let bc2 = 1.0 - b2.powi(self.t.min(i32::MAX as u64) as i32);
        let step_size = self.learning_rate / bc1;
        let inv_sqrt_bc2 = 1.0 / bc2.sqrt();
        params
            .par_chunks_mut(CHUNK)
            .zip(grads.par_chunks(CHUNK))
            .zip(self.m.par_chunks_mut(CHUNK))
            .zip(self.v.par_chunks_mut(CHUNK))
            .for_each(|(((p, g), m), v)| {
                for i in 0..p.len() {
                    let gi = g[i];
                    m[i] = b1 * m[i] + (1.0 - b1) * gi;
                    v[i] = b2 * v[i] + (1.0 - b2) * gi * gi;
                    p[i] -= step_size * m[i] / (v[i].sqrt() * inv_sqrt_bc2 + eps);
                }
            });
    }
}

/// Scale `grads` so that their global L2 norm is at most `max_norm`; returns the norm before
/// clipping.
pub fn clip_grad_norm(grads: &mut [f32], max_norm: f32) -> f32 {
    let norm = grad_norm(grads);
    if norm > max_norm && norm.is_finite() {
        let scale = max_norm / (norm + 1e-6);
        for g in grads.iter_mut() {
            *g *= scale;
        }
    }
    norm
}

/// The global L2 norm of `grads` (accumulated in f64).
pub fn grad_norm(grads: &[f32]) -> f32 {
    grads
        .iter()
        .map(|&g| f64::from(g) * f64::from(g))
        .sum::<f64>()
        .sqrt() as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_adam_step_moves_each_parameter_by_the_learning_rate() {
        let mut adam = Adam::new(3, 0.01, 0.9, 0.999, 1e-8);
        let mut p = vec![1.0, -2.0, 0.5];
        adam.step(&mut p, &[0.3, -4.0, 0.0]);
        assert!((p[0] - 0.99).abs() < 1e-6, "positive gradient: {}", p[0]);
        assert!((p[1] + 1.99).abs() < 1e-6, "negative gradient: {}", p[1]);
        assert_eq!(p[2], 0.5, "zero gradient must not move the parameter");
    }

    #[test]
    fn adam_minimises_a_quadratic() {
        let mut adam = Adam::new(2, 0.05, 0.9, 0.999, 1e-8);
        let mut p = vec![3.0f32, -2.0];
        for _ in 0..2000 {
            let g: Vec<f32> = p.iter().map(|x| 2.0 * (x - 1.0)).collect();
            adam.step(&mut p, &g);
        }
        assert!(
            p.iter().all(|x| (x - 1.0).abs() < 1e-2),
            "did not converge: {p:?}"
        );
    }

    #[test]
    fn clipping_caps_the_global_norm() {
        let mut g = vec![3.0, 4.0];
        let before = clip_grad_norm(&mut g, 1.0);
        assert!((before - 5.0).abs() < 1e-6);
        assert!(
            (grad_norm(&g) - 1.0).abs() < 1e-4,
            "norm after clip {}",
            grad_norm(&g)
        );
    }
}
