//! The report of a study, as `ridesim compare` writes it into its output folder:
//! `summary.json` (settings, every run, the aggregates), `summary.csv` (one row per run, mean
//! and CI rows per aggregate), `report.md` (findings, ranked tables, modal table) and the plots
//! (DLC per tire set, comfort vs road holding, lift-off vs speed, modal heatmap; SVG and PNG).

use crate::case::Case;
use crate::error::{SimError, SimResult};
use crate::modal::CaseModes;
use crate::plot::chart::{LineChart, Scatter, Series};
use crate::plot::save;
use crate::stats::mean_ci95;
use crate::study::{AggRow, RunRow, Study, StudyCase, StudyResult, metrics};
use ridesim_model::{ModelOptions, Wheel};
use serde_json::{Value, json};
use std::fmt::Write as _;
use std::path::Path;

/// Writes the whole report into the folder `dir` (which must exist): summary.json,
/// summary.csv, report.md and the plots.
///
/// # Errors
/// A write or drawing error.
pub fn write_report(dir: &Path, study: &Study, sweep: &StudyResult) -> SimResult<()> {
    let opts = study.settings.model_options();
    let (modal_md, modal) = modal_table(&study.cases, opts)?;
    let write = |name: &str, bytes: &[u8]| {
        std::fs::write(dir.join(name), bytes)
            .map_err(|e| SimError::io(format!("cannot write {}", dir.join(name).display()), e))
    };
    let json = summary_json(study, sweep);
    let text = serde_json::to_string_pretty(&json).map_err(|e| SimError::Format {
        what: "summary.json".into(),
        message: e.to_string(),
    })?;
    write("summary.json", text.as_bytes())?;
    write("summary.csv", &summary_csv(sweep)?)?;
    write("report.md", report_md(study, sweep, &modal_md).as_bytes())?;
    plots(dir, study, sweep, &modal, opts.tire_damping)
}

/// The `summary.json` document: settings, runs and aggregates.
pub fn summary_json(study: &Study, sweep: &StudyResult) -> Value {
    let s = &study.settings;
    json!({
        "settings": {
            "tire_sets": study.cases.iter().map(|c| json!({"set": c.label, "scenario": c.case.scenario, "front_tire": c.case.vehicle.tires.front.name, "rear_tire": c.case.vehicle.tires.rear.name})).collect::<Vec<_>>(),
            "roads": study.roads.iter().map(|r| json!({"label": r.label, "spec": road_json(&r.source)})).collect::<Vec<_>>(),
            "speeds_kmh": study.speeds_kmh, "seeds": study.seeds, "length_m": study.length_m,
            "integrator": s.scheme.name(), "dt_s": s.dt_s,
            "contact": s.contact.name(), "settling_s": s.settle_s,
            "tire_damping": s.model.tire_damping,
            "elapsed_s": sweep.elapsed_s, "threads": sweep.threads,
        },
        "runs": sweep.runs,
        "aggregates": sweep.aggregates,
    })
}

fn road_json(source: &crate::RoadSource) -> Value {
    match source {
        crate::RoadSource::Generator { spec, .. } => {
            serde_json::to_value(spec).unwrap_or(Value::Null)
        }
        crate::RoadSource::Profile(p) => p.to_json(),
    }
}

/// A number as the CSV writes it: shortest round-trip form, empty for a non-finite value (no
/// NaN in the CSV).
fn cell(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        String::new()
    }
}

/// The `summary.csv` bytes: a header, one `run` row per run, then `mean` and `ci95` rows per
/// aggregate; written with the `csv` crate (fields are quoted where they need it).
///
/// # Errors
/// Only if the CSV writer fails (it writes to memory).
pub fn summary_csv(sweep: &StudyResult) -> SimResult<Vec<u8>> {
    let err = |e: csv::Error| SimError::Format {
        what: "summary.csv".into(),
        message: e.to_string(),
    };
    let mut w = csv::Writer::from_writer(Vec::new());
    let Some(first) = sweep.runs.first() else {
        return Ok(Vec::new());
    };
    let names: Vec<String> = metrics(first).into_iter().map(|(n, _)| n).collect();
    let mut header: Vec<String> = [
        "kind",
        "tire_set",
        "scenario",
        "front_tire",
        "rear_tire",
        "road",
        "speed_kmh",
        "seed",
        "road_digest",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    header.extend(names.iter().cloned());
    w.write_record(&header).map_err(err)?;
    let opt = |n: Option<usize>| n.map_or(String::new(), |n| n.to_string());
    for r in &sweep.runs {
        let mut row = vec![
            "run".to_string(),
            r.tire_set.clone(),
            opt(r.scenario),
            r.front_tire.clone(),
            r.rear_tire.clone(),
            r.road.clone(),
            r.speed_kmh.to_string(),
            r.seed.map_or(String::new(), |s| s.to_string()),
            r.road_digest.clone(),
        ];
        row.extend(metrics(r).into_iter().map(|(_, v)| cell(v)));
        w.write_record(&row).map_err(err)?;
    }
    for a in &sweep.aggregates {
        for (kind, map) in [("mean", &a.mean), ("ci95", &a.ci95)] {
            let mut row = vec![
                kind.to_string(),
                a.tire_set.clone(),
                opt(a.scenario),
                String::new(),
                String::new(),
                a.road.clone(),
                a.speed_kmh.to_string(),
                String::new(),
                String::new(),
            ];
            row.extend(
                names
                    .iter()
                    .map(|n| cell(map.get(n).copied().unwrap_or(f64::NAN))),
            );
            w.write_record(&row).map_err(err)?;
        }
    }
    w.into_inner().map_err(|e| SimError::Format {
        what: "summary.csv".into(),
        message: e.to_string(),
    })
}

/// `m ± c` with `prec` decimals (just `m` when `c` is not finite).
pub fn pm(m: f64, c: f64, prec: usize) -> String {
    if c.is_finite() {
        format!("{m:.prec$} ± {c:.prec$}")
    } else {
        format!("{m:.prec$}")
    }
}

/// The report's Markdown text (`modal` is the modal table from [`modal_table`]).
pub fn report_md(study: &Study, sweep: &StudyResult, modal: &str) -> String {
    let (cases, roads, speeds, seeds) =
        (&study.cases, &study.roads, &study.speeds_kmh, &study.seeds);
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
        study.length_m,
        study.settings.scheme.name(),
        study.settings.dt_s,
        study.settings.contact.name(),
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
    for StudyCase { label, case: c } in cases.iter() {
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
            let (fb, fw) = by(&|a| a.front("dlc").0);
            let (rb, rw) = by(&|a| a.rear("dlc").0);
            let (cb, cw) = by(&|a| a.mean["heave_acc_wk_rms_m_s2"]);
            let spread = fw.front("dlc").0 / fb.front("dlc").0 - 1.0;
            let ci = rows.iter().map(|a| a.front("dlc").1).fold(0.0, f64::max);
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
            let (pm_mean, pm_ci) = mean_ci95(&paired);
            let _ = writeln!(
                s,
                "- **{} at {v:.0} km/h**: steadiest front wheel loads {} (DLC {:.4}), least steady {} ({:.4}), a spread of {:.1} % \
                 ({}; paired over the same roads: {}); rear DLC best {} ({:.4}) / worst {} ({:.4}); most comfortable {} (Wk {:.3} m/s²) vs {} ({:.3} m/s²).",
                road.label,
                fb.tire_set,
                fb.front("dlc").0,
                fw.tire_set,
                fw.front("dlc").0,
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
                rb.rear("dlc").0,
                rw.tire_set,
                rw.rear("dlc").0,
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
        let Some(spectral) = &r.spectral else {
            continue;
        };
        for w in Wheel::ALL {
            let (a, b) = (r.simulated.wheel(w).dlc, spectral.wheel(w).dlc);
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
            rows.sort_by(|a, b| a.front("dlc").0.total_cmp(&b.front("dlc").0));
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
                let (f, fc) = a.front("dlc");
                let (r, rc) = a.rear("dlc");
                let (ft, _) = a.front("suspension_travel_rms_m");
                let (rt, _) = a.rear("suspension_travel_rms_m");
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
                    a.max_lift_off(),
                    a.front("spectral_dlc").0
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

/// The modal analysis of the study's tire sets as a Markdown table, and the results.
///
/// # Errors
/// As [`crate::modal::analyse`].
pub fn modal_table(cases: &[StudyCase], opts: ModelOptions) -> SimResult<(String, Vec<CaseModes>)> {
    let cs: Vec<Case> = cases.iter().map(|c| c.case.clone()).collect();
    let res = crate::modal::analyse(&cs, opts)?;
    let mut s = String::from("| set |");
    for m in &res[0].modes {
        let _ = write!(s, " {} |", m.label.describe());
    }
    s.push_str("\n|---|");
    for _ in &res[0].modes {
        s.push_str("---|");
    }
    s.push('\n');
    for (StudyCase { label, .. }, r) in cases.iter().zip(&res) {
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

/// Draws the report's plots (SVG and PNG) into `dir`.
///
/// # Errors
/// A drawing or write error.
pub fn plots(
    dir: &Path,
    study: &Study,
    sweep: &StudyResult,
    modal: &[CaseModes],
    tire_damping: bool,
) -> SimResult<()> {
    let (cases, roads, speeds) = (&study.cases, &study.roads, &study.speeds_kmh);
    let v = mid(speeds);
    let idx = |label: &str| cases.iter().position(|c| c.label == label).unwrap_or(0) as f64 + 1.0;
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
                    a.rear("dlc").0
                } else {
                    a.front("dlc").0
                }
            };
            let Some(reference) = rows
                .iter()
                .find(|a| a.tire_set == cases[0].label)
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
        title: format!("Dynamic load coefficient per tire set at {v:.0} km/h, relative to {}", cases[0].label),
        caption: "solid = front axle, dashed = rear axle; mean over seeds; every set drives the same roads (common random numbers)".into(),
        x_label: "tire set".into(),
        y_label: format!("DLC change vs {} [%]", cases[0].label),
        series,
        x_ticks: Some(cases.iter().map(|c| c.label.clone()).collect()),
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
                a.front("dlc").0,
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
        .map(|(i, StudyCase { label, .. })| Series {
            label: label.clone(),
            points: sweep
                .aggregates
                .iter()
                .filter(|a| a.tire_set == *label && a.road == rough.label)
                .map(|a| (a.speed_kmh, a.max_lift_off()))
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
    let mut heat = crate::modal::heatmap(modal, tire_damping);
    heat.cols = cases.iter().map(|c| c.label.clone()).collect();
    for ext in ["svg", "png"] {
        save(&dir.join(format!("dlc_by_tire_set.{ext}")), &dlc)?;
        save(&dir.join(format!("tradeoff.{ext}")), &trade)?;
        save(&dir.join(format!("liftoff_vs_speed.{ext}")), &lift)?;
        save(&dir.join(format!("modes_heatmap.{ext}")), &heat)?;
    }
    Ok(())
}
