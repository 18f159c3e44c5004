//! Options shared by several subcommands (solver, road, recording) and their conversion into
//! the library's types. Parsing only: every check lives in the library.

use anyhow::{Result, bail};
use clap::{Args, ValueEnum};
use ridesim_road::{AmplitudeMode, CoherenceModel, Iso8608Class};
use ridesim_sim::output::fmt_value;
use ridesim_sim::{DriveSettings, RecordingOptions, RoadOverrides, RoadSource};
use ridesim_solver::{Contact, Scheme};
use std::path::{Path, PathBuf};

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

/// Options shared by `drive` and `compare`: the solver and the model.
#[derive(Args, Debug, Clone)]
pub struct SimOptions {
    /// Time integrator.
    #[arg(long, value_enum, default_value_t = IntegratorArg::Newmark)]
    pub integrator: IntegratorArg,
    /// Newmark γ (0.5 = no numerical damping).
    #[arg(long, default_value_t = 0.5, allow_negative_numbers = true)]
    pub newmark_gamma: f64,
    /// Newmark β (0.25 = average acceleration, unconditionally stable).
    #[arg(long, default_value_t = 0.25, allow_negative_numbers = true)]
    pub newmark_beta: f64,
    /// Time step, s.
    #[arg(long, default_value_t = 0.001, allow_negative_numbers = true)]
    pub dt_s: f64,
    /// Tire contact law.
    #[arg(long, value_enum, default_value_t = ContactArg::Unilateral)]
    pub contact: ContactArg,
    /// Settling time skipped by the statistics at the start, s.
    #[arg(long, default_value_t = ridesim_solver::DEFAULT_SETTLING_S, allow_negative_numbers = true)]
    pub settle_s: f64,
    /// Leave the tire damping out of the model.
    #[arg(long)]
    pub no_tire_damping: bool,
}

impl SimOptions {
    /// The library's drive settings.
    pub fn settings(&self) -> DriveSettings {
        DriveSettings {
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
            settle_s: self.settle_s,
            model: ridesim_model::ModelOptions::with_tire_damping(!self.no_tire_damping),
        }
    }
}

/// Road options shared by `road generate`, `drive` and `compare`. Flags override the road
/// file's fields (generator specs only: a CSV or OpenCRG profile takes none of them).
#[derive(Args, Debug, Clone, Default)]
pub struct RoadOptions {
    /// Road file: a generator spec (.json, see roads/README.md) or a profile (.csv with
    /// s_m,left_m,right_m, or OpenCRG .crg).
    #[arg(long, conflicts_with_all = ["class", "gd_n0_m3"])]
    pub road: Option<PathBuf>,
    /// ISO 8608 class A..H (class geometric mean Gd(n0), w = 2); default C when no road is given.
    #[arg(long, conflicts_with = "gd_n0_m3")]
    pub class: Option<String>,
    /// Degree of roughness Gd(n0) at n0 = 0.1 cycles/m, m³ (instead of --class).
    #[arg(long, allow_negative_numbers = true)]
    pub gd_n0_m3: Option<f64>,
    /// Waviness w, the PSD slope exponent (default 2).
    #[arg(long, allow_negative_numbers = true)]
    pub waviness: Option<f64>,
    /// `road generate`: the road length, m (default the road file's, else 2000); `drive`: the
    /// drive length (default 2000, or a road file's whole length).
    #[arg(long, allow_negative_numbers = true)]
    pub length_m: Option<f64>,
    /// Profile sample spacing, m (default 0.05).
    #[arg(long, allow_negative_numbers = true)]
    pub dx_m: Option<f64>,
    /// Seed of the road realisation, an integer 0..=2^64-1 (default 1).
    #[arg(long, allow_negative_numbers = true)]
    pub seed: Option<String>,
    /// Left/right coherence model: isotropic (default), ammon, full, independent.
    #[arg(long)]
    pub coherence: Option<String>,
    /// Fourier amplitudes: rayleigh (Gaussian, default) or deterministic (exact variance).
    #[arg(long)]
    pub amplitudes: Option<String>,
    /// Lower edge of the generated band, cycles/m (default 0.011, the ISO band).
    #[arg(long, allow_negative_numbers = true)]
    pub n_min_cycles_per_m: Option<f64>,
    /// Upper edge of the generated band, cycles/m (default 2.83, the ISO band).
    #[arg(long, allow_negative_numbers = true)]
    pub n_max_cycles_per_m: Option<f64>,
    /// Tire enveloping: moving average over this contact length, m (default off).
    #[arg(long, allow_negative_numbers = true)]
    pub enveloping_length_m: Option<f64>,
}

/// The input files among a command's arguments: the vehicle file, tire files (either side of
/// `FRONT,REAR`), road files and model files, for [`ridesim_sim::output::ensure_not_input`].
/// Built-in names are not files and are left out.
pub fn input_files(
    vehicle: Option<&Path>,
    tire_sets: &[String],
    roads: &[PathBuf],
    models: &[String],
) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = vehicle.into_iter().map(Path::to_path_buf).collect();
    v.extend(roads.iter().cloned());
    for name in tire_sets
        .iter()
        .flat_map(|t| t.split(','))
        .chain(models.iter().map(String::as_str))
    {
        let p = Path::new(name.trim());
        if p.is_file() {
            v.push(p.to_path_buf());
        }
    }
    v
}

/// Refuses an output that is one of `inputs` or the same file as another output.
///
/// # Errors
/// As [`ridesim_sim::output::ensure_not_input`] and
/// [`ridesim_sim::output::ensure_distinct_outputs`].
pub fn check_outputs(outputs: &[&Path], inputs: &[PathBuf]) -> Result<()> {
    for o in outputs {
        ridesim_sim::output::ensure_not_input(o, inputs)?;
    }
    ridesim_sim::output::ensure_distinct_outputs(outputs)?;
    Ok(())
}

/// Refuses a list flag that names an item twice (`--seeds 1,1`), naming the flag and the item.
/// `key` says when two items are the same (e.g. case-insensitive class letters).
///
/// # Errors
/// The first repeated item.
pub fn refuse_duplicates<T, K: PartialEq>(
    flag: &str,
    items: &[T],
    key: impl Fn(&T) -> K,
    show: impl Fn(&T) -> String,
) -> Result<()> {
    for (i, a) in items.iter().enumerate() {
        if items[..i].iter().any(|b| key(b) == key(a)) {
            bail!(
                "{flag}: {} is given twice (each item may appear once)",
                show(a)
            );
        }
    }
    Ok(())
}

/// Refuses repeated speeds (`--speeds-kmh 50,50`), printed readably.
///
/// # Errors
/// The first repeated speed.
pub fn refuse_duplicate_speeds(flag: &str, speeds_kmh: &[f64]) -> Result<()> {
    refuse_duplicates(
        flag,
        speeds_kmh,
        |v| *v,
        |v| format!("{} km/h", fmt_value(*v)),
    )
}

/// Parses `--seed` (an integer 0..=2^64-1), with a one-line error naming the flag.
///
/// # Errors
/// Anything but a non-negative integer that fits in 64 bits.
pub fn parse_seed(flag: &str, text: &str) -> Result<u64> {
    text.trim().parse::<u64>().map_err(|_| {
        anyhow::anyhow!("{flag} must be an integer 0..=18446744073709551615, got `{text}`")
    })
}

impl RoadOptions {
    /// Whether the options name a road at all (a file, a class or a Gd(n0)).
    pub fn names_a_road(&self) -> bool {
        self.road.is_some() || self.class.is_some() || self.gd_n0_m3.is_some()
    }

    /// The overrides; `--length-m` is the road's length only when `length_is_road`.
    pub fn overrides(&self, length_is_road: bool) -> Result<RoadOverrides> {
        Ok(RoadOverrides {
            gd_n0_m3: self.gd_n0_m3,
            waviness: self.waviness,
            length_m: if length_is_road { self.length_m } else { None },
            dx_m: self.dx_m,
            seed: self
                .seed
                .as_deref()
                .map(|s| parse_seed("--seed", s))
                .transpose()?,
            coherence: self
                .coherence
                .as_deref()
                .map(str::parse::<CoherenceModel>)
                .transpose()?,
            amplitudes: self
                .amplitudes
                .as_deref()
                .map(str::parse::<AmplitudeMode>)
                .transpose()?,
            n_min_cycles_per_m: self.n_min_cycles_per_m,
            n_max_cycles_per_m: self.n_max_cycles_per_m,
            enveloping_length_m: self.enveloping_length_m,
        })
    }

    /// The road source: the road file or the class preset (class C when nothing is given),
    /// with the flags applied.
    pub fn source(&self, length_is_road: bool) -> Result<RoadSource> {
        let overrides = self.overrides(length_is_road)?;
        overrides.check()?;
        let base = match &self.road {
            Some(p) => RoadSource::from_file(p, None)?,
            None => {
                let class = match &self.class {
                    Some(c) => c.parse::<Iso8608Class>()?,
                    None => Iso8608Class::C,
                };
                RoadSource::class(class)
            }
        };
        Ok(base.with_overrides(&overrides)?)
    }
}

/// A `--record-rate-hz` value: a rate in Hz (checked against 1/dt once the drive is known), or
/// every step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RecordRate {
    /// Every step (the simulation rate 1/dt).
    Full,
    /// This rate, Hz.
    Hz(f64),
}

fn parse_record_rate(s: &str) -> std::result::Result<RecordRate, String> {
    if s.eq_ignore_ascii_case("full") {
        return Ok(RecordRate::Full);
    }
    s.trim()
        .parse::<f64>()
        .map(RecordRate::Hz)
        .map_err(|_| format!("expected a rate in Hz or `full`, got `{s}`"))
}

/// Recording options of `ridesim drive`.
#[derive(Args, Debug, Clone, Default)]
pub struct RecordArgs {
    /// Record the drive to this MCAP file (for Foxglove; see docs/foxglove.md).
    #[arg(long, value_name = "FILE")]
    pub mcap: Option<PathBuf>,
    /// Write the time history (every step, or every --record-rate-hz sample) to this CSV file.
    #[arg(long, value_name = "FILE.csv")]
    pub timeseries: Option<PathBuf>,
    /// Rate of the MCAP (and --live) signal topics /body and /wheel/*, and of the --timeseries
    /// rows, Hz, or `full` for every step [default: 200 Hz for --mcap and --live (or 1/dt if
    /// lower; it keeps the tire-load content, docs/foxglove.md), every step for --timeseries].
    #[arg(
        long,
        value_name = "HZ|full",
        allow_negative_numbers = true,
        value_parser = parse_record_rate
    )]
    pub record_rate_hz: Option<RecordRate>,
    /// Rate of the 3D topics /tf and /scene (of --mcap and --live), Hz [default: 50, or the
    /// simulation rate if lower].
    #[arg(long, value_name = "HZ", allow_negative_numbers = true)]
    pub scene_rate_hz: Option<f64>,
    /// Serve the drive live to Foxglove or Lichtblick over the Foxglove WebSocket protocol on
    /// ADDR (HOST:PORT) [default if given alone: 127.0.0.1:8765]; see docs/foxglove.md.
    #[arg(
        long,
        value_name = "ADDR",
        num_args = 0..=1,
        default_missing_value = ridesim_record::DEFAULT_LIVE_ADDR
    )]
    pub live: Option<String>,
    /// Pacing of --live: simulated seconds per wall-clock second (1 = real time, 2 = twice as
    /// fast), or `max` for as fast as the simulation runs [default: 1].
    #[arg(
        long,
        value_name = "FACTOR|max",
        requires = "live",
        allow_negative_numbers = true
    )]
    pub live_speed: Option<String>,
    /// With --live: start the drive only once a viewer has connected and subscribed (Ctrl-C
    /// stops the wait) [default: start at once].
    #[arg(long, requires = "live")]
    pub live_wait: bool,
    /// Encoding of the MCAP signal topics /body and /wheel/*: `cdr` (ROS 2 CDR, compact and
    /// fast; Foxglove, Lichtblick, PlotJuggler and the ROS 2 tools decode it) or `json` (text)
    /// [default: cdr]. /tf and /scene are JSON either way; --live always sends JSON.
    #[arg(long, value_name = "ENCODING", value_enum, requires = "mcap")]
    pub mcap_encoding: Option<McapEncoding>,
    /// Overwrite an existing MCAP or time-series file.
    #[arg(long)]
    pub force: bool,
    /// Fail once the MCAP file would exceed this many bytes (tests simulate a full disk with it).
    #[arg(long, value_name = "BYTES", hide = true, allow_negative_numbers = true)]
    pub mcap_max_bytes: Option<u64>,
}

/// `--mcap-encoding`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum McapEncoding {
    /// ROS 2 CDR (`ros2msg` schemas ridesim_msgs/msg/*).
    Cdr,
    /// JSON (JSON Schemas ridesim.Body, ridesim.Wheel).
    Json,
}

impl RecordArgs {
    /// Checks the flags that need an output file.
    pub fn check(&self, psd: bool) -> Result<()> {
        let any = self.mcap.is_some() || self.timeseries.is_some();
        if !any && self.live.is_none() && self.record_rate_hz.is_some() {
            bail!("--record-rate-hz needs --mcap FILE, --timeseries FILE.csv or --live");
        }
        if self.mcap.is_none() && self.live.is_none() && self.scene_rate_hz.is_some() {
            bail!("--scene-rate-hz needs --mcap FILE or --live");
        }
        if !any && !psd && self.force {
            bail!("--force needs --mcap FILE, --timeseries FILE.csv or --psd FILE.csv");
        }
        Ok(())
    }

    /// The signal rate of `--mcap` and `--live` for a simulation step `dt_s`: `None` for the
    /// default ([`ridesim_sim::record::DEFAULT_RECORD_RATE_HZ`]), 1/dt for `full`.
    pub fn signal_rate_hz(&self, dt_s: f64) -> Option<f64> {
        match self.record_rate_hz? {
            RecordRate::Full => Some(1.0 / dt_s),
            RecordRate::Hz(r) => Some(r),
        }
    }

    /// The row rate of `--timeseries`: `None` (every step) by default and for `full`.
    pub fn timeseries_rate_hz(&self) -> Option<f64> {
        match self.record_rate_hz? {
            RecordRate::Full => None,
            RecordRate::Hz(r) => Some(r),
        }
    }

    /// The live-view options, if `--live` was given, for a simulation step `dt_s`.
    ///
    /// # Errors
    /// An address that is not HOST:PORT, a `--live-speed` that is not a factor > 0 or `max`.
    pub fn live_options(&self, dt_s: f64) -> Result<Option<ridesim_sim::LiveOptions>> {
        let Some(addr) = &self.live else {
            return Ok(None);
        };
        ridesim_record::parse_live_addr(addr).map_err(|e| anyhow::anyhow!("--live: {e}"))?;
        let speed = match &self.live_speed {
            Some(s) => ridesim_sim::LiveSpeed::parse("live_speed", s)?,
            None => ridesim_sim::LiveSpeed::default(),
        };
        Ok(Some(ridesim_sim::LiveOptions {
            addr: addr.clone(),
            speed,
            record_rate_hz: self.signal_rate_hz(dt_s),
            scene_rate_hz: self.scene_rate_hz,
        }))
    }

    /// The MCAP recording options, if recording, for a simulation step `dt_s`.
    pub fn recording(&self, dt_s: f64) -> Option<RecordingOptions> {
        self.mcap.as_ref().map(|p| RecordingOptions {
            path: p.clone(),
            record_rate_hz: self.signal_rate_hz(dt_s),
            scene_rate_hz: self.scene_rate_hz,
            overwrite: self.force,
            max_bytes: self.mcap_max_bytes,
            signal_encoding: match self.mcap_encoding {
                Some(McapEncoding::Json) => ridesim_record::SignalEncoding::Json,
                Some(McapEncoding::Cdr) | None => ridesim_record::SignalEncoding::Cdr,
            },
        })
    }
}

/// Image format of a plot written to `-` (standard output); a file takes its format from its
/// extension.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq, Default)]
pub enum ImageFormat {
    /// Scalable vector graphics (text).
    #[default]
    Svg,
    /// Portable network graphics (binary: only when stdout is not a terminal).
    Png,
}

/// Checks a plot output before the work: `-` (stdout: PNG only off a terminal), or a file
/// with a `.svg` or `.png` extension in an existing folder that is not one of `inputs`.
///
/// # Errors
/// As above, naming `flag`.
pub fn check_plot_output(
    flag: &str,
    path: &Path,
    format: ImageFormat,
    inputs: &[PathBuf],
) -> Result<()> {
    if crate::out::is_stdout(path) {
        if format == ImageFormat::Png {
            crate::out::check_binary_stdout(flag, "a PNG image")?;
        }
        return Ok(());
    }
    check_outputs(&[path], inputs)?;
    ridesim_sim::output::check_output_folder(path)?;
    ridesim_sim::plot::format_of(path)?;
    Ok(())
}

/// Draws `fig` to `path`, or for `-` to stdout in `format` (through a registered temporary
/// file, removed at the end). Returns whether it went to stdout.
///
/// # Errors
/// A drawing or write error.
pub fn save_plot(
    path: &Path,
    fig: &impl ridesim_sim::plot::Figure,
    format: ImageFormat,
) -> Result<bool> {
    if !crate::out::is_stdout(path) {
        ridesim_sim::plot::save(path, fig)?;
        return Ok(false);
    }
    let ext = match format {
        ImageFormat::Svg => "svg",
        ImageFormat::Png => "png",
    };
    let temp = std::env::temp_dir().join(format!("ridesim-{}-plot.{ext}", std::process::id()));
    let token = ridesim_sim::CancelToken::new();
    let _guard = token.track_temporary(&temp);
    let result = (|| -> Result<()> {
        ridesim_sim::plot::save(&temp, fig)?;
        let mut f = std::fs::File::open(&temp)?;
        crate::out::copy_to_stdout(&mut f)
    })();
    let _ = std::fs::remove_file(&temp);
    result.map(|()| true)
}
