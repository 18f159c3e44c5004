//! The table of docs/solver.md, "Sampling bias of the tire-damper term": simulated against
//! exact frequency-domain DLC of the paper car (point contact, tire damping 5020 N·s/m, linear
//! contact, Newmark) on class C roads with deterministic amplitudes, over speeds and time steps.
//! A measurement, not a check (about a minute in release):
//!
//! ```text
//! cargo test --release -p ridesim-solver --test dlc_bias_table -- --ignored --nocapture
//! ```
//!
//! `BIAS_SPEEDS_KMH` (default `72,80,50,77.77,72.0072`), `BIAS_DTS_S` (`1e-3,5e-4,2.5e-4`),
//! `BIAS_SEEDS` (`8`: seeds 1..=8) and `BIAS_LENGTH_M` (`20000`) change it. It uses only what
//! the solver had before the fix too, so that the same file measures an older version.

mod common;

use common::{class_c, mean_and_standard_error, paper_car, simulated_dlc, spectral_dlc};
use ridesim_model::Wheel;

fn list(var: &str, default: &str) -> Vec<f64> {
    std::env::var(var)
        .unwrap_or_else(|_| default.into())
        .split(',')
        .map(|x| x.trim().parse().unwrap())
        .collect()
}

#[test]
#[ignore = "a measurement of about a minute; run with --ignored --nocapture"]
fn dlc_bias_table() {
    let model = paper_car();
    let speeds = list("BIAS_SPEEDS_KMH", "72,80,50,77.77,72.0072");
    let dts = list("BIAS_DTS_S", "1e-3,5e-4,2.5e-4");
    let seeds = list("BIAS_SEEDS", "8")[0] as u64;
    let length = list("BIAS_LENGTH_M", "20000")[0];
    println!(
        "simulated / spectral DLC − 1, %, mean ± standard error over {seeds} seeds of {length} m (class C, deterministic amplitudes)"
    );
    println!("| km/h | dt ms | v·dt/Δx | FL | FR | RL | RR |");
    println!("|---|---|---|---|---|---|---|");
    for &kmh in &speeds {
        let v = kmh / 3.6;
        let expected = spectral_dlc(&model, v);
        let profiles: Vec<_> = (1..=seeds).map(|s| class_c(&model, length, s)).collect();
        for &dt in &dts {
            let rel: Vec<[f64; 4]> = std::thread::scope(|sc| {
                let handles: Vec<_> = profiles
                    .iter()
                    .map(|p| {
                        let model = &model;
                        sc.spawn(move || simulated_dlc(model, p, v, dt, length))
                    })
                    .collect();
                handles
                    .into_iter()
                    .map(|h| {
                        let sim = h.join().unwrap();
                        std::array::from_fn(|i| 100.0 * (sim[i] / expected[i] - 1.0))
                    })
                    .collect()
            });
            let cells: Vec<String> = Wheel::ALL
                .iter()
                .map(|w| {
                    let x: Vec<f64> = rel.iter().map(|r| r[w.index()]).collect();
                    let (m, se) = mean_and_standard_error(&x);
                    format!("{m:+.3} ± {se:.3}")
                })
                .collect();
            println!(
                "| {kmh} | {} | {:.5} | {} |",
                dt * 1e3,
                v * dt / 0.05,
                cells.join(" | ")
            );
        }
    }
}
