//! # ridesim-solver
//!
//! Drives the 7-DOF model of `ridesim-model` over the four wheel inputs of `ridesim-road`:
//! Newmark and RK4 time integration ([`Integrator`]), linear or unilateral tire contact, per-step
//! samples streamed to [`Observer`]s, drive statistics ([`DriveStatistics`]: DLC, lift-off,
//! suspension travel, ISO 2631-1 comfort), the metrics of one road event ([`EventMetrics`]: minimum
//! load, flights, peak travels, peak and Wk-weighted acceleration, VDV) and the frequency-domain solution of the same linear
//! model ([`spectral`]). docs/solver.md in the repository has the equations and definitions.
//!
//! Drive the paper's car for 10 s at 72 km/h over a generated ISO 8608 class C road (Newmark,
//! dt = 1 ms, unilateral contact) and print the front-left dynamic load coefficient:
//!
//! ```
//! use ridesim_model::{Axle, Model, ModelOptions, Wheel, paper_vehicle};
//! use ridesim_road::{Iso8608Class, RoadSpec, WheelInputs, generate};
//! use ridesim_solver::{DriveStatistics, InitialState, Integrator, SolverOptions};
//!
//! let model = Model::new(&paper_vehicle(), ModelOptions::default())?;
//! let (speed, dt, steps) = (20.0, 1e-3, 10_000);
//! let mut spec = RoadSpec::class_preset(Iso8608Class::C);
//! spec.length_m = speed * dt * steps as f64 + model.wheelbase_m() + 1.0;
//! let profile = generate(&spec, model.track_m(Axle::Front))?;
//! let mut inputs = WheelInputs::new(&profile, model.wheelbase_m(), speed, dt, steps, 0.0)?;
//! let mut integ = Integrator::new(&model, SolverOptions::default())?;
//! // Statistics after 2 s of settling, relative to the static tire loads.
//! let mut stats = DriveStatistics::new(dt, 2.0, model.static_tire_load_n);
//! integ.run(&mut inputs, steps, InitialState::StaticOnRoad, speed, &mut stats)?;
//! let summary = stats.summary();
//! let fl = summary.wheel(Wheel::FL);
//! println!("front-left DLC {:.3} (lift-off {:.2} % of the time)", fl.dlc, fl.lift_off_fraction * 100.0);
//! assert!(fl.dlc > 0.05 && fl.dlc < 1.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod comfort;
mod error;
mod events;
mod integrate;
mod sample;
pub mod spectral;
mod stats;

pub use comfort::{WkFilter, wk_magnitude};
pub use error::{SolverError, SolverResult};
pub use events::{EventBodyMetrics, EventMetrics, EventSummary, EventWheelMetrics, EventWindow};
pub use integrate::{
    Contact, InitialState, InputStream, Integrator, IterationStats, NEWTON_MAX_ITERATIONS,
    NEWTON_TOLERANCE_M, RUNAWAY_CHECK_STEPS, RUNAWAY_LIMIT_M, Scheme, SolverOptions,
};
pub use sample::{
    BodyState, Flow, NoSamples, Observer, ObserverError, StepSample, Tee, WheelState, gcd,
};
pub use stats::{
    BodySummary, DEFAULT_SETTLING_S, DriveStatistics, DriveSummary, SuspensionSummary, WheelSummary,
};

/// The README's example, compiled and run as a doc test so that it stays correct.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
