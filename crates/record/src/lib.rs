//! # ridesim-record
//!
//! Records a ridesim drive as an [MCAP](https://mcap.dev) file that Foxglove opens natively:
//! chunked, zstd-compressed and indexed (message and chunk indexes, schemas, channels and
//! statistics in the summary), the `library` header set and an empty profile. The 3D topics are
//! JSON with Foxglove's `jsonschema` schemas; the signal topics are ROS 2 CDR with `ros2msg`
//! schemas by default ([`SignalEncoding`]; JSON on request), which Foxglove decodes natively.
//!
//! Topics (a contract; `docs/foxglove.md` lists every field and unit):
//! - `/tf` (`foxglove.FrameTransforms`): `world → body → wheel_fl, wheel_fr, wheel_rl, wheel_rr`;
//! - `/scene` (`foxglove.SceneUpdate`): the body box, four wheel cylinders and the road under
//!   both tracks;
//! - `/body` (`ridesim_msgs/msg/Body`, or `ridesim.Body` in JSON) and `/wheel/{fl,fr,rl,rr}`
//!   (`ridesim_msgs/msg/Wheel` or `…/WheelWithElements`, or `ridesim.Wheel` in JSON): the
//!   signals. [`decode_message`] reads either encoding back as the JSON object.
//!
//! Guarantees: every number is finite (a NaN or ±Inf is refused with
//! [`RecordError::NonFinite`]); log times are integer nanoseconds, start above zero
//! ([`BASE_TIME_NS`] = simulation time 0) and never decrease; each message's `timestamp` equals
//! its log time; the bytes depend only on the inputs (no wall clock; zstd with a fixed
//! count of worker threads, whose output does not depend on the count; the background writer
//! thread keeps every record's order).
//! [`FileRecorder`] writes to a temporary name and renames on [`FileRecorder::finish`], so the
//! target path never holds a truncated file.
//!
//! [`check_file`] checks an MCAP file like a small `mcap doctor` (magic, CRCs, indexes,
//! statistics, schemas, log times, message timestamps, finite values, CDR layouts, the `/tf`
//! frame tree) and
//! returns a [`FileCheck`]: channels, counts, time range, metadata, attachments and the findings.
//! `ridesim inspect` renders it.
//!
//! [`LiveServer`] serves the same topics and messages live over the Foxglove WebSocket protocol
//! (the official Foxglove SDK's server); [`MessageEncoder`] makes the messages for both.
//!
//! This crate knows nothing of the solver: its callers convert solver samples into [`BodyFrame`],
//! [`WheelFrame`] and [`PoseFrame`].
//!
//! Record a two-step drive into a file and check it:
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
//! let path = std::env::temp_dir().join(format!("ridesim-doc-{}.mcap", std::process::id()));
//! let mut file = FileRecorder::create(&path, true, &RecorderOptions::new(), geometry, road)?;
//! for k in 0..2 {
//!     let t = BASE_TIME_NS + k * 1_000_000; // 1 kHz
//!     file.recorder().write_pose(t, &PoseFrame::default())?;
//!     let wheels = Corners::from_fn(|_| WheelFrame { tire_load_n: 3500.0, ..Default::default() });
//!     file.recorder().write_signals(t, &BodyFrame::default(), &wheels)?;
//! }
//! let stats = file.finish()?;
//! assert_eq!(stats.message_count, 13); // 2 × (/tf, /body, four /wheel/*) and one /scene
//!
//! let check = check_file(&path)?;
//! assert!(check.is_ok(), "{:?}", check.errors);
//! assert_eq!(check.channel("/wheel/fl").unwrap().message_count, 2);
//! std::fs::remove_file(&path)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![deny(missing_docs)]

mod cdr;
mod check;
mod encoder;
mod error;
mod frames;
mod json;
mod live;
mod recorder;
mod schemas;

/// The README's example, compiled and run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;

pub use cdr::{
    CDR_BODY_BYTES, CDR_BODY_SCHEMA, CDR_MESSAGE_ENCODING, CDR_SCHEMAS, CDR_WHEEL_ELEMENTS_SCHEMA,
    CDR_WHEEL_SCHEMA, ROS2_SCHEMA_ENCODING, SignalEncoding, cdr_wheel_bytes, decode_cdr,
    decode_message, schema_text, text_matches_layout,
};
pub use check::{
    AttachmentInfo, CHECKS, ChannelSummary, FileCheck, FrameEdge, HeaderInfo, MAX_IN_MEMORY_BYTES,
    MetadataInfo, TimeRange, check_bytes, check_file, check_reader, read_mcap_bytes,
};
pub use encoder::{MessageEncoder, Topic};
pub use error::{RecordError, RecordResult};
pub use frames::{
    BODY_FRAME, BodyFrame, PoseFrame, RoadSurface, SuspensionForces, VehicleGeometry, WORLD_FRAME,
    WheelFrame, wheel_frame,
};
pub use live::{DEFAULT_LIVE_ADDR, LiveServer, parse_live_addr};
pub use recorder::{
    BASE_TIME_NS, BATCHES_IN_FLIGHT, Compression, DEFAULT_CHUNK_SIZE_BYTES, FileRecorder,
    FileWriter, LIBRARY, LimitedWriter, RecordStats, Recorder, RecorderOptions, temp_path_for,
};
pub use schemas::{
    MESSAGE_ENCODING, SCHEMA_ENCODING, SCHEMAS, TOPIC_BODY, TOPIC_SCENE, TOPIC_TF, TOPICS,
    wheel_topic,
};
