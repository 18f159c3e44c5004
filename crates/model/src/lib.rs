//! # ridesim-model
//!
//! The linear 7-DOF full-car ride model of ridesim: vehicle and tire parameters
//! ([`VehicleParams`], [`Tire`], [`TireSet`]), the paper's presets, the matrices
//! `M q̈ + C q̇ + K q = K_r y + C_r ẏ` assembled from corner geometry ([`Model`]), static
//! equilibrium and tire loads, modal analysis ([`Mode`]) and frequency response.
//!
//! Coordinates are q = [heave, roll, pitch, FL, FR, RL, RR] ([`Dof`]) in ISO 8855 axes
//! (x forward, y left, z up; roll positive = left side up, pitch positive = nose down), all SI.
//! docs/model.md in the repository gives the derivation and every matrix entry.
//!
//! ```
//! use ridesim_model::{Model, ModelOptions, paper_vehicle};
//! let model = Model::new(&paper_vehicle(), ModelOptions::default())?;
//! let modes = model.modes()?;
//! assert_eq!(modes.len(), 7);
//! assert!(modes[0].undamped_hz > 0.5 && modes[0].undamped_hz < 3.0);
//! # Ok::<(), ridesim_model::ModelError>(())
//! ```

mod error;
mod frf;
mod modal;
mod model;
mod params;
mod presets;
mod wheel;

pub use error::{ModelError, ModelResult};
pub use frf::{CMat7, Frf7x4};
pub use modal::{DofValues, Mode, ModeLabel, label_mode, undamped_modes};
pub use model::{
    BodySpec, CornerSpec, Mat7, Mat7x4, Mat14, Mat14x8, Model, ModelOptions,
    STANDARD_GRAVITY_M_PER_S2, Vec7,
};
pub use params::{Construction, Tire, TireSet, VehicleParams, tires_from_json};
pub use presets::{
    PAPER_SCENARIOS_JSON, PAPER_TIRES_JSON, PAPER_VEHICLE_JSON, Scenario, find_tire,
    paper_scenario, paper_scenarios, paper_tires, paper_vehicle, scenario_tire_set,
};
pub use wheel::{Axle, Corners, Dof, Side, Wheel, WheelInput};
