//! The console's web server: one port that serves the operator page over HTTP and the
//! operator's WebSocket (`/ws`), on loopback unless told otherwise.
//!
//! Protocol, browser -> dexlfd:
//! - binary messages are camera frames: a 20-byte header (little-endian: `u32` frame id,
//!   `f64` the page's clock at capture in ms, `f64` the whole loop of the previous frame in
//!   ms, negative when unknown) and the JPEG;
//! - text messages are JSON: `{"key": "start" | "discard" | "reset" | "quit"}`, or
//!   `{"error": "..."}` (e.g. the camera was refused).
//!
//! dexlfd -> browser: JSON text, `{"type": "config", ...}` once per connection and
//! `{"type": "hud", ...}` after each frame (its `ack` releases the next frame) and when the
//! session's state changes.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, Receiver, Sender, TryRecvError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use tungstenite::Message;

/// The operator page (HTML, CSS and script in one file).
const PAGE: &str = include_str!("page.html");

/// A key of the operator (or the page's buttons).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Key {
    /// Space: start an episode after the countdown.
    Start,
    /// `d`: discard the running episode.
    Discard,
    /// `r`: discard and start again.
    Reset,
    /// `q`: end the session (finished episodes are kept).
    Quit,
}

/// One camera frame from the page.
#[derive(Debug, Clone)]
pub struct BrowserFrame {
    pub id: u32,
    /// When the server had the whole message.
    pub received: Instant,
    /// The whole loop (capture -> HUD back in the page) of the page's previous frame, ms.
    pub previous_loop_ms: Option<f64>,
    pub jpeg: Vec<u8>,
}

/// What the server passes on.
#[derive(Debug, Clone)]
pub enum Inbound {
    /// A page connected (a reload replaces the previous one).
    Connected,
    Frame(BrowserFrame),
    Key(Key),
    /// The page reported a problem (the camera refused or missing).
    PageError(String),
    /// The page's connection closed.
    Closed,
}

/// The running server.
pub struct ConsoleServer {
    addr: SocketAddr,
    inbox: Receiver<Inbound>,
    outbox: Arc<Mutex<Option<Sender<String>>>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl ConsoleServer {
    /// Listens on `bind:port` (port 0: any free one). `config` is the JSON object sent to
    /// every page that connects (its `type` is set here).
    pub fn start(bind: &str, port: u16, config: serde_json::Value) -> std::io::Result<Self> {
        let listener = TcpListener::bind((bind, port))?;
        listener.set_nonblocking(true)?;
        let addr = listener.local_addr()?;
        let (tx, inbox) = channel();
        let outbox: Arc<Mutex<Option<Sender<String>>>> = Arc::default();
        let stop = Arc::new(AtomicBool::new(false));
        let config = Arc::new(config_message(config));
        let thread = {
            let (outbox, stop) = (outbox.clone(), stop.clone());
            std::thread::Builder::new()
                .name("console-server".into())
                .spawn(move || {
                    accept_loop(
                        listener,
                        Shared {
                            tx,
                            outbox,
                            config,
                            stop,
                        },
                    )
                })?
        };
        Ok(ConsoleServer {
            addr,
            inbox,
            outbox,
            stop,
            thread: Some(thread),
        })
    }

    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The page's address (`http://ADDR/`).
    pub fn url(&self) -> String {
        format!("http://{}/", self.addr)
    }

    /// Waits up to `timeout` for the next message of the page.
    pub fn recv_timeout(&self, timeout: Duration) -> Option<Inbound> {
        self.inbox.recv_timeout(timeout).ok()
    }

    /// The next message of the page, if one is waiting.
    pub fn try_recv(&self) -> Option<Inbound> {
        self.inbox.try_recv().ok()
    }

    /// Sends a JSON message to the connected page (dropped when none is connected).
    pub fn send(&self, msg: &serde_json::Value) {
        if let Some(tx) = self.outbox.lock().expect("console outbox").as_ref() {
            let _ = tx.send(msg.to_string());
        }
    }
}

fn config_message(mut config: serde_json::Value) -> String {
    if let Some(o) = config.as_object_mut() {
        o.insert("type".into(), "config".into());
    }
    config.to_string()
}

impl Drop for ConsoleServer {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// What every connection's thread shares with the server.
#[derive(Clone)]
struct Shared {
    /// To the console source.
    tx: Sender<Inbound>,
    /// The sender of the connected page's outgoing messages.
    outbox: Arc<Mutex<Option<Sender<String>>>>,
    /// The configuration message for pages that connect.
    config: Arc<String>,
    stop: Arc<AtomicBool>,
}

fn accept_loop(listener: TcpListener, shared: Shared) {
    let mut workers: Vec<JoinHandle<()>> = Vec::new();
    while !shared.stop.load(Ordering::Relaxed) {
        match listener.accept() {
            Ok((stream, _)) => {
                let shared = shared.clone();
                if let Ok(w) = std::thread::Builder::new()
                    .name("console-conn".into())
                    .spawn(move || serve(stream, shared))
                {
                    workers.push(w);
                }
                workers.retain(|w| !w.is_finished());
            }
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                std::thread::sleep(Duration::from_millis(20))
            }
            Err(_) => std::thread::sleep(Duration::from_millis(20)),
        }
    }
    for w in workers {
        let _ = w.join();
    }
}

/// The request head of a connection, peeked (left in the socket for the WebSocket handshake).
fn peek_head(stream: &TcpStream) -> Option<String> {
    let mut buf = vec![0u8; 8192];
    let deadline = Instant::now() + Duration::from_secs(5);
    loop {
        let n = stream.peek(&mut buf).ok()?;
        let head = &buf[..n];
        if let Some(end) = head.windows(4).position(|w| w == b"\r\n\r\n") {
            return Some(String::from_utf8_lossy(&head[..end]).into_owned());
        }
        if n == 0 || n == buf.len() || Instant::now() > deadline {
            return None;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

fn serve(mut stream: TcpStream, shared: Shared) {
    let _ = stream.set_nonblocking(false);
    let Some(head) = peek_head(&stream) else {
        return;
    };
    let path = head.split_whitespace().nth(1).unwrap_or("/").to_string();
    let upgrade = head.lines().any(|l| {
        l.to_ascii_lowercase().starts_with("upgrade:")
            && l.to_ascii_lowercase().contains("websocket")
    });
    if upgrade && path.starts_with("/ws") {
        websocket(stream, shared);
        return;
    }
    // Plain HTTP: consume the head, answer, close.
    let mut sink = vec![0u8; head.len() + 4];
    let _ = stream.read_exact(&mut sink);
    let (status, kind, body) = match path.split('?').next().unwrap_or("/") {
        "/" | "/index.html" => ("200 OK", "text/html; charset=utf-8", PAGE.as_bytes()),
        _ => ("404 Not Found", "text/plain", &b"not found"[..]),
    };
    let _ = write!(
        stream,
        "HTTP/1.1 {status}\r\nContent-Type: {kind}\r\nContent-Length: {}\r\nCache-Control: no-store\r\nConnection: close\r\n\r\n",
        body.len()
    );
    let _ = stream.write_all(body);
}

fn websocket(stream: TcpStream, shared: Shared) {
    let Shared {
        tx,
        outbox,
        config,
        stop,
    } = shared;
    let Ok(mut ws) = tungstenite::accept(stream) else {
        return;
    };
    // A short read timeout lets the one thread of this connection also write the HUD.
    let _ = ws
        .get_mut()
        .set_read_timeout(Some(Duration::from_millis(2)));
    let _ = ws.get_mut().set_nodelay(true);
    let (out_tx, out_rx) = channel::<String>();
    // The newest page is the operator's: a reload replaces the previous connection.
    *outbox.lock().expect("console outbox") = Some(out_tx);
    if ws.send(Message::text(config.as_str())).is_err() {
        return;
    }
    let _ = tx.send(Inbound::Connected);
    loop {
        if stop.load(Ordering::Relaxed) {
            let _ = ws.close(None);
            let _ = ws.flush();
            break;
        }
        match ws.read() {
            Ok(Message::Binary(b)) => {
                if let Some(f) = parse_frame(&b) {
                    let _ = tx.send(Inbound::Frame(f));
                }
            }
            Ok(Message::Text(t)) => {
                if let Some(m) = parse_text(t.as_str()) {
                    let _ = tx.send(m);
                }
            }
            Ok(Message::Close(_)) => break,
            Ok(_) => {}
            Err(tungstenite::Error::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) => {}
            Err(_) => break,
        }
        let mut replaced = false;
        loop {
            match out_rx.try_recv() {
                Ok(msg) => {
                    if ws.send(Message::text(msg)).is_err() {
                        replaced = true;
                        break;
                    }
                }
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => {
                    replaced = true;
                    break;
                }
            }
        }
        if replaced {
            let _ = ws.close(None);
            let _ = ws.flush();
            return;
        }
    }
    let _ = tx.send(Inbound::Closed);
}

/// A frame message: the header of the module docs and the JPEG.
fn parse_frame(b: &[u8]) -> Option<BrowserFrame> {
    const HEAD: usize = 20;
    if b.len() <= HEAD {
        return None;
    }
    let id = u32::from_le_bytes(b[0..4].try_into().ok()?);
    let previous = f64::from_le_bytes(b[12..20].try_into().ok()?);
    Some(BrowserFrame {
        id,
        received: Instant::now(),
        previous_loop_ms: (previous.is_finite() && previous >= 0.0).then_some(previous),
        jpeg: b[HEAD..].to_vec(),
    })
}

fn parse_text(t: &str) -> Option<Inbound> {
    let v: serde_json::Value = serde_json::from_str(t).ok()?;
    if let Some(k) = v.get("key").and_then(|k| k.as_str()) {
        return Some(Inbound::Key(match k {
            "start" => Key::Start,
            "discard" => Key::Discard,
            "reset" => Key::Reset,
            "quit" => Key::Quit,
            _ => return None,
        }));
    }
    v.get("error")
        .and_then(|e| e.as_str())
        .map(|e| Inbound::PageError(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_and_keys_parse_and_bad_messages_are_ignored() {
        let mut m = Vec::new();
        m.extend_from_slice(&7u32.to_le_bytes());
        m.extend_from_slice(&123.0f64.to_le_bytes());
        m.extend_from_slice(&(-1.0f64).to_le_bytes());
        m.extend_from_slice(b"\xff\xd8jpeg");
        let f = parse_frame(&m).unwrap();
        assert_eq!((f.id, f.previous_loop_ms, f.jpeg.len()), (7, None, 6));
        assert!(parse_frame(&m[..20]).is_none());
        assert!(matches!(
            parse_text(r#"{"key":"discard"}"#),
            Some(Inbound::Key(Key::Discard))
        ));
        assert!(parse_text(r#"{"key":"jump"}"#).is_none());
        assert!(parse_text("not json").is_none());
    }

    #[test]
    fn the_page_is_served_and_unknown_paths_are_404() {
        let s = ConsoleServer::start("127.0.0.1", 0, serde_json::json!({})).unwrap();
        let get = |path: &str| {
            let mut c = TcpStream::connect(s.addr()).unwrap();
            write!(c, "GET {path} HTTP/1.1\r\nHost: x\r\n\r\n").unwrap();
            let mut r = String::new();
            c.read_to_string(&mut r).unwrap();
            r
        };
        let page = get("/");
        assert!(page.starts_with("HTTP/1.1 200"), "{page:.80}");
        assert!(page.contains("getUserMedia"));
        assert!(get("/nothing").starts_with("HTTP/1.1 404"));
    }
}
