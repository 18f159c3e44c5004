//! `ridesim modes`: natural frequencies, damping ratios and mode shapes of the 7-DOF model for
//! the paper's 12 tire scenarios (default) or a custom case; table, JSON or CSV, and the
//! paper's Fig. 4 heatmap.

use crate::inputs::{Case, select_cases};
use crate::plot::heatmap::Heatmap;
use anyhow::Result;
use clap::{Args, ValueEnum};
use ridesim_model::{Mode, ModeLabel, Model, ModelOptions};
use serde::Serialize;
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
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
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
    /// Also draw the frequency heatmap (modes × scenarios) to this .svg or .png file.
    #[arg(long)]
    pub heatmap: Option<PathBuf>,
}

/// Modal results of one case, as serialised in the JSON contract.
#[derive(Serialize, Debug, Clone)]
pub struct CaseModes {
    /// 1-based paper scenario number (null for a custom tire set).
    pub scenario: Option<usize>,
    /// Case description.
    pub name: String,
    /// Front tire name.
    pub front_tire: String,
    /// Rear tire name.
    pub rear_tire: String,
    /// Front tire vertical stiffness, N/m.
    pub front_tire_stiffness_n_per_m: f64,
    /// Rear tire vertical stiffness, N/m.
    pub rear_tire_stiffness_n_per_m: f64,
    /// Whether tire damping is in the model.
    pub tire_damping: bool,
    /// Modes sorted by undamped frequency.
    pub modes: Vec<ModeOut>,
    /// The vehicle analysed (for captions; not serialised).
    #[serde(skip)]
    pub vehicle: ridesim_model::VehicleParams,
}

/// One mode in the JSON contract.
#[derive(Serialize, Debug, Clone)]
pub struct ModeOut {
    /// Label (`bounce`, `pitch`, `roll`, `front_hop_in_phase`, ...).
    pub label: ModeLabel,
    /// Undamped natural frequency, Hz.
    pub undamped_hz: f64,
    /// Damped natural frequency, Hz (null when over-damped).
    pub damped_hz: Option<f64>,
    /// Damping ratio.
    pub damping_ratio: f64,
    /// Mass-normalised shape keyed by DOF.
    pub shape: ridesim_model::DofValues,
}

impl From<&Mode> for ModeOut {
    fn from(m: &Mode) -> Self {
        ModeOut {
            label: m.label,
            undamped_hz: m.undamped_hz,
            damped_hz: m.damped_hz,
            damping_ratio: m.damping_ratio,
            shape: m.shape,
        }
    }
}

/// Modal analysis of every case.
pub fn analyse(cases: &[Case], options: ModelOptions) -> Result<Vec<CaseModes>> {
    cases
        .iter()
        .map(|c| {
            let model = Model::new(&c.vehicle, options)?;
            let modes = model.modes()?;
            Ok(CaseModes {
                scenario: c.scenario,
                name: c.name.clone(),
                front_tire: c.vehicle.tires.front.name.clone(),
                rear_tire: c.vehicle.tires.rear.name.clone(),
                front_tire_stiffness_n_per_m: c.vehicle.tires.front.vertical_stiffness_n_per_m,
                rear_tire_stiffness_n_per_m: c.vehicle.tires.rear.vertical_stiffness_n_per_m,
                tire_damping: options.tire_damping,
                modes: modes.iter().map(ModeOut::from).collect(),
                vehicle: c.vehicle.clone(),
            })
        })
        .collect()
}

fn scenario_key(c: &CaseModes) -> String {
    c.scenario
        .map_or_else(|| "custom".to_string(), |n| n.to_string())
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

/// The CSV (one row per scenario and mode).
pub fn csv(results: &[CaseModes]) -> String {
    let mut s = String::from(
        "scenario,name,front_tire,rear_tire,mode,label,undamped_hz,damped_hz,damping_ratio,\
         shape_heave,shape_roll,shape_pitch,shape_fl,shape_fr,shape_rl,shape_rr\n",
    );
    for c in results {
        for (i, m) in c.modes.iter().enumerate() {
            let sh = &m.shape;
            let _ = writeln!(
                s,
                "{},\"{}\",{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                c.scenario.map_or(String::new(), |n| n.to_string()),
                c.name.replace('"', "'"),
                c.front_tire,
                c.rear_tire,
                i + 1,
                m.label.key(),
                m.undamped_hz,
                m.damped_hz.map_or(String::new(), |f| f.to_string()),
                m.damping_ratio,
                sh.heave,
                sh.roll,
                sh.pitch,
                sh.fl,
                sh.fr,
                sh.rl,
                sh.rr
            );
        }
    }
    s
}

fn caption(results: &[CaseModes], tire_damping: bool) -> Vec<String> {
    let v = &results[0].vehicle;
    vec![
        format!(
            "7-DOF full car (heave, roll, pitch, 4 wheel hops): {}: sprung mass {} kg, unsprung {}/{} kg per wheel, tracks {}/{} m,",
            v.name,
            v.sprung_mass_kg,
            v.front_unsprung_mass_kg,
            v.rear_unsprung_mass_kg,
            v.front_track_m,
            v.rear_track_m
        ),
        format!(
            "springs {}/{} N/m per wheel, anti-roll bars {}/{} N·m/rad; undamped eig(K, M), modes matched across columns by label.",
            v.front_spring_n_per_m,
            v.rear_spring_n_per_m,
            v.front_anti_roll_bar_n_m_per_rad,
            v.rear_anti_roll_bar_n_m_per_rad
        ),
        format!(
            "Tire damping {} (it does not change undamped frequencies). Colour normalised per row. Made by ridesim modes --heatmap.",
            if tire_damping {
                "included"
            } else {
                "left out (as in the paper)"
            }
        ),
    ]
}

/// The heatmap of undamped frequencies: rows keyed by mode label when every case has each label
/// exactly once, otherwise by sorted mode index.
pub fn heatmap(results: &[CaseModes], tire_damping: bool) -> Heatmap {
    let first = &results[0];
    let labels_unique = results.iter().all(|c| {
        let mut l: Vec<_> = c.modes.iter().map(|m| m.label.key()).collect();
        l.sort_unstable();
        l.dedup();
        l.len() == c.modes.len()
            && first
                .modes
                .iter()
                .all(|m| c.modes.iter().any(|n| n.label == m.label))
    });
    let (rows, values): (Vec<String>, Vec<Vec<f64>>) = (0..first.modes.len())
        .map(|i| {
            if labels_unique {
                let label = first.modes[i].label;
                let vals = results
                    .iter()
                    .map(|c| {
                        c.modes
                            .iter()
                            .find(|m| m.label == label)
                            .map_or(f64::NAN, |m| m.undamped_hz)
                    })
                    .collect();
                (label.describe().to_string(), vals)
            } else {
                (
                    format!("mode {}", i + 1),
                    results.iter().map(|c| c.modes[i].undamped_hz).collect(),
                )
            }
        })
        .unzip();
    Heatmap {
        title: "Undamped natural frequencies [Hz] per mode and tire scenario".into(),
        caption: caption(results, tire_damping),
        rows,
        cols: results
            .iter()
            .map(|c| format!("S{}", scenario_key(c)))
            .collect(),
        values,
        decimals: 2,
    }
}

/// Runs the command.
pub fn run(args: ModesArgs) -> Result<()> {
    let cases = select_cases(
        &args.scenario,
        args.vehicle.as_deref(),
        args.tires.as_deref(),
        true,
    )?;
    let options = ModelOptions {
        tire_damping: !args.no_tire_damping,
    };
    let results = analyse(&cases, options)?;
    if let Some(path) = &args.heatmap {
        crate::plot::save(path, &heatmap(&results, options.tire_damping))?;
        eprintln!("ridesim: wrote heatmap {}", path.display());
    }
    match args.format {
        OutputFormat::Table => print!("{}", table(&results)),
        OutputFormat::Json => println!("{}", serde_json::to_string_pretty(&results)?),
        OutputFormat::Csv => print!("{}", csv(&results)),
    }
    Ok(())
}
