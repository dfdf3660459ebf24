//! [`QNetwork`]: the MLP `obs_dim → hidden… (ReLU) → n_actions` with a hand-written forward
//! and backward pass.
//!
//! The parameters live in one flat `f32` buffer (layer after layer: the weight `W` stored as
//! `[in, out]` row-major, then the bias `b`), so that Adam, the target copy and serialisation
//! are single loops over one slice. Each weight also lives as a candle [`Tensor`] of shape
//! `[in, out]`, rebuilt after every parameter change, so a layer's forward is `x.matmul(W)`
//! with no transpose copy; candle's CPU matmul (the `gemm` crate, on every rayon thread)
//! does all the heavy arithmetic. Bias + ReLU and the ReLU mask of the backward pass run in
//! place on the matmul outputs. Batches smaller than [`SMALL_BATCH`] skip candle and use a
//! plain `f32` loop, which is faster for a handful of rows.

use candle_core::{CpuStorage, Device, InplaceOp1, InplaceOp2, Layout, Storage, Tensor};
use rand::Rng;

use crate::{DqnError, Result};

/// Batches with fewer rows than this are evaluated with plain `f32` loops rather than candle:
/// candle + gemm cost about 200 µs even for one row, the loop about 14 µs per row at the
/// paper's shape; the two meet near 24–32 rows.
pub const SMALL_BATCH: usize = 24;

/// Where one layer's parameters sit in the flat buffer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct LayerSpan {
    n_in: usize,
    n_out: usize,
    w: usize,
    b: usize,
}

/// The Q-network: an MLP with ReLU between layers and a linear output of one value per action.
///
/// A clone is a deep copy: the weight tensors are rewritten in place on every parameter
/// change, so two networks must never share their storage.
#[derive(Debug)]
pub struct QNetwork {
    sizes: Vec<usize>,
    spans: Vec<LayerSpan>,
    params: Vec<f32>,
    weights: Vec<Tensor>,
    weights_t: Vec<Tensor>,
}

/// Layer sizes `[obs_dim, hidden…, n_actions]` into spans and the total parameter count.
fn spans_of(sizes: &[usize]) -> (Vec<LayerSpan>, usize) {
    let mut spans = Vec::with_capacity(sizes.len().saturating_sub(1));
    let mut off = 0;
    for pair in sizes.windows(2) {
        let (n_in, n_out) = (pair[0], pair[1]);
        spans.push(LayerSpan {
            n_in,
            n_out,
            w: off,
            b: off + n_in * n_out,
        });
        off += n_in * n_out + n_out;
    }
    (spans, off)
}

impl Clone for QNetwork {
    fn clone(&self) -> Self {
        let mut net = QNetwork {
            sizes: self.sizes.clone(),
            spans: self.spans.clone(),
            params: self.params.clone(),
            weights: Vec::new(),
            weights_t: Vec::new(),
        };
        // Building CPU tensors from a valid network's own parameters cannot fail.
        net.rebuild()
            .expect("the tensors of a valid network can be rebuilt");
        net
    }
}

impl QNetwork {
    /// A network with PyTorch's default `Linear` initialisation: weights and biases uniform in
    /// `±1/√in`.
    pub fn new<R: Rng + ?Sized>(
        obs_dim: usize,
        hidden: &[usize],
        n_actions: usize,
        rng: &mut R,
    ) -> Result<Self> {
        let sizes = Self::check_sizes(obs_dim, hidden, n_actions)?;
        let (spans, n) = spans_of(&sizes);
        let mut params = vec![0.0f32; n];
        for s in &spans {
            let bound = 1.0 / (s.n_in as f32).sqrt();
            for p in &mut params[s.w..s.b + s.n_out] {
                *p = rng.random_range(-bound..bound);
            }
        }
        Self::from_params(&sizes, params)
    }

    fn check_sizes(obs_dim: usize, hidden: &[usize], n_actions: usize) -> Result<Vec<usize>> {
        if obs_dim == 0 {
            return Err(DqnError::config("obs_dim", obs_dim, "must be > 0"));
        }
        if n_actions == 0 {
            return Err(DqnError::config("n_actions", n_actions, "must be > 0"));
        }
        if hidden.contains(&0) {
            return Err(DqnError::config(
                "hidden",
                format!("{hidden:?}"),
                "every width must be > 0",
            ));
        }
        let mut sizes = Vec::with_capacity(hidden.len() + 2);
        sizes.push(obs_dim);
        sizes.extend_from_slice(hidden);
        sizes.push(n_actions);
        Ok(sizes)
    }

    /// A network of layer sizes `[obs_dim, hidden…, n_actions]` with the given flat parameters
    /// (see the module docs for their order).
    pub fn from_params(sizes: &[usize], params: Vec<f32>) -> Result<Self> {
        if sizes.len() < 2 || sizes.contains(&0) {
            return Err(DqnError::config(
                "layer sizes",
                format!("{sizes:?}"),
                "need at least an input and an output, every size > 0",
            ));
        }
        let (spans, n) = spans_of(sizes);
        if params.len() != n {
            return Err(DqnError::Shape {
                what: "network parameters".into(),
                expected: n,
                got: params.len(),
            });
        }
        let mut net = QNetwork {
            sizes: sizes.to_vec(),
            spans,
            params,
            weights: Vec::new(),
            weights_t: Vec::new(),
        };
        net.refresh()?;
        Ok(net)
    }

    /// Bring the weight tensors (`W` and a contiguous `Wᵀ`) up to date with the flat
    /// parameters, in place (no allocation: this runs after every gradient step).
    ///
    /// gemm is markedly slower on a transposed (column-major) right operand than on a
    /// row-major one, so the backward pass's `δ·Wᵀ` uses its own row-major copy of `Wᵀ`.
    fn refresh(&mut self) -> Result<()> {
        if self.weights.len() != self.spans.len() {
            return self.rebuild();
        }
        for ((s, w), wt) in self.spans.iter().zip(&self.weights).zip(&self.weights_t) {
            let src = &self.params[s.w..s.b];
            w.inplace_op1(&Fill {
                src,
                transpose: None,
            })?;
            wt.inplace_op1(&Fill {
                src,
                transpose: Some((s.n_in, s.n_out)),
            })?;
        }
        Ok(())
    }

    /// Build the weight tensors afresh from the flat parameters.
    fn rebuild(&mut self) -> Result<()> {
        self.weights.clear();
        self.weights_t.clear();
        for s in &self.spans {
            let w = &self.params[s.w..s.b];
            self.weights
                .push(Tensor::from_slice(w, (s.n_in, s.n_out), &Device::Cpu)?);
            let mut wt = vec![0.0f32; w.len()];
            for (i, row) in w.chunks_exact(s.n_out).enumerate() {
                for (j, &v) in row.iter().enumerate() {
                    wt[j * s.n_in + i] = v;
                }
            }
            self.weights_t
                .push(Tensor::from_vec(wt, (s.n_out, s.n_in), &Device::Cpu)?);
        }
        Ok(())
    }

    /// This network with `obs_dim` inputs (at least its own): the first layer's weights of
    /// the existing inputs kept, those of the new inputs (appended after them) zero, every
    /// other parameter kept. On observations whose new elements are anything, it computes
    /// what this network computes on the first elements.
    pub fn widen_inputs(&self, obs_dim: usize) -> Result<QNetwork> {
        let n_in = self.obs_dim();
        if obs_dim < n_in {
            return Err(DqnError::config(
                "obs_dim",
                obs_dim.to_string(),
                format!("a network of {n_in} inputs cannot be narrowed"),
            ));
        }
        let first = &self.spans[0];
        let mut params = Vec::with_capacity(self.params.len() + (obs_dim - n_in) * first.n_out);
        params.extend_from_slice(&self.params[first.w..first.b]);
        params.resize(obs_dim * first.n_out, 0.0);
        params.extend_from_slice(&self.params[first.b..]);
        let mut sizes = self.sizes.clone();
        sizes[0] = obs_dim;
        QNetwork::from_params(&sizes, params)
    }

    /// Layer sizes `[obs_dim, hidden…, n_actions]`.
    pub fn sizes(&self) -> &[usize] {
        &self.sizes
    }

    /// Length of an observation.
    pub fn obs_dim(&self) -> usize {
        self.sizes[0]
    }

    /// Number of actions (outputs).
    pub fn n_actions(&self) -> usize {
        self.sizes[self.sizes.len() - 1]
    }

    /// The hidden layers' widths.
    pub fn hidden(&self) -> &[usize] {
        &self.sizes[1..self.sizes.len() - 1]
    }

    /// Number of layers (hidden layers + the output layer).
    pub fn n_layers(&self) -> usize {
        self.spans.len()
    }

    /// Total number of parameters.
    pub fn num_params(&self) -> usize {
        self.params.len()
    }

    /// The flat parameters.
    pub fn params(&self) -> &[f32] {
        &self.params
    }

    /// Layer `i`'s weight as a slice of length `in × out` (`[in, out]` row-major) and its bias.
    pub fn layer(&self, i: usize) -> Option<(&[f32], &[f32])> {
        let s = self.spans.get(i)?;
        Some((&self.params[s.w..s.b], &self.params[s.b..s.b + s.n_out]))
    }

    /// Replace the parameters (same length).
    pub fn set_params(&mut self, params: &[f32]) -> Result<()> {
        if params.len() != self.params.len() {
            return Err(DqnError::Shape {
                what: "network parameters".into(),
                expected: self.params.len(),
                got: params.len(),
            });
        }
        self.params.copy_from_slice(params);
        self.refresh()
    }

    /// Change the parameters in place with `f`, then rebuild the weight tensors.
    pub fn update_params(&mut self, f: impl FnOnce(&mut [f32])) -> Result<()> {
        f(&mut self.params);
        self.refresh()
    }

    /// Copy `other`'s parameters (a hard target-network update).
    pub fn copy_from(&mut self, other: &QNetwork) -> Result<()> {
        self.set_params(&other.params)
    }

    /// `self ← τ·other + (1 − τ)·self` (a soft target-network update).
    pub fn soft_update_from(&mut self, other: &QNetwork, tau: f32) -> Result<()> {
        if other.params.len() != self.params.len() {
            return Err(DqnError::Shape {
                what: "network parameters".into(),
                expected: self.params.len(),
                got: other.params.len(),
            });
        }
        for (t, o) in self.params.iter_mut().zip(&other.params) {
            *t = tau * o + (1.0 - tau) * *t;
        }
        self.refresh()
    }

    /// The network as named candle tensors: `layers.{i}.weight` (`[in, out]`, the transpose of
    /// PyTorch's `Linear.weight`) and `layers.{i}.bias` (`[out]`).
    pub fn tensors(&self) -> Result<Vec<(String, Tensor)>> {
        let mut out = Vec::with_capacity(2 * self.spans.len());
        for (i, (s, w)) in self.spans.iter().zip(&self.weights).enumerate() {
            out.push((format!("layers.{i}.weight"), w.clone()));
            let b = Tensor::from_slice(&self.params[s.b..s.b + s.n_out], s.n_out, &Device::Cpu)?;
            out.push((format!("layers.{i}.bias"), b));
        }
        Ok(out)
    }

    /// Q-values of `obs` (rows of `obs_dim`) into `out` (rows of `n_actions`).
    pub fn q_values(&self, obs: &[f32], out: &mut [f32]) -> Result<()> {
        let d = self.obs_dim();
        let a = self.n_actions();
        let batch = obs.len() / d;
        if obs.len() != batch * d {
            return Err(DqnError::Shape {
                what: "observations (a multiple of obs_dim)".into(),
                expected: (batch + 1) * d,
                got: obs.len(),
            });
        }
        if out.len() != batch * a {
            return Err(DqnError::Shape {
                what: "q-value output".into(),
                expected: batch * a,
                got: out.len(),
            });
        }
        if batch < SMALL_BATCH {
            let width = self.sizes.iter().copied().max().unwrap_or(1);
            let mut buf_a = vec![0.0f32; width];
            let mut buf_b = vec![0.0f32; width];
            for (x, q) in obs.chunks_exact(d).zip(out.chunks_exact_mut(a)) {
                self.forward_row_into(x, &mut buf_a, &mut buf_b, q);
            }
            Ok(())
        } else {
            let x = Tensor::from_slice(obs, (batch, d), &Device::Cpu)?;
            let q = self.forward(&x)?;
            with_slice(&q, |s| out.copy_from_slice(s))
        }
    }

    /// The greedy action of each row of `obs` into `actions` (ties go to the lowest index).
    pub fn greedy_actions(&self, obs: &[f32], actions: &mut [usize]) -> Result<()> {
        let a = self.n_actions();
        let mut q = vec![0.0f32; actions.len() * a];
        self.q_values(obs, &mut q)?;
        for (act, row) in actions.iter_mut().zip(q.chunks_exact(a)) {
            *act = argmax(row);
        }
        Ok(())
    }

    /// One observation through the network with plain loops into `q` (`n_actions` long);
    /// `buf_*` must be at least as long as the widest layer.
    pub(crate) fn forward_row_into(
        &self,
        x: &[f32],
        buf_a: &mut [f32],
        buf_b: &mut [f32],
        q: &mut [f32],
    ) {
        let (mut cur, mut nxt) = (buf_a, buf_b);
        cur[..x.len()].copy_from_slice(x);
        let last = self.spans.len() - 1;
        for (i, s) in self.spans.iter().enumerate() {
            let dst = &mut nxt[..s.n_out];
            dst.copy_from_slice(&self.params[s.b..s.b + s.n_out]);
            let w = &self.params[s.w..s.b];
            for (&xk, row) in cur[..s.n_in].iter().zip(w.chunks_exact(s.n_out)) {
                // ReLU outputs are often exactly 0: skipping them saves about half the work.
                if xk != 0.0 {
                    for (h, &wk) in dst.iter_mut().zip(row) {
                        *h += xk * wk;
                    }
                }
            }
            if i != last {
                for h in dst.iter_mut() {
                    *h = h.max(0.0);
                }
            }
            std::mem::swap(&mut cur, &mut nxt);
        }
        q.copy_from_slice(&cur[..q.len()]);
    }

    /// Q-values of a `[batch, obs_dim]` tensor, as a `[batch, n_actions]` tensor.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let mut h = x.clone();
        let last = self.spans.len() - 1;
        for (i, (s, w)) in self.spans.iter().zip(&self.weights).enumerate() {
            let z = h.matmul(w)?;
            z.inplace_op1(&BiasAct {
                bias: &self.params[s.b..s.b + s.n_out],
                relu: i != last,
            })?;
            h = z;
        }
        Ok(h)
    }

    /// The forward pass keeping what the backward pass needs: `[x, a₁, …, a_{L−1}, q]`.
    pub(crate) fn forward_train(&self, x: &Tensor) -> Result<Vec<Tensor>> {
        let mut acts = Vec::with_capacity(self.spans.len() + 1);
        acts.push(x.clone());
        let last = self.spans.len() - 1;
        for (i, (s, w)) in self.spans.iter().zip(&self.weights).enumerate() {
            let z = acts[i].matmul(w)?;
            z.inplace_op1(&BiasAct {
                bias: &self.params[s.b..s.b + s.n_out],
                relu: i != last,
            })?;
            acts.push(z);
        }
        Ok(acts)
    }

    /// Gradients of the loss with respect to every parameter into `grads` (flat, the layout of
    /// [`QNetwork::params`]), given the activations of [`QNetwork::forward_train`] and `delta`,
    /// the loss gradient with respect to the output `q` (`[batch, n_actions]`).
    ///
    /// Per layer: `dW = aᵀ·δ`, `db = Σ_rows δ`, `δ_prev = δ·Wᵀ ⊙ [a > 0]`; `dW` and `δ_prev`
    /// are independent, so they run side by side on the rayon pool.
    pub(crate) fn backward(&self, acts: &[Tensor], delta: Tensor, grads: &mut [f32]) -> Result<()> {
        if acts.len() != self.spans.len() + 1 || grads.len() != self.params.len() {
            return Err(DqnError::Shape {
                what: "backward inputs".into(),
                expected: self.params.len(),
                got: grads.len(),
            });
        }
        let mut delta = delta;
        for l in (0..self.spans.len()).rev() {
            let s = self.spans[l];
            let a_prev = &acts[l];
            let wt = &self.weights_t[l];
            let d = &delta;
            let (dw, d_prev) = rayon::join(
                // aᵀ as a strided view: gemm reads the transposed operand directly, which
                // measured 14 % less CPU per update than copying it contiguous first.
                || -> Result<Tensor> { Ok(a_prev.t()?.matmul(d)?) },
                || -> Result<Option<Tensor>> {
                    if l == 0 {
                        Ok(None)
                    } else {
                        let p = d.matmul(wt)?;
                        p.inplace_op2(a_prev, &ReluMask)?;
                        Ok(Some(p))
                    }
                },
            );
            with_slice(&dw?, |g| grads[s.w..s.b].copy_from_slice(g))?;
            with_slice(&delta, |dv| {
                let db = &mut grads[s.b..s.b + s.n_out];
                db.fill(0.0);
                for row in dv.chunks_exact(s.n_out) {
                    for (g, &v) in db.iter_mut().zip(row) {
                        *g += v;
                    }
                }
            })?;
            if let Some(p) = d_prev? {
                delta = p;
            }
        }
        Ok(())
    }
}

/// Which of gemm's matrix kernels this build runs on this CPU: `avx512` (the `avx512`
/// feature, on by default, on a CPU with AVX-512F), `avx2+fma`, or `scalar`.
pub fn gemm_kernels() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        if cfg!(feature = "avx512") && std::arch::is_x86_feature_detected!("avx512f") {
            return "avx512";
        }
        if std::arch::is_x86_feature_detected!("fma") {
            return "avx2+fma";
        }
    }
    "scalar"
}

/// Index of the largest value (the first of equals; NaN never wins).
pub fn argmax(row: &[f32]) -> usize {
    let mut best = 0;
    let mut best_v = f32::NEG_INFINITY;
    for (i, &v) in row.iter().enumerate() {
        if v > best_v {
            best = i;
            best_v = v;
        }
    }
    best
}

/// Run `f` on the contiguous `f32` data of a CPU tensor.
pub(crate) fn with_slice<R>(t: &Tensor, f: impl FnOnce(&[f32]) -> R) -> Result<R> {
    let (storage, layout) = t.storage_and_layout();
    let Storage::Cpu(cpu) = &*storage else {
        return Err(candle_core::Error::Msg("tsd-dqn computes on the cpu only".into()).into());
    };
    let data = cpu.as_slice::<f32>()?;
    let (start, end) = layout
        .contiguous_offsets()
        .ok_or_else(|| candle_core::Error::Msg("expected a contiguous tensor".into()))?;
    Ok(f(&data[start..end]))
}

/// The contiguous part of a CPU storage described by `layout`, mutable.
fn contiguous_mut<'a>(
    storage: &'a mut CpuStorage,
    layout: &Layout,
    op: &str,
) -> candle_core::Result<&'a mut [f32]> {
    let CpuStorage::F32(v) = storage else {
        candle_core::bail!("{op}: expected f32 storage")
    };
    let Some((start, end)) = layout.contiguous_offsets() else {
        candle_core::bail!("{op}: expected a contiguous tensor")
    };
    Ok(&mut v[start..end])
}

/// In place: overwrite a contiguous `[n_in, n_out]` (or, with `transpose`, `[n_out, n_in]`)
/// tensor with `src` (row-major `[n_in, n_out]`), transposing in 32 × 32 tiles.
struct Fill<'a> {
    src: &'a [f32],
    transpose: Option<(usize, usize)>,
}

impl InplaceOp1 for Fill<'_> {
    fn name(&self) -> &'static str {
        "tsd-fill"
    }

    fn cpu_fwd(&self, storage: &mut CpuStorage, layout: &Layout) -> candle_core::Result<()> {
        let dst = contiguous_mut(storage, layout, "fill")?;
        if dst.len() != self.src.len() {
            candle_core::bail!("fill: {} values for {} slots", self.src.len(), dst.len())
        }
        let Some((n_in, n_out)) = self.transpose else {
            dst.copy_from_slice(self.src);
            return Ok(());
        };
        const T: usize = 32;
        for i0 in (0..n_in).step_by(T) {
            for j0 in (0..n_out).step_by(T) {
                for i in i0..(i0 + T).min(n_in) {
                    for j in j0..(j0 + T).min(n_out) {
                        dst[j * n_in + i] = self.src[i * n_out + j];
                    }
                }
            }
        }
        Ok(())
    }
}

/// In place: add a bias to each row, then ReLU if asked.
struct BiasAct<'a> {
    bias: &'a [f32],
    relu: bool,
}

impl InplaceOp1 for BiasAct<'_> {
    fn name(&self) -> &'static str {
        "tsd-bias-act"
    }

    fn cpu_fwd(&self, storage: &mut CpuStorage, layout: &Layout) -> candle_core::Result<()> {
        let data = contiguous_mut(storage, layout, "bias-act")?;
        let n = self.bias.len();
        if n == 0 || data.len() % n != 0 {
            candle_core::bail!("bias-act: rows of {} do not match bias {n}", data.len())
        }
        for row in data.chunks_exact_mut(n) {
            if self.relu {
                for (x, &b) in row.iter_mut().zip(self.bias) {
                    *x = (*x + b).max(0.0);
                }
            } else {
                for (x, &b) in row.iter_mut().zip(self.bias) {
                    *x += b;
                }
            }
        }
        Ok(())
    }
}

/// In place: `δ ← δ ⊙ [a > 0]` (the ReLU derivative, from the post-ReLU activation `a`).
struct ReluMask;

impl InplaceOp2 for ReluMask {
    fn name(&self) -> &'static str {
        "tsd-relu-mask"
    }

    fn cpu_fwd(
        &self,
        s1: &mut CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> candle_core::Result<()> {
        let delta = contiguous_mut(s1, l1, "relu-mask")?;
        let a = s2.as_slice::<f32>()?;
        let Some((start, end)) = l2.contiguous_offsets() else {
            candle_core::bail!("relu-mask: expected a contiguous activation")
        };
        let a = &a[start..end];
        if a.len() != delta.len() {
            candle_core::bail!(
                "relu-mask: {} activations for {} deltas",
                a.len(),
                delta.len()
            )
        }
        // Branch-free, so that it vectorises.
        for (d, &x) in delta.iter_mut().zip(a) {
            *d = if x > 0.0 { *d } else { 0.0 };
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn a_widened_network_ignores_its_new_inputs() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let net = QNetwork::new(6, &[16, 16], 3, &mut rng).unwrap();
        let wide = net.widen_inputs(9).unwrap();
        assert_eq!(wide.sizes(), &[9, 16, 16, 3]);
        for _ in 0..20 {
            let obs: Vec<f32> = (0..6).map(|_| rng.random_range(-1.0..1.0)).collect();
            let mut extra = obs.clone();
            extra.extend((0..3).map(|_| rng.random_range(-2.0..2.0f32)));
            let (mut q, mut qw) = (vec![0.0; 3], vec![0.0; 3]);
            net.q_values(&obs, &mut q).unwrap();
            wide.q_values(&extra, &mut qw).unwrap();
            assert_eq!(q, qw);
        }
        assert!(net.widen_inputs(5).is_err());
        assert_eq!(net.widen_inputs(6).unwrap().params(), net.params());
    }

    #[test]
    fn small_batch_loop_and_candle_path_agree() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let net = QNetwork::new(6, &[16, 16], 3, &mut rng).unwrap();
        let n = SMALL_BATCH + 4;
        let obs: Vec<f32> = (0..n * 6).map(|_| rng.random_range(-1.0..1.0)).collect();
        let mut q_big = vec![0.0; n * 3];
        net.q_values(&obs, &mut q_big).unwrap();
        for i in 0..n {
            let mut q = vec![0.0; 3];
            net.q_values(&obs[i * 6..(i + 1) * 6], &mut q).unwrap();
            for j in 0..3 {
                assert!(
                    (q[j] - q_big[i * 3 + j]).abs() < 1e-5,
                    "row {i} action {j}: loop {} vs candle {}",
                    q[j],
                    q_big[i * 3 + j]
                );
            }
        }
    }

    /// Q and the backward pass at the paper's shape (batch 512, 32 → 4 × 256 → 5), against a
    /// plain f64 reference. CI runs it with the default features (gemm's AVX-512 kernels on a
    /// machine that has them) and with `--no-default-features` (the AVX2/FMA kernels), so the
    /// two paths are each held to the same reference.
    #[test]
    fn paper_shape_forward_and_backward_match_an_f64_reference() {
        eprintln!("gemm kernels: {}", gemm_kernels());
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let (b, d, na) = (512, 32, 5);
        let net = QNetwork::new(d, &[256; 4], na, &mut rng).unwrap();
        let x: Vec<f32> = (0..b * d).map(|_| rng.random_range(0.0..1.0)).collect();
        let delta: Vec<f32> = (0..b * na).map(|_| rng.random_range(-1.0..1.0)).collect();
        // Reference forward, keeping every activation (post-ReLU), in f64.
        let mut acts: Vec<Vec<f64>> = vec![x.iter().map(|&v| f64::from(v)).collect()];
        let last = net.spans.len() - 1;
        for (l, s) in net.spans.iter().enumerate() {
            let (w, bias) = (&net.params[s.w..s.b], &net.params[s.b..s.b + s.n_out]);
            let prev = &acts[l];
            let mut out = vec![0.0f64; b * s.n_out];
            for r in 0..b {
                for j in 0..s.n_out {
                    let mut z = f64::from(bias[j]);
                    for k in 0..s.n_in {
                        z += prev[r * s.n_in + k] * f64::from(w[k * s.n_out + j]);
                    }
                    out[r * s.n_out + j] = if l == last { z } else { z.max(0.0) };
                }
            }
            acts.push(out);
        }
        let xt = Tensor::from_slice(&x, (b, d), &Device::Cpu).unwrap();
        let q = with_slice(&net.forward(&xt).unwrap(), <[f32]>::to_vec).unwrap();
        let q_ref = &acts[acts.len() - 1];
        let scale = q_ref.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for (i, (&a, &r)) in q.iter().zip(q_ref).enumerate() {
            assert!(
                (f64::from(a) - r).abs() <= 1e-5 * scale.max(1.0),
                "Q[{i}]: {a} vs reference {r}"
            );
        }
        // Reference backward of Σ δ ⊙ q.
        let mut grads_ref = vec![0.0f64; net.params.len()];
        let mut dl: Vec<f64> = delta.iter().map(|&v| f64::from(v)).collect();
        for l in (0..net.spans.len()).rev() {
            let s = net.spans[l];
            let a_prev = &acts[l];
            for k in 0..s.n_in {
                for j in 0..s.n_out {
                    grads_ref[s.w + k * s.n_out + j] = (0..b)
                        .map(|r| a_prev[r * s.n_in + k] * dl[r * s.n_out + j])
                        .sum();
                }
            }
            for j in 0..s.n_out {
                grads_ref[s.b + j] = (0..b).map(|r| dl[r * s.n_out + j]).sum();
            }
            if l > 0 {
                let w = &net.params[s.w..s.b];
                let mut prev = vec![0.0f64; b * s.n_in];
                for r in 0..b {
                    for k in 0..s.n_in {
                        if a_prev[r * s.n_in + k] > 0.0 {
                            prev[r * s.n_in + k] = (0..s.n_out)
                                .map(|j| dl[r * s.n_out + j] * f64::from(w[k * s.n_out + j]))
                                .sum();
                        }
                    }
                }
                dl = prev;
            }
        }
        let train_acts = net.forward_train(&xt).unwrap();
        let dt = Tensor::from_vec(delta, (b, na), &Device::Cpu).unwrap();
        let mut grads = vec![0.0f32; net.params.len()];
        net.backward(&train_acts, dt, &mut grads).unwrap();
        let gscale = grads_ref.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let worst = grads
            .iter()
            .zip(&grads_ref)
            .map(|(&g, &r)| (f64::from(g) - r).abs())
            .fold(0.0f64, f64::max);
        assert!(
            worst <= 1e-5 * gscale,
            "gradients differ from the reference by {worst} (scale {gscale}; kernels {})",
            gemm_kernels()
        );
    }

    #[test]
    fn wrong_parameter_count_is_refused() {
        let err = QNetwork::from_params(&[2, 3, 1], vec![0.0; 5]).unwrap_err();
        assert!(
            matches!(
                err,
                DqnError::Shape {
                    expected: 13,
                    got: 5,
                    ..
                }
            ),
            "{err}"
        );
    }

    #[test]
    fn argmax_takes_first_of_equal_values() {
        assert_eq!(argmax(&[1.0, 3.0, 3.0, 2.0]), 1);
        assert_eq!(argmax(&[f32::NAN, 0.5]), 1, "nan must not win");
    }
}
