//! Cluster shards of a study and their merge: `ridesim compare --shard K/N` and
//! `ridesim compare merge` as library calls.
//!
//! - [`Study::shard_plan`] splits the runs of a study (in [`Study::slots`] order) and the cells
//!   of its safe-speed envelope into N deterministic, balanced slices: every item has a cost in
//!   simulated steps ([`run_cost_steps`], [`cell_cost_steps`]) and the items go, longest first
//!   (ties by kind, then index), onto the least loaded shard (ties to the lowest shard).
//! - [`run_shard`] runs one slice with [`Study::run_subset`] and [`Study::envelope_cells`]
//!   (the code of the whole run: every row and every cell is bit for bit the one of a single
//!   process) and returns a [`ShardFile`]: the study's settings ([`StudySpec`], enough to rebuild
//!   the study without its input files) with their digest, the ridesim version, the command
//!   line, N and K, and each run and cell with its index.
//! - [`merge`] checks that shard files belong to one sweep (format, version, settings digest,
//!   N, road digests, every run and cell exactly once; each error names the shard file and the
//!   run) and rebuilds the [`Study`], its [`StudyResult`] and its [`Envelope`] for
//!   [`crate::report::write_report_with`], doing no simulation.
//!
//! Floats round-trip exactly: serde_json writes the shortest representation that parses back
//! to the same `f64`, and this crate enables its `float_roundtrip` parser.
//!
//! ```no_run
//! use ridesim_sim::shard::{merge, run_shard};
//! use ridesim_sim::{Study, StudyOptions};
//! let study = Study::paper_default();
//! let plan = study.shard_plan(3)?; // balanced, deterministic: runs and envelope cells
//! let shards = (0..3)
//!     .map(|k| {
//!         let file = run_shard(&study, &plan, k, &[], &StudyOptions::default())?;
//!         Ok((format!("shard {k}"), file)) // a ShardFile: to_json, from_json, read
//!     })
//!     .collect::<Result<Vec<_>, ridesim_sim::SimError>>()?;
//! let merged = merge(&shards)?; // checks, no simulation
//! assert_eq!(merged.result.runs.len(), study.run_count());
//! # Ok::<(), ridesim_sim::SimError>(())
//! ```

use crate::CancelToken;
use crate::case::Case;
use crate::drive::DriveSettings;
use crate::envelope::{ComputedCell, Envelope, assemble_envelope};
use crate::error::{SimError, SimResult};
use crate::ladder::ModelRung;
use crate::road_source::RoadSource;
use crate::study::{
    RunRow, Study, StudyCase, StudyOptions, StudyResult, StudyRoad, StudySlot, aggregate, fnv1a,
    fnv1a_bytes,
};
use ridesim_model::VehicleParams;
use ridesim_road::{RoadSpec, TwoTrackProfile};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::Path;
use std::time::Instant;

/// The `format` tag of a shard file.
pub const SHARD_FORMAT: &str = "ridesim-shard";
/// The version of the shard file format this build reads and writes.
pub const SHARD_FORMAT_VERSION: u32 = 2;

/// Largest magnitude of a float in a shard's results (runs and envelope cells): far beyond any
/// load, acceleration or length a drive produces, so a larger one is damage, not a result.
pub const MAX_RESULT_MAGNITUDE: f64 = 1e15;

/// Largest shard count N (100 000, far above any scheduler's array limit: Slurm's default
/// `MaxArraySize` is 1001).
pub const MAX_SHARDS: usize = 100_000;

/// A tire set of a [`StudySpec`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseSpec {
    /// Label (S1..S12, C1..).
    pub label: String,
    /// Paper scenario number (null for custom sets).
    pub scenario: Option<usize>,
    /// Case description.
    pub name: String,
    /// The vehicle with its tires fitted.
    pub vehicle: VehicleParams,
}

/// A road of a [`StudySpec`]: a generator spec, or a whole profile (so that a merge needs no
/// road file).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum RoadEntry {
    /// An ISO 8608 generator.
    Generator {
        /// Label, unique within the study.
        label: String,
        /// The spec.
        spec: RoadSpec,
        /// Whether the spec's length is the road's (a road file) or the drive's (a class).
        fixed_length: bool,
    },
    /// A profile that exists (CSV, OpenCRG).
    Profile {
        /// Label, unique within the study.
        label: String,
        /// Where it came from (the file path as given).
        origin: String,
        /// FNV-1a digest of the profile ([`fnv1a`]).
        digest: String,
        /// Sample spacing, m.
        dx_m: f64,
        /// Left wheel-path heights, m.
        left_m: Vec<f64>,
        /// Right wheel-path heights, m.
        right_m: Vec<f64>,
    },
}

/// Everything that defines a [`Study`], as plain serialisable data: Study → StudySpec → JSON →
/// StudySpec → Study gives the same study.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudySpec {
    /// The model forms.
    pub models: Vec<ModelRung>,
    /// The tire sets.
    pub cases: Vec<CaseSpec>,
    /// The roads.
    pub roads: Vec<RoadEntry>,
    /// Speeds, km/h.
    pub speeds_kmh: Vec<f64>,
    /// Road realisation seeds.
    pub seeds: Vec<u64>,
    /// Drive length on a road of free length, m.
    pub length_m: f64,
    /// Solver settings.
    pub settings: DriveSettings,
}

impl StudySpec {
    /// The spec of `study`.
    pub fn of(study: &Study) -> StudySpec {
        StudySpec {
            models: study.models.clone(),
            cases: study
                .cases
                .iter()
                .map(|c| CaseSpec {
                    label: c.label.clone(),
                    scenario: c.case.scenario,
                    name: c.case.name.clone(),
                    vehicle: c.case.vehicle.clone(),
                })
                .collect(),
            roads: study
                .roads
                .iter()
                .map(|r| match &r.source {
                    RoadSource::Generator { spec, fixed_length } => RoadEntry::Generator {
                        label: r.label.clone(),
                        spec: spec.clone(),
                        fixed_length: *fixed_length,
                    },
                    RoadSource::Profile(p) => RoadEntry::Profile {
                        label: r.label.clone(),
                        origin: p.origin.clone(),
                        digest: fnv1a(&p.profile),
                        dx_m: p.profile.dx_m,
                        left_m: p.profile.left_m.clone(),
                        right_m: p.profile.right_m.clone(),
                    },
                })
                .collect(),
            speeds_kmh: study.speeds_kmh.clone(),
            seeds: study.seeds.clone(),
            length_m: study.length_m,
            #[allow(clippy::clone_on_copy)]
            settings: study.settings.clone(),
        }
    }

    /// The study this spec describes (checked with [`Study::check`]).
    ///
    /// # Errors
    /// An invalid profile, a profile whose digest is not the one recorded, an invalid study.
    pub fn to_study(&self) -> SimResult<Study> {
        let roads = self
            .roads
            .iter()
            .map(|r| match r {
                RoadEntry::Generator {
                    label,
                    spec,
                    fixed_length,
                } => Ok(StudyRoad {
                    label: label.clone(),
                    source: RoadSource::Generator {
                        spec: spec.clone(),
                        fixed_length: *fixed_length,
                    },
                }),
                RoadEntry::Profile {
                    label,
                    origin,
                    digest,
                    dx_m,
                    left_m,
                    right_m,
                } => {
                    let p = TwoTrackProfile::new(*dx_m, left_m.clone(), right_m.clone())?;
                    let got = fnv1a(&p);
                    if got != *digest {
                        return Err(SimError::Inconsistent(format!(
                            "road `{label}` ({origin}): its profile has digest {got}, not the {digest} recorded with it"
                        )));
                    }
                    Ok(StudyRoad {
                        label: label.clone(),
                        source: RoadSource::profile(p, origin.clone()),
                    })
                }
            })
            .collect::<SimResult<Vec<_>>>()?;
        let study = Study {
            models: self.models.clone(),
            cases: self
                .cases
                .iter()
                .map(|c| StudyCase {
                    label: c.label.clone(),
                    case: Case {
                        scenario: c.scenario,
                        name: c.name.clone(),
                        vehicle: c.vehicle.clone(),
                    },
                })
                .collect(),
            roads,
            speeds_kmh: self.speeds_kmh.clone(),
            seeds: self.seeds.clone(),
            length_m: self.length_m,
            #[allow(clippy::clone_on_copy)]
            settings: self.settings.clone(),
        };
        study.check_sweep()?;
        Ok(study)
    }

    /// The settings in which `self` and `other` differ, in words (`seeds, speeds`).
    pub fn differences(&self, other: &StudySpec) -> String {
        let mut d = Vec::new();
        let mut check = |differs: bool, what: &'static str| {
            if differs {
                d.push(what);
            }
        };
        check(self.models != other.models, "models");
        check(self.cases != other.cases, "tire sets");
        check(self.roads != other.roads, "roads");
        check(self.speeds_kmh != other.speeds_kmh, "speeds");
        check(self.seeds != other.seeds, "seeds");
        check(
            self.length_m.to_bits() != other.length_m.to_bits(),
            "length",
        );
        check(self.settings != other.settings, "solver settings");
        if d.is_empty() {
            "settings".into()
        } else {
            d.join(", ")
        }
    }

    /// The digest of the spec: FNV-1a (64 bit) of its compact JSON, as 16 hex digits.
    pub fn digest(&self) -> String {
        fnv1a_bytes(serde_json::to_vec(self).unwrap_or_default())
    }
}

/// The estimated cost of one run: the steps it integrates ([`crate::Drive::steps`]).
///
/// # Errors
/// As [`Study::drive`].
pub fn run_cost_steps(study: &Study, slot: &StudySlot) -> SimResult<u64> {
    Ok(study.drive(slot)?.steps.max(1))
}

/// The estimated cost of one envelope cell: its confirmation drives (one per seed) at the
/// middle of the speed range searched, in steps (the speed found is not known beforehand; the
/// spectral search itself costs next to nothing). 0 without an envelope.
pub fn cell_cost_steps(study: &Study) -> u64 {
    let Some((_, o)) = study.envelope_setup() else {
        return 0;
    };
    let v_m_per_s = 0.5 * (o.min_speed_kmh + o.max_speed_kmh) / 3.6;
    let steps = (o.confirm_length_m / v_m_per_s / study.settings.dt_s).ceil();
    (steps.max(1.0) as u64).saturating_mul(o.confirm_seeds.len() as u64)
}

/// The split of a study into shards ([`Study::shard_plan`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ShardPlan {
    /// Number of shards N.
    pub count: usize,
    /// The run indices ([`Study::slots`] order) of each shard, ascending.
    pub runs: Vec<Vec<usize>>,
    /// The envelope cell indices (tire-set major) of each shard, ascending.
    pub cells: Vec<Vec<usize>>,
    /// The estimated cost of each shard, steps.
    pub load_steps: Vec<u64>,
}

impl ShardPlan {
    /// Largest shard cost over the mean shard cost (1 = perfect balance).
    pub fn imbalance(&self) -> f64 {
        let total: u64 = self.load_steps.iter().sum();
        let max = self.load_steps.iter().copied().max().unwrap_or(0);
        if total == 0 {
            1.0
        } else {
            max as f64 / (total as f64 / self.count as f64)
        }
    }
}

impl Study {
    /// Splits the study's runs and envelope cells into `n` shards: longest first onto the
    /// least loaded shard (costs from [`run_cost_steps`] and [`cell_cost_steps`]; ties by
    /// runs before cells, then index; the least loaded shard of equals is the lowest). The runs
    /// of one (model, case, road, speed), which differ only in the seed and share one spectral
    /// expectation, go to one shard as a unit while there are at least 4 such units per shard;
    /// with fewer, each is cut into that many chunks of consecutive seeds. The plan depends on
    /// the study only, so every shard of a cluster job computes the same plan.
    ///
    /// # Errors
    /// `n` = 0; as [`Study::check`] and [`Study::drive`].
    pub fn shard_plan(&self, n: usize) -> SimResult<ShardPlan> {
        if n == 0 || n > MAX_SHARDS {
            return Err(SimError::invalid(
                "shard",
                format!("count N must be 1..={MAX_SHARDS}, got {n}"),
            ));
        }
        self.check_sweep()?;
        let slots = self.slots();
        // The runs of one (model, case, road, speed) differ only in the seed and share one
        // spectral expectation: they stay together (computed once), unless there are too few
        // such templates to balance N shards (fewer than 4 per shard), when each is cut into
        // chunks of consecutive seeds. Cost: one drive per template.
        let mut templates: Vec<(u64, Vec<usize>)> = Vec::new();
        let mut last: Option<(usize, usize, usize, usize)> = None;
        for (i, s) in slots.iter().enumerate() {
            let key = (s.model, s.case, s.road, s.speed);
            if last != Some(key) {
                templates.push((run_cost_steps(self, s)?, Vec::new()));
                last = Some(key);
            }
            templates.last_mut().expect("pushed").1.push(i);
        }
        let chunks = (4 * n).div_ceil(templates.len().max(1));
        let mut units: Vec<(u64, Vec<usize>)> = Vec::new();
        for (cost, runs) in templates {
            let c = chunks.clamp(1, runs.len());
            let size = runs.len().div_ceil(c);
            for chunk in runs.chunks(size) {
                units.push((cost * chunk.len() as u64, chunk.to_vec()));
            }
        }
        let cells = self
            .envelope_setup()
            .map_or(0, |(c, _)| c.len() * self.cases.len());
        let cell_cost = cell_cost_steps(self);
        // (cost, kind: 0 runs / 1 cell, index of the unit or cell)
        let mut items: Vec<(u64, u8, usize)> = units
            .iter()
            .enumerate()
            .map(|(i, u)| (u.0, 0, i))
            .chain((0..cells).map(|i| (cell_cost, 1, i)))
            .collect();
        items.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
        let mut plan = ShardPlan {
            count: n,
            runs: vec![Vec::new(); n],
            cells: vec![Vec::new(); n],
            load_steps: vec![0; n],
        };
        // The least loaded shard (the lowest of equals) on top.
        let mut heap: std::collections::BinaryHeap<std::cmp::Reverse<(u64, usize)>> =
            (0..n).map(|k| std::cmp::Reverse((0, k))).collect();
        for (cost, kind, i) in items {
            let std::cmp::Reverse((load, k)) = heap.pop().expect("n ≥ 1");
            plan.load_steps[k] = load + cost;
            heap.push(std::cmp::Reverse((load + cost, k)));
            if kind == 0 {
                plan.runs[k].extend_from_slice(&units[i].1);
            } else {
                plan.cells[k].push(i);
            }
        }
        for k in 0..n {
            plan.runs[k].sort_unstable();
            plan.cells[k].sort_unstable();
        }
        Ok(plan)
    }
}

/// Parses a shard argument `K/N` (0 ≤ K < N).
///
/// # Errors
/// Anything else, saying what is expected.
pub fn parse_shard(text: &str) -> SimResult<(usize, usize)> {
    let bad = || {
        SimError::invalid(
            "shard",
            format!(
                "expects K/N (part K of N, 0-based: 0 ≤ K < N, e.g. 0/4) or auto, got `{text}`"
            ),
        )
    };
    // Plain decimal digits only: no blanks, signs or other forms that a scheduler's
    // substitution would not produce (` 1/3`, `+1/3`, `1 / 3` are typing errors).
    let whole = |part: &str| -> SimResult<usize> {
        if part.is_empty() || !part.bytes().all(|b| b.is_ascii_digit()) {
            return Err(bad());
        }
        part.parse().map_err(|_| bad())
    };
    let (k, n) = text.split_once('/').ok_or_else(bad)?;
    check_shard(whole(k)?, whole(n)?, text)
}

fn check_shard(k: usize, n: usize, given: &str) -> SimResult<(usize, usize)> {
    if n == 0 {
        return Err(SimError::invalid(
            "shard",
            format!("`{given}`: the count N must be at least 1"),
        ));
    }
    if n > MAX_SHARDS {
        return Err(SimError::invalid(
            "shard",
            format!("`{given}`: the count N must be at most {MAX_SHARDS}"),
        ));
    }
    if k >= n {
        return Err(SimError::invalid(
            "shard",
            format!(
                "`{given}`: K = {k} is not below N = {n} (K is 0-based: 0..={})",
                n - 1
            ),
        ));
    }
    Ok((k, n))
}

/// Shard K and count N from a scheduler's environment (`--shard auto`), read through `var`:
/// a Slurm job array (`SLURM_ARRAY_TASK_ID`, `SLURM_ARRAY_TASK_COUNT`; the ids must be exactly
/// 0..N-1: `SLURM_ARRAY_TASK_MIN` 0 if set, `SLURM_ARRAY_TASK_STEP` 1 if set,
/// `SLURM_ARRAY_TASK_MAX` N-1 if set), else a Kubernetes Indexed Job (`JOB_COMPLETION_INDEX`,
/// with the count in `RIDESIM_SHARD_COUNT` set by the Job spec).
///
/// # Errors
/// Neither present, one of a pair missing, a value not a whole number, ids that are not
/// 0..N-1.
pub fn shard_from_env(var: impl Fn(&str) -> Option<String>) -> SimResult<(usize, usize)> {
    let num = |name: &str| -> SimResult<Option<usize>> {
        match var(name) {
            None => Ok(None),
            Some(v) => v.trim().parse().map(Some).map_err(|_| {
                SimError::invalid("shard", format!("auto: {name}={v:?} is not a whole number"))
            }),
        }
    };
    let (id, count) = (num("SLURM_ARRAY_TASK_ID")?, num("SLURM_ARRAY_TASK_COUNT")?);
    if id.is_some() || count.is_some() {
        let (Some(id), Some(count)) = (id, count) else {
            return Err(SimError::invalid(
                "shard",
                "auto: a Slurm job array sets both SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT; only one is set",
            ));
        };
        let min = num("SLURM_ARRAY_TASK_MIN")?;
        let step = num("SLURM_ARRAY_TASK_STEP")?;
        let max = num("SLURM_ARRAY_TASK_MAX")?;
        if min.is_some_and(|m| m != 0)
            || step.is_some_and(|s| s != 1)
            || max.is_some_and(|m| count == 0 || m != count - 1)
        {
            return Err(SimError::invalid(
                "shard",
                format!(
                    "auto: the Slurm array ids are not exactly 0..{} (SLURM_ARRAY_TASK_MIN={}, SLURM_ARRAY_TASK_MAX={}, SLURM_ARRAY_TASK_STEP={}): submit with --array=0-{} and no step",
                    count.saturating_sub(1),
                    show(min),
                    show(max),
                    show(step),
                    count.saturating_sub(1)
                ),
            ));
        }
        return check_shard(
            id,
            count,
            &format!("auto: SLURM_ARRAY_TASK_ID={id}, SLURM_ARRAY_TASK_COUNT={count}"),
        );
    }
    match (num("JOB_COMPLETION_INDEX")?, num("RIDESIM_SHARD_COUNT")?) {
        (Some(k), Some(n)) => check_shard(
            k,
            n,
            &format!("auto: JOB_COMPLETION_INDEX={k}, RIDESIM_SHARD_COUNT={n}"),
        ),
        (Some(_), None) => Err(SimError::invalid(
            "shard",
            "auto: JOB_COMPLETION_INDEX is set but RIDESIM_SHARD_COUNT is not: set it to the Job's completions in the Job spec",
        )),
        (None, Some(_)) => Err(SimError::invalid(
            "shard",
            "auto: RIDESIM_SHARD_COUNT is set but JOB_COMPLETION_INDEX is not (not in a Kubernetes Indexed Job?)",
        )),
        (None, None) => Err(SimError::invalid(
            "shard",
            "auto: no scheduler array index found: set SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT (Slurm job array) or JOB_COMPLETION_INDEX and RIDESIM_SHARD_COUNT (Kubernetes Indexed Job)",
        )),
    }
}

fn show(v: Option<usize>) -> String {
    v.map_or("unset".into(), |v| v.to_string())
}

/// `args` without the `flag` option and its value (`--shard 0/4` and `--shard=0/4`).
pub fn without_option(args: &[String], flag: &str) -> Vec<String> {
    let eq = format!("{flag}=");
    let mut out = Vec::with_capacity(args.len());
    let mut skip = false;
    for a in args {
        if skip {
            skip = false;
        } else if a == flag {
            skip = true;
        } else if !a.starts_with(&eq) {
            out.push(a.clone());
        }
    }
    out
}

/// `args` with the value of `flag` replaced by `value` (`--out X` or `--out=X`), or `flag value`
/// appended when absent.
pub fn with_option(args: &[String], flag: &str, value: &str) -> Vec<String> {
    let eq = format!("{flag}=");
    let mut out = Vec::with_capacity(args.len() + 2);
    let mut found = false;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        if a == flag {
            out.push(a.clone());
            out.push(value.to_string());
            it.next();
            found = true;
        } else if a.starts_with(&eq) {
            out.push(format!("{eq}{value}"));
            found = true;
        } else {
            out.push(a.clone());
        }
    }
    if !found {
        out.push(flag.to_string());
        out.push(value.to_string());
    }
    out
}

/// One run in a shard file.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShardRun {
    /// Index of the run in [`Study::slots`] order.
    pub index: usize,
    /// Its row.
    pub row: RunRow,
}

/// A shard file: one slice of a study and everything a merge needs.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShardFile {
    /// Always [`SHARD_FORMAT`].
    pub format: String,
    /// [`SHARD_FORMAT_VERSION`].
    pub format_version: u32,
    /// The ridesim version that wrote it ([`crate::report::version`]).
    pub ridesim_version: String,
    /// [`StudySpec::digest`] of `settings`.
    pub settings_digest: String,
    /// [`results_digest`] of `runs` and `envelope_cells`.
    pub results_digest: String,
    /// The whole sweep's settings.
    pub settings: StudySpec,
    /// The command line of the shard without its `--shard` argument (shell-quoted).
    pub command_line: String,
    /// The same as a list of arguments.
    pub args: Vec<String>,
    /// Number of shards N.
    pub shard_count: usize,
    /// This shard K (0-based).
    pub shard_index: usize,
    /// Runs of the whole sweep.
    pub total_runs: usize,
    /// Envelope cells of the whole sweep.
    pub total_cells: usize,
    /// Wall time of this shard's runs, s.
    pub elapsed_s: f64,
    /// Threads of this shard.
    pub threads: usize,
    /// Wall time of this shard's envelope cells, s.
    pub envelope_elapsed_s: f64,
    /// This shard's runs.
    pub runs: Vec<ShardRun>,
    /// This shard's envelope cells.
    pub envelope_cells: Vec<ComputedCell>,
}

/// Runs shard `k` of `plan` (from [`Study::shard_plan`]): its runs ([`Study::run_subset`])
/// then its envelope cells. `args` is the command line that ran it (the `--shard` option is
/// removed here).
///
/// # Errors
/// As [`Study::run_subset`] and [`Study::envelope_cells`]; `k` ≥ the plan's count.
pub fn run_shard(
    study: &Study,
    plan: &ShardPlan,
    k: usize,
    args: &[String],
    options: &StudyOptions,
) -> SimResult<ShardFile> {
    if k >= plan.count {
        return Err(SimError::invalid(
            "shard",
            format!("K = {k} is not below N = {}", plan.count),
        ));
    }
    let part = study.run_subset(&plan.runs[k], options)?;
    let start = Instant::now();
    let cells = study.envelope_cells(&plan.cells[k], options.cancel)?;
    let envelope_elapsed_s = start.elapsed().as_secs_f64();
    let settings = StudySpec::of(study);
    let args = without_option(args, "--shard");
    let runs: Vec<ShardRun> = part
        .runs
        .into_iter()
        .map(|(index, row)| ShardRun { index, row })
        .collect();
    Ok(ShardFile {
        results_digest: results_digest(&runs, &cells),
        format: SHARD_FORMAT.into(),
        format_version: SHARD_FORMAT_VERSION,
        ridesim_version: crate::report::version(),
        settings_digest: settings.digest(),
        settings,
        command_line: crate::report::shell_join(&args),
        args,
        shard_count: plan.count,
        shard_index: k,
        total_runs: study.run_count(),
        total_cells: study
            .envelope_setup()
            .map_or(0, |(c, _)| c.len() * study.cases.len()),
        elapsed_s: part.elapsed_s,
        threads: part.threads,
        envelope_elapsed_s,
        runs,
        envelope_cells: cells,
    })
}

/// The digest of a shard's results: [`fnv1a_bytes`] of the compact JSON of `runs` and `cells`
/// (floats in shortest round-trip form, so the digest of a file read back is the one written).
pub fn results_digest(runs: &[ShardRun], cells: &[ComputedCell]) -> String {
    fnv1a_bytes(serde_json::to_vec(&(runs, cells)).unwrap_or_default())
}

/// The physical range of a result value by its field name (the nearest object key that is not
/// a wheel), as `(lowest, highest, inclusive lowest)`; `None`: only finiteness and
/// [`MAX_RESULT_MAGNITUDE`] are checked.
fn result_range(key: &str) -> Option<(f64, f64, bool)> {
    const NON_NEGATIVE: (f64, f64, bool) = (0.0, f64::INFINITY, true);
    if key.contains("fraction") || key.contains("probability") {
        Some((0.0, 1.0, true))
    } else if key == "static_load_n" || key == "speed_kmh" || key == "dt_s" {
        Some((0.0, f64::INFINITY, false))
    } else if key == "dlc"
        || key.contains("_rms_")
        || key.ends_with("_contact_s")
        || key.ends_with("_peak_force_n")
        || key.starts_with("damper_peak_")
        || key.starts_with("peak_")
        || matches!(
            key,
            "evaluated_duration_s"
                | "vdv_m_s1_75"
                | "suspension_travel_max_m"
                | "length_m"
                | "tolerance_m"
        )
    {
        Some(NON_NEGATIVE)
    } else {
        None
    }
}

/// Checks every number in `v` (a run's row or an envelope cell, as JSON) against its physical
/// range ([`result_range`]) and [`MAX_RESULT_MAGNITUDE`]; `path` is the dotted path so far.
///
/// # Errors
/// The first value out of range: its path, value and range.
fn check_result_ranges(v: &serde_json::Value, path: &str, key: &str) -> Result<(), String> {
    use serde_json::Value;
    let is_wheel = |k: &str| matches!(k, "fl" | "fr" | "rl" | "rr");
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                let inner = if is_wheel(k) { key } else { k.as_str() };
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                check_result_ranges(x, &p, inner)?;
            }
            Ok(())
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                check_result_ranges(x, &format!("{path}[{i}]"), key)?;
            }
            Ok(())
        }
        Value::Number(n) => {
            let x = n.as_f64().unwrap_or(f64::NAN);
            let value = crate::output::fmt_value(x);
            if let Some((lo, hi, closed)) = result_range(key) {
                let above_lo = if closed { x >= lo } else { x > lo };
                if !(above_lo && x <= hi) {
                    let low = if closed { "≥" } else { ">" };
                    let range = if hi.is_finite() {
                        format!("from {lo} to {hi}")
                    } else {
                        format!("{low} {lo}")
                    };
                    return Err(format!(
                        "{path} = {value} is outside its physical range ({range})"
                    ));
                }
            }
            if n.is_f64() && !(x.is_finite() && x.abs() <= MAX_RESULT_MAGNITUDE) {
                return Err(format!(
                    "{path} = {value} is beyond any result a drive gives (|x| ≤ {MAX_RESULT_MAGNITUDE:e})"
                ));
            }
            Ok(())
        }
        _ => Ok(()),
    }
}

impl ShardFile {
    /// Checks the shard's results as read back: [`results_digest`] against the one recorded,
    /// then every value of every run and envelope cell against its physical range.
    ///
    /// # Errors
    /// A digest that differs (the file was edited or damaged), a value out of range; naming
    /// the run or cell and the field.
    pub fn check_results(&self) -> Result<(), String> {
        let got = results_digest(&self.runs, &self.envelope_cells);
        if got != self.results_digest {
            return Err(format!(
                "its results have digest {got}, not the {} recorded (the file was edited or damaged)",
                self.results_digest
            ));
        }
        for r in &self.runs {
            let v = serde_json::to_value(&r.row).map_err(|e| e.to_string())?;
            check_result_ranges(&v, "", "").map_err(|e| format!("run {}: {e}", r.index))?;
        }
        for c in &self.envelope_cells {
            let v = serde_json::to_value(c).map_err(|e| e.to_string())?;
            check_result_ranges(&v, "", "")
                .map_err(|e| format!("envelope cell {}: {e}", c.index))?;
        }
        Ok(())
    }

    /// The file's JSON (pretty; floats in shortest round-trip form).
    ///
    /// # Errors
    /// Only if serialisation fails (a non-finite float).
    pub fn to_json(&self) -> SimResult<Vec<u8>> {
        let mut v = serde_json::to_vec_pretty(self).map_err(|e| SimError::Format {
            what: "shard file".into(),
            message: e.to_string(),
        })?;
        v.push(b'\n');
        Ok(v)
    }

    /// Parses a shard file's text, checking its format tag and version first; `what` names
    /// the file in errors.
    ///
    /// # Errors
    /// Not JSON (or truncated), another format, another format version, a missing or unknown
    /// field.
    pub fn from_json(text: &str, what: &str) -> SimResult<ShardFile> {
        let err = |message: String| SimError::Format {
            what: format!("shard {what}"),
            message,
        };
        /// The tag and version, read first (the rest is skipped, not held in memory).
        #[derive(Deserialize)]
        struct Head {
            format: Option<serde_json::Value>,
            format_version: Option<serde_json::Value>,
        }
        let head: Head = serde_json::from_str(text).map_err(|e| {
            if e.is_eof() {
                err(format!("the JSON ends early (a truncated file?): {e}"))
            } else if e.is_data() {
                err(format!("not a ridesim shard file: {e}"))
            } else {
                err(format!("not a JSON document: {e}"))
            }
        })?;
        match head.format.as_ref().and_then(|f| f.as_str()) {
            Some(SHARD_FORMAT) => {}
            Some(f) => {
                return Err(err(format!(
                    "format `{f}` is not a ridesim shard (`{SHARD_FORMAT}`)"
                )));
            }
            None => {
                return Err(err(format!(
                    "not a ridesim shard file (no \"format\": \"{SHARD_FORMAT}\")"
                )));
            }
        }
        match head.format_version.as_ref().and_then(|f| f.as_u64()) {
            Some(v) if v == u64::from(SHARD_FORMAT_VERSION) => {}
            v => {
                return Err(err(format!(
                    "shard format version {} is not the version {SHARD_FORMAT_VERSION} this ridesim reads",
                    v.map_or("(missing)".into(), |v| v.to_string())
                )));
            }
        }
        serde_json::from_str(text).map_err(|e| err(format!("invalid shard file: {e}")))
    }

    /// Reads a shard file.
    ///
    /// # Errors
    /// As [`ShardFile::from_json`]; the file cannot be read.
    pub fn read(path: &Path) -> SimResult<ShardFile> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| SimError::io(format!("cannot read shard {}", path.display()), e))?;
        ShardFile::from_json(&text, &path.display().to_string())
    }
}

/// What [`merge`] rebuilds: the report's inputs.
#[derive(Clone, Debug)]
pub struct Merged {
    /// The study.
    pub study: Study,
    /// Every run (in order) and the aggregates; `elapsed_s` is the sum of the shards' wall
    /// times (runs), `threads` the sum of their threads.
    pub result: StudyResult,
    /// The envelope (`None` without class roads); `elapsed_s` and `threads` summed likewise.
    pub envelope: Option<Envelope>,
    /// The command line of the lowest shard without `--shard` (as arguments).
    pub args: Vec<String>,
    /// Number of shards.
    pub shard_count: usize,
}

/// A run for messages: `run 17 (S3, class C, 80 km/h, seed 2, model paper)`.
fn describe_run(study: &Study, i: usize, slot: &StudySlot) -> String {
    format!(
        "run {i} ({}, {}, {} km/h, {}, model {})",
        study.cases[slot.case].label,
        study.roads[slot.road].label,
        study.speeds_kmh[slot.speed],
        slot.seed.map_or("profile".into(), |s| format!("seed {s}")),
        study.models[slot.model].name
    )
}

/// Merges shard files (`(name, shard)` pairs in any order; the names are used in errors) into
/// the inputs of the single-process report. Checks: one format version, one ridesim version
/// (this build's, so that the report is the one this build writes), each shard's settings
/// digest against its settings, one settings digest and one N across the shards; every run
/// index 0..total exactly once, each row the run of its index, one road digest per road
/// realisation; every envelope cell exactly once.
///
/// # Errors
/// The first check that fails, naming the shard file and the run (or cell).
pub fn merge(shards: &[(String, ShardFile)]) -> SimResult<Merged> {
    let bad = |m: String| SimError::Inconsistent(m);
    if shards.is_empty() {
        return Err(bad("no shard files given".into()));
    }
    let mut order: Vec<usize> = (0..shards.len()).collect();
    order.sort_by_key(|&i| shards[i].1.shard_index);
    let (ref0, s0) = &shards[order[0]];
    let version = crate::report::version();
    for &i in &order {
        let (name, s) = &shards[i];
        if s.ridesim_version != version {
            return Err(bad(format!(
                "shard {name}: written by ridesim {}, but this is ridesim {version}: merge with the version that ran the shards",
                s.ridesim_version
            )));
        }
        let digest = s.settings.digest();
        if digest != s.settings_digest {
            return Err(bad(format!(
                "shard {name}: its settings have digest {digest}, not the {} recorded (the file was edited or damaged)",
                s.settings_digest
            )));
        }
        s.check_results()
            .map_err(|e| bad(format!("shard {name}: {e}")))?;
        if s.settings_digest != s0.settings_digest {
            return Err(bad(format!(
                "shard {name}: belongs to another sweep than {ref0} (settings digest {} vs {}: different {})",
                s.settings_digest,
                s0.settings_digest,
                s.settings.differences(&s0.settings)
            )));
        }
        if s.shard_count != s0.shard_count {
            return Err(bad(format!(
                "shard {name}: is shard {} of {}, but {ref0} is of {} shards",
                s.shard_index, s.shard_count, s0.shard_count
            )));
        }
        if s.shard_index >= s.shard_count {
            return Err(bad(format!(
                "shard {name}: shard index {} is not below its count {}",
                s.shard_index, s.shard_count
            )));
        }
    }
    let study = s0.settings.to_study().map_err(|e| {
        bad(format!(
            "shard {ref0}: its settings do not make a study: {e}"
        ))
    })?;
    let slots = study.slots();
    let total = slots.len();
    let total_cells = study
        .envelope_setup()
        .map_or(0, |(c, _)| c.len() * study.cases.len());
    let mut owner: Vec<Option<usize>> = vec![None; total];
    let mut rows: Vec<Option<RunRow>> = vec![None; total];
    // One realisation per road, seed and road band (a rung may change the band's upper edge).
    type Realisation = (usize, Option<u64>, Option<u64>);
    let mut road_digest: HashMap<Realisation, (String, usize, usize)> = HashMap::new();
    for &si in &order {
        let (name, s) = &shards[si];
        if s.total_runs != total || s.total_cells != total_cells {
            return Err(bad(format!(
                "shard {name}: says the sweep has {} runs and {} envelope cells, its settings make {total} and {total_cells}",
                s.total_runs, s.total_cells
            )));
        }
        for r in &s.runs {
            let i = r.index;
            let Some(slot) = slots.get(i) else {
                return Err(bad(format!(
                    "shard {name}: run {i} is beyond the sweep's {total} runs"
                )));
            };
            let what = describe_run(&study, i, slot);
            let row = &r.row;
            let matches = row.model == study.models[slot.model].name
                && row.tire_set == study.cases[slot.case].label
                && row.road == study.roads[slot.road].label
                && row.speed_kmh.to_bits() == study.speeds_kmh[slot.speed].to_bits()
                && row.seed == slot.seed;
            if !matches {
                return Err(bad(format!(
                    "shard {name}: {what} holds the row of another run ({}, {}, {} km/h, seed {:?}, model {})",
                    row.tire_set, row.road, row.speed_kmh, row.seed, row.model
                )));
            }
            if let Some(o) = owner[i] {
                return Err(bad(format!(
                    "shard {name}: {what} is also in {}",
                    shards[o].0
                )));
            }
            let band = study.models[slot.model]
                .road_n_max_cycles_per_m
                .map(f64::to_bits);
            let realisation = (slot.road, slot.seed, band);
            match road_digest.get(&realisation) {
                Some((d, o, j)) if *d != row.road_digest => {
                    return Err(bad(format!(
                        "shard {name}: {what} drove road digest {}, but {} in {} drove {d} on the same road realisation",
                        row.road_digest,
                        describe_run(&study, *j, &slots[*j]),
                        shards[*o].0
                    )));
                }
                Some(_) => {}
                None => {
                    road_digest.insert(realisation, (row.road_digest.clone(), si, i));
                }
            }
            owner[i] = Some(si);
            rows[i] = Some(row.clone());
        }
    }
    let given = || {
        let mut ks: Vec<usize> = shards.iter().map(|(_, s)| s.shard_index).collect();
        ks.sort_unstable();
        ks.dedup();
        let ks: Vec<String> = ks.iter().map(usize::to_string).collect();
        format!("shards given: {} of {}", ks.join(","), s0.shard_count)
    };
    if let Some(i) = owner.iter().position(Option::is_none) {
        let more = owner.iter().filter(|o| o.is_none()).count() - 1;
        let more = if more > 0 {
            format!(" (and {more} more runs)")
        } else {
            String::new()
        };
        return Err(bad(format!(
            "{} is in no shard{more}; {}",
            describe_run(&study, i, &slots[i]),
            given()
        )));
    }
    // Envelope cells.
    let classes = study.envelope_setup().map(|(c, _)| c).unwrap_or_default();
    let describe_cell = |j: usize| {
        let nc = classes.len().max(1);
        format!(
            "envelope cell {j} ({}, class {})",
            study.cases.get(j / nc).map_or("?", |c| c.label.as_str()),
            classes.get(j % nc).map_or("?", |c| c.letter())
        )
    };
    let mut cell_owner: Vec<Option<usize>> = vec![None; total_cells];
    let mut cells: Vec<ComputedCell> = Vec::with_capacity(total_cells);
    for &si in &order {
        let (name, s) = &shards[si];
        for c in &s.envelope_cells {
            let j = c.index;
            if j >= total_cells {
                return Err(bad(format!(
                    "shard {name}: envelope cell {j} is beyond the envelope's {total_cells} cells"
                )));
            }
            let nc = classes.len();
            if c.cell.tire_set != study.cases[j / nc].label || c.cell.class != classes[j % nc] {
                return Err(bad(format!(
                    "shard {name}: {} holds the cell of {}, class {}",
                    describe_cell(j),
                    c.cell.tire_set,
                    c.cell.class.letter()
                )));
            }
            if let Some(o) = cell_owner[j] {
                return Err(bad(format!(
                    "shard {name}: {} is also in {}",
                    describe_cell(j),
                    shards[o].0
                )));
            }
            cell_owner[j] = Some(si);
            cells.push(c.clone());
        }
    }
    if let Some(j) = cell_owner.iter().position(Option::is_none) {
        return Err(bad(format!(
            "{} is in no shard; {}",
            describe_cell(j),
            given()
        )));
    }
    let mut ks: Vec<usize> = shards.iter().map(|(_, s)| s.shard_index).collect();
    ks.sort_unstable();
    if let Some(w) = ks.windows(2).find(|w| w[0] == w[1]) {
        let names: Vec<&str> = shards
            .iter()
            .filter(|(_, s)| s.shard_index == w[0])
            .map(|(n, _)| n.as_str())
            .collect();
        return Err(bad(format!(
            "shard {} of {} is given twice: {}",
            w[0],
            s0.shard_count,
            names.join(" and ")
        )));
    }
    let runs: Vec<RunRow> = rows.into_iter().map(|r| r.expect("checked")).collect();
    let aggregates = aggregate(&runs);
    let sum = |f: &dyn Fn(&ShardFile) -> f64| shards.iter().map(|(_, s)| f(s)).sum::<f64>();
    let threads: usize = shards.iter().map(|(_, s)| s.threads).sum();
    let result = StudyResult {
        runs,
        aggregates,
        elapsed_s: sum(&|s| s.elapsed_s),
        threads,
    };
    let envelope = study.envelope_setup().map(|(classes, options)| {
        assemble_envelope(
            &study.cases,
            &classes,
            &study.settings,
            &options,
            cells,
            sum(&|s| s.envelope_elapsed_s),
            threads,
        )
    });
    Ok(Merged {
        args: s0.args.clone(),
        shard_count: s0.shard_count,
        study,
        result,
        envelope,
    })
}

/// Reads the shard files at `paths` (a folder stands for the `*.json` files in it, in name
/// order) and merges them ([`merge`]).
///
/// # Errors
/// As [`ShardFile::read`] and [`merge`]; a folder without shard files.
pub fn merge_files(paths: &[&Path]) -> SimResult<Merged> {
    let mut files = Vec::new();
    for p in paths {
        if p.is_dir() {
            let mut found: Vec<std::path::PathBuf> = std::fs::read_dir(p)
                .map_err(|e| SimError::io(format!("cannot read folder {}", p.display()), e))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.is_file() && f.extension().is_some_and(|x| x == "json"))
                .collect();
            found.sort();
            if found.is_empty() {
                return Err(SimError::Inconsistent(format!(
                    "folder {} holds no shard files (*.json)",
                    p.display()
                )));
            }
            files.extend(found);
        } else {
            files.push(p.to_path_buf());
        }
    }
    let shards = files
        .iter()
        .map(|f| Ok((f.display().to_string(), ShardFile::read(f)?)))
        .collect::<SimResult<Vec<_>>>()?;
    merge(&shards)
}

/// Runs every shard of `n` in this process (for checks and tests: the merge of these equals
/// [`Study::run`] and [`Study::envelope`]).
///
/// # Errors
/// As [`run_shard`].
pub fn run_all_shards(
    study: &Study,
    n: usize,
    cancel: Option<&CancelToken>,
) -> SimResult<Vec<ShardFile>> {
    let plan = study.shard_plan(n)?;
    (0..n)
        .map(|k| {
            run_shard(
                study,
                &plan,
                k,
                &[],
                &StudyOptions {
                    cancel,
                    ..Default::default()
                },
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use ridesim_road::Iso8608Class;

    fn small() -> Study {
        let mut s = Study::paper_default();
        // Two rungs with different road bands: different realisations on the same seed.
        s.models
            .retain(|m| m.name == "paper" || m.name == "realistic");
        assert_eq!(s.models.len(), 2);
        s.cases.truncate(2);
        s.roads = vec![
            StudyRoad::class(Iso8608Class::B),
            StudyRoad::class(Iso8608Class::D),
        ];
        s.speeds_kmh = vec![60.0, 100.0];
        s.seeds = vec![1, 2];
        s.length_m = 300.0;
        s
    }

    #[test]
    fn every_run_and_cell_is_in_exactly_one_shard() {
        let s = small();
        let (runs, cells) = (s.run_count(), 4);
        for n in (1..=7).chain([runs + cells + 5]) {
            let plan = s.shard_plan(n).unwrap();
            assert_eq!(plan.runs.len(), n);
            let mut r: Vec<usize> = plan.runs.concat();
            r.sort_unstable();
            assert_eq!(r, (0..runs).collect::<Vec<_>>(), "N = {n}");
            let mut c: Vec<usize> = plan.cells.concat();
            c.sort_unstable();
            assert_eq!(c, (0..cells).collect::<Vec<_>>(), "N = {n}");
            // Deterministic: the same plan every time.
            assert_eq!(plan, s.shard_plan(n).unwrap());
        }
        assert!(s.shard_plan(0).is_err());
    }

    #[test]
    fn the_paper_sweep_balances() {
        // Greedy longest-first is within 4/3 of the optimum (Graham 1969); with thousands of
        // runs of a few distinct costs it is far better: measured 1.0000 at N = 4 and 1.0040
        // at N = 16 (see docs/cluster.md).
        let s = Study::paper_default();
        for (n, bound) in [(4, 1.01), (16, 1.02)] {
            let plan = s.shard_plan(n).unwrap();
            let imbalance = plan.imbalance();
            let total: u64 = plan.load_steps.iter().sum();
            eprintln!(
                "paper default, N = {n}: max/mean shard cost {imbalance:.4} ({} runs, {} cells, {total} steps)",
                s.run_count(),
                plan.cells.concat().len()
            );
            assert!(imbalance <= bound, "N = {n}: {imbalance}");
        }
    }

    #[test]
    fn a_sweep_beyond_one_study_plans_into_shards() {
        // docs/cluster.md's example: 100x the paper's sweep (300 seeds, 270 000 runs) is more
        // than one process accepts but plans into 64 shards of about 4200 runs each.
        let mut s = Study::paper_default();
        s.seeds = (1..=300).collect();
        assert_eq!(s.run_count(), 270_000);
        assert!(s.check().is_err());
        let plan = s.shard_plan(64).unwrap();
        let sizes: Vec<usize> = plan.runs.iter().map(Vec::len).collect();
        assert_eq!(sizes.iter().sum::<usize>(), 270_000);
        assert!(
            sizes.iter().all(|&k| k <= crate::study::MAX_RUNS),
            "{sizes:?}"
        );
        // 900 units of 300 runs over 64 shards (14 each): measured max/mean 1.0217.
        assert!(plan.imbalance() < 1.05, "{}", plan.imbalance());
        // Beyond the sweep limit: refused, naming the limit.
        s.seeds = (1..=3704).collect();
        assert!(s.run_count() > crate::study::MAX_SWEEP_RUNS);
        let e = s.shard_plan(64).unwrap_err().to_string();
        assert!(e.contains("more than the 1000000"), "{e}");
    }

    #[test]
    fn the_spec_round_trips_through_json() {
        let mut s = small();
        let p = TwoTrackProfile::new(
            0.05,
            (0..4000).map(|i| 1e-3 * (0.37 * i as f64).sin()).collect(),
            (0..4000)
                .map(|i| 1e-3 * (0.29 * i as f64).cos() / 3.0)
                .collect(),
        )
        .unwrap();
        s.roads.push(StudyRoad {
            label: "wavy".into(),
            source: RoadSource::profile(p, "wavy.csv"),
        });
        let spec = StudySpec::of(&s);
        let text = serde_json::to_string(&spec).unwrap();
        let back: StudySpec = serde_json::from_str(&text).unwrap();
        assert_eq!(back, spec);
        assert_eq!(back.digest(), spec.digest());
        let rebuilt = back.to_study().unwrap();
        assert_eq!(StudySpec::of(&rebuilt), spec);
        assert_eq!(rebuilt.run_count(), s.run_count());
        // Another seed list is another sweep.
        let mut other = spec.clone();
        other.seeds = vec![1, 3];
        assert_ne!(other.digest(), spec.digest());
        // A damaged profile is refused by its digest.
        let mut damaged = spec.clone();
        if let Some(RoadEntry::Profile { left_m, .. }) = damaged.roads.last_mut() {
            left_m[7] += 1e-9;
        }
        let e = damaged.to_study().unwrap_err().to_string();
        assert!(e.contains("road `wavy`") && e.contains("digest"), "{e}");
    }

    #[test]
    fn floats_round_trip_exactly() {
        // Values whose shortest form needs 17 digits, where a fast parser may be 1 ulp off.
        let xs = [
            0.1 + 0.2,
            1.0 / 3.0,
            2.0_f64.sqrt() * 1e-300,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            std::f64::consts::LN_2 * 1.000_000_1,
            9007199254740993.0,
        ];
        let mut v: Vec<f64> = xs.to_vec();
        let mut x = 0.123456789_f64;
        for _ in 0..10_000 {
            x = (x * 3.999_999_9 * (1.0 - x)).abs();
            v.push(x * 1e-3);
        }
        let back: Vec<f64> = serde_json::from_str(&serde_json::to_string(&v).unwrap()).unwrap();
        assert!(v.iter().zip(&back).all(|(a, b)| a.to_bits() == b.to_bits()));
    }

    #[test]
    fn merged_shards_equal_the_single_run_bit_for_bit() {
        let s = small();
        let single = s.run(&StudyOptions::default()).unwrap();
        let envelope = s.envelope(None).unwrap().unwrap();
        for n in [3, 40] {
            let shards: Vec<(String, ShardFile)> = run_all_shards(&s, n, None)
                .unwrap()
                .into_iter()
                .rev()
                .map(|f| {
                    // Through the file format.
                    let text = String::from_utf8(f.to_json().unwrap()).unwrap();
                    let back = ShardFile::from_json(&text, "x").unwrap();
                    assert_eq!(back.to_json().unwrap(), text.as_bytes());
                    (format!("s{}", f.shard_index), back)
                })
                .collect();
            let m = merge(&shards).unwrap();
            assert_eq!(
                serde_json::to_string(&m.result.runs).unwrap(),
                serde_json::to_string(&single.runs).unwrap()
            );
            assert_eq!(
                serde_json::to_string(&m.result.aggregates).unwrap(),
                serde_json::to_string(&single.aggregates).unwrap()
            );
            let (mut a, mut b) = (m.envelope.unwrap(), envelope.clone());
            (a.elapsed_s, a.threads, b.elapsed_s, b.threads) = (0.0, 0, 0.0, 0);
            assert_eq!(
                serde_json::to_string(&a).unwrap(),
                serde_json::to_string(&b).unwrap()
            );
        }
    }

    #[test]
    fn damaged_or_edited_results_are_refused() {
        let s = small();
        let shards: Vec<(String, ShardFile)> = run_all_shards(&s, 2, None)
            .unwrap()
            .into_iter()
            .map(|f| (format!("s{}", f.shard_index), f))
            .collect();
        merge(&shards).unwrap();
        let text = String::from_utf8(shards[0].1.to_json().unwrap()).unwrap();
        let merge_text = |t: &str| {
            let mut v = shards.clone();
            v[0].1 = ShardFile::from_json(t, "s0")?;
            merge(&v).map(drop)
        };
        // One digit of one result changed (a bit flip in a number): the digest differs.
        let at = text.find("\"dynamic_load_rms_n\": ").unwrap() + 22;
        let mut flipped = text.clone().into_bytes();
        flipped[at] = if flipped[at] == b'1' { b'2' } else { b'1' };
        let e = merge_text(std::str::from_utf8(&flipped).unwrap())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("shard s0") && e.contains("results have digest"),
            "{e}"
        );
        // An edit that also recomputes the digest is caught by the physical ranges.
        let edit = |f: &dyn Fn(&mut ShardFile)| {
            let mut v = shards.clone();
            f(&mut v[0].1);
            v[0].1.results_digest = results_digest(&v[0].1.runs, &v[0].1.envelope_cells);
            merge(&v).unwrap_err().to_string()
        };
        let e = edit(&|f| {
            f.runs[0].row.simulated.wheels.get_mut("fl").unwrap().dlc = -1e308;
        });
        assert!(
            e.contains("simulated.wheels.fl.dlc = -1e308 is outside its physical range (≥ 0)"),
            "{e}"
        );
        let e = edit(&|f| {
            f.runs[0]
                .row
                .simulated
                .wheels
                .get_mut("rr")
                .unwrap()
                .lift_off_fraction = 1.5;
        });
        assert!(
            e.contains("lift_off_fraction = 1.5") && e.contains("from 0 to 1"),
            "{e}"
        );
        let e = edit(&|f| f.runs[0].row.simulated.body.heave_acc_wk_rms_m_s2 = 3.9e99);
        assert!(e.contains("beyond any result"), "{e}");
        let e = edit(&|f| f.runs[0].row.speed_kmh = 0.0);
        assert!(e.contains("speed_kmh = 0") && e.contains("> 0"), "{e}");
        // Every honest value is inside its range (the merge above), and a value at a range's
        // edge too.
        let mut v = shards.clone();
        v[0].1.runs[0]
            .row
            .simulated
            .wheels
            .get_mut("fl")
            .unwrap()
            .lift_off_fraction = 1.0;
        v[0].1.results_digest = results_digest(&v[0].1.runs, &v[0].1.envelope_cells);
        merge(&v).unwrap();
    }

    #[test]
    fn shard_arguments_and_environments() {
        assert_eq!(parse_shard("2/4").unwrap(), (2, 4));
        for bad in [
            "4/4",
            "0/0",
            "x",
            "1",
            "-1/4",
            "1/4/2",
            "",
            "0/100001",
            "0/99999999999999999999",
            " 1/3",
            "1/3 ",
            "1 /3",
            "+1/3",
            "1/+3",
            "1/3\n",
            "١/3",
        ] {
            assert!(parse_shard(bad).is_err(), "{bad}");
        }
        let env = |pairs: &[(&str, &str)]| {
            let m: HashMap<String, String> = pairs
                .iter()
                .map(|(a, b)| (a.to_string(), b.to_string()))
                .collect();
            move |k: &str| m.get(k).cloned()
        };
        let slurm = [
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_COUNT", "8"),
        ];
        assert_eq!(shard_from_env(env(&slurm)).unwrap(), (3, 8));
        let full = [
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_COUNT", "8"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_MAX", "7"),
            ("SLURM_ARRAY_TASK_STEP", "1"),
        ];
        assert_eq!(shard_from_env(env(&full)).unwrap(), (3, 8));
        let offset = [
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_COUNT", "8"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
        ];
        let e = shard_from_env(env(&offset)).unwrap_err().to_string();
        assert!(e.contains("SLURM_ARRAY_TASK_MIN=1"), "{e}");
        let step = [
            ("SLURM_ARRAY_TASK_ID", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
            ("SLURM_ARRAY_TASK_STEP", "2"),
        ];
        assert!(shard_from_env(env(&step)).is_err());
        let k8s = [("JOB_COMPLETION_INDEX", "5"), ("RIDESIM_SHARD_COUNT", "6")];
        assert_eq!(shard_from_env(env(&k8s)).unwrap(), (5, 6));
        let e = shard_from_env(env(&[("JOB_COMPLETION_INDEX", "5")]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("RIDESIM_SHARD_COUNT"), "{e}");
        let e = shard_from_env(env(&[])).unwrap_err().to_string();
        for v in [
            "SLURM_ARRAY_TASK_ID",
            "SLURM_ARRAY_TASK_COUNT",
            "JOB_COMPLETION_INDEX",
            "RIDESIM_SHARD_COUNT",
        ] {
            assert!(e.contains(v), "{e}");
        }
        let over = [("JOB_COMPLETION_INDEX", "6"), ("RIDESIM_SHARD_COUNT", "6")];
        assert!(shard_from_env(env(&over)).is_err());
    }

    #[test]
    fn command_line_options_are_removed_and_replaced() {
        let a: Vec<String> = [
            "ridesim",
            "compare",
            "--shard",
            "1/4",
            "--out=x.json",
            "--seeds",
            "1",
        ]
        .map(String::from)
        .to_vec();
        assert_eq!(
            without_option(&a, "--shard"),
            ["ridesim", "compare", "--out=x.json", "--seeds", "1"]
        );
        assert_eq!(
            with_option(&without_option(&a, "--shard"), "--out", "rep"),
            ["ridesim", "compare", "--out=rep", "--seeds", "1"]
        );
        let b: Vec<String> = ["ridesim", "compare", "--out", "x.json", "-q"]
            .map(String::from)
            .to_vec();
        assert_eq!(
            with_option(&b, "--out", "rep"),
            ["ridesim", "compare", "--out", "rep", "-q"]
        );
        assert_eq!(
            with_option(&b[..2], "--out", "rep"),
            ["ridesim", "compare", "--out", "rep"]
        );
    }
}
