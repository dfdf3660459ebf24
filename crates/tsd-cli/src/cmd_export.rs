//! `tsd export`: a model's Q-network as a standard ONNX file (`tsd_dqn::onnx`), for running
//! the policy outside tsd (onnxruntime, a ROS 2 node; see docs/deploy.md).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::Args;
use tsd_dqn::onnx;

use crate::common::{check_output_file, load_model, models_dir, write_atomic};

/// Arguments of `tsd export`.
#[derive(Args)]
pub struct ExportArgs {
    /// The model: a .safetensors file, or the name of a shipped model (sle6, sle8, sle12,
    /// buildings6, buildings8, buildings12: models/<NAME>.safetensors).
    #[arg(long)]
    model: PathBuf,
    /// The ONNX file to write (its folder must exist; an existing file is replaced atomically).
    #[arg(long)]
    onnx: PathBuf,
    /// Print one JSON object (the file, its size, the graph's shapes) instead of the summary.
    #[arg(long)]
    json: bool,
}

/// The model file of a `--model` value: an existing path as is; a bare name (`sle6`) as
/// `models/<NAME>.safetensors`.
fn resolve_model(spec: &Path) -> PathBuf {
    if spec.exists() {
        return spec.to_path_buf();
    }
    let text = spec.to_string_lossy();
    let bare = !text.contains(['/', '\\']) && spec.extension().is_none();
    if bare {
        let shipped = models_dir().join(format!("{text}.safetensors"));
        if shipped.is_file() {
            return shipped;
        }
    }
    spec.to_path_buf()
}

/// Run `tsd export`.
pub fn run(args: &ExportArgs) -> Result<()> {
    check_output_file("--onnx", &args.onnx)?;
    let path = resolve_model(&args.model);
    if !path.exists() {
        bail!(
            "--model {}: no such model file (give a .safetensors file or the name of a model in {}: {})",
            args.model.display(),
            models_dir().display(),
            shipped_names().join(", ")
        );
    }
    if path.is_dir() {
        bail!("--model {}: a folder, not a model file", path.display());
    }
    if same_file(&path, &args.onnx) {
        bail!(
            "--onnx {} is the model file itself: choose another output path",
            args.onnx.display()
        );
    }
    let (model, env) = load_model(Some(&path), 0.0)?;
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

/// The names of the models in [`models_dir`] (`sle6`, …), sorted.
fn shipped_names() -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(models_dir())
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().to_string();
            name.strip_suffix(".safetensors").map(str::to_string)
        })
        .collect();
    names.sort();
    names
}

/// Whether `a` and `b` name the same existing file.
fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}
