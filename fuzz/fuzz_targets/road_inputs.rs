//! Fuzzes every reader of road input with the same bytes: a road spec (JSON), a CSV profile and
//! an OpenCRG road (text or binary). None may panic or abort; an accepted profile must have
//! finite heights and sizes within the crate's limits. Needs nightly: `cargo +nightly fuzz run
//! road_inputs` (see ../Cargo.toml); CI runs the seeded mutation tests in
//! crates/road/tests/mutation_fuzz.rs instead.

#![no_main]

use libfuzzer_sys::fuzz_target;
use ridesim_road::{
    MAX_ABS_HEIGHT_M, MAX_DX_M, MAX_READ_SAMPLES, MIN_DX_M, RoadSpec, TwoTrackProfile, generate,
    record_len,
};

fn check(p: &TwoTrackProfile) {
    assert!((2..=MAX_READ_SAMPLES).contains(&p.len()) && p.left_m.len() == p.right_m.len());
    assert!((MIN_DX_M..=MAX_DX_M).contains(&p.dx_m));
    assert!(
        p.left_m
            .iter()
            .chain(&p.right_m)
            .all(|z| z.is_finite() && z.abs() <= MAX_ABS_HEIGHT_M)
    );
}

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Ok(spec) = RoadSpec::from_json(&text, "fuzz.json") {
        // Generating is bounded by MAX_SAMPLES; keep each fuzz case fast.
        if record_len(&spec) <= 1 << 16 {
            if let Ok(p) = generate(&spec, 1.5) {
                check(&p);
            }
        }
    }
    if let Ok(p) = TwoTrackProfile::from_csv(&text, "fuzz.csv") {
        check(&p);
    }
    for track in [None, Some(1.5)] {
        if let Ok(p) = TwoTrackProfile::from_opencrg(data, "fuzz.crg", track) {
            check(&p);
        }
    }
});
