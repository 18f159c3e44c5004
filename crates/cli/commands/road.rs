//! `ridesim road`: generate ISO 8608 two-track road profiles (CSV or ASAM OpenCRG) and analyse
//! profiles (estimated class, Gd(n0), waviness, RMS, IRI, left/right coherence, PSD plot).

use super::common::{ImageFormat, RoadOptions, check_plot_output, save_plot};
use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand, ValueEnum};
use ridesim_road::{
    AnalysisOptions, CoherenceModel, CrgFormat, ProfileAnalysis, RoadSpec, TwoTrackProfile,
    analyze, generate,
};
use ridesim_sim::RoadSource;
use ridesim_sim::output::write_atomic;
use ridesim_sim::plot::psd::PsdFigure;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// A path for a message, with control characters escaped (`\n`, `\u{1b}`) so that a hostile
/// file name cannot break the one-line error or reach the terminal raw.
fn shown(path: &Path) -> String {
    let mut out = String::new();
    for c in path.display().to_string().chars() {
        if c.is_control() {
            out.extend(c.escape_debug());
        } else {
            out.push(c);
        }
    }
    out
}

/// Writes `text` to a locked stdout. A closed stdout (a broken pipe: `ridesim ... | head -0`)
/// ends the output quietly, as success; any other write error is returned.
fn emit(text: &str) -> Result<()> {
    let mut out = std::io::stdout().lock();
    match write!(out, "{text}").and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        Err(e) => Err(anyhow::Error::new(e).context("cannot write to stdout")),
    }
}

/// The default track width for the coherence: the paper vehicle's mean track, m.
pub fn default_track_m() -> f64 {
    let v = ridesim_model::paper_vehicle();
    0.5 * (v.front_track_m + v.rear_track_m)
}

/// Arguments of `ridesim road`.
#[derive(Args, Debug)]
pub struct RoadArgs {
    #[command(subcommand)]
    command: RoadCommand,
}

#[derive(Subcommand, Debug)]
enum RoadCommand {
    /// Generate a two-track ISO 8608 road profile (CSV `s_m,left_m,right_m` or OpenCRG `.crg`).
    Generate(GenerateArgs),
    /// Analyse a profile (CSV or OpenCRG): class, Gd(n0), waviness, RMS, IRI, coherence by octave band.
    Analyze(AnalyzeArgs),
}

/// Output file format of `road generate`.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum ProfileFormat {
    /// CSV with columns s_m,left_m,right_m (full f64 precision).
    Csv,
    /// ASAM OpenCRG, LRFI text (0.1 µm resolution).
    Crg,
    /// ASAM OpenCRG, KRBI binary (f32).
    CrgBinary,
}

/// Arguments of `ridesim road generate`.
#[derive(Args, Debug)]
pub struct GenerateArgs {
    /// The road (file or class) and overrides.
    #[command(flatten)]
    pub road: RoadOptions,
    /// Distance between the left and right wheel paths B, m (the coherence model's track; default
    /// the paper vehicle's mean track 1.535 m).
    #[arg(long, allow_negative_numbers = true)]
    pub track_m: Option<f64>,
    /// Output file (.csv or .crg), or `-` for standard output (CSV unless --format says
    /// otherwise; crg-binary only when stdout is not a terminal).
    #[arg(long)]
    pub out: PathBuf,
    /// Output format (default from the extension: .csv → csv, .crg → crg; `-` → csv).
    #[arg(long, value_enum)]
    pub format: Option<ProfileFormat>,
}

/// Output format of `road analyze`.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum AnalyzeFormat {
    /// Readable report.
    Table,
    /// JSON object (without the PSD arrays).
    Json,
}

/// Arguments of `ridesim road analyze`.
#[derive(Args, Debug)]
pub struct AnalyzeArgs {
    /// Profile CSV with columns s_m,left_m,right_m (uniform spacing), or an OpenCRG .crg road
    /// (wheel paths at v = ±track/2 with --track-m, else its two long sections).
    pub file: PathBuf,
    /// Draw the estimated PSD against the ISO 8608 class bands to this .svg or .png file; `-`:
    /// to standard output instead of the report (see --image-format).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Image format of `--plot -` (a file's comes from its extension).
    #[arg(long, value_enum, default_value_t = ImageFormat::Svg)]
    pub image_format: ImageFormat,
    /// Also write the Welch spectra as CSV (n_cycles_per_m, left_m3, right_m3, cross_re_m3,
    /// cross_im_m3, coherency) to this file; `-`: to standard output instead of the report.
    #[arg(long)]
    pub psd_out: Option<PathBuf>,
    /// Track width B, m: the reference coherence column (default 1.535) and, for a .crg file,
    /// where the wheel paths are read (default its two long sections).
    #[arg(long, allow_negative_numbers = true)]
    pub track_m: Option<f64>,
    /// Coherence model of the reference column: isotropic (default), ammon, full, independent.
    #[arg(long, default_value = "isotropic")]
    pub coherence: String,
    /// Welch segment length, samples (default 4096).
    #[arg(long, default_value_t = ridesim_road::DEFAULT_SEGMENT_SAMPLES)]
    pub segment_samples: usize,
    /// Lower edge of the fit band, cycles/m (default 0.011).
    #[arg(long, allow_negative_numbers = true, default_value_t = ridesim_road::ISO_N_MIN_CYCLES_PER_M)]
    pub n_min_cycles_per_m: f64,
    /// Upper edge of the fit band, cycles/m (default 2.83).
    #[arg(long, allow_negative_numbers = true, default_value_t = ridesim_road::ISO_N_MAX_CYCLES_PER_M)]
    pub n_max_cycles_per_m: f64,
    /// Output format.
    #[arg(long, value_enum, default_value_t = AnalyzeFormat::Table)]
    pub format: AnalyzeFormat,
}

/// Runs the command.
pub fn run(args: RoadArgs) -> Result<()> {
    match args.command {
        RoadCommand::Generate(a) => run_generate(a),
        RoadCommand::Analyze(a) => run_analyze(a),
    }
}

/// `--track-m` (or the paper vehicle's mean track), checked; the error names the flag.
fn track_or_default(track_m: Option<f64>) -> Result<f64> {
    use ridesim_road::RoadError;
    ridesim_road::check_track_m(track_m.unwrap_or_else(default_track_m)).map_err(|e| match e {
        RoadError::InvalidParameter {
            value,
            unit,
            requirement,
            ..
        } => RoadError::InvalidParameter {
            field: "--track-m".into(),
            value,
            unit,
            requirement,
        }
        .into(),
        e => e.into(),
    })
}

fn format_of(path: &Path, format: Option<ProfileFormat>) -> Result<ProfileFormat> {
    if let Some(f) = format {
        return Ok(f);
    }
    if crate::out::is_stdout(path) {
        return Ok(ProfileFormat::Csv);
    }
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("csv") => Ok(ProfileFormat::Csv),
        Some("crg") => Ok(ProfileFormat::Crg),
        _ => bail!(
            "cannot tell the format of {} from its extension: use .csv or .crg, or --format csv|crg|crg-binary",
            shown(path)
        ),
    }
}

/// One-line description of a spec (used in summaries and OpenCRG comments).
pub fn describe(spec: &RoadSpec) -> String {
    let rough = match spec.class {
        Some(c) => format!(
            "ISO 8608 class {c} (Gd(n0) = {:.0}e-6 m3",
            c.gd_n0_m3() * 1e6
        ),
        None => format!("Gd(n0) = {:.4e} m3 (", spec.effective_gd_n0_m3()),
    };
    let sep = if spec.class.is_some() { ", " } else { "" };
    let base = if spec.smooth {
        "smooth road (no roughness)".to_string()
    } else {
        format!(
            "{rough}{sep}w = {}), band {}-{} cycles/m",
            spec.waviness, spec.n_min_cycles_per_m, spec.n_max_cycles_per_m
        )
    };
    // Road events, if any (a random road's description is unchanged).
    let events: Vec<String> = spec
        .events
        .iter()
        .map(ridesim_sim::road_events::describe_event)
        .collect();
    if events.is_empty() {
        base
    } else {
        format!("{base}; road events: {}", events.join("; "))
    }
}

fn run_generate(args: GenerateArgs) -> Result<()> {
    // Without --road, --class or --gd-n0-m3 the road is class C (RoadOptions::source); the
    // status line says so.
    let to_stdout = crate::out::is_stdout(&args.out);
    if let Some(input) = &args.road.road
        && !to_stdout
    {
        ridesim_sim::output::ensure_not_input(&args.out, std::slice::from_ref(input))?;
    }
    let defaulted = !args.road.names_a_road();
    let format = format_of(&args.out, args.format)?;
    if to_stdout && format == ProfileFormat::CrgBinary {
        crate::out::check_binary_stdout("--out", "an OpenCRG binary profile")?;
    }
    let track_m = track_or_default(args.track_m)?;
    let spec = match args.road.source(true)? {
        RoadSource::Generator { spec, .. } => spec,
        RoadSource::Profile(p) => bail!(
            "road generate needs a generator spec (--road FILE.json, --class or --gd-n0-m3): {} is a profile",
            p.origin
        ),
    };
    let profile = generate(&spec, track_m)?;
    let bytes = match format {
        ProfileFormat::Csv => profile.to_csv().into_bytes(),
        ProfileFormat::Crg | ProfileFormat::CrgBinary => {
            let comment = vec![
                format!("ridesim {} road generate", env!("CARGO_PKG_VERSION")),
                describe(&spec),
                format!(
                    "length {} m, dx {} m, seed {}, {} amplitudes",
                    spec.length_m, spec.dx_m, spec.seed, spec.amplitudes
                ),
                format!(
                    "left/right coherence {} for B = {track_m} m",
                    spec.coherence
                ),
                match spec.enveloping_length_m {
                    Some(b) => format!("tire enveloping: moving average over {b} m"),
                    None => "no tire enveloping".into(),
                },
                format!(
                    "long section 1 = right wheel path (v = -{}), 2 = left (v = +{})",
                    track_m / 2.0,
                    track_m / 2.0
                ),
            ];
            let f = if format == ProfileFormat::Crg {
                CrgFormat::Text
            } else {
                CrgFormat::Binary
            };
            profile.to_opencrg(track_m, f, &comment)?
        }
    };
    if to_stdout {
        crate::out::print_data(&bytes)?;
    } else {
        write_atomic(&args.out, &bytes)?;
    }
    let rms = |z: &[f64]| (z.iter().map(|v| v * v).sum::<f64>() / z.len() as f64).sqrt();
    let status = format!(
        "ridesim: wrote {}: {}, {} samples over {} m at dx {} m, seed {}, {} coherence (B = {track_m} m), {} amplitudes; RMS left {:.2} mm, right {:.2} mm (target {:.2} mm in the band)",
        if to_stdout {
            "standard output".to_string()
        } else {
            shown(&args.out)
        },
        describe(&spec),
        profile.len(),
        profile.length_m(),
        spec.dx_m,
        spec.seed,
        spec.coherence,
        spec.amplitudes,
        rms(&profile.left_m) * 1e3,
        rms(&profile.right_m) * 1e3,
        spec.band_variance_m2().sqrt() * 1e3,
    );
    // A status line: on stderr (stdout is for data), silenced by --quiet.
    let note = if defaulted {
        " (no road named: class C, the default)"
    } else {
        ""
    };
    crate::out::status(format!("{status}{note}"));
    Ok(())
}

fn run_analyze(args: AnalyzeArgs) -> Result<()> {
    // An output must never be the profile it analyses.
    for out in [&args.plot, &args.psd_out].into_iter().flatten() {
        if !crate::out::is_stdout(out) {
            ridesim_sim::output::ensure_not_input(out, std::slice::from_ref(&args.file))?;
        }
    }
    if args.psd_out.as_deref().is_some_and(crate::out::is_stdout)
        && args.format == AnalyzeFormat::Json
    {
        bail!("--psd-out - and --format json both write to standard output: give --psd-out a file");
    }
    if let Some(p) = &args.plot {
        check_plot_output(
            "--plot",
            p,
            args.image_format,
            std::slice::from_ref(&args.file),
        )?;
    }
    let dashes = [args.plot.as_deref(), args.psd_out.as_deref()]
        .into_iter()
        .flatten()
        .filter(|p| crate::out::is_stdout(p))
        .count();
    if args.plot.as_deref().is_some_and(crate::out::is_stdout)
        && (dashes > 1 || args.format == AnalyzeFormat::Json)
    {
        bail!(
            "--plot - and {} both write to standard output: give --plot a file",
            if dashes > 1 {
                "--psd-out -"
            } else {
                "--format json"
            }
        );
    }
    let track_m = track_or_default(args.track_m)?;
    let model: CoherenceModel = args.coherence.parse()?;
    let what = format!("profile {}", shown(&args.file));
    let is_crg = args
        .file
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("crg"));
    let profile = if is_crg {
        let bytes = std::fs::read(&args.file)
            .with_context(|| format!("cannot read {}", shown(&args.file)))?;
        TwoTrackProfile::from_opencrg(&bytes, &what, args.track_m)?
    } else {
        let text = std::fs::read_to_string(&args.file)
            .with_context(|| format!("cannot read {}", shown(&args.file)))?;
        TwoTrackProfile::from_csv(&text, &what)?
    };
    let options = AnalysisOptions {
        segment_samples: args.segment_samples,
        n_min_cycles_per_m: args.n_min_cycles_per_m,
        n_max_cycles_per_m: args.n_max_cycles_per_m,
    };
    let a = analyze(&profile, &options).with_context(|| what.clone())?;
    if let Some(path) = &args.plot {
        let fig = PsdFigure::new(&a, &args.file.display().to_string());
        if save_plot(path, &fig, args.image_format)? {
            // The plot is the data on stdout: no report.
            return Ok(());
        }
        crate::out::status(format!("ridesim: wrote PSD plot {}", shown(path)));
    }
    if let Some(path) = &args.psd_out {
        if crate::out::is_stdout(path) {
            // The spectra are the data on stdout; the readable report is left out.
            return crate::out::print_data(&psd_csv(&a)?);
        }
        write_atomic(path, &psd_csv(&a)?)?;
        crate::out::status(format!("ridesim: wrote PSD table {}", shown(path)));
    }
    match args.format {
        AnalyzeFormat::Table => emit(&table(&a, &args, model, track_m, &profile))?,
        AnalyzeFormat::Json => {
            let mut v = serde_json::to_value(&a)?;
            if let Some(o) = v.as_object_mut() {
                o.remove("psd");
                o.insert("samples".into(), profile.len().into());
                o.insert("welch_segments".into(), a.psd.segments.into());
                o.insert(
                    "welch_bin_cycles_per_m".into(),
                    a.psd.dn_cycles_per_m.into(),
                );
                let reference: Vec<f64> = a
                    .coherence
                    .iter()
                    .map(|b| reference_coherency(&a, model, track_m, b.centre_cycles_per_m))
                    .collect();
                o.insert("reference_coherence_model".into(), model.key().into());
                o.insert("reference_track_m".into(), track_m.into());
                o.insert("reference_coherency".into(), reference.into());
            }
            emit(&format!("{}\n", serde_json::to_string_pretty(&v)?))?;
        }
    }
    Ok(())
}

/// The reference model's γ averaged over the band's bins with ISO weights n^-2 (what the band
/// estimate converges to on a road generated with that model).
fn reference_coherency(
    a: &ProfileAnalysis,
    model: CoherenceModel,
    track_m: f64,
    centre: f64,
) -> f64 {
    ridesim_road::expected_band_coherency(
        model,
        track_m,
        Some(a.class),
        2.0,
        &a.psd.n_cycles_per_m,
        centre,
    )
}

/// The Welch spectra as CSV, one row per bin (the `csv` crate).
fn psd_csv(a: &ProfileAnalysis) -> Result<Vec<u8>> {
    let p = &a.psd;
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "n_cycles_per_m",
        "left_m3",
        "right_m3",
        "cross_re_m3",
        "cross_im_m3",
        "coherency",
    ])?;
    for i in 0..p.n_cycles_per_m.len() {
        let den = (p.left_m3[i] * p.right_m3[i]).sqrt();
        let coh = if den > 0.0 {
            p.cross_re_m3[i] / den
        } else {
            f64::NAN
        };
        w.write_record([
            p.n_cycles_per_m[i].to_string(),
            format!("{:e}", p.left_m3[i]),
            format!("{:e}", p.right_m3[i]),
            format!("{:e}", p.cross_re_m3[i]),
            format!("{:e}", p.cross_im_m3[i]),
            coh.to_string(),
        ])?;
    }
    Ok(w.into_inner()?)
}

fn e6(v: f64) -> String {
    format!("{:.1}e-6", v * 1e6)
}

fn table(
    a: &ProfileAnalysis,
    args: &AnalyzeArgs,
    model: CoherenceModel,
    track_m: f64,
    p: &TwoTrackProfile,
) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Road profile {}: {} m at dx {} m ({} samples per track)",
        shown(&args.file),
        a.length_m,
        a.dx_m,
        p.len()
    );
    let _ = writeln!(
        s,
        "Welch PSD: Hann, {} segments of {:.1} m (bin {:.5} cycles/m), 50 % overlap; fit band {:.4}-{:.3} cycles/m",
        a.psd.segments,
        1.0 / a.psd.dn_cycles_per_m,
        a.psd.dn_cycles_per_m,
        a.fit_n_min_cycles_per_m,
        a.fit_n_max_cycles_per_m
    );
    let c = a.class;
    let bounds = format!(
        "{}-{}",
        c.lower_bound_gd_n0_m3().map_or("0".into(), e6),
        c.upper_bound_gd_n0_m3().map_or("inf".into(), e6)
    );
    let _ = writeln!(
        s,
        "Estimated ISO 8608 class: {c}  (Gd(n0) = {} m3 with w = 2; class {c} mean {} m3, range {bounds} m3)",
        e6(a.gd_n0_m3),
        e6(c.gd_n0_m3())
    );
    let _ = writeln!(s);
    let _ = writeln!(s, "  {:<28} {:>14} {:>14}", "", "left", "right");
    let row = |s: &mut String, name: &str, l: String, r: String| {
        let _ = writeln!(s, "  {name:<28} {l:>14} {r:>14}");
    };
    let (l, r) = (&a.left, &a.right);
    row(&mut s, "Gd(n0), w = 2 [m3]", e6(l.gd_n0_m3), e6(r.gd_n0_m3));
    row(&mut s, "class", l.class.to_string(), r.class.to_string());
    row(
        &mut s,
        "free fit: waviness w",
        format!("{:.3}", l.free_waviness),
        format!("{:.3}", r.free_waviness),
    );
    row(
        &mut s,
        "free fit: Gd(n0) [m3]",
        e6(l.free_gd_n0_m3),
        e6(r.free_gd_n0_m3),
    );
    row(
        &mut s,
        "RMS in the fit band [mm]",
        format!("{:.3}", l.band_rms_m * 1e3),
        format!("{:.3}", r.band_rms_m * 1e3),
    );
    let iri = |v: Option<f64>| v.map_or("n/a".to_string(), |x| format!("{x:.2}"));
    row(
        &mut s,
        "IRI [m/km]",
        iri(a.iri_left_m_per_km),
        iri(a.iri_right_m_per_km),
    );
    row(
        &mut s,
        "IRI expected for Gd(n0)",
        format!("{:.2}", ridesim_road::iri_expected_m_per_km(l.gd_n0_m3)),
        format!("{:.2}", ridesim_road::iri_expected_m_per_km(r.gd_n0_m3)),
    );
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "Left/right coherence by octave band (reference: {} model for B = {track_m} m, class {c}, averaged over the band):",
        model
    );
    let _ = writeln!(
        s,
        "  {:>14} {:>6} {:>10} {:>10} {:>12}",
        "n [cycles/m]", "bins", "coherency", "gamma^2", "reference"
    );
    for b in &a.coherence {
        let _ = writeln!(
            s,
            "  {:>14.4} {:>6} {:>10.3} {:>10.3} {:>12.3}",
            b.centre_cycles_per_m,
            b.bins,
            b.coherency,
            b.squared_coherence,
            reference_coherency(a, model, track_m, b.centre_cycles_per_m)
        );
    }
    s
}
