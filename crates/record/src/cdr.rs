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
use crate::frames::{BodyFrame, WheelFrame};
use serde_json::{Map, Number, Value};

/// Which encoding the signal topics `/body` and `/wheel/*` use (`/tf` and `/scene` are always
/// JSON with Foxglove's JSON Schemas: 1 % of a drive's messages).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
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

/// The `float64` fields of `ridesim_msgs/msg/Body`, in order.
pub(crate) const BODY_FIELDS: [&str; 12] = [
    "t_s",
    "distance_m",
    "heave_m",
    "roll_rad",
    "pitch_rad",
    "heave_rate_m_per_s",
    "roll_rate_rad_per_s",
    "pitch_rate_rad_per_s",
    "heave_acc_m_per_s2",
    "roll_acc_rad_per_s2",
    "pitch_acc_rad_per_s2",
    "heave_acc_wk_m_s2",
];

/// The `float64` fields of `ridesim_msgs/msg/Wheel`, in order (then `bool in_contact`).
pub(crate) const WHEEL_FIELDS: [&str; 8] = [
    "hop_m",
    "hop_rate_m_per_s",
    "road_m",
    "body_corner_m",
    "suspension_travel_m",
    "tire_deflection_m",
    "tire_load_n",
    "dynamic_load_n",
];

/// The `float64` fields `WheelWithElements` has after [`WHEEL_FIELDS`] (then `in_contact`).
pub(crate) const ELEMENT_FIELDS: [&str; 3] = [
    "damper_force_n",
    "bump_stop_force_n",
    "rebound_stop_force_n",
];

/// Bytes of a `/body` message.
pub const CDR_BODY_BYTES: usize = 4 + 8 + 8 * BODY_FIELDS.len();
/// Bytes of a `/wheel/*` message without (`false`) or with (`true`) the elements' forces.
pub const fn cdr_wheel_bytes(elements: bool) -> usize {
    4 + 8
        + 8 * WHEEL_FIELDS.len()
        + if elements {
            8 * ELEMENT_FIELDS.len()
        } else {
            0
        }
        + 1
}

/// Writes the timestamp, refusing a log time whose seconds do not fit ROS 2's `int32 sec`
/// (68 years of simulated time).
fn time(buf: &mut Vec<u8>, topic: &'static str, t: u64) -> RecordResult<()> {
    let sec = t / 1_000_000_000;
    let Ok(sec) = i32::try_from(sec) else {
        return Err(RecordError::Setup(format!(
            "{topic}: log time {t} ns does not fit the CDR timestamp (int32 seconds); \
             record it with the JSON encoding"
        )));
    };
    buf.extend_from_slice(&sec.to_le_bytes());
    buf.extend_from_slice(&((t % 1_000_000_000) as u32).to_le_bytes());
    Ok(())
}

/// Appends `values` as little-endian `float64`, refusing a non-finite one (named by `names`).
/// −0.0 is written as 0.0, as the JSON encoding does, so both encodings decode to equal values.
fn floats(
    buf: &mut Vec<u8>,
    topic: &'static str,
    t: u64,
    names: &[&'static str],
    values: &[f64],
) -> RecordResult<()> {
    for (&name, &v) in names.iter().zip(values) {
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
    let values = [
        b.t_s,
        b.distance_m,
        b.heave_m,
        b.roll_rad,
        b.pitch_rad,
        b.heave_rate_m_per_s,
        b.roll_rate_rad_per_s,
        b.pitch_rate_rad_per_s,
        b.heave_acc_m_per_s2,
        b.roll_acc_rad_per_s2,
        b.pitch_acc_rad_per_s2,
        b.heave_acc_wk_m_per_s2,
    ];
    floats(buf, topic, t, &BODY_FIELDS, &values)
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
    let values = [
        w.hop_m,
        w.hop_rate_m_per_s,
        w.road_m,
        w.body_corner_m,
        w.suspension_travel_m,
        w.tire_deflection_m,
        w.tire_load_n,
        w.dynamic_load_n,
    ];
    floats(buf, topic, t, &WHEEL_FIELDS, &values)?;
    match (&w.suspension, elements) {
        (Some(f), true) => {
            let forces = [
                f.damper_force_n,
                f.bump_stop_force_n,
                f.rebound_stop_force_n,
            ];
            floats(buf, topic, t, &ELEMENT_FIELDS, &forces)?;
        }
        (None, false) => {}
        (Some(_), false) => {
            return Err(RecordError::Setup(format!(
                "{topic}: the wheel frame carries suspension-element forces, but the recorder \
                 was set up without them (RecorderOptions::suspension_forces(true))"
            )));
        }
        (None, true) => {
            return Err(RecordError::Setup(format!(
                "{topic}: the recorder was set up with suspension-element forces, but the wheel \
                 frame has none"
            )));
        }
    }
    buf.push(u8::from(w.in_contact));
    Ok(())
}

/// The fields of a CDR schema: its `float64` names and whether `bool in_contact` ends it.
fn layout(schema_name: &str) -> Option<(&'static [&'static str], &'static [&'static str], bool)> {
    match schema_name {
        CDR_BODY_SCHEMA => Some((&BODY_FIELDS, &[], false)),
        CDR_WHEEL_SCHEMA => Some((&WHEEL_FIELDS, &[], true)),
        CDR_WHEEL_ELEMENTS_SCHEMA => Some((&WHEEL_FIELDS, &ELEMENT_FIELDS, true)),
        _ => None,
    }
}

/// Decodes a CDR message of one of ridesim's schemas into the object the JSON encoding writes
/// (a non-finite number becomes `null`, as in JSON).
///
/// # Errors
/// An unknown schema, a wrong encapsulation header or length, or a `bool` that is not 0 or 1.
pub fn decode_cdr(schema_name: &str, data: &[u8]) -> Result<Value, String> {
    let Some((floats, extra, contact)) = layout(schema_name) else {
        return Err(format!("no CDR layout for schema {schema_name:?}"));
    };
    let want = 12 + 8 * (floats.len() + extra.len()) + usize::from(contact);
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
    for (k, name) in floats.iter().chain(extra).enumerate() {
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
    use crate::frames::SuspensionForces;

    /// The field lines of a `.msg` text (before its first dependency), as (type, name).
    fn msg_fields(text: &str) -> Vec<(String, String)> {
        text.lines()
            .take_while(|l| !l.starts_with("===="))
            .map(|l| l.split('#').next().unwrap().trim())
            .filter(|l| !l.is_empty())
            .map(|l| {
                let mut it = l.split_whitespace();
                (it.next().unwrap().into(), it.next().unwrap().into())
            })
            .collect()
    }

    /// The shipped schema texts list exactly the fields, types and order the encoder writes:
    /// the independent decoders of tests/mcap (Python `mcap-ros2-support`, npm
    /// `@foxglove/rosmsg2-serialization`) decode by the text, ridesim's own by these tables.
    #[test]
    fn schema_texts_match_the_layouts() {
        for (name, text) in CDR_SCHEMAS {
            let (floats, extra, contact) = layout(name).unwrap();
            let mut want = vec![(
                "builtin_interfaces/Time".to_string(),
                "timestamp".to_string(),
            )];
            want.extend(
                floats
                    .iter()
                    .chain(extra)
                    .map(|f| ("float64".into(), (*f).into())),
            );
            if contact {
                want.push(("bool".into(), "in_contact".into()));
            }
            assert_eq!(msg_fields(text), want, "{name}");
            assert!(
                text.contains("MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec"),
                "{name}"
            );
        }
        assert_eq!(CDR_BODY_BYTES, 108);
        assert_eq!(cdr_wheel_bytes(false), 77);
        assert_eq!(cdr_wheel_bytes(true), 101);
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
