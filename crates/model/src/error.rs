//! The model crate's error type: every message names the field, the value and its unit.

use thiserror::Error;

/// Errors from building or analysing a vehicle model.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ModelError {
    /// A numeric parameter is out of its physical range (or not finite).
    #[error("{field} must be {requirement}, got {} {unit}", readable(*value))]
    InvalidParameter {
        /// Field name as written in the JSON file (e.g. `sprung_mass_kg`).
        field: String,
        /// The offending value.
        value: f64,
        /// The unit of the value (e.g. `kg`).
        unit: &'static str,
        /// What the value must satisfy (e.g. `> 0 kg`).
        requirement: &'static str,
    },
    /// A JSON document could not be parsed into the expected structure.
    #[error("{what}: {message}")]
    Parse {
        /// What was being parsed (a file name or "vehicle JSON").
        what: String,
        /// serde_json's message (names the missing or unknown field, line and column).
        message: String,
    },
    /// A tire name was not found among the known tires.
    #[error("unknown tire `{name}` (known tires: {known})")]
    UnknownTire {
        /// The requested name.
        name: String,
        /// Comma-separated list of known names.
        known: String,
    },
    /// A vehicle name was not found among the built-in vehicles.
    #[error("unknown vehicle `{name}` (built-in vehicles: {known}; or give a JSON file)")]
    UnknownVehicle {
        /// The requested name.
        name: String,
        /// Comma-separated list of built-in names.
        known: String,
    },
    /// A scenario number is not among the defined scenarios.
    #[error("scenario must be 1..={max}, got {number}")]
    UnknownScenario {
        /// The requested 1-based number.
        number: i64,
        /// The largest valid number.
        max: usize,
    },
    /// A linear-algebra step failed (singular or not positive definite matrix).
    #[error("numerical failure: {0}")]
    Numerical(String),
}

/// Result alias for the model crate.
pub type ModelResult<T> = Result<T, ModelError>;

/// A number as an error message shows it: plain for ordinary magnitudes, scientific for very
/// large or small ones (1e308 is `1e308`, not 309 digits).
pub fn readable(value: f64) -> String {
    let a = value.abs();
    if value.is_finite() && a != 0.0 && !(1e-4..1e7).contains(&a) {
        format!("{value:e}")
    } else {
        format!("{value}")
    }
}
