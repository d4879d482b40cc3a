//! The Leap Motion Controller: a client of the Leap Motion service's WebSocket JSON protocol,
//! replay of recorded frame logs, and a local replay server for tests and demos.
//!
//! ## The protocol (version 6, as the service speaks it)
//!
//! The service listens on `ws://127.0.0.1:6437`; a client opens `/v6.json`. The first message
//! from the service is the handshake `{"serviceVersion": "...", "version": 6}`. The client
//! may then send configuration messages (`{"background": true}`, `{"focused": true}`,
//! `{"enableGestures": false}`), and the service sends one JSON object per tracking frame:
//!
//! ```text
//! {"id": 1234, "timestamp": 9876543210, "currentFrameRate": 110.2,
//!  "hands": [{"id": 7, "type": "right", "confidence": 0.98, "palmPosition": [x, y, z],
//!             "wrist": [x, y, z], ...}],
//!  "pointables": [{"id": 70, "handId": 7, "type": 0,
//!                  "carpPosition": [...], "mcpPosition": [...], "pipPosition": [...],
//!                  "dipPosition": [...], "btipPosition": [...], ...}, ...]}
//! ```
//!
//! `timestamp` is in microseconds, positions in millimetres in the device frame (right
//! handed, y up). `type` of a pointable is the finger: 0 thumb, 1 index, 2 middle, 3 ring,
//! 4 pinky. Other messages (`{"event": ...}` device events) carry no frame and are skipped.
//! A frame becomes the 21 keypoints with [`dexlfd_retarget::hand::from_leap`]; a hand's `type`
//! is the true hand (Leap reports it, no mirroring).
//!
//! ## Frame logs
//!
//! One frame object per line, exactly as received (JSON Lines). [`LmcClient`] can write one
//! while it runs ([`LmcClient::record_raw`]); [`read_lmc_log`] reads one back and
//! [`ReplayServer`] serves one over WebSocket as the service would.

use std::io::{BufRead, BufWriter, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use dexlfd_retarget::hand::{from_leap, LeapFinger};
use dexlfd_retarget::Handedness;
use nalgebra::Vector3;
use serde_json::Value;
use tungstenite::{Message, WebSocket};

use crate::keypoints::HandFrame;

/// The protocol version this client speaks.
pub const PROTOCOL_VERSION: u32 = 6;
/// Where the Leap Motion service listens.
pub const DEFAULT_URL: &str = "ws://127.0.0.1:6437/v6.json";

/// Errors of the Leap Motion source.
#[derive(Debug, thiserror::Error)]
pub enum LmcError {
    #[error(
        "cannot connect to the Leap Motion service at {url}: {message} (is the service running?)"
    )]
    Connect { url: String, message: String },
    #[error("{url}: handshake failed: {message}")]
    Handshake { url: String, message: String },
    #[error("the Leap Motion service at {url} is gone: the connection dropped and {attempts} reconnection attempts over {secs:.1} s failed ({message})")]
    Gone {
        url: String,
        attempts: usize,
        secs: f64,
        message: String,
    },
    #[error("{path}:{line}: {message}")]
    Log {
        path: PathBuf,
        line: usize,
        message: String,
    },
    #[error("{what}: {source}")]
    Io {
        what: String,
        #[source]
        source: std::io::Error,
    },
    #[error("Leap Motion frame: {0}")]
    Frame(String),
}

fn vec3(v: &Value, field: &str) -> Result<Vector3<f64>, LmcError> {
    let a = v
        .get(field)
        .and_then(Value::as_array)
        .ok_or_else(|| LmcError::Frame(format!("'{field}' missing or not an array")))?;
    if a.len() != 3 {
        return Err(LmcError::Frame(format!(
            "'{field}' has {} numbers, expected 3",
            a.len()
        )));
    }
    let mut out = Vector3::zeros();
    for (i, x) in a.iter().enumerate() {
        // JSON has no NaN: the service writes null for an invalid number.
        out[i] = x.as_f64().unwrap_or(f64::NAN);
    }
    Ok(out)
}

/// Which hand to take when a frame has several.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum HandChoice {
    /// The right hand if there is one, else the first.
    #[default]
    PreferRight,
    PreferLeft,
    /// The first hand in the frame.
    First,
}

/// A frame message parsed: its timestamp (µs) and the chosen hand, if any.
#[derive(Debug, Clone, PartialEq)]
pub struct LmcFrame {
    pub timestamp_us: i64,
    pub id: i64,
    /// The hand as keypoints and its confidence.
    pub hand: Option<(dexlfd_retarget::HandKeypoints, f64)>,
}

/// Parses one message; `Ok(None)` for messages that are not frames (handshake, events).
pub fn parse_frame(text: &str, choice: HandChoice) -> Result<Option<LmcFrame>, LmcError> {
    let v: Value =
        serde_json::from_str(text).map_err(|e| LmcError::Frame(format!("not JSON: {e}")))?;
    if v.get("timestamp").is_none() || v.get("hands").is_none() {
        return Ok(None);
    }
    let timestamp_us = v["timestamp"]
        .as_i64()
        .or_else(|| v["timestamp"].as_f64().map(|t| t as i64))
        .ok_or_else(|| LmcError::Frame("'timestamp' is not a number".into()))?;
    let id = v.get("id").and_then(Value::as_i64).unwrap_or(0);
    let hands = v["hands"]
        .as_array()
        .ok_or_else(|| LmcError::Frame("'hands' is not an array".into()))?;
    fn kind(h: &Value) -> &str {
        h.get("type").and_then(Value::as_str).unwrap_or("right")
    }
    let chosen = match choice {
        HandChoice::First => hands.first(),
        HandChoice::PreferRight => hands.iter().find(|h| kind(h) == "right").or(hands.first()),
        HandChoice::PreferLeft => hands.iter().find(|h| kind(h) == "left").or(hands.first()),
    };
    let Some(h) = chosen else {
        return Ok(Some(LmcFrame {
            timestamp_us,
            id,
            hand: None,
        }));
    };
    let hand_id = h.get("id").and_then(Value::as_i64);
    let handedness = if kind(h) == "left" {
        Handedness::Left
    } else {
        Handedness::Right
    };
    let confidence = h.get("confidence").and_then(Value::as_f64).unwrap_or(1.0);
    let pointables = v
        .get("pointables")
        .and_then(Value::as_array)
        .ok_or_else(|| LmcError::Frame("a frame with hands has no 'pointables'".into()))?;
    let mut fingers: [Option<LeapFinger>; 5] = [None; 5];
    for p in pointables {
        if p.get("handId").and_then(Value::as_i64) != hand_id {
            continue;
        }
        let Some(t) = p.get("type").and_then(Value::as_u64) else {
            continue;
        };
        if t > 4 {
            continue;
        }
        fingers[t as usize] = Some(LeapFinger {
            carp_mm: vec3(p, "carpPosition")?,
            mcp_mm: vec3(p, "mcpPosition")?,
            pip_mm: vec3(p, "pipPosition")?,
            dip_mm: vec3(p, "dipPosition")?,
            btip_mm: vec3(p, "btipPosition")?,
        });
    }
    let names = ["thumb", "index", "middle", "ring", "pinky"];
    let mut all = [LeapFinger {
        carp_mm: Vector3::zeros(),
        mcp_mm: Vector3::zeros(),
        pip_mm: Vector3::zeros(),
        dip_mm: Vector3::zeros(),
        btip_mm: Vector3::zeros(),
    }; 5];
    for (i, f) in fingers.iter().enumerate() {
        all[i] = f.ok_or_else(|| {
            LmcError::Frame(format!(
                "hand {} has no {} pointable",
                hand_id.unwrap_or(-1),
                names[i]
            ))
        })?;
    }
    // The v6 hand carries its wrist; older services only the carpals, whose mean is close.
    let wrist = match vec3(h, "wrist") {
        Ok(w) => w,
        Err(_) => all.iter().map(|f| f.carp_mm).sum::<Vector3<f64>>() / 5.0,
    };
    Ok(Some(LmcFrame {
        timestamp_us,
        id,
        hand: Some((from_leap(wrist, &all, handedness), confidence)),
    }))
}

/// Turns parsed frames into [`HandFrame`]s with times from the first frame.
#[derive(Debug, Default)]
pub struct Clock {
    t0_us: Option<i64>,
}

impl Clock {
    pub fn frame(&mut self, f: LmcFrame) -> HandFrame {
        let t0 = *self.t0_us.get_or_insert(f.timestamp_us);
        let (hand, confidence) = match f.hand {
            Some((h, c)) => (Some(h), c),
            None => (None, 0.0),
        };
        HandFrame {
            t_secs: (f.timestamp_us - t0) as f64 * 1e-6,
            hand,
            confidence,
        }
    }
}

/// The raw lines of a frame log (each one JSON frame), checked to parse.
pub fn read_lmc_log_lines(path: &Path) -> Result<Vec<String>, LmcError> {
    let file = std::fs::File::open(path).map_err(|source| LmcError::Io {
        what: format!("cannot read {}", path.display()),
        source,
    })?;
    let mut out = Vec::new();
    let lines: Vec<String> = std::io::BufReader::new(file)
        .lines()
        .collect::<Result<_, _>>()
        .map_err(|source| LmcError::Io {
            what: format!("cannot read {}", path.display()),
            source,
        })?;
    let last = lines.iter().rposition(|l| !l.trim().is_empty());
    for (i, line) in lines.iter().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        match parse_frame(line, HandChoice::First) {
            Ok(_) => out.push(line.clone()),
            // A killed recording may leave a torn last line.
            Err(_) if Some(i) == last && !line.trim_end().ends_with('}') => break,
            Err(e) => {
                return Err(LmcError::Log {
                    path: path.to_path_buf(),
                    line: i + 1,
                    message: e.to_string(),
                })
            }
        }
    }
    if out.is_empty() {
        return Err(LmcError::Log {
            path: path.to_path_buf(),
            line: 1,
            message: "no Leap Motion frames in the file".into(),
        });
    }
    Ok(out)
}

/// Reads a frame log into hand frames.
pub fn read_lmc_log(path: &Path, choice: HandChoice) -> Result<Vec<HandFrame>, LmcError> {
    let mut clock = Clock::default();
    let mut out = Vec::new();
    for (i, line) in read_lmc_log_lines(path)?.iter().enumerate() {
        let f = parse_frame(line, choice).map_err(|e| LmcError::Log {
            path: path.to_path_buf(),
            line: i + 1,
            message: e.to_string(),
        })?;
        if let Some(f) = f {
            out.push(clock.frame(f));
        }
    }
    Ok(out)
}

/// Reconnection policy of the live client.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reconnect {
    /// Attempts after a drop before giving up.
    pub attempts: usize,
    /// Wait between attempts.
    pub delay: Duration,
    /// A read that waits longer than this for a frame counts as a dropped connection.
    pub read_timeout: Duration,
}

impl Default for Reconnect {
    fn default() -> Self {
        Reconnect {
            attempts: 10,
            delay: Duration::from_millis(300),
            read_timeout: Duration::from_secs(2),
        }
    }
}

/// What the live client reports besides frames.
#[derive(Debug, Clone, PartialEq)]
#[allow(clippy::large_enum_variant)] // frames are the common case; no box per frame
pub enum LmcEvent {
    Frame(HandFrame),
    /// The connection dropped (reason); the client is reconnecting.
    Disconnected(String),
    /// Connected again after `secs` without frames.
    Reconnected {
        secs: f64,
        attempts: usize,
    },
}

/// A live client of the Leap Motion service.
pub struct LmcClient {
    url: String,
    choice: HandChoice,
    policy: Reconnect,
    ws: Option<WebSocket<TcpStream>>,
    clock: Clock,
    raw: Option<(PathBuf, BufWriter<std::fs::File>)>,
    /// The service's `serviceVersion` from the handshake.
    pub service_version: String,
    dropped_at: Option<Instant>,
    pub disconnects: usize,
}

fn connect(url: &str, timeout: Duration) -> Result<(WebSocket<TcpStream>, String), LmcError> {
    let uri: tungstenite::http::Uri = url.parse().map_err(|e| LmcError::Connect {
        url: url.into(),
        message: format!("not a ws:// URL: {e}"),
    })?;
    let host = uri.host().unwrap_or("127.0.0.1");
    let port = uri.port_u16().unwrap_or(6437);
    let conn_err = |message: String| LmcError::Connect {
        url: url.into(),
        message,
    };
    let addr: SocketAddr = std::net::ToSocketAddrs::to_socket_addrs(&(host, port))
        .map_err(|e| conn_err(e.to_string()))?
        .next()
        .ok_or_else(|| conn_err("the host has no address".into()))?;
    let stream = TcpStream::connect_timeout(&addr, timeout).map_err(|e| conn_err(e.to_string()))?;
    stream
        .set_read_timeout(Some(timeout))
        .map_err(|e| conn_err(e.to_string()))?;
    let (mut ws, _) = tungstenite::client(url, stream).map_err(|e| LmcError::Handshake {
        url: url.into(),
        message: e.to_string(),
    })?;
    let hs_err = |message: String| LmcError::Handshake {
        url: url.into(),
        message,
    };
    let first = loop {
        match ws.read().map_err(|e| hs_err(e.to_string()))? {
            Message::Text(t) => break t.to_string(),
            Message::Close(_) => return Err(hs_err("closed before the version message".into())),
            _ => continue,
        }
    };
    let v: Value = serde_json::from_str(&first)
        .map_err(|e| hs_err(format!("the first message is not JSON: {e}")))?;
    let version = v.get("version").and_then(Value::as_u64);
    if version != Some(PROTOCOL_VERSION as u64) {
        return Err(hs_err(format!(
            "expected protocol version {PROTOCOL_VERSION}, the service says {}",
            v.get("version")
                .map(|x| x.to_string())
                .unwrap_or("nothing".into())
        )));
    }
    for msg in [
        r#"{"background": true}"#,
        r#"{"focused": true}"#,
        r#"{"enableGestures": false}"#,
    ] {
        ws.send(Message::text(msg))
            .map_err(|e| hs_err(e.to_string()))?;
    }
    let service = v
        .get("serviceVersion")
        .and_then(Value::as_str)
        .unwrap_or("")
        .to_string();
    Ok((ws, service))
}

impl LmcClient {
    /// Connects and completes the version handshake.
    pub fn connect(url: &str, choice: HandChoice, policy: Reconnect) -> Result<Self, LmcError> {
        let (ws, service_version) = connect(url, policy.read_timeout)?;
        Ok(LmcClient {
            url: url.into(),
            choice,
            policy,
            ws: Some(ws),
            clock: Clock::default(),
            raw: None,
            service_version,
            dropped_at: None,
            disconnects: 0,
        })
    }

    /// Also writes every frame message, as received, to a frame log at `path`.
    pub fn record_raw(&mut self, path: &Path) -> Result<(), LmcError> {
        let f = std::fs::File::create(path).map_err(|source| LmcError::Io {
            what: format!("cannot create {}", path.display()),
            source,
        })?;
        self.raw = Some((path.to_path_buf(), BufWriter::new(f)));
        Ok(())
    }

    pub fn url(&self) -> &str {
        &self.url
    }

    /// The next frame or connection event. Blocks until one arrives; after a drop, retries
    /// by the policy and errs with [`LmcError::Gone`] when the service does not come back.
    pub fn next_event(&mut self) -> Result<LmcEvent, LmcError> {
        loop {
            let Some(ws) = self.ws.as_mut() else {
                return self.reconnect();
            };
            let msg = match ws.read() {
                Ok(m) => m,
                Err(e) => {
                    self.ws = None;
                    self.dropped_at = Some(Instant::now());
                    self.disconnects += 1;
                    let why = match e {
                        tungstenite::Error::Io(io)
                            if matches!(
                                io.kind(),
                                std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                            ) =>
                        {
                            format!(
                                "no frame for {:.1} s",
                                self.policy.read_timeout.as_secs_f64()
                            )
                        }
                        other => other.to_string(),
                    };
                    return Ok(LmcEvent::Disconnected(why));
                }
            };
            let text = match msg {
                Message::Text(t) => t.to_string(),
                Message::Close(_) => {
                    self.ws = None;
                    self.dropped_at = Some(Instant::now());
                    self.disconnects += 1;
                    return Ok(LmcEvent::Disconnected(
                        "the service closed the connection".into(),
                    ));
                }
                _ => continue,
            };
            let Some(frame) = parse_frame(&text, self.choice)? else {
                continue;
            };
            if let Some((path, w)) = self.raw.as_mut() {
                writeln!(w, "{}", text.trim())
                    .and_then(|_| w.flush())
                    .map_err(|source| LmcError::Io {
                        what: format!("cannot write {}", path.display()),
                        source,
                    })?;
            }
            return Ok(LmcEvent::Frame(self.clock.frame(frame)));
        }
    }

    fn reconnect(&mut self) -> Result<LmcEvent, LmcError> {
        let since = self.dropped_at.unwrap_or_else(Instant::now);
        let mut last = String::new();
        for attempt in 1..=self.policy.attempts {
            std::thread::sleep(self.policy.delay);
            match connect(&self.url, self.policy.read_timeout) {
                Ok((ws, v)) => {
                    self.ws = Some(ws);
                    self.service_version = v;
                    return Ok(LmcEvent::Reconnected {
                        secs: since.elapsed().as_secs_f64(),
                        attempts: attempt,
                    });
                }
                Err(e) => last = e.to_string(),
            }
        }
        Err(LmcError::Gone {
            url: self.url.clone(),
            attempts: self.policy.attempts,
            secs: since.elapsed().as_secs_f64(),
            message: last,
        })
    }
}

/// How the replay server behaves.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayConfig {
    /// Frames per second to send (the log's own timestamps are sent unchanged).
    pub fps: f64,
    /// Close each connection after this many frames (a dropped tracker, for tests).
    pub drop_after: Option<usize>,
    /// Accept at most this many connections, then stop listening (`None`: no limit).
    pub max_connections: Option<usize>,
    /// Start over at the end of the log instead of closing.
    pub looped: bool,
}

impl Default for ReplayConfig {
    fn default() -> Self {
        ReplayConfig {
            fps: 30.0,
            drop_after: None,
            max_connections: None,
            looped: false,
        }
    }
}

/// A WebSocket server on 127.0.0.1 that speaks the service's protocol and replays recorded
/// frames: the handshake, then one frame per tick. Connections are served one at a time; a
/// client that reconnects continues from the next unsent frame.
pub struct ReplayServer {
    addr: SocketAddr,
    stop: Arc<AtomicBool>,
    sent: Arc<AtomicUsize>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl ReplayServer {
    /// Listens on `127.0.0.1:port` (0 picks a free port) and serves `frames` (JSON texts).
    pub fn start(frames: Vec<String>, port: u16, cfg: ReplayConfig) -> Result<Self, LmcError> {
        let listener = TcpListener::bind(("127.0.0.1", port)).map_err(|source| LmcError::Io {
            what: format!("cannot listen on 127.0.0.1:{port}"),
            source,
        })?;
        let addr = listener.local_addr().map_err(|source| LmcError::Io {
            what: "listener address".into(),
            source,
        })?;
        listener
            .set_nonblocking(true)
            .map_err(|source| LmcError::Io {
                what: "listener".into(),
                source,
            })?;
        let stop = Arc::new(AtomicBool::new(false));
        let sent = Arc::new(AtomicUsize::new(0));
        let (stop2, sent2) = (stop.clone(), sent.clone());
        let thread = std::thread::spawn(move || serve(listener, frames, cfg, stop2, sent2));
        Ok(ReplayServer {
            addr,
            stop,
            sent,
            thread: Some(thread),
        })
    }

    /// `ws://127.0.0.1:PORT/v6.json`.
    pub fn url(&self) -> String {
        format!("ws://{}/v6.json", self.addr)
    }

    /// Frames sent so far, over all connections.
    pub fn frames_sent(&self) -> usize {
        self.sent.load(Ordering::SeqCst)
    }

    /// Blocks until the server has stopped by itself (all frames sent and no more
    /// connections allowed), or forever for a looped server.
    pub fn wait(mut self) {
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }

    /// Stops listening and closes the connection being served.
    pub fn stop(mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for ReplayServer {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn serve(
    listener: TcpListener,
    frames: Vec<String>,
    cfg: ReplayConfig,
    stop: Arc<AtomicBool>,
    sent: Arc<AtomicUsize>,
) {
    let mut next = 0usize;
    let mut connections = 0usize;
    let period = Duration::from_secs_f64(1.0 / cfg.fps.max(0.1));
    while !stop.load(Ordering::SeqCst) {
        if cfg.max_connections.is_some_and(|m| connections >= m) || next >= frames.len() {
            break;
        }
        let stream = match listener.accept() {
            Ok((s, _)) => s,
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                std::thread::sleep(Duration::from_millis(5));
                continue;
            }
            Err(_) => break,
        };
        connections += 1;
        let _ = stream.set_nonblocking(false);
        let Ok(mut ws) = tungstenite::accept(stream) else {
            continue;
        };
        let hello = format!(
            r#"{{"serviceVersion":"dexlfd-replay {}","version":{PROTOCOL_VERSION}}}"#,
            env!("CARGO_PKG_VERSION")
        );
        if ws.send(Message::text(hello)).is_err() {
            continue;
        }
        let mut in_this = 0usize;
        let mut tick = Instant::now();
        while !stop.load(Ordering::SeqCst) {
            if next >= frames.len() {
                if cfg.looped {
                    next = 0;
                } else {
                    let _ = ws.close(None);
                    let _ = ws.flush();
                    drain(&mut ws);
                    break;
                }
            }
            if cfg.drop_after.is_some_and(|d| in_this >= d) {
                // Drop without a close frame, as a crashed service would (the frames already
                // sent still arrive).
                let _ = ws.get_mut().shutdown(std::net::Shutdown::Write);
                drain(&mut ws);
                break;
            }
            if ws.send(Message::text(frames[next].clone())).is_err() {
                break;
            }
            next += 1;
            in_this += 1;
            sent.fetch_add(1, Ordering::SeqCst);
            tick += period;
            let now = Instant::now();
            if tick > now {
                std::thread::sleep(tick - now);
            }
        }
    }
}

/// Reads what the client still sends (its configuration messages, its close reply) until it
/// hangs up, so that closing does not reset the connection and discard frames in flight.
fn drain(ws: &mut WebSocket<TcpStream>) {
    let _ = ws
        .get_mut()
        .set_read_timeout(Some(Duration::from_millis(500)));
    let deadline = Instant::now() + Duration::from_secs(2);
    while Instant::now() < deadline {
        match ws.read() {
            Ok(_) => continue,
            Err(tungstenite::Error::Io(e))
                if e.kind() == std::io::ErrorKind::WouldBlock
                    || e.kind() == std::io::ErrorKind::TimedOut =>
            {
                continue
            }
            Err(_) => break,
        }
    }
}

/// A frame message for a hand given as 21 keypoints in metres (MediaPipe order), as the
/// service would send it: millimetres, the thumb's zero-length metacarpal. The inverse of
/// [`parse_frame`], for fixtures and tests.
pub fn frame_json(
    id: i64,
    timestamp_us: i64,
    hand: Option<(&dexlfd_retarget::HandKeypoints, f64)>,
) -> String {
    let Some((h, confidence)) = hand else {
        return serde_json::json!({"id": id, "timestamp": timestamp_us, "currentFrameRate": 30.0,
            "hands": [], "pointables": []})
        .to_string();
    };
    let mm = |p: &Vector3<f64>| vec![p.x * 1e3, p.y * 1e3, p.z * 1e3];
    let pts = &h.points;
    let wrist = pts[0];
    let mut pointables = Vec::new();
    for f in 0..5usize {
        let b = 1 + 4 * f;
        let (carp, mcp, pip, dip, tip) = if f == 0 {
            (pts[b], pts[b], pts[b + 1], pts[b + 2], pts[b + 3])
        } else {
            // The metacarpal starts near the wrist, a fifth of the way to the MCP.
            (
                wrist + (pts[b] - wrist) * 0.2,
                pts[b],
                pts[b + 1],
                pts[b + 2],
                pts[b + 3],
            )
        };
        pointables.push(serde_json::json!({
            "id": 10 * id + f as i64, "handId": 1, "type": f,
            "carpPosition": mm(&carp), "mcpPosition": mm(&mcp), "pipPosition": mm(&pip),
            "dipPosition": mm(&dip), "btipPosition": mm(&tip), "tipPosition": mm(&tip),
            "extended": true
        }));
    }
    let kind = match h.handedness {
        Handedness::Left => "left",
        Handedness::Right => "right",
    };
    serde_json::json!({
        "id": id, "timestamp": timestamp_us, "currentFrameRate": 30.0,
        "hands": [{"id": 1, "type": kind, "confidence": confidence,
                   "palmPosition": mm(&((pts[0] + pts[9]) * 0.5)), "wrist": mm(&wrist)}],
        "pointables": pointables
    })
    .to_string()
}
