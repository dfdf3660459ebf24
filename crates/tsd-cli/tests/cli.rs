//! End-to-end tests of the `tsd` binary: every command on tiny inputs, and its errors.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod common;
use common::{repo, tsd};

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
fn decompose_defaults_l_and_d_max_as_eval_does() {
    let plan = json(&ok(&["decompose", "--map", "corridor", "--json"]));
    assert_eq!(
        plan["sle_size_m"].as_f64(),
        Some(12.0),
        "L defaults to 12 m"
    );
    assert_eq!(
        plan["max_subgoal_distance_m"].as_f64(),
        Some(4.0),
        "d_max defaults to min(L/2, 4)"
    );
    let plan = json(&ok(&[
        "decompose",
        "--map",
        "corridor",
        "--sle-size",
        "6",
        "--json",
    ]));
    assert_eq!(
        plan["max_subgoal_distance_m"].as_f64(),
        Some(3.0),
        "d_max follows L"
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
    let timings = json(metrics.lines().last().expect("a metrics line"));
    assert_eq!(
        timings["type"], "timings",
        "the run's last line is its timings"
    );
    let wall = first["timings"]["wall_s"]
        .as_f64()
        .expect("summary timings");
    let parts: f64 = [
        "env_step_s",
        "act_s",
        "replay_push_s",
        "replay_sample_s",
        "update_s",
        "eval_s",
        "checkpoint_s",
        "other_s",
    ]
    .iter()
    .map(|k| timings[*k].as_f64().unwrap_or(-1.0))
    .inspect(|&v| assert!(v >= 0.0, "every part of the timings is measured: {timings}"))
    .sum::<f64>();
    // Overlapped rounds (`async_actor`) run the actor's and the learner's parts side by side:
    // their busy times are replaced by the rounds' wall time.
    let overlap = |k: &str| timings[k].as_f64().unwrap_or(0.0);
    let serial =
        parts - overlap("actor_busy_s") - overlap("learner_busy_s") + overlap("overlapped_s");
    assert!(
        (serial - wall).abs() <= 1e-6 * wall.max(1.0) && timings["update_s"].as_f64() > Some(0.0),
        "the parts add up to the wall time and gradient steps were timed: {timings}"
    );

    let again = fails(&[&base[..], &["--total-timesteps", "1200"]].concat());
    assert!(
        again.contains("--resume"),
        "a second run into the same folder is refused, pointing at --resume: {again}"
    );

    let other_sle: Vec<&str> = base
        .iter()
        .map(|&a| if a == "3" { "4" } else { a })
        .collect();
    let err = fails(&[&other_sle[..], &["--total-timesteps", "2400", "--resume"]].concat());
    assert!(
        err.contains("--sle-size 3, not 4"),
        "a resumed run keeps its SLE: {err}"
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

/// `models/sle6.safetensors` with its metadata changed by `edit` (the JSON of the `tsd` key).
fn model_with_metadata(dir: &Path, name: &str, edit: impl Fn(&mut serde_json::Value)) -> PathBuf {
    let bytes = std::fs::read(repo().join("models/sle6.safetensors")).expect("the shipped model");
    let n = u64::from_le_bytes(bytes[..8].try_into().expect("8 bytes")) as usize;
    let mut header: serde_json::Value = serde_json::from_slice(&bytes[8..8 + n]).expect("header");
    let meta_text = header["__metadata__"]["tsd"]
        .as_str()
        .expect("tsd metadata")
        .to_string();
    let mut meta: serde_json::Value = serde_json::from_str(&meta_text).expect("metadata JSON");
    edit(&mut meta);
    header["__metadata__"]["tsd"] = meta.to_string().into();
    let h = header.to_string().into_bytes();
    let mut out = (h.len() as u64).to_le_bytes().to_vec();
    out.extend_from_slice(&h);
    out.extend_from_slice(&bytes[8 + n..]);
    let path = dir.join(name);
    std::fs::write(&path, out).expect("write model");
    path
}

#[test]
fn every_hostile_input_of_the_corpus_is_refused_with_one_error_line() {
    let dir = tempfile::tempdir().expect("temp dir");
    let tmp = |name: &str| dir.path().join(name).to_str().expect("utf-8").to_string();
    let mut cases: Vec<Vec<String>> = Vec::new();
    let add = |cases: &mut Vec<Vec<String>>, args: &[&str]| {
        cases.push(args.iter().map(|s| s.to_string()).collect())
    };
    let corpus = repo().join("maps/test/corpus");
    let files = |sub: &str, ext: &str| {
        let mut v: Vec<String> = std::fs::read_dir(corpus.join(sub))
            .expect("corpus folder")
            .map(|e| e.expect("entry").path())
            .filter(|p| p.extension().is_some_and(|e| e == ext))
            .map(|p| p.to_str().expect("utf-8").to_string())
            .collect();
        v.sort();
        v
    };
    let decompose = [
        "decompose",
        "--sle-size",
        "8",
        "--max-subgoal-distance",
        "4",
    ];
    // Maps: every invalid test map, an empty file, a folder.
    let mut maps: Vec<String> = std::fs::read_dir(repo().join("maps/test"))
        .expect("maps/test")
        .map(|e| e.expect("entry").path())
        .filter(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with("invalid_"))
        })
        .map(|p| p.to_str().expect("utf-8").to_string())
        .collect();
    maps.sort();
    std::fs::write(tmp("empty.toml"), "").expect("write");
    maps.extend([
        tmp("empty.toml"),
        dir.path().to_str().expect("utf-8").to_string(),
    ]);
    for m in &maps {
        add(&mut cases, &[&decompose[..], &["--map", m]].concat());
    }
    for y in files("ros", "yaml") {
        let out = tmp("imported.toml");
        add(&mut cases, &["import-map", &y, "--out", &out]);
    }
    for c in files("dqn", "toml") {
        let run = tmp("run");
        add(
            &mut cases,
            &[
                "train",
                "--sle-size",
                "3",
                "--config",
                &c,
                "--out",
                &run,
                "--quiet",
            ],
        );
    }
    for c in files("decomp", "toml") {
        add(
            &mut cases,
            &[
                &decompose[..],
                &["--map", "corridor", "--decomp-config", &c],
            ]
            .concat(),
        );
    }
    let one_trial = "eval --map corridor --trials 1 --no-picture --runner-config";
    for c in files("runner", "toml") {
        let args: Vec<&str> = one_trial.split(' ').chain([c.as_str()]).collect();
        add(&mut cases, &args);
    }
    // Damaged models: empty, truncated, the header alone, a folder, text, bad metadata.
    let shipped = std::fs::read(repo().join("models/sle6.safetensors")).expect("model");
    std::fs::write(tmp("empty.safetensors"), b"").expect("write");
    std::fs::write(tmp("half.safetensors"), &shipped[..shipped.len() / 2]).expect("write");
    std::fs::write(tmp("text.safetensors"), b"hello").expect("write");
    let mut models = vec![
        tmp("empty.safetensors"),
        tmp("half.safetensors"),
        tmp("text.safetensors"),
        dir.path().to_str().expect("utf-8").to_string(),
    ];
    type Edit = fn(&mut serde_json::Value);
    let edits: [(&str, Edit); 8] = [
        ("sle_negative", |m| m["sle_size_m"] = (-6.0).into()),
        ("sle_two", |m| m["sle_size_m"] = 2.0.into()),
        ("sle_huge", |m| m["sle_size_m"] = 1e30.into()),
        ("sle_string", |m| m["sle_size_m"] = "six".into()),
        ("max_steps_zero", |m| {
            m["env_config"]["max_steps"] = 0.into()
        }),
        ("period_negative", |m| {
            m["env_config"]["control_period_s"] = (-1.0).into()
        }),
        ("rays_huge", |m| {
            m["env_config"]["n_rays"] = 1_000_000_000.into()
        }),
        ("sizes_overflow", |m| {
            m["sizes"] = serde_json::json!([32, 1u64 << 33, (1u64 << 31) + 5])
        }),
    ];
    for (name, edit) in edits {
        models.push(
            model_with_metadata(dir.path(), &format!("{name}.safetensors"), edit)
                .to_str()
                .expect("utf-8")
                .to_string(),
        );
    }
    for m in &models {
        add(&mut cases, &["eval", "--model", m, "--trials", "2"]);
    }
    // Flags: huge, zero, negative, NaN, overflowing, wrong type.
    let eval_map = [
        "eval",
        "--map",
        "maps/test/room.toml",
        "--sle-size",
        "6",
        "--no-picture",
    ];
    for flags in [
        &["--trials", "18446744073709551615"][..],
        &["--trials", "1000000000000"],
        &["--trials", "0"],
        &["--trials=-3"],
        &["--trials", "two"],
        &["--seed", "18446744073709551615", "--trials", "2"],
        &["--seed", "18446744073709551616"],
        &["--max-subgoal-distance", "1e-30", "--trials", "1"],
        &["--max-subgoal-distance", "NaN", "--trials", "1"],
        &["--sle-size", "inf", "--trials", "1"],
        &["--start", "1e39,1", "--trials", "1"],
        &["--goal", "1,2,3", "--trials", "1"],
        &["--png", "/nonexistent-dir/x.png", "--trials", "1"],
    ] {
        add(&mut cases, &[&eval_map[..], flags].concat());
    }
    for flags in [
        &["--trials", "18446744073709551615"][..],
        &["--trials", "0"],
        &["--seed", "18446744073709551615"],
        &["--sle-size", "-6"],
        &["--sle-size", "0"],
    ] {
        add(&mut cases, &[&["eval"][..], flags].concat());
    }
    for flags in [
        &["--max-subgoal-distance", "1e-30"][..],
        &["--clearance", "1e30"],
        &["--start", "1e30,1e30"],
        &["--out", "/nonexistent-dir/plan.json"],
    ] {
        add(
            &mut cases,
            &[&decompose[..], &["--map", "corridor"], flags].concat(),
        );
    }
    let run = tmp("run2");
    for flags in [
        &["--sle-size", "1e30"][..],
        &["--sle-size", "2"],
        &["--sle-size", "NaN"],
        &["--sle-size", "3", "--preset", "bogus"],
        &[
            "--sle-size",
            "3",
            "--total-timesteps",
            "0",
            "--max-episodes",
            "0",
        ],
        &[
            "--sle-size",
            "3",
            "--model-out",
            "/nonexistent-dir/m.safetensors",
        ],
        &["--sle-size", "3", "--resume"],
    ] {
        add(
            &mut cases,
            &[&["train", "--quiet", "--out", &run][..], flags].concat(),
        );
    }
    for flags in [
        &["soak", "--steps", "0"][..],
        &["soak", "--steps", "18446744073709551615"],
        &["sim", "--n-envs", "0"],
        &["sim", "--n-envs", "1000000000"],
        &["sim", "--single-steps", "0"],
        &["sim", "--rounds", "0"],
        &["sim", "--threads", "100000"],
        &["dqn", "--iters", "0"],
        &["decomp", "--reps", "0"],
    ] {
        add(&mut cases, &[&["bench"][..], flags].concat());
    }
    add(&mut cases, &["reproduce", "--trials", "0"]);
    add(
        &mut cases,
        &[
            "reproduce",
            "--seed",
            "18446744073709551615",
            "--maps",
            "corridor",
        ],
    );
    add(
        &mut cases,
        &["reproduce", "--maps", "no_such_map", "--out", &tmp("rep")],
    );
    add(
        &mut cases,
        &[
            "import-map",
            "maps/ros/turtlebot3_world.yaml",
            "--out",
            &tmp("x.toml"),
            "--start",
            "1e30,1e30",
        ],
    );
    for case in &cases {
        let args: Vec<&str> = case.iter().map(String::as_str).collect();
        refused(&args);
    }
    assert!(cases.len() > 130, "the corpus has {} cases", cases.len());
    assert!(
        !dir.path().join("run").exists(),
        "no refused training made a run folder"
    );
}

#[test]
fn a_building_floor_with_a_door_is_served_at_the_defaults_and_the_paper_pipeline_refuses_it() {
    let out = ok(&[
        "eval",
        "--map",
        "maps/buildings/door080.yaml",
        "--trials",
        "4",
        "--json",
        "--no-picture",
    ]);
    let r = json(&out);
    assert_eq!(r["map"], "door080");
    assert_eq!(r["trials"], 4);
    assert!(
        r["successes"].as_u64().unwrap() >= 3,
        "the building model at the defaults failed a 0.8 m door: {out}"
    );
    let err = fails(&[
        "eval",
        "--map",
        "maps/buildings/door080.yaml",
        "--trials",
        "4",
        "--paper",
        "--no-picture",
    ]);
    assert!(
        err.contains("no path"),
        "the paper's planner passed the door: {err}"
    );
    let plan = json(&ok(&[
        "decompose",
        "--map",
        "maps/buildings/door080.yaml",
        "--sle-size",
        "12",
        "--max-subgoal-distance",
        "4",
        "--json",
    ]));
    let passages = plan["passages"]
        .as_array()
        .expect("passages in the plan's JSON");
    assert!(
        passages
            .iter()
            .any(|p| p["doorway"] == true && p["aligned"] == true),
        "no aligned doorway in {passages:?}"
    );
}

#[test]
fn a_gap_too_narrow_for_the_box_and_a_bad_runner_config_are_refused_clearly() {
    let err = fails(&[
        "eval",
        "--map",
        "maps/buildings/too_narrow.yaml",
        "--trials",
        "2",
    ]);
    assert!(
        err.contains("the box 0.40 × 0.40 m")
            && err.contains("needs a gap of at least 0.70 m")
            && err.contains("the widest way passes about 0.45 m at ("),
        "the object, what it needs and the narrow gap are not named: {err}"
    );
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("runner.toml");
    std::fs::write(&bad, "stall_steps = 0\n").unwrap();
    let err = fails(&[
        "eval",
        "--map",
        "corridor",
        "--trials",
        "2",
        "--no-picture",
        "--runner-config",
        bad.to_str().unwrap(),
    ]);
    assert!(
        err.contains("stall_steps"),
        "a zero stall_steps was accepted: {err}"
    );
}

/// The frames of the GIF at `path`, each composited onto the canvas (palette indices), and
/// the canvas size.
fn gif_frames(path: &Path) -> (Vec<Vec<u8>>, (usize, usize)) {
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::Indexed);
    let file = std::fs::File::open(path).expect("the gif exists");
    let mut d = opts.read_info(file).expect("a gif header");
    let (w, h) = (d.width() as usize, d.height() as usize);
    let mut canvas = vec![0u8; w * h];
    let mut frames = Vec::new();
    while let Some(f) = d.read_next_frame().expect("a frame decodes") {
        let fw = f.width as usize;
        for (i, &px) in f.buffer.iter().enumerate() {
            if Some(px) != f.transparent {
                canvas[(f.top as usize + i / fw) * w + f.left as usize + i % fw] = px;
            }
        }
        frames.push(canvas.clone());
    }
    (frames, (w, h))
}

#[test]
fn eval_gif_replays_trial_zero_and_writes_ceil_steps_over_every_plus_one_frames() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("corridor.gif");
    let p = path.to_str().unwrap();
    let out = ok(&[
        "eval",
        "--map",
        "corridor",
        "--trials",
        "1",
        "--json",
        "--no-picture",
        "--gif",
        p,
        "--gif-every",
        "40",
        "--gif-width",
        "320",
    ]);
    let v = json(&out);
    let steps = v["mean_steps"].as_f64().unwrap() as usize;
    let g = &v["gif"];
    assert_eq!(g["replay_matches_evaluation"], true, "{g}");
    assert_eq!(g["trial"], 0);
    let expected = steps.div_ceil(40) + 1;
    assert_eq!(g["frames"].as_u64(), Some(expected as u64), "{g}");
    let (frames, (w, h)) = gif_frames(&path);
    assert_eq!(frames.len(), expected, "ceil({steps} / 40) + 1 frames");
    assert_eq!((w as u64, h as u64), (320, g["height"].as_u64().unwrap()));
    assert!(
        h > 0 && h < w,
        "the corridor is wider than it is tall: {w}×{h}"
    );
    assert_ne!(frames[0], frames[1], "the robot moves between frames");
    let text = ok(&[
        "eval",
        "--map",
        "corridor",
        "--trials",
        "1",
        "--no-picture",
        "--gif",
        p,
    ]);
    assert!(
        text.contains("the same outcome as in the evaluation"),
        "the output says the replay matched: {text}"
    );
}

#[test]
fn eval_gif_refuses_bad_inputs_before_evaluating() {
    let e = fails(&[
        "eval",
        "--map",
        "corridor",
        "--trials",
        "2",
        "--gif",
        "x.gif",
        "--gif-every",
        "0",
    ]);
    assert!(e.contains("at least 1"), "{e}");
    let e = fails(&[
        "eval",
        "--map",
        "corridor",
        "--trials",
        "2",
        "--gif",
        "x.gif",
        "--gif-trial",
        "2",
    ]);
    assert!(e.contains("--gif-trial 2: there are 2 trials"), "{e}");
    let e = fails(&["eval", "--map", "corridor", "--gif", "no-such-folder/x.gif"]);
    assert!(e.contains("does not exist"), "{e}");
    let e = fails(&["eval", "--map", "corridor", "--gif-trial", "1"]);
    assert!(e.contains("--gif"), "{e}");
}

#[test]
fn decompose_plans_a_floor_too_large_for_one_grid_through_a_080_m_door() {
    use tsd_decomp::{Map, Polygon, Vec2};
    // 260 m x 260 m (27 M cells at 0.05 m, over the one-grid budget), split by a wall whose only
    // opening is a 0.8 m door.
    let mut map = Map::square(260.0);
    map.name = "big_hall".into();
    map.obstacles = vec![
        Polygon::rect(Vec2::new(129.9, 0.3), Vec2::new(130.1, 129.6)),
        Polygon::rect(Vec2::new(129.9, 130.4), Vec2::new(130.1, 259.7)),
    ];
    map.obstacle_names = vec!["wall_south".into(), "wall_north".into()];
    map.validate().expect("the test map is valid");
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("big_hall.toml");
    std::fs::write(&path, map.to_toml_string()).expect("the map is written");
    let plan = json(&ok(&[
        "decompose",
        "--map",
        path.to_str().expect("utf-8 path"),
        "--sle-size",
        "12",
        "--max-subgoal-distance",
        "4",
        "--start",
        "20,40",
        "--goal",
        "240,220",
        "--json",
    ]));
    let length = plan["path_length_m"].as_f64().expect("a path length");
    assert!(
        (250.0..300.0).contains(&length),
        "the path through the door is {length} m"
    );
    let passages = plan["passages"].as_array().expect("passages");
    assert!(
        !passages.is_empty(),
        "the plan names no narrow passage though it goes through the 0.8 m door"
    );
    // And the box is carried through the door on the floor too large for one grid: a 24 m
    // transport across the wall (the simulator holds the whole 260 m floor).
    let report = json(&ok(&[
        "eval",
        "--map",
        path.to_str().expect("utf-8 path"),
        "--start",
        "120,128",
        "--goal",
        "140,134",
        "--trials",
        "2",
        "--json",
    ]));
    assert_eq!(
        report["successes"], 2,
        "both transports through the door succeed: {report}"
    );
}

#[test]
fn soup_averages_compatible_models_and_refuses_others() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("soup.safetensors");
    let out_s = out.to_str().unwrap();
    let report = json(&ok(&[
        "soup",
        "--model",
        "sle6",
        "--model",
        "models/sle6.safetensors",
        "--out",
        out_s,
        "--json",
    ]));
    let members = report["soup_of"].as_array().expect("soup_of");
    assert_eq!(members.len(), 2, "{report}");
    assert_eq!(report["sle_size_m"].as_f64(), Some(6.0));
    // The average of a model with itself acts as the model does.
    let eval3 = |model: &str| {
        json(&ok(&[
            "eval",
            "--sle-size",
            "6",
            "--trials",
            "3",
            "--model",
            model,
            "--json",
        ]))
    };
    let (a, b) = (eval3("sle6"), eval3(out_s));
    assert_eq!(a["successes"], b["successes"]);
    assert_eq!(a["mean_steps"], b["mean_steps"]);
    let err = fails(&["soup", "--model", "sle6", "--model", "sle8", "--out", out_s]);
    assert!(
        err.contains("sle_size_m"),
        "the refusal names the field: {err}"
    );
    let err = fails(&["soup", "--model", "sle6", "--out", out_s]);
    assert!(err.contains("at least two"), "{err}");
    let err = fails(&[
        "soup",
        "--model",
        "sle6",
        "--model",
        "no_such_model",
        "--out",
        out_s,
    ]);
    assert!(err.contains("no model named \"no_such_model\""), "{err}");
    assert!(err.contains("sle6"), "the shipped models are listed: {err}");
}

#[test]
fn interpolate_weighs_a_fine_tune_with_its_base_and_refuses_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("wise.safetensors");
    let out_s = out.to_str().unwrap();
    let args = |alpha: &str, out: &str| {
        [
            "interpolate",
            "--base",
            "buildings12",
            "--fine-tune",
            "buildings_tb3_waffle_pi12",
            "--alpha",
            alpha,
            "--out",
            out,
        ]
        .map(String::from)
    };
    let mut with_json = args("1", out_s).to_vec();
    with_json.push("--json".into());
    let report = json(&ok(&with_json
        .iter()
        .map(String::as_str)
        .collect::<Vec<_>>()));
    let of = &report["interpolation_of"];
    assert_eq!(of["alpha"].as_f64(), Some(1.0), "{report}");
    assert!(
        of["base"]["file"].as_str().unwrap().contains("buildings12"),
        "{report}"
    );
    assert_eq!(
        report["sizes"][0].as_u64(),
        Some(37),
        "the fine-tune's network: {report}"
    );
    // Alpha 1 is the fine-tune: in its SLE it acts as the fine-tune does.
    let eval3 = |model: &str| {
        json(&ok(&[
            "eval",
            "--sle-size",
            "12",
            "--trials",
            "3",
            "--model",
            model,
            "--json",
        ]))
    };
    let (a, b) = (eval3("buildings_tb3_waffle_pi12"), eval3(out_s));
    assert_eq!(a["successes"], b["successes"]);
    assert_eq!(a["mean_steps"], b["mean_steps"]);
    assert_eq!(b["robot"], a["robot"], "the fine-tune's robot: {b}");
    let refused = |args: &[String]| fails(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let err = refused(&args("1.5", out_s));
    assert!(err.contains("alpha") && err.contains("[0, 1]"), "{err}");
    let mut other_side = args("0.5", out_s);
    other_side[2] = "sle6".into();
    let err = refused(&other_side);
    assert!(err.contains("sle_size_m"), "{err}");
    let mut onto_itself = args("0.5", out_s);
    onto_itself[4] = out_s.into();
    let err = refused(&onto_itself);
    assert!(err.contains("itself"), "{err}");
}

/// The fields of a `tsd bench sim --json` report that must be finite and greater than 0.
const SIM_RATES: [&str; 10] = [
    "steps_per_s_single",
    "steps_per_s_batch_1_thread",
    "steps_per_s_batch",
    "steps_per_s_independent",
    "speedup_independent",
    "batch_efficiency",
    "ms_env_build",
    "us_per_reset_median",
    "us_per_reset_mean",
    "us_per_world_rebuild_median",
];

/// `tsd bench sim` with `extra` arguments and the smallest run: 100 steps of one env on one
/// thread, one round, two timed resets.
fn tiny_bench_sim(extra: &[&str]) -> String {
    let mut args = vec!["bench", "sim"];
    args.extend_from_slice(extra);
    args.extend_from_slice(&[
        "--single-steps",
        "100",
        "--batch-steps",
        "100",
        "--n-envs",
        "1",
        "--threads",
        "1",
        "--rounds",
        "1",
        "--resets",
        "2",
    ]);
    ok(&args)
}

#[test]
fn bench_sim_on_a_map_names_the_map_and_reports_its_rates_and_reset_cost() {
    let out = ok(&[
        "bench",
        "sim",
        "--map",
        "maps/test/room.toml",
        "--single-steps",
        "300",
        "--batch-steps",
        "200",
        "--n-envs",
        "2",
        "--threads",
        "2",
        "--rounds",
        "1",
        "--resets",
        "5",
        "--json",
    ]);
    let b = json(&out);
    assert_eq!(b["map"], "room", "the report names the map: {b}");
    assert_eq!(
        b["wall_segments"], 8,
        "the room's square and its pillar have 8 edges: {b}"
    );
    assert_eq!(b["single_steps"], 300, "{b}");
    assert_eq!(b["resets"], 5, "{b}");
    for k in SIM_RATES {
        let v = b[k].as_f64().unwrap_or(f64::NAN);
        assert!(
            v.is_finite() && v > 0.0,
            "{k} = {v} is not a positive figure: {b}"
        );
    }
    assert!(
        b["us_per_reset_max"].as_f64() >= b["us_per_reset_median"].as_f64(),
        "the slowest reset is at least the median: {b}"
    );
    let text = tiny_bench_sim(&["--map", "maps/buildings/door080.yaml"]);
    assert!(
        text.starts_with("map ") && text.contains("wall segments") && text.contains("reset"),
        "the text report names the ROS map and its reset cost: {text}"
    );
}

#[test]
fn bench_sim_without_a_map_still_runs_the_sle() {
    let b = json(&tiny_bench_sim(&["--json"]));
    assert_eq!(b["map"], "sle6", "{b}");
    assert_eq!(b["wall_segments"], 4, "{b}");
}

#[test]
fn bench_soak_on_given_maps_soaks_the_sle_and_those_maps_only() {
    let b = json(&ok(&[
        "bench",
        "soak",
        "--map",
        "maps/test/room.toml",
        "--map",
        "maps/buildings/door080.yaml",
        "--steps",
        "900",
        "--json",
    ]));
    let names: Vec<&str> = b["maps"]
        .as_array()
        .expect("a list of maps")
        .iter()
        .map(|m| m["map"].as_str().unwrap_or(""))
        .collect();
    assert_eq!(names.len(), 3, "the SLE and the two maps: {b}");
    assert_eq!(names[..2], ["sle6", "room"], "{b}");
    assert!(!names[2].is_empty(), "the ROS map is named: {b}");
    assert_eq!(b["steps"], 900, "{b}");
    assert_eq!(b["passed"], true, "{b}");
    for m in b["maps"].as_array().expect("a list of maps") {
        assert_eq!(m["steps"], 300, "an equal share per map: {m}");
        assert!(m["episodes"].as_u64() >= Some(1), "{m}");
        let overlap = m["max_robot_overlap_m"].as_f64().unwrap_or(f64::NAN);
        assert!(overlap.is_finite() && overlap < 0.02, "{m}");
    }
}

#[test]
fn bench_sim_and_soak_refuse_bad_maps_with_one_error_line() {
    let dir = tempfile::tempdir().expect("temp dir");
    let cramped = dir.path().join("cramped.toml");
    std::fs::write(
        &cramped,
        "name = \"cramped\"\nboundary = [[0.0, 0.0], [1.2, 0.0], [1.2, 1.2], [0.0, 1.2]]\n",
    )
    .expect("write the map");
    let cramped = cramped.to_str().expect("utf-8 path");
    let short = [
        "--single-steps",
        "10",
        "--batch-steps",
        "10",
        "--rounds",
        "1",
    ];
    for (args, expect) in [
        (
            vec!["sim", "--map", "/nonexistent/floor.toml"],
            "/nonexistent/floor.toml",
        ),
        (
            vec!["soak", "--map", "/nonexistent/floor.yaml", "--steps", "10"],
            "/nonexistent/floor.yaml",
        ),
        (
            vec!["sim", "--map", "maps/test/invalid_self_intersection.toml"],
            "invalid_self_intersection",
        ),
        (
            vec!["sim", "--map", "no_such_bundled_map"],
            "no_such_bundled_map",
        ),
        (vec!["sim", "--map", cramped], "cramped.toml"),
        (
            vec!["soak", "--map", cramped, "--steps", "10"],
            "cramped.toml",
        ),
        // Once: maps given no steps, reported with 0 steps and "passed".
        (
            vec!["soak", "--map", "corridor", "--map", "maze", "--steps", "2"],
            "fewer than one step for each of the 3 maps",
        ),
    ] {
        let mut all = vec!["bench"];
        all.extend(&args);
        if args[0] == "sim" {
            all.extend(short);
        }
        let err = fails(&all);
        assert!(
            err.starts_with("error: ") && err.trim_end().lines().count() == 1,
            "tsd {all:?}: one error line expected, got {err:?}"
        );
        assert!(err.contains(expect), "tsd {all:?}: {err:?} names {expect}");
        assert!(!err.contains("panicked"), "tsd {all:?} panicked: {err}");
    }
}

#[test]
fn an_output_onto_an_input_or_onto_another_output_is_refused_and_the_input_kept() {
    let dir = tempfile::tempdir().expect("temp dir");
    let copy = |from: &str, name: &str| {
        let p = dir.path().join(name);
        std::fs::copy(repo().join(from), &p).expect("copy");
        p.to_str().expect("utf-8").to_string()
    };
    let map = copy("maps/test/room.toml", "room.toml");
    let yaml = copy("maps/ros/turtlebot3_world.yaml", "tb3.yaml");
    std::fs::copy(
        repo().join("maps/ros/turtlebot3_world.pgm"),
        dir.path().join("turtlebot3_world.pgm"),
    )
    .expect("copy the image");
    let before = |p: &str| std::fs::read(p).expect("read");
    let (map_bytes, yaml_bytes) = (before(&map), before(&yaml));
    let other = dir.path().join("x.svg").to_str().unwrap().to_string();
    let cell = ["--sle-size", "6", "--max-subgoal-distance", "2"];
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["import-map", &yaml, "--out", &yaml], "map_server YAML"),
        (
            [&["decompose", "--map", &map][..], &cell, &["--out", &map]].concat(),
            "map file",
        ),
        (
            [
                &["eval", "--map", &map, "--trials", "1"][..],
                &cell,
                &["--png", &map],
            ]
            .concat(),
            "map file",
        ),
        (
            [
                &["eval", "--map", "corridor", "--trials", "1"][..],
                &["--svg", &other, "--png", &other],
            ]
            .concat(),
            "same file as --svg",
        ),
    ];
    for (args, want) in cases {
        let err = refused(&args);
        assert!(err.contains(want), "{args:?}: {err}");
    }
    assert_eq!(before(&map), map_bytes, "the map file was changed");
    assert_eq!(before(&yaml), yaml_bytes, "the YAML was changed");
    assert!(!Path::new(&other).exists());
}

#[test]
fn a_task_whose_start_is_its_goal_is_planned_and_evaluated_not_a_panic() {
    // Start and goal within 1e-6 m once panicked in the decomposer (`clamp(1, 0)`).
    for goal in ["5,1", "5.0000001,1"] {
        let task = ["--map", "corridor", "--start", "5,1", "--goal", goal];
        let out = ok(&[&["decompose"][..], &task].concat());
        assert!(out.contains("1 sub-goals"), "{out}");
        let trials = ["--trials", "2", "--no-picture", "--json"];
        let eval = json(&ok(&[&["eval"][..], &task, &trials].concat()));
        assert_eq!(eval["successes"], 2, "{eval}");
    }
}

#[cfg(unix)]
#[test]
fn special_files_as_inputs_and_map_only_flags_in_the_sle_are_refused() {
    let dir = tempfile::tempdir().expect("temp dir");
    let run = dir.path().join("run");
    let run = run.to_str().expect("utf-8");
    // `/dev/zero` as a map or config once read until memory ran out.
    for (args, want) in [
        (vec!["eval", "--map", "/dev/zero"], "not a regular file"),
        (
            vec!["decompose", "--map", "/dev/zero"],
            "not a regular file",
        ),
        (
            vec![
                "train",
                "--sle-size",
                "6",
                "--config",
                "/dev/zero",
                "--out",
                run,
            ],
            "not a regular file",
        ),
        (
            vec!["eval", "--sle-size", "6", "--model", "/dev/null"],
            "not a regular file",
        ),
    ] {
        let err = refused(&args);
        assert!(err.contains(want), "{args:?}: {err}");
    }
    assert!(!Path::new(run).exists(), "a refused train made its folder");
    // Flags of a map's evaluation were dropped in silence in the SLE (`--runner` is not one:
    // in the SLE it runs the runner's step rules, tested above).
    for extra in [
        &["--start", "1,1"][..],
        &["--max-subgoal-distance", "2"],
        &["--no-picture"],
    ] {
        let args = [&["eval", "--sle-size", "6", "--trials", "1"][..], extra].concat();
        let out = tsd(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?} was accepted");
    }
}

/// `tsd` run from `cwd` with `$TSD_MODELS_DIR` as given (`None`: unset).
fn tsd_in(bin: &Path, cwd: &Path, models_dir: Option<&Path>, args: &[&str]) -> Output {
    let mut cmd = Command::new(bin);
    cmd.args(args).current_dir(cwd).env_remove("TSD_MODELS_DIR");
    if let Some(d) = models_dir {
        cmd.env("TSD_MODELS_DIR", d);
    }
    cmd.output().expect("the tsd binary runs")
}

/// `tsd eval --map maze --trials 2 --json --no-picture` from `cwd`: its report.
fn eval_maze_from(bin: &Path, cwd: &Path) -> serde_json::Value {
    let args = [
        "eval",
        "--map",
        "maze",
        "--trials",
        "2",
        "--json",
        "--no-picture",
    ];
    let out = tsd_in(bin, cwd, None, &args);
    assert!(
        out.status.success(),
        "tsd {args:?} from {}: {}",
        cwd.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    json(&String::from_utf8_lossy(&out.stdout))
}

#[test]
fn eval_from_a_folder_with_an_unrelated_models_folder_uses_the_built_in_models() {
    let dir = tempfile::tempdir().expect("temp dir");
    let models = dir.path().join("models");
    std::fs::create_dir(&models).expect("mkdir");
    for name in ["sle12", "buildings12"] {
        std::fs::write(models.join(format!("{name}.safetensors")), b"not a model").expect("w");
    }
    let r = eval_maze_from(Path::new(env!("CARGO_BIN_EXE_tsd")), dir.path());
    assert_eq!(r["model"], "<built-in>/buildings12.safetensors", "{r}");
    assert_eq!(r["trials"], 2);
    assert_eq!(
        (r["sle_size"].as_f64(), r["max_subgoal_distance"].as_f64()),
        (Some(12.0), Some(4.0))
    );
    // The working directory's file is used when it is named as a path.
    let out = tsd_in(
        Path::new(env!("CARGO_BIN_EXE_tsd")),
        dir.path(),
        None,
        &[
            "eval",
            "--map",
            "maze",
            "--trials",
            "1",
            "--model",
            "models/sle12.safetensors",
        ],
    );
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("models/sle12.safetensors"), "{err}");
}

#[test]
fn a_copy_of_the_binary_run_away_from_the_checkout_finds_its_models() {
    let bin_dir = tempfile::tempdir().expect("temp dir");
    let bin = bin_dir.path().join("tsd");
    std::fs::copy(env!("CARGO_BIN_EXE_tsd"), &bin).expect("copy the binary");
    let cwd = tempfile::tempdir().expect("temp dir");
    let r = eval_maze_from(&bin, cwd.path());
    assert_eq!(
        r["model"], "<built-in>/buildings12.safetensors",
        "the model comes from the binary, not from the checkout: {r}"
    );
    // No resolver looks at the checkout the binary was built from.
    for dir in [
        "crates/tsd-cli/src",
        "crates/tsd-dqn/src",
        "crates/tsd-py/src",
    ] {
        for e in std::fs::read_dir(repo().join(dir))
            .expect("sources")
            .flatten()
        {
            let text = std::fs::read_to_string(e.path()).unwrap_or_default();
            assert!(
                !text.contains(concat!("env!(\"CARGO_", "MANIFEST_DIR\")")),
                "{} looks for files in the checkout",
                e.path().display()
            );
        }
    }
}

#[test]
fn a_name_is_looked_up_in_tsd_models_dir_then_among_the_built_in_models() {
    let dir = tempfile::tempdir().expect("temp dir");
    std::fs::copy(
        repo().join("models/sle6.safetensors"),
        dir.path().join("mine.safetensors"),
    )
    .expect("copy");
    let bin = Path::new(env!("CARGO_BIN_EXE_tsd"));
    let args = ["eval", "--model", "mine", "--trials", "2", "--json"];
    let out = tsd_in(bin, dir.path(), Some(dir.path()), &args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r = json(&String::from_utf8_lossy(&out.stdout));
    let want = dir.path().join("mine.safetensors");
    assert_eq!(r["model"].as_str(), want.to_str(), "{r}");
    assert_eq!(r["sle_size"], 6.0, "L is the model's own");
    // Without the variable, the name is unknown; the error lists the built-in models.
    let out = tsd_in(bin, dir.path(), None, &args);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no model named \"mine\""), "{err}");
    for name in ["sle6", "sle8", "sle12", "buildings12"] {
        assert!(err.contains(name), "{name} is listed: {err}");
    }
}

#[test]
fn eval_without_tsd_writes_its_own_default_picture() {
    let dir = tempfile::tempdir().expect("temp dir");
    let bin = Path::new(env!("CARGO_BIN_EXE_tsd"));
    let out = tsd_in(
        bin,
        dir.path(),
        None,
        &["eval", "--map", "corridor", "--no-tsd", "--trials", "1"],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("picture: out/eval_corridor_no_tsd.png"),
        "{stdout}"
    );
    assert!(dir.path().join("out/eval_corridor_no_tsd.png").is_file());
    assert!(
        !dir.path().join("out/eval_corridor.png").exists(),
        "the run without TSD took the picture name of the run with it"
    );
}

#[test]
fn eval_help_says_what_the_defaults_and_seeds_are() {
    let help = ok(&["eval", "--help"]);
    assert!(help.contains("Default: buildings<L>"), "{help}");
    assert!(!help.contains("models/sle<L>"), "{help}");
    assert!(!help.contains("which model by default"), "{help}");
    assert!(help.contains("2000000000 + seed + i"), "{help}");
    assert!(help.contains("out/eval_<map>_no_tsd.png"), "{help}");
}

#[test]
fn eval_of_a_named_model_runs_at_its_own_l_and_says_so_in_the_report() {
    let r = json(&ok(&[
        "eval",
        "--map",
        "corridor",
        "--model",
        "sle6",
        "--trials",
        "2",
        "--json",
        "--no-picture",
    ]));
    assert_eq!(
        (r["sle_size"].as_f64(), r["max_subgoal_distance"].as_f64()),
        (Some(6.0), Some(3.0))
    );
    assert_eq!(r["model_sle_size"], 6.0);
    assert!(r["warning"].is_null() && r["picture"].is_null(), "{r}");
    let r = json(&ok(&[
        "eval",
        "--map",
        "corridor",
        "--model",
        "sle6",
        "--sle-size",
        "8",
        "--trials",
        "1",
        "--json",
        "--no-picture",
    ]));
    assert!(
        r["warning"]
            .as_str()
            .is_some_and(|w| w.contains("trained for L = 6 m")),
        "{r}"
    );
}

#[test]
fn eval_in_the_sle_with_a_runner_matches_the_greedy_evaluation_under_the_papers_runner() {
    let base = [
        "eval",
        "--model",
        "buildings_tb3_waffle_pi12",
        "--sle-size",
        "12",
        "--trials",
        "40",
        "--json",
    ];
    let greedy = json(&ok(&base));
    let with = |extra: &[&str]| json(&ok(&[&base[..], extra].concat()));
    let paper = with(&["--runner", "paper"]);
    assert_eq!(paper["runner"], "paper");
    for k in ["successes", "trials", "seed_base"] {
        assert_eq!(
            paper[k], greedy[k],
            "{k}: the paper's runner is the plain episode"
        );
    }
    let steps = |v: &serde_json::Value| v["mean_steps"].as_f64().expect("mean steps");
    assert!(
        (steps(&paper) - steps(&greedy)).abs() < 1e-9,
        "the same steps"
    );
    let buildings = with(&["--runner", "buildings"]);
    assert_eq!(buildings["runner"], "buildings");
    let n = |v: &serde_json::Value, k: &str| v[k].as_u64().expect(k);
    assert_eq!(
        n(&buildings["failures"], "collision") + n(&buildings["failures"], "budget"),
        40 - n(&buildings, "successes"),
        "every failure has its cause: {buildings}"
    );
    assert!(
        n(&buildings["failures"], "collision") <= n(&paper["failures"], "collision"),
        "the safety mask does not add wall touches: {buildings} against {paper}"
    );
    assert!(n(&buildings, "masked_episodes") > 0, "{buildings}");
    // `--gif` replays an episode through the same runner, checked against the evaluation: a
    // failed one when there is one (its cause in the outcome), else the first.
    let failed = buildings["failed_episodes"]
        .as_array()
        .expect("failed episodes");
    let (k, cause) = failed.first().map_or((0, None), |e| {
        (n(e, "episode"), e["failure"].as_str().map(str::to_string))
    });
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("sle.gif");
    let trial = k.to_string();
    let gif = with(&[
        "--runner",
        "buildings",
        "--gif",
        path.to_str().unwrap(),
        "--gif-trial",
        &trial,
    ]);
    let g = &gif["gif"];
    assert_eq!(g["replay_matches_evaluation"], true, "{g}");
    assert_eq!(g["trial"].as_u64(), Some(k), "{g}");
    let outcome = g["outcome"].as_str().expect("outcome");
    match cause {
        Some(c) => assert!(outcome.contains(&c), "{outcome} against {c}"),
        None => assert!(outcome.starts_with("success"), "{outcome}"),
    }
    let (frames, _) = gif_frames(&path);
    assert_eq!(frames.len() as u64, g["frames"].as_u64().unwrap(), "{g}");
}
