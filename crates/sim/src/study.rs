//! Studies: the tire-set sweep of `ridesim compare` as a library call. Cases × roads × speeds ×
//! seeds, where every tire set (and every speed) drives the very same road realisations
//! (common random numbers), run in parallel; the result holds every run and the aggregates over
//! seeds (mean and Student-t 95 % confidence half-width per metric), which the report renders.

use crate::CancelToken;
use crate::case::{Case, select_cases};
use crate::drive::{Drive, DriveLength, DriveSettings, NoObserver};
use crate::error::{SimError, SimResult, positive};
use crate::ladder::{HEADLINE_MODEL, ModelRung, builtin_models};
use crate::record::RecordingOptions;
use crate::road_source::RoadSource;
use crate::stats::mean_ci95;
use rayon::prelude::*;
use ridesim_model::Wheel;
use ridesim_road::{Iso8608Class, RoadSpec, TwoTrackProfile};
use ridesim_solver::DriveSummary;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// Largest number of runs one study accepts (each run's plan is resolved before any work).
pub const MAX_RUNS: usize = 1_000_000;

/// A tire set of a study: a label (`S1`..`S12` for the paper's scenarios, `C1`.. for custom
/// sets) and the case.
#[derive(Clone, Debug)]
pub struct StudyCase {
    /// Label used in tables, plots and file names.
    pub label: String,
    /// The vehicle with its tires.
    pub case: Case,
}

/// A road of a study.
#[derive(Clone, Debug)]
pub struct StudyRoad {
    /// Label (`class C`, or the file's stem); unique within the study.
    pub label: String,
    /// What is driven.
    pub source: RoadSource,
}

impl StudyRoad {
    /// The ISO 8608 class preset, labelled `class X`.
    pub fn class(class: Iso8608Class) -> StudyRoad {
        StudyRoad {
            label: format!("class {class:?}"),
            source: RoadSource::class(class),
        }
    }
}

/// A sweep: every model form with every case on every road at every speed with every seed.
#[derive(Clone, Debug)]
pub struct Study {
    /// The model forms (ladder rungs); every rung drives the same road realisations.
    pub models: Vec<ModelRung>,
    /// The tire sets.
    pub cases: Vec<StudyCase>,
    /// The roads.
    pub roads: Vec<StudyRoad>,
    /// Speeds, km/h.
    pub speeds_kmh: Vec<f64>,
    /// Road realisation seeds; they replace the seed of every generator (road files too). A
    /// profile road is one realisation and is driven once, whatever the seeds.
    pub seeds: Vec<u64>,
    /// Drive length of each run on a generated road of free length, m (a road file or
    /// profile is driven over its whole length).
    pub length_m: f64,
    /// Solver settings of every run (each rung sets the model form).
    pub settings: DriveSettings,
}

impl Study {
    /// The main job: the paper's 12 tire sets on ISO classes A–E at 50, 80 and 110 km/h, seeds
    /// 1, 2, 3, 2000 m per run, default solver settings, every rung of the model ladder.
    pub fn paper_default() -> Study {
        let cases = select_cases(&[], None, None, true)
            .expect("the built-in scenarios are valid")
            .into_iter()
            .map(|c| StudyCase {
                label: format!("S{}", c.scenario.unwrap_or(0)),
                case: c,
            })
            .collect();
        Study {
            models: builtin_models(),
            cases,
            roads: [
                Iso8608Class::A,
                Iso8608Class::B,
                Iso8608Class::C,
                Iso8608Class::D,
                Iso8608Class::E,
            ]
            .into_iter()
            .map(StudyRoad::class)
            .collect(),
            speeds_kmh: vec![50.0, 80.0, 110.0],
            seeds: vec![1, 2, 3],
            length_m: 2000.0,
            settings: DriveSettings::default(),
        }
    }

    /// Number of runs.
    pub fn run_count(&self) -> usize {
        let per_seeded = self.speeds_kmh.len() * self.seeds.len();
        let per_profile = self.speeds_kmh.len();
        self.models.len()
            * self.cases.len()
            * self
                .roads
                .iter()
                .map(|r| {
                    if r.source.has_seed() {
                        per_seeded
                    } else {
                        per_profile
                    }
                })
                .sum::<usize>()
    }

    /// Checks the lists and values (before any work).
    ///
    /// # Errors
    /// Empty lists, a speed or length ≤ 0, duplicate labels, too many runs.
    pub fn check(&self) -> SimResult<()> {
        if self.models.is_empty() {
            return Err(SimError::invalid(
                "models",
                "must select at least one model",
            ));
        }
        for (i, m) in self.models.iter().enumerate() {
            m.check()?;
            if self.models[..i].iter().any(|o| o.name == m.name) {
                return Err(SimError::invalid(
                    "models",
                    format!("lists the model `{}` twice", m.name),
                ));
            }
        }
        if self.cases.is_empty() {
            return Err(SimError::invalid(
                "scenarios",
                "must select at least one tire set",
            ));
        }
        if self.roads.is_empty() {
            return Err(SimError::invalid(
                "classes",
                "must select at least one road",
            ));
        }
        if self.speeds_kmh.is_empty() {
            return Err(SimError::invalid(
                "speeds_kmh",
                "must select at least one speed",
            ));
        }
        if self.seeds.is_empty() {
            return Err(SimError::invalid("seeds", "must select at least one seed"));
        }
        for &v in &self.speeds_kmh {
            if !(v.is_finite() && v > 0.0) {
                return Err(SimError::invalid(
                    "speeds_kmh",
                    format!("must be > 0 km/h, got {v} km/h"),
                ));
            }
        }
        positive("length_m", self.length_m, "m")?;
        for (i, r) in self.roads.iter().enumerate() {
            if self.roads[..i].iter().any(|o| o.label == r.label) {
                return Err(SimError::Inconsistent(format!(
                    "two roads share the label `{}`",
                    r.label
                )));
            }
        }
        for (i, c) in self.cases.iter().enumerate() {
            if self.cases[..i].iter().any(|o| o.label == c.label) {
                return Err(SimError::Inconsistent(format!(
                    "two tire sets share the label `{}`",
                    c.label
                )));
            }
        }
        let n = self.run_count();
        if n > MAX_RUNS {
            return Err(SimError::Inconsistent(format!(
                "the study has {n} runs, more than the {MAX_RUNS} one study accepts: split it"
            )));
        }
        Ok(())
    }

    /// Resolves every run (in case, road, speed, seed order), so bad input fails before any work.
    ///
    /// # Errors
    /// As [`Study::check`] and [`Drive::new`].
    pub fn plan(&self) -> SimResult<Vec<StudyRun>> {
        self.check()?;
        let mut jobs = Vec::with_capacity(self.run_count());
        for (mi, rung) in self.models.iter().enumerate() {
            for (ci, c) in self.cases.iter().enumerate() {
                for (ri, road) in self.roads.iter().enumerate() {
                    for (si, &speed) in self.speeds_kmh.iter().enumerate() {
                        let seeds: Vec<Option<u64>> = if road.source.has_seed() {
                            self.seeds.iter().map(|&s| Some(s)).collect()
                        } else {
                            vec![None]
                        };
                        for seed in seeds {
                            let (source, length) = match (&road.source, seed) {
                                (RoadSource::Generator { spec, fixed_length }, Some(seed)) => {
                                    let mut spec = spec.clone();
                                    spec.seed = seed;
                                    let length = if *fixed_length {
                                        DriveLength::Default
                                    } else {
                                        DriveLength::Meters(self.length_m)
                                    };
                                    (
                                        RoadSource::Generator {
                                            spec,
                                            fixed_length: *fixed_length,
                                        },
                                        length,
                                    )
                                }
                                (source, _) => (source.clone(), DriveLength::Default),
                            };
                            let drive = Drive::with_model(
                                c.case.clone(),
                                source,
                                speed,
                                length,
                                &self.settings,
                                rung,
                            )?;
                            jobs.push(StudyRun {
                                model: mi,
                                case: ci,
                                road: ri,
                                speed: si,
                                seed,
                                drive,
                            });
                        }
                    }
                }
            }
        }
        Ok(jobs)
    }

    /// The ISO 8608 class presets among the study's roads (generators of free length with a
    /// class): the roads a safe-speed envelope is computed for.
    pub fn class_roads(&self) -> Vec<Iso8608Class> {
        self.roads
            .iter()
            .filter_map(|r| match &r.source {
                RoadSource::Generator {
                    spec,
                    fixed_length: false,
                } if *spec == RoadSpec::class_preset(spec.class?) => spec.class,
                _ => None,
            })
            .collect()
    }

    /// The safe-speed envelope of the study's tire sets on its class roads in the headline
    /// model (threshold 1e-3; a 20 km/h scan that stops at the first unsafe speed, then bisection
    /// to 0.5 km/h; confirmation drives of the study's length on its seeds). `None` without class roads.
    ///
    /// # Errors
    /// As [`crate::envelope::envelope`].
    pub fn envelope(
        &self,
        cancel: Option<&CancelToken>,
    ) -> SimResult<Option<crate::envelope::Envelope>> {
        let classes = self.class_roads();
        if classes.is_empty() {
            return Ok(None);
        }
        let defaults = crate::envelope::EnvelopeOptions::default();
        // Confirmation drives as long as the study's, but long enough to evaluate at the
        // highest speed searched (settling time + 2 s).
        let shortest_m = defaults.max_speed_kmh / 3.6 * (self.settings.settle_s + 2.0);
        let options = crate::envelope::EnvelopeOptions {
            confirm_length_m: self.length_m.max(shortest_m),
            confirm_seeds: self.seeds.clone(),
            model: self
                .models
                .iter()
                .find(|m| m.name == self.headline_model())
                .cloned(),
            stop_at_first: true,
            grid_step_kmh: 20.0,
            ..defaults
        };
        crate::envelope::envelope(&self.cases, &classes, &self.settings, &options, cancel).map(Some)
    }

    /// The rung a report headlines: [`HEADLINE_MODEL`] if the study has it, else the first.
    pub fn headline_model(&self) -> &str {
        self.models
            .iter()
            .find(|m| m.name == HEADLINE_MODEL)
            .or(self.models.first())
            .map_or(HEADLINE_MODEL, |m| m.name.as_str())
    }

    /// Runs the study.
    ///
    /// # Errors
    /// As [`Study::plan`]; a failed run; [`SimError::Cancelled`] when `options.cancel` is
    /// cancelled.
    pub fn run(&self, options: &StudyOptions) -> SimResult<StudyResult> {
        let start = Instant::now();
        let jobs = self.plan()?;
        let cancelled = || options.cancel.is_some_and(CancelToken::is_cancelled);
        // Common random numbers: one profile per distinct road, shared by every tire set and speed.
        #[derive(PartialEq)]
        enum Key {
            Spec(RoadSpec),
            Road(usize),
        }
        let mut profiles: Vec<(Key, Arc<TwoTrackProfile>, String)> = Vec::new();
        let mut job_profile = Vec::with_capacity(jobs.len());
        for j in &jobs {
            let key = match j.drive.road.spec() {
                Some(s) => Key::Spec(s.clone()),
                None => Key::Road(j.road),
            };
            let idx = match profiles.iter().position(|(k, _, _)| *k == key) {
                Some(i) => i,
                None => {
                    if cancelled() {
                        return Err(SimError::Cancelled);
                    }
                    let p = j.drive.profile()?;
                    let digest = fnv1a(&p);
                    profiles.push((key, p, digest));
                    profiles.len() - 1
                }
            };
            job_profile.push(idx);
        }
        // The spectral expectation does not depend on the seed: one per (tire set, road, speed).
        // `first_job[k]` is the first job of spectral key k, the one that computes it.
        let mut spectral_keys: Vec<(usize, usize, usize, usize)> = Vec::new();
        let mut first_job = Vec::new();
        let mut job_spectral = Vec::with_capacity(jobs.len());
        for (i, j) in jobs.iter().enumerate() {
            let key = (j.model, j.case, j.road, j.speed);
            let idx = spectral_keys
                .iter()
                .position(|k| *k == key)
                .unwrap_or_else(|| {
                    spectral_keys.push(key);
                    first_job.push(i);
                    spectral_keys.len() - 1
                });
            job_spectral.push(idx);
        }
        let spectral: Vec<Option<DriveSummary>> = if options.serial {
            first_job
                .iter()
                .map(|&i| jobs[i].drive.spectral())
                .collect()
        } else {
            first_job
                .par_iter()
                .map(|&i| jobs[i].drive.spectral())
                .collect()
        };
        let done = std::sync::atomic::AtomicUsize::new(0);
        let total = jobs.len();
        let run_one = |i: usize| -> SimResult<RunRow> {
            if cancelled() {
                return Err(SimError::Cancelled);
            }
            let j = &jobs[i];
            let (_, profile, digest) = &profiles[job_profile[i]];
            let case = &self.cases[j.case];
            let road = &self.roads[j.road].label;
            let speed_kmh = self.speeds_kmh[j.speed];
            let model = &self.models[j.model].name;
            let outcome = match options.record_dir {
                None => j.drive.run(profile, &mut NoObserver, options.cancel)?,
                Some(dir) => {
                    let rec = RecordingOptions {
                        path: record_path(dir, model, &case.label, road, speed_kmh, j.seed),
                        ..Default::default()
                    };
                    j.drive
                        .run_recorded(profile, &rec, &mut NoObserver, options.cancel)?
                }
            };
            if !outcome.completed() {
                return Err(SimError::Cancelled);
            }
            let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            if let Some(f) = options.on_run {
                f(n, total);
            }
            let spectral = spectral[job_spectral[i]].clone();
            let flags = run_flags(&outcome.summary, spectral.as_ref());
            Ok(RunRow {
                model: model.clone(),
                scenario: case.case.scenario,
                tire_set: case.label.clone(),
                name: case.case.name.clone(),
                front_tire: case.case.vehicle.tires.front.name.clone(),
                rear_tire: case.case.vehicle.tires.rear.name.clone(),
                road: road.clone(),
                speed_kmh,
                seed: j.seed,
                road_digest: digest.clone(),
                simulated: outcome.summary,
                spectral,
                flags,
            })
        };
        let threads = if options.serial {
            1
        } else {
            rayon::current_num_threads()
        };
        let runs: Vec<RunRow> = if options.serial {
            (0..jobs.len()).map(run_one).collect::<SimResult<_>>()?
        } else {
            (0..jobs.len())
                .into_par_iter()
                .map(run_one)
                .collect::<SimResult<_>>()?
        };
        let aggregates = aggregate(&runs);
        Ok(StudyResult {
            runs,
            aggregates,
            elapsed_s: start.elapsed().as_secs_f64(),
            threads,
        })
    }
}

/// How to run a study.
#[derive(Clone, Copy, Default)]
pub struct StudyOptions<'a> {
    /// One thread (results are identical; for checking and profiling).
    pub serial: bool,
    /// Also record one MCAP file per run into this folder.
    pub record_dir: Option<&'a Path>,
    /// Stops the study (then [`SimError::Cancelled`]).
    pub cancel: Option<&'a CancelToken>,
    /// Called after each finished run with (runs done, runs in all), from any thread.
    pub on_run: Option<&'a (dyn Fn(usize, usize) + Sync)>,
}

/// One resolved run of a study.
#[derive(Clone, Debug)]
pub struct StudyRun {
    /// Index into [`Study::models`].
    pub model: usize,
    /// Index into [`Study::cases`].
    pub case: usize,
    /// Index into [`Study::roads`].
    pub road: usize,
    /// Index into [`Study::speeds_kmh`].
    pub speed: usize,
    /// The seed (`None` for a profile road).
    pub seed: Option<u64>,
    /// The drive.
    pub drive: Drive,
}

/// One run's result row.
#[derive(Serialize, Clone, Debug)]
pub struct RunRow {
    /// Model form (ladder rung) name.
    pub model: String,
    /// Paper scenario number (null for custom sets).
    pub scenario: Option<usize>,
    /// Tire set label (S1..S12 or C1..).
    pub tire_set: String,
    /// Case description.
    pub name: String,
    /// Front tire.
    pub front_tire: String,
    /// Rear tire.
    pub rear_tire: String,
    /// Road label (class letter or file).
    pub road: String,
    /// Speed, km/h.
    pub speed_kmh: f64,
    /// Road seed (null for a profile road).
    pub seed: Option<u64>,
    /// FNV-1a digest of the road profile driven (identical for every tire set: common random numbers).
    pub road_digest: String,
    /// Simulated statistics.
    pub simulated: DriveSummary,
    /// Frequency-domain expectation (linear model; null for a profile that could not be fitted).
    pub spectral: Option<DriveSummary>,
    /// Validity flags ([`run_flags`]): empty when the run is inside what the model represents.
    pub flags: Vec<String>,
}

/// Aggregated row: mean and CI over seeds for one (model, tire set, road, speed).
#[derive(Serialize, Clone, Debug)]
pub struct AggRow {
    /// Model form name.
    pub model: String,
    /// Tire set label.
    pub tire_set: String,
    /// Paper scenario (null for custom).
    pub scenario: Option<usize>,
    /// Road label.
    pub road: String,
    /// Speed, km/h.
    pub speed_kmh: f64,
    /// Number of seeds.
    pub seeds: usize,
    /// Mean per metric.
    pub mean: BTreeMap<String, f64>,
    /// 95 % confidence half-width of the mean per metric (Student t over seeds).
    pub ci95: BTreeMap<String, f64>,
    /// Validity flags: the union of its runs' flags.
    pub flags: Vec<String>,
}

impl AggRow {
    /// Mean and CI of a per-wheel metric averaged over the front wheels (`m` without the
    /// wheel suffix, e.g. `dlc`).
    pub fn front(&self, m: &str) -> (f64, f64) {
        self.axle(m, "fl", "fr")
    }

    /// As [`AggRow::front`] for the rear wheels.
    pub fn rear(&self, m: &str) -> (f64, f64) {
        self.axle(m, "rl", "rr")
    }

    fn axle(&self, m: &str, a: &str, b: &str) -> (f64, f64) {
        let get = |map: &BTreeMap<String, f64>, w: &str| {
            map.get(&format!("{m}_{w}")).copied().unwrap_or(f64::NAN)
        };
        (
            0.5 * (get(&self.mean, a) + get(&self.mean, b)),
            0.5 * (get(&self.ci95, a) + get(&self.ci95, b)),
        )
    }

    /// The largest mean lift-off fraction of the four wheels.
    pub fn max_lift_off(&self) -> f64 {
        Wheel::ALL
            .iter()
            .map(|w| {
                self.mean
                    .get(&format!("lift_off_fraction_{}", w.key()))
                    .copied()
                    .unwrap_or(f64::NAN)
            })
            .fold(0.0, f64::max)
    }
}

/// Everything of a finished study.
#[derive(Clone, Debug)]
pub struct StudyResult {
    /// Per-run rows, in (tire set, road, speed, seed) order.
    pub runs: Vec<RunRow>,
    /// Aggregates over seeds.
    pub aggregates: Vec<AggRow>,
    /// Wall-clock time, s.
    pub elapsed_s: f64,
    /// Threads used.
    pub threads: usize,
}

/// FNV-1a digest of a profile's heights and spacing (the bits of every f64).
pub fn fnv1a(profile: &TwoTrackProfile) -> String {
    let mut h: u64 = 0xcbf29ce484222325;
    for x in profile
        .left_m
        .iter()
        .chain(&profile.right_m)
        .chain(std::iter::once(&profile.dx_m))
    {
        for b in x.to_bits().to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x100000001b3);
        }
    }
    format!("{h:016x}")
}

/// Flat metric list of a run (name, value): the CSV columns and the aggregated quantities.
/// Spectral metrics are NaN when the run has no spectral expectation.
pub fn metrics(r: &RunRow) -> Vec<(String, f64)> {
    let mut v = Vec::new();
    let spectral = r.spectral.as_ref();
    // Without a spectral expectation the simulated summary is only the template of the names.
    for (prefix, s) in [
        ("", &r.simulated),
        ("spectral_", spectral.unwrap_or(&r.simulated)),
    ] {
        let missing = !prefix.is_empty() && spectral.is_none();
        let val = |x: f64| if missing { f64::NAN } else { x };
        for w in Wheel::ALL {
            let ws = s.wheel(w);
            let k = w.key();
            v.push((format!("{prefix}dlc_{k}"), val(ws.dlc)));
            v.push((
                format!("{prefix}dynamic_load_rms_n_{k}"),
                val(ws.dynamic_load_rms_n),
            ));
            v.push((
                format!("{prefix}lift_off_fraction_{k}"),
                val(ws.lift_off_fraction),
            ));
            v.push((
                format!("{prefix}suspension_travel_rms_m_{k}"),
                val(ws.suspension_travel_rms_m),
            ));
            if prefix.is_empty() {
                v.push((format!("min_load_n_{k}"), ws.min_load_n.unwrap_or(f64::NAN)));
                v.push((
                    format!("suspension_travel_max_m_{k}"),
                    ws.suspension_travel_max_m.unwrap_or(f64::NAN),
                ));
            }
        }
        let b = &s.body;
        v.push((
            format!("{prefix}heave_acc_rms_m_s2"),
            val(b.heave_acc_rms_m_s2),
        ));
        v.push((
            format!("{prefix}heave_acc_wk_rms_m_s2"),
            val(b.heave_acc_wk_rms_m_s2),
        ));
        v.push((format!("{prefix}vdv_m_s1_75"), val(b.vdv_m_s1_75)));
        v.push((
            format!("{prefix}roll_acc_rms_rad_s2"),
            val(b.roll_acc_rms_rad_s2),
        ));
        v.push((
            format!("{prefix}pitch_acc_rms_rad_s2"),
            val(b.pitch_acc_rms_rad_s2),
        ));
    }
    v
}

/// Groups runs by (tire set, road, speed) in first-seen order and aggregates every metric.
pub fn aggregate(runs: &[RunRow]) -> Vec<AggRow> {
    type Key = (String, String, String, u64);
    let mut groups: Vec<(Key, Vec<&RunRow>)> = Vec::new();
    for r in runs {
        let key = (
            r.model.clone(),
            r.tire_set.clone(),
            r.road.clone(),
            r.speed_kmh.to_bits(),
        );
        match groups.iter_mut().find(|(k, _)| *k == key) {
            Some((_, v)) => v.push(r),
            None => groups.push((key, vec![r])),
        }
    }
    groups
        .into_iter()
        .map(|((model, tire_set, road, _), rs)| {
            let per_run: Vec<Vec<(String, f64)>> = rs.iter().map(|r| metrics(r)).collect();
            let mut mean = BTreeMap::new();
            let mut ci95 = BTreeMap::new();
            for (i, (n, _)) in per_run[0].iter().enumerate() {
                let xs: Vec<f64> = per_run.iter().map(|m| m[i].1).collect();
                let (m, c) = mean_ci95(&xs);
                mean.insert(n.clone(), m);
                ci95.insert(n.clone(), c);
            }
            let mut flags: Vec<String> = rs.iter().flat_map(|r| r.flags.iter().cloned()).collect();
            flags.sort();
            flags.dedup();
            AggRow {
                model,
                tire_set,
                scenario: rs[0].scenario,
                road,
                speed_kmh: rs[0].speed_kmh,
                seeds: rs.len(),
                mean,
                ci95,
                flags,
            }
        })
        .collect()
}

/// A wheel airborne more than this fraction of the time flags a run: the model (a wheel that
/// keeps its footprint, no bump stops, a linear suspension) no longer represents it.
pub const AIRBORNE_LIMIT: f64 = 0.01;
/// The spectral solution assumes a linear contact and a Gaussian tire load: a predicted
/// probability of a negative tire load above this, or a simulated DLC this far (relative) from
/// the spectral one, flags the run as outside the Gaussian assumption.
pub const GAUSSIAN_LIFT_OFF_LIMIT: f64 = 0.01;
/// See [`GAUSSIAN_LIFT_OFF_LIMIT`].
pub const GAUSSIAN_DLC_MISMATCH: f64 = 0.1;

/// The validity flags of a run: `airborne` (a wheel airborne more than [`AIRBORNE_LIMIT`] of
/// the time) and `non_gaussian` (the spectral solution's assumptions fail, see
/// [`GAUSSIAN_LIFT_OFF_LIMIT`]).
pub fn run_flags(sim: &DriveSummary, spectral: Option<&DriveSummary>) -> Vec<String> {
    let mut flags = Vec::new();
    if Wheel::ALL
        .iter()
        .any(|&w| sim.wheel(w).lift_off_fraction > AIRBORNE_LIMIT)
    {
        flags.push("airborne".to_string());
    }
    if let Some(sp) = spectral
        && Wheel::ALL.iter().any(|&w| {
            let (a, b) = (sim.wheel(w).dlc, sp.wheel(w));
            b.lift_off_fraction > GAUSSIAN_LIFT_OFF_LIMIT
                || (a / b.dlc - 1.0).abs() > GAUSSIAN_DLC_MISMATCH
        })
    {
        flags.push("non_gaussian".to_string());
    }
    flags
}

/// The MCAP file of one run of a recorded study (portable name from the set, road, speed and
/// seed).
pub fn record_path(
    dir: &Path,
    model: &str,
    tire_set: &str,
    road: &str,
    speed_kmh: f64,
    seed: Option<u64>,
) -> PathBuf {
    let portable = |t: &str| -> String {
        t.chars()
            .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
            .collect()
    };
    let seed = seed.map_or("profile".to_string(), |s| format!("seed{s}"));
    dir.join(format!(
        "{}_{}_{}_{speed_kmh:.0}kmh_{seed}.mcap",
        portable(model),
        portable(tire_set),
        portable(road)
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small() -> Study {
        let mut s = Study::paper_default();
        s.models.truncate(1);
        s.cases.truncate(2);
        s.roads = vec![StudyRoad::class(Iso8608Class::C)];
        s.speeds_kmh = vec![50.0, 80.0];
        s.seeds = vec![1, 2];
        s.length_m = 300.0;
        s
    }

    #[test]
    fn every_tire_set_and_speed_drives_the_same_roads() {
        let r = small().run(&StudyOptions::default()).unwrap();
        assert_eq!(r.runs.len(), 8);
        for seed in [1, 2] {
            let d: Vec<&str> = r
                .runs
                .iter()
                .filter(|x| x.seed == Some(seed))
                .map(|x| x.road_digest.as_str())
                .collect();
            assert!(d.iter().all(|x| *x == d[0]), "{d:?}");
        }
        assert_ne!(r.runs[0].road_digest, r.runs[1].road_digest);
        assert_eq!(r.aggregates.len(), 4);
        assert!(r.aggregates.iter().all(|a| a.seeds == 2));
    }

    #[test]
    fn serial_equals_parallel() {
        let s = small();
        let a = s.run(&StudyOptions::default()).unwrap();
        let b = s
            .run(&StudyOptions {
                serial: true,
                ..Default::default()
            })
            .unwrap();
        let ja = serde_json::to_string(&a.runs).unwrap();
        let jb = serde_json::to_string(&b.runs).unwrap();
        assert_eq!(ja, jb);
    }

    #[test]
    fn a_cancelled_study_returns_cancelled() {
        let t = CancelToken::new();
        t.cancel();
        let e = small()
            .run(&StudyOptions {
                cancel: Some(&t),
                ..Default::default()
            })
            .unwrap_err();
        assert!(matches!(e, SimError::Cancelled));
    }

    #[test]
    fn validity_flags_follow_their_limits() {
        // A drive on class E at 110 km/h lifts the wheels far more than 1 % of the time; class A
        // at 50 km/h never.
        let mut s = small();
        s.roads = vec![
            StudyRoad::class(Iso8608Class::A),
            StudyRoad::class(Iso8608Class::E),
        ];
        s.speeds_kmh = vec![110.0];
        s.seeds = vec![1];
        s.cases.truncate(1);
        let r = s.run(&StudyOptions::default()).unwrap();
        let a = r.runs.iter().find(|x| x.road == "class A").unwrap();
        let e = r.runs.iter().find(|x| x.road == "class E").unwrap();
        assert!(a.flags.is_empty(), "{:?}", a.flags);
        assert!(e.flags.contains(&"airborne".to_string()), "{:?}", e.flags);
        assert!(
            e.flags.contains(&"non_gaussian".to_string()),
            "{:?}",
            e.flags
        );
        let agg = r.aggregates.iter().find(|x| x.road == "class E").unwrap();
        assert_eq!(agg.flags, e.flags);
        // The limits themselves, on a summary with one wheel airborne 1.5 % of the time.
        let mut sim = e.simulated.clone();
        for w in Wheel::ALL {
            sim.wheels.get_mut(w.key()).unwrap().lift_off_fraction = 0.0;
        }
        assert!(run_flags(&sim, None).is_empty());
        sim.wheels.get_mut("rl").unwrap().lift_off_fraction = 0.015;
        assert_eq!(run_flags(&sim, None), ["airborne"]);
    }

    #[test]
    fn bad_lists_are_refused_before_any_work() {
        let mut s = small();
        s.speeds_kmh = vec![50.0, 0.0];
        assert!(s.plan().unwrap_err().to_string().contains("0 km/h"));
        let mut s = small();
        s.seeds.clear();
        assert!(s.check().is_err());
    }
}
