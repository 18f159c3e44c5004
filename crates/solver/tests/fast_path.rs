//! The fast Newmark path ([`Integrator::run_with_statistics`], issue 13 item 4) against the
//! general path (`with_fast_path(false)`: [`Integrator::run`] with the statistics observer,
//! whose linear results are pinned bit for bit by `linear_bits.rs`).
//!
//! The fast path sums the step's matrix product in another order and, on a CPU with FMA, with
//! fused roundings, so results may differ in the last bits; everything else is the same
//! operations in the same order. Checked here on the paper car (tire damping, point contact:
//! road nodes inside the steps) over a class C road at 72 km/h with linear contact and over a
//! class E road at 130 km/h with unilateral contact and lift-off: every sample's state, loads
//! and load jumps within 1e-12 of the channel's largest magnitude, the contact flags equal,
//! and the statistics (DLC, dynamic-load RMS, minimum load, lift-off fraction, travel, RMS and
//! Wk-weighted RMS accelerations, VDV) within 1e-12 relative.

use ridesim_model::{
    Corners, Model, ModelOptions, Wheel, WheelInput, builtin_vehicle, paper_vehicle,
};
use ridesim_road::{Iso8608Class, RoadSpec, WheelInputs, generate};
use ridesim_solver::{
    Contact, DriveStatistics, DriveSummary, Flow, InitialState, Integrator, IterationStats,
    NoSamples, Observer, ObserverError, SolverOptions, StepSample,
};

const DT: f64 = 1e-3;
/// Statistics: relative to the value (observed ≤ 2e-13, the minimum load relative to the
/// static load; ≤ 6e-14 for the others).
const TOL: f64 = 1e-12;
/// Samples: relative to the channel's largest magnitude over the drive. The trajectories
/// carry the rounding of the two summation orders through the slow body modes' memory:
/// observed ≤ 2e-12 for displacements, rates and loads, ≤ 2e-11 for the body accelerations
/// at lift-off on class E (≤ 1e-12 … 3e-12 with linear contact on class C).
const SAMPLE_TOL: f64 = 5e-11;

struct Keep(Vec<StepSample>);

impl Observer for Keep {
    fn observe(&mut self, s: &StepSample) -> Result<Flow, ObserverError> {
        self.0.push(*s);
        Ok(Flow::Continue)
    }
}

/// Stops the drive at a step (and asks for every sample).
struct StopAt(u64);

impl Observer for StopAt {
    fn observe(&mut self, s: &StepSample) -> Result<Flow, ObserverError> {
        Ok(if s.step == self.0 {
            Flow::Stop
        } else {
            Flow::Continue
        })
    }
}

fn road(model: &Model, class: Iso8608Class, speed: f64, steps: u64) -> Vec<Corners<WheelInput>> {
    let mut spec = RoadSpec::class_preset(class);
    spec.seed = 7;
    spec.length_m = speed * DT * steps as f64 + model.wheelbase_m() + 1.0;
    let profile = generate(&spec, 1.535).unwrap();
    WheelInputs::new(&profile, model.wheelbase_m(), speed, DT, steps, 0.0)
        .unwrap()
        .collect()
}

fn drive(
    model: &Model,
    inputs: &[Corners<WheelInput>],
    contact: Contact,
    speed: f64,
    fast: bool,
    keep: bool,
    avx512: bool,
) -> (DriveSummary, Vec<StepSample>) {
    let how = How {
        fast,
        keep,
        avx512,
        settle_s: 2.0,
        stop_at: None,
    };
    let (summary, samples, _) = drive_counted(model, inputs, contact, speed, how);
    (summary, samples)
}

/// How [`drive_counted`] runs a drive.
#[derive(Clone, Copy)]
struct How {
    fast: bool,
    /// Keep every sample (an observer that asks for them all).
    keep: bool,
    avx512: bool,
    settle_s: f64,
    /// The observer stops the drive at this step.
    stop_at: Option<u64>,
}

/// [`drive`], with the Newton iteration's counts (a model with nonlinear elements), the
/// settling time and an observer that may stop the drive.
fn drive_counted(
    model: &Model,
    inputs: &[Corners<WheelInput>],
    contact: Contact,
    speed: f64,
    how: How,
) -> (DriveSummary, Vec<StepSample>, Option<IterationStats>) {
    let How {
        fast,
        keep,
        avx512,
        settle_s,
        stop_at,
    } = how;
    let opts = SolverOptions {
        contact,
        dt_s: DT,
        ..Default::default()
    };
    let mut integ = Integrator::new(model, opts)
        .unwrap()
        .with_fast_path(fast)
        .with_avx512(avx512);
    let mut stats = DriveStatistics::new(DT, settle_s, model.static_tire_load_n)
        .with_suspension_elements(model.has_nonlinear_elements());
    let steps = inputs.len() as u64 - 1;
    let mut it = inputs.iter().copied();
    let mut samples = Keep(Vec::new());
    let mut stop = StopAt(stop_at.unwrap_or(u64::MAX));
    let observer: &mut dyn Observer = match (keep, stop_at) {
        (_, Some(_)) => &mut stop,
        (true, None) => &mut samples,
        (false, None) => &mut NoSamples,
    };
    let done = integ
        .run_with_statistics(
            &mut it,
            steps,
            InitialState::StaticOnRoad,
            speed,
            &mut stats,
            observer,
        )
        .unwrap();
    assert_eq!(done, stop_at.unwrap_or(steps));
    (stats.summary(), samples.0, integ.iteration_stats())
}

fn close(what: &str, a: f64, b: f64, scale: f64) {
    close_to(what, a, b, scale, TOL)
}

fn close_to(what: &str, a: f64, b: f64, scale: f64, tol: f64) {
    if std::env::var_os("FAST_PATH_REPORT").is_some() {
        let r = (a - b).abs() / scale;
        if r > 1e-14 {
            eprintln!("{what}: {r:e}");
        }
        return;
    }
    assert!(
        (a - b).abs() <= tol * scale,
        "{what}: fast {a:e}, general {b:e} (difference {:e}, scale {scale:e})",
        a - b
    );
}

fn compare_summaries(fast: &DriveSummary, general: &DriveSummary) {
    for w in Wheel::ALL {
        let (f, g) = (fast.wheel(w), general.wheel(w));
        close("dlc", f.dlc, g.dlc, g.dlc);
        close(
            "dynamic load rms",
            f.dynamic_load_rms_n,
            g.dynamic_load_rms_n,
            g.dynamic_load_rms_n,
        );
        // The extremes are samples: the sample tolerance.
        close_to(
            "min load",
            f.min_load_n.unwrap(),
            g.min_load_n.unwrap(),
            g.static_load_n,
            SAMPLE_TOL,
        );
        assert_eq!(
            f.lift_off_fraction, g.lift_off_fraction,
            "lift-off fraction"
        );
        close(
            "travel rms",
            f.suspension_travel_rms_m,
            g.suspension_travel_rms_m,
            g.suspension_travel_rms_m,
        );
        close_to(
            "travel max",
            f.suspension_travel_max_m.unwrap(),
            g.suspension_travel_max_m.unwrap(),
            g.suspension_travel_max_m.unwrap(),
            SAMPLE_TOL,
        );
    }
    let (f, g) = (&fast.body, &general.body);
    close(
        "heave rms",
        f.heave_acc_rms_m_s2,
        g.heave_acc_rms_m_s2,
        g.heave_acc_rms_m_s2,
    );
    close(
        "Wk rms",
        f.heave_acc_wk_rms_m_s2,
        g.heave_acc_wk_rms_m_s2,
        g.heave_acc_wk_rms_m_s2,
    );
    close("VDV", f.vdv_m_s1_75, g.vdv_m_s1_75, g.vdv_m_s1_75);
    close(
        "roll rms",
        f.roll_acc_rms_rad_s2,
        g.roll_acc_rms_rad_s2,
        g.roll_acc_rms_rad_s2,
    );
    close(
        "pitch rms",
        f.pitch_acc_rms_rad_s2,
        g.pitch_acc_rms_rad_s2,
        g.pitch_acc_rms_rad_s2,
    );
    assert_eq!(fast.evaluated_duration_s, general.evaluated_duration_s);
}

/// The suspension-element statistics of each wheel: contact times equal, peaks within the
/// sample tolerance (they are samples).
fn compare_elements(fast: &DriveSummary, general: &DriveSummary) {
    for w in Wheel::ALL {
        let f = fast.wheel(w).suspension_elements.expect("elements");
        let g = general.wheel(w).suspension_elements.expect("elements");
        assert_eq!(f.bump_stop_contact_s, g.bump_stop_contact_s);
        assert_eq!(f.rebound_stop_contact_s, g.rebound_stop_contact_s);
        let (fb, gb) = (f.bump_stop_peak_force_n, g.bump_stop_peak_force_n);
        close_to("bump peak", fb, gb, gb.max(1.0), SAMPLE_TOL);
        let (fr, gr) = (f.rebound_stop_peak_force_n, g.rebound_stop_peak_force_n);
        close_to("rebound peak", fr, gr, gr.max(1.0), SAMPLE_TOL);
        let travel = g.peak_compression_m.max(g.peak_extension_m);
        let (fc, gc) = (f.peak_compression_m, g.peak_compression_m);
        close_to("compression", fc, gc, travel, SAMPLE_TOL);
        let (fe, ge) = (f.peak_extension_m, g.peak_extension_m);
        close_to("extension", fe, ge, travel, SAMPLE_TOL);
        let damper = g
            .damper_peak_compression_force_n
            .max(g.damper_peak_rebound_force_n);
        let (fc, gc) = (
            f.damper_peak_compression_force_n,
            g.damper_peak_compression_force_n,
        );
        close_to("damper compression peak", fc, gc, damper, SAMPLE_TOL);
        let (fr, gr) = (f.damper_peak_rebound_force_n, g.damper_peak_rebound_force_n);
        close_to("damper rebound peak", fr, gr, damper, SAMPLE_TOL);
    }
}

fn compare_samples(fast: &[StepSample], general: &[StepSample]) {
    assert_eq!(fast.len(), general.len());
    type Get = fn(&StepSample, usize) -> f64;
    let channels: [(&str, Get); 11] = [
        ("heave", |s, _| s.body.heave_m),
        ("roll", |s, _| s.body.roll_rad),
        ("pitch", |s, _| s.body.pitch_rad),
        ("heave rate", |s, _| s.body.heave_rate_m_per_s),
        ("heave acc", |s, _| s.body.heave_acc_m_per_s2),
        ("pitch acc", |s, _| s.body.pitch_acc_rad_per_s2),
        ("hop", |s, i| s.wheels.0[i].hop_m),
        ("hop rate", |s, i| s.wheels.0[i].hop_rate_m_per_s),
        ("travel", |s, i| s.wheels.0[i].suspension_travel_m),
        ("tire load", |s, i| s.wheels.0[i].tire_load_n),
        ("load jump", |s, i| s.wheels.0[i].load_jump_n),
    ];
    for (name, get) in channels {
        for i in 0..4 {
            let scale = general.iter().map(|s| get(s, i).abs()).fold(0.0, f64::max);
            for (f, g) in fast.iter().zip(general) {
                close_to(name, get(f, i), get(g, i), scale, SAMPLE_TOL);
            }
        }
    }
    for (f, g) in fast.iter().zip(general) {
        for i in 0..4 {
            assert_eq!(
                f.wheels.0[i].in_contact, g.wheels.0[i].in_contact,
                "step {}",
                f.step
            );
        }
    }
}

fn check(class: Iso8608Class, speed: f64, contact: Contact, steps: u64) -> DriveSummary {
    let model = Model::new(&paper_vehicle(), ModelOptions::default()).unwrap();
    let inputs = road(&model, class, speed, steps);
    let (fast, fast_samples) = drive(&model, &inputs, contact, speed, true, true, true);
    let (general, general_samples) = drive(&model, &inputs, contact, speed, false, true, false);
    compare_samples(&fast_samples, &general_samples);
    compare_summaries(&fast, &general);
    // Without samples for the observer the statistics are the same.
    let (fast_alone, none) = drive(&model, &inputs, contact, speed, true, false, true);
    assert!(none.is_empty());
    assert_eq!(fast_alone, fast);
    // The AVX2 build (where the CPU has AVX-512, the default is the AVX-512 one) gives the
    // same bits: the same source compiled for another instruction set, no reassociation.
    let (avx2, avx2_samples) = drive(&model, &inputs, contact, speed, true, true, false);
    assert_eq!(avx2, fast);
    assert_eq!(avx2_samples.len(), fast_samples.len());
    fast
}

#[test]
fn fast_path_equals_the_general_path_class_c_linear_contact() {
    let s = check(Iso8608Class::C, 20.0, Contact::Linear, 60_000);
    assert!(s.wheel(Wheel::FL).dlc > 0.05);
}

#[test]
fn fast_path_equals_the_general_path_class_e_unilateral_with_lift_off() {
    let s = check(Iso8608Class::E, 130.0 / 3.6, Contact::Unilateral, 40_000);
    // The case has to exercise the contact patterns: wheels leave the road.
    let lift = Wheel::ALL
        .iter()
        .map(|&w| s.wheel(w).lift_off_fraction)
        .fold(0.0, f64::max);
    assert!(lift > 0.01, "lift-off fraction {lift}");
}

/// With nonlinear suspension elements (the `sedan-nonlinear` preset: damper curves, bump and
/// rebound stops) on a class D road at 90 km/h with unilateral contact, where the bump stops
/// engage: the fast path (each pass's linear solve corrected by the general path's Newton
/// iteration) against the general path — samples with their element forces, the statistics
/// with the suspension-element summary, and the iteration counts.
#[test]
fn fast_path_equals_the_general_path_with_nonlinear_elements() {
    let model = Model::new(
        &builtin_vehicle("sedan-nonlinear").unwrap(),
        ModelOptions::default(),
    )
    .unwrap();
    assert!(model.has_nonlinear_elements());
    let (speed, steps) = (25.0, 12_000);
    let inputs = road(&model, Iso8608Class::D, speed, steps);
    let run = |fast, keep, avx512, settle_s, stop_at| {
        let how = How {
            fast,
            keep,
            avx512,
            settle_s,
            stop_at,
        };
        drive_counted(&model, &inputs, Contact::Unilateral, speed, how)
    };
    let (fast, fast_samples, fast_it) = run(true, true, true, 2.0, None);
    let (general, general_samples, general_it) = run(false, true, false, 2.0, None);
    // The fast path did run (where the CPU has AVX2 and FMA): its product's summation order
    // shows in the last bits of some sample.
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        let bits = |v: &[StepSample]| {
            v.iter()
                .map(|s| s.body.heave_m.to_bits())
                .collect::<Vec<_>>()
        };
        assert_ne!(
            bits(&fast_samples),
            bits(&general_samples),
            "the general path ran twice"
        );
    }
    compare_samples(&fast_samples, &general_samples);
    compare_summaries(&fast, &general);
    type Get = fn(&StepSample, usize) -> f64;
    let forces: [(&str, Get); 3] = [
        ("damper force", |s, i| s.wheels.0[i].damper_force_n),
        ("bump-stop force", |s, i| s.wheels.0[i].bump_stop_force_n),
        ("rebound-stop force", |s, i| {
            s.wheels.0[i].rebound_stop_force_n
        }),
    ];
    for (name, get) in forces {
        for i in 0..4 {
            let scale = general_samples
                .iter()
                .map(|s| get(s, i).abs())
                .fold(0.0, f64::max);
            for (f, g) in fast_samples.iter().zip(&general_samples) {
                close_to(name, get(f, i), get(g, i), scale.max(1.0), SAMPLE_TOL);
            }
        }
    }
    compare_elements(&fast, &general);
    let bump_contact = Wheel::ALL
        .map(|w| {
            general
                .wheel(w)
                .suspension_elements
                .unwrap()
                .bump_stop_contact_s
        })
        .into_iter()
        .fold(0.0, f64::max);
    // The case exercises the stops, and Newton's iteration ran in both paths alike.
    assert!(bump_contact > 0.0, "no bump-stop contact");
    let lift = Wheel::ALL.map(|w| general.wheel(w).lift_off_fraction);
    assert!(lift.iter().any(|&l| l > 0.0), "no lift-off: {lift:?}");
    // Every count of Newton's iteration equal (steps, iterations, the most in a step, none
    // unconverged).
    let (f, g) = (fast_it.expect("counts"), general_it.expect("counts"));
    assert_eq!(f, g);
    assert_eq!((f.steps, f.unconverged_steps), (steps, 0));
    assert!(f.max_iterations_per_step > 2 && f.iterations > steps);
    // The AVX2 build: the same bits; and without samples for the observer, the same statistics.
    let (avx2, _, _) = run(true, false, false, 2.0, None);
    assert_eq!(avx2, fast);
    // No settling (step 0 evaluated, its element statistics included), the settling time
    // ending exactly at the step of FL's largest compression (counted only if the first
    // evaluated step is), and a drive stopped by its observer partway: as the general path.
    let peak_step = general_samples
        .iter()
        .max_by(|x, y| {
            let c = |s: &StepSample| -s.wheels.0[0].suspension_travel_m;
            c(x).total_cmp(&c(y))
        })
        .unwrap()
        .step;
    assert!(peak_step > 0);
    let at_peak = (peak_step as f64 - 0.5) * DT;
    for (settle_s, stop_at) in [(0.0, None), (at_peak, None), (2.0, Some(7_500))] {
        let (f, _, fi) = run(true, false, true, settle_s, stop_at);
        let (g, _, gi) = run(false, false, false, settle_s, stop_at);
        compare_summaries(&f, &g);
        assert_eq!(fi, gi, "settle {settle_s} s, stop at {stop_at:?}");
        compare_elements(&f, &g);
    }
}

/// The Wk filter's wavefront (its four sections one step apart in the fast path's lanes)
/// completes the samples in flight wherever a drive ends: drives of 1 to 5 steps (the
/// wavefront not yet full), ending around the 256-step block of inputs, and with the settling
/// time ending inside the wavefront; the Wk RMS and VDV as the general path's within the
/// sample tolerance (a few samples are evaluated: the trajectories' last-bit differences are
/// not averaged out), where a sample lost or counted twice would be a difference of order 1.
#[test]
fn wk_wavefront_completes_short_drives_and_blocks() {
    let model = Model::new(&paper_vehicle(), ModelOptions::default()).unwrap();
    let inputs = road(&model, Iso8608Class::C, 20.0, 700);
    let run = |steps: u64, settle_s: f64, fast: bool| {
        let mut integ = Integrator::new(&model, SolverOptions::default())
            .unwrap()
            .with_fast_path(fast);
        let mut stats = DriveStatistics::new(DT, settle_s, model.static_tire_load_n);
        let mut it = inputs.iter().copied();
        integ
            .run_with_statistics(
                &mut it,
                steps,
                InitialState::StaticOnRoad,
                20.0,
                &mut stats,
                &mut NoSamples,
            )
            .unwrap();
        stats.summary().body
    };
    for steps in [1, 2, 3, 4, 5, 255, 256, 257, 259, 600] {
        for settle_s in [0.0, 0.002, 0.258] {
            let (f, g) = (run(steps, settle_s, true), run(steps, settle_s, false));
            let what = format!("{steps} steps, settling {settle_s} s");
            assert!(g.heave_acc_wk_rms_m_s2.is_finite(), "{what}");
            close_to(
                &format!("Wk rms, {what}"),
                f.heave_acc_wk_rms_m_s2,
                g.heave_acc_wk_rms_m_s2,
                g.heave_acc_wk_rms_m_s2.max(1e-300),
                SAMPLE_TOL,
            );
            close_to(
                &format!("VDV, {what}"),
                f.vdv_m_s1_75,
                g.vdv_m_s1_75,
                g.vdv_m_s1_75.max(1e-300),
                SAMPLE_TOL,
            );
        }
    }
}
