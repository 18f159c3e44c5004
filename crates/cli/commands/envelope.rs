//! `ridesim envelope`: the safe-speed envelope. For each tire set and ISO 8608 road class the
//! highest speed at which every wheel's spectral lift-off probability Φ(−1/DLC) stays below a
//! threshold, confirmed by drives at that speed. Parsing and rendering only: the search is
//! `ridesim_sim::envelope`.

use super::common::{
    ImageFormat, SimOptions, check_plot_output, parse_seed, refuse_duplicates, save_plot,
};
use crate::Interrupted;
use anyhow::Result;
use clap::{Args, ValueEnum};
use indicatif::ProgressStyle;
use ridesim_model::Axle;
use ridesim_road::Iso8608Class;
use ridesim_sim::envelope::{
    Envelope, EnvelopeCell, EnvelopeOptions, envelope_plot, envelope_with_progress,
};
use ridesim_sim::{
    CancelToken, Case, SimError, StudyCase, load_vehicle, parse_tire_set, select_cases,
};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Output format.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum EnvelopeFormat {
    /// Two readable tables: the safe speeds and their time-domain confirmation.
    Table,
    /// The whole envelope as JSON (every cell's scan, bisection and confirmation).
    Json,
}

/// Arguments of `ridesim envelope`.
#[derive(Args, Debug)]
pub struct EnvelopeArgs {
    /// Paper scenarios (default all 12, unless only --tires sets are given).
    #[arg(
        long,
        value_delimiter = ',',
        allow_negative_numbers = true,
        allow_hyphen_values = true
    )]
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
    /// Largest accepted lift-off probability of any wheel, in (0, 0.5).
    #[arg(long, default_value_t = 1e-3, allow_negative_numbers = true)]
    pub threshold: f64,
    /// Lowest speed considered, km/h.
    #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
    pub min_speed_kmh: f64,
    /// Highest speed considered, km/h.
    #[arg(long, default_value_t = 250.0, allow_negative_numbers = true)]
    pub max_speed_kmh: f64,
    /// Spacing of the coarse speed scan, km/h.
    #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
    pub grid_step_kmh: f64,
    /// Bisection tolerance, km/h.
    #[arg(long, default_value_t = 0.5, allow_negative_numbers = true)]
    pub tolerance_kmh: f64,
    /// Length of each confirmation drive, m.
    #[arg(long, default_value_t = 2000.0, allow_negative_numbers = true)]
    pub confirm_length_m: f64,
    /// Road seeds of the confirmation drives (default 1,2,3).
    #[arg(
        long,
        value_delimiter = ',',
        allow_negative_numbers = true,
        allow_hyphen_values = true
    )]
    pub seeds: Vec<String>,
    /// Model form: a built-in ladder rung (see `ridesim preset models`) or a rung JSON file.
    /// Default the headline rung, realistic.
    #[arg(long, default_value = ridesim_sim::ladder::HEADLINE_MODEL)]
    pub model: String,
    /// Solver options.
    #[command(flatten)]
    pub sim: SimOptions,
    /// Output format.
    #[arg(long, value_enum, default_value_t = EnvelopeFormat::Table)]
    pub format: EnvelopeFormat,
    /// Also draw the envelope (safe speed per class, one line per tire set) to this .svg or
    /// .png file; `-`: to standard output instead of the table (see --image-format).
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
    /// Image format of `--plot -` (a file's comes from its extension).
    #[arg(long, value_enum, default_value_t = ImageFormat::Svg)]
    pub image_format: ImageFormat,
}

/// The tire sets of `--scenarios`, `--tires` and `--vehicle`, labelled as `ridesim compare`
/// labels them: `S<n>` for paper scenarios (on the vehicle file if given), `C<i>` for custom
/// sets; the paper scenarios (all 12 without `--scenarios`) unless only custom sets are asked
/// for.
///
/// # Errors
/// An unknown scenario, an unloadable vehicle or tire.
pub fn cases_from_flags(
    scenarios: &[i64],
    tires: &[String],
    vehicle: Option<&Path>,
) -> Result<Vec<StudyCase>> {
    refuse_duplicates(
        "--scenarios",
        scenarios,
        |n| *n,
        |n| format!("scenario {n}"),
    )?;
    let base = load_vehicle(vehicle)?;
    let mut cases = Vec::new();
    if !scenarios.is_empty() || tires.is_empty() {
        for c in select_cases(scenarios, None, None, scenarios.is_empty())? {
            cases.push(StudyCase {
                label: format!("S{}", c.scenario.unwrap_or(0)),
                case: Case {
                    vehicle: base.with_tires(c.vehicle.tires.clone()),
                    ..c
                },
            });
        }
    }
    for (i, t) in tires.iter().enumerate() {
        cases.push(StudyCase {
            label: format!("C{}", i + 1),
            case: Case::custom(&base, parse_tire_set(t)?),
        });
    }
    Ok(cases)
}

/// The classes of `--classes` (default A..E).
///
/// # Errors
/// An unknown class.
pub fn classes_from_flags(classes: &[String]) -> Result<Vec<Iso8608Class>> {
    if classes.is_empty() {
        return Ok(Iso8608Class::ALL[..5].to_vec());
    }
    let parsed: Vec<Iso8608Class> = classes
        .iter()
        .map(|c| {
            c.trim()
                .parse::<Iso8608Class>()
                .map_err(|e| anyhow::anyhow!("--classes: {e}"))
        })
        .collect::<Result<_>>()?;
    refuse_duplicates(
        "--classes",
        &parsed,
        |c| *c,
        |c| format!("class {}", c.letter()),
    )?;
    Ok(parsed)
}

impl EnvelopeArgs {
    /// The library's options.
    ///
    /// # Errors
    /// A seed that is not an integer 0..=2^64-1.
    pub fn options(&self) -> Result<EnvelopeOptions> {
        let confirm_seeds = if self.seeds.is_empty() {
            EnvelopeOptions::default().confirm_seeds
        } else {
            let parse = |s: &String| parse_seed("--seeds: seed", s);
            let seeds: Vec<u64> = self.seeds.iter().map(parse).collect::<Result<_>>()?;
            refuse_duplicates("--seeds", &seeds, |s| *s, |s| format!("seed {s}"))?;
            seeds
        };
        Ok(EnvelopeOptions {
            threshold: self.threshold,
            min_speed_kmh: self.min_speed_kmh,
            max_speed_kmh: self.max_speed_kmh,
            grid_step_kmh: self.grid_step_kmh,
            tolerance_kmh: self.tolerance_kmh,
            confirm_length_m: self.confirm_length_m,
            confirm_seeds,
            model: Some({
                let mut rung =
                    ridesim_sim::select_models(std::slice::from_ref(&self.model))?.remove(0);
                if self.sim.no_tire_damping {
                    rung.tire_damping = false;
                    rung.name = format!("{}+no-tire-damping", rung.name);
                }
                rung
            }),
            stop_at_first: false,
        })
    }
}

/// A safe speed as the table shows it: `>max` if capped, `<min` if none.
fn speed_text(cell: &EnvelopeCell, options: &EnvelopeOptions) -> String {
    match cell.speed_kmh {
        None => format!("<{}", options.min_speed_kmh),
        Some(_) if cell.capped => format!(">{}", options.max_speed_kmh),
        Some(v) => format!("{v:.1}"),
    }
}

/// Rows of cells padded to their column widths, Markdown-style.
fn grid(header: &[String], rows: &[Vec<String>]) -> String {
    let mut width: Vec<usize> = header.iter().map(|h| h.chars().count()).collect();
    for r in rows {
        for (w, c) in width.iter_mut().zip(r) {
            *w = (*w).max(c.chars().count());
        }
    }
    let line = |cells: &[String]| {
        let mut s = String::from("|");
        for (i, (c, w)) in cells.iter().zip(&width).enumerate() {
            let pad = w - c.chars().count();
            if i == 0 {
                let _ = write!(s, " {c}{} |", " ".repeat(pad));
            } else {
                let _ = write!(s, " {}{c} |", " ".repeat(pad));
            }
        }
        s.push('\n');
        s
    };
    let mut s = line(header);
    let rule: Vec<String> = width
        .iter()
        .enumerate()
        .map(|(i, w)| {
            if i == 0 {
                "-".repeat(*w)
            } else {
                format!("{}:", "-".repeat(w.saturating_sub(1)))
            }
        })
        .collect();
    s.push_str(&line(&rule));
    for r in rows {
        s.push_str(&line(r));
    }
    s
}

/// The two readable tables: safe speeds, and the time-domain confirmation.
pub fn table(e: &Envelope) -> String {
    let o = &e.options;
    let mut header = vec!["set".to_string()];
    header.extend(e.classes.iter().map(|c| c.letter().to_string()));
    let cells = |f: &dyn Fn(&EnvelopeCell) -> String| -> Vec<Vec<String>> {
        e.tire_sets
            .iter()
            .map(|t| {
                let mut row = vec![t.label.clone()];
                row.extend(
                    e.classes
                        .iter()
                        .map(|&c| e.cell(&t.label, c).map_or(String::new(), f)),
                );
                row
            })
            .collect()
    };
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Safe speed, km/h: highest speed at which every wheel's lift-off probability Φ(−1/DLC) (spectral, linear model) stays below {:e}",
        o.threshold
    );
    let _ = writeln!(
        s,
        "(scan {}–{} km/h every {} km/h, bisected to {} km/h; `>{}` never exceeded, `<{}` exceeded even at the lowest speed; * limited by a rear wheel, † a safe speed above the first unsafe one exists)",
        o.min_speed_kmh,
        o.max_speed_kmh,
        o.grid_step_kmh,
        o.tolerance_kmh,
        o.max_speed_kmh,
        o.min_speed_kmh
    );
    let speed = |c: &EnvelopeCell| {
        let mut t = speed_text(c, o);
        if !c.capped && c.speed_kmh.is_some() && c.limiting_wheel.axle() == Axle::Rear {
            t.push('*');
        }
        if c.non_monotonic {
            t.push('†');
        }
        t
    };
    s.push_str(&grid(&header, &cells(&speed)));
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "Confirmation: simulated lift-off fraction at that speed vs the threshold {:e} (the wheel with the largest, mean over seeds {:?} of {} m each, {} contact; ± 95 % CI over the seeds; (n) lift-off events over all seeds)",
        o.threshold,
        o.confirm_seeds,
        o.confirm_length_m,
        e.settings.solver_options().contact.name(),
    );
    let confirm = |c: &EnvelopeCell| {
        let k = &c.confirmation;
        let Some((&w, &f)) = k.lift_off_fraction.iter().max_by(|a, b| a.1.total_cmp(b.1)) else {
            return String::new();
        };
        let ci = match k.lift_off_fraction_ci95[&w] {
            Some(ci) => format!(" ± {ci:.0e}"),
            None => String::new(),
        };
        format!("{f:.1e}{ci} ({})", k.lift_off_events[&w])
    };
    s.push_str(&grid(&header, &cells(&confirm)));
    let samples = e.cells.iter().map(|c| c.confirmation.evaluated_samples);
    let (lo, hi) = (
        samples.clone().min().unwrap_or(0),
        samples.max().unwrap_or(0),
    );
    let _ = writeln!(
        s,
        "Each fraction rests on {lo}–{hi} evaluated samples (all seeds), {:.0}–{:.0} of them with zero load at the threshold: a rare-event estimate, see docs/envelope.md.",
        o.threshold * lo as f64,
        o.threshold * hi as f64,
    );
    s
}

/// Runs the command.
pub fn run(args: EnvelopeArgs, cancel: &CancelToken) -> Result<()> {
    let cases = cases_from_flags(&args.scenarios, &args.tires, args.vehicle.as_deref())?;
    let classes = classes_from_flags(&args.classes)?;
    let options = args.options()?;
    options.check()?;
    if let Some(p) = &args.plot {
        let models = [args.model.clone()];
        let inputs = super::common::input_files(args.vehicle.as_deref(), &args.tires, &[], &models);
        check_plot_output("--plot", p, args.image_format, &inputs)?;
        if crate::out::is_stdout(p) && args.format == EnvelopeFormat::Json {
            anyhow::bail!(
                "--plot - and --format json both write to standard output: give --plot a file"
            );
        }
    }
    let settings = args.sim.settings();
    let total = (cases.len() * classes.len() * (1 + options.confirm_seeds.len())) as u64;
    let bar = crate::progress::bar(total);
    bar.set_style(
        ProgressStyle::with_template(
            "envelope [{bar:40}] {pos}/{len} searches and drives, eta {eta}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    let on_progress = |_: usize, _: usize| bar.inc(1);
    let result = envelope_with_progress(
        &cases,
        &classes,
        &settings,
        &options,
        Some(cancel),
        Some(&on_progress),
    );
    bar.finish_and_clear();
    let env = match result {
        Err(SimError::Cancelled) => {
            crate::out::eprint("ridesim: envelope interrupted; nothing written");
            return Err(Interrupted.into());
        }
        r => r?,
    };
    let mut plot_on_stdout = false;
    if let Some(p) = &args.plot {
        plot_on_stdout = save_plot(p, &envelope_plot(&env), args.image_format)?;
        if !plot_on_stdout {
            crate::out::status(format!("ridesim: wrote plot {}", p.display()));
        }
    }
    match args.format {
        // The plot is the data on stdout: no table.
        EnvelopeFormat::Table if plot_on_stdout => {}
        EnvelopeFormat::Table => crate::out::print(table(&env))?,
        EnvelopeFormat::Json => {
            crate::out::print_data(format!("{}\n", serde_json::to_string_pretty(&env)?).as_bytes())?
        }
    }
    crate::out::status(format!(
        "ridesim: {} cells ({} spectral solutions, {:.1} M time steps) in {:.1} s on {} thread(s)",
        env.cells.len(),
        env.spectral_evaluations,
        env.confirm_steps as f64 / 1e6,
        env.elapsed_s,
        env.threads
    ));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: EnvelopeArgs,
    }

    #[test]
    fn flag_defaults_are_the_library_defaults() {
        let cli = Cli::parse_from(["x"]);
        // The library's defaults, with the headline model form the command defaults to.
        let want = EnvelopeOptions {
            model: Some(ridesim_sim::find_model(ridesim_sim::ladder::HEADLINE_MODEL).unwrap()),
            ..EnvelopeOptions::default()
        };
        assert_eq!(cli.args.options().unwrap(), want);
        assert_eq!(cases_from_flags(&[], &[], None).unwrap().len(), 12);
        assert_eq!(classes_from_flags(&[]).unwrap().len(), 5);
        let e = classes_from_flags(&["Q".into()]).unwrap_err();
        assert!(e.to_string().starts_with("--classes: "), "{e}");
    }
}
