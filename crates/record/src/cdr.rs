//! The compact encoding of the signal topics `/body` and `/wheel/*`: ROS 2 messages
//! (`ros2msg` schemas, shipped in `schemas/ridesim_msgs/`) serialised as CDR, little-endian —
//! MCAP's well-known `cdr` message encoding, which Foxglove, Lichtblick, PlotJuggler and the
//! ROS 2 tools decode from the schema text alone.
//!
//! Every message is a fixed layout with no padding: the 4-byte encapsulation header
//! `00 01 00 00` (CDR, little-endian), the timestamp (`int32 sec`, `uint32 nanosec`), the
//! `float64` fields in the schema's order, then `bool in_contact` for a wheel. A `/body` message
//! is 108 bytes, a `/wheel/*` 77 (101 with the suspension elements' forces), against 300–500
//! bytes of JSON: less to compress is what lets the recorder write 1 M messages/s on two cores
//! (docs/foxglove.md).
//!
//! [`decode_message`] turns a message of either encoding back into the object the JSON encoding
//! writes (the timestamp as `{sec, nsec}`), so readers need not care which one a file uses.

use crate::error::{RecordError, RecordResult};
use crate::frames::{BodyFrame, SuspensionForces, WheelFrame};
use serde_json::{Map, Number, Value};

/// Which encoding the signal topics `/body` and `/wheel/*` use (`/tf` and `/scene` are always
/// JSON with Foxglove's JSON Schemas: 1 % of a drive's messages).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum SignalEncoding {
    /// ROS 2 CDR with `ros2msg` schemas `ridesim_msgs/msg/{Body,Wheel,WheelWithElements}`
    /// (default: about a quarter of the bytes of JSON, written about twice as fast).
    #[default]
    Cdr,
    /// JSON with the JSON Schemas `ridesim.Body` and `ridesim.Wheel` (readable as text).
    Json,
}

impl SignalEncoding {
    /// `cdr` or `json`: the MCAP message encoding of the signal channels.
    pub const fn message_encoding(self) -> &'static str {
        match self {
            SignalEncoding::Cdr => CDR_MESSAGE_ENCODING,
            SignalEncoding::Json => crate::schemas::MESSAGE_ENCODING,
        }
    }
}

impl std::str::FromStr for SignalEncoding {
    type Err = String;

    /// `cdr` or `json`.
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "cdr" => Ok(SignalEncoding::Cdr),
            "json" => Ok(SignalEncoding::Json),
            other => Err(format!("{other:?} is not one of \"cdr\", \"json\"")),
        }
    }
}

/// MCAP message encoding of the CDR signal channels.
pub const CDR_MESSAGE_ENCODING: &str = "cdr";
/// MCAP schema encoding of the CDR signal channels' schemas.
pub const ROS2_SCHEMA_ENCODING: &str = "ros2msg";

/// Schema name of `/body` in CDR.
pub const CDR_BODY_SCHEMA: &str = "ridesim_msgs/msg/Body";
/// Schema name of `/wheel/*` in CDR, for a vehicle without nonlinear suspension elements.
pub const CDR_WHEEL_SCHEMA: &str = "ridesim_msgs/msg/Wheel";
/// Schema name of `/wheel/*` in CDR with the suspension elements' forces.
pub const CDR_WHEEL_ELEMENTS_SCHEMA: &str = "ridesim_msgs/msg/WheelWithElements";

/// Name and `ros2msg` text (with its `builtin_interfaces/Time` dependency) of each CDR schema.
pub const CDR_SCHEMAS: [(&str, &str); 3] = [
    (
        CDR_BODY_SCHEMA,
        include_str!("../schemas/ridesim_msgs/Body.msg"),
    ),
    (
        CDR_WHEEL_SCHEMA,
        include_str!("../schemas/ridesim_msgs/Wheel.msg"),
    ),
    (
        CDR_WHEEL_ELEMENTS_SCHEMA,
        include_str!("../schemas/ridesim_msgs/WheelWithElements.msg"),
    ),
];

/// Encapsulation header: representation CDR_LE (`00 01`), options `00 00`.
const HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// A `float64` field of a frame: its name and how to read its value.
type Field<F> = (&'static str, fn(&F) -> f64);

/// The `float64` fields of `ridesim_msgs/msg/Body`, in order: each name with the value it
/// carries (one table for the encoder, the decoder and the schema check, so that they cannot
/// drift apart).
const BODY: [Field<BodyFrame>; 12] = [
    ("t_s", |b| b.t_s),
    ("distance_m", |b| b.distance_m),
    ("heave_m", |b| b.heave_m),
    ("roll_rad", |b| b.roll_rad),
    ("pitch_rad", |b| b.pitch_rad),
    ("heave_rate_m_per_s", |b| b.heave_rate_m_per_s),
    ("roll_rate_rad_per_s", |b| b.roll_rate_rad_per_s),
    ("pitch_rate_rad_per_s", |b| b.pitch_rate_rad_per_s),
    ("heave_acc_m_per_s2", |b| b.heave_acc_m_per_s2),
    ("roll_acc_rad_per_s2", |b| b.roll_acc_rad_per_s2),
    ("pitch_acc_rad_per_s2", |b| b.pitch_acc_rad_per_s2),
    ("heave_acc_wk_m_s2", |b| b.heave_acc_wk_m_per_s2),
];

/// The `float64` fields of `ridesim_msgs/msg/Wheel`, in order (then `bool in_contact`).
const WHEEL: [Field<WheelFrame>; 8] = [
    ("hop_m", |w| w.hop_m),
    ("hop_rate_m_per_s", |w| w.hop_rate_m_per_s),
    ("road_m", |w| w.road_m),
    ("body_corner_m", |w| w.body_corner_m),
    ("suspension_travel_m", |w| w.suspension_travel_m),
    ("tire_deflection_m", |w| w.tire_deflection_m),
    ("tire_load_n", |w| w.tire_load_n),
    ("dynamic_load_n", |w| w.dynamic_load_n),
];

/// The `float64` fields `WheelWithElements` has after [`WHEEL`] (then `bool in_contact`).
const ELEMENTS: [Field<SuspensionForces>; 3] = [
    ("damper_force_n", |f| f.damper_force_n),
    ("bump_stop_force_n", |f| f.bump_stop_force_n),
    ("rebound_stop_force_n", |f| f.rebound_stop_force_n),
];

/// Bytes of a message with `floats` `float64` fields, and `bool in_contact` if `contact`: the
/// header, the timestamp, the fields.
const fn message_bytes(floats: usize, contact: bool) -> usize {
    4 + 8 + 8 * floats + contact as usize
}

/// Bytes of a `/body` message.
pub const CDR_BODY_BYTES: usize = message_bytes(BODY.len(), false);
/// Bytes of a `/wheel/*` message without (`false`) or with (`true`) the elements' forces.
pub const fn cdr_wheel_bytes(elements: bool) -> usize {
    let forces = if elements { ELEMENTS.len() } else { 0 };
    message_bytes(WHEEL.len() + forces, true)
}

/// Writes the timestamp, refusing a log time whose seconds do not fit ROS 2's `int32 sec`
/// (68 years of simulated time).
fn time(buf: &mut Vec<u8>, topic: &'static str, t: u64) -> RecordResult<()> {
    let sec = t / 1_000_000_000;
    let Ok(sec) = i32::try_from(sec) else {
        return Err(RecordError::CdrLogTime {
            topic,
            log_time_ns: t,
        });
    };
    buf.extend_from_slice(&sec.to_le_bytes());
    buf.extend_from_slice(&((t % 1_000_000_000) as u32).to_le_bytes());
    Ok(())
}

/// Appends each field's value as a little-endian `float64`, refusing a non-finite one (named by
/// its field). −0.0 is written as 0.0, as the JSON encoding does, so both encodings decode to
/// equal values.
fn floats<F>(
    buf: &mut Vec<u8>,
    topic: &'static str,
    t: u64,
    fields: &[Field<F>],
    frame: &F,
) -> RecordResult<()> {
    for (name, value) in fields {
        let v = value(frame);
        if !v.is_finite() {
            return Err(RecordError::NonFinite {
                topic,
                field: name,
                value: v,
                log_time_ns: t,
            });
        }
        let v = if v == 0.0 { 0.0 } else { v };
        buf.extend_from_slice(&v.to_le_bytes());
    }
    Ok(())
}

/// Encodes a `/body` message into `buf` (cleared first).
pub(crate) fn encode_body(
    buf: &mut Vec<u8>,
    topic: &'static str,
    t: u64,
    b: &BodyFrame,
) -> RecordResult<()> {
    buf.clear();
    buf.extend_from_slice(&HEADER);
    time(buf, topic, t)?;
    floats(buf, topic, t, &BODY, b)
}

/// Encodes a `/wheel/*` message into `buf` (cleared first): `Wheel`, or `WheelWithElements`
/// when `elements`. A frame whose forces are present when `elements` is false, or absent when
/// it is true, is refused: the channel's schema fixes the layout for the whole file.
pub(crate) fn encode_wheel(
    buf: &mut Vec<u8>,
    topic: &'static str,
    t: u64,
    w: &WheelFrame,
    elements: bool,
) -> RecordResult<()> {
    buf.clear();
    buf.extend_from_slice(&HEADER);
    time(buf, topic, t)?;
    floats(buf, topic, t, &WHEEL, w)?;
    match (&w.suspension, elements) {
        (Some(f), true) => floats(buf, topic, t, &ELEMENTS, f)?,
        (None, false) => {}
        (Some(_), false) => {
            return Err(RecordError::Setup(format!(
                "{topic}: the wheel frame carries suspension-element forces, but the recorder \
                 was set up without them (RecorderOptions::suspension_forces(true), or \
                 MessageEncoder::signal_encoding(_, true))"
            )));
        }
        (None, true) => {
            return Err(RecordError::Setup(format!(
                "{topic}: the recorder was set up with suspension-element forces, but the wheel \
                 frame has none (RecorderOptions::suspension_forces(false) for a linear vehicle)"
            )));
        }
    }
    buf.push(u8::from(w.in_contact));
    Ok(())
}

/// The `float64` field names of a ridesim CDR schema, in order, and whether `bool in_contact`
/// ends it.
fn layout(schema_name: &str) -> Option<(Vec<&'static str>, bool)> {
    let body: Vec<&str> = BODY.iter().map(|f| f.0).collect();
    let wheel: Vec<&str> = WHEEL.iter().map(|f| f.0).collect();
    match schema_name {
        CDR_BODY_SCHEMA => Some((body, false)),
        CDR_WHEEL_SCHEMA => Some((wheel, true)),
        CDR_WHEEL_ELEMENTS_SCHEMA => {
            let mut all = wheel;
            all.extend(ELEMENTS.iter().map(|f| f.0));
            Some((all, true))
        }
        _ => None,
    }
}

/// The shipped `ros2msg` text of one of ridesim's CDR schemas (`None` for another name).
pub fn schema_text(schema_name: &str) -> Option<&'static str> {
    CDR_SCHEMAS
        .iter()
        .find(|(n, _)| *n == schema_name)
        .map(|(_, t)| *t)
}

/// The (type, name) field lines of a `.msg` text's main definition (before its first `===`
/// line; comments and blank lines left out), and those of its `builtin_interfaces/Time`
/// dependency.
type Fields<'a> = Vec<(&'a str, &'a str)>;
fn msg_fields(text: &str) -> (Fields<'_>, Fields<'_>) {
    fn fields<'a>(lines: &mut dyn Iterator<Item = &'a str>) -> Fields<'a> {
        lines
            .take_while(|l| !l.starts_with("==="))
            .map(|l| l.split('#').next().unwrap_or("").trim())
            .filter(|l| !l.is_empty())
            .map(|l| {
                let mut it = l.split_whitespace();
                (it.next().unwrap_or(""), it.next().unwrap_or(""))
            })
            .collect()
    }
    let mut lines = text.lines();
    let main = fields(&mut lines);
    let mut time = Vec::new();
    while let Some(l) = lines.next() {
        if l.trim() == "MSG: builtin_interfaces/Time" {
            time = fields(&mut lines);
        }
    }
    (main, time)
}

/// Whether a `ros2msg` text defines the layout ridesim decodes `schema_name` with: the same
/// fields, types and order, and `builtin_interfaces/Time` as `int32 sec`, `uint32 nanosec`
/// (comments and spacing may differ). `false` for a text that is not UTF-8 or a name that is
/// not ridesim's.
pub fn text_matches_layout(schema_name: &str, text: &[u8]) -> bool {
    let (Some((floats, contact)), Ok(text)) = (layout(schema_name), std::str::from_utf8(text))
    else {
        return false;
    };
    let mut want = vec![("builtin_interfaces/Time", "timestamp")];
    want.extend(floats.iter().map(|f| ("float64", *f)));
    if contact {
        want.push(("bool", "in_contact"));
    }
    msg_fields(text) == (want, vec![("int32", "sec"), ("uint32", "nanosec")])
}

/// Decodes a CDR message of one of ridesim's schemas into the object the JSON encoding writes
/// (a non-finite number becomes `null`, as in JSON). Only ridesim's own layout is read: the
/// length must be exact (no trailing alignment padding, which ridesim never writes) and the
/// representation CDR little-endian (`00 01`; the two option bytes are not read).
///
/// # Errors
/// An unknown schema, a wrong encapsulation header or length, or a `bool` that is not 0 or 1.
pub fn decode_cdr(schema_name: &str, data: &[u8]) -> Result<Value, String> {
    let Some((floats, contact)) = layout(schema_name) else {
        return Err(format!("no CDR layout for schema {schema_name:?}"));
    };
    let want = message_bytes(floats.len(), contact);
    if data.len() != want {
        return Err(format!(
            "{schema_name}: CDR message of {} bytes, the schema's layout has {want}",
            data.len()
        ));
    }
    if data[..2] != HEADER[..2] {
        return Err(format!(
            "{schema_name}: encapsulation header {:02x?} (expected CDR little-endian 00 01)",
            &data[..4]
        ));
    }
    let u32_at = |at: usize| u32::from_le_bytes(data[at..at + 4].try_into().expect("4 bytes"));
    let sec = u32_at(4) as i32;
    let nsec = u32_at(8);
    let mut o = Map::new();
    let mut ts = Map::new();
    ts.insert("sec".into(), sec.into());
    ts.insert("nsec".into(), nsec.into());
    o.insert("timestamp".into(), Value::Object(ts));
    for (k, name) in floats.iter().enumerate() {
        let at = 12 + 8 * k;
        let v = f64::from_le_bytes(data[at..at + 8].try_into().expect("8 bytes"));
        o.insert(
            (*name).into(),
            Number::from_f64(v).map_or(Value::Null, Value::Number),
        );
    }
    if contact {
        let b = match data[want - 1] {
            0 => false,
            1 => true,
            other => {
                return Err(format!(
                    "{schema_name}: in_contact byte {other} (not 0 or 1)"
                ));
            }
        };
        o.insert("in_contact".into(), b.into());
    }
    Ok(Value::Object(o))
}

/// Decodes one message of a ridesim file into a JSON value: `json` messages as they are, `cdr`
/// messages of ridesim's schemas into the object the JSON encoding would have written.
///
/// ```
/// # use ridesim_record::decode_message;
/// let v = decode_message("ridesim.Body", "json", br#"{"heave_m":0.01}"#).unwrap();
/// assert_eq!(v["heave_m"], 0.01);
/// ```
///
/// # Errors
/// Invalid JSON, or a CDR message [`decode_cdr`] refuses, or another message encoding.
pub fn decode_message(
    schema_name: &str,
    message_encoding: &str,
    data: &[u8],
) -> Result<Value, String> {
    match message_encoding {
        "json" => serde_json::from_slice(data).map_err(|e| format!("not valid JSON: {e}")),
        CDR_MESSAGE_ENCODING => decode_cdr(schema_name, data),
        other => Err(format!("unsupported message encoding {other:?}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shipped schema texts list exactly the fields, types and order the encoder writes:
    /// the independent decoders of tests/mcap (Python `mcap-ros2-support`, npm
    /// `@foxglove/rosmsg2-serialization`) decode by the text, ridesim's own by the tables.
    #[test]
    fn schema_texts_match_the_layouts() {
        for (name, text) in CDR_SCHEMAS {
            assert!(text_matches_layout(name, text.as_bytes()), "{name}");
            assert!(
                text.contains("\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"),
                "{name}"
            );
            // Comments may change; a field may not.
            let comment = text.replace("# Road height under the tire", "# the road");
            assert!(text_matches_layout(name, comment.as_bytes()), "{name}");
            let first = msg_fields(text).0[1];
            let line = format!("{} {}\n", first.0, first.1);
            let moved = text
                .replacen(&line, "", 1)
                .replacen("\n====", &format!("\n{line}===="), 1);
            let float32 = text.replacen("float64 ", "float32 ", 1);
            let nsec = text.replace("uint32 nanosec", "uint32 nsec");
            for bad in [moved, float32, nsec] {
                assert!(!text_matches_layout(name, bad.as_bytes()), "{name}: {bad}");
            }
            assert!(!text_matches_layout(name, &[0xff, 0xfe]));
        }
        assert!(!text_matches_layout("ridesim.Body", b""));
        assert_eq!(CDR_BODY_BYTES, 108);
        assert_eq!(cdr_wheel_bytes(false), 77);
        assert_eq!(cdr_wheel_bytes(true), 101);
    }

    /// Every field through both encoders, each with its own value: CDR and JSON decode to the
    /// same object (a field written in the wrong place, or under the wrong name, differs).
    #[test]
    fn cdr_and_json_encoders_agree_field_by_field() {
        let v = |k: u32| 1.0 + f64::from(k) / 7.0;
        let b = BodyFrame {
            t_s: v(0),
            distance_m: v(1),
            heave_m: v(2),
            roll_rad: v(3),
            pitch_rad: v(4),
            heave_rate_m_per_s: v(5),
            roll_rate_rad_per_s: v(6),
            pitch_rate_rad_per_s: v(7),
            heave_acc_m_per_s2: v(8),
            roll_acc_rad_per_s2: v(9),
            pitch_acc_rad_per_s2: v(10),
            heave_acc_wk_m_per_s2: v(11),
        };
        let w = WheelFrame {
            hop_m: v(12),
            hop_rate_m_per_s: v(13),
            road_m: v(14),
            body_corner_m: v(15),
            suspension_travel_m: v(16),
            tire_deflection_m: v(17),
            tire_load_n: v(18),
            dynamic_load_n: v(19),
            in_contact: true,
            suspension: Some(SuspensionForces {
                damper_force_n: v(20),
                bump_stop_force_n: v(21),
                rebound_stop_force_n: v(22),
            }),
        };
        let (geometry, road) = crate::frames::test_car();
        let decoded = |encoding: SignalEncoding| {
            let mut e = crate::MessageEncoder::new(geometry.clone(), road.clone())
                .unwrap()
                .signal_encoding(encoding, true);
            let mut out = Vec::new();
            let wheels = ridesim_model::Corners::from_fn(|_| w);
            e.signals(1_500_000_000, &b, &wheels, &mut |topic, data| {
                let schema = match (encoding, topic) {
                    (SignalEncoding::Json, _) => "",
                    (_, crate::Topic::Body) => CDR_BODY_SCHEMA,
                    _ => CDR_WHEEL_ELEMENTS_SCHEMA,
                };
                out.push(decode_message(schema, encoding.message_encoding(), data).unwrap());
                Ok(())
            })
            .unwrap();
            out
        };
        let (cdr, json) = (decoded(SignalEncoding::Cdr), decoded(SignalEncoding::Json));
        assert_eq!(cdr.len(), 5);
        assert_eq!(cdr, json);
        assert_eq!(cdr[0].as_object().unwrap().len(), 13);
        assert_eq!(cdr[1].as_object().unwrap().len(), 13);
    }

    /// The bytes of a message, worked out by hand from the CDR rules (XCDR1, little-endian,
    /// alignment relative to the byte after the encapsulation header).
    #[test]
    fn wheel_bytes_follow_the_cdr_rules() {
        let w = WheelFrame {
            hop_m: 1.0,
            tire_load_n: -2.5,
            in_contact: true,
            ..Default::default()
        };
        let mut buf = Vec::new();
        let t = 3 * 1_000_000_000 + 7;
        encode_wheel(&mut buf, "/wheel/fl", t, &w, false).unwrap();
        let mut want = vec![0, 1, 0, 0, 3, 0, 0, 0, 7, 0, 0, 0];
        want.extend(1.0f64.to_le_bytes());
        want.extend([0u8; 40]);
        want.extend((-2.5f64).to_le_bytes());
        want.extend([0u8; 8]);
        want.push(1);
        assert_eq!(buf, want);
    }

    #[test]
    fn encode_then_decode_gives_every_value_back() {
        let b = BodyFrame {
            t_s: 0.125,
            distance_m: 2.5,
            heave_m: -0.003,
            roll_rad: 1e-5,
            pitch_rad: -2e-4,
            heave_rate_m_per_s: 0.1,
            roll_rate_rad_per_s: 0.2,
            pitch_rate_rad_per_s: 0.3,
            heave_acc_m_per_s2: 0.4,
            roll_acc_rad_per_s2: 0.5,
            pitch_acc_rad_per_s2: 0.6,
            heave_acc_wk_m_per_s2: std::f64::consts::PI,
        };
        let mut buf = Vec::new();
        let t = 1_125_000_000;
        encode_body(&mut buf, "/body", t, &b).unwrap();
        assert_eq!(buf.len(), CDR_BODY_BYTES);
        let v = decode_cdr(CDR_BODY_SCHEMA, &buf).unwrap();
        assert_eq!(v["timestamp"]["sec"], 1);
        assert_eq!(v["timestamp"]["nsec"], 125_000_000);
        assert_eq!(v["heave_acc_wk_m_s2"].as_f64(), Some(std::f64::consts::PI));
        assert_eq!(v["roll_rad"].as_f64(), Some(1e-5));
        let w = WheelFrame {
            hop_m: 0.01,
            in_contact: false,
            suspension: Some(SuspensionForces {
                damper_force_n: -120.5,
                bump_stop_force_n: 0.0,
                rebound_stop_force_n: 33.0,
            }),
            ..Default::default()
        };
        encode_wheel(&mut buf, "/wheel/rr", t, &w, true).unwrap();
        let v = decode_cdr(CDR_WHEEL_ELEMENTS_SCHEMA, &buf).unwrap();
        assert_eq!(v["damper_force_n"].as_f64(), Some(-120.5));
        assert_eq!(v["rebound_stop_force_n"].as_f64(), Some(33.0));
        assert_eq!(v["in_contact"], false);
        // The same bytes read with the wrong schema are refused by their length.
        assert!(decode_cdr(CDR_WHEEL_SCHEMA, &buf).is_err());
    }

    #[test]
    fn bad_frames_and_bad_bytes_are_refused() {
        let mut buf = Vec::new();
        let nan = BodyFrame {
            pitch_rad: f64::NAN,
            ..Default::default()
        };
        let e = encode_body(&mut buf, "/body", 1, &nan)
            .unwrap_err()
            .to_string();
        assert!(e.contains("pitch_rad") && e.contains("NaN"), "{e}");
        let forces = WheelFrame {
            suspension: Some(SuspensionForces::default()),
            ..Default::default()
        };
        let e = encode_wheel(&mut buf, "/wheel/fl", 1, &forces, false).unwrap_err();
        assert!(e.to_string().contains("suspension_forces(true)"), "{e}");
        assert!(encode_wheel(&mut buf, "/wheel/fl", 1, &WheelFrame::default(), true).is_err());
        let e = encode_body(
            &mut buf,
            "/body",
            (1u64 << 31) * 1_000_000_000,
            &BodyFrame::default(),
        );
        assert!(e.unwrap_err().to_string().contains("int32"));
        assert_eq!("json".parse(), Ok(SignalEncoding::Json));
        assert!(
            "xml"
                .parse::<SignalEncoding>()
                .unwrap_err()
                .contains("\"cdr\"")
        );
        encode_wheel(&mut buf, "/wheel/fl", 1, &WheelFrame::default(), false).unwrap();
        let mut bad = buf.clone();
        bad[76] = 2;
        assert!(
            decode_cdr(CDR_WHEEL_SCHEMA, &bad)
                .unwrap_err()
                .contains("in_contact")
        );
        let mut bad = buf.clone();
        bad[1] = 0; // big-endian CDR: not what ridesim writes
        assert!(
            decode_cdr(CDR_WHEEL_SCHEMA, &bad)
                .unwrap_err()
                .contains("header")
        );
        let mut nan = buf.clone();
        nan[12..20].copy_from_slice(&f64::NAN.to_le_bytes());
        assert_eq!(
            decode_cdr(CDR_WHEEL_SCHEMA, &nan).unwrap()["hop_m"],
            Value::Null
        );
        assert!(decode_cdr("ridesim.Wheel", &buf).is_err());
        assert!(decode_message("x", "protobuf", &buf).is_err());
    }
}
