//! A whole drive: ISO 8608 class C road generation (two tracks, 5 cm spacing), the four wheel
//! input stream, Newmark integration at dt = 1 ms and the statistics, at 72 km/h for 10 km and
//! 20 km: `cargo bench -p ridesim-solver --bench drive`. The integration is
//! `Integrator::run_with_statistics`, what the library's drives run (the fast path here).

use criterion::{Criterion, criterion_group, criterion_main};
use ridesim_model::{Model, ModelOptions, paper_vehicle};
use ridesim_road::{Iso8608Class, RoadSpec, WheelInputs, generate};
use ridesim_solver::{DriveStatistics, InitialState, Integrator, NoSamples, SolverOptions};
use std::hint::black_box;

fn drive(model: &Model, length_m: f64) -> f64 {
    let speed = 20.0;
    let dt = 1e-3;
    let steps = (length_m / speed / dt) as u64;
    let mut spec = RoadSpec::class_preset(Iso8608Class::C);
    spec.length_m = length_m + model.wheelbase_m() + 1.0;
    let profile = generate(&spec, 1.535).unwrap();
    let mut inputs =
        WheelInputs::new(&profile, model.wheelbase_m(), speed, dt, steps, 0.0).unwrap();
    let mut integ = Integrator::new(model, SolverOptions::default()).unwrap();
    let mut stats = DriveStatistics::new(dt, 2.0, model.static_tire_load_n);
    integ
        .run_with_statistics(
            &mut inputs,
            steps,
            InitialState::StaticOnRoad,
            speed,
            &mut stats,
            &mut NoSamples,
        )
        .unwrap();
    stats.summary().wheels["fl"].dlc
}

fn bench(c: &mut Criterion) {
    let model = Model::new(&paper_vehicle(), ModelOptions::default()).unwrap();
    let mut g = c.benchmark_group("drive");
    g.sample_size(10);
    for km in [10.0, 20.0] {
        g.bench_function(format!("class_c_72kmh_{km}km"), |b| {
            b.iter(|| black_box(drive(&model, km * 1000.0)))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
