//! Writes a synthetic building floor as a ROS map_server map (YAML + PGM) for `tsd import-map`
//! and `tsd bench`: a square floor of `SIDE_M` metres at 0.05 m per cell, a grid of rooms
//! (`ROOM_M` metres, 0.2 m walls) separated by 2 m corridors every `BLOCK` rooms, one 0.9 m door
//! from each room into the next room or a corridor, a pillar per room, and speckle noise.
//!
//! ```text
//! cargo run --release -p tsd-decomp --example synthetic_floor -- OUT_DIR [SIDE_M [ROOM_M [BLOCK]]]
//! tsd import-map OUT_DIR/floor.yaml --out floor.toml
//! ```
//! The defaults (500 m, 10 m rooms, corridors every 4 rooms) give a 10,000 × 10,000 grid with
//! 2,116 rooms (46 × 46) and 11 corridors each way.

// A generator reports on stdout.
#![allow(clippy::print_stdout)]

use std::path::PathBuf;

/// A small deterministic generator (xorshift64*), so that the example needs no dependency.
struct Rng(u64);

impl Rng {
    fn below(&mut self, n: usize) -> usize {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) % n as u64) as usize
    }
}

const RES_M: f64 = 0.05;
const FREE: u8 = 254;
const OCC: u8 = 0;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let out = PathBuf::from(
        args.next()
            .ok_or("usage: synthetic_floor OUT_DIR [SIDE_M [ROOM_M [BLOCK]]]")?,
    );
    let side_m: f64 = args.next().map(|a| a.parse()).transpose()?.unwrap_or(500.0);
    let room_m: f64 = args.next().map(|a| a.parse()).transpose()?.unwrap_or(10.0);
    let block: usize = args.next().map(|a| a.parse()).transpose()?.unwrap_or(4);
    let px = |m: f64| (m / RES_M).round() as usize;
    let side = px(side_m);
    let (wall, corridor, door, room) = (px(0.2), px(2.0), px(0.9), px(room_m));
    // Image rows top first; 'fill' clamps to the image.
    let mut img = vec![OCC; side * side];
    let fill = |img: &mut Vec<u8>, r0: usize, r1: usize, c0: usize, c1: usize, v: u8| {
        for r in r0.min(side)..r1.min(side) {
            img[r * side + c0.min(side)..r * side + c1.min(side)].fill(v);
        }
    };
    // Lay out cells along one axis: rooms of `room` px with `wall` between, a corridor after
    // every `block` rooms. Returns the (start, end) of each room and of each corridor.
    let layout = || {
        let (mut rooms, mut corridors) = (Vec::new(), Vec::new());
        let mut x = wall;
        let mut k = 0;
        while x + room + wall <= side {
            rooms.push((x, x + room));
            x += room + wall;
            k += 1;
            if k % block == 0 && x + corridor + wall <= side {
                corridors.push((x, x + corridor));
                x += corridor + wall;
            }
        }
        (rooms, corridors)
    };
    let (rooms, corridors) = layout();
    let mut rng = Rng(0x5eed_f100_0001);
    let last = rooms.last().map_or(side, |r| r.1);
    for &(r0, r1) in &corridors {
        fill(&mut img, r0, r1, wall, last, FREE);
        fill(&mut img, wall, last, r0, r1, FREE);
    }
    for (i, &(r0, r1)) in rooms.iter().enumerate() {
        for (j, &(c0, c1)) in rooms.iter().enumerate() {
            fill(&mut img, r0, r1, c0, c1, FREE);
            // A door on the right (into the next room or a corridor) and one below.
            let dr = r0 + (room - door) / 2 + rng.below(room / 4).min(room / 2 - door);
            if j + 1 < rooms.len() || c1 + wall < side {
                fill(&mut img, dr, dr + door, c1, c1 + wall, FREE);
            }
            let dc = c0 + (room - door) / 3 + rng.below(room / 4);
            if i + 1 < rooms.len() {
                fill(&mut img, r1, r1 + wall, dc, (dc + door).min(c1), FREE);
            }
            // A pillar.
            let (pr, pc) = (
                r0 + room / 4 + rng.below(room / 2),
                c0 + room / 4 + rng.below(room / 2),
            );
            fill(&mut img, pr, pr + px(0.4), pc, pc + px(0.4), OCC);
        }
    }
    // Speckle noise: lone occupied pixels in free space.
    for _ in 0..side * side / 5000 {
        let i = rng.below(side * side);
        if img[i] == FREE {
            img[i] = OCC;
        }
    }
    std::fs::create_dir_all(&out)?;
    let mut pgm = format!("P5\n{side} {side}\n255\n").into_bytes();
    pgm.extend_from_slice(&img);
    std::fs::write(out.join("floor.pgm"), pgm)?;
    std::fs::write(
        out.join("floor.yaml"),
        "image: floor.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
    )?;
    println!(
        "{}: {side} x {side} cells, {} rooms, {} corridors each way",
        out.join("floor.yaml").display(),
        rooms.len() * rooms.len(),
        corridors.len()
    );
    Ok(())
}
