//! Studies: the tire-set sweep of `ridesim compare` as a library call. Cases × roads × speeds ×
//! seeds, where every tire set (and every speed) drives the very same road realisations
//! (common random numbers), run in parallel; the result holds every run and the aggregates over
//! seeds (mean and Student-t 95 % confidence half-width per metric), which the report renders.

use crate::CancelToken;
use crate::case::{Case, select_cases};
use crate::drive::{Drive, DriveLength, DriveSettings, NoObserver};
use crate::error::{SimError, SimResult, positive};
use crate::ladder::{HEADLINE_MODEL, ModelRung, builtin_models};
use crate::output::fmt_value;
use crate::record::RecordingOptions;
use crate::road_source::RoadSource;
use crate::stats::mean_ci95;
use rayon::prelude::*;
use ridesim_model::Wheel;
use ridesim_road::{Iso8608Class, RoadSpec, TwoTrackProfile};
use ridesim_solver::DriveSummary;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashSet};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Largest number of runs one study accepts. A run's results take about 7.5 kB of memory
/// (measured: a 3600-run study peaks at 32 MB resident) and 4.5 kB in summary.json, so the
/// largest study needs about 0.8 GB of memory and writes about 0.45 GB of JSON; larger sweeps
/// are split into studies.
pub const MAX_RUNS: usize = 100_000;

/// Largest number of runs of a sweep split into shards ([`crate::shard`]): each shard runs at
/// most [`MAX_RUNS`] of them, and the merge holds them all (about 7.5 GB of memory and 4.5 GB of
/// summary.json at this limit).
pub const MAX_SWEEP_RUNS: usize = 1_000_000;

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
    /// Empty lists, a speed or length ≤ 0, a list naming an item twice (a model, a speed, a
    /// seed; a tire-set or road label, so a scenario or class), more than [`MAX_RUNS`] runs.
    pub fn check(&self) -> SimResult<()> {
        self.check_within(
            MAX_RUNS,
            "one study accepts: split it into shards (`--shard K/N`, docs/cluster.md)",
        )
    }

    /// [`Study::check`] for a sweep split into shards: up to [`MAX_SWEEP_RUNS`] runs.
    ///
    /// # Errors
    /// As [`Study::check`], with the larger limit.
    pub fn check_sweep(&self) -> SimResult<()> {
        self.check_within(MAX_SWEEP_RUNS, "a sweep split into shards accepts")
    }

    fn check_within(&self, limit: usize, what: &str) -> SimResult<()> {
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
                    format!("must be > 0 km/h, got {} km/h", fmt_value(v)),
                ));
            }
        }
        // A repeated seed or speed would run (and weigh in the aggregates) the same drives
        // twice; every caller (command line, Python, a study spec) is refused here. Hashed:
        // a list may be as long as the run limit.
        let mut seen = HashSet::with_capacity(self.speeds_kmh.len());
        for &v in &self.speeds_kmh {
            // 0.0 and -0.0 are refused above, so the bits identify the speed.
            if !seen.insert(v.to_bits()) {
                return Err(SimError::invalid(
                    "speeds_kmh",
                    format!(
                        "lists {} km/h twice (each speed may appear once)",
                        fmt_value(v)
                    ),
                ));
            }
        }
        let mut seen = HashSet::with_capacity(self.seeds.len());
        for &s in &self.seeds {
            if !seen.insert(s) {
                return Err(SimError::invalid(
                    "seeds",
                    format!("lists seed {s} twice (each seed may appear once)"),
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
        if n > limit {
            return Err(SimError::Inconsistent(format!(
                "the study has {n} runs, more than the {limit} {what}"
            )));
        }
        Ok(())
    }

    /// Every run's indices, in output order (model, case, road, speed, seed).
    pub fn slots(&self) -> Vec<StudySlot> {
        let mut v = Vec::with_capacity(self.run_count());
        for model in 0..self.models.len() {
            for case in 0..self.cases.len() {
                for (road, r) in self.roads.iter().enumerate() {
                    for speed in 0..self.speeds_kmh.len() {
                        if r.source.has_seed() {
                            v.extend(self.seeds.iter().map(|&s| StudySlot {
                                model,
                                case,
                                road,
                                speed,
                                seed: Some(s),
                            }));
                        } else {
                            v.push(StudySlot {
                                model,
                                case,
                                road,
                                speed,
                                seed: None,
                            });
                        }
                    }
                }
            }
        }
        v
    }

    /// The drive of one run.
    ///
    /// # Errors
    /// As [`Drive::with_model`].
    pub fn drive(&self, slot: &StudySlot) -> SimResult<Drive> {
        let road = &self.roads[slot.road];
        let (source, length) = match (&road.source, slot.seed) {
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
        Drive::with_model(
            self.cases[slot.case].case.clone(),
            source,
            self.speeds_kmh[slot.speed],
            length,
            &self.settings,
            &self.models[slot.model],
        )
    }

    /// Resolves every run (in model, case, road, speed, seed order), holding every drive in
    /// memory: for inspection of small studies ([`Study::run`] resolves drives one at a time).
    ///
    /// # Errors
    /// As [`Study::check`] and [`Drive::new`].
    pub fn plan(&self) -> SimResult<Vec<StudyRun>> {
        self.check()?;
        self.slots()
            .into_iter()
            .map(|slot| {
                Ok(StudyRun {
                    model: slot.model,
                    case: slot.case,
                    road: slot.road,
                    speed: slot.speed,
                    seed: slot.seed,
                    drive: self.drive(&slot)?,
                })
            })
            .collect()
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
        let Some((classes, options)) = self.envelope_setup() else {
            return Ok(None);
        };
        crate::envelope::envelope(&self.cases, &classes, &self.settings, &options, cancel).map(Some)
    }

    /// The classes and options of [`Study::envelope`] (`None` without class roads): the
    /// envelope has `cases × classes` cells, tire-set major.
    pub fn envelope_setup(&self) -> Option<(Vec<Iso8608Class>, crate::envelope::EnvelopeOptions)> {
        let classes = self.class_roads();
        if classes.is_empty() {
            return None;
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
        Some((classes, options))
    }

    /// The cells of [`Study::envelope`] at `only` (cell indices, tire-set major), computed by
    /// the same code ([`crate::envelope::envelope_cells`]); empty without class roads.
    ///
    /// # Errors
    /// As [`Study::envelope`]; an index out of range.
    pub fn envelope_cells(
        &self,
        only: &[usize],
        cancel: Option<&CancelToken>,
    ) -> SimResult<Vec<crate::envelope::ComputedCell>> {
        let Some((classes, options)) = self.envelope_setup() else {
            return Ok(Vec::new());
        };
        crate::envelope::envelope_cells(
            &self.cases,
            &classes,
            &self.settings,
            &options,
            Some(only),
            cancel,
            None,
        )
    }

    /// The rung a report headlines: [`HEADLINE_MODEL`] if the study has it, else the first.
    pub fn headline_model(&self) -> &str {
        self.models
            .iter()
            .find(|m| m.name == HEADLINE_MODEL)
            .or(self.models.first())
            .map_or(HEADLINE_MODEL, |m| m.name.as_str())
    }

    /// Runs the study. Every run is resolved (and so every parameter checked) before any
    /// integration; memory stays bounded by the runs' results: a drive is built when its run
    /// starts, and each road realisation lives while the runs that share it (every tire set,
    /// speed and model form on that road and seed: common random numbers) are driven.
    ///
    /// # Errors
    /// As [`Study::check`] and [`Drive::new`]; a failed run; [`SimError::Cancelled`] when
    /// `options.cancel` is cancelled.
    pub fn run(&self, options: &StudyOptions) -> SimResult<StudyResult> {
        let part = self.run_part(None, options)?;
        let runs: Vec<RunRow> = part.runs.into_iter().map(|(_, r)| r).collect();
        let aggregates = aggregate(&runs);
        Ok(StudyResult {
            runs,
            aggregates,
            elapsed_s: part.elapsed_s,
            threads: part.threads,
        })
    }

    /// Runs only the runs at `indices` (positions in [`Study::slots`], e.g. one shard of
    /// [`crate::shard::ShardPlan`]) by the very code of [`Study::run`]: each road realisation is
    /// the one the whole study generates for it (from the first run of its group in the whole
    /// sweep), so every row is bit for bit the row of the whole run. Rows come back in index
    /// order with their index.
    ///
    /// # Errors
    /// As [`Study::run`]; an index ≥ [`Study::run_count`] or given twice.
    pub fn run_subset(&self, indices: &[usize], options: &StudyOptions) -> SimResult<StudyPart> {
        let n = self.run_count();
        let mut seen = vec![false; n];
        for &i in indices {
            if i >= n || std::mem::replace(&mut seen[i], true) {
                return Err(SimError::Inconsistent(format!(
                    "run index {i} is out of range (the study has {n} runs) or given twice"
                )));
            }
        }
        self.run_part(Some(&seen), options)
    }

    /// The one code path of [`Study::run`] and [`Study::run_subset`]: the runs `selected` (all
    /// for `None`).
    fn run_part(&self, selected: Option<&[bool]>, options: &StudyOptions) -> SimResult<StudyPart> {
        let start = Instant::now();
        match selected {
            None => self.check()?,
            Some(sel) => {
                self.check_sweep()?;
                let k = sel.iter().filter(|&&x| x).count();
                if k > MAX_RUNS {
                    return Err(SimError::Inconsistent(format!(
                        "a part of {k} runs is more than the {MAX_RUNS} one process runs: \
                         use more shards"
                    )));
                }
            }
        }
        let cancelled = || options.cancel.is_some_and(CancelToken::is_cancelled);
        let slots = self.slots();
        let wanted = |i: usize| selected.is_none_or(|s| s[i]);
        // One template per (model, case, road, speed): resolved with the first seed (the seed
        // does not change what is valid) and its spectral expectation (independent of the seed).
        let mut template_of = Vec::with_capacity(slots.len());
        let mut templates: Vec<usize> = Vec::new();
        for (i, s) in slots.iter().enumerate() {
            let first = templates.last().map(|&t| &slots[t]);
            if first.is_none_or(|f| {
                (f.model, f.case, f.road, f.speed) != (s.model, s.case, s.road, s.speed)
            }) {
                templates.push(i);
            }
            template_of.push(templates.len() - 1);
        }
        // Every template is resolved (its road keys the groups); the spectral expectation only
        // where a selected run needs it.
        let mut needed = vec![selected.is_none(); templates.len()];
        for (i, &t) in template_of.iter().enumerate() {
            needed[t] |= wanted(i);
        }
        let resolve =
            |(t, &i): (usize, &usize)| -> SimResult<(Option<DriveSummary>, Option<RoadSpec>)> {
                if cancelled() {
                    return Err(SimError::Cancelled);
                }
                let d = self.drive(&slots[i])?;
                let spectral = if needed[t] { d.spectral() } else { None };
                Ok((spectral, d.road.spec().cloned()))
            };
        let resolved: Vec<(Option<DriveSummary>, Option<RoadSpec>)> = if options.serial {
            templates
                .iter()
                .enumerate()
                .map(resolve)
                .collect::<SimResult<_>>()?
        } else {
            templates
                .par_iter()
                .enumerate()
                .map(resolve)
                .collect::<SimResult<_>>()?
        };
        // Runs grouped by the road realisation they drive, in order of first appearance.
        let mut group_of_key: std::collections::HashMap<String, usize> =
            std::collections::HashMap::new();
        let mut groups: Vec<Vec<usize>> = Vec::new();
        for (i, s) in slots.iter().enumerate() {
            let key = match &resolved[template_of[i]].1 {
                Some(spec) => {
                    let mut spec = spec.clone();
                    if let Some(seed) = s.seed {
                        spec.seed = seed;
                    }
                    serde_json::to_string(&spec).unwrap_or_default()
                }
                None => format!("road {}", s.road),
            };
            let g = *group_of_key.entry(key).or_insert_with(|| {
                groups.push(Vec::new());
                groups.len() - 1
            });
            groups[g].push(i);
        }
        // The runs to do, by group; the road of a group is made from its first run in the whole
        // sweep (a shard that lacks that run still drives the same road).
        let groups: Vec<(usize, Vec<usize>)> = groups
            .into_iter()
            .map(|g| {
                (
                    g[0],
                    g.into_iter().filter(|&i| wanted(i)).collect::<Vec<_>>(),
                )
            })
            .filter(|(_, g)| !g.is_empty())
            .collect();
        let done = std::sync::atomic::AtomicUsize::new(0);
        let total = groups.iter().map(|(_, g)| g.len()).sum();
        let run_one = |i: usize, profile: &TwoTrackProfile, digest: &str| -> SimResult<RunRow> {
            if cancelled() {
                return Err(SimError::Cancelled);
            }
            let slot = &slots[i];
            let drive = self.drive(slot)?;
            let case = &self.cases[slot.case];
            let road = &self.roads[slot.road].label;
            let speed_kmh = self.speeds_kmh[slot.speed];
            let model = &self.models[slot.model].name;
            let outcome = match options.record_dir {
                None => drive.run(profile, &mut NoObserver, options.cancel)?,
                Some(dir) => {
                    let rec = RecordingOptions {
                        path: record_path(dir, model, &case.label, road, speed_kmh, slot.seed),
                        ..Default::default()
                    };
                    drive.run_recorded(profile, &rec, &mut NoObserver, options.cancel)?
                }
            };
            if !outcome.completed() {
                return Err(SimError::Cancelled);
            }
            let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            if let Some(f) = options.on_run {
                f(n, total);
            }
            let spectral = resolved[template_of[i]].0.clone();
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
                seed: slot.seed,
                road_digest: digest.to_string(),
                simulated: outcome.summary,
                spectral,
                flags,
                events: outcome.events,
            })
        };
        let run_group = |(first, g): &(usize, Vec<usize>)| -> SimResult<Vec<(usize, RunRow)>> {
            if cancelled() {
                return Err(SimError::Cancelled);
            }
            let profile = self.drive(&slots[*first])?.profile()?;
            let digest = fnv1a(&profile);
            if options.serial {
                g.iter()
                    .map(|&i| Ok((i, run_one(i, &profile, &digest)?)))
                    .collect()
            } else {
                g.par_iter()
                    .map(|&i| Ok((i, run_one(i, &profile, &digest)?)))
                    .collect()
            }
        };
        let threads = if options.serial {
            1
        } else {
            rayon::current_num_threads()
        };
        let per_group: Vec<Vec<(usize, RunRow)>> = if options.serial {
            groups.iter().map(run_group).collect::<SimResult<_>>()?
        } else {
            groups.par_iter().map(run_group).collect::<SimResult<_>>()?
        };
        let mut indexed: Vec<(usize, RunRow)> = per_group.into_iter().flatten().collect();
        indexed.sort_by_key(|(i, _)| *i);
        Ok(StudyPart {
            runs: indexed,
            elapsed_s: start.elapsed().as_secs_f64(),
            threads,
        })
    }
}

/// Some runs of a study ([`Study::run_subset`]): each with its index in [`Study::slots`].
#[derive(Clone, Debug)]
pub struct StudyPart {
    /// (index, row), in index order.
    pub runs: Vec<(usize, RunRow)>,
    /// Wall-clock time, s.
    pub elapsed_s: f64,
    /// Threads used.
    pub threads: usize,
}

/// The indices of one run of a study.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StudySlot {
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
#[derive(Serialize, Deserialize, Clone, Debug)]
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
    /// The metrics of each road event of the road (empty on a road without events).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub events: Vec<crate::road_events::EventReport>,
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

/// FNV-1a (64 bit) of `bytes`, as 16 hex digits: the one digest of the crate (road profiles,
/// shard settings and results). Any single changed byte changes it.
pub fn fnv1a_bytes(bytes: impl IntoIterator<Item = u8>) -> String {
    let mut h: u64 = 0xcbf29ce484222325;
    for b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x100000001b3);
    }
    format!("{h:016x}")
}

/// FNV-1a digest of a profile's heights and spacing (the bits of every f64).
pub fn fnv1a(profile: &TwoTrackProfile) -> String {
    fnv1a_bytes(
        profile
            .left_m
            .iter()
            .chain(&profile.right_m)
            .chain(std::iter::once(&profile.dx_m))
            .flat_map(|x| x.to_bits().to_le_bytes()),
    )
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
    fn a_study_beyond_the_run_limit_is_refused() {
        let mut s = small();
        s.cases.truncate(1);
        s.speeds_kmh = vec![50.0];
        s.seeds = (0..=MAX_RUNS as u64).collect();
        assert_eq!(s.run_count(), MAX_RUNS + 1);
        let e = s.run(&StudyOptions::default()).unwrap_err().to_string();
        assert!(e.contains("more than the 100000"), "{e}");
    }

    #[test]
    fn repeated_seeds_speeds_and_labels_are_refused() {
        let refused = |s: &Study| s.check().unwrap_err().to_string();
        let mut s = small();
        s.seeds = vec![1, 2, 1];
        let e = refused(&s);
        assert!(e.starts_with("seeds ") && e.contains("seed 1 twice"), "{e}");
        let mut s = small();
        s.speeds_kmh = vec![50.0, 80.0, 50.0];
        let e = refused(&s);
        assert!(
            e.starts_with("speeds_kmh ") && e.contains("50 km/h twice"),
            "{e}"
        );
        let mut s = small();
        s.speeds_kmh = vec![1e300, 1e300];
        assert!(refused(&s).contains("1e300 km/h twice"), "{}", refused(&s));
        let mut s = small();
        s.cases.push(s.cases[0].clone());
        assert!(
            refused(&s).contains("share the label `S1`"),
            "{}",
            refused(&s)
        );
        let mut s = small();
        s.roads.push(s.roads[0].clone());
        assert!(refused(&s).contains("share the label"), "{}", refused(&s));
        let mut s = small();
        s.models.push(s.models[0].clone());
        assert!(refused(&s).contains("twice"), "{}", refused(&s));
        // The run refuses them before any work; distinct lists still pass.
        let mut s = small();
        s.seeds = vec![7, 7];
        assert!(s.run(&StudyOptions::default()).is_err());
        assert!(small().check().is_ok());
        // A long list of distinct seeds is checked quickly (hashed, not pairwise).
        let mut s = small();
        s.cases.truncate(1);
        s.roads.truncate(1);
        s.models.truncate(1);
        s.speeds_kmh = vec![50.0];
        s.seeds = (0..MAX_RUNS as u64).collect();
        let t = Instant::now();
        assert!(s.check().is_ok());
        assert!(t.elapsed().as_secs_f64() < 1.0);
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
