//! The spectral solution's quadrature against a brute-force integral of its own integrand.
//!
//! `expected_summary` integrates the response PSDs on a 1001-point log grid over the road band
//! and 251 linear points over each interpolation image, by Simpson's rule, with the band ends
//! moved 16 ulps inside (docs/solver.md, "Frequency-domain solution"). This test integrates the
//! same PSDs ([`response_psd`], the public per-frequency evaluation) by the trapezoidal rule on
//! 200 001 points per band and compares: a quadrature error, or a band end that rounds outside
//! the band and drops its value (the O(h) error of the grid before, 4e-4 of the DLC for a
//! tire-damped point contact, whose load PSD is flat at the band's top), fails it.

use ridesim_model::{Axle, Model, ModelOptions, Wheel, paper_vehicle};
use ridesim_road::{Iso8608Class, RoadSpec};
use ridesim_solver::spectral::{RoadSpectrum, expected_summary, response_psd};

fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-12 {
        1.0
    } else {
        (std::f64::consts::PI * x).sin() / (std::f64::consts::PI * x)
    }
}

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
        let spec = RoadSpec::class_preset(Iso8608Class::C);
        let dx = spec.dx_m;
        let track = 0.5 * (model.track_m(Axle::Front) + model.track_m(Axle::Rear));
        let images = 2;
        let sum = |n: f64, cross: bool| -> f64 {
            (-images..=images)
                .map(|k| {
                    let m = (n - k as f64 / dx).abs();
                    let g = spec.displacement_psd_m3(m);
                    if cross {
                        g * spec.coherency(m, track)
                    } else {
                        g
                    }
                })
                .sum::<f64>()
                * sinc(n * dx).powi(4)
        };
        let psd = |n: f64| sum(n, false);
        let cross = |n: f64| sum(n, true);
        let (lo, hi) = (spec.n_min_cycles_per_m, spec.n_max_cycles_per_m);
        let mut bands = vec![(lo, hi)];
        for k in 1..=images {
            let c = k as f64 / dx;
            bands.push((c - hi, c - lo));
            bands.push((c + lo, c + hi));
        }
        let road = RoadSpectrum {
            track_psd_m3: &psd,
            cross_psd_m3: &cross,
            bands_cycles_per_m: bands.clone(),
        };
        let s = expected_summary(&model, &road, speed, 100.0);
        for w in Wheel::ALL {
            let variance: f64 = bands
                .iter()
                .map(|&(a, b)| {
                    brute(a * speed, b * speed, 200_001, &|f| {
                        response_psd(&model, &road, speed, f).tire_load_n2_per_hz[w].clone()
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
        let heave: f64 = bands
            .iter()
            .map(|&(a, b)| {
                brute(a * speed, b * speed, 200_001, &|f| {
                    response_psd(&model, &road, speed, f).heave_acc_m2_s4_per_hz
                })
            })
            .sum();
        let rel = (s.body.heave_acc_rms_m_s2 / heave.sqrt() - 1.0).abs();
        assert!(rel < 1e-6, "heave: {rel:e}");
    }
}
