//! # ridesim-sim
//!
//! ridesim as a library: what the `ridesim` command line, the Python package and cluster shards
//! all call. It sits on the four physics crates (`ridesim-model`, `ridesim-road`,
//! `ridesim-solver`, `ridesim-record`) and owns
//!
//! - [`Case`]: a vehicle with a tire set, from the paper's presets or the user's JSON files;
//! - [`RoadSource`]: an ISO 8608 generator spec, or a profile file (CSV, OpenCRG text or binary);
//! - [`Drive`]: one case over one road at one speed, resolved and checked before any work, run
//!   with any observer ([`McapRecording`], [`TimeseriesWriter`], a progress bar), stopped by a
//!   [`CancelToken`], with its frequency-domain expectation ([`Drive::spectral`]);
//! - [`Study`]: the tire-set sweep with common random numbers, its statistics ([`stats`]) and
//!   its report ([`report`]);
//! - [`shard`]: a study split into cluster shards ([`Study::shard_plan`], [`ShardFile`]) and
//!   their merge into the single-process report;
//! - [`modal`]: the paper's modal analysis per case, and the plots ([`plot`]).
//!
//! A drive in a few lines (the paper's scenario 1 on an ISO 8608 class C road at 80 km/h):
//!
//! ```
//! use ridesim_sim::{Case, Drive, DriveLength, DriveSettings, RoadSource};
//! use ridesim_road::Iso8608Class;
//! use ridesim_model::Wheel;
//!
//! let drive = Drive::new(
//!     Case::paper_scenario(1)?,
//!     RoadSource::class(Iso8608Class::C),
//!     80.0,                       // km/h
//!     DriveLength::Meters(300.0),
//!     &DriveSettings::default(),  // Newmark, dt = 1 ms, unilateral contact
//! )?;
//! let outcome = drive.simulate()?;
//! let fl = outcome.summary.wheel(Wheel::FL);
//! let expected = drive.spectral().expect("a generated road has a spectrum");
//! println!("front-left DLC {:.3} (spectral {:.3})", fl.dlc, expected.wheel(Wheel::FL).dlc);
//! assert!(fl.dlc > 0.1 && fl.dlc < 1.0);
//! # Ok::<(), ridesim_sim::SimError>(())
//! ```

mod cancel;
pub mod case;
pub mod drive;
pub mod envelope;
mod error;
pub mod html;
pub mod ladder;
pub mod live;
pub mod modal;
pub mod output;
pub mod plot;
pub mod record;
pub mod report;
pub mod road_events;
pub mod road_source;
pub mod robustness;
pub mod shard;
pub mod spectra;
pub mod stats;
pub mod study;
pub mod timeseries;

pub use cancel::{CancelToken, TemporaryGuard, create_temporary, remove_all_temporaries};
pub use case::{Case, load_tire, load_vehicle, parse_tire_set, select_cases};
pub use drive::{
    Drive, DriveLength, DriveOutcome, DriveRoad, DriveSettings, NoObserver, Observers,
};
pub use error::{SimError, SimResult};
pub use ladder::{ModelRung, builtin_models, find_model, select_models};
pub use live::{LiveOptions, LiveSpeed, LiveView};
pub use record::{McapRecording, RecordingOptions};
pub use road_source::{ProfileRoad, RoadOverrides, RoadSource};
pub use shard::{ShardFile, ShardPlan, StudySpec};
pub use study::{Study, StudyCase, StudyOptions, StudyPart, StudyResult, StudyRoad};
pub use timeseries::{SeriesCollector, TimeseriesWriter};
