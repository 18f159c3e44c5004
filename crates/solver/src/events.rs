//! Event metrics: what one discrete road event (a bump, hump, pothole, step, cleat) does to the
//! car, from the per-step samples of a drive. [`EventMetrics`] is an [`Observer`] for one window
//! of road [start_m, end_m) (road coordinates, m from the start of the profile); it keeps a few
//! numbers per wheel and for the body and stores no history. [`EventSummary`] is its
//! serde-serialisable result (the `events` section of a drive summary).
//!
//! Definitions (docs/events.md):
//! - a wheel is *in the window* while its own road position s_w lies in [start_m, end_m);
//!   s_w = `wheel_at_start_m[w]` + the sample's `distance_m`;
//! - **minimum tire load** [N]: the smallest total tire load of the wheel in its window;
//! - **flight**: a maximal run of consecutive samples of the wheel without contact; its
//!   duration is the run's length × dt (the first airborne sample to the first sample in
//!   contact again; resolution dt). **Longest airborne** [s] is the longest flight, **first
//!   airborne** [s] the first one (the lift-off the event causes, before any bounce);
//! - **time to regain contact** [s]: from the first airborne sample of the first flight in the
//!   window to the first sample in contact after the last flight (to the end of the window,
//!   with `contact_regained` false, if the wheel is still airborne there); `None` without a
//!   flight;
//! - **peak compression / extension** [m]: the largest suspension compression (wheel − body
//!   corner) and extension (body corner − wheel), both from static equilibrium and ≥ 0;
//! - **body** (heave at the CG, where the drive statistics take comfort): while any wheel is in
//!   its window (from the first wheel reaching start_m to the last leaving end_m), the peak
//!   |heave acceleration|, the peak |Wk-weighted heave acceleration| (ISO 2631-1 Wk, the
//!   digital [`WkFilter`] runs from step 0 so its transient has settled) and the vibration dose
//!   values VDV = (∫ a⁴ dt)^¼ of the weighted (ISO 2631-1:1997 §6.3.2) and the unweighted
//!   acceleration, with the extreme and the last heave.

use crate::comfort::WkFilter;
use crate::sample::{Flow, Observer, ObserverError, StepSample};
use ridesim_model::{Corners, Wheel};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A stretch of road [start_m, end_m) whose effect is measured, m from the start of the
/// profile.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EventWindow {
    /// Start of the window (e.g. the event's leading edge), m.
    pub start_m: f64,
    /// End of the window (exclusive), m: the event's end plus room for the response to settle.
    pub end_m: f64,
}

/// What an event did to one wheel.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EventWheelMetrics {
    /// Time the wheel spent in its window, s (samples × dt).
    pub duration_s: f64,
    /// Static tire load, N.
    pub static_load_n: f64,
    /// Minimum total tire load in the window, N (the static load if the wheel never reached
    /// the window).
    pub min_tire_load_n: f64,
    /// Number of flights (lift-offs) in the window.
    pub lift_offs: u64,
    /// Longest flight, s (0 without one).
    pub longest_airborne_s: f64,
    /// The first flight, s (0 without one): the lift-off the event itself causes, before any
    /// bounce.
    pub first_airborne_s: f64,
    /// From the first lift-off to the last regained contact, s (`None` without a lift-off).
    pub time_to_regain_contact_s: Option<f64>,
    /// Whether the wheel was in contact again at the end of the window (true without a
    /// lift-off).
    pub contact_regained: bool,
    /// Peak suspension compression from static (wheel − body corner), m (≥ 0).
    pub peak_compression_m: f64,
    /// Peak suspension extension from static (body corner − wheel), m (≥ 0).
    pub peak_extension_m: f64,
    /// Suspension travel (body corner − wheel) at the wheel's last sample in the window, m.
    pub final_suspension_travel_m: f64,
    /// Time the bump stop was in contact (force > 0) in the window, s (0 without a bump stop).
    pub bump_stop_contact_s: f64,
    /// Peak bump-stop force in the window, N.
    pub bump_stop_peak_force_n: f64,
    /// Time the rebound stop was in contact in the window, s.
    pub rebound_stop_contact_s: f64,
    /// Peak rebound-stop force in the window, N.
    pub rebound_stop_peak_force_n: f64,
}

/// What an event did to the body (heave at the CG).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EventBodyMetrics {
    /// Time during which any wheel was in its window, s.
    pub duration_s: f64,
    /// Peak |heave acceleration|, m/s².
    pub peak_heave_acc_m_s2: f64,
    /// Peak |ISO 2631-1 Wk-weighted heave acceleration|, m/s².
    pub peak_heave_acc_wk_m_s2: f64,
    /// Vibration dose value of the Wk-weighted heave acceleration, (∫ a_w⁴ dt)^¼, m/s^1.75.
    pub vdv_m_s1_75: f64,
    /// VDV of the unweighted heave acceleration, m/s^1.75.
    pub vdv_unweighted_m_s1_75: f64,
    /// Highest body heave in the window, m (from static equilibrium).
    pub max_heave_m: f64,
    /// Lowest body heave in the window, m.
    pub min_heave_m: f64,
    /// Body heave at the last sample of the window, m.
    pub final_heave_m: f64,
}

/// The metrics of one event window.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EventSummary {
    /// The road window measured.
    pub window: EventWindow,
    /// Per wheel, keyed `fl`, `fr`, `rl`, `rr`.
    pub wheels: BTreeMap<String, EventWheelMetrics>,
    /// The body.
    pub body: EventBodyMetrics,
}

impl EventSummary {
    /// The metrics of one wheel.
    pub fn wheel(&self, w: Wheel) -> &EventWheelMetrics {
        &self.wheels[w.key()]
    }
}

#[derive(Clone, Copy, Debug)]
struct WheelAcc {
    samples: u64,
    min_load: f64,
    flights: u64,
    /// Length of the flight in progress, samples.
    run: u64,
    longest: u64,
    /// Length of the first flight, samples (0 until it ends).
    first: u64,
    /// Step of the first airborne sample of the first flight.
    first_off: Option<u64>,
    /// Step of the first in-contact sample after the last finished flight.
    last_on: Option<u64>,
    /// Last step seen in the window.
    last_step: u64,
    compression: f64,
    extension: f64,
    final_travel: f64,
    bump_samples: u64,
    bump_peak: f64,
    rebound_samples: u64,
    rebound_peak: f64,
}

impl Default for WheelAcc {
    fn default() -> Self {
        WheelAcc {
            samples: 0,
            min_load: f64::INFINITY,
            flights: 0,
            run: 0,
            longest: 0,
            first: 0,
            first_off: None,
            last_on: None,
            last_step: 0,
            compression: 0.0,
            extension: 0.0,
            final_travel: 0.0,
            bump_samples: 0,
            bump_peak: 0.0,
            rebound_samples: 0,
            rebound_peak: 0.0,
        }
    }
}

#[derive(Clone, Copy, Debug)]
struct BodyAcc {
    samples: u64,
    peak: f64,
    peak_wk: f64,
    a4: f64,
    wk4: f64,
    max_heave: f64,
    min_heave: f64,
    final_heave: f64,
}

/// An [`Observer`] measuring one event window (see the module documentation for the
/// definitions).
#[derive(Clone, Debug)]
pub struct EventMetrics {
    dt_s: f64,
    window: EventWindow,
    static_load_n: Corners<f64>,
    wheel_at_start_m: Corners<f64>,
    wk: WkFilter,
    wheels: Corners<WheelAcc>,
    body: BodyAcc,
}

impl EventMetrics {
    /// Metrics of `window` for a drive with time step `dt_s`; `wheel_at_start_m[w]` is the road
    /// position of wheel w at step 0 (distance 0): the rear axle's start position, plus the
    /// wheelbase for the front wheels.
    pub fn new(
        dt_s: f64,
        window: EventWindow,
        static_load_n: Corners<f64>,
        wheel_at_start_m: Corners<f64>,
    ) -> Self {
        EventMetrics {
            dt_s,
            window,
            static_load_n,
            wheel_at_start_m,
            wk: WkFilter::new(dt_s),
            wheels: Corners([WheelAcc::default(); 4]),
            body: BodyAcc {
                samples: 0,
                peak: 0.0,
                peak_wk: 0.0,
                a4: 0.0,
                wk4: 0.0,
                max_heave: f64::NEG_INFINITY,
                min_heave: f64::INFINITY,
                final_heave: 0.0,
            },
        }
    }

    /// The window measured.
    pub fn window(&self) -> EventWindow {
        self.window
    }

    /// The metrics of what has been observed.
    pub fn summary(&self) -> EventSummary {
        let dt = self.dt_s;
        let wheels = Wheel::ALL
            .iter()
            .map(|&w| {
                let a = &self.wheels[w];
                let st = self.static_load_n[w];
                let airborne_at_end = a.run > 0;
                let longest = a.longest.max(a.run);
                let first = if a.flights == 1 && a.run > 0 {
                    a.run
                } else {
                    a.first
                };
                let regain = a.first_off.map(|off| {
                    let on = if airborne_at_end {
                        a.last_step + 1
                    } else {
                        a.last_on.unwrap_or(a.last_step + 1)
                    };
                    on.saturating_sub(off) as f64 * dt
                });
                (
                    w.key().to_string(),
                    EventWheelMetrics {
                        duration_s: a.samples as f64 * dt,
                        static_load_n: st,
                        min_tire_load_n: if a.samples > 0 { a.min_load } else { st },
                        lift_offs: a.flights,
                        longest_airborne_s: longest as f64 * dt,
                        first_airborne_s: first as f64 * dt,
                        time_to_regain_contact_s: regain,
                        contact_regained: !airborne_at_end,
                        peak_compression_m: a.compression,
                        peak_extension_m: a.extension,
                        final_suspension_travel_m: a.final_travel,
                        bump_stop_contact_s: a.bump_samples as f64 * dt,
                        bump_stop_peak_force_n: a.bump_peak,
                        rebound_stop_contact_s: a.rebound_samples as f64 * dt,
                        rebound_stop_peak_force_n: a.rebound_peak,
                    },
                )
            })
            .collect();
        let b = &self.body;
        let seen = b.samples > 0;
        EventSummary {
            window: self.window,
            wheels,
            body: EventBodyMetrics {
                duration_s: b.samples as f64 * dt,
                peak_heave_acc_m_s2: b.peak,
                peak_heave_acc_wk_m_s2: b.peak_wk,
                vdv_m_s1_75: (b.wk4 * dt).powf(0.25),
                vdv_unweighted_m_s1_75: (b.a4 * dt).powf(0.25),
                max_heave_m: if seen { b.max_heave } else { 0.0 },
                min_heave_m: if seen { b.min_heave } else { 0.0 },
                final_heave_m: b.final_heave,
            },
        }
    }
}

impl Observer for EventMetrics {
    fn observe(&mut self, s: &StepSample) -> Result<Flow, ObserverError> {
        let aw = self.wk.filter(s.body.heave_acc_m_per_s2);
        let (start, end) = (self.window.start_m, self.window.end_m);
        let mut any = false;
        for w in Wheel::ALL {
            let pos = self.wheel_at_start_m[w] + s.distance_m;
            if !(pos >= start && pos < end) {
                continue;
            }
            any = true;
            let ws = &s.wheels[w];
            let a = &mut self.wheels[w];
            a.samples += 1;
            a.last_step = s.step;
            a.min_load = a.min_load.min(ws.tire_load_n);
            if ws.in_contact {
                if a.run > 0 {
                    a.longest = a.longest.max(a.run);
                    if a.flights == 1 {
                        a.first = a.run;
                    }
                    a.run = 0;
                    a.last_on = Some(s.step);
                }
            } else {
                if a.run == 0 {
                    a.flights += 1;
                    a.first_off.get_or_insert(s.step);
                }
                a.run += 1;
            }
            let travel = ws.suspension_travel_m;
            a.compression = a.compression.max(-travel);
            a.extension = a.extension.max(travel);
            a.final_travel = travel;
            if ws.bump_stop_force_n > 0.0 {
                a.bump_samples += 1;
                a.bump_peak = a.bump_peak.max(ws.bump_stop_force_n);
            }
            if ws.rebound_stop_force_n > 0.0 {
                a.rebound_samples += 1;
                a.rebound_peak = a.rebound_peak.max(ws.rebound_stop_force_n);
            }
        }
        if any {
            let b = &mut self.body;
            let acc = s.body.heave_acc_m_per_s2;
            b.samples += 1;
            b.peak = b.peak.max(acc.abs());
            b.peak_wk = b.peak_wk.max(aw.abs());
            b.a4 += acc.powi(4);
            b.wk4 += aw.powi(4);
            b.max_heave = b.max_heave.max(s.body.heave_m);
            b.min_heave = b.min_heave.min(s.body.heave_m);
            b.final_heave = s.body.heave_m;
        }
        Ok(Flow::Continue)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::comfort::wk_magnitude;
    use std::f64::consts::PI;

    /// Feeds `steps` samples of heave acceleration `acc(t)` with every wheel inside the window.
    fn body_only(dt: f64, steps: u64, acc: impl Fn(f64) -> f64) -> EventSummary {
        let mut m = EventMetrics::new(
            dt,
            EventWindow {
                start_m: 0.0,
                end_m: f64::INFINITY,
            },
            Corners([1.0; 4]),
            Corners([0.0; 4]),
        );
        for k in 0..steps {
            let t = k as f64 * dt;
            let mut s = StepSample {
                step: k,
                t_s: t,
                ..Default::default()
            };
            s.body.heave_acc_m_per_s2 = acc(t);
            for w in Wheel::ALL {
                s.wheels[w].in_contact = true;
                s.wheels[w].tire_load_n = 1.0;
            }
            m.observe(&s).unwrap();
        }
        m.summary()
    }

    #[test]
    fn vdv_of_a_sine_matches_its_closed_form() {
        // a = A·sin(2πft) over T: ∫a⁴dt = 3A⁴T/8, so VDV = A·(3T/8)^¼; weighted, the steady
        // sine is scaled by |Wk(f)| (the filter's start-up transient is a small part of 60 s).
        // Measured: unweighted within 1e-13, weighted 0.03 % below |Wk(5 Hz)|·A·(3T/8)^¼.
        let (a, f, dt, t) = (2.0, 5.0, 1e-3, 60.0);
        let steps = (t / dt) as u64;
        let r = body_only(dt, steps, |x| a * (2.0 * PI * f * x).sin());
        let closed = a * (3.0 * t / 8.0).powf(0.25);
        let un = r.body.vdv_unweighted_m_s1_75;
        assert!((un / closed - 1.0).abs() < 1e-3, "{un} vs {closed}");
        let wk = wk_magnitude(f);
        let weighted = r.body.vdv_m_s1_75;
        assert!(
            (weighted / (wk * closed) - 1.0).abs() < 2e-3,
            "{weighted} vs {}",
            wk * closed
        );
        assert!((r.body.peak_heave_acc_m_s2 - a).abs() < 1e-3);
        // The weighted peak includes the filter's start-up transient (the sine starts with its
        // full slope): 3 % above the steady |Wk|·A.
        let peak = r.body.peak_heave_acc_wk_m_s2 / (wk * a);
        assert!((0.99..1.05).contains(&peak), "{peak}");
        assert!((r.body.duration_s - t).abs() < 1e-9);
    }

    #[test]
    fn flights_are_counted_from_lift_off_to_regained_contact() {
        let mut m = EventMetrics::new(
            0.01,
            EventWindow {
                start_m: 1.0,
                end_m: 2.0,
            },
            Corners([1000.0; 4]),
            Corners([0.0; 4]),
        );
        // Distance 0.01 m per step; in the window from step 100 to 199. FL airborne at steps
        // 120–124 and 150–152 (and at step 50, outside the window).
        for k in 0..300u64 {
            let mut s = StepSample {
                step: k,
                distance_m: k as f64 * 0.01,
                ..Default::default()
            };
            for w in Wheel::ALL {
                let off = w == Wheel::FL
                    && (k == 50 || (120..125).contains(&k) || (150..153).contains(&k));
                s.wheels[w].in_contact = !off;
                s.wheels[w].tire_load_n = if off { 0.0 } else { 1000.0 - k as f64 };
                s.wheels[w].suspension_travel_m = if k == 130 { -0.02 } else { 0.01 };
            }
            m.observe(&s).unwrap();
        }
        let r = m.summary();
        let fl = r.wheel(Wheel::FL);
        assert_eq!(fl.lift_offs, 2);
        assert!((fl.longest_airborne_s - 0.05).abs() < 1e-12);
        assert!((fl.first_airborne_s - 0.05).abs() < 1e-12);
        // First airborne sample 120, first in contact after the last flight 153.
        assert!((fl.time_to_regain_contact_s.unwrap() - 0.33).abs() < 1e-12);
        assert!(fl.contact_regained);
        assert_eq!(fl.min_tire_load_n, 0.0);
        assert!((fl.duration_s - 1.0).abs() < 1e-9);
        let fr = r.wheel(Wheel::FR);
        assert_eq!((fr.lift_offs, fr.time_to_regain_contact_s), (0, None));
        assert_eq!(fr.min_tire_load_n, 1000.0 - 199.0);
        assert_eq!((fr.peak_compression_m, fr.peak_extension_m), (0.02, 0.01));
    }
}
