//! The fast Newmark path of [`Integrator::run_with_statistics`]: the same scheme, contact
//! patterns, road-node handling and statistics as [`Integrator::run`] with the drive
//! statistics observer, in a loop built for the machine (x86-64 with AVX2 and FMA, detected at
//! run time; elsewhere the general path):
//!
//! - the state lives in six 4-lane registers (q, v, a, each as body = heave, roll, pitch, 0
//!   and wheels = FL, FR, RL, RR); the step's one dense product `u₁ = W f + B₁ q + B₂ v + B₃ a`
//!   (7 × 25) is 50 fused multiply–adds on pre-split columns, summed in three partial sums
//!   so that the step-to-step dependency chain is seven deep;
//! - Newmark's a₁ and v₁ are one fused multiply–add each from u₁ − q and a part computed from
//!   the step start off the chain; the tire loads and the contact pattern (a compare and a
//!   move-mask) are 4-lane operations;
//! - the inputs are pulled a block of steps at a time ([`InputStream::fill`], one dynamic call
//!   a block); the statistics are taken step by step in registers, with the four wheels in the
//!   four lanes, and the ISO 2631 Wk filter's four sections run as a wavefront in the four
//!   lanes (section L on the sample of L steps before: one section deep per step); no
//!   [`crate::StepSample`] is built, and other observers get samples only at the steps their
//!   [`crate::Observer::sample_every`] asks for;
//! - the checks are the general path's: a non-finite state at every step (one compare and
//!   move-mask on a sum of the lanes), the runaway bound ([`super::RUNAWAY_LIMIT_M`]) once a
//!   block, at its end (the same steps as the general path's, [`super::RUNAWAY_CHECK_STEPS`]);
//! - with nonlinear suspension elements, each contact-pattern pass's linear solve is corrected
//!   by the general path's Newton iteration (`Integrator::newton`, the same code, on the state
//!   spilled from the lanes) and the suspension-element statistics are taken from the step's
//!   state (`Integrator::element_points`: the values the general path's sample carries): the
//!   rest of the step stays in the lanes.
//!
//! The product's summation order and fused roundings change results in the last bits (the
//! tests `fast_path.rs` bound them against the general path: statistics within 1e-12
//! relative); the rest is the general path's operations.

use super::{ALL_IN_CONTACT, InputStream, Integrator, Pattern, Scheme};
use crate::error::{SolverError, SolverResult};
use crate::sample::{Flow, Observer};
use crate::stats::DriveStatistics;
use crate::{Contact, InitialState};
use ridesim_model::{Corners, Vec7, Wheel, WheelInput};

/// Steps whose inputs are pulled from the stream at a time: the runaway check's period
/// ([`super::RUNAWAY_CHECK_STEPS`]), checked at the end of each block.
const BLOCK: usize = super::RUNAWAY_CHECK_STEPS as usize;

/// Whether the CPU has what the fast path's AVX-512 build needs (AVX2, FMA, AVX-512F, VL).
pub(super) fn has_avx512() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma")
            && std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512vl")
    }
    #[cfg(not(target_arch = "x86_64"))]
    false
}

impl Integrator<'_> {
    /// Runs a drive like [`Integrator::run`] with `stats` and `observer` as the observers
    /// (statistics first), on the fast path where it applies (Newmark on x86-64 with AVX2 and
    /// FMA, with or without nonlinear suspension elements; the module docs):
    /// the same results to the last bits (1e-12 relative in the tests), the same
    /// statistics, several times faster. `observer` sees the samples its
    /// [`Observer::sample_every`] asks for (every sample, by default). Elsewhere it is
    /// `run(inputs, steps, initial, speed_m_per_s, &mut Tee(stats, observer))`.
    ///
    /// # Errors
    /// As [`Integrator::run`].
    pub fn run_with_statistics(
        &mut self,
        inputs: &mut dyn InputStream,
        steps: u64,
        initial: InitialState,
        speed_m_per_s: f64,
        stats: &mut DriveStatistics,
        observer: &mut dyn Observer,
    ) -> SolverResult<u64> {
        let fast = self.fast_path && matches!(self.options.scheme, Scheme::Newmark { .. });
        if !fast {
            return self.run(
                inputs,
                steps,
                initial,
                speed_m_per_s,
                &mut crate::Tee(stats, observer),
            );
        }
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU has AVX2 and FMA (just detected), all that `run_avx2_fma`
            // requires.
            #[allow(unsafe_code)]
            return unsafe {
                // The loop with the nonlinear elements' code, or without it (compiled out: the
                // linear loop stays as tight as before it).
                let elements = self.nonlinear.is_some() || stats.suspension_elements();
                let (i, o) = (inputs, observer);
                match (self.avx512, elements) {
                    // SAFETY: and AVX-512F and VL (`self.avx512` only where detected).
                    (true, false) => {
                        avx2::run_avx512::<false>(self, i, steps, initial, speed_m_per_s, stats, o)
                    }
                    (true, true) => {
                        avx2::run_avx512::<true>(self, i, steps, initial, speed_m_per_s, stats, o)
                    }
                    (false, false) => {
                        avx2::run::<false>(self, i, steps, initial, speed_m_per_s, stats, o)
                    }
                    (false, true) => {
                        avx2::run::<true>(self, i, steps, initial, speed_m_per_s, stats, o)
                    }
                }
            };
        }
        self.run(
            inputs,
            steps,
            initial,
            speed_m_per_s,
            &mut crate::Tee(stats, observer),
        )
    }

    /// The arithmetic floor of the fast path, for the benchmark: `steps` linear Newmark steps
    /// (all wheels in contact, a constant road force) of the fast path's recurrence alone
    /// (the 7 × 25 product and a₁, v₁; no inputs, loads, checks or statistics); returns the
    /// final heave so that the work is not optimised away. `None` without AVX2 and FMA.
    #[doc(hidden)]
    pub fn recurrence_only(&mut self, steps: u64) -> Option<f64> {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            let pat = *self.pattern(ALL_IN_CONTACT);
            let Scheme::Newmark { gamma, beta } = self.options.scheme else {
                return None;
            };
            // SAFETY: the CPU has AVX2 and FMA (just detected).
            #[allow(unsafe_code)]
            return Some(unsafe { avx2::recurrence(&pat, self.options.dt_s, gamma, beta, steps) });
        }
        let _ = steps;
        None
    }

    /// Whether [`Integrator::run_with_statistics`] may take the fast path (default `true`;
    /// `false` makes it the general path, for comparisons).
    pub fn with_fast_path(mut self, on: bool) -> Self {
        self.fast_path = on;
        self
    }

    /// Whether the fast path may use its AVX-512 build where the CPU has it (default `true`;
    /// `false` keeps the AVX2 build, for comparisons). Both give the same bits.
    pub fn with_avx512(mut self, on: bool) -> Self {
        self.avx512 = on && has_avx512();
        self
    }
}

#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
mod avx2 {
    //! The AVX2 + FMA loop (`unsafe` only for the two conversions between `__m256d` and
    //! `[f64; 4]` and its callers' promise that the CPU has the features).

    use super::*;
    use std::arch::x86_64::*;

    #[inline(always)]
    fn arr(x: __m256d) -> [f64; 4] {
        // SAFETY: `__m256d` and `[f64; 4]` have the same size and every bit pattern is valid
        // for both.
        unsafe { std::mem::transmute::<__m256d, [f64; 4]>(x) }
    }

    #[inline(always)]
    fn vec(x: [f64; 4]) -> __m256d {
        // SAFETY: as for `arr`.
        unsafe { std::mem::transmute::<[f64; 4], __m256d>(x) }
    }

    /// The heights and rates of a step's inputs, as (heights, rates) by wheel.
    #[inline]
    fn split(c: &Corners<WheelInput>) -> [[f64; 4]; 2] {
        [c.0.map(|w| w.z_m), c.0.map(|w| w.zdot_m_per_s)]
    }

    /// One contact pattern's step matrix as (body half, wheel half) columns: f₀…f₃, then q,
    /// v and a by DOF (heave, roll, pitch, FL, FR, RL, RR).
    struct Cols([[__m256d; 2]; 25]);

    fn cols(p: &Pattern) -> Cols {
        let half = |c: &dyn Fn(usize) -> f64| -> [__m256d; 2] {
            [vec([c(0), c(1), c(2), 0.0]), vec([c(3), c(4), c(5), c(6)])]
        };
        let mut out = [[vec([0.0; 4]); 2]; 25];
        for (j, o) in out.iter_mut().enumerate().take(4) {
            *o = half(&|r| p.w[(r, j)]);
        }
        for d in 0..7 {
            out[4 + d] = half(&|r| p.b1[(r, d)]);
            out[11 + d] = half(&|r| p.b2[(r, d)]);
            out[18 + d] = half(&|r| p.b3[(r, d)]);
        }
        Cols(out)
    }

    /// The 4-lane state of one vector (body, wheels).
    #[derive(Clone, Copy)]
    struct S {
        b: __m256d,
        w: __m256d,
    }

    impl S {
        fn from7(x: &Vec7) -> S {
            S {
                b: vec([x[0], x[1], x[2], 0.0]),
                w: vec([x[3], x[4], x[5], x[6]]),
            }
        }
        fn to7(self) -> Vec7 {
            let (b, w) = (arr(self.b), arr(self.w));
            Vec7::from_column_slice(&[b[0], b[1], b[2], w[0], w[1], w[2], w[3]])
        }
    }

    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn bc<const L: i32>(x: __m256d) -> __m256d {
        _mm256_permute4x64_pd::<L>(x)
    }

    /// `acc + col · x` for both halves.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn madd(acc: [__m256d; 2], col: &[__m256d; 2], x: __m256d) -> [__m256d; 2] {
        [
            _mm256_fmadd_pd(col[0], x, acc[0]),
            _mm256_fmadd_pd(col[1], x, acc[1]),
        ]
    }

    /// `W f + B₁ q + B₂ v + B₃ a`.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn product(m: &Cols, f: __m256d, q: S, v: S, a: S) -> S {
        let c = &m.0;
        let z = _mm256_setzero_pd();
        // f and the q terms (f is known before the step's state).
        let mut s1 = [z, z];
        s1 = madd(s1, &c[0], bc::<0x00>(f));
        s1 = madd(s1, &c[1], bc::<0x55>(f));
        s1 = madd(s1, &c[2], bc::<0xAA>(f));
        s1 = madd(s1, &c[3], bc::<0xFF>(f));
        let mut s2 = [z, z];
        let mut s3 = [z, z];
        macro_rules! dof {
            ($acc:ident, $base:expr, $x:expr) => {
                $acc = madd($acc, &c[$base], bc::<0x00>($x.b));
                $acc = madd($acc, &c[$base + 1], bc::<0x55>($x.b));
                $acc = madd($acc, &c[$base + 2], bc::<0xAA>($x.b));
                $acc = madd($acc, &c[$base + 3], bc::<0x00>($x.w));
                $acc = madd($acc, &c[$base + 4], bc::<0x55>($x.w));
                $acc = madd($acc, &c[$base + 5], bc::<0xAA>($x.w));
                $acc = madd($acc, &c[$base + 6], bc::<0xFF>($x.w));
            };
        }
        dof!(s1, 4, q);
        dof!(s2, 11, v);
        dof!(s3, 18, a);
        S {
            b: _mm256_add_pd(_mm256_add_pd(s1[0], s2[0]), s3[0]),
            w: _mm256_add_pd(_mm256_add_pd(s1[1], s2[1]), s3[1]),
        }
    }

    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn finite_sum(xs: [__m256d; 3]) -> __m256d {
        let d = |x: __m256d| _mm256_sub_pd(x, x);
        _mm256_add_pd(_mm256_add_pd(d(xs[0]), d(xs[1])), d(xs[2]))
    }

    /// Whether every lane is finite (x − x is 0 for a finite x, NaN otherwise).
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn all_finite(x: __m256d) -> bool {
        let nan = _mm256_cmp_pd::<_CMP_UNORD_Q>(x, x);
        _mm256_movemask_pd(nan) == 0
    }

    /// The running statistics in registers: the operations of `DriveStatistics::accumulate`
    /// with the four wheels in the four lanes (the same operations per lane, in the same
    /// order, so the same results), taken step by step inside the integration loop, where
    /// they fill the latency of the step-to-step chain.
    struct Acc {
        unilateral: bool,
        /// Whether the drive has road nodes (the load-jump terms then run in every step).
        node_lanes: bool,
        settle_steps: u64,
        st: __m256d,
        xs: __m256d,
        ys: __m256d,
        dyn2: __m256d,
        prev: __m256d,
        min_load: __m256d,
        travel2: __m256d,
        travel_max: __m256d,
        /// Steps without contact per wheel (−1 added per such step: integer lanes).
        airborne: __m256i,
        /// heave², roll², pitch² sums in the body lanes.
        body2: __m256d,
        wk2: f64,
        wk4: f64,
        n: u64,
        /// The Wk filter as a wavefront: its four sections in the four lanes, section L
        /// filtering the sample of step `s − L` at step s (the cascade one section deep per
        /// step instead of four, with each lane the scalar filter's operations: the same
        /// bits). Coefficients b₀, b₁, b₂, a₁, a₂ and the states z₀, z₁ by lane.
        wk_coef: [__m256d; 5],
        wk_z: [__m256d; 2],
        /// The sections' outputs of the last step (lane L feeds lane L + 1 at the next).
        wk_y: __m256d,
        /// The first step of the wavefront, `None` until a step has been taken (and again
        /// after [`Acc::store`], which completes the samples in flight).
        wk_start: Option<u64>,
        /// The last step taken.
        last_step: u64,
    }

    impl Acc {
        #[target_feature(enable = "avx2,fma")]
        fn load(me: &Integrator<'_>, corner_xy: &[(f64, f64); 4], stats: &DriveStatistics) -> Acc {
            let w = &stats.wheels;
            let [b0, b1, b2, a1, a2, z0, z1] = stats.wk.lanes();
            Acc {
                unilateral: me.options.contact == Contact::Unilateral,
                node_lanes: me.node_wheels != 0,
                settle_steps: stats.settle_steps,
                st: vec(me.static_load.into()),
                xs: vec(corner_xy.map(|c| c.0)),
                ys: vec(corner_xy.map(|c| c.1)),
                dyn2: vec(w.dyn2),
                prev: vec(w.prev_dyn),
                min_load: vec(w.min_load),
                travel2: vec(w.travel2),
                travel_max: vec(w.travel_max),
                airborne: _mm256_setzero_si256(),
                body2: vec([stats.heave2, stats.roll2, stats.pitch2, 0.0]),
                wk2: stats.wk2,
                wk4: stats.wk4,
                n: stats.n,
                wk_coef: [b0, b1, b2, a1, a2].map(vec),
                wk_z: [z0, z1].map(vec),
                wk_y: _mm256_setzero_pd(),
                wk_start: None,
                last_step: 0,
            }
        }

        /// One step of the Wk wavefront at `step` (lane 0 of `x` the step's heave
        /// acceleration), its sections' updates kept only in the lanes set in `active` (`None`:
        /// all); returns lane 3's output, the weighted sample of step `step − 3`.
        #[inline]
        #[target_feature(enable = "avx2,fma")]
        fn wk_tick(&mut self, x: __m256d, active: Option<__m256d>) -> f64 {
            let [b0, b1, b2, a1, a2] = self.wk_coef;
            let [z0, z1] = self.wk_z;
            // Lane 0 the new sample, lanes 1–3 the outputs of lanes 0–2 at the last step.
            let xin =
                _mm256_blend_pd::<0b0001>(_mm256_permute4x64_pd::<0b10_01_00_00>(self.wk_y), x);
            // Biquad::step: y = b₀x + z₀, z₀ ← b₁x − a₁y + z₁, z₁ ← b₂x − a₂y (unfused).
            let y = _mm256_add_pd(_mm256_mul_pd(b0, xin), z0);
            let z0n = _mm256_add_pd(
                _mm256_sub_pd(_mm256_mul_pd(b1, xin), _mm256_mul_pd(a1, y)),
                z1,
            );
            let z1n = _mm256_sub_pd(_mm256_mul_pd(b2, xin), _mm256_mul_pd(a2, y));
            self.wk_z = match active {
                None => [z0n, z1n],
                Some(m) => [_mm256_blendv_pd(z0, z0n, m), _mm256_blendv_pd(z1, z1n, m)],
            };
            self.wk_y = y;
            _mm256_cvtsd_f64(_mm256_permute4x64_pd::<0xFF>(y))
        }

        /// Adds the weighted sample of step `sample` to the sums (after the settling steps).
        #[inline]
        fn wk_add(&mut self, sample: u64, aw: f64) {
            if sample >= self.settle_steps {
                self.wk2 += aw * aw;
                self.wk4 += aw * aw * aw * aw;
            }
        }

        /// The lanes `L` with `lo ≤ L ≤ hi` set.
        #[inline]
        #[target_feature(enable = "avx2,fma")]
        fn lanes_between(lo: u64, hi: u64) -> __m256d {
            vec(std::array::from_fn(|l| {
                if (lo..=hi).contains(&(l as u64)) {
                    f64::from_bits(u64::MAX)
                } else {
                    0.0
                }
            }))
        }

        /// Completes the samples still in the wavefront (three steps more with no new sample:
        /// at the j-th, lane L holds step `last + j − L`'s sample if that is one of the
        /// wavefront's) and writes the sections' states back into `stats.wk`.
        #[target_feature(enable = "avx2,fma")]
        fn wk_drain(&mut self, stats: &mut DriveStatistics) {
            let Some(start) = self.wk_start.take() else {
                return;
            };
            let k = self.last_step - start;
            for j in 1..=3u64 {
                let aw = self.wk_tick(_mm256_setzero_pd(), Some(Self::lanes_between(j, k + j)));
                if k + j >= 3 {
                    self.wk_add(self.last_step + j - 3, aw);
                }
            }
            stats.wk.set_lanes(arr(self.wk_z[0]), arr(self.wk_z[1]));
        }

        /// Completes the Wk samples in flight and writes the sums back (and zeroes the airborne
        /// counts it has added): once, where the drive ends.
        #[target_feature(enable = "avx2,fma")]
        fn store(&mut self, stats: &mut DriveStatistics) {
            self.wk_drain(stats);
            let w = &mut stats.wheels;
            w.dyn2 = arr(self.dyn2);
            w.prev_dyn = arr(self.prev);
            w.min_load = arr(self.min_load);
            w.travel2 = arr(self.travel2);
            w.travel_max = arr(self.travel_max);
            // SAFETY: an __m256i is four i64 lanes.
            let air = unsafe { std::mem::transmute::<__m256i, [i64; 4]>(self.airborne) };
            for (z, a) in w.zero.iter_mut().zip(air) {
                *z += a.unsigned_abs();
            }
            self.airborne = _mm256_setzero_si256();
            let b = arr(self.body2);
            (stats.heave2, stats.roll2, stats.pitch2) = (b[0], b[1], b[2]);
            (stats.wk2, stats.wk4) = (self.wk2, self.wk4);
            stats.n = self.n;
        }

        /// One step: its state `q`, accelerations `a`, tire loads, and the load jump and its
        /// position within the step (zero where no road node was passed).
        #[inline]
        #[target_feature(enable = "avx2,fma")]
        #[allow(clippy::too_many_arguments)]
        fn take(&mut self, step: u64, q: S, a: S, loads: __m256d, jump: __m256d, jump_at: __m256d) {
            let zero = _mm256_setzero_pd();
            let total = if self.unilateral {
                _mm256_max_pd(loads, zero)
            } else {
                loads
            };
            let f1 = _mm256_sub_pd(total, self.st);
            // The Wk wavefront: the weighted sample of step − 3, once the wavefront is three
            // steps deep (lanes still empty are kept out of the updates until then).
            let start = *self.wk_start.get_or_insert(step);
            self.last_step = step;
            let k = step - start;
            if k >= 3 {
                let aw = self.wk_tick(a.b, None);
                self.wk_add(step - 3, aw);
            } else {
                self.wk_tick(a.b, Some(Self::lanes_between(0, k)));
            }
            if step < self.settle_steps {
                self.prev = f1;
                return;
            }
            self.n += 1;
            let corner = _mm256_sub_pd(
                _mm256_add_pd(bc::<0x00>(q.b), _mm256_mul_pd(self.ys, bc::<0x55>(q.b))),
                _mm256_mul_pd(self.xs, bc::<0xAA>(q.b)),
            );
            let d = _mm256_add_pd(self.dyn2, _mm256_mul_pd(f1, f1));
            let has_jump = _mm256_cmp_pd::<_CMP_NEQ_UQ>(jump, zero);
            // With road nodes on, whether the step has a jump is data: computed and blended
            // in every step rather than branched on.
            self.dyn2 = if self.node_lanes || _mm256_movemask_pd(has_jump) != 0 {
                // load_jump_excess, lane by lane the same operations.
                let (one, half) = (_mm256_set1_pd(1.0), _mm256_set1_pd(0.5));
                let th = jump_at;
                let before = _mm256_add_pd(
                    self.prev,
                    _mm256_mul_pd(th, _mm256_sub_pd(_mm256_sub_pd(f1, jump), self.prev)),
                );
                let excess = _mm256_mul_pd(
                    jump,
                    _mm256_add_pd(
                        _mm256_sub_pd(
                            _mm256_mul_pd(_mm256_sub_pd(one, th), before),
                            _mm256_mul_pd(th, f1),
                        ),
                        _mm256_mul_pd(half, jump),
                    ),
                );
                _mm256_blendv_pd(d, _mm256_add_pd(d, excess), has_jump)
            } else {
                d
            };
            self.prev = f1;
            self.min_load = _mm256_min_pd(total, self.min_load);
            let lifted = _mm256_cmp_pd::<_CMP_NGT_UQ>(loads, zero);
            self.airborne = _mm256_add_epi64(self.airborne, _mm256_castpd_si256(lifted));
            let t = _mm256_sub_pd(corner, q.w);
            self.travel2 = _mm256_add_pd(self.travel2, _mm256_mul_pd(t, t));
            self.travel_max =
                _mm256_max_pd(_mm256_andnot_pd(_mm256_set1_pd(-0.0), t), self.travel_max);
            self.body2 = _mm256_add_pd(self.body2, _mm256_mul_pd(a.b, a.b));
        }
    }

    /// Newmark's update in the lanes: a₁ = c_u (u₁ − u) − (c_v v + c_a a),
    /// v₁ = k_u (u₁ − u) + (k_v v + k_a a), with the parts from the step start computed off the
    /// step-to-step chain ([`Newmark::parts`]) and the rest one fused multiply–add each
    /// ([`Newmark::update`]).
    #[derive(Clone, Copy)]
    struct Newmark {
        c_u: __m256d,
        c_v: __m256d,
        c_a: __m256d,
        k_u: __m256d,
        k_v: __m256d,
        k_a: __m256d,
    }

    impl Newmark {
        #[inline]
        #[target_feature(enable = "avx2,fma")]
        fn new(dt: f64, gamma: f64, beta: f64) -> Newmark {
            let set1 = |x: f64| _mm256_set1_pd(x);
            Newmark {
                c_u: set1(1.0 / (beta * dt * dt)),
                c_v: set1(1.0 / (beta * dt)),
                c_a: set1(1.0 / (2.0 * beta) - 1.0),
                k_u: set1(gamma / (beta * dt)),
                k_v: set1(1.0 - gamma / beta),
                k_a: set1(dt * (1.0 - gamma / (2.0 * beta))),
            }
        }

        /// The parts of a₁ and v₁ from the step start: (c_v v + c_a a, k_v v + k_a a).
        #[inline]
        #[target_feature(enable = "avx2,fma")]
        fn parts(&self, v: S, a: S) -> (S, S) {
            (
                S {
                    b: _mm256_fmadd_pd(self.c_a, a.b, _mm256_mul_pd(self.c_v, v.b)),
                    w: _mm256_fmadd_pd(self.c_a, a.w, _mm256_mul_pd(self.c_v, v.w)),
                },
                S {
                    b: _mm256_fmadd_pd(self.k_a, a.b, _mm256_mul_pd(self.k_v, v.b)),
                    w: _mm256_fmadd_pd(self.k_a, a.w, _mm256_mul_pd(self.k_v, v.w)),
                },
            )
        }

        /// (a₁, v₁) from the new displacement `u1`, the old `q` and the [`Newmark::parts`].
        #[inline]
        #[target_feature(enable = "avx2,fma")]
        fn update(&self, u1: S, q: S, (a_part, v_part): (S, S)) -> (S, S) {
            let db = _mm256_sub_pd(u1.b, q.b);
            let dw = _mm256_sub_pd(u1.w, q.w);
            (
                S {
                    b: _mm256_fmsub_pd(self.c_u, db, a_part.b),
                    w: _mm256_fmsub_pd(self.c_u, dw, a_part.w),
                },
                S {
                    b: _mm256_fmadd_pd(self.k_u, db, v_part.b),
                    w: _mm256_fmadd_pd(self.k_u, dw, v_part.w),
                },
            )
        }
    }

    /// The recurrence alone (see `Integrator::recurrence_only`).
    #[target_feature(enable = "avx2,fma")]
    pub(super) fn recurrence(p: &Pattern, dt: f64, gamma: f64, beta: f64, steps: u64) -> f64 {
        let m = cols(p);
        let nm = Newmark::new(dt, gamma, beta);
        let z = _mm256_setzero_pd();
        let (mut q, mut v, mut a) = (S { b: z, w: z }, S { b: z, w: z }, S { b: z, w: z });
        let f = _mm256_set1_pd(100.0);
        for _ in 0..steps {
            let parts = nm.parts(v, a);
            let u1 = product(&m, f, q, v, a);
            (a, v) = nm.update(u1, q, parts);
            q = u1;
        }
        arr(q.b)[0]
    }

    /// The road nodes of a step in the lanes: [`super::StepNodes`] and the road-rate force's
    /// excess over the scheme's end-point weights (zero in the lanes without a node).
    struct VNodes {
        nodes: usize,
        at: __m256d,
        rate_jump: __m256d,
        jump: __m256d,
        /// The tire loads at the step start.
        loads: __m256d,
        excess: __m256d,
    }

    impl VNodes {
        /// As the general path's record, for the observers' samples.
        fn step_nodes(&self) -> super::super::StepNodes {
            super::super::StepNodes {
                nodes: self.nodes,
                at: arr(self.at).into(),
                rate_jump: arr(self.rate_jump).into(),
                jump: arr(self.jump).into(),
                loads: arr(self.loads).into(),
            }
        }
    }

    /// Newton's correction of a contact-pattern pass's linear solve `u1` (the general path's
    /// `Integrator::newton` on the step-start state `start`), back in the lanes; with the
    /// iterations it took and whether it converged. Out of line: in the loop, even untaken, the
    /// call's spills cost the linear loop 6 %.
    #[inline(never)]
    fn newton(
        me: &Integrator<'_>,
        p: usize,
        u1: S,
        (q7, v7, a7): &(Vec7, Vec7, Vec7),
        scheme: (f64, f64),
    ) -> (S, u32, bool) {
        let pat = me.patterns[p].as_deref().expect("pattern built");
        let (u, n, ok) = me.newton(pat, u1.to7(), (q7, v7, a7), scheme);
        (S::from7(&u), n, ok)
    }

    /// Defines the integration loop `$name` compiled for `$features` (the same source for
    /// each instruction set; with AVX-512VL the loop has 32 vector registers instead of 16
    /// and spills less). `NL`: whether the loop carries the nonlinear elements' code (Newton's
    /// correction, the iteration counts, the element statistics); without it that code is
    /// compiled out, which keeps the linear loop's registers and speed (with it in, even
    /// untaken, the linear loop ran 20–25 % slower).
    macro_rules! define_run {
        ($name:ident, $features:tt) => {
            #[allow(clippy::too_many_arguments)]
            #[target_feature(enable = $features)]
            pub(super) fn $name<const NL: bool>(
                me: &mut Integrator<'_>,
                inputs: &mut dyn InputStream,
                steps: u64,
                initial: InitialState,
                speed_m_per_s: f64,
                stats: &mut DriveStatistics,
                observer: &mut dyn Observer,
            ) -> SolverResult<u64> {
                let Scheme::Newmark { gamma, beta } = me.options.scheme else {
                    unreachable!("the fast path is Newmark's");
                };
                let dt = me.options.dt_s;
                let every = observer.sample_every();
                let corner_xy = Wheel::ALL.map(|w| {
                    let c = &me.model.corners[w];
                    (c.x_m, c.y_m)
                });
                let kt_a: [f64; 4] = me.kt.into();
                let ct_a: [f64; 4] = me.ct.into();
                let st_a: [f64; 4] = me.static_load.into();
                let (kt, ct, st) = (vec(kt_a), vec(ct_a), vec(st_a));
                let neg_st = _mm256_sub_pd(_mm256_setzero_pd(), st);
                let minv_w = vec([me.minv[3], me.minv[4], me.minv[5], me.minv[6]]);
                let unilateral = me.options.contact == Contact::Unilateral;
                let masks: [__m256d; 16] = std::array::from_fn(|p| {
                    vec(std::array::from_fn(|i| {
                        if p & (1 << i) != 0 {
                            f64::from_bits(u64::MAX)
                        } else {
                            0.0
                        }
                    }))
                });
                let fast: Vec<Cols> = (0..16)
                    .map(|p| {
                        if unilateral || p == ALL_IN_CONTACT {
                            let pat = *me.pattern(p);
                            cols(&pat)
                        } else {
                            Cols([[_mm256_setzero_pd(); 2]; 25])
                        }
                    })
                    .collect();

                let all_in_contact = &fast[ALL_IN_CONTACT];
                // Nonlinear suspension elements: each pass's linear solve is corrected by the
                // general path's Newton iteration (`Integrator::newton`, on the state spilled
                // from the lanes), and the element statistics come from the step's state
                // (`Integrator::element_points`).
                let nonlinear = NL && me.nonlinear.is_some();
                let elements = NL && stats.suspension_elements();
                let first = inputs
                    .next()
                    .ok_or(SolverError::InputExhausted { step: 0, steps })?;
                let mut y = first.0.map(|w| w.z_m);
                let mut yd = first.0.map(|w| w.zdot_m_per_s);
                let (q0, v0) = match initial {
                    InitialState::StaticOnRoad => {
                        let rhs = me.model.road_stiffness * super::super::Vec4::from(y);
                        let q = me
                            .model
                            .stiffness
                            .cholesky()
                            .map(|ch| ch.solve(&rhs))
                            .ok_or_else(|| {
                                SolverError::Numerical("K not positive definite".into())
                            })?;
                        (q, Vec7::zeros())
                    }
                    InitialState::Given { q, v } => (q, v),
                };
                let (a0, l0) = me.acceleration(&q0, &v0, &y.into(), &yd.into());
                let (mut q, mut v, mut a) = (S::from7(&q0), S::from7(&v0), S::from7(&a0));
                let mut loads = vec(l0.into());
                let zero = _mm256_setzero_pd();
                let mut acc = Acc::load(me, &corner_xy, stats);
                acc.take(0, q, a, loads, zero, zero);
                if elements && acc.settle_steps == 0 {
                    stats.accumulate_elements(&me.element_points(&q0, &v0));
                }
                if every != 0
                    && me.emit(
                        0,
                        speed_m_per_s,
                        (&q0, &v0, &a0),
                        (&y.into(), &yd.into()),
                        &l0,
                        None,
                        observer,
                    )? == Flow::Stop
                {
                    acc.store(stats);
                    return Ok(0);
                }
                let pattern_of = |l: __m256d| -> usize {
                    if unilateral {
                        _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_GT_OQ>(l, zero)) as usize
                    } else {
                        ALL_IN_CONTACT
                    }
                };
                let nm = Newmark::new(dt, gamma, beta);
                let (one, h) = (_mm256_set1_pd(1.0), _mm256_set1_pd(dt));
                let (gamma_v, one_minus_gamma) =
                    (_mm256_set1_pd(gamma), _mm256_set1_pd(1.0 - gamma));
                let node_lanes = me.node_wheels != 0;
                let mut pattern = pattern_of(loads);
                let mut raw = [Corners::<WheelInput>::default(); BLOCK];
                let mut block = [[[0.0; 4]; 2]; BLOCK];
                let mut step = 0u64;
                while step < steps {
                    let n = (steps - step).min(BLOCK as u64) as usize;
                    // Pull the block's inputs (a shortage is reported at its step, after the steps
                    // before it are done).
                    let have = inputs.fill(&mut raw[..n]);
                    for (slot, c) in block.iter_mut().zip(&raw[..have]) {
                        *slot = split(c);
                    }
                    let mut outcome: Option<SolverResult<u64>> = None;
                    for &[y1, yd1] in &block[..have] {
                        step += 1;
                        let (y1v, yd1v) = (vec(y1), vec(yd1));
                        if !all_finite(finite_sum([y1v, yd1v, zero]))
                            && let Some(w) = Wheel::ALL.iter().find(|w| {
                                !(y1[w.index()].is_finite() && yd1[w.index()].is_finite())
                            })
                        {
                            outcome = Some(Err(SolverError::NonFiniteInput {
                                step,
                                t_s: step as f64 * dt,
                                wheel: w.key(),
                            }));
                            break;
                        }
                        let road_force =
                            _mm256_add_pd(_mm256_mul_pd(kt, y1v), _mm256_mul_pd(ct, yd1v));
                        let changed =
                            _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_NEQ_UQ>(yd1v, vec(yd)))
                                as usize;
                        let nodes = changed & me.node_wheels;
                        // The road nodes passed in the step (`Integrator::step_nodes` and the
                        // general path's rate excess, the same operations lane by lane). With
                        // road nodes on they are computed in every step, zero in the lanes
                        // without a node: whether a wheel passed a node is data (40 % of the
                        // steps at 72 km/h on a 5 cm grid), and a mispredicted branch costs
                        // more than the arithmetic.
                        let node_info = node_lanes.then(|| {
                            let (yv, ydv) = (vec(y), vec(yd));
                            let keep = _mm256_and_pd(masks[nodes], one);
                            let rate_jump = _mm256_mul_pd(_mm256_sub_pd(yd1v, ydv), keep);
                            let den = _mm256_add_pd(
                                _mm256_mul_pd(rate_jump, h),
                                _mm256_sub_pd(one, keep),
                            );
                            let theta = _mm256_div_pd(
                                _mm256_sub_pd(_mm256_mul_pd(yd1v, h), _mm256_sub_pd(y1v, yv)),
                                den,
                            );
                            let at =
                                _mm256_mul_pd(_mm256_min_pd(_mm256_max_pd(theta, zero), one), keep);
                            let excess = _mm256_div_pd(
                                _mm256_mul_pd(
                                    _mm256_mul_pd(
                                        _mm256_sub_pd(
                                            _mm256_sub_pd(
                                                _mm256_div_pd(_mm256_sub_pd(y1v, yv), h),
                                                _mm256_mul_pd(ydv, one_minus_gamma),
                                            ),
                                            _mm256_mul_pd(yd1v, gamma_v),
                                        ),
                                        ct,
                                    ),
                                    keep,
                                ),
                                gamma_v,
                            );
                            VNodes {
                                nodes,
                                at,
                                rate_jump,
                                jump: _mm256_mul_pd(rate_jump, ct),
                                loads,
                                excess,
                            }
                        });
                        let rate_excess = node_info.as_ref().map(|n| n.excess);
                        // Off the step-to-step chain: the parts of a₁ and v₁ from the step start.
                        let parts = nm.parts(v, a);
                        let contact_force = match rate_excess {
                            Some(e) => _mm256_add_pd(road_force, e),
                            None => road_force,
                        };
                        // The step-start state for Newton's iteration, spilled once a step.
                        let start7 = nonlinear.then(|| (q.to7(), v.to7(), a.to7()));
                        let mut p = pattern;
                        let mut consistent = false;
                        let mut pass = 0;
                        let (mut step_iterations, mut step_converged) = (0u32, true);
                        let (u1, v1, a1, l1) = loop {
                            // All wheels in contact, the usual case, by a branch on the
                            // pattern rather than by its value: the branch is predicted, so the
                            // step's matrix and force do not wait for the last step's loads.
                            let u1 = if p == ALL_IN_CONTACT {
                                product(all_in_contact, contact_force, q, v, a)
                            } else {
                                let f = _mm256_blendv_pd(neg_st, contact_force, masks[p]);
                                product(&fast[p], f, q, v, a)
                            };
                            let u1 = match &start7 {
                                Some(start) if NL => {
                                    let (u, n, ok) = newton(me, p, u1, start, (gamma, beta));
                                    step_iterations += n;
                                    step_converged &= ok;
                                    u
                                }
                                _ => u1,
                            };
                            let (a1, v1) = nm.update(u1, q, parts);
                            let l1 = _mm256_add_pd(
                                _mm256_add_pd(st, _mm256_mul_pd(kt, _mm256_sub_pd(y1v, u1.w))),
                                _mm256_mul_pd(ct, _mm256_sub_pd(yd1v, v1.w)),
                            );
                            let p_new = pattern_of(l1);
                            pass += 1;
                            if p_new == p {
                                consistent = true;
                                break (u1, v1, a1, l1);
                            }
                            if pass == 6 {
                                break (u1, v1, a1, l1);
                            }
                            p = p_new;
                        };
                        q = u1;
                        v = v1;
                        if consistent {
                            a = a1;
                            if let Some(e) = rate_excess {
                                let e = _mm256_and_pd(e, masks[p]);
                                a.w = _mm256_sub_pd(a.w, _mm256_mul_pd(minv_w, e));
                            }
                            loads = l1;
                            // = pattern_of(loads): a consistent solve's loads have its pattern.
                            pattern = p;
                        } else {
                            let (acc, l) =
                                me.acceleration(&q.to7(), &v.to7(), &y1.into(), &yd1.into());
                            a = S::from7(&acc);
                            loads = vec(l.into());
                            pattern = pattern_of(loads);
                        }
                        if nonlinear {
                            me.count_iterations(step, step_iterations, step_converged);
                        }
                        y = y1;
                        yd = yd1;
                        let fin =
                            _mm256_add_pd(finite_sum([q.b, v.b, a.b]), finite_sum([q.w, v.w, a.w]));
                        if !all_finite(fin)
                            && let Some(e) =
                                Integrator::non_finite(step, dt, &q.to7(), &v.to7(), &a.to7())
                        {
                            outcome = Some(Err(e));
                            break;
                        }
                        let (jump, jump_at) = match &node_info {
                            None => (zero, zero),
                            Some(nd) => {
                                // Under unilateral contact only for wheels loaded at both ends
                                // of the step.
                                let mut m = masks[nd.nodes];
                                if unilateral {
                                    m = _mm256_and_pd(
                                        m,
                                        _mm256_and_pd(
                                            _mm256_cmp_pd::<_CMP_GT_OQ>(nd.loads, zero),
                                            _mm256_cmp_pd::<_CMP_GT_OQ>(loads, zero),
                                        ),
                                    );
                                }
                                (_mm256_and_pd(nd.jump, m), _mm256_and_pd(nd.at, m))
                            }
                        };
                        acc.take(step, q, a, loads, jump, jump_at);
                        if elements && step >= acc.settle_steps {
                            stats.accumulate_elements(&me.element_points(&q.to7(), &v.to7()));
                        }
                        if every != 0 && step.is_multiple_of(every) {
                            match me.emit(
                                step,
                                speed_m_per_s,
                                (&q.to7(), &v.to7(), &a.to7()),
                                (&y.into(), &yd.into()),
                                &arr(loads).into(),
                                node_info
                                    .as_ref()
                                    .filter(|n| n.nodes != 0)
                                    .map(VNodes::step_nodes)
                                    .as_ref(),
                                observer,
                            ) {
                                Ok(Flow::Continue) => {}
                                Ok(Flow::Stop) => {
                                    outcome = Some(Ok(step));
                                    break;
                                }
                                Err(e) => {
                                    outcome = Some(Err(e));
                                    break;
                                }
                            }
                        }
                    }
                    // The runaway check, once a block (`RUNAWAY_CHECK_STEPS`): at its end, at
                    // the drive's end or where an observer stopped it, as the general path.
                    let outcome = match outcome {
                        Some(Err(e)) => Some(Err(e)),
                        o if o.is_some() || have == n => {
                            me.runaway(step, &q.to7(), &y.into()).map(Err).or(o)
                        }
                        _ => None,
                    };
                    // The sums stay in registers to the end of the drive (where `store`
                    // completes the Wk samples in flight and writes them back).
                    if let Some(o) = outcome {
                        acc.store(stats);
                        return o;
                    }
                    if have < n {
                        acc.store(stats);
                        return Err(SolverError::InputExhausted {
                            step: step + 1,
                            steps,
                        });
                    }
                }
                acc.store(stats);
                Ok(steps)
            }
        };
    }

    define_run!(run, "avx2,fma");
    define_run!(run_avx512, "avx2,fma,avx512f,avx512vl");
}
