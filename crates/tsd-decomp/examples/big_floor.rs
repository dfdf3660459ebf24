//! Writes a synthetic building floor (a grid of 10 m rooms with doors, halls every fifth room)
//! as a map file, for timing the planner on large floors.
//!
//! ```text
//! cargo run --release -p tsd-decomp --example big_floor -- ROOMS OUT.toml
//! ```
//!
//! `ROOMS` rooms a side: 50 gives a 500 m × 500 m floor. The map's default task runs from the
//! lower-left room to the upper-right one.

// An example's job is to print what it did.
#![allow(clippy::print_stdout)]

#[path = "../tests/support/floor.rs"]
mod floor;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let rooms: usize = args.next().ok_or("ROOMS needed")?.parse()?;
    let out = args.next().ok_or("OUT.toml needed")?;
    let map = floor::synthetic_floor(rooms, &[1.0, 0.8, 1.2, 0.9], 1);
    map.validate()?;
    std::fs::write(&out, map.to_toml_string())?;
    let t = map.task.ok_or("no task")?;
    println!(
        "{out}: {} m floor, {} walls, task ({}, {}) -> ({}, {})",
        rooms as f32 * floor::ROOM_M,
        map.obstacles.len(),
        t.box_start.x,
        t.box_start.y,
        t.goal.x,
        t.goal.y
    );
    Ok(())
}
