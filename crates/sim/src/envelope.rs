//! The safe-speed envelope (road holding as safety): for each tire set and ISO 8608 road class,
//! the highest speed at which every wheel's lift-off probability stays below a threshold.
//!
//! The probability is the Gaussian estimate Φ(−1/DLC) of the frequency-domain solution of the
//! linear model ([`Drive::spectral`], its `lift_off_fraction`): the dynamic tire load of a
//! linear model on a Gaussian road is Gaussian with standard deviation DLC·F_static, and the
//! wheel lifts off when it falls below −F_static. The search scans a coarse speed grid (it does
//! not assume that the probability grows with speed), takes the first grid speed where the
//! largest probability over the wheels exceeds the threshold and bisects between it and the
//! grid speed before to the tolerance. At the speed found, drives over class roads (the
//! contact law of the settings, unilateral by default) confirm the estimate in the time domain:
//! the simulated lift-off fraction per wheel, the lift-off events and the number of evaluated
//! samples, so that a reader can judge how many events the fraction rests on.

use crate::CancelToken;
use crate::drive::{Drive, DriveLength, DriveSettings, MAX_SPEED_KMH};
use crate::error::{SimError, SimResult, positive};
use crate::ladder::ModelRung;
use crate::plot::chart::{LineChart, Series};
use crate::road_source::{RoadOverrides, RoadSource};
use crate::stats::mean_ci95;
use crate::study::StudyCase;
use rayon::prelude::*;
use ridesim_model::Wheel;
use ridesim_road::{Iso8608Class, RoadSpec};
use ridesim_solver::{DriveSummary, Flow, Observer, ObserverError, StepSample};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::time::Instant;

/// Most speeds one scan may evaluate ((max − min) / grid step + 1).
pub const MAX_GRID_POINTS: usize = 10_000;

/// Options of the envelope search.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EnvelopeOptions {
    /// Largest accepted lift-off probability of any wheel, in (0, 0.5).
    pub threshold: f64,
    /// Lowest speed considered, km/h.
    pub min_speed_kmh: f64,
    /// Highest speed considered, km/h (a set that never exceeds the threshold is reported at
    /// this speed, capped).
    pub max_speed_kmh: f64,
    /// Spacing of the coarse scan, km/h.
    pub grid_step_kmh: f64,
    /// Bisection tolerance, km/h: the speed found is safe, the speed `tolerance_kmh` above it
    /// is not (for a probability that grows with speed in between).
    pub tolerance_kmh: f64,
    /// Length of each confirmation drive (and of the drive the spectral solution describes), m.
    pub confirm_length_m: f64,
    /// Road seeds of the confirmation drives.
    pub confirm_seeds: Vec<u64>,
    /// The model form (a ladder rung; its tire damping, footprint and band edge replace those
    /// of the settings). Default none: the settings' model on the class's own band.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelRung>,
    /// Stop the coarse scan at the first unsafe speed (about half the work; a non-monotonic
    /// probability above it then goes unnoticed). Default false: the whole grid is scanned.
    #[serde(default)]
    pub stop_at_first: bool,
}

impl Default for EnvelopeOptions {
    /// Threshold 1e-3, 10–250 km/h on a 10 km/h grid, tolerance 0.5 km/h, confirmation over
    /// 2000 m on seeds 1, 2, 3.
    fn default() -> Self {
        EnvelopeOptions {
            threshold: 1e-3,
            min_speed_kmh: 10.0,
            max_speed_kmh: 250.0,
            grid_step_kmh: 10.0,
            tolerance_kmh: 0.5,
            confirm_length_m: 2000.0,
            confirm_seeds: vec![1, 2, 3],
            model: None,
            stop_at_first: false,
        }
    }
}

impl EnvelopeOptions {
    /// Checks the values (before any work).
    ///
    /// # Errors
    /// A threshold outside (0, 0.5); a speed ≤ 0, above [`MAX_SPEED_KMH`] or a maximum not
    /// above the minimum; a grid step, tolerance or length ≤ 0; more than [`MAX_GRID_POINTS`]
    /// grid speeds; no seed.
    pub fn check(&self) -> SimResult<()> {
        let t = self.threshold;
        if !(t.is_finite() && t > 0.0 && t < 0.5) {
            return Err(SimError::invalid(
                "threshold",
                format!("must be in (0, 0.5), got {t}"),
            ));
        }
        let lo = positive("min_speed_kmh", self.min_speed_kmh, "km/h")?;
        let hi = positive("max_speed_kmh", self.max_speed_kmh, "km/h")?;
        for (option, v) in [("min_speed_kmh", lo), ("max_speed_kmh", hi)] {
            if v > MAX_SPEED_KMH {
                return Err(SimError::invalid(
                    option,
                    format!("must be <= {MAX_SPEED_KMH} km/h, got {v} km/h"),
                ));
            }
        }
        if hi <= lo {
            return Err(SimError::invalid(
                "max_speed_kmh",
                format!("must be > the minimum speed {lo} km/h, got {hi} km/h"),
            ));
        }
        let step = positive("grid_step_kmh", self.grid_step_kmh, "km/h")?;
        if (hi - lo) / step + 1.0 > MAX_GRID_POINTS as f64 {
            return Err(SimError::invalid(
                "grid_step_kmh",
                format!(
                    "= {step} km/h gives more than {MAX_GRID_POINTS} speeds from {lo} to {hi} km/h"
                ),
            ));
        }
        positive("tolerance_kmh", self.tolerance_kmh, "km/h")?;
        positive("confirm_length_m", self.confirm_length_m, "m")?;
        if self.confirm_seeds.is_empty() {
            return Err(SimError::invalid(
                "confirm_seeds",
                "must hold at least one seed",
            ));
        }
        Ok(())
    }

    /// The coarse scan: min, min + step, ..., and max.
    pub fn grid_kmh(&self) -> Vec<f64> {
        let (lo, hi, step) = (self.min_speed_kmh, self.max_speed_kmh, self.grid_step_kmh);
        let mut v: Vec<f64> = (0..)
            .map(|i| lo + step * f64::from(i))
            .take_while(|&v| v < hi - 1e-9 * step)
            .take(MAX_GRID_POINTS)
            .collect();
        v.push(hi);
        v
    }
}

/// A tire set of the envelope.
#[derive(Clone, Debug, Serialize)]
pub struct EnvelopeTireSet {
    /// Label (S1..S12, C1..).
    pub label: String,
    /// Paper scenario number (null for custom sets).
    pub scenario: Option<usize>,
    /// Case description.
    pub name: String,
    /// Front tire name.
    pub front_tire: String,
    /// Rear tire name.
    pub rear_tire: String,
}

/// One evaluation of the spectral solution.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ScanPoint {
    /// Speed, km/h.
    pub speed_kmh: f64,
    /// The wheel with the largest lift-off probability.
    pub wheel: Wheel,
    /// Its probability Φ(−1/DLC).
    pub max_lift_off_probability: f64,
}

/// The time-domain confirmation at the speed of a cell.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Confirmation {
    /// Speed of the drives, km/h (the cell's speed; the minimum speed if none is safe).
    pub speed_kmh: f64,
    /// Road seeds (one drive each).
    pub seeds: Vec<u64>,
    /// Length of each drive, m.
    pub length_m: f64,
    /// Time step used, s: the settings' step, divided by the smallest whole number that keeps
    /// one step within one road sample at this speed.
    pub dt_s: f64,
    /// Simulated lift-off fraction per wheel (fraction of evaluated samples with zero load),
    /// mean over the seeds.
    pub lift_off_fraction: BTreeMap<Wheel, f64>,
    /// 95 % confidence half-width of that mean over the seeds (Student t; `None` for one
    /// seed). The seeds scatter more than the event count suggests: a rough stretch of road
    /// brings its lift-offs in clusters, and near the threshold the fraction grows like DLC¹⁰.
    pub lift_off_fraction_ci95: BTreeMap<Wheel, Option<f64>>,
    /// Simulated lift-off fraction per wheel and seed (in the order of `seeds`).
    pub lift_off_fraction_per_seed: BTreeMap<Wheel, Vec<f64>>,
    /// Lift-off events per wheel (contact lost after the settling time), summed over the
    /// seeds: the fraction rests on this many independent-ish excursions.
    pub lift_off_events: BTreeMap<Wheel, u64>,
    /// Simulated DLC per wheel, mean over the seeds.
    pub dlc: BTreeMap<Wheel, f64>,
    /// Evaluated samples (steps after settling) per wheel, summed over the seeds.
    pub evaluated_samples: u64,
    /// Samples with zero load expected from the threshold alone, threshold · evaluated samples.
    pub expected_samples_at_threshold: f64,
    /// Largest simulated lift-off fraction over the wheels.
    pub max_lift_off_fraction: f64,
}

/// The envelope of one tire set on one road class.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct EnvelopeCell {
    /// Tire set label.
    pub tire_set: String,
    /// Road class.
    pub class: Iso8608Class,
    /// The highest safe speed found, km/h: `None` if even the minimum speed exceeds the
    /// threshold; the maximum speed (with `capped`) if no speed up to it does.
    pub speed_kmh: Option<f64>,
    /// No speed up to the maximum exceeds the threshold.
    pub capped: bool,
    /// The lowest speed found to exceed the threshold, km/h (`None` if capped).
    pub unsafe_speed_kmh: Option<f64>,
    /// The wheel whose probability reaches the threshold (at `unsafe_speed_kmh`; when capped,
    /// the most probable wheel at the maximum speed).
    pub limiting_wheel: Wheel,
    /// Spectral DLC per wheel at `speed_kmh` (at the minimum speed if `speed_kmh` is `None`).
    pub spectral_dlc: BTreeMap<Wheel, f64>,
    /// Spectral lift-off probability Φ(−1/DLC) per wheel at the same speed.
    pub spectral_lift_off_probability: BTreeMap<Wheel, f64>,
    /// Some grid speed above the first unsafe one is safe again: the envelope is not a single
    /// interval of speeds (the speed reported is still the first crossing).
    pub non_monotonic: bool,
    /// The coarse scan, every grid speed.
    pub scan: Vec<ScanPoint>,
    /// The bisection's evaluations, in order.
    pub bisection: Vec<ScanPoint>,
    /// The time-domain confirmation.
    pub confirmation: Confirmation,
}

/// The safe-speed envelope: one cell per tire set and class (tire-set major).
#[derive(Clone, Debug, Serialize)]
pub struct Envelope {
    /// The options of the search.
    pub options: EnvelopeOptions,
    /// The solver and model settings.
    pub settings: DriveSettings,
    /// The tire sets, in order.
    pub tire_sets: Vec<EnvelopeTireSet>,
    /// The classes, in order.
    pub classes: Vec<Iso8608Class>,
    /// The cells: for each tire set, each class.
    pub cells: Vec<EnvelopeCell>,
    /// Spectral solutions evaluated in all.
    pub spectral_evaluations: usize,
    /// Time-domain steps integrated in all.
    pub confirm_steps: u64,
    /// Wall time, s.
    pub elapsed_s: f64,
    /// Worker threads.
    pub threads: usize,
}

impl Envelope {
    /// The cell of `tire_set` on `class`.
    pub fn cell(&self, tire_set: &str, class: Iso8608Class) -> Option<&EnvelopeCell> {
        self.cells
            .iter()
            .find(|c| c.tire_set == tire_set && c.class == class)
    }
}

/// The spectral values at one speed.
#[derive(Clone)]
struct Eval {
    speed_kmh: f64,
    dlc: BTreeMap<Wheel, f64>,
    probability: BTreeMap<Wheel, f64>,
}

impl Eval {
    fn from_summary(speed_kmh: f64, s: &DriveSummary) -> Eval {
        Eval {
            speed_kmh,
            dlc: Wheel::ALL.iter().map(|&w| (w, s.wheel(w).dlc)).collect(),
            probability: Wheel::ALL
                .iter()
                .map(|&w| (w, s.wheel(w).lift_off_fraction))
                .collect(),
        }
    }

    /// The most probable wheel (the first of equals, FL before FR) and its probability.
    fn max(&self) -> (Wheel, f64) {
        let mut best = (Wheel::FL, f64::NEG_INFINITY);
        for &w in &Wheel::ALL {
            let p = self.probability[&w];
            if p > best.1 {
                best = (w, p);
            }
        }
        best
    }

    fn point(&self) -> ScanPoint {
        let (wheel, p) = self.max();
        ScanPoint {
            speed_kmh: self.speed_kmh,
            wheel,
            max_lift_off_probability: p,
        }
    }
}

/// `settings` with the time step divided by the smallest whole number that keeps one step
/// within one road sample `dx_m` at `speed_kmh` (unchanged where the step fits already).
fn settings_at(settings: &DriveSettings, dx_m: f64, speed_kmh: f64) -> DriveSettings {
    // `clone`, not a copy: DriveSettings may stop being `Copy` as the model gains options.
    #[allow(clippy::clone_on_copy)]
    let mut s = settings.clone();
    let v = speed_kmh / 3.6;
    let dt = settings.dt_s;
    if dt.is_finite() && dt > 0.0 && dx_m > 0.0 && v * dt > dx_m {
        let mut k = (v * dt / dx_m).ceil();
        while v * (dt / k) > dx_m {
            k += 1.0;
        }
        s.dt_s = dt / k;
    }
    s
}

/// One tire set on one class: resolves drives and evaluates their spectral solution.
struct CellJob<'a> {
    case: &'a StudyCase,
    class: Iso8608Class,
    dx_m: f64,
    settings: &'a DriveSettings,
    options: &'a EnvelopeOptions,
    cancel: Option<&'a CancelToken>,
}

impl CellJob<'_> {
    fn drive(&self, speed_kmh: f64, seed: Option<u64>) -> SimResult<Drive> {
        let mut road = RoadSource::class(self.class);
        if let Some(seed) = seed {
            road = road.with_overrides(&RoadOverrides {
                seed: Some(seed),
                ..Default::default()
            })?;
        }
        let settings = settings_at(self.settings, self.dx_m, speed_kmh);
        let length = DriveLength::Meters(self.options.confirm_length_m);
        match &self.options.model {
            Some(rung) => Drive::with_model(
                self.case.case.clone(),
                road,
                speed_kmh,
                length,
                &settings,
                rung,
            ),
            None => Drive::new(self.case.case.clone(), road, speed_kmh, length, &settings),
        }
    }

    fn eval(&self, speed_kmh: f64) -> SimResult<Eval> {
        if self.cancel.is_some_and(CancelToken::is_cancelled) {
            return Err(SimError::Cancelled);
        }
        let summary = self.drive(speed_kmh, None)?.spectral().ok_or_else(|| {
            SimError::Inconsistent(format!(
                "no spectral solution for class {:?} at {speed_kmh} km/h",
                self.class
            ))
        })?;
        Ok(Eval::from_summary(speed_kmh, &summary))
    }

    /// The search: coarse scan, then bisection at the first crossing.
    fn search(&self) -> SimResult<Search> {
        let threshold = self.options.threshold;
        let unsafe_at = |e: &Eval| e.max().1 > threshold;
        let mut scan: Vec<Eval> = Vec::new();
        for v in self.options.grid_kmh() {
            let e = self.eval(v)?;
            let stop = self.options.stop_at_first && unsafe_at(&e);
            scan.push(e);
            if stop {
                break;
            }
        }
        let first = scan.iter().position(unsafe_at);
        let mut bisection = Vec::new();
        let (at, limit, capped) = match first {
            None => {
                let last = scan.last().expect("the grid holds the maximum").clone();
                (Some(last.clone()), last, true)
            }
            Some(0) => (None, scan[0].clone(), false),
            Some(i) => {
                let (mut lo, mut hi) = (scan[i - 1].clone(), scan[i].clone());
                while hi.speed_kmh - lo.speed_kmh > self.options.tolerance_kmh {
                    let mid = self.eval(0.5 * (lo.speed_kmh + hi.speed_kmh))?;
                    bisection.push(mid.point());
                    if unsafe_at(&mid) {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                (Some(lo), hi, false)
            }
        };
        let non_monotonic = first.is_some_and(|i| scan[i + 1..].iter().any(|e| !unsafe_at(e)));
        let spectral = at.clone().unwrap_or_else(|| scan[0].clone());
        Ok(Search {
            speed_kmh: at.map(|e| e.speed_kmh),
            capped,
            unsafe_speed_kmh: (!capped).then_some(limit.speed_kmh),
            limiting_wheel: limit.max().0,
            spectral,
            non_monotonic,
            scan: scan.iter().map(Eval::point).collect(),
            bisection,
        })
    }

    /// One confirmation drive at `speed_kmh` on road seed `seed`.
    fn confirm(&self, speed_kmh: f64, seed: u64) -> SimResult<SeedRun> {
        if self.cancel.is_some_and(CancelToken::is_cancelled) {
            return Err(SimError::Cancelled);
        }
        let drive = self.drive(speed_kmh, Some(seed))?;
        let profile = drive.profile()?;
        let dt = drive.settings.dt_s;
        let mut events = LiftOffEvents {
            settle_steps: (drive.settings.settle_s / dt).ceil().max(0.0) as u64,
            in_contact: [true; 4],
            events: [0; 4],
        };
        let out = drive.run(&profile, &mut events, self.cancel)?;
        if !out.completed() {
            return Err(SimError::Cancelled);
        }
        Ok(SeedRun {
            summary: out.summary,
            events: events.events,
            dt_s: dt,
            steps: out.steps_done,
        })
    }
}

/// What the search of one cell found.
struct Search {
    speed_kmh: Option<f64>,
    capped: bool,
    unsafe_speed_kmh: Option<f64>,
    limiting_wheel: Wheel,
    spectral: Eval,
    non_monotonic: bool,
    scan: Vec<ScanPoint>,
    bisection: Vec<ScanPoint>,
}

/// One confirmation drive's result.
struct SeedRun {
    summary: DriveSummary,
    events: [u64; 4],
    dt_s: f64,
    steps: u64,
}

/// Counts the losses of contact (in contact at one step, not at the next) after settling.
struct LiftOffEvents {
    settle_steps: u64,
    in_contact: [bool; 4],
    events: [u64; 4],
}

impl Observer for LiftOffEvents {
    #[inline]
    fn observe(&mut self, s: &StepSample) -> Result<Flow, ObserverError> {
        for w in Wheel::ALL {
            let c = s.wheels[w].in_contact;
            let i = w.index();
            if s.step > self.settle_steps && self.in_contact[i] && !c {
                self.events[i] += 1;
            }
            self.in_contact[i] = c;
        }
        Ok(Flow::Continue)
    }
}

/// The safe-speed envelope of `cases` on `classes` (see the module documentation). Cells run
/// in parallel (rayon); every tire set drives the same road realisations at a given speed
/// (common random numbers). `cancel` is looked at between evaluations and inside drives.
///
/// # Errors
/// Invalid options (see [`EnvelopeOptions::check`]); no tire set or class, duplicate labels;
/// a drive the settings refuse at the minimum or maximum speed; [`SimError::Cancelled`].
pub fn envelope(
    cases: &[StudyCase],
    classes: &[Iso8608Class],
    settings: &DriveSettings,
    options: &EnvelopeOptions,
    cancel: Option<&CancelToken>,
) -> SimResult<Envelope> {
    envelope_with_progress(cases, classes, settings, options, cancel, None)
}

/// [`envelope`], calling `on_progress(done, total)` from any thread after each cell's search
/// and each confirmation drive (`total` = cells × (1 + seeds)).
///
/// # Errors
/// As [`envelope`].
pub fn envelope_with_progress(
    cases: &[StudyCase],
    classes: &[Iso8608Class],
    settings: &DriveSettings,
    options: &EnvelopeOptions,
    cancel: Option<&CancelToken>,
    on_progress: Option<&(dyn Fn(usize, usize) + Sync)>,
) -> SimResult<Envelope> {
    let start = Instant::now();
    let cells = envelope_cells(cases, classes, settings, options, None, cancel, on_progress)?;
    Ok(assemble_envelope(
        cases,
        classes,
        settings,
        options,
        cells,
        start.elapsed().as_secs_f64(),
        rayon::current_num_threads(),
    ))
}

/// One cell of an envelope computed on its own ([`envelope_cells`]): its index in the
/// envelope's cell order (tire-set major), the cell, and the time-domain steps of its
/// confirmation drives.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ComputedCell {
    /// Index of the cell: tire set index × classes + class index.
    pub index: usize,
    /// The cell.
    pub cell: EnvelopeCell,
    /// Time-domain steps integrated by its confirmation drives.
    pub confirm_steps: u64,
}

/// The cells of [`envelope_with_progress`] at `only` (indices in tire-set-major order; `None`:
/// every cell), by the same code: a cell's result does not depend on which other cells are
/// computed with it, so cells computed apart (cluster shards) and put together by
/// [`assemble_envelope`] give the envelope of one call bit for bit. Every cell's drives are
/// still checked at both ends of the speed range before any work.
///
/// # Errors
/// As [`envelope`]; an index out of range.
pub fn envelope_cells(
    cases: &[StudyCase],
    classes: &[Iso8608Class],
    settings: &DriveSettings,
    options: &EnvelopeOptions,
    only: Option<&[usize]>,
    cancel: Option<&CancelToken>,
    on_progress: Option<&(dyn Fn(usize, usize) + Sync)>,
) -> SimResult<Vec<ComputedCell>> {
    options.check()?;
    if cases.is_empty() {
        return Err(SimError::invalid(
            "scenarios",
            "must select at least one tire set",
        ));
    }
    if classes.is_empty() {
        return Err(SimError::invalid(
            "classes",
            "must select at least one road class",
        ));
    }
    for (i, c) in cases.iter().enumerate() {
        if cases[..i].iter().any(|o| o.label == c.label) {
            return Err(SimError::Inconsistent(format!(
                "two tire sets share the label `{}`",
                c.label
            )));
        }
    }
    let jobs: Vec<CellJob> = cases
        .iter()
        .flat_map(|case| {
            classes.iter().map(move |&class| CellJob {
                case,
                class,
                dx_m: RoadSpec::class_preset(class).dx_m,
                settings,
                options,
                cancel,
            })
        })
        .collect();
    // Bad input fails before any work: every drive resolves at both ends of the range (the
    // time step as given at the minimum speed, divided where needed above).
    if let Some(rung) = &options.model {
        rung.check()?;
    }
    for j in &jobs {
        j.drive(options.min_speed_kmh, None)?;
        j.drive(options.max_speed_kmh, None)?;
    }
    let chosen: Vec<usize> = match only {
        None => (0..jobs.len()).collect(),
        Some(v) => {
            if let Some(&i) = v.iter().find(|&&i| i >= jobs.len()) {
                return Err(SimError::Inconsistent(format!(
                    "envelope cell {i} is out of range (the envelope has {} cells)",
                    jobs.len()
                )));
            }
            v.to_vec()
        }
    };
    let jobs: Vec<&CellJob> = chosen.iter().map(|&i| &jobs[i]).collect();
    let seeds = &options.confirm_seeds;
    let total = jobs.len() * (1 + seeds.len());
    let done = std::sync::atomic::AtomicUsize::new(0);
    let tick = || {
        let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        if let Some(f) = on_progress {
            f(n, total);
        }
    };
    let searches: Vec<Search> = jobs
        .par_iter()
        .map(|j| {
            let s = j.search();
            tick();
            s
        })
        .collect::<SimResult<_>>()?;
    let confirm_speed = |s: &Search| s.speed_kmh.unwrap_or(options.min_speed_kmh);
    let runs: Vec<SeedRun> = (0..jobs.len() * seeds.len())
        .into_par_iter()
        .map(|k| {
            let (ci, si) = (k / seeds.len(), k % seeds.len());
            let r = jobs[ci].confirm(confirm_speed(&searches[ci]), seeds[si]);
            tick();
            r
        })
        .collect::<SimResult<_>>()?;
    let cells = jobs
        .iter()
        .zip(searches)
        .enumerate()
        .map(|(ci, (job, search))| {
            let runs = &runs[ci * seeds.len()..(ci + 1) * seeds.len()];
            let confirm_steps = runs.iter().map(|r| r.steps).sum::<u64>();
            let n = runs.len() as f64;
            let per_seed: BTreeMap<Wheel, Vec<f64>> = Wheel::ALL
                .iter()
                .map(|&w| {
                    let v = runs
                        .iter()
                        .map(|r| r.summary.wheel(w).lift_off_fraction)
                        .collect();
                    (w, v)
                })
                .collect();
            let mean = |f: &dyn Fn(&SeedRun) -> f64| runs.iter().map(f).sum::<f64>() / n;
            let lift_off_fraction: BTreeMap<Wheel, f64> = Wheel::ALL
                .iter()
                .map(|&w| (w, per_seed[&w].iter().sum::<f64>() / n))
                .collect();
            let evaluated_samples: u64 = runs
                .iter()
                .map(|r| (r.summary.evaluated_duration_s / r.dt_s).round() as u64)
                .sum();
            let confirmation = Confirmation {
                speed_kmh: confirm_speed(&search),
                seeds: seeds.clone(),
                length_m: options.confirm_length_m,
                dt_s: runs[0].dt_s,
                max_lift_off_fraction: lift_off_fraction.values().copied().fold(0.0, f64::max),
                lift_off_fraction,
                lift_off_fraction_ci95: per_seed
                    .iter()
                    .map(|(&w, v)| {
                        let ci = mean_ci95(v).1;
                        (w, ci.is_finite().then_some(ci))
                    })
                    .collect(),
                lift_off_fraction_per_seed: per_seed,
                lift_off_events: Wheel::ALL
                    .iter()
                    .map(|&w| (w, runs.iter().map(|r| r.events[w.index()]).sum()))
                    .collect(),
                dlc: Wheel::ALL
                    .iter()
                    .map(|&w| (w, mean(&|r: &SeedRun| r.summary.wheel(w).dlc)))
                    .collect(),
                evaluated_samples,
                expected_samples_at_threshold: options.threshold * evaluated_samples as f64,
            };
            let cell = EnvelopeCell {
                tire_set: job.case.label.clone(),
                class: job.class,
                speed_kmh: search.speed_kmh,
                capped: search.capped,
                unsafe_speed_kmh: search.unsafe_speed_kmh,
                limiting_wheel: search.limiting_wheel,
                spectral_dlc: search.spectral.dlc,
                spectral_lift_off_probability: search.spectral.probability,
                non_monotonic: search.non_monotonic,
                scan: search.scan,
                bisection: search.bisection,
                confirmation,
            };
            ComputedCell {
                index: chosen[ci],
                cell,
                confirm_steps,
            }
        })
        .collect();
    Ok(cells)
}

/// The envelope from its cells ([`envelope_cells`], every cell once, in any order), with the
/// wall time and threads to report.
pub fn assemble_envelope(
    cases: &[StudyCase],
    classes: &[Iso8608Class],
    settings: &DriveSettings,
    options: &EnvelopeOptions,
    mut cells: Vec<ComputedCell>,
    elapsed_s: f64,
    threads: usize,
) -> Envelope {
    cells.sort_by_key(|c| c.index);
    let spectral_evaluations = cells
        .iter()
        .map(|c| c.cell.scan.len() + c.cell.bisection.len())
        .sum();
    let confirm_steps = cells.iter().map(|c| c.confirm_steps).sum();
    let cells = cells.into_iter().map(|c| c.cell).collect();
    #[allow(clippy::clone_on_copy)]
    let settings = settings.clone();
    Envelope {
        options: options.clone(),
        settings,
        tire_sets: cases
            .iter()
            .map(|c| EnvelopeTireSet {
                label: c.label.clone(),
                scenario: c.case.scenario,
                name: c.case.name.clone(),
                front_tire: c.case.vehicle.tires.front.name.clone(),
                rear_tire: c.case.vehicle.tires.rear.name.clone(),
            })
            .collect(),
        classes: classes.to_vec(),
        cells,
        spectral_evaluations,
        confirm_steps,
        elapsed_s,
        threads,
    }
}

/// The envelope as a line chart: safe speed against the road class (x ticks A, B, ... in the
/// envelope's order), one series per tire set. A capped cell is drawn at the maximum speed; a
/// cell with no safe speed is left out of its series.
pub fn envelope_plot(envelope: &Envelope) -> LineChart {
    let series = envelope
        .tire_sets
        .iter()
        .enumerate()
        .map(|(i, t)| Series {
            label: t.label.clone(),
            points: envelope
                .classes
                .iter()
                .enumerate()
                .filter_map(|(k, &class)| {
                    let cell = envelope.cell(&t.label, class)?;
                    cell.speed_kmh.map(|v| ((k + 1) as f64, v))
                })
                .collect(),
            dashed: t.scenario.is_none(),
            color: i,
            marker: crate::plot::chart::Marker::nth(i),
            y_err: Vec::new(),
        })
        .collect();
    let o = &envelope.options;
    LineChart {
        title: format!(
            "Safe-speed envelope: highest speed with every wheel's lift-off probability below {:e}",
            o.threshold
        ),
        caption: format!(
            "spectral Gaussian estimate Φ(−1/DLC) of the linear model; points at {} km/h never exceed it; a class without a point exceeds it even at {} km/h; dashed = custom sets",
            o.max_speed_kmh, o.min_speed_kmh
        ),
        x_label: "ISO 8608 road class".into(),
        y_label: "safe speed [km/h]".into(),
        series,
        x_ticks: Some(
            envelope
                .classes
                .iter()
                .map(|c| c.letter().to_string())
                .collect(),
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Case;

    fn set(n: i64) -> StudyCase {
        StudyCase {
            label: format!("S{n}"),
            case: Case::paper_scenario(n).unwrap(),
        }
    }

    fn quick() -> EnvelopeOptions {
        EnvelopeOptions {
            confirm_length_m: 300.0,
            confirm_seeds: vec![1],
            ..Default::default()
        }
    }

    fn max_probability(case: &StudyCase, class: Iso8608Class, speed_kmh: f64) -> f64 {
        let settings = DriveSettings::default();
        let job = CellJob {
            case,
            class,
            dx_m: RoadSpec::class_preset(class).dx_m,
            settings: &settings,
            options: &quick(),
            cancel: None,
        };
        job.eval(speed_kmh).unwrap().max().1
    }

    #[test]
    fn the_speed_found_brackets_the_threshold() {
        let o = quick();
        let case = set(1);
        let e = envelope(
            std::slice::from_ref(&case),
            &[Iso8608Class::C],
            &DriveSettings::default(),
            &o,
            None,
        )
        .unwrap();
        let cell = e.cell("S1", Iso8608Class::C).unwrap();
        let v = cell.speed_kmh.expect("class C is safe at 10 km/h");
        assert!(
            !cell.capped && v > o.min_speed_kmh && v < o.max_speed_kmh,
            "{v}"
        );
        let below = max_probability(&case, Iso8608Class::C, v);
        let above = max_probability(&case, Iso8608Class::C, v + o.tolerance_kmh);
        assert!(below <= o.threshold, "{below} at {v} km/h");
        assert!(
            above > o.threshold,
            "{above} at {} km/h",
            v + o.tolerance_kmh
        );
        let reported = cell.spectral_lift_off_probability[&cell.limiting_wheel];
        assert_eq!(reported, below);
        let unsafe_v = cell.unsafe_speed_kmh.unwrap();
        assert!(unsafe_v > v && unsafe_v - v <= o.tolerance_kmh);
        // The confirmation ran at that speed and says what it rests on.
        let c = &cell.confirmation;
        assert_eq!(c.speed_kmh, v);
        assert!(c.evaluated_samples > 10_000, "{}", c.evaluated_samples);
        assert!(
            c.max_lift_off_fraction < 0.05,
            "{}",
            c.max_lift_off_fraction
        );
        assert!((c.expected_samples_at_threshold - 1e-3 * c.evaluated_samples as f64).abs() < 1e-9);
    }

    #[test]
    fn a_stiffer_front_tire_is_not_safe_faster_and_a_smoother_road_is() {
        let o = quick();
        let e = envelope(
            &[set(4), set(9)],
            &[Iso8608Class::A, Iso8608Class::C],
            &DriveSettings::default(),
            &o,
            None,
        )
        .unwrap();
        let v = |s: &str, c| e.cell(s, c).unwrap().speed_kmh.unwrap();
        assert!(
            v("S4", Iso8608Class::C) <= v("S9", Iso8608Class::C),
            "S4 {} vs S9 {}",
            v("S4", Iso8608Class::C),
            v("S9", Iso8608Class::C)
        );
        for s in ["S4", "S9"] {
            assert!(v(s, Iso8608Class::A) >= v(s, Iso8608Class::C), "{s}");
        }
        assert_eq!(e.cells.len(), 4);
        assert_eq!(e.cells[0].tire_set, "S4");
        assert_eq!(e.cells[1].class, Iso8608Class::C);
        let json = serde_json::to_value(&e).unwrap();
        assert!(json["cells"][0]["confirmation"]["lift_off_fraction"]["fl"].is_number());
        let plot = envelope_plot(&e);
        assert_eq!(plot.series.len(), 2);
        assert_eq!(plot.x_ticks.as_deref(), Some(&["A".into(), "C".into()][..]));
    }

    #[test]
    fn bad_options_are_refused_in_one_line() {
        let bad = |f: &dyn Fn(&mut EnvelopeOptions)| {
            let mut o = EnvelopeOptions::default();
            f(&mut o);
            o.check().unwrap_err().to_string()
        };
        assert_eq!(
            bad(&|o| o.threshold = 2.0),
            "threshold must be in (0, 0.5), got 2"
        );
        assert_eq!(
            bad(&|o| o.threshold = 0.0),
            "threshold must be in (0, 0.5), got 0"
        );
        assert!(bad(&|o| o.threshold = f64::NAN).starts_with("threshold "));
        assert_eq!(
            bad(&|o| o.min_speed_kmh = -1.0),
            "min_speed_kmh must be > 0 km/h, got -1 km/h"
        );
        assert_eq!(
            bad(&|o| o.max_speed_kmh = 5.0),
            "max_speed_kmh must be > the minimum speed 10 km/h, got 5 km/h"
        );
        assert!(bad(&|o| o.max_speed_kmh = 2000.0).contains("<= 1000 km/h"));
        assert!(bad(&|o| o.tolerance_kmh = 0.0).starts_with("tolerance_kmh must be > 0"));
        assert!(bad(&|o| o.grid_step_kmh = 1e-6).starts_with("grid_step_kmh "));
        assert!(bad(&|o| o.confirm_length_m = 0.0).starts_with("confirm_length_m "));
        assert_eq!(
            bad(&|o| o.confirm_seeds.clear()),
            "confirm_seeds must hold at least one seed"
        );
        assert!(!bad(&|o| o.threshold = 0.7).contains('\n'));
        // Empty lists and a confirmation drive too short to evaluate fail before any work.
        let s = DriveSettings::default();
        let o = EnvelopeOptions::default();
        assert!(envelope(&[], &[Iso8608Class::C], &s, &o, None).is_err());
        assert!(envelope(&[set(1)], &[], &s, &o, None).is_err());
        let short = EnvelopeOptions {
            confirm_length_m: 100.0,
            ..Default::default()
        };
        let e = envelope(&[set(1)], &[Iso8608Class::C], &s, &short, None).unwrap_err();
        assert!(e.to_string().contains("nothing to evaluate"), "{e}");
    }

    #[test]
    fn the_grid_ends_at_the_maximum_and_fast_drives_get_a_finer_step() {
        let o = EnvelopeOptions::default();
        let g = o.grid_kmh();
        assert_eq!(g.first(), Some(&10.0));
        assert_eq!(g.last(), Some(&250.0));
        assert_eq!(g.len(), 25);
        let odd = EnvelopeOptions {
            max_speed_kmh: 255.0,
            ..Default::default()
        };
        assert_eq!(odd.grid_kmh().len(), 26);
        let s = DriveSettings::default();
        assert_eq!(settings_at(&s, 0.05, 100.0).dt_s, 1e-3);
        let fast = settings_at(&s, 0.05, 250.0);
        assert_eq!(fast.dt_s, 5e-4);
        assert!(250.0 / 3.6 * fast.dt_s <= 0.05);
    }

    #[test]
    fn a_cancelled_token_stops_the_search() {
        let token = CancelToken::new();
        token.cancel();
        let e = envelope(
            &[set(1)],
            &[Iso8608Class::C],
            &DriveSettings::default(),
            &quick(),
            Some(&token),
        )
        .unwrap_err();
        assert!(matches!(e, SimError::Cancelled), "{e}");
    }
}
