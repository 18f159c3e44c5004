//! # ridesim-record
//!
//! Records a ridesim drive as an [MCAP](https://mcap.dev) file that Foxglove opens natively:
//! chunked, zstd-compressed and indexed (message and chunk indexes, schemas, channels and
//! statistics in the summary), JSON messages with `jsonschema` schemas, the `library` header set
//! and an empty profile.
//!
//! Topics (a contract; `docs/foxglove.md` lists every field and unit):
//! - `/tf` (`foxglove.FrameTransforms`): `world → body → wheel_fl, wheel_fr, wheel_rl, wheel_rr`;
//! - `/scene` (`foxglove.SceneUpdate`): the body box, four wheel cylinders and the road under
//!   both tracks;
//! - `/body` (`ridesim.Body`) and `/wheel/{fl,fr,rl,rr}` (`ridesim.Wheel`): the signals.
//!
//! Guarantees: every number is finite (a NaN or ±Inf is refused with
//! [`RecordError::NonFinite`]); log times are integer nanoseconds, start above zero
//! ([`BASE_TIME_NS`] = simulation time 0) and never decrease; each JSON `timestamp` equals its
//! message's log time; the bytes depend only on the inputs (no wall clock, single-threaded zstd).
//! [`FileRecorder`] writes to a temporary name and renames on [`FileRecorder::finish`], so the
//! target path never holds a truncated file.
//!
//! This crate knows nothing of the solver: the CLI converts solver samples into [`BodyFrame`],
//! [`WheelFrame`] and [`PoseFrame`].
//!
//! ```
//! use ridesim_model::{Corners, Wheel};
//! use ridesim_record::*;
//! let geometry = VehicleGeometry::passenger_car(Corners::from_fn(|w| match w {
//!     Wheel::FL => [1.2, 0.75], Wheel::FR => [1.2, -0.75],
//!     Wheel::RL => [-1.4, 0.75], Wheel::RR => [-1.4, -0.75],
//! }));
//! let road = RoadSurface { dx_m: 0.1, start_x_m: 0.0, left_m: vec![0.0; 100],
//!                          right_m: vec![0.0; 100], left_y_m: 0.75, right_y_m: -0.75 };
//! let mut rec = Recorder::new(std::io::Cursor::new(Vec::new()), &RecorderOptions::new(),
//!                             geometry, road)?;
//! rec.write_pose(BASE_TIME_NS, &PoseFrame::default())?;
//! rec.write_signals(BASE_TIME_NS, &BodyFrame::default(), &Corners::default())?;
//! let (bytes, stats) = rec.finish()?;
//! assert_eq!(stats.message_count, 7); // /tf, /scene, /body, four /wheel/*
//! assert!(mcap::Summary::read(bytes.get_ref())?.is_some());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![deny(missing_docs)]

mod error;
mod frames;
mod json;
mod recorder;
mod schemas;

pub use error::{RecordError, RecordResult};
pub use frames::{
    BODY_FRAME, BodyFrame, PoseFrame, RoadSurface, VehicleGeometry, WORLD_FRAME, WheelFrame,
    wheel_frame,
};
pub use recorder::{
    BASE_TIME_NS, Compression, FileRecorder, FileWriter, LIBRARY, LimitedWriter, RecordStats,
    Recorder, RecorderOptions, temp_path_for,
};
pub use schemas::{
    MESSAGE_ENCODING, SCHEMA_ENCODING, SCHEMAS, TOPIC_BODY, TOPIC_SCENE, TOPIC_TF, TOPICS,
    wheel_topic,
};
