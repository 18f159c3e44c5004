//! Generation: inverse real FFT of random Fourier coefficients on a record longer than the
//! road (so the periodic record never wraps into the used part), with the right track mixed
//! from the left one and an independent field line by line.

use crate::error::{RoadError, RoadResult, num};
use crate::profile::{MAX_ABS_HEIGHT_M, TwoTrackProfile};
use crate::spec::{AmplitudeMode, RoadSpec};
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use rand_xoshiro::Xoshiro256PlusPlus;
use realfft::RealFftPlanner;
use realfft::num_complex::Complex;
use std::f64::consts::PI;

/// The record must hold at least this many cycles of the lowest generated frequency
/// (n_min·L_rec ≥ 32) so the spectrum near n_min is resolved and the deterministic-amplitude
/// mode is close to Gaussian (roads.md §2.1).
pub const MIN_CYCLES_OF_N_MIN: f64 = 32.0;

/// Transfer function of a moving average over a contact length `length_m` (tire enveloping):
/// `sinc(n·b) = sin(π·n·b)/(π·n·b)` (1 at n = 0 or b = 0). Multiply a displacement amplitude by
/// it (its square for a PSD).
pub fn enveloping_transfer(n_cycles_per_m: f64, length_m: f64) -> f64 {
    let x = PI * n_cycles_per_m * length_m;
    if x.abs() < 1e-8 {
        1.0 - x * x / 6.0
    } else {
        x.sin() / x
    }
}

/// The smallest even 2^a·3^b·5^c ≥ `n` (fast FFT length).
pub fn fast_fft_len(n: usize) -> usize {
    let n = n.max(2);
    let mut best = usize::MAX;
    let mut p5 = 1usize;
    while p5 < best {
        let mut p35 = p5;
        while p35 < best {
            let mut m = p35 * 2;
            while m < n {
                m *= 2;
            }
            best = best.min(m);
            p35 = p35.saturating_mul(3);
        }
        p5 = p5.saturating_mul(5);
    }
    best
}

/// Length M of the FFT record used for `spec` (≥ the profile's samples and ≥ 32 cycles of
/// n_min); the line spacing is Δn = 1/(M·Δx).
pub fn record_len(spec: &RoadSpec) -> usize {
    let need_cycles = (MIN_CYCLES_OF_N_MIN / (spec.n_min_cycles_per_m * spec.dx_m)).ceil() as usize;
    fast_fft_len(spec.samples().max(need_cycles))
}

/// Solves sin(Δ)/Δ = γ for Δ in [0, π] (γ in [0, 1]): the half-width of a uniform phase offset
/// with E[cos δ] = γ.
fn uniform_half_width(gamma: f64) -> f64 {
    let g = gamma.clamp(0.0, 1.0);
    if g >= 1.0 {
        return 0.0;
    }
    if g <= 0.0 {
        return PI;
    }
    // Bisection (monotone decreasing on [0, π]); 60 halvings reach f64 resolution.
    let (mut lo, mut hi) = (0.0f64, PI);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if enveloping_transfer(mid / PI, 1.0) > g {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Generates the left and right tracks of `spec` for wheel paths `track_m` apart (the
/// coherence model's B; the CLI passes the vehicle's mean track).
///
/// Line k of the record (n_k = k/(M·Δx), 0 < k < M/2) gets the left coefficient Z_L, an
/// independent Z_I with the same PSD and `Z_R = γ_k·Z_L + √(1 − γ_k²)·Z_I`, so that
/// E|Z_L|² = E|Z_R|² ∝ Gd(n_k) and the coherency is γ_k. Random numbers come from
/// Xoshiro256++ seeded with `spec.seed` through `seed_from_u64`, drawn line by line in
/// increasing k (left, then independent), so a seed is reproducible on every machine.
///
/// A smooth spec ([`RoadSpec::smooth`]) gives zero tracks without drawing a random number;
/// the spec's events ([`crate::RoadEvent`]) are then added to the sampled tracks.
///
/// # Errors
/// Any [`RoadSpec::validate`] error; `track_m` outside [`crate::check_track_m`]; a generated height
/// that is not finite or beyond ±[`crate::MAX_ABS_HEIGHT_M`] (an extreme spec within the
/// limits of `validate`, such as Gd(n0) = 1 m³ with waviness 5 down to n_min = 1e-8 cycles/m).
pub fn generate(spec: &RoadSpec, track_m: f64) -> RoadResult<TwoTrackProfile> {
    spec.validate()?;
    crate::check_track_m(track_m)?;
    let (mut left_m, mut right_m) = if spec.smooth {
        let n = spec.samples();
        (vec![0.0; n], vec![0.0; n])
    } else {
        random_tracks(spec, track_m)?
    };
    // Events are added to the sampled random profile, which they leave bit for bit as it is.
    crate::events::add_events(&spec.events, spec.dx_m, &mut left_m, &mut right_m);
    // The limits of `validate` keep every line finite, but not every road sensible: no spec
    // may give a NaN or absurd height.
    for (side, z) in [("left", &left_m), ("right", &right_m)] {
        if let Some(i) = z
            .iter()
            .position(|v| !(v.is_finite() && v.abs() <= MAX_ABS_HEIGHT_M))
        {
            return Err(RoadError::Inconsistent(format!(
                "generated {side} height {} m at s = {} m is not finite or beyond ±{MAX_ABS_HEIGHT_M} m: gd_n0_m3 = {} m^3, waviness {}, band {}–{} cycles/m give no usable road",
                num(z[i]),
                num(i as f64 * spec.dx_m),
                num(spec.effective_gd_n0_m3()),
                num(spec.waviness),
                num(spec.n_min_cycles_per_m),
                num(spec.n_max_cycles_per_m)
            )));
        }
    }
    Ok(TwoTrackProfile {
        dx_m: spec.dx_m,
        left_m,
        right_m,
    })
}

/// The random (ISO 8608) part of both tracks.
fn random_tracks(spec: &RoadSpec, track_m: f64) -> RoadResult<(Vec<f64>, Vec<f64>)> {
    let n = spec.samples();
    let m = record_len(spec);
    let dn = 1.0 / (m as f64 * spec.dx_m);
    let half = m / 2;
    let mut left = vec![Complex::new(0.0, 0.0); half + 1];
    let mut right = left.clone();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(spec.seed);
    let mf = m as f64;
    let hint = spec.class_hint();
    for k in 1..half {
        let nk = k as f64 * dn;
        let g = spec.displacement_psd_m3(nk);
        if g <= 0.0 {
            continue;
        }
        let gamma = spec.coherence.coherency(nk, track_m, hint).clamp(0.0, 1.0);
        let (zl, zr) = match spec.amplitudes {
            AmplitudeMode::Rayleigh => {
                // Re, Im ~ N(0, M²·G·Δn/4): each line contributes variance G·Δn.
                let sigma = mf * (g * dn / 4.0).sqrt();
                let mut draw = || {
                    let re: f64 = rng.sample(StandardNormal);
                    let im: f64 = rng.sample(StandardNormal);
                    Complex::new(sigma * re, sigma * im)
                };
                let zl = draw();
                let zi = draw();
                (zl, zl * gamma + zi * (1.0 - gamma * gamma).max(0.0).sqrt())
            }
            AmplitudeMode::Deterministic => {
                // |X| = M·√(G·Δn/2); right phase = left phase + δ, δ ~ U(−Δ, Δ), E[cos δ] = γ.
                let amp = mf * (g * dn / 2.0).sqrt();
                let phi = 2.0 * PI * rng.random::<f64>();
                let u: f64 = rng.random::<f64>();
                let delta = uniform_half_width(gamma) * (2.0 * u - 1.0);
                (
                    Complex::from_polar(amp, phi),
                    Complex::from_polar(amp, phi + delta),
                )
            }
        };
        left[k] = zl;
        right[k] = zr;
    }
    if let Some(b) = spec.enveloping_length_m {
        for k in 1..half {
            let h = enveloping_transfer(k as f64 * dn, b);
            left[k] *= h;
            right[k] *= h;
        }
    }
    let mut planner = RealFftPlanner::<f64>::new();
    let c2r = planner.plan_fft_inverse(m);
    let mut scratch = c2r.make_scratch_vec();
    let mut out = c2r.make_output_vec();
    let mut tracks = Vec::with_capacity(2);
    for spectrum in [&mut left, &mut right] {
        c2r.process_with_scratch(spectrum, &mut out, &mut scratch)
            .map_err(|e| RoadError::Format(format!("inverse FFT failed: {e}")))?;
        tracks.push(out[..n].iter().map(|v| v / mf).collect::<Vec<f64>>());
    }
    let right_m = tracks.pop().unwrap_or_default();
    let left_m = tracks.pop().unwrap_or_default();
    Ok((left_m, right_m))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::class::Iso8608Class;

    #[test]
    fn fast_lengths() {
        assert_eq!(fast_fft_len(1), 2);
        assert_eq!(fast_fft_len(7), 8);
        assert_eq!(fast_fft_len(1001), 1024);
        assert_eq!(fast_fft_len(200_001), 202_500);
        for n in [3usize, 17, 999, 12345] {
            let m = fast_fft_len(n);
            assert!(m >= n && m.is_multiple_of(2));
        }
    }

    #[test]
    fn phase_width_solves_sinc() {
        for g in [0.0, 0.1, 0.5, 0.9, 1.0] {
            let d = uniform_half_width(g);
            assert!((enveloping_transfer(d / PI, 1.0) - g).abs() < 1e-12, "{g}");
        }
    }

    #[test]
    fn deterministic_variance_is_exact() {
        let mut spec = RoadSpec::class_preset(Iso8608Class::C);
        spec.amplitudes = AmplitudeMode::Deterministic;
        spec.length_m = 500.0;
        let m = record_len(&spec);
        // Use the whole record: its variance is the sum over lines exactly.
        spec.length_m = (m - 1) as f64 * spec.dx_m;
        let p = generate(&spec, 1.5).unwrap();
        assert_eq!(p.left_m.len(), m);
        let dn = 1.0 / (m as f64 * spec.dx_m);
        let target: f64 = (1..m / 2)
            .map(|k| spec.displacement_psd_m3(k as f64 * dn) * dn)
            .sum();
        for z in [&p.left_m, &p.right_m] {
            let var = z.iter().map(|v| v * v).sum::<f64>() / m as f64;
            assert!((var / target - 1.0).abs() < 1e-9, "{var} vs {target}");
        }
        // The line sum is a Riemann sum of the band integral (left edge n^-2 steep): ~1.5 %.
        assert!((target / spec.band_variance_m2() - 1.0).abs() < 0.03);
    }
}
