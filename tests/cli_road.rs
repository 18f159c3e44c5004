//! `ridesim road generate` / `ridesim road analyze` end to end through the built binary: the
//! issue's "done when" (generate class C, analyse it back as class C with the right Gd(n0) and
//! coherence), output formats, determinism, plots, and bad input (exit 2, one line).

use crate::util::{assert_bad_input, ridesim, scratch};

fn s(p: &std::path::Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn generate_class_c_then_analyze_says_class_c() {
    let dir = scratch("cli_road_c");
    let csv = dir.join("c.csv");
    let run = ridesim(&["road", "generate", "--class", "C", "--out", s(&csv)]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(run.stderr.contains("class C"), "{}", run.stderr);
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.starts_with("s_m,left_m,right_m\n0,"));
    assert_eq!(text.lines().count(), 1 + 40_001); // 2000 m at 0.05 m
    let run = ridesim(&["road", "analyze", s(&csv)]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(
        run.stdout.contains("Estimated ISO 8608 class: C"),
        "{}",
        run.stdout
    );
    for needle in ["IRI [m/km]", "coherency", "waviness", "RMS in the fit band"] {
        assert!(
            run.stdout.contains(needle),
            "lacks {needle}: {}",
            run.stdout
        );
    }
    // The JSON form: Gd(n0) within ±10 % of 256e-6 m³, w within ±0.1, IRI near 8.7 m/km, and
    // the coherency tracking the isotropic reference in the well-resolved bands.
    let svg = dir.join("c.svg");
    let psd = dir.join("psd.csv");
    let run = ridesim(&[
        "road",
        "analyze",
        s(&csv),
        "--format",
        "json",
        "--plot",
        s(&svg),
        "--psd-out",
        s(&psd),
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let v: serde_json::Value = serde_json::from_str(&run.stdout).unwrap();
    assert_eq!(v["class"], "C");
    let gd = v["gd_n0_m3"].as_f64().unwrap();
    assert!((gd / 256e-6 - 1.0).abs() < 0.1, "{gd}");
    for side in ["left", "right"] {
        let w = v[side]["free_waviness"].as_f64().unwrap();
        assert!((w - 2.0).abs() < 0.1, "{side} w {w}");
        let iri = v[&format!("iri_{side}_m_per_km")].as_f64().unwrap();
        assert!((iri / 8.69 - 1.0).abs() < 0.15, "{side} IRI {iri}");
    }
    let bands = v["coherence"].as_array().unwrap();
    let reference = v["reference_coherency"].as_array().unwrap();
    assert_eq!(bands.len(), 8);
    for (b, r) in bands.iter().zip(reference) {
        let (est, want) = (b["coherency"].as_f64().unwrap(), r.as_f64().unwrap());
        assert!(
            (est - want).abs() < 0.2,
            "band {}: {est} vs {want}",
            b["centre_cycles_per_m"]
        );
    }
    let table = std::fs::read_to_string(&psd).unwrap();
    assert!(
        table.starts_with("n_cycles_per_m,left_m3,right_m3,cross_re_m3,cross_im_m3,coherency\n")
    );
    assert_eq!(table.lines().count(), 1 + 2049);
    let plot = std::fs::read_to_string(&svg).unwrap();
    assert!(
        plot.starts_with("<svg")
            && plot.contains("ISO 8608")
            && plot.lines().any(|l| l.trim() == "C")
    );
}

#[test]
fn same_seed_same_bytes_and_flags_override_the_file() {
    let dir = scratch("cli_road_seed");
    let roads = concat!(env!("CARGO_MANIFEST_DIR"), "/roads/iso8608-b.json");
    let gen_ = |name: &str, extra: &[&str]| {
        let out = dir.join(name);
        let mut args = vec!["road", "generate", "--road", roads, "--length-m", "300"];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["--out", s(&out)]);
        let run = ridesim(&args);
        assert_eq!(run.code, 0, "{}", run.stderr);
        std::fs::read(out).unwrap()
    };
    let a = gen_("a.csv", &[]);
    let b = gen_("b.csv", &[]);
    let c = gen_("c.csv", &["--seed", "12"]);
    assert_eq!(a, b);
    assert_ne!(a, c);
    assert_eq!(String::from_utf8(a).unwrap().lines().count(), 1 + 6001);
    // Coherence `full` makes the two tracks identical.
    let f = String::from_utf8(gen_("f.csv", &["--coherence", "full"])).unwrap();
    assert!(f.lines().skip(1).all(|l| {
        let v: Vec<&str> = l.split(',').collect();
        v[1] == v[2]
    }));
}

#[test]
fn opencrg_text_and_binary() {
    let dir = scratch("cli_road_crg");
    let crg = dir.join("d.crg");
    let run = ridesim(&[
        "road",
        "generate",
        "--class",
        "d",
        "--length-m",
        "50",
        "--track-m",
        "1.5",
        "--out",
        s(&crg),
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let text = std::fs::read_to_string(&crg).unwrap();
    assert!(
        text.starts_with("$CT\n")
            && text.contains("#:LRFI")
            && text.contains("LONG_SECTION_V_LEFT      = 0.75")
    );
    assert!(
        text.lines().all(|l| l.len() <= 72),
        "header or record longer than 72 characters"
    );
    // `analyze` reads OpenCRG too (the wheel paths are the two long sections).
    let run = ridesim(&["road", "analyze", s(&crg), "--format", "json"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let v: serde_json::Value = serde_json::from_str(&run.stdout).unwrap();
    assert_eq!(v["samples"], 1001);
    let run = ridesim(&["road", "analyze", s(&crg), "--track-m", "4"]);
    assert_bad_input(&run, &["d.crg", "outside the OpenCRG grid"]);
    let bin = dir.join("d.bin");
    let run = ridesim(&[
        "road",
        "generate",
        "--class",
        "D",
        "--length-m",
        "50",
        "--format",
        "crg-binary",
        "--out",
        s(&bin),
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let bytes = std::fs::read(&bin).unwrap();
    let start = bytes.windows(5).position(|w| w == b"$$$$\n").unwrap() + 5;
    assert_eq!((bytes.len() - start) % 80, 0);
    assert!(bytes.len() - start >= 1001 * 8);
}

#[test]
fn bad_input_is_one_line_exit_2() {
    let dir = scratch("cli_road_bad");
    let out = dir.join("x.csv");
    let o = s(&out);
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (
            vec!["--class", "Z"],
            vec!["unknown ISO 8608 road class `Z`"],
        ),
        (
            vec!["--class", "C", "--dx-m", "0"],
            vec!["--dx-m must be > 0 m", "got 0 m"],
        ),
        (
            vec!["--class", "C", "--length-m", "-5"],
            vec!["--length-m must be > 0 m", "-5 m"],
        ),
        (
            vec!["--class", "C", "--n-min-cycles-per-m", "3"],
            vec!["n_min_cycles_per_m must be < n_max_cycles_per_m"],
        ),
        (
            vec!["--class", "C", "--dx-m", "0.5"],
            vec!["n_max_cycles_per_m", "Nyquist", "2.83 cycles/m"],
        ),
        (
            vec!["--class", "C", "--seed", "1.5"],
            vec!["--seed must be an integer", "`1.5`"],
        ),
        (
            vec!["--class", "C", "--seed", "-2"],
            vec!["--seed must be an integer", "`-2`"],
        ),
        (
            vec!["--class", "C", "--coherence", "iso"],
            vec!["unknown coherence model `iso`"],
        ),
        (
            vec!["--class", "C", "--track-m", "0"],
            vec!["--track-m must be in [0.1, 10] m", "got 0 m"],
        ),
    ];
    for (extra, needles) in cases {
        let mut args = vec!["road", "generate"];
        args.extend_from_slice(&extra);
        args.extend_from_slice(&["--out", o]);
        assert_bad_input(&ridesim(&args), &needles);
    }
    assert_bad_input(
        &ridesim(&[
            "road",
            "generate",
            "--class",
            "C",
            "--out",
            s(&dir.join("x.txt")),
        ]),
        &["cannot tell the format", "x.txt"],
    );
    let bad_file = dir.join("bad.json");
    std::fs::write(&bad_file, r#"{"class": "C", "seed": 2.5}"#).unwrap();
    assert_bad_input(
        &ridesim(&["road", "generate", "--road", s(&bad_file), "--out", o]),
        &["bad.json", "seed must be an integer", "2.5"],
    );
    assert!(!out.exists(), "no output on bad input");
    for (text, needles) in [
        ("s_m,left_m\n0,1\n0.1,2\n", vec!["missing column `right_m`"]),
        (
            "s_m,left_m,right_m\n0,1,2\n0.1,abc,2\n",
            vec!["line 3", "`left_m` is not a finite number: `abc`"],
        ),
        (
            "s_m,left_m,right_m\n0,1,2\n0.1,1,2\n0.3,1,2\n",
            vec!["non-uniform spacing"],
        ),
        (
            "s_m,left_m,right_m\n0,1,2\n0.1,1\n",
            vec!["expected 3 fields"],
        ),
    ] {
        let f = dir.join("p.csv");
        std::fs::write(&f, text).unwrap();
        let mut n = needles.clone();
        n.push("p.csv");
        assert_bad_input(&ridesim(&["road", "analyze", s(&f)]), &n);
    }
    assert_bad_input(
        &ridesim(&["road", "analyze", s(&dir.join("missing.csv"))]),
        &["missing.csv"],
    );
    assert_bad_input(
        &ridesim(&["road", "analyze", "x.csv", "--coherence", "bogus"]),
        &["unknown coherence model `bogus`"],
    );
}
