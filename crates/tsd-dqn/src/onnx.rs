//! ONNX export of a model's Q-network: a standard ONNX graph (opset [`OPSET`], IR version
//! [`IR_VERSION`]) written with a small hand-written protobuf encoder, no protoc and no ONNX
//! crate.
//!
//! The graph reproduces [`QNetwork::forward`](crate::QNetwork::forward) exactly: input `obs`
//! float32 `[N, obs_dim]` (`N` a dynamic batch), then per layer `Gemm(h, W, b)` with `W` the `[in, out]` weight (the
//! network's own layout, so no transpose) and a `Relu` after every layer but the last; output
//! `q` float32 `[N, n_actions]`. The network applies no normalisation of its own: the scaling
//! of the observation (lidar ranges divided by the maximum range, distances by
//! `distance_scale_m`) is done by the environment, and the graph takes the observation exactly
//! as `tsd_sim::PushEnv::obs` gives it. The model's `metadata_props` say how to build it
//! ([`observation_elements`], `tsd.lidar`), what each output means (`tsd.actions`,
//! `tsd.control_period_s`) and what the model was trained for (`tsd.sle_size_m`,
//! `tsd.preset`); see [`metadata`] for the keys.

use std::path::Path;

use serde_json::json;
use tsd_sim::EnvConfig;

use crate::{DqnError, Model, Result};

/// The ONNX operator set the graph is written for (the default domain).
pub const OPSET: i64 = 13;
/// The ONNX IR version of the file (8: ONNX 1.10+, every onnxruntime since 1.10 loads it).
pub const IR_VERSION: i64 = 8;
/// Name of the graph's input.
pub const INPUT_NAME: &str = "obs";
/// Name of the graph's output.
pub const OUTPUT_NAME: &str = "q";
/// Name of the dynamic batch dimension.
pub const BATCH_DIM: &str = "N";

/// ONNX `TensorProto.DataType.FLOAT`.
const ONNX_FLOAT: i64 = 1;

/// A protobuf message being encoded (wire format: `tag = field << 3 | wire type`, varints,
/// length-delimited strings, bytes and sub-messages).
#[derive(Default)]
struct Msg(Vec<u8>);

impl Msg {
    fn varint(&mut self, mut v: u64) {
        while v >= 0x80 {
            self.0.push((v as u8 & 0x7f) | 0x80);
            v >>= 7;
        }
        self.0.push(v as u8);
    }

    fn tag(&mut self, field: u32, wire: u8) {
        self.varint(u64::from(field) << 3 | u64::from(wire));
    }

    /// An `int64` / `int32` field (wire type 0; negative values as ten-byte varints).
    fn int(&mut self, field: u32, v: i64) -> &mut Self {
        self.tag(field, 0);
        self.varint(v as u64);
        self
    }

    /// A `bytes` field (wire type 2).
    fn bytes(&mut self, field: u32, b: &[u8]) -> &mut Self {
        self.tag(field, 2);
        self.varint(b.len() as u64);
        self.0.extend_from_slice(b);
        self
    }

    /// A `string` field.
    fn string(&mut self, field: u32, s: &str) -> &mut Self {
        self.bytes(field, s.as_bytes())
    }

    /// A sub-message field.
    fn msg(&mut self, field: u32, m: &Msg) -> &mut Self {
        self.bytes(field, &m.0)
    }

    /// A packed `repeated int64` field.
    fn packed_ints(&mut self, field: u32, vs: &[i64]) -> &mut Self {
        let mut body = Msg::default();
        for &v in vs {
            body.varint(v as u64);
        }
        self.bytes(field, &body.0)
    }
}

// Field numbers of onnx.proto (ONNX 1.x; stable since IR version 3).
mod field {
    pub const MODEL_IR_VERSION: u32 = 1;
    pub const MODEL_PRODUCER_NAME: u32 = 2;
    pub const MODEL_PRODUCER_VERSION: u32 = 3;
    pub const MODEL_DOMAIN: u32 = 4;
    pub const MODEL_MODEL_VERSION: u32 = 5;
    pub const MODEL_DOC_STRING: u32 = 6;
    pub const MODEL_GRAPH: u32 = 7;
    pub const MODEL_OPSET_IMPORT: u32 = 8;
    pub const MODEL_METADATA_PROPS: u32 = 14;
    pub const OPSET_DOMAIN: u32 = 1;
    pub const OPSET_VERSION: u32 = 2;
    pub const ENTRY_KEY: u32 = 1;
    pub const ENTRY_VALUE: u32 = 2;
    pub const GRAPH_NODE: u32 = 1;
    pub const GRAPH_NAME: u32 = 2;
    pub const GRAPH_INITIALIZER: u32 = 5;
    pub const GRAPH_DOC_STRING: u32 = 10;
    pub const GRAPH_INPUT: u32 = 11;
    pub const GRAPH_OUTPUT: u32 = 12;
    pub const NODE_INPUT: u32 = 1;
    pub const NODE_OUTPUT: u32 = 2;
    pub const NODE_NAME: u32 = 3;
    pub const NODE_OP_TYPE: u32 = 4;
    pub const TENSOR_DIMS: u32 = 1;
    pub const TENSOR_DATA_TYPE: u32 = 2;
    pub const TENSOR_NAME: u32 = 8;
    pub const TENSOR_RAW_DATA: u32 = 9;
    pub const VALUE_INFO_NAME: u32 = 1;
    pub const VALUE_INFO_TYPE: u32 = 2;
    pub const VALUE_INFO_DOC_STRING: u32 = 3;
    pub const TYPE_TENSOR: u32 = 1;
    pub const TYPE_TENSOR_ELEM_TYPE: u32 = 1;
    pub const TYPE_TENSOR_SHAPE: u32 = 2;
    pub const SHAPE_DIM: u32 = 1;
    pub const DIM_VALUE: u32 = 1;
    pub const DIM_PARAM: u32 = 2;
}

/// A float32 `ValueInfoProto` of shape `[N, width]`.
fn value_info(name: &str, width: usize, doc: &str) -> Msg {
    let mut batch = Msg::default();
    batch.string(field::DIM_PARAM, BATCH_DIM);
    let mut cols = Msg::default();
    cols.int(field::DIM_VALUE, width as i64);
    let mut shape = Msg::default();
    shape
        .msg(field::SHAPE_DIM, &batch)
        .msg(field::SHAPE_DIM, &cols);
    let mut tensor = Msg::default();
    tensor
        .int(field::TYPE_TENSOR_ELEM_TYPE, ONNX_FLOAT)
        .msg(field::TYPE_TENSOR_SHAPE, &shape);
    let mut ty = Msg::default();
    ty.msg(field::TYPE_TENSOR, &tensor);
    let mut vi = Msg::default();
    vi.string(field::VALUE_INFO_NAME, name)
        .msg(field::VALUE_INFO_TYPE, &ty)
        .string(field::VALUE_INFO_DOC_STRING, doc);
    vi
}

/// A float32 initializer (`TensorProto` with little-endian `raw_data`).
fn initializer(name: &str, dims: &[usize], values: &[f32]) -> Msg {
    let dims: Vec<i64> = dims.iter().map(|&d| d as i64).collect();
    let raw: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    let mut t = Msg::default();
    t.packed_ints(field::TENSOR_DIMS, &dims)
        .int(field::TENSOR_DATA_TYPE, ONNX_FLOAT)
        .string(field::TENSOR_NAME, name)
        .bytes(field::TENSOR_RAW_DATA, &raw);
    t
}

fn node(op: &str, name: &str, inputs: &[&str], output: &str) -> Msg {
    let mut n = Msg::default();
    for i in inputs {
        n.string(field::NODE_INPUT, i);
    }
    n.string(field::NODE_OUTPUT, output)
        .string(field::NODE_NAME, name)
        .string(field::NODE_OP_TYPE, op);
    n
}

pub use tsd_sim::obs::{beam_angle_rad, observation_elements, ObsElement};

/// `x` as the `f64` of its shortest decimal form (`0.3f32` → `0.3`, not `0.30000001192092896`),
/// so that JSON built with `json!` reads as the configuration was written.
fn dec(x: f32) -> f64 {
    x.to_string().parse().unwrap_or(f64::from(x))
}

/// The environment configuration a model was trained with (its metadata), else the default.
pub fn env_config_of(model: &Model) -> Result<EnvConfig> {
    match &model.meta.env_config {
        Some(v) => serde_json::from_value(v.clone()).map_err(|e| {
            DqnError::bad_model(
                model_name(model),
                "env_config",
                format!("not a valid environment configuration: {e}"),
            )
        }),
        None => Ok(EnvConfig::default()),
    }
}

fn model_name(model: &Model) -> std::path::PathBuf {
    model
        .path
        .clone()
        .unwrap_or_else(|| "<unsaved model>".into())
}

/// The `metadata_props` of the exported model, `(key, value)` in order; JSON values are
/// marked. Keys: `tsd.version` (the exporting tsd), `tsd.model_version` (the training tsd),
/// `tsd.obs_layout` (the descriptor the model was trained on), `tsd.obs_dim`,
/// `tsd.observation` (JSON: [`observation_elements`]), `tsd.lidar` (JSON: beams, angles,
/// ranges), `tsd.actions` (JSON: index → `v_mps`, `omega_radps`), `tsd.n_actions`,
/// `tsd.control_period_s`, `tsd.sle_size_m`, `tsd.preset`, `tsd.sle_regime` (`empty` or
/// `buildings`),
/// `tsd.distance_scale_m`, `tsd.sizes` (JSON), `tsd.io` (JSON: input and output names),
/// `tsd.env_config` (JSON: the full environment configuration), `tsd.model_meta` (JSON: the
/// model file's own metadata).
pub fn metadata(model: &Model, cfg: &EnvConfig) -> Result<Vec<(String, String)>> {
    let meta = &model.meta;
    let js = |v: serde_json::Value| v.to_string();
    let text = |what: &str, r: serde_json::Result<String>| {
        r.map_err(|e| {
            DqnError::bad_model(model_name(model), what, format!("cannot serialise: {e}"))
        })
    };
    let actions: Vec<serde_json::Value> = meta
        .actions
        .iter()
        .enumerate()
        .map(|(i, (v, w))| json!({"index": i, "v_mps": dec(*v), "omega_radps": dec(*w)}))
        .collect();
    let n = cfg.n_rays;
    let angles: Vec<f64> = (0..n).map(|i| dec(beam_angle_rad(i, n))).collect();
    let mut lidar = json!({
        "n_beams": n,
        "obs_indices": [0, n],
        "angles_rad": angles,
        "angle_min_rad": 0.0,
        "angle_increment_rad": dec(beam_angle_rad(1, n)),
        "direction": "counter-clockwise from the robot's heading (x forward, y left); beam 0 straight ahead; 360 deg",
        "origin": "the robot's centre",
        "max_range_m": dec(cfg.lidar_range_m),
        "min_range_m": dec(cfg.lidar_min_range_m),
        "obs_value": "range_m / max_range_m, the range clamped to [min_range_m, max_range_m]; no return reads as max_range_m",
        "trained_noise_std_m": dec(cfg.lidar_noise_std_m),
    });
    if cfg.lidar_sector_samples > 1 {
        // Trained on binned beams: feed it a real scan binned the same way.
        lidar["sector_samples"] = json!(cfg.lidar_sector_samples);
        lidar["beam_value"] = json!(
            "the minimum range over the beam's sector [angle - increment/2, angle + increment/2) (trained on sector_samples rays per beam, evenly over the sector)"
        );
    }
    // Serialised as text directly: f32 fields print in their shortest form.
    let env_json = text("env_config", serde_json::to_string(cfg))?;
    let meta_json = text("tsd", serde_json::to_string(meta))?;
    let observation = text(
        "obs_layout",
        serde_json::to_string(&observation_elements(cfg)),
    )?;
    Ok(vec![
        ("tsd.version".into(), env!("CARGO_PKG_VERSION").into()),
        ("tsd.model_version".into(), meta.version.clone()),
        ("tsd.obs_layout".into(), meta.obs_layout.clone()),
        ("tsd.obs_dim".into(), meta.obs_dim.to_string()),
        ("tsd.observation".into(), observation),
        ("tsd.lidar".into(), js(lidar)),
        ("tsd.actions".into(), js(json!(actions))),
        ("tsd.n_actions".into(), meta.actions.len().to_string()),
        (
            "tsd.control_period_s".into(),
            cfg.control_period_s.to_string(),
        ),
        ("tsd.sle_size_m".into(), meta.sle_size_m.to_string()),
        ("tsd.preset".into(), meta.preset.clone()),
        ("tsd.sle_regime".into(), cfg.sle_regime.name().to_string()),
        (
            "tsd.distance_scale_m".into(),
            cfg.distance_scale_m.to_string(),
        ),
        ("tsd.sizes".into(), js(json!(meta.sizes))),
        (
            "tsd.io".into(),
            js(json!({
                "input": INPUT_NAME,
                "input_shape": [BATCH_DIM, meta.obs_dim],
                "output": OUTPUT_NAME,
                "output_shape": [BATCH_DIM, meta.actions.len()],
                "greedy_action": "argmax over the last axis of q (ties: the lowest index)",
            })),
        ),
        ("tsd.env_config".into(), env_json),
        ("tsd.model_meta".into(), meta_json),
    ])
}

/// The ONNX file (the bytes of a `ModelProto`) of `model`'s Q-network, with the metadata of
/// [`metadata`] for the environment configuration `cfg` it was trained with.
///
/// Refuses (`BadModel`) a model whose observation layout, dimension or action set differ from
/// `cfg`'s: the metadata would describe an observation the network was not trained on.
pub fn to_onnx(model: &Model, cfg: &EnvConfig) -> Result<Vec<u8>> {
    model.check_compatible(cfg.obs_dim(), &cfg.obs_layout(), &cfg.actions)?;
    let net = &model.network;
    let sizes = net.sizes();
    let mut graph = Msg::default();
    let last = net.n_layers() - 1;
    let mut h = INPUT_NAME.to_string();
    let mut inits = Vec::with_capacity(2 * net.n_layers());
    for i in 0..net.n_layers() {
        let (w, b) = net.layer(i).expect("i < n_layers");
        let (wn, bn) = (format!("layers.{i}.weight"), format!("layers.{i}.bias"));
        inits.push(initializer(&wn, &[sizes[i], sizes[i + 1]], w));
        inits.push(initializer(&bn, &[sizes[i + 1]], b));
        let z = if i == last {
            OUTPUT_NAME.to_string()
        } else {
            format!("layers.{i}.linear")
        };
        graph.msg(
            field::GRAPH_NODE,
            &node("Gemm", &format!("layers.{i}.gemm"), &[&h, &wn, &bn], &z),
        );
        h = z;
        if i != last {
            let a = format!("layers.{i}.relu");
            graph.msg(
                field::GRAPH_NODE,
                &node("Relu", &format!("layers.{i}.relu"), &[&h], &a),
            );
            h = a;
        }
    }
    graph.string(field::GRAPH_NAME, "tsd_qnetwork");
    for t in &inits {
        graph.msg(field::GRAPH_INITIALIZER, t);
    }
    graph.string(
        field::GRAPH_DOC_STRING,
        &format!(
            "tsd Q-network {:?}: Gemm + Relu per hidden layer, a linear output of one Q-value per action",
            sizes
        ),
    );
    graph.msg(
        field::GRAPH_INPUT,
        &value_info(
            INPUT_NAME,
            net.obs_dim(),
            &format!(
                "observation {} (see metadata tsd.observation)",
                cfg.obs_layout()
            ),
        ),
    );
    graph.msg(
        field::GRAPH_OUTPUT,
        &value_info(
            OUTPUT_NAME,
            net.n_actions(),
            "Q-value of each action (see metadata tsd.actions); act with the argmax",
        ),
    );

    let mut opset = Msg::default();
    opset
        .string(field::OPSET_DOMAIN, "")
        .int(field::OPSET_VERSION, OPSET);
    let mut m = Msg::default();
    m.int(field::MODEL_IR_VERSION, IR_VERSION)
        .string(field::MODEL_PRODUCER_NAME, "tsd")
        .string(field::MODEL_PRODUCER_VERSION, env!("CARGO_PKG_VERSION"))
        .string(field::MODEL_DOMAIN, "tsd")
        .int(field::MODEL_MODEL_VERSION, 1)
        .string(
            field::MODEL_DOC_STRING,
            &format!(
                "tsd box-pushing DQN policy for an SLE of {} m (preset {}): q = Q(obs), act with argmax(q)",
                model.meta.sle_size_m, model.meta.preset
            ),
        )
        .msg(field::MODEL_GRAPH, &graph)
        .msg(field::MODEL_OPSET_IMPORT, &opset);
    for (k, v) in metadata(model, cfg)? {
        let mut e = Msg::default();
        e.string(field::ENTRY_KEY, &k)
            .string(field::ENTRY_VALUE, &v);
        m.msg(field::MODEL_METADATA_PROPS, &e);
    }
    Ok(m.0)
}

/// Write `model`'s ONNX file (see [`to_onnx`]) to `path` atomically
/// (`tsd_sim::fsio::write_atomic`; the folder must exist), for the environment configuration
/// of its metadata ([`env_config_of`]).
pub fn export_onnx(model: &Model, path: &Path) -> Result<()> {
    let cfg = env_config_of(model)?;
    let bytes = to_onnx(model, &cfg)?;
    tsd_sim::fsio::write_atomic(path, &bytes).map_err(|e| DqnError::io(path, e))
}

#[cfg(test)]
mod tests {
    //! A minimal protobuf decoder and ONNX evaluator (Gemm, Relu) to check the encoding.

    use super::*;
    use crate::{DqnConfig, ModelMeta, QNetwork};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use std::collections::BTreeMap;

    /// A decoded field: a varint or length-delimited bytes.
    #[derive(Clone, Debug)]
    enum Val {
        Int(u64),
        Bytes(Vec<u8>),
    }

    fn read_varint(b: &[u8], pos: &mut usize) -> u64 {
        let mut v = 0u64;
        let mut shift = 0;
        loop {
            let byte = b[*pos];
            *pos += 1;
            v |= u64::from(byte & 0x7f) << shift;
            if byte & 0x80 == 0 {
                return v;
            }
            shift += 7;
            assert!(shift < 70, "varint too long");
        }
    }

    /// Every field of a message by number, in order.
    fn decode(b: &[u8]) -> BTreeMap<u32, Vec<Val>> {
        let mut out: BTreeMap<u32, Vec<Val>> = BTreeMap::new();
        let mut pos = 0;
        while pos < b.len() {
            let tag = read_varint(b, &mut pos);
            let (fieldno, wire) = ((tag >> 3) as u32, tag & 7);
            let v = match wire {
                0 => Val::Int(read_varint(b, &mut pos)),
                2 => {
                    let n = read_varint(b, &mut pos) as usize;
                    let v = b[pos..pos + n].to_vec();
                    pos += n;
                    Val::Bytes(v)
                }
                w => panic!("field {fieldno}: unexpected wire type {w}"),
            };
            out.entry(fieldno).or_default().push(v);
        }
        assert_eq!(pos, b.len(), "message overran its length");
        out
    }

    fn int(m: &BTreeMap<u32, Vec<Val>>, f: u32) -> i64 {
        match m.get(&f).and_then(|v| v.first()) {
            Some(Val::Int(i)) => *i as i64,
            other => panic!("field {f}: expected a varint, got {other:?}"),
        }
    }

    fn bytes_all(m: &BTreeMap<u32, Vec<Val>>, f: u32) -> Vec<Vec<u8>> {
        m.get(&f)
            .map(|vs| {
                vs.iter()
                    .map(|v| match v {
                        Val::Bytes(b) => b.clone(),
                        Val::Int(_) => panic!("field {f}: expected bytes"),
                    })
                    .collect()
            })
            .unwrap_or_default()
    }

    fn string(m: &BTreeMap<u32, Vec<Val>>, f: u32) -> String {
        let all = bytes_all(m, f);
        String::from_utf8(all.first().cloned().unwrap_or_default()).unwrap()
    }

    fn strings(m: &BTreeMap<u32, Vec<Val>>, f: u32) -> Vec<String> {
        bytes_all(m, f)
            .into_iter()
            .map(|b| String::from_utf8(b).unwrap())
            .collect()
    }

    fn test_model(hidden: &[usize], seed: u64) -> Model {
        test_model_of(&EnvConfig::default(), hidden, seed)
    }

    fn test_model_of(cfg: &EnvConfig, hidden: &[usize], seed: u64) -> Model {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let cfg = cfg.clone();
        let net = QNetwork::new(cfg.obs_dim(), hidden, cfg.n_actions(), &mut rng).unwrap();
        let meta = ModelMeta {
            obs_layout: cfg.obs_layout(),
            obs_dim: cfg.obs_dim(),
            actions: cfg.actions.clone(),
            sle_size_m: 6.0,
            preset: "custom".into(),
            config: DqnConfig::default(),
            seed,
            episodes: 0,
            env_steps: 0,
            eval_success_rate: None,
            test_success_rate: None,
            version: "0.1.0".into(),
            env_config: Some(serde_json::to_value(&cfg).unwrap()),
            sizes: Vec::new(),
            soup_of: Vec::new(),
            interpolation_of: None,
        };
        Model::new(net, meta).unwrap()
    }

    /// `(dims, shape names)` of a ValueInfoProto's tensor type.
    fn shape_of(vi: &[u8]) -> (String, Vec<String>) {
        let vi = decode(vi);
        let ty = decode(&bytes_all(&vi, 2)[0]);
        let tensor = decode(&bytes_all(&ty, 1)[0]);
        assert_eq!(int(&tensor, 1), ONNX_FLOAT, "elem_type float");
        let shape = decode(&bytes_all(&tensor, 2)[0]);
        let dims = bytes_all(&shape, 1)
            .iter()
            .map(|d| {
                let d = decode(d);
                if d.contains_key(&2) {
                    string(&d, 2)
                } else {
                    int(&d, 1).to_string()
                }
            })
            .collect();
        (string(&vi, 1), dims)
    }

    /// Run the decoded graph (Gemm with default attributes, Relu) on `obs` rows.
    fn run_graph(graph: &BTreeMap<u32, Vec<Val>>, obs: &[f32], rows: usize) -> Vec<f32> {
        let mut values: BTreeMap<String, (Vec<usize>, Vec<f32>)> = BTreeMap::new();
        for t in bytes_all(graph, 5) {
            let t = decode(&t);
            let dims_packed = &bytes_all(&t, 1)[0];
            let mut pos = 0;
            let mut dims = Vec::new();
            while pos < dims_packed.len() {
                dims.push(read_varint(dims_packed, &mut pos) as usize);
            }
            assert_eq!(int(&t, 2), ONNX_FLOAT);
            let raw = &bytes_all(&t, 9)[0];
            let data: Vec<f32> = raw
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect();
            assert_eq!(data.len(), dims.iter().product::<usize>());
            values.insert(string(&t, 8), (dims, data));
        }
        let d = obs.len() / rows;
        values.insert(INPUT_NAME.into(), (vec![rows, d], obs.to_vec()));
        for n in bytes_all(graph, 1) {
            let n = decode(&n);
            let ins = strings(&n, 1);
            let out = string(&n, 2);
            let v = match string(&n, 4).as_str() {
                "Gemm" => {
                    assert!(!n.contains_key(&5), "Gemm uses its default attributes");
                    let (ad, a) = &values[&ins[0]];
                    let (bd, b) = &values[&ins[1]];
                    let (cd, c) = &values[&ins[2]];
                    let (m, k, nn) = (ad[0], ad[1], bd[1]);
                    assert_eq!(bd[0], k);
                    assert_eq!(cd, &vec![nn]);
                    let mut y = vec![0.0f32; m * nn];
                    for r in 0..m {
                        for j in 0..nn {
                            let mut s = c[j];
                            for kk in 0..k {
                                s += a[r * k + kk] * b[kk * nn + j];
                            }
                            y[r * nn + j] = s;
                        }
                    }
                    (vec![m, nn], y)
                }
                "Relu" => {
                    let (dims, x) = &values[&ins[0]];
                    (dims.clone(), x.iter().map(|v| v.max(0.0)).collect())
                }
                op => panic!("unexpected op {op}"),
            };
            values.insert(out, v);
        }
        values.remove(OUTPUT_NAME).expect("the graph computes q").1
    }

    #[test]
    fn the_model_proto_has_the_expected_header_fields() {
        let model = test_model(&[16, 8], 1);
        let bytes = to_onnx(&model, &EnvConfig::default()).unwrap();
        let m = decode(&bytes);
        assert_eq!(int(&m, 1), IR_VERSION);
        assert_eq!(string(&m, 2), "tsd");
        let opsets = bytes_all(&m, 8);
        assert_eq!(opsets.len(), 1);
        let op = decode(&opsets[0]);
        assert_eq!(string(&op, 1), "", "the default domain");
        assert_eq!(int(&op, 2), OPSET);
        let graph = decode(&bytes_all(&m, 7)[0]);
        let inputs = bytes_all(&graph, 11);
        let outputs = bytes_all(&graph, 12);
        assert_eq!(
            inputs.len(),
            1,
            "only obs is an input (initializers are not)"
        );
        assert_eq!(
            shape_of(&inputs[0]),
            ("obs".into(), vec!["N".into(), "32".into()])
        );
        assert_eq!(
            shape_of(&outputs[0]),
            ("q".into(), vec!["N".into(), "5".into()])
        );
        let ops: Vec<String> = bytes_all(&graph, 1)
            .iter()
            .map(|n| string(&decode(n), 4))
            .collect();
        assert_eq!(ops, ["Gemm", "Relu", "Gemm", "Relu", "Gemm"]);
        assert_eq!(
            bytes_all(&graph, 5).len(),
            6,
            "a weight and a bias per layer"
        );
    }

    #[test]
    fn a_model_of_layout_v2_exports_the_object_descriptor_in_its_metadata() {
        let mut cfg = EnvConfig::default();
        cfg.physics.object = tsd_sim::ObjectSpec::parse("cylinder:0.4").unwrap();
        cfg.object_descriptor = true;
        let model = test_model_of(&cfg, &[8], 3);
        // A v1 configuration is not this model's.
        assert!(to_onnx(&model, &EnvConfig::default()).is_err());
        let m = decode(&to_onnx(&model, &cfg).unwrap());
        let props: BTreeMap<String, String> = bytes_all(&m, 14)
            .iter()
            .map(|e| {
                let e = decode(e);
                (string(&e, 1), string(&e, 2))
            })
            .collect();
        assert_eq!(props["tsd.obs_layout"], cfg.obs_layout());
        assert!(props["tsd.obs_layout"].starts_with("v2:"));
        assert_eq!(props["tsd.obs_dim"], (cfg.n_rays + 13).to_string());
        let obs: serde_json::Value = serde_json::from_str(&props["tsd.observation"]).unwrap();
        let names: Vec<&str> = obs
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e["name"].as_str().unwrap())
            .collect();
        assert_eq!(names.len(), cfg.n_rays + 13);
        assert_eq!(
            names[cfg.n_rays + 6..],
            [
                "yaw_sym_cos",
                "yaw_sym_sin",
                "object_is_square",
                "object_is_rect",
                "object_is_cylinder",
                "object_length",
                "object_width"
            ]
        );
        let env: EnvConfig = serde_json::from_str(&props["tsd.env_config"]).unwrap();
        assert_eq!(
            env, cfg,
            "the configuration reads back, descriptor and object included"
        );
    }

    #[test]
    fn the_metadata_props_are_key_value_pairs_with_json_where_promised() {
        let model = test_model(&[8], 2);
        let m = decode(&to_onnx(&model, &EnvConfig::default()).unwrap());
        let props: BTreeMap<String, String> = bytes_all(&m, 14)
            .iter()
            .map(|e| {
                let e = decode(e);
                (string(&e, 1), string(&e, 2))
            })
            .collect();
        assert_eq!(props["tsd.version"], env!("CARGO_PKG_VERSION"));
        assert_eq!(props["tsd.obs_layout"], EnvConfig::default().obs_layout());
        assert_eq!(props["tsd.control_period_s"], "0.2");
        assert_eq!(props["tsd.sle_size_m"], "6");
        assert_eq!(props["tsd.preset"], "custom");
        let obs: serde_json::Value = serde_json::from_str(&props["tsd.observation"]).unwrap();
        let obs = obs.as_array().unwrap();
        assert_eq!(obs.len(), 32);
        assert_eq!(obs[0]["name"], "lidar_0");
        assert_eq!(obs[24]["name"], "box_dist");
        assert_eq!(obs[31]["name"], "yaw4_sin");
        let actions: serde_json::Value = serde_json::from_str(&props["tsd.actions"]).unwrap();
        assert_eq!(actions.as_array().unwrap().len(), 5);
        assert!((actions[2]["omega_radps"].as_f64().unwrap() + 1.0).abs() < 1e-6);
        for k in [
            "tsd.lidar",
            "tsd.sizes",
            "tsd.io",
            "tsd.env_config",
            "tsd.model_meta",
        ] {
            serde_json::from_str::<serde_json::Value>(&props[k])
                .unwrap_or_else(|e| panic!("{k} is not JSON: {e}"));
        }
    }

    #[test]
    fn the_decoded_graph_computes_the_networks_q_values() {
        let model = test_model(&[24, 16, 12], 3);
        let graph_bytes = {
            let m = decode(&to_onnx(&model, &EnvConfig::default()).unwrap());
            bytes_all(&m, 7)[0].clone()
        };
        let graph = decode(&graph_bytes);
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let rows = 40;
        let obs: Vec<f32> = (0..rows * 32)
            .map(|_| rng.random_range(-1.0..1.5))
            .collect();
        let q_graph = run_graph(&graph, &obs, rows);
        let mut q_net = vec![0.0; rows * 5];
        model.network.q_values(&obs, &mut q_net).unwrap();
        let worst = q_graph
            .iter()
            .zip(&q_net)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        assert!(worst <= 1e-5, "max |dQ| = {worst}");
    }

    #[test]
    fn negative_and_large_varints_round_trip() {
        let mut m = Msg::default();
        m.int(3, -1).int(4, 300).int(5, i64::MAX);
        let d = decode(&m.0);
        assert_eq!(int(&d, 3), -1);
        assert_eq!(int(&d, 4), 300);
        assert_eq!(int(&d, 5), i64::MAX);
        assert_eq!(m.0[0], 3 << 3, "tag of field 3, wire type 0");
    }

    #[test]
    fn the_described_layout_is_the_environments_observation() {
        // Rebuild the observation from the environment's state by the descriptions of
        // `observation_elements` and compare with what the environment gives.
        let cfg = EnvConfig::default();
        let elems = observation_elements(&cfg);
        assert_eq!(elems.len(), cfg.obs_dim());
        assert!(elems.iter().enumerate().all(|(i, e)| e.index == i));
        let mut env = tsd_sim::PushEnv::sle(6.0, cfg.clone()).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut checked = 0;
        for ep in 0..4 {
            env.reset(ep).unwrap();
            for _ in 0..60 {
                let obs = env.obs().to_vec();
                let info = env.info();
                let ranges = env.lidar_ranges().to_vec();
                for (i, e) in elems.iter().enumerate().take(cfg.n_rays) {
                    assert!((obs[i] - ranges[i] / cfg.lidar_range_m).abs() < 1e-6);
                    assert!(obs[i] >= e.min - 1e-6 && obs[i] <= 1.0 + 1e-6);
                }
                let h = info.robot_heading_rad;
                let to_robot = |v: tsd_sim::Vec2| {
                    let a = v.y.atan2(v.x) - h;
                    (a.cos(), a.sin())
                };
                let rb = info.box_pos - info.robot_pos;
                let bg = info.goal - info.box_pos;
                let (bc, bs) = to_robot(rb);
                let (gc, gs) = to_robot(bg);
                let psi = 4.0 * (info.box_yaw_rad - h);
                let want = [
                    rb.length() / cfg.distance_scale_m,
                    bc,
                    bs,
                    bg.length() / cfg.distance_scale_m,
                    gc,
                    gs,
                    psi.cos(),
                    psi.sin(),
                ];
                let n = cfg.n_rays;
                for (k, w) in want.iter().enumerate() {
                    assert!(
                        (obs[n + k] - w).abs() < 1e-4,
                        "{}: env {} vs description {w}",
                        elems[n + k].name,
                        obs[n + k]
                    );
                }
                checked += 1;
                let r = env.step(rng.random_range(0..cfg.n_actions())).unwrap();
                if r.terminated || r.truncated {
                    break;
                }
            }
        }
        assert!(checked > 50);
    }

    #[test]
    fn a_model_whose_layout_differs_from_the_config_is_refused() {
        let model = test_model(&[8], 6);
        let cfg = EnvConfig {
            lidar_range_m: 5.0,
            ..EnvConfig::default()
        };
        let err = to_onnx(&model, &cfg).unwrap_err();
        assert!(err.to_string().contains("obs_layout"), "{err}");
    }

    #[test]
    fn export_writes_the_file_and_reports_a_missing_folder() {
        let dir = tempfile::tempdir().unwrap();
        let model = test_model(&[8], 7);
        let p = dir.path().join("m.onnx");
        export_onnx(&model, &p).unwrap();
        assert_eq!(
            std::fs::read(&p).unwrap(),
            to_onnx(&model, &EnvConfig::default()).unwrap()
        );
        let bad = dir.path().join("absent").join("m.onnx");
        let err = export_onnx(&model, &bad).unwrap_err();
        assert!(matches!(err, DqnError::Io { .. }), "{err}");
    }
}
