//! Hostile input end to end (issue 12, docs/reliability.md): every case runs the real binary
//! in its own scratch folder and asserts the exit code, exactly one line on stderr, no panic,
//! and that the folder's names and contents are what they were (nothing created, modified or
//! left behind), unless the case says what it leaves.

use crate::util::{TINY, names, ridesim, scratch};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Every entry under `dir` (recursively, links not followed) with what it is and its bytes.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, String> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<PathBuf, String>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let e = e.unwrap();
            let p = e.path();
            let rel = p.strip_prefix(root).unwrap().to_path_buf();
            let t = e.file_type().unwrap();
            if t.is_symlink() {
                out.insert(
                    rel,
                    format!("link -> {:?}", std::fs::read_link(&p).unwrap()),
                );
            } else if t.is_dir() {
                out.insert(rel, "dir".into());
                walk(root, &p, out);
            } else if t.is_file() {
                let bytes = std::fs::read(&p).unwrap();
                out.insert(rel, format!("file {}", String::from_utf8_lossy(&bytes)));
            } else {
                out.insert(rel, "special".into());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

fn no_temporaries(dir: &Path) {
    let left: Vec<String> = names(dir)
        .into_iter()
        .filter(|n| n.contains(".tmp-") || n.contains(".old-") || n.ends_with(".lock"))
        .collect();
    assert!(left.is_empty(), "temporaries left behind: {left:?}");
}

/// Asserts a clean refusal: `code`, one line on stderr holding every needle, no panic.
fn assert_one_line(case: &str, code: i32, got: i32, stderr: &str, needles: &[&str]) {
    assert_eq!(got, code, "{case}: exit code (stderr: {stderr})");
    assert!(!stderr.contains("panicked"), "{case}: panic: {stderr}");
    assert!(!stderr.contains("Usage:"), "{case}: usage block: {stderr}");
    let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "{case}: one line on stderr, got: {stderr}");
    for n in needles {
        assert!(stderr.contains(n), "{case}: stderr lacks `{n}`: {stderr}");
    }
}

/// Runs `args` (`{d}` in an argument is replaced by the scratch folder) and asserts a clean
/// refusal with `code` that leaves `dir` exactly as it was.
fn refused(dir: &Path, code: i32, args: &[&str], needles: &[&str]) {
    let before = snapshot(dir);
    let d = dir.to_str().unwrap();
    let args: Vec<String> = args.iter().map(|a| a.replace("{d}", d)).collect();
    let argv: Vec<&str> = args.iter().map(String::as_str).collect();
    let run = ridesim(&argv);
    let case = args.join(" ");
    assert_one_line(&case, code, run.code, &run.stderr, needles);
    assert_eq!(snapshot(dir), before, "{case}: the folder changed");
}

/// A scratch folder with a vehicle file, a tire file, a road file, a symbolic link to a file
/// of the user's, a FIFO and a plain file.
fn setup(name: &str) -> PathBuf {
    let dir = scratch(&format!("hostile_{name}"));
    let vehicle = ridesim(&["preset", "vehicle"]);
    assert_eq!(vehicle.code, 0);
    std::fs::write(dir.join("v.json"), &vehicle.stdout).unwrap();
    let tires: serde_json::Value =
        serde_json::from_str(&ridesim(&["preset", "tires"]).stdout).expect("tires preset is JSON");
    std::fs::write(dir.join("t.json"), tires[0].to_string()).unwrap();
    let road = Path::new(env!("CARGO_MANIFEST_DIR")).join("roads/iso8608-c.json");
    std::fs::copy(road, dir.join("r.json")).unwrap();
    std::fs::write(dir.join("mine.txt"), "the user's file").unwrap();
    std::os::unix::fs::symlink(dir.join("mine.txt"), dir.join("link.json")).unwrap();
    std::os::unix::fs::symlink(dir.join("mine.txt"), dir.join("link.svg")).unwrap();
    let fifo = |n: &str| {
        let ok = Command::new("mkfifo")
            .arg(dir.join(n))
            .status()
            .unwrap()
            .success();
        assert!(ok, "mkfifo");
    };
    fifo("fifo.json");
    fifo("fifo.svg");
    dir
}

#[test]
fn drive_refuses_bad_numbers_in_one_line() {
    let dir = setup("drive_numbers");
    let cases: [(&[&str], &[&str]); 9] = [
        (&["--speed-kmh", "-5"], &["--speed-kmh", "-5 km/h"]),
        (&["--length-m", "-200"], &["--length-m", "-200"]),
        (&["--dt-s", "-0.001"], &["--dt-s", "-0.001"]),
        (&["--duration-s", "-1"], &["--duration-s", "-1"]),
        (&["--scenario", "-1"], &["scenario", "-1"]),
        (&["--speed-kmh", "1e308"], &["--speed-kmh", "1e308 km/h"]),
        (
            &["--speed-kmh", "abc"],
            &["invalid value 'abc'", "--speed-kmh"],
        ),
        (&["--bogus"], &["unexpected argument '--bogus'"]),
        (
            &["--record-rate-hz", "-10", "--mcap", "{d}/x.mcap"],
            &["--record-rate-hz", "-10"],
        ),
    ];
    for (args, needles) in cases {
        let mut a = vec!["drive", "--length-m", "200"];
        if args[0] == "--length-m" || args[0] == "--duration-s" {
            a.truncate(1);
        }
        a.extend_from_slice(args);
        refused(&dir, 2, &a, needles);
    }
}

#[test]
fn drive_outputs_are_only_regular_files_and_never_inputs() {
    let dir = setup("drive_outputs");
    let cases: [(&[&str], &[&str]); 14] = [
        (
            &["--summary-json", "/dev/null"],
            &["/dev/null", "character device"],
        ),
        (
            &["--timeseries", "/dev/null", "--force"],
            &["/dev/null", "character device"],
        ),
        (
            &["--mcap", "/dev/null", "--force"],
            &["/dev/null", "character device"],
        ),
        (
            &["--summary-json", "{d}/link.json"],
            &["link.json", "symbolic link"],
        ),
        (
            &["--mcap", "{d}/link.json", "--force"],
            &["link.json", "symbolic link"],
        ),
        (
            &["--timeseries", "{d}/link.json", "--force"],
            &["link.json", "symbolic link"],
        ),
        (&["--summary-json", "{d}/fifo.json"], &["fifo.json", "FIFO"]),
        (
            &["--mcap", "{d}/fifo.json", "--force"],
            &["fifo.json", "FIFO"],
        ),
        (&["--summary-json", "{d}"], &["folder"]),
        (
            &["--summary-json", "{d}/missing/s.json"],
            &["does not exist"],
        ),
        (
            &["--vehicle", "{d}/v.json", "--summary-json", "{d}/v.json"],
            &["is the input", "v.json"],
        ),
        (
            &[
                "--road",
                "{d}/r.json",
                "--timeseries",
                "{d}/r.json",
                "--force",
            ],
            &["is the input", "r.json"],
        ),
        (
            &[
                "--tires",
                "{d}/t.json,{d}/t.json",
                "--mcap",
                "{d}/t.json",
                "--force",
            ],
            &["is the input", "t.json"],
        ),
        (
            &["--mcap", "{d}/a.mcap", "--timeseries", "{d}/./a.mcap"],
            &["named twice"],
        ),
    ];
    for (args, needles) in cases {
        let mut a = vec!["drive", "--length-m", "200"];
        if args.contains(&"--road") {
            a.truncate(1);
        }
        a.extend_from_slice(args);
        refused(&dir, 2, &a, needles);
    }
    // An existing recording is not replaced without --force.
    std::fs::write(dir.join("old.mcap"), "old").unwrap();
    let p = format!("{}/old.mcap", dir.display());
    refused(
        &dir,
        2,
        &["drive", "--length-m", "200", "--mcap", &p],
        &["already exists", "--force"],
    );
    assert_eq!(
        std::fs::read_to_string(dir.join("mine.txt")).unwrap(),
        "the user's file"
    );
}

#[test]
fn compare_never_replaces_a_folder_it_did_not_write() {
    let dir = setup("compare_folders");
    // The data-loss repro: a folder that merely holds report.md and summary.json.
    let p = dir.join("p");
    std::fs::create_dir(&p).unwrap();
    std::fs::write(p.join("report.md"), "x").unwrap();
    std::fs::write(p.join("summary.json"), "{}").unwrap();
    std::fs::write(p.join("thesis.tex"), "t").unwrap();
    let mut a = vec!["compare", "--out", "{d}/p", "--force"];
    a.extend_from_slice(&TINY);
    refused(
        &dir,
        2,
        &a,
        &["/p", "not a ridesim report folder", "refusing"],
    );
    assert_eq!(std::fs::read_to_string(p.join("thesis.tex")).unwrap(), "t");
    for (out, needles) in [
        ("{d}/link.json", &["symbolic link"][..]),
        ("{d}/mine.txt", &["regular file"][..]),
        ("/dev/null", &["character device"][..]),
        ("{d}/v.json", &["is the input"][..]),
    ] {
        let mut a = vec![
            "compare",
            "--out",
            out,
            "--force",
            "--vehicle",
            "{d}/v.json",
        ];
        a.extend_from_slice(&TINY);
        refused(&dir, 2, &a, needles);
    }
    // A report ridesim wrote: kept without --force, replaced with it, but not once the user
    // has put a file of their own into it.
    let mut a = vec!["compare", "--out", "{d}/rep"];
    a.extend_from_slice(&TINY);
    let d = dir.to_str().unwrap().to_string();
    let argv: Vec<String> = a.iter().map(|s| s.replace("{d}", &d)).collect();
    let argv: Vec<&str> = argv.iter().map(String::as_str).collect();
    let run = ridesim(&argv);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(names(&dir.join("rep")).contains(&".ridesim-report".to_string()));
    no_temporaries(&dir);
    refused(&dir, 2, &a, &["already holds a report", "--force"]);
    let mut forced = argv.clone();
    forced.push("--force");
    assert_eq!(ridesim(&forced).code, 0);
    std::fs::write(dir.join("rep/notes.txt"), "mine").unwrap();
    a.push("--force");
    refused(&dir, 2, &a, &["notes.txt", "did not write"]);
    std::fs::create_dir(dir.join("rep/data")).unwrap();
    std::fs::remove_file(dir.join("rep/notes.txt")).unwrap();
    refused(&dir, 2, &a, &["data/", "did not write"]);
}

#[test]
fn compare_refuses_bad_lists_in_one_line() {
    let dir = setup("compare_lists");
    let cases: [(&str, &str, &[&str]); 11] = [
        ("--seeds", "1,1", &["--seeds", "seed 1", "twice"]),
        (
            "--speeds-kmh",
            "50,50",
            &["--speeds-kmh", "50 km/h", "twice"],
        ),
        (
            "--scenarios",
            "1,1",
            &["--scenarios", "scenario 1", "twice"],
        ),
        ("--classes", "C,c", &["--classes", "class C", "twice"]),
        ("--models", "paper,paper", &["--models", "paper", "twice"]),
        ("--speeds-kmh", "-50", &["km/h", "-50"]),
        ("--speeds-kmh", "-50,80", &["km/h", "-50"]),
        ("--seeds", "-1", &["--seeds", "-1"]),
        ("--scenarios", "-1,2", &["scenario", "-1"]),
        ("--length-m", "-300", &["--length-m", "-300"]),
        ("--speeds-kmh", "1e308", &["1e308 km/h"]),
    ];
    for (flag, value, needles) in cases {
        let mut a = vec!["compare", "--out", "{d}/rep"];
        // TINY without the flag under test.
        let mut i = 0;
        while i < TINY.len() {
            if TINY[i] != flag {
                a.extend_from_slice(&TINY[i..i + 2]);
            }
            i += 2;
        }
        a.extend_from_slice(&[flag, value]);
        refused(&dir, 2, &a, needles);
    }
    refused(
        &dir,
        2,
        &["compare", "--frobnicate"],
        &["unexpected argument"],
    );
}

#[test]
fn envelope_and_modes_refuse_bad_input_in_one_line() {
    let dir = setup("envelope_modes");
    let env: [(&[&str], &[&str]); 7] = [
        (&["--threshold", "-0.1"], &["--threshold", "-0.1"]),
        (&["--min-speed-kmh", "-10"], &["--min-speed-kmh", "-10"]),
        (&["--seeds", "1,1"], &["--seeds", "twice"]),
        (&["--classes", "C,C"], &["--classes", "twice"]),
        (&["--scenarios", "2,2"], &["--scenarios", "twice"]),
        (&["--plot", "{d}/fifo.svg"], &["fifo.svg", "FIFO"]),
        (
            &["--vehicle", "{d}/v.json", "--plot", "{d}/v.json"],
            &["is the input"],
        ),
    ];
    for (args, needles) in env {
        let mut a = vec!["envelope", "--scenarios", "1", "--classes", "C"];
        a.extend_from_slice(args);
        refused(&dir, 2, &a, needles);
    }
    let modes: [(&[&str], &[&str]); 6] = [
        (&["--scenario", "-1"], &["scenario", "-1"]),
        (
            &["--heatmap", "/dev/null"],
            &["/dev/null", "character device"],
        ),
        (
            &["--heatmap", "{d}/link.svg"],
            &["link.svg", "symbolic link"],
        ),
        (&["--heatmap", "{d}/fifo.svg"], &["FIFO"]),
        (
            &["--vehicle", "{d}/v.json", "--heatmap", "{d}/v.json"],
            &["is the input"],
        ),
        (&["--format", "bogus"], &["invalid value 'bogus'"]),
    ];
    for (args, needles) in modes {
        let mut a = vec!["modes"];
        a.extend_from_slice(args);
        refused(&dir, 2, &a, needles);
    }
    // Issue 27: the transfer-function grid is bounded before it is allocated (10^12 points
    // once aborted asking for 8 TB), and every bound names its flag.
    let frf: [(&[&str], &[&str]); 6] = [
        (
            &["--frf-points", "1000000000000"],
            &["--frf-points must be in [2, 10000]", "got 1000000000000"],
        ),
        (&["--frf-points", "10001"], &["--frf-points", "got 10001"]),
        (&["--frf-points", "1"], &["--frf-points", "got 1"]),
        (
            &["--frf-min-hz", "0"],
            &["--frf-min-hz must be > 0 Hz", "got 0 Hz"],
        ),
        (
            &["--frf-max-hz", "inf"],
            &["--frf-max-hz must be finite", "got inf Hz"],
        ),
        (
            &["--frf-min-hz", "5", "--frf-max-hz", "1"],
            &["--frf-max-hz must be finite and above", "5 Hz", "got 1 Hz"],
        ),
    ];
    for (args, needles) in frf {
        let mut a = vec!["modes", "--frf", "{d}/frf.csv"];
        a.extend_from_slice(args);
        let start = std::time::Instant::now();
        refused(&dir, 2, &a, needles);
        assert!(
            start.elapsed() < std::time::Duration::from_secs(20),
            "{a:?}"
        );
    }
}

#[test]
fn clap_errors_are_one_line_and_help_still_works() {
    let dir = setup("clap");
    refused(&dir, 2, &[], &["subcommand is required"]);
    refused(&dir, 2, &["frobnicate"], &["unrecognized subcommand"]);
    refused(&dir, 2, &["preset", "bogus"], &["invalid value 'bogus'"]);
    refused(&dir, 2, &["preset"], &["required"]);
    for a in [&["--help"][..], &["--version"], &["drive", "--help"]] {
        let run = ridesim(a);
        assert_eq!(run.code, 0, "{a:?}: {}", run.stderr);
        assert!(!run.stdout.is_empty() && run.stderr.is_empty(), "{a:?}");
    }
}

#[test]
fn control_characters_in_names_are_escaped() {
    let dir = setup("control");
    let bad = format!("{}/a\u{1b}[31mb\u{7}.json", dir.display());
    let run = ridesim(&["drive", "--vehicle", &bad]);
    assert_one_line(
        "vehicle",
        2,
        run.code,
        &run.stderr,
        &["a\\u{1b}[31mb\\u{7}.json"],
    );
    assert!(!run.stderr.contains('\u{1b}') && !run.stderr.contains('\u{7}'));
    let run = ridesim(&["modes", "--tires", "x\u{1b}]0;pwned\u{7},y"]);
    assert_eq!(run.code, 2, "{}", run.stderr);
    assert!(!run.stderr.contains('\u{1b}'), "{}", run.stderr);
}

/// Runs `args` with stdout on a pipe whose reader has already gone.
fn closed_stdout(args: &[&str]) -> (i32, String) {
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let out = Command::new(env!("CARGO_BIN_EXE_ridesim"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(writer)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_closed_or_full_stdout_is_no_panic() {
    for a in [
        &["preset", "vehicle"][..],
        &["modes"],
        &["modes", "--format", "csv"],
        &["modes", "--format", "json"],
    ] {
        let (code, stderr) = closed_stdout(a);
        assert_eq!(code, 141, "{a:?}: {stderr}");
        assert!(stderr.is_empty(), "{a:?}: quiet, got {stderr}");
    }
    for a in [&["preset", "vehicle"][..], &["modes", "--scenario", "1"]] {
        let full = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_ridesim"))
            .args(a)
            .stdout(full)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        let code = out.status.code().unwrap_or(-1);
        assert_one_line(
            &format!("{a:?} > /dev/full"),
            1,
            code,
            &stderr,
            &["standard output", "No space left"],
        );
    }
}

#[test]
fn inspect_and_road_refuse_in_one_line() {
    let dir = setup("inspect_road");
    refused(&dir, 2, &["inspect", "{d}/missing.mcap"], &["missing.mcap"]);
    refused(&dir, 2, &["inspect", "{d}/mine.txt"], &["mine.txt"]);
    refused(
        &dir,
        2,
        &[
            "road",
            "generate",
            "--length-m",
            "100",
            "--format",
            "csv",
            "--out",
            "/dev/null",
        ],
        &["/dev/null", "character device"],
    );
    refused(
        &dir,
        2,
        &[
            "road",
            "generate",
            "--length-m",
            "100",
            "--format",
            "csv",
            "--out",
            "{d}/link.json",
        ],
        &["symbolic link"],
    );
    refused(
        &dir,
        2,
        &["road", "generate", "--length-m", "-5", "--out", "{d}/x.csv"],
        &["-5"],
    );
}

/// Spawns ridesim with `args`, waits until `ready(dir)`, and returns the child.
fn spawn_until(args: &[&str], dir: &Path, ready: impl Fn(&Path) -> bool) -> std::process::Child {
    let child = Command::new(env!("CARGO_BIN_EXE_ridesim"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while !ready(dir) {
        assert!(started.elapsed() < Duration::from_secs(60), "never ready");
        std::thread::sleep(Duration::from_millis(10));
    }
    child
}

fn kill(child: &std::process::Child, signal: &str) {
    let ok = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .unwrap()
        .success();
    assert!(ok);
}

fn has_temporary(dir: &Path) -> bool {
    names(dir).iter().any(|n| n.contains(".tmp-"))
}

#[test]
fn sigterm_during_drive_finishes_the_recording_and_says_it_is_partial() {
    let dir = scratch("hostile_sigterm_drive");
    let mcap = dir.join("long.mcap");
    let summary = dir.join("s.json");
    let child = spawn_until(
        &[
            "drive",
            "--length-m",
            "50000",
            "--mcap",
            mcap.to_str().unwrap(),
            "--summary-json",
            summary.to_str().unwrap(),
        ],
        &dir,
        has_temporary,
    );
    kill(&child, "-TERM");
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(143), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(names(&dir), ["long.mcap", "s.json"]);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(s["completed"], false);
    let planned = s["planned_length_m"].as_f64().unwrap();
    assert!((planned - 50000.0).abs() < 1e-6, "{planned}");
    assert!(
        s["length_m"].as_f64().unwrap() < 49000.0,
        "{}",
        s["length_m"]
    );
    let run = ridesim(&["inspect", "--metadata", mcap.to_str().unwrap()]);
    assert_eq!(run.code, 0, "{}", run.stdout);
    assert!(run.stdout.contains("completed = false"), "{}", run.stdout);
    assert!(
        run.stdout.contains("planned_length_m = 5"),
        "{}",
        run.stdout
    );
}

#[test]
fn a_second_sighup_aborts_and_removes_the_temporaries() {
    let dir = scratch("hostile_sighup_drive");
    let mcap = dir.join("long.mcap");
    let child = spawn_until(
        &[
            "drive",
            "--length-m",
            "50000",
            "--mcap",
            mcap.to_str().unwrap(),
        ],
        &dir,
        has_temporary,
    );
    kill(&child, "-HUP");
    kill(&child, "-HUP");
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(129), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    // Either the abort came first (nothing) or the finished file did (complete).
    no_temporaries(&dir);
    if mcap.exists() {
        assert_eq!(ridesim(&["inspect", mcap.to_str().unwrap()]).code, 0);
    }
}

#[test]
fn sigterm_and_sighup_during_compare_leave_the_folder_as_it_was() {
    for (signal, code) in [("-TERM", 143), ("-HUP", 129)] {
        let dir = scratch(&format!("hostile_signal_compare{signal}"));
        std::fs::write(dir.join("keep.txt"), "k").unwrap();
        let before = snapshot(&dir);
        let out = dir.join("rep");
        let child = spawn_until(
            &[
                "compare",
                "--out",
                out.to_str().unwrap(),
                "--length-m",
                "20000",
            ],
            &dir,
            has_temporary,
        );
        kill(&child, signal);
        let done = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&done.stderr);
        assert_eq!(done.status.code(), Some(code), "{stderr}");
        assert!(stderr.contains("no report written"), "{stderr}");
        assert_eq!(snapshot(&dir), before, "{signal}");
    }
}

#[test]
fn two_compares_of_one_folder_do_not_both_succeed() {
    let dir = scratch("hostile_concurrent");
    let out = dir.join("rep");
    let o = out.to_str().unwrap();
    let mut long: Vec<&str> = vec!["compare", "--out", o, "--force"];
    long.extend_from_slice(&TINY[..8]);
    long.extend_from_slice(&["--models", "paper", "--length-m", "400000"]);
    let first = spawn_until(&long, &dir, |d| d.join(".rep.lock").exists());
    let mut second = vec!["compare", "--out", o, "--force"];
    second.extend_from_slice(&TINY);
    let run = ridesim(&second);
    assert_one_line(
        "second compare",
        2,
        run.code,
        &run.stderr,
        &["another ridesim run", "PID"],
    );
    kill(&first, "-TERM");
    let done = first.wait_with_output().unwrap();
    assert_eq!(done.status.code(), Some(143));
    assert!(names(&dir).is_empty(), "{:?}", names(&dir));
}

#[test]
fn a_file_size_limit_is_a_one_line_failure_that_leaves_nothing() {
    // SIGXFSZ is caught: the write fails with EFBIG, exit 1, the temporary file is removed.
    let dir = scratch("hostile_sigxfsz");
    for flag in ["--timeseries", "--mcap"] {
        let out = dir.join("big.out");
        let script = format!(
            "ulimit -f 100; exec '{}' drive --length-m 2000 {flag} '{}'",
            env!("CARGO_BIN_EXE_ridesim"),
            out.display()
        );
        let run = Command::new("sh").args(["-c", &script]).output().unwrap();
        let stderr = String::from_utf8_lossy(&run.stderr);
        let code = run.status.code().unwrap_or(-1);
        assert_one_line(flag, 1, code, &stderr, &["File too large"]);
        assert!(names(&dir).is_empty(), "{flag}: {:?}", names(&dir));
    }
}

/// The `sedan-nonlinear` vehicle JSON with `edit` applied.
fn sedan_with(edit: impl FnOnce(&mut serde_json::Value)) -> String {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/model/presets/sedan-nonlinear.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    edit(&mut v);
    v.to_string()
}

/// Issue 27 items 1 and 2: curves that made the integrators run away, and a curve too long to
/// search, are refused before anything runs, in one line naming the field, the value, the unit
/// and the bound; exit 2, no output file.
#[test]
fn runaway_and_oversized_curves_are_refused_in_one_line() {
    let dir = setup("curves");
    let steep = serde_json::json!({"clearance_m": 0.0, "curve": [[0, 0], [1e-9, 1e8]]});
    let write = |name: &str, json: String| std::fs::write(dir.join(name), json).unwrap();
    // The stop curve (1e17 N/m) as the rebound stop, with the preset's clearance and
    // with none, and as a bump stop (the 5.6e42 N sibling).
    for (name, field, clearance) in [
        ("rebound.json", "front_rebound_stop", None),
        ("rebound0.json", "front_rebound_stop", Some(0.0)),
        ("bump0.json", "front_bump_stop", Some(0.0)),
        ("rear_bump.json", "rear_bump_stop", None),
    ] {
        write(
            name,
            sedan_with(|v| {
                let mut s = steep.clone();
                s["clearance_m"] = v[field]["clearance_m"].clone();
                if let Some(c) = clearance {
                    s["clearance_m"] = c.into();
                }
                v[field] = s;
            }),
        );
    }
    // A damper curve as steep (1e17 N·s/m about zero), and the 100 001-point one.
    write(
        "damper.json",
        sedan_with(|v| {
            v["rear_damper_curve"] = serde_json::json!([[-1e-9, -1e8], [0, 0], [1, 500]]);
        }),
    );
    let n = 100_001;
    write(
        "long.json",
        sedan_with(|v| {
            let points: Vec<[f64; 2]> = (0..n)
                .map(|i| {
                    let x = (i as f64 - 50_000.0) / 50_000.0;
                    [x, 1000.0 * x]
                })
                .collect();
            v["front_damper_curve"] = serde_json::json!(points);
        }),
    );
    let cases: [(&str, &[&str]); 6] = [
        (
            "rebound.json",
            &[
                "front_rebound_stop.curve[0]..[1] slope",
                "<= 1e8 N/m",
                "got 1e17 N/m",
            ],
        ),
        (
            "rebound0.json",
            &["front_rebound_stop.curve[0]..[1] slope", "got 1e17 N/m"],
        ),
        (
            "bump0.json",
            &["front_bump_stop.curve[0]..[1] slope", "got 1e17 N/m"],
        ),
        (
            "rear_bump.json",
            &["rear_bump_stop.curve[0]..[1] slope", "got 1e17 N/m"],
        ),
        (
            "damper.json",
            &[
                "rear_damper_curve[0]..[1] slope",
                "<= 1e6 N·s/m",
                "got 1e17 N·s/m",
            ],
        ),
        (
            "long.json",
            &[
                "front_damper_curve (number of points)",
                "at most 1000",
                "got 100001 points",
            ],
        ),
    ];
    for (file, needles) in cases {
        let vehicle = format!("{{d}}/{file}");
        let started = Instant::now();
        refused(
            &dir,
            2,
            &[
                "drive",
                "--vehicle",
                &vehicle,
                "--road",
                Path::new(env!("CARGO_MANIFEST_DIR"))
                    .join("roads/pothole.json")
                    .to_str()
                    .unwrap(),
                "--speed-kmh",
                "50",
                "--summary-json",
                "{d}/s.json",
                "--timeseries",
                "{d}/t.csv",
                "--mcap",
                "{d}/m.mcap",
            ],
            needles,
        );
        // Refused while reading, not after a drive of minutes (the long curve's drive ran past
        // 120 s before).
        assert!(started.elapsed() < Duration::from_secs(20), "{file}");
        // RK4 and study commands read the vehicle the same way.
        refused(
            &dir,
            2,
            &[
                "drive",
                "--vehicle",
                &vehicle,
                "--integrator",
                "rk4",
                "--length-m",
                "100",
            ],
            needles,
        );
    }
}

/// Issue 27 item 1 at run time: a drive that passes validation but whose state runs away
/// (here a road profile with a 50 m cliff, which throws the car beyond any vehicle's travel;
/// a too-stiff element diverges the same way, `crates/solver/tests/suspension.rs`) stops with
/// one line naming the time, the step, the corner, the value and the bound, exit 2, and leaves
/// no summary, timeseries or MCAP file behind; a compare study over it the same, and no report.
#[test]
fn a_runaway_drive_exits_2_and_leaves_no_file() {
    let dir = setup("runaway");
    let mut csv = String::from("s_m,left_m,right_m\n");
    for i in 0..=6000 {
        let s = i as f64 * 0.05;
        let h = if s >= 150.0 { 50.0 } else { 0.0 };
        csv.push_str(&format!("{s:.2},{h},{h}\n"));
    }
    std::fs::write(dir.join("cliff.csv"), csv).unwrap();
    let needles = [
        "integration diverged at t = ",
        "(step ",
        "at wheel fl is ",
        "beyond the runaway bound of ±10 m",
    ];
    for integrator in ["newmark", "rk4"] {
        refused(
            &dir,
            2,
            &[
                "drive",
                "--road",
                "{d}/cliff.csv",
                "--speed-kmh",
                "50",
                "--integrator",
                integrator,
                "--summary-json",
                "{d}/s.json",
                "--timeseries",
                "{d}/t.csv",
                "--mcap",
                "{d}/m.mcap",
            ],
            &needles,
        );
    }
    refused(
        &dir,
        2,
        &[
            "compare",
            "--road",
            "{d}/cliff.csv",
            "--speeds-kmh",
            "50",
            "--scenarios",
            "1",
            "--seeds",
            "1",
            "--models",
            "paper",
            "--out",
            "{d}/report",
        ],
        &needles,
    );
    no_temporaries(&dir);
}
