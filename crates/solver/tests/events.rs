//! Event metrics against independent answers (issue 11): a smooth road leaves the static loads,
//! a slow long bump is quasi-static (no travel, the body follows the road), a step on the linear
//! model settles with no travel and the body at +h, and a deep pothole lifts the wheel for a
//! time bracketed by closed forms.

use ridesim_model::{Axle, Corners, Model, ModelOptions, Wheel, paper_vehicle};
use ridesim_road::{RoadEvent, RoadSpec, Tracks, WheelInputs, generate};
use ridesim_solver::{
    Contact, EventMetrics, EventSummary, EventWindow, InitialState, Integrator, Scheme,
    SolverOptions,
};

fn paper_car() -> Model {
    Model::new(&paper_vehicle(), ModelOptions::default()).unwrap()
}

/// Drives the paper car from the start of a smooth road with `events` at `speed` (m/s) for
/// `duration_s`, measuring `window`.
fn drive(
    events: Vec<RoadEvent>,
    dx: f64,
    speed: f64,
    dt: f64,
    duration_s: f64,
    contact: Contact,
    window: EventWindow,
) -> EventSummary {
    let model = paper_car();
    let steps = (duration_s / dt).round() as u64;
    let length = model.wheelbase_m() + speed * dt * steps as f64 + 1.0;
    let profile = generate(&RoadSpec::smooth_road(length, dx, events), 1.5).unwrap();
    let mut inputs =
        WheelInputs::new(&profile, model.wheelbase_m(), speed, dt, steps, 0.0).unwrap();
    let wb = model.wheelbase_m();
    let at_start = Corners::from_fn(|w| if w.axle() == Axle::Front { wb } else { 0.0 });
    let mut metrics = EventMetrics::new(dt, window, model.static_tire_load_n, at_start);
    let options = SolverOptions {
        scheme: Scheme::newmark_average_acceleration(),
        dt_s: dt,
        contact,
    };
    Integrator::new(&model, options)
        .unwrap()
        .run(
            &mut inputs,
            steps,
            InitialState::StaticOnRoad,
            speed,
            &mut metrics,
        )
        .unwrap();
    metrics.summary()
}

fn everything() -> EventWindow {
    EventWindow {
        start_m: 0.0,
        end_m: f64::INFINITY,
    }
}

#[test]
fn a_smooth_road_keeps_the_static_loads() {
    let r = drive(
        vec![],
        0.05,
        20.0,
        1e-3,
        5.0,
        Contact::Unilateral,
        everything(),
    );
    let model = paper_car();
    for w in Wheel::ALL {
        let m = r.wheel(w);
        let st = model.static_tire_load_n[w];
        assert!(
            (m.min_tire_load_n - st).abs() < 1e-9 * st,
            "{w:?}: {}",
            m.min_tire_load_n
        );
        assert_eq!((m.lift_offs, m.time_to_regain_contact_s), (0, None));
        assert!(m.peak_compression_m < 1e-12 && m.peak_extension_m < 1e-12);
    }
    assert!(r.body.peak_heave_acc_m_s2 < 1e-9 && r.body.vdv_m_s1_75 < 1e-9);
}

#[test]
fn a_slow_long_bump_is_quasi_static() {
    // A 1 − cos bump of 50 mm over 60 m at 5 m/s: 0.083 Hz, a twelfth of the body's heave
    // frequency. The suspension barely moves; the body rides the road.
    let h = 0.05;
    let bump = RoadEvent::Bump {
        at_m: 20.0,
        height_m: h,
        length_m: 60.0,
        tracks: Tracks::Both,
    };
    let r = drive(
        vec![bump],
        0.05,
        5.0,
        1e-3,
        20.0,
        Contact::Linear,
        everything(),
    );
    for w in Wheel::ALL {
        let m = r.wheel(w);
        let peak = m.peak_compression_m.max(m.peak_extension_m);
        assert!(peak < 0.005 * h, "{w:?}: peak travel {peak} m"); // measured 0.18 % of h
    }
    assert!(
        (r.body.max_heave_m / h - 1.0).abs() < 0.01,
        "body peak heave {} m",
        r.body.max_heave_m
    );
    eprintln!(
        "quasi-static bump: peak travel fl {:.3e} m compression / {:.3e} m extension, body peak {:.5} m",
        r.wheel(Wheel::FL).peak_compression_m,
        r.wheel(Wheel::FL).peak_extension_m,
        r.body.max_heave_m
    );
}

#[test]
fn a_step_on_the_linear_model_settles_with_no_travel_and_the_body_at_h() {
    let h = 0.03;
    let step = RoadEvent::Step {
        at_m: 20.0,
        height_m: h,
        tracks: Tracks::Both,
    };
    let r = drive(
        vec![step],
        0.05,
        10.0,
        1e-3,
        16.0,
        Contact::Linear,
        everything(),
    );
    for w in Wheel::ALL {
        let m = r.wheel(w);
        assert!(
            m.final_suspension_travel_m.abs() < 1e-6,
            "{w:?}: final travel {} m",
            m.final_suspension_travel_m
        );
        // The step compresses the suspension first.
        assert!(
            m.peak_compression_m > 0.3 * h,
            "{w:?}: {}",
            m.peak_compression_m
        );
    }
    assert!(
        (r.body.final_heave_m - h).abs() < 1e-6,
        "body settles at {} m",
        r.body.final_heave_m
    );
    eprintln!(
        "step: final travel fl {:.2e} m, body final {:.6} m, peak compression fl {:.4} m",
        r.wheel(Wheel::FL).final_suspension_travel_m,
        r.body.final_heave_m,
        r.wheel(Wheel::FL).peak_compression_m
    );
}

#[test]
fn a_deep_pothole_lifts_the_wheel_for_a_time_bracketed_by_free_flight() {
    // A 60 mm deep, 0.5 m long pothole on the left track at 50 km/h, 1 cm grid, dt = 0.1 ms.
    let (d, l, dx, v, dt) = (0.06, 0.5, 0.01, 50.0 / 3.6, 1e-4);
    let pothole = RoadEvent::Pothole {
        at_m: 20.0,
        depth_m: d,
        length_m: l,
        tracks: Tracks::Left,
    };
    let window = EventWindow {
        start_m: 19.0,
        end_m: 25.0,
    };
    let r = drive(vec![pothole], dx, v, dt, 2.0, Contact::Unilateral, window);
    let model = paper_car();
    let fl = r.wheel(Wheel::FL);
    assert!(fl.lift_offs >= 1 && fl.min_tire_load_n == 0.0, "{fl:?}");
    let t_air = fl.first_airborne_s;
    // Free flight: once airborne, the wheel is pushed down by at most its static tire load
    // (the suspension's extension and the anti-roll bar both hold it back), a = F_st/m_u, so
    // that z(t) ≥ −a·t²/2 and ż(t) ≥ −a·t. The tire pushes again once
    // F_st + k_t·(−d − z) − c_t·ż > 0 (its damper counts the wheel's fall), which the fastest
    // fall reaches at the positive root of (k_t·a/2)·t² + c_t·a·t − (k_t·d − F_st) = 0: a
    // lower bound (less the Δx/v the edge takes). The wheel lands at the latest on the far edge,
    // (L + Δx)/v after the near one.
    let c = &model.corners[Wheel::FL];
    let f_st = model.static_tire_load_n[Wheel::FL];
    let a = f_st / c.unsprung_mass_kg;
    let (kt, ct) = (c.tire_stiffness_n_per_m, c.tire_damping_n_s_per_m);
    let (qa, qb, qc) = (0.5 * kt * a, ct * a, -(kt * d - f_st));
    let fall = (-qb + (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa);
    let lower = fall - dx / v - 2.0 * dt;
    let upper = (l + dx) / v + 2.0 * dt;
    assert!(
        (lower..=upper).contains(&t_air),
        "airborne {t_air} s outside [{lower}, {upper}] s"
    );
    let regain = fl.time_to_regain_contact_s.unwrap();
    assert!(
        regain >= fl.longest_airborne_s && regain >= t_air && fl.contact_regained,
        "{fl:?}"
    );
    // The right track has no pothole: its wheels keep contact.
    assert_eq!(r.wheel(Wheel::FR).lift_offs, 0);
    eprintln!(
        "pothole: first flight {t_air:.4} s (free-fall bound {fall:.4} s, far edge {:.4} s), {} flights, longest {:.4} s, regain {regain:.4} s, min FR {:.0} N",
        l / v,
        fl.lift_offs,
        fl.longest_airborne_s,
        r.wheel(Wheel::FR).min_tire_load_n
    );
}
