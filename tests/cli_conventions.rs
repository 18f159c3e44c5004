//! The command-line conventions of docs/cli.md on the real binary (issue 14 item 5): `--quiet`,
//! `--threads`, `-` for standard output, `--format json`, status on stderr only, shell
//! completions, man pages and the exit codes 0, 1, 2 and 130.

use crate::util::{Run, assert_bad_input, names, ridesim, scratch};
use serde_json::Value;
use std::path::Path;
use std::process::{Command, Stdio};

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Runs `ridesim` with `args` in the folder `dir`.
fn ridesim_in(dir: &Path, args: &[&str]) -> Run {
    let out = Command::new(env!("CARGO_BIN_EXE_ridesim"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("spawn ridesim");
    Run {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

const SHORT: [&str; 3] = ["drive", "--length-m", "200"];

#[test]
fn drive_and_inspect_print_json_with_format_json() {
    let dir = scratch("conventions_format_json");
    let mcap = dir.join("d.mcap");
    let mut args = SHORT.to_vec();
    args.extend(["--format", "json", "--mcap", s(&mcap)]);
    let run = ridesim(&args);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let v: Value = serde_json::from_str(&run.stdout).expect("drive --format json is JSON");
    for w in ["fl", "fr", "rl", "rr"] {
        let dlc = v["wheels"][w]["dlc"].as_f64().unwrap();
        assert!(dlc > 0.0 && dlc < 1.0, "{w}: DLC {dlc}");
    }
    assert_eq!(v["completed"], true);
    assert_eq!(v["length_m"], 200.0);
    // The same document as --summary-json writes.
    let file = dir.join("s.json");
    let mut args = SHORT.to_vec();
    args.extend(["--summary-json", s(&file)]);
    let run = ridesim(&args);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(
        run.stdout.contains("wheel"),
        "table by default: {}",
        run.stdout
    );
    let from_file: Value = serde_json::from_slice(&std::fs::read(&file).unwrap()).unwrap();
    assert_eq!(from_file["wheels"], v["wheels"]);

    let run = ridesim(&["inspect", s(&mcap), "--format", "json"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let v: Value = serde_json::from_str(&run.stdout).expect("inspect --format json is JSON");
    assert_eq!(v["ok"], true);
    assert!(v["message_count"].as_u64().unwrap() > 0);
    let topics: Vec<&str> = v["channels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["topic"].as_str().unwrap())
        .collect();
    assert!(topics.contains(&"/wheel/fl"), "{topics:?}");
    assert!(!v["checks"].as_array().unwrap().is_empty());
    // A failing file: the JSON still says why, and the exit code is 2.
    let junk = dir.join("junk.mcap");
    std::fs::write(&junk, b"not an mcap file at all").unwrap();
    let run = ridesim(&["inspect", s(&junk), "--format", "json"]);
    assert_eq!(run.code, 2, "{}", run.stderr);
    if !run.stdout.is_empty() {
        let v: Value = serde_json::from_str(&run.stdout).unwrap();
        assert_eq!(v["ok"], false);
    }
}

#[test]
fn dash_is_standard_output_and_never_a_file_named_dash() {
    let dir = scratch("conventions_dash");
    // --summary-json -: the JSON on stdout, no table, no file named `-`.
    let mut args = SHORT.to_vec();
    args.extend(["--summary-json", "-"]);
    let run = ridesim_in(&dir, &args);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let v: Value = serde_json::from_str(&run.stdout).expect("JSON alone on stdout");
    assert!(v["wheels"]["fl"]["dlc"].as_f64().unwrap() > 0.0);
    assert!(names(&dir).is_empty(), "{:?}", names(&dir));

    // --timeseries -: the CSV streamed to stdout, one row per step.
    let mut args = SHORT.to_vec();
    args.extend(["--timeseries", "-", "--record-rate-hz", "100"]);
    let run = ridesim_in(&dir, &args);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let mut lines = run.stdout.lines();
    assert!(lines.next().unwrap().starts_with("t_s,distance_m,"));
    assert!(run.stdout.lines().count() > 500, "{}", run.stdout.len());
    assert!(
        !run.stdout.contains("wheel "),
        "no table mixed into the CSV"
    );
    assert!(names(&dir).is_empty(), "{:?}", names(&dir));

    // --mcap - (stdout is a pipe here): the recording, byte for byte a checkable MCAP file.
    let mut args = SHORT.to_vec();
    args.extend(["--mcap", "-"]);
    let out = Command::new(env!("CARGO_BIN_EXE_ridesim"))
        .args(&args)
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.stdout.starts_with(b"\x89MCAP0\r\n"), "MCAP magic");
    let piped = dir.join("piped.mcap");
    std::fs::write(&piped, &out.stdout).unwrap();
    let run = ridesim(&["inspect", s(&piped)]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    std::fs::remove_file(&piped).unwrap();
    assert!(names(&dir).is_empty(), "{:?}", names(&dir));

    // road generate --out -: CSV on stdout, the status line on stderr.
    let run = ridesim_in(
        &dir,
        &["road", "generate", "--length-m", "100", "--out", "-"],
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(
        run.stdout.starts_with("s_m,left_m,right_m\n0,"),
        "{}",
        run.stdout
    );
    assert_eq!(run.stdout.lines().count(), 1 + 2001);
    assert!(
        run.stderr.contains("wrote standard output"),
        "{}",
        run.stderr
    );
    // ... and OpenCRG text; the binary form to a pipe.
    let run = ridesim_in(
        &dir,
        &[
            "road",
            "generate",
            "--length-m",
            "100",
            "--out",
            "-",
            "--format",
            "crg",
        ],
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(run.stdout.contains("$CT"), "{}", &run.stdout[..200]);
    let bin = Command::new(env!("CARGO_BIN_EXE_ridesim"))
        .args(["road", "generate", "--length-m", "100", "--out", "-"])
        .args(["--format", "crg-binary"])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(bin.status.success());
    assert!(bin.stdout.len() > 2001 * 4, "{}", bin.stdout.len());

    // road analyze --psd-out -: the spectra as CSV on stdout instead of the report.
    let csv = dir.join("c.csv");
    let run = ridesim(&["road", "generate", "--length-m", "500", "--out", s(&csv)]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let run = ridesim_in(&dir, &["road", "analyze", "c.csv", "--psd-out", "-"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(
        run.stdout.starts_with("n_cycles_per_m,left_m3,"),
        "{}",
        run.stdout
    );
    assert_eq!(names(&dir), ["c.csv"]);
    // Folders are never stdout: refused, and no folder named `-`.
    assert_bad_input(
        &ridesim_in(&dir, &["compare", "--out", "-"]),
        &["--out -", "folder"],
    );
    assert_bad_input(
        &ridesim_in(&dir, &["man", "--out", "-"]),
        &["--out -", "folder"],
    );
    assert_eq!(names(&dir), ["c.csv"]);
}

#[test]
fn two_outputs_on_stdout_and_binary_to_a_terminal_are_refused() {
    let dir = scratch("conventions_two_stdout");
    for extra in [
        ["--summary-json", "-", "--timeseries", "-"],
        ["--format", "json", "--summary-json", "-"],
        ["--mcap", "-", "--timeseries", "-"],
    ] {
        let mut args = SHORT.to_vec();
        args.extend(extra);
        let run = ridesim_in(&dir, &args);
        assert_bad_input(&run, &["both write to standard output"]);
        assert!(run.stdout.is_empty());
    }
    let run = ridesim_in(
        &dir,
        &[
            "road",
            "analyze",
            "x.csv",
            "--psd-out",
            "-",
            "--format",
            "json",
        ],
    );
    assert_bad_input(&run, &["--psd-out -", "--format json"]);
    assert!(names(&dir).is_empty(), "{:?}", names(&dir));
    // Binary data to a terminal: `script` gives the child a pseudo-terminal as stdout.
    if Path::new("/usr/bin/script").exists() {
        let bin = env!("CARGO_BIN_EXE_ridesim");
        for cmd in [
            format!("{bin} drive --length-m 100 --mcap -"),
            format!("{bin} road generate --length-m 100 --format crg-binary --out -"),
        ] {
            let out = Command::new("script")
                .args(["-qec", &cmd, "/dev/null"])
                .current_dir(&dir)
                .output()
                .unwrap();
            let text = String::from_utf8_lossy(&out.stdout);
            assert_eq!(out.status.code(), Some(2), "{cmd}: {text}");
            assert!(text.contains("to a terminal"), "{text}");
        }
        assert!(names(&dir).is_empty(), "{:?}", names(&dir));
    }
}

#[test]
fn quiet_leaves_stderr_empty_and_status_is_never_on_stdout() {
    let dir = scratch("conventions_quiet");
    let csv = dir.join("c.csv");
    // Without --quiet: the status line on stderr, nothing on stdout.
    let run = ridesim(&["road", "generate", "--length-m", "100", "--out", s(&csv)]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(run.stdout.is_empty(), "{}", run.stdout);
    assert!(run.stderr.contains("wrote"), "{}", run.stderr);
    // With it, before or after the subcommand.
    let json = dir.join("s.json");
    let svg = dir.join("h.svg");
    let report = dir.join("r");
    let runs: Vec<Vec<&str>> = vec![
        vec![
            "--quiet",
            "road",
            "generate",
            "--length-m",
            "100",
            "--out",
            s(&csv),
        ],
        vec!["road", "analyze", s(&csv), "-q", "--psd-out", s(&json)],
        vec![
            "-q",
            "drive",
            "--length-m",
            "200",
            "--summary-json",
            s(&json),
        ],
        vec!["modes", "--scenario", "1", "--heatmap", s(&svg), "--quiet"],
        vec![
            "-q",
            "compare",
            "--models",
            "paper",
            "--scenarios",
            "1",
            "--classes",
            "C",
            "--speeds-kmh",
            "80",
            "--seeds",
            "1",
            "--length-m",
            "300",
            "--out",
            s(&report),
        ],
    ];
    for args in &runs {
        let run = ridesim(args);
        assert_eq!(run.code, 0, "{args:?}: {}", run.stderr);
        assert!(run.stderr.is_empty(), "{args:?}: stderr {:?}", run.stderr);
    }
    // Errors are still printed.
    let run = ridesim(&["-q", "drive", "--speed-kmh", "-5"]);
    assert_bad_input(&run, &["--speed-kmh"]);
}

#[test]
fn threads_sizes_the_pool_and_refuses_bad_values() {
    let dir = scratch("conventions_threads");
    let report = dir.join("r");
    let run = ridesim(&[
        "compare",
        "--threads",
        "1",
        "--models",
        "paper",
        "--scenarios",
        "1,2",
        "--classes",
        "C",
        "--speeds-kmh",
        "80",
        "--seeds",
        "1",
        "--length-m",
        "300",
        "--out",
        s(&report),
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(run.stderr.contains("on 1 thread(s)"), "{}", run.stderr);
    let summary: Value =
        serde_json::from_slice(&std::fs::read(report.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["settings"]["threads"], 1, "{}", summary["settings"]);
    // 0 = all cores (whatever they are): accepted.
    let run = ridesim(&["--threads", "0", "modes", "--scenario", "1"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    for bad in ["x", "-1", "1.5", "100000", ""] {
        let run = ridesim(&["--threads", bad, "modes"]);
        assert_bad_input(&run, &["--threads"]);
    }
}

#[test]
fn completions_and_man_pages_come_from_the_parser() {
    let subcommands = [
        "compare",
        "drive",
        "envelope",
        "inspect",
        "modes",
        "preset",
        "road",
        "completions",
        "man",
    ];
    for shell in ["bash", "zsh", "fish", "powershell", "elvish"] {
        let run = ridesim(&["completions", shell]);
        assert_eq!(run.code, 0, "{shell}: {}", run.stderr);
        for sub in subcommands {
            assert!(run.stdout.contains(sub), "{shell} lacks {sub}");
        }
        assert!(run.stdout.contains("summary-json"), "{shell}: flags too");
    }
    let run = ridesim(&["completions", "tcsh"]);
    assert_bad_input(&run, &["tcsh"]);

    let run = ridesim(&["man"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let th = run
        .stdout
        .lines()
        .find(|l| l.starts_with('.'))
        .unwrap_or("");
    assert!(
        run.stdout
            .lines()
            .take(5)
            .any(|l| l.starts_with(".TH ridesim 1")),
        "roff header: {th}"
    );
    assert!(run.stdout.contains(".SH SUBCOMMANDS") || run.stdout.contains("drive"));
    assert!(run.stdout.contains("quiet"));

    let dir = scratch("conventions_man");
    let man = dir.join("man1");
    let run = ridesim(&["man", "--out", s(&man)]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let pages = names(&man);
    for p in [
        "ridesim.1",
        "ridesim-drive.1",
        "ridesim-road.1",
        "ridesim-road-generate.1",
    ] {
        assert!(pages.contains(&p.to_string()), "{pages:?}");
    }
    let drive = std::fs::read_to_string(man.join("ridesim-drive.1")).unwrap();
    assert!(drive.contains(".TH ridesim-drive 1"), "{}", &drive[..300]);
    assert!(
        drive.contains(env!("CARGO_PKG_VERSION")),
        "{}",
        &drive[..300]
    );
    assert!(drive.contains("summary\\-json"));
    // Existing pages are replaced only with --force.
    std::fs::write(man.join("ridesim.1"), "mine").unwrap();
    let run = ridesim(&["man", "--out", s(&man)]);
    assert_bad_input(&run, &["already exists", "--force"]);
    assert_eq!(
        std::fs::read_to_string(man.join("ridesim.1")).unwrap(),
        "mine"
    );
    let run = ridesim(&["man", "--out", s(&man), "--force"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert_ne!(
        std::fs::read_to_string(man.join("ridesim.1")).unwrap(),
        "mine"
    );
    assert_eq!(names(&man), pages);
}

#[test]
fn exit_codes_are_0_1_2_and_130() {
    let dir = scratch("conventions_exit_codes");
    // 0: success.
    assert_eq!(ridesim(&["modes", "--scenario", "1"]).code, 0);
    // 2: bad input, from clap and from the library's validation.
    assert_bad_input(&ridesim(&["drive", "--no-such-flag"]), &["--no-such-flag"]);
    assert_bad_input(&ridesim(&["drive", "--class", "Q"]), &["Q"]);
    let preset = ridesim(&["preset", "vehicle"]);
    let mut v: Value = serde_json::from_str(&preset.stdout).unwrap();
    v["sprung_mass_kg"] = (-1370.0).into();
    let vehicle = dir.join("negative.json");
    std::fs::write(&vehicle, serde_json::to_string(&v).unwrap()).unwrap();
    let json = dir.join("s.json");
    let run = ridesim(&[
        "drive",
        "--vehicle",
        s(&vehicle),
        "--summary-json",
        s(&json),
    ]);
    assert_bad_input(&run, &["sprung_mass_kg", "-1370", "kg"]);
    assert!(!json.exists());
    // ... and a refused output path (an existing file without --force).
    let ts = dir.join("t.csv");
    std::fs::write(&ts, "mine").unwrap();
    let mut args = SHORT.to_vec();
    args.extend(["--timeseries", s(&ts)]);
    assert_bad_input(&ridesim(&args), &["already exists"]);
    assert_eq!(std::fs::read_to_string(&ts).unwrap(), "mine");

    // 1: the system will not let ridesim write (sysfs refuses new files even to root).
    if Path::new("/sys/kernel").is_dir() && std::fs::write("/sys/ridesim-probe", "x").is_err() {
        let mut args = SHORT.to_vec();
        args.extend(["--summary-json", "/sys/ridesim-conventions.json"]);
        let run = ridesim(&args);
        assert_eq!(run.code, 1, "{}", run.stderr);
        assert_eq!(run.stderr.lines().count(), 1, "{}", run.stderr);
        assert!(
            run.stderr.contains("/sys/ridesim-conventions.json"),
            "{}",
            run.stderr
        );
        assert!(!run.stderr.contains("panicked"));
    }

    // 130: Ctrl-C (SIGINT) during a long sweep; the notice is printed even with --quiet.
    let out = dir.join("r");
    let child = Command::new(env!("CARGO_BIN_EXE_ridesim"))
        .args([
            "-q",
            "compare",
            "--threads",
            "1",
            "--length-m",
            "20000",
            "--out",
            s(&out),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let started = std::time::Instant::now();
    while names(&dir).iter().all(|n| !n.starts_with(".r")) {
        assert!(started.elapsed().as_secs() < 60, "sweep did not start");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    std::thread::sleep(std::time::Duration::from_millis(300));
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let done = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&done.stderr);
    assert_eq!(done.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("interrupted"), "{stderr}");
    assert!(!out.exists());
}

#[test]
fn data_streamed_to_a_closed_or_full_stdout_ends_cleanly() {
    let dir = scratch("conventions_closed_stdout");
    for a in [
        &["drive", "--length-m", "2000", "--timeseries", "-"][..],
        &["drive", "--length-m", "200", "--mcap", "-"],
        &["drive", "--length-m", "200", "--format", "json"],
        &["road", "generate", "--out", "-"],
    ] {
        // A reader that has gone: exit 141, quietly, no file left behind.
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let out = Command::new(env!("CARGO_BIN_EXE_ridesim"))
            .args(a)
            .current_dir(&dir)
            .stdout(writer)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(141), "{a:?}: {stderr}");
        assert!(
            !stderr.contains("panicked") && !stderr.contains("error"),
            "{a:?}: {stderr}"
        );
        // A full stdout: one line, exit 1.
        let full = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_ridesim"))
            .args(a)
            .current_dir(&dir)
            .stdout(full)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{a:?}: {stderr}");
        assert_eq!(stderr.lines().count(), 1, "{a:?}: {stderr}");
        assert!(names(&dir).is_empty(), "{a:?}: {:?}", names(&dir));
    }
}

#[test]
fn plots_go_to_stdout_as_svg_or_png() {
    let dir = scratch("conventions_plots");
    let run = ridesim_in(&dir, &["modes", "--heatmap", "-"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(
        run.stdout.starts_with("<svg"),
        "the SVG alone: {}",
        &run.stdout[..80]
    );
    assert!(
        !run.stdout.contains("Scenario 1"),
        "no table after the image"
    );
    let png = Command::new(env!("CARGO_BIN_EXE_ridesim"))
        .args([
            "modes",
            "--scenario",
            "1",
            "--heatmap",
            "-",
            "--image-format",
            "png",
        ])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(
        png.status.success(),
        "{}",
        String::from_utf8_lossy(&png.stderr)
    );
    assert!(png.stdout.starts_with(b"\x89PNG\r\n\x1a\n"));
    let csv = dir.join("c.csv");
    assert_eq!(
        ridesim(&[
            "-q",
            "road",
            "generate",
            "--length-m",
            "500",
            "--out",
            s(&csv)
        ])
        .code,
        0
    );
    let run = ridesim_in(&dir, &["road", "analyze", "c.csv", "--plot", "-"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(run.stdout.starts_with("<svg"));
    let run = ridesim_in(&dir, &["modes", "--heatmap", "-", "--format", "csv"]);
    assert_bad_input(&run, &["both write to standard output"]);
    let run = ridesim_in(
        &dir,
        &["road", "analyze", "c.csv", "--plot", "-", "--psd-out", "-"],
    );
    assert_bad_input(&run, &["both write to standard output"]);
    assert_eq!(names(&dir), ["c.csv"]);
}
