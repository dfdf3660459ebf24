//! `tsd export`: a model's Q-network as a standard ONNX file (`tsd_dqn::onnx`), for running
//! the policy outside tsd (onnxruntime, a ROS 2 node; see docs/deploy.md).

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Args;
use tsd_dqn::onnx;

use crate::common::{check_output_file, load_model, same_file, write_atomic};

/// Arguments of `tsd export`.
#[derive(Args)]
pub struct ExportArgs {
    /// The model: a path (with a folder or the .safetensors suffix) or the name of a shipped
    /// model (sle6, sle8, sle12, buildings6, buildings8, buildings12), looked up in
    /// $TSD_MODELS_DIR, then among the models built into tsd.
    #[arg(long)]
    model: PathBuf,
    /// The ONNX file to write (its folder must exist; an existing file is replaced atomically).
    #[arg(long)]
    onnx: PathBuf,
    /// Print one JSON object (the file, its size, the graph's shapes) instead of the summary.
    #[arg(long)]
    json: bool,
}

/// Run `tsd export`.
pub fn run(args: &ExportArgs) -> Result<()> {
    check_output_file("--onnx", &args.onnx)?;
    let (model, env) = load_model("--model", &args.model)?;
    let path = model.path.clone().unwrap_or_else(|| args.model.clone());
    if same_file(&path, &args.onnx) {
        bail!(
            "--onnx {} is the model file itself: choose another output path",
            args.onnx.display()
        );
    }
    let bytes = onnx::to_onnx(&model, &env)
        .with_context(|| format!("exporting model {}", path.display()))?;
    write_atomic(&args.onnx, &bytes)?;
    let sizes = &model.meta.sizes;
    if args.json {
        // The metadata's values, JSON where they are JSON (numbers, the action table).
        let props = onnx::metadata(&model, &env)?;
        let prop = |key: &str| -> serde_json::Value {
            let v = props
                .iter()
                .find(|(k, _)| k == key)
                .map(|(_, v)| v.as_str())
                .unwrap_or("null");
            serde_json::from_str(v).unwrap_or_else(|_| serde_json::Value::String(v.into()))
        };
        let out = serde_json::json!({
            "model": path.display().to_string(),
            "onnx": args.onnx.display().to_string(),
            "bytes": bytes.len(),
            "opset": onnx::OPSET,
            "ir_version": onnx::IR_VERSION,
            "input": {"name": onnx::INPUT_NAME, "shape": [onnx::BATCH_DIM, model.meta.obs_dim]},
            "output": {"name": onnx::OUTPUT_NAME, "shape": [onnx::BATCH_DIM, model.meta.actions.len()]},
            "sizes": sizes,
            "obs_layout": model.meta.obs_layout,
            "actions": prop("tsd.actions"),
            "control_period_s": prop("tsd.control_period_s"),
            "sle_size_m": model.meta.sle_size_m,
            "preset": model.meta.preset,
        });
        println!("{out}");
    } else {
        println!(
            "wrote {} ({} bytes): ONNX opset {}, IR {}, {} [{}, {}] -> {} [{}, {}], layers {:?}",
            args.onnx.display(),
            bytes.len(),
            onnx::OPSET,
            onnx::IR_VERSION,
            onnx::INPUT_NAME,
            onnx::BATCH_DIM,
            model.meta.obs_dim,
            onnx::OUTPUT_NAME,
            onnx::BATCH_DIM,
            model.meta.actions.len(),
            sizes
        );
        println!(
            "model {} (L = {} m, preset {}), observation {}, control period {} s",
            path.display(),
            model.meta.sle_size_m,
            model.meta.preset,
            model.meta.obs_layout,
            env.control_period_s
        );
    }
    Ok(())
}
