//! `tsd reproduce`: the paper's Tables 4 and 5 (four maps × six (L, d_max) cells, plus the
//! runs without decomposition), ours beside the paper's, with a picture per map.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use tsd_decomp::{DecompConfig, Map, Plan};
use tsd_dqn::Model;
use tsd_sim::cell::{EvalCell, ModelFamily};
use tsd_sim::{EnvConfig, EvalConfig, EvalReport, RunnerConfig};

use crate::common::{load_decomp_config, load_model, parse_trials, write_atomic};
use crate::picture::picture_of;

/// Arguments of `tsd reproduce`.
#[derive(Args)]
pub struct ReproduceArgs {
    /// Trials per cell (the paper's 200; at most 100000).
    #[arg(long, default_value_t = 200, value_parser = parse_trials)]
    trials: usize,
    /// Seed of the first trial of each cell.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Folder of the results: tables.md, reproduce.json and img/<map>.png; the tables are
    /// also written into <out>/results.md between its reproduce markers, if it has them.
    #[arg(long, default_value = "docs")]
    out: PathBuf,
    /// Only these maps (comma-separated; default: all four).
    #[arg(long, value_delimiter = ',')]
    maps: Option<Vec<String>>,
    /// Decomposition settings (a TOML file of `DecompConfig` fields); L and d_max per cell.
    #[arg(long)]
    decomp_config: Option<PathBuf>,
}

/// The paper's six (L, d_max) cells.
pub const CELLS: [(f32, f32); 6] = [
    (6.0, 2.0),
    (8.0, 2.0),
    (8.0, 4.0),
    (12.0, 2.0),
    (12.0, 4.0),
    (12.0, 6.0),
];

/// One cell of the paper's Table 5: (success rate, object travel m, robot travel m).
pub type PaperCell = (f64, f64, f64);

/// One row of the paper's Table 4: (map, success rate, (object travel m, robot travel m)).
pub type PaperNoTsdRow = (&'static str, f64, Option<(f64, f64)>);

/// The paper's Table 5 per map, in the order of [`CELLS`].
pub const PAPER_TABLE5: [(&str, [PaperCell; 6]); 4] = [
    (
        "corridor",
        [
            (0.64, 37.47, 36.42),
            (0.71, 29.55, 28.86),
            (0.96, 26.94, 26.02),
            (0.66, 27.82, 27.82),
            (0.92, 20.20, 19.75),
            (1.00, 19.93, 19.33),
        ],
    ),
    (
        "simple_polygon",
        [
            (0.98, 27.45, 27.00),
            (0.98, 22.61, 22.25),
            (0.73, 22.25, 22.39),
            (0.95, 21.32, 21.11),
            (0.97, 17.15, 16.75),
            (0.95, 18.08, 17.88),
        ],
    ),
    (
        "complex_polygon",
        [
            (0.75, 59.97, 61.67),
            (0.83, 59.53, 61.10),
            (0.83, 56.72, 57.46),
            (0.90, 54.33, 55.47),
            (0.89, 47.75, 48.78),
            (0.79, 56.71, 57.14),
        ],
    ),
    (
        "maze",
        [
            (0.96, 151.06, 150.05),
            (0.99, 125.18, 124.08),
            (0.68, 134.40, 133.41),
            (1.00, 116.70, 115.58),
            (1.00, 102.38, 101.46),
            (0.98, 98.57, 97.91),
        ],
    ),
];

/// The paper's Table 4 (without TSD).
pub const PAPER_TABLE4: [PaperNoTsdRow; 4] = [
    ("corridor", 0.67, Some((23.59, 23.21))),
    ("simple_polygon", 0.0, None),
    ("complex_polygon", 0.0, None),
    ("maze", 0.0, None),
];

/// The SLE side of the model used for the runs without decomposition.
pub const NO_TSD_SLE: f32 = 12.0;

fn opt(v: Option<f64>) -> String {
    v.map(|x| format!("{x:.2}")).unwrap_or_else(|| "-".into())
}

/// The table headers of [`run`]'s Table 5 and Table 4.
const TABLE5_HEAD: &str = "| map | L | d_max | paper: success | ours: successes / trials (rate) | paper: object / robot travel | ours: object / robot travel | shortest path | ours: mean steps | ours: failures (collision / budget) |\n|---|---|---|---|---|---|---|---|---|---|\n";
const TABLE4_HEAD: &str = "| map | paper: success | ours: successes / trials (rate) | paper: object / robot travel | ours: object / robot travel | shortest path | ours: failures (collision / budget) |\n|---|---|---|---|---|---|---|\n";

/// The shipped models of the paper (`sle<L>`, the empty SLE) of each L, with their
/// environments.
type PaperModels = Vec<(f32, (Model, EnvConfig))>;

/// Run `tsd reproduce`.
pub fn run(args: &ReproduceArgs) -> Result<()> {
    tsd_sim::check_trials(args.trials, args.seed).context("--trials / --seed")?;
    let names: Vec<String> = match &args.maps {
        Some(m) => m.clone(),
        None => Map::bundled_names().iter().map(|s| s.to_string()).collect(),
    };
    let models = [6.0f32, 8.0, 12.0]
        .iter()
        .map(|l| {
            let name = PathBuf::from(ModelFamily::Paper.model_name(*l));
            load_model("the paper's model", &name).map(|m| (*l, m))
        })
        .collect::<Result<PaperModels>>()?;
    let cfg = EvalConfig {
        trials: args.trials,
        seed: args.seed,
        ..EvalConfig::default()
    };
    // The paper's planner (the clearance everywhere, no passage handling); L and d per cell.
    let decomp = load_decomp_config(
        args.decomp_config.as_deref(),
        DecompConfig::paper(12.0, 4.0),
    )?;
    let t0 = std::time::Instant::now();
    std::fs::create_dir_all(args.out.join("img"))
        .with_context(|| format!("creating {}/img", args.out.display()))?;
    let mut table5 = String::from(TABLE5_HEAD);
    let mut table4 = String::from(TABLE4_HEAD);
    let mut all: Vec<EvalReport> = Vec::new();
    for name in &names {
        let run = MapRun {
            name,
            map: Map::resolve(name)?,
            models: &models,
            decomp: &decomp,
            cfg: &cfg,
            img: args.out.join("img"),
            t0,
        };
        run.table5(&mut table5, &mut all)?;
        run.table4(&mut table4, &mut all)?;
    }
    let wall = t0.elapsed().as_secs_f64();
    let tables = format!(
        "### Table 4: without TSD (policy of the {NO_TSD_SLE} m SLE)\n\n{table4}\n### Table 5: with TSD\n\n{table5}\n{} trials per cell, trial i seeded {} + i; `tsd reproduce --trials {}` took {:.0} s.\n",
        args.trials, args.seed, args.trials, wall
    );
    write_outputs(&args.out, &tables, &all)?;
    println!("{tables}");
    Ok(())
}

/// Write tables.md, reproduce.json (the reports without their trials) and the tables into
/// results.md between its reproduce markers, if it has them.
fn write_outputs(out: &Path, tables: &str, all: &[EvalReport]) -> Result<()> {
    write_atomic(&out.join("tables.md"), tables.as_bytes())?;
    let json: Vec<_> = all
        .iter()
        .map(|r| {
            let mut v = serde_json::to_value(r).unwrap_or_default();
            if let Some(o) = v.as_object_mut() {
                o.remove("trial_results");
            }
            v
        })
        .collect();
    write_atomic(
        &out.join("reproduce.json"),
        serde_json::to_string_pretty(&json)?.as_bytes(),
    )?;
    let results = out.join("results.md");
    if let Ok(text) = std::fs::read_to_string(&results) {
        let (b, e) = ("<!-- reproduce:begin -->", "<!-- reproduce:end -->");
        if let (Some(i), Some(j)) = (text.find(b), text.find(e)) {
            let new = format!("{}{b}\n{tables}{}", &text[..i], &text[j..]);
            write_atomic(&results, new.as_bytes())?;
        }
    }
    Ok(())
}

/// The runs of one map: its six cells with TSD and the one without.
struct MapRun<'a> {
    /// The map as given (a bundled map's name).
    name: &'a str,
    map: Map,
    models: &'a PaperModels,
    decomp: &'a DecompConfig,
    cfg: &'a EvalConfig,
    img: PathBuf,
    t0: std::time::Instant,
}

impl MapRun<'_> {
    /// The paper's model for L, with its environment.
    fn model(&self, l: f32) -> &(Model, EnvConfig) {
        &self
            .models
            .iter()
            .find(|(s, _)| *s == l)
            .expect("models for 6, 8 and 12 were loaded")
            .1
    }

    /// Run the cell of L and d_max (`None`: without TSD) with the paper's runner.
    fn run(&self, l: f32, dmax: Option<f32>) -> Result<(EvalReport, Plan)> {
        let task = self
            .map
            .task
            .with_context(|| format!("map {} has no default task", self.name))?;
        let cell = EvalCell {
            map: &self.map,
            start: task.box_start,
            goal: task.goal,
            sle: l,
            dmax,
            decomp: self.decomp,
            runner: &RunnerConfig::paper(),
        };
        let (model, env_cfg) = self.model(l);
        let net = &model.network;
        cell.run(
            env_cfg,
            || tsd_dqn::GreedyPolicy::new(net.clone()),
            self.cfg,
        )
        .with_context(|| format!("evaluating on map {}", self.map.name))
    }

    /// The six cells with TSD: their Table 5 rows, their reports, and the picture of the best
    /// one (highest success rate, then shortest object travel) in `img/<map>.png`.
    fn table5(&self, table: &mut String, all: &mut Vec<EvalReport>) -> Result<()> {
        let name = self.name;
        let paper5 = PAPER_TABLE5.iter().find(|(n, _)| *n == name).map(|r| r.1);
        let mut best: Option<(EvalReport, Plan)> = None;
        for (ci, (l, d)) in CELLS.iter().enumerate() {
            let (r, plan) = self.run(*l, Some(*d))?;
            eprintln!(
                "{name} L={l} d={d}: {}/{} ({:.0} s so far)",
                r.successes,
                r.trials,
                self.t0.elapsed().as_secs_f64()
            );
            let p = paper5.map(|p| p[ci]);
            table.push_str(&format!(
                "| {name} | {l} | {d} | {} | {}/{} ({:.3}) | {} | {} / {} | {:.2} | {:.0} | {} / {} |\n",
                p.map(|p| format!("{:.2}", p.0)).unwrap_or_else(|| "-".into()),
                r.successes,
                r.trials,
                r.success_rate,
                p.map(|p| format!("{:.2} / {:.2}", p.1, p.2)).unwrap_or_else(|| "-".into()),
                opt(r.mean_object_travel_m),
                opt(r.mean_robot_travel_m),
                r.shortest_path_m,
                r.mean_steps,
                r.failures.get("collision").copied().unwrap_or(0),
                r.failures.get("budget").copied().unwrap_or(0),
            ));
            let key = |r: &EvalReport| {
                (
                    r.success_rate,
                    -r.mean_object_travel_m.unwrap_or(f64::INFINITY),
                )
            };
            if best.as_ref().is_none_or(|(b, _)| key(&r) > key(b)) {
                best = Some((r.clone(), plan));
            }
            all.push(r);
        }
        if let Some((r, plan)) = &best {
            let png = self.img.join(format!("{name}.png"));
            picture_of(&self.map, plan, r, true).save_png(&png, 1400)?;
        }
        Ok(())
    }

    /// The run without decomposition (the model of [`NO_TSD_SLE`]): its Table 4 row, its
    /// report, and its picture in `img/<map>_no_tsd.png`.
    fn table4(&self, table: &mut String, all: &mut Vec<EvalReport>) -> Result<()> {
        let name = self.name;
        let (r, plan) = self.run(NO_TSD_SLE, None)?;
        eprintln!("{name} without TSD: {}/{}", r.successes, r.trials);
        let png = self.img.join(format!("{name}_no_tsd.png"));
        picture_of(&self.map, &plan, &r, false).save_png(&png, 1400)?;
        let p4 = PAPER_TABLE4.iter().find(|(n, _, _)| *n == name);
        table.push_str(&format!(
            "| {name} | {} | {}/{} ({:.3}) | {} | {} / {} | {:.2} | {} / {} |\n",
            p4.map(|p| format!("{:.2}", p.1))
                .unwrap_or_else(|| "-".into()),
            r.successes,
            r.trials,
            r.success_rate,
            p4.and_then(|p| p.2)
                .map(|(o, rb)| format!("{o:.2} / {rb:.2}"))
                .unwrap_or_else(|| "-".into()),
            opt(r.mean_object_travel_m),
            opt(r.mean_robot_travel_m),
            r.shortest_path_m,
            r.failures.get("collision").copied().unwrap_or(0),
            r.failures.get("budget").copied().unwrap_or(0),
        ));
        all.push(r);
        Ok(())
    }
}
