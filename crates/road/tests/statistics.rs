//! Statistical checks of the generator with the tolerances of roads.md §10 (backed there by a
//! 200-seed Monte Carlo): Welch PSD fits, class recovery A–H, Gaussian slopes, coherency of
//! every coherence model, IRI of class-mean roads, determinism. Each test runs a few seeds of
//! 2–10 km roads; the whole file takes a few seconds in release.

use ridesim_road::{
    AmplitudeMode, AnalysisOptions, CoherenceModel, Iso8608Class, RoadSpec, TwoTrackProfile,
    analyze, coherence_bands, generate, iri_expected_m_per_km, iri_m_per_km, kurtosis, welch,
};

/// Mean track of the paper vehicle (1.511 and 1.559 m), m.
const TRACK_M: f64 = 1.535;

fn spec(class: Iso8608Class, length_m: f64, seed: u64, amplitudes: AmplitudeMode) -> RoadSpec {
    RoadSpec {
        length_m,
        seed,
        amplitudes,
        ..RoadSpec::class_preset(class)
    }
}

#[test]
fn psd_fit_matches_target_over_seeds() {
    // Class C, 2 km, Δx = 0.05 m: Gd(n0) (w = 2, band mean) within ±10 %, free w within ±0.1,
    // for every seed, both tracks and both amplitude modes.
    for amplitudes in [AmplitudeMode::Rayleigh, AmplitudeMode::Deterministic] {
        let mut ratios = Vec::new();
        for seed in 1..=6 {
            let s = spec(Iso8608Class::C, 2000.0, seed, amplitudes);
            let p = generate(&s, TRACK_M).unwrap();
            let a = analyze(&p, &AnalysisOptions::default()).unwrap();
            for fit in [a.left, a.right] {
                let r = fit.gd_n0_m3 / s.effective_gd_n0_m3();
                eprintln!(
                    "{amplitudes} seed {seed}: Gd ratio {r:.3}, w {:.3}, free Gd ratio {:.3}",
                    fit.free_waviness,
                    fit.free_gd_n0_m3 / 256e-6
                );
                assert!(
                    (r - 1.0).abs() < 0.10,
                    "{amplitudes} seed {seed}: Gd(n0) ratio {r}"
                );
                assert!(
                    (fit.free_waviness - 2.0).abs() < 0.1,
                    "{amplitudes} seed {seed}: w = {}",
                    fit.free_waviness
                );
                assert_eq!(fit.class, Iso8608Class::C);
                ratios.push(r);
            }
        }
        // The mean over 12 tracks is much tighter (σ ≈ 0.018/√12 per roads.md §10).
        let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
        assert!(
            (mean - 1.0).abs() < 0.03,
            "{amplitudes}: mean Gd ratio {mean}"
        );
    }
}

#[test]
fn class_is_recovered_for_every_class() {
    for (i, class) in Iso8608Class::ALL.into_iter().enumerate() {
        let s = spec(class, 2000.0, 100 + i as u64, AmplitudeMode::Rayleigh);
        let p = generate(&s, TRACK_M).unwrap();
        let a = analyze(&p, &AnalysisOptions::default()).unwrap();
        let r = a.gd_n0_m3 / class.gd_n0_m3();
        assert_eq!(a.class, class, "ratio {r}");
        assert!((r - 1.0).abs() < 0.10, "{class}: ratio {r}");
    }
}

#[test]
fn slopes_are_gaussian() {
    // Kurtosis of the slope Δz within 3 ± 0.2 (the displacement kurtosis is dominated by a few
    // long waves and is not tested tightly, roads.md §10).
    for amplitudes in [AmplitudeMode::Rayleigh, AmplitudeMode::Deterministic] {
        for seed in [3, 4] {
            let p = generate(&spec(Iso8608Class::D, 2000.0, seed, amplitudes), TRACK_M).unwrap();
            for z in [&p.left_m, &p.right_m] {
                let slope: Vec<f64> = z.windows(2).map(|w| w[1] - w[0]).collect();
                let k = kurtosis(&slope);
                assert!(
                    (k - 3.0).abs() < 0.2,
                    "{amplitudes} seed {seed}: slope kurtosis {k}"
                );
            }
        }
    }
}

/// The PSD-weighted band average of γ over the Welch bins of one octave band (what the band
/// coherency estimator converges to).
fn band_target(s: &RoadSpec, n: &[f64], centre: f64) -> f64 {
    let (lo, hi) = (centre / 2f64.sqrt(), centre * 2f64.sqrt());
    let (mut num, mut den) = (0.0, 0.0);
    for &f in n.iter().filter(|f| **f >= lo && **f < hi && **f > 0.0) {
        let g = s.displacement_psd_m3(f).max(1e-30 * s.effective_gd_n0_m3());
        num += s.coherency(f, TRACK_M) * g;
        den += g;
    }
    num / den
}

#[test]
fn coherency_by_octave_band_matches_each_model() {
    // 10 km, 3 seeds per model: mean band coherency within ±0.1 of the model's γ (weighted over
    // the band's bins), in every octave band 0.0156–2 cycles/m.
    for model in CoherenceModel::ALL {
        for amplitudes in [AmplitudeMode::Rayleigh, AmplitudeMode::Deterministic] {
            let mut sums = [0.0; 8];
            let mut n_cycles = Vec::new();
            let seeds = [11, 12, 13];
            let mut s = spec(Iso8608Class::C, 10_000.0, 0, amplitudes);
            s.coherence = model;
            for seed in seeds {
                s.seed = seed;
                let p = generate(&s, TRACK_M).unwrap();
                let psd = welch(&p, 4096).unwrap();
                let bands = coherence_bands(&psd);
                assert_eq!(bands.len(), 8);
                for (sum, b) in sums.iter_mut().zip(&bands) {
                    *sum += b.coherency / seeds.len() as f64;
                }
                n_cycles = psd.n_cycles_per_m.clone();
            }
            for (k, est) in sums.iter().enumerate() {
                let centre = 2f64.powi(k as i32) / 64.0;
                let target = band_target(&s, &n_cycles, centre);
                eprintln!(
                    "{model} {amplitudes} n = {centre:.4}: coherency {est:.3}, target {target:.3}"
                );
                assert!(
                    (est - target).abs() < 0.1,
                    "{model} {amplitudes} band {centre}: {est} vs {target}"
                );
            }
        }
    }
}

#[test]
fn right_track_psd_is_the_target_too() {
    let mut s = spec(Iso8608Class::B, 3000.0, 21, AmplitudeMode::Rayleigh);
    s.coherence = CoherenceModel::Ammon;
    let a = analyze(&generate(&s, TRACK_M).unwrap(), &AnalysisOptions::default()).unwrap();
    assert!((a.right.gd_n0_m3 / 64e-6 - 1.0).abs() < 0.1);
    assert!((a.right.free_waviness - 2.0).abs() < 0.1);
}

#[test]
fn iri_of_class_mean_roads() {
    // Golden car on 3.3 km class-mean roads: within ±10 % of 0.543·√(Gd(n0)/1e-6) m/km.
    for (i, class) in [
        Iso8608Class::A,
        Iso8608Class::B,
        Iso8608Class::C,
        Iso8608Class::D,
        Iso8608Class::E,
    ]
    .into_iter()
    .enumerate()
    {
        let p = generate(
            &spec(class, 3300.0, 40 + i as u64, AmplitudeMode::Rayleigh),
            TRACK_M,
        )
        .unwrap();
        let iri = 0.5
            * (iri_m_per_km(&p.left_m, p.dx_m).unwrap()
                + iri_m_per_km(&p.right_m, p.dx_m).unwrap());
        let want = iri_expected_m_per_km(class.gd_n0_m3());
        eprintln!("{class}: IRI {iri:.2} m/km, expected {want:.2}");
        assert!(
            (iri / want - 1.0).abs() < 0.10,
            "{class}: IRI {iri} vs {want}"
        );
    }
}

#[test]
fn same_seed_same_bytes_different_seed_differs() {
    for amplitudes in [AmplitudeMode::Rayleigh, AmplitudeMode::Deterministic] {
        let s = spec(Iso8608Class::C, 500.0, 77, amplitudes);
        let a = generate(&s, TRACK_M).unwrap();
        let b = generate(&s, TRACK_M).unwrap();
        assert_eq!(a.to_csv(), b.to_csv());
        let bits = |p: &TwoTrackProfile| {
            p.left_m
                .iter()
                .chain(&p.right_m)
                .map(|v| v.to_bits())
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(&a), bits(&b));
        let c = generate(
            &RoadSpec {
                seed: 78,
                ..s.clone()
            },
            TRACK_M,
        )
        .unwrap();
        let differ = a
            .left_m
            .iter()
            .zip(&c.left_m)
            .filter(|(x, y)| x != y)
            .count();
        assert!(differ > a.len() * 9 / 10);
    }
}

#[test]
fn enveloping_filters_by_sinc_squared() {
    // The enveloped PSD over the unfiltered target follows sinc²(n·b) (b = 0.3 m).
    let mut s = spec(Iso8608Class::C, 4000.0, 5, AmplitudeMode::Deterministic);
    let plain = welch(&generate(&s, TRACK_M).unwrap(), 4096).unwrap();
    s.enveloping_length_m = Some(0.3);
    let env = welch(&generate(&s, TRACK_M).unwrap(), 4096).unwrap();
    for (i, &n) in plain.n_cycles_per_m.iter().enumerate() {
        if (0.5..2.5).contains(&n) {
            let h = ridesim_road::enveloping_transfer(n, 0.3);
            let r = env.left_m3[i] / plain.left_m3[i];
            assert!((r - h * h).abs() < 0.02, "n = {n}: ratio {r} vs {}", h * h);
        }
    }
}
