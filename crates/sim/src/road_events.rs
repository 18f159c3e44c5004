//! The road events of a drive: one measurement window per event of a generated road's spec,
//! the [`EventMetrics`] observers that fill them, the `events` section of the summary JSON
//! ([`EventReport`]) and its lines in the `ridesim drive` table. A road without events (every
//! random road, every CSV or OpenCRG profile) has none of this: its outputs are unchanged.
//!
//! Window of event i (road coordinates, m): from its leading edge `at_m` to its end plus
//! [`EVENT_AFTER_S`] of driving (the response's decay), cut at the next event's leading edge
//! and at the end of the road. Metrics are taken over every sample in the window, settling
//! time included (docs/events.md).

use ridesim_model::{Axle, Corners, Wheel};
use ridesim_road::{RoadEvent, RoadSpec, Tracks};
use ridesim_solver::StepSample;
use ridesim_solver::{EventMetrics, EventSummary, EventWindow, Flow, Observer, ObserverError};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

/// How long after the end of an event its window goes on, s of driving (unless the next event
/// starts first).
pub const EVENT_AFTER_S: f64 = 2.0;

/// What one road event did: the event as specified and its metrics.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EventReport {
    /// Its place in the spec's `events` array.
    pub index: usize,
    /// The event as in the road JSON.
    pub event: RoadEvent,
    /// The metrics of its window.
    #[serde(flatten)]
    pub metrics: EventSummary,
}

/// The measurement windows of a spec's events at `speed_m_per_s`, in the order of the spec.
pub fn event_windows(spec: &RoadSpec, speed_m_per_s: f64) -> Vec<EventWindow> {
    let mut starts: Vec<f64> = spec.events.iter().map(RoadEvent::at_m).collect();
    starts.sort_by(f64::total_cmp);
    spec.events
        .iter()
        .map(|e| {
            let at = e.at_m();
            let next = starts
                .iter()
                .copied()
                .find(|&s| s > at)
                .unwrap_or(f64::INFINITY);
            let end = (at + e.extent_m() + speed_m_per_s * EVENT_AFTER_S)
                .min(next)
                .min(spec.length_m);
            EventWindow {
                start_m: at,
                end_m: end.max(at),
            }
        })
        .collect()
}

/// The event observers of one drive (none for a road without events).
#[derive(Clone, Debug, Default)]
pub struct EventObservers {
    events: Vec<(usize, RoadEvent, EventMetrics)>,
}

impl EventObservers {
    /// Observers for every event of `spec` (`None`: a profile, no events), for a drive whose
    /// rear axle starts at `start_m` with `wheelbase_m`, at `speed_m_per_s`, time step `dt_s`.
    pub fn new(
        spec: Option<&RoadSpec>,
        start_m: f64,
        wheelbase_m: f64,
        speed_m_per_s: f64,
        dt_s: f64,
        static_load_n: Corners<f64>,
    ) -> Self {
        let Some(spec) = spec else {
            return EventObservers::default();
        };
        let at_start = Corners::from_fn(|w: Wheel| match w.axle() {
            Axle::Front => start_m + wheelbase_m,
            Axle::Rear => start_m,
        });
        let events = spec
            .events
            .iter()
            .zip(event_windows(spec, speed_m_per_s))
            .enumerate()
            .map(|(i, (e, window))| {
                (
                    i,
                    *e,
                    EventMetrics::new(dt_s, window, static_load_n, at_start),
                )
            })
            .collect();
        EventObservers { events }
    }

    /// The reports, in the order of the spec's events.
    pub fn reports(&self) -> Vec<EventReport> {
        self.events
            .iter()
            .map(|(i, e, m)| EventReport {
                index: *i,
                event: *e,
                metrics: m.summary(),
            })
            .collect()
    }
}

impl Observer for EventObservers {
    #[inline]
    fn observe(&mut self, s: &StepSample) -> Result<Flow, ObserverError> {
        for (_, _, m) in &mut self.events {
            m.observe(s)?;
        }
        Ok(Flow::Continue)
    }

    fn sample_every(&self) -> u64 {
        if self.events.is_empty() { 0 } else { 1 }
    }
}

/// One line describing an event, e.g. `bump 50 mm × 0.6 m at 150 m (both tracks)`.
pub fn describe_event(e: &RoadEvent) -> String {
    let mm = |m: f64| format!("{:.0} mm", m * 1e3);
    let shape = match *e {
        RoadEvent::Bump {
            height_m, length_m, ..
        } => format!("bump {} × {length_m} m", mm(height_m)),
        RoadEvent::Trapezoid {
            height_m,
            ramp_length_m,
            plateau_length_m,
            ..
        } => format!(
            "trapezoid hump {}, ramps {ramp_length_m} m, plateau {plateau_length_m} m",
            mm(height_m)
        ),
        RoadEvent::Pothole {
            depth_m, length_m, ..
        } => format!("pothole {} deep × {length_m} m", mm(depth_m)),
        RoadEvent::Step { height_m, .. } => format!("step {:+.0} mm", height_m * 1e3),
        RoadEvent::Cleat {
            height_m, length_m, ..
        } => format!("cleat {} × {length_m} m", mm(height_m)),
    };
    let tracks = match e.tracks() {
        Tracks::Both => "both tracks",
        Tracks::Left => "left track",
        Tracks::Right => "right track",
    };
    format!("{shape} at {} m ({tracks})", e.at_m())
}

/// The lines of the `ridesim drive` table for the events (empty without events). With
/// `spectral` it says that the spectral expectation covers the random part only; with `stops`
/// (a vehicle with nonlinear suspension elements) each wheel also shows its bump- and
/// rebound-stop contact time and peak force.
pub fn events_table(reports: &[EventReport], spectral: bool, stops: bool) -> String {
    let mut s = String::new();
    if reports.is_empty() {
        return s;
    }
    if spectral {
        s.push_str("(spectral: the random part of the road only; its road events are deterministic and not in it)\n");
    }
    for r in reports {
        let m = &r.metrics;
        let _ = writeln!(
            s,
            "event {}: {} — window {:.1}–{:.1} m",
            r.index,
            describe_event(&r.event),
            m.window.start_m,
            m.window.end_m
        );
        s.push_str("wheel      min N  lift-offs  longest air s  regain s  compr mm  ext mm");
        s.push_str(if stops {
            "  bump s  bump max N   reb s  reb max N\n"
        } else {
            "\n"
        });
        for w in Wheel::ALL {
            let x = m.wheel(w);
            let _ = write!(
                s,
                "{:<5} {:>10.1} {:>10} {:>14.4} {:>9} {:>9.2} {:>7.2}",
                w.key(),
                x.min_tire_load_n,
                x.lift_offs,
                x.longest_airborne_s,
                x.time_to_regain_contact_s
                    .map_or("-".into(), |t| format!("{t:.4}")),
                x.peak_compression_m * 1e3,
                x.peak_extension_m * 1e3
            );
            if stops {
                let _ = write!(
                    s,
                    " {:>7.3} {:>10.0} {:>7.3} {:>10.0}",
                    x.bump_stop_contact_s,
                    x.bump_stop_peak_force_n,
                    x.rebound_stop_contact_s,
                    x.rebound_stop_peak_force_n
                );
            }
            s.push('\n');
        }
        let b = &m.body;
        let _ = writeln!(
            s,
            "  body: peak heave acc {:.3} m/s², peak Wk {:.3} m/s², VDV (Wk) {:.4} m/s^1.75, heave {:+.1}…{:+.1} mm",
            b.peak_heave_acc_m_s2,
            b.peak_heave_acc_wk_m_s2,
            b.vdv_m_s1_75,
            b.min_heave_m * 1e3,
            b.max_heave_m * 1e3
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_end_at_the_next_event_or_after_the_response() {
        let spec = RoadSpec::from_json(
            r#"{"class": "smooth", "length_m": 300, "events": [
                {"type": "bump", "at_m": 150, "height_m": 0.05, "length_m": 0.6},
                {"type": "step", "at_m": 100, "height_m": 0.02},
                {"type": "cleat", "at_m": 280, "height_m": 0.02, "length_m": 0.2}]}"#,
            "t",
        )
        .unwrap();
        let w = event_windows(&spec, 20.0);
        assert_eq!(w[0].start_m, 150.0);
        assert!((w[0].end_m - 190.6).abs() < 1e-9, "{:?}", w[0]);
        assert_eq!((w[1].start_m, w[1].end_m), (100.0, 140.0));
        assert_eq!(w[2].end_m, 300.0);
        assert!(describe_event(&spec.events[0]).starts_with("bump 50 mm × 0.6 m at 150 m"));
    }
}
