//! The four wheel inputs of a vehicle driving a two-track profile at constant speed, as a
//! stream: FL/RL on the left track, FR/RR on the right track, the rear axle reading the same
//! profile a wheelbase behind the front axle (no resampled or delayed signal).

use crate::error::{RoadError, RoadResult, non_negative, positive};
use crate::profile::TwoTrackProfile;
use ridesim_model::{Corners, Wheel, WheelInput};

/// Relative tolerance for treating the wheelbase as a whole number of grid steps (then the
/// rear input is an exact index shift of the front input).
const GRID_SNAP: f64 = 1e-9;

/// Relative tolerance of the one-sample-per-step limit v·dt ≤ Δx (so that dt = Δx/v computed
/// in floating point passes).
const ADVANCE_TOL: f64 = 1e-9;

/// Road length a drive needs, m: `start_m + wheelbase_m + speed·steps·dt` (the front axle's
/// last position). Generate at least this much.
pub fn drive_length_m(
    wheelbase_m: f64,
    speed_m_per_s: f64,
    dt_s: f64,
    steps: u64,
    start_m: f64,
) -> f64 {
    start_m + wheelbase_m + speed_m_per_s * dt_s * steps as f64
}

/// Streaming iterator over the road inputs of the four wheels, one item per time step
/// k = 0..=steps (so `steps + 1` items). Holds only a reference to the profile.
#[derive(Clone, Debug)]
pub struct WheelInputs<'a> {
    profile: &'a TwoTrackProfile,
    /// Rear-axle position at k = 0 in grid units.
    u0: f64,
    /// Advance per step in grid units, v·dt/Δx.
    du: f64,
    /// Wheelbase in grid units (snapped to an integer when within 1e-9).
    ul: f64,
    /// v/Δx, 1/s: turns a height difference between nodes into a road velocity.
    v_over_dx: f64,
    next: u64,
    steps: u64,
}

impl<'a> WheelInputs<'a> {
    /// The inputs for a car of wheelbase L at speed v with time step dt over `steps` steps:
    /// at step k the rear axle is at s_r = start_m + v·k·dt and the front axle at s_r + L.
    /// FL/RL read the left track, FR/RR the right track. Heights are linearly interpolated;
    /// `zdot_m_per_s = v·(slope of the interpolating segment)`, the exact derivative of the
    /// interpolant. When L/Δx and v·dt/Δx are whole (L/Δx within 1e-9), rear inputs are exact
    /// copies of front inputs L/(v·dt) steps earlier.
    ///
    /// # Errors
    /// Non-positive or non-finite wheelbase, speed or time step, negative start, a profile
    /// shorter than [`drive_length_m`], or a time step that advances more than one road sample
    /// per step (v·dt > Δx beyond a relative 1e-9: the wheels would skip road samples, so the
    /// road is under-sampled in time).
    pub fn new(
        profile: &'a TwoTrackProfile,
        wheelbase_m: f64,
        speed_m_per_s: f64,
        dt_s: f64,
        steps: u64,
        start_m: f64,
    ) -> RoadResult<Self> {
        positive("wheelbase_m", wheelbase_m, "m")?;
        positive("speed_m_per_s", speed_m_per_s, "m/s")?;
        positive("dt_s", dt_s, "s")?;
        non_negative("start_m", start_m, "m")?;
        positive("dx_m", profile.dx_m, "m")?;
        if profile.len() < 2 || profile.right_m.len() != profile.len() {
            return Err(RoadError::Inconsistent(
                "road profile needs two tracks of equal length >= 2 samples".into(),
            ));
        }
        let needed_m = drive_length_m(wheelbase_m, speed_m_per_s, dt_s, steps, start_m);
        let available_m = profile.length_m();
        if needed_m > available_m * (1.0 + 1e-12) {
            return Err(RoadError::ProfileTooShort {
                needed_m,
                available_m,
            });
        }
        let dx = profile.dx_m;
        let advance_m = speed_m_per_s * dt_s;
        if advance_m > dx * (1.0 + ADVANCE_TOL) {
            return Err(RoadError::Inconsistent(format!(
                "dt_s = {dt_s} s at {speed_m_per_s} m/s advances {advance_m} m per step, more than the road sample spacing dx_m = {dx} m: use dt_s <= {} s",
                dx / speed_m_per_s
            )));
        }
        let mut ul = wheelbase_m / dx;
        if (ul - ul.round()).abs() <= GRID_SNAP * ul.max(1.0) {
            ul = ul.round();
        }
        Ok(WheelInputs {
            profile,
            u0: start_m / dx,
            du: speed_m_per_s * dt_s / dx,
            ul,
            v_over_dx: speed_m_per_s / dx,
            next: 0,
            steps,
        })
    }

    /// Height and road velocity on one track at grid position u.
    fn at(&self, track: &[f64], u: f64) -> WheelInput {
        let last = track.len() - 2;
        // `as usize` truncates toward zero (= floor for u ≥ 0) and saturates negatives to 0,
        // without a libm floor call in the hot loop.
        let i = (u as usize).min(last);
        let frac = u - i as f64;
        let (a, b) = (track[i], track[i + 1]);
        let d = b - a;
        WheelInput {
            z_m: a + frac * d,
            zdot_m_per_s: self.v_over_dx * d,
        }
    }

    /// The inputs at step `k` (any k ≤ steps), without advancing the stream.
    pub fn at_step(&self, k: u64) -> Corners<WheelInput> {
        let ur = self.u0 + self.du * k as f64;
        let uf = ur + self.ul;
        let p = self.profile;
        Corners::from_fn(|w| match w {
            Wheel::FL => self.at(&p.left_m, uf),
            Wheel::FR => self.at(&p.right_m, uf),
            Wheel::RL => self.at(&p.left_m, ur),
            Wheel::RR => self.at(&p.right_m, ur),
        })
    }
}

impl Iterator for WheelInputs<'_> {
    type Item = Corners<WheelInput>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.next > self.steps {
            return None;
        }
        let item = self.at_step(self.next);
        self.next += 1;
        Some(item)
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let left = (self.steps + 1 - self.next.min(self.steps + 1)) as usize;
        (left, Some(left))
    }
}

impl ExactSizeIterator for WheelInputs<'_> {}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp() -> TwoTrackProfile {
        // left z = 0.01·s, right z = −0.02·s over 0..10 m at 0.1 m.
        let s: Vec<f64> = (0..=100).map(|i| i as f64 * 0.1).collect();
        TwoTrackProfile::new(
            0.1,
            s.iter().map(|x| 0.01 * x).collect(),
            s.iter().map(|x| -0.02 * x).collect(),
        )
        .unwrap()
    }

    #[test]
    fn interpolation_and_velocity() {
        let p = ramp();
        let w = WheelInputs::new(&p, 2.5, 10.0, 0.01, 50, 0.3).unwrap();
        assert_eq!(w.len(), 51);
        for (k, c) in w.enumerate() {
            let sr = 0.3 + 10.0 * 0.01 * k as f64;
            assert!((c[Wheel::RL].z_m - 0.01 * sr).abs() < 1e-12);
            assert!((c[Wheel::FL].z_m - 0.01 * (sr + 2.5)).abs() < 1e-12);
            assert!((c[Wheel::FR].z_m + 0.02 * (sr + 2.5)).abs() < 1e-12);
            assert!((c[Wheel::RR].zdot_m_per_s + 0.2).abs() < 1e-9);
            assert!((c[Wheel::FL].zdot_m_per_s - 0.1).abs() < 1e-9);
        }
    }

    #[test]
    fn errors_not_panics() {
        let p = ramp();
        let e = WheelInputs::new(&p, 2.5, 10.0, 0.01, 80, 0.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("too short") && e.contains("10.5 m"), "{e}");
        assert!(WheelInputs::new(&p, 2.5, 10.0, 0.01, 75, 0.0).is_ok());
        for (l, v, dt, st) in [
            (2.5, 0.0, 0.01, 0.0),
            (2.5, 1.0, -0.01, 0.0),
            (0.0, 1.0, 0.01, 0.0),
            (2.5, 1.0, 0.01, -1.0),
        ] {
            assert!(WheelInputs::new(&p, l, v, dt, 1, st).is_err());
        }
    }

    #[test]
    fn a_step_may_advance_at_most_one_road_sample() {
        let p = TwoTrackProfile::new(0.05, vec![0.0; 2001], vec![0.0; 2001]).unwrap();
        let e = WheelInputs::new(&p, 2.5, 20.0, 0.5, 5, 0.0).unwrap_err();
        assert!(matches!(e, RoadError::Inconsistent(_)), "{e:?}");
        assert_eq!(
            e.to_string(),
            "dt_s = 0.5 s at 20 m/s advances 10 m per step, more than the road sample spacing dx_m = 0.05 m: use dt_s <= 0.0025 s"
        );
        // Exactly one sample per step, also with the rounding of dt = Δx/v, is allowed; just
        // beyond is not.
        assert!(WheelInputs::new(&p, 2.5, 20.0, 0.0025, 10, 0.0).is_ok());
        for v in [3.0, 7.0, 23.1, 33.3, 49.0] {
            assert!(
                WheelInputs::new(&p, 2.5, v, 0.05 / v, 10, 0.0).is_ok(),
                "{v}"
            );
        }
        assert!(WheelInputs::new(&p, 2.5, 20.0, 0.0025 * (1.0 + 1e-6), 10, 0.0).is_err());
    }
}

#[cfg(test)]
mod fuzz {
    use super::*;

    /// Random (deterministic LCG) drives over a random profile: `new` either errors or every
    /// item is finite and the stream has `steps + 1` items; nothing panics.
    #[test]
    fn random_drives_never_panic() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut ok = 0;
        for _ in 0..300 {
            let n = 2 + (next() * 500.0) as usize;
            let dx = 0.01 + next() * 0.3;
            let left: Vec<f64> = (0..n).map(|_| next() - 0.5).collect();
            let right: Vec<f64> = (0..n).map(|_| next() - 0.5).collect();
            let p = TwoTrackProfile::new(dx, left, right).unwrap();
            let l = next() * 4.0 - 0.5;
            let v = next() * 40.0 - 2.0;
            let dt = next() * 0.02 - 0.001;
            // Mostly drives that fit, some that overrun the profile.
            let steps =
                (next() * 1.2 * p.length_m() / (v * dt).abs().max(1e-4)).min(20_000.0) as u64;
            let start = next() * 5.0 - 0.5;
            if let Ok(w) = WheelInputs::new(&p, l, v, dt, steps, start) {
                assert!(drive_length_m(l, v, dt, steps, start) <= p.length_m() * (1.0 + 1e-12));
                let mut count = 0;
                for c in w {
                    assert!(
                        c.iter()
                            .all(|(_, x)| x.z_m.is_finite() && x.zdot_m_per_s.is_finite())
                    );
                    assert!(c.iter().all(|(_, x)| x.z_m.abs() <= 0.5 + 1e-9));
                    count += 1;
                }
                assert_eq!(count, steps + 1);
                ok += 1;
            }
        }
        assert!(ok > 50, "only {ok} valid drives");
        // Exactly at the end of the profile is allowed.
        let p = TwoTrackProfile::new(0.1, vec![0.0; 101], vec![1.0; 101]).unwrap();
        let w = WheelInputs::new(&p, 2.0, 10.0, 0.01, 80, 0.0).unwrap();
        assert_eq!(w.last().unwrap()[Wheel::FR].z_m, 1.0);
    }
}
