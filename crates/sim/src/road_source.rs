//! Road sources: what a drive or a study drives over. Either an ISO 8608 generator spec (a JSON
//! file like those in `roads/`, a class preset, or built in code), generated on demand with its
//! seed, or a profile that already exists: a CSV (`s_m,left_m,right_m`, as `ridesim road
//! generate` writes it, or a measured profile) or an ASAM OpenCRG road, text or binary.
//!
//! A profile has no generator spec, so the spectral (frequency-domain) expectation of a drive
//! over it uses the ISO 8608 PSD fitted to the profile ([`ProfileRoad::fitted`]).

use crate::error::{SimError, SimResult, positive};
use ridesim_road::{
    AmplitudeMode, AnalysisOptions, CoherenceModel, ISO_N_MAX_CYCLES_PER_M, ISO_N_MIN_CYCLES_PER_M,
    Iso8608Class, RoadSpec, TwoTrackProfile, analyze,
};
use std::path::Path;
use std::sync::Arc;

/// Changes to a generator spec, each optional (the CLI's road flags). Values are checked under
/// their own names before the spec's cross-field validation.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RoadOverrides {
    /// Degree of roughness Gd(n0), m³ (replaces the class).
    pub gd_n0_m3: Option<f64>,
    /// Waviness w.
    pub waviness: Option<f64>,
    /// Road length, m.
    pub length_m: Option<f64>,
    /// Sample spacing, m.
    pub dx_m: Option<f64>,
    /// Seed of the realisation.
    pub seed: Option<u64>,
    /// Left/right coherence model.
    pub coherence: Option<CoherenceModel>,
    /// Amplitude mode.
    pub amplitudes: Option<AmplitudeMode>,
    /// Lower band edge, cycles/m.
    pub n_min_cycles_per_m: Option<f64>,
    /// Upper band edge, cycles/m.
    pub n_max_cycles_per_m: Option<f64>,
    /// Tire enveloping length, m.
    pub enveloping_length_m: Option<f64>,
}

impl RoadOverrides {
    /// Whether no field is set.
    pub fn is_empty(&self) -> bool {
        *self == RoadOverrides::default()
    }

    /// Checks the single values (each > 0 and finite) under their own names.
    ///
    /// # Errors
    /// [`SimError::Invalid`] naming the first bad field, its value and unit.
    pub fn check(&self) -> SimResult<()> {
        for (name, value, unit) in [
            ("gd_n0_m3", self.gd_n0_m3, "m³"),
            ("waviness", self.waviness, ""),
            ("length_m", self.length_m, "m"),
            ("dx_m", self.dx_m, "m"),
            ("n_min_cycles_per_m", self.n_min_cycles_per_m, "cycles/m"),
            ("n_max_cycles_per_m", self.n_max_cycles_per_m, "cycles/m"),
            ("enveloping_length_m", self.enveloping_length_m, "m"),
        ] {
            if let Some(v) = value {
                positive(name, v, unit)?;
            }
        }
        Ok(())
    }

    /// `spec` with every given field replaced, validated.
    ///
    /// # Errors
    /// Any invalid value (one line naming the field, value and unit).
    pub fn apply(&self, mut spec: RoadSpec) -> SimResult<RoadSpec> {
        self.check()?;
        if let Some(g) = self.gd_n0_m3 {
            // A roughness replaces the class, or makes a smooth road rough (its events stay).
            spec.class = None;
            spec.smooth = false;
            spec.gd_n0_m3 = Some(g);
        }
        if let Some(w) = self.waviness {
            spec.waviness = w;
        }
        if let Some(l) = self.length_m {
            spec.length_m = l;
        }
        if let Some(dx) = self.dx_m {
            spec.dx_m = dx;
        }
        if let Some(seed) = self.seed {
            spec.seed = seed;
        }
        if let Some(c) = self.coherence {
            spec.coherence = c;
        }
        if let Some(a) = self.amplitudes {
            spec.amplitudes = a;
        }
        if let Some(n) = self.n_min_cycles_per_m {
            spec.n_min_cycles_per_m = n;
        }
        if let Some(n) = self.n_max_cycles_per_m {
            spec.n_max_cycles_per_m = n;
        }
        if let Some(b) = self.enveloping_length_m {
            spec.enveloping_length_m = Some(b);
        }
        spec.validate()?;
        Ok(spec)
    }
}

/// A road profile that exists already (read from a file or given in memory), with the ISO 8608
/// PSD fitted to it.
#[derive(Clone, Debug)]
pub struct ProfileRoad {
    /// Where it came from (the file path, or a name given in code).
    pub origin: String,
    /// The two tracks.
    pub profile: Arc<TwoTrackProfile>,
    /// The fitted generator spec used for the spectral expectation: Gd(n0) and waviness from the
    /// free ISO 8608 fit of [`ridesim_road::analyze`] (geometric mean of Gd(n0), mean w over the
    /// two tracks), the ISO band 0.011–2.83 cycles/m clipped to what the profile resolves
    /// (1/length to the Nyquist frequency), isotropic coherence. `None` if the profile is too
    /// short or too flat for a fit.
    pub fitted: Option<RoadSpec>,
}

impl ProfileRoad {
    /// Wraps a profile, fitting its PSD.
    pub fn new(profile: TwoTrackProfile, origin: impl Into<String>) -> ProfileRoad {
        let fitted = fit_spec(&profile);
        ProfileRoad {
            origin: origin.into(),
            profile: Arc::new(profile),
            fitted,
        }
    }

    /// The road's description as JSON (for summaries and recordings).
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "file": self.origin,
            "samples": self.profile.len(),
            "dx_m": self.profile.dx_m,
            "length_m": self.profile.length_m(),
            "fitted_for_spectral": self.fitted,
        })
    }
}

fn fit_spec(profile: &TwoTrackProfile) -> Option<RoadSpec> {
    let a = analyze(profile, &AnalysisOptions::default()).ok()?;
    let gd = (a.left.free_gd_n0_m3 * a.right.free_gd_n0_m3).sqrt();
    let w = 0.5 * (a.left.free_waviness + a.right.free_waviness);
    let length = profile.length_m();
    let mut spec = RoadSpec::class_preset(Iso8608Class::C);
    spec.class = None;
    spec.gd_n0_m3 = Some(gd);
    spec.waviness = w;
    spec.dx_m = profile.dx_m;
    spec.length_m = length;
    spec.n_min_cycles_per_m = ISO_N_MIN_CYCLES_PER_M.max(1.0 / length);
    spec.n_max_cycles_per_m = ISO_N_MAX_CYCLES_PER_M.min(0.5 / profile.dx_m);
    spec.seed = 0;
    (gd.is_finite() && gd > 0.0 && w > 0.0 && w <= 5.0).then_some(spec)
}

/// What a drive drives over.
#[derive(Clone, Debug)]
pub enum RoadSource {
    /// An ISO 8608 generator spec. With `fixed_length` (a road file) the spec's length is the
    /// road's and a drive must fit on it; without, the drive sets the length (a class preset),
    /// and the realisation depends on the drive length and seed only, never on speed or tires.
    Generator {
        /// The spec.
        spec: RoadSpec,
        /// Whether `spec.length_m` is the road's length (else the drive chooses it).
        fixed_length: bool,
    },
    /// A profile that exists (CSV, OpenCRG or in memory).
    Profile(Arc<ProfileRoad>),
}

impl RoadSource {
    /// The preset of an ISO 8608 class (the drive sets its length).
    pub fn class(class: Iso8608Class) -> RoadSource {
        RoadSource::Generator {
            spec: RoadSpec::class_preset(class),
            fixed_length: false,
        }
    }

    /// A generator spec whose length the drive sets.
    pub fn generator(spec: RoadSpec) -> RoadSource {
        RoadSource::Generator {
            spec,
            fixed_length: false,
        }
    }

    /// An existing profile.
    pub fn profile(profile: TwoTrackProfile, origin: impl Into<String>) -> RoadSource {
        RoadSource::Profile(Arc::new(ProfileRoad::new(profile, origin)))
    }

    /// Reads a road file, chosen by its extension: `.json` a generator spec (its length is the
    /// road's), `.csv` a profile with columns `s_m,left_m,right_m`, `.crg` an OpenCRG road
    /// (text or binary; with two long sections those are the wheel paths, otherwise the paths
    /// at ±`crg_track_m`/2).
    ///
    /// # Errors
    /// Unreadable file, unknown extension, invalid content (one line naming the file).
    pub fn from_file(path: &Path, crg_track_m: Option<f64>) -> SimResult<RoadSource> {
        let what = format!("road file {}", path.display());
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("json") => {
                let text = crate::case::read_text(path)?;
                Ok(RoadSource::Generator {
                    spec: RoadSpec::from_json(&text, &what)?,
                    fixed_length: true,
                })
            }
            Some("csv") => {
                let text = crate::case::read_text(path)?;
                let p = TwoTrackProfile::from_csv(&text, &what)?;
                Ok(RoadSource::profile(p, path.display().to_string()))
            }
            Some("crg") => {
                let bytes = std::fs::read(path)
                    .map_err(|e| SimError::io(format!("cannot read {}", path.display()), e))?;
                let p = TwoTrackProfile::from_opencrg(&bytes, &what, crg_track_m)?;
                Ok(RoadSource::profile(p, path.display().to_string()))
            }
            _ => Err(SimError::Format {
                what,
                message: "unknown road format: use .json (a generator spec), .csv (s_m,left_m,right_m) or .crg (OpenCRG)".into(),
            }),
        }
    }

    /// The source with `overrides` applied (generator specs only; a profile accepts none).
    ///
    /// # Errors
    /// An invalid value, or an override given for a profile.
    pub fn with_overrides(self, overrides: &RoadOverrides) -> SimResult<RoadSource> {
        match self {
            RoadSource::Generator { spec, fixed_length } => Ok(RoadSource::Generator {
                spec: overrides.apply(spec)?,
                fixed_length,
            }),
            RoadSource::Profile(p) if overrides.is_empty() => Ok(RoadSource::Profile(p)),
            RoadSource::Profile(p) => Err(SimError::Inconsistent(format!(
                "road file {} is a profile: generator options (class, seed, band, spacing, length, ...) do not apply to it",
                p.origin
            ))),
        }
    }

    /// Whether the source's seed chooses the realisation (generators do, profiles do not).
    pub fn has_seed(&self) -> bool {
        matches!(self, RoadSource::Generator { .. })
    }

    /// Whether the road carries road events (a generator spec with `events`).
    pub fn has_events(&self) -> bool {
        matches!(self, RoadSource::Generator { spec, .. } if !spec.events.is_empty())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overrides_are_checked_under_their_names() {
        let o = RoadOverrides {
            dx_m: Some(-1.0),
            ..Default::default()
        };
        let e = o
            .apply(RoadSpec::class_preset(Iso8608Class::C))
            .unwrap_err();
        assert_eq!(e.to_string(), "dx_m must be > 0 m, got -1 m");
    }

    #[test]
    fn a_roughness_override_makes_a_smooth_road_rough_and_keeps_its_events() {
        let smooth = RoadSpec::from_json(
            r#"{"class": "smooth", "length_m": 300, "events": [{"type": "bump", "at_m": 150, "height_m": 0.05, "length_m": 0.6}]}"#,
            "bump.json",
        )
        .unwrap();
        let o = RoadOverrides {
            gd_n0_m3: Some(1e-4),
            ..Default::default()
        };
        let rough = o.apply(smooth.clone()).unwrap();
        assert!(!rough.smooth && rough.gd_n0_m3 == Some(1e-4));
        assert_eq!(rough.events, smooth.events);
    }

    #[test]
    fn a_generated_profile_fits_its_own_class() {
        let mut spec = RoadSpec::class_preset(Iso8608Class::C);
        spec.length_m = 1000.0;
        let p = ridesim_road::generate(&spec, 1.5).unwrap();
        let r = ProfileRoad::new(p, "test");
        let f = r.fitted.expect("fitted");
        let ratio = f.gd_n0_m3.unwrap() / Iso8608Class::C.gd_n0_m3();
        assert!((0.6..1.6).contains(&ratio), "Gd ratio {ratio}");
        assert!((f.waviness - 2.0).abs() < 0.3, "w {}", f.waviness);
    }

    #[test]
    fn unknown_extension_is_refused() {
        let e = RoadSource::from_file(Path::new("x.txt"), None).unwrap_err();
        assert!(e.to_string().contains(".csv"), "{e}");
    }
}
