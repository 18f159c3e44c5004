//! Hostile road input end to end (issue 12, the road part): bad or crafted road files and flags
//! given to `road generate`, `road analyze`, `drive --road` and `compare --road`. Every case
//! must fail cleanly: exit code 2, one line naming the field or the file, no panic, and nothing
//! created, modified or left behind in the scratch folder (listed, with every file's contents,
//! before and after).

use crate::util::{assert_bad_input, ridesim, scratch};
use ridesim_road::{CrgFormat, Iso8608Class, RoadSpec, generate};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Every entry under `dir` (recursively), with a file's contents (`None` for a folder).
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Option<Vec<u8>>> {
    let mut out = BTreeMap::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                out.insert(path.clone(), None);
                todo.push(path);
            } else {
                let bytes = std::fs::read(&path).unwrap();
                out.insert(path, Some(bytes));
            }
        }
    }
    out
}

fn s(p: &Path) -> String {
    p.to_str().unwrap().to_string()
}

/// The scratch folder with valid and hostile road files.
fn hostile_files() -> PathBuf {
    let dir = scratch("hostile_road");
    let w = |name: &str, bytes: &[u8]| std::fs::write(dir.join(name), bytes).unwrap();
    let spec = RoadSpec {
        length_m: 500.0,
        seed: 12,
        ..RoadSpec::class_preset(Iso8608Class::C)
    };
    let p = generate(&spec, 1.535).unwrap();
    let text = p.to_opencrg(1.535, CrgFormat::Text, &[]).unwrap();
    let binary = p.to_opencrg(1.535, CrgFormat::Binary, &[]).unwrap();
    w("good.csv", p.to_csv().as_bytes());
    w("good.crg", &text);
    // CSV.
    w(
        "nan.csv",
        b"s_m,left_m,right_m\n0,0,0\n0.05,NaN,0\n0.1,0,0\n",
    );
    w("one_row.csv", b"s_m,left_m,right_m\n0,0,0\n");
    w(
        "decreasing.csv",
        b"s_m,left_m,right_m\n0,0,0\n0.05,0,0\n0.02,0,0\n",
    );
    // Two rows claiming 10^7 rows' worth of road at 5 cm: one spacing of 500 km.
    w(
        "claims_1e7_rows.csv",
        b"s_m,left_m,right_m\n0,0,0\n500000,0,0\n",
    );
    w(
        "tiny_spacing.csv",
        b"s_m,left_m,right_m\n0,0,0\n1e-12,0,0\n",
    );
    w(
        "huge_height.csv",
        b"s_m,left_m,right_m\n0,1e308,0\n0.05,0,0\n",
    );
    w(
        "junk.csv",
        &(0..=255u8).cycle().take(3000).collect::<Vec<u8>>(),
    );
    w("empty.csv", b"");
    w(
        "control.csv",
        b"s_m,left_m,right_m\n0,0,0\n0.05,\x1b[2J,0\n",
    );
    std::fs::create_dir(dir.join("folder.csv")).unwrap();
    // OpenCRG: the 80 kB binary claiming 1e15 m, cut files, crafted headers.
    let set = |crg: &[u8], key: &str, value: &str| -> Vec<u8> {
        let t = String::from_utf8_lossy(crg).into_owned();
        let at = t.find(key).unwrap();
        let end = at + t[at..].find('\n').unwrap();
        let mut out = crg[..at].to_vec();
        out.extend_from_slice(format!("{key} = {value}").as_bytes());
        out.extend_from_slice(&crg[end..]);
        out
    };
    w(
        "end_1e15.crg",
        &set(&binary, "REFERENCE_LINE_END_U", "1e15"),
    );
    w("end_600.crg", &set(&binary, "REFERENCE_LINE_END_U", "600"));
    w("binary_cut.crg", &binary[..binary.len() / 2]);
    w("text_cut.crg", &text[..text.len() / 2]);
    w("text_1e15.crg", &set(&text, "REFERENCE_LINE_END_U", "1e15"));
    w(
        "increment_tiny.crg",
        &set(&text, "REFERENCE_LINE_INCREMENT", "1e-300"),
    );
    w(
        "many_sections.crg",
        b"$ROAD_CRG\nREFERENCE_LINE_END_U = 399999.99\nREFERENCE_LINE_INCREMENT = 0.01\n$\n\
          $KD_Definition\n#:KRBI\nD:long section 1,m\nD:long section 2,m\nD:long section 3,m\n$\n$$$$\n",
    );
    let mut inf = binary.clone();
    let data_at = inf.windows(5).position(|w| w == b"$$$$\n").unwrap() + 5;
    inf[data_at + 40..data_at + 44].copy_from_slice(&f32::INFINITY.to_be_bytes());
    w("inf_height.crg", &inf);
    w(
        "junk.crg",
        &(0..=255u8).rev().cycle().take(5000).collect::<Vec<u8>>(),
    );
    w("empty.crg", b"");
    // Issue 27: binary data one byte short (the cut falls in the last block's NaN padding),
    // a reference line that ends before it starts (text and binary).
    w("binary_short1.crg", &binary[..binary.len() - 1]);
    w(
        "binary_short1_in_records.crg",
        &binary[..binary.len() - 80 - 1],
    );
    let start_600 = |crg: &[u8]| set(crg, "REFERENCE_LINE_START_U", "600");
    w("text_end_before_start.crg", &start_600(&text));
    w("binary_end_before_start.crg", &start_600(&binary));
    // A lone-CR CSV with a bad value on its last line (line 10003: header, 10001 rows).
    let mut cr = p.to_csv().replace('\n', "\r");
    cr.push_str("600,x,0\r");
    w("cr_bad_last_line.csv", cr.as_bytes());
    // Road specs.
    w("gd_1e308.json", br#"{"gd_n0_m3": 1e308}"#);
    w("dx_tiny.json", br#"{"class": "C", "dx_m": 1e-300}"#);
    w("length_huge.json", br#"{"class": "C", "length_m": 1e308}"#);
    w(
        "envelope_huge.json",
        br#"{"class": "C", "enveloping_length_m": 1e308}"#,
    );
    w("waviness_nan.json", br#"{"class": "C", "waviness": NaN}"#);
    w("number_overflow.json", br#"{"class": "C", "dx_m": 1e999}"#);
    w(
        "control_key.json",
        b"{\"class\": \"C\", \"x\\u001b[2J\\ny\": 1}",
    );
    w("empty.json", b"");
    w("junk.json", &[0xff, 0xfe, 0x00, 0x7b]);
    // 100 overlapping 5 cm potholes: a 5 m hole; two 0.6 m steps up: 1.2 m.
    let potholes: Vec<String> = (0..100)
        .map(|i| {
            format!(
                r#"{{"type": "pothole", "at_m": {}, "depth_m": 0.05, "length_m": 0.5}}"#,
                10.0 + 0.001 * i as f64
            )
        })
        .collect();
    w(
        "potholes_100.json",
        format!(
            r#"{{"class": "smooth", "length_m": 100, "events": [{}]}}"#,
            potholes.join(", ")
        )
        .as_bytes(),
    );
    w(
        "steps_1_2.json",
        br#"{"class": "C", "length_m": 100, "events": [{"type": "step", "at_m": 5, "height_m": 0.6}, {"type": "step", "at_m": 50, "height_m": 0.6, "tracks": "left"}]}"#,
    );
    dir
}

/// One hostile run: exit 2, one line with every needle, no panic, the folder unchanged.
fn refuse(dir: &Path, args: &[String], needles: &[&str]) {
    let before = snapshot(dir);
    let argv: Vec<&str> = args.iter().map(String::as_str).collect();
    let run = ridesim(&argv);
    assert_bad_input(&run, needles);
    assert!(
        !run.stderr.chars().any(|c| c.is_control() && c != '\n'),
        "{argv:?}: raw control characters in {:?}",
        run.stderr
    );
    assert!(
        run.stderr.len() < 600,
        "{argv:?}: message too long: {}",
        run.stderr
    );
    let after = snapshot(dir);
    assert_eq!(
        before.keys().collect::<Vec<_>>(),
        after.keys().collect::<Vec<_>>(),
        "{argv:?} created or removed files"
    );
    for (path, contents) in &before {
        assert!(
            after[path] == *contents,
            "{argv:?} modified {}",
            path.display()
        );
    }
}

fn args(list: &[&str]) -> Vec<String> {
    list.iter().map(|a| a.to_string()).collect()
}

#[test]
fn hostile_road_files_and_flags_fail_cleanly() {
    let dir = hostile_files();
    let f = |name: &str| s(&dir.join(name));
    let out_csv = f("out.csv");
    let out_crg = f("out.crg");
    let report = f("report");
    let summary = f("summary.json");
    let mut cases: Vec<(Vec<String>, Vec<&str>)> = Vec::new();
    // `road generate`: flags.
    for (flag, value, needles) in [
        ("--gd-n0-m3", "1e308", vec!["gd_n0_m3", "<= 1 m^3", "1e308"]),
        ("--gd-n0-m3", "NaN", vec!["gd-n0-m3", "NaN"]),
        ("--gd-n0-m3=-1e-4", "", vec!["gd-n0-m3", "-0.0001"]),
        ("--waviness", "1e308", vec!["waviness", "1e308"]),
        ("--dx-m", "1e-300", vec!["dx_m", "1e-300 m"]),
        ("--dx-m", "1e300", vec!["dx_m", "1e300 m"]),
        ("--length-m", "1e308", vec!["length_m", "1e308 m"]),
        (
            "--n-max-cycles-per-m",
            "1e308",
            vec!["n_max_cycles_per_m", "Nyquist", "1e308"],
        ),
        (
            "--n-min-cycles-per-m",
            "1e-300",
            vec!["n_min_cycles_per_m", "1e-300"],
        ),
        (
            "--enveloping-length-m",
            "1e308",
            vec!["enveloping_length_m", "<= 10 m", "1e308 m"],
        ),
        ("--track-m", "NaN", vec!["--track-m", "NaN"]),
        (
            "--track-m",
            "1e308",
            vec!["--track-m", "[0.1, 10] m", "1e308 m"],
        ),
        (
            "--track-m",
            "0.01",
            vec!["--track-m", "[0.1, 10] m", "0.01 m"],
        ),
        ("--seed", "1e308", vec!["--seed", "`1e308`"]),
        ("--class", "\u{1b}[2J", vec!["road class `\\u{1b}[2J`"]),
    ] {
        let mut argv = args(&["road", "generate", flag, value, "--out", &out_csv]);
        argv.retain(|a| !a.is_empty());
        cases.push((argv, needles));
    }
    // `road generate --road`: hostile specs, profiles given as specs, missing files.
    for (name, needles) in [
        ("gd_1e308.json", vec!["gd_1e308.json", "gd_n0_m3", "1e308"]),
        ("dx_tiny.json", vec!["dx_m", "1e-300"]),
        ("length_huge.json", vec!["length_m", "1e308"]),
        ("envelope_huge.json", vec!["enveloping_length_m", "1e308"]),
        ("waviness_nan.json", vec!["waviness_nan.json", "line 1"]),
        (
            "number_overflow.json",
            vec!["number_overflow.json", "out of range"],
        ),
        (
            "control_key.json",
            vec!["control_key.json", "unknown field", "\\u{1b}"],
        ),
        ("empty.json", vec!["empty.json", "EOF"]),
        ("junk.json", vec!["junk.json"]),
        ("missing.json", vec!["missing.json"]),
        ("good.csv", vec!["good.csv", "is a profile"]),
        (
            "potholes_100.json",
            vec![
                "potholes_100.json",
                "events summed on the left track at s = 10.",
                "100 events overlap there",
                "within ±1 m",
                "got -5 m",
            ],
        ),
        (
            "steps_1_2.json",
            vec![
                "steps_1_2.json",
                "on the left track at s = 50.05 m",
                "got 1.2 m",
            ],
        ),
    ] {
        cases.push((
            args(&["road", "generate", "--road", &f(name), "--out", &out_crg]),
            needles,
        ));
    }
    // `road analyze`: hostile profiles.
    let profiles: Vec<(&str, Vec<&str>)> = vec![
        ("nan.csv", vec!["nan.csv", "line 3", "left_m", "`NaN`"]),
        ("one_row.csv", vec!["one_row.csv", "at least 2 data rows"]),
        (
            "decreasing.csv",
            vec!["decreasing.csv", "line 4", "s_m must increase"],
        ),
        (
            "claims_1e7_rows.csv",
            vec!["claims_1e7_rows.csv", "spacing", "500000 m"],
        ),
        (
            "tiny_spacing.csv",
            vec!["tiny_spacing.csv", "dx_m = 1e-12 m"],
        ),
        (
            "huge_height.csv",
            vec!["huge_height.csv", "left_m", "1e308"],
        ),
        ("junk.csv", vec!["junk.csv"]),
        ("empty.csv", vec!["empty.csv", "empty file"]),
        ("control.csv", vec!["control.csv", "\\u{1b}[2J"]),
        ("folder.csv", vec!["folder.csv"]),
        ("missing.csv", vec!["missing.csv"]),
        (
            "end_1e15.crg",
            vec![
                "end_1e15.crg",
                "REFERENCE_LINE_END_U = 1e15 m",
                "limit 50000000",
            ],
        ),
        (
            "end_600.crg",
            vec![
                "end_600.crg",
                "data ends after 10010 of 12001 cross sections",
            ],
        ),
        ("binary_cut.crg", vec!["binary_cut.crg", "data ends after"]),
        (
            "text_cut.crg",
            vec!["text_cut.crg", "data ends after", "of 10001 cross sections"],
        ),
        (
            "text_1e15.crg",
            vec!["text_1e15.crg", "REFERENCE_LINE_END_U = 1e15 m"],
        ),
        (
            "increment_tiny.crg",
            vec!["increment_tiny.crg", "REFERENCE_LINE_INCREMENT", "1e-300"],
        ),
        (
            "many_sections.crg",
            vec!["many_sections.crg", "3 long sections", "limit 100000000"],
        ),
        (
            "inf_height.crg",
            vec!["inf_height.crg", "no OpenCRG height"],
        ),
        ("junk.crg", vec!["junk.crg", "OpenCRG"]),
        ("empty.crg", vec!["empty.crg", "OpenCRG"]),
        ("folder.crg", vec!["folder.crg"]),
        (
            "binary_short1.crg",
            vec![
                "binary_short1.crg",
                "binary data is cut short: 80079 bytes, not a whole number of 80-byte blocks",
            ],
        ),
        (
            "binary_short1_in_records.crg",
            vec![
                "binary_short1_in_records.crg",
                "data ends after 9999 of 10001",
            ],
        ),
        (
            "text_end_before_start.crg",
            vec![
                "text_end_before_start.crg",
                "REFERENCE_LINE_END_U = 500 m is before REFERENCE_LINE_START_U = 600 m",
            ],
        ),
        (
            "binary_end_before_start.crg",
            vec![
                "binary_end_before_start.crg",
                "is before REFERENCE_LINE_START_U",
            ],
        ),
        (
            "cr_bad_last_line.csv",
            vec!["cr_bad_last_line.csv", "line 10003", "left_m", "`x`"],
        ),
    ];
    std::fs::create_dir(dir.join("folder.crg")).unwrap();
    for (name, needles) in &profiles {
        cases.push((args(&["road", "analyze", &f(name)]), needles.clone()));
    }
    // `drive --road` and `compare --road` read the same files through the sim crate.
    for (name, needles) in profiles.iter().step_by(2) {
        cases.push((
            args(&["drive", "--road", &f(name), "--summary-json", &summary]),
            needles.clone(),
        ));
    }
    for (name, needles) in profiles.iter().skip(1).step_by(2) {
        cases.push((
            args(&[
                "compare",
                "--road",
                &f(name),
                "--scenarios",
                "1",
                "--out",
                &report,
            ]),
            needles.clone(),
        ));
    }
    for name in ["gd_1e308.json", "length_huge.json"] {
        cases.push((
            args(&["drive", "--road", &f(name), "--summary-json", &summary]),
            vec![name],
        ));
        cases.push((
            args(&[
                "compare",
                "--road",
                &f(name),
                "--scenarios",
                "1",
                "--out",
                &report,
            ]),
            vec![name],
        ));
    }
    cases.push((
        args(&["drive", "--gd-n0-m3", "1e308", "--summary-json", &summary]),
        vec!["gd_n0_m3", "1e308"],
    ));
    cases.push((
        args(&["drive", "--road", &f("good.csv"), "--dx-m", "1e-300"]),
        vec!["good.csv", "do not apply"],
    ));
    // `road analyze --track-m` (the reference coherence once printed NaN with exit 0, and picks
    // an OpenCRG file's wheel paths).
    for (file, value) in [
        ("good.csv", "1e308"),
        ("good.csv", "inf"),
        ("good.crg", "1e308"),
        ("good.csv", "-1.5"),
    ] {
        cases.push((
            args(&["road", "analyze", &f(file), "--track-m", value]),
            vec!["--track-m must be in [0.1, 10] m", " m"],
        ));
    }
    for name in ["potholes_100.json", "steps_1_2.json"] {
        cases.push((
            args(&["drive", "--road", &f(name), "--summary-json", &summary]),
            vec![name, "events summed on the left track"],
        ));
    }
    assert!(cases.len() >= 30, "{}", cases.len());
    // Every case runs; the failures are reported together.
    let mut failed = Vec::new();
    for (argv, needles) in &cases {
        let r = std::panic::catch_unwind(|| refuse(&dir, argv, needles));
        if r.is_err() {
            failed.push(argv.join(" "));
        }
    }
    assert!(
        failed.is_empty(),
        "{} of {} cases failed: {failed:#?}",
        failed.len(),
        cases.len()
    );
}

#[test]
fn generate_defaults_to_class_c_and_survives_a_closed_stdout() {
    let dir = scratch("hostile_road_stdout");
    let out = dir.join("c.csv");
    // No road named: class C (as the help says), byte for byte the same as --class C.
    let run = ridesim(&["road", "generate", "--length-m", "100", "--out", &s(&out)]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(run.stderr.contains("class C"), "{}", run.stderr);
    let implicit = std::fs::read(&out).unwrap();
    let explicit = dir.join("explicit.csv");
    let run = ridesim(&[
        "road",
        "generate",
        "--class",
        "C",
        "--length-m",
        "100",
        "--out",
        &s(&explicit),
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert_eq!(implicit, std::fs::read(&explicit).unwrap());
    // --gd-n0-m3 and --road still name the road.
    let run = ridesim(&[
        "road",
        "generate",
        "--gd-n0-m3",
        "4e-4",
        "--length-m",
        "100",
        "--out",
        &s(&out),
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(run.stderr.contains("Gd(n0) = 4.0000e-4"), "{}", run.stderr);
    // A closed stdout: the file is written, no panic, success.
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let piped = dir.join("piped.crg");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_ridesim"))
        .args(["road", "generate", "--length-m", "100", "--out", &s(&piped)])
        .stdout(writer)
        .stderr(std::process::Stdio::piped())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&status.stderr);
    assert!(status.status.success(), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(piped.exists());
    // `road analyze` writes its table to a closed stdout the same way.
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_ridesim"))
        .args(["road", "analyze", &s(&explicit)])
        .stdout(writer)
        .stderr(std::process::Stdio::piped())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&status.stderr);
    assert!(
        status.status.success() && !stderr.contains("panicked"),
        "{stderr}"
    );
}

#[test]
fn an_output_is_never_one_of_the_inputs() {
    let dir = crate::util::scratch("hostile_road_output_is_input");
    let csv = dir.join("p.csv");
    let spec = dir.join("spec.json");
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("roads/iso8608-c.json"),
        &spec,
    )
    .unwrap();
    let run = crate::util::ridesim(&["road", "generate", "--length-m", "300", "--out", &s(&csv)]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let before = snapshot(&dir);
    refuse(
        &dir,
        &args(&["road", "analyze", &s(&csv), "--psd-out", &s(&csv)]),
        &["is the input", "p.csv"],
    );
    refuse(
        &dir,
        &args(&["road", "analyze", &s(&csv), "--plot", &s(&csv)]),
        &["is the input"],
    );
    refuse(
        &dir,
        &args(&["road", "generate", "--road", &s(&spec), "--out", &s(&spec)]),
        &["is the input", "spec.json"],
    );
    assert_eq!(before, snapshot(&dir), "nothing changed");
}

#[test]
fn lone_cr_line_endings_read_like_lf() {
    // `tr '\n' '\r' < g.csv > cr.csv; ridesim road analyze cr.csv` (classic Mac OS endings):
    // the same analysis as the LF file, and CRLF too; a comment line works in all three.
    let dir = scratch("hostile_road_cr");
    let spec = RoadSpec {
        length_m: 1000.0,
        seed: 5,
        ..RoadSpec::class_preset(Iso8608Class::C)
    };
    let csv = format!("# a comment\n{}", generate(&spec, 1.535).unwrap().to_csv());
    let mut reports = Vec::new();
    for (name, text) in [
        ("lf.csv", csv.clone()),
        ("cr.csv", csv.replace('\n', "\r")),
        ("crlf.csv", csv.replace('\n', "\r\n")),
    ] {
        let path = dir.join(name);
        std::fs::write(&path, &text).unwrap();
        let run = ridesim(&["road", "analyze", &s(&path), "--format", "json"]);
        assert_eq!(run.code, 0, "{name}: {}", run.stderr);
        reports.push(run.stdout);
    }
    assert!(reports[0].contains("\"samples\": 20001"), "{}", reports[0]);
    assert_eq!(reports[0], reports[1], "CR");
    assert_eq!(reports[0], reports[2], "CRLF");
}
