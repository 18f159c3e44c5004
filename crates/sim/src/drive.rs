//! One drive: a case (vehicle with tires) over a road source at a constant speed. [`Drive::new`]
//! resolves and checks everything before any work (speed, time step against the road's sample
//! spacing, drive length against the road, settling time); [`Drive::run`] streams the four
//! wheel inputs through the integrator into the statistics and any observer (recorder,
//! time-series writer, progress), stopping cleanly when a [`CancelToken`] is cancelled;
//! [`Drive::spectral`] gives the frequency-domain expectation of the same drive.

use crate::CancelToken;
use crate::case::Case;
use crate::error::{SimError, SimResult, positive};
use crate::ladder::ModelRung;
use crate::road_source::{ProfileRoad, RoadSource};
use ridesim_model::{Axle, Model, ModelOptions, Wheel};
use ridesim_road::{
    ProfileIntegral, RoadSpec, TwoTrackProfile, WheelInputs, enveloping_transfer, generate,
};
use ridesim_solver::{
    Contact, DriveStatistics, DriveSummary, Flow, InitialState, Integrator, Observer,
    ObserverError, Scheme, SolverOptions, StepSample, Tee,
    spectral::{ResponsePsd, RoadSpectrum, expected_summary, image_bands, response_psd},
};
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};
use std::sync::Arc;

/// Default drive length when neither a length, a duration nor a fixed road says otherwise, m.
pub const DEFAULT_DRIVE_LENGTH_M: f64 = 2000.0;
/// Largest accepted speed, km/h.
pub const MAX_SPEED_KMH: f64 = 1000.0;
/// Smallest accepted time step, s.
pub const MIN_DT_S: f64 = 1e-6;
/// Largest accepted number of steps of one drive.
pub const MAX_STEPS: u64 = 2_000_000_000;
/// A drive must evaluate at least this long after the settling time, s.
pub const MIN_EVALUATED_S: f64 = 1.0;
/// How often (in steps) a running drive looks at its cancellation token.
const CANCEL_CHECK_STEPS: u64 = 4096;

/// The solver and model options of a drive.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DriveSettings {
    /// Time integrator.
    pub scheme: Scheme,
    /// Time step, s.
    pub dt_s: f64,
    /// Tire contact law.
    pub contact: Contact,
    /// Settling time skipped by the statistics at the start, s.
    pub settle_s: f64,
    /// The model form: tire damping, its ratio, the footprint (see [`crate::ladder`]).
    pub model: ModelOptions,
}

impl Default for DriveSettings {
    /// Newmark average acceleration, dt = 1 ms, unilateral contact, the solver's default
    /// settling time, the paper's model (its tire damping, point contact).
    fn default() -> Self {
        DriveSettings {
            scheme: Scheme::default(),
            dt_s: 1e-3,
            contact: Contact::Unilateral,
            settle_s: ridesim_solver::DEFAULT_SETTLING_S,
            model: ModelOptions::default(),
        }
    }
}

impl DriveSettings {
    /// The solver options.
    pub fn solver_options(&self) -> SolverOptions {
        SolverOptions {
            scheme: self.scheme,
            dt_s: self.dt_s,
            contact: self.contact,
        }
    }

    /// The model options.
    pub fn model_options(&self) -> ModelOptions {
        self.model
    }
}

/// How long a drive is.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum DriveLength {
    /// The whole road for a road of fixed length (a road file or a profile: its length less the
    /// wheelbase and two samples), else [`DEFAULT_DRIVE_LENGTH_M`].
    #[default]
    Default,
    /// This distance, m (rounded to whole steps).
    Meters(f64),
    /// This duration, s (rounded to whole steps).
    Seconds(f64),
}

/// The road of a resolved drive.
#[derive(Clone, Debug)]
pub enum DriveRoad {
    /// Generated from this spec (its length covers the drive).
    Generated(RoadSpec),
    /// An existing profile.
    Profile(Arc<ProfileRoad>),
}

impl DriveRoad {
    /// Sample spacing, m.
    pub fn dx_m(&self) -> f64 {
        match self {
            DriveRoad::Generated(s) => s.dx_m,
            DriveRoad::Profile(p) => p.profile.dx_m,
        }
    }

    /// The generator spec, if the road is generated.
    pub fn spec(&self) -> Option<&RoadSpec> {
        match self {
            DriveRoad::Generated(s) => Some(s),
            DriveRoad::Profile(_) => None,
        }
    }

    /// The spec that the spectral expectation uses: the generator's, or the fit of a profile.
    pub fn spectral_spec(&self) -> Option<&RoadSpec> {
        match self {
            DriveRoad::Generated(s) => Some(s),
            DriveRoad::Profile(p) => p.fitted.as_ref(),
        }
    }

    /// The seed of the realisation (`None` for a profile).
    pub fn seed(&self) -> Option<u64> {
        self.spec().map(|s| s.seed)
    }

    /// A short description: the class or Gd(n0) (or a smooth road), with the number of road
    /// events if any, or the profile file.
    pub fn label(&self) -> String {
        match self {
            DriveRoad::Generated(spec) => {
                let rough = match spec.class {
                    _ if spec.smooth => "smooth road".to_string(),
                    Some(c) => format!("ISO 8608 class {c:?}"),
                    None => format!(
                        "Gd(n0) = {:.3e} m³, w = {}",
                        spec.effective_gd_n0_m3(),
                        spec.waviness
                    ),
                };
                match spec.events.len() {
                    0 => rough,
                    1 => format!("{rough} + 1 road event"),
                    n => format!("{rough} + {n} road events"),
                }
            }
            DriveRoad::Profile(p) => format!("profile {}", p.origin),
        }
    }

    /// The road events of a generated road (none for a profile).
    pub fn events(&self) -> &[ridesim_road::RoadEvent] {
        self.spec().map_or(&[], |s| &s.events)
    }

    /// The road as JSON: the spec, or the profile's description.
    pub fn to_json(&self) -> Value {
        match self {
            DriveRoad::Generated(s) => serde_json::to_value(s).unwrap_or(Value::Null),
            DriveRoad::Profile(p) => p.to_json(),
        }
    }
}

/// What a finished (or stopped) drive gives.
#[derive(Clone, Debug)]
pub struct DriveOutcome {
    /// The statistics of the simulated part.
    pub summary: DriveSummary,
    /// Steps done after step 0 (less than planned if stopped).
    pub steps_done: u64,
    /// Steps planned.
    pub steps: u64,
    /// What each road event of a generated road did (empty for a road without events).
    pub events: Vec<crate::road_events::EventReport>,
}

impl DriveOutcome {
    /// Whether every planned step was done.
    pub fn completed(&self) -> bool {
        self.steps_done == self.steps
    }
}

/// Everything needed to run one drive, resolved and validated.
#[derive(Clone, Debug)]
pub struct Drive {
    /// The case (vehicle with tires).
    pub case: Case,
    /// The assembled model.
    pub model: Model,
    /// The road.
    pub road: DriveRoad,
    /// Drive speed, m/s.
    pub speed_m_per_s: f64,
    /// Number of steps after step 0.
    pub steps: u64,
    /// Solver and model settings.
    pub settings: DriveSettings,
    /// Track width used for the left/right coherence of generated roads, m (mean of front and
    /// rear).
    pub coherence_track_m: f64,
    /// Rear-axle position on the road at step 0, m: 0, or half the longest rear contact
    /// length so that the whole contact patch is on the road.
    pub start_m: f64,
    /// Name of the model form (a ladder rung's name; `paper`, `paper-no-tire-damping` or
    /// `custom` for a drive made with [`Drive::new`]).
    pub model_name: String,
}

impl Drive {
    /// Resolves a drive of `case` over `road` at `speed_kmh`.
    ///
    /// The road of a class preset (a generator without fixed length) is generated to cover the
    /// drive: its length, and so its realisation, depends on the drive length and the seed
    /// only, never on speed, time step or tires, so every run of a sweep over speeds and tire
    /// sets reads the very same road (common random numbers). A road of fixed length (a road
    /// file, a profile) must be at least the drive plus the wheelbase plus two samples long.
    ///
    /// # Errors
    /// A speed ≤ 0 or above [`MAX_SPEED_KMH`]; a time step ≤ 0, below [`MIN_DT_S`] or that
    /// advances more than one road sample per step; a negative settling time; a length or
    /// duration ≤ 0; a road too short; a drive no longer than the settling time plus
    /// [`MIN_EVALUATED_S`]; more than [`MAX_STEPS`] steps; an invalid vehicle.
    pub fn new(
        case: Case,
        road: RoadSource,
        speed_kmh: f64,
        length: DriveLength,
        settings: &DriveSettings,
    ) -> SimResult<Drive> {
        let speed_m_per_s = positive("speed_kmh", speed_kmh, "km/h")? / 3.6;
        if speed_kmh > MAX_SPEED_KMH {
            return Err(SimError::invalid(
                "speed_kmh",
                format!(
                    "must be <= {MAX_SPEED_KMH} km/h, got {} km/h",
                    crate::output::fmt_value(speed_kmh)
                ),
            ));
        }
        let dt = positive("dt_s", settings.dt_s, "s")?;
        if let Scheme::Newmark { gamma, beta } = settings.scheme {
            // The family used in practice: γ = 1/2 is second order and undamped, γ > 1/2 damps
            // numerically, γ < 1/2 is unstable; β beyond 1 (or γ beyond 1) distorts the response
            // beyond any use (a β of 1e300 freezes the wheels and passes the road straight on).
            if !(gamma.is_finite() && (0.5..=1.0).contains(&gamma)) {
                return Err(SimError::invalid(
                    "newmark_gamma",
                    format!(
                        "must be in [0.5, 1], got {}",
                        ridesim_model::readable(gamma)
                    ),
                ));
            }
            if !(beta.is_finite() && beta > 0.0 && beta <= 1.0) {
                return Err(SimError::invalid(
                    "newmark_beta",
                    format!("must be in (0, 1], got {}", ridesim_model::readable(beta)),
                ));
            }
        }
        let settle_s = settings.settle_s;
        if !(settle_s.is_finite() && settle_s >= 0.0) {
            return Err(SimError::invalid(
                "settle_s",
                format!(
                    "must be >= 0 s, got {} s",
                    crate::output::fmt_value(settle_s)
                ),
            ));
        }
        let model = Model::new(&case.vehicle, settings.model_options())?;
        let wheelbase = model.wheelbase_m();
        let fp = &model.footprint_length_m;
        let start_m = 0.5 * fp[Wheel::RL].max(fp[Wheel::RR]);
        let front_half_m = 0.5 * fp[Wheel::FL].max(fp[Wheel::FR]);
        // The patches overhang the axles: a road of fixed length loses them from the drive.
        let overhang_m = start_m + front_half_m;
        let (mut road, fixed_length_m) = match road {
            RoadSource::Generator { spec, fixed_length } => {
                let l = fixed_length.then_some(spec.length_m);
                (DriveRoad::Generated(spec), l)
            }
            RoadSource::Profile(p) => {
                let l = p.profile.length_m();
                (DriveRoad::Profile(p), Some(l))
            }
        };
        let dx = road.dx_m();
        let length_m = match length {
            DriveLength::Meters(l) => positive("length_m", l, "m")?,
            DriveLength::Seconds(t) => positive("duration_s", t, "s")? * speed_m_per_s,
            DriveLength::Default => match fixed_length_m {
                Some(l) => l - wheelbase - 2.0 * dx - overhang_m,
                None => DEFAULT_DRIVE_LENGTH_M,
            },
        };
        if length_m <= 0.0 {
            return Err(SimError::Inconsistent(format!(
                "road length_m = {} m is shorter than the wheelbase {wheelbase:.3} m plus two samples: nothing to drive",
                fixed_length_m.unwrap_or(0.0)
            )));
        }
        if dt < MIN_DT_S {
            return Err(SimError::invalid(
                "dt_s",
                format!("must be >= {MIN_DT_S} s, got {dt} s"),
            ));
        }
        // The wheel must not skip road samples: one step may advance at most one sample spacing
        // (beyond that the road is under-sampled in time and the results are meaningless).
        if speed_m_per_s * dt > dx {
            return Err(SimError::invalid(
                "dt_s",
                format!(
                    "= {dt} s at {speed_kmh} km/h advances {:.4} m per step, more than the road sample spacing dx_m = {dx} m: use dt_s <= {:.6} s",
                    speed_m_per_s * dt,
                    dx / speed_m_per_s
                ),
            ));
        }
        let step_m = speed_m_per_s * dt;
        let steps_f = (length_m / step_m).round();
        if steps_f > MAX_STEPS as f64 {
            return Err(SimError::Inconsistent(format!(
                "the drive needs {steps_f:.3e} steps (more than {MAX_STEPS:.1e}): shorten it or use a larger dt_s"
            )));
        }
        let mut steps = steps_f as u64;
        let needed = |steps: u64| wheelbase + step_m * steps as f64 + 2.0 * dx + overhang_m;
        if let Some(available) = fixed_length_m {
            // Whole steps: the length rounded to the nearest step may overrun a road of fixed
            // length by less than one step; then the drive ends one step earlier.
            if needed(steps) > available && steps > 0 && needed(steps - 1) <= available {
                steps -= 1;
            }
            if needed(steps) > available {
                return Err(SimError::Inconsistent(format!(
                    "road length_m = {available} m is shorter than the drive plus the wheelbase ({:.3} m needed for {length_m} m at {speed_kmh} km/h)",
                    needed(steps)
                )));
            }
        }
        let duration_s = steps as f64 * dt;
        if duration_s <= settle_s + MIN_EVALUATED_S {
            return Err(SimError::Inconsistent(format!(
                "the drive lasts {duration_s:.3} s ({length_m} m at {speed_kmh} km/h), not more than the settling time {settle_s} s + {MIN_EVALUATED_S} s: nothing to evaluate (lengthen the drive or lower the settling time settle_s)"
            )));
        }
        if let DriveRoad::Generated(spec) = &mut road {
            if fixed_length_m.is_none() {
                // The margin does not depend on the model form (below 1 m of footprints), so
                // every rung of a ladder drives the same realisation.
                spec.length_m =
                    length_m + wheelbase + (4.0 * dx).max(1.0).max(overhang_m + 4.0 * dx);
                if spec.length_m < needed(steps) {
                    return Err(SimError::invalid(
                        "dt_s",
                        format!(
                            "= {dt} s is too coarse for a {length_m} m drive at {speed_kmh} km/h"
                        ),
                    ));
                }
            }
            spec.validate()?;
        }
        let coherence_track_m = 0.5 * (model.track_m(Axle::Front) + model.track_m(Axle::Rear));
        let model_name = if settings.model == ModelOptions::default() {
            crate::ladder::PAPER_MODEL.to_string()
        } else if settings.model == ModelOptions::with_tire_damping(false) {
            "paper-no-tire-damping".to_string()
        } else {
            "custom".to_string()
        };
        Ok(Drive {
            case,
            model,
            road,
            speed_m_per_s,
            steps,
            settings: *settings,
            coherence_track_m,
            start_m,
            model_name,
        })
    }

    /// A drive with the model form of a ladder rung: its tire damping and footprint replace
    /// those of `settings`, its band edge that of a generated road.
    ///
    /// # Errors
    /// As [`Drive::new`], and an invalid rung.
    pub fn with_model(
        case: Case,
        road: RoadSource,
        speed_kmh: f64,
        length: DriveLength,
        settings: &DriveSettings,
        rung: &ModelRung,
    ) -> SimResult<Drive> {
        rung.check()?;
        let settings = DriveSettings {
            model: rung.model_options(),
            ..*settings
        };
        let mut d = Drive::new(case, rung.road(&road)?, speed_kmh, length, &settings)?;
        d.model_name = rung.name.clone();
        Ok(d)
    }

    /// Duration of the drive, s.
    pub fn duration_s(&self) -> f64 {
        self.steps as f64 * self.settings.dt_s
    }

    /// Length of the drive (distance of the front axle), m.
    pub fn length_m(&self) -> f64 {
        self.speed_m_per_s * self.duration_s()
    }

    /// The road profile: generated from the spec (deterministic in the spec and seed), or the
    /// existing profile.
    ///
    /// # Errors
    /// An invalid spec (checked in [`Drive::new`] already).
    pub fn profile(&self) -> SimResult<Arc<TwoTrackProfile>> {
        match &self.road {
            DriveRoad::Generated(spec) => Ok(Arc::new(generate(spec, self.coherence_track_m)?)),
            DriveRoad::Profile(p) => Ok(p.profile.clone()),
        }
    }

    /// Runs the drive on `profile` (from [`Drive::profile`]), feeding `observer` too
    /// (recorder, progress; [`NoObserver`] for none). With `cancel` cancelled the drive stops
    /// within a few thousand steps and the outcome covers what was simulated.
    ///
    /// # Errors
    /// A solver failure, an observer's error (e.g. a full disk), a profile too short.
    pub fn run(
        &self,
        profile: &TwoTrackProfile,
        observer: &mut dyn Observer,
        cancel: Option<&CancelToken>,
    ) -> SimResult<DriveOutcome> {
        let solver = self.settings.solver_options();
        let mut integ = Integrator::new(&self.model, solver)?;
        let mut inputs = WheelInputs::new(
            profile,
            self.model.wheelbase_m(),
            self.speed_m_per_s,
            solver.dt_s,
            self.steps,
            self.start_m,
        )?;
        let footprint = self.model.footprint_length_m;
        let integral = footprint
            .iter()
            .any(|(_, &l)| l > 0.0)
            .then(|| ProfileIntegral::new(profile));
        let mut averaged = match &integral {
            Some(i) => Some(inputs.clone().with_footprint(i, footprint)?),
            None => None,
        };
        let inputs: &mut dyn ridesim_solver::InputStream = match averaged.as_mut() {
            Some(a) => a,
            None => &mut inputs,
        };
        let mut stats = DriveStatistics::new(
            solver.dt_s,
            self.settings.settle_s,
            self.model.static_tire_load_n,
        )
        .with_suspension_elements(self.model.has_nonlinear_elements());
        let mut events = crate::road_events::EventObservers::new(
            self.road.spec(),
            self.start_m,
            self.model.wheelbase_m(),
            self.speed_m_per_s,
            solver.dt_s,
            self.model.static_tire_load_n,
        );
        let done = {
            let mut check = CancelCheck(cancel);
            let mut tee = Tee(&mut events, Tee(&mut check, observer));
            // The statistics first, then the others, as `run` with Tee(stats, tee) (the fast
            // Newmark path builds samples only for the steps the others want).
            integ.run_with_statistics(
                inputs,
                self.steps,
                InitialState::StaticOnRoad,
                self.speed_m_per_s,
                &mut stats,
                &mut tee,
            )?
        };
        let mut summary = stats.summary();
        summary.newmark_iterations = integ.iteration_stats();
        Ok(DriveOutcome {
            summary,
            steps_done: done,
            steps: self.steps,
            events: events.reports(),
        })
    }

    /// Makes the road and runs the drive with no observer: the simplest call.
    ///
    /// # Errors
    /// As [`Drive::profile`] and [`Drive::run`].
    pub fn simulate(&self) -> SimResult<DriveOutcome> {
        let profile = self.profile()?;
        self.run(&profile, &mut NoObserver, None)
    }

    /// The frequency-domain expectation for this drive (linear contact, stationary road with
    /// the spec's PSD; for a profile the fitted PSD). `None` for a profile whose PSD could not
    /// be fitted.
    pub fn spectral(&self) -> Option<DriveSummary> {
        if self.point_damped()? {
            self.spectral_with_images(4, 2)
        } else {
            self.spectral_with_images(2, 2)
        }
    }

    /// The spectral expectation integrating the road's images to `images`, those beyond
    /// `richardson_from` with weight 2 (see [`Drive::spectral`]).
    pub(crate) fn spectral_with_images(
        &self,
        images: i32,
        richardson_from: i32,
    ) -> Option<DriveSummary> {
        let evaluated = (self.duration_s() - self.settings.settle_s).max(0.0);
        self.with_road_spectrum(images, richardson_from, |spectrum| {
            expected_summary(&self.model, spectrum, self.speed_m_per_s, evaluated)
        })
    }

    /// The linear model's response PSDs (tire loads, body accelerations) at `f_hz` on this
    /// drive's road spectrum (with the images of [`Drive::spectral`]): the spectra whose
    /// integrals are the spectral expectation. `None` as for [`Drive::spectral`].
    pub fn response_psd(&self, f_hz: &[f64]) -> Option<ResponsePsd> {
        let (images, from) = if self.point_damped()? { (4, 2) } else { (2, 2) };
        self.with_road_spectrum(images, from, |spectrum| {
            response_psd(&self.model, spectrum, self.speed_m_per_s, f_hz)
        })
    }

    /// Whether the model has a point contact with tire damping on the road's spectrum (no
    /// enveloping filter): then the road grid's images need the Richardson sum.
    fn point_damped(&self) -> Option<bool> {
        Some(
            self.road.spectral_spec()?.enveloping_length_m.is_none()
                && Wheel::ALL.iter().any(|&w| {
                    self.model.footprint_length_m[w] == 0.0
                        && self.model.corners[w].tire_damping_n_s_per_m > 0.0
                }),
        )
    }

    /// Calls `f` with the spectrum of the road as the solver sees it (see [`Drive::spectral`]).
    fn with_road_spectrum<R>(
        &self,
        images: i32,
        richardson_from: i32,
        f: impl FnOnce(&RoadSpectrum) -> R,
    ) -> Option<R> {
        let road = self.road.spectral_spec()?;
        let dx = road.dx_m;
        let env = road.enveloping_length_m;
        let track = self.coherence_track_m;
        let sinc = |x: f64| {
            if x.abs() < 1e-12 {
                1.0
            } else {
                (std::f64::consts::PI * x).sin() / (std::f64::consts::PI * x)
            }
        };
        // The solver sees the linear interpolant of the dx grid (and, optionally, the grid after
        // the enveloping moving average). The interpolant of a sampled band-limited process has
        // the spectrum Σ_k G(|n − k/Δx|)·sinc⁴(nΔx): the road band times the triangle kernel, plus
        // its images around k/Δx. The images are weak in height but not in slope (their slope
        // PSD is ≈ (nΔx)² of the band's), and a tire damper at a point contact passes road
        // velocity straight into the tire load: there the k-th image adds ∝ 1/k² to the load
        // variance, a tail ∝ 1/K beyond the K-th. So for such a model the images to 2K are
        // integrated with the Richardson weights 1 (|k| ≤ K) and 2 (K < |k| ≤ 2K), i.e.
        // 2·σ²(2K) − σ²(K), which cancels the 1/K tail ([`Drive::spectral`] takes K = 2: 0.04 %
        // from converged, at 1.8× the cost of two images; K = 4 would be 0.012 % at 3.4×).
        // Elsewhere (a footprint or the enveloping filter smooths the kinks, or no tire
        // damping) two images are plenty.
        let base = |n: f64| -> (f64, f64) {
            let mut g = road.displacement_psd_m3(n);
            if g == 0.0 {
                return (0.0, 0.0);
            }
            if let Some(l) = env {
                g *= enveloping_transfer(n, l).powi(2);
            }
            (g, g * road.coherency(n, track))
        };
        let (lo, hi) = (road.n_min_cycles_per_m, road.n_max_cycles_per_m);
        let sum = |n: f64, which: usize| -> f64 {
            let kernel = sinc(n * dx).powi(4);
            // Only the images whose band holds n contribute: |n − k/Δx| ≤ n_max (one more on
            // each side for rounding; the others are exact zeros).
            let k_lo = (((n - hi) * dx).floor() as i32 - 1).max(-images);
            let k_hi = (((n + hi) * dx).ceil() as i32 + 1).min(images);
            (k_lo..=k_hi)
                .map(|k| {
                    let b = base((n - k as f64 / dx).abs());
                    let weight = if k.abs() > richardson_from { 2.0 } else { 1.0 };
                    weight * if which == 0 { b.0 } else { b.1 }
                })
                .sum::<f64>()
                * kernel
        };
        let psd = |n: f64| sum(n, 0);
        let cross = |n: f64| sum(n, 1);
        let spectrum = RoadSpectrum {
            track_psd_m3: &psd,
            cross_psd_m3: &cross,
            bands_cycles_per_m: image_bands(lo, hi, dx, images),
        };
        Some(f(&spectrum))
    }

    /// The drive's settings as flat JSON fields (merged into the summary JSON).
    pub fn settings_json(&self) -> Value {
        let v = &self.case.vehicle;
        let solver = self.settings.solver_options();
        json!({
            "scenario": self.case.scenario,
            "case": self.case.name,
            "vehicle": v.name,
            "front_tire": v.tires.front.name,
            "rear_tire": v.tires.rear.name,
            "road": self.road.to_json(),
            "speed_kmh": self.speed_m_per_s * 3.6,
            "speed_m_per_s": self.speed_m_per_s,
            "length_m": self.length_m(),
            "duration_s": self.duration_s(),
            "integrator": solver.scheme.name(),
            "scheme": serde_json::to_value(solver.scheme).unwrap_or(Value::Null),
            "dt_s": solver.dt_s,
            "contact": solver.contact.name(),
            "seed": self.road.seed(),
            "settling_s": self.settings.settle_s,
            "tire_damping": self.model.road_damping.norm() > 0.0,
            "coherence_track_m": self.coherence_track_m,
            "model": self.model_name,
            "model_options": serde_json::to_value(self.settings.model).unwrap_or(Value::Null),
            "tire_damping_n_s_per_m": self.model.corners.iter().map(|(w, c)| (w.key().to_string(), json!(c.tire_damping_n_s_per_m))).collect::<serde_json::Map<String, Value>>(),
            "footprint_length_m": self.model.footprint_length_m.iter().map(|(w, l)| (w.key().to_string(), json!(l))).collect::<serde_json::Map<String, Value>>(),
            "start_m": self.start_m,
        })
    }

    /// The summary JSON contract: settings, the simulated statistics, `steps_done`,
    /// `completed`, and the spectral expectation if given. A road with events adds `events`
    /// (one [`crate::road_events::EventReport`] per event) and, with the spectral expectation,
    /// `spectral_covers` saying that it is the random part's only.
    pub fn summary_json(&self, outcome: &DriveOutcome, spectral: Option<&DriveSummary>) -> Value {
        let mut v = self.settings_json();
        if let Value::Object(obj) = &mut v {
            if let Ok(Value::Object(s)) = serde_json::to_value(&outcome.summary) {
                obj.extend(s);
            }
            obj.insert("steps_done".into(), json!(outcome.steps_done));
            obj.insert("completed".into(), json!(outcome.completed()));
            if let Some(sp) = spectral {
                obj.insert(
                    "spectral".into(),
                    serde_json::to_value(sp).unwrap_or(Value::Null),
                );
                if self.model.has_nonlinear_elements() {
                    // The spectral solution is exact for the linear model only: here it is the
                    // linear reference, and the departure says how far the elements move it.
                    let rel = |a: f64, b: f64| if b > 0.0 { a / b - 1.0 } else { f64::NAN };
                    let sim = &outcome.summary;
                    let dlc: serde_json::Map<String, Value> = Wheel::ALL
                        .iter()
                        .map(|&w| {
                            let d = rel(sim.wheel(w).dlc, sp.wheel(w).dlc);
                            (w.key().to_string(), json!(d.is_finite().then_some(d)))
                        })
                        .collect();
                    let wk = rel(
                        sim.body.heave_acc_wk_rms_m_s2,
                        sp.body.heave_acc_wk_rms_m_s2,
                    );
                    obj.insert(
                        "spectral_reference".into(),
                        json!("linear: each axle's linear damper rate, no bump or rebound stops (the nonlinear elements are in the simulation only)"),
                    );
                    obj.insert(
                        "nonlinear_departure".into(),
                        json!({
                            "dlc_relative": dlc,
                            "heave_acc_wk_rms_relative": wk.is_finite().then_some(wk),
                        }),
                    );
                }
                let n = self.road.events().len();
                if n > 0 {
                    obj.insert(
                        "spectral_covers".into(),
                        json!(format!(
                            "the random part of the road only: its {n} road event(s) are deterministic and not in the frequency-domain expectation"
                        )),
                    );
                }
            }
            if !outcome.events.is_empty() {
                obj.insert(
                    "events".into(),
                    serde_json::to_value(&outcome.events).unwrap_or(Value::Null),
                );
            }
        }
        v
    }
}

/// An observer that does nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoObserver;

impl Observer for NoObserver {
    #[inline]
    fn observe(&mut self, _s: &StepSample) -> Result<Flow, ObserverError> {
        Ok(Flow::Continue)
    }

    fn sample_every(&self) -> u64 {
        0
    }
}

/// Feeds every sample to each observer in turn (stops if any asks to).
#[derive(Default)]
pub struct Observers<'a>(pub Vec<&'a mut dyn Observer>);

impl Observer for Observers<'_> {
    fn observe(&mut self, s: &StepSample) -> Result<Flow, ObserverError> {
        let mut flow = Flow::Continue;
        for o in self.0.iter_mut() {
            if o.observe(s)? == Flow::Stop {
                flow = Flow::Stop;
            }
        }
        Ok(flow)
    }

    fn sample_every(&self) -> u64 {
        self.0
            .iter()
            .fold(0, |k, o| ridesim_solver::gcd(k, o.sample_every()))
    }
}

/// Stops the drive once the token is cancelled (looked at every few thousand steps).
struct CancelCheck<'a>(Option<&'a CancelToken>);

impl Observer for CancelCheck<'_> {
    #[inline]
    fn observe(&mut self, s: &StepSample) -> Result<Flow, ObserverError> {
        match self.0 {
            Some(t) if s.step.is_multiple_of(CANCEL_CHECK_STEPS) && t.is_cancelled() => {
                Ok(Flow::Stop)
            }
            _ => Ok(Flow::Continue),
        }
    }

    fn sample_every(&self) -> u64 {
        if self.0.is_some() {
            CANCEL_CHECK_STEPS
        } else {
            0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ridesim_road::Iso8608Class;

    fn c_drive(speed_kmh: f64, length: DriveLength) -> SimResult<Drive> {
        Drive::new(
            Case::paper_scenario(1).unwrap(),
            RoadSource::class(Iso8608Class::C),
            speed_kmh,
            length,
            &DriveSettings::default(),
        )
    }

    /// The suspension-element statistics and the Newmark iteration counts are in the summary
    /// JSON of a vehicle with nonlinear elements, and absent (the JSON as before) without.
    #[test]
    fn summary_json_carries_suspension_elements_only_when_present() {
        let nonlinear = ridesim_model::builtin_vehicle("sedan-nonlinear").unwrap();
        for (vehicle, present) in [(paper_vehicle_case(), false), (nonlinear, true)] {
            let drive = Drive::new(
                Case::vehicle_as_given(vehicle),
                RoadSource::class(Iso8608Class::D),
                90.0,
                DriveLength::Meters(150.0),
                &DriveSettings::default(),
            )
            .unwrap();
            let outcome = drive.simulate().unwrap();
            let v = drive.summary_json(&outcome, None);
            assert_eq!(v.get("newmark_iterations").is_some(), present, "{v}");
            for w in ["fl", "fr", "rl", "rr"] {
                let e = &v["wheels"][w]["suspension_elements"];
                assert_eq!(!e.is_null(), present, "{w}: {v}");
                if present {
                    assert!(e["peak_compression_m"].as_f64().unwrap() > 0.0);
                    assert!(e["bump_stop_contact_fraction"].as_f64().unwrap() >= 0.0);
                }
            }
            if present {
                let it = &v["newmark_iterations"];
                assert_eq!(it["unconverged_steps"], 0, "{it}");
                assert!(it["iterations"].as_u64().unwrap() >= it["steps"].as_u64().unwrap());
                // A class D road at 90 km/h reaches the front bump stops.
                let fl = &v["wheels"]["fl"]["suspension_elements"];
                assert!(fl["bump_stop_peak_force_n"].as_f64().unwrap() > 0.0, "{fl}");
            }
        }
    }

    fn paper_vehicle_case() -> ridesim_model::VehicleParams {
        ridesim_model::paper_vehicle()
    }

    #[test]
    fn the_spectral_images_of_a_damped_point_contact_are_summed_to_convergence() {
        // The road-grid images' 1/K tail (see Drive::spectral). Against the Richardson sum to
        // 128 images (K = 64), in front DLC at class C, 80 km/h: the one used (K = 2, four
        // images) is 4.1e-4 low (K = 4: 1.2e-4, K = 8: 3e-5); 64 images summed plainly are
        // 1.4e-4 low and two images 0.35 % low.
        let d = c_drive(80.0, DriveLength::Default).unwrap();
        let dlc = |s: &DriveSummary| s.wheel(Wheel::FL).dlc;
        let reference = dlc(&d.spectral_with_images(64, 64).unwrap());
        let used = dlc(&d.spectral().unwrap());
        let two = dlc(&d.spectral_with_images(2, 2).unwrap());
        let richardson_64 = dlc(&d.spectral_with_images(128, 64).unwrap());
        let err = |x: f64| x / richardson_64 - 1.0;
        assert!(
            (-6e-4..0.0).contains(&err(used)),
            "Richardson K = 2: {}",
            err(used)
        );
        let k4 = err(dlc(&d.spectral_with_images(8, 4).unwrap()));
        assert!(
            err(used) < k4 && k4 < 0.0,
            "K = 4: {k4} (it converges from below)"
        );
        assert!(
            (-3e-4..0.0).contains(&err(reference)),
            "64 images: {}",
            err(reference)
        );
        assert!(
            (-0.0045..-0.0025).contains(&err(two)),
            "two images: {}",
            err(two)
        );
        // A model with a footprint is unchanged: two images, bit for bit.
        let rung = crate::ladder::find_model("realistic").unwrap();
        let fp = Drive::with_model(
            Case::paper_scenario(1).unwrap(),
            RoadSource::class(Iso8608Class::C),
            80.0,
            DriveLength::Default,
            &DriveSettings::default(),
            &rung,
        )
        .unwrap();
        assert_eq!(fp.spectral(), fp.spectral_with_images(2, 2));
    }

    #[test]
    fn options_are_named_with_their_units() {
        let e = c_drive(0.0, DriveLength::Default).unwrap_err();
        assert_eq!(e.to_string(), "speed_kmh must be > 0 km/h, got 0 km/h");
        let e = c_drive(72.0, DriveLength::Meters(-5.0)).unwrap_err();
        assert_eq!(e.to_string(), "length_m must be > 0 m, got -5 m");
        let s = DriveSettings {
            dt_s: 0.5,
            ..Default::default()
        };
        let e = Drive::new(
            Case::paper_scenario(1).unwrap(),
            RoadSource::class(Iso8608Class::C),
            72.0,
            DriveLength::Default,
            &s,
        )
        .unwrap_err();
        assert!(e.to_string().contains("dx_m = 0.05 m"), "{e}");
    }

    #[test]
    fn newmark_parameters_outside_the_useful_family_are_refused() {
        for (gamma, beta, needle) in [
            (0.5, 1e300, "newmark_beta must be in (0, 1], got 1e300"),
            (0.5, 0.0, "newmark_beta"),
            (1e10, 0.25, "newmark_gamma must be in [0.5, 1], got 1e10"),
            (f64::NAN, 0.25, "newmark_gamma"),
        ] {
            let s = DriveSettings {
                scheme: Scheme::Newmark { gamma, beta },
                ..Default::default()
            };
            let e = Drive::new(
                Case::paper_scenario(1).unwrap(),
                RoadSource::class(Iso8608Class::C),
                72.0,
                DriveLength::Meters(300.0),
                &s,
            )
            .unwrap_err()
            .to_string();
            assert!(e.contains(needle), "{e}");
        }
    }

    #[test]
    fn a_fixed_road_fits_the_whole_step_count_at_every_speed() {
        // Regression (issue 9): the step count was rounded to nearest and then overran a road
        // file by a fraction of a step at about half of all speeds.
        let mut spec = RoadSpec::class_preset(Iso8608Class::C);
        spec.length_m = 2000.0;
        for v in [30.0, 50.0, 72.0, 80.0, 90.0, 110.0, 130.0, 77.7, 101.3] {
            let d = Drive::new(
                Case::paper_scenario(1).unwrap(),
                RoadSource::Generator {
                    spec: spec.clone(),
                    fixed_length: true,
                },
                v,
                DriveLength::Default,
                &DriveSettings::default(),
            )
            .unwrap_or_else(|e| panic!("{v} km/h: {e}"));
            let needed = d.model.wheelbase_m() + d.length_m();
            assert!(needed <= 2000.0, "{v} km/h needs {needed} m");
            assert!(
                needed > 2000.0 - 0.2 - d.speed_m_per_s * 1e-3,
                "{v}: {needed}"
            );
        }
    }

    #[test]
    fn a_generated_road_depends_on_the_drive_length_only() {
        let a = c_drive(50.0, DriveLength::Meters(500.0)).unwrap();
        let b = c_drive(110.0, DriveLength::Meters(500.0)).unwrap();
        assert_eq!(a.road.spec(), b.road.spec());
    }

    #[test]
    fn a_cancelled_token_stops_the_drive() {
        let d = c_drive(72.0, DriveLength::Meters(500.0)).unwrap();
        let token = CancelToken::new();
        token.cancel();
        let p = d.profile().unwrap();
        let out = d.run(&p, &mut NoObserver, Some(&token)).unwrap();
        assert!(!out.completed());
        assert_eq!(out.steps_done, 0);
    }
}
