//! Steps per second of the integrators (7-DOF, dt = 1 ms) with the drive statistics observer,
//! on precomputed road inputs (no road generation in the timed loop):
//! `cargo bench -p ridesim-solver --bench steps`.
//!
//! Two inputs: a smooth synthetic one (sines; the integrator is told its road rate is
//! continuous, `with_road_nodes(false)`, so this is the plain scheme) and, `_profile`, the point
//! interpolant of a class C profile at 72 km/h (v·dt = 0.4 Δx: the road rate jumps at the
//! profile's nodes, which the tire-damped wheels pass in 40 % of the steps and which the
//! integrator and the statistics resolve inside the step).
//!
//! `newmark_*` and `rk4_*` run [`Integrator::run_with_statistics`] (Newmark's fast path; RK4
//! has none and runs the general loop); `newmark_general_*` the general path of the same
//! drive (`with_fast_path(false)`: [`Integrator::run`] with the statistics observer), the
//! figure before issue 13; `newmark_avx2_*` the fast path's AVX2 build where the CPU also has
//! AVX-512 (`with_avx512(false)`); `newmark_recurrence_only` the fast path's step recurrence
//! alone (no inputs, loads, checks or statistics): the arithmetic floor of one step.
//!
//! `nonlinear_*`: the `sedan-nonlinear` preset (damper curves, bump and rebound stops; Newton's
//! iteration on the element forces in every step) on the class C profile with unilateral
//! contact and the suspension-element statistics, on the fast path and on the general path
//! (`nonlinear_newmark_general_*`); the bench prints the mean Newton iterations per step.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use ridesim_model::{Corners, Model, ModelOptions, WheelInput, builtin_vehicle, paper_vehicle};
use ridesim_road::{Iso8608Class, RoadSpec, WheelInputs, generate};
use ridesim_solver::{
    Contact, DriveStatistics, DriveSummary, InitialState, Integrator, IterationStats, NoSamples,
    Scheme, SolverOptions,
};
use std::hint::black_box;

const STEPS: u64 = 100_000;
const SPEED_M_PER_S: f64 = 20.0;

fn sine(k: u64) -> Corners<WheelInput> {
    let t = k as f64 * 1e-3;
    Corners::from_fn(|w| {
        let p = w.index() as f64;
        WheelInput {
            z_m: 0.01 * (7.0 * t + p).sin(),
            zdot_m_per_s: 0.07 * (7.0 * t + p).cos(),
        }
    })
}

fn profile_inputs(model: &Model) -> Vec<Corners<WheelInput>> {
    let mut spec = RoadSpec::class_preset(Iso8608Class::C);
    spec.length_m = SPEED_M_PER_S * 1e-3 * STEPS as f64 + model.wheelbase_m() + 1.0;
    let profile = generate(&spec, 1.535).unwrap();
    WheelInputs::new(
        &profile,
        model.wheelbase_m(),
        SPEED_M_PER_S,
        1e-3,
        STEPS,
        0.0,
    )
    .unwrap()
    .collect()
}

/// One drive of STEPS steps over `road` with the statistics (the suspension-element statistics
/// for a model with nonlinear elements, as a drive takes them): the summary and the Newton
/// iteration's counts.
fn drive(
    mut integ: Integrator<'_>,
    road: &[Corners<WheelInput>],
) -> (DriveSummary, Option<IterationStats>) {
    let model = integ.model();
    let mut stats = DriveStatistics::new(1e-3, 0.0, model.static_tire_load_n)
        .with_suspension_elements(model.has_nonlinear_elements());
    let mut inputs = road.iter().copied();
    integ
        .run_with_statistics(
            &mut inputs,
            STEPS,
            InitialState::StaticOnRoad,
            SPEED_M_PER_S,
            &mut stats,
            &mut NoSamples,
        )
        .unwrap();
    (stats.summary(), integ.iteration_stats())
}

fn bench(c: &mut Criterion) {
    let model = Model::new(&paper_vehicle(), ModelOptions::default()).unwrap();
    let sines: Vec<Corners<WheelInput>> = (0..=STEPS).map(sine).collect();
    let profile = profile_inputs(&model);
    let mut g = c.benchmark_group("integrator");
    g.throughput(Throughput::Elements(STEPS));
    for (suffix, road, road_nodes) in [("", &sines, false), ("_profile", &profile, true)] {
        for (name, scheme, fast, avx512) in [
            (
                "newmark",
                Scheme::newmark_average_acceleration(),
                true,
                true,
            ),
            (
                "newmark_avx2",
                Scheme::newmark_average_acceleration(),
                true,
                false,
            ),
            (
                "newmark_general",
                Scheme::newmark_average_acceleration(),
                false,
                false,
            ),
            ("rk4", Scheme::Rk4, true, false),
        ] {
            for contact in [Contact::Linear, Contact::Unilateral] {
                let opts = SolverOptions {
                    scheme,
                    dt_s: 1e-3,
                    contact,
                };
                g.bench_function(format!("{name}_{}{suffix}", contact.name()), |b| {
                    b.iter(|| {
                        let integ = Integrator::new(&model, opts)
                            .unwrap()
                            .with_road_nodes(road_nodes)
                            .with_fast_path(fast)
                            .with_avx512(avx512);
                        black_box(drive(integ, road))
                    })
                });
            }
        }
    }
    // Nonlinear suspension elements.
    let sedan = Model::new(
        &builtin_vehicle("sedan-nonlinear").unwrap(),
        ModelOptions::default(),
    )
    .unwrap();
    let sedan_profile = profile_inputs(&sedan);
    for (name, fast) in [
        ("nonlinear_newmark", true),
        ("nonlinear_newmark_general", false),
    ] {
        let opts = SolverOptions {
            scheme: Scheme::newmark_average_acceleration(),
            dt_s: 1e-3,
            contact: Contact::Unilateral,
        };
        let run = || {
            drive(
                Integrator::new(&sedan, opts).unwrap().with_fast_path(fast),
                &sedan_profile,
            )
        };
        if let (_, Some(it)) = run() {
            eprintln!(
                "{name}: {:.2} Newton iterations per step (at most {})",
                it.mean_iterations_per_step(),
                it.max_iterations_per_step
            );
        }
        g.bench_function(format!("{name}_unilateral_profile"), |b| {
            b.iter(|| black_box(run()))
        });
    }
    // The arithmetic floor: the fast path's recurrence alone (no inputs, loads, checks or
    // statistics), Newmark, linear contact.
    if Integrator::new(&model, SolverOptions::default())
        .unwrap()
        .recurrence_only(1)
        .is_some()
    {
        g.bench_function("newmark_recurrence_only", |b| {
            b.iter(|| {
                let mut integ = Integrator::new(&model, SolverOptions::default()).unwrap();
                black_box(integ.recurrence_only(STEPS))
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
