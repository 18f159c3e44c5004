//! Recording throughput: messages/s and MB/s of a synthetic 1 kHz drive written to memory
//! (signals at every step, as `ridesim drive --mcap --record-rate-hz full` does; 3D topics at
//! about 60 Hz), signals in CDR (the default) and in JSON.
//!
//! `cargo bench -p ridesim-record --bench record` prints each variant's best of 10 runs
//! (`RIDESIM_BENCH_BEST_OF=N`; on a shared machine the fastest run is the least disturbed one),
//! then runs criterion (skipped with `RIDESIM_BENCH_BEST_ONLY=1`).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use ridesim_model::{Corners, Wheel};
use ridesim_record::*;
use std::hint::black_box;
use std::io::Cursor;

const STEPS: u64 = 10_000; // 10 s at 1 kHz

fn setup() -> (VehicleGeometry, RoadSurface) {
    let g = VehicleGeometry::passenger_car(Corners::from_fn(|w| match w {
        Wheel::FL => [1.2, 0.75],
        Wheel::FR => [1.2, -0.75],
        Wheel::RL => [-1.5, 0.77],
        Wheel::RR => [-1.5, -0.77],
    }));
    let z: Vec<f64> = (0..3000).map(|i| 0.01 * (i as f64 * 0.37).sin()).collect();
    let road = RoadSurface {
        dx_m: 0.1,
        start_x_m: 0.0,
        left_m: z.clone(),
        right_m: z,
        left_y_m: 0.75,
        right_y_m: -0.75,
    };
    (g, road)
}

/// Records STEPS steps; returns (messages, bytes).
fn record(options: &RecorderOptions) -> (u64, usize) {
    let (g, road) = setup();
    let mut rec = Recorder::new(Cursor::new(Vec::with_capacity(1 << 24)), options, g, road)
        .expect("recorder");
    for k in 0..STEPS {
        let t = k as f64 * 1e-3;
        let log = BASE_TIME_NS + k * 1_000_000;
        let body = BodyFrame {
            t_s: t,
            distance_m: 20.0 * t,
            heave_m: 0.01 * (7.1 * t).sin(),
            roll_rad: 0.002 * (3.3 * t).cos(),
            pitch_rad: 0.003 * (5.7 * t).sin(),
            heave_rate_m_per_s: 0.071 * (7.1 * t).cos(),
            roll_rate_rad_per_s: -0.0066 * (3.3 * t).sin(),
            pitch_rate_rad_per_s: 0.0171 * (5.7 * t).cos(),
            heave_acc_m_per_s2: -0.5 * (7.1 * t).sin(),
            roll_acc_rad_per_s2: -0.02 * (3.3 * t).cos(),
            pitch_acc_rad_per_s2: -0.1 * (5.7 * t).sin(),
            heave_acc_wk_m_per_s2: -0.3 * (7.1 * t).sin(),
        };
        let wheels = Corners::from_fn(|w| {
            let p = 31.0 * t + w.index() as f64;
            WheelFrame {
                hop_m: 0.001 * p.sin(),
                hop_rate_m_per_s: 0.031 * p.cos(),
                road_m: 0.002 * (p * 1.3).sin(),
                body_corner_m: 0.01 * (7.1 * t).sin(),
                suspension_travel_m: 0.009 * (7.1 * t).sin(),
                tire_deflection_m: 0.001 * (p * 1.3).cos(),
                tire_load_n: 3000.0 + 250.0 * p.cos(),
                dynamic_load_n: 250.0 * p.cos(),
                in_contact: true,
                suspension: None,
            }
        });
        if k % 17 == 0 {
            let pose = PoseFrame {
                x_m: 1.5 + body.distance_m,
                heave_m: body.heave_m,
                roll_rad: body.roll_rad,
                pitch_rad: body.pitch_rad,
                wheel_hop_m: wheels.map(|_, w| w.hop_m),
            };
            rec.write_pose(log, &pose).expect("pose");
        }
        rec.write_signals(log, &body, &wheels).expect("signals");
    }
    let (out, stats) = rec.finish().expect("finish");
    (stats.message_count, out.get_ref().len())
}

fn bench(c: &mut Criterion) {
    let json = || RecorderOptions::new().signal_encoding(SignalEncoding::Json);
    let variants = [
        // The default: signals in CDR, zstd level 1 with two workers.
        ("zstd1", RecorderOptions::new()),
        // The default before CDR (2026-12-15): signals in JSON.
        ("json_zstd1", json()),
        // The default before that: JSON, one zstd worker.
        ("json_zstd1_w1", json().compression_threads(1)),
        // The recorder before the background writer: JSON, everything on the caller's
        // thread, single-threaded zstd, 1 MiB chunks.
        (
            "json_zstd1_inline_1mib",
            json()
                .background_writer(false)
                .compression_threads(0)
                .chunk_size_bytes(1 << 20),
        ),
        ("zstd3", RecorderOptions::new().compression_level(3)),
        ("lz4", RecorderOptions::new().compression(Compression::Lz4)),
        (
            "none",
            RecorderOptions::new().compression(Compression::None),
        ),
        ("json_none", json().compression(Compression::None)),
    ];
    let mut messages = 0;
    for (name, opts) in &variants {
        let (n, bytes) = record(opts);
        messages = n;
        eprintln!(
            "{name}: {n} messages, {bytes} bytes ({:.1} B/message)",
            bytes as f64 / n as f64
        );
    }
    // Best of N runs: on a shared machine the fastest run is the least disturbed one.
    let runs: usize = std::env::var("RIDESIM_BENCH_BEST_OF")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(10);
    // `RIDESIM_BENCH_ONLY=NAME` keeps one variant (for CPU-time measurements of it alone).
    let only = std::env::var("RIDESIM_BENCH_ONLY").ok();
    let variants: Vec<_> = variants
        .iter()
        .filter(|(n, _)| only.as_deref().is_none_or(|o| o == *n))
        .cloned()
        .collect();
    // Variants interleaved run by run, so that they share the same disturbances.
    let mut best = vec![f64::INFINITY; variants.len()];
    for _ in 0..runs {
        for (i, (_, opts)) in variants.iter().enumerate() {
            let t = std::time::Instant::now();
            black_box(record(opts));
            best[i] = best[i].min(t.elapsed().as_secs_f64());
        }
    }
    for ((name, _), best) in variants.iter().zip(best) {
        eprintln!(
            "{name}: best of {runs}: {:.1} ms, {:.0} k messages/s",
            best * 1e3,
            messages as f64 / best / 1e3
        );
    }
    if std::env::var_os("RIDESIM_BENCH_BEST_ONLY").is_some() {
        return;
    }
    let mut g = c.benchmark_group("record_10s_1khz");
    g.sample_size(10);
    g.throughput(Throughput::Elements(messages));
    for (name, opts) in &variants {
        g.bench_function(*name, |b| b.iter(|| black_box(record(opts))));
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
