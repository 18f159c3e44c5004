//! Live view: [`LiveServer`] serves a drive over the Foxglove WebSocket protocol with the
//! official Foxglove SDK (crate `foxglove`), so that Foxglove or Lichtblick can watch it while it
//! runs (*Open connection → Foxglove WebSocket → `ws://HOST:PORT`*).
//!
//! The topics, schemas and message bytes are those of the MCAP file: both sinks take their
//! messages from one [`MessageEncoder`]. Log times are the file's too (1 s + simulation time),
//! and the server advertises the `time` capability and broadcasts that clock with every `/tf`,
//! so the viewer's clock follows the simulation rather than the wall clock.
//!
//! Pacing (real time or faster) is the caller's business: this server sends each message when it
//! is given one. A client that subscribes to `/scene` gets the car and road window at the next
//! `/tf` (the encoder re-sends it), so a viewer that connects mid-drive still sees the car.

use crate::cdr::SignalEncoding;
use crate::encoder::{MessageEncoder, Topic};
use crate::error::{RecordError, RecordResult};
use crate::frames::{BodyFrame, PoseFrame, RoadSurface, VehicleGeometry, WheelFrame};
use crate::schemas::TOPIC_SCENE;
use foxglove::websocket::{Capability, ChannelView, Client, ServerListener};
use foxglove::{
    Context, FoxgloveError, PartialMetadata, RawChannel, Schema, WebSocketServerHandle,
};
use ridesim_model::Corners;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Duration;

/// The default live-view address: the Foxglove SDK's default, loopback only.
pub const DEFAULT_LIVE_ADDR: &str = "127.0.0.1:8765";

/// Messages queued per client before the oldest are dropped (a slow viewer loses messages, it
/// never slows the drive): about 1.5 s of a default drive (1 kHz signals, 50 Hz 3D topics).
const MESSAGE_BACKLOG: usize = 8192;

/// How long [`LiveServer::finish`] waits for the server's tasks to end.
const SHUTDOWN_WAIT: Duration = Duration::from_secs(3);

/// Splits `HOST:PORT` (`127.0.0.1:8765`, `localhost:8765`, `[::1]:8765`, `0.0.0.0:8765`).
///
/// # Errors
/// [`RecordError::LiveAddress`] naming the address and what is wrong with it.
pub fn parse_live_addr(addr: &str) -> RecordResult<(String, u16)> {
    let bad = |reason: &str| RecordError::LiveAddress {
        addr: addr.to_owned(),
        reason: reason.to_owned(),
    };
    let (host, port) = addr
        .rsplit_once(':')
        .ok_or_else(|| bad("expected HOST:PORT, e.g. 127.0.0.1:8765"))?;
    if host.is_empty() || host.chars().any(char::is_whitespace) {
        return Err(bad("expected HOST:PORT, e.g. 127.0.0.1:8765"));
    }
    if host.contains(':') && !(host.starts_with('[') && host.ends_with(']')) {
        return Err(bad("an IPv6 host needs brackets, e.g. [::1]:8765"));
    }
    let port: u16 = port
        .parse()
        .map_err(|_| bad("the port must be a whole number 0..=65535"))?;
    Ok((host.to_owned(), port))
}

/// Counts subscriptions, and asks the encoder for a fresh `/scene` when a client subscribes to
/// it.
struct Listener {
    scene_wanted: Arc<AtomicBool>,
    subscriptions: Arc<AtomicUsize>,
}

impl ServerListener for Listener {
    fn on_subscribe(&self, _client: Client, channel: ChannelView) {
        self.subscriptions.fetch_add(1, Ordering::Relaxed);
        if channel.topic() == TOPIC_SCENE {
            self.scene_wanted.store(true, Ordering::Relaxed);
        }
    }

    fn on_unsubscribe(&self, _client: Client, _channel: ChannelView) {
        // Saturating: never below zero, whatever the order of the callbacks.
        let _ = self
            .subscriptions
            .fetch_update(Ordering::Relaxed, Ordering::Relaxed, |n| n.checked_sub(1));
    }
}

/// Serves one drive live over the Foxglove WebSocket protocol (subprotocol `foxglove.sdk.v1`):
/// the same seven topics as the MCAP file, JSON messages with `jsonschema` schemas.
///
/// Call [`LiveServer::finish`] at the end to close the connections; dropping the server stops it
/// too, without waiting.
pub struct LiveServer {
    handle: Option<WebSocketServerHandle>,
    /// By [`Topic::index`].
    channels: Vec<Arc<RawChannel>>,
    encoder: MessageEncoder,
    scene_wanted: Arc<AtomicBool>,
    subscriptions: Arc<AtomicUsize>,
    url: String,
    /// Keeps the channels' context (and so the server's sink) alive.
    _context: Arc<Context>,
}

impl std::fmt::Debug for LiveServer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveServer")
            .field("url", &self.url)
            .finish_non_exhaustive()
    }
}

fn live_error(e: FoxgloveError) -> RecordError {
    RecordError::Live(e.to_string())
}

/// The reason of a failed bind, in words.
fn bind_reason(e: &std::io::Error) -> String {
    use std::io::ErrorKind as K;
    match e.kind() {
        K::AddrInUse => "address in use".into(),
        K::AddrNotAvailable => "address not available on this machine".into(),
        K::PermissionDenied => "permission denied (ports below 1024 need privileges)".into(),
        _ => e.to_string(),
    }
}

impl LiveServer {
    /// Starts listening on `addr` (`HOST:PORT`; port 0 picks a free one) for a car of
    /// `geometry` over `road`. Returns at once; messages go to whoever has subscribed.
    ///
    /// # Errors
    /// [`RecordError::LiveAddress`] for an address that is not `HOST:PORT`,
    /// [`RecordError::Listen`] for one that cannot be bound ("address in use"), invalid geometry
    /// or road.
    pub fn start(addr: &str, geometry: VehicleGeometry, road: RoadSurface) -> RecordResult<Self> {
        let (host, port) = parse_live_addr(addr)?;
        let encoder = MessageEncoder::new(geometry, road)?;
        let context = Context::new();
        let mut channels = Vec::with_capacity(Topic::ALL.len());
        for topic in Topic::ALL {
            // The live view sends JSON (the encoder's default).
            let s = topic.schema(SignalEncoding::Json, false);
            let channel = context
                .channel_builder(topic.name())
                .message_encoding(s.message_encoding)
                .schema(Schema::new(s.name, s.schema_encoding, s.text.as_bytes()))
                .build_raw()
                .map_err(live_error)?;
            channels.push(channel);
        }
        let scene_wanted = Arc::new(AtomicBool::new(false));
        let subscriptions = Arc::new(AtomicUsize::new(0));
        let listener = Listener {
            scene_wanted: Arc::clone(&scene_wanted),
            subscriptions: Arc::clone(&subscriptions),
        };
        let handle = context
            .websocket_server()
            .name(concat!("ridesim ", env!("CARGO_PKG_VERSION")))
            .bind(host.clone(), port)
            .capabilities([Capability::Time])
            .listener(Arc::new(listener))
            .message_backlog_size(MESSAGE_BACKLOG)
            .start_blocking()
            .map_err(|e| match e {
                FoxgloveError::Bind(io) => RecordError::Listen {
                    addr: addr.to_owned(),
                    reason: bind_reason(&io),
                },
                e => live_error(e),
            })?;
        let url = format!("ws://{host}:{}", handle.port());
        Ok(LiveServer {
            handle: Some(handle),
            channels,
            encoder,
            scene_wanted,
            subscriptions,
            url,
            _context: context,
        })
    }

    /// The address viewers connect to, `ws://HOST:PORT` (with the port actually bound).
    pub fn url(&self) -> &str {
        &self.url
    }

    /// The port actually bound.
    pub fn port(&self) -> u16 {
        self.handle.as_ref().map_or(0, WebSocketServerHandle::port)
    }

    /// Clients connected now.
    pub fn client_count(&self) -> usize {
        self.handle
            .as_ref()
            .map_or(0, WebSocketServerHandle::client_count)
    }

    /// Topic subscriptions held by the connected clients now (one per client and topic).
    pub fn subscription_count(&self) -> usize {
        self.subscriptions.load(Ordering::Relaxed)
    }

    fn emit(
        channels: &[Arc<RawChannel>],
        log_time_ns: u64,
    ) -> impl FnMut(Topic, &[u8]) -> RecordResult<()> {
        move |topic, data| {
            channels[topic.index()]
                .log_with_meta(data, PartialMetadata::with_log_time(log_time_ns));
            Ok(())
        }
    }

    /// Sends `/tf` for one step (and `/scene` when the road window moves or a client has just
    /// subscribed to it), and broadcasts the clock.
    ///
    /// # Errors
    /// A non-finite value or a bad log time (as [`MessageEncoder::pose`]).
    pub fn write_pose(&mut self, log_time_ns: u64, pose: &PoseFrame) -> RecordResult<()> {
        if self.scene_wanted.swap(false, Ordering::Relaxed) {
            self.encoder.resend_scene();
        }
        let mut emit = Self::emit(&self.channels, log_time_ns);
        self.encoder.pose(log_time_ns, pose, &mut emit)?;
        if let Some(h) = &self.handle {
            h.broadcast_time(log_time_ns);
        }
        Ok(())
    }

    /// Sends `/body` and the four `/wheel/*` messages of one step.
    ///
    /// # Errors
    /// A non-finite value or a bad log time (as [`MessageEncoder::signals`]).
    pub fn write_signals(
        &mut self,
        log_time_ns: u64,
        body: &BodyFrame,
        wheels: &Corners<WheelFrame>,
    ) -> RecordResult<()> {
        let mut emit = Self::emit(&self.channels, log_time_ns);
        self.encoder.signals(log_time_ns, body, wheels, &mut emit)
    }

    /// Stops the server: closes every connection and waits (a few seconds at most) for the
    /// server's tasks to end.
    pub fn finish(mut self) {
        if let Some(handle) = self.handle.take() {
            let shutdown = handle.stop();
            let (tx, rx) = std::sync::mpsc::channel();
            std::thread::spawn(move || {
                shutdown.wait_blocking();
                let _ = tx.send(());
            });
            let _ = rx.recv_timeout(SHUTDOWN_WAIT);
        }
    }
}

impl Drop for LiveServer {
    fn drop(&mut self) {
        if let Some(handle) = self.handle.take() {
            handle.stop().detach_all();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn addresses_are_parsed_or_refused_with_the_reason() {
        assert_eq!(
            parse_live_addr("127.0.0.1:8765").unwrap(),
            ("127.0.0.1".into(), 8765)
        );
        assert_eq!(
            parse_live_addr("localhost:0").unwrap(),
            ("localhost".into(), 0)
        );
        assert_eq!(parse_live_addr("[::1]:9").unwrap(), ("[::1]".into(), 9));
        for (bad, why) in [
            ("8765", "HOST:PORT"),
            (":8765", "HOST:PORT"),
            ("127.0.0.1:http", "0..=65535"),
            ("127.0.0.1:70000", "0..=65535"),
            ("::1:8765", "brackets"),
        ] {
            let e = parse_live_addr(bad).unwrap_err().to_string();
            assert!(e.contains(bad) && e.contains(why), "{bad}: {e}");
        }
    }

    #[test]
    fn a_busy_port_is_refused_in_words() {
        let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = taken.local_addr().unwrap().to_string();
        let (geometry, road) = crate::frames::test_car();
        let e = LiveServer::start(&addr, geometry, road).unwrap_err();
        assert_eq!(
            e.to_string(),
            format!("cannot listen on {addr}: address in use")
        );
    }
}
