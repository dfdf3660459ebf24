//! Animated replays: one trial of an evaluation replayed from its seed, checked against the
//! evaluation, and written as a GIF that decodes to the documented frames.

use std::path::PathBuf;

use tsd_decomp::{decompose, DecompConfig, Map, Plan};
use tsd_sim::render::{frame_steps, save_gif, GifOptions, RenderError, Scene};
use tsd_sim::replay::{replay_plan_trial, Recording, TrialReplay};
use tsd_sim::{evaluate_plan, EnvConfig, EvalConfig, GreedyPusher, RunnerConfig};

/// A fresh, empty folder under the system's temporary folder.
fn temp_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tsd-anim-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("the temporary folder can be created");
    dir
}

/// The corridor's plan, its decomposition settings and a short evaluation's settings.
fn corridor() -> (Map, Plan, DecompConfig, EvalConfig) {
    let map = Map::bundled("corridor").unwrap();
    let task = map.task.unwrap();
    let dcfg = DecompConfig {
        sle_size_m: 6.0,
        max_subgoal_distance_m: 3.0,
        ..DecompConfig::default()
    };
    let plan = decompose(&map, task.box_start, task.goal, &dcfg).unwrap();
    let cfg = EvalConfig {
        trials: 3,
        seed: 11,
        // A short budget keeps the test fast; the greedy pusher need not finish.
        runner: RunnerConfig {
            budget_per_subgoal: 150,
            ..RunnerConfig::buildings()
        },
        ..EvalConfig::default()
    };
    (map, plan, dcfg, cfg)
}

fn replay(trial: usize) -> (TrialReplay, Plan, bool) {
    let (map, plan, dcfg, cfg) = corridor();
    let env_cfg = EnvConfig::default();
    let n = env_cfg.n_rays;
    let dmax = Some(dcfg.max_subgoal_distance_m);
    let report = evaluate_plan(
        &map,
        &plan,
        &dcfg,
        6.0,
        dmax,
        &env_cfg,
        || GreedyPusher::new(n),
        &cfg,
    )
    .unwrap();
    let mut policy = GreedyPusher::new(n);
    let r =
        replay_plan_trial(&map, &plan, &dcfg, dmax, &env_cfg, &mut policy, &cfg, trial).unwrap();
    let matches = r.matches(&report.trial_results[trial]);
    (r, plan, matches)
}

/// Every frame of the GIF at `path` composited onto the canvas, as RGB images; and its size.
fn decode(path: &std::path::Path) -> (Vec<Vec<u8>>, (usize, usize)) {
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::Indexed);
    let mut d = opts.read_info(std::fs::File::open(path).unwrap()).unwrap();
    let (w, h) = (d.width() as usize, d.height() as usize);
    let global = d.global_palette().expect("a global palette").to_vec();
    let mut canvas = vec![0u8; w * h * 3];
    let mut frames = Vec::new();
    while let Some(f) = d.read_next_frame().unwrap() {
        for y in 0..f.height as usize {
            for x in 0..f.width as usize {
                let i = f.buffer[y * f.width as usize + x];
                if Some(i) == f.transparent {
                    continue;
                }
                let at = ((f.top as usize + y) * w + f.left as usize + x) * 3;
                canvas[at..at + 3].copy_from_slice(&global[i as usize * 3..i as usize * 3 + 3]);
            }
        }
        frames.push(canvas.clone());
    }
    (frames, (w, h))
}

#[test]
fn a_replayed_trial_ends_as_the_evaluated_one_and_its_gif_has_the_documented_frames() {
    let (r, plan, matches) = replay(1);
    assert!(
        matches,
        "the replay of trial 1 ends as in the evaluation: {:?}",
        r.outcome
    );
    assert_eq!(r.seed, 12, "trial i is seeded seed + i");
    let rec: &Recording = &r.recording;
    let n = rec.n_steps();
    assert_eq!(
        n as u64, r.outcome.steps,
        "one entry per step after the start"
    );
    assert_eq!(rec.lidar.len(), (n + 1) * rec.n_rays, "a scan per entry");
    assert!(n > 50, "a run long enough for several frames: {n} steps");
    let dir = temp_dir("frames");
    let path = dir.join("run.gif");
    let every = 25;
    let opts = GifOptions {
        every: Some(every),
        width_px: 320,
        ..GifOptions::default()
    };
    let summary = save_gif(&path, rec, Some(&plan), &opts).unwrap();
    let expected = n.div_ceil(every as usize) + 1;
    assert_eq!(summary.frames, expected, "ceil({n} / {every}) + 1 frames");
    assert_eq!(frame_steps(n, every).len(), expected);
    let (frames, (w, h)) = decode(&path);
    assert_eq!(frames.len(), expected, "the decoder finds every frame");
    let (sw, sh) = Scene::new(&rec.map).raster_size(320);
    assert_eq!(
        (w, h),
        (sw as usize, sh as usize),
        "frames are the scene's raster size"
    );
    assert_eq!((summary.width, summary.height), (sw, sh));
    assert_eq!(
        summary.bytes as u64,
        std::fs::metadata(&path).unwrap().len()
    );
    assert_ne!(frames[0], frames[1], "the robot moves between frames");
    assert_ne!(
        frames[0],
        frames[frames.len() - 1],
        "the last frame differs from the first"
    );
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn bad_gif_inputs_are_refused_clearly() {
    let (r, plan, _) = replay(0);
    let dir = temp_dir("bad");
    let zero = GifOptions {
        every: Some(0),
        ..GifOptions::default()
    };
    let e = save_gif(dir.join("a.gif"), &r.recording, Some(&plan), &zero).unwrap_err();
    assert!(matches!(e, RenderError::BadOption { .. }), "{e}");
    assert!(e.to_string().contains("every"), "{e}");
    let missing = dir.join("no-such-folder").join("a.gif");
    let e = save_gif(&missing, &r.recording, None, &GifOptions::default()).unwrap_err();
    assert!(matches!(e, RenderError::Io { .. }), "{e}");
    let (map, plan, dcfg, cfg) = corridor();
    let env_cfg = EnvConfig::default();
    let mut policy = GreedyPusher::new(env_cfg.n_rays);
    let e = replay_plan_trial(
        &map,
        &plan,
        &dcfg,
        Some(3.0),
        &env_cfg,
        &mut policy,
        &cfg,
        3,
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("below the number of trials, 3"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(dir);
}
