//! ISO 8608 road classes A–H and their degree of roughness Gd(n0).

use crate::error::RoadError;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// The ISO 8608 reference spatial frequency n0, cycles/m.
pub const N0_CYCLES_PER_M: f64 = 0.1;

/// Lower edge of the ISO 8608 classification band, cycles/m (λ ≈ 91 m): the lower edge of the
/// octave band centred at 1/64 cycles/m.
pub const ISO_N_MIN_CYCLES_PER_M: f64 = 0.011;

/// Upper edge of the ISO 8608 classification band, cycles/m (λ ≈ 0.35 m): the upper edge of the
/// octave band centred at 2 cycles/m.
pub const ISO_N_MAX_CYCLES_PER_M: f64 = 2.83;

/// An ISO 8608 road class. Each class spans a factor of 4 in Gd(n0); its value is the class
/// **geometric mean** `Gd(n0) = 16e-6 · 4^(k−1) m³` (k = 1 for A … 8 for H), with bounds a factor
/// of 2 either side. Gd is the one-sided displacement PSD in the **spatial frequency n**
/// (cycles/m) form at n0 = 0.1 cycles/m, not the angular form Gd(Ω0) at 1 rad/m (16× smaller).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub enum Iso8608Class {
    /// Very good (Gd(n0) = 16e-6 m³).
    A,
    /// Good (64e-6 m³).
    B,
    /// Average (256e-6 m³).
    C,
    /// Poor (1024e-6 m³).
    D,
    /// Very poor (4096e-6 m³).
    E,
    /// 16384e-6 m³.
    F,
    /// 65536e-6 m³.
    G,
    /// 262144e-6 m³.
    H,
}

impl Iso8608Class {
    /// All classes, smoothest first.
    pub const ALL: [Iso8608Class; 8] = [
        Iso8608Class::A,
        Iso8608Class::B,
        Iso8608Class::C,
        Iso8608Class::D,
        Iso8608Class::E,
        Iso8608Class::F,
        Iso8608Class::G,
        Iso8608Class::H,
    ];

    /// 1-based class number k (A = 1 … H = 8).
    pub const fn number(self) -> u32 {
        self as u32 + 1
    }

    /// Class geometric mean Gd(n0) = 16e-6 · 4^(k−1), m³ (n form, n0 = 0.1 cycles/m).
    pub fn gd_n0_m3(self) -> f64 {
        16e-6 * 4f64.powi(self as i32)
    }

    /// Lower class bound of Gd(n0), m³ (half the mean; `None` for A, which has no lower bound).
    pub fn lower_bound_gd_n0_m3(self) -> Option<f64> {
        (self != Iso8608Class::A).then(|| self.gd_n0_m3() / 2.0)
    }

    /// Upper class bound of Gd(n0), m³ (twice the mean; `None` for H).
    pub fn upper_bound_gd_n0_m3(self) -> Option<f64> {
        (self != Iso8608Class::H).then(|| self.gd_n0_m3() * 2.0)
    }

    /// The class whose range contains `gd_n0_m3` (A below 32e-6, H above 131072e-6). Bounds lie
    /// a factor of 2 from the means, so this is the nearest class mean in log scale.
    pub fn containing(gd_n0_m3: f64) -> Iso8608Class {
        let k = ((gd_n0_m3 / 16e-6).log(4.0)).round();
        let k = if k.is_finite() {
            k.clamp(0.0, 7.0)
        } else {
            0.0
        };
        Iso8608Class::ALL[k as usize]
    }

    /// Upper-case letter.
    pub const fn letter(self) -> &'static str {
        match self {
            Iso8608Class::A => "A",
            Iso8608Class::B => "B",
            Iso8608Class::C => "C",
            Iso8608Class::D => "D",
            Iso8608Class::E => "E",
            Iso8608Class::F => "F",
            Iso8608Class::G => "G",
            Iso8608Class::H => "H",
        }
    }
}

impl fmt::Display for Iso8608Class {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.letter())
    }
}

impl<'de> Deserialize<'de> for Iso8608Class {
    /// From a case-insensitive string `A`…`H`.
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

impl FromStr for Iso8608Class {
    type Err = RoadError;
    /// Case-insensitive `A`…`H` (surrounding blanks ignored).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let t = s.trim();
        Iso8608Class::ALL
            .into_iter()
            .find(|c| c.letter().eq_ignore_ascii_case(t))
            .ok_or_else(|| RoadError::UnknownClass(s.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn means_and_bounds() {
        assert_eq!(Iso8608Class::A.gd_n0_m3(), 16e-6);
        assert!((Iso8608Class::C.gd_n0_m3() - 256e-6).abs() < 1e-18);
        assert!((Iso8608Class::H.gd_n0_m3() - 262144e-6).abs() < 1e-15);
        assert_eq!(Iso8608Class::A.lower_bound_gd_n0_m3(), None);
        assert!((Iso8608Class::B.upper_bound_gd_n0_m3().unwrap() - 128e-6).abs() < 1e-18);
        for c in Iso8608Class::ALL {
            assert_eq!(Iso8608Class::containing(c.gd_n0_m3()), c);
            assert_eq!(Iso8608Class::containing(c.gd_n0_m3() * 1.9), c);
            assert_eq!(Iso8608Class::containing(c.gd_n0_m3() / 1.9), c);
            assert_eq!(
                c.letter().to_lowercase().parse::<Iso8608Class>().unwrap(),
                c
            );
        }
        assert!("Z".parse::<Iso8608Class>().is_err());
        assert_eq!(Iso8608Class::containing(1e-9), Iso8608Class::A);
        assert_eq!(Iso8608Class::containing(10.0), Iso8608Class::H);
    }
}
