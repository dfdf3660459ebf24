//! Embed the shipped models (`models/*.safetensors` at the repository's root, when present at
//! build time) in tsd-dqn, so that the `tsd` binary and the Python extension both find them
//! without a data directory (`tsd_dqn::resolve`): `tsd eval --map maze` works from a `cargo
//! install`ed binary whose checkout is gone, and `tsd.Policy.load("sle6")` from a wheel.
//! Writes `$OUT_DIR/embedded_models.rs`: a `&[(&str, &[u8])]` of `(name, bytes)`, by name.

use std::fmt::Write as _;
use std::path::PathBuf;

fn main() {
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets it"));
    let models = manifest.join("../../models");
    println!("cargo:rerun-if-changed={}", models.display());
    let mut entries: Vec<(String, PathBuf)> = Vec::new();
    if let Ok(dir) = std::fs::read_dir(&models) {
        for entry in dir.flatten() {
            let path = entry.path();
            let is_model = path.extension().is_some_and(|e| e == "safetensors");
            if let (true, Some(stem)) = (is_model, path.file_stem().and_then(|s| s.to_str())) {
                println!("cargo:rerun-if-changed={}", path.display());
                entries.push((
                    stem.to_string(),
                    path.canonicalize().unwrap_or(path.clone()),
                ));
            }
        }
    }
    entries.sort();
    let mut code =
        String::from("/// The models embedded at build time: `(name, safetensors bytes)`.\n");
    code.push_str("pub const EMBEDDED_MODELS: &[(&str, &[u8])] = &[\n");
    for (name, path) in &entries {
        writeln!(
            code,
            "    ({name:?}, include_bytes!({:?})),",
            path.display().to_string()
        )
        .expect("writing to a string cannot fail");
    }
    code.push_str("];\n");
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets it"));
    std::fs::write(out.join("embedded_models.rs"), code).expect("OUT_DIR is writable");
}
