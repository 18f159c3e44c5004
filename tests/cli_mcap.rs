//! `ridesim drive --mcap` and `ridesim inspect` end to end (issue 5): a complete, indexed,
//! deterministic file; the recorder's rates; bad input (existing file, rates, unwritable folder,
//! full disk) with exit 2 and no partial file; Ctrl-C leaves a complete file of what was
//! simulated; `inspect` rejects a corrupt file.

use crate::util::{assert_bad_input, ridesim, scratch};
use ridesim_sim::record::{DEFAULT_RECORD_RATE_HZ, DEFAULT_SCENE_RATE_HZ};
use std::collections::BTreeMap;
use std::path::Path;

/// Messages of a topic sampled at `rate_hz` over `duration_s`: steps 0, 1/rate, … up to and
/// including the last step (duration · rate + 1).
fn expected_count(duration_s: f64, rate_hz: f64) -> u64 {
    (duration_s * rate_hz).round() as u64 + 1
}

const DRIVE: [&str; 7] = [
    "drive",
    "--class",
    "C",
    "--speed-kmh",
    "72",
    "--length-m",
    "200",
];

fn drive_mcap(path: &Path, extra: &[&str]) -> crate::util::Run {
    let mut args: Vec<&str> = DRIVE.to_vec();
    args.extend_from_slice(&["--mcap", path.to_str().unwrap()]);
    args.extend_from_slice(extra);
    ridesim(&args)
}

/// Messages per topic and metadata of a file, read with the mcap crate (chunk CRCs checked).
fn read(
    path: &Path,
) -> (
    BTreeMap<String, u64>,
    BTreeMap<String, BTreeMap<String, String>>,
) {
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("indexed file");
    assert!(!summary.chunk_indexes.is_empty());
    let mut counts = BTreeMap::new();
    let opts = mcap::read::Options::ValidateChunkCrcs.into();
    for m in mcap::MessageStream::new_with_options(&bytes, opts).unwrap() {
        *counts.entry(m.unwrap().channel.topic.clone()).or_insert(0) += 1;
    }
    let mut meta = BTreeMap::new();
    for mi in &summary.metadata_indexes {
        let m = mcap::read::metadata(&bytes, mi).unwrap();
        meta.insert(m.name, m.metadata);
    }
    (counts, meta)
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn drive_writes_a_complete_indexed_file_that_inspect_accepts() {
    let dir = scratch("cli_mcap_complete");
    let path = dir.join("drive.mcap");
    let run = drive_mcap(&path, &[]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert_eq!(files_in(&dir), ["drive.mcap"]);
    let (counts, meta) = read(&path);
    // 200 m at 20 m/s = 10 s at 1 kHz (steps 0..=10000); the default rates: signal topics at
    // 200 Hz (every 5th step), 3D topics at 50 Hz (every 20th).
    assert_eq!(DEFAULT_RECORD_RATE_HZ, 200.0);
    assert_eq!(DEFAULT_SCENE_RATE_HZ, 50.0);
    let signals = expected_count(10.0, DEFAULT_RECORD_RATE_HZ);
    assert_eq!(signals, 2001);
    assert_eq!(counts["/body"], signals);
    for w in ["fl", "fr", "rl", "rr"] {
        assert_eq!(counts[&format!("/wheel/{w}")], signals);
    }
    assert_eq!(counts["/tf"], expected_count(10.0, DEFAULT_SCENE_RATE_HZ));
    assert_eq!(meta["recording"]["record_rate_hz"], "200");
    assert_eq!(meta["recording"]["scene_rate_hz"], "50");
    assert!(counts["/scene"] >= 5, "{counts:?}");
    assert!(
        meta["settings"]
            .get("speed_kmh")
            .is_some_and(|v| v.starts_with("72")),
        "{:?}",
        meta["settings"]
    );
    assert_eq!(meta["summary"]["interrupted"], "false");
    assert!(meta.contains_key("recording"));

    let run = ridesim(&["inspect", path.to_str().unwrap()]);
    assert_eq!(run.code, 0, "{}\n{}", run.stdout, run.stderr);
    assert!(
        run.stdout.contains("result: OK (0 errors"),
        "{}",
        run.stdout
    );
    assert!(run.stdout.contains("/wheel/rr"));
    assert!(run.stdout.contains("world->body"));

    // Same command, same bytes.
    let again = dir.join("again.mcap");
    assert_eq!(drive_mcap(&again, &[]).code, 0);
    assert!(std::fs::read(&path).unwrap() == std::fs::read(&again).unwrap());
}

/// `--mcap-encoding`: CDR by default, JSON on request; the same tire loads either way, and the
/// CDR file the smaller; a bad value or the flag without `--mcap` is a one-line error.
#[test]
fn mcap_encoding_picks_cdr_or_json_signals() {
    let dir = scratch("cli_mcap_encoding");
    let encodings = |path: &Path| -> BTreeMap<String, String> {
        let bytes = std::fs::read(path).unwrap();
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        summary
            .channels
            .values()
            .map(|c| (c.topic.clone(), c.message_encoding.clone()))
            .collect()
    };
    let (cdr, json) = (dir.join("cdr.mcap"), dir.join("json.mcap"));
    assert_eq!(drive_mcap(&cdr, &[]).code, 0);
    let run = drive_mcap(&json, &["--mcap-encoding", "json"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let (c, j) = (encodings(&cdr), encodings(&json));
    for topic in ["/body", "/wheel/fl", "/wheel/rr"] {
        assert_eq!((c[topic].as_str(), j[topic].as_str()), ("cdr", "json"));
    }
    assert_eq!((c["/tf"].as_str(), j["/tf"].as_str()), ("json", "json"));
    assert_eq!(
        wheel_loads(&cdr, "/wheel/rl"),
        wheel_loads(&json, "/wheel/rl")
    );
    let size = |p: &Path| std::fs::metadata(p).unwrap().len();
    assert!(size(&cdr) < size(&json), "{} {}", size(&cdr), size(&json));
    let run = drive_mcap(&dir.join("bad.mcap"), &["--mcap-encoding", "xml"]);
    assert_bad_input(&run, &["--mcap-encoding", "xml", "cdr", "json"]);
    let mut args = DRIVE.to_vec();
    args.extend(["--mcap-encoding", "json"]);
    let run = ridesim(&args);
    assert_bad_input(&run, &["--mcap"]);
}

#[test]
fn rates_decimate_the_topics() {
    let dir = scratch("cli_mcap_rates");
    let path = dir.join("r.mcap");
    let run = drive_mcap(&path, &["--record-rate-hz", "100", "--scene-rate-hz", "20"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let (counts, meta) = read(&path);
    assert_eq!(counts["/body"], expected_count(10.0, 100.0));
    assert_eq!(counts["/tf"], expected_count(10.0, 20.0));
    assert_eq!(meta["recording"]["record_rate_hz"], "100");

    // `full`: every step, as before the 200 Hz default.
    let full = dir.join("full.mcap");
    let run = drive_mcap(&full, &["--record-rate-hz", "full"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let (counts, meta) = read(&full);
    assert_eq!(counts["/wheel/rr"], expected_count(10.0, 1000.0));
    assert_eq!(meta["recording"]["record_rate_hz"], "1000");
    let run = drive_mcap(&dir.join("bad.mcap"), &["--record-rate-hz", "fast"]);
    assert_bad_input(&run, &["--record-rate-hz", "`full`", "fast"]);
}

/// `(log time, tire_load_n)` of every message of `topic`, decoded from CDR (the default) or
/// JSON (whose numbers `decode_message` parses correctly rounded).
fn wheel_loads(path: &Path, topic: &str) -> Vec<(u64, f64)> {
    let bytes = std::fs::read(path).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
        .filter(|m| m.channel.topic == topic)
        .map(|m| {
            let schema = &m.channel.schema.as_ref().unwrap().name;
            let v = ridesim_record::decode_message(schema, &m.channel.message_encoding, &m.data);
            (m.log_time, v.unwrap()["tire_load_n"].as_f64().unwrap())
        })
        .collect()
}

/// Issue 13 item 5: a drive's default recording is at most 10 MB per simulated minute, its
/// wheel loads are the simulation's own values at every 5th step (a subsample, no filter:
/// equal to the `--timeseries` row of every step at those times), and the summary statistics
/// do not depend on the recording rate (they are computed at every step).
#[test]
fn default_recording_is_under_10_mb_a_minute_and_subsamples_the_simulation() {
    let dir = scratch("cli_mcap_default_size");
    let path = dir.join("minute.mcap");
    let csv = dir.join("minute.csv");
    let summary = dir.join("summary.json");
    let minute = [
        "drive",
        "--class",
        "C",
        "--speed-kmh",
        "80",
        "--duration-s",
        "60",
    ];
    let mut args = minute.to_vec();
    let (p, c, s) = (
        path.to_str().unwrap(),
        csv.to_str().unwrap(),
        summary.to_str().unwrap(),
    );
    args.extend_from_slice(&["--mcap", p, "--timeseries", c, "--summary-json", s]);
    let run = ridesim(&args);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let size = std::fs::metadata(&path).unwrap().len();
    assert!(size <= 10_000_000, "{size} bytes for 60 s");
    let (counts, _) = read(&path);
    assert_eq!(
        counts["/wheel/fl"],
        expected_count(60.0, DEFAULT_RECORD_RATE_HZ)
    );

    // The time series has every step (dt = 1 ms): row k is step k.
    let mut rows = csv::Reader::from_path(&csv).unwrap();
    let header = rows.headers().unwrap().clone();
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let (t_col, fl_col, rr_col) = (col("t_s"), col("tire_load_n_fl"), col("tire_load_n_rr"));
    let table: Vec<(f64, f64, f64)> = rows
        .records()
        .map(|r| {
            let r = r.unwrap();
            let f = |i: usize| r[i].parse::<f64>().unwrap();
            (f(t_col), f(fl_col), f(rr_col))
        })
        .collect();
    assert_eq!(table.len(), 60_001);
    for (topic, which) in [("/wheel/fl", 1), ("/wheel/rr", 2)] {
        let loads = wheel_loads(&path, topic);
        assert_eq!(loads.len(), 12_001);
        for (i, (log_time_ns, load_n)) in loads.iter().enumerate() {
            let step = ((log_time_ns - ridesim_record::BASE_TIME_NS) / 1_000_000) as usize;
            assert_eq!(step, 5 * i, "{topic}: message {i} is not at step {}", 5 * i);
            let row = table[step];
            assert!((row.0 - step as f64 * 1e-3).abs() < 1e-9);
            let sim = if which == 1 { row.1 } else { row.2 };
            assert_eq!(*load_n, sim, "{topic} at step {step}");
        }
    }

    // Same summary at every recording rate.
    let reference = std::fs::read(&summary).unwrap();
    for rate in ["full", "50"] {
        let other = dir.join(format!("summary_{rate}.json"));
        let mcap = dir.join(format!("rate_{rate}.mcap"));
        let mut args = minute.to_vec();
        let (m, o) = (mcap.to_str().unwrap(), other.to_str().unwrap());
        args.extend_from_slice(&["--mcap", m, "--record-rate-hz", rate, "--summary-json", o]);
        let run = ridesim(&args);
        assert_eq!(run.code, 0, "{}", run.stderr);
        assert!(
            std::fs::read(&other).unwrap() == reference,
            "summary differs at --record-rate-hz {rate}"
        );
    }
}

#[test]
fn bad_input_exits_2_and_leaves_no_file() {
    let dir = scratch("cli_mcap_bad");
    let path = dir.join("x.mcap");
    let p = path.to_str().unwrap();
    for (extra, needles) in [
        (
            vec!["--record-rate-hz", "0"],
            vec!["--record-rate-hz", "0 Hz"],
        ),
        (vec!["--record-rate-hz", "-3"], vec!["-3 Hz"]),
        (
            vec!["--scene-rate-hz", "5000"],
            vec!["--scene-rate-hz", "1000 Hz"],
        ),
        (vec!["--record-rate-hz", "inf"], vec!["inf Hz"]),
    ] {
        let run = drive_mcap(&path, &extra);
        assert_bad_input(&run, &needles);
    }
    assert!(files_in(&dir).is_empty());

    // Unwritable folder.
    let missing = dir.join("no/such/dir/x.mcap");
    let run = drive_mcap(&missing, &[]);
    assert_bad_input(&run, &["cannot create MCAP file", "no/such/dir"]);

    // A folder as the target.
    let run = drive_mcap(&dir, &[]);
    assert_bad_input(&run, &["directory"]);

    // Existing file without --force: refused, untouched; with --force: replaced.
    std::fs::write(&path, b"keep me").unwrap();
    let run = drive_mcap(&path, &[]);
    assert_bad_input(&run, &["already exists", "--force", p]);
    assert_eq!(std::fs::read(&path).unwrap(), b"keep me");
    let run = drive_mcap(&path, &["--force"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(read(&path).0["/body"] > 0);
    assert_eq!(files_in(&dir), ["x.mcap"]);

    // Rate flags need --mcap (clap usage error, exit 2).
    let mut args: Vec<&str> = DRIVE.to_vec();
    args.extend_from_slice(&["--record-rate-hz", "100"]);
    assert_eq!(ridesim(&args).code, 2);
}

#[test]
fn full_disk_mid_run_leaves_no_file() {
    let dir = scratch("cli_mcap_full");
    let path = dir.join("full.mcap");
    // The hidden byte limit makes the writer fail like a full disk after 1 MB.
    let run = drive_mcap(&path, &["--mcap-max-bytes", "1000000"]);
    // A full disk is a runtime failure (exit 1, docs/reliability.md), in one line.
    assert_eq!(run.code, 1, "{}", run.stderr);
    assert!(!run.stderr.contains("panicked"), "{}", run.stderr);
    assert_eq!(run.stderr.trim().lines().count(), 1, "{}", run.stderr);
    for n in ["MCAP", "limit"] {
        assert!(run.stderr.contains(n), "{}", run.stderr);
    }
    assert!(files_in(&dir).is_empty(), "{:?}", files_in(&dir));
}

#[test]
fn ctrl_c_finishes_a_complete_file() {
    let dir = scratch("cli_mcap_ctrlc");
    let path = dir.join("long.mcap");
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_ridesim"))
        .args([
            "drive",
            "--class",
            "C",
            "--speed-kmh",
            "72",
            "--length-m",
            "200000",
            "--mcap",
            path.to_str().unwrap(),
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the recording has started (the temporary file exists and grows).
    let started = std::time::Instant::now();
    loop {
        let big = std::fs::read_dir(&dir)
            .unwrap()
            .filter_map(Result::ok)
            .any(|e| e.metadata().map(|m| m.len() > 2_000_000).unwrap_or(false));
        if big {
            break;
        }
        assert!(started.elapsed().as_secs() < 120, "recording did not start");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    assert!(!path.exists(), "no file at the target while recording");
    let status = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    // Interrupted: exit 130, but the file is complete and says so.
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("interrupted"), "{stderr}");
    assert_eq!(files_in(&dir), ["long.mcap"]);
    let (counts, meta) = read(&path);
    assert!(counts["/body"] > 1000 && counts["/body"] < 10_000_001);
    assert_eq!(meta["summary"]["interrupted"], "true");
    let run = ridesim(&["inspect", path.to_str().unwrap()]);
    assert_eq!(run.code, 0, "{}", run.stdout);
}

#[test]
fn inspect_rejects_corrupt_and_truncated_files() {
    let dir = scratch("cli_mcap_corrupt");
    let path = dir.join("ok.mcap");
    assert_eq!(drive_mcap(&path, &[]).code, 0);
    let bytes = std::fs::read(&path).unwrap();
    let mut bad = bytes.clone();
    let mid = bad.len() / 2;
    bad[mid] ^= 0xA5;
    let bad_path = dir.join("bad.mcap");
    std::fs::write(&bad_path, &bad).unwrap();
    let run = ridesim(&["inspect", bad_path.to_str().unwrap()]);
    assert_bad_input(&run, &["check(s) failed"]);
    assert!(run.stdout.contains("result: FAILED"));
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let run = ridesim(&["inspect", cut.to_str().unwrap()]);
    assert_bad_input(&run, &["check(s) failed"]);
    let run = ridesim(&["inspect", dir.join("missing.mcap").to_str().unwrap()]);
    assert_bad_input(&run, &["cannot open"]);
}

#[test]
fn shipped_layout_refers_to_real_topics_and_fields() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/docs/foxglove-layout.json"
    ))
    .unwrap();
    let layout: serde_json::Value = serde_json::from_str(&text).unwrap();
    let panels = layout["configById"].as_object().unwrap();
    let schema_of = |topic: &str| -> serde_json::Value {
        let (_, name) = ridesim_record::TOPICS
            .iter()
            .find(|(t, _)| *t == topic)
            .unwrap_or_else(|| panic!("layout uses unknown topic {topic}"));
        let (_, data) = ridesim_record::SCHEMAS
            .iter()
            .find(|(n, _)| n == name)
            .unwrap();
        serde_json::from_str(data).unwrap()
    };
    let mut plotted = Vec::new();
    for (id, cfg) in panels {
        // Foxglove reads `foxglovePanelTitle`, Lichtblick `lichtblickPanelTitle`: both, equal.
        let title = cfg["foxglovePanelTitle"].as_str().unwrap_or_default();
        assert!(!title.is_empty(), "{id}: no foxglovePanelTitle");
        assert_eq!(
            cfg["lichtblickPanelTitle"], title,
            "{id}: lichtblickPanelTitle"
        );
        if id.starts_with("3D!") {
            assert_eq!(cfg["followTf"], ridesim_record::BODY_FRAME);
            assert_eq!(cfg["topics"]["/scene"]["visible"], true);
            // Transform preloading (Lichtblick's default is off, with an info alert).
            assert_eq!(cfg["scene"]["transforms"]["enablePreloading"], true, "{id}");
        }
        if let Some(paths) = cfg.get("paths").and_then(|p| p.as_array()) {
            for p in paths {
                let value = p["value"].as_str().unwrap();
                let (topic, field) = value.split_once('.').unwrap();
                let schema = schema_of(topic);
                assert!(
                    schema["properties"].get(field).is_some(),
                    "{value}: no field {field} in {topic}"
                );
                plotted.push(value.to_string());
            }
        }
    }
    for w in ["fl", "fr", "rl", "rr"] {
        assert!(plotted.contains(&format!("/wheel/{w}.tire_load_n")));
    }
    assert!(plotted.contains(&"/body.heave_acc_wk_m_s2".to_string()));
}
