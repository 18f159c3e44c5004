//! The linear path is bit for bit what it was before the nonlinear suspension elements
//! (issue 11): a digest of every pre-existing field of every sample of four linear drives
//! (Newmark and RK4, linear and unilateral contact) on the paper car over a synthetic
//! piecewise-linear road (road nodes inside the steps) must equal the digest the code before
//! the change produced (commit 2ef770e, recorded here by running this same file against it).
//!
//! A failure means the linear results changed in their last bits: either a change meant to
//! leave them alone did not, or the toolchain or the target changed the floating-point
//! code (the digests were made with rustc 1.95.0 on x86_64, release and debug alike since the
//! code has no `fast-math`). Re-record with `RIDESIM_PRINT_DIGESTS=1 cargo test -p ridesim-solver
//! --test linear_bits -- --nocapture` on the code before a change, never after it.

use ridesim_model::{Corners, Model, ModelOptions, WheelInput, paper_vehicle};
use ridesim_solver::{
    Contact, Flow, InitialState, Integrator, Observer, ObserverError, Scheme, SolverOptions,
    StepSample,
};

const STEPS: u64 = 20_000;
const SPEED_M_PER_S: f64 = 20.0;
const DT_S: f64 = 1e-3;
const DX_M: f64 = 0.05;

/// FNV-1a over the bits of the pre-existing sample fields.
struct Digest(u64);

impl Digest {
    fn add(&mut self, x: f64) {
        for b in x.to_bits().to_le_bytes() {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x100_0000_01b3);
        }
    }
}

impl Observer for Digest {
    fn observe(&mut self, s: &StepSample) -> Result<Flow, ObserverError> {
        let b = &s.body;
        for x in [
            s.t_s,
            s.distance_m,
            b.heave_m,
            b.roll_rad,
            b.pitch_rad,
            b.heave_rate_m_per_s,
            b.roll_rate_rad_per_s,
            b.pitch_rate_rad_per_s,
            b.heave_acc_m_per_s2,
            b.roll_acc_rad_per_s2,
            b.pitch_acc_rad_per_s2,
        ] {
            self.add(x);
        }
        for w in &s.wheels.0 {
            for x in [
                w.hop_m,
                w.hop_rate_m_per_s,
                w.road_m,
                w.road_rate_m_per_s,
                w.body_corner_m,
                w.suspension_travel_m,
                w.tire_deflection_m,
                w.tire_load_n,
                w.dynamic_load_n,
                f64::from(u8::from(w.in_contact)),
                w.load_jump_n,
                w.load_jump_at,
            ] {
                self.add(x);
            }
        }
        Ok(Flow::Continue)
    }
}

/// A rough piecewise-linear road: node heights from a fixed LCG (±25 mm, with an 80 mm ramp
/// that lifts the front wheels off under unilateral contact), the rear the front delayed by
/// the wheelbase, the right track a shifted copy.
fn road(x_m: f64) -> (f64, f64) {
    let node = |k: i64| -> f64 {
        let mut z = (k as u64)
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        z ^= z >> 29;
        let r = (z >> 11) as f64 / (1u64 << 53) as f64;
        let ramp = if (4000..4010).contains(&k) { 0.08 } else { 0.0 };
        0.05 * (r - 0.5) + ramp
    };
    let k = (x_m / DX_M).floor();
    let f = x_m / DX_M - k;
    let (a, b) = (node(k as i64), node(k as i64 + 1));
    (a + f * (b - a), (b - a) / DX_M * SPEED_M_PER_S)
}

fn inputs(model: &Model) -> Vec<Corners<WheelInput>> {
    let l = model.wheelbase_m();
    (0..=STEPS)
        .map(|k| {
            let x = k as f64 * SPEED_M_PER_S * DT_S + l + 1.0;
            Corners::from_fn(|w| {
                let front = w.index() < 2;
                let right = w.index() % 2 == 1;
                let (z, zd) = road(x - if front { 0.0 } else { l } + if right { 7.3 } else { 0.0 });
                WheelInput {
                    z_m: z,
                    zdot_m_per_s: zd,
                }
            })
        })
        .collect()
}

/// The digests of the four drives, in the order Newmark/linear, Newmark/unilateral,
/// RK4/linear, RK4/unilateral.
fn digests() -> [u64; 4] {
    let model = Model::new(&paper_vehicle(), ModelOptions::default()).unwrap();
    let road = inputs(&model);
    let mut out = [0; 4];
    let mut i = 0;
    for scheme in [Scheme::newmark_average_acceleration(), Scheme::Rk4] {
        for contact in [Contact::Linear, Contact::Unilateral] {
            let opts = SolverOptions {
                scheme,
                dt_s: DT_S,
                contact,
            };
            let mut integ = Integrator::new(&model, opts).unwrap();
            let mut d = Digest(0xcbf2_9ce4_8422_2325);
            let mut it = road.iter().copied();
            let done = integ
                .run(
                    &mut it,
                    STEPS,
                    InitialState::StaticOnRoad,
                    SPEED_M_PER_S,
                    &mut d,
                )
                .unwrap();
            assert_eq!(done, STEPS);
            out[i] = d.0;
            i += 1;
        }
    }
    out
}

/// Recorded by running this file on the code before the nonlinear elements (commit 2ef770e).
const BEFORE: [u64; 4] = [
    0x2edd_e382_8016_b790,
    0x5d54_4506_f7a6_1ac4,
    0xcd47_e8c5_0335_891c,
    0xf79a_eb4c_262a_e1bf,
];

#[test]
#[cfg(target_arch = "x86_64")]
fn linear_drive_is_bit_identical_to_the_code_before_nonlinear_elements() {
    let now = digests();
    if std::env::var_os("RIDESIM_PRINT_DIGESTS").is_some() {
        println!("digests: {now:#018x?}");
    }
    assert_eq!(now, BEFORE, "linear results changed bits: {now:#018x?}");
}
