//! Frequency-domain solution of the linear model (linear tire contact): the expected RMS values of
//! every drive statistic for a stationary Gaussian road, without simulating.
//!
//! For road inputs y = [y_FL, y_FR, y_RL, y_RR] the one-sided cross-spectral matrix at temporal
//! frequency f = n·v is, with G(f) = G_d(n)/v, coherency γ(n) between the tracks and the
//! wheelbase delay τ = L/v (rear = front delayed, S_ab = E[Y_a Y_b*]):
//!
//! ```text
//!          FL        FR        RL          RR
//! FL  [    G        γG        G e^{jωτ}   γG e^{jωτ} ]
//! FR  [    γG       G         γG e^{jωτ}  G e^{jωτ}  ]
//! RL  [    ·        ·         G           γG         ]
//! RR  [    ·        ·         ·           G          ]   (Hermitian)
//! ```
//!
//! An output with transfer row T(f) (1×4, per metre of road under each wheel) has PSD
//! `S_o = T S_yy T^H` and variance `∫ S_o df`, integrated on a log-spaced grid over the road
//! band [n_min v, n_max v]. Transfers come from `H(jω) = (K − ω²M + jωC)⁻¹(K_r + jωC_r)`:
//! dynamic tire load `(k_t + jωc_t)(e_i − H_i)`, suspension travel `G_iᵀH`, accelerations
//! `−ω² H`, Wk weighting `|W_k(f)|`. A tire footprint of length L_i (the model's
//! `footprint_length_m`) filters wheel i's input by sinc(n·L_i): S_ab → S_ab·H_a·H_b.

use crate::comfort::wk_magnitude;
use crate::stats::{BodySummary, DriveSummary, WheelSummary};
use nalgebra::{Complex, SMatrix};
use ridesim_model::{Corners, Dof, Frf7x4, Model, Wheel};
use std::collections::BTreeMap;
use std::f64::consts::PI;

type C = Complex<f64>;
type Row4 = SMatrix<C, 1, 4>;
type Mat4c = SMatrix<C, 4, 4>;

/// The stationary road seen by the car, as spectra of the input signal each wheel actually
/// receives (for a sampled profile: the linear interpolant, whose spectrum also has images of
/// the road band around multiples of 1/Δx).
pub struct RoadSpectrum<'a> {
    /// One-sided spatial displacement PSD of each track at spatial frequency n, m³ (n in
    /// cycles/m), including every filter the time-domain input applies.
    pub track_psd_m3: &'a dyn Fn(f64) -> f64,
    /// One-sided left/right cross-spectral density (real part), m³; γ·G for a single band.
    pub cross_psd_m3: &'a dyn Fn(f64) -> f64,
    /// Spatial-frequency bands (cycles/m) where the PSD is non-zero; each is integrated on its
    /// own grid (log-spaced when it spans more than a decade).
    pub bands_cycles_per_m: Vec<(f64, f64)>,
}

/// The bands (cycles/m) of a road band [`lo`, `hi`] and its `images` images on each side of
/// the multiples k/Δx (k = 1 … `images`) that the linear interpolant of a profile sampled at
/// `dx_m` adds: the band itself, then for each k the images below and above k/Δx, for
/// [`RoadSpectrum::bands_cycles_per_m`] (no images for `images` ≤ 0).
pub fn image_bands(lo: f64, hi: f64, dx_m: f64, images: i32) -> Vec<(f64, f64)> {
    let mut bands = vec![(lo, hi)];
    for k in 1..=images {
        let c = f64::from(k) / dx_m;
        bands.push((c - hi, c - lo));
        bands.push((c + lo, c + hi));
    }
    bands
}

/// Number of frequency points of the integration grid per band spanning more than a decade
/// (log-spaced; odd, for Simpson's rule in ln f). With the band ends inside the band, 1001
/// points agree with a 16 000-point trapezoid within 1.2e-8 of the DLC over the whole default
/// sweep, and with a 200 001-point brute force within 1e-10 (`tests/spectral_quadrature.rs`).
pub const GRID_POINTS: usize = 1001;

/// Number of frequency points of a band spanning at most a decade (the interpolation images:
/// linearly spaced; odd, for Simpson's rule).
pub const NARROW_GRID_POINTS: usize = 251;

/// The expected vibration dose value factor for a Gaussian signal: `E[a⁴] = 3σ⁴`, so
/// VDV = (3 σ⁴ T)^¼ = 3^¼ σ T^¼ ≈ 1.316 σ T^¼ (ISO 2631-1's "estimated VDV" uses 1.4).
pub const GAUSSIAN_VDV_FACTOR: f64 = 1.316_074_012_952_492_5;

/// Standard normal CDF Φ(x) (via erfc, |error| < 1.2e-7).
pub fn normal_cdf(x: f64) -> f64 {
    0.5 * erfc(-x / std::f64::consts::SQRT_2)
}

/// Complementary error function (Numerical Recipes' Chebyshev fit, fractional error < 1.2e-7).
fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let r = t
        * (-z * z - 1.26551223
            + t * (1.00002368
                + t * (0.37409196
                    + t * (0.09678418
                        + t * (-0.18628806
                            + t * (0.27886807
                                + t * (-1.13520398
                                    + t * (1.48851587 + t * (-0.82215223 + t * 0.17087277)))))))))
            .exp();
    if x >= 0.0 { r } else { 2.0 - r }
}

/// The moving-average transfer sinc(n·L) = sin(πnL)/(πnL) of a contact length L at spatial
/// frequency n (1 for a point contact, L = 0).
pub fn footprint_transfer(n_cycles_per_m: f64, length_m: f64) -> f64 {
    let x = PI * n_cycles_per_m * length_m;
    if x.abs() < 1e-9 { 1.0 } else { x.sin() / x }
}

/// The 4×4 cross-spectral matrix of the wheel inputs at temporal frequency `f_hz`, m²/Hz, each
/// wheel's input filtered by its footprint (contact length `footprint_length_m`, FL, FR, RL,
/// RR; 0 = point contact): S_ab·H_a·H_b with the real transfer H = sinc(n·L).
pub fn input_cross_spectrum(
    road: &RoadSpectrum,
    wheelbase_m: f64,
    speed_m_per_s: f64,
    f_hz: f64,
    footprint_length_m: &[f64; 4],
) -> Mat4c {
    let n = f_hz / speed_m_per_s;
    let g = (road.track_psd_m3)(n) / speed_m_per_s;
    let cross = (road.cross_psd_m3)(n) / speed_m_per_s;
    let e = C::from_polar(1.0, 2.0 * PI * f_hz * wheelbase_m / speed_m_per_s);
    let gc = C::new(g, 0.0);
    let lr = C::new(cross, 0.0);
    // Index order FL, FR, RL, RR.
    let mut s = Mat4c::zeros();
    s[(0, 0)] = gc;
    s[(1, 1)] = gc;
    s[(2, 2)] = gc;
    s[(3, 3)] = gc;
    s[(0, 1)] = lr;
    s[(2, 3)] = lr;
    s[(0, 2)] = gc * e;
    s[(1, 3)] = gc * e;
    s[(0, 3)] = lr * e;
    s[(1, 2)] = lr * e;
    for a in 0..4 {
        for b in 0..a {
            s[(a, b)] = s[(b, a)].conj();
        }
    }
    if footprint_length_m.iter().any(|&l| l > 0.0) {
        let h = footprint_length_m.map(|l| footprint_transfer(n, l));
        for a in 0..4 {
            for b in 0..4 {
                s[(a, b)] *= h[a] * h[b];
            }
        }
    }
    s
}

/// `t S tᴴ` for a Hermitian S: Σ_a |t_a|² S_aa + 2 Re Σ_{a<b} t_a S_ab t̄_b (half the
/// products of the full form).
#[inline]
fn quad(t: &Row4, s: &Mat4c) -> f64 {
    let mut diag = 0.0;
    let mut off = 0.0;
    for a in 0..4 {
        diag += t[a].norm_sqr() * s[(a, a)].re;
        for b in a + 1..4 {
            off += (t[a] * s[(a, b)] * t[b].conj()).re;
        }
    }
    diag + 2.0 * off
}

/// The integration grid (temporal frequencies, Hz) of the road bands at `speed_m_per_s`.
fn grid(road: &RoadSpectrum, speed_m_per_s: f64) -> Vec<Vec<f64>> {
    road.bands_cycles_per_m
        .iter()
        .filter(|(a, b)| b > a && *a > 0.0)
        .map(|&(a, b)| {
            // The ends are moved inside the band by 16 ulps: the road PSD is zero outside it,
            // and an end point computed at n = a or b can round to just outside (f = n·v, then
            // n = f / v, and exp(ln(f_hi / f_lo)) ≠ f_hi / f_lo), dropping the end's value, an
            // O(h) error of the whole integral (up to 1e-3 of the DLC where the load PSD is
            // flat at the band's top, as with tire damping). The width lost is 3e-15.
            let nudge = 16.0 * f64::EPSILON;
            let (f_lo, f_hi) = (
                a * speed_m_per_s * (1.0 + nudge),
                b * speed_m_per_s * (1.0 - nudge),
            );
            let mut band: Vec<f64> = if f_hi / f_lo > 10.0 {
                let ratio = (f_hi / f_lo).ln();
                (0..GRID_POINTS)
                    .map(|k| f_lo * (ratio * k as f64 / (GRID_POINTS - 1) as f64).exp())
                    .collect()
            } else {
                let n = NARROW_GRID_POINTS;
                (0..n)
                    .map(|k| f_lo + (f_hi - f_lo) * k as f64 / (n - 1) as f64)
                    .collect()
            };
            // Exactly the (nudged) ends.
            band[0] = f_lo;
            *band.last_mut().expect("points") = f_hi;
            band
        })
        .collect()
}

/// The one-sided PSDs at temporal frequency `f_hz` of, in order: the dynamic tire loads FL, FR,
/// RL, RR (N²/Hz), the suspension travels (m²/Hz), the heave acceleration, its Wk-weighted
/// value ((m/s²)²/Hz), the roll and pitch accelerations ((rad/s²)²/Hz). `None` where the dynamic
/// stiffness is singular (an undamped model exactly at a natural frequency).
fn point_psd(
    model: &Model,
    road: &RoadSpectrum,
    l: f64,
    speed_m_per_s: f64,
    f: f64,
    footprint: &[f64; 4],
) -> Option<[f64; 12]> {
    let h = model.frequency_response(f)?;
    Some(point_psd_with(
        model,
        &h,
        road,
        l,
        speed_m_per_s,
        f,
        footprint,
    ))
}

/// [`point_psd`] from the frequency response `h` at `f`.
fn point_psd_with(
    model: &Model,
    h: &Frf7x4,
    road: &RoadSpectrum,
    l: f64,
    speed_m_per_s: f64,
    f: f64,
    footprint: &[f64; 4],
) -> [f64; 12] {
    let w = 2.0 * PI * f;
    let s = input_cross_spectrum(road, l, speed_m_per_s, f, footprint);
    let mut vals = [0.0; 12];
    for wh in Wheel::ALL {
        let i = wh.index();
        let r = wh.dof().index();
        let c = &model.corners[wh];
        let kt = C::new(c.tire_stiffness_n_per_m, w * c.tire_damping_n_s_per_m);
        let t_load = Row4::from_fn(|_, a| {
            let own = if a == i {
                C::new(1.0, 0.0)
            } else {
                C::new(0.0, 0.0)
            };
            kt * (own - h[(r, a)])
        });
        let g = model.geometry_vector(wh);
        let t_travel = Row4::from_fn(|_, a| (0..7).map(|j| h[(j, a)] * g[j]).sum());
        vals[i] = quad(&t_load, &s);
        vals[4 + i] = quad(&t_travel, &s);
    }
    let acc = |d: Dof| Row4::from_fn(|_, a| h[(d.index(), a)] * (-w * w));
    vals[8] = quad(&acc(Dof::Heave), &s);
    vals[9] = vals[8] * wk_magnitude(f).powi(2);
    vals[10] = quad(&acc(Dof::Roll), &s);
    vals[11] = quad(&acc(Dof::Pitch), &s);
    vals
}

/// The frequency responses of a model on a grid, kept for the next drives on the same grid:
/// a study drives every road class with the same model and speed, and the road enters the
/// spectral solution only through the input spectrum, so the responses (most of the cost) are
/// shared. Thread-local and small (the last [`FRF_CACHE_ENTRIES`] grids); the values are the
/// same whether they come from the cache or not.
type FrfGrid = std::rc::Rc<Vec<Option<Frf7x4>>>;

/// Grids kept per thread (about 1.4 MB each for the default grid with four images).
const FRF_CACHE_ENTRIES: usize = 4;

thread_local! {
    static FRF_CACHE: std::cell::RefCell<Vec<(Vec<u64>, FrfGrid)>> =
        const { std::cell::RefCell::new(Vec::new()) };
}

/// The bits that determine the responses on a grid: the model's matrices and the grid.
fn frf_key(model: &Model, grid: &[Vec<f64>]) -> Vec<u64> {
    let mut k = Vec::with_capacity(4 * 49 + 2 * 28 + grid.iter().map(Vec::len).sum::<usize>());
    for m in [&model.mass, &model.stiffness, &model.damping] {
        k.extend(m.iter().map(|x| x.to_bits()));
    }
    for m in [&model.road_stiffness, &model.road_damping] {
        k.extend(m.iter().map(|x| x.to_bits()));
    }
    for band in grid {
        k.push(band.len() as u64);
        k.extend(band.iter().map(|x| x.to_bits()));
    }
    k
}

fn frf_grid(model: &Model, grid: &[Vec<f64>]) -> FrfGrid {
    let key = frf_key(model, grid);
    if let Some(hit) = FRF_CACHE.with_borrow_mut(|c| {
        let i = c.iter().position(|(k, _)| *k == key)?;
        let e = c.remove(i);
        let grid = e.1.clone();
        c.push(e);
        Some(grid)
    }) {
        return hit;
    }
    let values: FrfGrid = std::rc::Rc::new(
        grid.iter()
            .flatten()
            .map(|&f| model.frequency_response(f))
            .collect(),
    );
    FRF_CACHE.with_borrow_mut(|c| {
        if c.len() >= FRF_CACHE_ENTRIES {
            c.remove(0);
        }
        c.push((key, values.clone()));
    });
    values
}

/// The linear model's response spectra at chosen frequencies (one-sided PSDs): what the
/// variances of [`expected_summary`] integrate.
#[derive(Clone, Debug, PartialEq)]
pub struct ResponsePsd {
    /// Temporal frequencies, Hz.
    pub f_hz: Vec<f64>,
    /// Dynamic tire load PSD per wheel (FL, FR, RL, RR), N²/Hz.
    pub tire_load_n2_per_hz: Corners<Vec<f64>>,
    /// Heave acceleration at the CG, (m/s²)²/Hz.
    pub heave_acc_m2_s4_per_hz: Vec<f64>,
    /// ISO 2631-1 Wk-weighted heave acceleration, (m/s²)²/Hz.
    pub heave_acc_wk_m2_s4_per_hz: Vec<f64>,
    /// Roll acceleration, (rad/s²)²/Hz.
    pub roll_acc_rad2_s4_per_hz: Vec<f64>,
    /// Pitch acceleration, (rad/s²)²/Hz.
    pub pitch_acc_rad2_s4_per_hz: Vec<f64>,
}

/// The response PSDs of the linear model on a stationary road at constant speed, at each of
/// `f_hz` (NaN where the response is singular; 0 outside the road's bands).
pub fn response_psd(
    model: &Model,
    road: &RoadSpectrum,
    speed_m_per_s: f64,
    f_hz: &[f64],
) -> ResponsePsd {
    let l = model.wheelbase_m();
    let footprint = Wheel::ALL.map(|w| model.footprint_length_m[w]);
    let mut out = ResponsePsd {
        f_hz: f_hz.to_vec(),
        tire_load_n2_per_hz: Corners::from_fn(|_| Vec::with_capacity(f_hz.len())),
        heave_acc_m2_s4_per_hz: Vec::with_capacity(f_hz.len()),
        heave_acc_wk_m2_s4_per_hz: Vec::with_capacity(f_hz.len()),
        roll_acc_rad2_s4_per_hz: Vec::with_capacity(f_hz.len()),
        pitch_acc_rad2_s4_per_hz: Vec::with_capacity(f_hz.len()),
    };
    for &f in f_hz {
        let v = if f > 0.0 {
            point_psd(model, road, l, speed_m_per_s, f, &footprint).unwrap_or([f64::NAN; 12])
        } else {
            [0.0; 12]
        };
        for w in Wheel::ALL {
            out.tire_load_n2_per_hz[w].push(v[w.index()]);
        }
        out.heave_acc_m2_s4_per_hz.push(v[8]);
        out.heave_acc_wk_m2_s4_per_hz.push(v[9]);
        out.roll_acc_rad2_s4_per_hz.push(v[10]);
        out.pitch_acc_rad2_s4_per_hz.push(v[11]);
    }
    out
}

/// `∫ vals df` over one band by the trapezoidal rule (points without a value skipped).
fn trapezoid(band: &[f64], vals: &[Option<[f64; 12]>]) -> [f64; 12] {
    let mut out = [0.0; 12];
    let mut prev: Option<(f64, &[f64; 12])> = None;
    for (&f, v) in band.iter().zip(vals) {
        let Some(v) = v else { continue };
        if let Some((fp, pv)) = prev {
            let df = f - fp;
            for i in 0..12 {
                out[i] += 0.5 * (v[i] + pv[i]) * df;
            }
        }
        prev = Some((f, v));
    }
    out
}

/// `∫ vals df` over one band by composite Simpson's rule in the grid's own variable: ln f on a
/// log-spaced band (∫ g df = ∫ g·f d(ln f)), f on a linearly spaced one; `None` where it does
/// not apply (an even number of points, a point without a value), left to the trapezoid.
fn simpson(band: &[f64], vals: &[Option<[f64; 12]>]) -> Option<[f64; 12]> {
    let n = band.len();
    if n < 3 || n.is_multiple_of(2) {
        return None;
    }
    // Geometric spacing (log grid) or uniform: the ratio of successive steps tells (1 + 1/N
    // against 1 within rounding).
    let log = ((band[2] - band[1]) / (band[1] - band[0]) - 1.0).abs() > 1e-6;
    let h = if log {
        (band[n - 1] / band[0]).ln() / (n - 1) as f64
    } else {
        (band[n - 1] - band[0]) / (n - 1) as f64
    };
    let mut out = [0.0; 12];
    for (k, (&f, v)) in band.iter().zip(vals).enumerate() {
        let v = v.as_ref()?;
        let w = if k == 0 || k == n - 1 {
            1.0
        } else if k % 2 == 1 {
            4.0
        } else {
            2.0
        };
        let w = if log { w * f } else { w };
        for i in 0..12 {
            out[i] += w * v[i];
        }
    }
    Some(out.map(|x| x * h / 3.0))
}

/// Expected drive statistics of the linear model on a stationary Gaussian road at constant
/// speed. `duration_s` is used only for the VDV expectation [`GAUSSIAN_VDV_FACTOR`]·a_w·T^¼.
pub fn expected_summary(
    model: &Model,
    road: &RoadSpectrum,
    speed_m_per_s: f64,
    duration_s: f64,
) -> DriveSummary {
    let l = model.wheelbase_m();
    let footprint = Wheel::ALL.map(|w| model.footprint_length_m[w]);
    let grid = grid(road, speed_m_per_s);
    let frf = frf_grid(model, &grid);
    let mut responses = frf.iter();
    let mut totals = [0.0; 12];
    for band in grid {
        let vals: Vec<Option<[f64; 12]>> = band
            .iter()
            .map(|&f| {
                // The dynamic stiffness is regular for any damped model; an undamped model
                // exactly at a natural frequency has an infinite response there, and the point
                // is skipped.
                let h = responses
                    .next()
                    .expect("a response per grid point")
                    .as_ref()?;
                Some(point_psd_with(
                    model,
                    h,
                    road,
                    l,
                    speed_m_per_s,
                    f,
                    &footprint,
                ))
            })
            .collect();
        let band_totals = simpson(&band, &vals).unwrap_or_else(|| trapezoid(&band, &vals));
        for (t, b) in totals.iter_mut().zip(band_totals) {
            *t += b;
        }
    }
    let load: [f64; 4] = std::array::from_fn(|i| totals[i]);
    let travel: [f64; 4] = std::array::from_fn(|i| totals[4 + i]);
    let (heave, wk, roll, pitch) = (totals[8], totals[9], totals[10], totals[11]);
    let wheels: BTreeMap<String, WheelSummary> = Wheel::ALL
        .iter()
        .map(|&wh| {
            let i = wh.index();
            let st = model.static_tire_load_n[wh];
            let sigma = load[i].sqrt();
            let dlc = sigma / st;
            (
                wh.key().to_string(),
                WheelSummary {
                    static_load_n: st,
                    dynamic_load_rms_n: sigma,
                    dlc,
                    min_load_n: None,
                    lift_off_fraction: if dlc > 0.0 {
                        normal_cdf(-1.0 / dlc)
                    } else {
                        0.0
                    },
                    suspension_travel_rms_m: travel[i].sqrt(),
                    suspension_travel_max_m: None,
                    suspension_elements: None,
                },
            )
        })
        .collect();
    let aw = wk.sqrt();
    DriveSummary {
        wheels,
        body: BodySummary {
            heave_acc_rms_m_s2: heave.sqrt(),
            heave_acc_wk_rms_m_s2: aw,
            vdv_m_s1_75: GAUSSIAN_VDV_FACTOR * aw * duration_s.max(0.0).powf(0.25),
            roll_acc_rms_rad_s2: roll.sqrt(),
            pitch_acc_rms_rad_s2: pitch.sqrt(),
        },
        evaluated_duration_s: duration_s,
        newmark_iterations: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_grid_point_lies_inside_its_band() {
        // The road PSD is zero outside a band, so a grid end whose n = f / v rounds outside
        // drops its value from the integral (an O(h) error); the ends are nudged inside. Bands
        // of a class C road at 5 cm with two images each side, at 500 speeds.
        let zero = |_: f64| 0.0;
        let (lo, hi, dx) = (0.011, 2.83, 0.05);
        let bands = image_bands(lo, hi, dx, 2);
        let road = RoadSpectrum {
            track_psd_m3: &zero,
            cross_psd_m3: &zero,
            bands_cycles_per_m: bands.clone(),
        };
        for i in 0..500 {
            let v = 1.0 + 0.0731 * i as f64;
            for (band, &(a, b)) in grid(&road, v).iter().zip(&bands) {
                for &f in [band[0], band[band.len() - 1]].iter() {
                    let n = f / v;
                    assert!(a <= n && n <= b, "v = {v}: n = {n} outside [{a}, {b}]");
                }
            }
        }
    }

    #[test]
    fn gaussian_vdv_factor() {
        assert!((GAUSSIAN_VDV_FACTOR - 3f64.powf(0.25)).abs() < 1e-15);
    }

    #[test]
    fn normal_cdf_values() {
        assert!((normal_cdf(0.0) - 0.5).abs() < 1e-7);
        assert!((normal_cdf(-1.0) - 0.158_655_25).abs() < 1e-6);
        assert!((normal_cdf(-3.0) - 0.001_349_90).abs() < 1e-7);
        assert!((normal_cdf(2.0) - 0.977_249_87).abs() < 1e-6);
    }
}
