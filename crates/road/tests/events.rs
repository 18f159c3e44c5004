//! Road events (issue 11): their JSON form, that they add onto the identical random profile,
//! that they pass through the tire footprint like the rest of the road (a 1 − cos bump seen
//! through a footprint against the closed-form moving average), that CSV and OpenCRG carry them
//! and that the analysis still reads such profiles.

use ridesim_model::{Corners, Wheel};
use ridesim_road::{
    AnalysisOptions, CrgFormat, Iso8608Class, ProfileIntegral, RoadEvent, RoadSpec, Tracks,
    TwoTrackProfile, WheelInputs, analyze, generate,
};
use std::f64::consts::PI;

const POTHOLE_ON_C: &str = r#"{
  "class": "C", "length_m": 300, "seed": 11,
  "events": [
    {"type": "pothole", "at_m": 120, "depth_m": 0.06, "length_m": 0.4, "tracks": "left"},
    {"type": "bump", "at_m": 200, "height_m": 0.05, "length_m": 0.6}
  ]
}"#;

#[test]
fn events_add_onto_the_identical_random_profile() {
    let with = RoadSpec::from_json(POTHOLE_ON_C, "pothole.json").unwrap();
    let mut without = with.clone();
    without.events.clear();
    let (a, b) = (
        generate(&with, 1.5).unwrap(),
        generate(&without, 1.5).unwrap(),
    );
    let mut diff_left = vec![0.0; a.len()];
    let mut diff_right = vec![0.0; a.len()];
    for i in 0..a.len() {
        diff_left[i] = a.left_m[i] - b.left_m[i];
        diff_right[i] = a.right_m[i] - b.right_m[i];
    }
    // Away from the events the two profiles are the same bytes.
    for i in (0..2300).chain(2500..3990).chain(4030..a.len()) {
        assert_eq!(a.left_m[i].to_bits(), b.left_m[i].to_bits(), "left {i}");
        assert_eq!(a.right_m[i].to_bits(), b.right_m[i].to_bits(), "right {i}");
    }
    // The pothole is on the left only, full depth inside, area d·L; the bump on both.
    assert!(diff_right[2390..2420].iter().all(|d| *d == 0.0));
    assert!((diff_left[2405] + 0.06).abs() < 1e-12);
    let area: f64 = diff_left[2300..2500].iter().sum::<f64>() * 0.05;
    assert!((area + 0.06 * 0.4).abs() < 1e-12, "{area}");
    assert!((diff_left[4006] - 0.05).abs() < 1e-12 && (diff_right[4006] - 0.05).abs() < 1e-12);
    // The same inputs give the same bytes.
    let again = generate(&with, 1.5).unwrap();
    assert_eq!(again, a);
}

#[test]
fn smooth_roads_parse_and_round_trip() {
    let s = RoadSpec::from_json(
        r#"{"class": "Smooth", "length_m": 100, "events": [{"type": "step", "at_m": 50, "height_m": -0.02, "tracks": "right"}]}"#,
        "step.json",
    )
    .unwrap();
    assert!(s.smooth && s.class.is_none() && s.has_events());
    assert_eq!(s.effective_gd_n0_m3(), 0.0);
    assert_eq!(s.band_variance_m2(), 0.0);
    let text = serde_json::to_string(&s).unwrap();
    assert!(text.contains(r#""class":"smooth""#), "{text}");
    assert!(text.contains(r#""type":"step""#), "{text}");
    assert_eq!(RoadSpec::from_json(&text, "t").unwrap(), s);
    let p = generate(&s, 1.5).unwrap();
    assert!(p.left_m.iter().all(|z| *z == 0.0));
    assert_eq!(p.right_m[999], 0.0);
    assert!((p.right_m[1000] + 0.01).abs() < 1e-15); // the edge on a node: half its cell
    assert_eq!(p.right_m[2000], -0.02);
    // An existing road file serialises exactly as before (no `events`, no `smooth`).
    let c = RoadSpec::class_preset(Iso8608Class::C);
    let text = serde_json::to_string(&c).unwrap();
    assert!(
        !text.contains("events") && !text.contains("smooth"),
        "{text}"
    );
}

#[test]
fn bad_event_json_is_one_line_naming_the_field() {
    let cases = [
        (
            r#"{"class": "smooth", "events": [{"type": "bumpp", "at_m": 5}]}"#,
            "unknown variant `bumpp`, expected one of `bump`, `trapezoid`, `pothole`, `step`, `cleat`",
        ),
        (
            r#"{"class": "smooth", "events": [{"type": "bump", "at_m": 5, "height_m": 0.05, "length_m": 0.5, "tracks": "middle"}]}"#,
            "unknown variant `middle`, expected one of `both`, `left`, `right`",
        ),
        (
            r#"{"class": "smooth", "events": [{"type": "bump", "at_m": 5, "height_m": 0.05}]}"#,
            "missing field `length_m`",
        ),
        (
            r#"{"class": "smooth", "events": [{"type": "cleat", "at_m": 5, "height_m": 0.05, "length_m": 0.5, "depth_m": 1}]}"#,
            "unknown field `depth_m`",
        ),
        (
            r#"{"class": "smooth", "length_m": 100, "events": [{"type": "pothole", "at_m": 5, "depth_m": -0.05, "length_m": 0.5}]}"#,
            "events[0].depth_m must be in (0, 1] m, got -0.05 m",
        ),
        (
            r#"{"class": "smooth", "length_m": 100, "events": [{"type": "step", "at_m": 5, "height_m": 0.01}, {"type": "bump", "at_m": 500, "height_m": 0.05, "length_m": 0.5}]}"#,
            "events[1].at_m must be in [0, length_m = 100 m], got 500 m",
        ),
        (r#"{"class": "smooth", "gd_n0_m3": 1e-4}"#, "smooth"),
        (
            r#"{"class": "rough"}"#,
            "or smooth for a road without roughness",
        ),
    ];
    for (json, needle) in cases {
        let e = RoadSpec::from_json(json, "road.json")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(needle) && e.starts_with("road.json: "),
            "{json}: {e}"
        );
        assert!(!e.contains('\n') && e.len() < 300, "{e}");
    }
}

/// ∫₀ˣ of the 1 − cos bump of height h and length L (x clamped to the bump), m².
fn bump_integral(x: f64, h: f64, l: f64) -> f64 {
    let x = x.clamp(0.0, l);
    0.5 * h * (x - l / (2.0 * PI) * (2.0 * PI * x / l).sin())
}

/// The largest deviation of the footprint-averaged input from the closed-form moving average,
/// and the peak input, for a bump sampled every `dx` m.
fn footprint_deviation(dx: f64) -> (f64, f64, f64) {
    // Smooth road, 1 − cos bump h = 50 mm, L = 0.5 m at 10 m; footprint 0.2 m on every wheel.
    let (h, l, at, b) = (0.05, 0.5, 10.0, 0.2);
    let spec = RoadSpec::smooth_road(
        20.0,
        dx,
        vec![RoadEvent::Bump {
            at_m: at,
            height_m: h,
            length_m: l,
            tracks: Tracks::Both,
        }],
    );
    let p = generate(&spec, 1.5).unwrap();
    let integral = ProfileIntegral::new(&p);
    let (wheelbase, v, dt, start) = (2.5, 10.0, 3.7e-4, 0.5);
    let steps = 4000; // the front axle from 3 m to 17.8 m: over the whole bump, off the grid
    let inputs = WheelInputs::new(&p, wheelbase, v, dt, steps, start)
        .unwrap()
        .with_footprint(&integral, Corners([b; 4]))
        .unwrap();
    let mut worst: f64 = 0.0;
    let mut peak: f64 = 0.0;
    for (k, c) in inputs.enumerate() {
        let s = start + wheelbase + v * dt * k as f64;
        let want =
            (bump_integral(s + 0.5 * b - at, h, l) - bump_integral(s - 0.5 * b - at, h, l)) / b;
        for w in [Wheel::FL, Wheel::FR] {
            worst = worst.max((c[w].z_m - want).abs());
        }
        peak = peak.max(c[Wheel::FL].z_m);
    }
    let centre =
        (bump_integral(0.5 * l + 0.5 * b, h, l) - bump_integral(0.5 * l - 0.5 * b, h, l)) / b;
    (worst, peak, centre)
}

#[test]
fn a_bump_through_the_footprint_is_its_closed_form_moving_average() {
    // The footprint averages the linear interpolant of the sampled bump exactly; what is left is
    // the interpolation error of the cosine, at most (h/2)·(2π/L)²·Δx²/12 on average over a
    // cell: 33 µm at Δx = 1 cm (0.07 % of h), measured 25 µm; second order in Δx.
    let (h, l) = (0.05, 0.5);
    let bound = |dx: f64| 0.5 * h * (2.0 * PI / l).powi(2) * dx * dx / 12.0;
    let (coarse, peak, centre) = footprint_deviation(0.01);
    assert!(coarse < bound(0.01), "worst deviation {coarse:e} m at 1 cm");
    let (fine, _, _) = footprint_deviation(0.005);
    assert!(fine < bound(0.005), "worst deviation {fine:e} m at 5 mm");
    assert!((coarse / fine - 4.0).abs() < 0.6, "{coarse:e} / {fine:e}");
    // The 0.2 m footprint lowers the 50 mm peak (closed form 43.9 mm).
    assert!((peak - centre).abs() < bound(0.01), "{peak} {centre}");
    assert!((centre - 0.0439).abs() < 1e-4, "{centre}");
    eprintln!("footprint deviation {coarse:e} m at 1 cm, {fine:e} m at 5 mm; peak {peak} m");
}

#[test]
fn csv_and_opencrg_carry_events_and_analysis_reads_them() {
    let spec = RoadSpec::from_json(POTHOLE_ON_C, "pothole.json").unwrap();
    let p = generate(&spec, 1.5).unwrap();
    let csv = TwoTrackProfile::from_csv(&p.to_csv(), "p.csv").unwrap();
    assert_eq!(csv, p);
    let crg = p
        .to_opencrg(1.5, CrgFormat::Text, &["events".into()])
        .unwrap();
    let back = TwoTrackProfile::from_opencrg(&crg, "p.crg", None).unwrap();
    assert!((back.left_m[2405] - p.left_m[2405]).abs() < 1e-6);
    let a = analyze(&p, &AnalysisOptions::default()).unwrap();
    assert!(a.iri_left_m_per_km.is_some_and(f64::is_finite) && a.gd_n0_m3 > 0.0);
    // A smooth road with one bump: the analysis neither panics nor invents a NaN.
    let smooth = RoadSpec::from_json(
        r#"{"class": "smooth", "length_m": 300, "events": [{"type": "bump", "at_m": 100, "height_m": 0.05, "length_m": 0.6}]}"#,
        "bump.json",
    )
    .unwrap();
    match analyze(
        &generate(&smooth, 1.5).unwrap(),
        &AnalysisOptions::default(),
    ) {
        Ok(a) => assert!(a.iri_left_m_per_km.is_some_and(f64::is_finite) && a.gd_n0_m3.is_finite()),
        Err(e) => assert!(!e.to_string().contains('\n'), "{e}"),
    }
}
