//! Shared by the simulated-vs-spectral DLC tests: the paper car, class C roads and the exact
//! frequency-domain DLC of the interpolated road.

#![allow(dead_code)]

use ridesim_model::{Axle, Model, ModelOptions, Wheel, paper_vehicle};
use ridesim_road::{AmplitudeMode, Iso8608Class, RoadSpec, TwoTrackProfile, WheelInputs, generate};
use ridesim_solver::spectral::{RoadSpectrum, expected_summary, image_bands};
use ridesim_solver::{Contact, DriveStatistics, InitialState, Integrator, Scheme, SolverOptions};

/// Settling time of the statistics, s (the default).
pub const SETTLE_S: f64 = 2.0;

/// The paper's car: tire damping 5020 N·s/m, point contact.
pub fn paper_car() -> Model {
    Model::new(&paper_vehicle(), ModelOptions::default()).unwrap()
}

/// The track width the road generator uses for the left/right coherence (what a drive uses).
pub fn coherence_track(model: &Model) -> f64 {
    0.5 * (model.track_m(Axle::Front) + model.track_m(Axle::Rear))
}

/// A class C road for a drive of `length_m`, deterministic amplitudes (exactly the target line
/// spectrum, so that the realisations scatter much less than with Rayleigh amplitudes).
pub fn class_c(model: &Model, length_m: f64, seed: u64) -> TwoTrackProfile {
    let mut spec = RoadSpec::class_preset(Iso8608Class::C);
    spec.amplitudes = AmplitudeMode::Deterministic;
    spec.seed = seed;
    spec.length_m = length_m + model.wheelbase_m() + 1.0;
    generate(&spec, coherence_track(model)).unwrap()
}

/// Simulated DLC per wheel (FL, FR, RL, RR) of a Newmark drive of `length_m` at `speed`
/// (m/s) with linear contact over `profile`, as a drive runs it (start at 0).
pub fn simulated_dlc(
    model: &Model,
    profile: &TwoTrackProfile,
    speed: f64,
    dt: f64,
    length_m: f64,
) -> [f64; 4] {
    let steps = (length_m / (speed * dt)).round() as u64;
    let mut inputs = WheelInputs::new(profile, model.wheelbase_m(), speed, dt, steps, 0.0).unwrap();
    let options = SolverOptions {
        scheme: Scheme::newmark_average_acceleration(),
        dt_s: dt,
        contact: Contact::Linear,
    };
    let mut stats = DriveStatistics::new(dt, SETTLE_S, model.static_tire_load_n);
    Integrator::new(model, options)
        .unwrap()
        .run(
            &mut inputs,
            steps,
            InitialState::StaticOnRoad,
            speed,
            &mut stats,
        )
        .unwrap();
    let summary = stats.summary();
    Wheel::ALL.map(|w| summary.wheel(w).dlc)
}

/// Calls `f` with the spectrum of the linear interpolant of a class C road as the solver sees
/// it, with the interpolation images k = ±1…±`images` of the road band: the interpolant's
/// spectrum is Σ_k G(|n − k/Δx|)·sinc⁴(nΔx), and the images carry the slope, hence the
/// tire-damper force, that the grid adds (`Drive::spectral` of ridesim-sim takes 2).
pub fn with_class_c_spectrum<R>(
    model: &Model,
    images: i32,
    f: impl FnOnce(&RoadSpectrum) -> R,
) -> R {
    let spec = RoadSpec::class_preset(Iso8608Class::C);
    let (dx, track) = (spec.dx_m, coherence_track(model));
    let sinc = |x: f64| {
        if x.abs() < 1e-12 {
            1.0
        } else {
            (std::f64::consts::PI * x).sin() / (std::f64::consts::PI * x)
        }
    };
    let sum = |n: f64, cross: bool| {
        let kernel = sinc(n * dx).powi(4);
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
            * kernel
    };
    let psd = |n: f64| sum(n, false);
    let cross = |n: f64| sum(n, true);
    let (lo, hi) = (spec.n_min_cycles_per_m, spec.n_max_cycles_per_m);
    f(&RoadSpectrum {
        track_psd_m3: &psd,
        cross_psd_m3: &cross,
        bands_cycles_per_m: image_bands(lo, hi, dx, images),
    })
}

/// The frequency-domain DLC per wheel of the linear interpolant of a class C road at `speed`
/// (m/s), with the interpolation images k = ±1…±`images` ([`with_class_c_spectrum`]).
pub fn spectral_dlc_with_images(model: &Model, speed: f64, images: i32) -> [f64; 4] {
    let s = with_class_c_spectrum(model, images, |road| {
        expected_summary(model, road, speed, 100.0)
    });
    Wheel::ALL.map(|w| s.wheel(w).dlc)
}

/// The frequency-domain DLC with all the images. The images' share of the variance falls off
/// as 1/k² (their slope PSD is ∝ (nΔx)² sinc⁴), so the variance with K images misses ∝ 1/K and
/// 2·σ²(2K) − σ²(K) is the limit to O(1/K²): with K = 16 within 0.001 % of the DLC (class C,
/// 72 km/h: 0.39987 front, against 0.39843 with the 2 images of `Drive::spectral`, 0.36 % low).
pub fn spectral_dlc(model: &Model, speed: f64) -> [f64; 4] {
    let (a, b) = (
        spectral_dlc_with_images(model, speed, 16),
        spectral_dlc_with_images(model, speed, 32),
    );
    std::array::from_fn(|i| (2.0 * b[i] * b[i] - a[i] * a[i]).sqrt())
}

/// Mean and standard error of the mean.
pub fn mean_and_standard_error(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    (m, (var / n).sqrt())
}
