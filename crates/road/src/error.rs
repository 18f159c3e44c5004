//! The road crate's error type: every message is one line naming the field, the value and its
//! unit.

use thiserror::Error;

/// Errors from specifying, generating, reading or analysing road profiles.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum RoadError {
    /// A numeric parameter is out of its valid range (or not finite).
    #[error("{field} must be {requirement}, got {value} {unit}")]
    InvalidParameter {
        /// Field name as written in the JSON file or on the command line (e.g. `dx_m`).
        field: String,
        /// The offending value.
        value: f64,
        /// The unit of the value (e.g. `m`).
        unit: &'static str,
        /// What the value must satisfy (e.g. `> 0 m`).
        requirement: String,
    },
    /// Two fields contradict each other or a required choice is missing.
    #[error("{0}")]
    Inconsistent(String),
    /// A JSON document could not be parsed into a road specification.
    #[error("{what}: {message}")]
    Parse {
        /// What was being parsed (a file name or "road JSON").
        what: String,
        /// serde_json's message (names the field, line and column).
        message: String,
    },
    /// An unknown ISO 8608 class name.
    #[error("unknown ISO 8608 road class `{0}` (expected one of A, B, C, D, E, F, G, H)")]
    UnknownClass(String),
    /// An unknown coherence model name.
    #[error("unknown coherence model `{0}` (expected isotropic, ammon, full or independent)")]
    UnknownCoherence(String),
    /// An unknown amplitude mode name.
    #[error("unknown amplitude mode `{0}` (expected rayleigh or deterministic)")]
    UnknownAmplitudes(String),
    /// The profile does not cover the requested drive.
    #[error(
        "road profile is too short: the drive needs {needed_m} m (start + wheelbase + distance), the profile covers {available_m} m"
    )]
    ProfileTooShort {
        /// Distance the front axle reaches, m.
        needed_m: f64,
        /// Last sample position of the profile, m.
        available_m: f64,
    },
    /// A profile file (CSV) is malformed.
    #[error("{what}, line {line}: {message}")]
    Profile {
        /// The file being read.
        what: String,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// Writing a file format failed (e.g. a value does not fit the format).
    #[error("{0}")]
    Format(String),
}

/// Result alias for the road crate.
pub type RoadResult<T> = Result<T, RoadError>;

/// Checks that `value` is finite and > 0.
pub(crate) fn positive(field: &str, value: f64, unit: &'static str) -> RoadResult<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(RoadError::InvalidParameter {
            field: field.into(),
            value,
            unit,
            requirement: format!("> 0 {unit} and finite"),
        })
    }
}

/// Checks that `value` is finite and >= 0.
pub(crate) fn non_negative(field: &str, value: f64, unit: &'static str) -> RoadResult<()> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(RoadError::InvalidParameter {
            field: field.into(),
            value,
            unit,
            requirement: format!(">= 0 {unit} and finite"),
        })
    }
}
