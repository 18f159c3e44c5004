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
    let cases = select_cases(
        &args.scenario,
        args.vehicle.as_deref(),
        args.tires.as_deref(),
        true,
    )?;
    let options = ModelOptions::with_tire_damping(!args.no_tire_damping);
    let results = analyse(&cases, options)?;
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
