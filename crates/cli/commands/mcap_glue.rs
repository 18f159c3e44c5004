//! Glue between `ridesim drive` and the MCAP recorder (`ridesim-record`, issue 5).
//! Contract used by `drive.rs`:
//!
//! - `RecordArgs`: clap args flattened into `DriveArgs` (`--mcap FILE`, `--record-rate-hz`,
//!   `--scene-rate-hz`, `--force`).
//! - `start(&RecordArgs, &DriveContext) -> anyhow::Result<Option<McapObserver>>`: `None` when no
//!   `--mcap` was given; validates the path/rates before the drive starts.
//! - `McapObserver: ridesim_solver::Observer`: converts each `StepSample` into the recorder's
//!   frames (`/tf` and `/scene` at the scene rate, `/body` and `/wheel/*` at the record rate). The
//!   first Ctrl-C makes `observe` return `Flow::Stop`, so the drive ends cleanly and `finish`
//!   still writes a complete file of what was simulated; a second Ctrl-C removes the temporary
//!   file and exits with code 130.
//! - `finish(McapObserver, &BTreeMap<String, String>) -> anyhow::Result<()>`: writes the summary
//!   metadata, finishes the file and renames it into place.

use anyhow::{Context, Result, bail};
use clap::Args;
use ridesim_model::{Corners, Wheel};
use ridesim_record::{
    BASE_TIME_NS, BodyFrame, FileRecorder, PoseFrame, RecorderOptions, RoadSurface,
    VehicleGeometry, WheelFrame,
};
use ridesim_solver::{Flow, ObserverError, StepSample, WkFilter};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};

/// Recording options of `ridesim drive`.
#[derive(Args, Debug, Clone, Default)]
pub struct RecordArgs {
    /// Record the drive to this MCAP file (for Foxglove; see docs/foxglove.md).
    #[arg(long, value_name = "FILE")]
    pub mcap: Option<PathBuf>,
    /// Rate of the signal topics /body and /wheel/*, Hz [default: the simulation rate 1/dt].
    #[arg(
        long,
        value_name = "HZ",
        requires = "mcap",
        allow_negative_numbers = true
    )]
    pub record_rate_hz: Option<f64>,
    /// Rate of the 3D topics /tf and /scene, Hz [default: 60, or the simulation rate if lower].
    #[arg(
        long,
        value_name = "HZ",
        requires = "mcap",
        allow_negative_numbers = true
    )]
    pub scene_rate_hz: Option<f64>,
    /// Overwrite an existing MCAP file.
    #[arg(long, requires = "mcap")]
    pub force: bool,
    /// Fail once the MCAP file would exceed this many bytes (tests simulate a full disk with it).
    #[arg(long, value_name = "BYTES", hide = true)]
    pub mcap_max_bytes: Option<u64>,
}

/// What the recorder needs to know about a drive.
pub struct DriveContext<'a> {
    /// The assembled model (geometry, static loads).
    pub model: &'a ridesim_model::Model,
    /// The vehicle parameters (attached as JSON).
    pub vehicle: &'a ridesim_model::VehicleParams,
    /// The road specification as JSON (attached).
    pub road_json: String,
    /// Road profile sample spacing, m; sample i is at s = i · dx from the profile start.
    pub road_dx_m: f64,
    /// Left track heights, m.
    pub road_left_m: &'a [f64],
    /// Right track heights, m.
    pub road_right_m: &'a [f64],
    /// Profile distance under the rear axle at step 0, m (front axle is a wheelbase ahead).
    pub rear_axle_start_m: f64,
    /// Drive speed, m/s.
    pub speed_m_per_s: f64,
    /// Time step, s.
    pub dt_s: f64,
    /// Number of steps after step 0.
    pub steps: u64,
    /// Run settings (metadata record `settings`).
    pub settings: BTreeMap<String, String>,
}

/// Default rate of the 3D topics, Hz.
pub const DEFAULT_SCENE_RATE_HZ: f64 = 60.0;
/// Spacing of the road points drawn in `/scene`, m (at least; the profile's own spacing if larger).
const SCENE_ROAD_DX_M: f64 = 0.1;

/// Set by the first Ctrl-C; `observe` then stops the drive.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);
/// Ctrl-C presses since the handler was installed.
static PRESSES: AtomicU32 = AtomicU32::new(0);
/// Temporary files of recordings in progress (removed by a second Ctrl-C before exiting).
static IN_PROGRESS: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());
static HANDLER: std::sync::Once = std::sync::Once::new();

fn install_ctrlc_handler() {
    HANDLER.call_once(|| {
        // If another handler is already installed (not ours), Ctrl-C keeps its behaviour.
        let _ = ctrlc::set_handler(|| {
            if PRESSES.fetch_add(1, Ordering::SeqCst) == 0 {
                INTERRUPTED.store(true, Ordering::SeqCst);
                eprintln!(
                    "\nridesim: interrupted, finishing the MCAP file (Ctrl-C again to abort)"
                );
            } else {
                if let Ok(paths) = IN_PROGRESS.lock() {
                    for p in paths.iter() {
                        let _ = std::fs::remove_file(p);
                    }
                }
                eprintln!("\nridesim: aborted, no MCAP file written");
                std::process::exit(130);
            }
        });
    });
}

/// Picks steps at a given rate: step 0, then each step where ⌊t · rate⌋ advances.
#[derive(Clone, Copy, Debug)]
struct Decimator {
    dt_times_rate: f64,
    last_tick: Option<u64>,
}

impl Decimator {
    fn new(dt_s: f64, rate_hz: f64) -> Self {
        Decimator {
            dt_times_rate: dt_s * rate_hz,
            last_tick: None,
        }
    }

    fn due(&mut self, step: u64) -> bool {
        let tick = (step as f64 * self.dt_times_rate + 1e-9).floor() as u64;
        if self.last_tick == Some(tick) {
            false
        } else {
            self.last_tick = Some(tick);
            true
        }
    }
}

/// Records every step it observes into the MCAP file.
pub struct McapObserver {
    file: FileRecorder,
    wk: WkFilter,
    signals: Decimator,
    scene: Decimator,
    /// World x of the CG at step 0, m (world x = road profile distance).
    cg_start_x_m: f64,
    /// Steps observed.
    observed: u64,
    /// Whether observe() has asked the drive to stop (Ctrl-C).
    stopped: bool,
    pending: Pending,
}

/// Metadata records and attachments written at the end.
struct Pending {
    metadata: Vec<(&'static str, BTreeMap<String, String>)>,
    attachments: Vec<(&'static str, Vec<u8>)>,
}

fn log_time_ns(sample: &StepSample) -> u64 {
    BASE_TIME_NS + (sample.t_s * 1e9).round() as u64
}

impl McapObserver {
    fn record(&mut self, s: &StepSample) -> ridesim_record::RecordResult<()> {
        let wk = self.wk.filter(s.body.heave_acc_m_per_s2);
        let t = log_time_ns(s);
        if self.scene.due(s.step) {
            let pose = PoseFrame {
                x_m: self.cg_start_x_m + s.distance_m,
                heave_m: s.body.heave_m,
                roll_rad: s.body.roll_rad,
                pitch_rad: s.body.pitch_rad,
                wheel_hop_m: s.wheels.map(|_, w| w.hop_m),
            };
            self.file.recorder().write_pose(t, &pose)?;
        }
        if self.signals.due(s.step) {
            let b = &s.body;
            let body = BodyFrame {
                t_s: s.t_s,
                distance_m: s.distance_m,
                heave_m: b.heave_m,
                roll_rad: b.roll_rad,
                pitch_rad: b.pitch_rad,
                heave_rate_m_per_s: b.heave_rate_m_per_s,
                roll_rate_rad_per_s: b.roll_rate_rad_per_s,
                pitch_rate_rad_per_s: b.pitch_rate_rad_per_s,
                heave_acc_m_per_s2: b.heave_acc_m_per_s2,
                roll_acc_rad_per_s2: b.roll_acc_rad_per_s2,
                pitch_acc_rad_per_s2: b.pitch_acc_rad_per_s2,
                heave_acc_wk_m_per_s2: wk,
            };
            let wheels: Corners<WheelFrame> = s.wheels.map(|_, w| WheelFrame {
                hop_m: w.hop_m,
                hop_rate_m_per_s: w.hop_rate_m_per_s,
                road_m: w.road_m,
                body_corner_m: w.body_corner_m,
                suspension_travel_m: w.suspension_travel_m,
                tire_deflection_m: w.tire_deflection_m,
                tire_load_n: w.tire_load_n,
                dynamic_load_n: w.dynamic_load_n,
                in_contact: w.in_contact,
            });
            self.file.recorder().write_signals(t, &body, &wheels)?;
        }
        Ok(())
    }
}

impl ridesim_solver::Observer for McapObserver {
    fn observe(&mut self, sample: &StepSample) -> Result<Flow, ObserverError> {
        if self.stopped || INTERRUPTED.load(Ordering::Relaxed) {
            self.stopped = true;
            return Ok(Flow::Stop);
        }
        self.record(sample)?;
        self.observed += 1;
        Ok(Flow::Continue)
    }
}

fn check_rate(flag: &str, rate_hz: f64, sim_rate_hz: f64) -> Result<()> {
    // A little slack: 1/dt may not be exactly representable.
    if !(rate_hz.is_finite() && rate_hz > 0.0 && rate_hz <= sim_rate_hz * (1.0 + 1e-9)) {
        bail!(
            "{flag} must be > 0 Hz and at most the simulation rate {sim_rate_hz} Hz (1/dt), got {rate_hz} Hz"
        );
    }
    Ok(())
}

/// The car's shape for the 3D panel: the model's corner positions on a passenger-car body.
fn geometry(model: &ridesim_model::Model) -> VehicleGeometry {
    VehicleGeometry::passenger_car(model.corners.map(|_, c| [c.x_m, c.y_m]))
}

/// Starts a recording if `--mcap` was given.
///
/// # Errors
/// A rate ≤ 0 or above the simulation rate, an existing file without `--force`, an unwritable
/// path; the message names the value and unit.
pub fn start(args: &RecordArgs, ctx: &DriveContext) -> Result<Option<McapObserver>> {
    let Some(path) = &args.mcap else {
        return Ok(None);
    };
    if !(ctx.dt_s.is_finite() && ctx.dt_s > 0.0) {
        bail!("time step must be > 0 s, got {} s", ctx.dt_s);
    }
    let sim_rate_hz = 1.0 / ctx.dt_s;
    let record_rate_hz = match args.record_rate_hz {
        Some(r) => {
            check_rate("--record-rate-hz", r, sim_rate_hz)?;
            r
        }
        None => sim_rate_hz,
    };
    let scene_rate_hz = match args.scene_rate_hz {
        Some(r) => {
            check_rate("--scene-rate-hz", r, sim_rate_hz)?;
            r
        }
        None => DEFAULT_SCENE_RATE_HZ.min(sim_rate_hz),
    };
    let rear_x_m = ctx.model.corners[Wheel::RL].x_m;
    let road = RoadSurface {
        dx_m: ctx.road_dx_m,
        start_x_m: 0.0,
        left_m: ctx.road_left_m.to_vec(),
        right_m: ctx.road_right_m.to_vec(),
        left_y_m: ctx.model.corners[Wheel::FL].y_m,
        right_y_m: ctx.model.corners[Wheel::FR].y_m,
    }
    .decimated(SCENE_ROAD_DX_M);
    let options = RecorderOptions::new().byte_limit(args.mcap_max_bytes);
    let file = FileRecorder::create(path, args.force, &options, geometry(ctx.model), road)?;
    if let Ok(mut v) = IN_PROGRESS.lock() {
        v.push(file.temp_path().to_owned());
    }
    install_ctrlc_handler();
    let recording: BTreeMap<String, String> = [
        ("base_time_ns", BASE_TIME_NS.to_string()),
        (
            "time_base",
            "log time = 1 s + simulation time (integer ns); JSON timestamps equal log times"
                .to_string(),
        ),
        ("dt_s", ctx.dt_s.to_string()),
        ("steps", ctx.steps.to_string()),
        ("simulation_rate_hz", sim_rate_hz.to_string()),
        ("record_rate_hz", record_rate_hz.to_string()),
        ("scene_rate_hz", scene_rate_hz.to_string()),
        ("speed_m_per_s", ctx.speed_m_per_s.to_string()),
        ("rear_axle_start_m", ctx.rear_axle_start_m.to_string()),
        (
            "frames",
            "world (x along the road = profile distance, z up) -> body (CG) -> wheel_fl, wheel_fr, wheel_rl, wheel_rr"
                .to_string(),
        ),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect();
    let vehicle_json = serde_json::to_vec_pretty(ctx.vehicle).context("encoding the vehicle")?;
    // Metadata and attachments close the current chunk, so they are written by `finish`, after
    // the messages: one chunk sequence, no empty chunk at the start.
    let pending = Pending {
        metadata: vec![("settings", ctx.settings.clone()), ("recording", recording)],
        attachments: vec![
            ("vehicle.json", vehicle_json),
            ("road.json", ctx.road_json.as_bytes().to_vec()),
        ],
    };
    Ok(Some(McapObserver {
        file,
        wk: WkFilter::new(ctx.dt_s),
        signals: Decimator::new(ctx.dt_s, record_rate_hz),
        scene: Decimator::new(ctx.dt_s, scene_rate_hz),
        cg_start_x_m: ctx.rear_axle_start_m - rear_x_m,
        observed: 0,
        stopped: false,
        pending,
    }))
}

/// Finishes a recording: writes the `summary` metadata, the MCAP summary and footer, and renames
/// the file into place.
///
/// # Errors
/// Any write error (disk full, ...); no file is then left at the target path.
pub fn finish(obs: McapObserver, summary: &BTreeMap<String, String>) -> Result<()> {
    let McapObserver {
        mut file,
        observed,
        stopped,
        pending,
        ..
    } = obs;
    let temp = file.temp_path().to_owned();
    let mut meta = summary.clone();
    meta.insert("steps_recorded".into(), observed.to_string());
    meta.insert("interrupted".into(), stopped.to_string());
    let result = (|| -> Result<ridesim_record::RecordStats> {
        let rec = file.recorder();
        for (name, m) in &pending.metadata {
            rec.write_metadata(name, m)?;
        }
        rec.write_metadata("summary", &meta)?;
        for (name, data) in &pending.attachments {
            rec.attach(BASE_TIME_NS, name, "application/json", data)?;
        }
        Ok(file.finish()?)
    })();
    if let Ok(mut v) = IN_PROGRESS.lock() {
        v.retain(|p| p != &temp);
    }
    result.map(|_| ())
}

#[cfg(test)]
mod tests {
    use super::*;
    use ridesim_solver::Observer;

    fn model() -> (ridesim_model::VehicleParams, ridesim_model::Model) {
        let v = ridesim_model::paper_vehicle();
        let m = ridesim_model::Model::new(&v, Default::default()).unwrap();
        (v, m)
    }

    fn ctx<'a>(
        v: &'a ridesim_model::VehicleParams,
        m: &'a ridesim_model::Model,
        road: &'a [f64],
    ) -> DriveContext<'a> {
        DriveContext {
            model: m,
            vehicle: v,
            road_json: "{\"class\":\"C\"}".into(),
            road_dx_m: 0.02,
            road_left_m: road,
            road_right_m: road,
            rear_axle_start_m: 0.0,
            speed_m_per_s: 20.0,
            dt_s: 0.001,
            steps: 999,
            settings: BTreeMap::from([("speed_kmh".into(), "72".into())]),
        }
    }

    fn sample(step: u64) -> StepSample {
        let t = step as f64 * 0.001;
        let mut s = StepSample {
            step,
            t_s: t,
            distance_m: 20.0 * t,
            ..Default::default()
        };
        s.body.heave_m = 0.01 * (10.0 * t).sin();
        s.body.heave_acc_m_per_s2 = -(10.0_f64).powi(2) * s.body.heave_m;
        for w in Wheel::ALL {
            s.wheels[w].tire_load_n = 3000.0 + 100.0 * (20.0 * t).cos();
            s.wheels[w].in_contact = true;
        }
        s
    }

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("ridesim-glue-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn records_synthetic_drive_at_the_requested_rates() {
        let (v, m) = model();
        let road = vec![0.0; 2000];
        let dir = tmp("rates");
        let path = dir.join("a.mcap");
        let args = RecordArgs {
            mcap: Some(path.clone()),
            record_rate_hz: Some(500.0),
            scene_rate_hz: None,
            ..Default::default()
        };
        let mut obs = start(&args, &ctx(&v, &m, &road)).unwrap().unwrap();
        for k in 0..1000 {
            assert_eq!(obs.observe(&sample(k)).unwrap(), Flow::Continue);
        }
        finish(obs, &BTreeMap::from([("done".into(), "1000".into())])).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        let stats = summary.stats.unwrap();
        let count = |topic: &str| {
            let id = summary
                .channels
                .values()
                .find(|c| c.topic == topic)
                .unwrap()
                .id;
            stats.channel_message_counts[&id]
        };
        assert_eq!(count("/body"), 500);
        assert_eq!(count("/wheel/rr"), 500);
        assert_eq!(count("/tf"), 60); // 1 s at 60 Hz
        assert_eq!(stats.message_start_time, BASE_TIME_NS);
        assert_eq!(stats.metadata_count, 3);
        assert_eq!(stats.attachment_count, 2);
        // Nothing else left in the folder (no temp file).
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        // Exists without --force.
        let err = start(&args, &ctx(&v, &m, &road)).err().unwrap();
        assert!(format!("{err:#}").contains("already exists"), "{err:#}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bad_rates_are_refused_with_value_and_unit() {
        let (v, m) = model();
        let road = vec![0.0; 100];
        let dir = tmp("bad");
        for (rec, scene, needle) in [
            (Some(0.0), None, "--record-rate-hz"),
            (Some(-5.0), None, "-5 Hz"),
            (Some(2000.0), None, "1000 Hz"),
            (None, Some(f64::NAN), "--scene-rate-hz"),
        ] {
            let args = RecordArgs {
                mcap: Some(dir.join("x.mcap")),
                record_rate_hz: rec,
                scene_rate_hz: scene,
                ..Default::default()
            };
            let err = start(&args, &ctx(&v, &m, &road)).err().unwrap();
            assert!(format!("{err:#}").contains(needle), "{err:#}");
        }
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn full_disk_and_nan_leave_no_file() {
        let (v, m) = model();
        let road = vec![0.0; 2000];
        let dir = tmp("full");
        let path = dir.join("b.mcap");
        let args = RecordArgs {
            mcap: Some(path.clone()),
            mcap_max_bytes: Some(200_000),
            ..Default::default()
        };
        let mut obs = start(&args, &ctx(&v, &m, &road)).unwrap().unwrap();
        let mut failed = false;
        for k in 0..20_000 {
            if obs.observe(&sample(k)).is_err() {
                failed = true;
                break;
            }
        }
        assert!(failed, "the byte limit should have been hit");
        drop(obs);
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);

        let args = RecordArgs {
            mcap: Some(path.clone()),
            ..Default::default()
        };
        let mut obs = start(&args, &ctx(&v, &m, &road)).unwrap().unwrap();
        let mut s = sample(0);
        s.wheels[Wheel::RL].tire_load_n = f64::NAN;
        let err = obs.observe(&s).unwrap_err();
        assert!(err.to_string().contains("tire_load_n"), "{err}");
        drop(obs);
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn decimator_keeps_the_rate() {
        let mut d = Decimator::new(0.001, 60.0);
        let n = (0..10_000).filter(|&k| d.due(k)).count();
        assert_eq!(n, 600);
        let mut d = Decimator::new(0.001, 1000.0);
        assert_eq!((0..1000).filter(|&k| d.due(k)).count(), 1000);
    }
}
