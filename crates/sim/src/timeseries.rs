//! The time history of a drive as CSV (`ridesim drive --timeseries`): one row per step, or per
//! sample at a chosen rate, with time, the body states and accelerations, the ISO 2631-1
//! Wk-weighted heave acceleration, and per wheel the road height, wheel hop, suspension travel,
//! tire deflection, tire load and contact. Column names carry their units ([`columns`]).

use crate::CancelToken;
use crate::error::{SimError, SimResult};
use crate::output::AtomicFile;
use crate::record::{Decimator, check_rate};
use ridesim_model::Wheel;
use ridesim_solver::{Flow, Observer, ObserverError, StepSample, WkFilter};
use std::io::Write;
use std::path::Path;

/// Per-wheel quantities, in column order (each column is `<name>_<wheel>`).
const WHEEL_COLUMNS: [&str; 6] = [
    "road_m",
    "hop_m",
    "suspension_travel_m",
    "tire_deflection_m",
    "tire_load_n",
    "in_contact",
];

/// The column names, in order: `t_s`, `distance_m`, `heave_m`, `roll_rad`, `pitch_rad`,
/// `heave_rate_m_s`, `roll_rate_rad_s`, `pitch_rate_rad_s`, `heave_acc_m_s2`,
/// `roll_acc_rad_s2`, `pitch_acc_rad_s2`, `heave_acc_wk_m_s2`, then for each wheel `fl`, `fr`,
/// `rl`, `rr`: `road_m_<w>` (road height under the wheel), `hop_m_<w>` (wheel displacement from
/// static equilibrium, up), `suspension_travel_m_<w>` (body corner − wheel, positive =
/// extension), `tire_deflection_m_<w>` (road − wheel, positive = more compression than static),
/// `tire_load_n_<w>` (total tire load) and `in_contact_<w>` (1 or 0).
pub fn columns() -> Vec<String> {
    let mut c: Vec<String> = [
        "t_s",
        "distance_m",
        "heave_m",
        "roll_rad",
        "pitch_rad",
        "heave_rate_m_s",
        "roll_rate_rad_s",
        "pitch_rate_rad_s",
        "heave_acc_m_s2",
        "roll_acc_rad_s2",
        "pitch_acc_rad_s2",
        "heave_acc_wk_m_s2",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for w in Wheel::ALL {
        for name in WHEEL_COLUMNS {
            c.push(format!("{name}_{}", w.key()));
        }
    }
    c
}

/// Where the rows go: a file written atomically, or a stream (standard output).
enum Sink {
    File(AtomicFile),
    Stream(Box<dyn Write + Send>),
}

impl Write for Sink {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match self {
            Sink::File(f) => f.write(buf),
            Sink::Stream(w) => w.write(buf),
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        match self {
            Sink::File(f) => f.flush(),
            Sink::Stream(w) => w.flush(),
        }
    }
}

/// Writes the time history of a drive to a CSV file (atomically: nothing at the path until
/// [`TimeseriesWriter::finish`]) or to a stream ([`TimeseriesWriter::to_stream`]).
pub struct TimeseriesWriter {
    csv: csv::Writer<Sink>,
    wk: WkFilter,
    rows: Decimator,
    written: u64,
    row: Vec<f64>,
    failure: Option<SimError>,
}

impl TimeseriesWriter {
    /// Starts the file for a drive with time step `dt_s`, one row per step or, with
    /// `rate_hz`, rows at that rate (decimated like the MCAP signals).
    ///
    /// # Errors
    /// A bad rate, an existing file without `overwrite`, an unwritable path.
    pub fn create(
        path: &Path,
        dt_s: f64,
        rate_hz: Option<f64>,
        overwrite: bool,
        cancel: Option<&CancelToken>,
    ) -> SimResult<Self> {
        let rate = match rate_hz {
            Some(r) => check_rate("record_rate_hz", r, dt_s)?,
            None => 1.0 / dt_s,
        };
        let file = AtomicFile::create(path, overwrite, cancel)?;
        Self::start(Sink::File(file), path, dt_s, rate)
    }

    /// As [`TimeseriesWriter::create`], writing the rows to `stream` as they come (e.g.
    /// standard output: `ridesim drive --timeseries -`); [`TimeseriesWriter::finish`] flushes
    /// it.
    ///
    /// # Errors
    /// A rate ≤ 0 or above the simulation rate; the header cannot be written.
    pub fn to_stream(
        stream: Box<dyn Write + Send>,
        dt_s: f64,
        rate_hz: Option<f64>,
    ) -> SimResult<Self> {
        let rate = match rate_hz {
            Some(r) => check_rate("record_rate_hz", r, dt_s)?,
            None => 1.0 / dt_s,
        };
        Self::start(
            Sink::Stream(stream),
            Path::new("standard output"),
            dt_s,
            rate,
        )
    }

    fn start(sink: Sink, path: &Path, dt_s: f64, rate: f64) -> SimResult<Self> {
        let mut csv = csv::Writer::from_writer(sink);
        csv.write_record(columns()).map_err(|e| csv_err(path, e))?;
        Ok(TimeseriesWriter {
            csv,
            wk: WkFilter::new(dt_s),
            rows: Decimator::new(dt_s, rate),
            written: 0,
            row: Vec::with_capacity(12 + 24),
            failure: None,
        })
    }

    /// The write error that made the writer fail the drive (a full disk, ...), typed: the
    /// solver passes an observer's error on as text only.
    pub fn take_failure(&mut self) -> Option<SimError> {
        self.failure.take()
    }

    /// Rows written so far.
    pub fn rows(&self) -> u64 {
        self.written
    }

    /// Flushes and renames the file into place (a stream: flushes it).
    ///
    /// # Errors
    /// Any write error; no file is then left at the path.
    pub fn finish(self) -> SimResult<()> {
        let sink = self.csv.into_inner().map_err(|e| {
            let err = e.error();
            SimError::io(
                "cannot write the time-series file",
                std::io::Error::new(err.kind(), err.to_string()),
            )
        })?;
        match sink {
            Sink::File(file) => file.commit(),
            Sink::Stream(mut w) => w
                .flush()
                .map_err(|e| SimError::io("cannot write the time series", e)),
        }
    }
}

fn csv_err(path: &Path, e: csv::Error) -> SimError {
    let text = e.to_string();
    let io = match e.into_kind() {
        csv::ErrorKind::Io(io) => io,
        _ => std::io::Error::other(text),
    };
    SimError::io(format!("cannot write output file {}", path.display()), io)
}

impl Observer for TimeseriesWriter {
    fn observe(&mut self, s: &StepSample) -> Result<Flow, ObserverError> {
        let wk = self.wk.filter(s.body.heave_acc_m_per_s2);
        if !self.rows.due(s.step) {
            return Ok(Flow::Continue);
        }
        let b = &s.body;
        self.row.clear();
        self.row.extend([
            s.t_s,
            s.distance_m,
            b.heave_m,
            b.roll_rad,
            b.pitch_rad,
            b.heave_rate_m_per_s,
            b.roll_rate_rad_per_s,
            b.pitch_rate_rad_per_s,
            b.heave_acc_m_per_s2,
            b.roll_acc_rad_per_s2,
            b.pitch_acc_rad_per_s2,
            wk,
        ]);
        for w in Wheel::ALL {
            let x = &s.wheels[w];
            self.row.extend([
                x.road_m,
                x.hop_m,
                x.suspension_travel_m,
                x.tire_deflection_m,
                x.tire_load_n,
                if x.in_contact { 1.0 } else { 0.0 },
            ]);
        }
        if let Some(v) = self.row.iter().find(|v| !v.is_finite()) {
            return Err(format!("time series: non-finite value {v} at t = {} s", s.t_s).into());
        }
        if let Err(e) = self.csv.serialize(&self.row) {
            let text = e.to_string();
            self.failure = Some(match e.into_kind() {
                csv::ErrorKind::Io(io) => SimError::io("cannot write the time-series file", io),
                _ => SimError::Format {
                    what: "the time-series file".into(),
                    message: text.clone(),
                },
            });
            return Err(text.into());
        }
        self.written += 1;
        Ok(Flow::Continue)
    }
}
