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

/// The base64 of `bytes` (RFC 4648, padded), to find an embedded file in report.html.
fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for c in bytes.chunks(3) {
        let n = (u32::from(c[0]) << 16)
            | (u32::from(*c.get(1).unwrap_or(&0)) << 8)
            | u32::from(*c.get(2).unwrap_or(&0));
        for k in 0..4 {
            out.push(if k <= c.len() {
                A[((n >> (18 - 6 * k)) & 63) as usize] as char
            } else {
                '='
            });
        }
    }
    out
}

/// Issue 14 item 3: report.html beside report.md is self-contained (every `src` a `data:` URI,
/// no `href`/`url(` to anywhere, one inline script), embeds every SVG figure of the folder
/// byte for byte, escapes user text (tire names `<script>…` and `"a&b"` render as text),
/// opens with the findings and then parameters, options, version and the exact command line,
/// has a table for every table of report.md and marks every ⚠ cell; report.md has the same
/// parameter, option, version and command-line sections.
#[test]
fn issue_14_report_html_is_self_contained_and_complete() {
    let dir = scratch("cli_compare_report_html");
    let out = dir.join("report");
    let run = ridesim(&["preset", "tires"]);
    let tires: Value = serde_json::from_str(&run.stdout).unwrap();
    let mut hostile = Vec::new();
    for (i, name) in ["<script>alert(1)</script>", "\"a&b\" | 'c'"]
        .iter()
        .enumerate()
    {
        let mut t = tires[i].clone();
        t["name"] = (*name).into();
        let p = dir.join(format!("t{i}.json"));
        std::fs::write(&p, serde_json::to_string(&t).unwrap()).unwrap();
        hostile.push(p.to_str().unwrap().to_string());
    }
    let set = format!("{},{}", hostile[0], hostile[1]);
    compare(
        &[
            "--models",
            "paper,realistic",
            "--scenarios",
            "1,4",
            "--tires",
            &set,
            "--classes",
            "B,C",
            "--speeds-kmh",
            "80",
            "--seeds",
            "1,2",
            "--length-m",
            "200",
        ],
        &out,
    );
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>"));
    // Self-contained: nothing to fetch.
    let lower = html.to_ascii_lowercase();
    for bad in [
        "src=\"http",
        "href=\"http",
        "src=\"//",
        "href=",
        "<link",
        "@import",
        "url(",
    ] {
        assert!(!lower.contains(bad), "report.html contains `{bad}`");
    }
    let srcs: Vec<&str> = lower.split(" src=\"").skip(1).collect();
    assert!(!srcs.is_empty());
    assert!(
        srcs.iter()
            .all(|s| s.starts_with("data:image/svg+xml;base64,"))
    );
    assert_eq!(
        lower.matches("<script").count(),
        1,
        "only the inline figure check"
    );
    // Escaped user text.
    assert!(
        !html.contains("<script>alert"),
        "a tire name was not escaped"
    );
    assert!(html.contains("&lt;script&gt;alert(1)&lt;/script&gt;"));
    assert!(html.contains("&quot;a&amp;b&quot; | &#39;c&#39;"));
    assert!(!html.contains("\"a&b\""));
    // Every figure of the folder, byte for byte.
    let mut svgs = 0;
    for e in std::fs::read_dir(&out).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "svg") {
            let b64 = base64(&std::fs::read(&p).unwrap());
            assert!(html.contains(&b64), "{} is not embedded", p.display());
            assert!(
                out.join(p.file_stem().unwrap())
                    .with_extension("png")
                    .is_file()
            );
            svgs += 1;
        }
    }
    assert_eq!(
        svgs, 6,
        "dlc, tradeoff, lift-off, modes, tire-load PSD, envelope"
    );
    assert_eq!(srcs.len(), svgs);
    // Findings first, then parameters, options, version and command line.
    let at = |needle: &str| {
        html.find(needle)
            .unwrap_or_else(|| panic!("report.html lacks {needle}"))
    };
    let order = [
        ">Robustness across the model ladder</h2>",
        ">Findings (model <code>realistic</code>)</h2>",
        ">Vehicle</h2>",
        ">Tires</h2>",
        ">Model options</h2>",
        ">Version and command line</h2>",
        ">Modal analysis of the tire sets</h2>",
        ">Figures</h2>",
    ];
    for w in order.windows(2) {
        assert!(at(w[0]) < at(w[1]), "{} should come before {}", w[0], w[1]);
    }
    for text in [&md, &html] {
        for field in [
            "sprung_mass_kg",
            "rear_anti_roll_bar_n_m_per_rad",
            "front_unsprung_mass_kg",
            "215/45 R16",
            "static_deflection",
            "front footprint mm",
        ] {
            assert!(text.contains(field), "lacks {field}");
        }
        assert!(text.contains(&format!("ridesim {}", env!("CARGO_PKG_VERSION"))));
        // The exact command line, shell-quoted (the tire files' path holds no quotes).
        assert!(
            text.contains(&format!("--tires {set} --classes B,C")),
            "no command line"
        );
    }
    for h in [
        "## Vehicle",
        "## Tires",
        "## Model options",
        "## Version and command line",
    ] {
        assert!(md.contains(h), "report.md lacks {h}");
    }
    // A table for every table of report.md; every ⚠ cell marked.
    let md_lines: Vec<&str> = md.lines().collect();
    let md_tables = md_lines
        .windows(2)
        .filter(|w| w[0].starts_with('|') && w[1].starts_with("|---"))
        .count();
    assert!(md_tables >= 8);
    assert_eq!(html.matches("<table>").count(), md_tables);
    let flagged_cells = html
        .split("<td")
        .skip(1)
        .filter(|c| c.split("</td>").next().unwrap().contains('⚠'))
        .collect::<Vec<_>>();
    assert!(
        flagged_cells
            .iter()
            .all(|c| c.starts_with(" class=\"flag\"")),
        "an unmarked ⚠ cell"
    );
    assert!(html.contains("Validity legend"));
}
