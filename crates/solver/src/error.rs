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
    /// The integration diverged: a coordinate of the state became non-finite (checked every
    /// step), or the state ran away beyond [`crate::RUNAWAY_LIMIT_M`] (a suspension travel or
    /// a tire deflection, checked every [`crate::RUNAWAY_CHECK_STEPS`] steps and at the end
    /// of the drive). Every integrator (Newmark's general and fast paths, RK4) stops with it,
    /// and nothing of the drive is reported.
    #[error(
        "integration diverged at t = {} s (step {step}): {}",
        ridesim_model::readable(*t_s),
        diverged_detail(quantity, dof, *value, unit, *limit)
    )]
    Diverged {
        /// Step index.
        step: u64,
        /// Time, s.
        t_s: f64,
        /// The coordinate: a DOF key (`heave`, `roll`, `pitch`, `fl`, …) for a non-finite
        /// value, the wheel key (`fl`, …) of the corner for a runaway.
        dof: &'static str,
        /// What ran away or became non-finite: `displacement`, `velocity`, `acceleration`,
        /// `suspension travel` (body corner − wheel) or `tire deflection` (road − wheel).
        quantity: &'static str,
        /// Its value (NaN or ±inf for a non-finite state).
        value: f64,
        /// Its unit.
        unit: &'static str,
        /// The bound it passed, in `unit` ([`crate::RUNAWAY_LIMIT_M`]); infinite for a
        /// non-finite value.
        limit: f64,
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

/// The text of [`SolverError::Diverged`] after its time and step.
fn diverged_detail(quantity: &str, dof: &str, value: f64, unit: &str, limit: f64) -> String {
    let at = if quantity.ends_with("travel") || quantity.ends_with("deflection") {
        "at wheel"
    } else {
        "of"
    };
    let hint = "the integration is unstable for this model and time step (use a smaller time step or softer curves and stops)";
    if limit.is_finite() {
        // Four significant digits: a runaway's value says how far, not to the last bit.
        let value = if value.is_finite() && !(1e-3..1e4).contains(&value.abs()) {
            format!("{value:.3e}")
        } else {
            format!("{}", (value * 1e3).round() / 1e3)
        };
        format!(
            "the {quantity} {at} {dof} is {value} {unit}, beyond the runaway bound of ±{} {unit}: {hint}, or the road drives the car beyond any vehicle's travel",
            ridesim_model::readable(limit)
        )
    } else {
        format!("the {quantity} {at} {dof} is not finite ({value} {unit}): {hint}")
    }
}

/// Result alias of the solver crate.
pub type SolverResult<T> = Result<T, SolverError>;
