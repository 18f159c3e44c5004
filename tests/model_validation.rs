//! Validation of the 7-DOF model (`val_*`): published limiting cases, closed forms, and the
//! paper's qualitative conclusions. Reference numbers and their provenance are in
//! ../shared/reference/model.md §7 ("computed" = from the formulas there, "published" = printed in
//! the cited source).

use ridesim_model::{
    Axle, BodySpec, CornerSpec, Corners, Dof, Mode, ModeLabel, Model, ModelOptions, Side, Wheel,
    paper_scenario, paper_tires, paper_vehicle, scenario_tire_set,
};

fn freqs(model: &Model) -> Vec<f64> {
    model
        .modes()
        .unwrap()
        .iter()
        .map(|m| m.undamped_hz)
        .collect()
}

fn assert_freqs(got: &[f64], want: &[f64], rel: f64, what: &str) {
    assert_eq!(got.len(), want.len());
    for (g, w) in got.iter().zip(want) {
        assert!(
            (g - w).abs() <= rel * w,
            "{what}: got {got:?}, want {want:?}"
        );
    }
}

/// Jazar example set (model.md §7.1) with lateral positions y(FL), y(FR), y(RL), y(RR).
fn jazar(y: [f64; 4], k_rf: f64, k_rr: f64) -> Model {
    let body = BodySpec {
        sprung_mass_kg: 840.0,
        roll_inertia_kg_m2: 820.0,
        pitch_inertia_kg_m2: 1100.0,
        front_anti_roll_bar_n_m_per_rad: k_rf,
        rear_anti_roll_bar_n_m_per_rad: k_rr,
    };
    let corners = Corners::from_fn(|w| {
        let front = w.axle() == Axle::Front;
        CornerSpec {
            x_m: if front { 1.4 } else { -1.47 },
            y_m: y[w.index()],
            unsprung_mass_kg: if front { 53.0 } else { 76.0 },
            spring_n_per_m: if front { 10_000.0 } else { 13_000.0 },
            damper_n_s_per_m: 1_000.0,
            tire_stiffness_n_per_m: 200_000.0,
            tire_damping_n_s_per_m: 0.0,
        }
    });
    Model::from_corners(body, corners).unwrap()
}

#[test]
fn val_jazar_symmetric_sets_with_and_without_bars() {
    // model.md §7.1, symmetric b_f = b_r = 0.725 m (computed values).
    let y = [0.725, -0.725, 0.725, -0.725];
    let cases = [
        (
            0.0,
            0.0,
            [
                0.83982, 1.11307, 1.46333, 8.42719, 8.43339, 10.01903, 10.02188,
            ],
        ),
        (
            1e4,
            0.0,
            [
                0.98632, 1.11307, 1.46333, 8.42719, 8.43339, 10.02188, 10.24541,
            ],
        ),
        (
            1e4,
            1e4,
            [
                1.11018, 1.11307, 1.46333, 8.43339, 8.61609, 10.02188, 10.24543,
            ],
        ),
    ];
    for (krf, krr, want) in cases {
        assert_freqs(
            &freqs(&jazar(y, krf, krr)),
            &want,
            2e-5,
            &format!("bars {krf}/{krr}"),
        );
    }
}

#[test]
fn val_jazar_asymmetric_convention_p() {
    // Convention P (left wheels at +b1, right wheels at -b2), b1 = 0.7, b2 = 0.75 (computed).
    let y = [0.7, -0.75, 0.7, -0.75];
    let no_bar = [
        0.83922, 1.11383, 1.46338, 8.42719, 8.43339, 10.01903, 10.02188,
    ];
    let bar = [
        0.98494, 1.11458, 1.46339, 8.42719, 8.43339, 10.02188, 10.24541,
    ];
    assert_freqs(&freqs(&jazar(y, 0.0, 0.0)), &no_bar, 2e-5, "P no bar");
    let m = jazar(y, 1e4, 0.0);
    assert_freqs(&freqs(&m), &bar, 2e-5, "P front bar");
    // Static loads (model.md §5, computed with g = 9.81; loads are linear in g).
    let scale = ridesim_model::STANDARD_GRAVITY_M_PER_S2 / 9.81;
    let want = [2714.5, 2546.0, 2813.3, 2697.6];
    for w in Wheel::ALL {
        let got = m.static_tire_load_n[w];
        assert!(
            (got - want[w.index()] * scale).abs() < 0.06 * scale,
            "{w:?}: {got}"
        );
    }
}

#[test]
fn val_jazar_convention_j() {
    // Convention J (the seed paper's / Jazar's printed rear arms): RL at +b2, RR at −b1,
    // b1 = 0.7, b2 = 0.75 (model.md §7.1, computed).
    let y = [0.7, -0.75, 0.75, -0.7];
    let no_bar = [
        0.83955, 1.11312, 1.46373, 8.42719, 8.43339, 10.01903, 10.02189,
    ];
    let bar = [
        0.98590, 1.11317, 1.46382, 8.42719, 8.43339, 10.02188, 10.24541,
    ];
    assert_freqs(&freqs(&jazar(y, 0.0, 0.0)), &no_bar, 2e-5, "J no bar");
    let m = jazar(y, 1e4, 0.0);
    assert_freqs(&freqs(&m), &bar, 2e-5, "J front bar");
    let scale = ridesim_model::STANDARD_GRAVITY_M_PER_S2 / 9.81;
    let want = [2632.3, 2628.2, 2756.8, 2754.0];
    for w in Wheel::ALL {
        let got = m.static_tire_load_n[w];
        assert!(
            (got - want[w.index()] * scale).abs() < 0.06 * scale,
            "{w:?}: {got}"
        );
    }
}

#[test]
fn val_rao_pitch_bounce_rigid_tire_limit() {
    // Rao, Mechanical Vibrations, automobile pitch-bounce example (published 0.93254 / 1.50148 Hz).
    // Rigid tires (1e10 N/m) reduce the 7-DOF to the 2-DOF pitch-bounce model; roll is
    // sqrt(2 (k_f + k_r) b^2 / I_x) / 2 pi (model.md §7.2).
    let body = BodySpec {
        sprung_mass_kg: 1000.0,
        roll_inertia_kg_m2: 500.0,
        pitch_inertia_kg_m2: 810.0,
        front_anti_roll_bar_n_m_per_rad: 0.0,
        rear_anti_roll_bar_n_m_per_rad: 0.0,
    };
    let corners = Corners::from_fn(|w| CornerSpec {
        x_m: if w.axle() == Axle::Front { 1.0 } else { -1.5 },
        y_m: if w.side() == Side::Left { 0.75 } else { -0.75 },
        unsprung_mass_kg: 20.0,
        spring_n_per_m: if w.axle() == Axle::Front {
            9_000.0
        } else {
            11_000.0
        },
        damper_n_s_per_m: 0.0,
        tire_stiffness_n_per_m: 1e10,
        tire_damping_n_s_per_m: 0.0,
    });
    let modes = Model::from_corners(body, corners).unwrap().modes().unwrap();
    let get = |l: ModeLabel| modes.iter().find(|m| m.label == l).unwrap().undamped_hz;
    assert!(
        (get(ModeLabel::Bounce) - 0.93254).abs() < 2e-4,
        "{}",
        get(ModeLabel::Bounce)
    );
    assert!(
        (get(ModeLabel::Pitch) - 1.50148).abs() < 2e-4,
        "{}",
        get(ModeLabel::Pitch)
    );
    let roll = (2.0 * 20_000.0 * 0.75f64.powi(2) / 500.0).sqrt() / (2.0 * std::f64::consts::PI);
    assert!((get(ModeLabel::Roll) - roll).abs() < 1e-4 * roll);
    assert!((roll - 1.06764).abs() < 1e-5);
}

/// Quarter-car undamped frequencies from the closed-form biquadratic
/// m_s m_u ω⁴ − (m_s (k + k_t) + m_u k) ω² + k k_t = 0.
fn quarter_car_hz(ms: f64, mu: f64, k: f64, kt: f64) -> (f64, f64) {
    let a = ms * mu;
    let b = -(ms * (k + kt) + mu * k);
    let c = k * kt;
    let disc = (b * b - 4.0 * a * c).sqrt();
    let w2 = [(-b - disc) / (2.0 * a), (-b + disc) / (2.0 * a)];
    let hz = |w2: f64| w2.sqrt() / (2.0 * std::f64::consts::PI);
    (hz(w2[0]), hz(w2[1]))
}

fn decoupled(c: f64, ct: f64) -> Model {
    // model.md §7.2(3): a1 = a2 = a, b_f = b_r = b, I_y = m a², I_x = m b², identical corners with
    // the Barton & Fieldhouse quarter car (published 1.25 / 10.9 Hz).
    let (a, b, m) = (1.3, 0.75, 4.0 * 317.5);
    let body = BodySpec {
        sprung_mass_kg: m,
        roll_inertia_kg_m2: m * b * b,
        pitch_inertia_kg_m2: m * a * a,
        front_anti_roll_bar_n_m_per_rad: 0.0,
        rear_anti_roll_bar_n_m_per_rad: 0.0,
    };
    let corners = Corners::from_fn(|w| CornerSpec {
        x_m: if w.axle() == Axle::Front { a } else { -a },
        y_m: if w.side() == Side::Left { b } else { -b },
        unsprung_mass_kg: 45.4,
        spring_n_per_m: 22_000.0,
        damper_n_s_per_m: c,
        tire_stiffness_n_per_m: 192_000.0,
        tire_damping_n_s_per_m: ct,
    });
    Model::from_corners(body, corners).unwrap()
}

#[test]
fn val_decoupled_car_is_four_quarter_cars() {
    let (lo, hi) = quarter_car_hz(317.5, 45.4, 22_000.0, 192_000.0);
    assert!(
        (lo - 1.25).abs() < 0.005 && (hi - 10.9).abs() < 0.05,
        "published 1.25/10.9: {lo} {hi}"
    );
    let warp = ((22_000.0f64 + 192_000.0) / 45.4).sqrt() / (2.0 * std::f64::consts::PI);
    let mut want = vec![lo, lo, lo, hi, hi, hi, warp];
    want.sort_by(f64::total_cmp);
    assert_freqs(&freqs(&decoupled(0.0, 0.0)), &want, 1e-9, "decoupled");
}

/// Roots of the damped quarter car's characteristic quartic, by companion-matrix eigenvalues:
/// det [[m_s s² + c s + k, −(c s + k)], [−(c s + k), m_u s² + (c + c_t) s + k + k_t]] = 0.
fn quarter_car_roots(
    ms: f64,
    mu: f64,
    k: f64,
    c: f64,
    kt: f64,
    ct: f64,
) -> Vec<nalgebra::Complex<f64>> {
    // Expand: (ms s² + c s + k)(mu s² + (c+ct) s + k+kt) − (c s + k)².
    let p4 = ms * mu;
    let p3 = ms * (c + ct) + c * mu;
    let p2 = ms * (k + kt) + c * (c + ct) + k * mu - c * c;
    let p1 = c * (k + kt) + k * (c + ct) - 2.0 * c * k;
    let p0 = k * (k + kt) - k * k;
    let coeffs = [p3 / p4, p2 / p4, p1 / p4, p0 / p4];
    let companion = nalgebra::Matrix4::new(
        -coeffs[0], -coeffs[1], -coeffs[2], -coeffs[3], //
        1.0, 0.0, 0.0, 0.0, //
        0.0, 1.0, 0.0, 0.0, //
        0.0, 0.0, 1.0, 0.0,
    );
    companion.complex_eigenvalues().iter().copied().collect()
}

#[test]
fn val_damped_modes_match_quarter_car_roots() {
    // Body modes of the decoupled car with damping equal the damped quarter car's low root.
    let (c, ct) = (1_500.0, 300.0);
    let modes = decoupled(c, ct).modes().unwrap();
    let roots = quarter_car_roots(317.5, 45.4, 22_000.0, c, 192_000.0, ct);
    let body_root = roots
        .iter()
        .filter(|r| r.im > 0.0)
        .min_by(|a, b| a.norm().total_cmp(&b.norm()))
        .unwrap();
    let zeta = -body_root.re / body_root.norm();
    let fd = body_root.im / (2.0 * std::f64::consts::PI);
    for m in modes.iter().filter(|m| {
        matches!(
            m.label,
            ModeLabel::Bounce | ModeLabel::Roll | ModeLabel::Pitch
        )
    }) {
        assert!(
            (m.damping_ratio - zeta).abs() < 1e-6,
            "{m:?} vs zeta {zeta}"
        );
        assert!((m.damped_hz.unwrap() - fd).abs() < 1e-6, "{m:?} vs fd {fd}");
    }
}

#[test]
fn val_overdamped_modes_are_reported_not_dropped() {
    // A quarter car with a huge damper has two real roots for the wheel mode; the model must
    // report seven modes and mark the over-damped one with damped_hz = None and zeta >= 1.
    let (c, ct) = (1_500.0, 8_000.0);
    let modes = decoupled(c, ct).modes().unwrap();
    assert_eq!(modes.len(), 7);
    let roots = quarter_car_roots(317.5, 45.4, 22_000.0, c, 192_000.0, ct);
    let real: Vec<f64> = roots
        .iter()
        .filter(|r| r.im.abs() < 1e-9)
        .map(|r| r.re)
        .collect();
    assert_eq!(
        real.len(),
        2,
        "reference quarter car must be over-damped in its wheel mode"
    );
    let wn = (real[0] * real[1]).sqrt();
    let zeta = -(real[0] + real[1]) / (2.0 * wn);
    let hops: Vec<&Mode> = modes.iter().filter(|m| m.undamped_hz > 5.0).collect();
    assert!(
        hops.iter()
            .all(|m| m.overdamped() && m.damping_ratio >= 1.0),
        "{hops:?}"
    );
    // The three body-coupled wheel modes are exact quarter-car copies.
    assert!(
        hops.iter()
            .filter(|m| (m.damping_ratio - zeta).abs() < 1e-6)
            .count()
            >= 3
    );
}

fn paper_model(scenario: i64, options: ModelOptions) -> Model {
    let set = scenario_tire_set(&paper_scenario(scenario).unwrap(), &paper_tires()).unwrap();
    Model::new(&paper_vehicle().with_tires(set), options).unwrap()
}

fn by_label(model: &Model) -> Vec<(ModeLabel, f64)> {
    let mut v: Vec<_> = model
        .modes()
        .unwrap()
        .iter()
        .map(|m| (m.label, m.undamped_hz))
        .collect();
    v.sort_by_key(|(l, _)| l.key());
    v
}

#[test]
fn val_shapes_are_mass_normalised_and_labels_unique() {
    for s in 1..=12 {
        let m = paper_model(s, ModelOptions::default());
        let modes = m.modes().unwrap();
        let mut labels: Vec<_> = modes.iter().map(|x| x.label.key()).collect();
        labels.sort_unstable();
        labels.dedup();
        assert_eq!(labels.len(), 7, "scenario {s}: labels {labels:?}");
        for mode in &modes {
            let sh = mode.shape;
            let v = [sh.heave, sh.roll, sh.pitch, sh.fl, sh.fr, sh.rl, sh.rr];
            let norm: f64 = Dof::ALL
                .iter()
                .map(|d| m.mass[(d.index(), d.index())] * v[d.index()].powi(2))
                .sum();
            assert!(
                (norm - 1.0).abs() < 1e-9,
                "scenario {s}: phi' M phi = {norm}"
            );
            // K phi = omega^2 M phi.
            let phi = ridesim_model::Vec7::from_column_slice(&v);
            let w2 = (2.0 * std::f64::consts::PI * mode.undamped_hz).powi(2);
            let r = m.stiffness * phi - m.mass * phi * w2;
            assert!(r.norm() < 1e-6 * (m.stiffness * phi).norm());
        }
    }
}

#[test]
fn val_anti_roll_bar_raises_only_roll_and_anti_phase_hop() {
    let base = paper_vehicle();
    let mut with_bar = base.clone();
    with_bar.front_anti_roll_bar_n_m_per_rad = 15_000.0;
    with_bar.rear_anti_roll_bar_n_m_per_rad = 8_000.0;
    let a = by_label(&Model::new(&base, ModelOptions::default()).unwrap());
    let b = by_label(&Model::new(&with_bar, ModelOptions::default()).unwrap());
    for ((la, fa), (lb, fb)) in a.iter().zip(&b) {
        assert_eq!(la, lb);
        match la {
            ModeLabel::Roll | ModeLabel::FrontHopAntiPhase | ModeLabel::RearHopAntiPhase => {
                assert!(fb > &(fa * 1.001), "{la:?} should rise: {fa} -> {fb}")
            }
            _ => assert!(
                (fb - fa).abs() < 1e-9 * fa,
                "{la:?} should not change: {fa} -> {fb}"
            ),
        }
    }
}

#[test]
fn val_tire_damping_leaves_undamped_frequencies_unchanged() {
    for s in [1, 4, 9] {
        let with = freqs(&paper_model(s, ModelOptions::with_tire_damping(true)));
        let without = freqs(&paper_model(s, ModelOptions::with_tire_damping(false)));
        assert_eq!(with, without);
    }
}

#[test]
fn val_paper_conclusions_hold_scenario_against_scenario() {
    let f = |s: i64| by_label(&paper_model(s, ModelOptions::default()));
    let all_greater = |hi: i64, lo: i64| {
        f(hi)
            .iter()
            .zip(f(lo))
            .all(|((l1, a), (l2, b))| *l1 == l2 && *a > b)
    };
    // Higher pressure -> higher frequencies in every mode.
    assert!(all_greater(2, 1) && all_greater(4, 3) && all_greater(10, 9));
    // Run-flat > conventional at equal pressure.
    assert!(all_greater(3, 1) && all_greater(4, 2));
    // Hybrids lie between the pure sets (per mode, inclusive).
    for (hybrid, conv, rf) in [(5, 1, 3), (6, 2, 4), (7, 1, 3), (8, 2, 4)] {
        for (((l, h), (_, c)), (_, r)) in f(hybrid).iter().zip(f(conv)).zip(f(rf)) {
            assert!(
                *h >= c - 1e-9 && *h <= r + 1e-9,
                "S{hybrid} {l:?}: {c} <= {h} <= {r}"
            );
        }
    }
    // The wider set's front tire (225/45 R17, 199.8 kN/m) is softer than the 215/45 R16
    // (215.5 kN/m) and its rear (255/40 R17, 263.1 kN/m) stiffer, so "wider = higher" holds for
    // the rear hop only: this is what Table 1 implies, documented in docs/model.md.
    let (s1, s9) = (f(1), f(9));
    let get = |v: &[(ModeLabel, f64)], l: ModeLabel| v.iter().find(|x| x.0 == l).unwrap().1;
    assert!(get(&s9, ModeLabel::FrontHopInPhase) < get(&s1, ModeLabel::FrontHopInPhase));
    assert!(get(&s9, ModeLabel::RearHopInPhase) > get(&s1, ModeLabel::RearHopInPhase));
}

#[test]
fn bad_parameters_name_field_value_and_unit() {
    let mut p = paper_vehicle();
    p.sprung_mass_kg = -5.0;
    let e = Model::new(&p, ModelOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("sprung_mass_kg") && e.contains("-5") && e.contains("kg"),
        "{e}"
    );
    let mut p = paper_vehicle();
    p.tires.rear.damping_n_s_per_m = -1.0;
    let e = Model::new(&p, ModelOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("tires.rear.damping_n_s_per_m") && e.contains("N·s/m"),
        "{e}"
    );
    let mut p = paper_vehicle();
    p.front_track_m = 0.0;
    assert!(
        Model::new(&p, ModelOptions::default())
            .unwrap_err()
            .to_string()
            .contains("front_track_m")
    );
    let mut p = paper_vehicle();
    p.pitch_inertia_kg_m2 = f64::NAN;
    assert!(
        Model::new(&p, ModelOptions::default())
            .unwrap_err()
            .to_string()
            .contains("finite")
    );
}

#[test]
fn static_loads_of_paper_vehicle() {
    let m = paper_model(1, ModelOptions::default());
    let g = ridesim_model::STANDARD_GRAVITY_M_PER_S2;
    // Lever split (exact for a left/right symmetric car): m g a2 / 2L + m_f g.
    let front = 1370.0 * g * 1.157 / (2.0 * 2.5605) + 47.0 * g;
    assert!((m.static_tire_load_n[Wheel::FL] - front).abs() < 1e-6);
    assert!((front - 3496.34).abs() < 0.01);
}
