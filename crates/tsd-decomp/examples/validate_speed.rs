//! Benchmark of polygon validation (the self-intersection sweep): times `Polygon::validate` on
//! a random star outline of N points (a traced SLAM outline's size) and on a comb of N/4
//! teeth (the sweep's worst case: every tooth cut at once), and `Map::validate` with 1,000
//! square obstacles inside the star.
//!
//! ```text
//! cargo run --release -p tsd-decomp --example validate_speed [-- N [REPEATS]]
//! ```

// A benchmark reports on stdout.
#![allow(clippy::print_stdout)]

use std::time::Instant;

use tsd_decomp::{Map, Polygon, Vec2};

/// A small deterministic generator (xorshift64*), so that the example needs no dependency.
struct Rng(u64);

impl Rng {
    fn unit(&mut self) -> f32 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 40) as f32 / (1u64 << 24) as f32
    }
}

fn star(n: usize, r: f32) -> Vec<Vec2> {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    (0..n)
        .map(|i| {
            let a = std::f32::consts::TAU * (i as f32 + 0.1 + 0.8 * rng.unit()) / n as f32;
            Vec2::new(a.cos(), a.sin()) * r * (0.9 + 0.1 * rng.unit())
        })
        .collect()
}

/// Horizontal teeth: a left-to-right sweep cuts all of them at once.
fn comb(teeth: usize) -> Vec<Vec2> {
    let mut pts = vec![Vec2::new(0.0, 0.0)];
    for i in 0..teeth {
        let x = i as f32 * 0.1;
        pts.push(Vec2::new(x + 0.02, 0.0));
        pts.push(Vec2::new(x + 0.02, 10.0));
        pts.push(Vec2::new(x + 0.08, 10.0));
        pts.push(Vec2::new(x + 0.08, 0.0));
    }
    pts.push(Vec2::new(teeth as f32 * 0.1, 0.0));
    pts.push(Vec2::new(teeth as f32 * 0.1, -1.0));
    pts.push(Vec2::new(0.0, -1.0));
    pts.into_iter().map(|p| Vec2::new(p.y, p.x)).collect()
}

fn time(label: &str, reps: usize, mut f: impl FnMut()) {
    let mut best = f64::INFINITY;
    for _ in 0..reps {
        let t = Instant::now();
        f();
        best = best.min(t.elapsed().as_secs_f64());
    }
    println!("{label}: {:.1} ms (best of {reps})", best * 1e3);
}

fn main() {
    let mut args = std::env::args().skip(1);
    let n: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(200_000);
    let reps: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(3);
    let r = 1000.0;
    let outline = Polygon::new(star(n, r));
    time(&format!("star outline, {n} points"), reps, || {
        outline
            .validate("<star>", "boundary")
            .expect("a star is simple");
    });
    let teeth = Polygon::new(comb(n / 4));
    time(
        &format!("comb, {} teeth ({} points)", n / 4, teeth.points().len()),
        reps,
        || {
            teeth
                .validate("<comb>", "boundary")
                .expect("a comb is simple");
        },
    );
    let mut map = Map::square(1.0);
    map.boundary = outline.clone();
    for gx in 0..32 {
        for gy in 0..32 {
            let c = Vec2::new(gx as f32 * 30.0 - 480.0, gy as f32 * 30.0 - 480.0);
            map.obstacles.push(Polygon::rect(c, c + Vec2::splat(10.0)));
            map.obstacle_names.push(String::new());
        }
    }
    time(
        &format!("map: {n}-point boundary, {} obstacles", map.obstacles.len()),
        reps,
        || map.validate().expect("the map is valid"),
    );
}
