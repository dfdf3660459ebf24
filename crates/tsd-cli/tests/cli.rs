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

/// A refusal: non-zero exit, one `error:` line naming the problem, no panic message.
fn refused(args: &[&str]) -> String {
    let out = tsd(args);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(
        !out.status.success(),
        "tsd {args:?} should have been refused"
    );
    assert_eq!(
        out.status.code(),
        Some(if err.contains("For more information") {
            2
        } else {
            1
        }),
        "tsd {args:?} ended by a signal or an unexpected code: {err}"
    );
    assert!(
        !err.contains("panicked") && !err.contains("RUST_BACKTRACE"),
        "tsd {args:?} panicked: {err}"
    );
    let error_lines: Vec<&str> = err.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(
        error_lines.len(),
        1,
        "tsd {args:?}: expected one error line: {err}"
    );
    // clap adds a hint line; tsd's own errors are the error line alone.
    let other: Vec<&str> = err
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with("error:") && !l.starts_with("For more"))
        .collect();
    assert!(
        other.is_empty() || err.contains("Usage:"),
        "tsd {args:?}: more than the error line: {err}"
    );
    err
}

#[test]
fn trial_counts_beyond_the_maximum_or_zero_are_refused_in_map_and_sle_mode() {
    for trials in [
        "18446744073709551615",
        "1000000000000",
        "100001",
        "0",
        "-1",
        "1e12",
    ] {
        for map in [Some("maps/test/room.toml"), None] {
            let flag = format!("--trials={trials}");
            let mut args = vec!["eval", &flag, "--sle-size", "6"];
            if let Some(m) = map {
                args.extend(["--map", m, "--max-subgoal-distance", "2", "--no-picture"]);
            }
            let err = refused(&args);
            assert!(err.contains("--trials"), "the flag is named: {err}");
        }
    }
    let err = refused(&["eval", "--trials", "100001", "--sle-size", "6"]);
    assert!(
        err.contains("at most 100000"),
        "the maximum is stated: {err}"
    );
    let err = refused(&["reproduce", "--trials", "0", "--out", "/nonexistent-dir"]);
    assert!(err.contains("at least 1"), "reproduce too: {err}");
}

#[test]
fn seeds_whose_trial_range_overflows_are_refused_not_wrapped() {
    let err = refused(&[
        "eval",
        "--map",
        "maps/test/room.toml",
        "--sle-size",
        "6",
        "--max-subgoal-distance",
        "2",
        "--trials",
        "2",
        "--no-picture",
        "--seed",
        "18446744073709551615",
    ]);
    assert!(
        err.contains("seed") && err.contains("18446744073709551614"),
        "map mode states the largest seed for 2 trials: {err}"
    );
    let err = refused(&[
        "eval",
        "--sle-size",
        "6",
        "--trials",
        "2",
        "--seed",
        "18446744073709551615",
    ]);
    assert!(
        err.contains("--seed") && err.contains("18446744071709551614"),
        "SLE mode states the largest seed for 2 trials: {err}"
    );
    // The largest seed that fits is served.
    let e = json(&ok(&[
        "eval",
        "--sle-size",
        "6",
        "--trials",
        "1",
        "--json",
        "--seed",
        "18446744071709551615",
    ]));
    assert_eq!(e["seed_base"], u64::MAX, "the last seed is used as given");
}

#[test]
fn output_files_in_missing_folders_are_refused_and_no_folder_is_created() {
    let dir = tempfile::tempdir().expect("temp dir");
    let missing = dir.path().join("no").join("such");
    let file = |name: &str| missing.join(name).to_str().expect("utf-8").to_string();
    let decompose = [
        "decompose",
        "--map",
        "corridor",
        "--sle-size",
        "8",
        "--max-subgoal-distance",
        "4",
    ];
    for (flag, name) in [("--png", "x.png"), ("--svg", "x.svg"), ("--out", "x.json")] {
        let f = file(name);
        let err = refused(&[&decompose[..], &[flag, &f]].concat());
        assert!(
            err.contains(flag) && err.contains("does not exist"),
            "decompose {flag}: {err}"
        );
    }
    for flag in ["--png", "--svg"] {
        let f = file("x.png");
        let err = refused(&[
            "eval",
            "--map",
            "maps/test/room.toml",
            "--sle-size",
            "6",
            "--max-subgoal-distance",
            "2",
            "--trials",
            "1",
            flag,
            &f,
        ]);
        assert!(
            err.contains(flag) && err.contains("does not exist"),
            "eval {flag}: {err}"
        );
    }
    let f = file("x.toml");
    let err = refused(&["import-map", "maps/ros/turtlebot3_world.yaml", "--out", &f]);
    assert!(err.contains("--out"), "import-map --out: {err}");
    let f = file("m.safetensors");
    let run = dir.path().join("run");
    let err = refused(&[
        "train",
        "--sle-size",
        "3",
        "--out",
        run.to_str().expect("utf-8"),
        "--model-out",
        &f,
    ]);
    assert!(
        err.contains("--model-out"),
        "train --model-out is checked before training: {err}"
    );
    assert!(!run.exists(), "the refused training made no run folder");
    let d = dir.path().to_str().expect("utf-8");
    let err = refused(&[&decompose[..], &["--png", d]].concat());
    assert!(
        err.contains("not a file path"),
        "a folder is not a file: {err}"
    );
    assert!(
        !dir.path().join("no").exists(),
        "no folder was created for a refused output"
    );
}

#[test]
fn train_refuses_a_folder_with_stale_metrics_and_no_checkpoint() {
    let dir = tempfile::tempdir().expect("temp dir");
    let stale = "{\"type\":\"episode\",\"episodes\":1}\n";
    std::fs::write(dir.path().join("metrics.jsonl"), stale).expect("write");
    let err = refused(&[
        "train",
        "--sle-size",
        "3",
        "--out",
        dir.path().to_str().expect("utf-8"),
        "--total-timesteps",
        "100",
        "--quiet",
    ]);
    assert!(
        err.contains("metrics.jsonl") && err.contains("no checkpoint"),
        "the stale file is named: {err}"
    );
    assert_eq!(
        std::fs::read_to_string(dir.path().join("metrics.jsonl")).expect("read"),
        stale,
        "the stale metrics were not appended to"
    );
}

#[test]
fn a_model_run_at_another_sle_size_says_which_size_it_was_trained_for() {
    let args = [
        "eval",
        "--model",
        "models/sle6.safetensors",
        "--sle-size",
        "12",
        "--trials",
        "1",
    ];
    let e = json(&ok(&[&args[..], &["--json"]].concat()));
    assert_eq!(e["model_sle_size"], 6.0, "JSON names the training L: {e}");
    assert!(
        e["warning"].as_str().is_some_and(|w| w.contains("L = 6 m")),
        "JSON warns: {e}"
    );
    let out = tsd(&args);
    assert!(out.status.success(), "served, not refused");
    let text = String::from_utf8_lossy(&out.stdout);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        text.contains("trained for L = 6 m"),
        "the table says it: {text}"
    );
    assert!(err.contains("warning:"), "stderr warns: {err}");
    let same = json(&ok(&[
        "eval",
        "--model",
        "models/sle6.safetensors",
        "--sle-size",
        "6",
        "--trials",
        "1",
        "--json",
    ]));
    assert!(same["warning"].is_null(), "no warning at the model's own L");
}
