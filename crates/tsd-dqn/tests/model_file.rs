//! Model files: round trip, metadata, and refusal of files that do not fit.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tsd_dqn::{DqnConfig, DqnError, GreedyPolicy, Model, ModelMeta, QNetwork};
use tsd_sim::Policy;

const ACTIONS: [(f32, f32); 5] = [(0.3, 0.0), (0.3, 1.0), (0.3, -1.0), (0.0, 1.0), (0.0, -1.0)];

fn model() -> Model {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let net = QNetwork::new(32, &[64, 64], 5, &mut rng).unwrap();
    let meta = ModelMeta {
        obs_layout: "lidar24,box3,goal3,yaw2".into(),
        obs_dim: 0,
        actions: ACTIONS.to_vec(),
        sle_size_m: 6.0,
        preset: "paper".into(),
        config: DqnConfig::paper(),
        seed: 7,
        episodes: 2000,
        env_steps: 123_456,
        eval_success_rate: Some(1.0),
        test_success_rate: Some(0.99),
        version: "0.1.0".into(),
        env_config: Some(serde_json::json!({"sle_size_m": 6.0})),
        sizes: vec![],
        soup_of: Vec::new(),
        interpolation_of: None,
    };
    Model::new(net, meta).unwrap()
}

fn obs_rows(n: usize) -> Vec<f32> {
    (0..n * 32)
        .map(|i| ((i * 37) % 101) as f32 / 101.0)
        .collect()
}

#[test]
fn saved_model_loads_with_identical_q_values_and_metadata() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("model.safetensors");
    let mut m = model();
    m.save(&path).unwrap();
    let back = Model::load(&path).unwrap();
    assert_eq!(back.meta, m.meta, "metadata must round-trip");
    assert_eq!(back.meta.sizes, vec![32, 64, 64, 5]);
    let obs = obs_rows(20);
    let (mut qa, mut qb) = (vec![0.0; 100], vec![0.0; 100]);
    m.network.q_values(&obs, &mut qa).unwrap();
    back.network.q_values(&obs, &mut qb).unwrap();
    assert_eq!(qa, qb, "loaded weights must give identical q-values");
    back.check_compatible(32, "lidar24,box3,goal3,yaw2", &ACTIONS)
        .unwrap();
}

#[test]
fn model_header_holds_the_metadata_json_under_tsd() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.safetensors");
    model().save(&path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let (_, meta) = safetensors::SafeTensors::read_metadata(&bytes).unwrap();
    let text = meta.metadata().as_ref().and_then(|m| m.get("tsd")).cloned();
    let json: serde_json::Value = serde_json::from_str(&text.expect("key tsd")).unwrap();
    assert_eq!(json["obs_dim"], 32);
    assert_eq!(json["preset"], "paper");
    assert_eq!(json["config"]["batch_size"], 512);
}

#[test]
fn mismatched_model_is_refused_naming_file_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("l6.safetensors");
    model().save(&path).unwrap();
    let m = Model::load(&path).unwrap();
    let cases = [
        (36, "lidar24,box3,goal3,yaw2", ACTIONS.to_vec(), "obs_dim"),
        (
            32,
            "lidar36,box3,goal3,yaw2",
            ACTIONS.to_vec(),
            "obs_layout",
        ),
        (
            32,
            "lidar24,box3,goal3,yaw2",
            ACTIONS[..4].to_vec(),
            "actions",
        ),
    ];
    for (dim, layout, actions, field) in cases {
        let err = m.check_compatible(dim, layout, &actions).unwrap_err();
        assert!(
            matches!(err, DqnError::BadModel { field: ref f, .. } if f == field),
            "expected a {field} mismatch, got {err}"
        );
        let msg = err.to_string();
        assert!(
            msg.contains("l6.safetensors") && msg.contains(field),
            "unclear error: {msg}"
        );
    }
}

#[test]
fn corrupt_or_missing_model_files_are_errors_not_panics() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nope.safetensors");
    assert!(matches!(Model::load(&missing), Err(DqnError::Io { .. })));
    let junk = dir.path().join("junk.safetensors");
    std::fs::write(&junk, b"definitely not safetensors").unwrap();
    assert!(matches!(
        Model::load(&junk),
        Err(DqnError::Safetensors { .. })
    ));
    // A valid safetensors file without our metadata.
    let plain = dir.path().join("plain.safetensors");
    let data = [0u8; 8];
    let view =
        safetensors::tensor::TensorView::new(safetensors::Dtype::F32, vec![2], &data).unwrap();
    safetensors::serialize_to_file([("x", view)], None, &plain).unwrap();
    let err = Model::load(&plain).unwrap_err();
    assert!(
        matches!(err, DqnError::BadModel { ref field, .. } if field == "tsd"),
        "missing metadata must be reported: {err}"
    );
}

#[test]
fn greedy_policy_batch_agrees_with_single_acts() {
    let m = model();
    let mut p: GreedyPolicy = m.policy();
    let obs = obs_rows(200);
    let mut batch = vec![0usize; 200];
    p.act_batch(&obs, &mut batch);
    for (i, &a) in batch.iter().enumerate() {
        assert_eq!(
            p.act(&obs[i * 32..(i + 1) * 32]),
            a,
            "row {i}: batch and single differ"
        );
    }
    assert_eq!(
        p.act(&[0.0; 3]),
        0,
        "a wrong-length observation must not panic"
    );
}

#[test]
fn a_model_from_bytes_equals_the_model_from_its_file_and_bad_bytes_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.safetensors");
    let mut m = model();
    m.save(&path).unwrap();
    let from_file = Model::load(&path).unwrap();
    let from_bytes = Model::from_bytes(std::fs::read(&path).unwrap(), "<built-in>/m").unwrap();
    assert_eq!(from_file.network.params(), from_bytes.network.params());
    assert_eq!(from_file.meta, from_bytes.meta);
    assert_eq!(
        from_bytes.path.as_deref(),
        Some(std::path::Path::new("<built-in>/m"))
    );
    let err = Model::from_bytes(b"not a model".to_vec(), "<built-in>/junk").unwrap_err();
    assert!(
        err.to_string().contains("<built-in>/junk"),
        "the error does not name the model: {err}"
    );
}

fn model_seeded(seed: u64) -> Model {
    let mut m = model();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    m.network = QNetwork::new(32, &[64, 64], 5, &mut rng).unwrap();
    m.meta.seed = seed;
    m
}

#[test]
fn a_soup_is_the_mean_of_its_members_weights_and_lists_them() {
    let dir = tempfile::tempdir().unwrap();
    let mut members = Vec::new();
    for seed in [1u64, 2, 3] {
        let mut m = model_seeded(seed);
        m.save(&dir.path().join(format!("m{seed}.safetensors")))
            .unwrap();
        members.push(m);
    }
    let mut soup = Model::average(&members).unwrap();
    let n = members[0].network.num_params();
    for i in (0..n).step_by(97) {
        let mean = members.iter().map(|m| m.network.params()[i]).sum::<f32>() / 3.0;
        let got = soup.network.params()[i];
        assert!(
            (got - mean).abs() <= 1e-6 * (1.0 + mean.abs()),
            "parameter {i}: {got} is not the members' mean {mean}"
        );
    }
    assert_eq!(soup.meta.soup_of.len(), 3);
    assert_eq!(
        soup.meta.soup_of.iter().map(|m| m.seed).collect::<Vec<_>>(),
        [1, 2, 3]
    );
    assert!(soup.meta.soup_of[0].file.ends_with("m1.safetensors"));
    assert_eq!(soup.meta.episodes, 3 * members[0].meta.episodes);
    assert_eq!(
        soup.meta.eval_success_rate, None,
        "the soup was not evaluated"
    );
    // The metadata survives a round trip, and a soup of soups lists the original members.
    let path = dir.path().join("soup.safetensors");
    soup.save(&path).unwrap();
    let back = Model::load(&path).unwrap();
    assert_eq!(back.meta, soup.meta);
    let again = Model::average(&[back, members[0].clone()]).unwrap();
    assert_eq!(again.meta.soup_of.len(), 4);
}

#[test]
fn a_soup_of_models_that_differ_is_refused_naming_the_difference() {
    let a = model_seeded(1);
    let mut b = model_seeded(2);
    b.meta.sle_size_m = 8.0;
    let err = Model::average(&[a.clone(), b]).unwrap_err().to_string();
    assert!(err.contains("sle_size_m") && err.contains("8 m"), "{err}");
    let mut c = model_seeded(3);
    c.meta.env_config = Some(serde_json::json!({"sle_size_m": 6.0, "sle_regime": "buildings"}));
    let err = Model::average(&[a.clone(), c]).unwrap_err().to_string();
    assert!(err.contains("env_config.sle_regime"), "{err}");
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let mut d = model();
    d.network = QNetwork::new(32, &[64, 32], 5, &mut rng).unwrap();
    d.meta.sizes = d.network.sizes().to_vec();
    let err = Model::average(&[a.clone(), d]).unwrap_err().to_string();
    assert!(err.contains("sizes"), "{err}");
    let err = Model::average(std::slice::from_ref(&a))
        .unwrap_err()
        .to_string();
    assert!(err.contains("at least two"), "{err}");
    assert!(Model::average(&[]).is_err());
}

#[test]
fn an_interpolation_weighs_the_fine_tune_and_its_widened_base() {
    use std::path::Path;
    // The shipped pair: buildings12 (layout v1, 32 inputs, the paper robot's actions) and the
    // Waffle Pi's fine-tune of it (layout v2, 37 inputs, the Waffle Pi's actions).
    let base = tsd_dqn::resolve::load(Path::new("buildings12")).unwrap();
    let ft = tsd_dqn::resolve::load(Path::new("buildings_tb3_waffle_pi12")).unwrap();
    assert_eq!((base.meta.obs_dim, ft.meta.obs_dim), (32, 37));
    let at = |alpha: f64| tsd_dqn::run::interpolate(&base, &ft, alpha).unwrap();
    let (zero, one, quarter) = (at(0.0), at(1.0), at(0.25));
    assert_eq!(
        one.network.params(),
        ft.network.params(),
        "alpha 1 is the fine-tune"
    );
    assert_eq!(zero.meta.sizes, ft.meta.sizes);
    // Alpha 0 is the base widened: its input weights kept, the descriptor's zero.
    let (b, z) = (base.network.params(), zero.network.params());
    assert_eq!(
        &z[..32 * 256],
        &b[..32 * 256],
        "the base's input weights are kept"
    );
    assert!(
        z[32 * 256..37 * 256].iter().all(|w| *w == 0.0),
        "the descriptor's are zero"
    );
    assert_eq!(
        &z[37 * 256..],
        &b[32 * 256..],
        "the other layers are the base's"
    );
    for i in (0..ft.network.num_params()).step_by(101) {
        let want = 0.25 * f64::from(ft.network.params()[i]) + 0.75 * f64::from(z[i]);
        let got = f64::from(quarter.network.params()[i]);
        assert!(
            (got - want).abs() <= 1e-6 * (1.0 + want.abs()),
            "parameter {i}: {got} ≠ {want}"
        );
    }
    // The result is the fine-tune's model for the fine-tune's environment, and says so.
    assert_eq!(quarter.meta.actions, ft.meta.actions);
    assert_eq!(quarter.meta.env_config, ft.meta.env_config);
    assert_eq!(quarter.meta.eval_success_rate, None, "it was not evaluated");
    let of = quarter
        .meta
        .interpolation_of
        .as_ref()
        .expect("interpolation_of");
    assert_eq!(of.alpha, 0.25);
    assert!(of.base.file.contains("buildings12"), "{}", of.base.file);
    assert!(
        of.fine_tune.file.contains("waffle_pi"),
        "{}",
        of.fine_tune.file
    );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("i.safetensors");
    let mut saved = quarter.clone();
    saved.save(&path).unwrap();
    assert_eq!(
        Model::load(&path).unwrap().meta,
        quarter.meta,
        "the record round-trips"
    );
    // Refused: alpha outside [0, 1], another SLE side, another network.
    for alpha in [-0.1, 1.5, f64::NAN] {
        let err = tsd_dqn::run::interpolate(&base, &ft, alpha)
            .unwrap_err()
            .to_string();
        assert!(err.contains("alpha"), "{err}");
    }
    let sle6 = tsd_dqn::resolve::load(Path::new("sle6")).unwrap();
    let err = tsd_dqn::run::interpolate(&sle6, &ft, 0.5)
        .unwrap_err()
        .to_string();
    assert!(err.contains("sle_size_m"), "{err}");
    let mut narrow = model();
    narrow.meta.sle_size_m = 12.0;
    narrow.meta.obs_layout = base.meta.obs_layout.clone();
    let err = tsd_dqn::run::interpolate(&narrow, &ft, 0.5)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("sizes"),
        "a smaller network is refused by its field: {err}"
    );
    narrow.meta.obs_layout = "lidar24".into();
    let err = tsd_dqn::run::interpolate(&narrow, &ft, 0.5)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("obs_dim"),
        "another observation is refused by its field: {err}"
    );
}
