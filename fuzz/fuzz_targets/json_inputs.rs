//! Fuzz target: the JSON inputs a user hands ridesim — vehicle, tire list and model-rung files.
//! Every input must give `Ok` with a model that assembles and has finite static loads, or an
//! error; never a panic. Run: `cargo +nightly fuzz run json_inputs` (needs nightly).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(v) = ridesim_model::VehicleParams::from_json(text, "fuzz") {
        if let Ok(m) = ridesim_model::Model::new(&v, Default::default()) {
            assert!(m.static_tire_load_n.iter().all(|(_, f)| f.is_finite()));
        }
    }
    let _ = ridesim_model::tires_from_json(text, "fuzz");
    let _ = serde_json::from_str::<ridesim_sim::ModelRung>(text).map(|r| r.check());
});
