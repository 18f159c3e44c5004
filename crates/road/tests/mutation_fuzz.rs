//! Seeded, bounded mutation fuzzing of every input the road crate reads: road spec JSON, CSV
//! profiles and OpenCRG text and binary files. Valid files written by the crate are mutated
//! with a fixed-seed PRNG (bit flips, inserted and deleted bytes, truncation, duplicated
//! ranges, numbers replaced by extreme values such as `1e308`, `-0` or `NaN`), and every
//! mutant must be read without a panic: either a one-line error, or a profile with finite
//! heights and sizes within the crate's limits.
//!
//! This is what CI runs (a few seconds with `--release`). The same readers are also a
//! cargo-fuzz target, `fuzz/fuzz_targets/road_inputs.rs`, for open-ended runs on a machine with
//! a nightly toolchain.

use ridesim_road::{
    AnalysisOptions, CrgFormat, Iso8608Class, MAX_ABS_HEIGHT_M, MAX_DX_M, MAX_READ_SAMPLES,
    MIN_DX_M, RoadSpec, TwoTrackProfile, analyze, generate, record_len,
};
use std::panic::{AssertUnwindSafe, catch_unwind};

/// SplitMix64: a small, fixed PRNG so that every run mutates the same way.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }
}

/// Values that break naive readers.
const EXTREMES: &[&str] = &[
    "1e308",
    "-1e308",
    "1e309",
    "-0",
    "NaN",
    "nan",
    "inf",
    "-inf",
    "1e-308",
    "5e-324",
    "0",
    "-1",
    "1e15",
    "1e-15",
    "18446744073709551616",
    "99999999999999999999",
    "",
    "\"x\"",
    "null",
    "\u{1b}[31m",
    "\n",
    "\r",
    ",",
    "$$$$",
    "D:long section 3,m",
    "REFERENCE_LINE_END_U = 1e15",
    "REFERENCE_LINE_INCREMENT = 1e-300",
];

/// Byte ranges of the numbers in `b` (digits with sign, point and exponent).
fn numbers(b: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if b[i].is_ascii_digit() {
            let mut s = i;
            if s > 0 && matches!(b[s - 1], b'-' | b'+' | b'.') {
                s -= 1;
            }
            let mut e = i;
            while e < b.len()
                && (b[e].is_ascii_digit() || matches!(b[e], b'.' | b'e' | b'E' | b'-' | b'+'))
            {
                e += 1;
            }
            out.push((s, e));
            i = e;
        } else {
            i += 1;
        }
    }
    out
}

/// One to four random mutations of `input`.
fn mutate(rng: &mut Rng, input: &[u8]) -> Vec<u8> {
    let mut b = input.to_vec();
    for _ in 0..1 + rng.below(4) {
        match rng.below(8) {
            0 if !b.is_empty() => {
                let i = rng.below(b.len());
                b[i] ^= 1 << rng.below(8);
            }
            1 => {
                let i = rng.below(b.len() + 1);
                let n = 1 + rng.below(8);
                let junk: Vec<u8> = (0..n).map(|_| rng.next() as u8).collect();
                b.splice(i..i, junk);
            }
            2 if !b.is_empty() => {
                let i = rng.below(b.len());
                let n = 1 + rng.below(64.min(b.len() - i));
                b.drain(i..i + n);
            }
            3 => {
                let i = rng.below(b.len() + 1);
                b.truncate(i);
            }
            4 | 5 => {
                let nums = numbers(&b);
                if !nums.is_empty() {
                    let (s, e) = nums[rng.below(nums.len())];
                    let v = EXTREMES[rng.below(EXTREMES.len())];
                    b.splice(s..e, v.bytes());
                }
            }
            6 if !b.is_empty() => {
                let i = rng.below(b.len());
                let n = 1 + rng.below(200.min(b.len() - i));
                let chunk = b[i..i + n].to_vec();
                let at = rng.below(b.len() + 1);
                b.splice(at..at, chunk);
            }
            7 => {
                let i = rng.below(b.len() + 1);
                let v = EXTREMES[rng.below(EXTREMES.len())];
                b.splice(i..i, v.bytes());
            }
            _ => {}
        }
    }
    b
}

/// Only numbers replaced (by extremes or by the same number scaled by 10^±k): the structure
/// stays valid, so the values reach the range checks and the generator.
fn mutate_numbers(rng: &mut Rng, input: &[u8]) -> Vec<u8> {
    let mut b = input.to_vec();
    for _ in 0..1 + rng.below(2) {
        let nums = numbers(&b);
        if nums.is_empty() {
            break;
        }
        let (s, e) = nums[rng.below(nums.len())];
        let old = String::from_utf8_lossy(&b[s..e]).into_owned();
        let new = if rng.below(2) == 0 {
            EXTREMES[rng.below(11)].to_string()
        } else {
            format!("{old}e{}", rng.below(21) as i64 - 10)
        };
        b.splice(s..e, new.into_bytes());
    }
    b
}

/// A binary mutation that keeps the header: one of the f32 values becomes NaN, ±inf or huge.
fn mutate_values(rng: &mut Rng, input: &[u8], data_at: usize) -> Vec<u8> {
    let mut b = input.to_vec();
    let values = (b.len() - data_at) / 4;
    for _ in 0..1 + rng.below(3) {
        let i = data_at + 4 * rng.below(values);
        let v = [f32::NAN, f32::INFINITY, -f32::INFINITY, f32::MAX, 1e5, -0.0][rng.below(6)];
        b[i..i + 4].copy_from_slice(&v.to_be_bytes());
    }
    b
}

fn check_profile(p: &TwoTrackProfile, input: &[u8]) {
    let shown = String::from_utf8_lossy(&input[..input.len().min(400)]).into_owned();
    assert!(
        (2..=MAX_READ_SAMPLES).contains(&p.len()) && p.left_m.len() == p.right_m.len(),
        "size {} / {} from {shown:?}",
        p.left_m.len(),
        p.right_m.len()
    );
    assert!(
        (MIN_DX_M..=MAX_DX_M).contains(&p.dx_m),
        "dx {} from {shown:?}",
        p.dx_m
    );
    assert!(
        p.left_m
            .iter()
            .chain(&p.right_m)
            .all(|z| z.is_finite() && z.abs() <= MAX_ABS_HEIGHT_M),
        "heights from {shown:?}"
    );
    // Analysing any accepted profile must not panic either (errors are fine).
    if p.len() <= 100_000 {
        let _ = analyze(p, &AnalysisOptions::default());
    }
}

fn check_error(e: &ridesim_road::RoadError, input: &[u8]) {
    let m = e.to_string();
    assert!(
        !m.chars().any(char::is_control) && m.len() < 2000,
        "error is not one clean line: {m:?} from {:?}",
        String::from_utf8_lossy(&input[..input.len().min(400)])
    );
}

/// Runs `f` on every mutant, reporting the mutant on a panic; both outcomes (accepted and
/// refused) must occur, so that the mutations reach past the first check.
fn run(
    name: &str,
    seed: u64,
    cases: usize,
    valid: &[u8],
    mut f: impl FnMut(&[u8]) -> bool,
    mut m: impl FnMut(&mut Rng, &[u8]) -> Vec<u8>,
) {
    let mut rng = Rng(seed);
    let mut accepted = 0;
    for case in 0..cases {
        let input = m(&mut rng, valid);
        match catch_unwind(AssertUnwindSafe(|| f(&input))) {
            Ok(ok) => accepted += usize::from(ok),
            Err(_) => panic!(
                "{name}: case {case} (seed {seed}) panicked on {:?}",
                String::from_utf8_lossy(&input[..input.len().min(600)])
            ),
        }
    }
    assert!(
        accepted > cases / 200 && accepted < cases,
        "{name}: {accepted} of {cases} mutants accepted"
    );
}

fn small_profile() -> TwoTrackProfile {
    let spec = RoadSpec {
        length_m: 20.0,
        dx_m: 0.1,
        seed: 5,
        ..RoadSpec::class_preset(Iso8608Class::D)
    };
    generate(&spec, 1.5).unwrap()
}

/// Reads a mutant spec (and generates it when cheap); whether it was accepted.
fn read_spec(input: &[u8]) -> bool {
    let text = String::from_utf8_lossy(input);
    match RoadSpec::from_json(&text, "mutant.json") {
        Ok(spec) => {
            spec.validate().unwrap();
            // Generate only what stays cheap; the size limits themselves are unit-tested.
            if record_len(&spec) <= 1 << 15 && spec.samples() <= 1 << 15 {
                match generate(&spec, 1.5) {
                    Ok(p) => check_profile(&p, input),
                    Err(e) => check_error(&e, input),
                }
            }
            true
        }
        Err(e) => {
            check_error(&e, input);
            false
        }
    }
}

/// Reads a mutant CSV profile; whether it was accepted.
fn read_csv(input: &[u8]) -> bool {
    match TwoTrackProfile::from_csv(&String::from_utf8_lossy(input), "mutant.csv") {
        Ok(p) => {
            check_profile(&p, input);
            true
        }
        Err(e) => {
            check_error(&e, input);
            false
        }
    }
}

/// Reads a mutant OpenCRG road with and without a track width; whether either was accepted.
fn read_crg(input: &[u8]) -> bool {
    let mut accepted = false;
    for track in [None, Some(1.5)] {
        match TwoTrackProfile::from_opencrg(input, "mutant.crg", track) {
            Ok(p) => {
                check_profile(&p, input);
                accepted = true;
            }
            Err(e) => check_error(&e, input),
        }
    }
    accepted
}

#[test]
fn mutated_road_specs_never_panic() {
    let mut spec = RoadSpec::class_preset(Iso8608Class::C);
    spec.length_m = 200.0;
    let a = serde_json::to_string_pretty(&spec).unwrap();
    let b = r#"{"gd_n0_m3": 4e-4, "waviness": 2.3, "n_min_cycles_per_m": 0.05, "n_max_cycles_per_m": 4, "dx_m": 0.02, "length_m": 100, "seed": 7, "coherence": "ammon", "amplitudes": "deterministic", "enveloping_length_m": 0.2}"#;
    run("spec A", 1, 3000, a.as_bytes(), read_spec, mutate);
    run("spec B", 2, 3000, b.as_bytes(), read_spec, mutate);
    run(
        "spec B numbers",
        8,
        1500,
        b.as_bytes(),
        read_spec,
        mutate_numbers,
    );
    // Road events (issue 11), on a smooth and on a random road.
    let c = r#"{"class": "smooth", "length_m": 60, "dx_m": 0.02, "events": [{"type": "bump", "at_m": 5, "height_m": 0.05, "length_m": 0.5, "tracks": "both"}, {"type": "trapezoid", "at_m": 10, "height_m": 0.075, "ramp_length_m": 0.9, "plateau_length_m": 2}, {"type": "pothole", "at_m": 20, "depth_m": 0.06, "length_m": 0.4, "tracks": "left"}, {"type": "step", "at_m": 30, "height_m": -0.02, "tracks": "right"}, {"type": "cleat", "at_m": 40, "height_m": 0.02, "length_m": 0.1}]}"#;
    let d = r#"{"class": "B", "length_m": 200, "seed": 3, "events": [{"type": "pothole", "at_m": 100, "depth_m": 0.05, "length_m": 0.5, "tracks": "right"}]}"#;
    run("spec C events", 10, 3000, c.as_bytes(), read_spec, mutate);
    run(
        "spec C numbers",
        11,
        2000,
        c.as_bytes(),
        read_spec,
        mutate_numbers,
    );
    run("spec D events", 12, 1500, d.as_bytes(), read_spec, mutate);
}

#[test]
fn mutated_csv_profiles_never_panic() {
    let csv = small_profile().to_csv();
    run("csv", 3, 8000, csv.as_bytes(), read_csv, mutate);
    run(
        "csv numbers",
        9,
        2000,
        csv.as_bytes(),
        read_csv,
        mutate_numbers,
    );
}

#[test]
fn mutated_opencrg_text_never_panics() {
    let crg = small_profile()
        .to_opencrg(1.5, CrgFormat::Text, &["mutation fuzz".into()])
        .unwrap();
    run("crg text", 4, 8000, &crg, read_crg, mutate);
    run("crg text numbers", 10, 2000, &crg, read_crg, mutate_numbers);
}

#[test]
fn mutated_opencrg_binary_never_panics() {
    let crg = small_profile()
        .to_opencrg(1.5, CrgFormat::Binary, &["mutation fuzz".into()])
        .unwrap();
    let data_at = crg.windows(5).position(|w| w == b"$$$$\n").unwrap() + 5;
    run("crg binary", 5, 8000, &crg, read_crg, mutate);
    run("crg binary values", 6, 500, &crg, read_crg, |rng, b| {
        mutate_values(rng, b, data_at)
    });
}

#[test]
fn random_bytes_never_panic() {
    let mut rng = Rng(7);
    for _ in 0..2000 {
        let n = rng.below(300);
        let junk: Vec<u8> = (0..n).map(|_| rng.next() as u8).collect();
        assert!(!read_spec(&junk) && !read_csv(&junk) && !read_crg(&junk));
    }
}
