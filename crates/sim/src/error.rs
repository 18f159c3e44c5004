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

    /// The error with the option names of a library call spelled as its caller spells them (a
    /// command-line flag's name, a Python argument): each `(from, to)` renames an
    /// [`SimError::Invalid`]'s option and every whole-word `from` in its message. Other errors
    /// are returned as they are.
    pub fn with_option_names(self, names: &[(&str, &str)]) -> Self {
        let SimError::Invalid {
            mut option,
            mut message,
        } = self
        else {
            return self;
        };
        for &(from, to) in names {
            if option == from {
                option = to.to_string();
            }
            message = replace_word(&message, from, to);
        }
        SimError::Invalid { option, message }
    }

    /// An [`SimError::Io`] that names what was being done.
    pub fn io(what: impl Into<String>, source: std::io::Error) -> Self {
        SimError::Io {
            what: what.into(),
            source,
        }
    }
}

/// `text` with every `word` that is not part of a longer name (letters, digits, `_`) replaced
/// by `with`.
fn replace_word(text: &str, word: &str, with: &str) -> String {
    let name = |c: Option<char>| c.is_some_and(|c| c.is_alphanumeric() || c == '_');
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(at) = rest.find(word) {
        let (before, after) = (&rest[..at], &rest[at + word.len()..]);
        out.push_str(before);
        let whole = !name(out.chars().next_back()) && !name(after.chars().next());
        out.push_str(if whole { with } else { word });
        rest = after;
    }
    out.push_str(rest);
    out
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn option_names_are_renamed_as_whole_words() {
        let e = SimError::invalid("points", "must be in [2, 9] (points of f_min_hz), got 1")
            .with_option_names(&[("points", "frf_points"), ("f_min_hz", "frf_min_hz")]);
        assert_eq!(
            e.to_string(),
            "frf_points must be in [2, 9] (frf_points of frf_min_hz), got 1"
        );
        let e = SimError::invalid("x_points", "a_points, points_b")
            .with_option_names(&[("points", "n")]);
        assert_eq!(e.to_string(), "x_points a_points, points_b");
        let e = SimError::Inconsistent("points".into()).with_option_names(&[("points", "n")]);
        assert_eq!(e.to_string(), "points");
    }
}
