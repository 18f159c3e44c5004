//! Figures that docs/solver.md states about the settling time, RK4's order with unilateral
//! contact and the comfort filter, checked against the model and the code.

use ridesim_model::{Corners, Model, ModelOptions, Vec7, Wheel, WheelInput, paper_vehicle};
use ridesim_solver::{
    Contact, DEFAULT_SETTLING_S, Flow, InitialState, Integrator, Observer, ObserverError, Scheme,
    SolverOptions, StepSample, WkFilter, wk_magnitude,
};
use std::f64::consts::PI;

/// Decay rate σ (1/s) of a mode's slowest part: ζ·ω_n for an under-damped mode (ω_n of the
/// damped system, from its damped frequency), ω_n·(ζ − √(ζ² − 1)) for an over-damped one (ω_n
/// then from the undamped frequency; those decay within milliseconds anyway).
fn decay_rate(m: &ridesim_model::Mode) -> f64 {
    let z = m.damping_ratio;
    match m.damped_hz {
        Some(fd) => z * 2.0 * PI * fd / (1.0 - z * z).sqrt(),
        None => 2.0 * PI * m.undamped_hz * (z - (z * z - 1.0).max(0.0).sqrt()),
    }
}

#[test]
fn the_slowest_decaying_mode_of_the_paper_car_is_roll() {
    // With the paper's tire damping: roll ζ = 0.163 at 1.77 Hz, σ = 1.83/s, e^(−2σ) = 0.026
    // after the default 2 s of settling (bounce: ζ = 0.266, σ = 2.71/s; pitch σ = 3.04/s).
    // Without tire damping roll is slowest too (σ = 1.45/s).
    for (tire_damping, sigma_roll) in [(true, 1.829), (false, 1.450)] {
        let model = Model::new(
            &paper_vehicle(),
            ModelOptions::with_tire_damping(tire_damping),
        )
        .unwrap();
        let modes = model.modes().unwrap();
        let slowest = modes
            .iter()
            .min_by(|a, b| decay_rate(a).total_cmp(&decay_rate(b)))
            .unwrap();
        assert_eq!(slowest.label.key(), "roll", "tire damping {tire_damping}");
        let sigma = decay_rate(slowest);
        assert!(
            (sigma - sigma_roll).abs() < 0.01,
            "tire damping {tire_damping}: roll decays at {sigma}/s"
        );
        let left = (-sigma * DEFAULT_SETTLING_S).exp();
        assert!(left > 0.02 && left < 0.06, "{left}");
    }
}

/// Steady-state gain of the digital Wk filter at `f_hz` for the sample interval `dt`.
fn digital_gain(dt: f64, f_hz: f64) -> f64 {
    let mut filter = WkFilter::new(dt);
    let settle = 40.0;
    let n = ((settle + 20.0) / dt) as usize;
    let (mut sum2, mut count) = (0.0, 0);
    for i in 0..n {
        let t = i as f64 * dt;
        let y = filter.filter((2.0 * PI * f_hz * t).sin());
        if t > settle {
            sum2 += y * y;
            count += 1;
        }
    }
    (2.0 * sum2 / count as f64).sqrt()
}

#[test]
fn digital_wk_gain_against_the_analytic_weighting() {
    // (sample interval, frequency, digital / analytic − 1 in %, tolerance in %). At 2 ms
    // (500 Hz) the bilinear transform's warping lowers the gain above ~10 Hz (−0.9 % at
    // 31.5 Hz), and the 100 Hz band limit is left out below 1 kHz sampling, so near the top of
    // the band the digital gain is high (+22 % at 100 Hz). At 1 ms the low-pass is in.
    let table = [
        (2e-3, 1.0, 0.00, 0.02),
        (2e-3, 4.0, 0.01, 0.02),
        (2e-3, 8.0, 0.00, 0.02),
        (2e-3, 12.5, -0.09, 0.02),
        (2e-3, 16.0, -0.23, 0.02),
        (2e-3, 31.5, -0.86, 0.03),
        (2e-3, 63.0, 1.82, 0.05),
        (2e-3, 100.0, 22.2, 0.2),
        (1e-3, 31.5, -0.34, 0.02),
        (1e-3, 63.0, -1.69, 0.05),
        (1e-3, 100.0, -6.64, 0.1),
    ];
    for (dt, f, want, tol) in table {
        let err = 100.0 * (digital_gain(dt, f) / wk_magnitude(f) - 1.0);
        assert!(
            (err - want).abs() < tol,
            "dt {dt} s, {f} Hz: digital gain {err:+.3} % off the analytic Wk (documented {want:+.2} %)"
        );
    }
}

/// Keeps the front-left wheel's travel every `every` steps and counts its airborne steps.
struct Hop {
    every: u64,
    hop: Vec<f64>,
    airborne: u64,
}

impl Observer for Hop {
    fn observe(&mut self, s: &StepSample) -> Result<Flow, ObserverError> {
        let fl = &s.wheels[Wheel::FL];
        if s.step.is_multiple_of(self.every) {
            self.hop.push(fl.hop_m);
        }
        self.airborne += u64::from(!fl.in_contact);
        Ok(Flow::Continue)
    }
}

#[test]
fn rk4_is_fourth_order_until_the_contact_switches() {
    // The car thrown up at 2 m/s (body and wheels) onto a flat road: with unilateral contact
    // the wheels leave the ground for about 0.3 s, and the kink of max(0, ·) inside a step
    // costs RK4 its order: between dt = 2 ms and 0.125 ms its error falls by 53× (average
    // order 1.4, irregular between halvings), against 75 000× (order 4.0) for the same throw
    // under the linear law, which never clips.
    let model = Model::new(&paper_vehicle(), ModelOptions::default()).unwrap();
    let t_end = 1.0;
    let run = |contact: Contact, dt: f64, every: u64| {
        let steps = (t_end / dt).round() as u64;
        let mut v = Vec7::zeros();
        for i in [0, 3, 4, 5, 6] {
            v[i] = 2.0;
        }
        let options = SolverOptions {
            scheme: Scheme::Rk4,
            dt_s: dt,
            contact,
        };
        let mut hop = Hop {
            every,
            hop: vec![],
            airborne: 0,
        };
        Integrator::new(&model, options)
            .unwrap()
            .run(
                &mut std::iter::repeat(Corners::<WheelInput>::default()),
                steps,
                InitialState::Given {
                    q: Vec7::zeros(),
                    v,
                },
                20.0,
                &mut hop,
            )
            .unwrap();
        (hop.hop, hop.airborne as f64 * dt)
    };
    for (contact, min_order, max_order) in
        [(Contact::Linear, 3.7, 4.3), (Contact::Unilateral, 0.5, 2.2)]
    {
        let (reference, airborne) = run(contact, 2e-3 / 512.0, 512);
        if contact == Contact::Unilateral {
            assert!(airborne > 0.25, "airborne {airborne} s");
        }
        let scale = reference.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let error = |dt: f64, every: u64| {
            let (hop, _) = run(contact, dt, every);
            hop.iter()
                .zip(&reference)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max)
                / scale
        };
        let (coarse, fine) = (error(2e-3, 1), error(2e-3 / 16.0, 16));
        let order = (coarse / fine).log2() / 4.0;
        assert!(
            order > min_order && order < max_order,
            "{contact:?}: error {coarse:.2e} at 2 ms, {fine:.2e} at 0.125 ms, average order {order:.2}"
        );
    }
}
