//! ridesim-road end to end on generated roads: the four wheel inputs (rear = front delayed
//! exactly, heights and velocities from the same interpolant, road-velocity variance against
//! the closed form), the shipped `roads/*.json` files, and bad drives.

use ridesim_model::Wheel;
use ridesim_road::{
    Iso8608Class, RoadSpec, TwoTrackProfile, WheelInputs, drive_length_m, generate,
};
use std::f64::consts::PI;

fn road(dx_m: f64, length_m: f64, seed: u64) -> TwoTrackProfile {
    let spec = RoadSpec {
        dx_m,
        length_m,
        seed,
        ..RoadSpec::class_preset(Iso8608Class::C)
    };
    generate(&spec, 1.535).unwrap()
}

#[test]
fn rear_wheels_see_the_front_profile_exactly_delayed() {
    // Δx = 1/16 m, v·dt = 32 m/s · 1/512 s = Δx, wheelbase 2.5 m = 40 Δx: all exact in binary,
    // so the rear inputs are bit-identical copies of the front inputs 40 steps earlier.
    let p = road(0.0625, 300.0, 3);
    let steps = 4000;
    let inputs: Vec<_> = WheelInputs::new(&p, 2.5, 32.0, 1.0 / 512.0, steps, 0.0)
        .unwrap()
        .collect();
    assert_eq!(inputs.len(), steps as usize + 1);
    for k in 0..inputs.len() - 40 {
        let (front, rear) = (&inputs[k], &inputs[k + 40]);
        assert_eq!(rear[Wheel::RL], front[Wheel::FL], "step {k}");
        assert_eq!(rear[Wheel::RR], front[Wheel::FR], "step {k}");
    }
    // Left wheels read the left track, right wheels the right track, at the nodes.
    for (k, c) in inputs.iter().enumerate().step_by(97) {
        assert_eq!(c[Wheel::RL].z_m, p.left_m[k]);
        assert_eq!(c[Wheel::RR].z_m, p.right_m[k]);
        assert_eq!(c[Wheel::FL].z_m, p.left_m[k + 40]);
    }
}

#[test]
fn off_grid_positions_use_the_same_interpolant() {
    // Arbitrary speed, step and wheelbase: every wheel equals the linear interpolant of its
    // track at its position, front at s_r + L, and zdot = v·(segment slope).
    let p = road(0.05, 400.0, 4);
    let (l, v, dt, start) = (2.637, 23.1, 0.0017, 1.3);
    let interp = |z: &[f64], s: f64| {
        let u = s / p.dx_m;
        let i = (u.floor() as usize).min(z.len() - 2);
        let f = u - i as f64;
        (z[i] + f * (z[i + 1] - z[i]), v * (z[i + 1] - z[i]) / p.dx_m)
    };
    let w = WheelInputs::new(&p, l, v, dt, 9000, start).unwrap();
    for (k, c) in w.enumerate() {
        let sr = start + v * dt * k as f64;
        for (wheel, z, s) in [
            (Wheel::FL, &p.left_m, sr + l),
            (Wheel::FR, &p.right_m, sr + l),
            (Wheel::RL, &p.left_m, sr),
            (Wheel::RR, &p.right_m, sr),
        ] {
            let (zi, zdot) = interp(z, s);
            assert!((c[wheel].z_m - zi).abs() < 1e-12, "{wheel:?} step {k}");
            // At a node the two position roundings may pick neighbouring segments.
            let u = s / p.dx_m;
            if (u - u.round()).abs() > 1e-9 {
                assert!((c[wheel].zdot_m_per_s - zdot).abs() < 1e-9 * (1.0 + zdot.abs()));
            }
        }
    }
}

#[test]
fn road_velocity_variance_matches_the_closed_form() {
    // For w = 2 the slope PSD is white, (2π·n0)²·Gd(n0); the interpolant's slope on a grid is
    // the finite difference, with transfer sinc²(n·Δx). So var(ż) = v²·∫(2πn)²·Gd(n)·sinc²(nΔx) dn
    // over the band; one 3 km realisation is within ±5 % (thousands of independent lines).
    let p = road(0.05, 3000.0, 5);
    let v = 25.0;
    let dt = 0.05 / v; // one grid step per time step: every segment once
    let steps = ((3000.0 - 3.0) / (v * dt)) as u64;
    let var: f64 = WheelInputs::new(&p, 2.6, v, dt, steps, 0.0)
        .unwrap()
        .map(|c| c[Wheel::RL].zdot_m_per_s.powi(2))
        .sum::<f64>()
        / (steps + 1) as f64;
    let spec = RoadSpec::class_preset(Iso8608Class::C);
    let m = 20_000;
    let (a, b) = (spec.n_min_cycles_per_m, spec.n_max_cycles_per_m);
    let dn = (b - a) / m as f64;
    let expected: f64 = (0..m)
        .map(|i| {
            let n = a + (i as f64 + 0.5) * dn;
            let s = ridesim_road::enveloping_transfer(n, 0.05);
            v * v * (2.0 * PI * n).powi(2) * spec.displacement_psd_m3(n) * s * s * dn
        })
        .sum();
    assert!((var / expected - 1.0).abs() < 0.05, "{var} vs {expected}");
}

#[test]
fn the_stream_holds_only_a_reference() {
    // A one-hour drive streams from the profile without a copy of the time series.
    assert!(std::mem::size_of::<WheelInputs<'static>>() <= 64);
    let p = road(0.05, 200.0, 6);
    let need = drive_length_m(2.6, 20.0, 0.001, 9000, 1.0);
    assert!((need - 183.6).abs() < 1e-9);
    let mut w = WheelInputs::new(&p, 2.6, 20.0, 0.001, 9000, 1.0).unwrap();
    assert_eq!(w.len(), 9001);
    w.nth(8999).unwrap();
    assert_eq!(w.len(), 1);
    assert!(w.next().is_some() && w.next().is_none());
}

#[test]
fn a_drive_past_the_end_is_an_error() {
    let p = road(0.05, 100.0, 7);
    let e = WheelInputs::new(&p, 2.6, 20.0, 0.01, 500, 0.0)
        .unwrap_err()
        .to_string();
    assert!(e.contains("too short") && e.contains("102.6 m"), "{e}");
    let e = WheelInputs::new(&p, 2.6, 0.0, 0.01, 5, 0.0)
        .unwrap_err()
        .to_string();
    assert!(e.contains("speed_m_per_s must be > 0 m/s"), "{e}");
    let e = WheelInputs::new(&p, 2.6, 10.0, -0.01, 5, 0.0)
        .unwrap_err()
        .to_string();
    assert!(e.contains("dt_s must be > 0 s"), "{e}");
}

#[test]
fn shipped_road_files_are_valid_and_document_their_class() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("roads");
    let readme = std::fs::read_to_string(dir.join("README.md")).unwrap();
    for (letter, class) in [
        ("a", Iso8608Class::A),
        ("b", Iso8608Class::B),
        ("c", Iso8608Class::C),
        ("d", Iso8608Class::D),
        ("e", Iso8608Class::E),
    ] {
        let name = format!("iso8608-{letter}.json");
        let text = std::fs::read_to_string(dir.join(&name)).unwrap();
        let spec = RoadSpec::from_json(&text, &name).unwrap();
        assert_eq!(spec.class, Some(class));
        assert!(readme.contains(&name), "roads/README.md lacks {name}");
        // Every field of the file is explained in the README.
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        for key in v.as_object().unwrap().keys() {
            assert!(readme.contains(&format!("`{key}`")), "README lacks `{key}`");
        }
    }
}
