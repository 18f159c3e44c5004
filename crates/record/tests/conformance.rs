//! The official MCAP conformance suite (foxglove/mcap, `tests/conformance/data/**.mcap`): every
//! file must give zero errors. A representative handful is shipped in `tests/data/conformance/`
//! (see its README.md); the whole suite (416 files) is checked when
//! `RIDESIM_MCAP_CONFORMANCE_DIR` names a folder of them (searched recursively).

use ridesim_record::check_bytes;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn mcap_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            mcap_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "mcap") {
            out.push(p);
        }
    }
}

/// Checks every `.mcap` under `dir`; returns (files, failures as "name: errors"), and prints
/// how many files gave each warning (digits replaced by `N`).
fn check_all(dir: &Path) -> (usize, Vec<String>) {
    let mut files = Vec::new();
    mcap_files(dir, &mut files);
    let mut warnings = BTreeMap::<String, usize>::new();
    let failures = files
        .iter()
        .filter_map(|p| {
            let bytes = std::fs::read(p).unwrap();
            let c = check_bytes(&bytes);
            for w in &c.warnings {
                let w: String = w
                    .chars()
                    .map(|ch| if ch.is_ascii_digit() { 'N' } else { ch })
                    .collect();
                *warnings.entry(w).or_default() += 1;
            }
            (!c.is_ok()).then(|| {
                format!(
                    "{}: {:?}",
                    p.file_name().unwrap().to_string_lossy(),
                    c.errors
                )
            })
        })
        .collect();
    for (w, n) in &warnings {
        eprintln!("  warning in {n} files: {w}");
    }
    (files.len(), failures)
}

#[test]
fn shipped_conformance_files_give_no_errors() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/conformance");
    let (n, failures) = check_all(&dir);
    assert!(n >= 3, "only {n} files in {}", dir.display());
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn whole_conformance_suite_gives_no_errors() {
    let Some(dir) = std::env::var_os("RIDESIM_MCAP_CONFORMANCE_DIR") else {
        eprintln!(
            "note: RIDESIM_MCAP_CONFORMANCE_DIR not set, the full MCAP conformance suite is skipped \
             (see crates/record/tests/data/conformance/README.md)"
        );
        return;
    };
    let (n, failures) = check_all(Path::new(&dir));
    assert!(n > 0, "no .mcap files under {}", Path::new(&dir).display());
    eprintln!("conformance: {n} files, {} with errors", failures.len());
    assert!(
        failures.is_empty(),
        "{} of {n} files with errors:\n{}",
        failures.len(),
        failures.join("\n")
    );
}
