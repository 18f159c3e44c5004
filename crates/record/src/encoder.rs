//! The JSON messages of a drive, shared by the MCAP [`Recorder`](crate::Recorder) and the live
//! [`LiveServer`](crate::LiveServer): [`MessageEncoder`] turns one step's frames into the bytes of
//! each topic's message (`/tf`, `/scene` when the road window moves, `/body`, `/wheel/*`), and
//! checks log times and finite values once for every sink.

use crate::cdr::{self, SignalEncoding};
use crate::error::{RecordError, RecordResult};
use crate::frames::{
    BODY_FRAME, BodyFrame, PoseFrame, RoadSurface, Transform, VehicleGeometry, WORLD_FRAME,
    WheelFrame, transforms, wheel_frame,
};
use crate::json::{Json, Key, key};
use crate::schemas::{
    MESSAGE_ENCODING, SCHEMA_ENCODING, SCHEMAS, TOPIC_BODY, TOPIC_SCENE, TOPIC_TF, TOPICS,
    wheel_topic,
};
use ridesim_model::{Corners, Wheel};

/// A topic of a drive, in channel-id order ([`TOPICS`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Topic {
    /// `/tf` (`foxglove.FrameTransforms`).
    Tf,
    /// `/scene` (`foxglove.SceneUpdate`).
    Scene,
    /// `/body` (`ridesim.Body`).
    Body,
    /// `/wheel/{fl,fr,rl,rr}` (`ridesim.Wheel`).
    Wheel(Wheel),
}

impl Topic {
    /// Every topic, in channel-id order (the order of [`TOPICS`]).
    pub const ALL: [Topic; 7] = [
        Topic::Tf,
        Topic::Scene,
        Topic::Body,
        Topic::Wheel(Wheel::FL),
        Topic::Wheel(Wheel::FR),
        Topic::Wheel(Wheel::RL),
        Topic::Wheel(Wheel::RR),
    ];

    /// Position in [`Topic::ALL`] and [`TOPICS`] (0..7).
    pub const fn index(self) -> usize {
        match self {
            Topic::Tf => 0,
            Topic::Scene => 1,
            Topic::Body => 2,
            Topic::Wheel(Wheel::FL) => 3,
            Topic::Wheel(Wheel::FR) => 4,
            Topic::Wheel(Wheel::RL) => 5,
            Topic::Wheel(Wheel::RR) => 6,
        }
    }

    /// The topic name (`/tf`, ...).
    pub const fn name(self) -> &'static str {
        TOPICS[self.index()].0
    }

    /// The schema name (`foxglove.FrameTransforms`, ...).
    pub const fn schema_name(self) -> &'static str {
        TOPICS[self.index()].1
    }

    /// The schema and encodings the topic is written with when the signals are in `encoding`
    /// (the wheels' CDR layout with the suspension elements' forces if `forces`): `/tf` and
    /// `/scene` are JSON either way. The one mapping the recorder, the live view and the
    /// checker use.
    pub(crate) fn schema(self, encoding: SignalEncoding, forces: bool) -> TopicSchema {
        let ros2 = |name| TopicSchema {
            name,
            schema_encoding: cdr::ROS2_SCHEMA_ENCODING,
            text: cdr::schema_text(name).expect("every CDR schema is embedded"),
            message_encoding: cdr::CDR_MESSAGE_ENCODING,
        };
        match (self, encoding) {
            (Topic::Tf | Topic::Scene, _) | (_, SignalEncoding::Json) => {
                let name = self.schema_name();
                let (_, text) = SCHEMAS
                    .iter()
                    .find(|(n, _)| *n == name)
                    .expect("every JSON Schema is embedded");
                TopicSchema {
                    name,
                    schema_encoding: SCHEMA_ENCODING,
                    text,
                    message_encoding: MESSAGE_ENCODING,
                }
            }
            (Topic::Body, SignalEncoding::Cdr) => ros2(cdr::CDR_BODY_SCHEMA),
            (Topic::Wheel(_), SignalEncoding::Cdr) if forces => {
                ros2(cdr::CDR_WHEEL_ELEMENTS_SCHEMA)
            }
            (Topic::Wheel(_), SignalEncoding::Cdr) => ros2(cdr::CDR_WHEEL_SCHEMA),
        }
    }

    /// Every schema the topic may have in a ridesim file (each encoding, with and without the
    /// forces), without repeats, JSON first.
    pub(crate) fn schemas(self) -> Vec<TopicSchema> {
        let mut all: Vec<TopicSchema> = Vec::new();
        for encoding in [SignalEncoding::Json, SignalEncoding::Cdr] {
            for forces in [false, true] {
                let s = self.schema(encoding, forces);
                if !all.contains(&s) {
                    all.push(s);
                }
            }
        }
        all
    }
}

/// A topic's schema (name, schema encoding, text) and message encoding ([`Topic::schema`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct TopicSchema {
    pub(crate) name: &'static str,
    pub(crate) schema_encoding: &'static str,
    pub(crate) text: &'static str,
    pub(crate) message_encoding: &'static str,
}

/// Road window of the `/scene` topic: the road from `ROAD_BEHIND_M` behind the start of the
/// car's current `ROAD_STEP_M` cell to `ROAD_AHEAD_M` beyond its end. A new `/scene` message is
/// written whenever the car enters a new cell, so every `/scene` message is self-contained (a
/// seek in Foxglove shows the last one) and the file stays small on long drives.
const ROAD_STEP_M: f64 = 40.0;
const ROAD_BEHIND_M: f64 = 20.0;
const ROAD_AHEAD_M: f64 = 60.0;

/// Encodes a drive's steps into the JSON message of each topic, one reused buffer for all.
///
/// Each call hands every message it makes to `emit(topic, json_bytes)` in order; the sink
/// (an MCAP file, a WebSocket server) gives it the log time it passed in. Log times must be
/// above 0 and never decrease across calls; every number must be finite.
#[derive(Debug)]
pub struct MessageEncoder {
    geometry: VehicleGeometry,
    road: RoadSurface,
    scene_cell: Option<i64>,
    buf: Vec<u8>,
    last_log_time_ns: u64,
    signal_encoding: SignalEncoding,
    suspension_forces: bool,
}

impl MessageEncoder {
    /// An encoder for a car of `geometry` over `road`, every topic in JSON (what the live view
    /// sends; the recorder picks its signal encoding with [`MessageEncoder::signal_encoding`]).
    ///
    /// # Errors
    /// Invalid geometry or road.
    pub fn new(geometry: VehicleGeometry, road: RoadSurface) -> RecordResult<Self> {
        geometry.validate()?;
        road.validate()?;
        Ok(MessageEncoder {
            geometry,
            road,
            scene_cell: None,
            buf: Vec::with_capacity(64 * 1024),
            last_log_time_ns: 0,
            signal_encoding: SignalEncoding::Json,
            suspension_forces: false,
        })
    }

    /// Encodes `/body` and `/wheel/*` with `encoding`. With [`SignalEncoding::Cdr`] the wheel
    /// layout is fixed for the whole drive: `suspension_forces` says whether every wheel frame
    /// carries the suspension elements' forces (`ridesim_msgs/msg/WheelWithElements`) or none
    /// does (`ridesim_msgs/msg/Wheel`); a frame that differs is refused. JSON writes the forces
    /// of the frames that have them.
    pub fn signal_encoding(mut self, encoding: SignalEncoding, suspension_forces: bool) -> Self {
        self.signal_encoding = encoding;
        self.suspension_forces = suspension_forces;
        self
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

    /// Makes the next [`MessageEncoder::pose`] write `/scene` even if the car is still in the
    /// same road cell (for a viewer that subscribed after the last one).
    pub fn resend_scene(&mut self) {
        self.scene_cell = None;
    }

    /// `/body` and the four `/wheel/*` messages of one step.
    ///
    /// # Errors
    /// A non-finite value, a log time that is 0 or goes backwards, or an error of `emit`.
    pub fn signals(
        &mut self,
        log_time_ns: u64,
        body: &BodyFrame,
        wheels: &Corners<WheelFrame>,
        emit: &mut dyn FnMut(Topic, &[u8]) -> RecordResult<()>,
    ) -> RecordResult<()> {
        self.check_time(log_time_ns)?;
        let t = log_time_ns;
        match self.signal_encoding {
            SignalEncoding::Json => encode_body(&mut self.buf, t, body)?,
            SignalEncoding::Cdr => cdr::encode_body(&mut self.buf, TOPIC_BODY, t, body)?,
        }
        emit(Topic::Body, &self.buf)?;
        for w in Wheel::ALL {
            let (topic, frame) = (wheel_topic(w), &wheels[w]);
            match self.signal_encoding {
                SignalEncoding::Json => encode_wheel(&mut self.buf, topic, t, frame)?,
                SignalEncoding::Cdr => {
                    cdr::encode_wheel(&mut self.buf, topic, t, frame, self.suspension_forces)?
                }
            }
            emit(Topic::Wheel(w), &self.buf)?;
        }
        Ok(())
    }

    /// `/tf` of one step, and `/scene` when the car has entered a new road cell (and at the
    /// first call, and after [`MessageEncoder::resend_scene`]).
    ///
    /// # Errors
    /// A non-finite value, a bad log time, or an error of `emit`.
    pub fn pose(
        &mut self,
        log_time_ns: u64,
        pose: &PoseFrame,
        emit: &mut dyn FnMut(Topic, &[u8]) -> RecordResult<()>,
    ) -> RecordResult<()> {
        self.check_time(log_time_ns)?;
        let (body, wheels) = transforms(&self.geometry, pose);
        encode_tf(&mut self.buf, log_time_ns, &body, &wheels)?;
        emit(Topic::Tf, &self.buf)?;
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
            emit(Topic::Scene, &self.buf)?;
        }
        Ok(())
    }
}

fn encode_body(buf: &mut Vec<u8>, t: u64, b: &BodyFrame) -> RecordResult<()> {
    let mut j = Json::new(buf, TOPIC_BODY, t);
    j.begin_object();
    j.time(key!("timestamp"), t);
    j.num(key!("t_s"), b.t_s)?;
    j.num(key!("distance_m"), b.distance_m)?;
    j.num(key!("heave_m"), b.heave_m)?;
    j.num(key!("roll_rad"), b.roll_rad)?;
    j.num(key!("pitch_rad"), b.pitch_rad)?;
    j.num(key!("heave_rate_m_per_s"), b.heave_rate_m_per_s)?;
    j.num(key!("roll_rate_rad_per_s"), b.roll_rate_rad_per_s)?;
    j.num(key!("pitch_rate_rad_per_s"), b.pitch_rate_rad_per_s)?;
    j.num(key!("heave_acc_m_per_s2"), b.heave_acc_m_per_s2)?;
    j.num(key!("roll_acc_rad_per_s2"), b.roll_acc_rad_per_s2)?;
    j.num(key!("pitch_acc_rad_per_s2"), b.pitch_acc_rad_per_s2)?;
    j.num(key!("heave_acc_wk_m_s2"), b.heave_acc_wk_m_per_s2)?;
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
    j.time(key!("timestamp"), t);
    j.num(key!("hop_m"), w.hop_m)?;
    j.num(key!("hop_rate_m_per_s"), w.hop_rate_m_per_s)?;
    j.num(key!("road_m"), w.road_m)?;
    j.num(key!("body_corner_m"), w.body_corner_m)?;
    j.num(key!("suspension_travel_m"), w.suspension_travel_m)?;
    j.num(key!("tire_deflection_m"), w.tire_deflection_m)?;
    j.num(key!("tire_load_n"), w.tire_load_n)?;
    j.num(key!("dynamic_load_n"), w.dynamic_load_n)?;
    j.bool(key!("in_contact"), w.in_contact);
    if let Some(f) = &w.suspension {
        j.num(key!("damper_force_n"), f.damper_force_n)?;
        j.num(key!("bump_stop_force_n"), f.bump_stop_force_n)?;
        j.num(key!("rebound_stop_force_n"), f.rebound_stop_force_n)?;
    }
    j.end_object();
    j.finish();
    Ok(())
}

fn transform(j: &mut Json, t: u64, parent: &str, child: &str, tr: &Transform) -> RecordResult<()> {
    j.begin_object_item();
    j.time(key!("timestamp"), t);
    j.str(key!("parent_frame_id"), parent);
    j.str(key!("child_frame_id"), child);
    j.vec3(key!("translation"), tr.translation)?;
    j.quat(key!("rotation"), tr.rotation)?;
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
    j.begin_array_field(key!("transforms"));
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
const ENTITY_ARRAYS: [Key; 8] = [
    key!("arrows"),
    key!("cubes"),
    key!("spheres"),
    key!("cylinders"),
    key!("lines"),
    key!("triangles"),
    key!("texts"),
    key!("models"),
];

/// One SceneEntity whose only non-empty primitive array is `kind`, filled by `fill`.
fn entity(
    j: &mut Json,
    t: u64,
    frame_id: &str,
    id: &str,
    frame_locked: bool,
    kind: Key,
    fill: impl FnOnce(&mut Json) -> RecordResult<()>,
) -> RecordResult<()> {
    j.begin_object_item();
    j.time(key!("timestamp"), t);
    j.str(key!("frame_id"), frame_id);
    j.str(key!("id"), id);
    j.time(key!("lifetime"), 0);
    j.bool(key!("frame_locked"), frame_locked);
    j.empty_array_field(key!("metadata"));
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
    j.begin_object_field(key!("pose"));
    j.vec3(key!("position"), position)?;
    j.quat(key!("orientation"), orientation)?;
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
    j.empty_array_field(key!("deletions"));
    j.begin_array_field(key!("entities"));
    entity(
        &mut j,
        t,
        BODY_FRAME,
        "car_body",
        true,
        key!("cubes"),
        |j| {
            j.begin_object_item();
            pose(j, g.body_center_m, IDENTITY)?;
            j.vec3(key!("size"), g.body_size_m)?;
            j.color(key!("color"), [0.20, 0.45, 0.80, 0.55])?;
            j.end_object();
            Ok(())
        },
    )?;
    for w in Wheel::ALL {
        let id = match w {
            Wheel::FL => "car_wheel_fl",
            Wheel::FR => "car_wheel_fr",
            Wheel::RL => "car_wheel_rl",
            Wheel::RR => "car_wheel_rr",
        };
        entity(
            &mut j,
            t,
            wheel_frame(w),
            id,
            true,
            key!("cylinders"),
            |j| {
                j.begin_object_item();
                pose(j, [0.0, 0.0, 0.0], AXLE_ALONG_Y)?;
                let d = 2.0 * g.wheel_radius_m;
                j.vec3(key!("size"), [d, d, g.wheel_width_m])?;
                j.num(key!("bottom_scale"), 1.0)?;
                j.num(key!("top_scale"), 1.0)?;
                j.color(key!("color"), [0.12, 0.12, 0.12, 1.0])?;
                j.end_object();
                Ok(())
            },
        )?;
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
    entity(
        &mut j,
        t,
        WORLD_FRAME,
        "road_tracks",
        false,
        key!("lines"),
        |j| {
            for (y, z) in tracks {
                j.begin_object_item();
                j.uint(key!("type"), 0); // LINE_STRIP
                pose(j, [0.0, 0.0, 0.0], IDENTITY)?;
                j.num(key!("thickness"), g.wheel_width_m)?;
                j.bool(key!("scale_invariant"), false);
                j.begin_array_field(key!("points"));
                for (i, zi) in z.iter().enumerate().take(i1).skip(i0) {
                    j.vec3_item([display(x(i)), y, display(*zi)])?;
                }
                j.end_array();
                j.color(key!("color"), [0.35, 0.35, 0.35, 1.0])?;
                j.empty_array_field(key!("colors"));
                j.empty_array_field(key!("indices"));
                j.end_object();
            }
            Ok(())
        },
    )?;
    // A flat ground slab under the window, for orientation.
    let width = (road.left_y_m - road.right_y_m).abs() + 2.0;
    let mid_y = (road.left_y_m + road.right_y_m) / 2.0;
    let (gx0, gx1) = if i1 > i0 {
        (x(i0), x(i1 - 1))
    } else {
        (lo_x, hi_x)
    };
    entity(
        &mut j,
        t,
        WORLD_FRAME,
        "road_ground",
        false,
        key!("cubes"),
        |j| {
            j.begin_object_item();
            let z = display(window_min_z - 0.03);
            pose(j, [display((gx0 + gx1) / 2.0), mid_y, z], IDENTITY)?;
            j.vec3(key!("size"), [display((gx1 - gx0).max(0.1)), width, 0.01])?;
            j.color(key!("color"), [0.55, 0.6, 0.55, 1.0])?;
            j.end_object();
            Ok(())
        },
    )?;
    j.end_array();
    j.end_object();
    j.finish();
    Ok(())
}
