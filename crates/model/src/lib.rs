//! # ridesim-model
//!
//! The linear 7-DOF full-car ride model of ridesim: vehicle and tire parameters
//! ([`VehicleParams`], [`Tire`], [`TireSet`]), the paper's presets, the matrices
//! `M q̈ + C q̇ + K q = K_r y + C_r ẏ` assembled from corner geometry ([`Model`]), static
//! equilibrium and tire loads, modal analysis ([`Mode`]) and frequency response; optional
//! nonlinear suspension elements per axle ([`SuspensionElements`]: a damper [`Curve`], bump and
//! rebound stops [`StopSpec`]; docs/suspension.md) and the built-in vehicles by name
//! ([`builtin_vehicle`]: `paper`, `sedan-nonlinear`).
//!
//! Coordinates are q = [heave, roll, pitch, FL, FR, RL, RR] ([`Dof`]) in ISO 8855 axes
//! (x forward, y left, z up; roll positive = left side up, pitch positive = nose down), all SI.
//! docs/model.md in the repository gives the derivation and every matrix entry.
//!
//! Build the paper's vehicle (Table 1 with scenario 1's tires), assemble the model and print
//! its undamped natural frequencies:
//!
//! ```
//! use ridesim_model::{Model, ModelOptions, paper_vehicle};
//!
//! let vehicle = paper_vehicle();
//! let model = Model::new(&vehicle, ModelOptions::default())?;
//! let modes = model.modes()?;
//! for mode in &modes {
//!     println!("{:<22} {:6.2} Hz", mode.label.key(), mode.undamped_hz);
//! }
//! assert_eq!(modes.len(), 7);
//! assert!(modes[0].undamped_hz > 0.5 && modes[0].undamped_hz < 3.0);
//! // Non-physical values are refused with a one-line error naming field, value and unit.
//! let mut bad = vehicle.clone();
//! bad.front_spring_n_per_m = -1.0;
//! let e = Model::new(&bad, ModelOptions::default()).unwrap_err();
//! assert_eq!(e.to_string(), "front_spring_n_per_m must be > 0, got -1 N/m");
//! # Ok::<(), ridesim_model::ModelError>(())
//! ```

mod error;
mod frf;
mod modal;
mod model;
mod params;
mod presets;
mod suspension;
mod wheel;

pub use error::{ModelError, ModelResult, readable};
pub use frf::{CMat7, Frf7x4};
pub use modal::{DofValues, Mode, ModeLabel, label_mode, undamped_modes};
pub use model::{
    BodySpec, CornerSpec, Footprint, Mat7, Mat7x4, Mat14, Mat14x8, Model, ModelOptions,
    STANDARD_GRAVITY_M_PER_S2, Vec7,
};
pub use params::{
    Construction, PHYSICAL_RANGES, PhysicalRange, Tire, TireSet, VehicleParams, radius_from_size_m,
    tires_from_json,
};
pub use presets::{
    BUILTIN_VEHICLES, PAPER_SCENARIOS_JSON, PAPER_TIRES_JSON, PAPER_VEHICLE_JSON,
    SEDAN_NONLINEAR_VEHICLE_JSON, Scenario, builtin_vehicle, find_tire, paper_scenario,
    paper_scenarios, paper_tires, paper_vehicle, scenario_tire_set,
};
pub use suspension::{
    Curve, MAX_CURVE_POINTS, MAX_DAMPER_CURVE_SLOPE_N_S_PER_M, MAX_STOP_CURVE_SLOPE_N_PER_M,
    StopSpec, SuspensionElements,
};
pub use wheel::{Axle, Corners, Dof, Side, Wheel, WheelInput};

/// The README's example, compiled and run as a doc test so that it stays correct.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
