//! Watching a drive live in Foxglove or Lichtblick: [`LiveView`] is an observer that serves each
//! step over the Foxglove WebSocket protocol ([`ridesim_record::LiveServer`]) with the same
//! topics, rates and messages as the MCAP recording, paced at real time or a chosen factor of it
//! (or as fast as the drive runs). A cancelled [`CancelToken`] stops the drive (also during a
//! pacing pause or the wait for a viewer).

use crate::CancelToken;
use crate::drive::Drive;
use crate::error::{SimError, SimResult};
use crate::record::{StepFrames, scene_inputs};
use ridesim_record::LiveServer;
use ridesim_road::TwoTrackProfile;
use ridesim_solver::{Flow, Observer, ObserverError, StepSample};
use std::time::{Duration, Instant};

/// How often a wait (pacing, [`LiveView::wait_for_viewer`]) looks at the cancel token.
const CANCEL_POLL: Duration = Duration::from_millis(20);
/// After a viewer's first subscription, the time [`LiveView::wait_for_viewer`] leaves for its
/// others (a Foxglove layout subscribes panel by panel).
const SUBSCRIBE_GRACE: Duration = Duration::from_millis(250);

/// Pacing of a live drive.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LiveSpeed {
    /// Simulated seconds per wall-clock second (1 = real time, 2 = twice as fast, 0.5 = slow
    /// motion); > 0 and finite.
    Factor(f64),
    /// As fast as the simulation runs (no pauses; a slow viewer drops the oldest messages).
    Max,
}

impl Default for LiveSpeed {
    fn default() -> Self {
        LiveSpeed::Factor(1.0)
    }
}

impl LiveSpeed {
    /// Smallest factor of real time (1000× slow motion: a simulated second in 17 wall-clock
    /// minutes).
    pub const MIN_FACTOR: f64 = 1e-3;
    /// Largest factor of real time (beyond it the pacing pauses are shorter than a viewer
    /// frame: use [`LiveSpeed::Max`]).
    pub const MAX_FACTOR: f64 = 1e3;

    /// Parses `max` or a factor in [[`Self::MIN_FACTOR`], [`Self::MAX_FACTOR`]] (`1`, `2.5`,
    /// `0.5`).
    ///
    /// # Errors
    /// Anything else, naming `option`, the value and the unit.
    pub fn parse(option: &str, text: &str) -> SimResult<LiveSpeed> {
        if text.eq_ignore_ascii_case("max") {
            return Ok(LiveSpeed::Max);
        }
        let f: f64 = text.parse().map_err(|_| {
            SimError::invalid(
                option,
                format!(
                    "must be a factor of real time > 0 (simulated s per wall-clock s, e.g. 1 or 2.5) or `max`, got {:?}",
                    crate::output::escape_control(text)
                ),
            )
        })?;
        let speed = LiveSpeed::Factor(f);
        speed.check(option)?;
        Ok(speed)
    }

    /// Checks a factor's range.
    ///
    /// # Errors
    /// A factor that is not finite or outside [[`Self::MIN_FACTOR`], [`Self::MAX_FACTOR`]],
    /// naming `option` and the value.
    pub fn check(self, option: &str) -> SimResult<()> {
        match self {
            LiveSpeed::Factor(f) if !(Self::MIN_FACTOR..=Self::MAX_FACTOR).contains(&f) => {
                Err(SimError::invalid(
                    option,
                    format!(
                        "must be a factor of real time > 0, from {} to {} (simulated s per wall-clock s; `max` for no pacing), got {}",
                        Self::MIN_FACTOR,
                        Self::MAX_FACTOR,
                        crate::output::fmt_value(f)
                    ),
                ))
            }
            _ => Ok(()),
        }
    }
}

/// Where and how to serve a drive live.
#[derive(Clone, Debug, PartialEq)]
pub struct LiveOptions {
    /// `HOST:PORT` to listen on (default [`ridesim_record::DEFAULT_LIVE_ADDR`]).
    pub addr: String,
    /// Pacing (default real time).
    pub speed: LiveSpeed,
    /// Rate of `/body` and `/wheel/*`, Hz (default [`crate::record::DEFAULT_RECORD_RATE_HZ`],
    /// as for a recording).
    pub record_rate_hz: Option<f64>,
    /// Rate of `/tf` and `/scene`, Hz (default [`crate::record::DEFAULT_SCENE_RATE_HZ`]).
    pub scene_rate_hz: Option<f64>,
}

impl Default for LiveOptions {
    fn default() -> Self {
        LiveOptions {
            addr: ridesim_record::DEFAULT_LIVE_ADDR.to_string(),
            speed: LiveSpeed::default(),
            record_rate_hz: None,
            scene_rate_hz: None,
        }
    }
}

/// Serves every step it observes to Foxglove WebSocket clients, paced by [`LiveSpeed`].
///
/// The server listens from [`LiveView::start`] on; messages sent before a client subscribes
/// are not kept for it (a live view shows what happens now; use `--mcap` for the whole drive).
pub struct LiveView {
    server: LiveServer,
    frames: StepFrames,
    speed: LiveSpeed,
    /// Wall-clock instant of simulation time 0 (set at the first step).
    started: Option<Instant>,
    cancel: Option<CancelToken>,
    stopped: bool,
    failure: Option<ridesim_record::RecordError>,
}

impl std::fmt::Debug for LiveView {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveView")
            .field("url", &self.server.url())
            .field("speed", &self.speed)
            .finish_non_exhaustive()
    }
}

impl LiveView {
    /// Starts listening for `drive` over `profile`.
    ///
    /// # Errors
    /// A bad or busy address ("cannot listen on 127.0.0.1:8765: address in use"), a rate ≤ 0 or
    /// above the simulation rate, a bad speed factor.
    pub fn start(
        options: &LiveOptions,
        drive: &Drive,
        profile: &TwoTrackProfile,
        cancel: Option<&CancelToken>,
    ) -> SimResult<LiveView> {
        options.speed.check("live_speed")?;
        let frames = StepFrames::new(drive, options.record_rate_hz, options.scene_rate_hz)?;
        let (geometry, road) = scene_inputs(drive, profile);
        let server = LiveServer::start(&options.addr, geometry, road)?;
        Ok(LiveView {
            server,
            frames,
            speed: options.speed,
            started: None,
            cancel: cancel.cloned(),
            stopped: false,
            failure: None,
        })
    }

    /// The address viewers connect to, `ws://HOST:PORT`.
    pub fn url(&self) -> &str {
        self.server.url()
    }

    /// Clients connected now.
    pub fn client_count(&self) -> usize {
        self.server.client_count()
    }

    fn cancelled(&self) -> bool {
        self.cancel.as_ref().is_some_and(CancelToken::is_cancelled)
    }

    /// Blocks until a viewer has connected and subscribed to a topic (then leaves it a quarter
    /// of a second for its other subscriptions). Returns `false` if cancelled first.
    pub fn wait_for_viewer(&self) -> bool {
        while self.server.subscription_count() == 0 {
            if self.cancelled() {
                return false;
            }
            std::thread::sleep(CANCEL_POLL);
        }
        std::thread::sleep(SUBSCRIBE_GRACE);
        !self.cancelled()
    }

    /// Whether the live view stopped the drive early (cancelled).
    pub fn stopped(&self) -> bool {
        self.stopped
    }

    /// The error that made the live view fail the drive, typed (see
    /// [`crate::McapRecording::take_failure`]).
    pub fn take_failure(&mut self) -> Option<ridesim_record::RecordError> {
        self.failure.take()
    }

    /// Sleeps until simulation time `t_s` is due on the wall clock. Returns `false` if cancelled.
    fn pace(&mut self, t_s: f64) -> bool {
        let LiveSpeed::Factor(factor) = self.speed else {
            return true;
        };
        let started = *self.started.get_or_insert_with(Instant::now);
        let due = started + Duration::from_secs_f64((t_s / factor).max(0.0));
        loop {
            let now = Instant::now();
            if now >= due {
                return true;
            }
            if self.cancelled() {
                return false;
            }
            std::thread::sleep((due - now).min(CANCEL_POLL));
        }
    }

    /// Stops the server (closes the connections).
    pub fn finish(self) {
        self.server.finish();
    }
}

impl Observer for LiveView {
    fn observe(&mut self, sample: &StepSample) -> Result<Flow, ObserverError> {
        if self.stopped || self.cancelled() {
            self.stopped = true;
            return Ok(Flow::Stop);
        }
        let step = self.frames.step(sample);
        if (step.pose.is_some() || step.signals.is_some()) && !self.pace(sample.t_s) {
            self.stopped = true;
            return Ok(Flow::Stop);
        }
        let sent = (|| {
            if let Some(pose) = &step.pose {
                self.server.write_pose(step.log_time_ns, pose)?;
            }
            if let Some((body, wheels)) = &step.signals {
                self.server.write_signals(step.log_time_ns, body, wheels)?;
            }
            Ok::<(), ridesim_record::RecordError>(())
        })();
        if let Err(e) = sent {
            let text = e.to_string();
            self.failure = Some(e);
            return Err(text.into());
        }
        Ok(Flow::Continue)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speeds_parse_or_name_the_flag_and_value() {
        assert_eq!(
            LiveSpeed::parse("live_speed", "max").unwrap(),
            LiveSpeed::Max
        );
        assert_eq!(
            LiveSpeed::parse("live_speed", "2.5").unwrap(),
            LiveSpeed::Factor(2.5)
        );
        assert_eq!(
            LiveSpeed::parse("live_speed", "1000").unwrap(),
            LiveSpeed::Factor(1000.0)
        );
        for bad in [
            "0", "-1", "inf", "NaN", "fast", "", " 2", "1e308", "1e-300", "1000.1", "0.0009",
        ] {
            let e = LiveSpeed::parse("live_speed", bad).unwrap_err().to_string();
            assert!(e.contains("live_speed") && e.contains("> 0"), "{bad}: {e}");
            assert!(e.len() < 200, "{bad}: one readable line: {e}");
        }
        let e = LiveSpeed::parse("live_speed", "1e308")
            .unwrap_err()
            .to_string();
        assert!(e.contains("got 1e308"), "{e}");
    }
}
