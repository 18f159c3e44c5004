//! Spectra of a drive and of the model: Welch PSDs of the simulated tire loads and body
//! accelerations beside the linear model's response PSDs on the same road spectrum
//! (`ridesim drive --psd`), and the transfer functions road → tire load and road → body
//! acceleration (`ridesim modes --frf`). Column names carry their units; both tables are written
//! as CSV by [`write_columns`].

use crate::drive::Drive;
use crate::error::{SimError, SimResult};
use crate::output::fmt_value;
use ridesim_model::{Dof, Model, Wheel};
use ridesim_road::welch_signal;
use ridesim_solver::{Flow, Observer, ObserverError, StepSample, WkFilter};
use std::f64::consts::PI;

/// Default Welch segment length, s (rounded down to a power of two of samples): 4.1 s at
/// dt = 1 ms, a 0.24 Hz resolution that resolves the body modes (1–2 Hz) and wheel hop (10–15 Hz).
pub const DEFAULT_PSD_SEGMENT_S: f64 = 4.096;

/// The signals of [`PsdCollector`], in column order, with their PSD units.
const SIGNALS: [(&str, &str); 8] = [
    ("tire_load_fl", "n2_per_hz"),
    ("tire_load_fr", "n2_per_hz"),
    ("tire_load_rl", "n2_per_hz"),
    ("tire_load_rr", "n2_per_hz"),
    ("heave_acc", "m2_s4_per_hz"),
    ("heave_acc_wk", "m2_s4_per_hz"),
    ("roll_acc", "rad2_s4_per_hz"),
    ("pitch_acc", "rad2_s4_per_hz"),
];

/// Keeps the evaluated part (after the settling time) of the signals whose spectra
/// [`drive_psd`] estimates: the four tire loads, the heave acceleration and its Wk-weighted
/// value (the filter runs from step 0), roll and pitch acceleration; 8 values per step.
pub struct PsdCollector {
    settle_steps: u64,
    wk: WkFilter,
    data: [Vec<f64>; 8],
}

impl PsdCollector {
    /// For `drive` (its time step and settling time).
    pub fn new(drive: &Drive) -> PsdCollector {
        let dt = drive.settings.dt_s;
        PsdCollector {
            settle_steps: (drive.settings.settle_s / dt).round() as u64,
            wk: WkFilter::new(dt),
            data: Default::default(),
        }
    }

    /// Samples kept so far.
    pub fn samples(&self) -> usize {
        self.data[0].len()
    }
}

impl Observer for PsdCollector {
    fn observe(&mut self, s: &StepSample) -> Result<Flow, ObserverError> {
        let wk = self.wk.filter(s.body.heave_acc_m_per_s2);
        if s.step < self.settle_steps {
            return Ok(Flow::Continue);
        }
        for w in Wheel::ALL {
            self.data[w.index()].push(s.wheels[w].tire_load_n);
        }
        self.data[4].push(s.body.heave_acc_m_per_s2);
        self.data[5].push(wk);
        self.data[6].push(s.body.roll_acc_rad_per_s2);
        self.data[7].push(s.body.pitch_acc_rad_per_s2);
        Ok(Flow::Continue)
    }
}

/// Checks a Welch segment length `segment_s` of [`drive_psd`] (before the drive, so that a bad
/// one is refused before any work).
///
/// # Errors
/// A length ≤ 0 s or not finite, named `psd_segment_s`.
pub fn check_psd_segment(segment_s: f64) -> SimResult<f64> {
    if segment_s.is_finite() && segment_s > 0.0 {
        Ok(segment_s)
    } else {
        Err(SimError::invalid(
            "psd_segment_s",
            format!(
                "must be > 0 s, got {} s",
                crate::output::fmt_value(segment_s)
            ),
        ))
    }
}

/// The PSD table of a drive: `f_hz`, then for each signal the Welch estimate of the simulation
/// (`tire_load_fl_n2_per_hz`, ..., `heave_acc_m2_s4_per_hz`, `heave_acc_wk_m2_s4_per_hz`,
/// `roll_acc_rad2_s4_per_hz`, `pitch_acc_rad2_s4_per_hz`) and the linear model's response PSD on
/// the drive's road spectrum beside it (the same name with `spectral_` in front; NaN for a
/// profile whose PSD could not be fitted). Welch: Hann window, 50 % overlap, segments of
/// `segment_s` (a power of two of samples), mean removed, one-sided; its sum × Δf is the
/// signal's variance.
///
/// # Errors
/// A segment that is not positive, or fewer than 64 evaluated samples.
pub fn drive_psd(
    drive: &Drive,
    collected: &PsdCollector,
    segment_s: f64,
) -> SimResult<Vec<(String, Vec<f64>)>> {
    check_psd_segment(segment_s)?;
    let dt = drive.settings.dt_s;
    let samples = ((segment_s / dt).floor() as usize).max(64);
    let mut cols: Vec<(String, Vec<f64>)> = Vec::new();
    let mut f_hz = Vec::new();
    let mut estimates = Vec::new();
    for (data, (name, unit)) in collected.data.iter().zip(SIGNALS) {
        let p = welch_signal(data, dt, samples).map_err(|e| {
            SimError::Inconsistent(format!(
                "the PSD of {name} needs a longer drive: {e} (evaluated samples after the {} s settling time)",
                drive.settings.settle_s
            ))
        })?;
        f_hz = p.f;
        estimates.push((format!("{name}_{unit}"), p.density));
    }
    let expected = drive.response_psd(&f_hz);
    cols.push(("f_hz".into(), f_hz.clone()));
    // Each simulated column, its spectral expectation beside it.
    for (i, (name, density)) in estimates.into_iter().enumerate() {
        let spectral = match &expected {
            Some(e) => match i {
                0..=3 => e.tire_load_n2_per_hz[Wheel::ALL[i]].clone(),
                4 => e.heave_acc_m2_s4_per_hz.clone(),
                5 => e.heave_acc_wk_m2_s4_per_hz.clone(),
                6 => e.roll_acc_rad2_s4_per_hz.clone(),
                _ => e.pitch_acc_rad2_s4_per_hz.clone(),
            },
            None => vec![f64::NAN; f_hz.len()],
        };
        let spectral_name = format!("spectral_{name}");
        cols.push((name, density));
        cols.push((spectral_name, spectral));
    }
    Ok(cols)
}

/// Most frequencies of a transfer-function grid ([`log_grid`]): 10 000, 25 times the default
/// 400 (1600 per decade over 0.1–50 Hz). Each costs one solve of the model per case and about
/// 1.1 kB per case (57 columns in memory and as CSV text): `ridesim modes --frf` for the 12
/// scenarios at the limit writes 128 MB of CSV in about 4 s (137 MB resident).
pub const MAX_FRF_POINTS: usize = 10_000;

/// `points` frequencies log-spaced from `f_min_hz` to `f_max_hz` (the grid of
/// [`frf_columns`]).
///
/// # Errors
/// [`SimError::Invalid`] naming `f_min_hz`, `f_max_hz` or `points` (the names of the Python
/// call; the command line renames them to its flags with [`SimError::with_option_names`]):
/// bounds that are not 0 < f_min < f_max, finite; fewer than 2 or more than
/// [`MAX_FRF_POINTS`] points, refused before anything is allocated.
pub fn log_grid(f_min_hz: f64, f_max_hz: f64, points: usize) -> SimResult<Vec<f64>> {
    if !(f_min_hz.is_finite() && f_min_hz > 0.0) {
        return Err(SimError::invalid(
            "f_min_hz",
            format!("must be > 0 Hz and finite, got {} Hz", fmt_value(f_min_hz)),
        ));
    }
    if !(f_max_hz.is_finite() && f_max_hz > f_min_hz) {
        return Err(SimError::invalid(
            "f_max_hz",
            format!(
                "must be finite and above f_min_hz = {} Hz, got {} Hz",
                fmt_value(f_min_hz),
                fmt_value(f_max_hz)
            ),
        ));
    }
    if !(2..=MAX_FRF_POINTS).contains(&points) {
        return Err(SimError::invalid(
            "points",
            format!("must be in [2, {MAX_FRF_POINTS}] (log-spaced frequencies), got {points}"),
        ));
    }
    let r = (f_max_hz / f_min_hz).ln();
    Ok((0..points)
        .map(|k| f_min_hz * (r * k as f64 / (points - 1) as f64).exp())
        .collect())
}

/// The transfer functions of the linear model at `f_hz`: for each road input j (a unit
/// harmonic road height under wheel j alone), the dynamic tire load at each wheel i,
/// T = (k_t + jωc_t)(δ_ij − H_ij), in N per metre of road, and the heave, roll and pitch
/// accelerations −ω²H, in (m/s²) or (rad/s²) per metre. Columns: `f_hz`, then per output and
/// input `<output>_per_road_<j>` (magnitude) and `<output>_per_road_<j>_phase_deg` (phase of
/// the output against the road, degrees in (−180, 180]); outputs `tire_load_<i>_n`,
/// `heave_acc_m_s2`, `roll_acc_rad_s2`, `pitch_acc_rad_s2`. A tire footprint is not included
/// (it filters the road, not the car: sinc(f·L/v) at speed v).
pub fn frf_columns(model: &Model, f_hz: &[f64]) -> Vec<(String, Vec<f64>)> {
    let mut outputs: Vec<String> = Wheel::ALL
        .iter()
        .map(|w| format!("tire_load_{}_n", w.key()))
        .collect();
    outputs.extend(["heave_acc_m_s2", "roll_acc_rad_s2", "pitch_acc_rad_s2"].map(String::from));
    let mut mag: Vec<Vec<Vec<f64>>> = (0..outputs.len()).map(|_| vec![Vec::new(); 4]).collect();
    let mut phase = mag.clone();
    for &f in f_hz {
        let w = 2.0 * PI * f;
        let h = model.frequency_response(f);
        for j in Wheel::ALL {
            for (o, _) in outputs.iter().enumerate() {
                let v = h.as_ref().map(|h| {
                    if o < 4 {
                        let i = Wheel::ALL[o];
                        let c = &model.corners[i];
                        let kt = nalgebra::Complex::new(
                            c.tire_stiffness_n_per_m,
                            w * c.tire_damping_n_s_per_m,
                        );
                        let own = if i == j { 1.0 } else { 0.0 };
                        kt * (nalgebra::Complex::new(own, 0.0) - h[(i.dof().index(), j.index())])
                    } else {
                        let d = [Dof::Heave, Dof::Roll, Dof::Pitch][o - 4];
                        h[(d.index(), j.index())] * (-w * w)
                    }
                });
                let (m, p) = v.map_or((f64::NAN, f64::NAN), |v| (v.norm(), v.arg().to_degrees()));
                mag[o][j.index()].push(m);
                phase[o][j.index()].push(p);
            }
        }
    }
    let mut cols = vec![("f_hz".to_string(), f_hz.to_vec())];
    for (o, name) in outputs.iter().enumerate() {
        for j in Wheel::ALL {
            cols.push((
                format!("{name}_per_road_{}", j.key()),
                std::mem::take(&mut mag[o][j.index()]),
            ));
            cols.push((
                format!("{name}_per_road_{}_phase_deg", j.key()),
                std::mem::take(&mut phase[o][j.index()]),
            ));
        }
    }
    cols
}

/// The columns as CSV bytes (a header of the names, then one row per index).
///
/// # Errors
/// Columns of different lengths.
pub fn write_columns(cols: &[(String, Vec<f64>)]) -> SimResult<Vec<u8>> {
    let rows = cols.first().map_or(0, |c| c.1.len());
    if let Some((name, c)) = cols.iter().find(|c| c.1.len() != rows) {
        return Err(SimError::Inconsistent(format!(
            "column {name} has {} values, the table {rows}",
            c.len()
        )));
    }
    let mut w = csv::Writer::from_writer(Vec::new());
    let err = |e: csv::Error| SimError::Format {
        what: "spectra table".into(),
        message: e.to_string(),
    };
    w.write_record(cols.iter().map(|c| c.0.as_str()))
        .map_err(err)?;
    for r in 0..rows {
        w.write_record(cols.iter().map(|c| c.1[r].to_string()))
            .map_err(err)?;
    }
    w.into_inner().map_err(|e| SimError::Format {
        what: "spectra table".into(),
        message: e.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Case, DriveLength, DriveSettings, RoadSource};
    use ridesim_road::Iso8608Class;
    use ridesim_solver::Contact;

    #[test]
    fn the_frequency_grid_is_bounded_before_it_is_allocated() {
        let g = log_grid(0.1, 10.0, 3).unwrap();
        assert!(
            (g[1] - 1.0).abs() < 1e-12 && (g[2] - 10.0).abs() < 1e-12,
            "{g:?}"
        );
        assert_eq!(
            log_grid(0.1, 50.0, MAX_FRF_POINTS).unwrap().len(),
            MAX_FRF_POINTS
        );
        // 10^12 points would ask for 8 TB: refused at once, naming the Python argument.
        for (f_min, f_max, points, message) in [
            (
                0.1,
                50.0,
                1_000_000_000_000,
                "points must be in [2, 10000] (log-spaced frequencies), got 1000000000000",
            ),
            (
                0.1,
                50.0,
                MAX_FRF_POINTS + 1,
                "points must be in [2, 10000]",
            ),
            (
                0.1,
                50.0,
                usize::MAX,
                "points must be in [2, 10000] (log-spaced frequencies), got 18446744073709551615",
            ),
            (0.1, 50.0, 1, "points must be in [2, 10000]"),
            (
                0.0,
                50.0,
                400,
                "f_min_hz must be > 0 Hz and finite, got 0 Hz",
            ),
            (
                f64::NAN,
                50.0,
                400,
                "f_min_hz must be > 0 Hz and finite, got NaN Hz",
            ),
            (
                5.0,
                1.0,
                400,
                "f_max_hz must be finite and above f_min_hz = 5 Hz, got 1 Hz",
            ),
            (
                0.1,
                f64::INFINITY,
                400,
                "f_max_hz must be finite and above f_min_hz = 0.1 Hz, got inf Hz",
            ),
            (1e-300, 1e308, 1, "points must be"),
        ] {
            let e = log_grid(f_min, f_max, points).unwrap_err();
            assert!(matches!(e, SimError::Invalid { .. }), "{e:?}");
            assert!(e.to_string().starts_with(message), "{e}");
        }
        // The command line names its flags.
        let e = log_grid(0.1, 50.0, 1 << 40)
            .unwrap_err()
            .with_option_names(&[("points", "frf_points")]);
        assert!(
            e.to_string()
                .starts_with("frf_points must be in [2, 10000]"),
            "{e}"
        );
    }

    fn col<'a>(cols: &'a [(String, Vec<f64>)], name: &str) -> &'a [f64] {
        &cols.iter().find(|c| c.0 == name).unwrap().1
    }

    #[test]
    fn the_simulated_psd_integrates_to_the_variance_and_meets_the_spectral_one() {
        // Linear contact, the realistic rung (a footprint), class C at 80 km/h, 4 km.
        let rung = crate::ladder::find_model("realistic").unwrap();
        let settings = DriveSettings {
            contact: Contact::Linear,
            ..DriveSettings::default()
        };
        let drive = Drive::with_model(
            Case::paper_scenario(1).unwrap(),
            RoadSource::class(Iso8608Class::C),
            80.0,
            DriveLength::Meters(4000.0),
            &settings,
            &rung,
        )
        .unwrap();
        let profile = drive.profile().unwrap();
        let mut psd = PsdCollector::new(&drive);
        let outcome = drive.run(&profile, &mut psd, None).unwrap();
        let cols = drive_psd(&drive, &psd, DEFAULT_PSD_SEGMENT_S).unwrap();
        let f = col(&cols, "f_hz");
        let df = f[1] - f[0];
        assert!((df - 1.0 / 4.096).abs() < 1e-9, "{df}");
        let band = |name: &str, lo: f64, hi: f64| -> f64 {
            f.iter()
                .zip(col(&cols, name))
                .filter(|(f, _)| **f >= lo && **f < hi)
                .map(|(_, p)| p * df)
                .sum()
        };
        let expected = drive.spectral().unwrap();
        for w in Wheel::ALL {
            let k = w.key();
            // Parseval: the Welch density sums to the variance (the summary's load RMS, up
            // to the mean and the last partial segment).
            let var = band(&format!("tire_load_{k}_n2_per_hz"), 0.0, 1e9);
            let rms = outcome.summary.wheel(w).dynamic_load_rms_n;
            assert!(
                (var.sqrt() / rms - 1.0).abs() < 0.02,
                "{k}: {} vs {rms}",
                var.sqrt()
            );
            // The spectral PSD on the Welch grid integrates to the spectral variance.
            let spec = band(&format!("spectral_tire_load_{k}_n2_per_hz"), 0.0, 1e9);
            let want = expected.wheel(w).dynamic_load_rms_n;
            assert!(
                (spec.sqrt() / want - 1.0).abs() < 0.02,
                "{k}: {} vs {want}",
                spec.sqrt()
            );
            // Band by band, simulation and expectation agree to the scatter of one drive.
            for (lo, hi) in [(0.5, 3.0), (3.0, 8.0), (8.0, 20.0)] {
                let a = band(&format!("tire_load_{k}_n2_per_hz"), lo, hi);
                let b = band(&format!("spectral_tire_load_{k}_n2_per_hz"), lo, hi);
                assert!((a / b - 1.0).abs() < 0.2, "{k} {lo}-{hi} Hz: {a} vs {b}");
            }
        }
        let a = band("heave_acc_wk_m2_s4_per_hz", 0.0, 1e9).sqrt();
        let b = outcome.summary.body.heave_acc_wk_rms_m_s2;
        assert!((a / b - 1.0).abs() < 0.02, "Wk {a} vs {b}");
    }

    #[test]
    fn transfer_functions_meet_their_limits() {
        let model = Model::new(
            &ridesim_model::paper_vehicle(),
            ridesim_model::ModelOptions::with_tire_damping(false),
        )
        .unwrap();
        let f = [0.01, 500.0];
        let cols = frf_columns(&model, &f);
        assert_eq!(cols.len(), 1 + 7 * 4 * 2);
        let phasor = |name: &str, k: usize| {
            let m = col(&cols, name)[k];
            let p = col(&cols, &format!("{name}_phase_deg"))[k].to_radians();
            nalgebra::Complex::from_polar(m, p)
        };
        // Quasi-static: a road rising under all four wheels lifts the car rigidly, so the
        // heave acceleration is −ω²·(1 m) and the tire loads do not change.
        let w = 2.0 * PI * f[0];
        let heave: nalgebra::Complex<f64> = Wheel::ALL
            .iter()
            .map(|j| phasor(&format!("heave_acc_m_s2_per_road_{}", j.key()), 0))
            .sum();
        assert!((heave.re / (-w * w) - 1.0).abs() < 1e-3, "{heave}");
        assert!(heave.im.abs() / (w * w) < 1e-2, "{heave}");
        for i in Wheel::ALL {
            let total: nalgebra::Complex<f64> = Wheel::ALL
                .iter()
                .map(|j| phasor(&format!("tire_load_{}_n_per_road_{}", i.key(), j.key()), 0))
                .sum();
            let kt = model.corners[i].tire_stiffness_n_per_m;
            assert!(total.norm() / kt < 1e-3, "{}: {total}", i.key());
        }
        // Far above wheel hop the wheel stands still: the tire load under its own road input
        // is k_t·(1 m), in phase with the road.
        for i in Wheel::ALL {
            let kt = model.corners[i].tire_stiffness_n_per_m;
            let own = phasor(&format!("tire_load_{}_n_per_road_{}", i.key(), i.key()), 1);
            assert!(
                (own.re / kt - 1.0).abs() < 0.01,
                "{}: {own} vs {kt}",
                i.key()
            );
            assert!(own.im.abs() / kt < 0.01, "{}: {own}", i.key());
        }
    }
}
