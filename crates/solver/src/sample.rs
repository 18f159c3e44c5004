//! What the time loop streams to observers at every step: body and wheel states, tire loads and
//! road inputs, suspension-element forces. Observers (statistics, the MCAP recorder) see each sample once; nothing is stored.

use ridesim_model::Corners;
use serde::Serialize;

/// Body state at one step (from static equilibrium; ISO 8855 signs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct BodyState {
    /// Heave at the CG, m (up).
    pub heave_m: f64,
    /// Roll, rad (left side up).
    pub roll_rad: f64,
    /// Pitch, rad (nose down).
    pub pitch_rad: f64,
    /// Heave velocity, m/s.
    pub heave_rate_m_per_s: f64,
    /// Roll rate, rad/s.
    pub roll_rate_rad_per_s: f64,
    /// Pitch rate, rad/s.
    pub pitch_rate_rad_per_s: f64,
    /// Heave acceleration, m/s².
    pub heave_acc_m_per_s2: f64,
    /// Roll acceleration, rad/s².
    pub roll_acc_rad_per_s2: f64,
    /// Pitch acceleration, rad/s².
    pub pitch_acc_rad_per_s2: f64,
}

/// One wheel's state at one step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct WheelState {
    /// Wheel (unsprung mass) vertical displacement from static equilibrium, m (up).
    pub hop_m: f64,
    /// Wheel vertical velocity, m/s.
    pub hop_rate_m_per_s: f64,
    /// Road height under the wheel, m.
    pub road_m: f64,
    /// Road height rate seen by the wheel, m/s.
    pub road_rate_m_per_s: f64,
    /// Body displacement above this corner (z + y φ − x θ), m (up).
    pub body_corner_m: f64,
    /// Suspension travel = body corner − wheel, m (positive = extension from static).
    pub suspension_travel_m: f64,
    /// Tire deflection change = road − wheel, m (positive = more compression than static).
    pub tire_deflection_m: f64,
    /// Total tire load (static + dynamic), N (≥ 0 with unilateral contact).
    pub tire_load_n: f64,
    /// Dynamic tire load = total − static, N.
    pub dynamic_load_n: f64,
    /// Whether the tire touches the road (total load > 0).
    pub in_contact: bool,
    /// The jump of the tire load inside the step that ends at this sample, N. Under a point
    /// contact the road rate ẏ is piecewise constant and changes where the wheel passes a node
    /// of the road profile; the tire damper passes the change straight into the load, which
    /// jumps by c_t·Δẏ. 0 when the wheel passed no node in the step, has no tire damping or a
    /// footprint, was airborne at either end of the step (unilateral contact), or the integrator
    /// was told that the road rate is continuous (`Integrator::with_road_nodes(false)`).
    pub load_jump_n: f64,
    /// When in the step the load jumped, as a fraction of the step in [0, 1] (0 without a
    /// jump). Apart from the jump the load is smooth, so that the load just before the jump is
    /// close to the chord of the step's end loads less the jump.
    pub load_jump_at: f64,
    /// Suspension compression rate ṡ = wheel velocity − body-corner velocity, m/s (positive =
    /// wheel moving up towards the body; the compression s itself is −`suspension_travel_m`).
    pub compression_rate_m_per_s: f64,
    /// Damper force, N, positive opposing compression (the damper curve at ṡ, or c·ṡ for a
    /// linear damper).
    pub damper_force_n: f64,
    /// Bump-stop force, N (≥ 0, opposing compression; 0 without a bump stop or within its
    /// clearance).
    pub bump_stop_force_n: f64,
    /// Rebound-stop force, N (≥ 0, opposing extension; 0 without a rebound stop or within
    /// its clearance).
    pub rebound_stop_force_n: f64,
}

/// Everything known at one time step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct StepSample {
    /// Step index (0 = initial state); time is `step · dt_s`, never accumulated.
    pub step: u64,
    /// Time since the start of the drive, s (= step · dt).
    pub t_s: f64,
    /// Distance travelled by the front axle since the start, m.
    pub distance_m: f64,
    /// Body state.
    pub body: BodyState,
    /// Wheel states, FL, FR, RL, RR.
    pub wheels: Corners<WheelState>,
}

/// Whether the time loop should go on after an observer has seen a sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Flow {
    /// Keep integrating.
    Continue,
    /// Stop early (e.g. Ctrl-C); the run ends cleanly with what was simulated.
    Stop,
}

/// Error an observer may return (e.g. the recorder's disk is full); it aborts the run.
pub type ObserverError = Box<dyn std::error::Error + Send + Sync>;

/// Receives every step of a drive.
pub trait Observer {
    /// Called once per step, in order, starting with step 0.
    ///
    /// # Errors
    /// Any error aborts the drive and is returned by the solver.
    fn observe(&mut self, sample: &StepSample) -> Result<Flow, ObserverError>;

    /// Which samples this observer needs: 1 (the default) every step, k > 1 only those of the
    /// steps that are multiples of k (e.g. a cancellation check that looks every few thousand
    /// steps), 0 none at all. [`crate::Integrator::run_with_statistics`] builds and passes only
    /// those samples; [`crate::Integrator::run`] passes every sample whatever this says.
    fn sample_every(&self) -> u64 {
        1
    }
}

/// The greatest common divisor of two [`Observer::sample_every`] values (0 = none: gcd(0, k) = k):
/// what an observer that feeds two others asks for.
pub fn gcd(mut a: u64, mut b: u64) -> u64 {
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a
}

impl<T: Observer + ?Sized> Observer for &mut T {
    fn observe(&mut self, sample: &StepSample) -> Result<Flow, ObserverError> {
        (**self).observe(sample)
    }

    fn sample_every(&self) -> u64 {
        (**self).sample_every()
    }
}

impl<T: Observer + ?Sized> Observer for Box<T> {
    fn observe(&mut self, sample: &StepSample) -> Result<Flow, ObserverError> {
        (**self).observe(sample)
    }

    fn sample_every(&self) -> u64 {
        (**self).sample_every()
    }
}

/// Feeds every sample to two observers (stops if either asks to).
pub struct Tee<A, B>(pub A, pub B);

impl<A: Observer, B: Observer> Observer for Tee<A, B> {
    fn observe(&mut self, sample: &StepSample) -> Result<Flow, ObserverError> {
        let a = self.0.observe(sample)?;
        let b = self.1.observe(sample)?;
        Ok(if a == Flow::Stop || b == Flow::Stop {
            Flow::Stop
        } else {
            Flow::Continue
        })
    }

    fn sample_every(&self) -> u64 {
        gcd(self.0.sample_every(), self.1.sample_every())
    }
}

/// An observer that needs no samples ([`Observer::sample_every`] = 0).
#[derive(Clone, Copy, Debug, Default)]
pub struct NoSamples;

impl Observer for NoSamples {
    #[inline]
    fn observe(&mut self, _sample: &StepSample) -> Result<Flow, ObserverError> {
        Ok(Flow::Continue)
    }

    fn sample_every(&self) -> u64 {
        0
    }
}
