//! `tsd soup`: the weight average of models fine-tuned from one initial model (a "model
//! soup", `tsd_dqn::Model::average`), e.g. the shipped `buildings12` (models/README.md), and
//! `tsd interpolate`: a fine-tune's weights interpolated with its base's (WiSE-FT,
//! `tsd_dqn::run::interpolate`), e.g. the shipped `buildings_tb3_burger12`.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::Args;
use tsd_dqn::Model;

use crate::common::{check_output_file, load_model_arg, same_file};

/// Arguments of `tsd soup`.
#[derive(Args)]
pub struct SoupArgs {
    /// A member: a .safetensors file or the name of a shipped model; give it two or more
    /// times. The members must share the network, the observation, the actions, the SLE side
    /// and the environment configuration.
    #[arg(long = "model", required = true)]
    models: Vec<PathBuf>,
    /// The model file to write (its folder must exist; an existing file is replaced
    /// atomically; it may not be one of the members).
    #[arg(long)]
    out: PathBuf,
    /// Print one JSON object (the file and its members) instead of the summary.
    #[arg(long)]
    json: bool,
}

/// Load the input models (each with its flag, for the messages), refusing an `out` that is not
/// a file path or is one of them.
fn load_inputs(inputs: &[(&str, &PathBuf)], out: &Path) -> Result<Vec<Model>> {
    check_output_file("--out", out)?;
    let mut models = Vec::with_capacity(inputs.len());
    for (flag, spec) in inputs {
        let model = load_model_arg(flag, spec)?;
        let path = model.path.clone().unwrap_or_else(|| spec.to_path_buf());
        if same_file(&path, out) {
            bail!(
                "--out {} is the {flag} model {} itself: choose another output path",
                out.display(),
                path.display()
            );
        }
        models.push(model);
    }
    Ok(models)
}

/// Run `tsd soup`.
pub fn run(args: &SoupArgs) -> Result<()> {
    let inputs: Vec<_> = args.models.iter().map(|m| ("--model", m)).collect();
    let models = load_inputs(&inputs, &args.out)?;
    let mut soup = Model::average(&models).context("averaging the models")?;
    soup.save(&args.out)
        .with_context(|| format!("writing {}", args.out.display()))?;
    if args.json {
        let out = serde_json::json!({
            "out": args.out.display().to_string(),
            "sizes": soup.meta.sizes,
            "sle_size_m": soup.meta.sle_size_m,
            "preset": soup.meta.preset,
            "soup_of": soup.meta.soup_of,
        });
        println!("{out}");
    } else {
        println!(
            "wrote {}: the average of {} models (L = {} m, layers {:?})",
            args.out.display(),
            soup.meta.soup_of.len(),
            soup.meta.sle_size_m,
            soup.meta.sizes
        );
        for m in &soup.meta.soup_of {
            println!(
                "  {} (preset {}, seed {}, {} episodes, {} env steps, last evaluation {})",
                m.file,
                m.preset,
                m.seed,
                m.episodes,
                m.env_steps,
                m.eval_success_rate
                    .map(|r| format!("{r:.2}"))
                    .unwrap_or_else(|| "none".into())
            );
        }
    }
    Ok(())
}

/// Arguments of `tsd interpolate`.
#[derive(Args)]
pub struct InterpolateArgs {
    /// The model the fine-tune started from (its `--init-model`): a .safetensors file or the
    /// name of a shipped model.
    #[arg(long)]
    base: PathBuf,
    /// The fine-tuned model, whose metadata and environment the result keeps.
    #[arg(long = "fine-tune")]
    fine_tune: PathBuf,
    /// The fine-tune's weight in [0, 1]: the weights are `alpha * fine-tune + (1 - alpha) *
    /// base` (1: the fine-tune, 0: the base in the fine-tune's network).
    #[arg(long)]
    alpha: f64,
    /// The model file to write (its folder must exist; an existing file is replaced
    /// atomically; it may be neither of the two models).
    #[arg(long)]
    out: PathBuf,
    /// Print one JSON object (the file and what it interpolates) instead of the summary.
    #[arg(long)]
    json: bool,
}

/// Run `tsd interpolate`.
pub fn run_interpolate(args: &InterpolateArgs) -> Result<()> {
    let models = load_inputs(
        &[("--base", &args.base), ("--fine-tune", &args.fine_tune)],
        &args.out,
    )?;
    let mut model = tsd_dqn::run::interpolate(&models[0], &models[1], args.alpha)
        .context("interpolating the models")?;
    model
        .save(&args.out)
        .with_context(|| format!("writing {}", args.out.display()))?;
    let of = model
        .meta
        .interpolation_of
        .as_ref()
        .context("the interpolation records its models")?;
    if args.json {
        let out = serde_json::json!({
            "out": args.out.display().to_string(),
            "sizes": model.meta.sizes,
            "sle_size_m": model.meta.sle_size_m,
            "interpolation_of": of,
        });
        println!("{out}");
    } else {
        println!(
            "wrote {}: {} × {} + {} × {} (L = {} m, layers {:?})",
            args.out.display(),
            of.alpha,
            of.fine_tune.file,
            // 1 − 0.7 is 0.30000000000000004 in binary: shown to nine decimals.
            ((1.0 - of.alpha) * 1e9).round() / 1e9,
            of.base.file,
            model.meta.sle_size_m,
            model.meta.sizes
        );
    }
    Ok(())
}
