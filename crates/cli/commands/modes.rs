//! `ridesim modes`: natural frequencies, damping ratios and mode shapes of the 7-DOF model for
//! the paper's 12 tire scenarios (default) or a custom case; table, JSON or CSV, and the
//! paper's Fig. 4 heatmap.

use super::common::{ImageFormat, check_plot_output, save_plot};
use anyhow::{Result, bail};
use clap::{Args, ValueEnum};
use ridesim_model::ModelOptions;
use ridesim_sim::modal::{CaseModes, analyse, heatmap, scenario_key};
use ridesim_sim::select_cases;
use std::fmt::Write as _;
use std::path::PathBuf;

/// Output format.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum OutputFormat {
    /// Readable table.
    Table,
    /// JSON array, one object per scenario (the documented contract).
    Json,
    /// CSV, one row per (scenario, mode).
    Csv,
}

/// Arguments of `ridesim modes`.
#[derive(Args, Debug)]
pub struct ModesArgs {
    /// Paper scenario number(s) 1..=12 (repeat or comma-separate); default all 12.
    #[arg(
        long,
        value_delimiter = ',',
        allow_negative_numbers = true,
        allow_hyphen_values = true
    )]
    pub scenario: Vec<i64>,
    /// Vehicle JSON file (default: the paper's vehicle; see `ridesim preset vehicle`).
    #[arg(long)]
    pub vehicle: Option<PathBuf>,
    /// Custom tire set FRONT,REAR: built-in tire names or tire JSON files.
    #[arg(long)]
    pub tires: Option<String>,
    /// Leave the tire damping out of the model, as the paper did.
    #[arg(long)]
    pub no_tire_damping: bool,
    /// Output format.
    #[arg(long, value_enum, default_value_t = OutputFormat::Table)]
    pub format: OutputFormat,
    /// Also draw the frequency heatmap (modes × scenarios) to this .svg or .png file; `-`:
    /// to standard output instead of the table (see --image-format).
    #[arg(long)]
    pub heatmap: Option<PathBuf>,
    /// Image format of `--heatmap -` (a file's comes from its extension).
    #[arg(long, value_enum, default_value_t = ImageFormat::Svg)]
    pub image_format: ImageFormat,
    /// Also write the transfer functions road → tire load and road → body acceleration
    /// (magnitude and phase, every output per road input under each wheel) of each case to this
    /// CSV file; `-`: to standard output instead of the table.
    #[arg(long, value_name = "FILE.csv")]
    pub frf: Option<PathBuf>,
    /// Lowest frequency of `--frf`, Hz.
    #[arg(
        long,
        default_value_t = 0.1,
        requires = "frf",
        allow_negative_numbers = true
    )]
    pub frf_min_hz: f64,
    /// Highest frequency of `--frf`, Hz.
    #[arg(
        long,
        default_value_t = 50.0,
        requires = "frf",
        allow_negative_numbers = true
    )]
    pub frf_max_hz: f64,
    /// Number of log-spaced frequencies of `--frf`.
    #[arg(long, default_value_t = 400, requires = "frf")]
    pub frf_points: usize,
    /// Replace an existing `--frf` file.
    #[arg(long, requires = "frf")]
    pub force: bool,
}

/// The transfer-function table of every case: a `scenario` column, then the columns of
/// [`ridesim_sim::spectra::frf_columns`], one block of rows per case.
fn frf_csv(cases: &[ridesim_sim::Case], options: ModelOptions, f_hz: &[f64]) -> Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = false;
    for c in cases {
        let model = ridesim_model::Model::new(&c.vehicle, options)?;
        let cols = ridesim_sim::spectra::frf_columns(&model, f_hz);
        if !header {
            let mut names = vec!["scenario".to_string()];
            names.extend(cols.iter().map(|c| c.0.clone()));
            w.write_record(&names)?;
            header = true;
        }
        let key = c
            .scenario
            .map_or_else(|| "custom".to_string(), |n| n.to_string());
        for r in 0..f_hz.len() {
            let mut row = vec![key.clone()];
            row.extend(cols.iter().map(|c| c.1[r].to_string()));
            w.write_record(&row)?;
        }
    }
    Ok(w.into_inner()?)
}

/// The readable table.
pub fn table(results: &[CaseModes]) -> String {
    let mut s = String::new();
    for c in results {
        let _ = writeln!(s, "Scenario {}: {}", scenario_key(c), c.name);
        let _ = writeln!(
            s,
            "  front {} ({:.0} N/m), rear {} ({:.0} N/m), tire damping {}",
            c.front_tire,
            c.front_tire_stiffness_n_per_m,
            c.rear_tire,
            c.rear_tire_stiffness_n_per_m,
            if c.tire_damping { "on" } else { "off" }
        );
        let _ = writeln!(
            s,
            "  {:<4} {:<24} {:>12} {:>10} {:>8}",
            "mode", "label", "undamped Hz", "damped Hz", "zeta"
        );
        for (i, m) in c.modes.iter().enumerate() {
            let damped = m
                .damped_hz
                .map_or("overdamped".to_string(), |f| format!("{f:.3}"));
            let _ = writeln!(
                s,
                "  {:<4} {:<24} {:>12.3} {:>10} {:>8.3}",
                i + 1,
                m.label.describe(),
                m.undamped_hz,
                damped,
                m.damping_ratio
            );
        }
        s.push('\n');
    }
    s
}

/// The CSV (one row per scenario and mode), written with the `csv` crate.
pub fn csv(results: &[CaseModes]) -> Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "scenario",
        "name",
        "front_tire",
        "rear_tire",
        "mode",
        "label",
        "undamped_hz",
        "damped_hz",
        "damping_ratio",
        "shape_heave",
        "shape_roll",
        "shape_pitch",
        "shape_fl",
        "shape_fr",
        "shape_rl",
        "shape_rr",
    ])?;
    for c in results {
        for (i, m) in c.modes.iter().enumerate() {
            let sh = &m.shape;
            let mut row = vec![
                c.scenario.map_or(String::new(), |n| n.to_string()),
                c.name.clone(),
                c.front_tire.clone(),
                c.rear_tire.clone(),
                (i + 1).to_string(),
                m.label.key().to_string(),
                m.undamped_hz.to_string(),
                m.damped_hz.map_or(String::new(), |f| f.to_string()),
                m.damping_ratio.to_string(),
            ];
            row.extend(
                [sh.heave, sh.roll, sh.pitch, sh.fl, sh.fr, sh.rl, sh.rr].map(|v| v.to_string()),
            );
            w.write_record(&row)?;
        }
    }
    Ok(w.into_inner()?)
}

/// Runs the command.
pub fn run(args: ModesArgs) -> Result<()> {
    if let Some(path) = &args.heatmap {
        let tires: Vec<String> = args.tires.iter().cloned().collect();
        let inputs = super::common::input_files(args.vehicle.as_deref(), &tires, &[], &[]);
        check_plot_output("--heatmap", path, args.image_format, &inputs)?;
        if crate::out::is_stdout(path) && args.format != OutputFormat::Table {
            bail!(
                "--heatmap - and --format {} both write to standard output: give --heatmap a file",
                if args.format == OutputFormat::Json {
                    "json"
                } else {
                    "csv"
                }
            );
        }
    }
    if let Some(path) = &args.frf {
        if crate::out::is_stdout(path)
            && (args.format != OutputFormat::Table
                || args.heatmap.as_deref().is_some_and(crate::out::is_stdout))
        {
            bail!("--frf - and another output both write to standard output: give --frf a file");
        }
        if !crate::out::is_stdout(path) {
            let tires: Vec<String> = args.tires.iter().cloned().collect();
            let inputs = super::common::input_files(args.vehicle.as_deref(), &tires, &[], &[]);
            super::common::check_outputs(&[path.as_path()], &inputs)?;
            ridesim_sim::output::check_output_folder(path)?;
            ridesim_sim::output::check_output_target(path, args.force)?;
        }
    }
    let f_hz = match &args.frf {
        Some(_) => Some(
            ridesim_sim::spectra::log_grid(args.frf_min_hz, args.frf_max_hz, args.frf_points)
                .map_err(|e| {
                    // The library names the Python arguments; the flags are `--frf-…`.
                    e.with_option_names(&[
                        ("f_min_hz", "frf_min_hz"),
                        ("f_max_hz", "frf_max_hz"),
                        ("points", "frf_points"),
                    ])
                })?,
        ),
        None => None,
    };
    let cases = select_cases(
        &args.scenario,
        args.vehicle.as_deref(),
        args.tires.as_deref(),
        true,
    )?;
    let options = ModelOptions::with_tire_damping(!args.no_tire_damping);
    let results = analyse(&cases, options)?;
    if let (Some(path), Some(f_hz)) = (&args.frf, &f_hz) {
        let bytes = frf_csv(&cases, options, f_hz)?;
        if crate::out::is_stdout(path) {
            return crate::out::print_data(&bytes);
        }
        ridesim_sim::output::write_file(path, &bytes, args.force, None)?;
        crate::out::status(format!(
            "ridesim: wrote transfer functions {}",
            path.display()
        ));
    }
    if let Some(path) = &args.heatmap {
        let fig = heatmap(&results, options.tire_damping);
        if save_plot(path, &fig, args.image_format)? {
            // The heatmap is the data on stdout: no table.
            return Ok(());
        }
        crate::out::status(format!("ridesim: wrote heatmap {}", path.display()));
    }
    match args.format {
        OutputFormat::Table => crate::out::print(table(&results)),
        OutputFormat::Json => crate::out::print_data(
            format!("{}\n", serde_json::to_string_pretty(&results)?).as_bytes(),
        ),
        OutputFormat::Csv => crate::out::print_data(&csv(&results)?),
    }
}
