//! The solver's error type: every message names the value and its unit.

use thiserror::Error;

/// Errors from setting up or running a drive.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum SolverError {
    /// An option is out of range.
    #[error("{field} must be {requirement}, got {value} {unit}")]
    InvalidOption {
        /// Option name (e.g. `dt_s`).
        field: &'static str,
        /// The offending value.
        value: f64,
        /// Its unit.
        unit: &'static str,
        /// What it must satisfy.
        requirement: String,
    },
    /// The time step is beyond the integrator's stability limit.
    #[error(
        "dt_s = {dt_s} s exceeds the {scheme} stability limit for this model (largest eigenvalue |λ| = {lambda_max_per_s:.1} 1/s): use dt_s <= {dt_max_s:.6} s"
    )]
    StepTooLarge {
        /// Requested step, s.
        dt_s: f64,
        /// Largest stable step, s.
        dt_max_s: f64,
        /// Magnitude of the eigenvalue that limits the step, 1/s.
        lambda_max_per_s: f64,
        /// Integrator name.
        scheme: &'static str,
    },
    /// The state became non-finite.
    #[error("integration diverged at t = {t_s} s (step {step}): non-finite state in {dof}")]
    Diverged {
        /// Step index.
        step: u64,
        /// Time, s.
        t_s: f64,
        /// The first non-finite coordinate.
        dof: &'static str,
    },
    /// A road input value is NaN or infinite.
    #[error("road input under wheel {wheel} is not finite at t = {t_s} s (step {step})")]
    NonFiniteInput {
        /// Step index.
        step: u64,
        /// Time, s.
        t_s: f64,
        /// Wheel key.
        wheel: &'static str,
    },
    /// The road input ended before the requested number of steps.
    #[error(
        "road input ended at step {step} of {steps}: the road is shorter than the drive plus the wheelbase"
    )]
    InputExhausted {
        /// Step at which no input was available.
        step: u64,
        /// Requested steps.
        steps: u64,
    },
    /// An observer (statistics, recorder) failed.
    #[error("{0}")]
    Observer(String),
    /// A numerical failure (singular matrix).
    #[error("numerical failure: {0}")]
    Numerical(String),
}

/// Result alias of the solver crate.
pub type SolverResult<T> = Result<T, SolverError>;
