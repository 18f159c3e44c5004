//! `ridesim envelope` end to end: the safe speeds have the threshold property (checked against
//! `ridesim drive --spectral` just below and above them), a stiffer front tire is not safe
//! faster, the plot is written, bad input fails in one line.

use crate::util::{assert_bad_input, ridesim, scratch};
use serde_json::Value;

/// The spectral lift-off probability of the most lifting wheel of one `ridesim drive`.
fn drive_max_probability(dir: &std::path::Path, scenario: u64, class: &str, speed: f64) -> f64 {
    let out = dir.join(format!("s{scenario}-{class}-{speed}.json"));
    let run = ridesim(&[
        "drive",
        "--scenario",
        &scenario.to_string(),
        "--class",
        class,
        "--speed-kmh",
        &speed.to_string(),
        "--length-m",
        "300",
        "--spectral",
        "--summary-json",
        out.to_str().unwrap(),
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    v["spectral"]["wheels"]
        .as_object()
        .unwrap()
        .values()
        .map(|w| w["lift_off_fraction"].as_f64().unwrap())
        .fold(0.0, f64::max)
}

#[test]
fn safe_speeds_bracket_the_threshold() {
    let dir = scratch("cli_envelope");
    let plot = dir.join("envelope.svg");
    let run = ridesim(&[
        "envelope",
        "--model",
        "paper",
        "--scenarios",
        "4,9",
        "--classes",
        "B,C",
        "--confirm-length-m",
        "300",
        "--seeds",
        "1",
        "--format",
        "json",
        "--plot",
        plot.to_str().unwrap(),
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let e: Value = serde_json::from_str(&run.stdout).unwrap();
    let threshold = e["options"]["threshold"].as_f64().unwrap();
    let tol = e["options"]["tolerance_kmh"].as_f64().unwrap();
    assert_eq!(threshold, 1e-3);
    let cells = e["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 4);
    let speed = |set: &str, class: &str| {
        let c = cells
            .iter()
            .find(|c| c["tire_set"] == set && c["class"] == class)
            .unwrap();
        c["speed_kmh"].as_f64().unwrap()
    };
    for c in cells {
        let v = c["speed_kmh"]
            .as_f64()
            .expect("class B and C are safe at 10 km/h");
        assert_eq!(c["capped"], false, "{c}");
        let p = c["spectral_lift_off_probability"].as_object().unwrap();
        let max = p.values().map(|x| x.as_f64().unwrap()).fold(0.0, f64::max);
        assert!(max <= threshold, "{max} at {v}");
        assert_eq!(
            max,
            p[c["limiting_wheel"].as_str().unwrap()].as_f64().unwrap()
        );
        let above = c["unsafe_speed_kmh"].as_f64().unwrap();
        assert!(above > v && above - v <= tol + 1e-9, "{v} {above}");
        let k = &c["confirmation"];
        assert_eq!(k["speed_kmh"].as_f64(), Some(v));
        assert!(k["evaluated_samples"].as_u64().unwrap() > 5_000, "{k}");
        assert!(k["lift_off_fraction"]["fl"].is_number());
        assert!(k["lift_off_events"]["rr"].is_u64());
    }
    // The threshold property holds for `ridesim drive` too, just below and above the speed.
    let v = speed("S4", "C");
    assert!(drive_max_probability(&dir, 4, "C", v) <= threshold);
    assert!(drive_max_probability(&dir, 4, "C", v + tol) > threshold);
    // A stiffer front tire (S4) is not safe faster than the softest (S9); a smoother road is.
    for class in ["B", "C"] {
        assert!(speed("S4", class) <= speed("S9", class), "class {class}");
    }
    for set in ["S4", "S9"] {
        assert!(speed(set, "B") > speed(set, "C"), "{set}");
    }
    let svg = std::fs::read_to_string(&plot).unwrap();
    assert!(svg.contains("<svg") && svg.contains("S9"), "plot written");
}

#[test]
fn table_marks_capped_and_unsafe_cells() {
    let run = ridesim(&[
        "envelope",
        "--scenarios",
        "1",
        "--classes",
        "A,E",
        "--min-speed-kmh",
        "20",
        "--max-speed-kmh",
        "120",
        "--confirm-length-m",
        "300",
        "--seeds",
        "1",
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let row = run.stdout.lines().find(|l| l.starts_with("| S1")).unwrap();
    assert!(
        row.contains(">120") && row.contains("<20"),
        "{}",
        run.stdout
    );
    assert!(run.stdout.contains("Confirmation"), "{}", run.stdout);
}

#[test]
fn bad_input_fails_in_one_line() {
    let run = ridesim(&["envelope", "--threshold", "2"]);
    assert_bad_input(&run, &["--threshold", "(0, 0.5)", "got 2"]);
    let run = ridesim(&["envelope", "--classes", "Q"]);
    assert_bad_input(&run, &["--classes", "Q"]);
    let run = ridesim(&["envelope", "--max-speed-kmh", "5"]);
    assert_bad_input(
        &run,
        &["--max-speed-kmh", "minimum speed 10 km/h", "got 5 km/h"],
    );
    let run = ridesim(&["envelope", "--seeds", "x"]);
    assert_bad_input(&run, &["--seeds"]);
    let run = ridesim(&["envelope", "--scenarios", "13"]);
    assert_bad_input(&run, &["13"]);
    let run = ridesim(&["envelope", "--plot", "e.txt"]);
    assert_bad_input(&run, &["e.txt", ".svg"]);
    let run = ridesim(&["envelope", "--confirm-length-m", "50"]);
    assert_bad_input(&run, &["nothing to evaluate"]);
}
