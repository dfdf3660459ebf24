//! `tsd maps`: the bundled maps.

use anyhow::Result;
use clap::Args;
use tsd_decomp::Map;

/// Arguments of `tsd maps`.
#[derive(Args)]
pub struct MapsArgs {
    /// Print one JSON object per map instead of a table.
    #[arg(long)]
    json: bool,
}

/// Run `tsd maps`.
pub fn run(args: &MapsArgs) -> Result<()> {
    let mut rows = Vec::new();
    for name in Map::bundled_names() {
        let map = Map::bundled(name)?;
        let (min, max) = map.bounds();
        let size = max - min;
        let task = map.task.map(|t| {
            serde_json::json!({
                "box_start": [t.box_start.x, t.box_start.y],
                "goal": [t.goal.x, t.goal.y],
            })
        });
        rows.push(serde_json::json!({
            "name": name,
            "description": map.description,
            "width_m": size.x,
            "height_m": size.y,
            "free_area_m2": map.free_area(),
            "obstacles": map.obstacles.len(),
            "task": task,
        }));
    }
    if args.json {
        for r in &rows {
            println!("{r}");
        }
        return Ok(());
    }
    println!(
        "{:<16} {:>13} {:>10} {:>9}  {:<28}",
        "map", "size (m)", "free (m²)", "obstacles", "default task (box start → goal)"
    );
    for r in &rows {
        let task = match &r["task"] {
            serde_json::Value::Null => "-".to_string(),
            t => format!(
                "({:.1}, {:.1}) → ({:.1}, {:.1})",
                t["box_start"][0].as_f64().unwrap_or(f64::NAN),
                t["box_start"][1].as_f64().unwrap_or(f64::NAN),
                t["goal"][0].as_f64().unwrap_or(f64::NAN),
                t["goal"][1].as_f64().unwrap_or(f64::NAN)
            ),
        };
        println!(
            "{:<16} {:>13} {:>10.1} {:>9}  {}",
            r["name"].as_str().unwrap_or(""),
            format!(
                "{:.1} × {:.1}",
                r["width_m"].as_f64().unwrap_or(0.0),
                r["height_m"].as_f64().unwrap_or(0.0)
            ),
            r["free_area_m2"].as_f64().unwrap_or(0.0),
            r["obstacles"],
            task
        );
    }
    Ok(())
}
