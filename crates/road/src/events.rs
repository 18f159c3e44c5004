//! Discrete road events: a 1 − cos bump, a trapezoidal speed hump, a pothole, a step and a cleat
//! (plank), each at a distance along the road on one or both wheel tracks. A road spec's
//! `events` are added to its sampled profile (a random ISO 8608 profile, or a smooth road); this
//! module owns their JSON form, their validation and their sampling.
//!
//! Geometry (s along the road, a = `at_m`, heights added to the profile, z up):
//! - `bump`: `h/2·(1 − cos(2π(s − a)/L))` on [a, a + L];
//! - `trapezoid`: linear ramp up over r, plateau h over p, linear ramp down over r
//!   (on [a, a + 2r + p]; p = 0 is a triangular hump);
//! - `pothole`: −d on [a, a + L] (a box);
//! - `cleat`: +h on [a, a + L] (a box);
//! - `step`: +h for s ≥ a (h signed: negative steps down), to the end of the road.
//!
//! Smooth shapes (bump, trapezoid) are sampled at the nodes. Box edges (pothole, cleat, step)
//! are as sharp as the grid allows: each node takes the box's mean over its cell
//! [sᵢ − Δx/2, sᵢ + Δx/2], so that the interpolated profile has the box's exact area and its
//! edges, each one Δx wide, are centred on the true edge positions. See docs/roads.md
//! "Road events".

use crate::error::{RoadError, RoadResult, num};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::fmt;

/// Largest height or depth of one event, m. A road event beyond a metre is not a road.
pub const MAX_EVENT_HEIGHT_M: f64 = 1.0;

/// Largest number of events in one road spec.
pub const MAX_EVENTS: usize = 1000;

/// Every event length (bump, pothole and cleat length, trapezoid ramp) must span at least this
/// many sample spacings: shorter ones are refused (the grid cannot represent them; refine
/// `dx_m`).
pub const MIN_EVENT_SAMPLES: f64 = 2.0;

/// Which wheel tracks an event lies on. Left is the y > 0 side (ISO 8855), FL and RL.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Tracks {
    /// Both tracks (the default).
    #[default]
    Both,
    /// The left track only (FL, RL).
    Left,
    /// The right track only (FR, RR).
    Right,
}

impl Tracks {
    /// The name used in JSON.
    pub const fn key(self) -> &'static str {
        match self {
            Tracks::Both => "both",
            Tracks::Left => "left",
            Tracks::Right => "right",
        }
    }

    /// Whether the left track is affected.
    pub const fn left(self) -> bool {
        matches!(self, Tracks::Both | Tracks::Left)
    }

    /// Whether the right track is affected.
    pub const fn right(self) -> bool {
        matches!(self, Tracks::Both | Tracks::Right)
    }
}

impl fmt::Display for Tracks {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.key())
    }
}

/// One road event, as written in the `events` array of a road JSON (`"type"` selects it).
/// Every event starts at `at_m` (its leading edge, m from the start of the profile) and lies on
/// `tracks` (default both).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum RoadEvent {
    /// A 1 − cos bump `h/2·(1 − cos(2π(s − a)/L))`, peak h at a + L/2.
    Bump {
        /// Leading edge, m.
        at_m: f64,
        /// Peak height h, m (> 0).
        height_m: f64,
        /// Length L, m (≥ 2 samples).
        length_m: f64,
        /// Tracks it lies on.
        #[serde(default)]
        tracks: Tracks,
    },
    /// A trapezoidal speed hump: linear ramps of length r up to the plateau height h, a
    /// plateau of length p.
    Trapezoid {
        /// Leading edge (foot of the up ramp), m.
        at_m: f64,
        /// Plateau height h, m (> 0).
        height_m: f64,
        /// Length r of each ramp, m (≥ 2 samples).
        ramp_length_m: f64,
        /// Length p of the plateau, m (≥ 0; 0 is a triangular hump).
        plateau_length_m: f64,
        /// Tracks it lies on.
        #[serde(default)]
        tracks: Tracks,
    },
    /// A pothole: a box of depth d and length L below the road, with sharp edges.
    Pothole {
        /// Leading edge, m.
        at_m: f64,
        /// Depth d, m (> 0; the road drops by d).
        depth_m: f64,
        /// Length L, m (≥ 2 samples).
        length_m: f64,
        /// Tracks it lies on.
        #[serde(default)]
        tracks: Tracks,
    },
    /// A step of height h (signed: > 0 up, < 0 down) at `at_m`, kept to the end of the road.
    Step {
        /// Position of the step, m.
        at_m: f64,
        /// Height h, m (≠ 0, signed).
        height_m: f64,
        /// Tracks it lies on.
        #[serde(default)]
        tracks: Tracks,
    },
    /// A cleat (plank): a box of height h and length L on the road, with sharp edges.
    Cleat {
        /// Leading edge, m.
        at_m: f64,
        /// Height h, m (> 0).
        height_m: f64,
        /// Length L, m (≥ 2 samples).
        length_m: f64,
        /// Tracks it lies on.
        #[serde(default)]
        tracks: Tracks,
    },
}

impl RoadEvent {
    /// The name of the type as in JSON (`bump`, `trapezoid`, `pothole`, `step`, `cleat`).
    pub const fn kind(&self) -> &'static str {
        match self {
            RoadEvent::Bump { .. } => "bump",
            RoadEvent::Trapezoid { .. } => "trapezoid",
            RoadEvent::Pothole { .. } => "pothole",
            RoadEvent::Step { .. } => "step",
            RoadEvent::Cleat { .. } => "cleat",
        }
    }

    /// The leading edge, m.
    pub const fn at_m(&self) -> f64 {
        match *self {
            RoadEvent::Bump { at_m, .. }
            | RoadEvent::Trapezoid { at_m, .. }
            | RoadEvent::Pothole { at_m, .. }
            | RoadEvent::Step { at_m, .. }
            | RoadEvent::Cleat { at_m, .. } => at_m,
        }
    }

    /// The tracks it lies on.
    pub const fn tracks(&self) -> Tracks {
        match *self {
            RoadEvent::Bump { tracks, .. }
            | RoadEvent::Trapezoid { tracks, .. }
            | RoadEvent::Pothole { tracks, .. }
            | RoadEvent::Step { tracks, .. }
            | RoadEvent::Cleat { tracks, .. } => tracks,
        }
    }

    /// The length of road it occupies from `at_m`, m (0 for a step, whose new level lasts to
    /// the end of the road).
    pub fn extent_m(&self) -> f64 {
        match *self {
            RoadEvent::Bump { length_m, .. }
            | RoadEvent::Pothole { length_m, .. }
            | RoadEvent::Cleat { length_m, .. } => length_m,
            RoadEvent::Trapezoid {
                ramp_length_m,
                plateau_length_m,
                ..
            } => 2.0 * ramp_length_m + plateau_length_m,
            RoadEvent::Step { .. } => 0.0,
        }
    }

    /// The signed height change it makes at its extreme, m (+h for bump, hump, cleat and step,
    /// −d for a pothole).
    pub fn amplitude_m(&self) -> f64 {
        match *self {
            RoadEvent::Bump { height_m, .. }
            | RoadEvent::Trapezoid { height_m, .. }
            | RoadEvent::Step { height_m, .. }
            | RoadEvent::Cleat { height_m, .. } => height_m,
            RoadEvent::Pothole { depth_m, .. } => -depth_m,
        }
    }

    /// The exact (continuous) height the event adds at `s_m`, m: the formulas of the module
    /// documentation, before sampling.
    pub fn height_at_m(&self, s_m: f64) -> f64 {
        let x = s_m - self.at_m();
        match *self {
            RoadEvent::Bump {
                height_m, length_m, ..
            } => {
                if (0.0..=length_m).contains(&x) {
                    0.5 * height_m * (1.0 - (2.0 * PI * x / length_m).cos())
                } else {
                    0.0
                }
            }
            RoadEvent::Trapezoid {
                height_m,
                ramp_length_m: r,
                plateau_length_m: p,
                ..
            } => {
                if x <= 0.0 || x >= 2.0 * r + p {
                    0.0
                } else if x < r {
                    height_m * x / r
                } else if x <= r + p {
                    height_m
                } else {
                    height_m * (2.0 * r + p - x) / r
                }
            }
            RoadEvent::Pothole { length_m, .. } | RoadEvent::Cleat { length_m, .. } => {
                if (0.0..=length_m).contains(&x) {
                    self.amplitude_m()
                } else {
                    0.0
                }
            }
            RoadEvent::Step { height_m, .. } => {
                if x >= 0.0 {
                    height_m
                } else {
                    0.0
                }
            }
        }
    }

    /// The value the event adds at the node `s_m` of a grid with spacing `dx_m`, m: the exact
    /// height for the smooth shapes, the mean over the node's cell [s − Δx/2, s + Δx/2] for the
    /// sharp-edged ones (pothole, cleat, step).
    pub fn node_value_m(&self, s_m: f64, dx_m: f64) -> f64 {
        let a = self.at_m();
        let (lo, hi) = (s_m - 0.5 * dx_m, s_m + 0.5 * dx_m);
        // The covered fraction of the cell: exactly 1 or 0 for a cell inside or outside.
        let overlap = |start: f64, end: f64| {
            if lo >= start && hi <= end {
                1.0
            } else if hi <= start || lo >= end {
                0.0
            } else {
                ((hi.min(end) - lo.max(start)) / dx_m).clamp(0.0, 1.0)
            }
        };
        match *self {
            RoadEvent::Bump { .. } | RoadEvent::Trapezoid { .. } => self.height_at_m(s_m),
            RoadEvent::Pothole { length_m, .. } | RoadEvent::Cleat { length_m, .. } => {
                self.amplitude_m() * overlap(a, a + length_m)
            }
            RoadEvent::Step { height_m, .. } => height_m * overlap(a, f64::INFINITY),
        }
    }

    /// Checks the event on a road of `road_length_m` sampled every `dx_m`; `index` is its
    /// place in the `events` array (named in errors as `events[i].field`).
    ///
    /// # Errors
    /// [`RoadError::InvalidParameter`] naming the field, value and unit for: a height or depth
    /// that is not > 0 (a step's: ≠ 0) or beyond ±[`MAX_EVENT_HEIGHT_M`]; a length (ramp
    /// length) not finite or shorter than [`MIN_EVENT_SAMPLES`] sample spacings; a negative
    /// plateau; `at_m` outside [0, length_m]; an event that runs past the end of the road.
    pub fn validate(&self, index: usize, road_length_m: f64, dx_m: f64) -> RoadResult<()> {
        let field = |name: &str| format!("events[{index}].{name}");
        let bad = |name: &str, value: f64, requirement: String| RoadError::InvalidParameter {
            field: field(name),
            value,
            unit: "m",
            requirement,
        };
        let height = |name: &str, h: f64, signed: bool| -> RoadResult<()> {
            let ok = h.is_finite()
                && h.abs() <= MAX_EVENT_HEIGHT_M
                && if signed { h != 0.0 } else { h > 0.0 };
            if ok {
                Ok(())
            } else if signed {
                Err(bad(
                    name,
                    h,
                    format!("!= 0 m (signed: > 0 up, < 0 down) and within ±{MAX_EVENT_HEIGHT_M} m"),
                ))
            } else {
                Err(bad(name, h, format!("in (0, {MAX_EVENT_HEIGHT_M}] m")))
            }
        };
        let min_len = MIN_EVENT_SAMPLES * dx_m;
        let length = |name: &str, l: f64| -> RoadResult<()> {
            if l.is_finite() && l >= min_len * (1.0 - 1e-12) && l <= road_length_m {
                Ok(())
            } else {
                Err(bad(
                    name,
                    l,
                    format!(
                        "in [{MIN_EVENT_SAMPLES} × dx_m = {} m, length_m = {} m] (refine dx_m for a shorter event)",
                        num(min_len),
                        num(road_length_m)
                    ),
                ))
            }
        };
        match *self {
            RoadEvent::Bump {
                height_m, length_m, ..
            } => {
                height("height_m", height_m, false)?;
                length("length_m", length_m)?;
            }
            RoadEvent::Trapezoid {
                height_m,
                ramp_length_m,
                plateau_length_m,
                ..
            } => {
                height("height_m", height_m, false)?;
                length("ramp_length_m", ramp_length_m)?;
                if !(plateau_length_m.is_finite()
                    && (0.0..=road_length_m).contains(&plateau_length_m))
                {
                    return Err(bad(
                        "plateau_length_m",
                        plateau_length_m,
                        format!("in [0, length_m = {} m]", num(road_length_m)),
                    ));
                }
            }
            RoadEvent::Pothole {
                depth_m, length_m, ..
            } => {
                height("depth_m", depth_m, false)?;
                length("length_m", length_m)?;
            }
            RoadEvent::Step { height_m, .. } => height("height_m", height_m, true)?,
            RoadEvent::Cleat {
                height_m, length_m, ..
            } => {
                height("height_m", height_m, false)?;
                length("length_m", length_m)?;
            }
        }
        let at = self.at_m();
        if !(at.is_finite() && (0.0..=road_length_m).contains(&at)) {
            return Err(bad(
                "at_m",
                at,
                format!("in [0, length_m = {} m]", num(road_length_m)),
            ));
        }
        let end = at + self.extent_m();
        if end > road_length_m {
            return Err(bad(
                "at_m",
                at,
                format!(
                    "<= length_m − the {} length {} m = {} m (the {} must end on the road)",
                    self.kind(),
                    num(self.extent_m()),
                    num(road_length_m - self.extent_m()),
                    self.kind()
                ),
            ));
        }
        Ok(())
    }

    /// Adds the sampled event to a track whose node i lies at i·`dx_m`.
    pub fn add_to(&self, track: &mut [f64], dx_m: f64) {
        if track.is_empty() {
            return;
        }
        let last = track.len() - 1;
        // Only the nodes whose cells can touch the event (a step: every node from its edge on).
        let first = ((self.at_m() / dx_m).floor() as i64 - 1).max(0) as usize;
        let end = match self {
            RoadEvent::Step { .. } => last,
            _ => (((self.at_m() + self.extent_m()) / dx_m).ceil() as usize + 1).min(last),
        };
        for (i, z) in track.iter_mut().enumerate().take(end + 1).skip(first) {
            *z += self.node_value_m(i as f64 * dx_m, dx_m);
        }
    }
}

/// Checks every event of a spec (at most [`MAX_EVENTS`]).
///
/// # Errors
/// Too many events; the first invalid event ([`RoadEvent::validate`]).
pub fn validate_events(events: &[RoadEvent], road_length_m: f64, dx_m: f64) -> RoadResult<()> {
    if events.len() > MAX_EVENTS {
        return Err(RoadError::InvalidParameter {
            field: "events".into(),
            value: events.len() as f64,
            unit: "(count)",
            requirement: format!("at most {MAX_EVENTS} events"),
        });
    }
    for (i, e) in events.iter().enumerate() {
        e.validate(i, road_length_m, dx_m)?;
    }
    Ok(())
}

/// Adds every event to its tracks, in order (overlapping events add up).
pub fn add_events(events: &[RoadEvent], dx_m: f64, left_m: &mut [f64], right_m: &mut [f64]) {
    for e in events {
        if e.tracks().left() {
            e.add_to(left_m, dx_m);
        }
        if e.tracks().right() {
            e.add_to(right_m, dx_m);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sampled(e: &RoadEvent, dx: f64, n: usize) -> Vec<f64> {
        let mut z = vec![0.0; n];
        e.add_to(&mut z, dx);
        z
    }

    #[test]
    fn box_edges_keep_the_area_and_the_depth() {
        // A pothole of 0.33 m at 1.01 m on a 5 cm grid: the interpolant's area is d·L exactly
        // and interior nodes reach the full depth.
        let e = RoadEvent::Pothole {
            at_m: 1.01,
            depth_m: 0.04,
            length_m: 0.33,
            tracks: Tracks::Left,
        };
        let z = sampled(&e, 0.05, 60);
        let area: f64 = z.iter().sum::<f64>() * 0.05;
        assert!((area + 0.04 * 0.33).abs() < 1e-15, "{area}");
        assert_eq!(z.iter().cloned().fold(0.0, f64::min), -0.04);
        assert_eq!(z[19], 0.0);
        assert!((z[20] + 0.04 * 0.3).abs() < 1e-15, "{}", z[20]); // cell 0.975–1.025
        let step = RoadEvent::Step {
            at_m: 0.5,
            height_m: -0.02,
            tracks: Tracks::Both,
        };
        let z = sampled(&step, 0.1, 20);
        assert_eq!(z[4], 0.0);
        assert!((z[5] + 0.01).abs() < 1e-15); // the edge falls on node 5: half its cell
        assert_eq!(z[19], -0.02);
    }

    #[test]
    fn smooth_shapes_are_sampled_exactly() {
        let b = RoadEvent::Bump {
            at_m: 1.0,
            height_m: 0.05,
            length_m: 0.5,
            tracks: Tracks::Both,
        };
        let z = sampled(&b, 0.05, 60);
        assert!((z[25] - 0.05).abs() < 1e-15);
        assert!(z[20].abs() < 1e-18 && z[30].abs() < 1e-18);
        let t = RoadEvent::Trapezoid {
            at_m: 1.0,
            height_m: 0.075,
            ramp_length_m: 0.9,
            plateau_length_m: 2.0,
            tracks: Tracks::Both,
        };
        assert_eq!(t.extent_m(), 3.8);
        assert!((t.height_at_m(1.45) - 0.0375).abs() < 1e-15);
        assert_eq!(t.height_at_m(2.5), 0.075);
        assert!((t.height_at_m(4.35) - 0.0375).abs() < 1e-12);
        assert_eq!(t.height_at_m(4.9), 0.0);
    }

    #[test]
    fn bad_events_name_field_value_and_unit() {
        let cases = [
            (
                RoadEvent::Bump {
                    at_m: 1.0,
                    height_m: -0.05,
                    length_m: 0.5,
                    tracks: Tracks::Both,
                },
                "events[0].height_m must be in (0, 1] m, got -0.05 m",
            ),
            (
                RoadEvent::Step {
                    at_m: 1.0,
                    height_m: 0.0,
                    tracks: Tracks::Both,
                },
                "events[0].height_m must be != 0 m",
            ),
            (
                RoadEvent::Pothole {
                    at_m: 1.0,
                    depth_m: 0.05,
                    length_m: 0.06,
                    tracks: Tracks::Both,
                },
                "events[0].length_m must be in [2 × dx_m = 0.1 m, length_m = 100 m] (refine dx_m for a shorter event), got 0.06 m",
            ),
            (
                RoadEvent::Cleat {
                    at_m: 99.95,
                    height_m: 0.02,
                    length_m: 0.1,
                    tracks: Tracks::Both,
                },
                "events[0].at_m must be <= length_m − the cleat length 0.1 m = 99.9 m",
            ),
            (
                RoadEvent::Trapezoid {
                    at_m: -1.0,
                    height_m: 0.07,
                    ramp_length_m: 1.0,
                    plateau_length_m: 1.0,
                    tracks: Tracks::Both,
                },
                "events[0].at_m must be in [0, length_m = 100 m], got -1 m",
            ),
            (
                RoadEvent::Trapezoid {
                    at_m: 1.0,
                    height_m: 0.07,
                    ramp_length_m: 1.0,
                    plateau_length_m: f64::NAN,
                    tracks: Tracks::Both,
                },
                "events[0].plateau_length_m must be in [0, length_m = 100 m], got NaN m",
            ),
        ];
        for (e, needle) in cases {
            let msg = e.validate(0, 100.0, 0.05).unwrap_err().to_string();
            assert!(msg.starts_with(needle), "{msg}");
        }
    }
}
