//! The error type of `tsd-sim`.

/// Result with [`SimError`] as the default error.
pub type Result<T, E = SimError> = std::result::Result<T, E>;

/// Everything that can go wrong in the simulator.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A map or decomposition problem.
    #[error(transparent)]
    Decomp(#[from] tsd_decomp::DecompError),
    /// An action index outside the action set.
    #[error("action {action} is outside the action set (0..{n_actions})")]
    BadAction {
        /// The index given.
        action: i64,
        /// The number of actions.
        n_actions: usize,
    },
    /// A configuration or argument value out of its range (NaN included).
    #[error("invalid {name} = {value}: {problem}")]
    BadConfig {
        /// The field or argument name.
        name: String,
        /// The value, as text.
        value: String,
        /// What is wrong with it.
        problem: String,
    },
    /// `step` was called before `reset`, or after the episode ended.
    #[error("the episode has not been reset (call reset before step)")]
    ResetNeeded,
    /// A placement could not be found (e.g. the robot cannot be put behind the box).
    #[error("could not place {what}: {problem}")]
    Placement {
        /// `robot`, `box`, `goal`.
        what: String,
        /// Why.
        problem: String,
    },
    /// A buffer of the wrong length was passed.
    #[error("{what}: expected length {expected}, got {got}")]
    BadLength {
        /// Which buffer.
        what: String,
        /// Expected length.
        expected: usize,
        /// Given length.
        got: usize,
    },
    /// The simulation produced a NaN or an infinity (a bug: reported, never passed on).
    #[error("non-finite {what} at step {step}")]
    NonFinite {
        /// Which value.
        what: String,
        /// The episode's step.
        step: u32,
    },
    /// A file (a robot profile, a sensing conditions file) could not be read.
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
}
