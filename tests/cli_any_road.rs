//! Drives over any road (issue 9): every shipped road file at every speed of the sweep, CSV and
//! OpenCRG profiles written by `road generate`, `--length-m` with a road file, the time-series
//! CSV, and CSV quoting of names that need it.

use crate::util::{assert_bad_input, ridesim, scratch};
use serde_json::Value;

const SPEEDS_KMH: [&str; 7] = ["30", "50", "72", "80", "90", "110", "130"];
const WHEELS: [&str; 4] = ["fl", "fr", "rl", "rr"];

fn summary(path: &std::path::Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn road_files() -> Vec<std::path::PathBuf> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("roads");
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    v.sort();
    assert_eq!(
        v.len(),
        10,
        "roads/ ships classes A-E and five event roads (bump, cleat, pothole, speed-hump, step)"
    );
    v
}

/// The ISO 8608 class files (random roads without events).
fn class_files() -> Vec<std::path::PathBuf> {
    let v: Vec<_> = road_files()
        .into_iter()
        .filter(|p| {
            p.file_name()
                .unwrap()
                .to_str()
                .unwrap()
                .starts_with("iso8608-")
        })
        .collect();
    assert_eq!(v.len(), 5, "roads/ ships classes A-E");
    v
}

#[test]
fn every_road_file_drives_at_every_speed_over_its_whole_length() {
    // Regression: the step count was rounded to nearest and then overran the road file by a
    // fraction of a step at about half of these speeds ("2000.001 m needed").
    let dir = scratch("any_road_files");
    let out = dir.join("s.json");
    for road in road_files() {
        for v in SPEEDS_KMH {
            let run = ridesim(&[
                "drive",
                "--road",
                road.to_str().unwrap(),
                "--speed-kmh",
                v,
                "--summary-json",
                out.to_str().unwrap(),
            ]);
            assert_eq!(
                run.code,
                0,
                "{} at {v} km/h: {}",
                road.display(),
                run.stderr
            );
            let s = summary(&out);
            let length = s["length_m"].as_f64().unwrap();
            // The whole road (2000 m for a class file, 300 m for an event road) less the
            // wheelbase (2.56 m) and two samples, to one step.
            let road_m = s["road"]["length_m"].as_f64().unwrap();
            let step_m = v.parse::<f64>().unwrap() / 3.6 * 1e-3;
            assert!(
                length <= road_m - 2.5 && length > road_m - 2.8 - step_m,
                "{} at {v} km/h drove {length} m of {road_m} m",
                road.display()
            );
            assert_eq!(s["completed"], true);
            // A road with events reports each one; a class file has none and is unchanged.
            let events = s["road"]["events"].as_array().map_or(0, Vec::len);
            assert_eq!(
                s["events"].as_array().map_or(0, Vec::len),
                events,
                "{}",
                road.display()
            );
        }
    }
}

#[test]
fn compare_drives_a_road_file_at_every_speed() {
    let dir = scratch("any_road_compare");
    let out = dir.join("r");
    let road = &class_files()[2];
    let run = ridesim(&[
        "compare",
        "--models",
        "paper",
        "--scenarios",
        "1",
        "--road",
        road.to_str().unwrap(),
        "--speeds-kmh",
        &SPEEDS_KMH.join(","),
        "--seeds",
        "5",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let s = summary(&out.join("summary.json"));
    assert_eq!(s["runs"].as_array().unwrap().len(), SPEEDS_KMH.len());
}

#[test]
fn length_m_with_a_road_file_sets_the_drive_only() {
    let dir = scratch("any_road_length");
    let out = dir.join("s.json");
    let road = class_files()[2].clone();
    let r = road.to_str().unwrap();
    let run = ridesim(&[
        "drive",
        "--road",
        r,
        "--length-m",
        "800",
        "--summary-json",
        out.to_str().unwrap(),
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let s = summary(&out);
    assert!((s["length_m"].as_f64().unwrap() - 800.0).abs() < 0.05);
    // The road is the file's 2000 m realisation: the first 800 m of the full drive.
    assert_eq!(s["road"]["length_m"], 2000.0);
    let run = ridesim(&["drive", "--road", r, "--length-m", "5000"]);
    assert_bad_input(&run, &["2000 m", "5000 m", "needed"]);
}

#[test]
fn csv_and_opencrg_profiles_from_road_generate_drive_alike() {
    let dir = scratch("any_road_profiles");
    let mut dlc = Vec::new();
    for (name, extra) in [
        ("c.csv", &[][..]),
        ("c.crg", &[][..]),
        ("cb.crg", &["--format", "crg-binary"][..]),
    ] {
        let file = dir.join(name);
        let mut args = vec![
            "road",
            "generate",
            "--class",
            "C",
            "--length-m",
            "1500",
            "--out",
        ];
        args.push(file.to_str().unwrap());
        args.extend_from_slice(extra);
        let run = ridesim(&args);
        assert_eq!(run.code, 0, "{}", run.stderr);
        let out = dir.join(format!("{name}.json"));
        let run = ridesim(&[
            "drive",
            "--road",
            file.to_str().unwrap(),
            "--speed-kmh",
            "80",
            "--spectral",
            "--summary-json",
            out.to_str().unwrap(),
        ]);
        assert_eq!(run.code, 0, "{name}: {}", run.stderr);
        let s = summary(&out);
        assert_eq!(s["seed"], Value::Null, "a profile has no seed");
        assert!(s["road"]["file"].as_str().unwrap().ends_with(name));
        let sim = s["wheels"]["fl"]["dlc"].as_f64().unwrap();
        let spec = s["spectral"]["wheels"]["fl"]["dlc"].as_f64().unwrap();
        // The spectral expectation uses the PSD fitted to the profile: a 1.5 km record of a
        // Gaussian road scatters by a few percent around it.
        assert!(
            (sim / spec - 1.0).abs() < 0.1,
            "{name}: sim {sim} vs fitted spectral {spec}"
        );
        dlc.push(sim);
    }
    // The same realisation in three formats (OpenCRG text rounds to 0.1 µm, binary to f32).
    assert!((dlc[1] / dlc[0] - 1.0).abs() < 1e-4, "{dlc:?}");
    assert!((dlc[2] / dlc[0] - 1.0).abs() < 1e-3, "{dlc:?}");
    // Generator flags do not apply to a profile.
    let csv = dir.join("c.csv");
    let run = ridesim(&["drive", "--road", csv.to_str().unwrap(), "--seed", "3"]);
    assert_bad_input(&run, &["profile", "do not apply"]);
}

fn read_csv(path: &std::path::Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|x| x.parse::<f64>().unwrap())
                .collect::<Vec<f64>>()
        })
        .collect();
    (header, rows)
}

#[test]
fn timeseries_csv_has_the_documented_columns_and_matches_the_summary() {
    let dir = scratch("any_road_timeseries");
    let ts = dir.join("t.csv");
    let out = dir.join("s.json");
    let run = ridesim(&[
        "drive",
        "--class",
        "C",
        "--speed-kmh",
        "72",
        "--length-m",
        "400",
        "--timeseries",
        ts.to_str().unwrap(),
        "--summary-json",
        out.to_str().unwrap(),
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let s = summary(&out);
    let (header, rows) = read_csv(&ts);
    let mut expected: Vec<String> = [
        "t_s",
        "distance_m",
        "heave_m",
        "roll_rad",
        "pitch_rad",
        "heave_rate_m_s",
        "roll_rate_rad_s",
        "pitch_rate_rad_s",
        "heave_acc_m_s2",
        "roll_acc_rad_s2",
        "pitch_acc_rad_s2",
        "heave_acc_wk_m_s2",
    ]
    .map(String::from)
    .to_vec();
    for w in WHEELS {
        for q in [
            "road_m",
            "hop_m",
            "suspension_travel_m",
            "tire_deflection_m",
            "tire_load_n",
            "in_contact",
            "load_jump_n",
            "load_jump_at",
        ] {
            expected.push(format!("{q}_{w}"));
        }
    }
    assert_eq!(header, expected);
    // One row per step, step 0 included.
    let steps = s["steps_done"].as_u64().unwrap() as usize;
    assert_eq!(rows.len(), steps + 1);
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let settle = s["settling_s"].as_f64().unwrap();
    let dt = s["dt_s"].as_f64().unwrap();
    let evaluated: Vec<&Vec<f64>> = rows.iter().filter(|r| r[0] >= settle - 0.5 * dt).collect();
    for w in WHEELS {
        // The tire load's RMS about the static load is the summary's dynamic load RMS.
        let stat = s["wheels"][w]["static_load_n"].as_f64().unwrap();
        // The rows are the samples; where the load jumped at a road node inside a step (point
        // contact with the paper's tire damping), the step's integral of F² is that of the
        // load taken linear on each side of the jump: (a² + ab + b²)/3 per unit length, which
        // replaces the trapezoid (F₀² + F₁²)/2 the samples stand for.
        let c = col(&format!("tire_load_n_{w}"));
        let (cj, ct) = (
            col(&format!("load_jump_n_{w}")),
            col(&format!("load_jump_at_{w}")),
        );
        let seg = |a: f64, b: f64, len: f64| len * (a * a + a * b + b * b) / 3.0;
        let mut sum2 = 0.0;
        let mut jumps = 0;
        let first = rows.len() - evaluated.len();
        for k in first..rows.len() {
            let f1 = rows[k][c] - stat;
            sum2 += f1 * f1;
            let (j, th) = (rows[k][cj], rows[k][ct]);
            if j != 0.0 && k > first {
                let f0 = rows[k - 1][c] - stat;
                let before = f0 + th * (f1 - j - f0);
                let exact = seg(f0, before, th) + seg(before + j, f1, 1.0 - th);
                sum2 += exact - 0.5 * (f0 * f0 + f1 * f1);
                jumps += 1;
            }
        }
        assert!(
            jumps > 100,
            "{w}: only {jumps} road-node jumps in the time series"
        );
        let rms = (sum2 / evaluated.len() as f64).sqrt();
        let want = s["wheels"][w]["dynamic_load_rms_n"].as_f64().unwrap();
        // Agrees to about 1e-4 (the two take the smooth part of a jump step slightly
        // differently); without the jump correction the samples miss it by 0.4–1.2 %.
        assert!((rms / want - 1.0).abs() < 1e-3, "{w}: {rms} vs {want}");
        // Wheel hop = road − tire deflection, sample by sample.
        let (road, hop, defl) = (
            col(&format!("road_m_{w}")),
            col(&format!("hop_m_{w}")),
            col(&format!("tire_deflection_m_{w}")),
        );
        for r in rows.iter().step_by(997) {
            assert!((r[road] - r[defl] - r[hop]).abs() < 1e-12, "{w}: {r:?}");
        }
    }
    let c = col("heave_acc_wk_m_s2");
    let wk = (evaluated.iter().map(|r| r[c] * r[c]).sum::<f64>() / evaluated.len() as f64).sqrt();
    let want = s["body"]["heave_acc_wk_rms_m_s2"].as_f64().unwrap();
    assert!((wk / want - 1.0).abs() < 0.01, "Wk RMS {wk} vs {want}");
    // Decimated rows, and an existing file is not replaced without --force.
    let run = ridesim(&[
        "drive",
        "--class",
        "C",
        "--length-m",
        "400",
        "--timeseries",
        ts.to_str().unwrap(),
        "--record-rate-hz",
        "100",
        "--force",
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let (_, rows) = read_csv(&ts);
    assert_eq!(rows.len(), 2001, "20 s at 100 Hz, t = 0 included");
    let run = ridesim(&[
        "drive",
        "--class",
        "C",
        "--length-m",
        "400",
        "--timeseries",
        ts.to_str().unwrap(),
    ]);
    assert_bad_input(&run, &["already exists", "--force"]);
    let run = ridesim(&["drive", "--class", "C", "--record-rate-hz", "100"]);
    assert_bad_input(&run, &["--record-rate-hz", "--timeseries"]);
}

#[test]
fn names_with_commas_and_quotes_keep_the_csv_columns() {
    let dir = scratch("any_road_quoting");
    let tire = dir.join("proto.json");
    let run = ridesim(&["preset", "tires"]);
    let tires: Value = serde_json::from_str(&run.stdout).unwrap();
    let mut t = tires[0].clone();
    t["name"] = Value::String("soft, \"prototype\"".into());
    std::fs::write(&tire, serde_json::to_string(&t).unwrap()).unwrap();
    let out = dir.join("r");
    let set = format!("{},{}", tire.display(), tire.display());
    let run = ridesim(&[
        "compare",
        "--tires",
        &set,
        "--classes",
        "C",
        "--speeds-kmh",
        "50",
        "--seeds",
        "1",
        "--length-m",
        "200",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let text = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    let header = text.lines().next().unwrap();
    let run_line = text.lines().nth(1).unwrap();
    // RFC 4180: the name is quoted, its quotes doubled; a quote-aware split keeps the count.
    assert!(
        run_line.contains("\"soft, \"\"prototype\"\"\""),
        "{run_line}"
    );
    let fields = |l: &str| {
        let (mut n, mut quoted) = (1, false);
        for c in l.chars() {
            match c {
                '"' => quoted = !quoted,
                ',' if !quoted => n += 1,
                _ => {}
            }
        }
        n
    };
    assert_eq!(fields(run_line), fields(header));
}
