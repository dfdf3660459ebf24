//! `tsd eval --mcap`: one maze trial written as MCAP and read back with the `mcap` crate
//! (channels, schema names, message counts, log times, the box's first and last pose against
//! the evaluated trial's), the evaluation the same with and without `--mcap`, and bad paths
//! refused before anything runs.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Output;

use tsd_decomp::Map;
use tsd_sim::cell::CellArgs;
use tsd_sim::mcap_out::{record_first_trial, PlannedMap};
use tsd_sim::EvalConfig;

mod common;
use common::tsd;

/// Per topic: (schema name, schema encoding, message encoding, log times, messages as JSON).
type Topics = BTreeMap<String, (String, String, String, Vec<u64>, Vec<serde_json::Value>)>;

fn read_back(path: &Path) -> Topics {
    let bytes = std::fs::read(path).expect("the MCAP file exists");
    let mut topics = Topics::new();
    for m in mcap::MessageStream::new(&bytes).expect("an MCAP file") {
        let m = m.expect("a valid message");
        let schema = m
            .channel
            .schema
            .as_ref()
            .expect("every channel has a schema");
        let entry = topics.entry(m.channel.topic.clone()).or_insert_with(|| {
            (
                schema.name.clone(),
                schema.encoding.clone(),
                m.channel.message_encoding.clone(),
                Vec::new(),
                Vec::new(),
            )
        });
        assert_eq!(m.log_time, m.publish_time);
        entry.3.push(m.log_time);
        entry
            .4
            .push(serde_json::from_slice(&m.data).expect("a JSON message"));
    }
    topics
}

fn xy(v: &serde_json::Value) -> (f32, f32) {
    let p = &v["pose"]["position"];
    (
        p["x"].as_f64().unwrap() as f32,
        p["y"].as_f64().unwrap() as f32,
    )
}

#[test]
fn a_maze_trial_reads_back_from_its_mcap_file() {
    let (model, model_env) = tsd_dqn::resolve::load_with_env(Path::new("buildings12")).unwrap();
    let map = Map::resolve("maze").unwrap();
    let task = map.task.expect("the maze has a task");
    let settings = CellArgs::default()
        .settings(model.meta.sle_size_m, &model_env)
        .unwrap();
    let cell = settings.cell(&map, task.box_start, task.goal);
    let plan = cell.plan().unwrap();
    let cfg = EvalConfig {
        trials: 1,
        seed: 0,
        keep_trajectories: true,
        ..EvalConfig::default()
    };
    let report = cell
        .evaluate(&plan, &settings.env, || model.policy(), &cfg)
        .unwrap();
    let trial = &report.trial_results[0];

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("maze.mcap");
    let planned = PlannedMap {
        map: &map,
        plan: &plan,
        decomp: &cell.decomp_config(),
        dmax: cell.dmax,
    };
    let cfg = EvalConfig {
        runner: cell.runner.clone(),
        ..cfg
    };
    let mut policy = model.policy();
    let rec = record_first_trial(&path, &planned, &settings.env, &mut policy, &cfg, trial).unwrap();
    assert!(rec.matches, "the replay ended as the evaluated trial");
    assert_eq!(rec.steps, trial.steps);

    let topics = read_back(&path);
    let schema = |t: &str| topics[t].0.as_str();
    assert_eq!(topics.len(), 8, "{:?}", topics.keys().collect::<Vec<_>>());
    for (t, s) in [
        ("/map", "foxglove.SceneUpdate"),
        ("/plan", "foxglove.PosesInFrame"),
        ("/subgoals", "foxglove.SceneUpdate"),
        ("/scan", "foxglove.LaserScan"),
        ("/robot", "foxglove.PoseInFrame"),
        ("/box", "foxglove.PoseInFrame"),
        ("/tf", "foxglove.FrameTransform"),
        ("/bodies", "foxglove.SceneUpdate"),
    ] {
        assert_eq!(schema(t), s, "{t}");
        assert_eq!(
            (topics[t].1.as_str(), topics[t].2.as_str()),
            ("jsonschema", "json")
        );
    }
    let period_ns = 200_000_000u64;
    let entries = trial.steps as usize + 1;
    for t in ["/scan", "/robot", "/box", "/tf", "/bodies"] {
        let times = &topics[t].3;
        assert_eq!(times.len(), entries, "{t}: the start and one per step");
        assert!(
            times.windows(2).all(|w| w[1] > w[0]),
            "{t}: log times increase"
        );
        assert_eq!(
            *times.last().unwrap(),
            trial.steps * period_ns,
            "{t}: sim time"
        );
    }
    assert_eq!(topics["/map"].3, vec![0]);
    let plans = 1 + trial.replans as usize;
    assert_eq!(topics["/plan"].3.len(), plans);
    assert_eq!(topics["/subgoals"].3.len(), plans);
    assert_eq!(rec.summary.messages(), (1 + 2 * plans + 5 * entries) as u64);

    // The box's first and last pose are the evaluated trial's (its trajectory, kept by the
    // evaluation itself, not by the replay).
    let boxes = &topics["/box"].4;
    assert_eq!(
        xy(&boxes[0]),
        (trial.trajectory[0].x, trial.trajectory[0].y)
    );
    let end = trial.trajectory.last().unwrap();
    assert_eq!(xy(boxes.last().unwrap()), (end.x, end.y));
    assert!(trial.success, "the maze's trial 0 succeeds");
    // The first plan's poses are the plan's sub-goals, ending at the goal; the scan has the
    // model's 24 beams; the map's line list has both ends of every wall segment.
    let poses: Vec<(f32, f32)> = topics["/plan"].4[0]["poses"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            let q = &p["position"];
            (
                q["x"].as_f64().unwrap() as f32,
                q["y"].as_f64().unwrap() as f32,
            )
        })
        .collect();
    let want: Vec<(f32, f32)> = plan.subgoals.iter().map(|g| (g[0], g[1])).collect();
    assert_eq!(poses, want);
    assert_eq!(*poses.last().unwrap(), (task.goal.x, task.goal.y));
    assert_eq!(topics["/scan"].4[0]["ranges"].as_array().unwrap().len(), 24);
    let walls = topics["/map"].4[0]["entities"][0]["lines"][0]["points"]
        .as_array()
        .unwrap()
        .len();
    assert_eq!(walls, 2 * map.wall_segments().len());
}

/// `tsd eval --json` without its timing and the `mcap` entry.
fn report(out: &Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let obj = v.as_object_mut().unwrap();
    obj.remove("wall_time_s");
    obj.remove("mcap");
    v
}

#[test]
fn the_evaluation_is_the_same_with_and_without_mcap() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("door.mcap");
    let p = path.to_str().unwrap();
    let base = [
        "eval",
        "--map",
        "maps/buildings/door_turn.yaml",
        "--trials",
        "3",
        "--json",
        "--no-picture",
    ];
    let without = tsd(&base);
    let with = tsd(&[&base[..], &["--mcap", p]].concat());
    let entry: serde_json::Value = serde_json::from_slice(&with.stdout).unwrap();
    assert_eq!(report(&without), report(&with));
    let m = &entry["mcap"];
    assert_eq!(m["replay_matches_evaluation"], true);
    assert_eq!(m["trial"], 0);
    let n: usize = read_back(&path).values().map(|t| t.3.len()).sum();
    assert_eq!(m["messages"].as_u64(), Some(n as u64));
}

#[test]
fn bad_mcap_paths_are_refused_before_the_evaluation() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no_such_folder").join("x.mcap");
    for (args, says) in [
        (
            vec!["eval", "--map", "maze", "--mcap", missing.to_str().unwrap()],
            "--mcap",
        ),
        (
            vec![
                "eval",
                "--map",
                "maze",
                "--mcap",
                dir.path().to_str().unwrap(),
            ],
            "not a file path",
        ),
        (vec!["eval", "--mcap", "x.mcap"], "--map"),
    ] {
        let out = tsd(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} should fail");
        assert!(err.contains(says), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(out.stdout.is_empty(), "{args:?}: nothing evaluated");
    }
    assert!(!missing.exists());
}
