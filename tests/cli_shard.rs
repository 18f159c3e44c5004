//! `ridesim compare --shard K/N` and `ridesim compare merge` end to end (issue 13): a sweep
//! split into shards and merged writes the report of the single process, byte for byte apart
//! from the wall-time fields; the scheduler environments of `--shard auto`; every bad input
//! refused in one line, exit 2, nothing written.

use crate::util::{Run, assert_bad_input, scratch};
use serde_json::Value;
use std::path::Path;
use std::process::Command;

/// The small sweep of these tests: 2 models × 2 tire sets × 2 classes × 2 speeds × 2 seeds.
const SWEEP: [&str; 14] = [
    "--scenarios",
    "1,9",
    "--classes",
    "B,D",
    "--speeds-kmh",
    "60,100",
    "--seeds",
    "1,2",
    "--length-m",
    "300",
    "--models",
    "paper,footprint",
    "--threads",
    "2",
];

/// Runs `ridesim compare ARGS` in `dir` with extra environment `env` (and without the
/// scheduler variables of the test's own environment).
fn compare_in(dir: &Path, args: &[&str], env: &[(&str, &str)]) -> Run {
    let mut c = Command::new(env!("CARGO_BIN_EXE_ridesim"));
    c.current_dir(dir).arg("compare").args(args);
    for v in [
        "SLURM_ARRAY_TASK_ID",
        "SLURM_ARRAY_TASK_COUNT",
        "SLURM_ARRAY_TASK_MIN",
        "SLURM_ARRAY_TASK_MAX",
        "SLURM_ARRAY_TASK_STEP",
        "JOB_COMPLETION_INDEX",
        "RIDESIM_SHARD_COUNT",
    ] {
        c.env_remove(v);
    }
    for (k, v) in env {
        c.env(k, v);
    }
    let out = c.output().expect("spawn ridesim");
    Run {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

fn ok(run: Run) -> Run {
    assert_eq!(run.code, 0, "{}", run.stderr);
    run
}

fn with(base: &[&str], more: &[&str]) -> Vec<String> {
    base.iter().chain(more).map(|s| s.to_string()).collect()
}

fn strs(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

/// Writes shard K of N of `sweep` into `dir/name`.
fn shard(dir: &Path, sweep: &[&str], k: usize, n: usize, name: &str) {
    let spec = format!("{k}/{n}");
    ok(compare_in(
        dir,
        &strs(&with(sweep, &["--shard", &spec, "--out", name, "-q"])),
        &[],
    ));
}

/// The report text with its wall-time sentence ("Wall time 0.3 s on 2 thread(s)." and the
/// merged "…, summed over the 3 shards it was merged from.") cut out: the one part of
/// report.md and report.html that differs.
fn without_wall_time(text: &str) -> String {
    let mut s = text.to_string();
    let mut from = 0;
    while let Some(i) = s[from..].find("Wall time ").map(|i| i + from) {
        let end = s[i..].find('.').map(|j| i + j).unwrap();
        // The first '.' may be the decimal point of the time: cut to the sentence's end.
        let end = s[end + 1..].find(['.']).map_or(end, |j| end + 1 + j);
        s.replace_range(i..=end, "Wall time (removed).");
        from = i + 1;
    }
    s
}

/// summary.json without the wall-time fields.
fn summary_without_wall_time(dir: &Path) -> Value {
    let mut v: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    for section in ["settings", "envelope"] {
        if let Some(o) = v.get_mut(section).and_then(Value::as_object_mut) {
            assert!(o.remove("elapsed_s").is_some(), "{section}.elapsed_s");
            assert!(o.remove("threads").is_some(), "{section}.threads");
        }
    }
    v
}

/// Every file of `a` equals the one of `b`: byte for byte, except the documented wall-time
/// fields (summary.json: `settings.elapsed_s`, `settings.threads`, `envelope.elapsed_s`,
/// `envelope.threads`; report.md and report.html: the wall-time sentence).
fn assert_same_report(a: &Path, b: &Path) {
    let names = |d: &Path| {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    };
    assert_eq!(names(a), names(b));
    assert!(names(a).contains(&".ridesim-report".to_string()));
    for name in names(a) {
        let (x, y) = (
            std::fs::read(a.join(&name)).unwrap(),
            std::fs::read(b.join(&name)).unwrap(),
        );
        match name.as_str() {
            "summary.json" => {
                assert_eq!(summary_without_wall_time(a), summary_without_wall_time(b))
            }
            "report.md" | "report.html" => {
                let (x, y) = (String::from_utf8(x).unwrap(), String::from_utf8(y).unwrap());
                assert_ne!(x, without_wall_time(&x), "{name} has its wall time");
                let (x, y) = (without_wall_time(&x), without_wall_time(&y));
                if let Some((l, (p, q))) = x
                    .lines()
                    .zip(y.lines())
                    .enumerate()
                    .find(|(_, (p, q))| p != q)
                {
                    panic!(
                        "{name} line {l} differs:\n{}\n{}",
                        &p[..p.len().min(400)],
                        &q[..q.len().min(400)]
                    );
                }
                assert!(x == y, "{name} differs in length");
            }
            _ => assert!(x == y, "{name} differs"),
        }
    }
}

#[test]
fn three_shards_in_any_order_merge_into_the_single_process_report() {
    let dir = scratch("cli_shard_three");
    let (single, sharded) = (dir.join("single"), dir.join("sharded"));
    for d in [&single, &sharded] {
        std::fs::create_dir_all(d).unwrap();
    }
    // The same command line (same --out name) in two folders.
    ok(compare_in(
        &single,
        &strs(&with(&SWEEP, &["--out", "report", "-q"])),
        &[],
    ));
    for k in 0..3 {
        shard(&sharded, &SWEEP, k, 3, &format!("shard-{k}.json"));
    }
    let run = ok(compare_in(
        &sharded,
        &[
            "merge",
            "shard-2.json",
            "shard-0.json",
            "shard-1.json",
            "--out",
            "report",
        ],
        &[],
    ));
    assert!(
        run.stderr.contains("merged 3 shard(s) of 3: 32 runs"),
        "{}",
        run.stderr
    );
    assert_same_report(&single.join("report"), &sharded.join("report"));
    // The merged report states that its wall time is a sum; its command line is the sweep's.
    let md = std::fs::read_to_string(sharded.join("report/report.md")).unwrap();
    assert!(
        md.contains("summed over the 3 shards it was merged from"),
        "{md}"
    );
    assert!(
        !md.contains("--shard") && md.contains("--models paper,footprint --threads 2 --out report")
    );
    // The shard file: format, version, N, K, indices, the settings and their digest.
    let s: Value =
        serde_json::from_str(&std::fs::read_to_string(sharded.join("shard-1.json")).unwrap())
            .unwrap();
    assert_eq!(s["format"], "ridesim-shard");
    assert_eq!(s["format_version"], 2);
    assert_eq!(
        (s["shard_index"].as_u64(), s["shard_count"].as_u64()),
        (Some(1), Some(3))
    );
    assert_eq!(s["total_runs"], 32);
    assert_eq!(s["settings"]["seeds"], serde_json::json!([1, 2]));
    assert!(!s["command_line"].as_str().unwrap().contains("--shard"));
    // A folder argument stands for its shard files; an earlier report is replaced with --force.
    std::fs::create_dir_all(sharded.join("shards")).unwrap();
    for k in 0..3 {
        std::fs::rename(
            sharded.join(format!("shard-{k}.json")),
            sharded.join(format!("shards/shard-{k}.json")),
        )
        .unwrap();
    }
    let again = compare_in(&sharded, &["merge", "shards", "--out", "report"], &[]);
    assert_bad_input(&again, &["report"]);
    ok(compare_in(
        &sharded,
        &["merge", "shards", "--out", "report", "--force"],
        &[],
    ));
    assert_same_report(&single.join("report"), &sharded.join("report"));
}

#[test]
fn more_shards_than_runs_and_road_files_merge_without_the_files() {
    // Two runs (one profile road at two speeds) and a road file of fixed length, six shards:
    // four are empty. No class road, so no envelope. The road files are gone by the merge.
    let dir = scratch("cli_shard_empty");
    let (single, sharded) = (dir.join("single"), dir.join("sharded"));
    for d in [&single, &sharded] {
        std::fs::create_dir_all(d).unwrap();
        let generated = crate::util::ridesim(&[
            "road",
            "generate",
            "--class",
            "C",
            "--length-m",
            "250",
            "--seed",
            "7",
            "--out",
            d.join("wavy.csv").to_str().unwrap(),
            "-q",
        ]);
        assert_eq!(generated.code, 0, "{}", generated.stderr);
        std::fs::copy(
            concat!(env!("CARGO_MANIFEST_DIR"), "/roads/bump.json"),
            d.join("bump.json"),
        )
        .unwrap();
    }
    let sweep = [
        "--scenarios",
        "2",
        "--road",
        "wavy.csv",
        "--road",
        "bump.json",
        "--speeds-kmh",
        "50,90",
        "--seeds",
        "3",
        "--models",
        "paper",
    ];
    ok(compare_in(
        &single,
        &strs(&with(&sweep, &["--out", "report", "-q"])),
        &[],
    ));
    for k in 0..6 {
        shard(&sharded, &sweep, k, 6, &format!("s{k}.json"));
    }
    std::fs::remove_file(sharded.join("wavy.csv")).unwrap();
    std::fs::remove_file(sharded.join("bump.json")).unwrap();
    let empty = (0..6)
        .filter(|k| {
            let s: Value = serde_json::from_str(
                &std::fs::read_to_string(sharded.join(format!("s{k}.json"))).unwrap(),
            )
            .unwrap();
            s["runs"].as_array().unwrap().is_empty()
        })
        .count();
    assert_eq!(empty, 2, "4 runs over 6 shards");
    let shards: Vec<String> = (0..6).rev().map(|k| format!("s{k}.json")).collect();
    let mut args = vec!["merge"];
    args.extend(strs(&shards));
    args.extend(["--out", "report"]);
    ok(compare_in(&sharded, &args, &[]));
    assert_same_report(&single.join("report"), &sharded.join("report"));
}

#[test]
fn shard_auto_reads_slurm_and_kubernetes_indices() {
    let dir = scratch("cli_shard_auto");
    let tiny = [
        "--scenarios",
        "1",
        "--road",
        "bump.json",
        "--speeds-kmh",
        "50,90",
        "--models",
        "paper",
    ];
    std::fs::copy(
        concat!(env!("CARGO_MANIFEST_DIR"), "/roads/bump.json"),
        dir.join("bump.json"),
    )
    .unwrap();
    let read = |name: &str| -> Value {
        serde_json::from_str(&std::fs::read_to_string(dir.join(name)).unwrap()).unwrap()
    };
    let slurm = [
        ("SLURM_ARRAY_TASK_ID", "1"),
        ("SLURM_ARRAY_TASK_COUNT", "3"),
        ("SLURM_ARRAY_TASK_MIN", "0"),
        ("SLURM_ARRAY_TASK_MAX", "2"),
    ];
    ok(compare_in(
        &dir,
        &strs(&with(&tiny, &["--shard", "auto", "-q"])),
        &slurm,
    ));
    let s = read("ridesim-shard-1-of-3.json");
    assert_eq!(
        (s["shard_index"].as_u64(), s["shard_count"].as_u64()),
        (Some(1), Some(3))
    );
    let k8s = [("JOB_COMPLETION_INDEX", "2"), ("RIDESIM_SHARD_COUNT", "4")];
    ok(compare_in(
        &dir,
        &strs(&with(&tiny, &["--shard=auto", "--out", "k.json", "-q"])),
        &k8s,
    ));
    let s = read("k.json");
    assert_eq!(
        (s["shard_index"].as_u64(), s["shard_count"].as_u64()),
        (Some(2), Some(4))
    );
    assert!(!s["command_line"].as_str().unwrap().contains("--shard"));
    // Ids that are not 0..N-1, a missing count, no scheduler: refused, nothing written.
    let offset = [
        ("SLURM_ARRAY_TASK_ID", "1"),
        ("SLURM_ARRAY_TASK_COUNT", "3"),
        ("SLURM_ARRAY_TASK_MIN", "1"),
    ];
    let r = compare_in(
        &dir,
        &strs(&with(&tiny, &["--shard", "auto", "--out", "x.json"])),
        &offset,
    );
    assert_bad_input(&r, &["SLURM_ARRAY_TASK_MIN=1", "--array=0-2"]);
    let r = compare_in(
        &dir,
        &strs(&with(&tiny, &["--shard", "auto", "--out", "x.json"])),
        &[("JOB_COMPLETION_INDEX", "0")],
    );
    assert_bad_input(&r, &["RIDESIM_SHARD_COUNT"]);
    let r = compare_in(
        &dir,
        &strs(&with(&tiny, &["--shard", "auto", "--out", "x.json"])),
        &[],
    );
    assert_bad_input(
        &r,
        &[
            "SLURM_ARRAY_TASK_ID",
            "SLURM_ARRAY_TASK_COUNT",
            "JOB_COMPLETION_INDEX",
            "RIDESIM_SHARD_COUNT",
        ],
    );
    assert!(!dir.join("x.json").exists());
}

#[test]
fn bad_shards_and_bad_merges_are_refused_naming_the_shard_and_the_run() {
    let dir = scratch("cli_shard_bad");
    let tiny = [
        "--scenarios",
        "1,9",
        "--classes",
        "C",
        "--speeds-kmh",
        "60",
        "--seeds",
        "1,2",
        "--length-m",
        "300",
        "--models",
        "paper",
    ];
    for k in 0..3 {
        shard(&dir, &tiny, k, 3, &format!("{k}-of-3.json"));
    }
    let other: Vec<&str> = tiny
        .iter()
        .map(|a| if *a == "1,2" { "1,3" } else { a })
        .collect();
    shard(&dir, &other, 1, 3, "other-1-of-3.json");
    let merge = |shards: &[&str]| {
        let mut a = vec!["merge"];
        a.extend_from_slice(shards);
        a.extend(["--out", "out"]);
        let r = compare_in(&dir, &a, &[]);
        assert!(!dir.join("out").exists(), "nothing written");
        r
    };
    // The run the shard plan gave to shard 1 (the order is the sweep's: tire set, seed).
    let s1: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("1-of-3.json")).unwrap()).unwrap();
    let i = s1["runs"][0]["index"].as_u64().unwrap();
    let row = &s1["runs"][0]["row"];
    let what = format!(
        "run {i} ({}, class C, 60 km/h, seed {}, model paper)",
        row["tire_set"].as_str().unwrap(),
        row["seed"]
    );
    // Duplicate: a copy of shard 1.
    std::fs::copy(dir.join("1-of-3.json"), dir.join("copy-1-of-3.json")).unwrap();
    let r = merge(&[
        "0-of-3.json",
        "1-of-3.json",
        "2-of-3.json",
        "copy-1-of-3.json",
    ]);
    assert_bad_input(
        &r,
        &["shard copy-1-of-3.json: ", &what, "is also in 1-of-3.json"],
    );
    // Missing: shard 1 not given.
    let r = merge(&["2-of-3.json", "0-of-3.json"]);
    assert_bad_input(&r, &[&what, "is in no shard; shards given: 0,2 of 3"]);
    // Another sweep (other seeds).
    let r = merge(&["0-of-3.json", "other-1-of-3.json", "2-of-3.json"]);
    assert_bad_input(
        &r,
        &[
            "shard other-1-of-3.json",
            "another sweep than 0-of-3.json",
            "seeds",
        ],
    );
    // Another format version, another ridesim version, another format, not JSON, truncated.
    let text = std::fs::read_to_string(dir.join("2-of-3.json")).unwrap();
    let edit = |name: &str, from: &str, to: &str| {
        assert!(text.contains(from));
        std::fs::write(dir.join(name), text.replacen(from, to, 1)).unwrap();
    };
    edit(
        "v99.json",
        "\"format_version\": 2",
        "\"format_version\": 99",
    );
    let r = merge(&["0-of-3.json", "1-of-3.json", "v99.json"]);
    assert_bad_input(&r, &["shard v99.json", "version 99"]);
    edit(
        "old.json",
        "\"ridesim_version\": \"",
        "\"ridesim_version\": \"0.0.1-",
    );
    let r = merge(&["0-of-3.json", "1-of-3.json", "old.json"]);
    assert_bad_input(&r, &["shard old.json", "written by ridesim 0.0.1-"]);
    edit(
        "fmt.json",
        "\"format\": \"ridesim-shard\"",
        "\"format\": \"something-else\"",
    );
    let r = merge(&["0-of-3.json", "1-of-3.json", "fmt.json"]);
    assert_bad_input(&r, &["shard fmt.json", "something-else"]);
    std::fs::write(dir.join("junk.json"), "this is not JSON").unwrap();
    let r = merge(&["0-of-3.json", "junk.json"]);
    assert_bad_input(&r, &["shard junk.json", "not a JSON document"]);
    std::fs::write(dir.join("cut.json"), &text[..text.len() / 2]).unwrap();
    let r = merge(&["0-of-3.json", "1-of-3.json", "cut.json"]);
    assert_bad_input(&r, &["shard cut.json", "truncated"]);
    // Edited settings no longer match their digest.
    edit("edited.json", "\"length_m\": 300.0", "\"length_m\": 301.0");
    let r = merge(&["0-of-3.json", "1-of-3.json", "edited.json"]);
    assert_bad_input(&r, &["shard edited.json", "digest"]);
    // A road digest that differs for the same road realisation.
    let s2: Value = serde_json::from_str(&text).unwrap();
    let digest = s2["runs"][0]["row"]["road_digest"]
        .as_str()
        .unwrap()
        .to_string();
    edit("road.json", &digest, "0123456789abcdef");
    let r = merge(&["0-of-3.json", "1-of-3.json", "road.json"]);
    // The edit changed the results: their digest says so first.
    assert_bad_input(&r, &["shard road.json", "results have digest"]);
    // With the results digest recomputed (a deliberate edit), the road digests disagree.
    let mut f = ridesim_sim::shard::ShardFile::from_json(&text, "2-of-3.json").unwrap();
    f.runs[0].row.road_digest = "0123456789abcdef".into();
    f.results_digest = ridesim_sim::shard::results_digest(&f.runs, &f.envelope_cells);
    std::fs::write(dir.join("road.json"), f.to_json().unwrap()).unwrap();
    let r = merge(&["0-of-3.json", "1-of-3.json", "road.json"]);
    // Shard 2's run (S9, seed 1) shares its realisation with shard 0's run 0 (S1, seed 1).
    assert_bad_input(
        &r,
        &[
            "shard road.json: run 2 (S9, class C, 60 km/h, seed 1, model paper) drove road digest 0123456789abcdef",
            "run 0 (S1, class C, 60 km/h, seed 1, model paper) in 0-of-3.json",
        ],
    );
    let r = merge(&["0-of-3.json", "1-of-3.json", "2-of-3.json", "--out", "-"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    let r = compare_in(&dir, &["merge", "0-of-3.json", "--out", "-"], &[]);
    assert_bad_input(&r, &["--out -"]);
    // Bad --shard values and a shard file that exists.
    for (bad, needle) in [
        ("4/4", "not below N = 4"),
        ("0/0", "at least 1"),
        ("x", "K/N"),
    ] {
        let r = compare_in(
            &dir,
            &strs(&with(&tiny, &["--shard", bad, "--out", "new.json"])),
            &[],
        );
        assert_bad_input(&r, &["--shard", needle]);
        assert!(!dir.join("new.json").exists());
    }
    let before = std::fs::read(dir.join("0-of-3.json")).unwrap();
    let r = compare_in(
        &dir,
        &strs(&with(&tiny, &["--shard", "0/3", "--out", "0-of-3.json"])),
        &[],
    );
    assert_bad_input(&r, &["0-of-3.json", "already exists", "--force"]);
    assert_eq!(std::fs::read(dir.join("0-of-3.json")).unwrap(), before);
    let r = compare_in(
        &dir,
        &strs(&with(
            &tiny,
            &["--shard", "0/3", "--mcap", "--out", "m.json"],
        )),
        &[],
    );
    assert_bad_input(&r, &["--mcap with --shard"]);
    // --force replaces a shard file, with the same content (deterministic).
    ok(compare_in(
        &dir,
        &strs(&with(
            &tiny,
            &["--shard", "0/3", "--out", "0-of-3.json", "--force", "-q"],
        )),
        &[],
    ));
    let after: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("0-of-3.json")).unwrap()).unwrap();
    let before: Value = serde_json::from_slice(&before).unwrap();
    assert_eq!(after["runs"], before["runs"]);
    assert_eq!(after["envelope_cells"], before["envelope_cells"]);
}
