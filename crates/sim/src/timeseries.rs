//! The time history of a drive as CSV (`ridesim drive --timeseries`): one row per step, or per
//! sample at a chosen rate, with time, the body states and accelerations, the ISO 2631-1
//! Wk-weighted heave acceleration, and per wheel the road height, wheel hop, suspension travel,
//! tire deflection, tire load, contact and the load's jump at a road node. Column names carry their units ([`columns`]).

use crate::CancelToken;
use crate::error::{SimError, SimResult};
use crate::output::{AtomicFile, fmt_value};
use crate::record::{Decimator, check_rate};
use ridesim_model::Wheel;
use ridesim_solver::{Flow, Observer, ObserverError, StepSample, WkFilter};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Per-wheel quantities, in column order (each column is `<name>_<wheel>`).
const WHEEL_COLUMNS: [&str; 8] = [
    "road_m",
    "hop_m",
    "suspension_travel_m",
    "tire_deflection_m",
    "tire_load_n",
    "in_contact",
    "load_jump_n",
    "load_jump_at",
];

/// The column names, in order: `t_s`, `distance_m`, `heave_m`, `roll_rad`, `pitch_rad`,
/// `heave_rate_m_s`, `roll_rate_rad_s`, `pitch_rate_rad_s`, `heave_acc_m_s2`,
/// `roll_acc_rad_s2`, `pitch_acc_rad_s2`, `heave_acc_wk_m_s2`, then for each wheel `fl`, `fr`,
/// `rl`, `rr`: `road_m_<w>` (road height under the wheel), `hop_m_<w>` (wheel displacement from
/// static equilibrium, up), `suspension_travel_m_<w>` (body corner − wheel, positive =
/// extension), `tire_deflection_m_<w>` (road − wheel, positive = more compression than static),
/// `tire_load_n_<w>` (total tire load), `in_contact_<w>` (1 or 0), `load_jump_n_<w>` (the jump
/// of the tire load inside the step that ends at this row, N: under a point contact with tire
/// damping the load jumps by c_t·Δẏ where the wheel passes a road node, see
/// [`ridesim_solver::WheelState::load_jump_n`]; 0 otherwise) and `load_jump_at_<w>` (where in
/// that step the jump fell, a fraction in [0, 1]). The jump columns describe the one step
/// ending at the row, so they complete the load's integral only when every step is written
/// (no `record_rate_hz`).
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
    rows: RowBuilder,
    written: u64,
    failure: Option<SimError>,
    /// The file (or `standard output`), for messages.
    path: PathBuf,
}

/// Builds the rows of [`columns`] from the step samples (the Wk filter runs at every step; a
/// row is made at the chosen rate).
struct RowBuilder {
    wk: WkFilter,
    due: Decimator,
    row: Vec<f64>,
}

impl RowBuilder {
    fn new(dt_s: f64, rate_hz: f64) -> RowBuilder {
        RowBuilder {
            wk: WkFilter::new(dt_s),
            due: Decimator::new(dt_s, rate_hz),
            row: Vec::with_capacity(12 + 4 * WHEEL_COLUMNS.len()),
        }
    }

    /// The row of this sample, if one is due; an error names a non-finite value.
    fn build(&mut self, s: &StepSample) -> Result<Option<&[f64]>, ObserverError> {
        let wk = self.wk.filter(s.body.heave_acc_m_per_s2);
        if !self.due.due(s.step) {
            return Ok(None);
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
                x.load_jump_n,
                x.load_jump_at,
            ]);
        }
        if let Some(v) = self.row.iter().find(|v| !v.is_finite()) {
            return Err(format!("time series: non-finite value {v} at t = {} s", s.t_s).into());
        }
        Ok(Some(&self.row))
    }
}

/// Largest in-memory time series ([`SeriesCollector`]), bytes: 2 GB of `f64` samples (all 44
/// columns together: 5.68 M samples; at every step of 1 ms, 95 simulated minutes, 114 km at
/// 72 km/h). A longer history is refused before the drive starts; decimate it
/// (`record_rate_hz`) or stream it to a file (`ridesim drive --timeseries`), which has no
/// such bound.
pub const MAX_SERIES_BYTES: u64 = 2_000_000_000;

/// Keeps the time history of a drive in memory, one vector per column of [`columns`] (for the
/// Python package and other programs that want arrays rather than a file), at most
/// [`MAX_SERIES_BYTES`].
pub struct SeriesCollector {
    rows: RowBuilder,
    data: Vec<Vec<f64>>,
    /// Most rows accepted ([`MAX_SERIES_BYTES`]).
    max_rows: usize,
}

impl SeriesCollector {
    /// Collects a drive with time step `dt_s`, every step or, with `rate_hz`, at that rate. The
    /// columns grow as the drive runs; a drive that would exceed [`MAX_SERIES_BYTES`] fails at
    /// that point. Prefer [`SeriesCollector::for_drive`], which refuses it before any work and
    /// allocates the columns once, at their final size.
    ///
    /// # Errors
    /// A bad rate (named `record_rate_hz`, with its unit).
    pub fn new(dt_s: f64, rate_hz: Option<f64>) -> SimResult<SeriesCollector> {
        let rate = match rate_hz {
            Some(r) => check_rate("record_rate_hz", r, dt_s)?,
            None => 1.0 / dt_s,
        };
        let n = columns().len();
        Ok(SeriesCollector {
            rows: RowBuilder::new(dt_s, rate),
            data: vec![Vec::new(); n],
            max_rows: (MAX_SERIES_BYTES / (8 * n as u64)) as usize,
        })
    }

    /// Collects `drive` (every step, or at `rate_hz`), refusing up front a series larger than
    /// [`MAX_SERIES_BYTES`] with a one-line error naming the samples, the bytes and the limit.
    /// The columns are allocated once at their final length: no growth, so the memory peak is
    /// the series itself.
    ///
    /// # Errors
    /// A bad rate (`record_rate_hz`); a series beyond [`MAX_SERIES_BYTES`].
    pub fn for_drive(drive: &crate::Drive, rate_hz: Option<f64>) -> SimResult<SeriesCollector> {
        let dt_s = drive.settings.dt_s;
        let mut c = SeriesCollector::new(dt_s, rate_hz)?;
        let rows = Self::rows_of(drive.steps, dt_s, rate_hz.unwrap_or(1.0 / dt_s));
        let n = c.data.len() as u64;
        let bytes = rows.saturating_mul(8 * n);
        if bytes > MAX_SERIES_BYTES {
            let duration_s = drive.steps as f64 * dt_s;
            let max_rate_hz = MAX_SERIES_BYTES as f64 / (8 * n) as f64 / duration_s;
            return Err(SimError::Inconsistent(format!(
                "the time series would hold {rows} samples × {n} columns = {bytes} bytes ({:.2} GB), more than the {MAX_SERIES_BYTES} bytes ({} GB) an in-memory series may take: decimate it (record_rate_hz <= {} Hz), shorten the drive, or leave the series out",
                bytes as f64 * 1e-9,
                MAX_SERIES_BYTES as f64 * 1e-9,
                fmt_value((max_rate_hz * 1000.0).floor() / 1000.0),
            )));
        }
        for col in &mut c.data {
            col.reserve_exact(rows as usize);
        }
        Ok(c)
    }

    /// The rows a drive of `steps` steps after step 0 keeps at `rate_hz` (as [`Decimator`]
    /// keeps them: one per tick of the rate, at most one per step).
    fn rows_of(steps: u64, dt_s: f64, rate_hz: f64) -> u64 {
        let last_tick = (steps as f64 * (dt_s * rate_hz) + 1e-9).floor();
        (last_tick as u64).min(steps) + 1
    }

    /// Rows collected so far.
    pub fn rows(&self) -> usize {
        self.data.first().map_or(0, Vec::len)
    }

    /// The columns, named as in [`columns`], in that order.
    pub fn into_columns(self) -> Vec<(String, Vec<f64>)> {
        columns().into_iter().zip(self.data).collect()
    }
}

impl Observer for SeriesCollector {
    fn observe(&mut self, s: &StepSample) -> Result<Flow, ObserverError> {
        if let Some(row) = self.rows.build(s)? {
            if self.data[0].len() >= self.max_rows {
                return Err(format!(
                    "time series: more than {} samples ({} bytes, the limit of an in-memory series)",
                    self.max_rows,
                    fmt_value(MAX_SERIES_BYTES as f64)
                )
                .into());
            }
            for (col, v) in self.data.iter_mut().zip(row) {
                col.push(*v);
            }
        }
        Ok(Flow::Continue)
    }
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
            rows: RowBuilder::new(dt_s, rate),
            written: 0,
            failure: None,
            path: path.to_path_buf(),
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
        let path = self.path;
        let sink = self.csv.into_inner().map_err(|e| {
            let err = e.error();
            write_err(&path, std::io::Error::new(err.kind(), err.to_string()))
        })?;
        match sink {
            Sink::File(file) => file.commit(),
            Sink::Stream(mut w) => w.flush().map_err(|e| write_err(&path, e)),
        }
    }
}

/// A write error of the time series, naming where it goes (`--timeseries FILE`).
fn write_err(path: &Path, e: std::io::Error) -> SimError {
    SimError::io(
        format!("cannot write the time series to {}", path.display()),
        e,
    )
}

fn csv_err(path: &Path, e: csv::Error) -> SimError {
    let text = e.to_string();
    let io = match e.into_kind() {
        csv::ErrorKind::Io(io) => io,
        _ => std::io::Error::other(text),
    };
    write_err(path, io)
}

impl Observer for TimeseriesWriter {
    fn observe(&mut self, s: &StepSample) -> Result<Flow, ObserverError> {
        let Some(row) = self.rows.build(s)? else {
            return Ok(Flow::Continue);
        };
        if let Err(e) = self.csv.serialize(row) {
            let text = e.to_string();
            self.failure = Some(match e.into_kind() {
                csv::ErrorKind::Io(io) => write_err(&self.path, io),
                _ => SimError::Format {
                    what: format!("the time series {}", self.path.display()),
                    message: text.clone(),
                },
            });
            return Err(text.into());
        }
        self.written += 1;
        Ok(Flow::Continue)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Case, Drive, DriveLength, DriveSettings, RoadSource};
    use ridesim_road::Iso8608Class;

    fn drive(length: DriveLength) -> Drive {
        Drive::new(
            Case::paper_scenario(1).unwrap(),
            RoadSource::class(Iso8608Class::C),
            72.0,
            length,
            &DriveSettings::default(),
        )
        .unwrap()
    }

    #[test]
    fn a_series_is_allocated_once_at_its_final_length() {
        let d = drive(DriveLength::Meters(100.0));
        let profile = d.profile().unwrap();
        for rate in [None, Some(100.0), Some(333.0)] {
            let mut c = SeriesCollector::for_drive(&d, rate).unwrap();
            let reserved = c.data[0].capacity();
            d.run(&profile, &mut c, None).unwrap();
            assert_eq!(c.rows(), reserved, "{rate:?}");
            assert_eq!(c.data[0].capacity(), reserved, "never grown ({rate:?})");
        }
    }

    #[test]
    fn a_series_beyond_the_bound_is_refused_up_front() {
        // 200 km at 72 km/h, every step: 10^7 samples × 44 columns = 3.5 GB.
        let d = drive(DriveLength::Meters(200_000.0));
        let e = SeriesCollector::for_drive(&d, None)
            .err()
            .unwrap()
            .to_string();
        assert!(
            e.contains("10000001 samples × 44 columns = 3520000352 bytes")
                && e.contains("2000000000 bytes")
                && e.contains("record_rate_hz <= 568.1"),
            "{e}"
        );
        assert!(!e.contains('\n'));
        // Decimated to the suggested rate it fits.
        assert!(SeriesCollector::for_drive(&d, Some(568.0)).is_ok());
    }
}
