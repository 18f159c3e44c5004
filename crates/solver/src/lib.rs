//! # ridesim-solver
//!
//! Drives the 7-DOF model of `ridesim-model` over the four wheel inputs of `ridesim-road`:
//! Newmark and RK4 time integration, linear or unilateral tire contact, per-step samples streamed
//! to [`Observer`]s, drive statistics (DLC, lift-off, suspension travel, ISO 2631-1 comfort) and
//! the frequency-domain solution of the same linear model.

mod sample;

pub use sample::{BodyState, Flow, Observer, ObserverError, StepSample, Tee, WheelState};
