//! `ridesim compare` end to end: report files, per-run equality with `ridesim drive`, common
//! random numbers, serial = parallel, simulated vs spectral DLC over the default sweep, bad input.

use crate::util::{assert_bad_input, ridesim, scratch};
use serde_json::Value;

fn compare(args: &[&str], out: &std::path::Path) -> Value {
    let mut all = vec!["compare", "--out", out.to_str().unwrap()];
    all.extend_from_slice(args);
    let run = ridesim(&all);
    assert_eq!(run.code, 0, "{}", run.stderr);
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

const SMALL: [&str; 12] = [
    "--models",
    "paper",
    "--scenarios",
    "1,4,9",
    "--classes",
    "B,D",
    "--speeds-kmh",
    "60,100",
    "--seeds",
    "1,2",
    "--length-m",
    "700",
];

#[test]
fn small_sweep_is_consistent_with_drive_serial_and_crn() {
    let dir = scratch("cli_compare_small");
    let par = compare(&SMALL, &dir.join("par"));
    let mut serial_args = SMALL.to_vec();
    serial_args.push("--serial");
    let ser = compare(&serial_args, &dir.join("ser"));
    let runs = par["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 3 * 2 * 2 * 2, "every combination present");
    // Parallel and serial give identical results.
    assert_eq!(par["runs"], ser["runs"]);
    assert_eq!(par["aggregates"], ser["aggregates"]);
    // Common random numbers: one road digest per (class, seed), whatever the tire set and speed.
    for a in runs {
        for b in runs {
            if a["road"] == b["road"] && a["seed"] == b["seed"] {
                assert_eq!(a["road_digest"], b["road_digest"]);
            }
            if a["road"] == b["road"] && a["seed"] != b["seed"] {
                assert_ne!(a["road_digest"], b["road_digest"]);
            }
        }
    }
    // A run equals `ridesim drive` with the same settings, to the last bit.
    let pick = runs
        .iter()
        .find(|r| {
            r["scenario"] == 4
                && r["road"] == "class D"
                && r["speed_kmh"] == 100.0
                && r["seed"] == 2
        })
        .unwrap();
    let out = dir.join("drive.json");
    let run = ridesim(&[
        "drive",
        "--scenario",
        "4",
        "--class",
        "D",
        "--speed-kmh",
        "100",
        "--seed",
        "2",
        "--length-m",
        "700",
        "--spectral",
        "--summary-json",
        out.to_str().unwrap(),
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let d: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(pick["simulated"]["wheels"], d["wheels"]);
    assert_eq!(pick["simulated"]["body"], d["body"]);
    assert_eq!(pick["spectral"]["wheels"], d["spectral"]["wheels"]);
    // Report files exist and parse; the CSV holds runs and aggregates.
    let csv = std::fs::read_to_string(dir.join("par/summary.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    let cols = lines[0].split(',').count();
    assert!(lines.iter().all(|l| l.split(',').count() == cols));
    assert_eq!(lines.iter().filter(|l| l.starts_with("run,")).count(), 24);
    assert_eq!(lines.iter().filter(|l| l.starts_with("mean,")).count(), 12);
    let report = std::fs::read_to_string(dir.join("par/report.md")).unwrap();
    assert!(report.contains("## class D at 100 km/h") && report.contains("## Modal analysis"));
    for name in [
        "dlc_by_tire_set",
        "tradeoff",
        "liftoff_vs_speed",
        "modes_heatmap",
    ] {
        let svg = std::fs::read_to_string(dir.join(format!("par/{name}.svg"))).unwrap();
        assert!(
            svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"),
            "{name}.svg"
        );
        let png = std::fs::read(dir.join(format!("par/{name}.png"))).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{name}.png");
    }
    // An existing report is not overwritten without --force.
    let par = dir.join("par");
    let tiny = |force: bool| {
        let mut a = vec!["compare", "--out", par.to_str().unwrap()];
        a.extend_from_slice(&[
            "--scenarios",
            "1",
            "--classes",
            "A",
            "--speeds-kmh",
            "50",
            "--seeds",
            "1",
            "--length-m",
            "100",
        ]);
        if force {
            a.push("--force");
        }
        ridesim(&a)
    };
    assert_bad_input(&tiny(false), &["already holds a report", "--force"]);
    let forced = tiny(true);
    assert_eq!(forced.code, 0, "{}", forced.stderr);
}

#[test]
fn val_default_sweep_simulated_dlc_agrees_with_spectral() {
    // The README's main job on the built-in default (5 model forms × 12 tire sets × A–E ×
    // 50/80/110 km/h × 3 seeds).
    // Where no wheel lifts off (< 0.1 % of the time) the unilateral model is the linear one, so the
    // mean DLC over the three seeds must match the frequency-domain expectation. Tolerance: 3
    // standard errors of the mean of three RMS estimates, 3/(2√(B·T)·√3) with B = 5 Hz and the
    // shortest evaluated record T = 2000 m / (110 km/h) − 2 s = 63.5 s (3.9 %), + 1 % for the road
    // discretisation (docs/solver.md).
    let tol = 3.0 / (2.0 * (5.0f64 * 63.5).sqrt() * 3f64.sqrt()) + 0.01;
    let dir = scratch("cli_compare_default");
    let v = compare(&[], &dir.join("report"));
    assert_eq!(v["runs"].as_array().unwrap().len(), 5 * 12 * 5 * 3 * 3);
    let mut checked = 0;
    for a in v["aggregates"].as_array().unwrap() {
        for w in ["fl", "fr", "rl", "rr"] {
            if a["mean"][format!("lift_off_fraction_{w}")]
                .as_f64()
                .unwrap()
                > 1e-3
            {
                continue;
            }
            let sim = a["mean"][format!("dlc_{w}")].as_f64().unwrap();
            let spec = a["mean"][format!("spectral_dlc_{w}")].as_f64().unwrap();
            assert!(
                (sim / spec - 1.0).abs() < tol,
                "{} {} {} {} km/h {w}: sim {sim} spectral {spec}",
                a["model"],
                a["tire_set"],
                a["road"],
                a["speed_kmh"]
            );
            checked += 1;
        }
    }
    assert!(checked > 1000, "only {checked} aggregates without lift-off");
}

#[test]
fn bad_input_exits_2() {
    let dir = scratch("cli_compare_bad");
    let out = dir.join("r");
    let o = out.to_str().unwrap();
    assert_bad_input(
        &ridesim(&["compare", "--out", o, "--scenarios", "13"]),
        &["scenario", "13"],
    );
    assert_bad_input(&ridesim(&["compare", "--out", o, "--classes", "Q"]), &["Q"]);
    assert_bad_input(
        &ridesim(&["compare", "--out", o, "--speeds-kmh", "0"]),
        &["--speeds-kmh", "0 km/h"],
    );
    assert_bad_input(
        &ridesim(&["compare", "--out", o, "--seeds", "x"]),
        &["--seeds", "x"],
    );
    assert_bad_input(
        &ridesim(&["compare", "--out", o, "--length-m", "-1"]),
        &["--length-m", "-1"],
    );
    assert_bad_input(
        &ridesim(&["compare", "--out", "/nonexistent-dir/r"]),
        &["/nonexistent-dir"],
    );
    assert!(!out.exists(), "no half-written report");
}

#[test]
fn mcap_per_run_is_valid() {
    let dir = scratch("cli_compare_mcap");
    let out = dir.join("r");
    compare(
        &[
            "--scenarios",
            "1,4",
            "--classes",
            "C",
            "--speeds-kmh",
            "60",
            "--seeds",
            "1",
            "--length-m",
            "150",
            "--models",
            "paper,realistic",
            "--mcap",
        ],
        &out,
    );
    let files: Vec<_> = std::fs::read_dir(out.join("mcap"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(files.len(), 4, "{files:?}");
    assert!(
        out.join("mcap/realistic_S4_class-C_60kmh_seed1.mcap")
            .is_file(),
        "{files:?}"
    );
    for f in files {
        let run = ridesim(&["inspect", f.to_str().unwrap()]);
        assert_eq!(run.code, 0, "{}: {}", f.display(), run.stderr);
        assert!(run.stdout.contains("/wheel/rr"));
    }
}

#[test]
fn interrupted_sweep_leaves_no_report() {
    // Ctrl-C (SIGINT) during a sweep: exit 130, no report at the target, no temporary folder left.
    let dir = scratch("cli_compare_interrupt");
    let out = dir.join("r");
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_ridesim"))
        .args([
            "compare",
            "--out",
            out.to_str().unwrap(),
            "--length-m",
            "20000",
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the sweep has created its temporary folder.
    let started = std::time::Instant::now();
    while std::fs::read_dir(&dir).unwrap().count() == 0 {
        assert!(started.elapsed().as_secs() < 60, "sweep did not start");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    std::thread::sleep(std::time::Duration::from_millis(300));
    let status = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let done = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&done.stderr);
    assert_eq!(done.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("no report written"), "{stderr}");
    assert!(!out.exists(), "no report at the target");
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        0,
        "temporary folder removed"
    );
}
