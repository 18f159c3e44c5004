//! The error type of `ridesim-sim`: the physics crates' errors, invalid options (naming the
//! option, its value and its unit), files that cannot be read or written, and cancellation.

use thiserror::Error;

/// Errors of the library.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum SimError {
    /// A vehicle, tire or scenario parameter is invalid.
    #[error(transparent)]
    Model(#[from] ridesim_model::ModelError),
    /// A road specification, profile or wheel-input stream is invalid.
    #[error(transparent)]
    Road(#[from] ridesim_road::RoadError),
    /// The solver refused the options or failed.
    #[error(transparent)]
    Solver(#[from] ridesim_solver::SolverError),
    /// Recording failed (disk full, unwritable path, ...).
    #[error(transparent)]
    Record(#[from] ridesim_record::RecordError),
    /// An option of a drive or study is out of range. `option` is the option's name in the
    /// library (`speed_kmh`, `dt_s`, ...); the message says what it must be and what it was.
    #[error("{option} {message}")]
    Invalid {
        /// The option's name (snake case, unit suffix included).
        option: String,
        /// What it must satisfy and the value given, with the unit.
        message: String,
    },
    /// Inputs that do not fit together (e.g. a road too short for the drive).
    #[error("{0}")]
    Inconsistent(String),
    /// A file could not be read or written.
    #[error("{what}: {source}")]
    Io {
        /// What was being done, naming the path.
        what: String,
        /// The cause.
        source: std::io::Error,
    },
    /// A file's content is not what it must be.
    #[error("{what}: {message}")]
    Format {
        /// The file.
        what: String,
        /// The problem.
        message: String,
    },
    /// An output exists and replacing it was not asked for. The message names the output and
    /// stays front-end neutral: each front end adds how to ask for replacing (the command
    /// line's `--force`, the Python package's `overwrite=True`); see
    /// [`SimError::refuses_replacing`].
    #[error("{0}")]
    Exists(String),
    /// The work was cancelled through a [`crate::CancelToken`].
    #[error("cancelled")]
    Cancelled,
}

/// Result alias of the library.
pub type SimResult<T> = Result<T, SimError>;

impl SimError {
    /// An [`SimError::Invalid`] for `option` with `message`.
    pub fn invalid(option: impl Into<String>, message: impl Into<String>) -> Self {
        SimError::Invalid {
            option: option.into(),
            message: message.into(),
        }
    }

    /// Whether this is the refusal to replace an existing output ([`SimError::Exists`], or the
    /// recorder's [`ridesim_record::RecordError::Exists`]): the front end then says how to ask
    /// for replacing, in its own terms.
    pub fn refuses_replacing(&self) -> bool {
        matches!(
            self,
            SimError::Exists(_) | SimError::Record(ridesim_record::RecordError::Exists { .. })
        )
    }

    /// An [`SimError::Io`] that names what was being done.
    pub fn io(what: impl Into<String>, source: std::io::Error) -> Self {
        SimError::Io {
            what: what.into(),
            source,
        }
    }
}

/// `value` if it is finite and > 0, else [`SimError::Invalid`] naming `option` and `unit`.
pub(crate) fn positive(option: &str, value: f64, unit: &str) -> SimResult<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        let sp = if unit.is_empty() { "" } else { " " };
        Err(SimError::invalid(
            option,
            format!(
                "must be > 0{sp}{unit}, got {}{sp}{unit}",
                crate::output::fmt_value(value)
            ),
        ))
    }
}
