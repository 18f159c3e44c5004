//! Road events end to end (issue 11): every shipped event road is valid and documented,
//! `road generate` writes events into CSV and OpenCRG, `road analyze` reads such profiles, a
//! drive over an event road reports the `events` section (and labels the spectral expectation
//! as the random part's only), and a bad event is one line naming the field.

use crate::util::{assert_bad_input, ridesim, scratch};
use ridesim_road::RoadSpec;
use serde_json::Value;
use std::path::{Path, PathBuf};

const EVENT_ROADS: [&str; 5] = [
    "bump.json",
    "cleat.json",
    "pothole.json",
    "speed-hump.json",
    "step.json",
];

fn roads() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("roads")
}

fn summary(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn shipped_event_roads_are_valid_and_documented() {
    let readme = std::fs::read_to_string(roads().join("README.md")).unwrap();
    let docs = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/roads.md"))
        .unwrap();
    for name in EVENT_ROADS {
        let text = std::fs::read_to_string(roads().join(name)).unwrap();
        let spec = RoadSpec::from_json(&text, name).unwrap();
        assert!(spec.has_events(), "{name}");
        assert!(readme.contains(&format!("`{name}`")), "README lacks {name}");
        for e in &spec.events {
            assert!(
                docs.contains(&format!("`{}`", e.kind())),
                "docs/roads.md lacks {}",
                e.kind()
            );
        }
        // Every key of the file and of its events is explained in the README.
        let v: Value = serde_json::from_str(&text).unwrap();
        let mut keys: Vec<String> = v.as_object().unwrap().keys().cloned().collect();
        for e in v["events"].as_array().unwrap() {
            keys.extend(e.as_object().unwrap().keys().cloned());
        }
        for key in keys {
            assert!(readme.contains(&format!("`{key}`")), "README lacks `{key}`");
        }
    }
}

#[test]
fn generate_writes_events_into_csv_and_opencrg_and_analyze_reads_them() {
    let dir = scratch("events_generate");
    let road = roads().join("pothole.json");
    let mut depth = Vec::new();
    for name in ["p.csv", "p.crg"] {
        let file = dir.join(name);
        let run = ridesim(&[
            "road",
            "generate",
            "--road",
            road.to_str().unwrap(),
            "--out",
            file.to_str().unwrap(),
        ]);
        assert_eq!(run.code, 0, "{}", run.stderr);
        // Status (what was generated) is on stderr: stdout carries data only.
        assert!(
            run.stderr.contains("road events: pothole 50 mm deep"),
            "{}",
            run.stderr
        );
        let run = ridesim(&[
            "road",
            "analyze",
            file.to_str().unwrap(),
            "--format",
            "json",
        ]);
        assert_eq!(run.code, 0, "{name}: {}", run.stderr);
        let a: Value = serde_json::from_str(&run.stdout).unwrap();
        assert!(a["gd_n0_m3"].as_f64().unwrap() > 0.0, "{name}");
        // The drive over the written profile: the left wheel drops into the pothole.
        let out = dir.join(format!("{name}.json"));
        let run = ridesim(&[
            "drive",
            "--road",
            file.to_str().unwrap(),
            "--speed-kmh",
            "50",
            "--summary-json",
            out.to_str().unwrap(),
        ]);
        assert_eq!(run.code, 0, "{name}: {}", run.stderr);
        depth.push(
            summary(&out)["wheels"]["fl"]["min_load_n"]
                .as_f64()
                .unwrap(),
        );
    }
    // The CSV's 50 mm pothole at 150 m (node 3000 is inside it), on the left track only.
    let text = std::fs::read_to_string(dir.join("p.csv")).unwrap();
    let row = |i: usize| -> Vec<f64> {
        text.lines()
            .nth(i + 1)
            .unwrap()
            .split(',')
            .map(|x| x.parse().unwrap())
            .collect()
    };
    let (inside, before) = (row(3005), row(2990));
    assert!(inside[1] - before[1] < -0.04, "{inside:?} {before:?}");
    assert!(
        (inside[2] - before[2]).abs() < 0.01,
        "{inside:?} {before:?}"
    );
    assert_eq!(depth[0], 0.0, "the FL wheel lifts off over the pothole");
    // A smooth road with a bump: analyze copes (a nearly flat PSD), without a panic.
    let bump = dir.join("bump.csv");
    let run = ridesim(&[
        "road",
        "generate",
        "--road",
        roads().join("bump.json").to_str().unwrap(),
        "--out",
        bump.to_str().unwrap(),
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(run.stderr.contains("smooth road"), "{}", run.stderr);
    let run = ridesim(&["road", "analyze", bump.to_str().unwrap()]);
    assert!(run.code == 0 || run.code == 2, "{}", run.stderr);
    assert!(!run.stderr.contains("panicked"), "{}", run.stderr);
}

#[test]
fn a_drive_over_an_event_road_reports_each_event() {
    let dir = scratch("events_drive");
    let out = dir.join("s.json");
    let run = ridesim(&[
        "drive",
        "--road",
        roads().join("pothole.json").to_str().unwrap(),
        "--speed-kmh",
        "50",
        "--spectral",
        "--summary-json",
        out.to_str().unwrap(),
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(
        run.stdout.contains("class B + 1 road event"),
        "{}",
        run.stdout
    );
    assert!(
        run.stdout
            .contains("event 0: pothole 50 mm deep × 0.5 m at 150 m (left track)")
    );
    assert!(run.stdout.contains("the random part of the road only"));
    let s = summary(&out);
    assert!(
        s["spectral_covers"]
            .as_str()
            .unwrap()
            .contains("random part"),
        "{s}"
    );
    let e = &s["events"][0];
    assert_eq!(e["event"]["type"], "pothole");
    assert_eq!(e["window"]["start_m"], 150.0);
    // The left wheels fly over the pothole, the right ones keep contact.
    for w in ["fl", "rl"] {
        assert_eq!(e["wheels"][w]["min_tire_load_n"], 0.0, "{w}");
        assert!(e["wheels"][w]["lift_offs"].as_u64().unwrap() >= 1);
        let t = e["wheels"][w]["longest_airborne_s"].as_f64().unwrap();
        assert!(t > 0.005 && t < 0.1, "{w}: {t}");
    }
    for w in ["fr", "rr"] {
        assert_eq!(e["wheels"][w]["lift_offs"], 0, "{w}");
        assert!(e["wheels"][w]["time_to_regain_contact_s"].is_null());
    }
    assert!(e["body"]["vdv_m_s1_75"].as_f64().unwrap() > 0.0);
    // A class road's summary has no events section and no spectral note.
    let run = ridesim(&[
        "drive",
        "--class",
        "C",
        "--length-m",
        "300",
        "--spectral",
        "--summary-json",
        out.to_str().unwrap(),
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let s = summary(&out);
    assert!(s.get("events").is_none() && s.get("spectral_covers").is_none());
    assert!(!run.stdout.contains("event 0"));
}

#[test]
fn bad_events_are_one_line_naming_field_value_and_unit() {
    let dir = scratch("events_bad");
    let cases = [
        (
            r#"{"class": "smooth", "length_m": 300, "events": [{"type": "bump", "at_m": 150, "height_m": -0.05, "length_m": 0.6}]}"#,
            "events[0].height_m must be in (0, 1] m, got -0.05 m",
        ),
        (
            r#"{"class": "smooth", "length_m": 300, "events": [{"type": "pothole", "at_m": 150, "depth_m": 0.05, "length_m": 0.05}]}"#,
            "events[0].length_m must be in [2 × dx_m = 0.1 m",
        ),
        (
            r#"{"class": "smooth", "length_m": 300, "events": [{"type": "step", "at_m": 350, "height_m": 0.02}]}"#,
            "events[0].at_m must be in [0, length_m = 300 m], got 350 m",
        ),
        (
            r#"{"class": "smooth", "events": [{"type": "speedbump", "at_m": 150}]}"#,
            "expected one of `bump`, `trapezoid`, `pothole`, `step`, `cleat`",
        ),
        (
            r#"{"class": "smooth", "events": [{"type": "bump", "at_m": 150, "height_m": 0.05, "length_m": 0.6, "tracks": "centre"}]}"#,
            "expected one of `both`, `left`, `right`",
        ),
        (
            // A hostile type name reaches the message escaped, never raw.
            r#"{"class": "smooth", "events": [{"type": "\u001b[31mred", "at_m": 150}]}"#,
            "unknown variant `\\u{1b}[31mred`",
        ),
    ];
    for (i, (json, needle)) in cases.iter().enumerate() {
        let file = dir.join(format!("bad{i}.json"));
        std::fs::write(&file, json).unwrap();
        for cmd in [
            &["drive", "--road"][..],
            &["road", "generate", "--road"][..],
        ] {
            let mut args = cmd.to_vec();
            args.push(file.to_str().unwrap());
            let csv = dir.join("x.csv");
            if cmd[0] == "road" {
                args.extend(["--out", csv.to_str().unwrap()]);
            }
            let run = ridesim(&args);
            assert_bad_input(&run, &[needle]);
            assert!(
                !run.stderr.chars().any(|c| c.is_control() && c != '\n'),
                "{:?}",
                run.stderr
            );
            assert!(!csv.exists());
        }
    }
}
