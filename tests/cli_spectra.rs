//! `ridesim drive --psd` and `ridesim modes --frf` end to end (issue 14): the tables' columns
//! and units, Parseval on the written PSD, the transfer function's quasi-static limit, and the
//! output rules (an existing file kept without --force, `-` for stdout, one-line errors).

use crate::util::{assert_bad_input, ridesim, scratch};

fn read(path: &std::path::Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let header = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|rec| {
            rec.unwrap()
                .iter()
                .map(|v| v.parse::<f64>().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    (header, rows)
}

#[test]
fn drive_psd_writes_the_simulated_and_spectral_spectra() {
    let dir = scratch("spectra_psd");
    let (psd, json) = (dir.join("p.csv"), dir.join("s.json"));
    let args = [
        "drive",
        "--class",
        "C",
        "--speed-kmh",
        "80",
        "--length-m",
        "2500",
        "--model",
        "realistic",
        "--contact",
        "linear",
        "--psd",
        psd.to_str().unwrap(),
        "--summary-json",
        json.to_str().unwrap(),
        "-q",
    ];
    let run = ridesim(&args);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let (header, rows) = read(&psd);
    assert_eq!(header[0], "f_hz");
    assert_eq!(header.len(), 1 + 8 * 2);
    for w in ["fl", "fr", "rl", "rr"] {
        assert!(header.contains(&format!("tire_load_{w}_n2_per_hz")));
        assert!(header.contains(&format!("spectral_tire_load_{w}_n2_per_hz")));
    }
    // Parseval: the written density sums to the summary's load variance.
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let df = rows[1][0] - rows[0][0];
    let c = header
        .iter()
        .position(|h| h == "tire_load_fl_n2_per_hz")
        .unwrap();
    let var: f64 = rows.iter().map(|r| r[c] * df).sum();
    let rms = s["wheels"]["fl"]["dynamic_load_rms_n"].as_f64().unwrap();
    assert!(
        (var.sqrt() / rms - 1.0).abs() < 0.02,
        "{} vs {rms}",
        var.sqrt()
    );
    // An existing file is kept without --force; `-` prints the table instead.
    std::fs::write(&psd, "mine").unwrap();
    let run = ridesim(&args);
    assert_eq!(run.code, 2, "{}", run.stderr);
    assert_eq!(std::fs::read_to_string(&psd).unwrap(), "mine");
    let run = ridesim(&["drive", "--class", "C", "--length-m", "300", "--psd", "-"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(
        run.stdout.starts_with("f_hz,tire_load_fl_n2_per_hz,"),
        "{}",
        run.stdout
    );
    let run = ridesim(&[
        "drive",
        "--length-m",
        "300",
        "--psd",
        "x.csv",
        "--psd-segment-s",
        "0",
    ]);
    assert_bad_input(&run, &["psd_segment_s", "0 s"]);
}

#[test]
fn modes_frf_writes_transfer_functions_with_their_limits() {
    let dir = scratch("spectra_frf");
    let frf = dir.join("f.csv");
    let run = ridesim(&[
        "modes",
        "--scenario",
        "1,4",
        "--frf",
        frf.to_str().unwrap(),
        "--frf-min-hz",
        "0.01",
        "--frf-points",
        "50",
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let (header, rows) = read(&frf);
    assert_eq!(&header[..2], ["scenario", "f_hz"]);
    assert_eq!(header.len(), 2 + 7 * 4 * 2);
    assert_eq!(rows.len(), 2 * 50);
    // At 0.01 Hz the car follows the road: the heave acceleration per metre of road under one
    // wheel is about ω²·(its share of the heave), far below 1 (m/s²)/m.
    let c = header
        .iter()
        .position(|h| h == "heave_acc_m_s2_per_road_fl")
        .unwrap();
    let w = 2.0 * std::f64::consts::PI * 0.01;
    assert!(rows[0][c] > 0.0 && rows[0][c] < w * w, "{}", rows[0][c]);
    let run = ridesim(&[
        "modes",
        "--frf",
        "-",
        "--frf-min-hz",
        "5",
        "--frf-max-hz",
        "1",
    ]);
    assert_bad_input(&run, &["frf_min_hz", "5 Hz"]);
}
