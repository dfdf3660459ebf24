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

fn objects(layout: Option<&str>, draw: Option<&str>) -> run::ObjectArgs {
    run::ObjectArgs {
        obs_layout: layout.map(str::to_string),
        object_draw: draw.map(str::to_string),
        lidar_sector_samples: None,
        reward_turn_in_place: None,
        reward_box_align: None,
        substeps: None,
    }
}

#[test]
fn a_layout_v1_model_fine_tunes_into_a_drawn_objects_run_of_another_robot() {
    let v1 = run::prepare(request(tiny(serde_json::json!({})), Some(3.0), None))
        .unwrap()
        .train(&mut Quiet)
        .unwrap()
        .model;
    assert_eq!(v1.meta.obs_dim, 32);
    let mut tune = request(
        tiny(serde_json::json!({"total_timesteps": 100})),
        None,
        None,
    );
    tune.objects = objects(None, Some("mixed"));
    tune.pair.robot = Some("tb3_burger".into());
    tune.init_model = Some(InitModel {
        model: v1.clone(),
        label: Some("v1".into()),
    });
    let out = run::prepare(tune).unwrap().train(&mut Quiet).unwrap();
    let m = out.model;
    assert_eq!(m.meta.obs_dim, 37);
    assert!(
        m.meta.obs_layout.starts_with("v2:"),
        "{}",
        m.meta.obs_layout
    );
    assert!(
        (m.meta.actions[0].0 - 0.22).abs() < 1e-6,
        "{:?}",
        m.meta.actions
    );
    let env = m.meta.env_config.as_ref().expect("the env is recorded");
    assert!(env["object_draw"].is_object(), "{env}");
    assert_eq!(env["object_descriptor"], true);

    // Layout v1 with a distribution, or a distribution beside a fixed object: refused.
    let dir = tempfile::tempdir().unwrap();
    let folder = dir.path().join("run");
    let mut v1_draw = request(tiny(serde_json::json!({})), Some(3.0), Some(&folder));
    v1_draw.objects = objects(Some("v1"), Some("mixed"));
    assert!(refused(v1_draw).contains("needs observation layout v2"));
    let mut fixed = request(tiny(serde_json::json!({})), Some(3.0), Some(&folder));
    fixed.objects = objects(None, Some("mixed"));
    fixed.pair.object = Some("box:0.5".into());
    assert!(refused(fixed).contains("leave out the fixed object"));
    let mut unknown = request(tiny(serde_json::json!({})), Some(3.0), Some(&folder));
    unknown.objects = objects(Some("v3"), None);
    assert!(refused(unknown).contains("unknown observation layout `v3`"));
    let mut no_dist = request(tiny(serde_json::json!({})), Some(3.0), Some(&folder));
    no_dist.objects = objects(None, Some("boxes"));
    assert!(refused(no_dist).contains("mixed"));
}

#[test]
fn the_widened_network_starts_as_the_v1_model_on_a_square_box() {
    use tsd_sim::{EnvConfig, PushEnv};
    let v1 = run::prepare(request(tiny(serde_json::json!({})), Some(3.0), None))
        .unwrap()
        .train(&mut Quiet)
        .unwrap()
        .model;
    let wide = v1.network.widen_inputs(37).unwrap();
    let mut env1 = PushEnv::sle(3.0, EnvConfig::default()).unwrap();
    let mut env2 = PushEnv::sle(
        3.0,
        EnvConfig {
            object_descriptor: true,
            ..EnvConfig::default()
        },
    )
    .unwrap();
    for seed in 0..5 {
        let o1 = env1.reset(seed).unwrap().to_vec();
        let o2 = env2.reset(seed).unwrap().to_vec();
        assert_eq!(
            &o2[..32],
            &o1[..],
            "v2 keeps v1's elements for a square box"
        );
        let (mut q1, mut q2) = (vec![0.0; 5], vec![0.0; 5]);
        v1.network.q_values(&o1, &mut q1).unwrap();
        wide.q_values(&o2, &mut q2).unwrap();
        assert_eq!(q1, q2);
    }
}
