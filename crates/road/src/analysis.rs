//! Profile analysis: Welch PSD and cross-spectrum, ISO 8608 class and waviness fits, coherency
//! by octave band, and the International Roughness Index (IRI, golden car).

use crate::class::{ISO_N_MAX_CYCLES_PER_M, ISO_N_MIN_CYCLES_PER_M, Iso8608Class, N0_CYCLES_PER_M};
use crate::error::{RoadError, RoadResult, positive};
use crate::profile::TwoTrackProfile;
use nalgebra::{Matrix4, Vector4};
use realfft::RealFftPlanner;
use serde::Serialize;
use std::f64::consts::PI;

/// Default Welch segment length, samples (204.8 m at Δx = 0.05 m), as in roads.md §10.
pub const DEFAULT_SEGMENT_SAMPLES: usize = 4096;

/// Number of Welch bins above the band's lower edge left out of the fits (window leakage at a
/// band edge, roads.md §10).
pub const EDGE_BINS: f64 = 3.0;

/// Settings of [`analyze`].
#[derive(Clone, Debug, PartialEq)]
pub struct AnalysisOptions {
    /// Welch segment length, samples (Hann window, 50 % overlap); reduced to the largest power
    /// of two that fits when the profile is shorter. Default 4096.
    pub segment_samples: usize,
    /// Lower edge of the fit band, cycles/m (the fit starts 3 Welch bins above it). Default
    /// 0.011 (ISO band).
    pub n_min_cycles_per_m: f64,
    /// Upper edge of the fit band, cycles/m (at most 0.8× Nyquist). Default 2.83 (ISO band).
    pub n_max_cycles_per_m: f64,
}

impl Default for AnalysisOptions {
    fn default() -> Self {
        AnalysisOptions {
            segment_samples: DEFAULT_SEGMENT_SAMPLES,
            n_min_cycles_per_m: ISO_N_MIN_CYCLES_PER_M,
            n_max_cycles_per_m: ISO_N_MAX_CYCLES_PER_M,
        }
    }
}

/// One-sided Welch spectral densities of a two-track profile.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Psd {
    /// Bin spacing 1/(segment·Δx), cycles/m.
    pub dn_cycles_per_m: f64,
    /// Bin frequencies k·Δn, k = 0..=segment/2, cycles/m.
    pub n_cycles_per_m: Vec<f64>,
    /// Left-track PSD G_LL(n), m³.
    pub left_m3: Vec<f64>,
    /// Right-track PSD G_RR(n), m³.
    pub right_m3: Vec<f64>,
    /// Real part of the cross-spectrum G_LR(n), m³.
    pub cross_re_m3: Vec<f64>,
    /// Imaginary part of the cross-spectrum G_LR(n), m³.
    pub cross_im_m3: Vec<f64>,
    /// Number of averaged segments.
    pub segments: usize,
}

/// Welch estimate (Hann window, 50 % overlap, mean removed per segment, one-sided density, the
/// conventions of `scipy.signal.welch`) of both tracks and their cross-spectrum.
///
/// # Errors
/// A profile with fewer than 64 samples, or an invalid spacing.
pub fn welch(profile: &TwoTrackProfile, segment_samples: usize) -> RoadResult<Psd> {
    positive("dx_m", profile.dx_m, "m")?;
    let len = profile.len().min(profile.right_m.len());
    let w = welch_core(
        &profile.left_m[..len],
        Some(&profile.right_m[..len]),
        1.0 / profile.dx_m,
        segment_samples,
        "a profile",
    )?;
    Ok(Psd {
        dn_cycles_per_m: w.df,
        n_cycles_per_m: w.f,
        left_m3: w.gaa,
        right_m3: w.gbb,
        cross_re_m3: w.gre,
        cross_im_m3: w.gim,
        segments: w.segments,
    })
}

/// A one-sided Welch density of one evenly sampled signal.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SignalPsd {
    /// Bin spacing 1/(segment·spacing), in cycles per unit of the spacing (Hz for a time step).
    pub df: f64,
    /// Bin frequencies k·df, k = 0..=segment/2.
    pub f: Vec<f64>,
    /// Density per bin, (signal unit)² per unit of `df`.
    pub density: Vec<f64>,
    /// Number of averaged segments.
    pub segments: usize,
}

/// Welch estimate of one signal sampled every `spacing` (seconds or metres), with the
/// conventions of [`welch`]: Hann window, 50 % overlap, mean removed per segment, one-sided
/// density whose sum times `df` is the signal's variance (Parseval), segments of
/// `segment_samples` (reduced to the largest power of two that fits).
///
/// # Errors
/// Fewer than 64 samples, or a spacing that is not positive and finite.
pub fn welch_signal(x: &[f64], spacing: f64, segment_samples: usize) -> RoadResult<SignalPsd> {
    positive("spacing", spacing, "s or m")?;
    let w = welch_core(x, None, 1.0 / spacing, segment_samples, "a signal")?;
    Ok(SignalPsd {
        df: w.df,
        f: w.f,
        density: w.gaa,
        segments: w.segments,
    })
}

struct WelchCore {
    df: f64,
    f: Vec<f64>,
    gaa: Vec<f64>,
    gbb: Vec<f64>,
    gre: Vec<f64>,
    gim: Vec<f64>,
    segments: usize,
}

/// Auto-spectra of `a` (and `b`) and their cross-spectrum, at sampling rate `fs`.
fn welch_core(
    a: &[f64],
    b: Option<&[f64]>,
    fs: f64,
    segment_samples: usize,
    what: &str,
) -> RoadResult<WelchCore> {
    let len = b.map_or(a.len(), |b| a.len().min(b.len()));
    if len < 64 {
        return Err(RoadError::Inconsistent(format!(
            "{what} needs at least 64 samples for a PSD estimate, got {len}"
        )));
    }
    let mut seg = segment_samples.max(64).min(len);
    if !seg.is_power_of_two() {
        seg = 1 << (usize::BITS - 1 - seg.leading_zeros());
    }
    let hop = seg / 2;
    let window: Vec<f64> = (0..seg)
        .map(|j| 0.5 - 0.5 * (2.0 * PI * j as f64 / seg as f64).cos())
        .collect();
    let w2: f64 = window.iter().map(|w| w * w).sum();
    let scale = 1.0 / (fs * w2);
    let bins = seg / 2 + 1;
    let mut planner = RealFftPlanner::<f64>::new();
    let r2c = planner.plan_fft_forward(seg);
    let mut buf = r2c.make_input_vec();
    let mut xa = r2c.make_output_vec();
    let mut xb = r2c.make_output_vec();
    let mut scratch = r2c.make_scratch_vec();
    let (mut gaa, mut gbb, mut gre, mut gim) = (
        vec![0.0; bins],
        vec![0.0; bins],
        vec![0.0; bins],
        vec![0.0; bins],
    );
    let mut segments = 0;
    let mut start = 0;
    while start + seg <= len {
        for (track, out) in [(Some(a), &mut xa), (b, &mut xb)] {
            let Some(track) = track else { continue };
            let part = &track[start..start + seg];
            let mean = part.iter().sum::<f64>() / seg as f64;
            for ((b, v), w) in buf.iter_mut().zip(part).zip(&window) {
                *b = (v - mean) * w;
            }
            r2c.process_with_scratch(&mut buf, out, &mut scratch)
                .map_err(|e| RoadError::Format(format!("FFT failed: {e}")))?;
        }
        for k in 0..bins {
            let one_sided = if k == 0 || k == seg / 2 { 1.0 } else { 2.0 };
            gaa[k] += one_sided * scale * xa[k].norm_sqr();
            if b.is_some() {
                let c = xa[k].conj() * xb[k];
                gbb[k] += one_sided * scale * xb[k].norm_sqr();
                gre[k] += one_sided * scale * c.re;
                gim[k] += one_sided * scale * c.im;
            }
        }
        segments += 1;
        start += hop;
    }
    for v in [&mut gaa, &mut gbb, &mut gre, &mut gim] {
        v.iter_mut().for_each(|x| *x /= segments as f64);
    }
    let df = fs / seg as f64;
    Ok(WelchCore {
        df,
        f: (0..bins).map(|k| k as f64 * df).collect(),
        gaa,
        gbb,
        gre,
        gim,
        segments,
    })
}

/// The ISO 8608 fit of one track's PSD over a band.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TrackFit {
    /// Gd(n0) with the waviness fixed at 2: the band mean of G(n)·(n/n0)², m³ (unbiased).
    pub gd_n0_m3: f64,
    /// The class containing `gd_n0_m3`.
    pub class: Iso8608Class,
    /// Free fit: waviness w from a least-squares line through the log of 1/3-octave band
    /// averages against log n.
    pub free_waviness: f64,
    /// Free fit: Gd(n0) at the line's n0 value, m³.
    pub free_gd_n0_m3: f64,
    /// RMS height in the fit band, √(Σ G·Δn), m.
    pub band_rms_m: f64,
}

/// Fits Gd(n0) (w = 2) and a free waviness to `psd` over the bins with n in [lo, hi].
/// `None` with fewer than 3 bins or 2 one-third-octave bands in the band.
pub fn fit_track(n: &[f64], psd: &[f64], dn: f64, lo: f64, hi: f64) -> Option<TrackFit> {
    let bins: Vec<(f64, f64)> = n
        .iter()
        .zip(psd)
        .filter(|(f, _)| **f >= lo && **f <= hi && **f > 0.0)
        .map(|(f, p)| (*f, *p))
        .collect();
    if bins.len() < 3 {
        return None;
    }
    let gd = bins
        .iter()
        .map(|(f, p)| p * (f / N0_CYCLES_PER_M).powi(2))
        .sum::<f64>()
        / bins.len() as f64;
    let band_rms_m = (bins.iter().map(|(_, p)| p * dn).sum::<f64>()).sqrt();
    // One-third-octave bands around n0·2^(j/3).
    let mut bands: Vec<(i64, f64, f64, usize)> = Vec::new();
    for (f, p) in &bins {
        let j = (3.0 * (f / N0_CYCLES_PER_M).log2()).round() as i64;
        match bands.last_mut() {
            Some(b) if b.0 == j => {
                b.1 += f.ln();
                b.2 += p;
                b.3 += 1;
            }
            _ => bands.push((j, f.ln(), *p, 1)),
        }
    }
    let pts: Vec<(f64, f64)> = bands
        .iter()
        .filter(|b| b.2 > 0.0)
        .map(|b| {
            (
                b.1 / b.3 as f64 - N0_CYCLES_PER_M.ln(),
                (b.2 / b.3 as f64).ln(),
            )
        })
        .collect();
    if pts.len() < 2 {
        return None;
    }
    let m = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / m,
        pts.iter().map(|p| p.1).sum::<f64>() / m,
    );
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let slope = sxy / sxx;
    Some(TrackFit {
        gd_n0_m3: gd,
        class: Iso8608Class::containing(gd),
        free_waviness: -slope,
        free_gd_n0_m3: (my - slope * mx).exp(),
        band_rms_m,
    })
}

/// Left/right coherence averaged over one octave band.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CoherenceBand {
    /// Band centre 2^k/64, cycles/m.
    pub centre_cycles_per_m: f64,
    /// Number of Welch bins in the band.
    pub bins: usize,
    /// Coherency Re ΣG_LR / √(ΣG_LL·ΣG_RR) (compare with the model's γ).
    pub coherency: f64,
    /// Squared coherence |ΣG_LR|² / (ΣG_LL·ΣG_RR) (biased up by ~1/(segments·bins) where γ ≈ 0).
    pub squared_coherence: f64,
}

/// Coherency and squared coherence in the eight ISO octave bands centred at 2^k/64 cycles/m
/// (k = 0..7, 0.0156–2 cycles/m; edges ×/÷ √2), skipping bands with no bin.
pub fn coherence_bands(psd: &Psd) -> Vec<CoherenceBand> {
    (0..8)
        .filter_map(|k| {
            let c = 2f64.powi(k) / 64.0;
            let (lo, hi) = (c / 2f64.sqrt(), c * 2f64.sqrt());
            let (mut ll, mut rr, mut re, mut im, mut bins) = (0.0, 0.0, 0.0, 0.0, 0);
            for (i, &n) in psd.n_cycles_per_m.iter().enumerate() {
                if n >= lo && n < hi && n > 0.0 {
                    ll += psd.left_m3[i];
                    rr += psd.right_m3[i];
                    re += psd.cross_re_m3[i];
                    im += psd.cross_im_m3[i];
                    bins += 1;
                }
            }
            (bins > 0 && ll > 0.0 && rr > 0.0).then(|| CoherenceBand {
                centre_cycles_per_m: c,
                bins,
                coherency: re / (ll * rr).sqrt(),
                squared_coherence: (re * re + im * im) / (ll * rr),
            })
        })
        .collect()
}

/// International Roughness Index of one track, m/km (= mm/m): the golden quarter car at
/// 80 km/h on the 250 mm moving-average slope, as in Sayers' reference algorithm (ASTM E1926;
/// roads.md §8.1). Mean of |z_s' − z_u'| over the profile.
///
/// # Errors
/// Spacing not positive, spacing above 0.25 m, or a profile shorter than 11 m + 0.25 m.
pub fn iri_m_per_km(track_m: &[f64], dx_m: f64) -> RoadResult<f64> {
    positive("dx_m", dx_m, "m")?;
    if dx_m > 0.25 {
        return Err(RoadError::InvalidParameter {
            field: "dx_m".into(),
            value: dx_m,
            unit: "m",
            requirement: "<= 0.25 m for the IRI".into(),
        });
    }
    let ibase = ((0.25 / dx_m).round() as usize).max(1);
    let i11 = (11.0 / dx_m).round() as usize;
    if track_m.len() <= i11.max(ibase) + 1 {
        return Err(RoadError::Inconsistent(format!(
            "the IRI needs a profile longer than 11.25 m, got {} m",
            (track_m.len().saturating_sub(1)) as f64 * dx_m
        )));
    }
    let (k1, k2, c, mu) = (653.0, 63.3, 6.0, 0.15);
    let v = 80.0 / 3.6;
    let a = Matrix4::new(
        0.0,
        1.0,
        0.0,
        0.0, //
        -k2,
        -c,
        k2,
        c, //
        0.0,
        0.0,
        0.0,
        1.0, //
        k2 / mu,
        c / mu,
        -(k1 + k2) / mu,
        -c / mu,
    );
    let b = Vector4::new(0.0, 0.0, 0.0, k1 / mu);
    let dt = dx_m / v;
    let st = (a * dt).exp();
    let ainv = a
        .try_inverse()
        .ok_or_else(|| RoadError::Format("IRI golden-car matrix is singular".into()))?;
    let pr = ainv * (st - Matrix4::identity()) * b;
    let y0 = (track_m[i11] - track_m[0]) / (i11 as f64 * dx_m);
    let mut x = Vector4::new(y0, 0.0, y0, 0.0);
    let base = dx_m * ibase as f64;
    let steps = track_m.len() - ibase;
    let mut sum = 0.0;
    for i in 0..steps {
        let slope = (track_m[i + ibase] - track_m[i]) / base;
        x = st * x + pr * slope;
        sum += (x[0] - x[2]).abs();
    }
    Ok(1000.0 * sum / steps as f64)
}

/// Expected IRI of an ISO road with w = 2, m/km: `0.543·√(Gd(n0)/1e-6 m³)` (roads.md §8.2).
pub fn iri_expected_m_per_km(gd_n0_m3: f64) -> f64 {
    0.543 * (gd_n0_m3 / 1e-6).sqrt()
}

/// The inverse of [`iri_expected_m_per_km`]: the Gd(n0) (w = 2) of an ISO road with IRI
/// `iri_m_per_km`, m³: `(IRI/0.543)²·1e-6`. For example IRI 2 m/km ↔ 13.6e-6 m³ (class A),
/// 6 m/km ↔ 122e-6 m³ (class B).
pub fn gd_n0_m3_from_iri(iri_m_per_km: f64) -> f64 {
    (iri_m_per_km / 0.543).powi(2) * 1e-6
}

/// Sample excess-free kurtosis E[(x − x̄)⁴]/σ⁴ (3 for a Gaussian).
pub fn kurtosis(x: &[f64]) -> f64 {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let m2 = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    let m4 = x.iter().map(|v| (v - mean).powi(4)).sum::<f64>() / n;
    m4 / (m2 * m2)
}

/// Everything `ridesim road analyze` reports about a two-track profile.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ProfileAnalysis {
    /// Sample spacing, m.
    pub dx_m: f64,
    /// Profile length, m.
    pub length_m: f64,
    /// Lower edge of the bins used in the fits, cycles/m.
    pub fit_n_min_cycles_per_m: f64,
    /// Upper edge of the bins used in the fits, cycles/m.
    pub fit_n_max_cycles_per_m: f64,
    /// Fit of the left track.
    pub left: TrackFit,
    /// Fit of the right track.
    pub right: TrackFit,
    /// Mean of the two tracks' Gd(n0) (w = 2), m³.
    pub gd_n0_m3: f64,
    /// The ISO class containing `gd_n0_m3`.
    pub class: Iso8608Class,
    /// IRI of the left track, m/km (`None` if the profile is too short or too coarse).
    pub iri_left_m_per_km: Option<f64>,
    /// IRI of the right track, m/km.
    pub iri_right_m_per_km: Option<f64>,
    /// Left/right coherence by octave band.
    pub coherence: Vec<CoherenceBand>,
    /// The Welch spectra.
    pub psd: Psd,
}

/// Analyses a two-track profile: Welch PSD, class and waviness fits over the band, IRI per
/// track and coherence by octave band.
///
/// # Errors
/// A profile too short for a PSD, or a band with fewer than 3 bins or 2 one-third-octave bands.
pub fn analyze(
    profile: &TwoTrackProfile,
    options: &AnalysisOptions,
) -> RoadResult<ProfileAnalysis> {
    positive("n_min_cycles_per_m", options.n_min_cycles_per_m, "cycles/m")?;
    positive("n_max_cycles_per_m", options.n_max_cycles_per_m, "cycles/m")?;
    let psd = welch(profile, options.segment_samples)?;
    let nyq = 0.5 / profile.dx_m;
    let lo = options.n_min_cycles_per_m + EDGE_BINS * psd.dn_cycles_per_m;
    let hi = options.n_max_cycles_per_m.min(0.8 * nyq);
    let fit = |p: &[f64]| {
        fit_track(&psd.n_cycles_per_m, p, psd.dn_cycles_per_m, lo, hi).ok_or_else(|| {
            RoadError::Inconsistent(format!(
                "cannot fit the ISO 8608 PSD: the fit band {lo:.4}–{hi:.4} cycles/m needs 3 bins and 2 non-zero one-third-octave bands (bin spacing {:.4} cycles/m): use a longer or non-flat profile, or a wider band",
                psd.dn_cycles_per_m
            ))
        })
    };
    let left = fit(&psd.left_m3)?;
    let right = fit(&psd.right_m3)?;
    let gd = 0.5 * (left.gd_n0_m3 + right.gd_n0_m3);
    Ok(ProfileAnalysis {
        dx_m: profile.dx_m,
        length_m: profile.length_m(),
        fit_n_min_cycles_per_m: lo,
        fit_n_max_cycles_per_m: hi,
        left,
        right,
        gd_n0_m3: gd,
        class: Iso8608Class::containing(gd),
        iri_left_m_per_km: iri_m_per_km(&profile.left_m, profile.dx_m).ok(),
        iri_right_m_per_km: iri_m_per_km(&profile.right_m, profile.dx_m).ok(),
        coherence: coherence_bands(&psd),
        psd,
    })
}

/// What the octave-band coherency of [`coherence_bands`] converges to for a road with
/// coherence `model`: γ(n) averaged over the band's bins `n_cycles_per_m` (those in
/// [c/√2, c·√2) for the centre c) with the PSD weights n^−w. NaN if the band holds no bin.
pub fn expected_band_coherency(
    model: crate::CoherenceModel,
    track_m: f64,
    class_hint: Option<Iso8608Class>,
    waviness: f64,
    n_cycles_per_m: &[f64],
    centre_cycles_per_m: f64,
) -> f64 {
    let (lo, hi) = (
        centre_cycles_per_m / 2f64.sqrt(),
        centre_cycles_per_m * 2f64.sqrt(),
    );
    let (mut num, mut den) = (0.0, 0.0);
    for &n in n_cycles_per_m
        .iter()
        .filter(|n| **n >= lo && **n < hi && **n > 0.0)
    {
        let w = n.powf(-waviness);
        num += w * model.coherency(n, track_m, class_hint);
        den += w;
    }
    num / den
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn welch_of_white_noise_is_flat() {
        // A deterministic pseudo-random sequence (LCG) with variance 1/12: PSD = 2·σ²·Δx.
        let mut s = 12345u64;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let l: Vec<f64> = (0..65536).map(|_| next()).collect();
        let p = TwoTrackProfile::new(0.1, l.clone(), l).unwrap();
        let psd = welch(&p, 1024).unwrap();
        let mean = psd.left_m3[1..512].iter().sum::<f64>() / 511.0;
        assert!((mean / (2.0 / 12.0 * 0.1) - 1.0).abs() < 0.03, "{mean}");
        let bands = coherence_bands(&psd);
        assert!(bands.iter().all(|b| (b.coherency - 1.0).abs() < 1e-12));
    }

    #[test]
    fn iri_conversion_round_trips() {
        for c in Iso8608Class::ALL {
            let g = c.gd_n0_m3();
            assert!((gd_n0_m3_from_iri(iri_expected_m_per_km(g)) / g - 1.0).abs() < 1e-12);
        }
        assert_eq!(
            Iso8608Class::containing(gd_n0_m3_from_iri(2.0)),
            Iso8608Class::A
        );
        assert_eq!(
            Iso8608Class::containing(gd_n0_m3_from_iri(6.0)),
            Iso8608Class::B
        );
    }

    #[test]
    fn iri_of_flat_and_tilted_roads_is_zero() {
        let flat = vec![0.0; 2000];
        assert_eq!(iri_m_per_km(&flat, 0.05).unwrap(), 0.0);
        let tilted: Vec<f64> = (0..2000).map(|i| 0.02 * i as f64 * 0.05).collect();
        assert!(iri_m_per_km(&tilted, 0.05).unwrap() < 1e-9);
        assert!(iri_m_per_km(&flat[..100], 0.05).is_err());
        assert!(iri_m_per_km(&flat, 0.5).is_err());
    }
}
