//! OpenCRG files written by ridesim read back by an independent reader (the `opencrg` crate,
//! whose tests reproduce the ASAM C-API) with the same heights at the nodes and in between.

use opencrg::{CrgGrid, Uv};
use ridesim_road::{CrgFormat, Iso8608Class, RoadSpec, TwoTrackProfile, generate};

fn profile() -> TwoTrackProfile {
    let spec = RoadSpec {
        length_m: 150.0,
        seed: 9,
        ..RoadSpec::class_preset(Iso8608Class::D)
    };
    generate(&spec, 1.5).unwrap()
}

fn check(format: CrgFormat, tol_m: f64) {
    let p = profile();
    let track = 1.5;
    let bytes = p
        .to_opencrg(
            track,
            format,
            &["ridesim test road, class D, seed 9".into()],
        )
        .unwrap();
    let grid = CrgGrid::from_bytes(&bytes).unwrap_or_else(|e| panic!("{format:?}: {e}"));
    let (nu, nv) = grid.dims();
    assert_eq!((nu, nv), (p.len(), 2));
    let (u0, u1) = grid.u_range();
    assert!(
        u0.abs() < 1e-12 && (u1 - p.length_m()).abs() < 1e-9,
        "{u0} {u1}"
    );
    let (v0, v1) = grid.v_range();
    assert!((v0 + 0.75).abs() < 1e-12 && (v1 - 0.75).abs() < 1e-12);
    let mut worst: f64 = 0.0;
    for i in 0..p.len() {
        let u = i as f64 * p.dx_m;
        let zl = grid.elevation_at_uv(Uv { u, v: 0.75 }).unwrap();
        let zr = grid.elevation_at_uv(Uv { u, v: -0.75 }).unwrap();
        worst = worst
            .max((zl - p.left_m[i]).abs())
            .max((zr - p.right_m[i]).abs());
        // Between the tracks the reader interpolates linearly.
        let zc = grid.elevation_at_uv(Uv { u, v: 0.0 }).unwrap();
        assert!(
            (zc - 0.5 * (p.left_m[i] + p.right_m[i])).abs() < 2.0 * tol_m,
            "i {i}: centre {zc} vs {} {}",
            p.left_m[i],
            p.right_m[i]
        );
    }
    assert!(worst < tol_m, "{format:?}: worst node error {worst} m");
    // ridesim's own reader (through the same crate) gives the profile back.
    let q = TwoTrackProfile::from_opencrg(&bytes, "t.crg", None).unwrap();
    assert_eq!(q.len(), p.len());
    assert!((q.dx_m - p.dx_m).abs() < 1e-12);
    for (a, b) in q
        .left_m
        .iter()
        .zip(&p.left_m)
        .chain(q.right_m.iter().zip(&p.right_m))
    {
        assert!((a - b).abs() < tol_m);
    }
    let q2 = TwoTrackProfile::from_opencrg(&bytes, "t.crg", Some(1.5)).unwrap();
    assert_eq!(q, q2);
    let e = TwoTrackProfile::from_opencrg(&bytes, "t.crg", Some(3.0))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("v = 1.5 m is outside") && e.starts_with("t.crg"),
        "{e}"
    );
}

#[test]
fn text_lrfi_reads_back() {
    // %10.7f rounding (5e-8 m) plus f32 storage in the reader.
    check(CrgFormat::Text, 1e-7);
}

#[test]
fn binary_krbi_reads_back() {
    // f32 rounding: relative 6e-8 of heights below 0.5 m.
    check(CrgFormat::Binary, 5e-8);
}

#[test]
fn garbage_is_a_parse_error() {
    let e = TwoTrackProfile::from_opencrg(b"hello", "x.crg", None)
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("x.crg: OpenCRG"), "{e}");
}

#[test]
fn text_rejects_heights_that_do_not_fit() {
    let p = TwoTrackProfile::new(0.1, vec![0.0, 12.0], vec![0.0, 0.0]).unwrap();
    let e = p
        .to_opencrg(1.5, CrgFormat::Text, &[])
        .unwrap_err()
        .to_string();
    assert!(e.contains("12 m") && e.contains("binary"), "{e}");
    assert!(p.to_opencrg(1.5, CrgFormat::Binary, &[]).is_ok());
}
