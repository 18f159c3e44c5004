//! Benchmarks of ridesim-road: generating a 10 km two-track profile at 5 cm spacing (two
//! inverse real FFTs of 202 500 points plus the spectrum), and streaming the four wheel inputs
//! of a one-hour drive (72 km at 20 m/s, dt = 1 ms: 3.6 million steps). Run with
//! `cargo bench -p ridesim-road`; figures are quoted in docs/roads.md.

use criterion::{Criterion, criterion_group, criterion_main};
use ridesim_road::{Iso8608Class, RoadSpec, WheelInputs, analyze, generate};
use std::hint::black_box;

fn spec(length_m: f64) -> RoadSpec {
    RoadSpec {
        length_m,
        seed: 42,
        ..RoadSpec::class_preset(Iso8608Class::C)
    }
}

fn generation(c: &mut Criterion) {
    let s = spec(10_000.0);
    c.bench_function("generate 10 km two-track, dx 0.05 m", |b| {
        b.iter(|| generate(black_box(&s), 1.535).unwrap())
    });
    let p = generate(&s, 1.535).unwrap();
    c.bench_function("analyze 10 km two-track (Welch, fits, IRI x2)", |b| {
        b.iter(|| analyze(black_box(&p), &Default::default()).unwrap())
    });
}

fn streaming(c: &mut Criterion) {
    let (v, dt, l) = (20.0, 0.001, 2.6);
    let steps = 3_600_000u64;
    let p = generate(&spec(v * dt * steps as f64 + l + 1.0), 1.535).unwrap();
    c.bench_function("stream 4 wheel inputs, 1 h at 72 km/h, dt 1 ms", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for corners in WheelInputs::new(black_box(&p), l, v, dt, steps, 0.0).unwrap() {
                for w in corners.0 {
                    acc += w.z_m + w.zdot_m_per_s;
                }
            }
            acc
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = generation, streaming
}
criterion_main!(benches);
