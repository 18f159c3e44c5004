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

/// Checks every event of a spec (at most [`MAX_EVENTS`]), then what they add up to where they
/// overlap: on each track, the summed height the events add at every node of the road's grid
/// (the values [`add_events`] adds) must stay within ±[`MAX_EVENT_HEIGHT_M`], as one event's
/// must (100 overlapping 5 cm potholes are a 5 m hole, not a road).
///
/// # Errors
/// Too many events; the first invalid event ([`RoadEvent::validate`]); a summed height beyond
/// ±[`MAX_EVENT_HEIGHT_M`], naming the track, the position, the sum and the events that overlap
/// there.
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
    // The nodes of the grid: as `RoadSpec::samples` counts them.
    let nodes = (road_length_m / dx_m - 1e-9).ceil().max(1.0) as usize + 1;
    for (side, on) in [
        ("left", Tracks::left as fn(Tracks) -> bool),
        ("right", Tracks::right),
    ] {
        let Some(peak) = summed_peak(events, dx_m, nodes, on) else {
            continue;
        };
        if peak.sum_m.abs() > MAX_EVENT_HEIGHT_M + SUM_TOLERANCE_M {
            // Rounded to 1 nm for the message, as `TwoTrackProfile::s_m`.
            let s_m = (peak.node as f64 * dx_m * 1e9).round() / 1e9;
            let mut names: Vec<String> = peak
                .overlapping
                .iter()
                .take(4)
                .map(|i| format!("events[{i}]"))
                .collect();
            if peak.overlapping.len() > 4 {
                names.push("…".into());
            }
            return Err(RoadError::InvalidParameter {
                field: format!(
                    "events summed on the {side} track at s = {} m ({}: {} events overlap there)",
                    num(s_m),
                    names.join(", "),
                    peak.overlapping.len()
                ),
                value: (peak.sum_m * 1e9).round() / 1e9,
                unit: "m",
                requirement: format!("within ±{MAX_EVENT_HEIGHT_M} m, as one event"),
            });
        }
    }
    Ok(())
}

/// Rounding allowed on a summed event height, m (twenty 5 cm potholes sum to 1 m + 1 ulp).
const SUM_TOLERANCE_M: f64 = 1e-9;

/// Where the events of one track add up to the most (in magnitude).
struct SummedPeak {
    /// The node, i (at s = i·Δx).
    node: usize,
    /// The summed height there, m.
    sum_m: f64,
    /// The events (indices into the spec's array) that add a height there.
    overlapping: Vec<usize>,
}

/// The node of a grid of `nodes` nodes `dx_m` apart where the events on a track (`on`) add up to
/// the largest magnitude, `None` without events there. A sweep over the nodes the events touch,
/// in their order along the road: a node costs one evaluation per event whose cells touch it,
/// as in [`add_events`], but a step costs only its edge (its full height after it is a level
/// carried on), and the nodes that no event touches cost nothing.
fn summed_peak(
    events: &[RoadEvent],
    dx_m: f64,
    nodes: usize,
    on: fn(Tracks) -> bool,
) -> Option<SummedPeak> {
    let last = nodes.checked_sub(1)?;
    // (first node, last node, event index): the nodes where the event's value may vary, as in
    // `RoadEvent::add_to`; a step keeps its full height after its last node.
    let mut spans: Vec<(usize, usize, usize)> = events
        .iter()
        .enumerate()
        .filter(|(_, e)| on(e.tracks()))
        .map(|(i, e)| {
            let first = ((e.at_m() / dx_m).floor() as i64 - 1).max(0) as usize;
            let end = match e {
                RoadEvent::Step { at_m, .. } => (at_m / dx_m).ceil() as usize + 1,
                _ => ((e.at_m() + e.extent_m()) / dx_m).ceil() as usize + 1,
            };
            (first.min(last), end.min(last), i)
        })
        .collect();
    if spans.is_empty() {
        return None;
    }
    spans.sort_unstable();
    let mut best: Option<(usize, f64)> = None;
    let mut keep = |node: usize, sum: f64| {
        if best.is_none_or(|(_, b)| sum.abs() > b.abs()) {
            best = Some((node, sum));
        }
    };
    // Steps passed (their full heights) and the spans the sweep is in.
    let mut level = 0.0;
    let mut active: Vec<(usize, usize, usize)> = Vec::new();
    let (mut next, mut node) = (0, 0);
    while node <= last {
        if active.is_empty() {
            // No event varies here: the level of the steps passed, up to the next span.
            match spans.get(next) {
                Some(&(first, ..)) if first > node => {
                    keep(node, level);
                    node = first;
                }
                Some(_) => {}
                None => {
                    keep(node, level);
                    break;
                }
            }
        }
        while let Some(&span) = spans.get(next).filter(|s| s.0 <= node) {
            active.push(span);
            next += 1;
        }
        let s_m = node as f64 * dx_m;
        let sum = level
            + active
                .iter()
                .map(|&(.., i)| events[i].node_value_m(s_m, dx_m))
                .sum::<f64>();
        keep(node, sum);
        active.retain(|&(_, end, i)| {
            if end > node {
                return true;
            }
            if let RoadEvent::Step { height_m, .. } = events[i] {
                level += height_m;
            }
            false
        });
        node += 1;
    }
    let (node, sum_m) = best?;
    let s_m = node as f64 * dx_m;
    let overlapping = events
        .iter()
        .enumerate()
        .filter(|(_, e)| on(e.tracks()) && e.node_value_m(s_m, dx_m) != 0.0)
        .map(|(i, _)| i)
        .collect();
    Some(SummedPeak {
        node,
        sum_m,
        overlapping,
    })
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

    fn pothole(at_m: f64, depth_m: f64, tracks: Tracks) -> RoadEvent {
        RoadEvent::Pothole {
            at_m,
            depth_m,
            length_m: 0.5,
            tracks,
        }
    }

    #[test]
    fn overlapping_events_are_summed_against_the_height_limit() {
        // 100 overlapping 5 cm potholes: a 5 m hole, refused with the sum, where, and who.
        let many: Vec<RoadEvent> = (0..100)
            .map(|i| pothole(10.0 + 0.001 * i as f64, 0.05, Tracks::Both))
            .collect();
        let e = validate_events(&many, 100.0, 0.05).unwrap_err().to_string();
        assert!(
            e.starts_with("events summed on the left track at s = 10.")
                && e.contains(
                    "(events[0], events[1], events[2], events[3], …: 100 events overlap there)"
                )
                && e.ends_with("must be within ±1 m, as one event, got -5 m"),
            "{e}"
        );
        assert!(!e.contains('\n'));
        // Twenty of them reach the limit, to rounding, and are accepted; on alternate tracks
        // forty are.
        assert!(validate_events(&many[..20], 100.0, 0.05).is_ok());
        assert!(validate_events(&many[..21], 100.0, 0.05).is_err());
        let alternate: Vec<RoadEvent> = (0..40)
            .map(|i| {
                let tracks = if i % 2 == 0 {
                    Tracks::Left
                } else {
                    Tracks::Right
                };
                pothole(10.0, 0.05, tracks)
            })
            .collect();
        assert!(validate_events(&alternate, 100.0, 0.05).is_ok());
        let e = validate_events(
            &[alternate.clone(), vec![pothole(10.2, 0.1, Tracks::Right)]].concat(),
            100.0,
            0.05,
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("on the right track at s = 10.25 m")
                && e.contains("21 events overlap there")
                && e.ends_with("got -1.1 m"),
            "{e}"
        );
    }

    #[test]
    fn the_summed_height_is_what_the_grid_carries() {
        let ok = |events: &[RoadEvent]| validate_events(events, 100.0, 0.05);
        let cleat = |at_m: f64, height_m: f64| RoadEvent::Cleat {
            at_m,
            height_m,
            length_m: 1.0,
            tracks: Tracks::Both,
        };
        let step = |at_m: f64, height_m: f64| RoadEvent::Step {
            at_m,
            height_m,
            tracks: Tracks::Both,
        };
        let bump = |at_m: f64| RoadEvent::Bump {
            at_m,
            height_m: 0.6,
            length_m: 1.0,
            tracks: Tracks::Both,
        };
        // Boxes that abut (also off the grid), or that cancel, never add up.
        assert!(ok(&[cleat(1.0, 0.6), cleat(2.0, 0.6)]).is_ok());
        assert!(ok(&[cleat(1.013, 0.6), cleat(2.013, 0.6)]).is_ok());
        assert!(ok(&[cleat(1.0, 0.9), pothole(1.2, 0.9, Tracks::Both)]).is_ok());
        // Less than a cell of overlap is averaged away on the grid; more adds up.
        assert!(ok(&[cleat(1.0, 0.6), cleat(1.96, 0.6)]).is_ok());
        assert!(ok(&[cleat(1.0, 0.6), cleat(1.9, 0.6)]).is_err());
        // Steps keep their height to the end of the road: two 0.6 m steps up are 1.2 m from
        // the second on; a step back down in between keeps them apart.
        let e = ok(&[step(5.0, 0.6), step(50.0, 0.6)])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("at s = 50.05 m (events[0], events[1]: 2 events overlap there)")
                && e.ends_with("got 1.2 m"),
            "{e}"
        );
        assert!(ok(&[step(5.0, 0.6), step(20.0, -0.6), step(50.0, 0.6)]).is_ok());
        assert!(ok(&[step(5.0, -0.8), pothole(60.0, 0.5, Tracks::Left)]).is_err());
        assert!(ok(&[step(5.0, 0.8), pothole(60.0, 0.5, Tracks::Left)]).is_ok());
        // Smooth shapes: the sum between two peaks is found where it is largest.
        assert!(ok(&[bump(1.0), bump(1.9)]).is_ok());
        let e = ok(&[bump(1.0), bump(1.1)]).unwrap_err().to_string();
        assert!(e.contains("at s = 1.55 m") && e.contains("got 1.17"), "{e}");
        // A thousand steps on a road of 2 · 10^7 nodes: only their edges are looked at.
        let stairs: Vec<RoadEvent> = (0..1000)
            .map(|i| step(1.0 + i as f64, if i % 2 == 0 { 0.9 } else { -0.9 }))
            .collect();
        assert!(validate_events(&stairs, 1e6, 0.05).is_ok());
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
