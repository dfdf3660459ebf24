//! `tsd bench`: the simulator, the soak test, the DQN update and the decomposer, measured.

use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use tsd_decomp::{decompose, DecompConfig, Map};
use tsd_sim::{bench_sim, soak, EnvConfig, PushEnv, SimBenchConfig};

/// Arguments of `tsd bench`.
#[derive(Args)]
pub struct BenchArgs {
    #[command(subcommand)]
    what: BenchWhat,
}

#[derive(Subcommand)]
enum BenchWhat {
    /// Simulator steps per second: one env, and the trainer's batch stepper on one thread and
    /// on several (the fastest of a few alternating rounds of each); the cost of building an
    /// env and of a reset. In the 6 m SLE, or on a map (--map); with the paper's box and robot,
    /// or another object (--object) and robot (--robot), to compare their step costs.
    Sim {
        /// A map to run on instead of the SLE: a bundled name, a map file (TOML) or a ROS
        /// map_server YAML. Episodes are placed at random over the whole map, as the soak's,
        /// so no task is needed.
        #[arg(long)]
        map: Option<String>,
        /// The pushed object: `box:SIDE`, `rect:LxW` or `cylinder:D`, each with an optional
        /// `,mass=KG,friction=MU` (default: the paper's 0.4 m box).
        #[arg(long)]
        object: Option<String>,
        /// The robot: a profile's name (`tsd robots`) or a profile file (TOML) (default:
        /// `paper`).
        #[arg(long)]
        robot: Option<String>,
        /// Sensing conditions: a named set (`none`, `realistic`) or a TOML file (default: none).
        #[arg(long)]
        perturb: Option<String>,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
        /// Steps of the single-env run (1 to 10^9).
        #[arg(long, default_value_t = 200_000, value_parser = steps)]
        single_steps: u64,
        /// Steps of the batched run, all envs together (1 to 10^9).
        #[arg(long, default_value_t = 800_000, value_parser = steps)]
        batch_steps: u64,
        /// Envs in the batch (1 to 256).
        #[arg(long, default_value_t = 16, value_parser = count::<256>)]
        n_envs: usize,
        /// Threads of the parallel batch run, the calling thread included (0: rayon's pool
        /// size, at least 2; at most 256).
        #[arg(long, default_value_t = 0, value_parser = threads)]
        threads: usize,
        /// Alternating rounds of the four runs (1 to 1000).
        #[arg(long, default_value_t = 3, value_parser = count::<1000>)]
        rounds: usize,
        /// Resets timed one by one (1 to 10^6).
        #[arg(long, default_value_t = 1000, value_parser = count::<1_000_000>)]
        resets: usize,
    },
    /// Random-action soak over the SLE and the four maps (or the --map files given): no NaN,
    /// no body outside the free space.
    Soak {
        /// Maps to soak instead of the four bundled ones (bundled names, TOML or ROS YAML files;
        /// repeatable). Episodes are placed at random over the whole map: no task is needed.
        #[arg(long)]
        map: Vec<String>,
        /// Steps in total (the acceptance run is 1,000,000; 1 to 10^9).
        #[arg(long, default_value_t = 1_000_000, value_parser = steps)]
        steps: u64,
        /// Seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// One DQN gradient update of the paper's network at batch 512 (median over many).
    Dqn {
        /// Updates to time (1 to 100,000).
        #[arg(long, default_value_t = 200, value_parser = count::<100_000>)]
        iters: usize,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// Decomposition time of each bundled map's default task (L = 12, d_max = 4), and of the
    /// building floors in maps/buildings/ of the working directory (a checkout's), if any (or
    /// of the --map files given).
    Decomp {
        /// Repetitions per map, the median is reported (1 to 100,000).
        #[arg(long, default_value_t = 20, value_parser = count::<100_000>)]
        reps: usize,
        /// Maps with a default task to time instead (bundled names, TOML or ROS YAML files;
        /// repeatable).
        #[arg(long)]
        map: Vec<String>,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
}

/// Parse a count in `1..=MAX`: a benchmark of nothing measures nothing, and a count beyond
/// the maximum runs for hours.
fn count<const MAX: usize>(s: &str) -> Result<usize, String> {
    let n: usize = s
        .parse()
        .map_err(|_| format!("{s:?} is not a whole number"))?;
    if !(1..=MAX).contains(&n) {
        return Err(format!("{n} is not in 1..={MAX}"));
    }
    Ok(n)
}

/// Parse a thread count in `0..=256` (0: rayon's pool size).
fn threads(s: &str) -> Result<usize, String> {
    const MAX: usize = tsd_sim::bench::MAX_BENCH_THREADS;
    match s.parse::<usize>() {
        Ok(n) if n <= MAX => Ok(n),
        Ok(n) => Err(format!("{n} is not in 0..={MAX} (0: rayon's pool size)")),
        Err(_) => Err(format!("{s:?} is not a whole number")),
    }
}

/// Parse a step count in `1..=10^9` (about an hour of simulation on one core).
fn steps(s: &str) -> Result<u64, String> {
    count::<1_000_000_000>(s).map(|n| n as u64)
}

/// Run `tsd bench`.
pub fn run(args: &BenchArgs) -> Result<()> {
    match &args.what {
        BenchWhat::Sim {
            map: map_spec,
            object,
            robot,
            perturb,
            json,
            single_steps,
            batch_steps,
            n_envs,
            threads,
            rounds,
            resets,
        } => {
            let map = map_spec
                .as_deref()
                .map(|spec| crate::common::load_map(spec, None))
                .transpose()?;
            let pair =
                tsd_sim::Pair::resolve(object.as_deref(), robot.as_deref(), perturb.as_deref())
                    .context("tsd bench sim: --object, --robot or --perturb")?;
            let mut env = EnvConfig::default();
            pair.apply_env(&mut env);
            bench_sim_cmd(
                &SimBenchConfig {
                    map,
                    env,
                    single_steps: *single_steps,
                    batch_steps: *batch_steps,
                    n_envs: *n_envs,
                    threads: *threads,
                    rounds: *rounds as u32,
                    resets: *resets as u64,
                    ..SimBenchConfig::default()
                },
                map_spec.as_deref(),
                *json,
            )
        }
        BenchWhat::Soak {
            map,
            steps,
            seed,
            json,
        } => bench_soak(map, *steps, *seed, *json),
        BenchWhat::Dqn { iters, json } => bench_dqn(*iters, *json),
        BenchWhat::Decomp { reps, map, json } => bench_decomp(*reps, map, *json),
    }
}

/// `tsd bench sim` (on the map given as `map_spec`, if any).
fn bench_sim_cmd(cfg: &SimBenchConfig, map_spec: Option<&str>, json: bool) -> Result<()> {
    let what = map_spec.map_or_else(
        || format!("the {} m SLE", cfg.sle_size_m),
        |spec| format!("map {spec}"),
    );
    let b = bench_sim(cfg).with_context(|| format!("benchmarking the simulator on {what}"))?;
    if json {
        println!("{}", serde_json::to_string(&b)?);
    } else {
        println!(
            "map {}: {} wall segments, {} obstacles, env built in {:.2} ms; object {}, robot footprint {}{}",
            b.map,
            b.wall_segments,
            b.obstacles,
            b.ms_env_build,
            b.object,
            b.robot_footprint,
            if b.sensing_off { "" } else { ", sensing conditions on" }
        );
        println!(
            "reset ({} timed):            {:>8.1} µs median, {:.1} µs mean, {:.1} µs max (world rebuild alone {:.1} µs)",
            b.resets, b.us_per_reset_median, b.us_per_reset_mean, b.us_per_reset_max,
            b.us_per_world_rebuild_median
        );
        println!(
            "single env, 1 thread:        {:>8.0} steps/s ({:.2} µs/step)",
            b.steps_per_s_single, b.us_per_step_single
        );
        println!(
            "batch of {}, 1 thread:       {:>8.0} steps/s ({:.2} µs/step, {:.2}x the single env)",
            b.n_envs, b.steps_per_s_batch_1_thread, b.us_per_step_batch_1_thread, b.ratio_1_thread
        );
        println!(
            "batch of {}, {} threads:      {:>8.0} steps/s ({:.1} µs per batch step, {:.2}x the single env)",
            b.n_envs, b.threads, b.steps_per_s_batch, b.us_per_batch_step, b.speedup
        );
        println!(
            "{} envs, {} free threads:    {:>8.0} steps/s ({:.2}x the single env, no lockstep: the batch's ceiling now; the batch reaches {:.0} % of it)",
            b.n_envs, b.threads, b.steps_per_s_independent, b.speedup_independent, 100.0 * b.batch_efficiency
        );
    }
    Ok(())
}

/// `tsd bench soak`: over the SLE and `specs` (the bundled maps when empty).
fn bench_soak(specs: &[String], steps: u64, seed: u64, json: bool) -> Result<()> {
    let maps = if specs.is_empty() {
        Map::bundled_names()
            .into_iter()
            .map(Map::bundled)
            .collect::<Result<Vec<_>, _>>()?
    } else {
        specs
            .iter()
            .map(|spec| crate::common::load_map(spec, None))
            .collect::<Result<Vec<_>>>()?
    };
    // A map that cannot host an episode is bad input, not a finding of the soak.
    for (map, spec) in maps.iter().zip(specs) {
        PushEnv::on_map(map.clone(), EnvConfig::default())
            .and_then(|mut env| env.reset(seed).map(|_| ()))
            .with_context(|| format!("map {spec} cannot host the soak's episodes"))?;
    }
    let n_maps = maps.len() as u64 + 1;
    if steps < n_maps {
        bail!(
            "--steps {steps}: fewer than one step for each of the {n_maps} maps (the SLE and {}); give at least {n_maps}",
            maps.len()
        );
    }
    let t0 = std::time::Instant::now();
    let r = soak(&maps, steps, seed);
    let secs = t0.elapsed().as_secs_f64();
    let per_map: Vec<_> = r
        .maps
        .iter()
        .map(|m| {
            serde_json::json!({
                "map": m.map, "steps": m.steps, "episodes": m.episodes,
                "collisions": m.collisions, "successes": m.successes,
                "truncations": m.truncations,
                "max_robot_overlap_m": m.max_robot_overlap_m,
                "max_box_overlap_m": m.max_box_overlap_m,
                "violations": m.violations,
            })
        })
        .collect();
    let violations: Vec<_> = r
        .violations
        .iter()
        .map(|v| {
            serde_json::json!({
                "map": v.map, "episode_seed": v.episode_seed, "step": v.step,
                "what": v.what,
                "robot": [v.robot_pos.x, v.robot_pos.y],
                "box": [v.box_pos.x, v.box_pos.y],
            })
        })
        .collect();
    let out = serde_json::json!({
        "steps": r.steps, "episodes": r.episodes, "violations": r.violation_count,
        "passed": r.passed(), "wall_s": secs, "maps": per_map, "first_violations": violations,
    });
    if json {
        println!("{out}");
    } else {
        println!("{}", serde_json::to_string_pretty(&out)?);
    }
    if !r.passed() {
        bail!("soak found {} violations", r.violation_count);
    }
    Ok(())
}

/// `tsd bench dqn`.
fn bench_dqn(iters: usize, json: bool) -> Result<()> {
    let u = tsd_dqn::bench_update(iters)?;
    let a = tsd_dqn::bench_act(2000, 200)?;
    let mut v = serde_json::to_value(&u)?;
    v["ms_per_update"] = u.ms_per_update_median.into();
    v["us_per_act"] = a.us_per_act.into();
    v["us_per_obs_in_batch_200"] = a.us_per_obs_in_batch.into();
    v["gemm_kernels"] = tsd_dqn::network::gemm_kernels().into();
    if json {
        println!("{v}");
    } else {
        println!(
            "gradient update (batch {}, {:?}, {} threads, {} kernels): median {:.2} ms (min {:.2}); act {:.1} µs, batched {:.2} µs/obs",
            u.batch_size, u.sizes, u.threads, tsd_dqn::network::gemm_kernels(),
            u.ms_per_update_median, u.ms_per_update_min, a.us_per_act, a.us_per_obs_in_batch
        );
    }
    Ok(())
}

/// `tsd bench decomp`.
fn bench_decomp(reps: usize, maps: &[String], json: bool) -> Result<()> {
    let mut rows = Vec::new();
    let mut specs: Vec<String> = maps.to_vec();
    if specs.is_empty() {
        specs = Map::bundled_names().iter().map(|s| s.to_string()).collect();
        let floors = std::path::Path::new("maps/buildings");
        if let Ok(dir) = std::fs::read_dir(floors) {
            let mut found: Vec<String> = dir
                .flatten()
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|e| e == "yaml"))
                .map(|p| p.display().to_string())
                .collect();
            found.sort();
            specs.extend(found);
        }
    }
    for spec in &specs {
        let (map, start, goal) = match crate::common::load_map_and_task(spec, None, None) {
            Ok(t) => t,
            Err(e) if maps.is_empty() => {
                eprintln!("skipping {spec}: {e:#}");
                continue;
            }
            Err(e) => return Err(e),
        };
        let name = map.name.clone();
        let task = tsd_decomp::Task {
            box_start: start,
            goal,
        };
        let cfg = DecompConfig::new(12.0, 4.0);
        let mut times = Vec::new();
        let mut length = 0.0;
        for _ in 0..reps.max(1) {
            let t0 = std::time::Instant::now();
            let plan = match decompose(&map, task.box_start, task.goal, &cfg) {
                Ok(p) => p,
                Err(e) if maps.is_empty() => {
                    eprintln!("skipping {spec}: {e}");
                    break;
                }
                Err(e) => return Err(e.into()),
            };
            times.push(t0.elapsed().as_secs_f64() * 1e3);
            length = plan.path_length_m;
        }
        if times.is_empty() {
            continue;
        }
        times.sort_by(f64::total_cmp);
        rows.push(serde_json::json!({
            "map": name, "ms_median": times[times.len() / 2],
            "ms_min": times[0], "path_length_m": length,
        }));
    }
    let out = serde_json::json!({ "sle_size": 12.0, "max_subgoal_distance": 4.0, "maps": rows });
    if json {
        println!("{out}");
    } else {
        for r in &rows {
            println!(
                "{:<16} {:>8.2} ms (median of {reps}), path {:.2} m",
                r["map"].as_str().unwrap_or(""),
                r["ms_median"].as_f64().unwrap_or(0.0),
                r["path_length_m"].as_f64().unwrap_or(0.0)
            );
        }
    }
    Ok(())
}
