//! Modal analysis: undamped natural frequencies and mass-normalised mode shapes from the
//! symmetric generalised eigenproblem `K φ = ω² M φ`, damped modes from the eigenvalues of the
//! state matrix, and a mode label from the kinetic-energy distribution.
//!
//! **Labelling rule** (kinetic-energy fractions `e_j = M_jj φ_j²`, which sum to 1 for a
//! mass-normalised shape): if the body DOFs (heave + roll + pitch) hold at least half of the
//! energy, the mode is `bounce`, `roll` or `pitch` after the largest of the three; otherwise it
//! is a wheel-hop mode of the axle whose two wheels hold more energy, `in_phase` when the left
//! and right wheel move with the same sign and `anti_phase` otherwise.
//!
//! **Damped modes**: the 14 eigenvalues of the state matrix are paired with the undamped modes by
//! the modal assurance criterion (MAC, mass weighted) of their eigenvectors' displacement part.
//! An under-damped mode is one complex-conjugate pair λ = −ζω_n ± jω_d; an over-damped mode is
//! two real eigenvalues λ₁, λ₂ < 0 with ω_n = √(λ₁λ₂) and ζ = −(λ₁ + λ₂)/(2ω_n) ≥ 1; it is
//! reported with `damped_hz = None`, never dropped.

use crate::error::{ModelError, ModelResult};
use crate::model::{Mat7, Model, Vec7};
use crate::wheel::{Dof, Wheel};
use nalgebra::{Complex, DMatrix, DVector, SymmetricEigen};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// What dominates a mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ModeLabel {
    /// Body heave dominated.
    Bounce,
    /// Body pitch dominated.
    Pitch,
    /// Body roll dominated.
    Roll,
    /// Front wheels hopping together.
    FrontHopInPhase,
    /// Front wheels hopping in opposition (axle tramp).
    FrontHopAntiPhase,
    /// Rear wheels hopping together.
    RearHopInPhase,
    /// Rear wheels hopping in opposition.
    RearHopAntiPhase,
}

impl ModeLabel {
    /// The label as written in JSON/CSV (`bounce`, `front_hop_in_phase`, ...).
    pub fn key(self) -> &'static str {
        match self {
            ModeLabel::Bounce => "bounce",
            ModeLabel::Pitch => "pitch",
            ModeLabel::Roll => "roll",
            ModeLabel::FrontHopInPhase => "front_hop_in_phase",
            ModeLabel::FrontHopAntiPhase => "front_hop_anti_phase",
            ModeLabel::RearHopInPhase => "rear_hop_in_phase",
            ModeLabel::RearHopAntiPhase => "rear_hop_anti_phase",
        }
    }

    /// A short human description.
    pub fn describe(self) -> &'static str {
        match self {
            ModeLabel::Bounce => "body bounce",
            ModeLabel::Pitch => "body pitch",
            ModeLabel::Roll => "body roll",
            ModeLabel::FrontHopInPhase => "front hop, in phase",
            ModeLabel::FrontHopAntiPhase => "front hop, anti-phase",
            ModeLabel::RearHopInPhase => "rear hop, in phase",
            ModeLabel::RearHopAntiPhase => "rear hop, anti-phase",
        }
    }
}

/// One value per DOF, serialised as an object keyed `heave`, `roll`, `pitch`, `fl`, `fr`, `rl`, `rr`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DofValues {
    /// Heave component (m per unit modal coordinate).
    pub heave: f64,
    /// Roll component (rad per unit modal coordinate).
    pub roll: f64,
    /// Pitch component (rad per unit modal coordinate).
    pub pitch: f64,
    /// Front-left wheel component (m).
    pub fl: f64,
    /// Front-right wheel component (m).
    pub fr: f64,
    /// Rear-left wheel component (m).
    pub rl: f64,
    /// Rear-right wheel component (m).
    pub rr: f64,
}

impl From<&Vec7> for DofValues {
    fn from(v: &Vec7) -> Self {
        let g = |d: Dof| v[d.index()];
        DofValues {
            heave: g(Dof::Heave),
            roll: g(Dof::Roll),
            pitch: g(Dof::Pitch),
            fl: g(Dof::WheelFL),
            fr: g(Dof::WheelFR),
            rl: g(Dof::WheelRL),
            rr: g(Dof::WheelRR),
        }
    }
}

/// One mode of vibration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Mode {
    /// What dominates the mode (energy-fraction rule in the module docs).
    pub label: ModeLabel,
    /// Undamped natural frequency f_n = ω_n/2π of the undamped problem, Hz.
    pub undamped_hz: f64,
    /// Damped natural frequency ω_d/2π of the damped system, Hz; `None` when over-damped.
    pub damped_hz: Option<f64>,
    /// Damping ratio ζ of the damped system (≥ 1 when over-damped).
    pub damping_ratio: f64,
    /// Mass-normalised mode shape (φᵀ M φ = 1), sign chosen so the largest-energy DOF is positive.
    pub shape: DofValues,
    /// Kinetic-energy fraction per DOF (sums to 1).
    pub energy_fraction: DofValues,
}

impl Mode {
    /// True when the damped mode is over-damped (no oscillation).
    pub fn overdamped(&self) -> bool {
        self.damped_hz.is_none()
    }
}

/// Label from the kinetic-energy fractions (rule in the module docs).
pub fn label_mode(shape: &Vec7, mass: &Mat7) -> ModeLabel {
    let e = |d: Dof| mass[(d.index(), d.index())] * shape[d.index()].powi(2);
    let total: f64 = Dof::ALL.iter().map(|&d| e(d)).sum();
    let body = e(Dof::Heave) + e(Dof::Roll) + e(Dof::Pitch);
    if body >= 0.5 * total {
        let (h, r, p) = (e(Dof::Heave), e(Dof::Roll), e(Dof::Pitch));
        if h >= r && h >= p {
            ModeLabel::Bounce
        } else if r >= p {
            ModeLabel::Roll
        } else {
            ModeLabel::Pitch
        }
    } else {
        let front = e(Dof::WheelFL) + e(Dof::WheelFR);
        let rear = e(Dof::WheelRL) + e(Dof::WheelRR);
        let (l, r, is_front) = if front >= rear {
            (Wheel::FL, Wheel::FR, true)
        } else {
            (Wheel::RL, Wheel::RR, false)
        };
        let in_phase = shape[l.dof().index()] * shape[r.dof().index()] >= 0.0;
        match (is_front, in_phase) {
            (true, true) => ModeLabel::FrontHopInPhase,
            (true, false) => ModeLabel::FrontHopAntiPhase,
            (false, true) => ModeLabel::RearHopInPhase,
            (false, false) => ModeLabel::RearHopAntiPhase,
        }
    }
}

/// Undamped modes: frequencies in Hz (ascending) and mass-normalised shapes.
///
/// # Errors
/// [`ModelError::Numerical`] if the eigen solver does not converge or an eigenvalue is not
/// positive.
pub fn undamped_modes(mass: &Mat7, stiffness: &Mat7) -> ModelResult<Vec<(f64, Vec7)>> {
    // M is diagonal in this model, so the symmetric standard form is D K D with D = M^(-1/2).
    let d = mass.diagonal().map(|m| 1.0 / m.sqrt());
    let dm = Mat7::from_diagonal(&d);
    let a = dm * stiffness * dm;
    let a = (a + a.transpose()) * 0.5;
    let eig = SymmetricEigen::try_new(a, 1e-14, 10_000)
        .ok_or_else(|| ModelError::Numerical("symmetric eigen solver did not converge".into()))?;
    let mut out = Vec::with_capacity(7);
    for i in 0..7 {
        let lambda = eig.eigenvalues[i];
        if lambda <= 0.0 || !lambda.is_finite() {
            return Err(ModelError::Numerical(format!(
                "eigenvalue {lambda} rad²/s² of K φ = ω² M φ is not positive"
            )));
        }
        let mut phi: Vec7 = dm * eig.eigenvectors.column(i);
        // Deterministic sign: the DOF with the largest kinetic energy is positive.
        let mut best = 0;
        let mut best_e = -1.0;
        for j in 0..7 {
            let e = mass[(j, j)] * phi[j] * phi[j];
            if e > best_e + 1e-12 {
                best_e = e;
                best = j;
            }
        }
        if phi[best] < 0.0 {
            phi = -phi;
        }
        out.push((lambda.sqrt() / (2.0 * PI), phi));
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok(out)
}

/// A root (or conjugate pair) of the damped system's characteristic equation.
#[derive(Clone, Copy, Debug)]
struct Root {
    lambda: Complex<f64>,
    complex: bool,
}

fn eigenvector(a: &DMatrix<Complex<f64>>, lambda: Complex<f64>) -> Option<DVector<Complex<f64>>> {
    let n = a.nrows();
    let shift = lambda + Complex::new(lambda.norm().max(1.0) * 1e-9, lambda.norm().max(1.0) * 1e-9);
    let mut shifted = a.clone();
    for i in 0..n {
        shifted[(i, i)] -= shift;
    }
    let lu = shifted.lu();
    let mut x = DVector::from_element(n, Complex::new(1.0, 0.3));
    for _ in 0..3 {
        x = lu.solve(&x)?;
        let norm = x.norm();
        if !norm.is_finite() || norm == 0.0 {
            return None;
        }
        x /= Complex::new(norm, 0.0);
    }
    Some(x)
}

impl Model {
    /// Full modal analysis: undamped frequencies and shapes, damped frequency and damping ratio
    /// per mode, and labels. Modes are sorted by undamped frequency.
    ///
    /// # Errors
    /// [`ModelError::Numerical`] if an eigenproblem fails.
    pub fn modes(&self) -> ModelResult<Vec<Mode>> {
        let undamped = undamped_modes(&self.mass, &self.stiffness)?;
        // Balanced state matrix in modal coordinates: with q = Φ η (Φ mass-normalised) and the
        // state z = [ω_i η_i; η̇_i], A = [[0, Ω], [−Ω, −Φᵀ C Φ]]. It is similar to the physical
        // state matrix (same eigenvalues) but its entries are all of the order of ω, which keeps
        // the Schur iteration well conditioned even for near-rigid tires.
        let phi = Mat7::from_fn(|i, j| undamped[j].1[i]);
        let omega: Vec<f64> = undamped.iter().map(|(f, _)| 2.0 * PI * f).collect();
        let modal_c = phi.transpose() * self.damping * phi;
        let a = DMatrix::from_fn(14, 14, |i, j| match (i < 7, j < 7) {
            (true, false) if i == j - 7 => omega[i],
            (false, true) if i - 7 == j => -omega[j],
            (false, false) => -modal_c[(i - 7, j - 7)],
            _ => 0.0,
        });
        let schur = nalgebra::linalg::Schur::try_new(a.clone(), f64::EPSILON, 100_000).ok_or_else(
            || ModelError::Numerical("state-matrix Schur iteration did not converge".into()),
        )?;
        let eigenvalues = schur.complex_eigenvalues();
        let ac = a.map(|x| Complex::new(x, 0.0));
        let mut roots = Vec::new();
        for lambda in eigenvalues.iter() {
            let tol = 1e-9 * lambda.norm().max(1e-12);
            if lambda.im > tol {
                roots.push(Root {
                    lambda: *lambda,
                    complex: true,
                });
            } else if lambda.im.abs() <= tol {
                roots.push(Root {
                    lambda: Complex::new(lambda.re, 0.0),
                    complex: false,
                });
            }
        }
        // MAC (mass metric) of each root's displacement shape against each undamped mode: with
        // mass-normalised Φ it is |η_j|² / Σ|η_i|², η_i = z_i / ω_i.
        let mut pairs = Vec::new();
        for (r, root) in roots.iter().enumerate() {
            let Some(x) = eigenvector(&ac, root.lambda) else {
                continue;
            };
            let eta: Vec<Complex<f64>> = (0..7).map(|i| x[i] / omega[i]).collect();
            let total: f64 = eta.iter().map(|e| e.norm_sqr()).sum();
            for (j, e) in eta.iter().enumerate() {
                pairs.push((e.norm_sqr() / total, r, j));
            }
        }
        pairs.sort_by(|a, b| b.0.total_cmp(&a.0));
        let mut root_used = vec![false; roots.len()];
        let mut assigned: Vec<Vec<Root>> = vec![Vec::new(); 7];
        for (_, r, j) in pairs {
            if root_used[r] {
                continue;
            }
            let slot = &assigned[j];
            let full = slot.iter().any(|x| x.complex) || slot.len() >= 2;
            // A mode's two real roots must be distinct: with repeated eigenvalues (symmetric
            // cars) every copy has the same eigenvector, and the copies belong to different modes.
            let repeated = slot
                .iter()
                .any(|x| (x.lambda - roots[r].lambda).norm() <= 1e-9 * roots[r].lambda.norm());
            let fits = if roots[r].complex {
                slot.is_empty()
            } else {
                !full && !repeated
            };
            if fits {
                assigned[j].push(roots[r]);
                root_used[r] = true;
            }
        }
        let mut modes = Vec::with_capacity(7);
        for (j, (f_hz, phi)) in undamped.iter().enumerate() {
            let omega = 2.0 * PI * f_hz;
            let slot = &assigned[j];
            let (damped_hz, zeta) = match slot.as_slice() {
                [root] if root.complex => {
                    let wn = root.lambda.norm();
                    (Some(root.lambda.im / (2.0 * PI)), -root.lambda.re / wn)
                }
                [r1, r2] => {
                    let (l1, l2) = (r1.lambda.re, r2.lambda.re);
                    let wn = (l1 * l2).sqrt();
                    (None, -(l1 + l2) / (2.0 * wn))
                }
                _ => {
                    // Fallback (pairing failed): modal damping estimate ζ = φᵀCφ / 2ω.
                    let z = (phi.transpose() * self.damping * phi)[(0, 0)] / (2.0 * omega);
                    if z < 1.0 {
                        (Some(f_hz * (1.0 - z * z).sqrt()), z)
                    } else {
                        (None, z)
                    }
                }
            };
            let energy = Vec7::from_fn(|i, _| self.mass[(i, i)] * phi[i] * phi[i]);
            modes.push(Mode {
                label: label_mode(phi, &self.mass),
                undamped_hz: *f_hz,
                damped_hz,
                damping_ratio: zeta,
                shape: DofValues::from(phi),
                energy_fraction: DofValues::from(&energy),
            });
        }
        Ok(modes)
    }
}
