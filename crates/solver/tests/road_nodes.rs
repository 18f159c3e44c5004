//! The tire-damper term at the nodes of the road profile (issue 10, item 6).
//!
//! Under a point contact the road rate ẏ = v·slope of the interpolated profile jumps at every
//! node, inside a step, and the tire damper passes the jump straight into the tire load. The
//! trapezoid (Newmark) and the sampled statistics both put such a jump at mid-step. Where the
//! steps put the nodes depends on v·dt/Δx; for a rational v·dt/Δx = p/q they fall on q phases
//! only, whose mean is not a half step, and the simulated DLC of the paper car was biased by up
//! to ±0.8 % against the frequency-domain expectation, a bias that did not shrink with dt at a
//! fixed v·dt/Δx (docs/solver.md, "Sampling bias of the tire-damper term"). These tests pin
//! the fix: the integrator weighs the road-rate force by its exact step mean, the samples
//! report the load jump, and the statistics integrate it.

mod common;

use common::{
    class_c, mean_and_standard_error, paper_car, simulated_dlc, spectral_dlc,
    spectral_dlc_with_images,
};
use ridesim_model::{
    Axle, Corners, Footprint, Model, ModelOptions, Wheel, WheelInput, paper_vehicle,
};
use ridesim_road::{ProfileIntegral, TwoTrackProfile, WheelInputs};
use ridesim_solver::{
    Contact, Flow, InitialState, Integrator, Observer, ObserverError, Scheme, SolverOptions,
    StepSample,
};

const DT: f64 = 1e-3;

#[test]
fn dlc_matches_the_spectral_expectation_when_v_dt_is_two_fifths_of_the_grid() {
    // 72 km/h at dt = 1 ms: v·dt/Δx = 0.4 = 2/5, the nodes fall on 5 phases of the step. Before
    // the fix: front −0.76 % ± 0.01 %, rear +0.22 % ± 0.03 % (8 seeds of 20 km).
    let model = paper_car();
    let (speed, length) = (20.0, 20_000.0);
    let expected = spectral_dlc(&model, speed);
    let rel: Vec<[f64; 4]> = (1..=8)
        .map(|seed| {
            let profile = class_c(&model, length, seed);
            let sim = simulated_dlc(&model, &profile, speed, DT, length);
            std::array::from_fn(|i| 100.0 * (sim[i] / expected[i] - 1.0))
        })
        .collect();
    for w in Wheel::ALL {
        let x: Vec<f64> = rel.iter().map(|r| r[w.index()]).collect();
        let (m, se) = mean_and_standard_error(&x);
        // 0.2 % plus twice the seed-to-seed standard error of the mean (0.01 % front, 0.03 %
        // rear); after the fix about +0.13 % (front) and +0.17 % (rear), the O(dt²) error of
        // Newmark at 1 ms (+0.11 % against dt = 0.125 ms).
        assert!(
            m.abs() < 0.2 + 2.0 * se,
            "{}: simulated DLC {m:+.3} % ± {se:.3} % off the spectral expectation {:.5} ({x:?})",
            w.key(),
            expected[w.index()]
        );
    }
}

#[test]
fn dlc_does_not_depend_on_how_v_dt_lines_up_with_the_grid() {
    // The same roads at 72 km/h (v·dt/Δx = 2/5) and 0.01 % faster (v·dt/Δx = 0.40004: the
    // nodes sweep through every phase of the step), each against its own spectral
    // expectation: the realisation's scatter cancels in the ratio, only the grid alignment
    // differs. Before the fix the front wheels differed by 0.87 %, the rear by 0.10 %.
    let model = paper_car();
    let length = 10_000.0;
    let (v1, v2) = (20.0, 20.0 * 1.0001);
    let (e1, e2) = (
        spectral_dlc_with_images(&model, v1, 2),
        spectral_dlc_with_images(&model, v2, 2),
    );
    for seed in [3, 4] {
        let profile = class_c(&model, length * 1.0001, seed);
        let (s1, s2) = (
            simulated_dlc(&model, &profile, v1, DT, length),
            simulated_dlc(&model, &profile, v2, DT, length),
        );
        for w in Wheel::ALL {
            let i = w.index();
            let d = 100.0 * ((s1[i] / e1[i]) / (s2[i] / e2[i]) - 1.0);
            assert!(
                d.abs() < 0.03,
                "seed {seed} {}: DLC at v·dt/Δx = 2/5 differs by {d:+.4} % from the unaligned speed",
                w.key()
            );
        }
    }
}

/// Keeps the front-left and rear-left tire loads and the front-left wheel velocity every
/// `every` steps.
struct Keep {
    every: u64,
    rows: Vec<[f64; 3]>,
}

impl Observer for Keep {
    fn observe(&mut self, s: &StepSample) -> Result<Flow, ObserverError> {
        if s.step.is_multiple_of(self.every) {
            let w = &s.wheels;
            self.rows.push([
                w[Wheel::FL].tire_load_n,
                w[Wheel::RL].tire_load_n,
                w[Wheel::FL].hop_rate_m_per_s,
            ]);
        }
        Ok(Flow::Continue)
    }
}

#[test]
fn the_response_over_the_interpolated_road_converges_at_second_order() {
    // The integrator side: with the jump of c_t·ẏ put at mid-step the response itself was
    // first order (relative RMS error of the front-left tire load 0.92 % at dt = 1 ms,
    // 0.88 % at 0.5 ms, both schemes). Now the errors at 1 ms are 1.4e-4 (Newmark, second
    // order) and 9e-5 (RK4, converging irregularly: how the stages straddle the jump depends
    // on where it falls), against Newmark at dt = 1/64 ms.
    let model = paper_car();
    let (speed, t_end) = (20.0, 6.0);
    let profile = class_c(&model, speed * t_end + 1.0, 7);
    let run = |scheme: Scheme, dt: f64, every: u64| {
        let steps = (t_end / dt).round() as u64;
        let mut inputs =
            WheelInputs::new(&profile, model.wheelbase_m(), speed, dt, steps, 0.0).unwrap();
        let options = SolverOptions {
            scheme,
            dt_s: dt,
            contact: Contact::Linear,
        };
        let mut keep = Keep {
            every,
            rows: vec![],
        };
        Integrator::new(&model, options)
            .unwrap()
            .run(
                &mut inputs,
                steps,
                InitialState::StaticOnRoad,
                speed,
                &mut keep,
            )
            .unwrap();
        keep.rows
    };
    let reference = run(Scheme::newmark_average_acceleration(), DT / 64.0, 64);
    let error = |rows: &[[f64; 3]], c: usize| {
        let (mut e2, mut r2) = (0.0, 0.0);
        for (a, b) in rows.iter().zip(&reference).skip(1000) {
            e2 += (a[c] - b[c]).powi(2);
            r2 += b[c].powi(2);
        }
        (e2 / r2).sqrt()
    };
    for scheme in [Scheme::newmark_average_acceleration(), Scheme::Rk4] {
        let (coarse, fine) = (run(scheme, DT, 1), run(scheme, DT / 2.0, 2));
        for (c, what) in [(0, "FL load"), (1, "RL load"), (2, "FL wheel velocity")] {
            let (e1, e2) = (error(&coarse, c), error(&fine, c));
            let order = (e1 / e2).log2();
            let bound = if c == 2 { 2e-3 } else { 4e-4 };
            let min_order = match scheme {
                Scheme::Rk4 => 0.3,
                Scheme::Newmark { .. } => 1.7,
            };
            assert!(
                e1 < bound && order > min_order,
                "{scheme:?} {what}: error {e1:.2e} at 1 ms, {e2:.2e} at 0.5 ms (order {order:.2})"
            );
        }
    }
}

/// Keeps every sample.
#[derive(Default)]
struct All(Vec<StepSample>);

impl Observer for All {
    fn observe(&mut self, s: &StepSample) -> Result<Flow, ObserverError> {
        self.0.push(*s);
        Ok(Flow::Continue)
    }
}

fn samples(
    model: &Model,
    inputs: &mut dyn Iterator<Item = Corners<WheelInput>>,
    steps: u64,
    contact: Contact,
    road_nodes: bool,
) -> Vec<StepSample> {
    let options = SolverOptions {
        contact,
        ..Default::default()
    };
    let mut all = All::default();
    Integrator::new(model, options)
        .unwrap()
        .with_road_nodes(road_nodes)
        .run(inputs, steps, InitialState::StaticOnRoad, 20.0, &mut all)
        .unwrap();
    all.0
}

#[test]
fn where_the_road_rate_does_not_jump_the_scheme_is_unchanged_bit_for_bit() {
    // `with_road_nodes(false)` is the plain scheme; wherever the fix does not apply the
    // default must give the very same numbers.
    let paper = paper_car();
    let steps = 4000;
    let profile = class_c(&paper, 20.0 * DT * steps as f64 + 2.0, 5);
    let stream = || WheelInputs::new(&profile, paper.wheelbase_m(), 20.0, DT, steps, 0.5).unwrap();
    for contact in [Contact::Linear, Contact::Unilateral] {
        // No tire damping: ẏ does not enter the equations.
        let undamped =
            Model::new(&paper_vehicle(), ModelOptions::with_tire_damping(false)).unwrap();
        let a = samples(&undamped, &mut stream(), steps, contact, true);
        assert!(
            a.iter()
                .all(|s| s.wheels.0.iter().all(|w| w.load_jump_n == 0.0))
        );
        assert_eq!(a, samples(&undamped, &mut stream(), steps, contact, false));
        // A footprint: the averaged road's rate is continuous.
        let options = ModelOptions {
            footprint: Footprint::Length { length_m: 0.12 },
            ..Default::default()
        };
        let patch = Model::new(&paper_vehicle(), options).unwrap();
        let integral = ProfileIntegral::new(&profile);
        let averaged = || {
            stream()
                .with_footprint(&integral, patch.footprint_length_m)
                .unwrap()
        };
        let a = samples(&patch, &mut averaged(), steps, contact, true);
        assert!(
            a.iter()
                .all(|s| s.wheels.0.iter().all(|w| w.load_jump_n == 0.0))
        );
        assert_eq!(a, samples(&patch, &mut averaged(), steps, contact, false));
        // The paper car over a road of constant slope (a ramp, heights exact binary fractions
        // so that every segment's slope is the same to the bit): ẏ never changes.
        let ramp = TwoTrackProfile::new(
            0.05,
            (0..3000).map(|i| i as f64 / 1024.0).collect(),
            (0..3000).map(|i| -(i as f64) / 2048.0).collect(),
        )
        .unwrap();
        let up = || WheelInputs::new(&ramp, paper.wheelbase_m(), 20.0, DT, steps, 0.0).unwrap();
        let a = samples(&paper, &mut up(), steps, contact, true);
        assert!(
            a.iter()
                .all(|s| s.wheels.0.iter().all(|w| w.load_jump_n == 0.0))
        );
        assert_eq!(a, samples(&paper, &mut up(), steps, contact, false));
    }
    // Over a profile the paper car does pass nodes: about 40 % of its steps at v·dt = 0.4 Δx.
    let a = samples(&paper, &mut stream(), steps, Contact::Linear, true);
    let jumps = a
        .iter()
        .filter(|s| s.wheels[Wheel::FL].load_jump_n != 0.0)
        .count() as f64;
    assert!(
        (jumps / steps as f64 - 0.4).abs() < 0.01,
        "{jumps} of {steps}"
    );
}

#[test]
fn a_single_kink_of_the_road_is_placed_and_sized_exactly() {
    // Flat, then rising by 1/1024 m per 5 cm sample (1.95 %) from s = 10 m (exact binary
    // fractions: every segment after the kink has the same slope to the bit): the wheels pass
    // the kink inside a step, at a known fraction of it, and the tire load jumps by
    // c_t·v·slope.
    let model = paper_car();
    let dx = 0.05;
    let slope = 1.0 / 1024.0 / dx;
    let z: Vec<f64> = (0..800)
        .map(|i| (i as f64 - 200.0).max(0.0) / 1024.0)
        .collect();
    let profile = TwoTrackProfile::new(dx, z.clone(), z).unwrap();
    let (speed, start) = (20.0, 0.013);
    let steps = 1500;
    let mut inputs =
        WheelInputs::new(&profile, model.wheelbase_m(), speed, DT, steps, start).unwrap();
    let all = samples(&model, &mut inputs, steps, Contact::Linear, true);
    for w in Wheel::ALL {
        // Rear wheels at s = start + v t, front wheels a wheelbase ahead.
        let ahead = if w.axle() == Axle::Front {
            model.wheelbase_m()
        } else {
            0.0
        };
        let t_kink = (10.0 - start - ahead) / speed;
        let step = (t_kink / DT).ceil() as usize;
        let jumps: Vec<&StepSample> = all
            .iter()
            .filter(|s| s.wheels[w].load_jump_n != 0.0)
            .collect();
        assert_eq!(jumps.len(), 1, "{}", w.key());
        let s = jumps[0];
        assert_eq!(s.step as usize, step, "{}", w.key());
        let at = t_kink / DT - (step - 1) as f64;
        let ct = model.corners[w].tire_damping_n_s_per_m;
        let ws = &s.wheels[w];
        assert!(
            (ws.load_jump_at - at).abs() < 1e-6,
            "{}: {} vs {at}",
            w.key(),
            ws.load_jump_at
        );
        assert!(
            (ws.load_jump_n - ct * speed * slope).abs() < 1e-9 * ct,
            "{}: {}",
            w.key(),
            ws.load_jump_n
        );
    }
}
