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

/// The running integral of a profile's linear interpolant, per track: `C(s) = ∫₀ˢ z(σ) dσ` at
/// every node (trapezoids, exact for the interpolant). With it the average of the road over any
/// contact length costs two lookups ([`FootprintInputs`]). Owned by the caller, so the input
/// stream itself stays a few references.
#[derive(Clone, Debug, PartialEq)]
pub struct ProfileIntegral {
    /// Per node i of the left track: z_i, z_{i+1} (the last node repeats itself) and the
    /// running integral up to node i: what one footprint end reads, in one place.
    left: Vec<[f64; 3]>,
    /// The same for the right track.
    right: Vec<[f64; 3]>,
}

impl ProfileIntegral {
    /// The running integrals of both tracks of `profile`, m².
    pub fn new(profile: &TwoTrackProfile) -> Self {
        let run = |z: &[f64]| {
            let mut c = Vec::with_capacity(z.len());
            let mut acc = 0.0;
            for (i, &zi) in z.iter().enumerate() {
                if i > 0 {
                    acc += 0.5 * (z[i - 1] + zi) * profile.dx_m;
                }
                c.push([zi, z.get(i + 1).copied().unwrap_or(zi), acc]);
            }
            c
        };
        ProfileIntegral {
            left: run(&profile.left_m),
            right: run(&profile.right_m),
        }
    }
}

/// The four wheel inputs with each tire averaging the road over its contact length: the exact
/// moving average of the linear interpolant over [s − L/2, s + L/2] (transfer sinc(n·L) at
/// spatial frequency n) and its exact derivative `v·(z(s + L/2) − z(s − L/2))/L`. A wheel with
/// L = 0 reads the point interpolant like [`WheelInputs`].
#[derive(Clone, Debug)]
pub struct FootprintInputs<'a> {
    base: WheelInputs<'a>,
    integral: &'a ProfileIntegral,
    /// Half contact length per wheel, grid units.
    half: Corners<f64>,
    /// Per wheel, 1 / contact length (1/m) and v / contact length (1/s): the averages
    /// multiply by them instead of dividing at every step (0 for a point contact).
    inv_length: Corners<(f64, f64)>,
}

impl<'a> WheelInputs<'a> {
    /// The same drive with each wheel averaging the road over its contact length
    /// `length_m[w]` (0 = point contact). The whole contact patch must stay on the profile:
    /// the rear patch's back edge at step 0 (start − L_rear/2 ≥ 0) and the front patch's
    /// front edge at the last step.
    ///
    /// # Errors
    /// A negative or non-finite length; a patch that leaves the profile.
    pub fn with_footprint(
        self,
        integral: &'a ProfileIntegral,
        length_m: Corners<f64>,
    ) -> RoadResult<FootprintInputs<'a>> {
        let dx = self.profile.dx_m;
        for (w, &l) in length_m.iter() {
            non_negative(&format!("footprint_length_m.{}", w.key()), l, "m")?;
        }
        if integral.left.len() != self.profile.len() || integral.right.len() != self.profile.len() {
            return Err(RoadError::Inconsistent(
                "the profile integral belongs to another profile".into(),
            ));
        }
        let half = length_m.map(|_, l| 0.5 * l / dx);
        let back = self.u0 - half[Wheel::RL].max(half[Wheel::RR]);
        let last = (self.profile.len() - 1) as f64;
        let front =
            self.u0 + self.du * self.steps as f64 + self.ul + half[Wheel::FL].max(half[Wheel::FR]);
        let tol = 1e-9 * last.max(1.0);
        if back < -tol {
            return Err(RoadError::Inconsistent(format!(
                "the rear contact patch starts {:.4} m before the road: start the drive at least half a contact length ({:.4} m) into the profile",
                -back * dx,
                half[Wheel::RL].max(half[Wheel::RR]) * dx
            )));
        }
        if front > last + tol {
            return Err(RoadError::ProfileTooShort {
                needed_m: front * dx,
                available_m: self.profile.length_m(),
            });
        }
        let v_m_per_s = self.v_over_dx * dx;
        let inv_length = length_m.map(|_, &l| {
            if l > 0.0 {
                (1.0 / l, v_m_per_s / l)
            } else {
                (0.0, 0.0)
            }
        });
        Ok(FootprintInputs {
            base: self,
            integral,
            half,
            inv_length,
        })
    }
}

impl FootprintInputs<'_> {
    /// The averaged input on one track at grid position u with half-length h (grid units).
    #[inline]
    fn averaged(
        &self,
        track: &[f64],
        nodes: &[[f64; 3]],
        u: f64,
        h: f64,
        inv: (f64, f64),
    ) -> WheelInput {
        if h <= 0.0 {
            return self.base.at(track, u);
        }
        let dx = self.base.profile.dx_m;
        let last = nodes.len() - 2;
        // Integral and height of the interpolant at grid position x (x as i64 truncates toward
        // zero like the floor for x ≥ 0; a slightly negative x, within the tolerance the
        // constructor allows, reads node 0).
        let at = |x: f64| -> (f64, f64) {
            let i = ((x as i64).max(0) as usize).min(last);
            let f = x - i as f64;
            let [a, b, cum] = nodes[i];
            let d = b - a;
            (cum + dx * f * (a + 0.5 * f * d), a + f * d)
        };
        let (c0, z0) = at(u - h);
        let (c1, z1) = at(u + h);
        WheelInput {
            z_m: (c1 - c0) * inv.0,
            zdot_m_per_s: (z1 - z0) * inv.1,
        }
    }

    /// The inputs at step `k` (any k ≤ steps), without advancing the stream.
    pub fn at_step(&self, k: u64) -> Corners<WheelInput> {
        let b = &self.base;
        let ur = b.u0 + b.du * k as f64;
        let uf = ur + b.ul;
        let (p, c) = (b.profile, self.integral);
        Corners::from_fn(|w| match w {
            Wheel::FL => self.averaged(&p.left_m, &c.left, uf, self.half[w], self.inv_length[w]),
            Wheel::FR => self.averaged(&p.right_m, &c.right, uf, self.half[w], self.inv_length[w]),
            Wheel::RL => self.averaged(&p.left_m, &c.left, ur, self.half[w], self.inv_length[w]),
            Wheel::RR => self.averaged(&p.right_m, &c.right, ur, self.half[w], self.inv_length[w]),
        })
    }
}

impl Iterator for FootprintInputs<'_> {
    type Item = Corners<WheelInput>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.base.next > self.base.steps {
            return None;
        }
        let item = self.at_step(self.base.next);
        self.base.next += 1;
        Some(item)
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        self.base.size_hint()
    }
}

impl ExactSizeIterator for FootprintInputs<'_> {}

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
    fn footprint_averages_the_interpolant_exactly() {
        // On a parabola z = s² the average over [s − L/2, s + L/2] of the (fine) interpolant
        // is s² + L²/12 (+ the interpolation's own dx²/6), its derivative 2s.
        let dx = 0.01;
        let s: Vec<f64> = (0..=2000).map(|i| i as f64 * dx).collect();
        let z: Vec<f64> = s.iter().map(|x| x * x).collect();
        let p = TwoTrackProfile::new(dx, z.clone(), z).unwrap();
        let integral = ProfileIntegral::new(&p);
        let l = Corners::from_fn(|w| {
            if w.axle() == ridesim_model::Axle::Front {
                0.2
            } else {
                0.13
            }
        });
        let w = WheelInputs::new(&p, 2.5, 10.0, 0.001, 1000, 0.1)
            .unwrap()
            .with_footprint(&integral, l)
            .unwrap();
        for (k, c) in w.enumerate().step_by(37) {
            let sr = 0.1 + 10.0 * 0.001 * k as f64;
            for (wheel, s0) in [(Wheel::FL, sr + 2.5), (Wheel::RR, sr)] {
                let len = l[wheel];
                let want = s0 * s0 + len * len / 12.0 + dx * dx / 6.0;
                assert!(
                    (c[wheel].z_m - want).abs() < 1e-9,
                    "{wheel:?} {k}: {} vs {want}",
                    c[wheel].z_m
                );
                assert!(
                    (c[wheel].zdot_m_per_s - 10.0 * 2.0 * s0).abs() < 1e-6,
                    "{wheel:?} {k}"
                );
            }
        }
        // Zero length: the point interpolant, bit for bit.
        let zero = WheelInputs::new(&p, 2.5, 10.0, 0.001, 100, 0.1)
            .unwrap()
            .with_footprint(&integral, Corners::from_fn(|_| 0.0))
            .unwrap();
        let point = WheelInputs::new(&p, 2.5, 10.0, 0.001, 100, 0.1).unwrap();
        assert!(zero.zip(point).all(|(a, b)| a == b));
        // The patch must stay on the road.
        let e = WheelInputs::new(&p, 2.5, 10.0, 0.001, 100, 0.0)
            .unwrap()
            .with_footprint(&integral, l)
            .unwrap_err();
        assert!(e.to_string().contains("before the road"), "{e}");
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
