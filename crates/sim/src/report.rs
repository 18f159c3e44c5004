//! The report of a study, as `ridesim compare` writes it into its output folder:
//! `summary.json` (settings, every run, the aggregates), `summary.csv` (one row per run, mean
//! and CI rows per aggregate), `report.md` (findings, ranked tables, modal table) and the plots
//! (DLC per tire set, comfort vs road holding, lift-off vs speed, modal heatmap; SVG and PNG).

use crate::case::Case;
use crate::envelope::Envelope;
use crate::error::{SimError, SimResult};
use crate::modal::CaseModes;
use crate::plot::chart::{FlaggedLineChart, LineChart, Scatter, Series};
use crate::plot::save;
use crate::robustness::{Verdict, cell_findings, cell_rows, paired_front_dlc, robustness};
use crate::study::{AggRow, Study, StudyCase, StudyResult, metrics};
use ridesim_model::{ModelOptions, Wheel};
use serde_json::{Value, json};
use std::fmt::Write as _;
use std::path::Path;

/// Writes the whole report into the folder `dir` (which must exist): summary.json,
/// summary.csv, report.md and the plots.
///
/// # Errors
/// A write or drawing error.
pub fn write_report(
    dir: &Path,
    study: &Study,
    sweep: &StudyResult,
    envelope: Option<&Envelope>,
) -> SimResult<()> {
    let opts = study.settings.model_options();
    let (modal_md, modal) = modal_table(&study.cases, opts)?;
    let write = |name: &str, bytes: &[u8]| {
        std::fs::write(dir.join(name), bytes)
            .map_err(|e| SimError::io(format!("cannot write {}", dir.join(name).display()), e))
    };
    // Streamed to the file (no JSON tree of every run in memory).
    {
        let path = dir.join("summary.json");
        let io = |e: std::io::Error| SimError::io(format!("cannot write {}", path.display()), e);
        let file = std::fs::File::create(&path).map_err(io)?;
        let mut w = std::io::BufWriter::new(file);
        let doc = SummaryDoc {
            settings: summary_settings(study, sweep),
            runs: &sweep.runs,
            aggregates: &sweep.aggregates,
            robustness: robustness(study, sweep),
            envelope,
        };
        serde_json::to_writer_pretty(&mut w, &doc).map_err(|e| SimError::Format {
            what: path.display().to_string(),
            message: e.to_string(),
        })?;
        std::io::Write::flush(&mut w).map_err(io)?;
    }
    write("summary.csv", &summary_csv(sweep)?)?;
    write(
        "report.md",
        report_md(study, sweep, &modal_md, envelope).as_bytes(),
    )?;
    plots(dir, study, sweep, &modal, opts.tire_damping)?;
    if let Some(e) = envelope {
        for ext in ["svg", "png"] {
            save(
                &dir.join(format!("envelope.{ext}")),
                &crate::envelope::envelope_plot(e),
            )?;
        }
    }
    Ok(())
}

/// The `summary.json` document: settings, every run, the aggregates, the robustness analysis
/// and (if computed) the safe-speed envelope.
#[derive(serde::Serialize)]
pub struct SummaryDoc<'a> {
    /// The study's settings ([`summary_settings`]).
    pub settings: Value,
    /// Every run.
    pub runs: &'a [crate::study::RunRow],
    /// The aggregates over seeds.
    pub aggregates: &'a [AggRow],
    /// The robustness analysis across the model ladder.
    pub robustness: Option<crate::robustness::Robustness>,
    /// The safe-speed envelope of the headline model.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub envelope: Option<&'a Envelope>,
}

/// The `settings` object of summary.json.
pub fn summary_settings(study: &Study, sweep: &StudyResult) -> Value {
    let s = &study.settings;
    json!({
        "models": study.models,
        "headline_model": study.headline_model(),
        "tire_sets": study.cases.iter().map(|c| json!({"set": c.label, "scenario": c.case.scenario, "front_tire": c.case.vehicle.tires.front.name, "rear_tire": c.case.vehicle.tires.rear.name})).collect::<Vec<_>>(),
        "roads": study.roads.iter().map(|r| json!({"label": r.label, "spec": road_json(&r.source)})).collect::<Vec<_>>(),
        "speeds_kmh": study.speeds_kmh, "seeds": study.seeds, "length_m": study.length_m,
        "integrator": s.scheme.name(), "dt_s": s.dt_s,
        "contact": s.contact.name(), "settling_s": s.settle_s,
        "tire_damping": s.model.tire_damping,
        "elapsed_s": sweep.elapsed_s, "threads": sweep.threads,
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
/// aggregate, each with its model form and validity flags (space-separated, empty when valid);
/// written with the `csv` crate (fields are quoted where they need it).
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
        "model",
        "tire_set",
        "scenario",
        "front_tire",
        "rear_tire",
        "road",
        "speed_kmh",
        "seed",
        "road_digest",
        "flags",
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
            r.model.clone(),
            r.tire_set.clone(),
            opt(r.scenario),
            r.front_tire.clone(),
            r.rear_tire.clone(),
            r.road.clone(),
            r.speed_kmh.to_string(),
            r.seed.map_or(String::new(), |s| s.to_string()),
            r.road_digest.clone(),
            r.flags.join(" "),
        ];
        row.extend(metrics(r).into_iter().map(|(_, v)| cell(v)));
        w.write_record(&row).map_err(err)?;
    }
    for a in &sweep.aggregates {
        for (kind, map) in [("mean", &a.mean), ("ci95", &a.ci95)] {
            let mut row = vec![
                kind.to_string(),
                a.model.clone(),
                a.tire_set.clone(),
                opt(a.scenario),
                String::new(),
                String::new(),
                a.road.clone(),
                a.speed_kmh.to_string(),
                String::new(),
                String::new(),
                a.flags.join(" "),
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

/// The validity mark of an aggregate in tables: `⚠` and its flags, or nothing.
fn mark(flags: &[String]) -> String {
    if flags.is_empty() {
        String::new()
    } else {
        format!(" ⚠ {}", flags.join(", "))
    }
}

/// One finding line of a cell (road × speed) of `model`: best and worst sets by front and rear
/// DLC and comfort, the spread and its paired difference; a flagged cell says so instead.
fn finding_line(sweep: &StudyResult, model: &str, road: &str, v: f64) -> Option<String> {
    let f = cell_findings(sweep, model, road, v)?;
    let rows = cell_rows(sweep, model, road, v);
    if f.flagged {
        return Some(format!(
            "- **{road} at {v:.0} km/h** ⚠ flagged ({}; largest mean lift-off {:.1} %): outside what the model represents, no finding drawn. By the numbers: front DLC {} {:.3} … {} {:.3}.",
            f.flags.join(", "),
            100.0 * f.max_lift_off,
            f.front.best(),
            f.front.values[0],
            f.front.worst(),
            f.front.values[f.front.values.len() - 1],
        ));
    }
    let ci = rows.iter().map(|a| a.front("dlc").1).fold(0.0, f64::max);
    let (pm_mean, pm_ci) = paired_front_dlc(sweep, model, road, v, f.front.worst(), f.front.best());
    let last = |r: &crate::robustness::Ranking| r.values[r.values.len() - 1];
    Some(format!(
        "- **{road} at {v:.0} km/h**: steadiest front wheel loads {} (DLC {:.4}), least steady {} ({:.4}), a spread of {:.1} % \
         ({}; paired over the same roads: {}); rear DLC best {} ({:.4}) / worst {} ({:.4}); most comfortable {} (Wk {:.3} m/s²) vs {} ({:.3} m/s²); largest lift-off {:.2} %.",
        f.front.best(),
        f.front.values[0],
        f.front.worst(),
        last(&f.front),
        100.0 * f.front.spread(),
        if ci.is_finite() && ci > 0.0 {
            format!("the largest seed-to-seed 95 % CI of a mean is ±{ci:.4}")
        } else {
            "single seed: no confidence interval".to_string()
        },
        if pm_ci.is_finite() {
            format!("{pm_mean:+.2} % ± {pm_ci:.2} %")
        } else {
            format!("{pm_mean:+.2} %")
        },
        f.rear.best(),
        f.rear.values[0],
        f.rear.worst(),
        last(&f.rear),
        f.comfort.best(),
        f.comfort.values[0],
        f.comfort.worst(),
        last(&f.comfort),
        100.0 * f.max_lift_off,
    ))
}

fn tau_cell(t: (f64, Verdict)) -> String {
    match t.1 {
        Verdict::Headline => "—".into(),
        v if t.0.is_finite() => format!("{} (τ {:.2})", v.word(), t.0),
        v => v.word().into(),
    }
}

/// The robustness section (top of the report).
fn robustness_md(study: &Study, sweep: &StudyResult) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "## Robustness across the model ladder\n");
    let Some(r) = robustness(study, sweep) else {
        let _ = writeln!(s, "(fewer than two tire sets: nothing to rank)\n");
        return s;
    };
    let _ = writeln!(
        s,
        "Each finding at **{} {:.0} km/h** in every model form, against the headline model `{}` \
         (realistic tire damping, a tire footprint, a road band wide enough that the DLC no longer depends on its edge: \
         the form whose answer hinges least on a modelling choice; docs/compare.md). τ is Kendall's rank correlation \
         of the tire-set ranking with the headline's; *holds* = same best and worst set, τ ≥ 0.6 and a spread within a factor 2; \
         *changes size* = same order, spread off by more than 2×; *reorders* = another best or worst set or τ < 0.6; \
         *flips* = τ < 0 (or the paired difference changes sign); *flagged* = outside the model's validity, no verdict.\n",
        r.road, r.speed_kmh, r.headline
    );
    let _ = writeln!(
        s,
        "| model | front DLC best … worst | front ranking | rear DLC best … worst | rear ranking | {} vs {} front DLC (paired) | | most … least comfortable (Wk m/s²) | comfort ranking | max lift-off | |",
        r.pair.0, r.pair.1
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|");
    for row in &r.rows {
        let f = &row.findings;
        let ends = |k: &crate::robustness::Ranking, p: usize| {
            format!(
                "{} {:.*} … {} {:.*}",
                k.best(),
                p,
                k.values[0],
                k.worst(),
                p,
                k.values[k.values.len() - 1]
            )
        };
        let word = |v: Verdict| {
            if v == Verdict::Headline {
                "—"
            } else {
                v.word()
            }
        };
        let _ = writeln!(
            s,
            "| `{}`{} | {} | {} | {} | {} | {} | {} | {} | {} | {:.2} % | {} |",
            f.model,
            mark(&f.flags),
            ends(&f.front, 3),
            tau_cell(row.front),
            ends(&f.rear, 3),
            tau_cell(row.rear),
            pm(row.paired_pct.0, row.paired_pct.1, 1) + " %",
            word(row.paired),
            ends(&f.comfort, 3),
            tau_cell(row.comfort),
            100.0 * f.max_lift_off,
            word(row.lift_off),
        );
    }
    let _ = writeln!(
        s,
        "\nOver every road and speed of the study (cells flagged in either model left out), the mean τ against `{}`:\n",
        r.headline
    );
    let _ = writeln!(
        s,
        "| model | cells compared | flagged cells | front DLC τ | rear DLC τ | comfort τ |\n|---|---|---|---|---|---|"
    );
    for m in &r.summary {
        let _ = writeln!(
            s,
            "| `{}` | {} | {} | {:.2} | {:.2} | {:.2} |",
            m.model, m.cells, m.flagged_cells, m.front_tau, m.rear_tau, m.comfort_tau
        );
    }
    s.push('\n');
    s
}

/// The safe-speed section of the report.
fn envelope_md(e: &Envelope, headline: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "## Safe-speed envelope (model `{headline}`)\n\nThe highest speed, km/h, at which every wheel's lift-off probability Φ(−1/DLC) from the spectral solution stays below {:e} \
         (docs/envelope.md; scanned every {} km/h from {} to {} km/h, bisected to {} km/h). In brackets the simulated lift-off \
         fraction at that speed (mean of {} drives of {:.0} m, unilateral contact): near {:e}, within the scatter of a rare event.\n",
        e.options.threshold,
        e.options.grid_step_kmh,
        e.options.min_speed_kmh,
        e.options.max_speed_kmh,
        e.options.tolerance_kmh,
        e.options.confirm_seeds.len(),
        e.options.confirm_length_m,
        e.options.threshold,
    );
    let _ = write!(s, "| set |");
    for c in &e.classes {
        let _ = write!(s, " class {c:?} |");
    }
    let _ = write!(s, "\n|---|");
    for _ in &e.classes {
        s.push_str("---|");
    }
    s.push('\n');
    for t in &e.tire_sets {
        let _ = write!(s, "| {} |", t.label);
        for c in &e.classes {
            let text = match e.cell(&t.label, *c) {
                Some(cell) => match (cell.speed_kmh, cell.capped) {
                    (Some(v), true) => format!(" >{v:.0} |"),
                    (Some(v), false) => format!(
                        " {v:.1} ({:.1e}) |",
                        cell.confirmation.max_lift_off_fraction
                    ),
                    (None, _) => format!(" <{:.0} |", e.options.min_speed_kmh),
                },
                None => " – |".into(),
            };
            s.push_str(&text);
        }
        s.push('\n');
    }
    s.push('\n');
    s
}

/// The report's Markdown text (`modal` is the modal table from [`modal_table`]).
pub fn report_md(
    study: &Study,
    sweep: &StudyResult,
    modal: &str,
    envelope: Option<&Envelope>,
) -> String {
    let (cases, roads, speeds, seeds) =
        (&study.cases, &study.roads, &study.speeds_kmh, &study.seeds);
    let headline = study.headline_model();
    let mut s = String::new();
    let _ = writeln!(s, "# ridesim compare report\n");
    let _ = writeln!(
        s,
        "{} runs: {} model forms × {} tire sets × {} roads × {} speeds × {} seeds, {:.0} m per run, {} dt = {} s, {} contact. \
         Wall time {:.1} s on {} thread(s).\n",
        sweep.runs.len(),
        study.models.len(),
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
        "Every tire set and every model form drives the same road realisations (common random numbers; see `road_digest` in summary.csv; \
         a wider road band adds lines above the common band and keeps those below). \
         Values are means over the seeds ± the 95 % confidence half-width of the mean (Student t). \
         DLC = RMS dynamic tire load / static load (front = mean of FL and FR, rear = mean of RL and RR); \
         Wk RMS = ISO 2631-1 weighted vertical body acceleration at the CG; travel = RMS suspension travel. \
         ⚠ marks a cell outside the model's validity: `airborne` (a wheel airborne more than 1 % of the time) or \
         `non_gaussian` (the spectral solution's Gaussian linear-contact assumption fails: a predicted negative tire load more than 1 % of the time, \
         or the simulated DLC more than 10 % from the spectral one). Flagged cells are never the basis of a finding.\n"
    );
    s.push_str(&robustness_md(study, sweep));
    let _ = writeln!(s, "## Model forms\n\n| model | assumes |\n|---|---|");
    for m in &study.models {
        let _ = writeln!(
            s,
            "| `{}`{} | {} |",
            m.name,
            if m.name == headline {
                " (headline)"
            } else {
                ""
            },
            m.description
        );
    }
    s.push('\n');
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
    let _ = writeln!(s, "## Findings (model `{headline}`)\n");
    for road in roads {
        for &v in speeds {
            if let Some(line) = finding_line(sweep, headline, &road.label, v) {
                let _ = writeln!(s, "{line}");
            }
        }
    }
    if let Some(e) = envelope {
        s.push_str(&envelope_md(e, headline));
    }
    // Simulated vs spectral agreement, per model.
    let _ = writeln!(
        s,
        "\nSimulated vs frequency-domain DLC, largest relative difference over the runs without lift-off: {}. \
         The spectral value is the exact expectation of the linear model; the difference is the finite-record \
         scatter (and, with unilateral contact, the effect of lift-off).\n",
        study
            .models
            .iter()
            .map(|m| {
                let mut worst = 0.0f64;
                for r in sweep.runs.iter().filter(|r| r.model == m.name) {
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
                format!("`{}` {:.1} %", m.name, 100.0 * worst)
            })
            .collect::<Vec<_>>()
            .join(", ")
    );
    for road in roads {
        for &v in speeds {
            let mut rows = cell_rows(sweep, headline, &road.label, v);
            rows.sort_by(|a, b| a.front("dlc").0.total_cmp(&b.front("dlc").0));
            let _ = writeln!(
                s,
                "## {} at {v:.0} km/h, model `{headline}` (ranked by front DLC)\n",
                road.label
            );
            let _ = writeln!(
                s,
                "| rank | set | front DLC | rear DLC | Wk RMS m/s² | front travel mm | rear travel mm | max lift-off | spectral front DLC | validity |"
            );
            let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|");
            for (i, a) in rows.iter().enumerate() {
                let (f, fc) = a.front("dlc");
                let (r, rc) = a.rear("dlc");
                let (ft, _) = a.front("suspension_travel_rms_m");
                let (rt, _) = a.rear("suspension_travel_rms_m");
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {} | {} | {:.2} | {:.2} | {:.4} | {:.4} | {} |",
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
                    a.front("spectral_dlc").0,
                    if a.flags.is_empty() {
                        "ok".to_string()
                    } else {
                        mark(&a.flags)
                    }
                );
            }
            s.push('\n');
        }
    }
    for m in study.models.iter().filter(|m| m.name != headline) {
        let _ = writeln!(
            s,
            "## Findings of model `{}`{}\n",
            m.name,
            if m.name == crate::ladder::PAPER_MODEL {
                " (the paper's reproduction)"
            } else {
                ""
            }
        );
        for road in roads {
            for &v in speeds {
                if let Some(line) = finding_line(sweep, &m.name, &road.label, v) {
                    let _ = writeln!(s, "{line}");
                }
            }
        }
        s.push('\n');
    }
    let _ = writeln!(s, "## Modal analysis of the tire sets\n\n{modal}");
    let _ = writeln!(
        s,
        "## Plots\n\n- `dlc_by_tire_set.svg/.png`: front and rear DLC per tire set for each road at {:.0} km/h (model `{headline}`)\n\
         - `tradeoff.svg/.png`: comfort (Wk RMS) against road holding (front DLC) per tire set (model `{headline}`)\n\
         - `liftoff_vs_speed.svg/.png`: lift-off fraction against speed on the roughest road (model `{headline}`)\n\
         - `modes_heatmap.svg/.png`: natural frequencies per mode and tire set (the paper's Fig. 4)\n\
         - `envelope.svg/.png`: the safe-speed envelope per tire set and road class (model `{headline}`, when the study has class roads)\n",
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
    let headline = study.headline_model();
    let v = mid(speeds);
    let idx = |label: &str| cases.iter().position(|c| c.label == label).unwrap_or(0) as f64 + 1.0;
    // DLC relative to the first tire set (common random numbers make these differences precise;
    // the absolute values are in report.md).
    let mut series = Vec::new();
    let mut flagged_dlc = Vec::new();
    for (ri, road) in roads.iter().enumerate() {
        for (axle, dashed) in [("front", false), ("rear", true)] {
            let rows: Vec<&AggRow> = sweep
                .aggregates
                .iter()
                .filter(|a| a.model == headline && a.road == road.label && a.speed_kmh == v)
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
            let pts: Vec<(f64, f64)> = rows
                .iter()
                .map(|a| (idx(&a.tire_set), 100.0 * (value(a) / reference - 1.0)))
                .collect();
            flagged_dlc.extend(
                rows.iter()
                    .zip(&pts)
                    .filter(|(a, _)| !a.flags.is_empty())
                    .map(|(_, p)| *p),
            );
            series.push(Series {
                label: format!("{} {axle}", road.label),
                points: pts,
                dashed,
                color: ri,
            });
        }
    }
    let dlc = LineChart {
        title: format!("Dynamic load coefficient per tire set at {v:.0} km/h, relative to {} (model {headline})", cases[0].label),
        caption: "solid = front axle, dashed = rear axle; black ring = flagged (outside the model's validity); mean over seeds; same roads for every set".into(),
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
        .filter(|a| a.model == headline && a.road == tradeoff_road.label && a.speed_kmh == v)
        // No error bars: the seed-to-seed scatter is common to all sets (same roads) and would
        // overstate the uncertainty of their differences.
        .map(|a| {
            (
                if a.flags.is_empty() {
                    a.tire_set.clone()
                } else {
                    format!("{} (flagged)", a.tire_set)
                },
                a.mean["heave_acc_wk_rms_m_s2"],
                a.front("dlc").0,
                0.0,
                0.0,
            )
        })
        .collect();
    let trade = Scatter {
        title: format!("Comfort vs road holding, {} at {v:.0} km/h (model {headline})", tradeoff_road.label),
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
                .filter(|a| a.model == headline && a.tire_set == *label && a.road == rough.label)
                .map(|a| (a.speed_kmh, a.max_lift_off()))
                .collect(),
            dashed: false,
            color: i,
        })
        .collect();
    let flagged_lift: Vec<(f64, f64)> = sweep
        .aggregates
        .iter()
        .filter(|a| a.model == headline && a.road == rough.label && !a.flags.is_empty())
        .map(|a| (a.speed_kmh, a.max_lift_off()))
        .collect();
    let lift = LineChart {
        title: format!("Wheel lift-off on {} (model {headline})", rough.label),
        caption: "fraction of time the most-lifting wheel has zero load, mean over seeds; black ring = flagged (outside the model's validity)".into(),
        x_label: "speed [km/h]".into(),
        y_label: "lift-off fraction".into(),
        series: lift_series,
        x_ticks: None,
    };
    let dlc = FlaggedLineChart {
        chart: dlc,
        flagged: flagged_dlc,
    };
    let lift = FlaggedLineChart {
        chart: lift,
        flagged: flagged_lift,
    };
    let mut heat = crate::modal::heatmap(modal, tire_damping);
    heat.cols = cases.iter().map(|c| c.label.clone()).collect();
    for ext in ["svg", "png"] {
        save(&dir.join(format!("dlc_by_tire_set.{ext}")), &dlc)?;
        save(&dir.join(format!("liftoff_vs_speed.{ext}")), &lift)?;
        save(&dir.join(format!("tradeoff.{ext}")), &trade)?;
        save(&dir.join(format!("modes_heatmap.{ext}")), &heat)?;
    }
    Ok(())
}
