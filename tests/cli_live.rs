//! `ridesim drive --live` end to end: a real WebSocket client (tungstenite, subprotocol
//! `foxglove.sdk.v1`) connects to the child process, reads `serverInfo` and `advertise`,
//! subscribes and decodes the binary message-data frames; bad flags and a busy port fail in one
//! line; Ctrl-C during `--live-wait` stops cleanly.

use crate::util::{assert_bad_input, ridesim};
use serde_json::Value;
use std::collections::BTreeMap;
use std::io::Read;
use std::net::{TcpListener, TcpStream};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use tungstenite::Message;
use tungstenite::client::IntoClientRequest;

/// A port that was free a moment ago.
fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// The child `ridesim`, killed if the test fails before it exits.
struct ChildGuard(Option<Child>);

impl ChildGuard {
    fn spawn(args: &[&str]) -> ChildGuard {
        let child = Command::new(env!("CARGO_BIN_EXE_ridesim"))
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn ridesim");
        ChildGuard(Some(child))
    }

    fn id(&self) -> u32 {
        self.0.as_ref().unwrap().id()
    }

    /// Waits up to `limit` for the exit; returns the code and stderr.
    fn wait(mut self, limit: Duration) -> (Option<i32>, String) {
        let mut child = self.0.take().unwrap();
        let started = Instant::now();
        loop {
            if let Some(status) = child.try_wait().unwrap() {
                let mut stderr = String::new();
                if let Some(mut e) = child.stderr.take() {
                    let _ = e.read_to_string(&mut stderr);
                }
                return (status.code(), stderr);
            }
            if started.elapsed() > limit {
                let _ = child.kill();
                let _ = child.wait();
                panic!("ridesim did not exit within {limit:?}");
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for ChildGuard {
    fn drop(&mut self) {
        if let Some(mut c) = self.0.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

type Socket = tungstenite::WebSocket<TcpStream>;

/// Connects to `ws://127.0.0.1:port` with the SDK's subprotocol, retrying while the child
/// starts (up to 20 s).
fn connect(port: u16) -> Socket {
    let started = Instant::now();
    loop {
        match TcpStream::connect(("127.0.0.1", port)) {
            Ok(stream) => {
                stream
                    .set_read_timeout(Some(Duration::from_secs(10)))
                    .unwrap();
                stream
                    .set_write_timeout(Some(Duration::from_secs(10)))
                    .unwrap();
                let mut request = format!("ws://127.0.0.1:{port}")
                    .into_client_request()
                    .unwrap();
                request
                    .headers_mut()
                    .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
                let (socket, response) =
                    tungstenite::client::client(request, stream).expect("WebSocket handshake");
                assert_eq!(
                    response.headers()["sec-websocket-protocol"],
                    "foxglove.sdk.v1"
                );
                return socket;
            }
            Err(e) => {
                assert!(
                    started.elapsed() < Duration::from_secs(20),
                    "cannot connect to the live server on port {port}: {e}"
                );
                std::thread::sleep(Duration::from_millis(50));
            }
        }
    }
}

/// Reads text frames until both `serverInfo` and `advertise` came; returns the server info
/// and the advertised channels by topic.
fn handshake(socket: &mut Socket) -> (Value, BTreeMap<String, Value>) {
    let mut info = None;
    let mut channels = BTreeMap::new();
    while info.is_none() || channels.len() < 7 {
        match socket.read().expect("read serverInfo/advertise") {
            Message::Text(t) => {
                let v: Value = serde_json::from_str(t.as_str()).unwrap();
                match v["op"].as_str() {
                    Some("serverInfo") => info = Some(v),
                    Some("advertise") => {
                        for c in v["channels"].as_array().unwrap() {
                            channels.insert(c["topic"].as_str().unwrap().to_string(), c.clone());
                        }
                    }
                    _ => {}
                }
            }
            Message::Close(_) => panic!("closed before advertise"),
            _ => {}
        }
    }
    (info.unwrap(), channels)
}

#[test]
fn a_websocket_client_subscribes_and_receives_the_drive() {
    let port = free_port();
    let addr = format!("127.0.0.1:{port}");
    // 4 s simulated at 4× real time (≈ 1 s), signals at 100 Hz, starting once we subscribed.
    let child = ChildGuard::spawn(&[
        "drive",
        "--duration-s",
        "4",
        "--record-rate-hz",
        "100",
        "--live",
        &addr,
        "--live-speed",
        "4",
        "--live-wait",
    ]);
    let mut socket = connect(port);
    let (info, channels) = handshake(&mut socket);
    assert!(
        info["name"]
            .as_str()
            .unwrap_or_default()
            .starts_with("ridesim"),
        "{info}"
    );
    assert!(
        info["capabilities"]
            .as_array()
            .unwrap()
            .iter()
            .any(|c| c == "time"),
        "{info}"
    );
    // The same topics and schemas as the MCAP file.
    for (topic, schema) in ridesim_record::TOPICS {
        let c = &channels[topic];
        assert_eq!(c["encoding"], "json", "{topic}");
        assert_eq!(c["schemaName"], schema, "{topic}");
        assert_eq!(c["schemaEncoding"], "jsonschema", "{topic}");
        let (_, data) = ridesim_record::SCHEMAS
            .iter()
            .find(|(n, _)| *n == schema)
            .unwrap();
        assert_eq!(c["schema"], *data, "{topic}: schema text");
    }
    let subs = [(1, "/wheel/fl"), (2, "/body"), (3, "/scene")];
    let subscribe = serde_json::json!({
        "op": "subscribe",
        "subscriptions": subs
            .iter()
            .map(|(id, topic)| serde_json::json!({"id": id, "channelId": channels[*topic]["id"]}))
            .collect::<Vec<_>>(),
    });
    socket
        .send(Message::Text(subscribe.to_string().into()))
        .unwrap();
    let mut received: BTreeMap<u32, Vec<(u64, Value)>> = BTreeMap::new();
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        assert!(Instant::now() < deadline, "no end of the drive within 30 s");
        match socket.read() {
            Ok(Message::Binary(b)) if b.first() == Some(&1) => {
                assert!(b.len() > 13, "message-data frame too short");
                let sub = u32::from_le_bytes(b[1..5].try_into().unwrap());
                let log_time = u64::from_le_bytes(b[5..13].try_into().unwrap());
                let v: Value = serde_json::from_slice(&b[13..]).expect("JSON payload");
                received.entry(sub).or_default().push((log_time, v));
            }
            Ok(Message::Close(_)) => break,
            Ok(_) => {}
            // The server stops at the end of the drive.
            Err(tungstenite::Error::ConnectionClosed | tungstenite::Error::Protocol(_)) => break,
            Err(tungstenite::Error::Io(e))
                if e.kind() == std::io::ErrorKind::ConnectionReset
                    || e.kind() == std::io::ErrorKind::UnexpectedEof =>
            {
                break;
            }
            Err(e) => panic!("reading message data: {e}"),
        }
    }
    let (code, stderr) = child.wait(Duration::from_secs(30));
    assert_eq!(code, Some(0), "{stderr}");
    assert!(stderr.contains(&format!("ws://{addr}")), "{stderr}");

    let wheel = &received[&1];
    let body = &received[&2];
    // 4 s at 100 Hz = 401 samples; we subscribed before the drive started (--live-wait), and a
    // slow reader may lose the oldest, so ask for most of them.
    assert!(wheel.len() > 300, "only {} /wheel/fl messages", wheel.len());
    assert!(body.len() > 300, "only {} /body messages", body.len());
    assert!(!received[&3].is_empty(), "no /scene");
    let static_n = wheel[0].1["tire_load_n"].as_f64().unwrap()
        - wheel[0].1["dynamic_load_n"].as_f64().unwrap();
    assert!(
        (2000.0..8000.0).contains(&static_n),
        "static load {static_n} N"
    );
    let mut last = 0;
    for (log_time, v) in wheel {
        let stamp = &v["timestamp"];
        let ns = stamp["sec"].as_u64().unwrap() * 1_000_000_000 + stamp["nsec"].as_u64().unwrap();
        assert_eq!(ns, *log_time, "JSON timestamp = log time");
        assert!(*log_time >= ridesim_record::BASE_TIME_NS && *log_time >= last);
        last = *log_time;
        let load = v["tire_load_n"].as_f64().expect("tire_load_n");
        let dynamic = v["dynamic_load_n"].as_f64().unwrap();
        assert!(load.is_finite() && load >= 0.0, "{v}");
        assert!((load - dynamic - static_n).abs() < 1e-6 * static_n, "{v}");
        assert!(load < 3.0 * static_n, "load {load} N, static {static_n} N");
        assert!(
            v["suspension_travel_m"].as_f64().unwrap().abs() < 0.2,
            "{v}"
        );
    }
    // On average the tire carries its static load (the road is rough: single samples swing).
    let mean_n = wheel
        .iter()
        .map(|(_, v)| v["tire_load_n"].as_f64().unwrap())
        .sum::<f64>()
        / wheel.len() as f64;
    assert!(
        (mean_n - static_n).abs() < 0.1 * static_n,
        "mean load {mean_n} N, static {static_n} N"
    );
    for (_, v) in body {
        let t = v["t_s"].as_f64().unwrap();
        assert!((0.0..=4.0 + 1e-9).contains(&t), "{v}");
        assert!(v["heave_acc_m_per_s2"].as_f64().unwrap().is_finite(), "{v}");
    }
}

#[test]
fn bad_live_flags_and_a_busy_port_are_one_line_errors() {
    let run = ridesim(&["drive", "--live", "nowhere"]);
    assert_bad_input(&run, &["--live", "nowhere", "HOST:PORT"]);
    let run = ridesim(&["drive", "--live", "127.0.0.1:99999"]);
    assert_bad_input(&run, &["--live", "65535"]);
    for speed in ["0", "-2", "fast"] {
        let run = ridesim(&["drive", "--live", "127.0.0.1:0", "--live-speed", speed]);
        assert_bad_input(&run, &["--live-speed", speed, "> 0", "max"]);
    }
    let taken = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = taken.local_addr().unwrap().to_string();
    let run = ridesim(&["drive", "--duration-s", "4", "--live", &addr]);
    assert_bad_input(&run, &[&format!("cannot listen on {addr}: address in use")]);
    let run = ridesim(&["drive", "--live-wait"]);
    assert_eq!(run.code, 2, "{}", run.stderr);
    assert!(run.stderr.contains("--live"), "{}", run.stderr);
}

#[test]
fn ctrl_c_while_waiting_for_a_viewer_stops_cleanly() {
    let port = free_port();
    let addr = format!("127.0.0.1:{port}");
    let child = ChildGuard::spawn(&["drive", "--duration-s", "4", "--live", &addr, "--live-wait"]);
    // Listening: a plain TCP connection succeeds (it is no viewer: it never subscribes).
    let started = Instant::now();
    while TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(started.elapsed() < Duration::from_secs(20), "not listening");
        std::thread::sleep(Duration::from_millis(50));
    }
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let (code, stderr) = child.wait(Duration::from_secs(20));
    assert_eq!(code, Some(130), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}
