//! Shared pieces of the commands: map and model loading, point parsing, output files.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::Args;
use tsd_decomp::{load_ros_map, DecompConfig, Map, RosImportConfig, Vec2};
use tsd_dqn::Model;
use tsd_sim::pair::PairArgs;
use tsd_sim::EnvConfig;

/// `--object`, `--robot` and `--perturb` of `tsd eval` and `tsd train`: the text forms, checked
/// by tsd-sim's one parser ([`PairArgs::resolve`]) as the flags are read, passed down as given.
#[derive(Args, Clone, Debug, Default)]
pub struct PairFlags {
    /// The pushed object: box:SIDE (a square box, e.g. box:0.55), rect:LENGTHxWIDTH (e.g.
    /// rect:0.6x0.3) or cylinder:DIAMETER (e.g. cylinder:0.4), in metres, each with an optional
    /// ,mass=KG,friction=MU (e.g. box:0.5,mass=2.0). Default: the paper's box:0.4 (0.5 kg,
    /// friction 0.5); for `tsd eval`, the model's own.
    #[arg(long, value_name = "SPEC", value_parser = parse_object)]
    pub object: Option<String>,
    /// The robot: a built-in profile (paper, tb3_burger, tb3_waffle_pi; see `tsd robots`) or
    /// a profile file (TOML). Default: paper; for `tsd eval`, the model's own.
    #[arg(long, value_name = "NAME|FILE", value_parser = parse_robot)]
    pub robot: Option<String>,
    /// Sensing and actuation conditions: a named set (none; realistic: lidar noise, lost
    /// returns, jitter, delay, velocity tracking, box-pose noise; mixed: realistic in half of
    /// the episodes, none in the other half, for training) or a TOML file of their fields.
    /// Default: none.
    #[arg(long, value_name = "NAME|FILE", value_parser = parse_perturb)]
    pub perturb: Option<String>,
}

impl PairFlags {
    /// The flags as tsd-sim's [`PairArgs`].
    pub fn args(&self) -> PairArgs {
        PairArgs {
            object: self.object.clone(),
            robot: self.robot.clone(),
            perturb: self.perturb.clone(),
        }
    }
}

/// Check `--object` with tsd-sim's parser; the text as given.
pub fn parse_object(s: &str) -> Result<String, String> {
    check_pair(PairArgs::new(Some(s), None, None))
}

/// Check `--robot` (a profile's name or file) with tsd-sim's resolver; the text as given.
pub fn parse_robot(s: &str) -> Result<String, String> {
    check_pair(PairArgs::new(None, Some(s), None))
}

/// Check `--perturb` (a named set or a file) with tsd-sim's resolver; the text as given.
pub fn parse_perturb(s: &str) -> Result<String, String> {
    check_pair(PairArgs::new(None, None, Some(s)))
}

fn check_pair(args: PairArgs) -> Result<String, String> {
    args.resolve().map_err(|e| e.to_string())?;
    Ok(args
        .object
        .or(args.robot)
        .or(args.perturb)
        .unwrap_or_default())
}

/// Parse `X,Y` (metres).
pub fn parse_point(s: &str) -> Result<Vec2, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 2 {
        return Err(format!("expected X,Y (two numbers in metres), got {s:?}"));
    }
    let x: f32 = parts[0]
        .parse()
        .map_err(|_| format!("x {:?} is not a number", parts[0]))?;
    let y: f32 = parts[1]
        .parse()
        .map_err(|_| format!("y {:?} is not a number", parts[1]))?;
    if !x.is_finite() || !y.is_finite() {
        return Err(format!("the point ({x}, {y}) is not finite"));
    }
    Ok(Vec2::new(x, y))
}

/// Parse a strictly positive, finite number.
pub fn parse_positive(s: &str) -> Result<f32, String> {
    let v: f32 = s.parse().map_err(|_| format!("{s:?} is not a number"))?;
    if !v.is_finite() || v <= 0.0 {
        return Err(format!("{v} must be a finite number greater than 0"));
    }
    Ok(v)
}

/// Parse a trial count: `1..=MAX_TRIALS` (tsd-sim's documented maximum).
pub fn parse_trials(s: &str) -> Result<usize, String> {
    let n: usize = s
        .parse()
        .map_err(|_| format!("{s:?} is not a whole number of trials"))?;
    tsd_sim::check_trials(n, 0).map_err(|e| e.to_string())?;
    Ok(n)
}

/// A map from a bundled name, a TOML file or a ROS map_server YAML file (whose free region
/// is the one holding `start`, when given; else the importer's choice).
pub fn load_map(spec: &str, start: Option<Vec2>) -> Result<Map> {
    let is_yaml = spec.ends_with(".yaml") || spec.ends_with(".yml");
    if is_yaml {
        load_ros_map(Path::new(spec), &RosImportConfig::default(), start)
            .with_context(|| format!("importing the ROS map {spec}"))
    } else {
        Map::resolve(spec).with_context(|| format!("loading map {spec}"))
    }
}

/// A map from a bundled name, a TOML file or a ROS map_server YAML file, with its task:
/// `start`/`goal` override the map's default task (and are required for a YAML map).
pub fn load_map_and_task(
    spec: &str,
    start: Option<Vec2>,
    goal: Option<Vec2>,
) -> Result<(Map, Vec2, Vec2)> {
    let map = load_map(spec, start)?;
    let start = start.or(map.task.map(|t| t.box_start));
    let goal = goal.or(map.task.map(|t| t.goal));
    match (start, goal) {
        (Some(s), Some(g)) => Ok((map, s, g)),
        _ => bail!(
            "map {spec} has no default task: give --start X,Y and --goal X,Y (metres, map frame)"
        ),
    }
}

/// The model a `flag` names, a path or a shipped model's name, with the environment
/// configuration it was trained with, checked against each other (tsd-dqn's one resolver,
/// [`tsd_dqn::resolve`]: the path; or `$TSD_MODELS_DIR/<name>.safetensors`, then the models
/// built into the binary; never the working directory's `models/`).
pub fn load_model(flag: &str, spec: &Path) -> Result<(Model, EnvConfig)> {
    // The error names the model already (`<spec>: …`).
    tsd_dqn::resolve::load_with_env(spec).with_context(|| flag.to_string())
}

/// The model a `flag` names ([`load_model`]) without its environment.
pub fn load_model_arg(flag: &str, spec: &Path) -> Result<Model> {
    tsd_dqn::resolve::load(spec).with_context(|| flag.to_string())
}

/// Check an output file given by `flag` before any work is done: it names a file (not a
/// folder) in a folder that exists. tsd creates output files, never folder trees: a typo in a
/// path is an error, not a new directory.
pub fn check_output_file(flag: &str, path: &Path) -> Result<()> {
    if path.as_os_str().is_empty() || path.file_name().is_none() || path.is_dir() {
        bail!("{flag} {}: not a file path", path.display());
    }
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        if !parent.is_dir() {
            bail!(
                "{flag} {}: the folder {} does not exist (tsd does not create folders for output files)",
                path.display(),
                parent.display()
            );
        }
    }
    Ok(())
}

/// Check a command's output files before any work is done: each as [`check_output_file`],
/// no two naming the same file, and none naming one of its `inputs` (a map, model or config
/// file the command reads; names that are not files, such as a bundled map's, are skipped):
/// writing it would destroy what was read.
pub fn check_outputs(outputs: &[(&str, Option<&Path>)], inputs: &[(&str, &Path)]) -> Result<()> {
    let mut seen: Vec<(&str, PathBuf)> = Vec::new();
    for (flag, path) in outputs {
        let Some(p) = path else { continue };
        check_output_file(flag, p)?;
        let key = file_key(p);
        if let Some((other, _)) = seen.iter().find(|(_, k)| *k == key) {
            bail!(
                "{flag} {}: the same file as {other}: give each output its own path",
                p.display()
            );
        }
        for (what, input) in inputs {
            if input.is_file() && file_key(input) == key {
                bail!(
                    "{flag} {}: is the {what} this command reads: choose another output path",
                    p.display()
                );
            }
        }
        seen.push((flag, key));
    }
    Ok(())
}

/// The file `p` names, links and `..` resolved (for a file yet to be written: its folder's).
fn file_key(p: &Path) -> PathBuf {
    if let Ok(c) = p.canonicalize() {
        return c;
    }
    let dir = p
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    match (dir.canonicalize(), p.file_name()) {
        (Ok(d), Some(name)) => d.join(name),
        _ => p.to_path_buf(),
    }
}

/// Write `bytes` to `path` atomically (the workspace's writer, [`tsd_sim::fsio::write_atomic`]:
/// temporary sibling, fsync, rename, folder fsync); its folder must exist.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    tsd_sim::fsio::write_atomic(path, bytes).with_context(|| format!("writing {}", path.display()))
}

/// The decomposition settings of a TOML file (fields of `DecompConfig`) over `base`, else
/// `base` itself (`DecompConfig::default()` for `tsd eval`, `DecompConfig::paper` for `tsd
/// reproduce`). Unknown keys are refused.
pub fn load_decomp_config(path: Option<&Path>, base: DecompConfig) -> Result<DecompConfig> {
    overlay_toml(path, base, "decomposition config")
}

/// The fields of the TOML file at `path` over those of `base` (`what` names the file in
/// errors: `decomposition config`, `runner config`), else `base` itself. Unknown keys are
/// refused by `T`'s deserialiser.
pub fn overlay_toml<T>(path: Option<&Path>, base: T, what: &str) -> Result<T>
where
    T: serde::Serialize + serde::de::DeserializeOwned,
{
    let Some(path) = path else {
        return Ok(base);
    };
    let text = tsd_sim::fsio::read_regular_to_string(path)
        .with_context(|| format!("reading {what} {}", path.display()))?;
    let over: toml::Table = toml::from_str(&text).map_err(|e| {
        anyhow::anyhow!(
            "{what} {}: {}",
            path.display(),
            tsd_decomp::toml_error_line(&text, &e)
        )
    })?;
    let mut table = toml::Table::try_from(&base).context("serialising the base settings")?;
    table.extend(over);
    table
        .try_into()
        .with_context(|| format!("{what} {}: invalid", path.display()))
}

pub use tsd_sim::fsio::same_file;
