//! Drive statistics, accumulated step by step without storing the history.
//!
//! Definitions (after a settling time at the start, default 2 s, which is skipped):
//! - dynamic load RMS: RMS of `F_i − F_st,i` over time; DLC = dynamic load RMS / static load.
//!   The mean square is the mean of the samples (the trapezoid rule in time) plus, for every
//!   step in which the load jumps at a road node ([`crate::WheelState::load_jump_n`]), what the
//!   jump adds to the step's integral beyond the trapezoid of its ends (`load_jump_excess`):
//!   sampling alone weighs the two sides of a jump half and half wherever in the step it falls,
//!   a bias that depends on how v·dt lines up with the road grid;
//! - minimum load: the smallest total tire load; lift-off fraction: the fraction of evaluated
//!   steps with total load ≤ 0 (with linear contact: where the linear load would be negative);
//!   both from the samples;
//! - suspension travel RMS and maximum |travel| (travel = body corner − wheel);
//! - body heave acceleration RMS; its ISO 2631-1 Wk-weighted RMS (the digital [`WkFilter`] runs
//!   from step 0 so its transient is also settled) and VDV = (∫ a_w⁴ dt)^¼ over the evaluated
//!   time; roll and pitch acceleration RMS;
//! - with [`DriveStatistics::with_suspension_elements`] (the model has a nonlinear suspension
//!   element), per wheel [`SuspensionSummary`]: bump- and rebound-stop contact time (evaluated
//!   steps with a stop force > 0, times dt) and fraction, peak stop forces, peak compression and
//!   extension from static equilibrium and the peak damper forces, from the samples; and, set by
//!   the caller from [`crate::Integrator::iteration_stats`], the Newmark iteration counts
//!   ([`DriveSummary::newmark_iterations`]). Both are absent from the JSON otherwise.

use crate::IterationStats;
use crate::comfort::WkFilter;
use crate::sample::{Flow, Observer, ObserverError, StepSample};
use ridesim_model::{Corners, Wheel};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Default settling time skipped at the start of a drive, s.
pub const DEFAULT_SETTLING_S: f64 = 2.0;

/// Statistics of one wheel.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WheelSummary {
    /// Static tire load, N.
    pub static_load_n: f64,
    /// RMS of the dynamic tire load, N.
    pub dynamic_load_rms_n: f64,
    /// Dynamic load coefficient = dynamic load RMS / static load.
    pub dlc: f64,
    /// Minimum total tire load, N (null in the spectral expectation).
    pub min_load_n: Option<f64>,
    /// Fraction of time with zero load (spectral: Gaussian estimate Φ(−1/DLC)).
    pub lift_off_fraction: f64,
    /// RMS suspension travel, m.
    pub suspension_travel_rms_m: f64,
    /// Maximum |suspension travel|, m (null in the spectral expectation).
    pub suspension_travel_max_m: Option<f64>,
    /// Suspension-element statistics (only for a model with a nonlinear element).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub suspension_elements: Option<SuspensionSummary>,
}

/// Suspension-element statistics of one wheel over the evaluated time (after settling).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SuspensionSummary {
    /// Time with the bump stop engaged (force > 0), s.
    pub bump_stop_contact_s: f64,
    /// Fraction of the evaluated time with the bump stop engaged.
    pub bump_stop_contact_fraction: f64,
    /// Peak bump-stop force, N.
    pub bump_stop_peak_force_n: f64,
    /// Time with the rebound stop engaged (force > 0), s.
    pub rebound_stop_contact_s: f64,
    /// Fraction of the evaluated time with the rebound stop engaged.
    pub rebound_stop_contact_fraction: f64,
    /// Peak rebound-stop force, N.
    pub rebound_stop_peak_force_n: f64,
    /// Peak compression from static equilibrium (largest −travel, ≥ 0), m.
    pub peak_compression_m: f64,
    /// Peak extension from static equilibrium (largest travel, ≥ 0), m.
    pub peak_extension_m: f64,
    /// Largest damper force in compression (≥ 0), N.
    pub damper_peak_compression_force_n: f64,
    /// Largest damper force in rebound, as a magnitude (≥ 0), N.
    pub damper_peak_rebound_force_n: f64,
}

/// Statistics of the body (comfort).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BodySummary {
    /// RMS body heave acceleration at the CG, m/s².
    pub heave_acc_rms_m_s2: f64,
    /// ISO 2631-1 Wk-weighted RMS heave acceleration, m/s².
    pub heave_acc_wk_rms_m_s2: f64,
    /// Vibration dose value of the Wk-weighted heave acceleration, m/s^1.75
    /// (spectral: the Gaussian expectation 3^¼ a_w T^¼).
    pub vdv_m_s1_75: f64,
    /// RMS roll acceleration, rad/s².
    pub roll_acc_rms_rad_s2: f64,
    /// RMS pitch acceleration, rad/s².
    pub pitch_acc_rms_rad_s2: f64,
}

/// Statistics of a drive (the `ridesim drive` summary contract).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DriveSummary {
    /// Per wheel, keyed `fl`, `fr`, `rl`, `rr`.
    pub wheels: BTreeMap<String, WheelSummary>,
    /// Body comfort statistics.
    pub body: BodySummary,
    /// Evaluated duration (after settling), s.
    pub evaluated_duration_s: f64,
    /// Newmark's iteration on the nonlinear suspension forces over the whole drive (only for a
    /// model with a nonlinear element under Newmark; [`DriveStatistics`] leaves it `None`, the
    /// caller sets it from [`crate::Integrator::iteration_stats`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub newmark_iterations: Option<IterationStats>,
}

impl DriveSummary {
    /// The statistics of one wheel.
    pub fn wheel(&self, w: Wheel) -> &WheelSummary {
        &self.wheels[w.key()]
    }
}

/// The per-wheel accumulators, one lane per wheel (FL, FR, RL, RR), so that a step's four
/// wheels are four lanes of the same operations.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct WheelsAcc {
    pub(crate) dyn2: [f64; 4],
    /// Dynamic load at the previous sample, N.
    pub(crate) prev_dyn: [f64; 4],
    pub(crate) min_load: [f64; 4],
    pub(crate) zero: [u64; 4],
    pub(crate) travel2: [f64; 4],
    pub(crate) travel_max: [f64; 4],
    susp: [SuspensionAcc; 4],
}

#[derive(Clone, Copy, Debug, Default)]
struct SuspensionAcc {
    bump_steps: u64,
    bump_peak: f64,
    rebound_steps: u64,
    rebound_peak: f64,
    compression_max: f64,
    extension_max: f64,
    damper_comp_max: f64,
    damper_reb_max: f64,
}

/// An [`Observer`] that accumulates the drive statistics.
#[derive(Clone, Debug)]
pub struct DriveStatistics {
    dt_s: f64,
    pub(crate) settle_steps: u64,
    static_load_n: Corners<f64>,
    pub(crate) wk: WkFilter,
    pub(crate) n: u64,
    pub(crate) wheels: WheelsAcc,
    pub(crate) heave2: f64,
    pub(crate) wk2: f64,
    pub(crate) wk4: f64,
    pub(crate) roll2: f64,
    pub(crate) pitch2: f64,
    suspension: bool,
}

impl DriveStatistics {
    /// Statistics for a drive with time step `dt_s`, skipping the first `settling_s` seconds.
    pub fn new(dt_s: f64, settling_s: f64, static_load_n: Corners<f64>) -> Self {
        DriveStatistics {
            dt_s,
            settle_steps: (settling_s / dt_s).ceil().max(0.0) as u64,
            static_load_n,
            wk: WkFilter::new(dt_s),
            n: 0,
            wheels: WheelsAcc {
                min_load: [f64::INFINITY; 4],
                ..Default::default()
            },
            heave2: 0.0,
            wk2: 0.0,
            wk4: 0.0,
            roll2: 0.0,
            pitch2: 0.0,
            suspension: false,
        }
    }

    /// Also accumulate the suspension-element statistics ([`SuspensionSummary`]; default
    /// off, on for a model with a nonlinear element).
    pub fn with_suspension_elements(mut self, on: bool) -> Self {
        self.suspension = on;
        self
    }

    /// Number of steps evaluated so far (after settling).
    pub fn evaluated_steps(&self) -> u64 {
        self.n
    }

    /// The summary of what has been observed.
    pub fn summary(&self) -> DriveSummary {
        let n = self.n.max(1) as f64;
        let rms = |s2: f64| (s2 / n).sqrt();
        let wheels = Wheel::ALL
            .iter()
            .map(|&w| {
                let a = &self.wheels;
                let i = w.index();
                let st = self.static_load_n[w];
                let dyn_rms = rms(a.dyn2[i]);
                (
                    w.key().to_string(),
                    WheelSummary {
                        static_load_n: st,
                        dynamic_load_rms_n: dyn_rms,
                        dlc: dyn_rms / st,
                        min_load_n: Some(if self.n > 0 { a.min_load[i] } else { st }),
                        lift_off_fraction: a.zero[i] as f64 / n,
                        suspension_travel_rms_m: rms(a.travel2[i]),
                        suspension_travel_max_m: Some(a.travel_max[i]),
                        suspension_elements: self.suspension.then(|| {
                            let e = &a.susp[i];
                            SuspensionSummary {
                                bump_stop_contact_s: e.bump_steps as f64 * self.dt_s,
                                bump_stop_contact_fraction: e.bump_steps as f64 / n,
                                bump_stop_peak_force_n: e.bump_peak,
                                rebound_stop_contact_s: e.rebound_steps as f64 * self.dt_s,
                                rebound_stop_contact_fraction: e.rebound_steps as f64 / n,
                                rebound_stop_peak_force_n: e.rebound_peak,
                                peak_compression_m: e.compression_max,
                                peak_extension_m: e.extension_max,
                                damper_peak_compression_force_n: e.damper_comp_max,
                                damper_peak_rebound_force_n: e.damper_reb_max,
                            }
                        }),
                    },
                )
            })
            .collect();
        DriveSummary {
            wheels,
            body: BodySummary {
                heave_acc_rms_m_s2: rms(self.heave2),
                heave_acc_wk_rms_m_s2: rms(self.wk2),
                vdv_m_s1_75: (self.wk4 * self.dt_s).powf(0.25),
                roll_acc_rms_rad_s2: rms(self.roll2),
                pitch_acc_rms_rad_s2: rms(self.pitch2),
            },
            evaluated_duration_s: self.n as f64 * self.dt_s,
            newmark_iterations: None,
        }
    }
}

/// What the statistics take from the four wheels of a sample (see [`crate::WheelState`]), one
/// lane per wheel.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct WheelPoints {
    pub dynamic_load_n: [f64; 4],
    pub tire_load_n: [f64; 4],
    pub in_contact: [bool; 4],
    pub suspension_travel_m: [f64; 4],
    pub load_jump_n: [f64; 4],
    pub load_jump_at: [f64; 4],
}

impl DriveStatistics {
    /// Whether the suspension-element statistics are accumulated (they need the element
    /// forces of the samples).
    pub(crate) fn suspension_elements(&self) -> bool {
        self.suspension
    }

    /// Accumulates one step from its body accelerations (heave, roll, pitch) and wheels: the
    /// whole of [`Observer::observe`] but the suspension-element statistics, in the same
    /// order of operations (the fast Newmark path calls it without building a sample).
    #[inline(always)]
    pub(crate) fn accumulate(
        &mut self,
        step: u64,
        [heave, roll, pitch]: [f64; 3],
        ws: &WheelPoints,
    ) -> bool {
        let aw = self.wk.filter(heave);
        let acc = &mut self.wheels;
        if step < self.settle_steps {
            acc.prev_dyn = ws.dynamic_load_n;
            return false;
        }
        self.n += 1;
        for i in 0..4 {
            let f1 = ws.dynamic_load_n[i];
            acc.dyn2[i] += f1 * f1;
            let j = ws.load_jump_n[i];
            if j != 0.0 {
                acc.dyn2[i] += load_jump_excess(acc.prev_dyn[i], f1, j, ws.load_jump_at[i]);
            }
            acc.prev_dyn[i] = f1;
            // Plain compares (the samples are finite: the integrator stops at a non-finite
            // state), cheaper than f64::min/max's NaN handling.
            let load = ws.tire_load_n[i];
            if load < acc.min_load[i] {
                acc.min_load[i] = load;
            }
            acc.zero[i] += u64::from(!ws.in_contact[i]);
            let t = ws.suspension_travel_m[i];
            acc.travel2[i] += t * t;
            let t_abs = t.abs();
            if t_abs > acc.travel_max[i] {
                acc.travel_max[i] = t_abs;
            }
        }
        self.heave2 += heave * heave;
        self.wk2 += aw * aw;
        self.wk4 += aw * aw * aw * aw;
        self.roll2 += roll * roll;
        self.pitch2 += pitch * pitch;
        true
    }
}

/// What the suspension-element statistics take from the four wheels of an evaluated sample.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct ElementPoints {
    pub bump_stop_force_n: [f64; 4],
    pub rebound_stop_force_n: [f64; 4],
    /// The whole damper force (linear and curve parts), N.
    pub damper_force_n: [f64; 4],
    pub suspension_travel_m: [f64; 4],
}

impl DriveStatistics {
    /// Accumulates the suspension-element statistics of one evaluated step (after
    /// [`DriveStatistics::accumulate`] returned `true`); [`Observer::observe`] and the fast
    /// Newmark path both call it.
    #[inline]
    pub(crate) fn accumulate_elements(&mut self, p: &ElementPoints) {
        for (i, e) in self.wheels.susp.iter_mut().enumerate() {
            let (bump, rebound) = (p.bump_stop_force_n[i], p.rebound_stop_force_n[i]);
            if bump > 0.0 {
                e.bump_steps += 1;
                e.bump_peak = e.bump_peak.max(bump);
            }
            if rebound > 0.0 {
                e.rebound_steps += 1;
                e.rebound_peak = e.rebound_peak.max(rebound);
            }
            let (travel, damper) = (p.suspension_travel_m[i], p.damper_force_n[i]);
            e.compression_max = e.compression_max.max(-travel);
            e.extension_max = e.extension_max.max(travel);
            e.damper_comp_max = e.damper_comp_max.max(damper);
            e.damper_reb_max = e.damper_reb_max.max(-damper);
        }
    }
}

impl Observer for DriveStatistics {
    #[inline]
    fn observe(&mut self, s: &StepSample) -> Result<Flow, ObserverError> {
        let w = &s.wheels.0;
        let points = WheelPoints {
            dynamic_load_n: w.map(|w| w.dynamic_load_n),
            tire_load_n: w.map(|w| w.tire_load_n),
            in_contact: w.map(|w| w.in_contact),
            suspension_travel_m: w.map(|w| w.suspension_travel_m),
            load_jump_n: w.map(|w| w.load_jump_n),
            load_jump_at: w.map(|w| w.load_jump_at),
        };
        let b = &s.body;
        let evaluated = self.accumulate(
            s.step,
            [
                b.heave_acc_m_per_s2,
                b.roll_acc_rad_per_s2,
                b.pitch_acc_rad_per_s2,
            ],
            &points,
        );
        if evaluated && self.suspension {
            let e = ElementPoints {
                bump_stop_force_n: w.map(|w| w.bump_stop_force_n),
                rebound_stop_force_n: w.map(|w| w.rebound_stop_force_n),
                damper_force_n: w.map(|w| w.damper_force_n),
                suspension_travel_m: points.suspension_travel_m,
            };
            self.accumulate_elements(&e);
        }
        Ok(Flow::Continue)
    }
}

/// What a jump `j` of the load at `th` (fraction of the step) adds to ∫F² over the step, per
/// unit step, beyond the trapezoid (F₀² + F₁²)/2 of its end samples `f0`, `f1`. The sum of the
/// samples' squares is the trapezoid rule, right to O(h²) for a smooth load; with S = F less the
/// jump (S₀ = F₀, S₁ = F₁ − J, taken linear over the step, so S_θ = F₀ + θ(S₁ − F₀)),
/// ∫F² = ∫S² + 2J∫_θ¹S + J²(1 − θ), and beyond the trapezoid of F² (that of S² being right)
/// this is J·[(1 − θ)·S_θ − θ·F₁ + J/2]. For a load that is constant apart from the jump it is
/// exact: (1/2 − θ)(2F₀J + J²).
#[inline]
pub(crate) fn load_jump_excess(f0: f64, f1: f64, j: f64, th: f64) -> f64 {
    let before = f0 + th * (f1 - j - f0);
    j * ((1.0 - th) * before - th * f1 + 0.5 * j)
}
