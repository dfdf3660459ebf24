//! Benchmark of the ROS occupancy-grid import: writes a synthetic 2000 × 2000 PGM (a 5 × 5 grid
//! of rooms with doors, pillars, ragged walls, speckle noise and unknown space outside) into a
//! temporary folder and times `load_ros_map` on it.
//!
//! ```text
//! cargo run --release -p tsd-decomp --example import_speed [-- SIDE_PX [REPEATS]]
//! ```

// A benchmark reports on stdout.
#![allow(clippy::print_stdout)]

use std::time::Instant;

use tsd_decomp::load_ros_map;
use tsd_decomp::rosmap::{OccupancyGrid, RosImportConfig};

/// A small deterministic generator (xorshift64*), so that the example needs no dependency.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// The synthetic image, row 0 at the top: 254 free, 0 occupied, 205 unknown.
fn synthetic(side: usize, seed: u64) -> Vec<u8> {
    const FREE: u8 = 254;
    const OCC: u8 = 0;
    const UNKNOWN: u8 = 205;
    let mut rng = Rng(seed | 1);
    let mut px = vec![UNKNOWN; side * side];
    let margin = side / 40;
    let (lo, hi) = (margin, side - margin);
    let wall = 4;
    let rooms = 5;
    let room = (hi - lo) / rooms;
    // Free interior, then the outer walls and the room walls with doors.
    for r in lo..hi {
        for c in lo..hi {
            px[r * side + c] = FREE;
        }
    }
    let set_rect = |px: &mut Vec<u8>, r0: usize, r1: usize, c0: usize, c1: usize, v: u8| {
        for r in r0..r1.min(side) {
            for c in c0..c1.min(side) {
                px[r * side + c] = v;
            }
        }
    };
    set_rect(&mut px, lo, lo + wall, lo, hi, OCC);
    set_rect(&mut px, hi - wall, hi, lo, hi, OCC);
    set_rect(&mut px, lo, hi, lo, lo + wall, OCC);
    set_rect(&mut px, lo, hi, hi - wall, hi, OCC);
    let door = room / 4;
    for k in 1..rooms {
        let x = lo + k * room;
        set_rect(&mut px, lo, hi, x, x + wall, OCC);
        for j in 0..rooms {
            let d0 = lo + j * room + room / 2 - door / 2;
            set_rect(&mut px, d0, d0 + door, x, x + wall, FREE);
        }
        let y = lo + k * room;
        set_rect(&mut px, y, y + wall, lo, hi, OCC);
        for j in 0..rooms {
            let d0 = lo + j * room + room / 3 - door / 2;
            set_rect(&mut px, y, y + wall, d0, d0 + door, FREE);
        }
    }
    // Round pillars, four per room, with an unobserved (unknown) core.
    let radius = room / 16;
    for i in 0..rooms {
        for j in 0..rooms {
            for (fi, fj) in [(1, 1), (1, 3), (3, 1), (3, 3)] {
                let cr = (lo + i * room + fi * room / 4) as isize;
                let cc = (lo + j * room + fj * room / 4) as isize;
                let rad = radius as isize;
                for dr in -rad..=rad {
                    for dc in -rad..=rad {
                        let d2 = dr * dr + dc * dc;
                        if d2 <= rad * rad {
                            let v = if d2 < (rad - 3) * (rad - 3) {
                                UNKNOWN
                            } else {
                                OCC
                            };
                            px[(cr + dr) as usize * side + (cc + dc) as usize] = v;
                        }
                    }
                }
            }
        }
    }
    // Ragged walls: flip free pixels next to an obstacle into obstacle, and back.
    let n_ragged = side * side / 50;
    for _ in 0..n_ragged {
        let (r, c) = (1 + rng.below(side - 2), 1 + rng.below(side - 2));
        let i = r * side + c;
        if px[i] == FREE
            && [i - 1, i + 1, i - side, i + side]
                .iter()
                .any(|&j| px[j] == OCC)
        {
            px[i] = OCC;
        } else if px[i] == OCC
            && [i - 1, i + 1, i - side, i + side]
                .iter()
                .any(|&j| px[j] == FREE)
        {
            px[i] = FREE;
        }
    }
    // Speckle: single occupied pixels and small unknown blobs in the free space.
    let n_specks = side * side / 2000;
    for _ in 0..n_specks {
        let (r, c) = (1 + rng.below(side - 3), 1 + rng.below(side - 3));
        if px[r * side + c] != FREE {
            continue;
        }
        px[r * side + c] = OCC;
        if rng.below(4) == 0 {
            px[r * side + c + 1] = UNKNOWN;
            px[(r + 1) * side + c] = UNKNOWN;
        }
    }
    px
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let side: usize = args.next().map(|a| a.parse()).transpose()?.unwrap_or(2000);
    let repeats: usize = args.next().map(|a| a.parse()).transpose()?.unwrap_or(5);
    let dir = tempfile::tempdir()?;
    let px = synthetic(side, 7);
    let mut pgm = format!("P5\n# synthetic rooms\n{side} {side}\n255\n").into_bytes();
    pgm.extend_from_slice(&px);
    std::fs::write(dir.path().join("synthetic.pgm"), pgm)?;
    let yaml = dir.path().join("synthetic.yaml");
    std::fs::write(
        &yaml,
        "image: synthetic.pgm\nresolution: 0.05\norigin: [-50.0, -50.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
    )?;
    let cfg = RosImportConfig::default();

    // One run split into stages, for the record.
    let t = Instant::now();
    let grid = OccupancyGrid::load(&yaml)?;
    let t_load = t.elapsed();
    let t = Instant::now();
    let region = grid.free_region(&cfg, None)?;
    let t_region = t.elapsed();
    let t = Instant::now();
    let map = grid.region_to_map(&region, &cfg)?;
    let t_map = t.elapsed();
    let points: usize = map.boundary.points().len()
        + map
            .obstacles
            .iter()
            .map(|o| o.points().len())
            .sum::<usize>();
    println!(
        "{side} x {side} grid: {} free cells, {} specks filled, {} pinch cells removed",
        region.cell_count(),
        region.filled_specks(),
        region.removed_cells()
    );
    println!(
        "map: {} boundary points, {} obstacles, {points} points in all, free area {:.1} m² (pixels {:.1} m²)",
        map.boundary.points().len(),
        map.obstacles.len(),
        map.free_area(),
        region.area_m2()
    );
    println!(
        "stages: read + classify {:.1} ms, region {:.1} ms, contours + simplify + validate {:.1} ms",
        t_load.as_secs_f64() * 1e3,
        t_region.as_secs_f64() * 1e3,
        t_map.as_secs_f64() * 1e3
    );

    let mut times = Vec::with_capacity(repeats);
    for _ in 0..repeats {
        let t = Instant::now();
        let m = load_ros_map(&yaml, &cfg, None)?;
        times.push(t.elapsed().as_secs_f64());
        assert_eq!(
            m.obstacles.len(),
            map.obstacles.len(),
            "deterministic import"
        );
    }
    times.sort_by(f64::total_cmp);
    println!(
        "load_ros_map: median {:.1} ms, min {:.1} ms, max {:.1} ms over {repeats} runs",
        times[times.len() / 2] * 1e3,
        times[0] * 1e3,
        times[times.len() - 1] * 1e3
    );
    Ok(())
}
