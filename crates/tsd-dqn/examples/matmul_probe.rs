//! Probe: time candle's CPU matmul on the Q-network's shapes.
#![allow(clippy::print_stdout, missing_docs)]
use candle_core::{Device, Tensor};
use std::time::Instant;

fn time<F: FnMut()>(name: &str, iters: usize, mut f: F) {
    for _ in 0..5 { f(); }
    let mut v = Vec::new();
    for _ in 0..iters { let t = Instant::now(); f(); v.push(t.elapsed().as_secs_f64() * 1e6); }
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    println!("{name:40} median {:8.1} us", v[v.len() / 2]);
}

fn main() -> candle_core::Result<()> {
    println!("threads {}", candle_core::utils::get_num_threads());
    let d = Device::Cpu;
    let x = Tensor::randn(0f32, 1., (512, 256), &d)?;
    let x2 = Tensor::randn(0f32, 1., (1024, 256), &d)?;
    let w = Tensor::randn(0f32, 1., (256, 256), &d)?;
    let x32 = Tensor::randn(0f32, 1., (512, 32), &d)?;
    let w1 = Tensor::randn(0f32, 1., (32, 256), &d)?;
    time("x[512,256] @ W[256,256]", 50, || { let _ = x.matmul(&w).unwrap(); });
    time("x[1024,256] @ W[256,256]", 50, || { let _ = x2.matmul(&w).unwrap(); });
    time("x @ W.t()", 50, || { let _ = x.matmul(&w.t().unwrap()).unwrap(); });
    time("x.t() @ d  (dW)", 50, || { let _ = x.t().unwrap().matmul(&x).unwrap(); });
    time("x[512,32] @ W1[32,256]", 50, || { let _ = x32.matmul(&w1).unwrap(); });
    time("x32.t() @ d[512,256]", 50, || { let _ = x32.t().unwrap().matmul(&x).unwrap(); });
    time("2x seq x@W", 50, || { let _ = x.matmul(&w).unwrap(); let _ = x.matmul(&w).unwrap(); });
    time("2x join x@W", 50, || { rayon::join(|| x.matmul(&w).unwrap(), || x.matmul(&w).unwrap()); });
    time("relu(x)", 50, || { let _ = x.relu().unwrap(); });
    Ok(())
}
