//! Temporary probe of matmul shapes.
#![allow(clippy::print_stdout, missing_docs)]
use candle_core::{Device, Tensor};
use std::time::Instant;
fn time<F: FnMut()>(name: &str, mut f: F) {
    for _ in 0..5 {
        f();
    }
    let mut v = Vec::new();
    for _ in 0..60 {
        let t = Instant::now();
        f();
        v.push(t.elapsed().as_secs_f64() * 1e6);
    }
    v.sort_by(f64::total_cmp);
    println!(
        "{name:40} median {:8.1} us  min {:8.1}",
        v[v.len() / 2],
        v[0]
    );
}
fn main() -> candle_core::Result<()> {
    let d = Device::Cpu;
    let r = |s: (usize, usize)| Tensor::randn(0f32, 1., s, &d).unwrap();
    let a = r((512, 256));
    let w = r((256, 256));
    let dl = r((512, 256));
    let x = r((512, 32));
    let d5 = r((512, 5));
    let w5 = r((256, 5));
    time("a@W", || {
        a.matmul(&w).unwrap();
    });
    time("a.t()@d  dW 256x256", || {
        a.t().unwrap().matmul(&dl).unwrap();
    });
    time("d@W.t()  dprev", || {
        dl.matmul(&w.t().unwrap()).unwrap();
    });
    time("join(dW, dprev)", || {
        rayon::join(
            || a.t().unwrap().matmul(&dl).unwrap(),
            || dl.matmul(&w.t().unwrap()).unwrap(),
        );
    });
    time("x.t()@d  dW1 32x256", || {
        x.t().unwrap().matmul(&dl).unwrap();
    });
    time("a.t()@d5 dW5 256x5", || {
        a.t().unwrap().matmul(&d5).unwrap();
    });
    time("d5@W5.t() dprev5", || {
        d5.matmul(&w5.t().unwrap()).unwrap();
    });
    time("a@W5 fwd out", || {
        a.matmul(&w5).unwrap();
    });
    let at = a.t().unwrap().contiguous().unwrap();
    time("contig a.t() then @d", || {
        a.t().unwrap().contiguous().unwrap().matmul(&dl).unwrap();
    });
    let _ = at;
    let wt = w.t().unwrap().contiguous().unwrap();
    time("d@Wt(contig)", || {
        dl.matmul(&wt).unwrap();
    });
    Ok(())
}
