//! `ridesim drive`: one car, one road, one speed. Builds the model and the road, streams the
//! four wheel inputs through the integrator into the statistics (and the MCAP recorder with
//! `--mcap`), prints the summary table, and optionally the frequency-domain expectation.

use super::mcap_glue::{self, DriveContext, RecordArgs};
use super::road::{RoadOptions, spec_from_options};
use crate::inputs::{Case, select_cases};
use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use ridesim_model::{Axle, Model, ModelOptions, Wheel};
use ridesim_road::{RoadSpec, TwoTrackProfile, WheelInputs, enveloping_transfer, generate};
use ridesim_solver::{
    Contact, DriveStatistics, DriveSummary, Flow, InitialState, Integrator, Observer,
    ObserverError, Scheme, SolverOptions, StepSample, Tee,
    spectral::{RoadSpectrum, expected_summary},
};
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::PathBuf;

/// Integrator choice on the command line.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum IntegratorArg {
    /// Newmark-β (average acceleration by default).
    Newmark,
    /// Classical 4th-order Runge–Kutta.
    Rk4,
}

/// Contact law on the command line.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum ContactArg {
    /// Tire force may go negative (textbook linear model).
    Linear,
    /// The tire cannot pull; wheels may lift off.
    Unilateral,
}

/// Options shared by `drive` and `compare`: the solver and the drive.
#[derive(Args, Debug, Clone)]
pub struct SimOptions {
    /// Time integrator.
    #[arg(long, value_enum, default_value_t = IntegratorArg::Newmark)]
    pub integrator: IntegratorArg,
    /// Newmark γ (0.5 = no numerical damping).
    #[arg(long, default_value_t = 0.5)]
    pub newmark_gamma: f64,
    /// Newmark β (0.25 = average acceleration, unconditionally stable).
    #[arg(long, default_value_t = 0.25)]
    pub newmark_beta: f64,
    /// Time step, s.
    #[arg(long, default_value_t = 0.001)]
    pub dt_s: f64,
    /// Tire contact law.
    #[arg(long, value_enum, default_value_t = ContactArg::Unilateral)]
    pub contact: ContactArg,
    /// Settling time skipped by the statistics at the start, s.
    #[arg(long, default_value_t = ridesim_solver::DEFAULT_SETTLING_S)]
    pub settle_s: f64,
    /// Leave the tire damping out of the model.
    #[arg(long)]
    pub no_tire_damping: bool,
}

impl SimOptions {
    /// The solver options.
    pub fn solver_options(&self) -> SolverOptions {
        SolverOptions {
            scheme: match self.integrator {
                IntegratorArg::Newmark => Scheme::Newmark {
                    gamma: self.newmark_gamma,
                    beta: self.newmark_beta,
                },
                IntegratorArg::Rk4 => Scheme::Rk4,
            },
            dt_s: self.dt_s,
            contact: match self.contact {
                ContactArg::Linear => Contact::Linear,
                ContactArg::Unilateral => Contact::Unilateral,
            },
        }
    }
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
    /// Solver options.
    #[command(flatten)]
    pub sim: SimOptions,
    /// Write the summary as JSON to this file.
    #[arg(long)]
    pub summary_json: Option<PathBuf>,
    /// Also compute the frequency-domain expectation (linear model) and print it beside the simulation.
    #[arg(long)]
    pub spectral: bool,
    /// Recording options.
    #[command(flatten)]
    pub record: RecordArgs,
}

/// Default drive length when neither --length-m, --duration-s nor a road file says otherwise, m.
pub const DEFAULT_DRIVE_LENGTH_M: f64 = 2000.0;

/// Largest accepted speed, km/h.
pub const MAX_SPEED_KMH: f64 = 1000.0;
/// Smallest accepted time step, s.
pub const MIN_DT_S: f64 = 1e-6;
/// Largest accepted number of steps of one drive.
pub const MAX_STEPS: u64 = 2_000_000_000;
/// A drive must evaluate at least this long after the settling time, s.
pub const MIN_EVALUATED_S: f64 = 1.0;

/// Everything needed to run one drive, resolved and validated.
pub struct DrivePlan {
    /// The case (vehicle with tires).
    pub case: Case,
    /// The model.
    pub model: Model,
    /// Road spec (length set to cover the drive).
    pub road: RoadSpec,
    /// Drive speed, m/s.
    pub speed_m_per_s: f64,
    /// Number of steps after step 0.
    pub steps: u64,
    /// Solver options.
    pub solver: SolverOptions,
    /// Settling time, s.
    pub settle_s: f64,
    /// Track width used for the left/right coherence, m (mean of front and rear).
    pub coherence_track_m: f64,
}

fn positive(name: &str, value: f64, unit: &str) -> Result<f64> {
    if !(value.is_finite() && value > 0.0) {
        bail!("{name} must be > 0 {unit}, got {value} {unit}");
    }
    Ok(value)
}

impl DrivePlan {
    /// Resolves a drive: length from `drive_length_m` / `duration_s` / the road file.
    pub fn new(
        case: Case,
        mut road: RoadSpec,
        road_from_file: bool,
        speed_kmh: f64,
        drive_length_m: Option<f64>,
        duration_s: Option<f64>,
        sim: &SimOptions,
    ) -> Result<Self> {
        let speed_m_per_s = positive("--speed-kmh", speed_kmh, "km/h")? / 3.6;
        if speed_kmh > MAX_SPEED_KMH {
            bail!("--speed-kmh must be <= {MAX_SPEED_KMH} km/h, got {speed_kmh} km/h");
        }
        let dt = positive("--dt-s", sim.dt_s, "s")?;
        if !(sim.settle_s.is_finite() && sim.settle_s >= 0.0) {
            bail!("--settle-s must be >= 0 s, got {} s", sim.settle_s);
        }
        let model = Model::new(
            &case.vehicle,
            ModelOptions {
                tire_damping: !sim.no_tire_damping,
            },
        )?;
        let wheelbase = model.wheelbase_m();
        let length_m = match (drive_length_m, duration_s) {
            (Some(_), Some(_)) => bail!("--length-m and --duration-s are mutually exclusive"),
            (Some(l), None) => positive("--length-m", l, "m")?,
            (None, Some(t)) => positive("--duration-s", t, "s")? * speed_m_per_s,
            (None, None) if road_from_file => road.length_m - wheelbase - 2.0 * road.dx_m,
            (None, None) => DEFAULT_DRIVE_LENGTH_M,
        };
        if length_m <= 0.0 {
            bail!(
                "road length_m = {} m is shorter than the wheelbase {wheelbase:.3} m plus two samples: nothing to drive",
                road.length_m
            );
        }
        if dt < MIN_DT_S {
            bail!("--dt-s must be >= {MIN_DT_S} s, got {dt} s");
        }
        // The wheel must not skip road samples: one step may advance at most one sample spacing
        // (beyond that the road is under-sampled in time and the results are meaningless).
        if speed_m_per_s * dt > road.dx_m {
            bail!(
                "--dt-s = {dt} s at {speed_kmh} km/h advances {:.4} m per step, more than the road sample spacing dx_m = {} m: use --dt-s <= {:.6} s",
                speed_m_per_s * dt,
                road.dx_m,
                road.dx_m / speed_m_per_s
            );
        }
        let steps_f = (length_m / speed_m_per_s / dt).round();
        if steps_f > MAX_STEPS as f64 {
            bail!(
                "the drive needs {steps_f:.3e} steps (more than {MAX_STEPS:.1e}): shorten it or use a larger --dt-s"
            );
        }
        let steps = steps_f as u64;
        let duration_s = steps as f64 * dt;
        if duration_s <= sim.settle_s + MIN_EVALUATED_S {
            bail!(
                "the drive lasts {duration_s:.3} s ({length_m} m at {speed_kmh} km/h), not more than the settling time {} s + {MIN_EVALUATED_S} s: nothing to evaluate (lengthen the drive or lower --settle-s)",
                sim.settle_s
            );
        }
        // The road length depends on the drive length only (not on speed or dt), so every run of
        // a sweep over speeds and tire sets reads the very same realisation (common random
        // numbers) and `ridesim drive` reproduces any run of `ridesim compare`.
        let needed = wheelbase + speed_m_per_s * dt * steps as f64 + 2.0 * road.dx_m;
        if road_from_file {
            if road.length_m < needed {
                bail!(
                    "road length_m = {} m is shorter than the drive plus the wheelbase ({needed:.3} m needed for {length_m} m at {speed_kmh} km/h)",
                    road.length_m
                );
            }
        } else {
            road.length_m = length_m + wheelbase + (4.0 * road.dx_m).max(1.0);
            if road.length_m < needed {
                bail!(
                    "time step dt_s = {dt} s is too coarse for a {length_m} m drive at {speed_kmh} km/h"
                );
            }
        }
        road.validate()?;
        let solver = sim.solver_options();
        let coherence_track_m = 0.5 * (model.track_m(Axle::Front) + model.track_m(Axle::Rear));
        Ok(DrivePlan {
            case,
            model,
            road,
            speed_m_per_s,
            steps,
            solver,
            settle_s: sim.settle_s,
            coherence_track_m,
        })
    }

    /// Duration of the drive, s.
    pub fn duration_s(&self) -> f64 {
        self.steps as f64 * self.solver.dt_s
    }

    /// Generates the road profile.
    pub fn profile(&self) -> Result<TwoTrackProfile> {
        Ok(generate(&self.road, self.coherence_track_m)?)
    }

    /// Runs the drive on `profile`, feeding `extra` too (recorder, progress); returns the summary
    /// and the number of steps done.
    pub fn run(
        &self,
        profile: &TwoTrackProfile,
        extra: &mut dyn Observer,
    ) -> Result<(DriveSummary, u64)> {
        let mut integ = Integrator::new(&self.model, self.solver)?;
        let mut inputs = WheelInputs::new(
            profile,
            self.model.wheelbase_m(),
            self.speed_m_per_s,
            self.solver.dt_s,
            self.steps,
            0.0,
        )?;
        let mut stats = DriveStatistics::new(
            self.solver.dt_s,
            self.settle_s,
            self.model.static_tire_load_n,
        );
        let done = {
            let mut tee = Tee(&mut stats, extra);
            integ.run(
                &mut inputs,
                self.steps,
                InitialState::StaticOnRoad,
                self.speed_m_per_s,
                &mut tee,
            )?
        };
        Ok((stats.summary(), done))
    }

    /// The frequency-domain expectation for this drive (linear contact, stationary road).
    pub fn spectral(&self) -> DriveSummary {
        let road = &self.road;
        let dx = road.dx_m;
        let env = road.enveloping_length_m;
        let track = self.coherence_track_m;
        let sinc = |x: f64| {
            if x.abs() < 1e-12 {
                1.0
            } else {
                (std::f64::consts::PI * x).sin() / (std::f64::consts::PI * x)
            }
        };
        // The solver sees the linear interpolant of the dx grid (and, optionally, the grid after
        // the enveloping moving average). The interpolant of a sampled band-limited process has
        // the spectrum Σ_k G(|n − k/Δx|)·sinc⁴(nΔx): the road band times the triangle kernel, plus
        // its images around k/Δx. The images are weak in height but not in slope (their slope
        // PSD is ≈ (nΔx)² of the band's), and the tire damper passes road velocity straight
        // into the tire load, so the first IMAGES images are integrated too.
        const IMAGES: i32 = 2;
        let base = |n: f64| -> (f64, f64) {
            let mut g = road.displacement_psd_m3(n);
            if g == 0.0 {
                return (0.0, 0.0);
            }
            if let Some(l) = env {
                g *= enveloping_transfer(n, l).powi(2);
            }
            (g, g * road.coherency(n, track))
        };
        let sum = |n: f64, which: usize| -> f64 {
            let kernel = sinc(n * dx).powi(4);
            (-IMAGES..=IMAGES)
                .map(|k| {
                    let b = base((n - k as f64 / dx).abs());
                    if which == 0 { b.0 } else { b.1 }
                })
                .sum::<f64>()
                * kernel
        };
        let psd = |n: f64| sum(n, 0);
        let cross = |n: f64| sum(n, 1);
        let (lo, hi) = (road.n_min_cycles_per_m, road.n_max_cycles_per_m);
        let mut bands = vec![(lo, hi)];
        for k in 1..=IMAGES {
            let c = k as f64 / dx;
            bands.push((c - hi, c - lo));
            bands.push((c + lo, c + hi));
        }
        let spectrum = RoadSpectrum {
            track_psd_m3: &psd,
            cross_psd_m3: &cross,
            bands_cycles_per_m: bands,
        };
        let evaluated = (self.duration_s() - self.settle_s).max(0.0);
        expected_summary(&self.model, &spectrum, self.speed_m_per_s, evaluated)
    }

    /// The run's settings as JSON fields (flat, merged into the summary JSON).
    pub fn settings_json(&self) -> Value {
        let v = &self.case.vehicle;
        json!({
            "scenario": self.case.scenario,
            "case": self.case.name,
            "vehicle": v.name,
            "front_tire": v.tires.front.name,
            "rear_tire": v.tires.rear.name,
            "road": serde_json::to_value(&self.road).unwrap_or(Value::Null),
            "speed_kmh": self.speed_m_per_s * 3.6,
            "speed_m_per_s": self.speed_m_per_s,
            "length_m": self.speed_m_per_s * self.duration_s(),
            "duration_s": self.duration_s(),
            "integrator": self.solver.scheme.name(),
            "scheme": serde_json::to_value(self.solver.scheme).unwrap_or(Value::Null),
            "dt_s": self.solver.dt_s,
            "contact": self.solver.contact.name(),
            "seed": self.road.seed,
            "settling_s": self.settle_s,
            "tire_damping": self.model.road_damping.norm() > 0.0,
            "coherence_track_m": self.coherence_track_m,
        })
    }
}

/// Merges settings, the summary and (optionally) the spectral expectation into the JSON contract.
pub fn summary_json(
    plan: &DrivePlan,
    summary: &DriveSummary,
    spectral: Option<&DriveSummary>,
    steps_done: u64,
) -> Value {
    let mut v = plan.settings_json();
    let obj = v.as_object_mut().expect("settings are an object");
    let s = serde_json::to_value(summary).expect("summary serialises");
    for (k, val) in s.as_object().expect("summary is an object") {
        obj.insert(k.clone(), val.clone());
    }
    obj.insert("steps_done".into(), json!(steps_done));
    obj.insert("completed".into(), json!(steps_done == plan.steps));
    if let Some(sp) = spectral {
        obj.insert(
            "spectral".into(),
            serde_json::to_value(sp).expect("serialises"),
        );
    }
    v
}

/// A progress bar on stderr (hidden when stderr is not a terminal).
pub struct Progress {
    bar: ProgressBar,
    every: u64,
}

impl Progress {
    /// A bar over `steps` steps.
    pub fn new(steps: u64, what: &str) -> Self {
        let bar = ProgressBar::new(steps);
        bar.set_style(
            ProgressStyle::with_template("{msg} [{bar:40}] {percent}% {per_sec} eta {eta}")
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        bar.set_message(what.to_string());
        Progress {
            bar,
            every: (steps / 200).max(1000),
        }
    }

    /// Ends the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

impl Observer for Progress {
    fn observe(&mut self, s: &StepSample) -> Result<Flow, ObserverError> {
        if s.step.is_multiple_of(self.every) {
            self.bar.set_position(s.step);
        }
        Ok(Flow::Continue)
    }
}

/// A short description of a road spec (class or explicit Gd(n0)).
pub fn road_label(spec: &RoadSpec) -> String {
    match spec.class {
        Some(c) => format!("ISO 8608 class {c:?}"),
        None => format!(
            "Gd(n0) = {:.3e} m³, w = {}",
            spec.effective_gd_n0_m3(),
            spec.waviness
        ),
    }
}

/// Fails early if `path`'s folder does not exist (before a long run).
pub fn check_output_folder(path: &std::path::Path) -> Result<()> {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() && !p.is_dir() => {
            bail!(
                "cannot write output file {}: folder {} does not exist",
                path.display(),
                p.display()
            )
        }
        _ => Ok(()),
    }
}

fn fmt_opt(v: Option<f64>, scale: f64, prec: usize) -> String {
    v.map_or("-".into(), |x| format!("{:.*}", prec, x * scale))
}

/// The readable summary table.
pub fn table(plan: &DrivePlan, sim: &DriveSummary, spectral: Option<&DriveSummary>) -> String {
    let mut s = String::new();
    let c = &plan.case;
    let _ = writeln!(
        s,
        "Drive: {} | road {} | {:.1} km/h | {:.0} m, {:.1} s | {} dt {} s | {} contact | seed {}",
        c.scenario
            .map_or_else(|| c.name.clone(), |n| format!("scenario {n} ({})", c.name)),
        road_label(&plan.road),
        plan.speed_m_per_s * 3.6,
        plan.speed_m_per_s * plan.duration_s(),
        plan.duration_s(),
        plan.solver.scheme.name(),
        plan.solver.dt_s,
        plan.solver.contact.name(),
        plan.road.seed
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
    let body = |name: &str, a: f64, b: Option<f64>, unit: &str| {
        format!(
            "  {name:<34} {a:>10.4}{} {unit}\n",
            b.map_or(String::new(), |b| format!("   (spectral {b:.4})"))
        )
    };
    s.push_str("body\n");
    let sb = spectral.map(|x| &x.body);
    type Get = fn(&ridesim_solver::BodySummary) -> f64;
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
        s += &body(name, get(&sim.body), sb.map(get), unit);
    }
    if sp {
        s.push_str("(spectral: frequency-domain expectation of the linear model; lift-off = Gaussian Φ(−1/DLC), VDV = 3^¼·a_w·T^¼)\n");
    }
    s
}

/// The recorder context of a plan and its profile.
pub fn drive_context<'a>(
    plan: &'a DrivePlan,
    profile: &'a TwoTrackProfile,
) -> Result<DriveContext<'a>> {
    let mut settings = BTreeMap::new();
    for (k, v) in plan.settings_json().as_object().expect("object") {
        settings.insert(
            k.clone(),
            if let Value::String(s) = v {
                s.clone()
            } else {
                v.to_string()
            },
        );
    }
    Ok(DriveContext {
        model: &plan.model,
        vehicle: &plan.case.vehicle,
        road_json: serde_json::to_string_pretty(&plan.road)?,
        road_dx_m: profile.dx_m,
        road_left_m: &profile.left_m,
        road_right_m: &profile.right_m,
        rear_axle_start_m: 0.0,
        speed_m_per_s: plan.speed_m_per_s,
        dt_s: plan.solver.dt_s,
        steps: plan.steps,
        settings,
    })
}

/// Runs a plan while recording it to the MCAP file `path` (used by `compare --mcap`).
pub fn run_recorded(
    plan: &DrivePlan,
    profile: &TwoTrackProfile,
    path: &std::path::Path,
) -> Result<DriveSummary> {
    let args = RecordArgs {
        mcap: Some(path.to_path_buf()),
        ..Default::default()
    };
    let ctx = drive_context(plan, profile)?;
    let mut rec = mcap_glue::start(&args, &ctx)?.context("recorder not started")?;
    let (summary, done) = plan.run(profile, &mut rec)?;
    let json = summary_json(plan, &summary, None, done);
    let meta = json
        .as_object()
        .expect("object")
        .iter()
        .map(|(k, v)| (k.clone(), v.to_string()))
        .collect();
    mcap_glue::finish(rec, &meta)?;
    Ok(summary)
}

/// Runs the command.
pub fn run(args: DriveArgs) -> Result<()> {
    let scenarios: Vec<i64> = args.scenario.into_iter().collect();
    let cases = select_cases(
        &scenarios,
        args.vehicle.as_deref(),
        args.tires.as_deref(),
        false,
    )?;
    let case = cases.into_iter().next().context("no case selected")?;
    let road_from_file = args.road.road.is_some();
    let spec = spec_from_options(&args.road)?;
    let plan = DrivePlan::new(
        case,
        spec,
        road_from_file,
        args.speed_kmh,
        args.road.length_m,
        args.duration_s,
        &args.sim,
    )?;
    if let Some(p) = &args.summary_json {
        check_output_folder(p)?;
    }
    let profile = plan.profile()?;
    let ctx = drive_context(&plan, &profile)?;
    let mut recorder = mcap_glue::start(&args.record, &ctx)?;
    let mut progress = Progress::new(plan.steps, "drive");
    let result = match recorder.as_mut() {
        Some(rec) => {
            let mut tee = Tee(&mut progress, rec);
            plan.run(&profile, &mut tee)
        }
        None => plan.run(&profile, &mut progress),
    };
    progress.finish();
    let (summary, done) = result?;
    let spectral = args.spectral.then(|| plan.spectral());
    let json = summary_json(&plan, &summary, spectral.as_ref(), done);
    if let Some(rec) = recorder {
        let mut meta = BTreeMap::new();
        for (k, v) in json.as_object().expect("object") {
            meta.insert(k.clone(), v.to_string());
        }
        mcap_glue::finish(rec, &meta)?;
    }
    if let Some(path) = &args.summary_json {
        crate::io::write_atomic(path, serde_json::to_string_pretty(&json)?.as_bytes())?;
    }
    if done < plan.steps {
        eprintln!(
            "ridesim: drive stopped early at step {done} of {} (t = {:.3} s)",
            plan.steps,
            done as f64 * plan.solver.dt_s
        );
    }
    print!("{}", table(&plan, &summary, spectral.as_ref()));
    Ok(())
}
