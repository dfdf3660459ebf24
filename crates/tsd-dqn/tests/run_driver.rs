//! The run driver (`tsd_dqn::run`) of `tsd train` and `tsd.train`: a refused request leaves no
//! run folder, and the SLE side comes from the initial model or the resumed run when it is not
//! given (a mismatch is refused).

use std::path::Path;

use tsd_dqn::run::{self, ArgNames, InitModel, RunError, RunHooks, RunRequest, Settings};
use tsd_dqn::{ConfigLayer, DqnError};

struct Quiet;
impl RunHooks for Quiet {}

/// A toy-sized run in the 3 m SLE (a few hundred steps).
fn tiny(extra: serde_json::Value) -> Settings {
    let mut table = serde_json::json!({
        "num_envs": 2, "hidden": [8], "learning_starts": 50, "batch_size": 16,
        "buffer_size": 500, "max_episode_steps": 30, "eval_every_episodes": 5,
        "eval_episodes": 1, "test_episodes": 1, "total_timesteps": 200,
    });
    for (k, v) in extra.as_object().expect("a table") {
        table[k] = v.clone();
    }
    Settings {
        layer: Some(ConfigLayer::Table {
            table,
            origin: "test".into(),
        }),
        ..Settings::preset("fast")
    }
}

fn request(settings: Settings, sle: Option<f64>, out: Option<&Path>) -> RunRequest {
    RunRequest {
        settings,
        sle_size: sle,
        sle_regime: None,
        pair: Default::default(),
        objects: Default::default(),
        out: out.map(Path::to_path_buf),
        resume: false,
        init_model: None,
        model_out: None,
        stop: None,
        names: ArgNames::CLI,
    }
}

fn refused(req: RunRequest) -> String {
    let out = req.out.clone().expect("the request has a folder");
    let err = match run::prepare(req) {
        Ok(_) => panic!("the request was accepted"),
        Err(e) => e,
    };
    assert!(!out.exists(), "a refused run made its folder: {err}");
    err.to_string()
}

#[test]
fn a_refused_request_leaves_no_run_folder() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let trained = run::prepare(request(tiny(serde_json::json!({})), Some(3.0), None))
        .unwrap()
        .train(&mut Quiet)
        .unwrap()
        .model;
    let init = |label: &str| InitModel {
        model: trained.clone(),
        label: Some(label.into()),
    };

    let err = refused(request(
        tiny(serde_json::json!({"batch_size": -3})),
        Some(3.0),
        Some(&out),
    ));
    assert!(err.contains("`batch_size` = -3"), "{err}");

    let mut other_size = request(tiny(serde_json::json!({})), Some(4.0), Some(&out));
    other_size.init_model = Some(init("m3"));
    let err = refused(other_size);
    assert!(
        err.contains("--sle-size 4 does not match --init-model m3, trained in an SLE of 3 m"),
        "{err}"
    );

    let mut other_net = request(tiny(serde_json::json!({"hidden": [16]})), None, Some(&out));
    other_net.init_model = Some(init("m3"));
    let err = refused(other_net);
    assert!(
        err.contains("hidden") && err.contains("initial model"),
        "{err}"
    );

    let err = refused(request(tiny(serde_json::json!({})), None, Some(&out)));
    assert!(err.contains("--sle-size is needed"), "{err}");

    let mut resume = request(tiny(serde_json::json!({})), Some(3.0), Some(&out));
    resume.resume = true;
    match run::prepare(resume) {
        Err(RunError::NoCheckpoint { message, .. }) => {
            assert!(message.contains("--resume: no checkpoint"), "{message}")
        }
        Err(e) => panic!("expected no checkpoint, got {e}"),
        Ok(_) => panic!("resumed without a checkpoint"),
    }
    assert!(!out.exists());

    let err = refused(request(tiny(serde_json::json!({})), Some(2.0), Some(&out)));
    assert!(err.contains("invalid --sle-size = 2"), "{err}");
    let err = run::prepare(request(
        tiny(serde_json::json!({"learning_rate": 2.0})),
        Some(3.0),
        None,
    ))
    .err()
    .expect("an out-of-range value is refused");
    assert!(
        matches!(&err, RunError::Dqn(DqnError::Config { field, .. }) if field == "learning_rate"),
        "{err}"
    );
}

#[test]
fn the_sle_side_comes_from_the_init_model_or_the_resumed_run() {
    let dir = tempfile::tempdir().unwrap();
    let first = run::prepare(request(tiny(serde_json::json!({})), Some(3.5), None))
        .unwrap()
        .train(&mut Quiet)
        .unwrap();
    assert_eq!(first.model.meta.sle_size_m, 3.5);

    let out = dir.path().join("tuned");
    let mut tune = request(tiny(serde_json::json!({})), None, Some(&out));
    tune.init_model = Some(InitModel {
        model: first.model.clone(),
        label: Some("first".into()),
    });
    let prepared = run::prepare(tune).unwrap();
    assert_eq!(prepared.sle_size(), 3.5, "the initial model's side");
    let tuned = prepared.train(&mut Quiet).unwrap();
    assert_eq!(tuned.model.meta.sle_size_m, 3.5);
    let text = std::fs::read_to_string(out.join("config.toml")).unwrap();
    assert!(
        text.contains("sle_size_m = 3.5") && text.contains("init_model = \"first\""),
        "{text}"
    );

    let mut resume = request(
        tiny(serde_json::json!({"total_timesteps": 400})),
        None,
        Some(&out),
    );
    resume.resume = true;
    let prepared = run::prepare(resume.clone()).unwrap();
    assert_eq!(prepared.sle_size(), 3.5, "the resumed run's side");
    let resumed = prepared.train(&mut Quiet).unwrap();
    assert!(resumed.report.env_steps >= 400 && resumed.report.episodes > 0);

    resume.sle_size = Some(4.0);
    let err = run::prepare(resume).err().expect("another side is refused");
    assert!(
        err.to_string()
            .contains("was trained with --sle-size 3.5, not 4"),
        "{err}"
    );
}
