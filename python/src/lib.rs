//! Python bindings of ridesim (the `ridesim._native` extension module, built by maturin as an
//! abi3 wheel). Every call goes through the `ridesim-sim` library, exactly as the command line
//! does; the pure-Python package `ridesim` (python/ridesim/__init__.py) wraps these functions,
//! turning the little-endian `f64` byte columns returned here into NumPy arrays.
//!
//! Errors of the library (a negative mass, an unknown road class, an unwritable path, ...)
//! become `ridesim.RidesimError` (a `ValueError`) with the library's one-line message, shown as
//! the command line shows it ([`ridesim_sim::output::one_line`]: numbers readable, one line).
//!
//! Long calls (a drive, a road, a sweep) run on a worker thread with the GIL released while the
//! calling thread looks for signals every 20 ms: Ctrl-C cancels the work through the library's
//! `CancelToken` (the one the command line's signal handler uses) and the call raises
//! `KeyboardInterrupt` within milliseconds, leaving no file behind (`interruptible`).

use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::panic::PanicException;
use pyo3::prelude::*;
use pyo3::types::{PyByteArray, PyDict, PyList};
use ridesim_model::ModelOptions;
use ridesim_record::{SignalEncoding, decode_message, schema_text};
use ridesim_road::{AnalysisOptions, CoherenceModel, Iso8608Class, analyze, generate};
use ridesim_sim::spectra::PsdCollector;
use ridesim_sim::study::{Study, StudyCase, StudyOptions, StudyRoad, metrics};
use ridesim_sim::{
    CancelToken, Drive, DriveLength, DriveSettings, McapRecording, Observers, RecordingOptions,
    RoadOverrides, RoadSource, SeriesCollector, SimError, SimResult, select_cases, select_models,
};
use ridesim_solver::{Contact, Observer, Scheme};
use serde_json::Value;
use std::collections::BTreeMap;
use std::panic::AssertUnwindSafe;
use std::path::PathBuf;
use std::sync::{Arc, Condvar, Mutex, PoisonError};
use std::time::Duration;

create_exception!(
    ridesim,
    RidesimError,
    PyValueError,
    "A ridesim input or run error, with the library's one-line message (field, value, unit)."
);

/// A `RidesimError` with `e`'s message on one line, numbers readable.
fn err(e: impl std::fmt::Display) -> PyErr {
    RidesimError::new_err(ridesim_sim::output::one_line(&e.to_string()))
}

/// A library error as a `RidesimError`; the library's front-end neutral refusal to replace an
/// output says how to ask for it in Python's terms.
fn sim_err(e: SimError) -> PyErr {
    let mut msg = ridesim_sim::output::one_line(&e.to_string());
    if e.refuses_replacing() {
        msg.push_str(" (pass overwrite=True to replace it)");
    }
    RidesimError::new_err(msg)
}

/// How often a call waiting for its work looks for a signal (Ctrl-C).
const SIGNAL_POLL: Duration = Duration::from_millis(20);

/// How long an interrupted call waits for its work to stop before it raises all the same.
const CANCEL_GRACE: Duration = Duration::from_millis(200);

/// What a worker hands back: its result, or its panic.
type Handed<T> = Mutex<Option<std::thread::Result<SimResult<T>>>>;

/// Runs `work` on a worker thread with the GIL released, while the calling thread looks for
/// signals every [`SIGNAL_POLL`] (`Python::check_signals`: on the main thread, a pending Ctrl-C
/// runs Python's SIGINT handler, which raises `KeyboardInterrupt`; on other threads it does
/// nothing, as Python delivers signals to the main thread only).
///
/// When a signal handler raises, the work's [`CancelToken`] is cancelled and the handler's
/// exception is raised, whatever the work returns. Drives look at the token every few thousand
/// steps and studies before each run as well, so the work has stopped within milliseconds, and
/// what it made is dropped unfinished (its temporary files removed, no output installed). A
/// phase that cannot stop (generating a very long road) is given [`CANCEL_GRACE`] and then left
/// to finish in the background: it looks at the token before it creates anything, and then
/// drops what it made. At interpreter exit [`remove_temporaries`] removes whatever such a
/// worker may still hold.
fn interruptible<T: Send + 'static>(
    py: Python<'_>,
    work: impl FnOnce(&CancelToken) -> SimResult<T> + Send + 'static,
) -> PyResult<T> {
    let token = CancelToken::new();
    let handed: Arc<(Handed<T>, Condvar)> = Arc::new((Mutex::new(None), Condvar::new()));
    {
        let (token, handed) = (token.clone(), handed.clone());
        std::thread::Builder::new()
            .name("ridesim-worker".into())
            .spawn(move || {
                let result = std::panic::catch_unwind(AssertUnwindSafe(|| work(&token)));
                *handed.0.lock().unwrap_or_else(PoisonError::into_inner) = Some(result);
                handed.1.notify_all();
            })
            .map_err(|e| err(format!("cannot start a worker thread: {e}")))?;
    }
    let wait = |timeout: Duration| {
        py.detach(|| {
            let guard = handed.0.lock().unwrap_or_else(PoisonError::into_inner);
            let (mut guard, _) = handed
                .1
                .wait_timeout_while(guard, timeout, |r| r.is_none())
                .unwrap_or_else(PoisonError::into_inner);
            guard.take()
        })
    };
    loop {
        if let Some(result) = wait(SIGNAL_POLL) {
            return match result {
                Ok(r) => r.map_err(sim_err),
                Err(panic) => {
                    let what = panic
                        .downcast_ref::<&str>()
                        .map(|s| s.to_string())
                        .or_else(|| panic.downcast_ref::<String>().cloned())
                        .unwrap_or_default();
                    Err(PanicException::new_err(format!(
                        "ridesim: internal error (a panic): {what}"
                    )))
                }
            };
        }
        if let Err(e) = py.check_signals() {
            token.cancel();
            // The work's result, if it comes within the grace, is dropped here (and else by
            // the worker itself): an interrupted call returns nothing.
            drop(wait(CANCEL_GRACE));
            return Err(e);
        }
    }
}

/// Removes every temporary file ridesim registered in this process (an interrupted call's
/// worker still winding down) and refuses new ones: called at interpreter exit.
#[pyfunction]
fn remove_temporaries() -> usize {
    ridesim_sim::remove_all_temporaries()
}

/// JSON as Python objects (dicts, lists, floats, ints, strings, None).
fn to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                i.into_pyobject(py)?.into_any()
            } else if let Some(u) = n.as_u64() {
                u.into_pyobject(py)?.into_any()
            } else {
                n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any()
            }
        }
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(a) => {
            let list = PyList::empty(py);
            for x in a {
                list.append(to_py(py, x)?)?;
            }
            list.into_any()
        }
        Value::Object(m) => {
            let d = PyDict::new(py);
            for (k, x) in m {
                d.set_item(k, to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// A column of floats as a `bytearray` of little-endian `f64`, written in place (no
/// intermediate copy). The Python side views it as a writable NumPy array without copying
/// (`numpy.frombuffer(..., "<f8")` on a mutable buffer), so a column costs its size once.
fn f64_bytes<'py>(py: Python<'py>, v: &[f64]) -> PyResult<Bound<'py, PyByteArray>> {
    // A failed allocation is Python's MemoryError.
    PyByteArray::new_with(py, 8 * v.len(), |b| {
        for (chunk, x) in b.chunks_exact_mut(8).zip(v) {
            chunk.copy_from_slice(&x.to_le_bytes());
        }
        Ok(())
    })
}

fn road_class(text: &str) -> PyResult<Iso8608Class> {
    text.parse::<Iso8608Class>().map_err(err)
}

/// The road: a file, or an ISO class (C when neither is given), with the overrides applied.
fn road_source(
    road: Option<PathBuf>,
    class: Option<&str>,
    overrides: &RoadOverrides,
) -> PyResult<RoadSource> {
    overrides.check().map_err(err)?;
    let base = match (road, class) {
        (Some(_), Some(_)) => {
            return Err(err(
                "road and road_class are mutually exclusive (a road file carries its roughness)",
            ));
        }
        (Some(p), None) => RoadSource::from_file(&p, None).map_err(err)?,
        (None, c) => RoadSource::class(road_class(c.unwrap_or("C"))?),
    };
    base.with_overrides(overrides).map_err(err)
}

fn settings(integrator: &str, dt_s: f64, contact: &str, settle_s: f64) -> PyResult<DriveSettings> {
    let d = DriveSettings::default();
    Ok(DriveSettings {
        scheme: match integrator {
            "newmark" => d.scheme,
            "rk4" => Scheme::Rk4,
            other => {
                return Err(err(format!(
                    "integrator must be newmark or rk4, got `{other}`"
                )));
            }
        },
        dt_s,
        contact: match contact {
            "unilateral" => Contact::Unilateral,
            "linear" => Contact::Linear,
            other => {
                return Err(err(format!(
                    "contact must be unilateral or linear, got `{other}`"
                )));
            }
        },
        settle_s,
        model: ModelOptions::with_tire_damping(true),
    })
}

/// The model rung named `model` (a ladder rung or a rung JSON file).
fn rung(model: &str) -> PyResult<ridesim_sim::ladder::ModelRung> {
    select_models(&[model.to_string()])
        .map_err(err)?
        .into_iter()
        .next()
        .ok_or_else(|| err("no model selected"))
}

/// Natural frequencies, damping ratios and mode shapes of the paper's scenarios (all 12 by
/// default) or of a vehicle file, with a model rung's tire damping.
#[pyfunction]
#[pyo3(signature = (*, scenarios=None, vehicle=None, tires=None, model="paper"))]
fn modes<'py>(
    py: Python<'py>,
    scenarios: Option<Vec<i64>>,
    vehicle: Option<PathBuf>,
    tires: Option<String>,
    model: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let cases = select_cases(
        &scenarios.unwrap_or_default(),
        vehicle.as_deref(),
        tires.as_deref(),
        true,
    )
    .map_err(err)?;
    let rung = rung(model)?;
    let result = ridesim_sim::modal::analyse(&cases, rung.model_options()).map_err(err)?;
    to_py(py, &serde_json::to_value(&result).map_err(err)?)
}

/// An ISO 8608 two-track road profile (generated from a class or a spec file, or read from a
/// CSV/OpenCRG profile) and its analysis (PSD fit, class, IRI, coherence).
#[pyfunction]
#[pyo3(signature = (*, road_class=None, road=None, length_m=None, seed=None, dx_m=None,
    n_max_cycles_per_m=None, coherence=None, track_m=None, analyze_profile=true))]
#[allow(clippy::too_many_arguments)]
fn road<'py>(
    py: Python<'py>,
    road_class: Option<&str>,
    road: Option<PathBuf>,
    length_m: Option<f64>,
    seed: Option<u64>,
    dx_m: Option<f64>,
    n_max_cycles_per_m: Option<f64>,
    coherence: Option<&str>,
    track_m: Option<f64>,
    analyze_profile: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let overrides = RoadOverrides {
        length_m,
        seed,
        dx_m,
        n_max_cycles_per_m,
        coherence: coherence
            .map(str::parse::<CoherenceModel>)
            .transpose()
            .map_err(err)?,
        ..RoadOverrides::default()
    };
    let track_m = track_m.unwrap_or_else(|| {
        let v = ridesim_model::paper_vehicle();
        0.5 * (v.front_track_m + v.rear_track_m)
    });
    if !(track_m.is_finite() && track_m > 0.0) {
        return Err(err(format!(
            "track_m must be > 0 m, got {} m",
            ridesim_sim::output::fmt_value(track_m)
        )));
    }
    let source = road_source(road, road_class, &overrides)?;
    let out = PyDict::new(py);
    match &source {
        RoadSource::Generator { spec, .. } => out.set_item(
            "spec",
            to_py(py, &serde_json::to_value(spec).map_err(err)?)?,
        )?,
        RoadSource::Profile(p) => out.set_item("spec", to_py(py, &p.to_json())?)?,
    }
    let (profile, analysis) = interruptible(py, move |cancel| {
        let profile = match &source {
            RoadSource::Generator { spec, .. } => std::sync::Arc::new(generate(spec, track_m)?),
            RoadSource::Profile(p) => p.profile.clone(),
        };
        if cancel.is_cancelled() {
            return Err(SimError::Cancelled);
        }
        let analysis = analyze_profile
            .then(|| analyze(&profile, &AnalysisOptions::default()))
            .transpose()?;
        Ok((profile, analysis))
    })?;
    let x: Vec<f64> = (0..profile.left_m.len())
        .map(|i| i as f64 * profile.dx_m)
        .collect();
    out.set_item("dx_m", profile.dx_m)?;
    out.set_item("x_m", f64_bytes(py, &x)?)?;
    drop(x);
    out.set_item("left_m", f64_bytes(py, &profile.left_m)?)?;
    out.set_item("right_m", f64_bytes(py, &profile.right_m)?)?;
    if let Some(a) = analysis {
        let mut v = serde_json::to_value(&a).map_err(err)?;
        if let Some(m) = v.as_object_mut() {
            m.remove("psd");
        }
        out.set_item("analysis", to_py(py, &v)?)?;
        let psd = PyDict::new(py);
        psd.set_item("n_cycles_per_m", f64_bytes(py, &a.psd.n_cycles_per_m)?)?;
        psd.set_item("left_m3", f64_bytes(py, &a.psd.left_m3)?)?;
        psd.set_item("right_m3", f64_bytes(py, &a.psd.right_m3)?)?;
        out.set_item("psd", psd)?;
    }
    Ok(out)
}

/// One drive: the summary (as `ridesim drive --summary-json` writes it), optionally the
/// spectral expectation, and the time history (the `--timeseries` columns) as `bytearray`
/// columns, at most `ridesim_sim::timeseries::MAX_SERIES_BYTES` (refused before the drive).
#[pyfunction]
#[pyo3(signature = (*, road_class=None, speed_kmh=72.0, scenario=None, vehicle=None, tires=None,
    road=None, length_m=None, duration_s=None, seed=None, model="paper", integrator="newmark",
    dt_s=0.001, contact="unilateral", settle_s=ridesim_solver::DEFAULT_SETTLING_S,
    spectral=true, series=true, record_rate_hz=None, mcap=None, overwrite=false, psd=false,
    psd_segment_s=ridesim_sim::spectra::DEFAULT_PSD_SEGMENT_S, mcap_encoding="cdr"))]
#[allow(clippy::too_many_arguments)]
fn drive<'py>(
    py: Python<'py>,
    road_class: Option<&str>,
    speed_kmh: f64,
    scenario: Option<i64>,
    vehicle: Option<PathBuf>,
    tires: Option<String>,
    road: Option<PathBuf>,
    length_m: Option<f64>,
    duration_s: Option<f64>,
    seed: Option<u64>,
    model: &str,
    integrator: &str,
    dt_s: f64,
    contact: &str,
    settle_s: f64,
    spectral: bool,
    series: bool,
    record_rate_hz: Option<f64>,
    mcap: Option<PathBuf>,
    overwrite: bool,
    psd: bool,
    psd_segment_s: f64,
    mcap_encoding: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let signal_encoding: SignalEncoding = mcap_encoding
        .parse()
        .map_err(|e| err(format!("mcap_encoding {e}")))?;
    let case = select_cases(
        &scenario.into_iter().collect::<Vec<_>>(),
        vehicle.as_deref(),
        tires.as_deref(),
        false,
    )
    .map_err(err)?
    .into_iter()
    .next()
    .ok_or_else(|| err("no case selected"))?;
    let length = match (length_m, duration_s) {
        (Some(_), Some(_)) => {
            return Err(err("length_m and duration_s are mutually exclusive"));
        }
        (Some(l), None) => DriveLength::Meters(l),
        (None, Some(t)) => DriveLength::Seconds(t),
        (None, None) => DriveLength::Default,
    };
    let overrides = RoadOverrides {
        seed,
        ..RoadOverrides::default()
    };
    let source = road_source(road, road_class, &overrides)?;
    let rung = rung(model)?;
    let settings = settings(integrator, dt_s, contact, settle_s)?;
    let drive =
        Drive::with_model(case, source, speed_kmh, length, &settings, &rung).map_err(sim_err)?;
    if let Some(p) = &mcap {
        ridesim_sim::output::check_output_folder(p).map_err(sim_err)?;
    }
    // Checked even when nothing uses it (no series, no recording): a NaN is refused, not ignored.
    if let Some(r) = record_rate_hz {
        ridesim_sim::record::check_rate("record_rate_hz", r, drive.settings.dt_s)
            .map_err(sim_err)?;
    }
    // Sized up front: a series beyond the library's bound is refused before any work.
    let mut collector = if series {
        Some(SeriesCollector::for_drive(&drive, record_rate_hz).map_err(sim_err)?)
    } else {
        None
    };
    if psd {
        ridesim_sim::spectra::check_psd_segment(psd_segment_s).map_err(sim_err)?;
    }
    let mut psd_collector = psd.then(|| PsdCollector::new(&drive));
    let (json, columns, psd_columns) = interruptible(py, move |cancel| {
        let profile = drive.profile()?;
        if cancel.is_cancelled() {
            return Err(SimError::Cancelled);
        }
        let mut recorder = mcap
            .as_ref()
            .map(|p| {
                let options = RecordingOptions {
                    path: p.clone(),
                    record_rate_hz,
                    scene_rate_hz: None,
                    overwrite,
                    max_bytes: None,
                    signal_encoding,
                };
                McapRecording::start(&options, &drive, &profile, Some(cancel))
            })
            .transpose()?;
        let outcome = {
            let mut all = Observers(Vec::<&mut dyn Observer>::new());
            if let Some(c) = collector.as_mut() {
                all.0.push(c);
            }
            if let Some(r) = recorder.as_mut() {
                all.0.push(r);
            }
            if let Some(p) = psd_collector.as_mut() {
                all.0.push(p);
            }
            drive.run(&profile, &mut all, Some(cancel))
        };
        let outcome = match outcome {
            Ok(o) => o,
            Err(e) => {
                if let Some(f) = recorder.as_mut().and_then(McapRecording::take_failure) {
                    return Err(SimError::from(f));
                }
                return Err(e);
            }
        };
        // Interrupted: nothing is finished (the recorder's temporary file goes with it).
        if cancel.is_cancelled() {
            return Err(SimError::Cancelled);
        }
        let expected = if spectral { drive.spectral() } else { None };
        let json = drive.summary_json(&outcome, expected.as_ref());
        if let Some(r) = recorder {
            // Interrupted during the spectral solution: the recording is not installed either.
            if cancel.is_cancelled() {
                return Err(SimError::Cancelled);
            }
            r.finish(&json)?;
        }
        let psd_columns = psd_collector
            .as_ref()
            .map(|c| ridesim_sim::spectra::drive_psd(&drive, c, psd_segment_s))
            .transpose()?;
        Ok((
            json,
            collector.map(SeriesCollector::into_columns),
            psd_columns,
        ))
    })?;
    let out = to_py(py, &json)?.cast_into::<PyDict>()?;
    // Each column is freed as soon as its bytearray holds it: the memory peak is the series
    // plus one column, not twice the series.
    for (key, columns) in [("series", columns), ("psd", psd_columns)] {
        if let Some(columns) = columns {
            let s = PyDict::new(py);
            for (name, values) in columns {
                s.set_item(name, f64_bytes(py, &values)?)?;
            }
            out.set_item(key, s)?;
        }
    }
    Ok(out)
}

/// The transfer functions road → tire load and road → body acceleration of each case
/// (`ridesim modes --frf`): per case its `scenario` and the columns of
/// `ridesim_sim::spectra::frf_columns` (magnitude and phase per output and road input).
#[pyfunction]
#[pyo3(signature = (*, scenarios=None, vehicle=None, tires=None, model="paper", f_min_hz=0.1,
    f_max_hz=50.0, points=400))]
#[allow(clippy::too_many_arguments)]
fn frf<'py>(
    py: Python<'py>,
    scenarios: Option<Vec<i64>>,
    vehicle: Option<PathBuf>,
    tires: Option<String>,
    model: &str,
    f_min_hz: f64,
    f_max_hz: f64,
    points: usize,
) -> PyResult<Bound<'py, PyList>> {
    let cases = select_cases(
        &scenarios.unwrap_or_default(),
        vehicle.as_deref(),
        tires.as_deref(),
        true,
    )
    .map_err(err)?;
    let rung = rung(model)?;
    let f_hz = ridesim_sim::spectra::log_grid(f_min_hz, f_max_hz, points).map_err(err)?;
    let out = PyList::empty(py);
    for c in &cases {
        let m = ridesim_model::Model::new(&c.vehicle, rung.model_options()).map_err(err)?;
        let d = PyDict::new(py);
        d.set_item("scenario", c.scenario)?;
        d.set_item("name", &c.name)?;
        let cols = PyDict::new(py);
        for (name, values) in ridesim_sim::spectra::frf_columns(&m, &f_hz) {
            cols.set_item(name, f64_bytes(py, &values)?)?;
        }
        d.set_item("columns", cols)?;
        out.append(d)?;
    }
    Ok(out)
}

/// The tire-set sweep (`ridesim compare`): every model rung × tire set × ISO class × speed ×
/// seed on common random numbers. Returns one flat dict per run (or per aggregate with
/// `aggregate=True`: means and `<metric>_ci95` over the seeds), the rows of summary.csv.
#[pyfunction]
#[pyo3(signature = (*, models=None, scenarios=None, classes=None, speeds_kmh=None, seeds=None,
    length_m=None, aggregate=false, serial=false))]
#[allow(clippy::too_many_arguments)]
fn compare<'py>(
    py: Python<'py>,
    models: Option<Vec<String>>,
    scenarios: Option<Vec<i64>>,
    classes: Option<Vec<String>>,
    speeds_kmh: Option<Vec<f64>>,
    seeds: Option<Vec<u64>>,
    length_m: Option<f64>,
    aggregate: bool,
    serial: bool,
) -> PyResult<Bound<'py, PyList>> {
    let mut study = Study::paper_default();
    if let Some(m) = models {
        study.models = select_models(&m).map_err(err)?;
    }
    if let Some(s) = scenarios {
        study.cases = select_cases(&s, None, None, true)
            .map_err(err)?
            .into_iter()
            .map(|c| StudyCase {
                label: format!("S{}", c.scenario.unwrap_or(0)),
                case: c,
            })
            .collect();
    }
    if let Some(c) = classes {
        study.roads = c
            .iter()
            .map(|c| road_class(c).map(StudyRoad::class))
            .collect::<PyResult<_>>()?;
    }
    if let Some(v) = speeds_kmh {
        study.speeds_kmh = v;
    }
    if let Some(s) = seeds {
        study.seeds = s;
    }
    if let Some(l) = length_m {
        study.length_m = l;
    }
    // The library's checks (empty lists, a repeated model, speed, seed, scenario or class,
    // the run limit) before any work, as on the command line.
    study.check().map_err(sim_err)?;
    let result = interruptible(py, move |cancel| {
        study.run(&StudyOptions {
            serial,
            cancel: Some(cancel),
            ..StudyOptions::default()
        })
    })?;
    let rows = PyList::empty(py);
    if aggregate {
        for a in &result.aggregates {
            let d = PyDict::new(py);
            d.set_item("model", &a.model)?;
            d.set_item("tire_set", &a.tire_set)?;
            d.set_item("scenario", a.scenario)?;
            d.set_item("road", &a.road)?;
            d.set_item("speed_kmh", a.speed_kmh)?;
            d.set_item("seeds", a.seeds)?;
            d.set_item("flags", a.flags.join(" "))?;
            for (k, v) in &a.mean {
                d.set_item(k, v)?;
            }
            for (k, v) in &a.ci95 {
                d.set_item(format!("{k}_ci95"), v)?;
            }
            rows.append(d)?;
        }
    } else {
        for r in &result.runs {
            let d = PyDict::new(py);
            d.set_item("model", &r.model)?;
            d.set_item("tire_set", &r.tire_set)?;
            d.set_item("scenario", r.scenario)?;
            d.set_item("front_tire", &r.front_tire)?;
            d.set_item("rear_tire", &r.rear_tire)?;
            d.set_item("road", &r.road)?;
            d.set_item("speed_kmh", r.speed_kmh)?;
            d.set_item("seed", r.seed)?;
            d.set_item("road_digest", &r.road_digest)?;
            d.set_item("flags", r.flags.join(" "))?;
            for (k, v) in metrics(r) {
                d.set_item(k, v)?;
            }
            rows.append(d)?;
        }
    }
    Ok(rows)
}

/// Every numeric or boolean leaf of a JSON message, in document order, keyed by its dotted path.
fn leaves(prefix: &str, v: &Value, out: &mut Vec<(String, f64)>) {
    match v {
        Value::Number(n) => out.push((prefix.to_string(), n.as_f64().unwrap_or(f64::NAN))),
        Value::Bool(b) => out.push((prefix.to_string(), if *b { 1.0 } else { 0.0 })),
        Value::Object(m) => {
            for (k, x) in m {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                leaves(&p, x, out);
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                leaves(&format!("{prefix}.{i}"), x, out);
            }
        }
        _ => {}
    }
}

/// The leaf values of a message in document order, and a hash of its shape (keys, array
/// lengths, leaf kinds), without building the paths: messages of one topic share a shape, so
/// their paths are built once ([`leaves`]) and reused while the shape hash matches.
fn leaf_values(v: &Value, values: &mut Vec<f64>, shape: &mut u64) {
    fn mix_into(shape: &mut u64, x: u64) {
        *shape = (*shape ^ x).wrapping_mul(0x0000_0100_0000_01b3);
    }
    match v {
        Value::Number(n) => {
            mix_into(shape, 1);
            values.push(n.as_f64().unwrap_or(f64::NAN));
        }
        Value::Bool(b) => {
            mix_into(shape, 2);
            values.push(if *b { 1.0 } else { 0.0 });
        }
        Value::Object(m) => {
            mix_into(shape, 3);
            for (k, x) in m {
                for byte in k.bytes() {
                    mix_into(shape, u64::from(byte));
                }
                mix_into(shape, 4);
                leaf_values(x, values, shape);
            }
            mix_into(shape, 5);
        }
        Value::Array(a) => {
            mix_into(shape, 6 + ((a.len() as u64) << 8));
            for x in a {
                leaf_values(x, values, shape);
            }
        }
        _ => mix_into(shape, 7),
    }
}

/// Every topic of an MCAP file, sorted: from its summary's channels, or (a file without a
/// summary) from the channels of its messages.
fn file_topics(bytes: &[u8]) -> Vec<String> {
    let mut topics = std::collections::BTreeSet::new();
    match mcap::Summary::read(bytes) {
        Ok(Some(summary)) => {
            topics.extend(summary.channels.values().map(|c| c.topic.clone()));
        }
        _ => {
            if let Ok(stream) = mcap::MessageStream::new(bytes) {
                topics.extend(
                    stream
                        .map_while(Result::ok)
                        .map(|m| m.channel.topic.clone()),
                );
            }
        }
    }
    topics.into_iter().collect()
}

/// The signals of a ridesim MCAP file as columns: per topic (all JSON and CDR topics but the
/// 3D scene by default, or those named), `log_time_s` (from the first message of the file) and
/// every numeric or boolean field by its dotted path; a field missing from a message is NaN.
/// The file is held in memory: at most `ridesim_record::MAX_IN_MEMORY_BYTES` (4 GiB), and it
/// must start with the MCAP magic (checked before the rest is read).
#[pyfunction]
#[pyo3(signature = (path, *, topics=None))]
fn read_mcap<'py>(
    py: Python<'py>,
    path: PathBuf,
    topics: Option<Vec<String>>,
) -> PyResult<Bound<'py, PyDict>> {
    type Columns = BTreeMap<String, (Vec<f64>, BTreeMap<String, Vec<f64>>)>;
    let read = || -> Result<Columns, String> {
        // Bounded before anything large is allocated: the MCAP magic is checked first (so
        // `/dev/zero` or a sparse file of zeros is refused at once), at most
        // MAX_IN_MEMORY_BYTES (4 GiB) are read, a directory is refused.
        let bytes = ridesim_record::read_mcap_bytes(&path, ridesim_record::MAX_IN_MEMORY_BYTES)
            .map_err(|e| e.to_string())?;
        let stream = mcap::MessageStream::new(&bytes)
            .map_err(|e| format!("{} is not a readable MCAP file: {e}", path.display()))?;
        let mut by_topic: Columns = BTreeMap::new();
        // Per topic: the shape hash of its last message and the column of each leaf.
        let mut shapes: BTreeMap<String, (u64, Vec<String>)> = BTreeMap::new();
        let mut t0: Option<u64> = None;
        let mut values = Vec::new();
        let mut named = Vec::new();
        for m in stream {
            let m = m.map_err(|e| format!("{}: {e}", path.display()))?;
            let topic = &m.channel.topic;
            let wanted = match &topics {
                Some(list) => list.iter().any(|t| t == topic),
                None => topic != "/scene",
            };
            let encoding = m.channel.message_encoding.as_str();
            let schema = m.channel.schema.as_ref().map_or("", |s| s.name.as_str());
            // JSON, and ridesim's own CDR schemas (other topics of a merged file are left out
            // unless asked for by name, when their encoding is an error).
            let readable = encoding == "json" || schema_text(schema).is_some();
            if !wanted || !(readable || topics.is_some()) {
                continue;
            }
            let t0 = *t0.get_or_insert(m.log_time);
            let json: Value = decode_message(schema, encoding, &m.data)
                .map_err(|e| format!("{}: a message on {topic}: {e}", path.display()))?;
            values.clear();
            let mut shape = 0xcbf2_9ce4_8422_2325_u64;
            leaf_values(&json, &mut values, &mut shape);
            let known = shapes.entry(topic.clone()).or_insert((!shape, Vec::new()));
            if known.0 != shape {
                named.clear();
                leaves("", &json, &mut named);
                *known = (shape, named.drain(..).map(|(n, _)| n).collect());
            }
            let (times, cols) = by_topic.entry(topic.clone()).or_default();
            let row = times.len();
            times.push(m.log_time.saturating_sub(t0) as f64 * 1e-9);
            for (name, v) in known.1.iter().zip(&values) {
                match cols.get_mut(name) {
                    Some(col) => col.push(*v),
                    None => {
                        let mut col = vec![f64::NAN; row];
                        col.push(*v);
                        cols.insert(name.clone(), col);
                    }
                }
            }
            for col in cols.values_mut() {
                col.resize(row + 1, f64::NAN);
            }
        }
        if let Some(list) = &topics
            && let Some(missing) = list.iter().find(|t| !by_topic.contains_key(*t))
        {
            return Err(format!(
                "topic {missing} has no JSON or CDR messages in {} (topics: {})",
                path.display(),
                file_topics(&bytes).join(", ")
            ));
        }
        Ok(by_topic)
    };
    let by_topic = py.detach(read).map_err(err)?;
    let out = PyDict::new(py);
    for (topic, (times, cols)) in &by_topic {
        let d = PyDict::new(py);
        d.set_item("log_time_s", f64_bytes(py, times)?)?;
        for (name, values) in cols {
            d.set_item(name, f64_bytes(py, values)?)?;
        }
        out.set_item(topic, d)?;
    }
    Ok(out)
}

/// The names of the built-in model rungs, in ladder order.
#[pyfunction]
fn model_names() -> Vec<String> {
    ridesim_sim::ladder::builtin_models()
        .into_iter()
        .map(|m| m.name)
        .collect()
}

/// The extension module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("RidesimError", m.py().get_type::<RidesimError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(modes, m)?)?;
    m.add_function(wrap_pyfunction!(road, m)?)?;
    m.add_function(wrap_pyfunction!(drive, m)?)?;
    m.add_function(wrap_pyfunction!(compare, m)?)?;
    m.add_function(wrap_pyfunction!(read_mcap, m)?)?;
    m.add_function(wrap_pyfunction!(frf, m)?)?;
    m.add_function(wrap_pyfunction!(model_names, m)?)?;
    m.add_function(wrap_pyfunction!(remove_temporaries, m)?)?;
    Ok(())
}
