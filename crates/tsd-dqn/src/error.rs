//! The error type of `tsd-dqn`.

use std::path::PathBuf;

/// Result with [`DqnError`] as the default error.
pub type Result<T, E = DqnError> = std::result::Result<T, E>;

/// Everything that can go wrong while training, saving or loading a DQN.
#[derive(Debug, thiserror::Error)]
pub enum DqnError {
    /// An error inside candle (tensor shapes, storage).
    #[error(transparent)]
    Candle(#[from] candle_core::Error),
    /// An error of the environment being trained or evaluated.
    #[error(transparent)]
    Sim(#[from] tsd_sim::SimError),
    /// An evaluation's GIF could not be replayed or written.
    #[error(transparent)]
    Gif(#[from] tsd_sim::gif_out::GifWriteError),
    /// A file could not be read, written or renamed.
    #[error("{path}: {source}")]
    Io {
        /// The file concerned.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A safetensors file could not be parsed or written.
    #[error("{path}: safetensors: {problem}")]
    Safetensors {
        /// The file concerned.
        path: PathBuf,
        /// What the safetensors crate reported.
        problem: String,
    },
    /// A model or checkpoint file is readable but its content is wrong or does not fit.
    #[error("{path}: field `{field}`: {problem}")]
    BadModel {
        /// The file concerned.
        path: PathBuf,
        /// The offending field (metadata key or tensor name).
        field: String,
        /// What is wrong.
        problem: String,
    },
    /// A configuration value out of its range.
    #[error("invalid config `{field}` = {value}: {problem}")]
    Config {
        /// The field name (cleanrl's name).
        field: String,
        /// The value, as text.
        value: String,
        /// What is wrong with it.
        problem: String,
    },
    /// A configuration file could not be parsed.
    #[error("{path}: {problem}")]
    ConfigFile {
        /// The file concerned (`<string>` when parsed from text).
        path: PathBuf,
        /// The parser's message.
        problem: String,
    },
    /// A buffer or argument of the wrong size.
    #[error("{what}: expected {expected}, got {got}")]
    Shape {
        /// Which buffer or argument.
        what: String,
        /// The expected size.
        expected: usize,
        /// The given size.
        got: usize,
    },
}

impl DqnError {
    /// An [`DqnError::Io`] for `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        DqnError::Io {
            path: path.into(),
            source,
        }
    }

    /// A [`DqnError::Config`] for `field`.
    pub fn config(field: &str, value: impl ToString, problem: impl Into<String>) -> Self {
        DqnError::Config {
            field: field.to_string(),
            value: value.to_string(),
            problem: problem.into(),
        }
    }

    /// A [`DqnError::BadModel`] for `path` and `field`.
    pub fn bad_model(
        path: impl Into<PathBuf>,
        field: impl Into<String>,
        problem: impl Into<String>,
    ) -> Self {
        DqnError::BadModel {
            path: path.into(),
            field: field.into(),
            problem: problem.into(),
        }
    }
}
