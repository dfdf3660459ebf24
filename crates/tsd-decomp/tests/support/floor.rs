//! A synthetic building floor of any size: a grid of 10 m rooms with 0.2 m walls, a door in
//! every wall, halls (a column and a row of rooms without inner walls every fifth room) and
//! junction gaps of 0.2 m (too narrow for the box) where walls meet.

use tsd_decomp::{Map, Polygon, Task, Vec2};

/// The room pitch, m.
pub const ROOM_M: f32 = 10.0;

/// A square floor of `rooms × rooms` rooms (`ROOM_M` each); door widths cycle through
/// `doors_m` (deterministically, by a small LCG seeded with `seed`). The task runs from the
/// centre of the lower-left room to the centre of the upper-right one.
pub fn synthetic_floor(rooms: usize, doors_m: &[f32], seed: u64) -> Map {
    let side = rooms as f32 * ROOM_M;
    let mut m = Map::square(side);
    m.name = format!("floor_{}m", side as u32);
    m.description = format!("synthetic floor of {rooms} x {rooms} rooms");
    let mut state = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut next = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 33) as f32) / (1u64 << 31) as f32
    };
    let (t, gap) = (0.1f32, 0.3f32);
    let hall = |k: usize| k % 5 == 2;
    let mut walls: Vec<Polygon> = Vec::new();
    // A wall from `a` to `b` along one axis (at fixed `at` on the other), with a door.
    let mut wall =
        |horizontal: bool, at: f32, a: f32, b: f32, door: f32, walls: &mut Vec<Polygon>| {
            let u = next();
            let d0 = a + 0.8 + u * (b - a - 1.6 - door);
            let pieces = [(a, d0), (d0 + door, b)];
            for (p, q) in pieces {
                if q - p < 0.05 {
                    continue;
                }
                walls.push(if horizontal {
                    Polygon::rect(Vec2::new(p, at - t), Vec2::new(q, at + t))
                } else {
                    Polygon::rect(Vec2::new(at - t, p), Vec2::new(at + t, q))
                });
            }
        };
    let mut k = 0usize;
    for j in 1..rooms {
        for i in 0..rooms {
            // The horizontal wall between rooms (i, j-1) and (i, j), except inside a hall column.
            if hall(i) {
                continue;
            }
            let door = doors_m[k % doors_m.len()];
            k += 1;
            let (a, b) = (i as f32 * ROOM_M + gap, (i + 1) as f32 * ROOM_M - gap);
            wall(true, j as f32 * ROOM_M, a, b, door, &mut walls);
        }
    }
    for i in 1..rooms {
        for j in 0..rooms {
            if hall(j) {
                continue;
            }
            let door = doors_m[k % doors_m.len()];
            k += 1;
            let (a, b) = (j as f32 * ROOM_M + gap, (j + 1) as f32 * ROOM_M - gap);
            wall(false, i as f32 * ROOM_M, a, b, door, &mut walls);
        }
    }
    m.obstacle_names = (0..walls.len()).map(|i| format!("wall{i}")).collect();
    m.obstacles = walls;
    let c = 0.5 * ROOM_M;
    m.task = Some(Task {
        box_start: Vec2::new(c + 0.3, c + 0.2),
        goal: Vec2::new(side - c - 0.3, side - c - 0.2),
    });
    m
}
