//! Left/right (two-track) coherence models. Each gives the real **coherency** γ(n) =
//! G_LR/√(G_LL·G_RR) between the two wheel paths a track width B apart; the squared coherence
//! (what `mscohere` returns) is γ². The generator realises exactly this γ in expectation through
//! `Z_R = γ·Z_L + √(1 − γ²)·Z_I` (roads.md §3.5).

use crate::class::Iso8608Class;
use crate::error::RoadError;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::fmt;
use std::str::FromStr;

/// Narrowest distance between the two wheel paths (the track width B) a road call accepts, m:
/// the least vehicle track of `ridesim_model::PHYSICAL_RANGES`.
pub const MIN_TRACK_M: f64 = 0.1;

/// Widest track width B a road call accepts, m: the largest vehicle track of
/// `ridesim_model::PHYSICAL_RANGES` (a wider B only ever meant a mistyped value: 1e308 m gave
/// NaN coherences).
pub const MAX_TRACK_M: f64 = 10.0;

/// Checks a track width B (`track_m`: the coherence model's B, the wheel paths of an OpenCRG
/// road): finite and in [[`MIN_TRACK_M`], [`MAX_TRACK_M`]].
///
/// # Errors
/// [`RoadError::InvalidParameter`] naming `track_m`, the value and m.
pub fn check_track_m(track_m: f64) -> Result<f64, RoadError> {
    if (MIN_TRACK_M..=MAX_TRACK_M).contains(&track_m) {
        Ok(track_m)
    } else {
        Err(RoadError::InvalidParameter {
            field: "track_m".into(),
            value: track_m,
            unit: "m",
            requirement: format!("in [{MIN_TRACK_M}, {MAX_TRACK_M}] m (a vehicle's track)"),
        })
    }
}

/// How the right track is correlated with the left one.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CoherenceModel {
    /// Isotropic road surface (Dodds & Robson 1973; Kamash & Robson 1978), the default: for the
    /// ISO waviness w = 2, `γ(Ω) = ΩB·K1(ΩB)` with Ω = 2πn and K1 the modified Bessel function
    /// of the second kind. No free parameter. Used with the w = 2 form for every waviness.
    #[default]
    Isotropic,
    /// Ammon-type model `γ(Ω) = [1 + (Ω·B^a/Ω_p)^w]^−p` with per-class parameters for A–E
    /// (Ammon 1997; Löhe & Zehelein 2005; values as in Project Chrono's
    /// `RandomSurfaceTerrain`), read as the coherency γ. See [`AmmonParameters::for_class`] for
    /// the classes F–H and for custom roughness.
    Ammon,
    /// Identical tracks (γ = 1): pure heave and pitch excitation, no roll.
    Full,
    /// Independent tracks (γ = 0).
    Independent,
}

impl CoherenceModel {
    /// All models.
    pub const ALL: [CoherenceModel; 4] = [
        CoherenceModel::Isotropic,
        CoherenceModel::Ammon,
        CoherenceModel::Full,
        CoherenceModel::Independent,
    ];

    /// The name used in JSON and on the command line.
    pub const fn key(self) -> &'static str {
        match self {
            CoherenceModel::Isotropic => "isotropic",
            CoherenceModel::Ammon => "ammon",
            CoherenceModel::Full => "full",
            CoherenceModel::Independent => "independent",
        }
    }

    /// The coherency γ(n) in [0, 1] between two parallel tracks `track_m` apart at spatial
    /// frequency `n_cycles_per_m`: exactly the γ the generator realises.
    ///
    /// `class_hint` selects the Ammon parameters (ignored by the other models); `None` uses
    /// class C. [`crate::RoadSpec::class_hint`] gives the hint for a spec: its class, or for a
    /// custom `gd_n0_m3` the class whose range contains it.
    pub fn coherency(
        &self,
        n_cycles_per_m: f64,
        track_m: f64,
        class_hint: Option<Iso8608Class>,
    ) -> f64 {
        let omega = 2.0 * PI * n_cycles_per_m.abs();
        match self {
            CoherenceModel::Full => 1.0,
            CoherenceModel::Independent => 0.0,
            CoherenceModel::Isotropic => x_k1(omega * track_m.abs()),
            CoherenceModel::Ammon => {
                AmmonParameters::for_class(class_hint.unwrap_or(Iso8608Class::C))
                    .coherency(omega, track_m.abs())
            }
        }
    }
}

impl fmt::Display for CoherenceModel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.key())
    }
}

impl<'de> Deserialize<'de> for CoherenceModel {
    /// From a case-insensitive model name.
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

impl FromStr for CoherenceModel {
    type Err = RoadError;
    /// Case-insensitive `isotropic`, `ammon`, `full` or `independent`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let t = s.trim();
        CoherenceModel::ALL
            .into_iter()
            .find(|m| m.key().eq_ignore_ascii_case(t))
            .ok_or_else(|| RoadError::UnknownCoherence(s.to_string()))
    }
}

/// Parameters of the Ammon-type coherence `γ(Ω) = [1 + (Ω·B^a/Ω_p)^w]^−p`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AmmonParameters {
    /// Exponent w (dimensionless).
    pub w: f64,
    /// Corner angular frequency Ω_p, rad/m (for B in m and a = 1).
    pub omega_p_rad_per_m: f64,
    /// Exponent p (dimensionless).
    pub p: f64,
    /// Exponent a of the track width (dimensionless).
    pub a: f64,
}

impl AmmonParameters {
    /// Per-class presets (roads.md §3.3, as in Chrono's `RandomSurfaceTerrain`):
    /// A (Ω_p 8.5, p 3.5), B (5.3, 2.2), C (3.0, 1.3), D (1.6, 0.8), E (0.8, 0.5), all with w = 2
    /// and a = 1. The source has no correlated F–H presets (measured coherence vanishes with
    /// unevenness); ridesim uses the E parameters for F, G and H, the roughest measured set.
    pub fn for_class(class: Iso8608Class) -> AmmonParameters {
        let (omega_p_rad_per_m, p) = match class {
            Iso8608Class::A => (8.5, 3.5),
            Iso8608Class::B => (5.3, 2.2),
            Iso8608Class::C => (3.0, 1.3),
            Iso8608Class::D => (1.6, 0.8),
            _ => (0.8, 0.5),
        };
        AmmonParameters {
            w: 2.0,
            omega_p_rad_per_m,
            p,
            a: 1.0,
        }
    }

    /// γ at angular spatial frequency `omega_rad_per_m` for track width `track_m`.
    pub fn coherency(&self, omega_rad_per_m: f64, track_m: f64) -> f64 {
        let x = omega_rad_per_m * track_m.powf(self.a) / self.omega_p_rad_per_m;
        (1.0 + x.powf(self.w)).powf(-self.p)
    }
}

/// `x·K1(x)` for x ≥ 0 (1 at x = 0), from the polynomial approximations of Abramowitz & Stegun
/// 9.8.3, 9.8.7 and 9.8.8 (relative error below 3e-7).
pub fn x_k1(x: f64) -> f64 {
    let x = x.abs();
    if x == 0.0 {
        return 1.0;
    }
    if x == f64::INFINITY {
        return 0.0; // The limit (√x·e^−x would be ∞·0).
    }
    if x <= 2.0 {
        // I1(x) (A&S 9.8.3), valid for |x| <= 3.75.
        let t = (x / 3.75).powi(2);
        let i1 = x
            * (0.5
                + t * (0.878_905_94
                    + t * (0.514_988_69
                        + t * (0.150_849_34
                            + t * (0.026_587_33 + t * (0.003_015_32 + t * 0.000_324_11))))));
        let y = (x / 2.0).powi(2);
        x * (x / 2.0).ln() * i1
            + 1.0
            + y * (0.154_431_44
                + y * (-0.672_785_79
                    + y * (-0.181_568_97
                        + y * (-0.019_194_02 + y * (-0.001_104_04 + y * -0.000_046_86)))))
    } else {
        let y = 2.0 / x;
        let poly = 1.253_314_14
            + y * (0.234_986_19
                + y * (-0.036_556_20
                    + y * (0.015_042_68
                        + y * (-0.007_803_53 + y * (0.003_256_14 + y * -0.000_682_45)))));
        x.sqrt() * (-x).exp() * poly
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn track_widths_outside_a_vehicle_range_are_refused() {
        for b in [0.1, 1.535, 10.0] {
            assert_eq!(check_track_m(b).unwrap(), b);
        }
        for b in [0.0, 0.099, 10.01, 1e308, f64::INFINITY, f64::NAN, -1.5] {
            let e = check_track_m(b).unwrap_err().to_string();
            assert!(e.starts_with("track_m must be in [0.1, 10] m"), "{e}");
        }
        assert_eq!(
            check_track_m(1e308).unwrap_err().to_string(),
            "track_m must be in [0.1, 10] m (a vehicle's track), got 1e308 m"
        );
        // Whatever B reaches it, the isotropic coherency stays a number: its limit at ∞ is 0.
        assert_eq!(x_k1(f64::INFINITY), 0.0);
        assert_eq!(x_k1(1e6), 0.0);
        let g = CoherenceModel::Isotropic.coherency(1.0, f64::MAX, None);
        assert_eq!(g, 0.0);
    }

    #[test]
    fn bessel_reference_values() {
        // K1 reference values (A&S table 9.8): K1(0.5) = 1.656441, K1(1) = 0.601907,
        // K1(2) = 0.139866, K1(5) = 0.004045.
        for (x, k1) in [
            (0.5, 1.656_441_1),
            (1.0, 0.601_907_2),
            (2.0, 0.139_865_9),
            (5.0, 0.004_044_613),
        ] {
            let got = x_k1(x) / x;
            assert!((got / k1 - 1.0).abs() < 1e-6, "K1({x}) = {got}, want {k1}");
        }
        // Continuity at the switch point and the small-x limit.
        assert!((x_k1(2.0 - 1e-12) - x_k1(2.0 + 1e-12)).abs() < 1e-6);
        assert!((x_k1(1e-8) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn isotropic_and_ammon_tables() {
        // roads.md §3.2 table (B = 1.5 m) and §3.3 table.
        let iso = CoherenceModel::Isotropic;
        for (n, g) in [
            (0.02, 0.96),
            (0.05, 0.84),
            (0.1, 0.63),
            (0.2, 0.31),
            (0.5, 0.03),
        ] {
            assert!((iso.coherency(n, 1.5, None) - g).abs() < 0.006, "n = {n}");
        }
        let am = CoherenceModel::Ammon;
        for (c, vals) in [
            (Iso8608Class::A, [0.96, 0.85, 0.39]),
            (Iso8608Class::C, [0.89, 0.65, 0.20]),
            (Iso8608Class::E, [0.65, 0.39, 0.17]),
        ] {
            for (n, g) in [0.1, 0.2, 0.5].into_iter().zip(vals) {
                assert!(
                    (am.coherency(n, 1.5, Some(c)) - g).abs() < 0.006,
                    "{c} n = {n}"
                );
            }
        }
        assert_eq!(CoherenceModel::Full.coherency(3.0, 1.5, None), 1.0);
        assert_eq!(CoherenceModel::Independent.coherency(0.0, 1.5, None), 0.0);
        assert_eq!(
            "AMMON".parse::<CoherenceModel>().unwrap(),
            CoherenceModel::Ammon
        );
        assert!("iso".parse::<CoherenceModel>().is_err());
    }
}
