//! Recorder round trip with the `mcap` crate's readers (all CRC checks on), failing writers,
//! non-finite values, bad log times, atomic files and byte-identical determinism.

use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use ridesim_model::{Corners, Wheel};
use ridesim_record::*;
use std::collections::BTreeMap;
use std::io::{Cursor, Read};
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
    let n = 3000;
    let z: Vec<f64> = (0..n).map(|i| 0.01 * (i as f64 * 0.05).sin()).collect();
    RoadSurface {
        dx_m: 0.1,
        start_x_m: 0.0,
        left_m: z.clone(),
        right_m: z.iter().map(|v| -v).collect(),
        left_y_m: 0.75,
        right_y_m: -0.75,
    }
}

/// A synthetic drive: `steps` steps at 1 kHz, 20 m/s; poses every `scene_every` steps.
fn drive<W: std::io::Write + std::io::Seek + Send + 'static>(
    rec: &mut Recorder<W>,
    steps: u64,
    scene_every: u64,
) -> RecordResult<()> {
    for k in 0..steps {
        let t = k as f64 * 1e-3;
        let log = BASE_TIME_NS + k * 1_000_000;
        let body = BodyFrame {
            t_s: t,
            distance_m: 20.0 * t,
            heave_m: 0.01 * (7.0 * t).sin(),
            roll_rad: 0.002 * (3.0 * t).cos(),
            pitch_rad: 0.003 * (5.0 * t).sin(),
            heave_acc_m_per_s2: -0.49 * (7.0 * t).sin(),
            heave_acc_wk_m_per_s2: -0.2 * (7.0 * t).sin(),
            ..Default::default()
        };
        let wheels = Corners::from_fn(|w| WheelFrame {
            hop_m: 0.001 * (30.0 * t + w.index() as f64).sin(),
            tire_load_n: 3000.0 + 200.0 * (30.0 * t).cos(),
            dynamic_load_n: 200.0 * (30.0 * t).cos(),
            in_contact: true,
            ..Default::default()
        });
        if k % scene_every == 0 {
            let pose = PoseFrame {
                x_m: 1.5 + body.distance_m,
                heave_m: body.heave_m,
                roll_rad: body.roll_rad,
                pitch_rad: body.pitch_rad,
                wheel_hop_m: wheels.map(|_, w| w.hop_m),
            };
            rec.write_pose(log, &pose)?;
        }
        rec.write_signals(log, &body, &wheels)?;
    }
    Ok(())
}

/// A recorder into memory for the test car over the test road.
fn in_memory(options: &RecorderOptions) -> Recorder<Cursor<Vec<u8>>> {
    Recorder::new(Cursor::new(Vec::new()), options, geometry(), road()).unwrap()
}

fn record(steps: u64) -> (Vec<u8>, RecordStats) {
    record_with(steps, &RecorderOptions::new())
}

fn record_with(steps: u64, options: &RecorderOptions) -> (Vec<u8>, RecordStats) {
    let mut rec = in_memory(options);
    drive(&mut rec, steps, 17).unwrap();
    rec.write_metadata(
        "settings",
        &BTreeMap::from([("speed_kmh".to_string(), "72".to_string())]),
    )
    .unwrap();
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

#[test]
fn round_trip_counts_summary_indexes_and_crcs() {
    let steps = 5000;
    let (bytes, stats) = record(steps);
    let n_tf = steps.div_ceil(17);
    assert_eq!(stats.topic_message_counts["/body"], steps);
    assert_eq!(stats.topic_message_counts["/wheel/rl"], steps);
    assert_eq!(stats.topic_message_counts["/tf"], n_tf);
    // 100 m at 20 m/s: cells of 40 m starting at x = 1.5 m → cells 0, 1, 2.
    assert_eq!(stats.topic_message_counts["/scene"], 3);
    assert_eq!(stats.message_count, 5 * steps + n_tf + 3);

    // Summary: statistics, schemas and channels repeated, chunk indexes with message indexes.
    let summary = mcap::Summary::read(&bytes).unwrap().expect("summary");
    let s = summary.stats.as_ref().expect("statistics");
    assert_eq!(s.message_count, stats.message_count);
    assert_eq!(s.channel_count, 7);
    assert_eq!(s.schema_count, 4);
    assert_eq!(s.metadata_count, 1);
    assert_eq!(s.attachment_count, 1);
    assert_eq!(s.message_start_time, BASE_TIME_NS);
    assert_eq!(s.message_end_time, BASE_TIME_NS + (steps - 1) * 1_000_000);
    assert_eq!(summary.channels.len(), 7);
    assert_eq!(summary.schemas.len(), 4);
    assert!(!summary.chunk_indexes.is_empty());
    assert_eq!(summary.metadata_indexes.len(), 1);
    assert_eq!(summary.attachment_indexes.len(), 1);
    let mut indexed = 0;
    for ci in &summary.chunk_indexes {
        assert_eq!(ci.compression, "zstd");
        assert!(ci.message_start_time > 0, "no empty chunk");
        let idx = summary.read_message_indexes(&bytes, ci).unwrap();
        assert!(!idx.is_empty());
        indexed += idx.values().map(Vec::len).sum::<usize>();
    }
    assert_eq!(indexed as u64, stats.message_count);
    for (topic, schema) in TOPICS {
        let ch = summary
            .channels
            .values()
            .find(|c| c.topic == topic)
            .unwrap_or_else(|| panic!("channel {topic}"));
        let sc = ch.schema.as_ref().expect("schema");
        match topic {
            "/tf" | "/scene" => {
                assert_eq!(ch.message_encoding, "json");
                assert_eq!(sc.name, schema);
                assert_eq!(sc.encoding, "jsonschema");
                let v: serde_json::Value = serde_json::from_slice(&sc.data).unwrap();
                assert_eq!(v["type"], "object");
            }
            _ => {
                // The default signal encoding: CDR with the shipped ros2msg text.
                assert_eq!(ch.message_encoding, "cdr");
                assert_eq!(sc.encoding, "ros2msg");
                let want = if topic == "/body" {
                    CDR_BODY_SCHEMA
                } else {
                    CDR_WHEEL_SCHEMA
                };
                assert_eq!(sc.name, want);
                let text = CDR_SCHEMAS.iter().find(|(n, _)| *n == want).unwrap().1;
                assert_eq!(&sc.data[..], text.as_bytes());
            }
        }
    }

    // Every message, chunk CRCs on: timestamps = log times, no null, non-decreasing.
    let mut last = 0;
    let mut counts: BTreeMap<String, u64> = BTreeMap::new();
    let opts = mcap::read::Options::ValidateChunkCrcs.into();
    for m in mcap::MessageStream::new_with_options(&bytes, opts).unwrap() {
        let m = m.unwrap();
        assert!(m.log_time >= last && m.log_time > 0);
        assert_eq!(m.publish_time, m.log_time);
        last = m.log_time;
        *counts.entry(m.channel.topic.clone()).or_default() += 1;
        let schema = m.channel.schema.as_ref().unwrap();
        if m.channel.message_encoding == "json" {
            let text = std::str::from_utf8(&m.data).unwrap();
            assert!(!text.contains("null"), "{text}");
        }
        let v = decode_message(&schema.name, &m.channel.message_encoding, &m.data).unwrap();
        assert!(v.as_object().unwrap().values().all(|x| !x.is_null()), "{v}");
        let ts = |t: &serde_json::Value| {
            t["sec"].as_u64().unwrap() * 1_000_000_000 + t["nsec"].as_u64().unwrap()
        };
        match m.channel.topic.as_str() {
            "/tf" => {
                let tr = v["transforms"].as_array().unwrap();
                assert_eq!(tr.len(), 5);
                for t in tr {
                    assert_eq!(ts(&t["timestamp"]), m.log_time);
                }
                assert_eq!(tr[0]["parent_frame_id"], "world");
                assert_eq!(tr[0]["child_frame_id"], "body");
                assert_eq!(tr[1]["child_frame_id"], "wheel_fl");
                assert_eq!(tr[4]["parent_frame_id"], "body");
            }
            "/scene" => {
                let e = v["entities"].as_array().unwrap();
                assert_eq!(e.len(), 7);
                for x in e {
                    assert_eq!(ts(&x["timestamp"]), m.log_time);
                }
            }
            _ => assert_eq!(ts(&v["timestamp"]), m.log_time),
        }
    }
    assert_eq!(counts, stats.topic_message_counts);

    // Linear streaming pass validating chunk, data-section and summary-section CRCs.
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_validate_chunk_crcs(true)
            .with_validate_data_section_crc(true)
            .with_validate_summary_section_crc(true),
    );
    let mut src = &bytes[..];
    let mut records = 0;
    while let Some(ev) = reader.next_event() {
        match ev.unwrap() {
            LinearReadEvent::ReadRequest(n) => {
                let got = src.read(reader.insert(n)).unwrap();
                reader.notify_read(got);
            }
            LinearReadEvent::Record { .. } => records += 1,
        }
    }
    assert!(records as u64 > stats.message_count);
}

#[test]
fn corrupt_chunk_is_detected() {
    let (mut bytes, _) = record(3000);
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let ci = &summary.chunk_indexes[0];
    let mid = (ci.chunk_start_offset + ci.chunk_length / 2) as usize;
    bytes[mid] ^= 0x55;
    let opts = mcap::read::Options::ValidateChunkCrcs.into();
    let all: Result<Vec<_>, _> = mcap::MessageStream::new_with_options(&bytes, opts)
        .unwrap()
        .collect();
    assert!(all.is_err());
}

#[test]
fn output_is_byte_identical() {
    let (a, _) = record(2000);
    let (b, _) = record(2000);
    assert_eq!(a, b);
}

/// The background writer thread changes where the work is done, not the bytes: messages,
/// metadata and attachments keep their order (several chunks and batches here).
#[test]
fn background_writer_writes_the_bytes_of_the_inline_writer() {
    for (threads, chunk) in [(1, DEFAULT_CHUNK_SIZE_BYTES), (0, 64 * 1024)] {
        let options = RecorderOptions::new()
            .compression_threads(threads)
            .chunk_size_bytes(chunk);
        let (inline, s1) = record_with(6000, &options.clone().background_writer(false));
        let (threaded, s2) = record_with(6000, &options.background_writer(true));
        assert_eq!(s1, s2);
        assert!(
            inline == threaded,
            "zstd threads {threads}, chunk {chunk} B"
        );
        assert!(s1.message_count > 30_000);
    }
}

#[test]
fn non_finite_values_are_refused() {
    let mut rec = in_memory(&RecorderOptions::new());
    let body = BodyFrame {
        pitch_rad: f64::NAN,
        ..Default::default()
    };
    let err = rec
        .write_signals(BASE_TIME_NS, &body, &Corners::default())
        .unwrap_err();
    assert!(
        matches!(
            err,
            RecordError::NonFinite {
                field: "pitch_rad",
                ..
            }
        ),
        "{err}"
    );
    let mut wheels = Corners::<WheelFrame>::default();
    wheels[Wheel::RR].tire_load_n = f64::INFINITY;
    let err = rec
        .write_signals(BASE_TIME_NS, &BodyFrame::default(), &wheels)
        .unwrap_err();
    assert!(err.to_string().contains("/wheel/rr"), "{err}");
    let pose = PoseFrame {
        heave_m: f64::NEG_INFINITY,
        ..Default::default()
    };
    assert!(rec.write_pose(BASE_TIME_NS, &pose).is_err());
    // Bad setup is refused too.
    let mut bad = road();
    bad.left_m[10] = f64::NAN;
    assert!(matches!(
        Recorder::new(
            Cursor::new(Vec::new()),
            &RecorderOptions::new(),
            geometry(),
            bad
        ),
        Err(RecordError::Setup(_))
    ));
}

#[test]
fn log_times_must_start_above_zero_and_not_decrease() {
    let mut rec = in_memory(&RecorderOptions::new());
    let z = Corners::default();
    assert!(matches!(
        rec.write_signals(0, &BodyFrame::default(), &z),
        Err(RecordError::BadLogTime { .. })
    ));
    rec.write_signals(5, &BodyFrame::default(), &z).unwrap();
    rec.write_signals(5, &BodyFrame::default(), &z).unwrap();
    assert!(rec.write_signals(4, &BodyFrame::default(), &z).is_err());
}

#[test]
fn failing_writer_propagates_the_error() {
    // A sink that fails after 100 kB, like a full disk.
    let sink = LimitedWriter::new(Cursor::new(Vec::new()), Some(100_000));
    let mut rec = Recorder::new(sink, &RecorderOptions::new(), geometry(), road()).unwrap();
    let err = drive(&mut rec, 100_000, 17).expect_err("the writer should fail");
    assert!(err.to_string().contains("limit"), "{err}");
}

#[test]
fn file_recorder_is_atomic() {
    let dir = scratch("file_recorder_is_atomic");
    let path = dir.join("drive.mcap");
    // Success: only the target remains, and it is complete.
    let mut f =
        FileRecorder::create(&path, false, &RecorderOptions::new(), geometry(), road()).unwrap();
    assert!(f.temp_path().exists());
    assert!(!path.exists(), "nothing at the target before finish");
    drive(f.recorder(), 1000, 17).unwrap();
    let stats = f.finish().unwrap();
    assert_eq!(stats.topic_message_counts["/body"], 1000);
    let bytes = std::fs::read(&path).unwrap();
    assert!(mcap::Summary::read(&bytes).unwrap().is_some());
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);

    // Existing file without overwrite.
    let err = FileRecorder::create(&path, false, &RecorderOptions::new(), geometry(), road())
        .err()
        .unwrap();
    assert!(matches!(err, RecordError::Exists { .. }), "{err}");
    // Front-end neutral: the front end says how to allow it (`--force`, `overwrite=True`).
    let text = err.to_string();
    assert!(
        text.contains("already exists") && text.contains(&path.display().to_string()),
        "{text}"
    );
    assert!(!text.contains("--force"), "{text}");

    // Full disk mid-run: error, no file at a new target, no temp file left.
    let full = dir.join("full.mcap");
    let opts = RecorderOptions::new().byte_limit(Some(300_000));
    let mut f = FileRecorder::create(&full, false, &opts, geometry(), road()).unwrap();
    let failed = match drive(f.recorder(), 200_000, 17) {
        Err(_) => {
            drop(f);
            true
        }
        Ok(()) => f.finish().is_err(),
    };
    assert!(failed);
    assert!(!full.exists());
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);

    // Dropped unfinished (an error elsewhere, a panic): no file.
    let dropped = dir.join("dropped.mcap");
    let mut f =
        FileRecorder::create(&dropped, false, &RecorderOptions::new(), geometry(), road()).unwrap();
    drive(f.recorder(), 500, 17).unwrap();
    drop(f);
    assert!(!dropped.exists());
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);

    // Overwrite replaces the file with a complete one.
    let mut f =
        FileRecorder::create(&path, true, &RecorderOptions::new(), geometry(), road()).unwrap();
    drive(f.recorder(), 10, 17).unwrap();
    f.finish().unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let s = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert_eq!(
        s.stats
            .unwrap()
            .channel_message_counts
            .values()
            .sum::<u64>(),
        52
    );

    // Unwritable folder.
    let err = FileRecorder::create(
        &dir.join("missing").join("x.mcap"),
        false,
        &RecorderOptions::new(),
        geometry(),
        road(),
    )
    .err()
    .unwrap();
    assert!(err.to_string().contains("cannot create MCAP file"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn scene_messages_stay_small_on_long_roads() {
    // 10 km at 2 cm spacing, decimated for display as the CLI does.
    let n = 500_000;
    let z: Vec<f64> = (0..n).map(|i| 0.02 * (i as f64 * 0.013).sin()).collect();
    let road = RoadSurface {
        dx_m: 0.02,
        start_x_m: 0.0,
        left_m: z.clone(),
        right_m: z,
        left_y_m: 0.75,
        right_y_m: -0.75,
    }
    .decimated(0.1);
    assert!((road.dx_m - 0.1).abs() < 1e-12);
    assert_eq!(road.left_m.len(), 100_000);
    let mut rec = Recorder::new(
        Cursor::new(Vec::new()),
        &RecorderOptions::new(),
        geometry(),
        road,
    )
    .unwrap();
    // Jump along the road: one pose every 10 m.
    for k in 0..1000u64 {
        let pose = PoseFrame {
            x_m: 10.0 * k as f64,
            ..Default::default()
        };
        rec.write_pose(BASE_TIME_NS + k * 1_000_000, &pose).unwrap();
    }
    let (cursor, stats) = rec.finish().unwrap();
    assert_eq!(stats.topic_message_counts["/scene"], 250); // one per 40 m cell
    let bytes = cursor.into_inner();
    let mut max = 0;
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        if m.channel.topic == "/scene" {
            max = max.max(m.data.len());
            let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
            let pts = v["entities"][5]["lines"][0]["points"].as_array().unwrap();
            // 120 m window at 0.1 m (clamped at the road's ends).
            assert!(pts.len() <= 1202, "{}", pts.len());
        }
    }
    assert!(max < 150_000, "largest /scene message {max} bytes");
}

/// Every message of the same drive decodes to the same object from CDR as from JSON (the JSON
/// path is the one validated against its JSON Schemas by tests/mcap): field names, every
/// number's bits (JSON's shortest round-trip digits parse back to the same f64), timestamps;
/// /tf and /scene byte for byte. And CDR writes under a third of the signal bytes (this
/// drive has many zeros, short in JSON).
#[test]
fn cdr_and_json_recordings_decode_to_the_same_messages() {
    let steps = 600;
    let (cdr, cdr_stats) = record_with(steps, &RecorderOptions::new());
    let json_options = RecorderOptions::new().signal_encoding(SignalEncoding::Json);
    let (json, json_stats) = record_with(steps, &json_options);
    assert_eq!(
        cdr_stats.topic_message_counts,
        json_stats.topic_message_counts
    );
    let decode = |bytes: &[u8]| -> Vec<(String, String, serde_json::Value, usize)> {
        mcap::MessageStream::new(bytes)
            .unwrap()
            .map(|m| {
                let m = m.unwrap();
                let schema = m.channel.schema.as_ref().unwrap();
                let v = decode_message(&schema.name, &m.channel.message_encoding, &m.data);
                let topic = m.channel.topic.clone();
                (
                    topic,
                    m.channel.message_encoding.clone(),
                    v.unwrap(),
                    m.data.len(),
                )
            })
            .collect()
    };
    let (a, b) = (decode(&cdr), decode(&json));
    assert_eq!(a.len(), b.len());
    let (mut signal_cdr, mut signal_json) = (0, 0);
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.0, y.0);
        assert_eq!(x.2, y.2, "{}", x.0);
        if x.0 == "/tf" || x.0 == "/scene" {
            assert_eq!((x.1.as_str(), x.3), ("json", y.3));
        } else {
            assert_eq!((x.1.as_str(), y.1.as_str()), ("cdr", "json"));
            signal_cdr += x.3;
            signal_json += y.3;
        }
    }
    assert!(
        3 * signal_cdr < signal_json,
        "CDR {signal_cdr} B, JSON {signal_json} B"
    );
    assert!(check_bytes(&json).errors.is_empty());
}

/// With nonlinear suspension elements the wheels' schema carries their forces; a frame
/// without them (or with them when the recorder was set up without) is refused, naming the
/// option.
#[test]
fn suspension_forces_pick_the_wheel_schema() {
    let options = RecorderOptions::new().suspension_forces(true);
    let mut rec = in_memory(&options);
    let forces = SuspensionForces {
        damper_force_n: -150.0,
        bump_stop_force_n: 12.5,
        rebound_stop_force_n: 0.0,
    };
    let wheels = Corners::from_fn(|_| WheelFrame {
        tire_load_n: 3000.0,
        suspension: Some(forces),
        ..Default::default()
    });
    rec.write_signals(BASE_TIME_NS, &BodyFrame::default(), &wheels)
        .unwrap();
    let plain = Corners::from_fn(|_| WheelFrame::default());
    let e = rec
        .write_signals(BASE_TIME_NS + 1, &BodyFrame::default(), &plain)
        .unwrap_err();
    assert!(e.to_string().contains("has none"), "{e}");
    let (cursor, _) = rec.finish().unwrap();
    let bytes = cursor.into_inner();
    assert!(check_bytes(&bytes).errors.is_empty());
    let m = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
        .find(|m| m.channel.topic == "/wheel/rl")
        .unwrap();
    let schema = m.channel.schema.as_ref().unwrap();
    assert_eq!(schema.name, CDR_WHEEL_ELEMENTS_SCHEMA);
    assert_eq!(m.data.len(), cdr_wheel_bytes(true));
    let v = decode_message(&schema.name, "cdr", &m.data).unwrap();
    assert_eq!(v["bump_stop_force_n"].as_f64(), Some(12.5));
    assert_eq!(v["damper_force_n"].as_f64(), Some(-150.0));

    let mut rec = in_memory(&RecorderOptions::new());
    let e = rec
        .write_signals(BASE_TIME_NS, &BodyFrame::default(), &wheels)
        .unwrap_err();
    assert!(e.to_string().contains("suspension_forces(true)"), "{e}");
}

#[test]
fn geometry_is_validated() {
    let mut g = geometry();
    g.validate().unwrap();
    g.wheel_radius_m = 0.0;
    assert!(
        g.validate()
            .unwrap_err()
            .to_string()
            .contains("wheel radius")
    );
    let mut g = geometry();
    g.cg_height_m = f64::NAN;
    assert!(g.validate().is_err());
    let mut r = road();
    r.dx_m = -1.0;
    assert!(r.validate().unwrap_err().to_string().contains("-1 m"));
    let mut r = road();
    r.right_m.pop();
    assert!(r.validate().is_err());
}

/// zstd's output depends on whether it has workers, not on how many: the default of two
/// workers writes the bytes of one worker and of three (several chunks), so the file is the
/// same on every machine whatever the count.
#[test]
fn zstd_worker_count_does_not_change_the_bytes() {
    let record = |threads: u32| {
        record_with(
            6000,
            &RecorderOptions::new()
                .compression_threads(threads)
                .chunk_size_bytes(256 * 1024),
        )
    };
    let (two, stats) = record(2);
    assert!(stats.chunk_count >= 3, "{} chunks", stats.chunk_count);
    assert_eq!(
        RecorderOptions::new(),
        RecorderOptions::new().compression_threads(2)
    );
    for threads in [1, 3] {
        assert!(record(threads).0 == two, "{threads} workers");
    }
}
