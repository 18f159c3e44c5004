//! Validation of the integrators against closed forms and the exact discretisation of the
//! linear state-space model (Van Loan block matrix exponential), conservation of energy, static
//! equilibrium, stability limits and divergence detection.

use nalgebra::DMatrix;
use ridesim_model::{Corners, Model, ModelOptions, Vec7, WheelInput, paper_vehicle};
use ridesim_solver::{
    Contact, Flow, InitialState, Integrator, Observer, ObserverError, Scheme, SolverError,
    SolverOptions, StepSample,
};

/// Keeps every sample (tests only).
#[derive(Default)]
struct Keep(Vec<StepSample>);

impl Observer for Keep {
    fn observe(&mut self, s: &StepSample) -> Result<Flow, ObserverError> {
        self.0.push(*s);
        Ok(Flow::Continue)
    }
}

fn undamped_model() -> Model {
    let mut p = paper_vehicle();
    p.front_damper_n_s_per_m = 0.0;
    p.rear_damper_n_s_per_m = 0.0;
    p.front_anti_roll_bar_n_m_per_rad = 9_000.0;
    Model::new(&p, ModelOptions::with_tire_damping(false)).unwrap()
}

fn paper_model() -> Model {
    Model::new(&paper_vehicle(), ModelOptions::default()).unwrap()
}

fn q0() -> Vec7 {
    Vec7::from_column_slice(&[0.02, 0.01, -0.008, 0.004, -0.003, 0.002, 0.005])
}

fn flat() -> impl Iterator<Item = Corners<WheelInput>> {
    std::iter::repeat(Corners::default())
}

fn run(
    model: &Model,
    scheme: Scheme,
    dt: f64,
    t_end: f64,
    input: &mut dyn Iterator<Item = Corners<WheelInput>>,
    init: InitialState,
) -> Vec<StepSample> {
    let opts = SolverOptions {
        scheme,
        dt_s: dt,
        contact: Contact::Linear,
    };
    let mut integ = Integrator::new(model, opts).unwrap();
    let mut keep = Keep::default();
    let steps = (t_end / dt).round() as u64;
    integ.run(input, steps, init, 20.0, &mut keep).unwrap();
    keep.0
}

fn state(s: &StepSample) -> Vec<f64> {
    let b = &s.body;
    let mut v = vec![b.heave_m, b.roll_rad, b.pitch_rad];
    v.extend(s.wheels.0.iter().map(|w| w.hop_m));
    v.extend([
        b.heave_rate_m_per_s,
        b.roll_rate_rad_per_s,
        b.pitch_rate_rad_per_s,
    ]);
    v.extend(s.wheels.0.iter().map(|w| w.hop_rate_m_per_s));
    v
}

fn energy(model: &Model, s: &StepSample) -> f64 {
    let x = state(s);
    let q = Vec7::from_column_slice(&x[..7]);
    let v = Vec7::from_column_slice(&x[7..]);
    0.5 * (v.transpose() * model.mass * v)[(0, 0)]
        + 0.5 * (q.transpose() * model.stiffness * q)[(0, 0)]
}

#[test]
fn val_free_vibration_conserves_energy() {
    let model = undamped_model();
    let init = InitialState::Given {
        q: q0(),
        v: Vec7::zeros(),
    };
    let nm = run(
        &model,
        Scheme::newmark_average_acceleration(),
        1e-3,
        10.0,
        &mut flat(),
        init,
    );
    let e0 = energy(&model, &nm[0]);
    let drift = nm
        .iter()
        .map(|s| (energy(&model, s) - e0).abs() / e0)
        .fold(0.0, f64::max);
    assert!(drift < 1e-11, "Newmark energy drift {drift}");
    let rk = run(&model, Scheme::Rk4, 1e-3, 10.0, &mut flat(), init);
    let drift = (energy(&model, rk.last().unwrap()) - e0).abs() / e0;
    // RK4 damps by about y⁶/144 per step with y = ω h ≈ 0.1 for the wheel modes: ≈ 1e-5 over 10 s.
    assert!(drift > 0.0 && drift < 1e-4, "RK4 energy drift {drift}");
}

/// Exact free response x(t) = expm(A t) x0.
fn exact_free(model: &Model, x0: &[f64], t: f64) -> Vec<f64> {
    let (a, _) = model.state_space();
    let a = DMatrix::from_fn(14, 14, |i, j| a[(i, j)] * t);
    let x = a.exp() * nalgebra::DVector::from_column_slice(x0);
    x.iter().copied().collect()
}

fn max_err(a: &[f64], b: &[f64]) -> f64 {
    let scale = b.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
        / scale
}

#[test]
fn val_convergence_orders_against_matrix_exponential() {
    let model = paper_model();
    let mut x0 = q0().iter().copied().collect::<Vec<_>>();
    x0.extend([0.1, -0.05, 0.02, 0.3, 0.0, -0.2, 0.1]);
    let init = InitialState::Given {
        q: Vec7::from_column_slice(&x0[..7]),
        v: Vec7::from_column_slice(&x0[7..]),
    };
    let t = 0.4;
    let exact = exact_free(&model, &x0, t);
    let err = |scheme: Scheme, dt: f64| {
        max_err(
            &state(
                run(&model, scheme, dt, t, &mut flat(), init)
                    .last()
                    .unwrap(),
            ),
            &exact,
        )
    };
    let nm: Vec<f64> = [2e-3, 1e-3, 5e-4]
        .iter()
        .map(|&dt| err(Scheme::newmark_average_acceleration(), dt))
        .collect();
    let rk: Vec<f64> = [2e-3, 1e-3, 5e-4]
        .iter()
        .map(|&dt| err(Scheme::Rk4, dt))
        .collect();
    // Stated tolerances at dt = 1 ms (relative to the largest state component).
    assert!(nm[1] < 5e-3, "Newmark error {nm:?}");
    assert!(rk[1] < 1e-5, "RK4 error {rk:?}");
    for w in nm.windows(2) {
        let order = (w[0] / w[1]).log2();
        assert!((order - 2.0).abs() < 0.2, "Newmark order {order} ({nm:?})");
    }
    for w in rk.windows(2) {
        let order = (w[0] / w[1]).log2();
        assert!((order - 4.0).abs() < 0.4, "RK4 order {order} ({rk:?})");
    }
}

#[test]
fn val_forced_response_matches_first_order_hold_discretisation() {
    // Road heights linear between steps (as the profile interpolation gives), tire damping off so
    // only y drives the car: the FOH block exponential is then exact (model.md §11.3).
    let mut p = paper_vehicle();
    p.tires.front.damping_n_s_per_m = 0.0;
    p.tires.rear.damping_n_s_per_m = 0.0;
    let model = Model::new(&p, ModelOptions::default()).unwrap();
    let dt = 1e-3;
    let steps = 2000;
    let road = |k: u64, w: usize| {
        let t = k as f64 * dt;
        0.01 * (2.0 * std::f64::consts::PI * (1.3 + 2.1 * w as f64) * t).sin()
            + 0.004 * (2.0 * std::f64::consts::PI * 11.0 * t + w as f64).sin()
    };
    let inputs: Vec<Corners<WheelInput>> = (0..=steps)
        .map(|k| {
            Corners::from_fn(|w| WheelInput {
                z_m: road(k, w.index()),
                zdot_m_per_s: 0.0,
            })
        })
        .collect();
    // FOH: expm([[A, B, 0], [0, 0, I/h], [0, 0, 0]] h).
    let (a, b) = model.state_space();
    let n = 14 + 4 + 4;
    let mut big = DMatrix::zeros(n, n);
    for i in 0..14 {
        for j in 0..14 {
            big[(i, j)] = a[(i, j)] * dt;
        }
        for j in 0..4 {
            big[(i, 14 + j)] = b[(i, j)] * dt;
        }
    }
    for j in 0..4 {
        big[(14 + j, 18 + j)] = 1.0;
    }
    let e = big.exp();
    let phi = e.view((0, 0), (14, 14)).into_owned();
    let g1 = e.view((0, 14), (14, 4)).into_owned();
    let g2 = e.view((0, 18), (14, 4)).into_owned();
    let u = |k: usize| nalgebra::DVector::from_fn(4, |w, _| inputs[k].0[w].z_m);
    // Initial state: static on the first road heights (what the integrator does too).
    let q_init = model
        .stiffness
        .cholesky()
        .unwrap()
        .solve(&(model.road_stiffness * nalgebra::Vector4::from_fn(|w, _| inputs[0].0[w].z_m)));
    let mut x = nalgebra::DVector::zeros(14);
    for i in 0..7 {
        x[i] = q_init[i];
    }
    let mut exact = vec![x.iter().copied().collect::<Vec<_>>()];
    for k in 0..steps as usize {
        x = &phi * &x + (&g1 - &g2) * u(k) + &g2 * u(k + 1);
        exact.push(x.iter().copied().collect());
    }
    for (scheme, tol) in [
        (Scheme::newmark_average_acceleration(), 5e-3),
        (Scheme::Rk4, 5e-6),
    ] {
        let got = run(
            &model,
            scheme,
            dt,
            steps as f64 * dt,
            &mut inputs.clone().into_iter(),
            InitialState::StaticOnRoad,
        );
        let err = got
            .iter()
            .zip(&exact)
            .map(|(s, e)| max_err(&state(s)[..7], &e[..7]))
            .fold(0.0, f64::max);
        assert!(
            err < tol,
            "{scheme:?}: max relative error {err} (tolerance {tol})"
        );
    }
}

#[test]
fn val_constant_road_offset_moves_car_rigidly() {
    let model = paper_model();
    for scheme in [Scheme::newmark_average_acceleration(), Scheme::Rk4] {
        for contact in [Contact::Linear, Contact::Unilateral] {
            let mut integ = Integrator::new(
                &model,
                SolverOptions {
                    scheme,
                    dt_s: 1e-3,
                    contact,
                },
            )
            .unwrap();
            let offset = Corners(
                [WheelInput {
                    z_m: 0.01,
                    zdot_m_per_s: 0.0,
                }; 4],
            );
            let mut keep = Keep::default();
            let init = InitialState::Given {
                q: Vec7::zeros(),
                v: Vec7::zeros(),
            };
            integ
                .run(&mut std::iter::repeat(offset), 8000, init, 10.0, &mut keep)
                .unwrap();
            let last = keep.0.last().unwrap();
            assert!(
                (last.body.heave_m - 0.01).abs() < 1e-7,
                "{scheme:?} {contact:?}: heave {}",
                last.body.heave_m
            );
            assert!(last.body.pitch_rad.abs() < 1e-7 && last.body.roll_rad.abs() < 1e-7);
            for w in &last.wheels.0 {
                assert!((w.hop_m - 0.01).abs() < 1e-7);
                assert!(
                    w.dynamic_load_n.abs() < 1e-3,
                    "dynamic load {}",
                    w.dynamic_load_n
                );
            }
        }
    }
}

#[test]
fn rk4_refuses_unstable_step_and_names_the_limit() {
    let model = paper_model();
    let err = Integrator::new(
        &model,
        SolverOptions {
            scheme: Scheme::Rk4,
            dt_s: 0.05,
            contact: Contact::Unilateral,
        },
    )
    .err()
    .unwrap();
    let SolverError::StepTooLarge { dt_max_s, .. } = err else {
        panic!("{err}")
    };
    let msg = err.to_string();
    assert!(
        msg.contains("dt_s = 0.05 s") && msg.contains("dt_s <="),
        "{msg}"
    );
    // Just below the limit is accepted, just above refused.
    assert!(
        Integrator::new(
            &model,
            SolverOptions {
                scheme: Scheme::Rk4,
                dt_s: dt_max_s * 0.999,
                contact: Contact::Unilateral
            }
        )
        .is_ok()
    );
    assert!(
        Integrator::new(
            &model,
            SolverOptions {
                scheme: Scheme::Rk4,
                dt_s: dt_max_s * 1.001,
                contact: Contact::Unilateral
            }
        )
        .is_err()
    );
    // Newmark average acceleration has no limit; γ < 1/2 is refused; explicit-like β has one.
    assert!(
        Integrator::new(
            &model,
            SolverOptions {
                dt_s: 0.05,
                ..Default::default()
            }
        )
        .is_ok()
    );
    assert!(
        Integrator::new(
            &model,
            SolverOptions {
                scheme: Scheme::Newmark {
                    gamma: 0.4,
                    beta: 0.25
                },
                ..Default::default()
            }
        )
        .is_err()
    );
    assert!(matches!(
        Integrator::new(
            &model,
            SolverOptions {
                scheme: Scheme::Newmark {
                    gamma: 0.5,
                    beta: 0.01
                },
                dt_s: 0.05,
                ..Default::default()
            }
        ),
        Err(SolverError::StepTooLarge { .. })
    ));
    for dt in [0.0, -1e-3, f64::NAN] {
        assert!(matches!(
            Integrator::new(
                &model,
                SolverOptions {
                    dt_s: dt,
                    ..Default::default()
                }
            ),
            Err(SolverError::InvalidOption { .. })
        ));
    }
}

#[test]
fn divergence_and_bad_input_are_errors_naming_step_and_time() {
    // An unstable "car" (dampers of -40 000 N·s/m, which `Model::from_corners` refuses, so the
    // suspension damping is negated in the matrices) must stop with Diverged.
    let base = paper_model();
    let mut corners = base.corners;
    for c in corners.0.iter_mut() {
        c.damper_n_s_per_m = 40_000.0;
    }
    let strong = Model::from_corners(base.body, corners).unwrap();
    let mut unstable = strong.clone();
    unstable.suspension_damping = -strong.suspension_damping;
    unstable.damping = strong.damping - strong.suspension_damping * 2.0;
    let mut integ = Integrator::new(
        &unstable,
        SolverOptions {
            contact: Contact::Linear,
            ..Default::default()
        },
    )
    .unwrap();
    let init = InitialState::Given {
        q: q0(),
        v: Vec7::zeros(),
    };
    let err = integ
        .run(&mut flat(), 10_000_000, init, 10.0, &mut Keep::default())
        .unwrap_err();
    let SolverError::Diverged { step, t_s, .. } = err else {
        panic!("{err}")
    };
    assert!(step > 1 && (t_s - step as f64 * 1e-3).abs() < 1e-12);
    assert!(err.to_string().contains(&format!("step {step}")), "{err}");
    // A NaN road value is refused at its step.
    let model = paper_model();
    let mut integ = Integrator::new(&model, SolverOptions::default()).unwrap();
    let mut inputs = (0..).map(|k: u64| {
        Corners(
            [WheelInput {
                z_m: if k == 100 { f64::NAN } else { 0.0 },
                zdot_m_per_s: 0.0,
            }; 4],
        )
    });
    let err = integ
        .run(
            &mut inputs,
            1000,
            InitialState::StaticOnRoad,
            10.0,
            &mut Keep::default(),
        )
        .unwrap_err();
    assert!(
        matches!(err, SolverError::NonFiniteInput { step: 100, .. }),
        "{err}"
    );
    assert!(err.to_string().contains("t = 0.1 s"), "{err}");
    let mut short = flat().take(10);
    let err = integ
        .run(
            &mut short,
            1000,
            InitialState::StaticOnRoad,
            10.0,
            &mut Keep::default(),
        )
        .unwrap_err();
    assert!(
        matches!(err, SolverError::InputExhausted { step: 10, .. }),
        "{err}"
    );
}

#[test]
fn unilateral_wheel_leaves_the_ground_over_a_drop() {
    // A 5 cm step down under the front-left wheel at speed: the wheel must lose contact briefly,
    // loads are never negative, and the unilateral result converges as dt halves.
    let model = paper_model();
    let road = |t: f64| if t > 0.5 { -0.05 } else { 0.0 };
    let mut results = vec![];
    for dt in [1e-3, 5e-4, 2.5e-4] {
        let mut integ = Integrator::new(
            &model,
            SolverOptions {
                dt_s: dt,
                ..Default::default()
            },
        )
        .unwrap();
        let steps = (1.5 / dt) as u64;
        let mut inputs = (0..=steps).map(|k| {
            let mut c = Corners::<WheelInput>::default();
            c.0[0].z_m = road(k as f64 * dt);
            c
        });
        let mut keep = Keep::default();
        integ
            .run(
                &mut inputs,
                steps,
                InitialState::StaticOnRoad,
                10.0,
                &mut keep,
            )
            .unwrap();
        assert!(
            keep.0
                .iter()
                .all(|s| s.wheels.0.iter().all(|w| w.tire_load_n >= 0.0))
        );
        let airborne = keep.0.iter().filter(|s| !s.wheels.0[0].in_contact).count() as f64 * dt;
        assert!(airborne > 0.005, "FL should be airborne, was {airborne} s");
        let at = |t: f64| keep.0[(t / dt).round() as usize].wheels.0[0].hop_m;
        results.push((airborne, at(0.6), at(1.0)));
    }
    // Convergence: differences shrink as dt halves.
    let d1 = (results[0].1 - results[1].1).abs();
    let d2 = (results[1].1 - results[2].1).abs();
    assert!(d2 < d1 && d2 < 2e-4, "hop at 0.6 s: {results:?}");
    assert!(
        (results[1].0 - results[2].0).abs() < 0.003,
        "airborne time {results:?}"
    );
}

/// The runaway guard (`RUNAWAY_LIMIT_M`) of every integrator alike: a road that jumps by 50 m
/// (a linear drive, not unstable, but one that throws the car beyond any vehicle's travel)
/// stops Newmark's general and fast paths and RK4 at the first check after the jump, a
/// multiple of `RUNAWAY_CHECK_STEPS`, or at the drive's last step if that comes first, with
/// one line naming the time, the step, the corner, the quantity, the value and the bound; a
/// drive that ends before the jump is not refused. Non-finite states are caught at their step
/// (`divergence_and_bad_input_are_errors_naming_step_and_time`).
#[test]
fn runaway_is_checked_every_block_and_at_the_end_by_every_integrator() {
    use ridesim_solver::{DriveStatistics, RUNAWAY_CHECK_STEPS, RUNAWAY_LIMIT_M};
    let model = paper_model();
    let jump_step = 1000u64;
    let road = move |k: u64| {
        Corners(
            [WheelInput {
                z_m: if k >= jump_step { 50.0 } else { 0.0 },
                zdot_m_per_s: 0.0,
            }; 4],
        )
    };
    let schemes = [
        ("newmark fast", Scheme::newmark_average_acceleration(), true),
        (
            "newmark general",
            Scheme::newmark_average_acceleration(),
            false,
        ),
        ("rk4", Scheme::Rk4, false),
    ];
    let first_check = jump_step.div_ceil(RUNAWAY_CHECK_STEPS) * RUNAWAY_CHECK_STEPS;
    assert_eq!(first_check, 1024);
    for contact in [Contact::Linear, Contact::Unilateral] {
        for (name, scheme, fast) in schemes {
            for (steps, want) in [
                (5000u64, Some(first_check)),
                (1010, Some(1010)),
                (jump_step - 1, None),
            ] {
                let opts = SolverOptions {
                    scheme,
                    dt_s: 1e-3,
                    contact,
                };
                let mut integ = Integrator::new(&model, opts).unwrap().with_fast_path(fast);
                let mut stats = DriveStatistics::new(1e-3, 0.0, model.static_tire_load_n);
                let r = integ.run_with_statistics(
                    &mut (0..).map(road),
                    steps,
                    InitialState::StaticOnRoad,
                    20.0,
                    &mut stats,
                    &mut Keep::default(),
                );
                let case = format!("{name}, {contact:?}, {steps} steps");
                match (r, want) {
                    (Ok(done), None) => assert_eq!(done, steps, "{case}"),
                    (Err(e), Some(at)) => {
                        let text = e.to_string();
                        let SolverError::Diverged {
                            step,
                            dof,
                            quantity,
                            value,
                            limit,
                            unit,
                            ..
                        } = e
                        else {
                            panic!("{case}: {text}")
                        };
                        assert_eq!(step, at, "{case}: {text}");
                        assert_eq!((dof, unit, limit), ("fl", "m", RUNAWAY_LIMIT_M), "{case}");
                        assert!(value.abs() > RUNAWAY_LIMIT_M, "{case}: {text}");
                        let t = format!("{}", at as f64 * 1e-3);
                        assert!(
                            text.starts_with(&format!(
                                "integration diverged at t = {t} s (step {at}): the {quantity} at wheel fl is "
                            )) && text.contains("m, beyond the runaway bound of ±10 m")
                                && !text.contains('\n'),
                            "{case}: {text}"
                        );
                    }
                    (r, want) => panic!("{case}: {r:?}, want {want:?}"),
                }
            }
        }
    }
}

/// A non-finite state names the coordinate, its kind and its value.
#[test]
fn a_non_finite_state_names_the_coordinate_and_its_value() {
    let model = paper_model();
    let mut integ = Integrator::new(&model, SolverOptions::default()).unwrap();
    let mut q = Vec7::zeros();
    q[4] = f64::INFINITY;
    let err = integ
        .run(
            &mut flat(),
            10,
            InitialState::Given {
                q,
                v: Vec7::zeros(),
            },
            10.0,
            &mut Keep::default(),
        )
        .unwrap_err();
    let text = err.to_string();
    let SolverError::Diverged { step, dof, .. } = err else {
        panic!("{text}")
    };
    assert_eq!((step, dof), (1, "heave"), "{text}");
    assert!(
        text.starts_with("integration diverged at t = 0.001 s (step 1): the ")
            && text.contains(" is not finite (")
            && !text.contains('\n'),
        "{text}"
    );
}
