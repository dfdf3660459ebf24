//! End-to-end tests of the `tsd` binary: every command on tiny inputs, and its errors.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn tsd(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tsd"))
        .args(args)
        .current_dir(repo())
        .output()
        .expect("the tsd binary runs")
}

fn ok(args: &[&str]) -> String {
    let out = tsd(args);
    assert!(
        out.status.success(),
        "tsd {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("utf-8 output")
}

fn fails(args: &[&str]) -> String {
    let out = tsd(args);
    assert!(!out.status.success(), "tsd {args:?} should have failed");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn json(text: &str) -> serde_json::Value {
    serde_json::from_str(text).unwrap_or_else(|e| panic!("not JSON ({e}): {text}"))
}

#[test]
fn maps_lists_the_four_bundled_maps_with_their_tasks() {
    let out = ok(&["maps", "--json"]);
    let names: Vec<String> = out
        .lines()
        .map(|l| json(l)["name"].as_str().unwrap_or("").to_string())
        .collect();
    assert_eq!(
        names,
        ["corridor", "simple_polygon", "complex_polygon", "maze"],
        "tsd maps lists the bundled maps in order"
    );
    for l in out.lines() {
        assert!(
            json(l)["task"].is_object(),
            "every bundled map has a task: {l}"
        );
    }
}

#[test]
fn decompose_prints_a_plan_whose_last_subgoal_is_the_goal() {
    let out = ok(&[
        "decompose",
        "--map",
        "corridor",
        "--sle-size",
        "8",
        "--max-subgoal-distance",
        "4",
        "--json",
    ]);
    let plan = json(&out);
    let goals = plan["subgoals"].as_array().expect("subgoals");
    assert_eq!(
        goals.last().expect("a sub-goal"),
        &serde_json::json!([21.0, 1.0]),
        "the last sub-goal is the corridor's goal"
    );
    let len = plan["path_length_m"].as_f64().expect("path length");
    assert!(
        (len - 20.0).abs() < 0.5,
        "the corridor's path is 20 m, got {len}"
    );
}

#[test]
fn decompose_refuses_a_subgoal_distance_beyond_half_the_sle() {
    let err = fails(&[
        "decompose",
        "--map",
        "maze",
        "--sle-size",
        "6",
        "--max-subgoal-distance",
        "4",
    ]);
    assert!(
        err.contains("max_subgoal_distance_m") && err.contains("half the SLE side"),
        "the error names the parameter and the rule: {err}"
    );
}

#[test]
fn a_bad_map_file_is_refused_naming_the_file_and_the_item() {
    let err = fails(&[
        "decompose",
        "--map",
        "maps/test/invalid_self_intersection.toml",
        "--sle-size",
        "6",
        "--max-subgoal-distance",
        "2",
    ]);
    assert!(
        err.contains("invalid_self_intersection.toml") && err.contains("intersects itself"),
        "the error names the file and the problem: {err}"
    );
    let err = fails(&["eval", "--map", "no_such_map", "--trials", "1"]);
    assert!(
        err.contains("no_such_map"),
        "an unknown map is named: {err}"
    );
}

#[test]
fn non_finite_and_malformed_flags_are_refused() {
    let err = fails(&[
        "decompose",
        "--map",
        "corridor",
        "--sle-size",
        "NaN",
        "--max-subgoal-distance",
        "2",
    ]);
    assert!(err.contains("--sle-size"), "the flag is named: {err}");
    let err = fails(&[
        "decompose",
        "--map",
        "corridor",
        "--sle-size",
        "8",
        "--max-subgoal-distance",
        "2",
        "--start",
        "1;2",
    ]);
    assert!(err.contains("--start"), "the flag is named: {err}");
}

#[test]
fn eval_on_a_small_map_reports_the_paper_fields_as_json() {
    let out = ok(&[
        "eval",
        "--map",
        "maps/test/room.toml",
        "--model",
        "models/sle6.safetensors",
        "--sle-size",
        "6",
        "--max-subgoal-distance",
        "2",
        "--trials",
        "4",
        "--json",
        "--no-picture",
    ]);
    let r = json(&out);
    for key in [
        "map",
        "sle_size",
        "max_subgoal_distance",
        "trials",
        "successes",
        "success_rate",
        "mean_object_travel_m",
        "mean_robot_travel_m",
        "shortest_path_m",
        "mean_steps",
        "failures",
    ] {
        assert!(r.get(key).is_some(), "tsd eval --json has {key}: {r}");
    }
    assert_eq!(r["trials"], 4, "four trials were run");
    let succ = r["successes"].as_u64().expect("successes");
    let fail: u64 = r["failures"]
        .as_object()
        .expect("failures")
        .values()
        .map(|v| v.as_u64().unwrap_or(0))
        .sum();
    assert_eq!(
        succ + fail,
        4,
        "each trial is a success or a counted failure"
    );
}

#[test]
fn eval_refuses_a_model_file_that_is_not_a_model() {
    let dir = tempfile::tempdir().expect("temp dir");
    let bogus = dir.path().join("bogus.safetensors");
    std::fs::write(&bogus, b"not a safetensors file").expect("write");
    let err = fails(&[
        "eval",
        "--sle-size",
        "6",
        "--trials",
        "1",
        "--model",
        bogus.to_str().expect("utf-8 path"),
    ]);
    assert!(
        err.contains("bogus.safetensors"),
        "the file is named: {err}"
    );
}

#[test]
fn train_runs_a_few_episodes_end_to_end_then_resumes_and_evaluates() {
    let dir = tempfile::tempdir().expect("temp dir");
    let run = dir.path().join("run");
    let cfg = dir.path().join("tiny.toml");
    std::fs::write(
        &cfg,
        "num_envs = 4\nbatch_size = 32\nlearning_starts = 200\nbuffer_size = 5000\n\
         eval_every_episodes = 8\neval_episodes = 2\ntest_episodes = 2\nmax_episode_steps = 100\n",
    )
    .expect("write config");
    let run_s = run.to_str().expect("utf-8 path");
    let cfg_s = cfg.to_str().expect("utf-8 path");
    let base = [
        "train",
        "--sle-size",
        "3",
        "--preset",
        "fast",
        "--config",
        cfg_s,
        "--seed",
        "5",
        "--out",
        run_s,
        "--quiet",
    ];
    let first = json(&ok(&[&base[..], &["--total-timesteps", "1200"]].concat()));
    assert_eq!(
        first["stop_reason"], "budget",
        "the tiny run spends its budget"
    );
    let steps1 = first["env_steps"].as_u64().expect("env steps");
    assert!(steps1 >= 1200, "at least the budget was stepped: {steps1}");
    for f in [
        "config.toml",
        "metrics.jsonl",
        "checkpoint.safetensors",
        "model.safetensors",
    ] {
        assert!(run.join(f).exists(), "the run folder has {f}");
    }
    let metrics = std::fs::read_to_string(run.join("metrics.jsonl")).expect("metrics");
    assert!(
        metrics.lines().all(|l| json(l).get("type").is_some()),
        "every metrics line is a typed JSON object"
    );

    let again = fails(&[&base[..], &["--total-timesteps", "1200"]].concat());
    assert!(
        again.contains("--resume"),
        "a second run into the same folder is refused, pointing at --resume: {again}"
    );

    let second = json(&ok(&[
        &base[..],
        &["--total-timesteps", "2400", "--resume"],
    ]
    .concat()));
    let steps2 = second["env_steps"].as_u64().expect("env steps");
    assert!(
        steps2 >= 2400 && steps2 > steps1,
        "the resumed run continued its counters ({steps1} -> {steps2})"
    );

    let model = run.join("model.safetensors");
    let e = json(&ok(&[
        "eval",
        "--sle-size",
        "3",
        "--trials",
        "3",
        "--json",
        "--model",
        model.to_str().expect("utf-8 path"),
    ]));
    assert_eq!(e["trials"], 3, "the trained model is evaluated in its SLE");
}

#[test]
fn import_map_converts_a_ros_grid_into_a_loadable_map_file() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("tb3.toml");
    ok(&[
        "import-map",
        "maps/ros/turtlebot3_world.yaml",
        "--out",
        out.to_str().expect("utf-8 path"),
    ]);
    let text = std::fs::read_to_string(&out).expect("the map file was written");
    let map = tsd_decomp::Map::from_toml_str(&text, "imported").expect("it loads again");
    assert_eq!(
        map.obstacles.len(),
        9,
        "the nine pillars survive the round trip"
    );
}
