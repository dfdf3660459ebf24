//! End-to-end tests of `tsd export`: the ONNX file of a shipped model, and the refusals.

mod common;
use common::{repo, tsd};

fn fails(args: &[&str]) -> String {
    let out = tsd(args);
    assert!(!out.status.success(), "tsd {args:?} should have failed");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn export_writes_an_onnx_file_of_a_shipped_model_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sle6.onnx");
    let o = tsd(&[
        "export",
        "--model",
        "sle6",
        "--onnx",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["opset"], 13);
    assert_eq!(v["input"]["shape"][1], 32);
    assert_eq!(v["output"]["shape"][1], 5);
    assert_eq!(v["actions"][0]["v_mps"], 0.3);
    let bytes = std::fs::read(&out).unwrap();
    assert_eq!(v["bytes"], bytes.len());
    // A ModelProto starts with field 1 (ir_version) = 8.
    assert_eq!(&bytes[..2], &[0x08, 8]);
    let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(names.len(), 1, "no temporary file is left behind");
}

#[test]
fn export_refuses_a_missing_model() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.onnx");
    let err = fails(&[
        "export",
        "--model",
        "no_such_model.safetensors",
        "--onnx",
        out.to_str().unwrap(),
    ]);
    assert!(err.contains("no such model file"), "{err}");
    assert!(!out.exists());
}

#[test]
fn export_refuses_an_output_in_a_missing_folder_or_a_folder() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("absent").join("x.onnx");
    let err = fails(&["export", "--model", "sle6", "--onnx", out.to_str().unwrap()]);
    assert!(err.contains("does not exist"), "{err}");
    let err = fails(&[
        "export",
        "--model",
        "sle6",
        "--onnx",
        dir.path().to_str().unwrap(),
    ]);
    assert!(err.contains("not a file path"), "{err}");
}

#[test]
fn export_refuses_a_file_that_is_not_a_model_and_the_model_itself_as_output() {
    let dir = tempfile::tempdir().unwrap();
    let junk = dir.path().join("junk.safetensors");
    std::fs::write(&junk, b"not a model").unwrap();
    let out = dir.path().join("x.onnx");
    let err = fails(&[
        "export",
        "--model",
        junk.to_str().unwrap(),
        "--onnx",
        out.to_str().unwrap(),
    ]);
    assert!(err.contains("junk.safetensors"), "{err}");
    assert!(!out.exists());
    let model = dir.path().join("m.safetensors");
    std::fs::copy(repo().join("models/sle6.safetensors"), &model).unwrap();
    let err = fails(&[
        "export",
        "--model",
        model.to_str().unwrap(),
        "--onnx",
        model.to_str().unwrap(),
    ]);
    assert!(err.contains("the model file itself"), "{err}");
}

#[cfg(unix)]
#[test]
fn export_reports_an_unwritable_folder() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let ro = dir.path().join("ro");
    std::fs::create_dir(&ro).unwrap();
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
    if std::fs::write(ro.join("probe"), b"x").is_ok() {
        // Running as root: permissions do not apply.
        return;
    }
    let out = ro.join("x.onnx");
    let err = fails(&["export", "--model", "sle6", "--onnx", out.to_str().unwrap()]);
    assert!(err.contains("writing") && err.contains("x.onnx"), "{err}");
}
