//! Steps per second of the integrators (7-DOF, dt = 1 ms) with the drive statistics observer,
//! on a synthetic road input (no road generation): `cargo bench -p ridesim-solver`.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use ridesim_model::{Corners, Model, ModelOptions, WheelInput, paper_vehicle};
use ridesim_solver::{Contact, DriveStatistics, InitialState, Integrator, Scheme, SolverOptions};
use std::hint::black_box;

const STEPS: u64 = 100_000;

fn input(k: u64) -> Corners<WheelInput> {
    let t = k as f64 * 1e-3;
    Corners::from_fn(|w| {
        let p = w.index() as f64;
        WheelInput {
            z_m: 0.01 * (7.0 * t + p).sin(),
            zdot_m_per_s: 0.07 * (7.0 * t + p).cos(),
        }
    })
}

fn bench(c: &mut Criterion) {
    let model = Model::new(&paper_vehicle(), ModelOptions::default()).unwrap();
    let road: Vec<Corners<WheelInput>> = (0..=STEPS).map(input).collect();
    let mut g = c.benchmark_group("integrator");
    g.throughput(Throughput::Elements(STEPS));
    for (name, scheme) in [
        ("newmark", Scheme::newmark_average_acceleration()),
        ("rk4", Scheme::Rk4),
    ] {
        for contact in [Contact::Linear, Contact::Unilateral] {
            let opts = SolverOptions {
                scheme,
                dt_s: 1e-3,
                contact,
            };
            g.bench_function(format!("{name}_{}", contact.name()), |b| {
                b.iter(|| {
                    let mut integ = Integrator::new(&model, opts).unwrap();
                    let mut stats = DriveStatistics::new(1e-3, 0.0, model.static_tire_load_n);
                    let mut inputs = road.iter().copied();
                    integ
                        .run(
                            &mut inputs,
                            STEPS,
                            InitialState::StaticOnRoad,
                            20.0,
                            &mut stats,
                        )
                        .unwrap();
                    black_box(stats.summary())
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
