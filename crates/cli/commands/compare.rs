//! `ridesim compare`: the main job. Sweeps tire sets × road classes × speeds × road realisations,
//! every tire set driving the very same road realisations (common random numbers), in parallel
//! (rayon) with a progress bar; writes summary.json, summary.csv, report.md and plots into an
//! output folder, atomically (built in a temporary folder, renamed at the end).

use super::drive::{DrivePlan, SimOptions};
use crate::inputs::{Case, parse_tire_set, select_cases};
use crate::plot::chart::{LineChart, Scatter, Series};
use anyhow::{Context, Result, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use ridesim_model::{ModelOptions, Wheel};
use ridesim_road::{Iso8608Class, RoadSpec, TwoTrackProfile};
use ridesim_solver::{DriveSummary, Flow, Observer, ObserverError, StepSample};
use serde::Serialize;
use serde_json::json;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// Arguments of `ridesim compare`.
#[derive(Args, Debug)]
pub struct CompareArgs {
    /// Paper scenarios to compare (default all 12).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub scenarios: Vec<i64>,
    /// Extra custom tire sets FRONT,REAR (repeatable; built-in names or tire JSON files).
    #[arg(long)]
    pub tires: Vec<String>,
    /// Vehicle JSON file (default: the paper's vehicle).
    #[arg(long)]
    pub vehicle: Option<PathBuf>,
    /// ISO 8608 classes (default A,B,C,D,E).
    #[arg(long, value_delimiter = ',')]
    pub classes: Vec<String>,
    /// Road JSON files to use instead of (or besides, with --classes) the class presets.
    #[arg(long)]
    pub road: Vec<PathBuf>,
    /// Speeds, km/h (default 50,80,110).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub speeds_kmh: Vec<f64>,
    /// Road realisation seeds (default 1,2,3); they replace the seed of road files too.
    #[arg(long, value_delimiter = ',')]
    pub seeds: Vec<String>,
    /// Drive length per run, m.
    #[arg(long, default_value_t = 2000.0, allow_negative_numbers = true)]
    pub length_m: f64,
    /// Solver options.
    #[command(flatten)]
    pub sim: SimOptions,
    /// Output folder.
    #[arg(long, default_value = "ridesim-report")]
    pub out: PathBuf,
    /// Replace an existing report in the output folder.
    #[arg(long)]
    pub force: bool,
    /// Run on one thread (results are identical; for checking and profiling).
    #[arg(long)]
    pub serial: bool,
    /// Also record one MCAP file per run into `OUT/mcap/` (large: use with small sweeps).
    #[arg(long)]
    pub mcap: bool,
}

/// One road of the sweep.
#[derive(Clone, Debug)]
struct RoadItem {
    label: String,
    spec: RoadSpec,
    from_file: bool,
}

/// One run's result row.
#[derive(Serialize, Clone, Debug)]
pub struct RunRow {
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
    /// Road seed.
    pub seed: u64,
    /// FNV-1a digest of the road profile driven (identical for every tire set: common random numbers).
    pub road_digest: String,
    /// Simulated statistics.
    pub simulated: DriveSummary,
    /// Frequency-domain expectation (linear model).
    pub spectral: DriveSummary,
}

fn fnv1a(profile: &TwoTrackProfile) -> String {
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

/// Flat metric list of a run (name, value); the CSV columns and the aggregated quantities.
fn metrics(r: &RunRow) -> Vec<(String, f64)> {
    let mut v = Vec::new();
    for (prefix, s) in [("", &r.simulated), ("spectral_", &r.spectral)] {
        for w in Wheel::ALL {
            let ws = s.wheel(w);
            let k = w.key();
            v.push((format!("{prefix}dlc_{k}"), ws.dlc));
            v.push((
                format!("{prefix}dynamic_load_rms_n_{k}"),
                ws.dynamic_load_rms_n,
            ));
            v.push((
                format!("{prefix}lift_off_fraction_{k}"),
                ws.lift_off_fraction,
            ));
            v.push((
                format!("{prefix}suspension_travel_rms_m_{k}"),
                ws.suspension_travel_rms_m,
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
        v.push((format!("{prefix}heave_acc_rms_m_s2"), b.heave_acc_rms_m_s2));
        v.push((
            format!("{prefix}heave_acc_wk_rms_m_s2"),
            b.heave_acc_wk_rms_m_s2,
        ));
        v.push((format!("{prefix}vdv_m_s1_75"), b.vdv_m_s1_75));
        v.push((
            format!("{prefix}roll_acc_rms_rad_s2"),
            b.roll_acc_rms_rad_s2,
        ));
        v.push((
            format!("{prefix}pitch_acc_rms_rad_s2"),
            b.pitch_acc_rms_rad_s2,
        ));
    }
    v
}

/// Two-sided 95 % Student-t quantile for `dof` degrees of freedom.
fn t95(dof: usize) -> f64 {
    const T: [f64; 10] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
    ];
    if dof == 0 {
        f64::NAN
    } else if dof <= 10 {
        T[dof - 1]
    } else {
        1.96 + 2.4 / dof as f64
    }
}

/// Mean and 95 % confidence half-width of the mean.
fn mean_ci(x: &[f64]) -> (f64, f64) {
    let n = x.len();
    let m = x.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return (m, f64::NAN);
    }
    let var = x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1) as f64;
    (m, t95(n - 1) * (var / n as f64).sqrt())
}

/// Aggregated row: mean and CI over seeds for one (tire set, road, speed).
#[derive(Serialize, Clone, Debug)]
pub struct AggRow {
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
}

fn aggregate(runs: &[RunRow]) -> Vec<AggRow> {
    type Key = (String, String, u64);
    let mut groups: Vec<(Key, Vec<&RunRow>)> = Vec::new();
    for r in runs {
        let key = (r.tire_set.clone(), r.road.clone(), r.speed_kmh.to_bits());
        match groups.iter_mut().find(|(k, _)| *k == key) {
            Some((_, v)) => v.push(r),
            None => groups.push((key, vec![r])),
        }
    }
    groups
        .into_iter()
        .map(|((tire_set, road, _), rs)| {
            let per_run: Vec<Vec<(String, f64)>> = rs.iter().map(|r| metrics(r)).collect();
            let mut mean = BTreeMap::new();
            let mut ci95 = BTreeMap::new();
            for (i, (n, _)) in per_run[0].iter().enumerate() {
                let xs: Vec<f64> = per_run.iter().map(|m| m[i].1).collect();
                let (m, c) = mean_ci(&xs);
                mean.insert(n.clone(), m);
                ci95.insert(n.clone(), c);
            }
            AggRow {
                tire_set,
                scenario: rs[0].scenario,
                road,
                speed_kmh: rs[0].speed_kmh,
                seeds: rs.len(),
                mean,
                ci95,
            }
        })
        .collect()
}

fn parse_seed(s: &str) -> Result<u64> {
    s.trim()
        .parse::<u64>()
        .with_context(|| format!("--seeds: seed must be a non-negative integer, got `{s}`"))
}

fn parse_class(s: &str) -> Result<Iso8608Class> {
    s.trim()
        .parse::<Iso8608Class>()
        .map_err(|e| anyhow::anyhow!("--classes: {e}"))
}

/// The MCAP file of one run of `--mcap` (portable name from the set, road, speed and seed).
fn record_path(out: &Path, tire_set: &str, road: &str, speed_kmh: f64, seed: u64) -> PathBuf {
    let road: String = road
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
        .collect();
    out.join("mcap").join(format!(
        "{tire_set}_{road}_{speed_kmh:.0}kmh_seed{seed}.mcap"
    ))
}

struct NoObserver;

impl Observer for NoObserver {
    fn observe(&mut self, _s: &StepSample) -> Result<Flow, ObserverError> {
        Ok(Flow::Continue)
    }
}

/// Everything of a finished sweep.
pub struct Sweep {
    /// Per-run rows, in (tire set, road, speed, seed) order.
    pub runs: Vec<RunRow>,
    /// Aggregates over seeds.
    pub aggregates: Vec<AggRow>,
    /// Wall-clock time, s.
    pub elapsed_s: f64,
    /// Threads used.
    pub threads: usize,
}

/// Runs the sweep (no files written).
fn sweep(
    args: &CompareArgs,
    cases: &[(String, Case)],
    roads: &[RoadItem],
    speeds: &[f64],
    seeds: &[u64],
    mcap_dir: Option<&Path>,
) -> Result<Sweep> {
    let start = Instant::now();
    // Resolve every plan first so bad input fails before any work.
    struct Job {
        case: usize,
        road: usize,
        speed: usize,
        plan: DrivePlan,
    }
    let mut jobs = Vec::new();
    for (ci, (_, case)) in cases.iter().enumerate() {
        for (ri, road) in roads.iter().enumerate() {
            for (si, &speed) in speeds.iter().enumerate() {
                for &seed in seeds {
                    // --seeds sets the realisation of every road, road files included.
                    let mut spec = road.spec.clone();
                    spec.seed = seed;
                    let length = if road.from_file {
                        None
                    } else {
                        Some(args.length_m)
                    };
                    let plan = DrivePlan::new(
                        case.clone(),
                        spec,
                        road.from_file,
                        speed,
                        length,
                        None,
                        &args.sim,
                    )?;
                    jobs.push(Job {
                        case: ci,
                        road: ri,
                        speed: si,
                        plan,
                    });
                }
            }
        }
    }
    // Common random numbers: one profile per distinct road spec, shared by every tire set and speed.
    let mut profiles: Vec<(RoadSpec, Arc<TwoTrackProfile>, String)> = Vec::new();
    let mut job_profile = Vec::with_capacity(jobs.len());
    for j in &jobs {
        let idx = match profiles.iter().position(|(s, _, _)| *s == j.plan.road) {
            Some(i) => i,
            None => {
                let p = j.plan.profile()?;
                let digest = fnv1a(&p);
                profiles.push((j.plan.road.clone(), Arc::new(p), digest));
                profiles.len() - 1
            }
        };
        job_profile.push(idx);
    }
    // The spectral expectation does not depend on the seed: one per (tire set, road, speed).
    // `first_job[k]` is the first job of spectral key k, the one that computes it.
    let mut spectral_keys: Vec<(usize, usize, usize)> = Vec::new();
    let mut first_job = Vec::new();
    let mut job_spectral = Vec::with_capacity(jobs.len());
    for (i, j) in jobs.iter().enumerate() {
        let key = (j.case, j.road, j.speed);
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
    let spectral: Vec<DriveSummary> = if args.serial {
        first_job.iter().map(|&i| jobs[i].plan.spectral()).collect()
    } else {
        first_job
            .par_iter()
            .map(|&i| jobs[i].plan.spectral())
            .collect()
    };
    let bar = ProgressBar::new(jobs.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("compare [{bar:40}] {pos}/{len} runs, {per_sec}, eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let run_one = |i: usize| -> Result<RunRow> {
        let j = &jobs[i];
        let (_, profile, digest) = &profiles[job_profile[i]];
        let case = &cases[j.case];
        let (road, speed_kmh, seed) = (&roads[j.road].label, speeds[j.speed], j.plan.road.seed);
        let simulated = match mcap_dir {
            None => j.plan.run(profile, &mut NoObserver)?.0,
            Some(dir) => {
                let path = record_path(dir, &case.0, road, speed_kmh, seed);
                super::drive::run_recorded(&j.plan, profile, &path)?
            }
        };
        bar.inc(1);
        Ok(RunRow {
            scenario: case.1.scenario,
            tire_set: case.0.clone(),
            name: case.1.name.clone(),
            front_tire: case.1.vehicle.tires.front.name.clone(),
            rear_tire: case.1.vehicle.tires.rear.name.clone(),
            road: road.clone(),
            speed_kmh,
            seed,
            road_digest: digest.clone(),
            simulated,
            spectral: spectral[job_spectral[i]].clone(),
        })
    };
    let threads = if args.serial {
        1
    } else {
        rayon::current_num_threads()
    };
    let runs: Vec<RunRow> = if args.serial {
        (0..jobs.len()).map(run_one).collect::<Result<_>>()?
    } else {
        (0..jobs.len())
            .into_par_iter()
            .map(run_one)
            .collect::<Result<_>>()?
    };
    bar.finish_and_clear();
    let aggregates = aggregate(&runs);
    Ok(Sweep {
        runs,
        aggregates,
        elapsed_s: start.elapsed().as_secs_f64(),
        threads,
    })
}

/// Appends `,value` (empty for a non-finite value: no NaN in the CSV).
fn push_cell(s: &mut String, v: f64) {
    s.push(',');
    if v.is_finite() {
        let _ = write!(s, "{v}");
    }
}

fn csv(sweep: &Sweep) -> String {
    let names: Vec<String> = metrics(&sweep.runs[0])
        .into_iter()
        .map(|(n, _)| n)
        .collect();
    let mut s =
        String::from("kind,tire_set,scenario,front_tire,rear_tire,road,speed_kmh,seed,road_digest");
    for n in &names {
        s.push(',');
        s.push_str(n);
    }
    s.push('\n');
    for r in &sweep.runs {
        let _ = write!(
            s,
            "run,{},{},{},{},{},{},{},{}",
            r.tire_set,
            r.scenario.map_or(String::new(), |n| n.to_string()),
            r.front_tire,
            r.rear_tire,
            r.road,
            r.speed_kmh,
            r.seed,
            r.road_digest
        );
        for (_, v) in metrics(r) {
            push_cell(&mut s, v);
        }
        s.push('\n');
    }
    for a in &sweep.aggregates {
        for (kind, map) in [("mean", &a.mean), ("ci95", &a.ci95)] {
            let _ = write!(
                s,
                "{kind},{},{},,,{},{},,",
                a.tire_set,
                a.scenario.map_or(String::new(), |n| n.to_string()),
                a.road,
                a.speed_kmh
            );
            for n in &names {
                push_cell(&mut s, map[n]);
            }
            s.push('\n');
        }
    }
    s
}

fn front(a: &AggRow, m: &str) -> (f64, f64) {
    let k = |w: &str| format!("{m}_{w}");
    (
        0.5 * (a.mean[&k("fl")] + a.mean[&k("fr")]),
        0.5 * (a.ci95[&k("fl")] + a.ci95[&k("fr")]),
    )
}

fn rear(a: &AggRow, m: &str) -> (f64, f64) {
    let k = |w: &str| format!("{m}_{w}");
    (
        0.5 * (a.mean[&k("rl")] + a.mean[&k("rr")]),
        0.5 * (a.ci95[&k("rl")] + a.ci95[&k("rr")]),
    )
}

fn max_lift(a: &AggRow) -> f64 {
    Wheel::ALL
        .iter()
        .map(|w| a.mean[&format!("lift_off_fraction_{}", w.key())])
        .fold(0.0, f64::max)
}

fn pm(m: f64, c: f64, prec: usize) -> String {
    if c.is_finite() {
        format!("{m:.prec$} ± {c:.prec$}")
    } else {
        format!("{m:.prec$}")
    }
}

fn report(
    args: &CompareArgs,
    sweep: &Sweep,
    cases: &[(String, Case)],
    roads: &[RoadItem],
    speeds: &[f64],
    seeds: &[u64],
    modal: &str,
) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# ridesim compare report\n");
    let _ = writeln!(
        s,
        "{} runs: {} tire sets × {} roads × {} speeds × {} seeds, {:.0} m per run, {} dt = {} s, {} contact. \
         Wall time {:.1} s on {} thread(s).\n",
        sweep.runs.len(),
        cases.len(),
        roads.len(),
        speeds.len(),
        seeds.len(),
        args.length_m,
        args.sim.solver_options().scheme.name(),
        args.sim.dt_s,
        args.sim.solver_options().contact.name(),
        sweep.elapsed_s,
        sweep.threads
    );
    let _ = writeln!(
        s,
        "Every tire set drives the same road realisations (common random numbers; see `road_digest` in summary.csv). \
         Values are means over the seeds ± the 95 % confidence half-width of the mean (Student t). \
         DLC = RMS dynamic tire load / static load (front = mean of FL and FR, rear = mean of RL and RR); \
         Wk RMS = ISO 2631-1 weighted vertical body acceleration at the CG; travel = RMS suspension travel.\n"
    );
    let _ = writeln!(
        s,
        "## Tire sets\n\n| set | front tire | rear tire | description |\n|---|---|---|---|"
    );
    for (label, c) in cases {
        let _ = writeln!(
            s,
            "| {label} | {} | {} | {} |",
            c.vehicle.tires.front.name, c.vehicle.tires.rear.name, c.name
        );
    }
    s.push('\n');
    let _ = writeln!(s, "## Findings\n");
    for road in roads {
        for &v in speeds {
            let rows: Vec<&AggRow> = sweep
                .aggregates
                .iter()
                .filter(|a| a.road == road.label && a.speed_kmh == v)
                .collect();
            if rows.len() < 2 {
                continue;
            }
            let by = |f: &dyn Fn(&AggRow) -> f64| {
                let best = rows.iter().min_by(|a, b| f(a).total_cmp(&f(b))).unwrap();
                let worst = rows.iter().max_by(|a, b| f(a).total_cmp(&f(b))).unwrap();
                (best, worst)
            };
            let (fb, fw) = by(&|a| front(a, "dlc").0);
            let (rb, rw) = by(&|a| rear(a, "dlc").0);
            let (cb, cw) = by(&|a| a.mean["heave_acc_wk_rms_m_s2"]);
            let spread = front(fw, "dlc").0 / front(fb, "dlc").0 - 1.0;
            let ci = rows.iter().map(|a| front(a, "dlc").1).fold(0.0, f64::max);
            // Paired comparison (common random numbers): per seed, the relative front-DLC
            // difference between the two sets on the same road; mean ± 95 % CI over seeds.
            let fdlc = |r: &RunRow| {
                0.5 * (r.simulated.wheel(Wheel::FL).dlc + r.simulated.wheel(Wheel::FR).dlc)
            };
            let paired: Vec<f64> = sweep
                .runs
                .iter()
                .filter(|r| r.tire_set == fw.tire_set && r.road == road.label && r.speed_kmh == v)
                .filter_map(|w| {
                    sweep
                        .runs
                        .iter()
                        .find(|b| {
                            b.tire_set == fb.tire_set
                                && b.road == w.road
                                && b.speed_kmh == v
                                && b.seed == w.seed
                        })
                        .map(|b| 100.0 * (fdlc(w) / fdlc(b) - 1.0))
                })
                .collect();
            let (pm_mean, pm_ci) = mean_ci(&paired);
            let _ = writeln!(
                s,
                "- **{} at {v:.0} km/h**: steadiest front wheel loads {} (DLC {:.4}), least steady {} ({:.4}), a spread of {:.1} % \
                 ({}; paired over the same roads: {}); rear DLC best {} ({:.4}) / worst {} ({:.4}); most comfortable {} (Wk {:.3} m/s²) vs {} ({:.3} m/s²).",
                road.label,
                fb.tire_set,
                front(fb, "dlc").0,
                fw.tire_set,
                front(fw, "dlc").0,
                100.0 * spread,
                if ci.is_finite() && ci > 0.0 {
                    format!("the largest seed-to-seed 95 % CI of a mean is ±{ci:.4}")
                } else {
                    "single seed: no confidence interval".to_string()
                },
                if pm_ci.is_finite() {
                    format!("+{pm_mean:.2} % ± {pm_ci:.2} %")
                } else {
                    format!("+{pm_mean:.2} %")
                },
                rb.tire_set,
                rear(rb, "dlc").0,
                rw.tire_set,
                rear(rw, "dlc").0,
                cb.tire_set,
                cb.mean["heave_acc_wk_rms_m_s2"],
                cw.tire_set,
                cw.mean["heave_acc_wk_rms_m_s2"],
            );
        }
    }
    // Simulated vs spectral agreement.
    let mut worst = 0.0f64;
    for r in &sweep.runs {
        for w in Wheel::ALL {
            let (a, b) = (r.simulated.wheel(w).dlc, r.spectral.wheel(w).dlc);
            if r.simulated.wheel(w).lift_off_fraction < 1e-3 {
                worst = worst.max((a / b - 1.0).abs());
            }
        }
    }
    let _ = writeln!(
        s,
        "\nSimulated vs frequency-domain DLC (runs without lift-off): largest relative difference {:.1} %. \
         The spectral value is the exact expectation of the linear model; the difference is the finite-record \
         scatter (and, with unilateral contact, the effect of lift-off).\n",
        100.0 * worst
    );
    for road in roads {
        for &v in speeds {
            let mut rows: Vec<&AggRow> = sweep
                .aggregates
                .iter()
                .filter(|a| a.road == road.label && a.speed_kmh == v)
                .collect();
            rows.sort_by(|a, b| front(a, "dlc").0.total_cmp(&front(b, "dlc").0));
            let _ = writeln!(
                s,
                "## {} at {v:.0} km/h (ranked by front DLC)\n",
                road.label
            );
            let _ = writeln!(
                s,
                "| rank | set | front DLC | rear DLC | Wk RMS m/s² | front travel mm | rear travel mm | max lift-off | spectral front DLC |"
            );
            let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
            for (i, a) in rows.iter().enumerate() {
                let (f, fc) = front(a, "dlc");
                let (r, rc) = rear(a, "dlc");
                let (ft, _) = front(a, "suspension_travel_rms_m");
                let (rt, _) = rear(a, "suspension_travel_rms_m");
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {} | {} | {:.2} | {:.2} | {:.4} | {:.4} |",
                    i + 1,
                    a.tire_set,
                    pm(f, fc, 4),
                    pm(r, rc, 4),
                    pm(
                        a.mean["heave_acc_wk_rms_m_s2"],
                        a.ci95["heave_acc_wk_rms_m_s2"],
                        3
                    ),
                    ft * 1e3,
                    rt * 1e3,
                    max_lift(a),
                    front(a, "spectral_dlc").0
                );
            }
            s.push('\n');
        }
    }
    let _ = writeln!(s, "## Modal analysis of the tire sets\n\n{modal}");
    let _ = writeln!(
        s,
        "## Plots\n\n- `dlc_by_tire_set.svg/.png`: front and rear DLC per tire set for each road at {:.0} km/h\n\
         - `tradeoff.svg/.png`: comfort (Wk RMS) against road holding (front DLC) per tire set\n\
         - `liftoff_vs_speed.svg/.png`: lift-off fraction against speed on the roughest road\n\
         - `modes_heatmap.svg/.png`: natural frequencies per mode and tire set (the paper's Fig. 4)\n",
        mid(speeds)
    );
    s
}

fn mid(speeds: &[f64]) -> f64 {
    speeds[speeds.len() / 2]
}

fn modal_table(
    cases: &[(String, Case)],
    opts: ModelOptions,
) -> Result<(String, Vec<super::modes::CaseModes>)> {
    let cs: Vec<Case> = cases.iter().map(|c| c.1.clone()).collect();
    let res = super::modes::analyse(&cs, opts)?;
    let mut s = String::from("| set |");
    for m in &res[0].modes {
        let _ = write!(s, " {} |", m.label.describe());
    }
    s.push_str("\n|---|");
    for _ in &res[0].modes {
        s.push_str("---|");
    }
    s.push('\n');
    for ((label, _), r) in cases.iter().zip(&res) {
        let _ = write!(s, "| {label} |");
        for m in &res[0].modes {
            let f = r
                .modes
                .iter()
                .find(|x| x.label == m.label)
                .map_or(f64::NAN, |x| x.undamped_hz);
            let _ = write!(s, " {f:.2} |");
        }
        s.push('\n');
    }
    s.push_str(
        "\nUndamped natural frequencies, Hz (`ridesim modes` gives damping ratios and shapes).\n",
    );
    Ok((s, res))
}

fn plots(
    dir: &Path,
    sweep: &Sweep,
    cases: &[(String, Case)],
    roads: &[RoadItem],
    speeds: &[f64],
    modal: &[super::modes::CaseModes],
    tire_damping: bool,
) -> Result<()> {
    let v = mid(speeds);
    let idx = |label: &str| cases.iter().position(|c| c.0 == label).unwrap_or(0) as f64 + 1.0;
    // DLC relative to the first tire set (common random numbers make these differences precise;
    // the absolute values are in report.md).
    let mut series = Vec::new();
    for (ri, road) in roads.iter().enumerate() {
        for (axle, dashed) in [("front", false), ("rear", true)] {
            let rows: Vec<&AggRow> = sweep
                .aggregates
                .iter()
                .filter(|a| a.road == road.label && a.speed_kmh == v)
                .collect();
            let value = |a: &AggRow| {
                if dashed {
                    rear(a, "dlc").0
                } else {
                    front(a, "dlc").0
                }
            };
            let Some(reference) = rows
                .iter()
                .find(|a| a.tire_set == cases[0].0)
                .map(|a| value(a))
            else {
                continue;
            };
            let pts = rows
                .iter()
                .map(|a| (idx(&a.tire_set), 100.0 * (value(a) / reference - 1.0)))
                .collect();
            series.push(Series {
                label: format!("{} {axle}", road.label),
                points: pts,
                dashed,
                color: ri,
            });
        }
    }
    let dlc = LineChart {
        title: format!("Dynamic load coefficient per tire set at {v:.0} km/h, relative to {}", cases[0].0),
        caption: "solid = front axle, dashed = rear axle; mean over seeds; every set drives the same roads (common random numbers)".into(),
        x_label: "tire set".into(),
        y_label: format!("DLC change vs {} [%]", cases[0].0),
        series,
        x_ticks: Some(cases.iter().map(|c| c.0.clone()).collect()),
    };
    let tradeoff_road = roads
        .iter()
        .find(|r| r.label.contains('C'))
        .unwrap_or(&roads[roads.len() / 2]);
    let pts = sweep
        .aggregates
        .iter()
        .filter(|a| a.road == tradeoff_road.label && a.speed_kmh == v)
        // No error bars: the seed-to-seed scatter is common to all sets (same roads) and would
        // overstate the uncertainty of their differences.
        .map(|a| {
            (
                a.tire_set.clone(),
                a.mean["heave_acc_wk_rms_m_s2"],
                front(a, "dlc").0,
                0.0,
                0.0,
            )
        })
        .collect();
    let trade = Scatter {
        title: format!("Comfort vs road holding, {} at {v:.0} km/h", tradeoff_road.label),
        caption: "lower-left is better: less body acceleration (ISO 2631 Wk) and steadier front wheel loads; mean over seeds, same roads for every set".into(),
        x_label: "heave acceleration Wk RMS [m/s²]".into(),
        y_label: "front DLC".into(),
        points: pts,
    };
    let rough = roads.last().expect("at least one road");
    let lift_series = cases
        .iter()
        .enumerate()
        .map(|(i, (label, _))| Series {
            label: label.clone(),
            points: sweep
                .aggregates
                .iter()
                .filter(|a| &a.tire_set == label && a.road == rough.label)
                .map(|a| (a.speed_kmh, max_lift(a)))
                .collect(),
            dashed: false,
            color: i,
        })
        .collect();
    let lift = LineChart {
        title: format!("Wheel lift-off on {}", rough.label),
        caption: "fraction of time the most-lifting wheel has zero load, mean over seeds".into(),
        x_label: "speed [km/h]".into(),
        y_label: "lift-off fraction".into(),
        series: lift_series,
        x_ticks: None,
    };
    let mut heat = super::modes::heatmap(modal, tire_damping);
    heat.cols = cases.iter().map(|c| c.0.clone()).collect();
    for ext in ["svg", "png"] {
        crate::plot::save(&dir.join(format!("dlc_by_tire_set.{ext}")), &dlc)?;
        crate::plot::save(&dir.join(format!("tradeoff.{ext}")), &trade)?;
        crate::plot::save(&dir.join(format!("liftoff_vs_speed.{ext}")), &lift)?;
        crate::plot::save(&dir.join(format!("modes_heatmap.{ext}")), &heat)?;
    }
    Ok(())
}

/// Runs the command.
pub fn run(args: CompareArgs) -> Result<()> {
    // Tire sets.
    let mut cases: Vec<(String, Case)> = Vec::new();
    if args.scenarios.is_empty() && !args.tires.is_empty() {
        // Only custom sets.
    } else {
        let default_all = args.scenarios.is_empty();
        for c in select_cases(&args.scenarios, None, None, default_all)? {
            cases.push((format!("S{}", c.scenario.unwrap_or(0)), c));
        }
    }
    let base = crate::inputs::load_vehicle(args.vehicle.as_deref())?;
    for c in cases.iter_mut() {
        c.1.vehicle = base.with_tires(c.1.vehicle.tires.clone());
    }
    for (i, t) in args.tires.iter().enumerate() {
        let set = parse_tire_set(t)?;
        let name = format!("custom: {} front, {} rear", set.front.name, set.rear.name);
        cases.push((
            format!("C{}", i + 1),
            Case {
                scenario: None,
                name,
                vehicle: base.with_tires(set),
            },
        ));
    }
    if cases.is_empty() {
        bail!("--scenarios: no tire set selected");
    }
    // Roads.
    let mut roads = Vec::new();
    let class_list: Vec<String> = if args.classes.is_empty() && args.road.is_empty() {
        ["A", "B", "C", "D", "E"]
            .iter()
            .map(|s| s.to_string())
            .collect()
    } else {
        args.classes.clone()
    };
    for c in &class_list {
        let class = parse_class(c)?;
        roads.push(RoadItem {
            label: format!("class {class:?}"),
            spec: RoadSpec::class_preset(class),
            from_file: false,
        });
    }
    for p in &args.road {
        let text = crate::inputs::read_text(p)?;
        let spec = RoadSpec::from_json(&text, &format!("road file {}", p.display()))?;
        let stem = p
            .file_stem()
            .map_or("road".into(), |s| s.to_string_lossy().into_owned());
        // Labels key the aggregates: keep them unique (two files may share a name).
        let mut label = stem.clone();
        let mut k = 2;
        while roads.iter().any(|r: &RoadItem| r.label == label) {
            label = format!("{stem}-{k}");
            k += 1;
        }
        roads.push(RoadItem {
            label,
            spec,
            from_file: true,
        });
    }
    if roads.is_empty() {
        bail!("--classes: no road selected");
    }
    let speeds: Vec<f64> = if args.speeds_kmh.is_empty() {
        vec![50.0, 80.0, 110.0]
    } else {
        args.speeds_kmh.clone()
    };
    for &v in &speeds {
        if !(v.is_finite() && v > 0.0) {
            bail!("--speeds-kmh: speed must be > 0 km/h, got {v} km/h");
        }
    }
    let seeds: Vec<u64> = if args.seeds.is_empty() {
        vec![1, 2, 3]
    } else {
        args.seeds
            .iter()
            .map(|s| parse_seed(s))
            .collect::<Result<_>>()?
    };
    if !(args.length_m.is_finite() && args.length_m > 0.0) {
        bail!("--length-m must be > 0 m, got {} m", args.length_m);
    }
    // Output folder: refuse to overwrite without --force; build in a temporary folder.
    let out = &args.out;
    // Only an empty folder or one holding a ridesim report may be replaced (never user data).
    let holds_report = out.join("report.md").is_file() && out.join("summary.json").is_file();
    if out.exists() {
        if !out.is_dir() {
            bail!("output folder {} exists and is not a folder", out.display());
        }
        let empty = std::fs::read_dir(out)
            .map(|mut d| d.next().is_none())
            .unwrap_or(false);
        if holds_report && !args.force {
            bail!(
                "output folder {} already holds a report (use --force to replace it)",
                out.display()
            );
        }
        if !holds_report && !empty {
            bail!(
                "output folder {} exists and does not hold a ridesim report: refusing to replace it",
                out.display()
            );
        }
    }
    let parent = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if !parent.is_dir() {
        bail!(
            "cannot create output folder {}: {} does not exist",
            out.display(),
            parent.display()
        );
    }
    let tmp = parent.join(format!(
        ".{}.tmp-{}",
        out.file_name()
            .map_or("report".into(), |n| n.to_string_lossy().into_owned()),
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp)
        .with_context(|| format!("cannot create output folder {}", out.display()))?;
    // Ctrl-C: remove the unfinished report folder and stop (no half-written report is left).
    {
        let tmp = tmp.clone();
        let _ = ctrlc::set_handler(move || {
            let _ = std::fs::remove_dir_all(&tmp);
            eprintln!("ridesim: compare interrupted; no report written");
            std::process::exit(130);
        });
    }
    let result = (|| -> Result<Sweep> {
        if args.mcap {
            std::fs::create_dir_all(tmp.join("mcap"))?;
        }
        let sweep = sweep(
            &args,
            &cases,
            &roads,
            &speeds,
            &seeds,
            args.mcap.then_some(tmp.as_path()),
        )?;
        let opts = ModelOptions {
            tire_damping: !args.sim.no_tire_damping,
        };
        let (modal_md, modal) = modal_table(&cases, opts)?;
        let json = json!({
            "settings": {
                "tire_sets": cases.iter().map(|c| json!({"set": c.0, "scenario": c.1.scenario, "front_tire": c.1.vehicle.tires.front.name, "rear_tire": c.1.vehicle.tires.rear.name})).collect::<Vec<_>>(),
                "roads": roads.iter().map(|r| json!({"label": r.label, "spec": r.spec})).collect::<Vec<_>>(),
                "speeds_kmh": speeds, "seeds": seeds, "length_m": args.length_m,
                "integrator": args.sim.solver_options().scheme.name(), "dt_s": args.sim.dt_s,
                "contact": args.sim.solver_options().contact.name(), "settling_s": args.sim.settle_s,
                "tire_damping": opts.tire_damping,
                "elapsed_s": sweep.elapsed_s, "threads": sweep.threads,
            },
            "runs": sweep.runs,
            "aggregates": sweep.aggregates,
        });
        std::fs::write(
            tmp.join("summary.json"),
            serde_json::to_string_pretty(&json)?,
        )?;
        std::fs::write(tmp.join("summary.csv"), csv(&sweep))?;
        std::fs::write(
            tmp.join("report.md"),
            report(&args, &sweep, &cases, &roads, &speeds, &seeds, &modal_md),
        )?;
        plots(
            &tmp,
            &sweep,
            &cases,
            &roads,
            &speeds,
            &modal,
            opts.tire_damping,
        )?;
        Ok(sweep)
    })();
    let sweep = match result {
        Ok(s) => s,
        Err(e) => {
            let _ = std::fs::remove_dir_all(&tmp);
            return Err(e);
        }
    };
    let install = || -> Result<()> {
        if out.exists() {
            let old = parent.join(format!(
                ".{}.old-{}",
                out.file_name()
                    .map_or("report".into(), |n| n.to_string_lossy().into_owned()),
                std::process::id()
            ));
            std::fs::rename(out, &old)
                .with_context(|| format!("cannot replace {}", out.display()))?;
            std::fs::rename(&tmp, out)
                .with_context(|| format!("cannot move the report into {}", out.display()))?;
            let _ = std::fs::remove_dir_all(&old);
        } else {
            std::fs::rename(&tmp, out)
                .with_context(|| format!("cannot move the report into {}", out.display()))?;
        }
        Ok(())
    };
    if let Err(e) = install() {
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(e);
    }
    eprintln!(
        "ridesim: {} runs in {:.1} s on {} thread(s); report in {}",
        sweep.runs.len(),
        sweep.elapsed_s,
        sweep.threads,
        out.display()
    );
    Ok(())
}
