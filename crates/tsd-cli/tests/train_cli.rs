//! `tsd train` through the run driver: a refused initial model or configuration leaves no run
//! folder; the SLE side comes from `--init-model` (or the resumed run) when `--sle-size` is
//! left out, and a side other than theirs is refused.

use std::path::Path;

mod common;
use common::tsd;

fn ok(args: &[&str]) -> serde_json::Value {
    let out = tsd(args);
    assert!(
        out.status.success(),
        "tsd {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("the summary is JSON")
}

/// `args` are refused with a message, and `out` was not made.
fn refused(args: &[&str], out: &Path) -> String {
    let o = tsd(args);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(!o.status.success(), "tsd {args:?} should have failed");
    assert!(
        !err.contains("panicked"),
        "tsd {args:?} panicked instead of refusing: {err}"
    );
    assert!(
        !out.exists(),
        "tsd {args:?} left {} behind: {err}",
        out.display()
    );
    err
}

/// A toy-sized fine-tuning of the shipped 6 m model (its network, the `buildings` preset).
const TINY_FT: &str = "num_envs = 2\nlearning_starts = 100\nbatch_size = 32\nbuffer_size = 2000\n\
    max_episode_steps = 50\neval_every_episodes = 5\neval_episodes = 1\ntest_episodes = 1\n";

fn write(dir: &Path, name: &str, text: &str) -> String {
    let path = dir.join(name);
    std::fs::write(&path, text).expect("write");
    path.to_str().expect("utf-8").to_string()
}

#[test]
fn a_refused_init_model_or_config_leaves_no_run_folder() {
    let dir = tempfile::tempdir().expect("temp dir");
    let run = dir.path().join("run");
    let run_s = run.to_str().expect("utf-8");
    let small = write(dir.path(), "small.toml", "hidden = [8]\n");
    let train = [
        "train",
        "--out",
        run_s,
        "--total-timesteps",
        "100",
        "--quiet",
    ];

    // The network of the model does not fit the configuration's.
    let err = refused(
        &[
            &train[..],
            &[
                "--sle-size",
                "6",
                "--init-model",
                "sle6",
                "--config",
                &small,
            ],
        ]
        .concat(),
        &run,
    );
    assert!(
        err.contains("hidden") && err.contains("initial model"),
        "{err}"
    );
    // The model was trained in another SLE.
    let err = refused(
        &[&train[..], &["--sle-size", "8", "--init-model", "sle6"]].concat(),
        &run,
    );
    assert!(
        err.contains("--sle-size 8 does not match --init-model sle6, trained in an SLE of 6 m"),
        "{err}"
    );
    // Values of the wrong type name their field and the type it expects.
    for (text, want) in [
        ("batch_size = -3\n", "`batch_size` = -3"),
        ("learning_rate = nan\n", "`learning_rate` = NaN"),
        ("hidden = [64, \"x\"]\n", "`hidden`"),
    ] {
        let cfg = write(dir.path(), "bad.toml", text);
        let err = refused(
            &[&train[..], &["--sle-size", "6", "--config", &cfg]].concat(),
            &run,
        );
        assert!(err.contains(want), "{text}: {err}");
    }
    let cfg = write(dir.path(), "bad.toml", "batch_size = -3\n");
    let err = refused(
        &[&train[..], &["--sle-size", "6", "--config", &cfg]].concat(),
        &run,
    );
    assert!(
        err.contains("expected a non-negative integer"),
        "the expected type is named: {err}"
    );
    // Without --sle-size, --init-model or --resume, the side is unknown.
    let err = refused(&train, &run);
    assert!(err.contains("--sle-size is needed"), "{err}");
}

#[test]
fn the_sle_side_of_a_fine_tuning_comes_from_its_init_model_and_of_a_resume_from_its_run() {
    let dir = tempfile::tempdir().expect("temp dir");
    let run = dir.path().join("run");
    let run_s = run.to_str().expect("utf-8");
    let cfg = write(dir.path(), "ft.toml", TINY_FT);
    // The README's command, at a toy budget.
    let base = [
        "train",
        "--preset",
        "buildings",
        "--config",
        &cfg,
        "--seed",
        "1",
    ];
    let first = ok(&[
        &base[..],
        &[
            "--init-model",
            "sle6",
            "--total-timesteps",
            "300",
            "--out",
            run_s,
            "--quiet",
        ],
    ]
    .concat());
    assert_eq!(first["stop_reason"], "budget", "{first}");
    let config = std::fs::read_to_string(run.join("config.toml")).expect("config.toml");
    let config: toml::Value = toml::from_str(&config).expect("TOML");
    assert_eq!(config["sle_size_m"].as_float(), Some(6.0), "{config}");
    assert_eq!(config["init_model"].as_str(), Some("sle6"), "{config}");
    assert_eq!(
        config["env"]["sle_regime"].as_str(),
        Some("buildings"),
        "{config}"
    );
    let model = tsd_dqn::Model::load(&run.join("model.safetensors")).expect("the model");
    assert_eq!(model.meta.sle_size_m, 6.0);

    let resumed = ok(&[
        &base[..],
        &[
            "--total-timesteps",
            "600",
            "--out",
            run_s,
            "--resume",
            "--quiet",
        ],
    ]
    .concat());
    assert!(
        resumed["env_steps"].as_u64() >= Some(600),
        "the resumed run continued at the run's side: {resumed}"
    );
}
