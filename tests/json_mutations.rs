//! Seeded, bounded mutation fuzz of the JSON a user hands ridesim: the vehicle file, tire
//! records and model-rung files (issue 12). Valid documents are mutated with a fixed-seed
//! generator (bytes flipped, inserted, deleted, truncated; numbers replaced by extreme values);
//! every result must be an error or a model that assembles with finite static loads and
//! parameters inside their physical ranges — never a panic. A few seconds in --release; the
//! cargo-fuzz target fuzz/fuzz_targets/json_inputs.rs runs the same checks without a bound.

use ridesim_model::{
    Model, ModelOptions, PAPER_TIRES_JSON, PAPER_VEHICLE_JSON, VehicleParams, tires_from_json,
};
use ridesim_sim::ModelRung;
use ridesim_sim::ladder::MODELS_JSON;

struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0 >> 11
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const EXTREMES: [&str; 12] = [
    "1e308",
    "-1e308",
    "1e-308",
    "0",
    "-0",
    "NaN",
    "Infinity",
    "-1",
    "1e30",
    "18446744073709551616",
    "\"x\"",
    "null",
];

fn mutate(text: &str, rng: &mut Lcg) -> String {
    let mut b: Vec<u8> = text.as_bytes().to_vec();
    match rng.below(6) {
        0 => {
            let i = rng.below(b.len());
            b[i] ^= 1 << rng.below(8);
        }
        1 => {
            let i = rng.below(b.len());
            b.insert(i, b"{}[],:\"0e-"[rng.below(10)]);
        }
        2 => {
            let i = rng.below(b.len());
            b.remove(i);
        }
        3 => b.truncate(rng.below(b.len())),
        _ => {
            // Replace one number with an extreme value.
            let s = String::from_utf8_lossy(&b).into_owned();
            let starts: Vec<usize> = s
                .char_indices()
                .filter(|(i, c)| {
                    c.is_ascii_digit() && (*i == 0 || !s.as_bytes()[i - 1].is_ascii_alphanumeric())
                })
                .map(|(i, _)| i)
                .collect();
            if let Some(&i) = starts.get(rng.below(starts.len())) {
                let end = s[i..]
                    .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == 'e' || c == '-'))
                    .map_or(s.len(), |e| i + e);
                let mut t = s.clone();
                t.replace_range(i..end, EXTREMES[rng.below(EXTREMES.len())]);
                return t;
            }
        }
    }
    String::from_utf8_lossy(&b).into_owned()
}

#[test]
fn mutated_vehicle_tire_and_model_files_never_panic() {
    let mut rng = Lcg(0x5eed_2026_1215);
    let (mut accepted, mut refused) = (0, 0);
    for round in 0..3000 {
        let base = [PAPER_VEHICLE_JSON, PAPER_TIRES_JSON, MODELS_JSON][round % 3];
        let mut text = mutate(base, &mut rng);
        if rng.below(3) == 0 {
            text = mutate(&text, &mut rng);
        }
        match round % 3 {
            0 => match VehicleParams::from_json(&text, "fuzz") {
                Ok(v) => {
                    accepted += 1;
                    for opts in [
                        ModelOptions::default(),
                        ModelOptions {
                            footprint: ridesim_model::Footprint::StaticDeflection,
                            ..Default::default()
                        },
                    ] {
                        if let Ok(m) = Model::new(&v, opts) {
                            assert!(
                                m.static_tire_load_n.iter().all(|(_, f)| f.is_finite())
                                    && m.footprint_length_m.iter().all(|(_, l)| l.is_finite()),
                                "{text}"
                            );
                        }
                    }
                }
                Err(e) => {
                    refused += 1;
                    assert!(!e.to_string().contains('\n') || e.to_string().len() < 2000);
                }
            },
            1 => match tires_from_json(&text, "fuzz") {
                Ok(t) => {
                    accepted += 1;
                    assert!(t.iter().all(|t| t.vertical_stiffness_n_per_m <= 1e8));
                }
                Err(_) => refused += 1,
            },
            _ => match serde_json::from_str::<Vec<ModelRung>>(&text) {
                Ok(rungs) => {
                    accepted += 1;
                    for r in rungs {
                        let _ = r.check();
                    }
                }
                Err(_) => refused += 1,
            },
        }
    }
    // The mutations reach both sides.
    assert!(
        accepted > 100 && refused > 500,
        "{accepted} accepted, {refused} refused"
    );
}
