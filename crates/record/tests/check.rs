//! The MCAP checker: a file from the crate's own recorder passes with zero findings; flipped
//! bytes, truncation, corrupt lengths and bad contents are found; I/O failures are errors.

use ridesim_model::{Corners, Wheel};
use ridesim_record::*;
use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::PathBuf;

fn geometry() -> VehicleGeometry {
    VehicleGeometry::passenger_car(Corners::from_fn(|w| match w {
        Wheel::FL => [1.2, 0.75],
        Wheel::FR => [1.2, -0.75],
        Wheel::RL => [-1.5, 0.77],
        Wheel::RR => [-1.5, -0.77],
    }))
}

fn road() -> RoadSurface {
    let z: Vec<f64> = (0..3000).map(|i| 0.01 * (i as f64 * 0.05).sin()).collect();
    RoadSurface {
        dx_m: 0.1,
        start_x_m: 0.0,
        left_m: z.clone(),
        right_m: z.iter().map(|v| -v).collect(),
        left_y_m: 0.75,
        right_y_m: -0.75,
    }
}

/// `steps` steps at 1 kHz and 20 m/s, `/tf` every 10 steps, a metadata record and an attachment.
fn record(steps: u64, options: &RecorderOptions) -> (Vec<u8>, RecordStats) {
    let mut rec = Recorder::new(Cursor::new(Vec::new()), options, geometry(), road()).unwrap();
    for k in 0..steps {
        let t = k as f64 * 1e-3;
        let log = BASE_TIME_NS + k * 1_000_000;
        let body = BodyFrame {
            t_s: t,
            distance_m: 20.0 * t,
            heave_m: 0.01 * (7.0 * t).sin(),
            ..Default::default()
        };
        let wheels = Corners::from_fn(|w| WheelFrame {
            hop_m: 0.001 * (30.0 * t + w.index() as f64).sin(),
            tire_load_n: 3000.0 + 200.0 * (30.0 * t).cos(),
            in_contact: true,
            ..Default::default()
        });
        if k % 10 == 0 {
            let pose = PoseFrame {
                x_m: 1.5 + body.distance_m,
                heave_m: body.heave_m,
                wheel_hop_m: wheels.map(|_, w| w.hop_m),
                ..Default::default()
            };
            rec.write_pose(log, &pose).unwrap();
        }
        rec.write_signals(log, &body, &wheels).unwrap();
    }
    let settings = BTreeMap::from([("speed_kmh".to_string(), "72".to_string())]);
    rec.write_metadata("settings", &settings).unwrap();
    rec.attach(
        BASE_TIME_NS,
        "vehicle.json",
        "application/json",
        b"{\"a\":1}",
    )
    .unwrap();
    let (cursor, stats) = rec.finish().unwrap();
    (cursor.into_inner(), stats)
}

fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn has_error(c: &FileCheck, needle: &str) -> bool {
    c.errors
        .iter()
        .any(|e| e.to_lowercase().contains(&needle.to_lowercase()))
}

#[test]
fn own_recording_passes_with_zero_findings() {
    let steps = 3000;
    let (bytes, stats) = record(steps, &RecorderOptions::new().chunk_size_bytes(64 * 1024));
    let c = check_bytes(&bytes);
    assert!(c.is_ok(), "{:?}", c.errors);
    assert!(c.errors.is_empty() && c.warnings.is_empty(), "{c:?}");

    assert_eq!(c.size_bytes, bytes.len() as u64);
    let header = c.header.as_ref().expect("header");
    assert_eq!(
        (header.profile.as_str(), header.library.as_str()),
        ("", LIBRARY)
    );
    assert_eq!(c.message_count, stats.message_count);
    assert_eq!(c.chunk_count, stats.chunk_count as usize);
    assert!(c.chunk_count > 1, "several chunks: {}", c.chunk_count);
    assert_eq!(c.compressions.iter().collect::<Vec<_>>(), ["zstd"]);
    assert!(c.message_index_records >= 7);
    let range = c.time_range.expect("time range");
    assert_eq!(range.start_ns, BASE_TIME_NS);
    assert_eq!(range.end_ns, BASE_TIME_NS + (steps - 1) * 1_000_000);
    assert_eq!(range.duration_ns(), (steps - 1) * 1_000_000);

    // Channels in id order, with the recorder's topics and schemas: /tf and /scene JSON, the
    // signals CDR (the default).
    let topics: Vec<(&str, &str, &str)> = c
        .channels
        .iter()
        .map(|ch| {
            let schema = ch.schema_name.as_deref().unwrap();
            (ch.topic.as_str(), schema, ch.message_encoding.as_str())
        })
        .collect();
    let want: Vec<(&str, &str, &str)> = TOPICS
        .iter()
        .map(|&(topic, json)| match topic {
            "/tf" | "/scene" => (topic, json, MESSAGE_ENCODING),
            "/body" => (topic, CDR_BODY_SCHEMA, CDR_MESSAGE_ENCODING),
            _ => (topic, CDR_WHEEL_SCHEMA, CDR_MESSAGE_ENCODING),
        })
        .collect();
    assert_eq!(topics, want);
    for ch in &c.channels {
        assert_eq!(ch.message_count, stats.topic_message_counts[&ch.topic]);
    }
    // In JSON every channel has its JSON Schema.
    let (json, _) = record(
        steps,
        &RecorderOptions::new().signal_encoding(SignalEncoding::Json),
    );
    let j = check_bytes(&json);
    assert!(j.errors.is_empty() && j.warnings.is_empty(), "{j:?}");
    let topics: Vec<(&str, &str)> = j
        .channels
        .iter()
        .map(|ch| (ch.topic.as_str(), ch.schema_name.as_deref().unwrap()))
        .collect();
    assert_eq!(topics, TOPICS);
    assert!(
        j.channels
            .iter()
            .all(|ch| ch.message_encoding == MESSAGE_ENCODING)
    );
    assert_eq!(j.message_count, c.message_count);
    let fl = c.channel("/wheel/fl").unwrap();
    assert_eq!(fl.time_range, Some(range));
    assert!((fl.rate_hz().unwrap() - 1000.0).abs() < 1e-6);
    assert!((c.channel("/tf").unwrap().rate_hz().unwrap() - 100.0).abs() < 1e-6);

    assert_eq!(c.metadata("settings").unwrap()["speed_kmh"], "72");
    assert_eq!(c.attachments.len(), 1);
    assert_eq!(c.attachments[0].name, "vehicle.json");
    assert_eq!(c.attachments[0].media_type, "application/json");
    assert_eq!(c.attachments[0].size_bytes, 7);
    let edges: Vec<(&str, &str)> = c
        .frames
        .iter()
        .map(|e| (e.parent.as_str(), e.child.as_str()))
        .collect();
    assert!(edges.contains(&("world", "body")), "{edges:?}");
    assert!(edges.contains(&("body", "wheel_rr")), "{edges:?}");
    assert_eq!(edges.len(), 5);

    // Serializable for `--format json`.
    let json = serde_json::to_value(&c).unwrap();
    assert_eq!(json["message_count"], stats.message_count);
    assert_eq!(json["channels"][3]["topic"], "/wheel/fl");
    assert_eq!(json["errors"], serde_json::json!([]));
}

#[test]
fn uncompressed_and_lz4_recordings_pass() {
    for (compression, name) in [(Compression::None, "none"), (Compression::Lz4, "lz4")] {
        let (bytes, _) = record(500, &RecorderOptions::new().compression(compression));
        let c = check_bytes(&bytes);
        assert!(c.is_ok() && c.warnings.is_empty(), "{name}: {c:?}");
        assert_eq!(c.compressions.iter().collect::<Vec<_>>(), [name]);
    }
}

#[test]
fn check_file_reads_a_file_and_names_the_path_when_it_cannot() {
    let dir = scratch("check_file");
    let path = dir.join("drive.mcap");
    let (bytes, _) = record(200, &RecorderOptions::new());
    std::fs::write(&path, &bytes).unwrap();
    assert_eq!(check_file(&path).unwrap(), check_bytes(&bytes));

    let missing = dir.join("missing.mcap");
    let err = check_file(&missing).unwrap_err();
    assert!(
        matches!(&err, RecordError::Io { path, .. } if *path == missing),
        "{err:?}"
    );
    let msg = err.to_string();
    assert!(
        msg.contains("cannot open") && msg.contains("missing.mcap"),
        "{msg}"
    );

    let err = check_file(&dir).unwrap_err();
    assert!(
        matches!(&err, RecordError::Io { path, .. } if *path == dir),
        "{err:?}"
    );
}

#[test]
fn a_flipped_byte_in_a_chunk_is_a_crc_error() {
    let (bytes, _) = record(2000, &RecorderOptions::new().chunk_size_bytes(64 * 1024));
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert!(summary.chunk_indexes.len() > 1);
    for ci in &summary.chunk_indexes {
        let mut bad = bytes.clone();
        // The compressed records sit at the chunk's end; its middle is inside them.
        let at = (ci.chunk_start_offset + ci.chunk_length * 3 / 4) as usize;
        bad[at] ^= 0x10;
        let c = check_bytes(&bad);
        // zstd either refuses the data or decodes garbage that the chunk CRC then rejects;
        // the read failure is listed first either way.
        assert!(c.errors[0].starts_with("reading failed"), "{:?}", c.errors);
    }
    // Uncompressed: the records decode, only the CRC tells.
    let (bytes, _) = record(2000, &RecorderOptions::new().compression(Compression::None));
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let ci = &summary.chunk_indexes[0];
    let mut bad = bytes.clone();
    let at = (ci.chunk_start_offset + ci.chunk_length / 2) as usize;
    bad[at] = if bad[at] == b'1' { b'2' } else { b'1' };
    let c = check_bytes(&bad);
    assert!(
        c.errors[0].starts_with("reading failed") && c.errors[0].contains("Chunk CRC failed"),
        "{:?}",
        c.errors
    );
}

#[test]
fn a_flipped_byte_in_an_attachment_is_a_crc_error() {
    let (bytes, _) = record(200, &RecorderOptions::new());
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let ai = &summary.attachment_indexes[0];
    let mut bad = bytes.clone();
    // The data `{"a":1}` ends 4 bytes (the CRC) before the record's end.
    let at = (ai.offset + ai.length - 4 - 2) as usize;
    assert_eq!(bad[at], b'1');
    bad[at] = b'2';
    let c = check_bytes(&bad);
    // The attachment's own CRC and the data section's; the rest of the file is still read and
    // the attachment listed.
    assert_eq!(c.errors.len(), 2, "{:?}", c.errors);
    assert!(
        c.errors[0].starts_with("attachment vehicle.json CRC mismatch (stored "),
        "{:?}",
        c.errors
    );
    assert!(c.errors[1].starts_with("data section CRC mismatch (stored "));
    assert_eq!(c.attachments.len(), 1);
    assert_eq!(c.channels.len(), 7);
    assert_eq!(c.chunk_count, summary.chunk_indexes.len());
}

#[test]
fn data_and_summary_section_crcs_are_checked() {
    let (bytes, _) = record(200, &RecorderOptions::new());
    // A metadata value (outside any chunk): only the data section CRC covers it.
    let at = bytes
        .windows(2)
        .rposition(|w| w == b"72")
        .expect("the settings value");
    let mut bad = bytes.clone();
    bad[at + 1] = b'3';
    let c = check_bytes(&bad);
    assert_eq!(c.errors.len(), 1, "{:?}", c.errors);
    assert!(c.errors[0].starts_with("data section CRC mismatch"));
    assert_eq!(c.metadata("settings").unwrap()["speed_kmh"], "73");
    assert_eq!(
        check_bytes(&bytes).metadata("settings").unwrap()["speed_kmh"],
        "72"
    );

    // The summary CRC stored in the footer (the 4 bytes before the end magic).
    let mut bad = bytes.clone();
    let at = bytes.len() - 8 - 4;
    bad[at] ^= 0xFF;
    let c = check_bytes(&bad);
    assert_eq!(c.errors.len(), 1, "{:?}", c.errors);
    assert!(c.errors[0].starts_with("summary section CRC mismatch"));

    // A statistics count in the summary: the CRC and the count are both wrong.
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let total = summary.stats.unwrap().message_count.to_le_bytes();
    let at = bytes.windows(8).rposition(|w| w == total).unwrap();
    let mut bad = bytes.clone();
    bad[at] ^= 1;
    let c = check_bytes(&bad);
    assert!(
        c.errors
            .iter()
            .any(|e| e.starts_with("summary section CRC mismatch"))
    );
    assert!(
        c.errors.iter().any(|e| e.starts_with("statistics count")),
        "{:?}",
        c.errors
    );
}

#[test]
fn truncated_files_are_errors() {
    let (bytes, _) = record(1000, &RecorderOptions::new());
    for keep in [
        0,
        4,
        8,
        100,
        bytes.len() / 3,
        bytes.len() * 2 / 3,
        bytes.len() - 1,
    ] {
        let c = check_bytes(&bytes[..keep]);
        assert!(!c.is_ok(), "{keep} bytes");
        assert!(has_error(&c, "reading failed"), "{keep}: {:?}", c.errors);
    }
    // Cut before the footer: the file is not finished.
    let c = check_bytes(&bytes[..bytes.len() * 2 / 3]);
    assert!(has_error(&c, "file not finished"), "{:?}", c.errors);
}

#[test]
fn a_corrupt_record_length_does_not_allocate_it() {
    let (bytes, _) = record(100, &RecorderOptions::new());
    let mut bad = bytes.clone();
    // Magic (8 bytes), then the header record: opcode, u64 length.
    bad[9..17].copy_from_slice(&(u64::MAX / 2).to_le_bytes());
    let c = check_bytes(&bad);
    assert!(has_error(&c, "reading failed"), "{:?}", c.errors);

    // A chunk index pointing at a huge length: reported, not allocated.
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let at = summary.chunk_indexes[0].chunk_start_offset as usize + 1;
    let mut bad = bytes.clone();
    bad[at..at + 8].copy_from_slice(&(1u64 << 60).to_le_bytes());
    assert!(!check_bytes(&bad).is_ok());
}

#[test]
fn bad_contents_are_found() {
    // A hand-made file: publish time ≠ log time, a JSON timestamp ≠ log time, a null, an
    // orphan frame, a schemaless JSON channel, a wrong schema on a ridesim topic. Written as
    // ridesim's recorder would name itself, so that ridesim's conventions (publish time = log
    // time) are errors; in another library's file they are warnings.
    let bytes = bad_contents_file(LIBRARY);
    let c = check_bytes(&bytes);
    for needle in [
        "publish time 2000000001 ns differs from log time 2000000000 ns (channel 2)",
        "/raw: message timestamp Some(3000000000) ns differs from the log time 2000000000 ns",
        "/raw: message at 2000000000 ns has null (non-finite) values",
        "1 null (non-finite) values in messages",
        "frames not reachable from `world` through /tf: ghost, wheel",
        "/tf: schema \"ridesim.Wheel\" with json messages, expected one of foxglove.FrameTransforms (json)",
    ] {
        assert!(
            c.errors.iter().any(|e| e == needle),
            "{needle}: {:?}",
            c.errors
        );
    }
    assert_eq!(c.errors.len(), 6, "{:?}", c.errors);
    assert_eq!(
        c.warnings,
        ["/raw: schemaless JSON (the 3D panel cannot recognise it)"]
    );
    assert_eq!(c.channel("/raw").unwrap().schema_name, None);

    // Another library's file: the publish time is legal MCAP, a warning.
    let c = check_bytes(&bad_contents_file("some-other-writer"));
    assert_eq!(c.errors.len(), 5, "{:?}", c.errors);
    assert!(!c.errors.iter().any(|e| e.starts_with("publish time")));
    assert_eq!(
        c.warnings,
        [
            "1 publish times differ from their log times (ridesim never writes that)",
            "/raw: schemaless JSON (the 3D panel cannot recognise it)"
        ]
    );
}

fn bad_contents_file(library: &str) -> Vec<u8> {
    let mut w = mcap::WriteOptions::new()
        .library(library)
        .create(Cursor::new(Vec::new()))
        .unwrap();
    let schema = w
        .add_schema("ridesim.Wheel", SCHEMA_ENCODING, b"{}")
        .unwrap();
    let tf = w
        .add_channel(schema, "/tf", "json", &BTreeMap::new())
        .unwrap();
    let raw = w.add_channel(0, "/raw", "json", &BTreeMap::new()).unwrap();
    let msg = |channel_id, log_time, publish_time| mcap::records::MessageHeader {
        channel_id,
        sequence: 1,
        log_time,
        publish_time,
    };
    let tf_json = br#"{"transforms":[
        {"timestamp":{"sec":1,"nsec":0},"parent_frame_id":"world","child_frame_id":"body"},
        {"timestamp":{"sec":1,"nsec":0},"parent_frame_id":"ghost","child_frame_id":"wheel"}]}"#;
    w.write_to_known_channel(&msg(tf, 1_000_000_000, 1_000_000_000), tf_json)
        .unwrap();
    w.write_to_known_channel(
        &msg(raw, 2_000_000_000, 2_000_000_001),
        br#"{"timestamp":{"sec":3,"nsec":0},"x":null}"#,
    )
    .unwrap();
    w.finish().unwrap();
    w.into_inner().into_inner()
}

/// A JSON timestamp whose seconds overflow u64 nanoseconds is a mismatch, not a panic.
#[test]
fn an_overflowing_json_timestamp_is_a_finding() {
    let mut w = mcap::WriteOptions::new()
        .library(LIBRARY)
        .create(Cursor::new(Vec::new()))
        .unwrap();
    let raw = w.add_channel(0, "/raw", "json", &BTreeMap::new()).unwrap();
    let header = mcap::records::MessageHeader {
        channel_id: raw,
        sequence: 1,
        log_time: BASE_TIME_NS,
        publish_time: BASE_TIME_NS,
    };
    let data = br#"{"timestamp":{"sec":18446744073709551615,"nsec":0}}"#;
    w.write_to_known_channel(&header, data).unwrap();
    w.finish().unwrap();
    let c = check_bytes(&w.into_inner().into_inner());
    assert!(
        has_error(&c, "/raw: message timestamp None ns differs"),
        "{:?}",
        c.errors
    );
}

/// CDR messages checked by their layout: a short message, a NaN, a timestamp that is not the
/// log time, a schema text that is not ridesim's, a CDR channel with a JSON Schema.
#[test]
fn bad_cdr_contents_are_found() {
    let mut w = mcap::WriteOptions::new()
        .library(LIBRARY)
        .create(Cursor::new(Vec::new()))
        .unwrap();
    let (_, wheel_text) = CDR_SCHEMAS[1];
    assert_eq!(CDR_SCHEMAS[1].0, CDR_WHEEL_SCHEMA);
    let wheel = w
        .add_schema(
            CDR_WHEEL_SCHEMA,
            ROS2_SCHEMA_ENCODING,
            wheel_text.as_bytes(),
        )
        .unwrap();
    let body = w
        .add_schema(CDR_BODY_SCHEMA, ROS2_SCHEMA_ENCODING, b"float64 heave_m\n")
        .unwrap();
    let json_schema = w
        .add_schema("ridesim.Wheel", SCHEMA_ENCODING, b"{}")
        .unwrap();
    let none = BTreeMap::new();
    let fl = w.add_channel(wheel, "/wheel/fl", "cdr", &none).unwrap();
    let fr = w
        .add_channel(json_schema, "/wheel/fr", "cdr", &none)
        .unwrap();
    let b = w.add_channel(body, "/body", "cdr", &none).unwrap();
    let msg = |channel_id, log_time| mcap::records::MessageHeader {
        channel_id,
        sequence: 1,
        log_time,
        publish_time: log_time,
    };
    // A valid 77-byte wheel message at 1 s: header, sec = 1, nanosec = 0, 8 doubles, in_contact.
    let mut good = vec![0, 1, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0];
    good.extend([0u8; 64]);
    good.push(1);
    assert_eq!(good.len(), cdr_wheel_bytes(false));
    let t = BASE_TIME_NS;
    w.write_to_known_channel(&msg(fl, t), &good).unwrap();
    w.write_to_known_channel(&msg(fl, t), &good[..70]).unwrap();
    let mut nan = good.clone();
    nan[20..28].copy_from_slice(&f64::NAN.to_le_bytes());
    w.write_to_known_channel(&msg(fl, t), &nan).unwrap();
    w.write_to_known_channel(&msg(fl, t + 5), &good).unwrap();
    w.write_to_known_channel(&msg(fr, t + 5), &good).unwrap();
    w.write_to_known_channel(&msg(b, t + 5), &[0, 1, 0, 0])
        .unwrap();
    w.finish().unwrap();
    let c = check_bytes(&w.into_inner().into_inner());
    for needle in [
        "/wheel/fl: message at 1000000000 ns: ridesim_msgs/msg/Wheel: CDR message of 70 bytes, the schema's layout has 77",
        "/wheel/fl: message at 1000000000 ns has null (non-finite) values",
        "/wheel/fl: message timestamp Some(1000000000) ns differs from the log time 1000000005 ns",
        "schema \"ridesim_msgs/msg/Body\" (id 2) differs from ridesim's definition: its CDR layout is not the one ridesim writes",
        // The summary's copy too (what an indexed reader uses).
        "schema \"ridesim_msgs/msg/Body\" (id 2, summary) differs from ridesim's definition: its CDR layout is not the one ridesim writes",
        "/wheel/fr: CDR channel with schema encoding \"jsonschema\" (expected ros2msg)",
        "/wheel/fr: schema \"ridesim.Wheel\" with cdr messages, expected one of ridesim.Wheel (json), ridesim_msgs/msg/Wheel (cdr), ridesim_msgs/msg/WheelWithElements (cdr)",
        "the wheel topics mix schemas: ridesim.Wheel (cdr), ridesim_msgs/msg/Wheel (cdr)",
    ] {
        assert!(
            c.errors.iter().any(|e| e == needle),
            "{needle}: {:?}",
            c.errors
        );
    }
    // The /body message (4 bytes) is decoded with ridesim's layout, which it does not fit.
    assert!(has_error(
        &c,
        "/body: message at 1000000005 ns: ridesim_msgs/msg/Body: CDR message of 4 bytes"
    ));
    assert_eq!(c.errors.len(), 10, "{:?}", c.errors);
}

#[test]
fn every_flipped_byte_is_found_and_nothing_panics() {
    let (bytes, _) = record(50, &RecorderOptions::new());
    let missed: Vec<usize> = (0..bytes.len())
        .step_by(7)
        .filter(|&at| {
            let mut bad = bytes.clone();
            bad[at] ^= 0x5A;
            check_bytes(&bad).is_ok()
        })
        .collect();
    assert!(
        missed.is_empty(),
        "undetected flips at {missed:?} of {}",
        bytes.len()
    );
}
