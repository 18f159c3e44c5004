//! ridesim-road: ISO 8608 road profiles with two correlated wheel paths and the four wheel
//! inputs of a car driving them.
//!
//! - **Target.** The one-sided displacement PSD `Gd(n) = Gd(n0)·(n/n0)^−w`, n in cycles/m,
//!   n0 = 0.1 cycles/m, inside a band [n_min, n_max] (default the ISO classification band
//!   0.011–2.83 cycles/m). Classes A–H use the class **geometric means**
//!   `Gd(n0) = 16e-6·4^(k−1) m³` (A = 16e-6 m³; not Gd(Ω0) = 1e-6 m³ at 1 rad/m).
//! - **Generator.** One inverse real FFT of random coefficients per track on a record of
//!   M ≥ max(samples, 32/(n_min·Δx)) points, so the used part never wraps: Rayleigh (complex
//!   Gaussian, exactly Gaussian field) or deterministic amplitudes (exact variance). Seeded
//!   Xoshiro256++; same spec and seed give the same profile.
//! - **Two tracks.** `Z_R = γ·Z_L + √(1 − γ²)·Z_I` per line, which realises the coherency γ(n)
//!   of the chosen [`CoherenceModel`] (isotropic `ΩB·K1(ΩB)` by default).
//! - **Road events.** A bump (1 − cos), a trapezoidal speed hump, a pothole, a step or a
//!   cleat at a distance on one or both tracks ([`RoadEvent`]), added to the random profile or
//!   to a smooth road (`"class": "smooth"`).
//! - **Four wheels.** [`WheelInputs`] streams `Corners<WheelInput>` at the solver's time step,
//!   the rear axle reading the same profile a wheelbase behind.
//! - **Analysis.** Welch PSD, ISO class and waviness fits, coherency by octave band and the IRI
//!   (golden car) of a profile ([`analyze`]).
//!
//! See docs/roads.md for the conventions, sources and what the tests check.
//!
//! Generate 200 m of an ISO 8608 class C road, stream the four wheel inputs of a car with a
//! 2.6 m wheelbase at 72 km/h (dt = 1 ms) and analyse the profile:
//!
//! ```
//! use ridesim_road::{Iso8608Class, RoadSpec, WheelInputs, analyze, generate};
//! use ridesim_model::Wheel;
//!
//! let mut spec = RoadSpec::class_preset(Iso8608Class::C);
//! spec.length_m = 200.0;
//! spec.seed = 42;
//! let profile = generate(&spec, 1.5)?; // wheel paths 1.5 m apart
//! let steps = 5000; // 5 s: the front axle reaches 2.6 m + 100 m
//! let inputs = WheelInputs::new(&profile, 2.6, 20.0, 0.001, steps, 0.0)?;
//! let mut sum_sq = [0.0; 4];
//! for corners in inputs {
//!     for w in Wheel::ALL {
//!         sum_sq[w.index()] += corners[w].z_m.powi(2);
//!     }
//! }
//! for w in Wheel::ALL {
//!     let rms = (sum_sq[w.index()] / (steps + 1) as f64).sqrt();
//!     println!("{}: RMS road height {:.1} mm", w.key(), rms * 1e3);
//!     assert!(rms > 1e-3 && rms < 0.1);
//! }
//! let analysis = analyze(&profile, &Default::default())?;
//! println!("fitted class {:?}, Gd(n0) = {:.2e} m³", analysis.class, analysis.gd_n0_m3);
//! # Ok::<(), ridesim_road::RoadError>(())
//! ```

#![deny(missing_docs)]
#![warn(clippy::undocumented_unsafe_blocks)]

mod analysis;
mod class;
mod coherence;
mod crg;
mod error;
mod events;
mod generate;
mod profile;
mod spec;
mod wheels;

pub use analysis::{
    AnalysisOptions, CoherenceBand, DEFAULT_SEGMENT_SAMPLES, EDGE_BINS, ProfileAnalysis, Psd,
    SignalPsd, TrackFit, analyze, coherence_bands, expected_band_coherency, fit_track,
    gd_n0_m3_from_iri, iri_expected_m_per_km, iri_m_per_km, kurtosis, welch, welch_signal,
};
pub use class::{ISO_N_MAX_CYCLES_PER_M, ISO_N_MIN_CYCLES_PER_M, Iso8608Class, N0_CYCLES_PER_M};
pub use coherence::{
    AmmonParameters, CoherenceModel, MAX_TRACK_M, MIN_TRACK_M, check_track_m, x_k1,
};
pub use crg::CrgFormat;
pub use crg::MAX_GRID_VALUES;
pub use error::{RoadError, RoadResult};
pub use events::{
    MAX_EVENT_HEIGHT_M, MAX_EVENTS, MIN_EVENT_SAMPLES, RoadEvent, Tracks, add_events,
    validate_events,
};
pub use generate::{MIN_CYCLES_OF_N_MIN, enveloping_transfer, fast_fft_len, generate, record_len};
pub use profile::{MAX_ABS_HEIGHT_M, MAX_DX_M, MAX_READ_SAMPLES, MIN_DX_M, TwoTrackProfile};
pub use spec::{AmplitudeMode, MAX_ENVELOPING_LENGTH_M, MAX_GD_N0_M3, MAX_SAMPLES, RoadSpec};
pub use wheels::{FootprintInputs, ProfileIntegral, WheelInputs, drive_length_m};

/// The README's example, compiled and run as a doc test so that it stays correct.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
