//! Test helpers: run the built `ridesim` binary and make scratch folders.

#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Command, Output};

/// Output of one run of the binary.
pub struct Run {
    pub code: i32,
    pub stdout: String,
    pub stderr: String,
}

/// Runs `ridesim` with `args`.
pub fn ridesim(args: &[&str]) -> Run {
    let out: Output = Command::new(env!("CARGO_BIN_EXE_ridesim"))
        .args(args)
        .output()
        .expect("spawn ridesim");
    Run {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// Asserts a clean failure: exit code 2, one-line message containing every `needles`, no panic.
pub fn assert_bad_input(run: &Run, needles: &[&str]) {
    assert_eq!(
        run.code, 2,
        "expected exit 2, got {} (stderr: {})",
        run.code, run.stderr
    );
    assert!(!run.stderr.contains("panicked"), "panic: {}", run.stderr);
    let lines: Vec<&str> = run
        .stderr
        .lines()
        .filter(|l| !l.trim().is_empty())
        .collect();
    assert!(
        lines.len() == 1 || run.stderr.contains("Usage:"),
        "error should be one line, got: {}",
        run.stderr
    );
    for n in needles {
        assert!(run.stderr.contains(n), "stderr lacks `{n}`: {}", run.stderr);
    }
}

/// A fresh empty scratch folder under the target directory.
pub fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A tiny study: one tire set, one road, one speed, one seed, one model form.
pub const TINY: [&str; 12] = [
    "--scenarios",
    "1",
    "--classes",
    "C",
    "--speeds-kmh",
    "50",
    "--seeds",
    "1",
    "--length-m",
    "300",
    "--models",
    "paper",
];

/// The names directly in a folder, sorted.
pub fn names(dir: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}
