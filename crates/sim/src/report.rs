//! The report of a study, as `ridesim compare` writes it into its output folder:
//! `summary.json` (settings, every run, the aggregates), `summary.csv` (one row per run, mean
//! and CI rows per aggregate), `report.md` (findings, ranked tables, vehicle and tire
//! parameters, model options, version and command line, modal table), the plots (DLC per tire
//! set, comfort vs road holding, lift-off vs speed, modal heatmap; SVG and PNG) and
//! `report.html`, the same report as one self-contained page for a design review (findings
//! first, every figure embedded as a `data:` URI; see [`report_html`]).

use crate::case::Case;
use crate::envelope::Envelope;
use crate::error::{SimError, SimResult};
use crate::modal::CaseModes;
use crate::plot::chart::{FlaggedLineChart, LineChart, Marker, Scatter, Series};
use crate::plot::save;
use crate::robustness::{Verdict, cell_findings, cell_rows, paired_front_dlc, robustness};
use crate::study::{AggRow, Study, StudyCase, StudyResult, metrics};
use ridesim_model::{ModelOptions, Wheel};
use serde_json::{Value, json};
use std::fmt::Write as _;
use std::path::Path;

/// What the report says about how it was made, beyond the study itself.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ReportOptions {
    /// The exact command line that ran the study (shell-quoted, see [`shell_join`]), if known;
    /// the library cannot know its caller's argv.
    pub command_line: Option<String>,
    /// The report was merged from this many cluster shards ([`crate::shard::merge`]): the wall
    /// time and threads it states are the sums over the shards, and it says so.
    pub merged_shards: Option<usize>,
}

/// The ridesim version the report names: the package version, plus the git commit when the
/// build environment set `RIDESIM_GIT_COMMIT` (no build script: building outside git works).
pub fn version() -> String {
    match option_env!("RIDESIM_GIT_COMMIT") {
        Some(c) if !c.trim().is_empty() => {
            format!("{} (commit {})", env!("CARGO_PKG_VERSION"), c.trim())
        }
        _ => env!("CARGO_PKG_VERSION").to_string(),
    }
}

/// `args` joined into one POSIX-shell command line: an argument of only
/// `A–Z a–z 0–9 _ - . / , : = + @ %` stays bare, any other (spaces, quotes, `$`, `<`, empty)
/// is single-quoted, a `'` inside written `'\''`. Pasting the result into `sh` gives back the
/// same arguments.
pub fn shell_join<I, S>(args: I) -> String
where
    I: IntoIterator<Item = S>,
    S: AsRef<str>,
{
    args.into_iter()
        .map(|a| {
            let a = a.as_ref();
            let bare = !a.is_empty()
                && a.chars()
                    .all(|c| c.is_ascii_alphanumeric() || "_-./,:=+@%".contains(c));
            if bare {
                a.to_string()
            } else {
                format!("'{}'", a.replace('\'', "'\\''"))
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// Writes the whole report into the folder `dir` (which must exist): summary.json,
/// summary.csv, report.md, the plots and report.html, with no command line
/// ([`write_report_with`]).
///
/// # Errors
/// A write or drawing error.
pub fn write_report(
    dir: &Path,
    study: &Study,
    sweep: &StudyResult,
    envelope: Option<&Envelope>,
) -> SimResult<()> {
    write_report_with(dir, study, sweep, envelope, &ReportOptions::default())
}

/// As [`write_report`], with what `options` says about the run (the command line).
///
/// # Errors
/// A write or drawing error.
pub fn write_report_with(
    dir: &Path,
    study: &Study,
    sweep: &StudyResult,
    envelope: Option<&Envelope>,
    options: &ReportOptions,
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
    let md = report_md_with(study, sweep, &modal_md, envelope, options);
    write("report.md", md.as_bytes())?;
    plots(dir, study, sweep, &modal, opts.tire_damping)?;
    if let Some(e) = envelope {
        for ext in ["svg", "png"] {
            save(
                &dir.join(format!("envelope.{ext}")),
                &crate::envelope::envelope_plot(e),
            )?;
        }
    }
    let mut figures = Vec::new();
    for (stem, caption) in figure_list(study, envelope.is_some()) {
        let file = format!("{stem}.svg");
        let path = dir.join(&file);
        if stem == "tire_load_psd" && !path.exists() {
            continue; // no road of the study has a spectrum (e.g. an unfitted profile)
        }
        let svg = std::fs::read(&path)
            .map_err(|e| SimError::io(format!("cannot read {}", path.display()), e))?;
        figures.push(ReportFigure { file, caption, svg });
    }
    write("report.html", report_html(&md, &figures).as_bytes())?;
    Ok(())
}

/// One figure of the HTML report: its SVG file name, caption and bytes.
pub struct ReportFigure {
    /// The SVG file's name in the report folder (e.g. `dlc_by_tire_set.svg`).
    pub file: String,
    /// What the figure shows.
    pub caption: String,
    /// The SVG document.
    pub svg: Vec<u8>,
}

/// The report's figures: file stem and caption, in the order report.md lists them.
fn figure_list(study: &Study, envelope: bool) -> Vec<(&'static str, String)> {
    let headline = study.headline_model();
    let v = mid(&study.speeds_kmh);
    let mut f = vec![
        (
            "dlc_by_tire_set",
            format!(
                "Front and rear DLC per tire set for each road at {v:.0} km/h, relative to the first set (model {headline})"
            ),
        ),
        (
            "tradeoff",
            format!(
                "Comfort (Wk RMS) against road holding (front DLC) per tire set (model {headline})"
            ),
        ),
        (
            "liftoff_vs_speed",
            format!("Lift-off fraction against speed on the roughest road (model {headline})"),
        ),
        (
            "modes_heatmap",
            "Natural frequencies per mode and tire set (the paper's Fig. 4)".to_string(),
        ),
    ];
    f.push((
        "tire_load_psd",
        format!(
            "Front-left tire-load PSD of the steadiest and the least steady front set at {v:.0} km/h (model {headline}, spectral solution)"
        ),
    ));
    if envelope {
        f.push((
            "envelope",
            format!("The safe-speed envelope per tire set and road class (model {headline})"),
        ));
    }
    f
}

/// The `## ` sections of a Markdown text: the text before the first (heading `""`) and each
/// section's heading and body (heading line included).
fn md_sections(md: &str) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = vec![(String::new(), String::new())];
    for line in md.lines() {
        if let Some(h) = line.strip_prefix("## ") {
            out.push((h.trim().to_string(), String::new()));
        }
        let last = out.last_mut().expect("a section");
        last.1.push_str(line);
        last.1.push('\n');
    }
    out
}

/// report.html: the report as one self-contained page (nothing loaded from anywhere; every
/// text escaped). It opens with the findings (the robustness section, then the headline
/// model's findings), then the vehicle and tire parameters, the model options of every rung,
/// the version and command line, a validity legend, every other section of `md` (report.md's
/// text) in its order, and every figure embedded as a `data:image/svg+xml;base64` image.
pub fn report_html(md: &str, figures: &[ReportFigure]) -> String {
    let sections = md_sections(md);
    let first = |p: &str| sections.iter().position(|(h, _)| h.starts_with(p));
    let mut order: Vec<usize> = Vec::new();
    for p in [
        "Robustness",
        "Findings (model",
        "Vehicle",
        "Tires",
        "Model options",
        "Version",
    ] {
        if let Some(i) = first(p) {
            order.push(i);
        }
    }
    // The preamble's title line goes first; its paragraphs (definitions) after the findings.
    let (title, intro) = sections[0]
        .1
        .split_once('\n')
        .unwrap_or((sections[0].1.as_str(), ""));
    let mut body = crate::html::markdown(title);
    for &i in order.iter().take(2) {
        body.push_str(&crate::html::markdown(&sections[i].1));
    }
    body.push_str("<h2 id=\"about-the-numbers\">About the numbers</h2>\n");
    body.push_str(&crate::html::markdown(intro));
    body.push_str(
        "<p class=\"legend\"><strong>Validity legend.</strong> <span class=\"flag\">⚠ highlighted cells</span> \
         are outside what the model represents: <code>airborne</code> = a wheel airborne more than 1 % of the time; \
         <code>non_gaussian</code> = the spectral solution's Gaussian linear-contact assumption fails. \
         Flagged cells are never the basis of a finding. In the figures a black ring marks a flagged point.</p>\n",
    );
    for &i in order.iter().skip(2) {
        body.push_str(&crate::html::markdown(&sections[i].1));
    }
    for (i, (h, text)) in sections.iter().enumerate().skip(1) {
        if !order.contains(&i) && !h.starts_with("Plots") {
            body.push_str(&crate::html::markdown(text));
        }
    }
    body.push_str("<h2 id=\"figures\">Figures</h2>\n<p>Plot conventions: solid line and filled marker = front axle, \
        dashed line and open marker = rear axle; one colour and one marker shape per road (or tire set), drawn side by side where \
        they would coincide; error bars = the 95 % confidence interval of the mean over the seeds; black ring = flagged. \
        Each figure is also in the report folder as SVG and PNG.</p>\n");
    for (k, f) in figures.iter().enumerate() {
        let _ = writeln!(
            body,
            "<figure id=\"figure-{k}\"><img id=\"img-{}\" src=\"data:image/svg+xml;base64,{}\" alt=\"{}\">\
             <figcaption>Figure {}: {} (<code>{}</code>)</figcaption></figure>",
            crate::html::escape(f.file.trim_end_matches(".svg")),
            crate::html::base64(&f.svg),
            crate::html::escape(&f.caption),
            k + 1,
            crate::html::escape(&f.caption),
            crate::html::escape(&f.file),
        );
    }
    crate::html::page("ridesim compare report", &body)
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

/// The road-event section (empty when no road has events): per event, model and speed, each
/// tire set's worst wheel — the lowest tire load, the longest flight, the largest compression
/// and bump-stop contact — and the body's peak Wk acceleration and VDV, means over the seeds.
pub fn events_md(study: &Study, sweep: &StudyResult) -> String {
    use ridesim_model::Wheel;
    let mut s = String::new();
    if sweep.runs.iter().all(|r| r.events.is_empty()) {
        return s;
    }
    let _ = writeln!(
        s,
        "## Road events

Each road event is measured over its window (from the event to 2 s of driving after it, docs/events.md). \
         Per tire set the worst wheel: the lowest tire load (0 = airborne), the longest flight, the largest compression from static, \
         the longest bump-stop contact (only with bump stops in the vehicle), then the body's peak Wk-weighted heave acceleration \
         and its VDV over the window; means over the seeds. A time-domain result: the spectral solution has no counterpart.\n"
    );
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    for road in &study.roads {
        for m in &study.models {
            for &v in &study.speeds_kmh {
                let runs: Vec<&crate::study::RunRow> = sweep
                    .runs
                    .iter()
                    .filter(|r| r.road == road.label && r.model == m.name && r.speed_kmh == v)
                    .collect();
                let n_events = runs.first().map_or(0, |r| r.events.len());
                for e in 0..n_events {
                    let label = crate::road_events::describe_event(&runs[0].events[e].event);
                    let _ = writeln!(
                        s,
                        "**{} — event {e}: {label}, {v} km/h, model {}**\n\n\
         | set | min tire load N | longest flight s | max compression mm | bump-stop contact s | peak Wk m/s² | VDV m/s^1.75 |\n\
         |---|---|---|---|---|---|---|",
                        md_cell(&road.label),
                        md_code(&m.name)
                    );
                    for c in &study.cases {
                        let of_set: Vec<&crate::road_events::EventReport> = runs
                            .iter()
                            .filter(|r| r.tire_set == c.label)
                            .filter_map(|r| r.events.get(e))
                            .collect();
                        if of_set.is_empty() {
                            continue;
                        }
                        let worst = |f: &dyn Fn(&ridesim_solver::EventWheelMetrics) -> f64,
                                     min: bool| {
                            let per_run: Vec<f64> = of_set
                                .iter()
                                .map(|r| {
                                    let vals = Wheel::ALL.iter().map(|&w| f(r.metrics.wheel(w)));
                                    if min {
                                        vals.fold(f64::INFINITY, f64::min)
                                    } else {
                                        vals.fold(0.0, f64::max)
                                    }
                                })
                                .collect();
                            mean(&per_run)
                        };
                        let body = |f: &dyn Fn(&ridesim_solver::EventBodyMetrics) -> f64| {
                            mean(
                                &of_set
                                    .iter()
                                    .map(|r| f(&r.metrics.body))
                                    .collect::<Vec<_>>(),
                            )
                        };
                        let _ = writeln!(
                            s,
                            "| {} | {:.0} | {:.3} | {:.1} | {:.3} | {:.2} | {:.3} |",
                            md_cell(&c.label),
                            worst(&|w| w.min_tire_load_n, true),
                            worst(&|w| w.longest_airborne_s, false),
                            1e3 * worst(&|w| w.peak_compression_m, false),
                            worst(&|w| w.bump_stop_contact_s, false),
                            body(&|b| b.peak_heave_acc_wk_m_s2),
                            body(&|b| b.vdv_m_s1_75)
                        );
                    }
                    s.push('\n');
                }
            }
        }
    }
    s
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
fn finding_line(sweep: &StudyResult, model: &str, road_label: &str, v: f64) -> Option<String> {
    let f = cell_findings(sweep, model, road_label, v)?;
    let rows = cell_rows(sweep, model, road_label, v);
    let road = md_cell(road_label);
    let (front_best, front_worst) = (md_cell(f.front.best()), md_cell(f.front.worst()));
    let (rear_best, rear_worst) = (md_cell(f.rear.best()), md_cell(f.rear.worst()));
    let (comfort_best, comfort_worst) = (md_cell(f.comfort.best()), md_cell(f.comfort.worst()));
    if f.flagged {
        return Some(format!(
            "- **{road} at {v:.0} km/h** ⚠ flagged ({}; largest mean lift-off {:.1} %): outside what the model represents, no finding drawn. By the numbers: front DLC {} {:.3} … {} {:.3}.",
            f.flags.join(", "),
            100.0 * f.max_lift_off,
            front_best,
            f.front.values[0],
            front_worst,
            f.front.values[f.front.values.len() - 1],
        ));
    }
    let ci = rows.iter().map(|a| a.front("dlc").1).fold(0.0, f64::max);
    let (pm_mean, pm_ci) =
        paired_front_dlc(sweep, model, road_label, v, f.front.worst(), f.front.best());
    let last = |r: &crate::robustness::Ranking| r.values[r.values.len() - 1];
    Some(format!(
        "- **{road} at {v:.0} km/h**: steadiest front wheel loads {} (DLC {:.4}), least steady {} ({:.4}), a spread of {:.1} % \
         ({}; paired over the same roads: {}); rear DLC best {} ({:.4}) / worst {} ({:.4}); most comfortable {} (Wk {:.3} m/s²) vs {} ({:.3} m/s²); largest lift-off {:.2} %.",
        front_best,
        f.front.values[0],
        front_worst,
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
        rear_best,
        f.rear.values[0],
        rear_worst,
        last(&f.rear),
        comfort_best,
        f.comfort.values[0],
        comfort_worst,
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
        "Each finding at **{} {:.0} km/h** in every model form, against the headline model {} \
         (realistic tire damping, a tire footprint, a road band wide enough that the DLC no longer depends on its edge: \
         the form whose answer hinges least on a modelling choice; docs/compare.md). τ is Kendall's rank correlation \
         of the tire-set ranking with the headline's; *holds* = same best and worst set, τ ≥ 0.6 and a spread within a factor 2; \
         *changes size* = same order, spread off by more than 2×; *reorders* = another best or worst set or τ < 0.6; \
         *flips* = τ < 0 (or the paired difference changes sign); *flagged* = outside the model's validity, no verdict.\n",
        md_cell(&r.road),
        r.speed_kmh,
        md_code(&r.headline)
    );
    let _ = writeln!(
        s,
        "| model | front DLC best … worst | front ranking | rear DLC best … worst | rear ranking | {} vs {} front DLC (paired) | | most … least comfortable (Wk m/s²) | comfort ranking | max lift-off | |",
        md_cell(&r.pair.0),
        md_cell(&r.pair.1)
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|");
    for row in &r.rows {
        let f = &row.findings;
        let ends = |k: &crate::robustness::Ranking, p: usize| {
            format!(
                "{} {:.*} … {} {:.*}",
                md_cell(k.best()),
                p,
                k.values[0],
                md_cell(k.worst()),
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
            "| {}{} | {} | {} | {} | {} | {} | {} | {} | {} | {:.2} % | {} |",
            md_code(&f.model),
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
        "\nOver every road and speed of the study (cells flagged in either model left out), the mean τ against {}:\n",
        md_code(&r.headline)
    );
    let _ = writeln!(
        s,
        "| model | cells compared | flagged cells | front DLC τ | rear DLC τ | comfort τ |\n|---|---|---|---|---|---|"
    );
    for m in &r.summary {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.2} | {:.2} | {:.2} |",
            md_code(&m.model),
            m.cells,
            m.flagged_cells,
            m.front_tau,
            m.rear_tau,
            m.comfort_tau
        );
    }
    s.push('\n');
    s
}

/// The safe-speed section of the report.
fn envelope_md(e: &Envelope, headline: &str) -> String {
    let mut s = String::new();
    let headline = md_code(headline);
    let _ = writeln!(
        s,
        "## Safe-speed envelope (model {headline})\n\nThe highest speed, km/h, at which every wheel's lift-off probability Φ(−1/DLC) from the spectral solution stays below {:e} \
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
        let _ = write!(s, "| {} |", md_cell(&t.label));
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

/// The ASCII punctuation that Markdown or the HTML inside it reads as markup anywhere in a
/// line: escapes, code, emphasis, links and images, raw HTML and entities, table cells,
/// strikethrough.
const MD_SPECIAL: &[char] = &['\\', '`', '*', '_', '[', ']', '<', '>', '&', '|', '~'];

/// A user-given text (a name, a file name, a description) as Markdown text that renders as
/// exactly that text: every markup character (`` \ ` * _ [ ] < > & | ~ ``) backslash-escaped
/// (CommonMark lets any ASCII punctuation be escaped, so `<script>` stays text in every
/// viewer, tables included), line breaks as spaces, other control characters (and U+E000 to
/// U+E07F) as `\u{..}`.
pub fn md_cell(text: &str) -> String {
    let mut out = String::with_capacity(text.len() + 8);
    for c in text.chars() {
        match c {
            '\n' | '\r' => out.push(' '),
            c if MD_SPECIAL.contains(&c) => {
                out.push('\\');
                out.push(c);
            }
            // Control characters, and the private-use characters report.html's Markdown
            // reader holds escapes in, as `\u{..}`.
            c if c.is_control() || ('\u{E000}'..='\u{E07F}').contains(&c) => {
                out.extend(c.escape_unicode())
            }
            c => out.push(c),
        }
    }
    out
}

/// A user-given name as inline code (`` `name` ``: nothing inside a code span is markup, `|`
/// escaped for tables); a name holding a backtick (which would end the span) or a backslash
/// (which code spans keep, but tables and this crate's HTML read as an escape) as [`md_cell`]
/// text instead.
pub fn md_code(text: &str) -> String {
    if text.contains(['`', '\\']) || text.chars().any(char::is_control) {
        md_cell(text)
    } else {
        format!("`{}`", text.replace('|', "\\|"))
    }
}

/// The unit of a parameter from its name's suffix (the workspace's units-in-names rule).
fn unit_of(field: &str) -> &'static str {
    for (suffix, unit) in [
        ("_n_m_per_rad", "N·m/rad"),
        ("_n_s_per_m", "N·s/m"),
        ("_n_per_m", "N/m"),
        ("_kg_m2", "kg·m²"),
        ("_kg", "kg"),
        ("_pa", "Pa"),
        ("_m", "m"),
    ] {
        if field.ends_with(suffix) {
            return unit;
        }
    }
    ""
}

/// The vehicle, tire and model-option sections of the report: every field of each distinct
/// chassis (from its serde form, so no field is left out), every tire of every set, the
/// options of every rung and what they make of each set's tires (tire damping, footprint); a
/// set whose model cannot be built shows `–` there.
pub fn parameters_md(study: &Study) -> String {
    let mut s = String::new();
    // Distinct chassis (the vehicle without its tires), with the sets that use each.
    let mut chassis: Vec<(Value, Vec<&str>)> = Vec::new();
    for c in &study.cases {
        let mut v = serde_json::to_value(&c.case.vehicle).unwrap_or(Value::Null);
        if let Some(o) = v.as_object_mut() {
            o.remove("tires");
        }
        match chassis.iter_mut().find(|(x, _)| *x == v) {
            Some((_, sets)) => sets.push(&c.label),
            None => chassis.push((v, vec![&c.label])),
        }
    }
    let _ = writeln!(s, "## Vehicle\n");
    let _ = write!(s, "| parameter | unit |");
    for (v, sets) in &chassis {
        let name = v.get("name").and_then(Value::as_str).unwrap_or("vehicle");
        let used = if chassis.len() > 1 {
            format!(" (sets {})", sets.join(", "))
        } else {
            String::new()
        };
        let _ = write!(s, " {}{} |", md_cell(name), md_cell(&used));
    }
    let _ = write!(s, "\n|---|---|");
    for _ in &chassis {
        s.push_str("---|");
    }
    s.push('\n');
    if let Some(Value::Object(first)) = chassis.first().map(|c| &c.0) {
        for field in first.keys().filter(|k| *k != "name") {
            let _ = write!(s, "| `{field}` | {} |", unit_of(field));
            for (v, _) in &chassis {
                let text = match v.get(field) {
                    Some(Value::Number(n)) => n.to_string(),
                    Some(Value::String(t)) => md_cell(t),
                    Some(x) => md_cell(&x.to_string()),
                    None => "–".into(),
                };
                let _ = write!(s, " {text} |");
            }
            s.push('\n');
        }
    }
    let _ = writeln!(
        s,
        "\n## Tires\n\nEach set's tires as given (pressure gauge; the unloaded radius from the size designation where the tire gives none; \
         static load per wheel from the vehicle at rest).\n"
    );
    let _ = writeln!(
        s,
        "| set | axle | tire | size | construction | pressure kPa | vertical stiffness N/m | damping N·s/m | unloaded radius m | static load N |\n|---|---|---|---|---|---|---|---|---|---|"
    );
    for c in &study.cases {
        let model = ridesim_model::Model::new(&c.case.vehicle, ModelOptions::default()).ok();
        for (axle, tire, wheel) in [
            ("front", &c.case.vehicle.tires.front, Wheel::FL),
            ("rear", &c.case.vehicle.tires.rear, Wheel::RL),
        ] {
            let radius = match (tire.unloaded_radius_m, tire.unloaded_radius()) {
                (Some(r), _) => format!("{r}"),
                (None, Ok(r)) => format!("{r:.4} (from size)"),
                (None, Err(_)) => "–".into(),
            };
            let _ = writeln!(
                s,
                "| {} | {axle} | {} | {} | {} | {} | {} | {} | {radius} | {} |",
                md_cell(&c.label),
                md_cell(&tire.name),
                md_cell(&tire.size),
                serde_json::to_value(tire.construction)
                    .ok()
                    .and_then(|v| v.as_str().map(str::to_string))
                    .unwrap_or_default(),
                tire.pressure_pa / 1e3,
                tire.vertical_stiffness_n_per_m,
                tire.damping_n_s_per_m,
                model.as_ref().map_or("–".into(), |m| format!(
                    "{:.0}",
                    m.static_tire_load_n[wheel]
                )),
            );
        }
    }
    let _ = writeln!(
        s,
        "\n## Model options\n\nEach rung (model form) of the study. `tire damping` off drops c_t; a damping ratio replaces each tire's damping by \
         c_t = 2·ζ·√(k_t·m_u); the footprint averages the road over the contact length (`static_deflection`: L = 2·√(2·R·δ)); \
         the road band edge replaces the generated road's upper frequency.\n"
    );
    let _ = writeln!(
        s,
        "| model | tire damping | damping ratio ζ | footprint | road band upper edge cycles/m |\n|---|---|---|---|---|"
    );
    for m in &study.models {
        let footprint = match m.footprint {
            ridesim_model::Footprint::Point => "point".to_string(),
            ridesim_model::Footprint::StaticDeflection => "static_deflection".to_string(),
            ridesim_model::Footprint::Length { length_m } => format!("length {length_m} m"),
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {footprint} | {} |",
            md_code(&m.name),
            if m.tire_damping { "on" } else { "off" },
            m.tire_damping_ratio
                .map_or("– (the tire's own)".into(), |z| z.to_string()),
            m.road_n_max_cycles_per_m
                .map_or("the road's own".into(), |n| n.to_string()),
        );
    }
    let _ = writeln!(
        s,
        "\nWhat each rung makes of each set: the tire damping c_t per tire and the footprint length L per wheel (0 = point contact).\n"
    );
    let _ = writeln!(
        s,
        "| model | set | front c_t N·s/m | rear c_t N·s/m | front footprint mm | rear footprint mm |\n|---|---|---|---|---|---|"
    );
    for m in &study.models {
        for c in &study.cases {
            let row = match ridesim_model::Model::new(&c.case.vehicle, m.model_options()) {
                Ok(model) => format!(
                    "{:.0} | {:.0} | {:.1} | {:.1}",
                    model.corners[Wheel::FL].tire_damping_n_s_per_m,
                    model.corners[Wheel::RL].tire_damping_n_s_per_m,
                    1e3 * model.footprint_length_m[Wheel::FL],
                    1e3 * model.footprint_length_m[Wheel::RL],
                ),
                Err(_) => "– | – | – | –".into(),
            };
            let _ = writeln!(
                s,
                "| {} | {} | {row} |",
                md_code(&m.name),
                md_cell(&c.label)
            );
        }
    }
    s.push('\n');
    s
}

/// The version and command-line section of the report.
fn version_md(options: &ReportOptions) -> String {
    let mut s = format!("## Version and command line\n\nridesim {}\n\n", version());
    match &options.command_line {
        Some(c) => {
            let _ = writeln!(s, "```\n{}\n```\n", c.replace("```", "` ` `"));
        }
        None => {
            s.push_str("(command line not recorded: the report was written by the library)\n\n")
        }
    }
    s
}

/// The report's Markdown text (`modal` is the modal table from [`modal_table`]), with no
/// command line ([`report_md_with`]).
pub fn report_md(
    study: &Study,
    sweep: &StudyResult,
    modal: &str,
    envelope: Option<&Envelope>,
) -> String {
    report_md_with(study, sweep, modal, envelope, &ReportOptions::default())
}

/// The report's Markdown text, with what `options` says about the run.
pub fn report_md_with(
    study: &Study,
    sweep: &StudyResult,
    modal: &str,
    envelope: Option<&Envelope>,
    options: &ReportOptions,
) -> String {
    let (cases, roads, speeds, seeds) =
        (&study.cases, &study.roads, &study.speeds_kmh, &study.seeds);
    let headline = study.headline_model();
    let headline_md = md_code(headline);
    let mut s = String::new();
    let _ = writeln!(s, "# ridesim compare report\n");
    let _ = writeln!(
        s,
        "ridesim {}; the command line, vehicle, tire and model parameters are near the end.\n",
        version()
    );
    let _ = writeln!(
        s,
        "{} runs: {} model forms × {} tire sets × {} roads × {} speeds × {} seeds, {:.0} m per run, {} dt = {} s, {} contact. \
         Wall time {:.1} s on {} thread(s){}.\n",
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
        sweep.threads,
        options.merged_shards.map_or(String::new(), |n| format!(
            ", summed over the {n} shards it was merged from"
        ))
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
            "| {}{} | {} |",
            md_code(&m.name),
            if m.name == headline {
                " (headline)"
            } else {
                ""
            },
            md_cell(&m.description)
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
            "| {} | {} | {} | {} |",
            md_cell(label),
            md_cell(&c.vehicle.tires.front.name),
            md_cell(&c.vehicle.tires.rear.name),
            md_cell(&c.name)
        );
    }
    s.push('\n');
    let _ = writeln!(s, "## Findings (model {headline_md})\n");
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
    s.push_str(&events_md(study, sweep));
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
                format!("{} {:.1} %", md_code(&m.name), 100.0 * worst)
            })
            .collect::<Vec<_>>()
            .join(", ")
    );
    if cases
        .iter()
        .any(|c| c.case.vehicle.has_nonlinear_elements())
    {
        let _ = writeln!(
            s,
            "The vehicle has nonlinear suspension elements (damper curves, bump or rebound stops, docs/suspension.md):              the spectral values are its **linear reference** (each axle's linear damper rate, no stops), exact for the              linear model only; the difference above is how far the nonlinear result departs from it, beside the scatter.\n"
        );
    }
    if roads.iter().any(|r| r.source.has_events()) {
        let _ = writeln!(
            s,
            "A road with events: its spectral values cover the random part of the road only (the events are deterministic);              see the road-event section.\n"
        );
    }
    for road in roads {
        for &v in speeds {
            let mut rows = cell_rows(sweep, headline, &road.label, v);
            rows.sort_by(|a, b| a.front("dlc").0.total_cmp(&b.front("dlc").0));
            let _ = writeln!(
                s,
                "## {} at {v:.0} km/h, model {headline_md} (ranked by front DLC)\n",
                md_cell(&road.label)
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
                    md_cell(&a.tire_set),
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
            "## Findings of model {}{}\n",
            md_code(&m.name),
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
    s.push_str(&parameters_md(study));
    s.push_str(&version_md(options));
    let _ = writeln!(s, "## Modal analysis of the tire sets\n\n{modal}");
    let _ = writeln!(
        s,
        "## Plots\n\n- `dlc_by_tire_set.svg/.png`: front and rear DLC per tire set for each road at {:.0} km/h (model {headline_md})\n\
         - `tradeoff.svg/.png`: comfort (Wk RMS) against road holding (front DLC) per tire set (model {headline_md})\n\
         - `liftoff_vs_speed.svg/.png`: lift-off fraction against speed on the roughest road (model {headline_md})\n\
         - `modes_heatmap.svg/.png`: natural frequencies per mode and tire set (the paper's Fig. 4)\n\
         - `tire_load_psd.svg/.png`: front-left tire-load PSD of the steadiest and least steady front set, class C (or the first road) at the middle speed (model {headline_md}, spectral solution)\n\
         - `envelope.svg/.png`: the safe-speed envelope per tire set and road class (model {headline_md}, when the study has class roads)\n",
        mid(speeds)
    );
    s
}

/// The 95 % CI half-width of the mean lift-off fraction of the wheel with the largest mean
/// (the wheel [`AggRow::max_lift_off`] reports); NaN if there is none.
fn lift_off_ci(a: &AggRow) -> f64 {
    let key = |w: Wheel| format!("lift_off_fraction_{}", w.key());
    Wheel::ALL
        .iter()
        .filter_map(|&w| Some((a.mean.get(&key(w)).copied()?, w)))
        .filter(|(m, _)| m.is_finite())
        .max_by(|x, y| x.0.total_cmp(&y.0))
        .and_then(|(_, w)| a.ci95.get(&key(w)).copied())
        .unwrap_or(f64::NAN)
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
        let _ = write!(s, "| {} |", md_cell(label));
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
    // The classes' relative changes nearly coincide (the linear part of the DLC scales with the
    // road's roughness): each road is drawn a little to the side of the tick, with its own
    // marker shape, so that none hides another.
    let width = 0.36_f64.min(0.12 * roads.len().saturating_sub(1) as f64);
    let dodge = |ri: usize| {
        if roads.len() > 1 {
            -width / 2.0 + width * ri as f64 / (roads.len() - 1) as f64
        } else {
            0.0
        }
    };
    for (ri, road) in roads.iter().enumerate() {
        for (axle, dashed) in [("front", false), ("rear", true)] {
            let mut rows: Vec<&AggRow> = sweep
                .aggregates
                .iter()
                .filter(|a| a.model == headline && a.road == road.label && a.speed_kmh == v)
                .collect();
            rows.sort_by(|a, b| idx(&a.tire_set).total_cmp(&idx(&b.tire_set)));
            let value = |a: &AggRow| {
                if dashed {
                    a.rear("dlc")
                } else {
                    a.front("dlc")
                }
            };
            let Some(reference) = rows
                .iter()
                .find(|a| a.tire_set == cases[0].label)
                .map(|a| value(a).0)
            else {
                continue;
            };
            let pts: Vec<(f64, f64)> = rows
                .iter()
                .map(|a| {
                    (
                        idx(&a.tire_set) + dodge(ri),
                        100.0 * (value(a).0 / reference - 1.0),
                    )
                })
                .collect();
            // The 95 % CI half-width of the set's mean DLC over the seeds, in % of the
            // reference set's mean.
            let y_err: Vec<f64> = rows
                .iter()
                .map(|a| 100.0 * value(a).1 / reference)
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
                marker: Marker::nth(ri),
                y_err,
            });
        }
    }
    let dlc = LineChart {
        title: format!("Dynamic load coefficient per tire set at {v:.0} km/h, relative to {} (model {headline})", cases[0].label),
        caption: "solid line, filled marker = front axle; dashed line, open marker = rear axle; one colour and marker shape per road, drawn side by side\n\
                  bars = 95 % CI of the mean over seeds (differences between sets are tighter: same roads); black ring = flagged (outside the model's validity)".into(),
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
        // Error bars: the 95 % CI of each mean over the seeds. The seed-to-seed scatter is
        // largely common to all sets (same roads), so differences between sets are more
        // precise than the bars suggest (the findings give the paired differences).
        .map(|a| {
            (
                if a.flags.is_empty() {
                    a.tire_set.clone()
                } else {
                    format!("{} (flagged)", a.tire_set)
                },
                a.mean["heave_acc_wk_rms_m_s2"],
                a.front("dlc").0,
                a.ci95
                    .get("heave_acc_wk_rms_m_s2")
                    .copied()
                    .filter(|c| c.is_finite())
                    .unwrap_or(0.0),
                Some(a.front("dlc").1)
                    .filter(|c| c.is_finite())
                    .unwrap_or(0.0),
            )
        })
        .collect();
    let trade = Scatter {
        title: format!("Comfort vs road holding, {} at {v:.0} km/h (model {headline})", tradeoff_road.label),
        caption: "lower-left is better: less body acceleration (ISO 2631 Wk) and steadier front wheel loads; mean over seeds, bars = 95 % CI of the mean; same roads for every set".into(),
        x_label: "heave acceleration Wk RMS [m/s²]".into(),
        y_label: "front DLC".into(),
        points: pts,
    };
    let rough = roads.last().expect("at least one road");
    let lift_series = cases
        .iter()
        .enumerate()
        .map(|(i, StudyCase { label, .. })| {
            let rows: Vec<&AggRow> = sweep
                .aggregates
                .iter()
                .filter(|a| a.model == headline && a.tire_set == *label && a.road == rough.label)
                .collect();
            Series {
                label: label.clone(),
                points: rows
                    .iter()
                    .map(|a| (a.speed_kmh, a.max_lift_off()))
                    .collect(),
                dashed: false,
                color: i,
                marker: Marker::nth(i),
                // The 95 % CI of the mean lift-off of the wheel that lifts most.
                y_err: rows.iter().map(|a| lift_off_ci(a)).collect(),
            }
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
        caption: "fraction of time the most-lifting wheel has zero load, mean over seeds, bars = 95 % CI of the mean; black ring = flagged (outside the model's validity)".into(),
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
    let psd = tire_load_psd_chart(study, sweep)?;
    let mut heat = crate::modal::heatmap(modal, tire_damping);
    heat.cols = cases.iter().map(|c| c.label.clone()).collect();
    for ext in ["svg", "png"] {
        save(&dir.join(format!("dlc_by_tire_set.{ext}")), &dlc)?;
        save(&dir.join(format!("liftoff_vs_speed.{ext}")), &lift)?;
        save(&dir.join(format!("tradeoff.{ext}")), &trade)?;
        save(&dir.join(format!("modes_heatmap.{ext}")), &heat)?;
        if let Some(p) = &psd {
            save(&dir.join(format!("tire_load_psd.{ext}")), p)?;
        }
    }
    Ok(())
}

/// The front-left tire-load PSD (the linear model's response PSD on the road's spectrum) of the
/// headline model's steadiest and least steady front set (by mean front DLC) on class C, or the
/// first road with a spectrum, at the middle speed. `None` when no road has a spectrum.
fn tire_load_psd_chart(study: &Study, sweep: &StudyResult) -> SimResult<Option<LineChart>> {
    let headline = study.headline_model();
    let Some(mi) = study.models.iter().position(|m| m.name == headline) else {
        return Ok(None);
    };
    let v = mid(&study.speeds_kmh);
    let Some(si) = study.speeds_kmh.iter().position(|&x| x == v) else {
        return Ok(None);
    };
    let order = study
        .roads
        .iter()
        .enumerate()
        .filter(|(_, r)| r.label == "class C")
        .chain(study.roads.iter().enumerate());
    let f_hz: Vec<f64> = (0..=98).map(|k| 0.5 + 0.25 * k as f64).collect();
    for (ri, road) in order {
        let mut rows: Vec<&AggRow> = sweep
            .aggregates
            .iter()
            .filter(|a| a.model == headline && a.road == road.label && a.speed_kmh == v)
            .collect();
        if rows.len() < 2 {
            continue;
        }
        rows.sort_by(|a, b| a.front("dlc").0.total_cmp(&b.front("dlc").0));
        let mut series = Vec::new();
        for (k, (row, what)) in [
            (rows[0], "steadiest"),
            (rows[rows.len() - 1], "least steady"),
        ]
        .into_iter()
        .enumerate()
        {
            let Some(ci) = study.cases.iter().position(|c| c.label == row.tire_set) else {
                continue;
            };
            let slot = crate::study::StudySlot {
                model: mi,
                case: ci,
                road: ri,
                speed: si,
                seed: study.seeds.first().copied(),
            };
            let Some(p) = study.drive(&slot)?.response_psd(&f_hz) else {
                break;
            };
            let pts: Vec<(f64, f64)> = f_hz
                .iter()
                .zip(&p.tire_load_n2_per_hz[ridesim_model::Wheel::FL])
                .filter(|(_, g)| **g > 0.0 && g.is_finite())
                .map(|(f, g)| (*f, g.log10()))
                .collect();
            series.push(Series {
                label: format!(
                    "{} ({what}, front DLC {:.3})",
                    row.tire_set,
                    row.front("dlc").0
                ),
                points: pts,
                dashed: k == 1,
                color: k,
                marker: Marker::nth(k),
                y_err: Vec::new(),
            });
        }
        if series.len() == 2 {
            return Ok(Some(LineChart {
                title: format!(
                    "Front-left tire-load PSD, {} at {v:.0} km/h (model {headline})",
                    road.label
                ),
                caption: "the linear model's response PSD on the road's spectrum (spectral solution), log10 of N²/Hz; its integral is the dynamic load variance; `ridesim drive --psd` gives the simulated PSD beside it".into(),
                x_label: "frequency [Hz]".into(),
                y_label: "log10 tire-load PSD [N²/Hz]".into(),
                series,
                x_ticks: None,
            }));
        }
    }
    Ok(None)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Bare words stay bare; anything a shell would split or expand is single-quoted, and a
    /// quote inside survives as `'\''`.
    #[test]
    fn shell_join_quotes_what_the_shell_would_touch() {
        assert_eq!(
            shell_join([
                "ridesim",
                "compare",
                "--classes",
                "B,C",
                "--out",
                "/tmp/r-1"
            ]),
            "ridesim compare --classes B,C --out /tmp/r-1"
        );
        assert_eq!(
            shell_join(["a b", "", "it's", "$HOME", "<x>"]),
            "'a b' '' 'it'\\''s' '$HOME' '<x>'"
        );
    }

    /// The HTML page escapes the figure caption and file name and embeds the SVG bytes as
    /// base64; a hostile name in the Markdown renders as text.
    #[test]
    fn report_html_escapes_and_embeds() {
        let md = "# ridesim compare report\n\nintro\n\n## Robustness across the model ladder\n\n\
                  | model | x |\n|---|---|\n| <script>alert(1)</script> | a ⚠ airborne |\n\n\
                  ## Findings (model `realistic`)\n\n- **\"a&b\"** best\n\n## Plots\n\n- files\n";
        let fig = ReportFigure {
            file: "x<y>.svg".into(),
            caption: "a & b".into(),
            svg: b"<svg xmlns='http://www.w3.org/2000/svg'/>".to_vec(),
        };
        let html = report_html(md, &[fig]);
        assert!(!html.contains("<script>alert"));
        assert!(html.contains("<td>&lt;script&gt;alert(1)&lt;/script&gt;</td>"));
        assert!(html.contains("<td class=\"flag\">a ⚠ airborne</td>"));
        assert!(html.contains("<strong>&quot;a&amp;b&quot;</strong>"));
        assert!(html.contains("alt=\"a &amp; b\""));
        assert!(html.contains("<code>x&lt;y&gt;.svg</code>"));
        assert!(html.contains(&format!(
            "src=\"data:image/svg+xml;base64,{}\"",
            crate::html::base64(b"<svg xmlns='http://www.w3.org/2000/svg'/>")
        )));
        assert!(html.find("Robustness").unwrap() < html.find("Findings").unwrap());
        assert!(html.find("Findings").unwrap() < html.find("About the numbers").unwrap());
    }
}
