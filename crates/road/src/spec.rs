//! The road specification: what to generate (roughness or a smooth road, band, spacing, length,
//! seed, coherence, amplitude mode, enveloping, discrete road events). Plain data with serde;
//! every field carries its unit in its name.

use crate::class::{ISO_N_MAX_CYCLES_PER_M, ISO_N_MIN_CYCLES_PER_M, Iso8608Class, N0_CYCLES_PER_M};
use crate::coherence::CoherenceModel;
use crate::error::{RoadError, RoadResult, num, positive};
use crate::events::{RoadEvent, validate_events};
use crate::profile::{MAX_DX_M, MIN_DX_M};
use serde::{Deserialize, Deserializer, Serialize};
use std::fmt;
use std::str::FromStr;

/// Largest number of profile samples a spec may ask for (length_m / dx_m): 2500 km at 5 cm, about
/// 3 GB while generating. Turns a typo such as `dx_m: 5e-9` into an error instead of an
/// out-of-memory abort.
pub const MAX_SAMPLES: f64 = 5e7;

/// Largest degree of roughness Gd(n0) a spec may give, m³: about 4× class H's geometric mean
/// (0.262 m³), far beyond any road. Keeps `1e308` from overflowing into NaN heights.
pub const MAX_GD_N0_M3: f64 = 1.0;

/// Longest tire enveloping (contact) length a spec may give, m (a passenger-car footprint is
/// 0.1–0.25 m).
pub const MAX_ENVELOPING_LENGTH_M: f64 = 10.0;

/// How the Fourier amplitudes are drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum AmplitudeMode {
    /// Complex Gaussian coefficients (Rayleigh magnitudes, uniform phases): the profile is
    /// exactly Gaussian; each realisation's variance and periodogram scatter (χ²₂ per line)
    /// around the target. The default, right for statistics and fatigue work.
    #[default]
    Rayleigh,
    /// Fixed magnitudes `√(2·Gd(n_k)·Δn)` with uniform phases: every realisation has exactly the
    /// target variance and line spectrum; the marginal is only asymptotically Gaussian. The right
    /// track keeps the same magnitudes and gets a random phase offset δ with E[cos δ] = γ.
    Deterministic,
}

impl AmplitudeMode {
    /// The name used in JSON and on the command line.
    pub const fn key(self) -> &'static str {
        match self {
            AmplitudeMode::Rayleigh => "rayleigh",
            AmplitudeMode::Deterministic => "deterministic",
        }
    }
}

impl fmt::Display for AmplitudeMode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.key())
    }
}

impl<'de> Deserialize<'de> for AmplitudeMode {
    /// From a case-insensitive mode name.
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

impl FromStr for AmplitudeMode {
    type Err = RoadError;
    /// Case-insensitive `rayleigh` or `deterministic`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        [AmplitudeMode::Rayleigh, AmplitudeMode::Deterministic]
            .into_iter()
            .find(|m| m.key().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| RoadError::UnknownAmplitudes(s.to_string()))
    }
}

fn default_waviness() -> f64 {
    2.0
}
fn default_n_min() -> f64 {
    ISO_N_MIN_CYCLES_PER_M
}
fn default_n_max() -> f64 {
    ISO_N_MAX_CYCLES_PER_M
}
fn default_dx() -> f64 {
    0.05
}
fn default_length() -> f64 {
    2000.0
}
fn default_seed() -> u64 {
    1
}

/// Accepts only a JSON integer 0..=2^64−1 for `seed`, naming the field otherwise.
fn deserialize_seed<'de, D: Deserializer<'de>>(d: D) -> Result<u64, D::Error> {
    struct V;
    impl serde::de::Visitor<'_> for V {
        type Value = u64;
        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            f.write_str("seed as an integer 0..=18446744073709551615")
        }
        fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<u64, E> {
            Ok(v)
        }
        fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<u64, E> {
            u64::try_from(v).map_err(|_| {
                E::custom(format!(
                    "seed must be an integer 0..=18446744073709551615, got {v}"
                ))
            })
        }
        fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<u64, E> {
            Err(E::custom(format!(
                "seed must be an integer 0..=18446744073709551615, got {v}"
            )))
        }
        fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<u64, E> {
            Err(E::custom(format!(
                "seed must be an integer 0..=18446744073709551615, got \"{v}\""
            )))
        }
    }
    d.deserialize_any(V)
}

/// A road to generate: ISO 8608 roughness, band, grid, length, seed and two-track coherence,
/// plus discrete road events.
///
/// Give either `class` (uses the class geometric mean Gd(n0)) or `gd_n0_m3`, never both; or
/// `"class": "smooth"` in JSON ([`RoadSpec::smooth`]) for a road without roughness (then the
/// profile is zero but for its `events`). The target is the one-sided displacement PSD
/// `Gd(n) = Gd(n0)·(n/n0)^−w`, n0 = 0.1 cycles/m, between `n_min_cycles_per_m` and
/// `n_max_cycles_per_m` and zero outside (docs/roads.md). Events are added to the sampled
/// random profile, which they leave otherwise unchanged (the same seed gives the same random
/// part with or without them).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(from = "RoadSpecJson", into = "RoadSpecJson")]
pub struct RoadSpec {
    /// ISO 8608 class A–H; sets Gd(n0) to the class geometric mean 16e-6·4^(k−1) m³.
    /// Default none (then `gd_n0_m3` is required).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub class: Option<Iso8608Class>,
    /// Explicit degree of roughness Gd(n0), m³, in the spatial-frequency form at
    /// n0 = 0.1 cycles/m (not Gd(Ω0) at 1 rad/m, which is 16× smaller). Default none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gd_n0_m3: Option<f64>,
    /// Waviness w, the (dimensionless) exponent of the PSD slope; ISO classification uses 2.
    /// Default 2.
    #[serde(default = "default_waviness")]
    pub waviness: f64,
    /// Lower edge of the generated band n_min, cycles/m. Default 0.011 (ISO band, λ ≈ 91 m).
    #[serde(default = "default_n_min")]
    pub n_min_cycles_per_m: f64,
    /// Upper edge of the generated band n_max, cycles/m; at most the Nyquist 1/(2·dx_m).
    /// Default 2.83 (ISO band, λ ≈ 0.35 m).
    #[serde(default = "default_n_max")]
    pub n_max_cycles_per_m: f64,
    /// Sample spacing Δx of the profile, m. Default 0.05.
    #[serde(default = "default_dx")]
    pub dx_m: f64,
    /// Profile length, m (samples at 0, Δx, … up to at least this). Default 2000.
    #[serde(default = "default_length")]
    pub length_m: f64,
    /// Seed of the Xoshiro256++ generator (integer 0..=2^64−1). Same spec and seed give the same
    /// profile. Default 1.
    #[serde(default = "default_seed", deserialize_with = "deserialize_seed")]
    pub seed: u64,
    /// Left/right coherence model. Default `isotropic`.
    #[serde(default)]
    pub coherence: CoherenceModel,
    /// Amplitude mode (`rayleigh` or `deterministic`). Default `rayleigh`.
    #[serde(default)]
    pub amplitudes: AmplitudeMode,
    /// Tire enveloping: moving average of the profile over this contact length, m; its
    /// transfer `sinc(n·b)` ([`crate::enveloping_transfer`]) is applied to every line. Default
    /// none (point contact).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub enveloping_length_m: Option<f64>,
    /// A smooth road: no random roughness at all, only the events (`"class": "smooth"` in
    /// JSON). Excludes `class` and `gd_n0_m3`. Default false.
    pub smooth: bool,
    /// Discrete road events (bumps, humps, potholes, steps, cleats) added to the sampled
    /// profile, in order (overlaps add up). Default none. The spectral enveloping
    /// (`enveloping_length_m`) filters the random part only; a tire footprint filters all.
    pub events: Vec<RoadEvent>,
}

/// The `class` field as written in JSON: an ISO 8608 class or `smooth`.
#[derive(Clone, Copy, Debug, PartialEq)]
enum ClassField {
    Iso(Iso8608Class),
    Smooth,
}

impl Serialize for ClassField {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            ClassField::Iso(c) => c.serialize(s),
            ClassField::Smooth => s.serialize_str("smooth"),
        }
    }
}

impl<'de> Deserialize<'de> for ClassField {
    /// From `smooth` or a class letter, case-insensitive.
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        if s.trim().eq_ignore_ascii_case("smooth") {
            return Ok(ClassField::Smooth);
        }
        s.parse().map(ClassField::Iso).map_err(|e: RoadError| {
            serde::de::Error::custom(format!("{e}, or smooth for a road without roughness"))
        })
    }
}

/// The JSON form of [`RoadSpec`] (its `class` may be `smooth`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RoadSpecJson {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    class: Option<ClassField>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    gd_n0_m3: Option<f64>,
    #[serde(default = "default_waviness")]
    waviness: f64,
    #[serde(default = "default_n_min")]
    n_min_cycles_per_m: f64,
    #[serde(default = "default_n_max")]
    n_max_cycles_per_m: f64,
    #[serde(default = "default_dx")]
    dx_m: f64,
    #[serde(default = "default_length")]
    length_m: f64,
    #[serde(default = "default_seed", deserialize_with = "deserialize_seed")]
    seed: u64,
    #[serde(default)]
    coherence: CoherenceModel,
    #[serde(default)]
    amplitudes: AmplitudeMode,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    enveloping_length_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    events: Vec<RoadEvent>,
}

impl From<RoadSpecJson> for RoadSpec {
    fn from(j: RoadSpecJson) -> Self {
        // `"class": "smooth"` together with a class is impossible in JSON (one key); with
        // gd_n0_m3 it is kept as both, for validate() to refuse.
        let (class, smooth) = match j.class {
            Some(ClassField::Iso(c)) => (Some(c), false),
            Some(ClassField::Smooth) => (None, true),
            None => (None, false),
        };
        RoadSpec {
            class,
            gd_n0_m3: j.gd_n0_m3,
            waviness: j.waviness,
            n_min_cycles_per_m: j.n_min_cycles_per_m,
            n_max_cycles_per_m: j.n_max_cycles_per_m,
            dx_m: j.dx_m,
            length_m: j.length_m,
            seed: j.seed,
            coherence: j.coherence,
            amplitudes: j.amplitudes,
            enveloping_length_m: j.enveloping_length_m,
            smooth,
            events: j.events,
        }
    }
}

impl From<RoadSpec> for RoadSpecJson {
    fn from(s: RoadSpec) -> Self {
        let class = match (s.smooth, s.class) {
            (true, _) => Some(ClassField::Smooth),
            (false, c) => c.map(ClassField::Iso),
        };
        RoadSpecJson {
            class,
            gd_n0_m3: s.gd_n0_m3,
            waviness: s.waviness,
            n_min_cycles_per_m: s.n_min_cycles_per_m,
            n_max_cycles_per_m: s.n_max_cycles_per_m,
            dx_m: s.dx_m,
            length_m: s.length_m,
            seed: s.seed,
            coherence: s.coherence,
            amplitudes: s.amplitudes,
            enveloping_length_m: s.enveloping_length_m,
            events: s.events,
        }
    }
}

impl RoadSpec {
    /// The preset for an ISO class: class mean, w = 2, ISO band 0.011–2.83 cycles/m, Δx 0.05 m,
    /// 2000 m, seed 1, isotropic coherence, Rayleigh amplitudes, no enveloping.
    pub fn class_preset(class: Iso8608Class) -> Self {
        RoadSpec {
            class: Some(class),
            gd_n0_m3: None,
            waviness: default_waviness(),
            n_min_cycles_per_m: default_n_min(),
            n_max_cycles_per_m: default_n_max(),
            dx_m: default_dx(),
            length_m: default_length(),
            seed: default_seed(),
            coherence: CoherenceModel::default(),
            amplitudes: AmplitudeMode::default(),
            enveloping_length_m: None,
            smooth: false,
            events: Vec::new(),
        }
    }

    /// A smooth road (no roughness) of `length_m` sampled every `dx_m`, with `events`.
    pub fn smooth_road(length_m: f64, dx_m: f64, events: Vec<RoadEvent>) -> Self {
        RoadSpec {
            class: None,
            smooth: true,
            length_m,
            dx_m,
            events,
            ..RoadSpec::class_preset(Iso8608Class::C)
        }
    }

    /// Whether the road has discrete events (then the spectral expectation of a drive covers
    /// its random part only).
    pub fn has_events(&self) -> bool {
        !self.events.is_empty()
    }

    /// Parses and validates a road JSON document; `what` names it in errors (e.g. the file).
    ///
    /// # Errors
    /// [`RoadError::Parse`] for malformed JSON, unknown fields, a non-integer seed or an unknown
    /// class; any error of [`RoadSpec::validate`], inside [`RoadError::Invalid`] naming `what`.
    pub fn from_json(text: &str, what: &str) -> RoadResult<Self> {
        let spec: RoadSpec = serde_json::from_str(text).map_err(|e| RoadError::Parse {
            what: what.to_string(),
            message: e.to_string(),
        })?;
        spec.validate().map_err(|e| RoadError::Invalid {
            what: what.to_string(),
            error: Box::new(e),
        })?;
        Ok(spec)
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`RoadError::InvalidParameter`] naming the field, value and unit for: a non-positive or
    /// non-finite Gd(n0) or one above [`MAX_GD_N0_M3`]; waviness outside (0, 5]; a
    /// non-positive or non-finite spacing, length or band edge; a spacing outside
    /// [[`crate::MIN_DX_M`], [`crate::MAX_DX_M`]]; n_min ≥ n_max; n_max above the Nyquist
    /// frequency 1/(2·dx_m); more than [`MAX_SAMPLES`] samples (also in the Fourier record
    /// that n_min sets); an enveloping length not in (0, [`MAX_ENVELOPING_LENGTH_M`]]; an
    /// invalid event ([`RoadEvent::validate`], more than [`crate::MAX_EVENTS`]).
    /// [`RoadError::Inconsistent`] if both or neither of `class` and `gd_n0_m3` are given, or
    /// a smooth road gives either.
    pub fn validate(&self) -> RoadResult<()> {
        if self.smooth {
            if self.class.is_some() || self.gd_n0_m3.is_some() {
                return Err(RoadError::Inconsistent(
                    "road spec is smooth (\"class\": \"smooth\") and gives a roughness (class or gd_n0_m3): give one".into(),
                ));
            }
        } else {
            self.validate_roughness()?;
        }
        self.validate_grid()?;
        validate_events(&self.events, self.length_m, self.dx_m)
    }

    fn validate_roughness(&self) -> RoadResult<()> {
        match (self.class, self.gd_n0_m3) {
            (Some(_), Some(_)) => {
                return Err(RoadError::Inconsistent(
                    "road spec gives both class and gd_n0_m3: give one".into(),
                ));
            }
            (None, None) => {
                return Err(RoadError::Inconsistent(
                    "road spec needs class (A–H, or smooth for none) or gd_n0_m3 (m³ at n0 = 0.1 cycles/m)".into(),
                ));
            }
            (None, Some(g)) => {
                positive("gd_n0_m3", g, "m^3")?;
                if g > MAX_GD_N0_M3 {
                    return Err(RoadError::InvalidParameter {
                        field: "gd_n0_m3".into(),
                        value: g,
                        unit: "m^3",
                        requirement: format!("<= {MAX_GD_N0_M3} m^3 (class H is 0.262 m^3)"),
                    });
                }
            }
            (Some(_), None) => {}
        }
        Ok(())
    }

    fn validate_grid(&self) -> RoadResult<()> {
        if !(self.waviness.is_finite() && self.waviness > 0.0 && self.waviness <= 5.0) {
            return Err(RoadError::InvalidParameter {
                field: "waviness".into(),
                value: self.waviness,
                unit: "(dimensionless)",
                requirement: "in (0, 5]".into(),
            });
        }
        positive("dx_m", self.dx_m, "m")?;
        if !(MIN_DX_M..=MAX_DX_M).contains(&self.dx_m) {
            return Err(RoadError::InvalidParameter {
                field: "dx_m".into(),
                value: self.dx_m,
                unit: "m",
                requirement: format!("in [{MIN_DX_M:e}, {MAX_DX_M}] m"),
            });
        }
        positive("length_m", self.length_m, "m")?;
        positive("n_min_cycles_per_m", self.n_min_cycles_per_m, "cycles/m")?;
        positive("n_max_cycles_per_m", self.n_max_cycles_per_m, "cycles/m")?;
        if self.n_min_cycles_per_m >= self.n_max_cycles_per_m {
            return Err(RoadError::InvalidParameter {
                field: "n_min_cycles_per_m".into(),
                value: self.n_min_cycles_per_m,
                unit: "cycles/m",
                requirement: format!(
                    "< n_max_cycles_per_m = {} cycles/m",
                    num(self.n_max_cycles_per_m)
                ),
            });
        }
        let nyquist = 0.5 / self.dx_m;
        if self.n_max_cycles_per_m > nyquist {
            return Err(RoadError::InvalidParameter {
                field: "n_max_cycles_per_m".into(),
                value: self.n_max_cycles_per_m,
                unit: "cycles/m",
                requirement: format!(
                    "<= the Nyquist frequency 1/(2·dx_m) = {} cycles/m for dx_m = {} m",
                    num(nyquist),
                    num(self.dx_m)
                ),
            });
        }
        if self.length_m / self.dx_m > MAX_SAMPLES {
            return Err(RoadError::InvalidParameter {
                field: "length_m".into(),
                value: self.length_m,
                unit: "m",
                requirement: format!(
                    "<= {MAX_SAMPLES} samples × dx_m = {} m",
                    num(MAX_SAMPLES * self.dx_m)
                ),
            });
        }
        // The Fourier record holds >= 32 cycles of n_min (generate.rs): bound it like the length.
        let n_min_floor = 32.0 / (MAX_SAMPLES * self.dx_m);
        if self.n_min_cycles_per_m < n_min_floor {
            return Err(RoadError::InvalidParameter {
                field: "n_min_cycles_per_m".into(),
                value: self.n_min_cycles_per_m,
                unit: "cycles/m",
                requirement: format!(
                    ">= 32/({MAX_SAMPLES} samples × dx_m) = {} cycles/m (the record must hold 32 of its cycles)",
                    num(n_min_floor)
                ),
            });
        }
        if let Some(b) = self.enveloping_length_m {
            positive("enveloping_length_m", b, "m")?;
            if b > MAX_ENVELOPING_LENGTH_M {
                return Err(RoadError::InvalidParameter {
                    field: "enveloping_length_m".into(),
                    value: b,
                    unit: "m",
                    requirement: format!("<= {MAX_ENVELOPING_LENGTH_M} m"),
                });
            }
        }
        Ok(())
    }

    /// The degree of roughness Gd(n0) in use, m³: the class mean or `gd_n0_m3`, 0 for a smooth
    /// road (NaN if none of them).
    pub fn effective_gd_n0_m3(&self) -> f64 {
        if self.smooth {
            return 0.0;
        }
        match (self.class, self.gd_n0_m3) {
            (Some(c), _) => c.gd_n0_m3(),
            (None, Some(g)) => g,
            (None, None) => f64::NAN,
        }
    }

    /// The class used for class-dependent choices (Ammon coherence parameters): `class`, or the
    /// class whose range contains `gd_n0_m3`.
    pub fn class_hint(&self) -> Option<Iso8608Class> {
        self.class
            .or_else(|| self.gd_n0_m3.map(Iso8608Class::containing))
    }

    /// The one-sided target displacement PSD `Gd(n) = Gd(n0)·(n/n0)^−w`, m³ (m²/(cycles/m)),
    /// inside [n_min, n_max], 0 outside. Without enveloping (see [`crate::enveloping_transfer`]).
    pub fn displacement_psd_m3(&self, n_cycles_per_m: f64) -> f64 {
        if n_cycles_per_m < self.n_min_cycles_per_m || n_cycles_per_m > self.n_max_cycles_per_m {
            return 0.0;
        }
        self.effective_gd_n0_m3() * (n_cycles_per_m / N0_CYCLES_PER_M).powf(-self.waviness)
    }

    /// The coherency γ(n) this spec realises for tracks `track_m` apart (its coherence model
    /// with [`RoadSpec::class_hint`]).
    pub fn coherency(&self, n_cycles_per_m: f64, track_m: f64) -> f64 {
        self.coherence
            .coherency(n_cycles_per_m, track_m, self.class_hint())
    }

    /// The target variance ∫ Gd(n) dn over the band, m² (before enveloping).
    pub fn band_variance_m2(&self) -> f64 {
        let (g, w, n0) = (self.effective_gd_n0_m3(), self.waviness, N0_CYCLES_PER_M);
        let (a, b) = (self.n_min_cycles_per_m, self.n_max_cycles_per_m);
        if (w - 1.0).abs() < 1e-12 {
            g * n0 * (b / a).ln()
        } else {
            g * n0.powf(w) * (a.powf(1.0 - w) - b.powf(1.0 - w)) / (w - 1.0)
        }
    }

    /// Number of profile samples: positions 0, Δx, … covering `length_m`.
    pub fn samples(&self) -> usize {
        (self.length_m / self.dx_m - 1e-9).ceil().max(1.0) as usize + 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_validate_and_round_trip() {
        for c in Iso8608Class::ALL {
            let s = RoadSpec::class_preset(c);
            s.validate().unwrap();
            let text = serde_json::to_string_pretty(&s).unwrap();
            assert_eq!(RoadSpec::from_json(&text, "t").unwrap(), s);
        }
        let s = RoadSpec::from_json(r#"{"class": "c", "seed": 7}"#, "t").unwrap();
        assert_eq!(s.class, Some(Iso8608Class::C));
        assert_eq!(s.seed, 7);
        let s = RoadSpec::from_json(r#"{"gd_n0_m3": 3e-4, "seed": 18446744073709551615}"#, "t")
            .unwrap();
        assert_eq!(s.class_hint(), Some(Iso8608Class::C));
        assert_eq!(s.seed, u64::MAX);
    }

    #[test]
    fn bad_specs_name_the_field() {
        let cases = [
            (r#"{"class": "Z"}"#, "unknown ISO 8608 road class `Z`"),
            (
                r#"{"class": "C", "coherence": "iso"}"#,
                "unknown coherence model `iso`",
            ),
            (r#"{"class": "C", "seed": 1.5}"#, "seed must be an integer"),
            (r#"{"class": "C", "seed": -3}"#, "seed must be an integer"),
            (r#"{"class": "C", "dx_m": 0}"#, "dx_m must be > 0 m"),
            (
                r#"{"class": "C", "length_m": -5}"#,
                "length_m must be > 0 m",
            ),
            (
                r#"{"class": "C", "n_min_cycles_per_m": 3}"#,
                "n_min_cycles_per_m must be < n_max",
            ),
            (r#"{"class": "C", "dx_m": 0.5}"#, "Nyquist"),
            (r#"{"class": "C", "gd_n0_m3": 1e-4}"#, "both"),
            (r#"{"seed": 1}"#, "needs class"),
            (
                r#"{"class": "C", "lenght_m": 5}"#,
                "unknown field `lenght_m`",
            ),
            (r#"{"class": "C", "waviness": 0}"#, "waviness"),
            (
                r#"{"class": "C", "n_min_cycles_per_m": 1e-9}"#,
                "n_min_cycles_per_m must be >= ",
            ),
            (
                r#"{"gd_n0_m3": 1e308}"#,
                "gd_n0_m3 must be <= 1 m^3 (class H is 0.262 m^3), got 1e308 m^3",
            ),
            (
                r#"{"gd_n0_m3": 5e-324}"#,
                "", // accepted by validate (tiny but positive): see below
            ),
            (
                r#"{"class": "C", "waviness": 1e308}"#,
                "waviness must be in (0, 5], got 1e308 (dimensionless)",
            ),
            (
                r#"{"class": "C", "dx_m": 1e-300}"#,
                "dx_m must be in [1e-6, 100] m, got 1e-300 m",
            ),
            (
                r#"{"class": "C", "dx_m": 1e300}"#,
                "dx_m must be in [1e-6, 100] m, got 1e300 m",
            ),
            (
                r#"{"class": "C", "length_m": 1e308}"#,
                "length_m must be <= 50000000 samples × dx_m = 2500000 m, got 1e308 m",
            ),
            (
                r#"{"class": "C", "n_max_cycles_per_m": 1e308}"#,
                "n_max_cycles_per_m must be <= the Nyquist frequency 1/(2·dx_m) = 10 cycles/m for dx_m = 0.05 m, got 1e308 cycles/m",
            ),
            (
                r#"{"class": "C", "n_min_cycles_per_m": 5e-324}"#,
                "n_min_cycles_per_m must be >= 32/(50000000 samples × dx_m) = 0.0000128 cycles/m",
            ),
            (
                r#"{"class": "C", "enveloping_length_m": 1e308}"#,
                "enveloping_length_m must be <= 10 m, got 1e308 m",
            ),
            (
                r#"{"class": "C", "dx_m": 1e999}"#,
                "road.json: number out of range",
            ),
        ];
        for (json, needle) in cases {
            if needle.is_empty() {
                assert!(RoadSpec::from_json(json, "road.json").is_ok(), "{json}");
                continue;
            }
            let e = RoadSpec::from_json(json, "road.json")
                .unwrap_err()
                .to_string();
            assert!(
                e.contains(needle) && e.starts_with("road.json: "),
                "{json}: {e}"
            );
            assert!(!e.contains('\n') && e.len() < 250, "{e}");
        }
    }

    #[test]
    fn band_variance_matches_table() {
        // roads.md §1.2: σ_A = 3.8 mm over 0.011–2.83 and 1.77 mm over 0.05–2.83.
        let mut s = RoadSpec::class_preset(Iso8608Class::A);
        assert!((s.band_variance_m2().sqrt() - 3.8e-3).abs() < 0.05e-3);
        s.n_min_cycles_per_m = 0.05;
        assert!((s.band_variance_m2().sqrt() - 1.77e-3).abs() < 0.01e-3);
        s.waviness = 1.0;
        assert!(s.band_variance_m2() > 0.0);
    }
}
