//! The object, the robot and the sensing conditions on the command line: `tsd robots`, and
//! `--object`, `--robot`, `--perturb` on `tsd eval`, `tsd train` and `tsd decompose` (good
//! values reach the report, bad ones are errors naming the flag and the value).

mod common;
use common::tsd;

fn ok(args: &[&str]) -> String {
    let out = tsd(args);
    assert!(
        out.status.success(),
        "tsd {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("utf-8 output")
}

/// The stderr of a run that must fail (non-zero, not a panic).
fn fails(args: &[&str]) -> String {
    let out = tsd(args);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!out.status.success(), "tsd {args:?} should have failed");
    assert!(!err.contains("panicked"), "tsd {args:?} panicked: {err}");
    err
}

fn json(text: &str) -> serde_json::Value {
    serde_json::from_str(text).unwrap_or_else(|e| panic!("not JSON ({e}): {text}"))
}

#[test]
fn robots_lists_the_three_profiles_in_the_table_and_as_json() {
    let table = ok(&["robots"]);
    for name in ["paper", "tb3_burger", "tb3_waffle_pi"] {
        assert!(
            table.lines().any(|l| l.starts_with(&format!("| {name} |"))),
            "{name} missing: {table}"
        );
    }
    assert!(table.contains("0.22 m/s, 2.84 rad/s"), "{table}");
    assert!(table.contains("rect 0.281 × 0.306 m"), "{table}");
    let lines: Vec<serde_json::Value> = ok(&["robots", "--json"]).lines().map(json).collect();
    let names: Vec<&str> = lines.iter().map(|v| v["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["paper", "tb3_burger", "tb3_waffle_pi"]);
    let burger = &lines[1];
    assert_eq!(burger["max_v_mps"], 0.22);
    assert_eq!(
        burger["action_v_mps"], 0.22,
        "the actions are within the limits"
    );
    assert_eq!(burger["lidar"]["model"], "LDS-01");
    assert_eq!(burger["lidar"]["max_range_m"], 3.5);
    assert_eq!(burger["actions"].as_array().unwrap().len(), 5);
    assert_eq!(burger["control_period_s"], 0.2);
    assert_eq!(lines[2]["mass_kg"], 1.8);
}

#[test]
fn bad_object_robot_and_perturb_values_are_errors_naming_the_flag_and_the_value() {
    for (cmd, flag, value, words) in [
        ("eval", "--object", "sphere:0.4", "unknown shape"),
        ("eval", "--object", "box:-0.4", "box:-0.4"),
        ("eval", "--object", "box:0.4,colour=red", "unknown key"),
        ("eval", "--robot", "roomba", "tb3_burger"),
        ("eval", "--robot", "/nonexistent/robot.toml", "cannot read"),
        ("eval", "--perturb", "stormy", "realistic"),
        ("train", "--object", "rect:0.6", "rect:LENGTHxWIDTH"),
        ("train", "--robot", "roomba", "tb3_burger"),
        ("train", "--perturb", "/nonexistent/p.toml", "cannot read"),
        ("decompose", "--object", "cylinder:x", "cylinder:x"),
        ("decompose", "--robot", "roomba", "roomba"),
    ] {
        let mut args = vec![cmd, flag, value];
        if cmd == "decompose" {
            args.extend(["--map", "corridor"]);
        }
        let err = fails(&args);
        assert!(
            err.contains(flag) && err.contains(value) && err.contains(words),
            "tsd {args:?}: {err}"
        );
    }
}

#[test]
fn a_bad_robot_file_names_the_file_and_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("bot.toml");
    std::fs::write(&file, "name = \"bot\"\nmass_kg = 1.0\n").unwrap();
    let f = file.display().to_string();
    let err = fails(&["eval", "--robot", &f]);
    assert!(err.contains("--robot") && err.contains(&f), "{err}");
}

#[test]
fn eval_reports_the_pair_and_warns_when_it_is_not_the_models() {
    let args = [
        "eval",
        "--map",
        "corridor",
        "--trials",
        "2",
        "--no-picture",
        "--json",
    ];
    let plain = json(&ok(&args));
    assert_eq!(plain["object"], "box:0.4,mass=0.5,friction=0.5");
    assert_eq!(
        (&plain["robot"], &plain["perturb"]),
        (&"paper".into(), &"none".into())
    );
    assert!(plain["warning"].is_null(), "{plain}");
    let mut own = args.to_vec();
    own.extend(["--object", "cylinder:0.4", "--robot", "tb3_burger"]);
    // The burger's own model is picked, trained with the burger and cylinders: no warning.
    let r = json(&ok(&own));
    assert!(
        r["model"]
            .as_str()
            .unwrap()
            .contains("buildings_tb3_burger12"),
        "{r}"
    );
    assert!(r["warning"].is_null(), "{r}");
    let mut with = own.clone();
    with.extend(["--perturb", "realistic", "--model", "buildings12"]);
    let r = json(&ok(&with));
    assert_eq!(r["object"], "cylinder:0.4,mass=0.5,friction=0.5");
    assert_eq!(
        (&r["robot"], &r["perturb"]),
        (&"tb3_burger".into(), &"realistic".into())
    );
    let w = r["warning"].as_str().expect("a warning");
    assert!(
        w.contains("cylinder:0.4") && w.contains("tb3_burger"),
        "{w}"
    );
    // The table names the pair too, and the warning goes to stderr.
    let out = tsd(&with[..with.len()]
        .iter()
        .filter(|a| **a != "--json")
        .copied()
        .collect::<Vec<_>>());
    assert!(out.status.success());
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains(
            "object cylinder:0.4,mass=0.5,friction=0.5, robot tb3_burger, sensing realistic"
        ),
        "{stdout}"
    );
    assert!(String::from_utf8_lossy(&out.stderr)
        .contains("warning: the model was trained with the object"));
}

#[test]
fn decompose_keeps_the_clearance_of_a_larger_object() {
    let plan = |extra: &[&str]| {
        let mut args = vec!["decompose", "--map", "simple_polygon", "--json"];
        args.extend(extra);
        json(&ok(&args))
    };
    let paper = plan(&[]);
    assert_eq!(
        paper,
        plan(&["--object", "box:0.4", "--robot", "paper"]),
        "the defaults"
    );
    let big = plan(&["--object", "box:0.6"]);
    assert!(
        big["clearance_m"].as_f64().unwrap() > paper["clearance_m"].as_f64().unwrap(),
        "{} vs {}",
        big["clearance_m"],
        paper["clearance_m"]
    );
}

#[test]
fn train_records_the_pair_in_the_run_folder_and_refuses_it_on_resume() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let o = out.display().to_string();
    let cfg = dir.path().join("tiny.toml");
    std::fs::write(
        &cfg,
        "num_envs = 2\nlearning_starts = 32\nbatch_size = 16\nbuffer_size = 500\n\
         max_episode_steps = 20\neval_every_episodes = 5\neval_episodes = 1\ntest_episodes = 1\n",
    )
    .unwrap();
    let c = cfg.display().to_string();
    ok(&[
        "train",
        "--sle-size",
        "3",
        "--config",
        &c,
        "--total-timesteps",
        "64",
        "--quiet",
        "--out",
        &o,
        "--object",
        "rect:0.6x0.3",
        "--robot",
        "tb3_waffle_pi",
    ]);
    let text = std::fs::read_to_string(out.join("config.toml")).unwrap();
    let config: toml::Value = toml::from_str(&text).unwrap();
    let env = &config["env"];
    let near = |v: &toml::Value, want: f64| (v.as_float().unwrap() - want).abs() < 1e-6;
    let shape = &env["physics"]["object"]["shape"];
    assert!(
        near(&shape["length_m"], 0.6) && near(&shape["width_m"], 0.3),
        "{text}"
    );
    assert!(
        near(&env["actions"][0][0], 0.26),
        "the Waffle Pi's speed: {text}"
    );
    let foot = &env["physics"]["robot_footprint"];
    assert!(
        near(&foot["length_m"], 0.281),
        "the Waffle Pi's footprint: {text}"
    );
    let err = fails(&["train", "--resume", "--out", &o, "--object", "box:0.3"]);
    assert!(
        err.contains("--object") && err.contains("--resume"),
        "{err}"
    );
}
