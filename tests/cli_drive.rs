//! `ridesim drive` end to end: the summary JSON contract, time-domain vs frequency-domain
//! agreement on long drives, the Gaussian lift-off estimate, unilateral contact convergence, and
//! bad input.

use crate::util::{assert_bad_input, ridesim, scratch};
use serde_json::Value;

fn drive(args: &[&str], name: &str) -> Value {
    let dir = scratch(&format!("cli_drive_{name}"));
    let out = dir.join("summary.json");
    let mut all = vec!["drive"];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--summary-json", out.to_str().unwrap()]);
    let run = ridesim(&all);
    assert_eq!(run.code, 0, "{}", run.stderr);
    serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap()
}

const WHEELS: [&str; 4] = ["fl", "fr", "rl", "rr"];

#[test]
fn summary_json_follows_the_contract() {
    let v = drive(
        &[
            "--class",
            "C",
            "--speed-kmh",
            "72",
            "--length-m",
            "600",
            "--spectral",
        ],
        "contract",
    );
    for w in WHEELS {
        for k in [
            "static_load_n",
            "dynamic_load_rms_n",
            "dlc",
            "min_load_n",
            "lift_off_fraction",
            "suspension_travel_rms_m",
        ] {
            assert!(v["wheels"][w][k].is_f64(), "wheels.{w}.{k}");
            assert!(
                v["spectral"]["wheels"][w][k].is_f64() || k == "min_load_n",
                "spectral.wheels.{w}.{k}"
            );
        }
        assert!(
            v["wheels"][w]["min_load_n"].as_f64().unwrap() >= 0.0,
            "unilateral loads are never negative"
        );
    }
    for k in [
        "heave_acc_rms_m_s2",
        "heave_acc_wk_rms_m_s2",
        "vdv_m_s1_75",
        "roll_acc_rms_rad_s2",
        "pitch_acc_rms_rad_s2",
    ] {
        assert!(v["body"][k].as_f64().unwrap() > 0.0, "body.{k}");
        assert!(
            v["spectral"]["body"][k].as_f64().unwrap() > 0.0,
            "spectral.body.{k}"
        );
    }
    assert_eq!(v["scenario"], 1);
    assert_eq!(v["integrator"], "newmark");
    assert_eq!(v["contact"], "unilateral");
    assert_eq!(v["dt_s"], 0.001);
    assert_eq!(v["seed"], 1);
    assert!((v["speed_kmh"].as_f64().unwrap() - 72.0).abs() < 1e-9);
    assert!(v["road"]["class"].is_string());
    assert_eq!(v["completed"], true);
}

/// Relative standard error of an RMS estimate from a record of `t_s` seconds of a Gaussian
/// process with effective bandwidth `b_hz`: ≈ 1 / (2 sqrt(B T)).
fn rms_se(b_hz: f64, t_s: f64) -> f64 {
    1.0 / (2.0 * (b_hz * t_s).sqrt())
}

#[test]
fn val_time_domain_matches_frequency_domain_on_long_drives() {
    // Linear contact (the model the spectral solution describes), classes A, C, E, 50–110 km/h,
    // three coherence models; the mean ratio simulated/spectral over three 10 km realisations.
    // Tolerance = 3 standard errors of that mean + 1 % (the residual bias of the road
    // discretisation at dx = 0.05 m, docs/solver.md). Standard error of one RMS estimate over T
    // seconds of a Gaussian signal with effective bandwidth B: 1/(2√(BT)); B = 5 Hz for tire
    // loads (wheel-hop band), 1 Hz for the body quantities (bounce/pitch band, conservative);
    // for the VDV (a fourth-power mean) 0.82/√(BT).
    const SEEDS: [&str; 3] = ["1", "2", "3"];
    for (class, kmh, coherence) in [
        ("A", "50", "isotropic"),
        ("C", "72", "isotropic"),
        ("E", "110", "independent"),
        ("C", "110", "full"),
    ] {
        let runs: Vec<Value> = SEEDS
            .iter()
            .map(|seed| {
                drive(
                    &[
                        "--class",
                        class,
                        "--speed-kmh",
                        kmh,
                        "--length-m",
                        "10000",
                        "--contact",
                        "linear",
                        "--coherence",
                        coherence,
                        "--seed",
                        seed,
                        "--spectral",
                    ],
                    &format!("spectral_{class}_{kmh}_{seed}"),
                )
            })
            .collect();
        let t = runs[0]["evaluated_duration_s"].as_f64().unwrap();
        let n = SEEDS.len() as f64;
        let tol = |se: f64| 3.0 * se / n.sqrt() + 0.01;
        let load_tol = tol(rms_se(5.0, t));
        let body_tol = tol(rms_se(1.0, t));
        let vdv_tol = tol(0.82 / (1.0 * t).sqrt());
        let check = |path: &[&str], tol: f64| {
            let get = |v: &Value| path.iter().fold(v, |a, p| &a[*p]).as_f64().unwrap();
            let ratio = runs
                .iter()
                .map(|v| get(v) / get(&v["spectral"]))
                .sum::<f64>()
                / n;
            assert!(
                (ratio - 1.0).abs() < tol,
                "class {class} {kmh} km/h {coherence}: {path:?} mean simulated/spectral {ratio:.4} (tol {tol:.4})"
            );
        };
        for w in WHEELS {
            check(&["wheels", w, "dlc"], load_tol);
            check(&["wheels", w, "suspension_travel_rms_m"], body_tol);
        }
        check(&["body", "heave_acc_rms_m_s2"], body_tol);
        check(&["body", "heave_acc_wk_rms_m_s2"], body_tol);
        check(&["body", "vdv_m_s1_75"], vdv_tol);
        check(&["body", "pitch_acc_rms_rad_s2"], body_tol);
        if coherence != "full" {
            check(&["body", "roll_acc_rms_rad_s2"], body_tol);
        }
    }
}

fn normal_cdf(x: f64) -> f64 {
    // Abramowitz & Stegun 26.2.17 (|error| < 7.5e-8), independent of the solver's erfc.
    let t = 1.0 / (1.0 + 0.231_641_9 * x.abs());
    let poly = t
        * (0.319_381_530
            + t * (-0.356_563_782
                + t * (1.781_477_937 + t * (-1.821_255_978 + t * 1.330_274_429))));
    let tail = (-x * x / 2.0).exp() / (2.0 * std::f64::consts::PI).sqrt() * poly;
    if x >= 0.0 { 1.0 - tail } else { tail }
}

#[test]
fn val_linear_lift_off_matches_gaussian_estimate() {
    let v = drive(
        &[
            "--class",
            "D",
            "--speed-kmh",
            "80",
            "--length-m",
            "10000",
            "--contact",
            "linear",
        ],
        "liftoff",
    );
    for w in WHEELS {
        let dlc = v["wheels"][w]["dlc"].as_f64().unwrap();
        let got = v["wheels"][w]["lift_off_fraction"].as_f64().unwrap();
        let want = normal_cdf(-1.0 / dlc);
        assert!(want > 0.03, "test needs a rough road: Φ(−1/DLC) = {want}");
        assert!(
            (got - want).abs() < 0.15 * want,
            "{w}: lift-off {got} vs Φ(−1/DLC) = {want} (DLC {dlc})"
        );
    }
}

#[test]
fn val_unilateral_results_converge_as_dt_halves() {
    let dlc = |dt: &str| {
        let v = drive(
            &[
                "--class",
                "D",
                "--speed-kmh",
                "80",
                "--length-m",
                "1500",
                "--dt-s",
                dt,
            ],
            &format!("conv_{dt}"),
        );
        assert!(v["wheels"]["fl"]["lift_off_fraction"].as_f64().unwrap() > 0.01);
        for w in WHEELS {
            assert!(v["wheels"][w]["min_load_n"].as_f64().unwrap() >= 0.0);
        }
        v["wheels"]["fl"]["dlc"].as_f64().unwrap()
    };
    let (a, b, c) = (dlc("0.002"), dlc("0.001"), dlc("0.0005"));
    assert!(
        (b - c).abs() < (a - c).abs(),
        "DLC at dt 2/1/0.5 ms: {a} {b} {c}"
    );
    assert!((b - c).abs() < 0.02 * c, "DLC at dt 1 vs 0.5 ms: {b} {c}");
}

#[test]
fn rk4_and_newmark_agree() {
    let a = drive(
        &["--class", "B", "--speed-kmh", "90", "--length-m", "2000"],
        "nm",
    );
    let b = drive(
        &[
            "--class",
            "B",
            "--speed-kmh",
            "90",
            "--length-m",
            "2000",
            "--integrator",
            "rk4",
        ],
        "rk4",
    );
    for w in WHEELS {
        let (x, y) = (
            a["wheels"][w]["dlc"].as_f64().unwrap(),
            b["wheels"][w]["dlc"].as_f64().unwrap(),
        );
        assert!((x / y - 1.0).abs() < 0.01, "{w}: newmark {x} rk4 {y}");
    }
}

#[test]
fn bad_input_exits_2() {
    assert_bad_input(
        &ridesim(&["drive", "--speed-kmh", "0"]),
        &["--speed-kmh", "0", "km/h"],
    );
    assert_bad_input(
        &ridesim(&["drive", "--speed-kmh", "-10"]),
        &["--speed-kmh", "-10"],
    );
    assert_bad_input(&ridesim(&["drive", "--dt-s", "0"]), &["--dt-s", "0", "s"]);
    assert_bad_input(
        &ridesim(&["drive", "--length-m", "-5"]),
        &["--length-m", "-5", "m"],
    );
    assert_bad_input(
        &ridesim(&[
            "drive",
            "--integrator",
            "rk4",
            "--dt-s",
            "0.05",
            "--speed-kmh",
            "3.6",
            "--length-m",
            "100",
        ]),
        &["dt_s = 0.05 s", "rk4", "dt_s <="],
    );
    assert_bad_input(&ridesim(&["drive", "--class", "Z"]), &["Z"]);
    assert_bad_input(
        &ridesim(&["drive", "--dt-s", "0.5"]),
        &["--dt-s = 0.5 s", "dx_m = 0.05 m", "--dt-s <="],
    );
    assert_bad_input(
        &ridesim(&["drive", "--dt-s", "1e-300"]),
        &["--dt-s must be >="],
    );
    assert_bad_input(
        &ridesim(&["drive", "--length-m", "0.01"]),
        &["nothing to evaluate"],
    );
    assert_bad_input(
        &ridesim(&["drive", "--settle-s", "1e9"]),
        &["nothing to evaluate"],
    );
    assert_bad_input(
        &ridesim(&["drive", "--speed-kmh", "1e308"]),
        &["--speed-kmh must be <= 1000"],
    );
    assert_bad_input(
        &ridesim(&["drive", "--scenario", "13"]),
        &["scenario", "13"],
    );
    assert_bad_input(
        &ridesim(&["drive", "--length-m", "100", "--duration-s", "3"]),
        &["mutually exclusive"],
    );
    assert_bad_input(
        &ridesim(&["drive", "--scenario", "2", "--tires", "a,b"]),
        &["mutually exclusive"],
    );
    assert_bad_input(
        &ridesim(&[
            "drive",
            "--length-m",
            "100",
            "--summary-json",
            "/nonexistent-dir/s.json",
        ]),
        &["/nonexistent-dir"],
    );
    // A road file shorter than the drive plus the wheelbase.
    let dir = scratch("cli_drive_bad");
    let road = dir.join("short.json");
    let spec = ridesim(&[
        "drive",
        "--length-m",
        "100",
        "--summary-json",
        dir.join("s.json").to_str().unwrap(),
    ]);
    assert_eq!(spec.code, 0, "{}", spec.stderr);
    let s: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("s.json")).unwrap()).unwrap();
    let mut r = s["road"].clone();
    r["length_m"] = 30.0.into();
    std::fs::write(&road, r.to_string()).unwrap();
    assert_bad_input(
        &ridesim(&[
            "drive",
            "--road",
            road.to_str().unwrap(),
            "--length-m",
            "500",
        ]),
        &["shorter than the drive plus the wheelbase"],
    );
}
