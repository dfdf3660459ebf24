//! Compares the coarse-to-fine midpoint chain with the single-grid one on maps small enough
//! for both (their default tasks): length and time.
//!
//! ```text
//! cargo run --release -p tsd-decomp --example compare_coarse -- MAP.toml ...
//! ```

// An example's job is to print its measurements.
#![allow(clippy::print_stdout)]
use std::time::Instant;
use tsd_decomp::{coarse, midpoint_chain, ClearanceField, DecompConfig, Map, WallIndex};
fn main() -> Result<(), Box<dyn std::error::Error>> {
    for p in std::env::args().skip(1) {
        let map = Map::load(&p)?;
        let t = map.task.ok_or("the map has no default task")?;
        let mc = DecompConfig::new(12.0, 4.0).midpoint_config();
        let walls = WallIndex::new(&map);
        let t0 = Instant::now();
        let f = ClearanceField::new(&map, 0.05)?;
        let fine = midpoint_chain(&map, &f, &walls, t.box_start, t.goal, &mc)?;
        let tf = t0.elapsed();
        drop(f);
        let t0 = Instant::now();
        let cm = coarse::coarse_cell_m(&map).ok_or("too large")?;
        let cf = coarse::coarse_field(&map, 0.2f32.max(cm));
        let c = coarse::coarse_chain(&map, &cf, &walls, 0.05, t.box_start, t.goal, &mc)?;
        let tc = t0.elapsed();
        let minc = c.clearance_m.iter().copied().fold(f32::INFINITY, f32::min);
        println!("{p}: fine {:.2} m in {tf:?}; coarse-to-fine (coarse cell {}) {:.2} m in {tc:?} (+{:.2}%), least clearance {minc:.3}", fine.length_m, 0.2f32.max(cm), c.length_m, 100.0 * (c.length_m / fine.length_m - 1.0));
    }
    Ok(())
}
