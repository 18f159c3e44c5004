//! The time loop: Newmark (average acceleration by default) and classical RK4 over
//! `M q̈ + C q̇ + K q = K_r y + C_r ẏ`, with linear or unilateral tire contact.
//!
//! **Unilateral contact.** The tire force is written as a total,
//! `F_i = max(0, F_st,i + k_ti (y_i − z_i) + c_ti (ẏ_i − ż_i))`, and the equations become
//! `M q̈ + C_s q̇ + K_s q = Σ_i e_i (F_i − F_st,i)` with the suspension-only matrices. While every
//! wheel is in contact this is exactly the linear model. Newmark solves each step for the contact
//! pattern (which wheels touch) by an active-set iteration: solve with the previous pattern,
//! recompute the tire forces at the end of the step, and re-solve with the new pattern until it is
//! consistent (the system is piecewise linear, so this converges in one or two passes). The
//! effective matrices of each of the 16 patterns are built once, on first use. RK4 evaluates the
//! max(0, ·) law directly in every stage.
//!
//! **Road nodes.** Under a point contact the road input is the linear interpolant of the
//! profile: the height y is continuous, its rate ẏ = v·slope is piecewise constant and jumps
//! where the wheel passes a node of the profile, generally inside a step, and the tire damper
//! passes the jump straight into the tire load. A change of ẏ between the two ends of a step is
//! therefore taken as a node, at the time θ·h where the tangents of the height at the two ends
//! meet (exact for the interpolant), and
//! - Newmark weighs the road-rate force c_t ẏ by its exact step mean c_t·Δy/h instead of the
//!   scheme's end-point weights (the trapezoid puts the jump at mid-step: an O(h) error per node
//!   whose mean over the nodes depends on how v·h lines up with the grid, so that it does not
//!   vanish as h shrinks at a fixed v·h/Δx); RK4's mid-step inputs give the exact step means of
//!   the height and the rate under Simpson's weights;
//! - the sample reports the jump of the tire load and when it happened
//!   ([`WheelState::load_jump_n`], [`WheelState::load_jump_at`]), so that the statistics
//!   integrate the squared load over the step instead of sampling its ends.
//!
//! **Nonlinear suspension elements** (damper curves, bump and rebound stops,
//! [`ridesim_model::SuspensionElements`]; docs/suspension.md). Corner i's elements give a
//! compression-positive force N_i(s_i, ṡ_i) with s_i = −G_iᵀ q the compression, acting as the
//! generalised force G_i N_i; a damper curve replaces the corner's linear damper, which is taken
//! out of C_s. RK4 evaluates the laws in every stage. Newmark solves each step's implicit
//! equation for the four corner compressions: with P = Gᵀ K̂⁻¹ G (4×4) and s⁰ the compressions
//! of the linear solve, `s = s⁰ − P N(s)`, where ṡ is affine in s through the Newmark
//! relations; Newton's method with the tangent slopes D = diag(∂N/∂s) ≥ 0 of the curves, each
//! iteration's system (I + P D) x = s⁰ − P (N(s) − D s) solved in its symmetric form
//! (P⁻¹ + D) x = P⁻¹ s⁰ − (N(s) − D s): positive definite, so a 4 × 4 L D Lᵀ solve with no
//! pivoting (P⁻¹ once per contact pattern). The laws are piecewise
//! linear, so an iterate whose curve segments are those of the linearisation it came from is
//! the exact solution: the iteration stops there, or when the compressions change by at most
//! [`NEWTON_TOLERANCE_M`], and counts a step as unconverged after [`NEWTON_MAX_ITERATIONS`]
//! ([`Integrator::iteration_stats`]). Without any element none of this runs: the linear model's
//! results are bit for bit those of the linear code.
//!
//! Wheels without tire damping or with a footprint (the averaged road's rate is continuous),
//! every wheel after [`Integrator::with_road_nodes`]`(false)`, and steps in which ẏ did not
//! change are integrated by the plain scheme, bit for bit as without the node handling.

mod fast;

use crate::error::{SolverError, SolverResult};
use crate::sample::{BodyState, Flow, Observer, StepSample, WheelState};
use nalgebra::{Complex, SMatrix, SVector};
use ridesim_model::{Corners, Dof, Mat7, Model, SuspensionElements, Vec7, Wheel, WheelInput};
use serde::{Deserialize, Serialize};

type Vec4 = SVector<f64, 4>;
type Mat4 = SMatrix<f64, 4, 4>;
type Mat7x4 = SMatrix<f64, 7, 4>;
type Vec14 = SVector<f64, 14>;
type Mat14 = SMatrix<f64, 14, 14>;

/// Time-integration scheme.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Scheme {
    /// Newmark-β with parameters γ and β. γ = 1/2, β = 1/4 (average acceleration, the
    /// trapezoidal rule) is unconditionally stable, second order and free of numerical damping.
    Newmark {
        /// γ (≥ 1/2; γ > 1/2 adds numerical damping and drops to first order).
        gamma: f64,
        /// β (unconditionally stable when β ≥ γ/2).
        beta: f64,
    },
    /// Classical fourth-order Runge–Kutta on the first-order state form.
    Rk4,
}

impl Scheme {
    /// Newmark average acceleration (γ = 1/2, β = 1/4), the default.
    pub const fn newmark_average_acceleration() -> Self {
        Scheme::Newmark {
            gamma: 0.5,
            beta: 0.25,
        }
    }

    /// Short name (`newmark`, `rk4`).
    pub fn name(&self) -> &'static str {
        match self {
            Scheme::Newmark { .. } => "newmark",
            Scheme::Rk4 => "rk4",
        }
    }
}

impl Default for Scheme {
    fn default() -> Self {
        Self::newmark_average_acceleration()
    }
}

/// Tire contact law.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Contact {
    /// Linear tire: the force may go negative (the textbook model; matches the spectral solution).
    Linear,
    /// The tire cannot pull: total load = max(0, ·); an airborne wheel follows the suspension.
    #[default]
    Unilateral,
}

impl Contact {
    /// Short name (`linear`, `unilateral`).
    pub fn name(&self) -> &'static str {
        match self {
            Contact::Linear => "linear",
            Contact::Unilateral => "unilateral",
        }
    }
}

/// Options of one drive.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SolverOptions {
    /// Integration scheme (default Newmark average acceleration).
    pub scheme: Scheme,
    /// Time step, s (default 0.001).
    pub dt_s: f64,
    /// Tire contact law (default unilateral).
    pub contact: Contact,
}

impl Default for SolverOptions {
    fn default() -> Self {
        SolverOptions {
            scheme: Scheme::default(),
            dt_s: 1e-3,
            contact: Contact::Unilateral,
        }
    }
}

/// The road inputs of a drive, the four wheels' heights and rates step by step: any iterator of
/// them (`&mut it` for an iterator `it`), which [`Integrator::run_with_statistics`] reads a
/// block of steps at a time through [`InputStream::fill`] (one dynamic call a block instead of
/// one a step; the iterator's own `next` inlined into the block's loop).
pub trait InputStream: Iterator<Item = Corners<WheelInput>> {
    /// Writes the next inputs into `out`, as many as it holds or the stream has left; returns
    /// how many it wrote (fewer than `out.len()` only at the stream's end).
    fn fill(&mut self, out: &mut [Corners<WheelInput>]) -> usize {
        let mut n = 0;
        for slot in out.iter_mut() {
            let Some(c) = self.next() else { break };
            *slot = c;
            n += 1;
        }
        n
    }
}

impl<I: Iterator<Item = Corners<WheelInput>>> InputStream for I {}

/// Initial state of a drive.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum InitialState {
    /// Static equilibrium on the first road heights (K q = K_r y₀), at rest. Default.
    StaticOnRoad,
    /// Given displacement and velocity (from static equilibrium on a flat road).
    Given {
        /// Displacements q₀ (m, rad).
        q: Vec7,
        /// Velocities q̇₀ (m/s, rad/s).
        v: Vec7,
    },
}

/// Largest stable RK4 step for eigenvalue λ: the largest h with |R(λh)| ≤ 1,
/// R(z) = 1 + z + z²/2 + z³/6 + z⁴/24 (bisection on the ray through λ).
fn rk4_limit(lambda: Complex<f64>) -> f64 {
    if lambda.norm() < 1e-12 {
        return f64::INFINITY;
    }
    let r = |h: f64| {
        let z = lambda * h;
        (Complex::new(1.0, 0.0) + z + z * z / 2.0 + z * z * z / 6.0 + z * z * z * z / 24.0).norm()
    };
    let (mut lo, mut hi) = (0.0, 3.0 / lambda.norm());
    if r(hi) <= 1.0 + 1e-12 {
        return hi;
    }
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        if r(mid) <= 1.0 + 1e-12 {
            lo = mid
        } else {
            hi = mid
        }
    }
    lo
}

/// Per-pattern effective matrices (suspension + tires of the wheels in contact).
#[derive(Clone, Copy)]
struct Pattern {
    /// Newmark: u_{n+1} = K̂⁻¹ p̂ with p̂ = f + A1 u + A2 v + A3 a, folded into
    /// u_{n+1} = W f_w + B1 u + B2 v + B3 a, where W = K̂⁻¹ restricted to the wheel columns (f
    /// acts on the wheel DOFs only) and B_i = K̂⁻¹ A_i.
    w: SMatrix<f64, 7, 4>,
    b1: Mat7,
    b2: Mat7,
    b3: Mat7,
    /// Nonlinear elements only (zero otherwise): K̂⁻¹ G (7×4, the geometry vectors as columns).
    wg: Mat7x4,
    /// Nonlinear elements only: P⁻¹ with P = Gᵀ K̂⁻¹ G, symmetric positive definite (Newton's
    /// system in its symmetric form).
    pg_inv: Mat4,
}

/// Convergence tolerance of the Newmark iteration on the nonlinear suspension forces: the
/// largest change of a corner compression between two iterates, m (unless the iterate's curve
/// segments already confirm it exact).
pub const NEWTON_TOLERANCE_M: f64 = 1e-12;
/// Most Newton iterations (linear 4×4 solves) per contact pattern and step; a step that needs
/// more is counted unconverged ([`IterationStats::unconverged_steps`]) and goes on with the
/// last iterate.
pub const NEWTON_MAX_ITERATIONS: u32 = 50;

/// The runaway bound of every integrator, m: a drive whose suspension travel (body corner −
/// wheel) or tire deflection (road − wheel) passes ±10 m at any corner stops with
/// [`SolverError::Diverged`]. No road vehicle's suspension or tire deflects a tenth of that
/// (the largest stop clearance is 1 m, the largest road event 1 m high or deep), so a stable
/// integration of a physical drive never reaches it, while a diverging one (an element too
/// stiff for the step, whose energy grows each cycle) passes it within a few cycles of its
/// growth, long before its numbers overflow. The two are measured against the road and the
/// wheel, not from the origin: a road's absolute height (up to ±10 km) moves the whole car
/// and is no runaway. Together they bound every coordinate of the car relative to the road
/// (the body corners to ±20 m of the road under them).
pub const RUNAWAY_LIMIT_M: f64 = 10.0;

/// Steps between two runaway checks ([`RUNAWAY_LIMIT_M`]): the state is checked at steps
/// 256, 512, …, at the last step of a drive and where an observer stops it, by every
/// integrator alike (the fast Newmark path's block of inputs, so that its loop carries no
/// per-step test for it). Non-finite values are caught at every step.
pub const RUNAWAY_CHECK_STEPS: u64 = 256;

/// Counts of the Newmark iteration on the nonlinear suspension forces over a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct IterationStats {
    /// Steps integrated (each solved by the iteration).
    pub steps: u64,
    /// Newton iterations (linear 4×4 solves) in all.
    pub iterations: u64,
    /// Most iterations of one step.
    pub max_iterations_per_step: u32,
    /// Steps that ended unconverged (after [`NEWTON_MAX_ITERATIONS`] in one contact pattern).
    pub unconverged_steps: u64,
    /// The first unconverged step, if any.
    pub first_unconverged_step: Option<u64>,
    /// The convergence tolerance on the corner compressions, m ([`NEWTON_TOLERANCE_M`]).
    pub tolerance_m: f64,
}

impl IterationStats {
    /// Mean iterations per step (0 before any step).
    pub fn mean_iterations_per_step(&self) -> f64 {
        if self.steps == 0 {
            0.0
        } else {
            self.iterations as f64 / self.steps as f64
        }
    }
}

/// A piecewise-linear curve prepared for the time loop: its points' x and y and each
/// segment's slope, computed once as [`ridesim_model::Curve::eval_on`] computes it (the same
/// bits, without a division per evaluation).
struct PreparedCurve {
    x: Vec<f64>,
    y: Vec<f64>,
    slope: Vec<f64>,
}

impl PreparedCurve {
    fn new(c: &ridesim_model::Curve) -> Self {
        let p = &c.points;
        PreparedCurve {
            x: p.iter().map(|q| q[0]).collect(),
            y: p.iter().map(|q| q[1]).collect(),
            slope: p
                .windows(2)
                .map(|w| (w[1][1] - w[0][1]) / (w[1][0] - w[0][0]))
                .collect(),
        }
    }

    /// [`ridesim_model::Curve::segment`]: the same search ([`ridesim_model::Curve::segment_of`],
    /// O(log n)) on the prepared breakpoints.
    #[inline]
    fn segment(&self, x: f64) -> usize {
        ridesim_model::Curve::segment_of(&self.x, x, |&xi| xi)
    }

    /// [`ridesim_model::Curve::eval_on`]: the value and slope at `x` on segment `i`.
    #[inline]
    fn eval_on(&self, i: usize, x: f64) -> (f64, f64) {
        let slope = self.slope[i];
        (self.y[i] + slope * (x - self.x[i]), slope)
    }
}

/// One corner's elements prepared for the time loop.
struct PreparedElements {
    damper: Option<PreparedCurve>,
    /// (clearance, curve) of each stop, m.
    bump_stop: Option<(f64, PreparedCurve)>,
    rebound_stop: Option<(f64, PreparedCurve)>,
}

impl PreparedElements {
    fn new(e: &SuspensionElements) -> Self {
        let stop = |s: &ridesim_model::StopSpec| (s.clearance_m, PreparedCurve::new(&s.curve));
        PreparedElements {
            damper: e.damper.as_ref().map(PreparedCurve::new),
            bump_stop: e.bump_stop.as_ref().map(stop),
            rebound_stop: e.rebound_stop.as_ref().map(stop),
        }
    }
}

/// The nonlinear suspension elements prepared for the time loop.
struct Nonlinear {
    /// Per corner (index = `Wheel::index`).
    elements: [PreparedElements; 4],
    /// The geometry vectors G_i as columns.
    g: Mat7x4,
}

/// The nonlinear forces of the four corners at one state: compression-positive damper-curve
/// force (0 where the corner's damper is linear), bump-stop force (≥ 0), rebound-stop force
/// (≥ 0, it acts against extension), their total N = damper + bump − rebound, the tangent
/// dN/ds with ṡ = ṡ(s) (`rate_per_s` = dṡ/ds), and a code of the curve segments in use.
struct CornerForces {
    damper: Vec4,
    bump: Vec4,
    rebound: Vec4,
    total: Vec4,
    slope: Vec4,
    segments: [u32; 4],
}

impl Nonlinear {
    #[inline]
    fn forces(&self, s: &Vec4, sd: &Vec4, rate_per_s: f64) -> CornerForces {
        let mut f = CornerForces {
            damper: Vec4::zeros(),
            bump: Vec4::zeros(),
            rebound: Vec4::zeros(),
            total: Vec4::zeros(),
            slope: Vec4::zeros(),
            segments: [0; 4],
        };
        for i in 0..4 {
            let e = &self.elements[i];
            let mut code = 0u32;
            let mut slope = 0.0;
            if let Some(d) = &e.damper {
                let seg = d.segment(sd[i]);
                let (force, k) = d.eval_on(seg, sd[i]);
                f.damper[i] = force;
                slope += k * rate_per_s;
                code |= seg as u32 + 1;
            }
            if let Some((clearance_m, curve)) = &e.bump_stop {
                let p = s[i] - clearance_m;
                if p > 0.0 {
                    let seg = curve.segment(p);
                    let (force, k) = curve.eval_on(seg, p);
                    f.bump[i] = force;
                    slope += k;
                    code |= (seg as u32 + 1) << 10;
                }
            }
            if let Some((clearance_m, curve)) = &e.rebound_stop {
                let p = -s[i] - clearance_m;
                if p > 0.0 {
                    let seg = curve.segment(p);
                    let (force, k) = curve.eval_on(seg, p);
                    f.rebound[i] = force;
                    slope += k;
                    code |= (seg as u32 + 1) << 20;
                }
            }
            f.total[i] = f.damper[i] + f.bump[i] - f.rebound[i];
            f.slope[i] = slope;
            f.segments[i] = code;
        }
        f
    }
}

/// Solves `m x = b` for a symmetric positive definite 4 × 4 `m` by its L D Lᵀ factors
/// (unrolled, no square roots, one division per pivot: Newton's system of the nonlinear
/// elements, solved once per iteration); `None` if a pivot is not positive (`m` not positive
/// definite to working precision).
#[inline]
fn solve_spd4(m: &Mat4, b: &Vec4) -> Option<Vec4> {
    // l[i][k] (i > k) the unit lower factor, d[j] the pivots, r[j] = 1 / d[j].
    let mut l = [[0.0f64; 4]; 4];
    let mut d = [0.0f64; 4];
    let mut r = [0.0f64; 4];
    for j in 0..4 {
        let mut dj = m[(j, j)];
        for k in 0..j {
            dj -= l[j][k] * l[j][k] * d[k];
        }
        // Not positive, or not finite (a curve segment steep enough for its slope to
        // overflow): refused, as the LU of a non-finite matrix gave no solution.
        if !dj.is_finite() || dj <= 0.0 {
            return None;
        }
        d[j] = dj;
        r[j] = 1.0 / dj;
        for i in j + 1..4 {
            let mut x = m[(i, j)];
            for k in 0..j {
                x -= l[i][k] * l[j][k] * d[k];
            }
            l[i][j] = x * r[j];
        }
    }
    let mut y = [0.0f64; 4];
    for i in 0..4 {
        let mut x = b[i];
        for k in 0..i {
            x -= l[i][k] * y[k];
        }
        y[i] = x;
    }
    let mut x = [0.0f64; 4];
    for i in (0..4).rev() {
        let mut v = y[i] * r[i];
        for k in i + 1..4 {
            v -= l[k][i] * x[k];
        }
        x[i] = v;
    }
    Some(Vec4::from(x))
}

/// A prepared integrator for one model and options.
pub struct Integrator<'m> {
    model: &'m Model,
    options: SolverOptions,
    minv: Vec7,
    kt: Vec4,
    ct: Vec4,
    static_load: Vec4,
    /// Wheels (bit i = `Wheel::index`) whose road-rate changes are road nodes: the tire-damped
    /// point contacts, none after `with_road_nodes(false)`.
    node_wheels: usize,
    patterns: [Option<Box<Pattern>>; 16],
    /// Suspension damping without the linear dampers that curves replace (= the model's
    /// `suspension_damping` without nonlinear elements).
    cs: Mat7,
    /// The nonlinear elements, `None` for a linear model.
    nonlinear: Option<Nonlinear>,
    /// Linear damper rate of each corner (0 where a curve replaces it), N·s/m.
    damper_rate: Vec4,
    iterations: IterationStats,
    /// Whether [`Integrator::run_with_statistics`] may take its fast path.
    fast_path: bool,
    /// Whether the fast path uses its AVX-512 build (default: where the CPU has AVX-512F and
    /// AVX-512VL).
    avx512: bool,
}

const ALL_IN_CONTACT: usize = 0b1111;

/// 1.0 on the wheels of a mask (bit i = wheel i), 0.0 on the others.
#[inline]
fn lanes(mask: usize) -> Vec4 {
    const LANES: [[f64; 4]; 16] = {
        let mut t = [[0.0; 4]; 16];
        let mut m = 0;
        while m < 16 {
            let mut i = 0;
            while i < 4 {
                if m & (1 << i) != 0 {
                    t[m][i] = 1.0;
                }
                i += 1;
            }
            m += 1;
        }
        t
    };
    Vec4::from(LANES[mask & 15])
}

/// The wheels whose road rate jumps at the profile's nodes and enters the tire load: a point
/// contact and tire damping.
fn node_wheels(model: &Model, ct: &Vec4) -> usize {
    Wheel::ALL
        .iter()
        .filter(|w| ct[w.index()] > 0.0 && model.footprint_length_m[**w] == 0.0)
        .fold(0, |m, w| m | (1 << w.index()))
}

/// The road nodes of a step: the wheels that passed one (bit i = wheel i) and, per wheel (0 for
/// the others), when (θ, fraction of the step), the jump Δẏ of the road rate and that of the
/// tire load c_t·Δẏ (linear law); and the tire loads at the start of the step.
struct StepNodes {
    nodes: usize,
    at: Vec4,
    rate_jump: Vec4,
    jump: Vec4,
    loads: Vec4,
}

fn wheel_row(w: Wheel) -> usize {
    w.dof().index()
}

impl<'m> Integrator<'m> {
    /// Validates the options for this model and prepares the integrator.
    ///
    /// # Errors
    /// [`SolverError::InvalidOption`] for a non-positive or non-finite dt or invalid Newmark
    /// parameters, [`SolverError::StepTooLarge`] when dt exceeds the stability limit.
    pub fn new(model: &'m Model, options: SolverOptions) -> SolverResult<Self> {
        let dt = options.dt_s;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(SolverError::InvalidOption {
                field: "dt_s",
                value: dt,
                unit: "s",
                requirement: "> 0".into(),
            });
        }
        let kt = Vec4::from_fn(|i, _| model.corners[Wheel::ALL[i]].tire_stiffness_n_per_m);
        let ct = Vec4::from_fn(|i, _| model.corners[Wheel::ALL[i]].tire_damping_n_s_per_m);
        let static_load = Vec4::from_fn(|i, _| model.static_tire_load_n[Wheel::ALL[i]]);
        let minv = model.mass.diagonal().map(|m| 1.0 / m);
        let mut cs = model.suspension_damping;
        let mut damper_rate = Vec4::from_fn(|i, _| model.corners[Wheel::ALL[i]].damper_n_s_per_m);
        let nonlinear = model.has_nonlinear_elements().then(|| {
            let g = Mat7x4::from_fn(|r, j| model.geometry_vector(Wheel::ALL[j])[r]);
            for (j, w) in Wheel::ALL.iter().enumerate() {
                if model.elements[*w].damper.is_some() {
                    let gj = g.column(j);
                    cs -= gj * gj.transpose() * damper_rate[j];
                    damper_rate[j] = 0.0;
                }
            }
            Nonlinear {
                elements: Corners::from_fn(|w| PreparedElements::new(&model.elements[w])).0,
                g,
            }
        });
        let mut me = Integrator {
            model,
            options,
            minv,
            kt,
            ct,
            static_load,
            node_wheels: node_wheels(model, &ct),
            patterns: Default::default(),
            cs,
            nonlinear,
            damper_rate,
            iterations: IterationStats {
                tolerance_m: NEWTON_TOLERANCE_M,
                ..Default::default()
            },
            fast_path: true,
            avx512: fast::has_avx512(),
        };
        match options.scheme {
            Scheme::Newmark { gamma, beta } => {
                if !(gamma.is_finite() && gamma >= 0.5) {
                    return Err(SolverError::InvalidOption {
                        field: "newmark gamma",
                        value: gamma,
                        unit: "",
                        requirement: ">= 0.5 (gamma < 1/2 is unstable)".into(),
                    });
                }
                if !(beta.is_finite() && beta > 0.0) {
                    return Err(SolverError::InvalidOption {
                        field: "newmark beta",
                        value: beta,
                        unit: "",
                        requirement: "> 0".into(),
                    });
                }
                if beta < gamma / 2.0 {
                    // Conditionally stable: ω_max h ≤ 1 / sqrt(γ/2 − β) (undamped limit).
                    let omega_max = me.max_undamped_omega();
                    let dt_max = 1.0 / ((gamma / 2.0 - beta).sqrt() * omega_max);
                    if dt > dt_max {
                        return Err(SolverError::StepTooLarge {
                            dt_s: dt,
                            dt_max_s: dt_max,
                            lambda_max_per_s: omega_max,
                            scheme: "newmark",
                        });
                    }
                }
            }
            Scheme::Rk4 => {
                let (dt_max, lam) = me.rk4_stability_limit();
                if dt > dt_max {
                    return Err(SolverError::StepTooLarge {
                        dt_s: dt,
                        dt_max_s: dt_max,
                        lambda_max_per_s: lam,
                        scheme: "rk4",
                    });
                }
            }
        }
        me.pattern(ALL_IN_CONTACT);
        Ok(me)
    }

    fn max_undamped_omega(&self) -> f64 {
        let d = self.minv.map(f64::sqrt);
        let a = Mat7::from_diagonal(&d) * self.model.stiffness * Mat7::from_diagonal(&d);
        a.symmetric_eigenvalues().max().sqrt()
    }

    fn state_matrix(&self, k: &Mat7, c: &Mat7) -> Mat14 {
        let minv = Mat7::from_diagonal(&self.minv);
        let mut a = Mat14::zeros();
        a.fixed_view_mut::<7, 7>(0, 7).copy_from(&Mat7::identity());
        a.fixed_view_mut::<7, 7>(7, 0).copy_from(&(-minv * k));
        a.fixed_view_mut::<7, 7>(7, 7).copy_from(&(-minv * c));
        a
    }

    /// Whether a change of the road rate within a step is taken as a node of the road profile
    /// (see the module documentation). The default, `true`, is right for the inputs of
    /// `ridesim_road` (it applies to the tire-damped point contacts only); a caller feeding
    /// its own smooth input, whose rate changes at every step, passes `false` for the plain
    /// scheme on the step-end inputs.
    pub fn with_road_nodes(mut self, on: bool) -> Self {
        self.node_wheels = if on {
            node_wheels(self.model, &self.ct)
        } else {
            0
        };
        self
    }

    /// Whether any wheel's road-rate changes are taken as road nodes (tire-damped point
    /// contacts, unless turned off by [`Integrator::with_road_nodes`]).
    pub fn road_nodes(&self) -> bool {
        self.node_wheels != 0
    }

    /// The largest stable RK4 step over every contact pattern, and the eigenvalue magnitude
    /// that sets it.
    pub fn rk4_stability_limit(&self) -> (f64, f64) {
        let mut best = (f64::INFINITY, 0.0);
        let patterns: &[usize] = if self.options.contact == Contact::Linear {
            &[ALL_IN_CONTACT]
        } else {
            &[0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15]
        };
        for &p in patterns {
            let (mut k, mut c) = self.pattern_kc(p);
            if let Some(nl) = &self.nonlinear {
                // The stiffest segments of the stops and of the damper curves.
                for (j, w) in Wheel::ALL.iter().enumerate() {
                    let e = &self.model.elements[*w];
                    let gg = nl.g.column(j) * nl.g.column(j).transpose();
                    let stop = [&e.bump_stop, &e.rebound_stop]
                        .iter()
                        .filter_map(|s| s.as_ref().map(|s| s.curve.max_slope()))
                        .fold(0.0, f64::max);
                    k += gg * stop;
                    if let Some(d) = &e.damper {
                        c += gg * d.max_slope();
                    }
                }
            }
            let eig = self.state_matrix(&k, &c).complex_eigenvalues();
            let scale = eig.iter().map(|l| l.norm()).fold(0.0, f64::max);
            // Rigid-body (zero) eigenvalues of airborne patterns set no limit.
            for lam in eig.iter().filter(|l| l.norm() > 1e-6 * scale) {
                let h = rk4_limit(*lam);
                if h < best.0 {
                    best = (h, lam.norm());
                }
            }
        }
        best
    }

    fn pattern_kc(&self, p: usize) -> (Mat7, Mat7) {
        let mut k = self.model.suspension_stiffness;
        let mut c = self.cs;
        for (i, w) in Wheel::ALL.iter().enumerate() {
            if p & (1 << i) != 0 {
                let r = wheel_row(*w);
                k[(r, r)] += self.kt[i];
                c[(r, r)] += self.ct[i];
            }
        }
        (k, c)
    }

    fn pattern(&mut self, p: usize) -> &Pattern {
        if self.patterns[p].is_none() {
            let (k, c) = self.pattern_kc(p);
            let h = self.options.dt_s;
            let m = self.model.mass;
            let (gamma, beta) = match self.options.scheme {
                Scheme::Newmark { gamma, beta } => (gamma, beta),
                Scheme::Rk4 => (0.5, 0.25),
            };
            let khat = k + c * (gamma / (beta * h)) + m * (1.0 / (beta * h * h));
            // K̂ = K + (γ/βh) C + M/(βh²) is symmetric positive definite (M > 0 is validated,
            // K and C are positive semi-definite), so the inverse exists.
            let khat_inv = khat
                .try_inverse()
                .expect("Newmark effective stiffness K̂ is positive definite");
            let a1 = m * (1.0 / (beta * h * h)) + c * (gamma / (beta * h));
            let a2 = m * (1.0 / (beta * h)) + c * (gamma / beta - 1.0);
            let a3 = m * (1.0 / (2.0 * beta) - 1.0) + c * (h * (gamma / (2.0 * beta) - 1.0));
            let w = SMatrix::<f64, 7, 4>::from_fn(|i, j| khat_inv[(i, wheel_row(Wheel::ALL[j]))]);
            let (wg, pg_inv) = match &self.nonlinear {
                Some(nl) => {
                    let wg = khat_inv * nl.g;
                    let pg = nl.g.transpose() * wg;
                    // P is symmetric positive definite (K̂ is, and the geometry vectors are
                    // independent: each moves its own wheel); symmetrised before its Cholesky
                    // factor (which reads one triangle), its inverse symmetrised too. Should
                    // rounding make it indefinite, the inverse is NaN: every Newton solve then
                    // fails and the steps are counted unconverged, as a singular LU was.
                    let pg = (pg + pg.transpose()) * 0.5;
                    let inv = pg
                        .cholesky()
                        .map(|c| c.inverse())
                        .unwrap_or_else(|| Mat4::repeat(f64::NAN));
                    (wg, (inv + inv.transpose()) * 0.5)
                }
                None => (Mat7x4::zeros(), Mat4::zeros()),
            };
            self.patterns[p] = Some(Box::new(Pattern {
                w,
                b1: khat_inv * a1,
                b2: khat_inv * a2,
                b3: khat_inv * a3,
                wg,
                pg_inv,
            }));
        }
        self.patterns[p].as_deref().expect("pattern just built")
    }

    /// Tire forces minus static loads for pattern `p` as a generalised force vector, and the
    /// total tire loads (linear law, may be negative).
    #[inline]
    fn tire_loads(&self, q: &Vec7, v: &Vec7, y: &Vec4, yd: &Vec4) -> Vec4 {
        Vec4::from_fn(|i, _| {
            let r = wheel_row(Wheel::ALL[i]);
            self.static_load[i] + self.kt[i] * (y[i] - q[r]) + self.ct[i] * (yd[i] - v[r])
        })
    }

    /// The wheels (bit i) that passed a road node in the step: those in `node_wheels` whose
    /// road rate changed.
    #[inline]
    fn node_mask(&self, yd: &Vec4, yd1: &Vec4) -> usize {
        let changed = (yd1[0] != yd[0]) as usize
            | ((yd1[1] != yd[1]) as usize) << 1
            | ((yd1[2] != yd[2]) as usize) << 2
            | ((yd1[3] != yd[3]) as usize) << 3;
        changed & self.node_wheels
    }

    /// `x` on the wheels in contact in pattern `p`, 0 on the others.
    #[inline]
    fn in_contact(p: usize, x: Vec4) -> Vec4 {
        if p == ALL_IN_CONTACT {
            x
        } else {
            x.component_mul(&lanes(p))
        }
    }

    /// The road nodes of a step whose wheels `nodes` changed road rate, from the inputs at its
    /// two ends: θ is where the tangents y₀ + ẏ₀ t and y₁ − ẏ₁ (h − t) of the height meet,
    /// clamped to [0, 1] (an input that is not piecewise linear may put it outside; a smooth
    /// one gives θ ≈ 1/2); `max`/`min` also map the NaN of a vanishing jump into the range.
    #[inline]
    #[allow(clippy::manual_clamp)] // clamp would pass the NaN on
    fn step_nodes(
        &self,
        nodes: usize,
        (y, yd): (&Vec4, &Vec4),
        (y1, yd1): (&Vec4, &Vec4),
        loads: &Vec4,
    ) -> StepNodes {
        let h = self.options.dt_s;
        let keep = lanes(nodes);
        let rate_jump = (yd1 - yd).component_mul(&keep);
        // The lanes without a node divide by 1 (and their θ is zeroed).
        let den = rate_jump * h + (Vec4::repeat(1.0) - keep);
        let at = Vec4::from_fn(|i, _| {
            ((yd1[i] * h - (y1[i] - y[i])) / den[i]).max(0.0).min(1.0) * keep[i]
        });
        StepNodes {
            nodes,
            at,
            rate_jump,
            jump: rate_jump.component_mul(&self.ct),
            loads: *loads,
        }
    }

    /// Adds to the sample at the end of a step the jumps of the tire loads at the road nodes of
    /// the step, and when they happened. Under unilateral contact only for wheels loaded at both
    /// ends of the step (an airborne tire's damper does not act).
    #[inline]
    fn add_load_jumps(&self, s: &mut StepSample, n: &StepNodes) {
        for (i, w) in s.wheels.0.iter_mut().enumerate() {
            if n.nodes & (1 << i) == 0
                || (self.options.contact == Contact::Unilateral
                    && !(n.loads[i] > 0.0 && w.in_contact))
            {
                continue;
            }
            w.load_jump_n = n.jump[i];
            w.load_jump_at = n.at[i];
        }
    }

    fn contact_pattern(&self, loads: &Vec4) -> usize {
        match self.options.contact {
            Contact::Linear => ALL_IN_CONTACT,
            Contact::Unilateral => (0..4)
                .filter(|&i| loads[i] > 0.0)
                .fold(0, |p, i| p | (1 << i)),
        }
    }

    /// External force of pattern p: tires in contact push k_t y + c_t ẏ (their −k_t z, −c_t ż
    /// terms are in the pattern's K and C); airborne wheels lose their static load.
    #[inline]
    fn pattern_force(&self, p: usize, y: &Vec4, yd: &Vec4) -> Vec4 {
        Vec4::from_fn(|i, _| {
            if p & (1 << i) != 0 {
                self.kt[i] * y[i] + self.ct[i] * yd[i]
            } else {
                -self.static_load[i]
            }
        })
    }

    /// Acceleration from the equations of motion (the contact law evaluated at this state).
    #[inline]
    fn acceleration(&self, q: &Vec7, v: &Vec7, y: &Vec4, yd: &Vec4) -> (Vec7, Vec4) {
        let model = self.model;
        let loads = self.tire_loads(q, v, y, yd);
        let mut f = -(model.suspension_stiffness * q) - self.cs * v;
        if let Some(nl) = &self.nonlinear {
            let s = -(nl.g.transpose() * q);
            let sd = -(nl.g.transpose() * v);
            f += nl.g * nl.forces(&s, &sd, 0.0).total;
        }
        for i in 0..4 {
            let r = wheel_row(Wheel::ALL[i]);
            let total = match self.options.contact {
                Contact::Linear => loads[i],
                Contact::Unilateral => loads[i].max(0.0),
            };
            f[r] += total - self.static_load[i];
        }
        (f.component_mul(&self.minv), loads)
    }

    /// Runs a drive of `steps` steps after step 0, pulling one input per step (steps + 1 in
    /// all) and streaming every step to `observer`. Returns the number of steps done (fewer than
    /// `steps` if an observer asked to stop).
    ///
    /// # Errors
    /// [`SolverError::InputExhausted`], [`SolverError::Diverged`] (a non-finite state, at
    /// its step; a runaway beyond [`RUNAWAY_LIMIT_M`], at the check after it,
    /// [`RUNAWAY_CHECK_STEPS`]) or an observer's error.
    pub fn run(
        &mut self,
        inputs: &mut dyn Iterator<Item = Corners<WheelInput>>,
        steps: u64,
        initial: InitialState,
        speed_m_per_s: f64,
        observer: &mut dyn Observer,
    ) -> SolverResult<u64> {
        let to_vecs = |c: &Corners<WheelInput>| {
            (
                Vec4::from_fn(|i, _| c.0[i].z_m),
                Vec4::from_fn(|i, _| c.0[i].zdot_m_per_s),
            )
        };
        let first = inputs
            .next()
            .ok_or(SolverError::InputExhausted { step: 0, steps })?;
        let (mut y, mut yd) = to_vecs(&first);
        let (mut q, mut v) = match initial {
            InitialState::StaticOnRoad => {
                let rhs = self.model.road_stiffness * y;
                let q = self
                    .model
                    .stiffness
                    .cholesky()
                    .map(|ch| ch.solve(&rhs))
                    .ok_or_else(|| SolverError::Numerical("K not positive definite".into()))?;
                (q, Vec7::zeros())
            }
            InitialState::Given { q, v } => (q, v),
        };
        let (mut a, mut loads) = self.acceleration(&q, &v, &y, &yd);
        let dt = self.options.dt_s;
        if self.emit(
            0,
            speed_m_per_s,
            (&q, &v, &a),
            (&y, &yd),
            &loads,
            None,
            observer,
        )? == Flow::Stop
        {
            return Ok(0);
        }
        let mut pattern = self.contact_pattern(&loads);
        for step in 1..=steps {
            let next = inputs
                .next()
                .ok_or(SolverError::InputExhausted { step, steps })?;
            let (y1, yd1) = to_vecs(&next);
            // A sum is finite when every term is (a finite overflow is let through by the exact
            // search): one test per step instead of eight.
            if !(y1.sum() + yd1.sum()).is_finite()
                && let Some(w) = Wheel::ALL
                    .iter()
                    .find(|w| !(y1[w.index()].is_finite() && yd1[w.index()].is_finite()))
            {
                return Err(SolverError::NonFiniteInput {
                    step,
                    t_s: step as f64 * dt,
                    wheel: w.key(),
                });
            }
            let nodes = self.node_mask(&yd, &yd1);
            let node_info =
                (nodes != 0).then(|| self.step_nodes(nodes, (&y, &yd), (&y1, &yd1), &loads));
            match self.options.scheme {
                Scheme::Newmark { gamma, beta } => {
                    // At road nodes the scheme's weighting (1 − γ) ẏ₀ + γ ẏ₁ of the road rate is
                    // not its step mean Δy/h; this corrects f₁ (weighted by γ) so that it is.
                    // Airborne wheels feel no road. (From Δy/h rather than θ: the step's
                    // solve then need not wait for θ's division.)
                    let rate_excess = node_info.as_ref().map(|n| {
                        ((y1 - y) / dt - yd * (1.0 - gamma) - yd1 * gamma)
                            .component_mul(&self.ct)
                            .component_mul(&lanes(n.nodes))
                            / gamma
                    });
                    let mut p = pattern;
                    let mut step_iterations = 0u32;
                    let mut step_converged = true;
                    let mut result = None;
                    let mut consistent = false;
                    for _ in 0..6 {
                        let mut f = self.pattern_force(p, &y1, &yd1);
                        if let Some(e) = rate_excess {
                            f += Self::in_contact(p, e);
                        }
                        let pat = self.pattern(p);
                        let mut u1 = pat.w * f + pat.b1 * q + pat.b2 * v + pat.b3 * a;
                        if self.nonlinear.is_some() {
                            let pat = self.patterns[p].as_deref().expect("pattern built");
                            let (u, n, ok) = self.newton(pat, u1, (&q, &v, &a), (gamma, beta));
                            u1 = u;
                            step_iterations += n;
                            step_converged &= ok;
                        }
                        let a1 = (u1 - q) * (1.0 / (beta * dt * dt))
                            - v * (1.0 / (beta * dt))
                            - a * (1.0 / (2.0 * beta) - 1.0);
                        let v1 = v + (a * (1.0 - gamma) + a1 * gamma) * dt;
                        let l1 = self.tire_loads(&u1, &v1, &y1, &yd1);
                        let p_new = self.contact_pattern(&l1);
                        result = Some((u1, v1, a1, l1));
                        if p_new == p {
                            consistent = true;
                            break;
                        }
                        p = p_new;
                    }
                    let (u1, v1, a1, l1) = result.expect("at least one pass");
                    q = u1;
                    v = v1;
                    // With a consistent pattern the Newmark acceleration is the contact law's;
                    // otherwise (an unresolved switch) re-evaluate the law at the new state.
                    if consistent {
                        a = a1;
                        if let Some(e) = rate_excess {
                            // a₁ balances the corrected force; the contact law's acceleration
                            // at the step end is without the correction.
                            let e = Self::in_contact(p, e);
                            for (i, w) in Wheel::ALL.iter().enumerate() {
                                let r = wheel_row(*w);
                                a[r] -= self.minv[r] * e[i];
                            }
                        }
                        loads = l1;
                    } else {
                        let (acc, l) = self.acceleration(&q, &v, &y1, &yd1);
                        a = acc;
                        loads = l;
                    }
                    pattern = self.contact_pattern(&loads);
                    if self.nonlinear.is_some() {
                        self.count_iterations(step, step_iterations, step_converged);
                    }
                }
                Scheme::Rk4 => {
                    let (mut ym, mut ydm) = ((y + y1) * 0.5, (yd + yd1) * 0.5);
                    // At road nodes: mid-step inputs that give, under Simpson's weights
                    // (1, 4, 1)/6, the exact step means of the kinked height and of the
                    // jumping rate.
                    if let Some(n) = &node_info {
                        for i in (0..4).filter(|i| nodes & (1 << i) != 0) {
                            let (th, jump) = (n.at[i], n.rate_jump[i]);
                            ym[i] -= 0.75 * th * (1.0 - th) * dt * jump;
                            ydm[i] += 1.5 * (0.5 - th) * jump;
                        }
                    }
                    let mut x = Vec14::zeros();
                    x.fixed_rows_mut::<7>(0).copy_from(&q);
                    x.fixed_rows_mut::<7>(7).copy_from(&v);
                    let f = |x: &Vec14, y: &Vec4, yd: &Vec4| -> Vec14 {
                        let qq: Vec7 = x.fixed_rows::<7>(0).into();
                        let vv: Vec7 = x.fixed_rows::<7>(7).into();
                        let (acc, _) = self.acceleration(&qq, &vv, y, yd);
                        let mut d = Vec14::zeros();
                        d.fixed_rows_mut::<7>(0).copy_from(&vv);
                        d.fixed_rows_mut::<7>(7).copy_from(&acc);
                        d
                    };
                    let k1 = f(&x, &y, &yd);
                    let k2 = f(&(x + k1 * (dt / 2.0)), &ym, &ydm);
                    let k3 = f(&(x + k2 * (dt / 2.0)), &ym, &ydm);
                    let k4 = f(&(x + k3 * dt), &y1, &yd1);
                    x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0);
                    q = x.fixed_rows::<7>(0).into();
                    v = x.fixed_rows::<7>(7).into();
                    let (acc, l) = self.acceleration(&q, &v, &y1, &yd1);
                    a = acc;
                    loads = l;
                }
            }
            y = y1;
            yd = yd1;
            if !(q.sum() + v.sum() + a.sum()).is_finite()
                && let Some(e) = Self::non_finite(step, dt, &q, &v, &a)
            {
                return Err(e);
            }
            let flow = self.emit(
                step,
                speed_m_per_s,
                (&q, &v, &a),
                (&y, &yd),
                &loads,
                node_info.as_ref(),
                observer,
            )?;
            if (flow == Flow::Stop || Self::runaway_due(step, steps))
                && let Some(e) = self.runaway(step, &q, &y)
            {
                return Err(e);
            }
            if flow == Flow::Stop {
                return Ok(step);
            }
        }
        Ok(steps)
    }

    /// [`SolverError::Diverged`] for the first non-finite coordinate of a state (displacement,
    /// then velocity, then acceleration, in DOF order), if any: out of line, called only once
    /// a sum of the state is not finite.
    #[cold]
    #[inline(never)]
    fn non_finite(step: u64, dt: f64, q: &Vec7, v: &Vec7, a: &Vec7) -> Option<SolverError> {
        const UNITS: [[&str; 3]; 2] = [["m", "m/s", "m/s²"], ["rad", "rad/s", "rad/s²"]];
        let kinds = [("displacement", q), ("velocity", v), ("acceleration", a)];
        for (k, (quantity, x)) in kinds.iter().enumerate() {
            if let Some(i) = (0..7).find(|&i| !x[i].is_finite()) {
                let dof = Dof::ALL[i];
                return Some(SolverError::Diverged {
                    step,
                    t_s: step as f64 * dt,
                    dof: dof.key(),
                    quantity,
                    value: x[i],
                    unit: UNITS[usize::from(dof.unit() == "rad")][k],
                    limit: f64::INFINITY,
                });
            }
        }
        None
    }

    /// [`SolverError::Diverged`] if a corner's suspension travel or tire deflection at this
    /// state (`q`, the road heights `y`) is beyond [`RUNAWAY_LIMIT_M`] (or not finite), the
    /// first such in wheel order, travel before deflection.
    fn runaway(&self, step: u64, q: &Vec7, y: &Vec4) -> Option<SolverError> {
        for w in Wheel::ALL {
            let (r, c) = (wheel_row(w), &self.model.corners[w]);
            let travel = q[0] + c.y_m * q[1] - c.x_m * q[2] - q[r];
            let deflection = y[w.index()] - q[r];
            for (quantity, value) in [
                ("suspension travel", travel),
                ("tire deflection", deflection),
            ] {
                // A NaN is a runaway too.
                if value.is_nan() || value.abs() > RUNAWAY_LIMIT_M {
                    return Some(SolverError::Diverged {
                        step,
                        t_s: step as f64 * self.options.dt_s,
                        dof: w.key(),
                        quantity,
                        value,
                        unit: "m",
                        limit: RUNAWAY_LIMIT_M,
                    });
                }
            }
        }
        None
    }

    /// Whether the runaway check ([`Integrator::runaway`]) is due after `step` of `steps`
    /// (the fast path's block ends; where an observer stops the drive the caller checks too).
    #[inline]
    fn runaway_due(step: u64, steps: u64) -> bool {
        step.is_multiple_of(RUNAWAY_CHECK_STEPS) || step == steps
    }

    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn emit(
        &self,
        step: u64,
        speed: f64,
        (q, v, a): (&Vec7, &Vec7, &Vec7),
        (y, yd): (&Vec4, &Vec4),
        loads: &Vec4,
        nodes: Option<&StepNodes>,
        observer: &mut dyn Observer,
    ) -> SolverResult<Flow> {
        let mut s = self.sample(step, speed, q, v, a, y, yd, loads);
        if let Some(nl) = &self.nonlinear {
            Self::add_element_forces(&mut s.wheels, nl, q, v);
        }
        if let Some(nodes) = nodes {
            self.add_load_jumps(&mut s, nodes);
        }
        observer
            .observe(&s)
            .map_err(|e| SolverError::Observer(e.to_string()))
    }

    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn sample(
        &self,
        step: u64,
        speed: f64,
        q: &Vec7,
        v: &Vec7,
        a: &Vec7,
        y: &Vec4,
        yd: &Vec4,
        loads: &Vec4,
    ) -> StepSample {
        let t_s = step as f64 * self.options.dt_s;
        let body = BodyState {
            heave_m: q[Dof::Heave.index()],
            roll_rad: q[Dof::Roll.index()],
            pitch_rad: q[Dof::Pitch.index()],
            heave_rate_m_per_s: v[Dof::Heave.index()],
            roll_rate_rad_per_s: v[Dof::Roll.index()],
            pitch_rate_rad_per_s: v[Dof::Pitch.index()],
            heave_acc_m_per_s2: a[Dof::Heave.index()],
            roll_acc_rad_per_s2: a[Dof::Roll.index()],
            pitch_acc_rad_per_s2: a[Dof::Pitch.index()],
        };
        let wheels = Corners::from_fn(|w| {
            let i = w.index();
            let r = wheel_row(w);
            let (body_corner, compression_rate) = self.corner_motion(w, q, v);
            let total = match self.options.contact {
                Contact::Linear => loads[i],
                Contact::Unilateral => loads[i].max(0.0),
            };
            WheelState {
                hop_m: q[r],
                hop_rate_m_per_s: v[r],
                road_m: y[i],
                road_rate_m_per_s: yd[i],
                body_corner_m: body_corner,
                suspension_travel_m: body_corner - q[r],
                tire_deflection_m: y[i] - q[r],
                tire_load_n: total,
                dynamic_load_n: total - self.static_load[i],
                in_contact: loads[i] > 0.0,
                load_jump_n: 0.0,
                load_jump_at: 0.0,
                compression_rate_m_per_s: compression_rate,
                damper_force_n: self.damper_rate[i] * compression_rate,
                bump_stop_force_n: 0.0,
                rebound_stop_force_n: 0.0,
            }
        });
        StepSample {
            step,
            t_s,
            distance_m: speed * t_s,
            body,
            wheels,
        }
    }

    /// Newmark's iteration on the nonlinear suspension forces in one step and contact pattern:
    /// from the linear solve `u_lin` (no nonlinear force) and the step-start state, the end
    /// displacement, the number of Newton iterations and whether they converged (module docs).
    /// Kept out of line so that the linear step's loop stays as tight as it was.
    #[inline(never)]
    fn newton(
        &self,
        pat: &Pattern,
        u_lin: Vec7,
        (q, v, a): (&Vec7, &Vec7, &Vec7),
        (gamma, beta): (f64, f64),
    ) -> (Vec7, u32, bool) {
        let nl = self.nonlinear.as_ref().expect("nonlinear model");
        let h = self.options.dt_s;
        let gt = nl.g.transpose();
        // v₁ = (γ/βh) u₁ + v̂, so that ṡ = −Gᵀv₁ = (γ/βh) s − Gᵀv̂.
        let rate = gamma / (beta * h);
        let v_hat = v * (1.0 - gamma / beta) + a * (h * (1.0 - gamma / (2.0 * beta))) - q * rate;
        let sd_offset = -(gt * v_hat);
        let s0 = -(gt * u_lin);
        // Start from the step-start compressions advanced by their rate.
        let mut s = -(gt * (q + v * h));
        let mut iterations = 0;
        let mut converged = false;
        // The forces at the current iterate (those at the next are the next iteration's and,
        // at the end, the result's: each evaluated once).
        let mut f = nl.forces(&s, &(s * rate + sd_offset), rate);
        let s0_inv = pat.pg_inv * s0;
        while iterations < NEWTON_MAX_ITERATIONS {
            iterations += 1;
            // N(x) ≈ N(s) + D (x − s): (I + P D) x = s⁰ − P (N(s) − D s), solved in its
            // symmetric form (P⁻¹ + D) x = P⁻¹ s⁰ − (N(s) − D s) (positive definite: D ≥ 0).
            let mut m = pat.pg_inv;
            for i in 0..4 {
                m[(i, i)] += f.slope[i];
            }
            let rhs = s0_inv - (f.total - f.slope.component_mul(&s));
            let Some(next) = solve_spd4(&m, &rhs) else {
                break;
            };
            let change = (next - s).amax();
            s = next;
            let at = nl.forces(&s, &(s * rate + sd_offset), rate);
            let same_segments = at.segments == f.segments;
            f = at;
            if same_segments || change <= NEWTON_TOLERANCE_M {
                converged = true;
                break;
            }
        }
        // A failed solve leaves `f` at the last iterate `s`, as the loop found it.
        (u_lin + pat.wg * f.total, iterations, converged)
    }

    /// The element forces at a state (compressions and their rates from q and v).
    #[inline]
    fn element_forces(nl: &Nonlinear, q: &Vec7, v: &Vec7) -> CornerForces {
        let s = -(nl.g.transpose() * q);
        let sd = -(nl.g.transpose() * v);
        nl.forces(&s, &sd, 0.0)
    }

    /// Adds the nonlinear element forces at a sample's state to its wheels (out of line: the
    /// linear path does not need it).
    #[inline(never)]
    fn add_element_forces(wheels: &mut Corners<WheelState>, nl: &Nonlinear, q: &Vec7, v: &Vec7) {
        let f = Self::element_forces(nl, q, v);
        for (i, w) in wheels.0.iter_mut().enumerate() {
            w.damper_force_n += f.damper[i];
            w.bump_stop_force_n = f.bump[i];
            w.rebound_stop_force_n = f.rebound[i];
        }
    }

    /// What the suspension-element statistics take from a state: the values the sample's
    /// wheels carry with the element forces (as [`Integrator::emit`] hands them to the
    /// observers), for the fast path, which builds no sample otherwise.
    #[inline(never)]
    fn element_points(&self, q: &Vec7, v: &Vec7) -> crate::stats::ElementPoints {
        let mut p = crate::stats::ElementPoints::default();
        for w in Wheel::ALL {
            let i = w.index();
            let (body_corner, compression_rate) = self.corner_motion(w, q, v);
            p.suspension_travel_m[i] = body_corner - q[wheel_row(w)];
            p.damper_force_n[i] = self.damper_rate[i] * compression_rate;
        }
        if let Some(nl) = &self.nonlinear {
            let f = Self::element_forces(nl, q, v);
            for i in 0..4 {
                p.damper_force_n[i] += f.damper[i];
                p.bump_stop_force_n[i] = f.bump[i];
                p.rebound_stop_force_n[i] = f.rebound[i];
            }
        }
        p
    }

    /// A corner's body displacement (heave + y·roll − x·pitch) and compression rate
    /// (wheel − body corner velocity).
    #[inline]
    fn corner_motion(&self, w: Wheel, q: &Vec7, v: &Vec7) -> (f64, f64) {
        let (r, c) = (wheel_row(w), &self.model.corners[w]);
        let body_corner = q[0] + c.y_m * q[1] - c.x_m * q[2];
        (body_corner, v[r] - (v[0] + c.y_m * v[1] - c.x_m * v[2]))
    }

    /// Counts one Newmark step's iteration on the nonlinear forces (`iterations` Newton
    /// iterations over its contact-pattern passes; `converged` if every pass converged).
    fn count_iterations(&mut self, step: u64, iterations: u32, converged: bool) {
        let it = &mut self.iterations;
        it.steps += 1;
        it.iterations += u64::from(iterations);
        it.max_iterations_per_step = it.max_iterations_per_step.max(iterations);
        if !converged {
            it.unconverged_steps += 1;
            it.first_unconverged_step.get_or_insert(step);
        }
    }

    /// The counts of Newmark's iteration on the nonlinear suspension forces in the runs so far:
    /// `None` for a model without nonlinear elements or under RK4 (which evaluates the forces
    /// explicitly).
    pub fn iteration_stats(&self) -> Option<IterationStats> {
        (self.nonlinear.is_some() && matches!(self.options.scheme, Scheme::Newmark { .. }))
            .then_some(self.iterations)
    }

    /// The model this integrator runs.
    pub fn model(&self) -> &Model {
        self.model
    }

    /// The options in force.
    pub fn options(&self) -> &SolverOptions {
        &self.options
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The unrolled L D Lᵀ solve against nalgebra's LU on symmetric positive definite systems
    /// of the kind Newton's iteration builds (P⁻¹ large, D ≥ 0 on the diagonal, up to 10⁷
    /// apart), and a matrix that is not positive definite refused.
    #[test]
    fn spd_solve_matches_lu_and_refuses_indefinite_matrices() {
        let a = Mat4::from_fn(|i, j| ((i * 7 + j * 3) % 5) as f64 - 2.0);
        let p_inv = a * a.transpose() * 1e8 + Mat4::identity() * 3e8;
        for slopes in [[0.0; 4], [1e4, 0.0, 5e6, 2e2], [3e7; 4]] {
            let mut m = p_inv;
            for (i, s) in slopes.iter().enumerate() {
                m[(i, i)] += s;
            }
            let b = Vec4::new(0.01, -0.02, 0.005, 0.3);
            let x = solve_spd4(&m, &b).expect("positive definite");
            let want = m.lu().solve(&b).unwrap();
            assert!((x - want).amax() <= 1e-14 * want.amax(), "{x} {want}");
            assert!((m * x - b).amax() <= 1e-14 * b.amax());
        }
        let indefinite = Mat4::from_diagonal(&Vec4::new(1.0, -1.0, 1.0, 1.0));
        assert!(solve_spd4(&indefinite, &Vec4::repeat(1.0)).is_none());
        assert!(solve_spd4(&(Mat4::identity() * f64::NAN), &Vec4::repeat(1.0)).is_none());
        let mut steep = Mat4::identity();
        steep[(2, 2)] = f64::INFINITY;
        assert!(solve_spd4(&steep, &Vec4::repeat(1.0)).is_none());
    }
}
