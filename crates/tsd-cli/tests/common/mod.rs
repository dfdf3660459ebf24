//! What the CLI's integration tests share: the repository's root and running the `tsd`
//! binary there.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository's root (the working directory the commands run in).
pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Run `tsd ARGS` in the repository's root.
pub fn tsd(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tsd"))
        .args(args)
        .current_dir(repo())
        .output()
        .expect("the tsd binary runs")
}
