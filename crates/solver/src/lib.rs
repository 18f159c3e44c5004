//! # ridesim-solver
//!
//! Drives the 7-DOF model of `ridesim-model` over the four wheel inputs of `ridesim-road`:
//! Newmark and RK4 time integration ([`Integrator`]), linear or unilateral tire contact, per-step
//! samples streamed to [`Observer`]s, drive statistics ([`DriveStatistics`]: DLC, lift-off,
//! suspension travel, ISO 2631-1 comfort) and the frequency-domain solution of the same linear
//! model ([`spectral`]). docs/solver.md in the repository has the equations and definitions.

mod comfort;
mod error;
mod integrate;
mod sample;
pub mod spectral;
mod stats;

pub use comfort::{WkFilter, wk_magnitude};
pub use error::{SolverError, SolverResult};
pub use integrate::{Contact, InitialState, Integrator, Scheme, SolverOptions};
pub use sample::{BodyState, Flow, Observer, ObserverError, StepSample, Tee, WheelState};
pub use stats::{BodySummary, DEFAULT_SETTLING_S, DriveStatistics, DriveSummary, WheelSummary};
