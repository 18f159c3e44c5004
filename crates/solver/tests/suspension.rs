//! Validation of the nonlinear suspension elements (issue 11): a quarter car and the full car
//! with a bilinear damper, bump and rebound stops, driven over a cosine bump that engages the
//! bump stop, against an independent reference written here (the corner forces summed into
//! the equations of motion directly, not through the model's matrices, integrated by RK4 at
//! 10 µs with every kink of the force laws, every stop engagement and every tire lift-off
//! located by bisection to 1e-13 s and stepped onto); the energy balance; the order of
//! convergence in dt; Newmark against RK4; the Newmark iteration counts. Figures quoted in
//! docs/suspension.md come from `RIDESIM_PRINT=1 cargo test -p ridesim-solver --release --test
//! suspension -- --nocapture`.

mod common;

use ridesim_model::{
    Corners, Curve, Model, ModelOptions, STANDARD_GRAVITY_M_PER_S2, StopSpec, VehicleParams, Wheel,
    WheelInput, paper_vehicle,
};
use ridesim_solver::{
    Contact, Flow, InitialState, Integrator, Observer, ObserverError, Scheme, SolverOptions,
    StepSample,
};

const SPEED_M_PER_S: f64 = 10.0;
/// The bump: a (1 − cos) bump of this height and length, its start reached at `BUMP_T0_S`.
const BUMP_HEIGHT_M: f64 = 0.06;
const BUMP_LENGTH_M: f64 = 1.0;
const BUMP_T0_S: f64 = 0.1;
const DURATION_S: f64 = 1.2;

/// Compression positive: rebound 2600 N·s/m, compression 900 N·s/m (2.9:1).
const DAMPER: [[f64; 2]; 3] = [[-1.0, -2600.0], [0.0, 0.0], [1.0, 900.0]];
const BUMP_CLEARANCE_M: f64 = 0.025;
const BUMP_CURVE: [[f64; 2]; 3] = [[0.0, 0.0], [0.01, 1000.0], [0.02, 4000.0]];
const REBOUND_CLEARANCE_M: f64 = 0.02;
const REBOUND_CURVE: [[f64; 2]; 2] = [[0.0, 0.0], [0.01, 3000.0]];

fn print() -> bool {
    std::env::var_os("RIDESIM_PRINT").is_some()
}

fn stop(clearance_m: f64, curve: &[[f64; 2]]) -> StopSpec {
    StopSpec {
        clearance_m,
        curve: Curve::new(curve.to_vec()),
    }
}

/// The paper car with the test's elements on both axles.
fn nonlinear(mut p: VehicleParams) -> VehicleParams {
    for axle in [0, 1] {
        let d = Some(Curve::new(DAMPER.to_vec()));
        let b = Some(stop(BUMP_CLEARANCE_M, &BUMP_CURVE));
        let r = Some(stop(REBOUND_CLEARANCE_M, &REBOUND_CURVE));
        if axle == 0 {
            (
                p.front_damper_curve,
                p.front_bump_stop,
                p.front_rebound_stop,
            ) = (d, b, r);
        } else {
            (p.rear_damper_curve, p.rear_bump_stop, p.rear_rebound_stop) = (d, b, r);
        }
    }
    p
}

/// A symmetric car (CG mid-wheelbase, equal axles): with the same road under all four wheels it
/// is four quarter cars of a quarter of the body mass each.
fn symmetric() -> VehicleParams {
    let mut p = paper_vehicle();
    let half = p.wheelbase_m() / 2.0;
    p.cg_to_front_axle_m = half;
    p.cg_to_rear_axle_m = half;
    p.rear_spring_n_per_m = p.front_spring_n_per_m;
    p.rear_track_m = p.front_track_m;
    p.rear_unsprung_mass_kg = p.front_unsprung_mass_kg;
    p.tires.rear = p.tires.front.clone();
    p
}

/// The bump's height and rate at time t (road start reached at t0).
fn bump(t_s: f64, t0_s: f64) -> (f64, f64) {
    let period = BUMP_LENGTH_M / SPEED_M_PER_S;
    let u = (t_s - t0_s) / period;
    if (0.0..1.0).contains(&u) {
        let w = 2.0 * std::f64::consts::PI / period;
        (
            0.5 * BUMP_HEIGHT_M * (1.0 - (w * (t_s - t0_s)).cos()),
            0.5 * BUMP_HEIGHT_M * w * (w * (t_s - t0_s)).sin(),
        )
    } else {
        (0.0, 0.0)
    }
}

/// Which wheels meet the bump and when.
#[derive(Clone, Copy, PartialEq)]
enum Road {
    /// All four wheels at once (the quarter-car case).
    AllWheels,
    /// The left wheels, the rear one delayed by the wheelbase (heave, roll and pitch).
    LeftTrack,
    /// A flat road (for a free response from an initial velocity).
    Flat,
}

fn road_at(road: Road, wheelbase_m: f64, w: usize, t_s: f64) -> (f64, f64) {
    match road {
        Road::AllWheels => bump(t_s, BUMP_T0_S),
        Road::LeftTrack => match w {
            0 => bump(t_s, BUMP_T0_S),
            2 => bump(t_s, BUMP_T0_S + wheelbase_m / SPEED_M_PER_S),
            _ => (0.0, 0.0),
        },
        Road::Flat => (0.0, 0.0),
    }
}

// ---------------------------------------------------------------------------------------------
// The independent reference: the equations of motion from the corner forces.

/// A piecewise-linear curve, extrapolated linearly: (segment, value).
fn pwl(points: &[[f64; 2]], x: f64) -> (usize, f64) {
    let mut i = 0;
    while i + 2 < points.len() && x >= points[i + 1][0] {
        i += 1;
    }
    let [x0, y0] = points[i];
    let [x1, y1] = points[i + 1];
    (i, y0 + (y1 - y0) / (x1 - x0) * (x - x0))
}

/// ∫₀^p of a curve starting at (0, 0), exact (piecewise quadratic).
fn pwl_integral(points: &[[f64; 2]], p: f64) -> f64 {
    let mut sum = 0.0;
    let mut x = 0.0;
    let mut y = 0.0;
    for (i, w) in points.windows(2).enumerate() {
        let last = i + 2 == points.len();
        let end = if last { p } else { p.min(w[1][0]) };
        if end <= x {
            break;
        }
        let slope = (w[1][1] - w[0][1]) / (w[1][0] - w[0][0]);
        let y_end = y + slope * (end - x);
        sum += 0.5 * (y + y_end) * (end - x);
        x = end;
        y = y_end;
    }
    sum
}

struct Corner {
    x_m: f64,
    y_m: f64,
    m_u: f64,
    k: f64,
    c: f64,
    kt: f64,
    ct: f64,
    f_static: f64,
    nonlinear: bool,
}

struct Reference {
    m: f64,
    ix: f64,
    iy: f64,
    corners: Vec<Corner>,
    road: Road,
    wheelbase_m: f64,
    unilateral: bool,
}

/// State [z, φ, θ, z_FL, z_FR, z_RL, z_RR, then the rates].
type State = [f64; 14];

impl Reference {
    fn new(p: &VehicleParams, road: Road, unilateral: bool, tire_damping: bool) -> Self {
        let g = STANDARD_GRAVITY_M_PER_S2;
        let l = p.cg_to_front_axle_m + p.cg_to_rear_axle_m;
        let corners = (0..4)
            .map(|i| {
                let front = i < 2;
                let left = i % 2 == 0;
                let tire = if front { &p.tires.front } else { &p.tires.rear };
                let m_u = if front {
                    p.front_unsprung_mass_kg
                } else {
                    p.rear_unsprung_mass_kg
                };
                // The lever split of the body weight, exact for a left/right-symmetric car.
                let share = if front {
                    p.cg_to_rear_axle_m / l
                } else {
                    p.cg_to_front_axle_m / l
                };
                let half_track = if front {
                    p.front_track_m
                } else {
                    p.rear_track_m
                } / 2.0;
                Corner {
                    x_m: if front {
                        p.cg_to_front_axle_m
                    } else {
                        -p.cg_to_rear_axle_m
                    },
                    y_m: if left { half_track } else { -half_track },
                    m_u,
                    k: if front {
                        p.front_spring_n_per_m
                    } else {
                        p.rear_spring_n_per_m
                    },
                    c: if front {
                        p.front_damper_n_s_per_m
                    } else {
                        p.rear_damper_n_s_per_m
                    },
                    kt: tire.vertical_stiffness_n_per_m,
                    ct: if tire_damping {
                        tire.damping_n_s_per_m
                    } else {
                        0.0
                    },
                    f_static: p.sprung_mass_kg * g * share / 2.0 + m_u * g,
                    nonlinear: p.front_damper_curve.is_some(),
                }
            })
            .collect();
        Reference {
            m: p.sprung_mass_kg,
            ix: p.roll_inertia_kg_m2,
            iy: p.pitch_inertia_kg_m2,
            corners,
            road,
            wheelbase_m: l,
            unilateral,
        }
    }

    /// Compression and its rate at corner i.
    fn compression(&self, x: &State, i: usize) -> (f64, f64) {
        let c = &self.corners[i];
        let body = x[0] + c.y_m * x[1] - c.x_m * x[2];
        let body_rate = x[7] + c.y_m * x[8] - c.x_m * x[9];
        (x[3 + i] - body, x[10 + i] - body_rate)
    }

    /// (damper, bump, rebound) forces at corner i, and the segment signature of the laws.
    fn element_forces(&self, x: &State, i: usize) -> ([f64; 3], u64) {
        let c = &self.corners[i];
        let (s, sd) = self.compression(x, i);
        if !c.nonlinear {
            return ([c.c * sd, 0.0, 0.0], 0);
        }
        let (ds, d) = pwl(&DAMPER, sd);
        let pb = s - BUMP_CLEARANCE_M;
        let (bs, b) = if pb > 0.0 {
            let (k, f) = pwl(&BUMP_CURVE, pb);
            (k + 1, f)
        } else {
            (0, 0.0)
        };
        let pr = -s - REBOUND_CLEARANCE_M;
        let (rs, r) = if pr > 0.0 {
            let (k, f) = pwl(&REBOUND_CURVE, pr);
            (k + 1, f)
        } else {
            (0, 0.0)
        };
        ([d, b, r], (ds as u64) | (bs as u64) << 4 | (rs as u64) << 8)
    }

    /// Total tire load at corner i (linear law), N.
    fn tire_load(&self, x: &State, i: usize, t: f64) -> f64 {
        let c = &self.corners[i];
        let (y, yd) = road_at(self.road, self.wheelbase_m, i, t);
        c.f_static + c.kt * (y - x[3 + i]) + c.ct * (yd - x[10 + i])
    }

    /// The signature of every kink at this state: force-law segments and tire contact.
    fn signature(&self, x: &State, t: f64) -> u64 {
        (0..4)
            .map(|i| {
                let (_, sig) = self.element_forces(x, i);
                let contact = self.unilateral && self.tire_load(x, i, t) > 0.0;
                (sig | (contact as u64) << 12) << (16 * i)
            })
            .fold(0, |a, b| a ^ b)
    }

    fn rhs(&self, x: &State, t: f64) -> State {
        let mut d = [0.0; 14];
        d[..7].copy_from_slice(&x[7..]);
        let (mut fz, mut mx, mut my) = (0.0, 0.0, 0.0);
        for (i, c) in self.corners.iter().enumerate() {
            let (s, _) = self.compression(x, i);
            let ([damper, bump, rebound], _) = self.element_forces(x, i);
            // Compression-positive suspension force (dynamic part): up on the body, down on
            // the wheel.
            let f = c.k * s + damper + bump - rebound;
            let load = self.tire_load(x, i, t);
            let load = if self.unilateral { load.max(0.0) } else { load };
            d[10 + i] = (-f + load - c.f_static) / c.m_u;
            fz += f;
            mx += c.y_m * f;
            my += -c.x_m * f;
        }
        d[7] = fz / self.m;
        d[8] = mx / self.ix;
        d[9] = my / self.iy;
        d
    }

    fn rk4(&self, x: &State, t: f64, h: f64) -> State {
        let add = |a: &State, b: &State, s: f64| -> State {
            let mut r = *a;
            for k in 0..14 {
                r[k] += s * b[k];
            }
            r
        };
        let k1 = self.rhs(x, t);
        let k2 = self.rhs(&add(x, &k1, h / 2.0), t + h / 2.0);
        let k3 = self.rhs(&add(x, &k2, h / 2.0), t + h / 2.0);
        let k4 = self.rhs(&add(x, &k3, h), t + h);
        let mut r = *x;
        for k in 0..14 {
            r[k] += h / 6.0 * (k1[k] + 2.0 * k2[k] + 2.0 * k3[k] + k4[k]);
        }
        r
    }

    /// Advances from t by h in RK4 substeps of at most `h_max`, each split where a kink is
    /// crossed (located by bisection to 1e-13 s) so that no RK4 step straddles one.
    fn advance(&self, x: &mut State, t: f64, h: f64, h_max: f64) {
        let n = (h / h_max).ceil() as usize;
        let sub = h / n as f64;
        for j in 0..n {
            let mut t0 = t + j as f64 * sub;
            let t_end = t + (j + 1) as f64 * sub;
            while t_end - t0 > 1e-15 {
                let step = t_end - t0;
                let sig0 = self.signature(x, t0);
                let trial = self.rk4(x, t0, step);
                if self.signature(&trial, t0 + step) == sig0 {
                    *x = trial;
                    break;
                }
                let (mut lo, mut hi) = (0.0, step);
                while hi - lo > 1e-13 {
                    let mid = 0.5 * (lo + hi);
                    if self.signature(&self.rk4(x, t0, mid), t0 + mid) == sig0 {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                // Step onto the far side of the kink.
                *x = self.rk4(x, t0, hi);
                t0 += hi;
            }
        }
    }

    /// The reference at the solver's sample times k·dt.
    fn solve(&self, dt: f64, steps: u64, h_max: f64) -> Vec<State> {
        self.solve_from([0.0; 14], dt, steps, h_max)
    }

    /// As [`Reference::solve`] from the state `x`.
    fn solve_from(&self, mut x: State, dt: f64, steps: u64, h_max: f64) -> Vec<State> {
        let mut out = vec![x];
        for k in 0..steps {
            self.advance(&mut x, k as f64 * dt, dt, h_max);
            out.push(x);
        }
        out
    }
}

// ---------------------------------------------------------------------------------------------
// The solver under test.

#[derive(Default)]
struct Record {
    states: Vec<State>,
    samples: Vec<StepSample>,
}

impl Observer for Record {
    fn observe(&mut self, s: &StepSample) -> Result<Flow, ObserverError> {
        let b = &s.body;
        let mut x = [0.0; 14];
        x[0] = b.heave_m;
        x[1] = b.roll_rad;
        x[2] = b.pitch_rad;
        x[7] = b.heave_rate_m_per_s;
        x[8] = b.roll_rate_rad_per_s;
        x[9] = b.pitch_rate_rad_per_s;
        for w in Wheel::ALL {
            x[3 + w.index()] = s.wheels[w].hop_m;
            x[10 + w.index()] = s.wheels[w].hop_rate_m_per_s;
        }
        self.states.push(x);
        self.samples.push(*s);
        Ok(Flow::Continue)
    }
}

struct Run {
    rec: Record,
    iterations: Option<ridesim_solver::IterationStats>,
}

fn simulate(p: &VehicleParams, road: Road, scheme: Scheme, contact: Contact, dt: f64) -> Run {
    simulate_from(p, road, scheme, contact, dt, InitialState::StaticOnRoad)
}

fn simulate_from(
    p: &VehicleParams,
    road: Road,
    scheme: Scheme,
    contact: Contact,
    dt: f64,
    initial: InitialState,
) -> Run {
    let model = Model::new(p, ModelOptions::default()).unwrap();
    let steps = (DURATION_S / dt).round() as u64;
    let l = p.wheelbase_m();
    let mut inputs = (0..=steps).map(|k| {
        Corners::from_fn(|w| {
            let (z, zd) = road_at(road, l, w.index(), k as f64 * dt);
            WheelInput {
                z_m: z,
                zdot_m_per_s: zd,
            }
        })
    });
    let opts = SolverOptions {
        scheme,
        dt_s: dt,
        contact,
    };
    let mut integ = Integrator::new(&model, opts)
        .unwrap()
        .with_road_nodes(false);
    let mut rec = Record::default();
    let done = integ
        .run(&mut inputs, steps, initial, SPEED_M_PER_S, &mut rec)
        .unwrap();
    assert_eq!(done, steps);
    Run {
        rec,
        iterations: integ.iteration_stats(),
    }
}

/// The largest difference over time of each coordinate, relative to that coordinate's largest
/// magnitude in the reference; the maximum over heave, roll, pitch and the wheels (only the
/// excited coordinates: those whose reference peak exceeds 1e-6 of the largest).
fn relative_error(got: &[State], want: &[State], stride: usize) -> f64 {
    let mut worst: f64 = 0.0;
    let peaks: Vec<f64> = (0..7)
        .map(|k| want.iter().map(|x| x[k].abs()).fold(0.0, f64::max))
        .collect();
    let top = peaks.iter().cloned().fold(0.0, f64::max);
    for k in 0..7 {
        if peaks[k] < 1e-6 * top {
            continue;
        }
        let e = got
            .iter()
            .step_by(stride)
            .zip(want.iter())
            .map(|(a, b)| (a[k] - b[k]).abs())
            .fold(0.0, f64::max);
        worst = worst.max(e / peaks[k]);
    }
    worst
}

fn peak_bump_force(samples: &[StepSample]) -> f64 {
    samples
        .iter()
        .flat_map(|s| s.wheels.0.iter().map(|w| w.bump_stop_force_n))
        .fold(0.0, f64::max)
}

fn reference_peak_bump_force(r: &Reference, states: &[State]) -> f64 {
    states
        .iter()
        .flat_map(|x| (0..4).map(|i| r.element_forces(x, i).0[1]))
        .fold(0.0, f64::max)
}

const REF_H_S: f64 = 1e-5;

/// A number printed in scientific notation in `{:?}`.
#[derive(Clone, Copy)]
struct Sci(f64);

impl std::fmt::Debug for Sci {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:.3e}", self.0)
    }
}

#[test]
fn val_quarter_car_bump_stop_against_reference() {
    // Four identical quarter cars: the symmetric car on the same road under all wheels.
    let p = nonlinear(symmetric());
    let reference = Reference::new(&p, Road::AllWheels, true, true);
    let dt = 2.5e-4;
    let steps = (DURATION_S / dt).round() as u64;
    let want = reference.solve(dt, steps, REF_H_S);
    // The reference is converged: halving its step changes it by < 1e-9 of the peaks.
    let finer = reference.solve(dt, steps, REF_H_S / 2.0);
    let self_error = relative_error(&finer, &want, 1);
    assert!(self_error < 1e-9, "reference not converged: {self_error:e}");
    let peak_ref = reference_peak_bump_force(&reference, &want);
    assert!(peak_ref > 2000.0, "the bump stop must engage: {peak_ref} N");
    for (scheme, tol) in [
        (Scheme::newmark_average_acceleration(), 1e-4),
        (Scheme::Rk4, 1e-4),
    ] {
        let run = simulate(&p, Road::AllWheels, scheme, Contact::Unilateral, dt);
        let e = relative_error(&run.rec.states, &want, 1);
        let peak = peak_bump_force(&run.rec.samples);
        let peak_e = (peak - peak_ref).abs() / peak_ref;
        // Roll and pitch stay zero: the corners are independent quarter cars.
        let rp = run
            .rec
            .states
            .iter()
            .map(|x| x[1].abs().max(x[2].abs()))
            .fold(0.0, f64::max);
        if print() {
            println!(
                "quarter car {} dt {dt}: max rel error {e:.2e}, peak bump force {peak:.1} N (ref {peak_ref:.1} N, {peak_e:.2e}), |roll|,|pitch| <= {rp:.1e}",
                scheme.name()
            );
        }
        assert!(e < tol, "{}: {e:e}", scheme.name());
        assert!(peak_e < tol, "{}: {peak} vs {peak_ref}", scheme.name());
        assert!(rp < 1e-12, "{rp:e}");
    }
}

#[test]
fn val_full_car_bump_stop_against_reference() {
    let p = nonlinear(paper_vehicle());
    let reference = Reference::new(&p, Road::LeftTrack, true, true);
    let dt = 2.5e-4;
    let steps = (DURATION_S / dt).round() as u64;
    let want = reference.solve(dt, steps, REF_H_S);
    let peak_ref = reference_peak_bump_force(&reference, &want);
    assert!(peak_ref > 2000.0, "the bump stop must engage: {peak_ref} N");
    for scheme in [Scheme::newmark_average_acceleration(), Scheme::Rk4] {
        let run = simulate(&p, Road::LeftTrack, scheme, Contact::Unilateral, dt);
        let e = relative_error(&run.rec.states, &want, 1);
        let peak = peak_bump_force(&run.rec.samples);
        let peak_e = (peak - peak_ref).abs() / peak_ref;
        if print() {
            println!(
                "full car {} dt {dt}: max rel error {e:.2e}, peak bump force {peak:.1} N (ref {peak_ref:.1} N, {peak_e:.2e})",
                scheme.name()
            );
        }
        assert!(e < 1e-4, "{}: {e:e}", scheme.name());
        assert!(peak_e < 1e-4, "{}: {peak} vs {peak_ref}", scheme.name());
        // The sample's forces are the reference's laws at the sample's state.
        for (s, x) in run.rec.samples.iter().zip(&run.rec.states) {
            for w in Wheel::ALL {
                let ([d, b, r], _) = reference.element_forces(x, w.index());
                let ws = &s.wheels[w];
                for (got, want) in [
                    (ws.damper_force_n, d),
                    (ws.bump_stop_force_n, b),
                    (ws.rebound_stop_force_n, r),
                ] {
                    assert!(
                        (got - want).abs() <= 1e-9 * (1.0 + want.abs()),
                        "{got} {want}"
                    );
                }
            }
        }
    }
}

/// The observed order of each scheme, from the errors at dt = 0.8, 0.4 and 0.2 ms against the
/// reference, (a) over the bump (stops engaged, tire lifting off) and (b) in the free response
/// from the body lifted by 40 mm (the rebound stops engaged) and an upward front-left
/// wheel velocity of 4 m/s (into the bump stop) on a flat road. Newmark average acceleration
/// is second order in both. RK4 is second order in both: over the bump because the solver knows
/// the road at the step ends only and gives RK4's mid-step stages their mean (an O(h²) error of
/// any smooth input), and in the free response because every force law has kinks (the force is
/// continuous, its slope jumps at a stop's engagement, the damper's knee and zero, a tire's
/// lift-off): the acceleration then has a kink inside a step, which a quadrature rule of any
/// order integrates with an O(h²) local error, and a fixed number of such steps costs O(h²)
/// globally; where the kink falls in its step scatters the observed order (1.6–2.2 here).
#[test]
fn val_convergence_order_in_dt() {
    let p = nonlinear(paper_vehicle());
    let base = 1e-4;
    let steps = (DURATION_S / base).round() as u64;
    let dts = [8e-4, 4e-4, 2e-4];
    let mut kick = [0.0; 14];
    kick[0] = 0.04;
    kick[10] = 4.0;
    let mut kick_q = ridesim_model::Vec7::zeros();
    kick_q[0] = 0.04;
    let mut kick_v = ridesim_model::Vec7::zeros();
    kick_v[3] = 4.0;
    let kicked = InitialState::Given {
        q: kick_q,
        v: kick_v,
    };
    for (road, initial, x0) in [
        (Road::LeftTrack, InitialState::StaticOnRoad, [0.0; 14]),
        (Road::Flat, kicked, kick),
    ] {
        let reference = Reference::new(&p, road, true, true);
        let want = reference.solve_from(x0, base, steps, REF_H_S);
        if road == Road::Flat {
            let peak = reference_peak_bump_force(&reference, &want);
            let reb = want
                .iter()
                .map(|x| reference.element_forces(x, 0).0[2])
                .fold(0.0, f64::max);
            if print() {
                println!(
                    "free response: peak bump force {peak:.1} N, peak FL rebound force {reb:.1} N"
                );
            }
            assert!(peak > 500.0 && reb > 1000.0, "{peak} {reb}");
        }
        for (scheme, lo, hi) in [
            (Scheme::newmark_average_acceleration(), 1.8, 2.3),
            (Scheme::Rk4, 1.4, 3.0),
        ] {
            let errors: Vec<Sci> = dts
                .iter()
                .map(|&dt| {
                    let run = simulate_from(&p, road, scheme, Contact::Unilateral, dt, initial);
                    let stride = (dt / base).round() as usize;
                    let want_on: Vec<State> = want.iter().step_by(stride).copied().collect();
                    Sci(relative_error(&run.rec.states, &want_on, 1))
                })
                .collect();
            let orders: Vec<f64> = errors
                .windows(2)
                .map(|e| (e[0].0 / e[1].0).log2())
                .collect();
            if print() {
                println!(
                    "order {} {}: errors {errors:?} at dt {dts:?}, observed orders {orders:.2?}",
                    scheme.name(),
                    if road == Road::Flat {
                        "free response"
                    } else {
                        "bump"
                    }
                );
            }
            let last = *orders.last().unwrap();
            assert!(
                (lo..=hi).contains(&last),
                "{}: {orders:?} {errors:?}",
                scheme.name()
            );
        }
    }
}

/// Energy balance: the work of the road minus what the dampers (curve and tire) dissipate is the
/// change of kinetic energy plus potential (springs, tires, stops), with linear contact (the
/// potential of a tire that can lift off is not a quadratic).
#[test]
fn val_energy_balance() {
    let p = nonlinear(paper_vehicle());
    let model = Model::new(&p, ModelOptions::default()).unwrap();
    for (scheme, dt, tol) in [
        (Scheme::newmark_average_acceleration(), 2.5e-4, 1e-4),
        (Scheme::Rk4, 2.5e-4, 1e-4),
    ] {
        let run = simulate(&p, Road::LeftTrack, scheme, Contact::Linear, dt);
        let energy = |s: &StepSample| -> f64 {
            let b = &s.body;
            let mut e = 0.5 * p.sprung_mass_kg * b.heave_rate_m_per_s.powi(2)
                + 0.5 * p.roll_inertia_kg_m2 * b.roll_rate_rad_per_s.powi(2)
                + 0.5 * p.pitch_inertia_kg_m2 * b.pitch_rate_rad_per_s.powi(2);
            for w in Wheel::ALL {
                let ws = &s.wheels[w];
                let c = &model.corners[w];
                let comp = -ws.suspension_travel_m;
                e += 0.5 * c.unsprung_mass_kg * ws.hop_rate_m_per_s.powi(2)
                    + 0.5 * c.spring_n_per_m * comp * comp
                    + 0.5 * c.tire_stiffness_n_per_m * ws.tire_deflection_m.powi(2)
                    + pwl_integral(&BUMP_CURVE, comp - BUMP_CLEARANCE_M)
                    + pwl_integral(&REBOUND_CURVE, -comp - REBOUND_CLEARANCE_M);
            }
            e
        };
        // Road power in, dissipation out (trapezoid rule over the samples).
        let power = |s: &StepSample| -> (f64, f64) {
            let mut road = 0.0;
            let mut diss = 0.0;
            for w in Wheel::ALL {
                let ws = &s.wheels[w];
                let ct = model.corners[w].tire_damping_n_s_per_m;
                let rel = ws.road_rate_m_per_s - ws.hop_rate_m_per_s;
                road += ws.dynamic_load_n * ws.road_rate_m_per_s;
                diss += ct * rel * rel + ws.damper_force_n * ws.compression_rate_m_per_s;
            }
            (road, diss)
        };
        let (mut work, mut dissipated, mut scale) = (0.0, 0.0, 0.0f64);
        let mut worst: f64 = 0.0;
        let e0 = energy(&run.rec.samples[0]);
        for pair in run.rec.samples.windows(2) {
            let (r0, d0) = power(&pair[0]);
            let (r1, d1) = power(&pair[1]);
            work += 0.5 * dt * (r0 + r1);
            dissipated += 0.5 * dt * (d0 + d1);
            let e = energy(&pair[1]) - e0;
            scale = scale.max(work.abs()).max(dissipated.abs());
            worst = worst.max((work - dissipated - e).abs());
        }
        let rel = worst / scale;
        if print() {
            println!(
                "energy {} dt {dt}: road work {work:.3} J, dissipated {dissipated:.3} J, final energy change {:.3e} J, worst imbalance {worst:.3e} J = {rel:.2e} of the road work",
                scheme.name(),
                energy(run.rec.samples.last().unwrap()) - e0
            );
        }
        assert!(rel < tol, "{}: {rel:e}", scheme.name());
        assert!(dissipated > 0.0 && work > 0.0);
    }
}

#[test]
fn val_newmark_against_rk4_and_iteration_counts() {
    let p = nonlinear(paper_vehicle());
    let dt = 5e-4;
    let nm = simulate(
        &p,
        Road::LeftTrack,
        Scheme::newmark_average_acceleration(),
        Contact::Unilateral,
        dt,
    );
    let rk = simulate(&p, Road::LeftTrack, Scheme::Rk4, Contact::Unilateral, dt);
    let e = relative_error(&nm.rec.states, &rk.rec.states, 1);
    let it = nm
        .iterations
        .expect("Newmark with nonlinear elements counts");
    assert!(rk.iterations.is_none());
    if print() {
        println!(
            "newmark vs rk4 dt {dt}: max rel difference {e:.2e}; iterations: {} steps, {} in all, mean {:.3}, max {}, unconverged {}",
            it.steps,
            it.iterations,
            it.mean_iterations_per_step(),
            it.max_iterations_per_step,
            it.unconverged_steps
        );
    }
    assert!(e < 3e-4, "{e:e}");
    assert_eq!(it.steps, (DURATION_S / dt).round() as u64);
    assert_eq!(it.unconverged_steps, 0);
    assert_eq!(it.first_unconverged_step, None);
    assert!(
        it.max_iterations_per_step >= 2,
        "the stops switch segments: {it:?}"
    );
    assert!(it.mean_iterations_per_step() < 1.1, "{it:?}");
    assert!(it.max_iterations_per_step <= 4, "{it:?}");
}

/// A damper curve that is the linear damper (c·ṡ through the origin) gives the linear results
/// to round-off, through the nonlinear code path.
#[test]
fn linear_damper_curve_matches_the_linear_damper() {
    let p = paper_vehicle();
    let mut q = p.clone();
    let c = p.front_damper_n_s_per_m;
    q.front_damper_curve = Some(Curve::new(vec![[-1.0, -c], [0.0, 0.0], [1.0, c]]));
    let c = p.rear_damper_n_s_per_m;
    q.rear_damper_curve = Some(Curve::new(vec![[-1.0, -c], [0.0, 0.0], [1.0, c]]));
    // A stop that is never reached.
    q.front_bump_stop = Some(stop(0.9, &BUMP_CURVE));
    for scheme in [Scheme::newmark_average_acceleration(), Scheme::Rk4] {
        let a = simulate(&p, Road::LeftTrack, scheme, Contact::Unilateral, 5e-4);
        let b = simulate(&q, Road::LeftTrack, scheme, Contact::Unilateral, 5e-4);
        let e = relative_error(&b.rec.states, &a.rec.states, 1);
        assert!(e < 1e-9, "{}: {e:e}", scheme.name());
        for (sa, sb) in a.rec.samples.iter().zip(&b.rec.samples) {
            for w in Wheel::ALL {
                let (fa, fb) = (sa.wheels[w].damper_force_n, sb.wheels[w].damper_force_n);
                assert!((fa - fb).abs() < 1e-6 * (1.0 + fa.abs()), "{fa} {fb}");
                assert_eq!(sb.wheels[w].bump_stop_force_n, 0.0);
            }
        }
    }
}

/// RK4's stability limit takes the stiffest segments of the stops and the steepest damper
/// segment into account, and still allows the usual steps for the `sedan-nonlinear` preset.
#[test]
fn rk4_stability_limit_with_the_elements() {
    let linear = Model::new(&paper_vehicle(), ModelOptions::default()).unwrap();
    let nl = Model::new(
        &ridesim_model::builtin_vehicle("sedan-nonlinear").unwrap(),
        ModelOptions::default(),
    )
    .unwrap();
    let opts = SolverOptions {
        scheme: Scheme::Rk4,
        dt_s: 1e-3,
        contact: Contact::Unilateral,
    };
    let (h_linear, _) = Integrator::new(&linear, opts)
        .unwrap()
        .rk4_stability_limit();
    let (h_nl, _) = Integrator::new(&nl, opts).unwrap().rk4_stability_limit();
    if print() {
        println!("rk4 stability limit: paper {h_linear:.5} s, sedan-nonlinear {h_nl:.5} s");
    }
    assert!(h_nl < h_linear, "{h_nl} {h_linear}");
    assert!(h_nl > 2e-3, "{h_nl}");
}

/// Issue 27 item 1 at the library level: the stop curve [[0, 0], [1e-9, 1e8]] (1e17 N/m, which
/// the vehicle validation now refuses; put into the model's elements here, as a library user
/// building a `Model` by hand could) as the front-left rebound stop with no clearance ran the
/// average-acceleration Newmark scheme away (each engagement gains energy) to a load RMS of
/// 3.9e99 N with success. Both Newmark paths now stop with `Diverged`, naming the step, the
/// corner and a value beyond the runaway bound, at the same step; RK4 refuses the model up
/// front (its stability limit). The same stop of 1e6 N/m drives through.
#[test]
fn a_stop_too_stiff_for_the_step_is_a_divergence_not_a_result() {
    use ridesim_solver::{DriveStatistics, RUNAWAY_CHECK_STEPS, RUNAWAY_LIMIT_M};
    struct NoObserver;
    impl Observer for NoObserver {
        fn observe(&mut self, _: &StepSample) -> Result<Flow, ObserverError> {
            Ok(Flow::Continue)
        }
    }
    let p = ridesim_model::builtin_vehicle("sedan-nonlinear").unwrap();
    let base = Model::new(&p, ModelOptions::default()).unwrap();
    let dt = 1e-3;
    // Twenty seconds on a class C road at 50 km/h.
    let (speed, steps) = (50.0 / 3.6, 20_000u64);
    let profile = common::class_c(&base, speed * dt * steps as f64, 27);
    let inputs = || {
        ridesim_road::WheelInputs::new(&profile, base.wheelbase_m(), speed, dt, steps, 0.0).unwrap()
    };
    let opts = SolverOptions {
        scheme: Scheme::newmark_average_acceleration(),
        dt_s: dt,
        contact: Contact::Unilateral,
    };
    let run = |model: &Model, fast: bool| {
        let mut stats =
            DriveStatistics::new(dt, 0.0, model.static_tire_load_n).with_suspension_elements(true);
        let mut integ = Integrator::new(model, opts).unwrap().with_fast_path(fast);
        let r = integ.run_with_statistics(
            &mut inputs(),
            steps,
            InitialState::StaticOnRoad,
            speed,
            &mut stats,
            &mut NoObserver,
        );
        (r, stats.summary())
    };
    for (slope, diverges) in [(1e17, true), (1e6, false)] {
        let mut model = base.clone();
        model.elements[Wheel::FL].rebound_stop =
            Some(stop(0.0, &[[0.0, 0.0], [1e-9, slope * 1e-9]]));
        let mut at = Vec::new();
        for fast in [true, false] {
            let (r, summary) = run(&model, fast);
            if !diverges {
                assert_eq!(r.unwrap(), steps);
                let fl = &summary.wheels["fl"];
                assert!(fl.dynamic_load_rms_n < 5e3, "{fl:?}");
                continue;
            }
            let e = r.unwrap_err();
            let text = e.to_string();
            let ridesim_solver::SolverError::Diverged {
                step,
                t_s,
                value,
                limit,
                ..
            } = e
            else {
                panic!("{text}")
            };
            assert!(
                step.is_multiple_of(RUNAWAY_CHECK_STEPS) && step < steps,
                "{text}"
            );
            assert!((t_s - step as f64 * dt).abs() < 1e-12, "{text}");
            assert!(
                value.abs() > RUNAWAY_LIMIT_M && limit == RUNAWAY_LIMIT_M,
                "{text}"
            );
            assert!(
                text.contains("beyond the runaway bound of ±10 m") && !text.contains('\n'),
                "{text}"
            );
            if print() {
                println!("fast {fast}: {text}");
            }
            at.push(step);
        }
        if diverges {
            assert_eq!(
                at[0], at[1],
                "fast and general paths stop at the same check"
            );
        }
        let rk4 = Integrator::new(
            &model,
            SolverOptions {
                scheme: Scheme::Rk4,
                ..opts
            },
        );
        assert_eq!(
            matches!(rk4, Err(ridesim_solver::SolverError::StepTooLarge { .. })),
            diverges
        );
    }
}
