//! Seeded mutation fuzzing of the checker (what CI runs; `fuzz/` has the cargo-fuzz target):
//! a recorder-written file has bytes flipped, inserted, deleted, overwritten with large
//! lengths and is truncated, a few thousand times with a fixed-seed PRNG. `check_bytes` must
//! never panic, never allocate more than a bounded multiple of the input, and stay fast.

use cap::Cap;
use ridesim_model::{Corners, Wheel};
use ridesim_record::*;
use std::alloc::System;
use std::collections::BTreeMap;
use std::io::Cursor;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::time::{Duration, Instant};

/// Counts the bytes allocated; past the limit an allocation fails (and the process aborts),
/// so an absurd allocation cannot take the machine's memory.
#[global_allocator]
static ALLOC: Cap<System> = Cap::new(System, 1 << 30);

/// A short drive from the crate's own recorder: a few small zstd chunks, an attachment, metadata.
fn recording() -> Vec<u8> {
    let geometry = VehicleGeometry::passenger_car(Corners::from_fn(|w| match w {
        Wheel::FL => [1.2, 0.75],
        Wheel::FR => [1.2, -0.75],
        Wheel::RL => [-1.5, 0.77],
        Wheel::RR => [-1.5, -0.77],
    }));
    let z: Vec<f64> = (0..300).map(|i| 0.01 * (i as f64 * 0.05).sin()).collect();
    let road = RoadSurface {
        dx_m: 0.1,
        start_x_m: 0.0,
        left_m: z.clone(),
        right_m: z,
        left_y_m: 0.75,
        right_y_m: -0.75,
    };
    let options = RecorderOptions::new().chunk_size_bytes(4 * 1024);
    let mut rec = Recorder::new(Cursor::new(Vec::new()), &options, geometry, road).unwrap();
    for k in 0..60u64 {
        let t = k as f64 * 1e-3;
        let log = BASE_TIME_NS + k * 1_000_000;
        let body = BodyFrame {
            t_s: t,
            distance_m: 20.0 * t,
            ..Default::default()
        };
        let wheels = Corners::from_fn(|_| WheelFrame {
            tire_load_n: 3000.0,
            in_contact: true,
            ..Default::default()
        });
        if k % 10 == 0 {
            let pose = PoseFrame {
                x_m: 1.5 + body.distance_m,
                ..Default::default()
            };
            rec.write_pose(log, &pose).unwrap();
        }
        rec.write_signals(log, &body, &wheels).unwrap();
    }
    let settings = BTreeMap::from([("speed_kmh".to_string(), "72".to_string())]);
    rec.write_metadata("settings", &settings).unwrap();
    rec.attach(
        BASE_TIME_NS,
        "vehicle.json",
        "application/json",
        br#"{"a":1}"#,
    )
    .unwrap();
    rec.finish().unwrap().0.into_inner()
}

/// xorshift64*: a fixed-seed PRNG, so that every run tries the same mutations.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// Lengths that hostile files like to claim.
const LENGTHS: [u64; 8] = [
    0,
    1,
    0xFF,
    1 << 20,
    1 << 31,
    1 << 32,
    u64::MAX / 2,
    u64::MAX,
];

fn mutate(rng: &mut Rng, base: &[u8]) -> Vec<u8> {
    let mut v = base.to_vec();
    for _ in 0..1 + rng.below(4) {
        let at = rng.below(v.len());
        match rng.below(6) {
            0 => v[at] ^= 1 << rng.below(8),
            1 => v.insert(at, rng.next() as u8),
            2 => {
                let n = rng.below(16).min(v.len() - at);
                v.drain(at..at + n);
            }
            3 => v.truncate(at),
            4 => {
                // A large length written over 8 (or 4) bytes.
                let len = LENGTHS[rng.below(LENGTHS.len())].to_le_bytes();
                let n = if rng.below(2) == 0 { 8 } else { 4 };
                let end = (at + n).min(v.len());
                v[at..end].copy_from_slice(&len[..end - at]);
            }
            _ => v[at] = rng.next() as u8,
        }
        if v.is_empty() {
            break;
        }
    }
    v
}

#[test]
fn mutated_files_never_panic_nor_allocate_absurdly() {
    let base = recording();
    assert!(check_bytes(&base).is_ok());
    let mutations = 3000;
    // Generous for a debug build; a release build takes about a second.
    let budget = Duration::from_secs(if cfg!(debug_assertions) { 300 } else { 60 });
    let mut rng = Rng(0x5EED_1234_ABCD_0001);
    let start = Instant::now();
    let mut found = 0;
    let mut peak = 0;
    for k in 0..mutations {
        let bad = mutate(&mut rng, &base);
        let before = ALLOC.allocated();
        let c = catch_unwind(AssertUnwindSafe(|| check_bytes(&bad)))
            .unwrap_or_else(|_| panic!("mutation {k} panicked the checker ({} bytes)", bad.len()));
        peak = peak.max(ALLOC.max_allocated().saturating_sub(before));
        if !c.is_ok() {
            found += 1;
        }
        assert!(
            start.elapsed() < budget,
            "{k} mutations took {:?}",
            start.elapsed()
        );
    }
    // Nothing a mutation claims is allocated: the peak stays within a small multiple of the file
    // (the chunks decompress to a few times its size).
    let limit = 64 * base.len() + (8 << 20);
    assert!(
        peak < limit,
        "peak allocation {peak} bytes for a {}-byte file",
        base.len()
    );
    eprintln!(
        "{mutations} mutations of a {}-byte file in {:?}: {found} with errors, peak allocation {} KiB",
        base.len(),
        start.elapsed(),
        peak >> 10
    );
    assert!(
        found > mutations / 2,
        "only {found} of {mutations} mutations found"
    );
}

#[test]
fn a_sparse_file_of_zeros_is_refused_without_allocating_its_size() {
    // 3 GiB of zeros (sparse: no disk used) within the in-memory limit: refused from its first
    // 8 bytes. Reading it whole would fail the 1 GiB cap of this test's allocator.
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("mutations_sparse");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("zeros.mcap");
    std::fs::File::create(&path)
        .unwrap()
        .set_len(3 << 30)
        .unwrap();
    let before = ALLOC.allocated();
    let e = read_mcap_bytes(&path, MAX_IN_MEMORY_BYTES).unwrap_err();
    assert!(e.to_string().contains("not an MCAP file"), "{e}");
    assert!(ALLOC.allocated() <= before + (1 << 20));
    std::fs::remove_dir_all(&dir).unwrap();
}
