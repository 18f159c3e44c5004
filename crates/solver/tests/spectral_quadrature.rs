//! The spectral solution's quadrature against a brute-force integral of its own integrand.
//!
//! `expected_summary` integrates the response PSDs on a 1001-point log grid over the road band
//! and 251 linear points over each interpolation image, by Simpson's rule, with the band ends
//! moved 16 ulps inside (docs/solver.md, "Frequency-domain solution"). This test integrates the
//! same PSDs ([`response_psd`], the public per-frequency evaluation) by the trapezoidal rule on
//! 200 001 points per band and compares: a quadrature error, or a band end that rounds outside
//! the band and drops its value (the O(h) error of the grid before, 4e-4 of the DLC for a
//! tire-damped point contact, whose load PSD is flat at the band's top), fails it.

mod common;

use common::with_class_c_spectrum;
use ridesim_model::{Model, ModelOptions, Wheel, paper_vehicle};
use ridesim_solver::spectral::{expected_summary, response_psd};

/// Trapezoid of `g` over [lo, hi] on `n` points, log-spaced if the band spans more than a
/// decade (as the solver's grid), ends 1e-12 inside.
fn brute(lo: f64, hi: f64, n: usize, g: &dyn Fn(&[f64]) -> Vec<f64>) -> f64 {
    let (a, b) = (lo * (1.0 + 1e-12), hi * (1.0 - 1e-12));
    let f: Vec<f64> = if b / a > 10.0 {
        (0..n)
            .map(|k| a * ((b / a).ln() * k as f64 / (n - 1) as f64).exp())
            .collect()
    } else {
        (0..n)
            .map(|k| a + (b - a) * k as f64 / (n - 1) as f64)
            .collect()
    };
    let y = g(&f);
    f.windows(2)
        .zip(y.windows(2))
        .map(|(f, y)| 0.5 * (y[0] + y[1]) * (f[1] - f[0]))
        .sum()
}

#[test]
fn the_grid_integrates_as_a_brute_force_trapezoid() {
    for (options, speed_kmh) in [
        (ModelOptions::default(), 72.0), // tire damping: flat load PSD at the top
        (ModelOptions::with_tire_damping(false), 110.0), // no tire damping
    ] {
        let model = Model::new(&paper_vehicle(), options).unwrap();
        let speed = speed_kmh / 3.6;
        with_class_c_spectrum(&model, 2, |road| {
            let s = expected_summary(&model, road, speed, 100.0);
            for w in Wheel::ALL {
                let variance: f64 = road
                    .bands_cycles_per_m
                    .iter()
                    .map(|&(a, b)| {
                        brute(a * speed, b * speed, 200_001, &|f| {
                            response_psd(&model, road, speed, f).tire_load_n2_per_hz[w].clone()
                        })
                    })
                    .sum();
                let (grid, reference) = (s.wheel(w).dynamic_load_rms_n, variance.sqrt());
                let rel = (grid / reference - 1.0).abs();
                eprintln!(
                    "{speed_kmh} km/h, {}: grid {grid:.9} N, brute force {reference:.9} N, {rel:.2e}",
                    w.key()
                );
                assert!(
                    rel < 1e-6,
                    "{}: {grid} against {reference} ({rel:e})",
                    w.key()
                );
            }
            let heave: f64 = road
                .bands_cycles_per_m
                .iter()
                .map(|&(a, b)| {
                    brute(a * speed, b * speed, 200_001, &|f| {
                        response_psd(&model, road, speed, f).heave_acc_m2_s4_per_hz
                    })
                })
                .sum();
            let rel = (s.body.heave_acc_rms_m_s2 / heave.sqrt() - 1.0).abs();
            assert!(rel < 1e-6, "heave: {rel:e}");
        });
    }
}
