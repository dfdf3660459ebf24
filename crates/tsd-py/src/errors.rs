//! The Python exception tree of tsd and the explicit mapping from each Rust error variant to
//! one of its classes.
//!
//! ```text
//! TsdError
//! ├── MapError        a map file or bundled name that cannot be used
//! ├── PlanError       a task that cannot be decomposed (start/goal in a wall, unreachable goal)
//! ├── ModelError      a model file that cannot be loaded or does not fit the environment
//! ├── ConfigError     an argument or configuration value out of its range (NaN included)
//! └── SimError        a simulator failure
//!     ├── ActionError an action outside the action space
//!     └── ResetNeeded step called before reset (the Gymnasium classes raise
//!                     `gymnasium.error.ResetNeeded` before reaching this)
//! ```
//!
//! Missing files are Python's own `FileNotFoundError` (and other I/O failures `OSError`), with
//! `filename` set. No Rust error becomes a bare `ValueError`.

use pyo3::exceptions::{PyException, PyFileNotFoundError, PyOSError, PyPermissionError};
use pyo3::{create_exception, PyErr};
use tsd_decomp::DecompError;
use tsd_sim::SimError as RustSimError;

create_exception!(
    tsd._tsd,
    TsdError,
    PyException,
    "Base class of every error raised by tsd."
);
create_exception!(
    tsd._tsd,
    MapError,
    TsdError,
    "A map that cannot be used: bad TOML, an invalid polygon, an unknown bundled name."
);
create_exception!(
    tsd._tsd,
    PlanError,
    TsdError,
    "A task that cannot be decomposed: a start or goal in a wall or without clearance, an unreachable goal."
);
create_exception!(
    tsd._tsd,
    ModelError,
    TsdError,
    "A model that cannot be loaded or whose observation layout does not match the environment."
);
create_exception!(
    tsd._tsd,
    ConfigError,
    TsdError,
    "An argument or configuration value out of its range (NaN included)."
);
create_exception!(tsd._tsd, SimError, TsdError, "A failure of the simulator.");
create_exception!(
    tsd._tsd,
    ActionError,
    SimError,
    "An action outside the action space."
);
create_exception!(
    tsd._tsd,
    ResetNeeded,
    SimError,
    "A step before the first reset or after the episode ended."
);

/// An I/O error on `path` as the matching Python `OSError` subclass, `filename` set.
pub fn io_error(err: &std::io::Error, path: &str, message: String) -> PyErr {
    let errno = err.raw_os_error().unwrap_or(0);
    let args = (errno, message, path.to_string());
    match err.kind() {
        std::io::ErrorKind::NotFound => PyFileNotFoundError::new_err(args),
        std::io::ErrorKind::PermissionDenied => PyPermissionError::new_err(args),
        _ => PyOSError::new_err(args),
    }
}

/// A missing file as `FileNotFoundError` (errno 2, `filename` set).
pub fn not_found(path: &str, message: String) -> PyErr {
    PyFileNotFoundError::new_err((2, message, path.to_string()))
}

/// Each [`DecompError`] variant to its exception class.
pub fn decomp_err(err: DecompError) -> PyErr {
    let message = err.to_string();
    match &err {
        DecompError::Io { path, source } => io_error(source, &path.display().to_string(), message),
        DecompError::Parse { .. }
        | DecompError::InvalidMap { .. }
        | DecompError::UnknownMap { .. }
        | DecompError::RosMap { .. } => MapError::new_err(message),
        DecompError::BadPoint { .. }
        | DecompError::Unreachable { .. }
        | DecompError::TooNarrow { .. } => PlanError::new_err(message),
        DecompError::BadParameter { .. } | DecompError::BadObject { .. } => {
            ConfigError::new_err(message)
        }
    }
}

/// Each [`RustSimError`] variant to its exception class.
pub fn sim_err(err: RustSimError) -> PyErr {
    let message = err.to_string();
    match err {
        RustSimError::Decomp(e) => decomp_err(e),
        RustSimError::BadAction { .. } => ActionError::new_err(message),
        RustSimError::BadConfig { .. } | RustSimError::BadLength { .. } => {
            ConfigError::new_err(message)
        }
        RustSimError::ResetNeeded => ResetNeeded::new_err(message),
        RustSimError::Io { path, source } => {
            io_error(&source, &path.display().to_string(), message)
        }
        RustSimError::Placement { .. } | RustSimError::NonFinite { .. } => {
            SimError::new_err(message)
        }
    }
}

/// A bad argument detected in the bindings themselves.
pub fn config_err(name: &str, value: impl std::fmt::Display, problem: &str) -> PyErr {
    ConfigError::new_err(format!("invalid {name} = {value}: {problem}"))
}
