//! Nonlinear suspension end to end (issue 11): `ridesim drive --vehicle sedan-nonlinear` over
//! the shipped pothole and a class D road. The checks are independent of the solver: the peak
//! bump-stop force is the preset's own curve at the peak compression beyond the clearance (the
//! force is monotonic in compression, so both peaks fall on the same step), the contact time is
//! the contact fraction times the evaluated time, the recorded MCAP forces carry the same peak,
//! and the spectral solution is labelled as the linear reference.

use crate::util::{ridesim, scratch};
use serde_json::Value;
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The preset's stop curve (piecewise linear, extrapolated) at `x`.
fn curve_at(points: &[Value], x: f64) -> f64 {
    let p: Vec<(f64, f64)> = points
        .iter()
        .map(|q| (q[0].as_f64().unwrap(), q[1].as_f64().unwrap()))
        .collect();
    let k = p
        .windows(2)
        .position(|w| x <= w[1].0)
        .unwrap_or(p.len() - 2);
    let ((x0, y0), (x1, y1)) = (p[k], p[k + 1]);
    y0 + (y1 - y0) * (x - x0) / (x1 - x0)
}

fn preset() -> Value {
    let text = std::fs::read_to_string(root().join("crates/model/presets/sedan-nonlinear.json"))
        .expect("preset");
    serde_json::from_str(&text).unwrap()
}

#[test]
fn a_pothole_drive_with_the_nonlinear_preset_reports_and_records_the_bump_stops() {
    let dir = scratch("suspension_pothole");
    let (json, mcap) = (dir.join("s.json"), dir.join("d.mcap"));
    let road = root().join("roads/pothole.json");
    let run = ridesim(&[
        "drive",
        "--vehicle",
        "sedan-nonlinear",
        "--road",
        road.to_str().unwrap(),
        "--speed-kmh",
        "50",
        "--spectral",
        "--summary-json",
        json.to_str().unwrap(),
        "--mcap",
        mcap.to_str().unwrap(),
        // Every step: the recorded peak below must be the drive's own (the default 200 Hz
        // subsample can miss a pothole's 1 kHz peak).
        "--record-rate-hz",
        "full",
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    // The printout: the event block with the stop columns, the elements' table, the labels.
    for needle in [
        "event 0: pothole 50 mm deep",
        "bump s  bump max N",
        "suspension elements",
        "Newmark iteration:",
        "the linear reference",
    ] {
        assert!(run.stdout.contains(needle), "{needle}: {}", run.stdout);
    }
    let s: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let vehicle = preset();
    let event = &s["events"][0]["wheels"];
    for (w, axle, hit) in [
        ("fl", "front", true),
        ("fr", "front", false),
        ("rl", "rear", true),
    ] {
        let e = &event[w];
        let stop = &vehicle[format!("{axle}_bump_stop")];
        let clearance = stop["clearance_m"].as_f64().unwrap();
        let compression = e["peak_compression_m"].as_f64().unwrap();
        let peak = e["bump_stop_peak_force_n"].as_f64().unwrap();
        let contact = e["bump_stop_contact_s"].as_f64().unwrap();
        if hit {
            // The pothole's far edge drives the left wheels into their bump stops.
            assert!(compression > clearance, "{w}: {compression} m");
            let want = curve_at(stop["curve"].as_array().unwrap(), compression - clearance);
            assert!((peak / want - 1.0).abs() < 1e-9, "{w}: {peak} vs {want} N");
            assert!(contact > 0.0 && contact < 0.2, "{w}: {contact} s");
        } else {
            // The right track has no pothole.
            assert!(compression < clearance, "{w}: {compression} m");
            assert_eq!((peak, contact), (0.0, 0.0), "{w}");
        }
    }
    assert!(
        s["spectral_reference"]
            .as_str()
            .unwrap()
            .starts_with("linear")
    );
    assert!(s["nonlinear_departure"]["dlc_relative"]["fl"].is_f64());
    assert_eq!(s["newmark_iterations"]["unconverged_steps"], 0);
    // The recording carries the forces: its largest FL bump-stop force is the drive's peak.
    let bytes = std::fs::read(&mcap).unwrap();
    let mut peak_fl: f64 = 0.0;
    let mut messages = 0;
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        if m.channel.topic == "/wheel/fl" {
            let schema = m.channel.schema.as_ref().unwrap();
            assert_eq!(schema.name, ridesim_record::CDR_WHEEL_ELEMENTS_SCHEMA);
            let v = ridesim_record::decode_message(&schema.name, "cdr", &m.data).unwrap();
            peak_fl = peak_fl.max(v["bump_stop_force_n"].as_f64().expect("recorded"));
            assert!(v["damper_force_n"].is_f64() && v["rebound_stop_force_n"].is_f64());
            messages += 1;
        }
    }
    assert!(messages > 1000);
    let whole = s["wheels"]["fl"]["suspension_elements"]["bump_stop_peak_force_n"]
        .as_f64()
        .unwrap();
    assert!(
        (peak_fl - whole).abs() < 1e-9 * whole,
        "{peak_fl} vs {whole}"
    );
    let inspect = ridesim(&["inspect", mcap.to_str().unwrap()]);
    assert_eq!(inspect.code, 0, "{}", inspect.stdout);
}

#[test]
fn a_class_d_drive_with_bump_stops_reports_their_contact_time() {
    let dir = scratch("suspension_class_d");
    let json = dir.join("s.json");
    let run = ridesim(&[
        "drive",
        "--vehicle",
        "sedan-nonlinear",
        "--class",
        "D",
        "--speed-kmh",
        "80",
        "--length-m",
        "1000",
        "--summary-json",
        json.to_str().unwrap(),
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let s: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let evaluated = s["evaluated_duration_s"].as_f64().unwrap();
    let vehicle = preset();
    for w in ["fl", "fr", "rl", "rr"] {
        let e = &s["wheels"][w]["suspension_elements"];
        let contact = e["bump_stop_contact_s"].as_f64().unwrap();
        let fraction = e["bump_stop_contact_fraction"].as_f64().unwrap();
        assert!(
            contact > 0.0,
            "{w}: class D at 80 km/h reaches the bump stops"
        );
        assert!(
            (contact - fraction * evaluated).abs() < 2e-3,
            "{w}: {contact} s vs {fraction} × {evaluated} s"
        );
        let axle = if w.starts_with('f') { "front" } else { "rear" };
        let stop = &vehicle[format!("{axle}_bump_stop")];
        let clearance = stop["clearance_m"].as_f64().unwrap();
        let compression = e["peak_compression_m"].as_f64().unwrap();
        let want = curve_at(stop["curve"].as_array().unwrap(), compression - clearance);
        let peak = e["bump_stop_peak_force_n"].as_f64().unwrap();
        assert!((peak / want - 1.0).abs() < 1e-9, "{w}: {peak} vs {want} N");
    }
    // The paper's linear car on the same road has no such section.
    let linear = dir.join("linear.json");
    let run = ridesim(&[
        "drive",
        "--class",
        "D",
        "--speed-kmh",
        "80",
        "--length-m",
        "300",
        "--summary-json",
        linear.to_str().unwrap(),
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let s: Value = serde_json::from_str(&std::fs::read_to_string(&linear).unwrap()).unwrap();
    assert!(s["wheels"]["fl"].get("suspension_elements").is_none());
    assert!(!run.stdout.contains("suspension elements"));
}

#[test]
fn compare_over_an_event_road_reports_the_event_per_tire_set() {
    let dir = scratch("suspension_compare_events");
    let out = dir.join("rep");
    let road = root().join("roads/pothole.json");
    let run = ridesim(&[
        "compare",
        "--road",
        road.to_str().unwrap(),
        "--vehicle",
        "sedan-nonlinear",
        "--models",
        "realistic",
        "--scenarios",
        "1,4",
        "--speeds-kmh",
        "50",
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    let section = md
        .split("## Road events")
        .nth(1)
        .expect("a road-event section");
    assert!(section.contains("pothole 50 mm deep"), "{section}");
    for set in ["| S1 |", "| S4 |"] {
        assert!(section.contains(set), "{set}: {section}");
    }
    assert!(md.contains("**linear reference**"));
    // The runs carry their event metrics: S4's stiffer (run-flat 0.25 MPa) front tire passes
    // more of the pothole's edge into the suspension than S1's.
    let s: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let runs = s["runs"].as_array().expect("runs");
    let compression = |set: &str| {
        let r = runs.iter().find(|r| r["tire_set"] == set).unwrap();
        r["events"][0]["wheels"]["fl"]["peak_compression_m"]
            .as_f64()
            .unwrap()
    };
    assert!(compression("S4") > compression("S1"));
}
