//! The model resolver of both front ends (`tsd … --model`, `tsd.Policy.load`, `model=`).
//!
//! A model argument is either a **path** or a **name**:
//! - a path has a path separator (`/`, or `\` too on Windows) or ends in `.safetensors`
//!   (`./m.safetensors`, `runs/x/model.safetensors`, `m.safetensors`): that file, nothing else;
//! - anything else is a name (`sle6`, `buildings12`): `$TSD_MODELS_DIR/<name>.safetensors`
//!   when the variable is set and that file exists, else the model of that name built into the
//!   binary or the extension (the repository's `models/*.safetensors` at build time, see
//!   build.rs).
//!
//! The working directory is never searched: a `models/` folder beside the caller is not taken
//! for the shipped models (give `models/sle6.safetensors`, a path, to use one of its files).

use std::path::{Path, PathBuf};

use tsd_sim::EnvConfig;

use crate::{DqnError, Model, Result};

/// The environment variable naming a folder of models, looked in for a name before the
/// built-in models.
pub const MODELS_DIR_VAR: &str = "TSD_MODELS_DIR";

mod embedded {
    include!(concat!(env!("OUT_DIR"), "/embedded_models.rs"));
}

/// The models built in at build time: `(name, safetensors bytes)`, sorted by name.
pub fn built_in() -> &'static [(&'static str, &'static [u8])] {
    embedded::EMBEDDED_MODELS
}

/// The names of the built-in models (`sle6`, `buildings12`, …), sorted.
pub fn built_in_names() -> Vec<&'static str> {
    built_in().iter().map(|(n, _)| *n).collect()
}

/// The path a built-in model is known by (its [`Model::path`] and in messages):
/// `<built-in>/NAME.safetensors`.
pub fn built_in_path(name: &str) -> PathBuf {
    PathBuf::from(format!("<built-in>/{name}.safetensors"))
}

/// Where a model argument leads.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ModelSource {
    /// A file on disk (a path given, or a name found in `$TSD_MODELS_DIR`).
    File(PathBuf),
    /// A model built in: its name and bytes.
    BuiltIn(&'static str, &'static [u8]),
}

impl ModelSource {
    /// The path the model is known by: the file, or `<built-in>/NAME.safetensors`.
    pub fn path(&self) -> PathBuf {
        match self {
            ModelSource::File(p) => p.clone(),
            ModelSource::BuiltIn(name, _) => built_in_path(name),
        }
    }

    /// Load the model.
    pub fn load(&self) -> Result<Model> {
        match self {
            ModelSource::File(p) => Model::load(p),
            ModelSource::BuiltIn(name, bytes) => {
                Model::from_bytes(bytes.to_vec(), &built_in_path(name).to_string_lossy())
            }
        }
    }
}

/// Whether a model argument is a path (a separator, or the `.safetensors` suffix) rather than
/// a name.
pub fn is_path(spec: &Path) -> bool {
    let text = spec.to_string_lossy();
    text.chars().any(std::path::is_separator) || text.ends_with(".safetensors")
}

/// Resolve a model argument (see the module's documentation), with `$TSD_MODELS_DIR` as the
/// environment gives it. A missing file or unknown name is [`DqnError::Io`] of kind
/// `NotFound` whose message lists the models there are; a folder or special file is
/// [`DqnError::Safetensors`] (there, but not a model file).
pub fn resolve(spec: &Path) -> Result<ModelSource> {
    resolve_in(
        spec,
        std::env::var_os(MODELS_DIR_VAR)
            .map(PathBuf::from)
            .as_deref(),
    )
}

/// [`resolve`] with `models_dir` standing for `$TSD_MODELS_DIR` (`None`: unset).
pub fn resolve_in(spec: &Path, models_dir: Option<&Path>) -> Result<ModelSource> {
    if is_path(spec) {
        return existing_file(spec).map(ModelSource::File);
    }
    let name = spec.to_string_lossy();
    if name.is_empty() {
        return Err(not_found(spec, "an empty model name".into()));
    }
    if let Some(dir) = models_dir.filter(|d| !d.as_os_str().is_empty()) {
        let p = dir.join(format!("{name}.safetensors"));
        if p.exists() {
            return existing_file(&p).map(ModelSource::File);
        }
    }
    if let Some((n, bytes)) = built_in().iter().find(|(n, _)| *n == name) {
        return Ok(ModelSource::BuiltIn(n, bytes));
    }
    // The `any` family's names (`tsd eval --models any`) are not shipped: say how to get one.
    let hint = if name.starts_with("any_") {
        format!(
            "; the `any` family is not shipped with tsd: train one with the recipe in models/README.md (\"The any family\") and put it in $TSD_MODELS_DIR as {name}.safetensors"
        )
    } else {
        String::new()
    };
    Err(not_found(
        spec,
        format!(
            "no model named {name:?}: {}{hint}",
            known_models(models_dir)
        ),
    ))
}

/// Resolve and load a model argument ([`resolve`], [`ModelSource::load`]).
pub fn load(spec: &Path) -> Result<Model> {
    resolve(spec)?.load()
}

/// Resolve and load a model argument with the environment configuration it was trained with,
/// checked against each other ([`env_config_of`]).
pub fn load_with_env(spec: &Path) -> Result<(Model, EnvConfig)> {
    let model = load(spec)?;
    let env = env_config_of(&model)?;
    Ok((model, env))
}

/// The environment configuration `model` was trained with (its metadata's `env_config`, else
/// the default), checked to fit the model's observation and actions.
pub fn env_config_of(model: &Model) -> Result<EnvConfig> {
    let path = model
        .path
        .clone()
        .unwrap_or_else(|| PathBuf::from("<model>"));
    let cfg: EnvConfig = match &model.meta.env_config {
        Some(v) => serde_json::from_value(v.clone()).map_err(|e| {
            DqnError::bad_model(
                &path,
                "env_config",
                format!("not a valid environment configuration: {e}"),
            )
        })?,
        None => EnvConfig::default(),
    };
    model.check_compatible(cfg.obs_dim(), &cfg.obs_layout(), &cfg.actions)?;
    Ok(cfg)
}

/// The built-in models, as a message lists them.
fn built_in_list() -> String {
    let built = built_in_names();
    if built.is_empty() {
        "none (this build had no models/ folder)".to_string()
    } else {
        built.join(", ")
    }
}

/// What a caller could have named: the built-in models and those in `models_dir`.
fn known_models(models_dir: Option<&Path>) -> String {
    let mut text = format!("the built-in models are {}", built_in_list());
    match models_dir {
        Some(dir) => {
            let mut names: Vec<String> = std::fs::read_dir(dir)
                .into_iter()
                .flatten()
                .flatten()
                .filter_map(|e| {
                    let n = e.file_name().to_string_lossy().to_string();
                    n.strip_suffix(".safetensors").map(str::to_string)
                })
                .collect();
            names.sort();
            let list = if names.is_empty() {
                "none".to_string()
            } else {
                names.join(", ")
            };
            text.push_str(&format!("; in {MODELS_DIR_VAR}={}: {list}", dir.display()));
        }
        None => text.push_str(&format!("; {MODELS_DIR_VAR} is not set")),
    }
    text.push_str(
        "; a file is given by a path (with a folder, e.g. ./model.safetensors, or the .safetensors suffix)",
    );
    text
}

/// `path` if it is a regular file (links followed); else an error saying what it is.
fn existing_file(path: &Path) -> Result<PathBuf> {
    match std::fs::metadata(path) {
        Ok(m) if m.is_file() => Ok(path.to_path_buf()),
        Ok(_) => Err(DqnError::Safetensors {
            path: path.to_path_buf(),
            problem:
                "exists but is not a model file: not a regular file (a folder or a special file)"
                    .into(),
        }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Err(not_found(
            path,
            format!(
                "no such model file (the built-in models, given by name, are {})",
                built_in_list()
            ),
        )),
        Err(e) => Err(DqnError::io(path, e)),
    }
}

fn not_found(spec: &Path, message: String) -> DqnError {
    DqnError::io(
        spec,
        std::io::Error::new(std::io::ErrorKind::NotFound, message),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_robot_building_model_is_built_in_and_was_trained_with_its_robot_and_side() {
        for (robot, sides) in tsd_sim::cell::ROBOT_BUILDINGS_MODELS {
            for l in *sides {
                let name = format!("buildings_{robot}{}", l.round() as i64);
                let source = resolve_in(Path::new(&name), None).expect("built in");
                assert!(matches!(source, ModelSource::BuiltIn(..)), "{name}");
                let model = source.load().expect("loads");
                let env = env_config_of(&model).expect("its environment");
                let mut want = EnvConfig::default();
                tsd_sim::Pair::resolve(None, Some(robot), None)
                    .expect("a built-in robot")
                    .apply_env(&mut want);
                assert_eq!(
                    env.physics.robot_footprint, want.physics.robot_footprint,
                    "{name}"
                );
                assert_eq!(env.actions, want.actions, "{name}");
                assert_eq!(model.meta.sle_size_m, *l, "{name}");
                assert!(env.object_descriptor, "{name}: layout v2");
            }
        }
    }

    #[test]
    fn paths_have_a_separator_or_the_suffix_and_names_have_neither() {
        for p in [
            "./m",
            "runs/x/model.safetensors",
            "m.safetensors",
            "/abs/sle6",
        ] {
            assert!(is_path(Path::new(p)), "{p} is a path");
        }
        for n in ["sle6", "buildings12", "my-model.v2"] {
            assert!(!is_path(Path::new(n)), "{n} is a name");
        }
    }

    #[test]
    fn a_name_is_looked_up_in_the_models_dir_before_the_built_in_models() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("mine.safetensors");
        std::fs::write(&p, b"x").unwrap();
        assert_eq!(
            resolve_in(Path::new("mine"), Some(dir.path())).unwrap(),
            ModelSource::File(p)
        );
        if let Some((name, _)) = built_in().first() {
            std::fs::write(dir.path().join(format!("{name}.safetensors")), b"y").unwrap();
            assert_eq!(
                resolve_in(Path::new(name), Some(dir.path())).unwrap(),
                ModelSource::File(dir.path().join(format!("{name}.safetensors"))),
                "$TSD_MODELS_DIR comes before the built-in models"
            );
            assert!(matches!(
                resolve_in(Path::new(name), None).unwrap(),
                ModelSource::BuiltIn(..)
            ));
        }
    }

    #[test]
    fn the_working_directory_is_never_searched_for_a_name() {
        // A name that is also a file in the working directory (the crate's folder under
        // `cargo test`) is still a name.
        let e = resolve_in(Path::new("Cargo.toml"), None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("no model named \"Cargo.toml\""), "{e}");
        assert!(e.contains("the built-in models are"), "{e}");
    }

    #[test]
    fn unknown_names_and_missing_files_list_the_models_there_are() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("a.safetensors"), b"x").unwrap();
        let e = resolve_in(Path::new("nope"), Some(dir.path())).unwrap_err();
        let text = e.to_string();
        assert!(text.contains("no model named \"nope\""), "{text}");
        assert!(
            text.contains(": a"),
            "the models dir's models are listed: {text}"
        );
        for n in built_in_names() {
            assert!(text.contains(n), "{n} is listed: {text}");
        }
        assert!(
            matches!(&e, DqnError::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound)
        );
        assert!(!text.contains("`any` family"), "{text}");
        // An `any` family name that is not there says the family is not shipped, and where a
        // trained one goes.
        let any = resolve_in(Path::new("any_tb3_burger12"), Some(dir.path()))
            .unwrap_err()
            .to_string();
        assert!(
            any.contains("`any` family is not shipped")
                && any.contains("TSD_MODELS_DIR as any_tb3_burger12.safetensors"),
            "{any}"
        );
        let missing = dir.path().join("missing.safetensors");
        let e = resolve_in(&missing, None).unwrap_err().to_string();
        assert!(e.contains("no such model file"), "{e}");
        let e = resolve_in(dir.path(), None).unwrap_err().to_string();
        assert!(e.contains("not a model file"), "a folder: {e}");
    }
}
