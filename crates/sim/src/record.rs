//! Recording a drive to MCAP for Foxglove: [`McapRecording`] is an observer that turns each
//! step into the recorder's frames (`/tf` and `/scene` at the scene rate, `/body` and
//! `/wheel/*` at the signal rate), written to a temporary file that [`McapRecording::finish`]
//! completes (metadata, attachments, summary) and renames into place. A cancelled
//! [`CancelToken`] stops the drive, and the file is still finished with what was simulated.

use crate::CancelToken;
use crate::cancel::TemporaryGuard;
use crate::drive::{Drive, DriveOutcome};
use crate::error::{SimError, SimResult};
use ridesim_model::{Corners, Wheel};
use ridesim_record::{
    BASE_TIME_NS, BodyFrame, FileRecorder, PoseFrame, RecorderOptions, RoadSurface, SignalEncoding,
    SuspensionForces, VehicleGeometry, WheelFrame,
};
use ridesim_road::TwoTrackProfile;
use ridesim_solver::{Flow, Observer, ObserverError, StepSample, WkFilter};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Default rate of the 3D topics, Hz: 50, below the 60 Hz above which Foxglove and Lichtblick
/// raise their "high frequency topics" alert (a 60 Hz `/tf` counts as 60.03 Hz there).
pub const DEFAULT_SCENE_RATE_HZ: f64 = 50.0;
/// Default rate of the signal topics `/body` and `/wheel/*`, Hz: 200 (every 5th step at the
/// default dt = 1 ms), or the simulation rate if lower.
///
/// Why 200 Hz: in the tire-load PSD of `ridesim drive --class C --speed-kmh 80 --duration-s 60
/// --psd` (simulated, Welch) 2.4–2.7 % of the dynamic-load variance lies above the 100 Hz
/// Nyquist frequency of 200 Hz samples (1.4–1.6 % in the linear model's spectral solution), and
/// nothing of the road band: the road content there ends near 75 Hz. At 100 Hz, 25–28 % lies
/// above the Nyquist frequency (50 Hz), at 50 Hz 64–73 % (above 25 Hz). 200 Hz is 13–17
/// samples per wheel-hop cycle (~12–15 Hz), and a drive's default recording is about 8 MB per
/// simulated minute instead of 35 MB at 1 kHz. The samples are the simulation's own values at
/// those steps (a plain subsample, no filter); the summary statistics are computed at every
/// step whatever the recording rate. `--record-rate-hz full` records every step.
pub const DEFAULT_RECORD_RATE_HZ: f64 = 200.0;
/// Spacing of the road points drawn in `/scene`, m (at least; the profile's own spacing if larger).
const SCENE_ROAD_DX_M: f64 = 0.1;

/// Where and how to record.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RecordingOptions {
    /// The MCAP file.
    pub path: PathBuf,
    /// Rate of `/body` and `/wheel/*`, Hz (default [`DEFAULT_RECORD_RATE_HZ`], or the
    /// simulation rate 1/dt if lower; give 1/dt for every step).
    pub record_rate_hz: Option<f64>,
    /// Rate of `/tf` and `/scene`, Hz (default [`DEFAULT_SCENE_RATE_HZ`], or the simulation
    /// rate if lower).
    pub scene_rate_hz: Option<f64>,
    /// Replace an existing file.
    pub overwrite: bool,
    /// Fail once the file would exceed this many bytes (tests simulate a full disk with it).
    pub max_bytes: Option<u64>,
    /// Encoding of `/body` and `/wheel/*` (default CDR; JSON to read them as text).
    pub signal_encoding: SignalEncoding,
}

/// Picks steps at a given rate: step 0, then each step where ⌊t · rate⌋ advances.
#[derive(Clone, Copy, Debug)]
pub struct Decimator {
    dt_times_rate: f64,
    last_tick: Option<u64>,
}

impl Decimator {
    /// Steps of `dt_s` sampled at `rate_hz`.
    pub fn new(dt_s: f64, rate_hz: f64) -> Self {
        Decimator {
            dt_times_rate: dt_s * rate_hz,
            last_tick: None,
        }
    }

    /// Whether `step` is one to keep (call once per step, in order).
    pub fn due(&mut self, step: u64) -> bool {
        let tick = (step as f64 * self.dt_times_rate + 1e-9).floor() as u64;
        if self.last_tick == Some(tick) {
            false
        } else {
            self.last_tick = Some(tick);
            true
        }
    }
}

/// Checks a sampling rate against the simulation rate 1/dt.
///
/// # Errors
/// A rate ≤ 0, not finite, or above the simulation rate, naming `option`.
pub fn check_rate(option: &str, rate_hz: f64, dt_s: f64) -> SimResult<f64> {
    let sim_rate_hz = 1.0 / dt_s;
    // A little slack: 1/dt may not be exactly representable.
    if !(rate_hz.is_finite() && rate_hz > 0.0 && rate_hz <= sim_rate_hz * (1.0 + 1e-9)) {
        return Err(SimError::invalid(
            option,
            format!(
                "must be > 0 Hz and at most the simulation rate {sim_rate_hz} Hz (1/dt), got {rate_hz} Hz"
            ),
        ));
    }
    Ok(rate_hz)
}

/// What a step gives the recorder: `/tf` frames at the scene rate, signal frames at the record
/// rate. Shared by [`McapRecording`] and the live view ([`crate::live::LiveView`]), so both send
/// the same messages for the same drive.
#[derive(Clone, Debug)]
pub(crate) struct StepFrames {
    wk: WkFilter,
    signals: Decimator,
    scene: Decimator,
    /// World x of the CG at step 0, m (world x = road profile distance).
    cg_start_x_m: f64,
    /// The rates chosen, Hz.
    pub(crate) record_rate_hz: f64,
    pub(crate) scene_rate_hz: f64,
    /// Whether the vehicle has nonlinear suspension elements (then `/wheel/*` carry their forces).
    suspension: bool,
}

/// The frames of one step (either may be absent at a step between samples).
pub(crate) struct Step {
    pub(crate) log_time_ns: u64,
    pub(crate) pose: Option<PoseFrame>,
    pub(crate) signals: Option<(BodyFrame, Corners<WheelFrame>)>,
}

impl StepFrames {
    /// Frames of `drive` at `record_rate_hz` (default [`DEFAULT_RECORD_RATE_HZ`] or 1/dt if
    /// lower) and `scene_rate_hz` (default [`DEFAULT_SCENE_RATE_HZ`] or 1/dt if lower).
    ///
    /// # Errors
    /// A rate ≤ 0 or above the simulation rate, naming the option.
    pub(crate) fn new(
        drive: &Drive,
        record_rate_hz: Option<f64>,
        scene_rate_hz: Option<f64>,
    ) -> SimResult<StepFrames> {
        let dt_s = drive.settings.dt_s;
        let sim_rate_hz = 1.0 / dt_s;
        let record_rate_hz = match record_rate_hz {
            Some(r) => check_rate("record_rate_hz", r, dt_s)?,
            None => DEFAULT_RECORD_RATE_HZ.min(sim_rate_hz),
        };
        let scene_rate_hz = match scene_rate_hz {
            Some(r) => check_rate("scene_rate_hz", r, dt_s)?,
            None => DEFAULT_SCENE_RATE_HZ.min(sim_rate_hz),
        };
        let rear_x_m = drive.model.corners[Wheel::RL].x_m;
        Ok(StepFrames {
            wk: WkFilter::new(dt_s),
            signals: Decimator::new(dt_s, record_rate_hz),
            scene: Decimator::new(dt_s, scene_rate_hz),
            cg_start_x_m: drive.start_m - rear_x_m,
            record_rate_hz,
            scene_rate_hz,
            suspension: drive.model.has_nonlinear_elements(),
        })
    }

    /// The frames of `s` (call once per step, in order: the Wk filter runs at every step).
    pub(crate) fn step(&mut self, s: &StepSample) -> Step {
        let wk = self.wk.filter(s.body.heave_acc_m_per_s2);
        let pose = self.scene.due(s.step).then(|| PoseFrame {
            x_m: self.cg_start_x_m + s.distance_m,
            heave_m: s.body.heave_m,
            roll_rad: s.body.roll_rad,
            pitch_rad: s.body.pitch_rad,
            wheel_hop_m: s.wheels.map(|_, w| w.hop_m),
        });
        let signals = self.signals.due(s.step).then(|| {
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
                suspension: self.suspension.then_some(SuspensionForces {
                    damper_force_n: w.damper_force_n,
                    bump_stop_force_n: w.bump_stop_force_n,
                    rebound_stop_force_n: w.rebound_stop_force_n,
                }),
            });
            (body, wheels)
        });
        Step {
            log_time_ns: log_time_ns(s),
            pose,
            signals,
        }
    }
}

/// The car geometry and road surface drawn in `/scene` for `drive` over `profile`.
pub(crate) fn scene_inputs(
    drive: &Drive,
    profile: &TwoTrackProfile,
) -> (VehicleGeometry, RoadSurface) {
    let model = &drive.model;
    let road = RoadSurface {
        dx_m: profile.dx_m,
        start_x_m: 0.0,
        left_m: profile.left_m.clone(),
        right_m: profile.right_m.clone(),
        left_y_m: model.corners[Wheel::FL].y_m,
        right_y_m: model.corners[Wheel::FR].y_m,
    }
    .decimated(SCENE_ROAD_DX_M);
    let geometry = VehicleGeometry::passenger_car(model.corners.map(|_, c| [c.x_m, c.y_m]));
    (geometry, road)
}

/// Metadata records and attachments written at the end.
#[derive(Debug)]
struct Pending {
    metadata: Vec<(&'static str, BTreeMap<String, String>)>,
    attachments: Vec<(&'static str, Vec<u8>)>,
}

/// Records every step it observes into an MCAP file.
pub struct McapRecording {
    file: FileRecorder,
    frames: StepFrames,
    observed: u64,
    stopped: bool,
    pending: Pending,
    cancel: Option<CancelToken>,
    extent: Extent,
    failure: Option<ridesim_record::RecordError>,
    _guard: TemporaryGuard,
}

/// What a drive plans, to state in the metadata what was simulated instead.
#[derive(Clone, Copy, Debug)]
struct Extent {
    dt_s: f64,
    speed_m_per_s: f64,
    planned_steps: u64,
}

fn log_time_ns(sample: &StepSample) -> u64 {
    BASE_TIME_NS + (sample.t_s * 1e9).round() as u64
}

/// Flattens a JSON object into metadata strings (strings as they are, other values as JSON).
pub fn settings_metadata(v: &Value) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    if let Value::Object(o) = v {
        for (k, v) in o {
            let s = match v {
                Value::String(s) => s.clone(),
                v => v.to_string(),
            };
            m.insert(k.clone(), s);
        }
    }
    m
}

/// States in a drive's summary or settings JSON what was simulated rather than what was planned:
/// `length_m`, `duration_s` of the `steps_done` steps (of `dt_s` at `speed_m_per_s`), beside
/// `planned_length_m`, `planned_duration_s`, `planned_steps`, and `steps_done`, `completed`. An
/// interrupted drive's files then never claim the full planned length.
///
/// ```
/// let mut v = serde_json::json!({"length_m": 2000.0, "duration_s": 100.0});
/// ridesim_sim::record::state_simulated_extent(&mut v, 500, 100_000, 0.001, 20.0);
/// assert_eq!(v["length_m"], 10.0);
/// assert_eq!(v["planned_length_m"], 2000.0);
/// assert_eq!(v["completed"], false);
/// ```
pub fn state_simulated_extent(
    v: &mut Value,
    steps_done: u64,
    planned_steps: u64,
    dt_s: f64,
    speed_m_per_s: f64,
) {
    if let Value::Object(o) = v {
        let planned_s = planned_steps as f64 * dt_s;
        let done_s = steps_done as f64 * dt_s;
        o.insert("planned_steps".into(), planned_steps.into());
        o.insert("planned_duration_s".into(), planned_s.into());
        o.insert(
            "planned_length_m".into(),
            (speed_m_per_s * planned_s).into(),
        );
        o.insert("duration_s".into(), done_s.into());
        o.insert("length_m".into(), (speed_m_per_s * done_s).into());
        o.insert("steps_done".into(), steps_done.into());
        o.insert("completed".into(), (steps_done == planned_steps).into());
    }
}

impl McapRecording {
    /// Starts recording `drive` over `profile`. The file is written under a temporary name in
    /// the same folder (registered with `cancel`, so an abort can remove it).
    ///
    /// # Errors
    /// A rate ≤ 0 or above the simulation rate, an existing file without `overwrite`, an
    /// unwritable path.
    pub fn start(
        options: &RecordingOptions,
        drive: &Drive,
        profile: &TwoTrackProfile,
        cancel: Option<&CancelToken>,
    ) -> SimResult<McapRecording> {
        let dt_s = drive.settings.dt_s;
        let sim_rate_hz = 1.0 / dt_s;
        let frames = StepFrames::new(drive, options.record_rate_hz, options.scene_rate_hz)?;
        let (record_rate_hz, scene_rate_hz) = (frames.record_rate_hz, frames.scene_rate_hz);
        let (geometry, road) = scene_inputs(drive, profile);
        let rec_options = RecorderOptions::new()
            .byte_limit(options.max_bytes)
            .signal_encoding(options.signal_encoding)
            .suspension_forces(frames.suspension);
        // The temporary file is created and registered as one step (an abort that removes the
        // registered temporaries either comes first and refuses it, or removes it).
        let temp = ridesim_record::temp_path_for(&options.path);
        let (file, guard) = crate::cancel::create_temporary(cancel, &temp, || {
            Ok(FileRecorder::create(
                &options.path,
                options.overwrite,
                &rec_options,
                geometry,
                road,
            )?)
        })?;
        let rear_axle_start_m = drive.start_m;
        let recording: BTreeMap<String, String> = [
            ("base_time_ns", BASE_TIME_NS.to_string()),
            (
                "time_base",
                "log time = 1 s + simulation time (integer ns); message timestamps equal log times"
                    .to_string(),
            ),
            ("dt_s", dt_s.to_string()),
            ("planned_steps", drive.steps.to_string()),
            ("simulation_rate_hz", sim_rate_hz.to_string()),
            ("record_rate_hz", record_rate_hz.to_string()),
            ("scene_rate_hz", scene_rate_hz.to_string()),
            ("speed_m_per_s", drive.speed_m_per_s.to_string()),
            ("rear_axle_start_m", rear_axle_start_m.to_string()),
            (
                "frames",
                "world (x along the road = profile distance, z up) -> body (CG) -> wheel_fl, wheel_fr, wheel_rl, wheel_rr"
                    .to_string(),
            ),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
        let encode = |what: &str, r: serde_json::Result<Vec<u8>>| {
            r.map_err(|e| SimError::Format {
                what: format!("encoding the {what}"),
                message: e.to_string(),
            })
        };
        let vehicle_json = encode("vehicle", serde_json::to_vec_pretty(&drive.case.vehicle))?;
        let road_json = match drive.road.spec() {
            Some(spec) => encode("road", serde_json::to_vec_pretty(spec))?,
            None => encode("road", serde_json::to_vec_pretty(&drive.road.to_json()))?,
        };
        // Metadata and attachments close the current chunk, so they are written by `finish`,
        // after the messages: one chunk sequence, no empty chunk at the start.
        let pending = Pending {
            metadata: vec![
                ("settings", settings_metadata(&drive.settings_json())),
                ("recording", recording),
            ],
            attachments: vec![("vehicle.json", vehicle_json), ("road.json", road_json)],
        };
        Ok(McapRecording {
            file,
            frames,
            observed: 0,
            stopped: false,
            pending,
            cancel: cancel.cloned(),
            failure: None,
            extent: Extent {
                dt_s,
                speed_m_per_s: drive.speed_m_per_s,
                planned_steps: drive.steps,
            },
            _guard: guard,
        })
    }

    /// Whether the recording stopped the drive early (cancelled).
    pub fn stopped(&self) -> bool {
        self.stopped
    }

    /// The error that made the recording fail the drive (a full disk, ...), typed: the solver
    /// passes an observer's error on as text only, so a caller that needs its kind (the exit
    /// code of a full disk) takes it from here.
    pub fn take_failure(&mut self) -> Option<ridesim_record::RecordError> {
        self.failure.take()
    }

    fn record(&mut self, s: &StepSample) -> ridesim_record::RecordResult<()> {
        let step = self.frames.step(s);
        if let Some(pose) = &step.pose {
            self.file.recorder().write_pose(step.log_time_ns, pose)?;
        }
        if let Some((body, wheels)) = &step.signals {
            self.file
                .recorder()
                .write_signals(step.log_time_ns, body, wheels)?;
        }
        Ok(())
    }

    /// Finishes the file: writes the `summary` metadata (the fields of `summary`, e.g.
    /// [`Drive::summary_json`]), the settings, attachments, MCAP summary and footer, and
    /// renames it into place.
    ///
    /// # Errors
    /// Any write error (disk full, ...); no file is then left at the target path.
    pub fn finish(self, summary: &Value) -> SimResult<()> {
        let McapRecording {
            mut file,
            observed,
            stopped,
            pending,
            extent,
            _guard,
            ..
        } = self;
        // The steps simulated: the summary's `steps_done` (a drive's summary JSON), else the
        // steps observed.
        let steps_done = summary
            .get("steps_done")
            .and_then(Value::as_u64)
            .unwrap_or(observed);
        let mut summary = summary.clone();
        state_simulated_extent(
            &mut summary,
            steps_done,
            extent.planned_steps,
            extent.dt_s,
            extent.speed_m_per_s,
        );
        let mut meta: BTreeMap<String, String> = match &summary {
            Value::Object(o) => o.iter().map(|(k, v)| (k.clone(), v.to_string())).collect(),
            _ => BTreeMap::new(),
        };
        meta.insert("steps_recorded".into(), observed.to_string());
        meta.insert("interrupted".into(), stopped.to_string());
        let target = file.target_path().to_path_buf();
        let named = |e: ridesim_record::RecordError| SimError::from(e.for_file(&target));
        let rec = file.recorder();
        for (name, m) in &pending.metadata {
            let mut m = m.clone();
            // `settings` and `recording` were made before the drive: state what was simulated.
            for key in [
                "length_m",
                "duration_s",
                "planned_length_m",
                "planned_duration_s",
                "steps_done",
                "completed",
            ] {
                if let Some(v) = summary.get(key)
                    && (*name == "settings" || key.starts_with("steps") || key == "completed")
                {
                    let v = match v {
                        Value::String(s) => s.clone(),
                        v => v.to_string(),
                    };
                    m.insert(key.to_string(), v);
                }
            }
            rec.write_metadata(name, &m).map_err(named)?;
        }
        rec.write_metadata("summary", &meta).map_err(named)?;
        for (name, data) in &pending.attachments {
            rec.attach(BASE_TIME_NS, name, "application/json", data)
                .map_err(named)?;
        }
        file.finish()?;
        Ok(())
    }
}

impl Observer for McapRecording {
    fn observe(&mut self, sample: &StepSample) -> Result<Flow, ObserverError> {
        if self.stopped || self.cancel.as_ref().is_some_and(CancelToken::is_cancelled) {
            self.stopped = true;
            return Ok(Flow::Stop);
        }
        if let Err(e) = self.record(sample) {
            let e = e.for_file(self.file.target_path());
            let text = e.to_string();
            self.failure = Some(e);
            return Err(text.into());
        }
        self.observed += 1;
        Ok(Flow::Continue)
    }
}

impl Drive {
    /// [`state_simulated_extent`] for this drive and `outcome`: the summary JSON then states the
    /// length and duration simulated, beside the planned ones.
    pub fn state_simulated(&self, summary: &mut Value, outcome: &DriveOutcome) {
        state_simulated_extent(
            summary,
            outcome.steps_done,
            self.steps,
            self.settings.dt_s,
            self.speed_m_per_s,
        );
    }

    /// Runs the drive while recording it to MCAP (with `extra` observing too), and finishes the
    /// file with the drive's summary JSON and `spectral` if given.
    ///
    /// # Errors
    /// As [`McapRecording::start`], [`Drive::run`] and [`McapRecording::finish`].
    pub fn run_recorded(
        &self,
        profile: &TwoTrackProfile,
        options: &RecordingOptions,
        extra: &mut dyn Observer,
        cancel: Option<&CancelToken>,
    ) -> SimResult<DriveOutcome> {
        let mut rec = McapRecording::start(options, self, profile, cancel)?;
        let outcome = {
            let mut tee = ridesim_solver::Tee(&mut rec, extra);
            self.run(profile, &mut tee, cancel)
        };
        let outcome = match outcome {
            Ok(o) => o,
            Err(e) => return Err(rec.take_failure().map_or(e, SimError::from)),
        };
        let mut summary = self.summary_json(&outcome, None);
        self.state_simulated(&mut summary, &outcome);
        rec.finish(&summary)?;
        Ok(outcome)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimator_keeps_the_rate() {
        let mut d = Decimator::new(0.001, 60.0);
        let n = (0..10_000).filter(|&k| d.due(k)).count();
        assert_eq!(n, 600);
        let mut d = Decimator::new(0.001, 1000.0);
        assert_eq!((0..1000).filter(|&k| d.due(k)).count(), 1000);
    }

    /// The default signal rate keeps every 5th step at dt = 1 ms: exactly the steps 0, 5, 10, …
    /// (a subsample at the simulation's own times), duration · rate + 1 of them.
    #[test]
    fn default_signal_rate_is_every_fifth_step_at_1_ms() {
        let mut d = Decimator::new(0.001, DEFAULT_RECORD_RATE_HZ);
        let kept: Vec<u64> = (0..=60_000).filter(|&k| d.due(k)).collect();
        assert_eq!(kept.len() as f64, 60.0 * DEFAULT_RECORD_RATE_HZ + 1.0);
        assert!(kept.iter().enumerate().all(|(i, &k)| k == 5 * i as u64));
    }

    #[test]
    fn rates_are_checked_with_their_units() {
        let e = check_rate("record_rate_hz", 2000.0, 0.001).unwrap_err();
        assert!(e.to_string().contains("1000 Hz"), "{e}");
        assert!(check_rate("x", f64::NAN, 0.001).is_err());
        assert!(check_rate("x", -5.0, 0.001).is_err());
    }
}
