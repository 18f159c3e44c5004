//! `ridesim drive`: one car, one road, one speed. Resolves the drive with the library, runs it
//! with a progress bar (and the MCAP recorder / time-series writer / live view when asked), prints the
//! summary table and optionally the frequency-domain expectation beside it.

use super::common::{RecordArgs, RoadOptions, SimOptions};
use crate::Interrupted;
use crate::progress::Progress;
use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use ridesim_model::Wheel;
use ridesim_sim::spectra::{self, PsdCollector};
use ridesim_sim::{
    CancelToken, Drive, DriveLength, DriveOutcome, LiveSpeed, LiveView, McapRecording, Observers,
    TimeseriesWriter, output, select_cases, select_models,
};
use ridesim_solver::{BodySummary, DriveSummary, Observer};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Output format of `ridesim drive` on stdout.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum DriveFormat {
    /// The readable table.
    Table,
    /// The summary JSON (the document `--summary-json` writes).
    Json,
}

/// Arguments of `ridesim drive`.
#[derive(Args, Debug)]
pub struct DriveArgs {
    /// Paper scenario number 1..=12 (default 1).
    #[arg(long, allow_negative_numbers = true)]
    pub scenario: Option<i64>,
    /// Vehicle JSON file (default: the paper's vehicle).
    #[arg(long)]
    pub vehicle: Option<PathBuf>,
    /// Custom tire set FRONT,REAR (built-in names or tire JSON files).
    #[arg(long)]
    pub tires: Option<String>,
    /// Road options (road file or ISO class, seed, coherence, ...); `--length-m` is the drive length.
    #[command(flatten)]
    pub road: RoadOptions,
    /// Drive speed, km/h.
    #[arg(long, default_value_t = 72.0, allow_negative_numbers = true)]
    pub speed_kmh: f64,
    /// Drive duration, s (instead of --length-m).
    #[arg(long, allow_negative_numbers = true)]
    pub duration_s: Option<f64>,
    /// Model form: a built-in ladder rung (paper, paper-no-tire-damping, realistic-damping,
    /// footprint, realistic; see `ridesim preset models`) or a rung JSON file.
    #[arg(long, default_value = "paper")]
    pub model: String,
    /// Solver options.
    #[command(flatten)]
    pub sim: SimOptions,
    /// Write the summary as JSON to this file (`-`: to standard output, instead of the table).
    #[arg(long)]
    pub summary_json: Option<PathBuf>,
    /// What to print on stdout: the readable table, or the summary JSON [default: table].
    #[arg(long, value_enum)]
    pub format: Option<DriveFormat>,
    /// Also compute the frequency-domain expectation (linear model) and print it beside the simulation.
    #[arg(long)]
    pub spectral: bool,
    /// Write the PSDs of the tire loads and body accelerations (Welch, over the evaluated
    /// time) beside the linear model's response PSDs to this CSV file (`-`: standard output).
    #[arg(long, value_name = "FILE.csv")]
    pub psd: Option<PathBuf>,
    /// Welch segment length of `--psd`, s (a power of two of samples at most this long).
    #[arg(long, default_value_t = ridesim_sim::spectra::DEFAULT_PSD_SEGMENT_S, requires = "psd", allow_negative_numbers = true)]
    pub psd_segment_s: f64,
    /// Recording options.
    #[command(flatten)]
    pub record: RecordArgs,
}

/// The one output that goes to standard output, if any: `--summary-json -`, `--timeseries -`,
/// `--mcap -` or `--format json`, by flag; two of them are refused.
fn stdout_output(args: &DriveArgs) -> Result<Option<&'static str>> {
    let dash = |p: &Option<PathBuf>| p.as_deref().is_some_and(crate::out::is_stdout);
    let named: Vec<&'static str> = [
        (dash(&args.summary_json), "--summary-json -"),
        (dash(&args.record.timeseries), "--timeseries -"),
        (dash(&args.record.mcap), "--mcap -"),
        (dash(&args.psd), "--psd -"),
        (args.format == Some(DriveFormat::Json), "--format json"),
    ]
    .into_iter()
    .filter_map(|(on, flag)| on.then_some(flag))
    .collect();
    match named[..] {
        [] => Ok(None),
        [one] => Ok(Some(one)),
        [a, b, ..] => bail!("{a} and {b} both write to standard output: give one of them a file"),
    }
}

/// `--mcap -`: the recording is made in a registered temporary file (the recorder needs a
/// seekable file) and copied to stdout at the end.
struct McapToStdout {
    path: PathBuf,
    _guard: ridesim_sim::TemporaryGuard,
}

impl McapToStdout {
    fn new(cancel: &CancelToken) -> Self {
        let path = std::env::temp_dir().join(format!("ridesim-{}.mcap", std::process::id()));
        let _guard = cancel.track_temporary(&path);
        McapToStdout { path, _guard }
    }

    fn copy(&self) -> Result<()> {
        let mut f = std::fs::File::open(&self.path)
            .with_context(|| format!("cannot read back {}", self.path.display()))?;
        crate::out::copy_to_stdout(&mut f)
    }
}

impl Drop for McapToStdout {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// Runs the command.
pub fn run(args: DriveArgs, cancel: &CancelToken) -> Result<()> {
    let on_stdout = stdout_output(&args)?;
    if on_stdout == Some("--mcap -") {
        crate::out::check_binary_stdout("--mcap", "an MCAP recording")?;
    }
    let scenarios: Vec<i64> = args.scenario.into_iter().collect();
    let case = select_cases(
        &scenarios,
        args.vehicle.as_deref(),
        args.tires.as_deref(),
        false,
    )?
    .into_iter()
    .next()
    .context("no case selected")?;
    let length = match (args.road.length_m, args.duration_s) {
        (Some(_), Some(_)) => bail!("--length-m and --duration-s are mutually exclusive"),
        (Some(l), None) => DriveLength::Meters(l),
        (None, Some(t)) => DriveLength::Seconds(t),
        (None, None) => DriveLength::Default,
    };
    args.record.check(args.psd.is_some())?;
    if !(args.psd_segment_s.is_finite() && args.psd_segment_s > 0.0) {
        bail!("psd_segment_s must be > 0 s, got {} s", args.psd_segment_s);
    }
    // The flags of --live are checked before anything runs; its rate needs dt (below).
    args.record.live_options(args.sim.settings().dt_s)?;
    let source = args.road.source(false)?;
    let mut rung = select_models(std::slice::from_ref(&args.model))?
        .into_iter()
        .next()
        .context("no model selected")?;
    if args.sim.no_tire_damping {
        rung.tire_damping = false;
        rung.name = format!("{}+no-tire-damping", rung.name);
    }
    let drive = Drive::with_model(
        case,
        source,
        args.speed_kmh,
        length,
        &args.sim.settings(),
        &rung,
    )?;
    let live_options = args.record.live_options(drive.settings.dt_s)?;
    // Outputs: never an input, never twice the same file, only regular files (checked before
    // the run; the writers check again when they create and install).
    let tires: Vec<String> = args.tires.iter().cloned().collect();
    let roads: Vec<PathBuf> = args.road.road.iter().cloned().collect();
    let inputs = super::common::input_files(
        args.vehicle.as_deref(),
        &tires,
        &roads,
        std::slice::from_ref(&args.model),
    );
    let outputs: Vec<&std::path::Path> = [
        args.summary_json.as_deref(),
        args.record.mcap.as_deref(),
        args.record.timeseries.as_deref(),
        args.psd.as_deref(),
    ]
    .into_iter()
    .flatten()
    .filter(|p| !crate::out::is_stdout(p))
    .collect();
    super::common::check_outputs(&outputs, &inputs)?;
    for p in [args.summary_json.as_deref(), args.psd.as_deref()]
        .into_iter()
        .flatten()
        .filter(|p| !crate::out::is_stdout(p))
    {
        output::check_output_folder(p)?;
    }
    if let Some(p) = args.psd.as_deref().filter(|p| !crate::out::is_stdout(p)) {
        output::check_output_target(p, args.record.force)?;
    }
    let profile = drive.profile()?;
    // The live view first: a busy address fails before any file is started, and the wait for
    // a viewer comes before the drive.
    let mut live = live_options
        .as_ref()
        .map(|o| LiveView::start(o, &drive, &profile, Some(cancel)))
        .transpose()?;
    if let (Some(l), Some(o)) = (&live, &live_options) {
        let pace = match o.speed {
            LiveSpeed::Max => "as fast as it runs".to_string(),
            LiveSpeed::Factor(1.0) => "in real time".to_string(),
            LiveSpeed::Factor(f) => format!("at {f}x real time"),
        };
        crate::out::status(format!(
            "ridesim: live on {} (Foxglove or Lichtblick: Open connection → Foxglove WebSocket → {}), {pace}",
            l.url(),
            l.url()
        ));
        if args.record.live_wait {
            crate::out::status("ridesim: waiting for a viewer to connect (Ctrl-C stops)");
            if !l.wait_for_viewer() {
                return Err(Interrupted.into());
            }
        }
    }
    let mcap_stdout = (on_stdout == Some("--mcap -")).then(|| McapToStdout::new(cancel));
    let mut recorder = args
        .record
        .recording(drive.settings.dt_s)
        .map(|mut o| {
            if let Some(m) = &mcap_stdout {
                o.path = m.path.clone();
                o.overwrite = true;
            }
            McapRecording::start(&o, &drive, &profile, Some(cancel))
        })
        .transpose()?;
    let mut series = args
        .record
        .timeseries
        .as_ref()
        .map(|p| {
            if crate::out::is_stdout(p) {
                TimeseriesWriter::to_stream(
                    Box::new(std::io::stdout()),
                    drive.settings.dt_s,
                    args.record.timeseries_rate_hz(),
                )
            } else {
                TimeseriesWriter::create(
                    p,
                    drive.settings.dt_s,
                    args.record.timeseries_rate_hz(),
                    args.record.force,
                    Some(cancel),
                )
            }
        })
        .transpose()?;
    let mut psd = args.psd.as_ref().map(|_| PsdCollector::new(&drive));
    let mut progress = Progress::steps(drive.steps, "drive");
    let outcome = {
        let mut all = Observers(vec![&mut progress as &mut dyn Observer]);
        if let Some(r) = recorder.as_mut() {
            all.0.push(r);
        }
        if let Some(t) = series.as_mut() {
            all.0.push(t);
        }
        if let Some(p) = psd.as_mut() {
            all.0.push(p);
        }
        if let Some(l) = live.as_mut() {
            all.0.push(l);
        }
        drive.run(&profile, &mut all, Some(cancel))
    };
    progress.finish();
    let live_failure = live.as_mut().and_then(LiveView::take_failure);
    if let Some(l) = live {
        l.finish();
    }
    // A writer's own error (typed: a full disk is exit 1) rather than the solver's text of it.
    let outcome = match outcome {
        Ok(o) => o,
        Err(e) => {
            if let Some(f) = recorder.as_mut().and_then(McapRecording::take_failure) {
                return Err(ridesim_sim::SimError::from(f).into());
            }
            if let Some(f) = series.as_mut().and_then(TimeseriesWriter::take_failure) {
                return Err(f.into());
            }
            if let Some(f) = live_failure {
                return Err(ridesim_sim::SimError::from(f).into());
            }
            return Err(e.into());
        }
    };
    let spectral = if args.spectral {
        drive.spectral()
    } else {
        None
    };
    let mut json = drive.summary_json(&outcome, spectral.as_ref());
    // An interrupted drive's files state what was simulated, beside what was planned.
    drive.state_simulated(&mut json, &outcome);
    if let Some(rec) = recorder {
        rec.finish(&json)?;
    }
    if let Some(m) = &mcap_stdout {
        m.copy()?;
    }
    if let Some(t) = series {
        t.finish()?;
    }
    if let Some(path) = args
        .summary_json
        .as_deref()
        .filter(|p| !crate::out::is_stdout(p))
    {
        let text = serde_json::to_string_pretty(&json)?;
        output::write_file(path, text.as_bytes(), true, Some(cancel))?;
    }
    let psd_csv = match (&psd, &args.psd) {
        (Some(c), Some(path)) => {
            let csv = spectra::write_columns(&spectra::drive_psd(&drive, c, args.psd_segment_s)?)?;
            if !crate::out::is_stdout(path) {
                output::write_file(path, &csv, args.record.force, Some(cancel))?;
                crate::out::status(format!("ridesim: wrote PSD table {}", path.display()));
            }
            Some(csv)
        }
        _ => None,
    };
    if !outcome.completed() {
        crate::out::eprint(format!(
            "ridesim: drive stopped early at step {} of {} (t = {:.3} s); the outputs cover what was simulated",
            outcome.steps_done,
            drive.steps,
            outcome.steps_done as f64 * drive.settings.dt_s
        ));
    }
    match on_stdout {
        // The table only when stdout carries no data.
        None => crate::out::print(table(&drive, &outcome, spectral.as_ref()))?,
        Some("--summary-json -" | "--format json") => crate::out::print_data(
            format!("{}\n", serde_json::to_string_pretty(&json)?).as_bytes(),
        )?,
        Some("--psd -") => crate::out::print_data(psd_csv.as_deref().unwrap_or_default())?,
        Some(_) => {}
    }
    if !outcome.completed() {
        return Err(Interrupted.into());
    }
    Ok(())
}

fn fmt_opt(v: Option<f64>, scale: f64, prec: usize) -> String {
    v.map_or("-".into(), |x| format!("{:.*}", prec, x * scale))
}

/// The readable summary table.
pub fn table(drive: &Drive, outcome: &DriveOutcome, spectral: Option<&DriveSummary>) -> String {
    let sim = &outcome.summary;
    let mut s = String::new();
    let c = &drive.case;
    let solver = drive.settings.solver_options();
    let extent = if outcome.completed() {
        format!("{:.0} m, {:.1} s", drive.length_m(), drive.duration_s())
    } else {
        let done_s = outcome.steps_done as f64 * drive.settings.dt_s;
        format!(
            "{:.0} m, {:.1} s simulated (interrupted; {:.0} m, {:.1} s planned)",
            done_s * drive.speed_m_per_s,
            done_s,
            drive.length_m(),
            drive.duration_s()
        )
    };
    let _ = writeln!(
        s,
        "Drive: {} | road {} | {:.1} km/h | {} | model {} | {} dt {} s | {} contact | seed {}",
        c.scenario
            .map_or_else(|| c.name.clone(), |n| format!("scenario {n} ({})", c.name)),
        drive.road.label(),
        drive.speed_m_per_s * 3.6,
        extent,
        drive.model_name,
        solver.scheme.name(),
        solver.dt_s,
        solver.contact.name(),
        drive
            .road
            .seed()
            .map_or("- (profile)".to_string(), |s| s.to_string())
    );
    let sp = spectral.is_some();
    let _ = writeln!(
        s,
        "{:<6} {:>10} {:>11} {:>8}{} {:>10} {:>9}{} {:>11}{} {:>10}",
        "wheel",
        "static N",
        "dyn RMS N",
        "DLC",
        if sp { "  DLC(spec)" } else { "" },
        "min N",
        "lift-off",
        if sp { " lift(spec)" } else { "" },
        "travel RMS mm",
        if sp { " (spec)" } else { "" },
        "travel max mm"
    );
    for w in Wheel::ALL {
        let a = sim.wheel(w);
        let b = spectral.map(|x| x.wheel(w));
        let _ = writeln!(
            s,
            "{:<6} {:>10.1} {:>11.1} {:>8.4}{} {:>10} {:>9.4}{} {:>13.2}{} {:>10}",
            w.key(),
            a.static_load_n,
            a.dynamic_load_rms_n,
            a.dlc,
            b.map_or(String::new(), |b| format!(" {:>10.4}", b.dlc)),
            fmt_opt(a.min_load_n, 1.0, 1),
            a.lift_off_fraction,
            b.map_or(String::new(), |b| format!(" {:>10.4}", b.lift_off_fraction)),
            a.suspension_travel_rms_m * 1e3,
            b.map_or(String::new(), |b| format!(
                " {:>6.2}",
                b.suspension_travel_rms_m * 1e3
            )),
            fmt_opt(a.suspension_travel_max_m, 1e3, 2),
        );
    }
    s.push_str("body\n");
    let sb = spectral.map(|x| &x.body);
    type Get = fn(&BodySummary) -> f64;
    let rows: [(&str, Get, &str); 5] = [
        ("heave acceleration RMS", |b| b.heave_acc_rms_m_s2, "m/s²"),
        (
            "heave acceleration Wk RMS (ISO 2631)",
            |b| b.heave_acc_wk_rms_m_s2,
            "m/s²",
        ),
        ("VDV (Wk)", |b| b.vdv_m_s1_75, "m/s^1.75"),
        ("roll acceleration RMS", |b| b.roll_acc_rms_rad_s2, "rad/s²"),
        (
            "pitch acceleration RMS",
            |b| b.pitch_acc_rms_rad_s2,
            "rad/s²",
        ),
    ];
    for (name, get, unit) in rows {
        let _ = writeln!(
            s,
            "  {name:<34} {:>10.4}{} {unit}",
            get(&sim.body),
            sb.map(get)
                .map_or(String::new(), |b| format!("   (spectral {b:.4})"))
        );
    }
    let nonlinear = drive.model.has_nonlinear_elements();
    if sp {
        s.push_str("(spectral: frequency-domain expectation of the linear model; lift-off = Gaussian Φ(−1/DLC), VDV = 3^¼·a_w·T^¼)\n");
        if nonlinear {
            s.push_str(&linear_reference_note(sim, spectral));
        }
    }
    if nonlinear {
        s.push_str(&suspension_table(sim));
    }
    // Road events (none on a random road: the table above is all).
    s.push_str(&ridesim_sim::road_events::events_table(
        &outcome.events,
        sp,
        nonlinear,
    ));
    s
}

/// With nonlinear suspension elements the spectral solution is the linear reference (each
/// axle's linear damper rate, no stops): how far the simulation departs from it.
fn linear_reference_note(sim: &DriveSummary, spectral: Option<&DriveSummary>) -> String {
    let Some(spec) = spectral else {
        return String::new();
    };
    let dev = |w: Wheel| sim.wheel(w).dlc / spec.wheel(w).dlc - 1.0;
    let (lo, hi) = Wheel::ALL
        .iter()
        .map(|&w| dev(w))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), d| {
            (a.min(d), b.max(d))
        });
    let wk = sim.body.heave_acc_wk_rms_m_s2 / spec.body.heave_acc_wk_rms_m_s2 - 1.0;
    format!(
        "(spectral with nonlinear suspension elements: the linear reference — each axle's linear damper rate, no stops; the simulated DLC departs from it by {:+.1} … {:+.1} %, the Wk RMS by {:+.1} %)\n",
        100.0 * lo,
        100.0 * hi,
        100.0 * wk
    )
}

/// The suspension elements' statistics (only for a vehicle with nonlinear elements).
fn suspension_table(sim: &DriveSummary) -> String {
    let mut s = String::from(
        "suspension elements\nwheel   bump s  bump %  bump max N   reb s  reb max N  compr mm  ext mm  damper max N (c/r)\n",
    );
    for w in Wheel::ALL {
        let Some(e) = &sim.wheel(w).suspension_elements else {
            continue;
        };
        let _ = writeln!(
            s,
            "{:<5} {:>8.3} {:>7.2} {:>11.0} {:>7.3} {:>10.0} {:>9.2} {:>7.2}  {:.0} / {:.0}",
            w.key(),
            e.bump_stop_contact_s,
            100.0 * e.bump_stop_contact_fraction,
            e.bump_stop_peak_force_n,
            e.rebound_stop_contact_s,
            e.rebound_stop_peak_force_n,
            1e3 * e.peak_compression_m,
            1e3 * e.peak_extension_m,
            e.damper_peak_compression_force_n,
            e.damper_peak_rebound_force_n
        );
    }
    if let Some(it) = &sim.newmark_iterations {
        let _ = writeln!(
            s,
            "  Newmark iteration: {:.3} iterations per step (max {}), {} unconverged of {} steps (tolerance {:e} m)",
            it.mean_iterations_per_step(),
            it.max_iterations_per_step,
            it.unconverged_steps,
            it.steps,
            it.tolerance_m
        );
    }
    s
}
