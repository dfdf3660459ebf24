//! Writes a synthetic building floor (a grid of 10 m rooms with doors, halls every fifth room)
//! as a map file, for timing the planner on large floors.
//!
//! ```text
//! cargo run --release -p tsd-decomp --example big_floor -- ROOMS OUT.toml [OUT.yaml]
//! ```
//!
//! `ROOMS` rooms a side: 50 gives a 500 m × 500 m floor. The map's default task runs from the
//! lower-left room to the upper-right one. With `OUT.yaml`, the floor is also written as a ROS
//! map_server occupancy grid at 0.05 m (`OUT.pgm` beside it, a 4-pixel wall frame around the
//! floor), for `tsd import-map`.

// An example's job is to print what it did.
#![allow(clippy::print_stdout)]

#[path = "../tests/support/floor.rs"]
mod floor;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let rooms: usize = args.next().ok_or("ROOMS needed")?.parse()?;
    let out = args.next().ok_or("OUT.toml needed")?;
    // TSD_FLOOR_DOORS=0.45 (comma-separated widths, m) overrides the door widths.
    let doors: Vec<f32> = match std::env::var("TSD_FLOOR_DOORS") {
        Ok(v) => v
            .split(',')
            .map(|d| d.trim().parse())
            .collect::<Result<_, _>>()?,
        Err(_) => vec![1.0, 0.8, 1.2, 0.9],
    };
    let map = floor::synthetic_floor(rooms, &doors, 1);
    map.validate()?;
    std::fs::write(&out, map.to_toml_string())?;
    let t = map.task.ok_or("no task")?;
    if let Some(yaml) = args.next() {
        write_ros_grid(&map, &yaml)?;
    }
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

/// The map as a ROS occupancy grid at 0.05 m: a pixel is a wall (0) when its centre is inside an
/// obstacle, else free (254); four pixels of wall frame the floor.
fn write_ros_grid(map: &tsd_decomp::Map, yaml: &str) -> Result<(), Box<dyn std::error::Error>> {
    let res = 0.05f32;
    let frame = 4usize;
    let (min, max) = map.bounds();
    let w = ((max.x - min.x) / res).round() as usize + 2 * frame;
    let h = ((max.y - min.y) / res).round() as usize + 2 * frame;
    let mut img = vec![254u8; w * h];
    for y in 0..h {
        for x in 0..w {
            if x < frame || y < frame || x >= w - frame || y >= h - frame {
                img[y * w + x] = 0;
            }
        }
    }
    let ox = min.x - frame as f32 * res;
    let oy = min.y - frame as f32 * res;
    for o in &map.obstacles {
        let (lo, hi) = o.bounds();
        // Pixel columns whose centre x is in [lo.x, hi.x); rows likewise (row 0 is the top).
        let x0 = ((lo.x - ox) / res - 0.5).ceil().max(0.0) as usize;
        let x1 = (((hi.x - ox) / res - 0.5).ceil().max(0.0) as usize).min(w);
        let y0 = ((lo.y - oy) / res - 0.5).ceil().max(0.0) as usize;
        let y1 = (((hi.y - oy) / res - 0.5).ceil().max(0.0) as usize).min(h);
        for py in y0..y1 {
            let row = h - 1 - py;
            img[row * w + x0..row * w + x1].fill(0);
        }
    }
    let pgm = std::path::Path::new(yaml).with_extension("pgm");
    let mut bytes = format!("P5\n{w} {h}\n255\n").into_bytes();
    bytes.extend_from_slice(&img);
    std::fs::write(&pgm, bytes)?;
    let t = map.task.ok_or("no task")?;
    let name = pgm
        .file_name()
        .and_then(|n| n.to_str())
        .ok_or("a UTF-8 file name")?;
    std::fs::write(
        yaml,
        format!(
            "image: {name}\nresolution: {res}\norigin: [{ox}, {oy}, 0.0]\nnegate: 0\n\
             occupied_thresh: 0.65\nfree_thresh: 0.196\ntsd:\n  name: {}\n  task:\n    \
             box_start: [{}, {}]\n    goal: [{}, {}]\n",
            map.name, t.box_start.x, t.box_start.y, t.goal.x, t.goal.y
        ),
    )?;
    println!("{yaml}: {w} x {h} pixels ({})", pgm.display());
    Ok(())
}
