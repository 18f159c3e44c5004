//! The MCAP recorder: [`Recorder`] over any `Write + Seek`, and [`FileRecorder`], which writes to
//! a temporary file next to the target and renames it into place only once the file is complete.

use crate::error::{RecordError, RecordResult};
use crate::frames::{
    BODY_FRAME, BodyFrame, PoseFrame, RoadSurface, Transform, VehicleGeometry, WORLD_FRAME,
    WheelFrame, transforms, wheel_frame,
};
use crate::json::Json;
use crate::schemas::{
    MESSAGE_ENCODING, SCHEMA_ENCODING, SCHEMAS, TOPIC_BODY, TOPIC_SCENE, TOPIC_TF, wheel_topic,
};
use mcap::records::{MessageHeader, Metadata};
use ridesim_model::{Corners, Wheel};
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::fs::{self, File};
use std::io::{self, BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// Log time of the first step (simulation time 0): 1 s, so that no message has log time 0.
pub const BASE_TIME_NS: u64 = 1_000_000_000;

/// The `library` string in the MCAP header.
pub const LIBRARY: &str = concat!(
    "ridesim-record/",
    env!("CARGO_PKG_VERSION"),
    " mcap-rust/0.26"
);

/// Chunk compression.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Compression {
    /// zstd (default; what Foxglove files usually use).
    #[default]
    Zstd,
    /// lz4 (faster, larger).
    Lz4,
    /// Uncompressed chunks (still chunked and indexed).
    None,
}

/// Recorder options (builder).
#[derive(Clone, Debug, PartialEq)]
#[must_use = "builder methods return the updated builder"]
pub struct RecorderOptions {
    compression: Compression,
    chunk_size_bytes: u64,
    compression_level: u32,
    byte_limit: Option<u64>,
}

impl Default for RecorderOptions {
    fn default() -> Self {
        RecorderOptions {
            compression: Compression::Zstd,
            chunk_size_bytes: 1024 * 1024,
            compression_level: 1,
            byte_limit: None,
        }
    }
}

impl RecorderOptions {
    /// zstd level 1, 1 MiB chunks, no size limit.
    pub fn new() -> Self {
        Self::default()
    }

    /// Chunk compression (default zstd).
    pub fn compression(mut self, c: Compression) -> Self {
        self.compression = c;
        self
    }

    /// zstd level (default 1: on ridesim's JSON both faster and ~10 % smaller than zstd's own
    /// default 3; 0 = the codec default, 19 = smallest); ignored for lz4.
    pub fn compression_level(mut self, level: u32) -> Self {
        self.compression_level = level;
        self
    }

    /// Uncompressed size at which a chunk is closed, bytes (default 1 MiB).
    pub fn chunk_size_bytes(mut self, bytes: u64) -> Self {
        self.chunk_size_bytes = bytes.max(1);
        self
    }

    /// Maximum size of a file written by [`FileRecorder`], bytes (default none). Writing past it
    /// fails like a full disk would: a guard for long drives, and the way tests simulate a full
    /// disk.
    pub fn byte_limit(mut self, bytes: Option<u64>) -> Self {
        self.byte_limit = bytes;
        self
    }
}

/// What was written, from the MCAP writer's own statistics.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RecordStats {
    /// Messages written.
    pub message_count: u64,
    /// Messages per topic.
    pub topic_message_counts: BTreeMap<String, u64>,
    /// Chunks written.
    pub chunk_count: u32,
    /// Metadata records written.
    pub metadata_count: u32,
    /// Attachments written.
    pub attachment_count: u32,
    /// Log time of the first message, ns (0 if none).
    pub message_start_time_ns: u64,
    /// Log time of the last message, ns (0 if none).
    pub message_end_time_ns: u64,
}

/// Road window of the `/scene` topic: the road from `ROAD_BEHIND_M` behind the start of the
/// car's current `ROAD_STEP_M` cell to `ROAD_AHEAD_M` beyond its end. A new `/scene` message is
/// written whenever the car enters a new cell, so every `/scene` message is self-contained (a
/// seek in Foxglove shows the last one) and the file stays small on long drives.
const ROAD_STEP_M: f64 = 40.0;
const ROAD_BEHIND_M: f64 = 20.0;
const ROAD_AHEAD_M: f64 = 60.0;

struct Channels {
    tf: u16,
    scene: u16,
    body: u16,
    wheels: Corners<u16>,
}

/// Writes one drive as an MCAP file: chunked (zstd), indexed, with schemas, channels and
/// statistics repeated in the summary. Messages are JSON encoded into one reused buffer.
///
/// Call [`Recorder::finish`] and handle its error: dropping a recorder without it leaves an
/// unfinished file.
pub struct Recorder<W: Write + Seek> {
    writer: mcap::Writer<W>,
    channels: Channels,
    sequence: [u32; 8],
    buf: Vec<u8>,
    last_log_time_ns: u64,
    geometry: VehicleGeometry,
    road: RoadSurface,
    scene_cell: Option<i64>,
}

impl<W: Write + Seek> Recorder<W> {
    /// Starts a file on `w`: header, schemas and channels.
    ///
    /// # Errors
    /// Invalid geometry or road, or a write error.
    pub fn new(
        w: W,
        options: &RecorderOptions,
        geometry: VehicleGeometry,
        road: RoadSurface,
    ) -> RecordResult<Self> {
        geometry.validate()?;
        road.validate()?;
        let compression = match options.compression {
            Compression::Zstd => Some(mcap::Compression::Zstd),
            Compression::Lz4 => Some(mcap::Compression::Lz4),
            Compression::None => None,
        };
        // Every emit_*/repeat_* option stays at its default (indexed file, summary, statistics).
        // Single-threaded zstd: deterministic bytes on any machine, and faster on 2 cores.
        let mut writer = mcap::WriteOptions::new()
            .compression(compression)
            .compression_threads(0)
            .compression_level(options.compression_level)
            .chunk_size(Some(options.chunk_size_bytes))
            .profile("")
            .library(LIBRARY)
            .create(w)?;
        let mut schema_ids = BTreeMap::new();
        for (name, data) in SCHEMAS {
            let id = writer.add_schema(name, SCHEMA_ENCODING, data.as_bytes())?;
            schema_ids.insert(name, id);
        }
        let none = BTreeMap::new();
        let mut channel = |topic: &str, schema: &str| -> RecordResult<u16> {
            Ok(writer.add_channel(schema_ids[schema], topic, MESSAGE_ENCODING, &none)?)
        };
        let tf = channel(TOPIC_TF, "foxglove.FrameTransforms")?;
        let scene = channel(TOPIC_SCENE, "foxglove.SceneUpdate")?;
        let body = channel(TOPIC_BODY, "ridesim.Body")?;
        let mut wheels = Corners([0u16; 4]);
        for w in Wheel::ALL {
            wheels[w] = channel(wheel_topic(w), "ridesim.Wheel")?;
        }
        Ok(Recorder {
            writer,
            channels: Channels {
                tf,
                scene,
                body,
                wheels,
            },
            sequence: [0; 8],
            buf: Vec::with_capacity(64 * 1024),
            last_log_time_ns: 0,
            geometry,
            road,
            scene_cell: None,
        })
    }

    fn check_time(&mut self, log_time_ns: u64) -> RecordResult<()> {
        if log_time_ns == 0 || log_time_ns < self.last_log_time_ns {
            return Err(RecordError::BadLogTime {
                log_time_ns,
                previous_ns: self.last_log_time_ns,
            });
        }
        self.last_log_time_ns = log_time_ns;
        Ok(())
    }

    fn emit(&mut self, channel_id: u16, log_time_ns: u64) -> RecordResult<()> {
        let seq = &mut self.sequence[usize::from(channel_id) % 8];
        *seq = seq.wrapping_add(1);
        let header = MessageHeader {
            channel_id,
            sequence: *seq,
            log_time: log_time_ns,
            publish_time: log_time_ns,
        };
        self.writer.write_to_known_channel(&header, &self.buf)?;
        Ok(())
    }

    /// Writes a metadata record (e.g. `settings`, `summary`). Closes the current chunk, so call
    /// it at the start or the end of a drive, not per step.
    ///
    /// # Errors
    /// A write error.
    pub fn write_metadata(
        &mut self,
        name: &str,
        metadata: &BTreeMap<String, String>,
    ) -> RecordResult<()> {
        self.writer.write_metadata(&Metadata {
            name: name.to_owned(),
            metadata: metadata.clone(),
        })?;
        Ok(())
    }

    /// Writes an attachment (e.g. the vehicle JSON) with log and create time `log_time_ns`.
    ///
    /// # Errors
    /// A write error.
    pub fn attach(
        &mut self,
        log_time_ns: u64,
        name: &str,
        media_type: &str,
        data: &[u8],
    ) -> RecordResult<()> {
        self.writer.attach(&mcap::Attachment {
            log_time: log_time_ns,
            create_time: log_time_ns,
            name: name.to_owned(),
            media_type: media_type.to_owned(),
            data: Cow::Borrowed(data),
        })?;
        Ok(())
    }

    /// Writes `/body` and the four `/wheel/*` messages of one step.
    ///
    /// # Errors
    /// A non-finite value, a log time that is 0 or goes backwards, or a write error.
    pub fn write_signals(
        &mut self,
        log_time_ns: u64,
        body: &BodyFrame,
        wheels: &Corners<WheelFrame>,
    ) -> RecordResult<()> {
        self.check_time(log_time_ns)?;
        encode_body(&mut self.buf, log_time_ns, body)?;
        self.emit(self.channels.body, log_time_ns)?;
        for w in Wheel::ALL {
            encode_wheel(&mut self.buf, wheel_topic(w), log_time_ns, &wheels[w])?;
            self.emit(self.channels.wheels[w], log_time_ns)?;
        }
        Ok(())
    }

    /// Writes `/tf` for one step, and `/scene` when the car has entered a new road cell (and at
    /// the first call).
    ///
    /// # Errors
    /// A non-finite value, a bad log time, or a write error.
    pub fn write_pose(&mut self, log_time_ns: u64, pose: &PoseFrame) -> RecordResult<()> {
        self.check_time(log_time_ns)?;
        let (body, wheels) = transforms(&self.geometry, pose);
        encode_tf(&mut self.buf, log_time_ns, &body, &wheels)?;
        self.emit(self.channels.tf, log_time_ns)?;
        let cell = ((pose.x_m - self.road.start_x_m) / ROAD_STEP_M).floor() as i64;
        if self.scene_cell != Some(cell) {
            self.scene_cell = Some(cell);
            encode_scene(
                &mut self.buf,
                log_time_ns,
                &self.geometry,
                &self.road,
                cell as f64 * ROAD_STEP_M,
            )?;
            self.emit(self.channels.scene, log_time_ns)?;
        }
        Ok(())
    }

    /// Writes the summary section and footer, and returns the writer and the statistics.
    ///
    /// # Errors
    /// A write error (the file is then incomplete).
    pub fn finish(mut self) -> RecordResult<(W, RecordStats)> {
        let summary = self.writer.finish()?;
        let topics: BTreeMap<u16, String> = summary
            .channels
            .iter()
            .map(|(id, c)| (*id, c.topic.clone()))
            .collect();
        let stats = summary.stats.unwrap_or_default();
        let topic_message_counts = topics
            .iter()
            .map(|(id, t)| {
                let n = stats.channel_message_counts.get(id).copied().unwrap_or(0);
                (t.clone(), n)
            })
            .collect();
        let out = RecordStats {
            message_count: stats.message_count,
            topic_message_counts,
            chunk_count: stats.chunk_count,
            metadata_count: stats.metadata_count,
            attachment_count: stats.attachment_count,
            message_start_time_ns: stats.message_start_time,
            message_end_time_ns: stats.message_end_time,
        };
        Ok((self.writer.into_inner(), out))
    }
}

fn encode_body(buf: &mut Vec<u8>, t: u64, b: &BodyFrame) -> RecordResult<()> {
    let mut j = Json::new(buf, TOPIC_BODY, t);
    j.begin_object();
    j.time("timestamp", t);
    j.num("t_s", b.t_s)?;
    j.num("distance_m", b.distance_m)?;
    j.num("heave_m", b.heave_m)?;
    j.num("roll_rad", b.roll_rad)?;
    j.num("pitch_rad", b.pitch_rad)?;
    j.num("heave_rate_m_per_s", b.heave_rate_m_per_s)?;
    j.num("roll_rate_rad_per_s", b.roll_rate_rad_per_s)?;
    j.num("pitch_rate_rad_per_s", b.pitch_rate_rad_per_s)?;
    j.num("heave_acc_m_per_s2", b.heave_acc_m_per_s2)?;
    j.num("roll_acc_rad_per_s2", b.roll_acc_rad_per_s2)?;
    j.num("pitch_acc_rad_per_s2", b.pitch_acc_rad_per_s2)?;
    j.num("heave_acc_wk_m_s2", b.heave_acc_wk_m_per_s2)?;
    j.end_object();
    j.finish();
    Ok(())
}

fn encode_wheel(
    buf: &mut Vec<u8>,
    topic: &'static str,
    t: u64,
    w: &WheelFrame,
) -> RecordResult<()> {
    let mut j = Json::new(buf, topic, t);
    j.begin_object();
    j.time("timestamp", t);
    j.num("hop_m", w.hop_m)?;
    j.num("hop_rate_m_per_s", w.hop_rate_m_per_s)?;
    j.num("road_m", w.road_m)?;
    j.num("body_corner_m", w.body_corner_m)?;
    j.num("suspension_travel_m", w.suspension_travel_m)?;
    j.num("tire_deflection_m", w.tire_deflection_m)?;
    j.num("tire_load_n", w.tire_load_n)?;
    j.num("dynamic_load_n", w.dynamic_load_n)?;
    j.bool("in_contact", w.in_contact);
    if let Some(f) = &w.suspension {
        j.num("damper_force_n", f.damper_force_n)?;
        j.num("bump_stop_force_n", f.bump_stop_force_n)?;
        j.num("rebound_stop_force_n", f.rebound_stop_force_n)?;
    }
    j.end_object();
    j.finish();
    Ok(())
}

fn transform(j: &mut Json, t: u64, parent: &str, child: &str, tr: &Transform) -> RecordResult<()> {
    j.begin_object_item();
    j.time("timestamp", t);
    j.str("parent_frame_id", parent);
    j.str("child_frame_id", child);
    j.vec3("translation", tr.translation)?;
    j.quat("rotation", tr.rotation)?;
    j.end_object();
    Ok(())
}

fn encode_tf(
    buf: &mut Vec<u8>,
    t: u64,
    body: &Transform,
    wheels: &Corners<Transform>,
) -> RecordResult<()> {
    let mut j = Json::new(buf, TOPIC_TF, t);
    j.begin_object();
    j.begin_array_field("transforms");
    transform(&mut j, t, WORLD_FRAME, BODY_FRAME, body)?;
    for w in Wheel::ALL {
        transform(&mut j, t, BODY_FRAME, wheel_frame(w), &wheels[w])?;
    }
    j.end_array();
    j.end_object();
    j.finish();
    Ok(())
}

const IDENTITY: [f64; 4] = [0.0, 0.0, 0.0, 1.0];
/// +90° about x: a cylinder's axis (z) along the wheel's axle (y).
const AXLE_ALONG_Y: [f64; 4] = [
    std::f64::consts::FRAC_1_SQRT_2,
    0.0,
    0.0,
    std::f64::consts::FRAC_1_SQRT_2,
];
const ENTITY_ARRAYS: [&str; 8] = [
    "arrows",
    "cubes",
    "spheres",
    "cylinders",
    "lines",
    "triangles",
    "texts",
    "models",
];

/// One SceneEntity whose only non-empty primitive array is `kind`, filled by `fill`.
fn entity(
    j: &mut Json,
    t: u64,
    frame_id: &str,
    id: &str,
    frame_locked: bool,
    kind: &'static str,
    fill: impl FnOnce(&mut Json) -> RecordResult<()>,
) -> RecordResult<()> {
    j.begin_object_item();
    j.time("timestamp", t);
    j.str("frame_id", frame_id);
    j.str("id", id);
    j.time("lifetime", 0);
    j.bool("frame_locked", frame_locked);
    j.empty_array_field("metadata");
    let mut fill = Some(fill);
    for a in ENTITY_ARRAYS {
        if a == kind {
            j.begin_array_field(a);
            if let Some(f) = fill.take() {
                f(j)?;
            }
            j.end_array();
        } else {
            j.empty_array_field(a);
        }
    }
    j.end_object();
    Ok(())
}

fn pose(j: &mut Json, position: [f64; 3], orientation: [f64; 4]) -> RecordResult<()> {
    j.begin_object_field("pose");
    j.vec3("position", position)?;
    j.quat("orientation", orientation)?;
    j.end_object();
    Ok(())
}

/// Rounds a display coordinate to 10 µm (shorter JSON; the signal topics keep full precision).
fn display(v: f64) -> f64 {
    (v * 1e5).round() / 1e5
}

fn encode_scene(
    buf: &mut Vec<u8>,
    t: u64,
    g: &VehicleGeometry,
    road: &RoadSurface,
    cell_start_m: f64,
) -> RecordResult<()> {
    let mut j = Json::new(buf, TOPIC_SCENE, t);
    j.begin_object();
    j.empty_array_field("deletions");
    j.begin_array_field("entities");
    entity(&mut j, t, BODY_FRAME, "car_body", true, "cubes", |j| {
        j.begin_object_item();
        pose(j, g.body_center_m, IDENTITY)?;
        j.vec3("size", g.body_size_m)?;
        j.color("color", [0.20, 0.45, 0.80, 0.55])?;
        j.end_object();
        Ok(())
    })?;
    for w in Wheel::ALL {
        let id = match w {
            Wheel::FL => "car_wheel_fl",
            Wheel::FR => "car_wheel_fr",
            Wheel::RL => "car_wheel_rl",
            Wheel::RR => "car_wheel_rr",
        };
        entity(&mut j, t, wheel_frame(w), id, true, "cylinders", |j| {
            j.begin_object_item();
            pose(j, [0.0, 0.0, 0.0], AXLE_ALONG_Y)?;
            let d = 2.0 * g.wheel_radius_m;
            j.vec3("size", [d, d, g.wheel_width_m])?;
            j.num("bottom_scale", 1.0)?;
            j.num("top_scale", 1.0)?;
            j.color("color", [0.12, 0.12, 0.12, 1.0])?;
            j.end_object();
            Ok(())
        })?;
    }
    // Road window in samples, clamped to the profile.
    let n = road.left_m.len();
    let lo_x = cell_start_m - ROAD_BEHIND_M;
    let hi_x = cell_start_m + ROAD_STEP_M + ROAD_AHEAD_M;
    let i0 = ((lo_x / road.dx_m).floor().max(0.0) as usize).min(n);
    let i1 = (((hi_x / road.dx_m).ceil() + 1.0).max(0.0) as usize).min(n);
    let x = |i: usize| road.start_x_m + i as f64 * road.dx_m;
    let window_min_z = road.left_m[i0..i1]
        .iter()
        .chain(&road.right_m[i0..i1])
        .fold(0.0_f64, |a, &b| a.min(b));
    let tracks = [
        (road.left_y_m, &road.left_m),
        (road.right_y_m, &road.right_m),
    ];
    entity(&mut j, t, WORLD_FRAME, "road_tracks", false, "lines", |j| {
        for (y, z) in tracks {
            j.begin_object_item();
            j.uint("type", 0); // LINE_STRIP
            pose(j, [0.0, 0.0, 0.0], IDENTITY)?;
            j.num("thickness", g.wheel_width_m)?;
            j.bool("scale_invariant", false);
            j.begin_array_field("points");
            for (i, zi) in z.iter().enumerate().take(i1).skip(i0) {
                j.vec3_item([display(x(i)), y, display(*zi)])?;
            }
            j.end_array();
            j.color("color", [0.35, 0.35, 0.35, 1.0])?;
            j.empty_array_field("colors");
            j.empty_array_field("indices");
            j.end_object();
        }
        Ok(())
    })?;
    // A flat ground slab under the window, for orientation.
    let width = (road.left_y_m - road.right_y_m).abs() + 2.0;
    let mid_y = (road.left_y_m + road.right_y_m) / 2.0;
    let (gx0, gx1) = if i1 > i0 {
        (x(i0), x(i1 - 1))
    } else {
        (lo_x, hi_x)
    };
    entity(&mut j, t, WORLD_FRAME, "road_ground", false, "cubes", |j| {
        j.begin_object_item();
        let z = display(window_min_z - 0.03);
        pose(j, [display((gx0 + gx1) / 2.0), mid_y, z], IDENTITY)?;
        j.vec3("size", [display((gx1 - gx0).max(0.1)), width, 0.01])?;
        j.color("color", [0.55, 0.6, 0.55, 1.0])?;
        j.end_object();
        Ok(())
    })?;
    j.end_array();
    j.end_object();
    j.finish();
    Ok(())
}

/// A writer that fails once `limit` bytes would be exceeded, like a full disk (or passes
/// everything through when the limit is `None`).
#[derive(Debug)]
pub struct LimitedWriter<W> {
    inner: W,
    limit: Option<u64>,
    position: u64,
}

impl<W> LimitedWriter<W> {
    /// Wraps `inner`, failing writes that would go past `limit` bytes.
    pub fn new(inner: W, limit: Option<u64>) -> Self {
        LimitedWriter {
            inner,
            limit,
            position: 0,
        }
    }

    /// The wrapped writer.
    pub fn into_inner(self) -> W {
        self.inner
    }
}

impl<W: Write> Write for LimitedWriter<W> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        if let Some(limit) = self.limit
            && self.position + buf.len() as u64 > limit
        {
            return Err(io::Error::new(
                io::ErrorKind::StorageFull,
                format!("file size limit of {limit} bytes reached"),
            ));
        }
        let n = self.inner.write(buf)?;
        self.position += n as u64;
        Ok(n)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

impl<W: Seek> Seek for LimitedWriter<W> {
    fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> {
        self.position = self.inner.seek(pos)?;
        Ok(self.position)
    }
}

/// The writer under a [`FileRecorder`].
pub type FileWriter = BufWriter<LimitedWriter<File>>;

/// A [`Recorder`] writing to `path` through a temporary file in the same folder
/// (`.NAME.tmp-PID`), renamed to `path` by [`FileRecorder::finish`]. If the recorder is dropped
/// unfinished (an error, a panic), the temporary file is removed: the target path never holds a
/// truncated file.
pub struct FileRecorder {
    recorder: Option<Recorder<FileWriter>>,
    temp: PathBuf,
    target: PathBuf,
    overwrite: bool,
}

/// The temporary path used while writing `path`.
pub fn temp_path_for(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "recording.mcap".into());
    let tmp = format!(".{name}.tmp-{}", std::process::id());
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.join(tmp),
        _ => PathBuf::from(tmp),
    }
}

/// The error for a target that is not a regular file (naming what it is).
fn not_regular(path: &Path, t: fs::FileType) -> RecordError {
    #[cfg(unix)]
    let what = {
        use std::os::unix::fs::FileTypeExt;
        if t.is_symlink() {
            "a symbolic link"
        } else if t.is_fifo() {
            "a FIFO (named pipe)"
        } else if t.is_char_device() {
            "a character device"
        } else if t.is_block_device() {
            "a block device"
        } else if t.is_socket() {
            "a socket"
        } else {
            "not a regular file"
        }
    };
    #[cfg(not(unix))]
    let what = if t.is_symlink() {
        "a symbolic link"
    } else {
        "not a regular file"
    };
    RecordError::Io {
        what: "refusing to write MCAP file",
        path: path.to_owned(),
        source: io::Error::other(format!(
            "it is {what}, not a regular file (refusing to write through or replace it)"
        )),
    }
}

impl FileRecorder {
    /// Checks the target and starts writing the temporary file.
    ///
    /// # Errors
    /// [`RecordError::Exists`] if `path` exists and `overwrite` is false; [`RecordError::Io`] if
    /// `path` is a folder, a symbolic link, a FIFO, a device or a socket (only regular files are
    /// ever replaced), or its folder is missing or not writable; setup errors. The temporary file
    /// is created exclusively (never through a link).
    pub fn create(
        path: &Path,
        overwrite: bool,
        options: &RecorderOptions,
        geometry: VehicleGeometry,
        road: RoadSurface,
    ) -> RecordResult<Self> {
        match fs::symlink_metadata(path) {
            Ok(m) if m.is_dir() => {
                return Err(RecordError::Io {
                    what: "cannot write MCAP file",
                    path: path.to_owned(),
                    source: io::Error::new(io::ErrorKind::IsADirectory, "it is a directory"),
                });
            }
            // Never write through or replace a link, a FIFO, a device or a socket.
            Ok(m) if !m.is_file() => return Err(not_regular(path, m.file_type())),
            Ok(_) if !overwrite => {
                return Err(RecordError::Exists {
                    path: path.to_owned(),
                });
            }
            _ => {}
        }
        let temp = temp_path_for(path);
        // The temporary name holds our process id: an entry there is stale (a dead process
        // whose id was reused). Remove it without following links, then create exclusively.
        if let Ok(m) = fs::symlink_metadata(&temp) {
            let _ = if m.is_dir() {
                fs::remove_dir_all(&temp)
            } else {
                fs::remove_file(&temp)
            };
        }
        let file = fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&temp)
            .map_err(|source| RecordError::Io {
                what: "cannot create MCAP file",
                path: path.to_owned(),
                source,
            })?;
        let mut me = FileRecorder {
            recorder: None,
            temp,
            target: path.to_owned(),
            overwrite,
        };
        let sink =
            BufWriter::with_capacity(256 * 1024, LimitedWriter::new(file, options.byte_limit));
        me.recorder = Some(Recorder::new(sink, options, geometry, road)?);
        Ok(me)
    }

    /// The temporary file being written.
    pub fn temp_path(&self) -> &Path {
        &self.temp
    }

    /// The final path.
    pub fn target_path(&self) -> &Path {
        &self.target
    }

    /// The recorder.
    pub fn recorder(&mut self) -> &mut Recorder<FileWriter> {
        self.recorder
            .as_mut()
            .expect("FileRecorder used after finish")
    }

    /// Finishes the MCAP file, syncs it to disk and renames it to the target path.
    ///
    /// # Errors
    /// Any write, sync or rename error; the temporary file is then removed.
    pub fn finish(mut self) -> RecordResult<RecordStats> {
        let recorder = self.recorder.take().expect("FileRecorder finished twice");
        let (sink, stats) = recorder.finish()?;
        let io_err = |what: &'static str, path: &Path| {
            let path = path.to_owned();
            move |source| RecordError::Io { what, path, source }
        };
        let file = sink
            .into_inner()
            .map_err(|e| e.into_error())
            .map_err(io_err("cannot write MCAP file", &self.target))?
            .into_inner();
        file.sync_all()
            .map_err(io_err("cannot write MCAP file", &self.target))?;
        drop(file);
        match fs::symlink_metadata(&self.target) {
            Ok(m) if !m.is_file() => return Err(not_regular(&self.target, m.file_type())),
            Ok(_) if !self.overwrite => {
                return Err(RecordError::Exists {
                    path: self.target.clone(),
                });
            }
            _ => {}
        }
        if self.overwrite {
            fs::rename(&self.temp, &self.target)
                .map_err(io_err("cannot move MCAP file into place at", &self.target))?;
        } else {
            // No replace: a hard link fails if a file appeared at the target meanwhile.
            match fs::hard_link(&self.temp, &self.target) {
                Ok(()) => {
                    let _ = fs::remove_file(&self.temp);
                }
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists => {
                    return Err(RecordError::Exists {
                        path: self.target.clone(),
                    });
                }
                // A file system without hard links.
                Err(_) => fs::rename(&self.temp, &self.target)
                    .map_err(io_err("cannot move MCAP file into place at", &self.target))?,
            }
        }
        self.temp = PathBuf::new();
        Ok(stats)
    }
}

impl Drop for FileRecorder {
    fn drop(&mut self) {
        if !self.temp.as_os_str().is_empty() {
            // Remove the name first; the writer's own Drop may still write into the unlinked file.
            let _ = fs::remove_file(&self.temp);
        }
    }
}
