//! Headless Chromium driven over the Chrome DevTools Protocol: the operator console's page in
//! a real browser, with a video file as its camera (`--use-file-for-fake-video-capture`),
//! keys pressed as a person would, page values read and screenshots taken; and the console
//! process it opens ([`ConsoleProcess`]). Used by the console's browser test and by
//! `dexlfd bench console`.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::{json, Value};
use tungstenite::{Message, WebSocket};

#[derive(Debug, thiserror::Error)]
pub enum BrowserError {
    #[error(
        "no Chromium found (install Debian's `chromium`, `make chromium`, or set DEXLFD_CHROMIUM)"
    )]
    NotInstalled,
    #[error("Chromium: {0}")]
    Chromium(String),
    #[error("DevTools: {0}")]
    DevTools(String),
    #[error("the console: {0}")]
    Console(String),
    #[error("timed out after {secs:.0} s waiting for {what}")]
    Timeout { what: String, secs: f64 },
}

/// The Chromium binary: `DEXLFD_CHROMIUM`, else `chromium`, `chromium-browser` or
/// `google-chrome` on the PATH.
pub fn chromium_binary() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("DEXLFD_CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    for dir in std::env::split_paths(&path) {
        for name in ["chromium", "chromium-browser", "google-chrome"] {
            let p = dir.join(name);
            if p.is_file() {
                return Some(p);
            }
        }
    }
    None
}

/// How the browser is started.
#[derive(Debug, Clone)]
pub struct BrowserOptions {
    /// A `.y4m` (or `.mjpeg`) file played as the camera; `None`: Chromium's test pattern.
    pub fake_video: Option<PathBuf>,
    pub window: (u32, u32),
}

impl Default for BrowserOptions {
    fn default() -> Self {
        BrowserOptions {
            fake_video: None,
            window: (1280, 800),
        }
    }
}

/// A headless Chromium with one page, closed on drop.
pub struct Browser {
    child: Child,
    ws: WebSocket<TcpStream>,
    next_id: u64,
    profile: PathBuf,
}

impl Browser {
    /// Starts Chromium on `url`, with the camera allowed without asking.
    pub fn launch(url: &str, o: &BrowserOptions) -> Result<Self, BrowserError> {
        let bin = chromium_binary().ok_or(BrowserError::NotInstalled)?;
        let profile = std::env::temp_dir().join(format!(
            "dexlfd-chromium-{}-{:016x}",
            std::process::id(),
            rand::random::<u64>()
        ));
        let mut c = Command::new(&bin);
        c.args([
            "--headless=new",
            "--no-sandbox",
            "--no-first-run",
            "--no-default-browser-check",
            "--disable-dev-shm-usage",
            "--remote-debugging-port=0",
            "--remote-allow-origins=*",
            // WebGL for the embedded rerun viewer, in software without a GPU.
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            "--use-fake-ui-for-media-stream",
            "--use-fake-device-for-media-stream",
            "--autoplay-policy=no-user-gesture-required",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("--window-size={},{}", o.window.0, o.window.1));
        if let Some(v) = &o.fake_video {
            c.arg(format!("--use-file-for-fake-video-capture={}", v.display()));
        }
        // Its own process group, so that closing it ends every process it started.
        std::os::unix::process::CommandExt::process_group(&mut c, 0);
        c.arg(url)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        let mut child = c
            .spawn()
            .map_err(|e| BrowserError::Chromium(format!("{}: {e}", bin.display())))?;
        // "DevTools listening on ws://127.0.0.1:PORT/devtools/browser/ID" on stderr.
        let stderr = child.stderr.take().expect("piped stderr");
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let mut tx = Some(tx);
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                if let Some(rest) = line.split("DevTools listening on ").nth(1) {
                    if let Some(tx) = tx.take() {
                        let _ = tx.send(rest.trim().to_string());
                    }
                }
            }
        });
        let browser_ws = match rx.recv_timeout(Duration::from_secs(30)) {
            Ok(u) => u,
            Err(_) => {
                let _ = child.kill();
                return Err(BrowserError::Chromium(
                    "did not report its DevTools address within 30 s".into(),
                ));
            }
        };
        let port: u16 = browser_ws
            .trim_start_matches("ws://")
            .split(['/', ':'])
            .nth(1)
            .and_then(|p| p.parse().ok())
            .ok_or_else(|| BrowserError::DevTools(format!("address {browser_ws}")))?;
        let page_ws = page_target(port)?;
        let stream = TcpStream::connect(("127.0.0.1", port))
            .map_err(|e| BrowserError::DevTools(e.to_string()))?;
        let (ws, _) = tungstenite::client(page_ws.as_str(), stream)
            .map_err(|e| BrowserError::DevTools(e.to_string()))?;
        let mut b = Browser {
            child,
            ws,
            next_id: 1,
            profile,
        };
        b.call("Runtime.enable", json!({}))?;
        Ok(b)
    }

    /// One DevTools command; its result.
    pub fn call(&mut self, method: &str, params: Value) -> Result<Value, BrowserError> {
        let id = self.next_id;
        self.next_id += 1;
        self.ws
            .send(Message::text(
                json!({"id": id, "method": method, "params": params}).to_string(),
            ))
            .map_err(|e| BrowserError::DevTools(e.to_string()))?;
        loop {
            let msg = self
                .ws
                .read()
                .map_err(|e| BrowserError::DevTools(e.to_string()))?;
            let Message::Text(t) = msg else { continue };
            let v: Value = serde_json::from_str(t.as_str())
                .map_err(|e| BrowserError::DevTools(e.to_string()))?;
            if v.get("id").and_then(Value::as_u64) != Some(id) {
                continue; // an event
            }
            if let Some(e) = v.get("error") {
                return Err(BrowserError::DevTools(format!("{method}: {e}")));
            }
            return Ok(v.get("result").cloned().unwrap_or(Value::Null));
        }
    }

    /// Evaluates a JavaScript expression in the page; its value (JSON).
    pub fn eval(&mut self, expr: &str) -> Result<Value, BrowserError> {
        let r = self.call(
            "Runtime.evaluate",
            json!({"expression": expr, "returnByValue": true, "awaitPromise": true}),
        )?;
        if let Some(e) = r.get("exceptionDetails") {
            return Err(BrowserError::DevTools(format!("{expr}: {e}")));
        }
        Ok(r.pointer("/result/value").cloned().unwrap_or(Value::Null))
    }

    /// Polls `expr` until it is truthy; its value.
    pub fn wait_for(&mut self, expr: &str, timeout: Duration) -> Result<Value, BrowserError> {
        let t0 = Instant::now();
        loop {
            let v = self.eval(expr)?;
            let truthy = match &v {
                Value::Null => false,
                Value::Bool(b) => *b,
                Value::Number(n) => n.as_f64() != Some(0.0),
                Value::String(s) => !s.is_empty(),
                _ => true,
            };
            if truthy {
                return Ok(v);
            }
            if t0.elapsed() > timeout {
                return Err(BrowserError::Timeout {
                    what: expr.to_string(),
                    secs: timeout.as_secs_f64(),
                });
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// Waits for `cond`, a JavaScript condition over `s`, the console page's state
    /// (`window.consoleState`: `hud`, `acks`, `framesSent`, `camera`); on a timeout the error
    /// carries the page's state.
    pub fn wait_console(&mut self, cond: &str, timeout: Duration) -> Result<(), BrowserError> {
        let expr = format!(
            "(() => {{ const s = window.consoleState; return !!(s && s.hud && ({cond})); }})()"
        );
        match self.wait_for(&expr, timeout) {
            Ok(_) => Ok(()),
            Err(BrowserError::Timeout { secs, .. }) => {
                let st = self
                    .eval("JSON.stringify({acks: window.consoleState.acks, sent: window.consoleState.framesSent, camera: window.consoleState.camera, hud: window.consoleState.hud})")
                    .unwrap_or_default();
                Err(BrowserError::Timeout {
                    what: format!("{cond} (the page: {st})"),
                    secs,
                })
            }
            Err(e) => Err(e),
        }
    }

    /// Presses `key` on the console page itself, as after a click on its panel (keys typed
    /// while the embedded viewer has the focus go to the viewer).
    pub fn press_on_page(&mut self, key: &str) -> Result<(), BrowserError> {
        self.eval("document.activeElement && document.activeElement.blur(); window.focus(); true")?;
        self.press(key)
    }

    /// Presses and releases a key, as typed on the page: `" "` (space), `"d"`, `"r"`, `"q"`.
    pub fn press(&mut self, key: &str) -> Result<(), BrowserError> {
        let (code, vk) = match key {
            " " => ("Space".to_string(), 32),
            k if k.len() == 1 => {
                let c = k.chars().next().unwrap_or('a').to_ascii_uppercase();
                (format!("Key{c}"), c as u32)
            }
            k => (k.to_string(), 0),
        };
        for kind in ["keyDown", "keyUp"] {
            let mut p = json!({"type": kind, "key": key, "code": code,
                "windowsVirtualKeyCode": vk, "nativeVirtualKeyCode": vk});
            if kind == "keyDown" {
                p["text"] = json!(key);
            }
            self.call("Input.dispatchKeyEvent", p)?;
        }
        Ok(())
    }

    /// A PNG screenshot of the page.
    pub fn screenshot(&mut self, png: &Path) -> Result<(), BrowserError> {
        let r = self.call("Page.captureScreenshot", json!({"format": "png"}))?;
        let data = r
            .get("data")
            .and_then(Value::as_str)
            .ok_or_else(|| BrowserError::DevTools("no screenshot data".into()))?;
        let bytes = decode_base64(data)
            .ok_or_else(|| BrowserError::DevTools("screenshot data is not base64".into()))?;
        std::fs::write(png, bytes)
            .map_err(|e| BrowserError::Chromium(format!("writing {}: {e}", png.display())))
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = self.ws.close(None);
        // Chromium's renderer, GPU and utility processes are in its process group.
        let _ = Command::new("kill")
            .args(["-KILL", "--", &format!("-{}", self.child.id())])
            .stderr(Stdio::null())
            .status();
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_dir_all(&self.profile);
    }
}

/// A `dexlfd teleop --console ...` process and its page's address (read from its stderr).
pub struct ConsoleProcess {
    child: Child,
    url: String,
    stderr: std::sync::mpsc::Receiver<String>,
}

impl ConsoleProcess {
    /// `exe teleop --console` on any free port, with a short countdown and the JSON lines
    /// (the latency) on stdout: the command line the test and the benchmark start from.
    pub fn command(exe: &Path) -> Command {
        let mut c = Command::new(exe);
        c.args(["teleop", "--console", "--console-port", "0"])
            .args(["--countdown", "0.5", "--json"]);
        c
    }

    /// Starts `cmd` (a `dexlfd teleop --console` command line; its stdout and stderr are taken
    /// here) and waits for the page's address. `echo`: also print its stderr lines (but
    /// MediaPipe's warnings) as they come.
    pub fn spawn(mut cmd: Command, echo: bool) -> Result<Self, BrowserError> {
        let mut child = cmd
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| BrowserError::Console(e.to_string()))?;
        let (tx, rx) = std::sync::mpsc::channel::<String>();
        let stderr = child.stderr.take().expect("piped stderr");
        std::thread::spawn(move || {
            for l in BufReader::new(stderr).lines().map_while(Result::ok) {
                if echo && !l.starts_with("W0000") {
                    eprintln!("teleop: {l}");
                }
                let _ = tx.send(l);
            }
        });
        let url = loop {
            let l = rx
                .recv_timeout(Duration::from_secs(120))
                .map_err(|_| BrowserError::Console("it printed no address within 120 s".into()))?;
            if let Some(rest) = l.strip_prefix("operator console: ") {
                break rest
                    .split_whitespace()
                    .next()
                    .unwrap_or_default()
                    .to_string();
            }
        };
        Ok(ConsoleProcess {
            child,
            url,
            stderr: rx,
        })
    }

    pub fn url(&self) -> &str {
        &self.url
    }

    /// Waits up to `timeout` for the session to end by itself; its stdout, or an error with
    /// its output when it failed.
    pub fn finish(mut self, timeout: Duration) -> Result<String, BrowserError> {
        let t0 = Instant::now();
        let status = loop {
            if let Some(s) = self
                .child
                .try_wait()
                .map_err(|e| BrowserError::Console(e.to_string()))?
            {
                break s;
            }
            if t0.elapsed() > timeout {
                let _ = self.child.kill();
                return Err(BrowserError::Timeout {
                    what: "the console session to end".into(),
                    secs: timeout.as_secs_f64(),
                });
            }
            std::thread::sleep(Duration::from_millis(100));
        };
        let mut stdout = String::new();
        if let Some(mut o) = self.child.stdout.take() {
            let _ = o.read_to_string(&mut stdout);
        }
        if !status.success() {
            let stderr: Vec<String> = self.stderr.try_iter().collect();
            return Err(BrowserError::Console(format!(
                "{status}\nstdout:\n{stdout}\nstderr:\n{}",
                stderr.join("\n")
            )));
        }
        Ok(stdout)
    }
}

impl Drop for ConsoleProcess {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// The DevTools WebSocket address of the browser's first page (`/json/list`).
fn page_target(port: u16) -> Result<String, BrowserError> {
    let t0 = Instant::now();
    loop {
        let list = http_get(port, "/json/list")?;
        if let Ok(Value::Array(targets)) = serde_json::from_str::<Value>(&list) {
            if let Some(ws) = targets
                .iter()
                .find(|t| t.get("type").and_then(Value::as_str) == Some("page"))
                .and_then(|t| t.get("webSocketDebuggerUrl"))
                .and_then(Value::as_str)
            {
                return Ok(ws.to_string());
            }
        }
        if t0.elapsed() > Duration::from_secs(15) {
            return Err(BrowserError::DevTools(format!("no page in {list}")));
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// The body of `GET path` on 127.0.0.1:`port` (read to its Content-Length: DevTools keeps
/// the connection open).
fn http_get(port: u16, path: &str) -> Result<String, BrowserError> {
    let err = |e: std::io::Error| BrowserError::DevTools(e.to_string());
    let mut s = TcpStream::connect(("127.0.0.1", port)).map_err(err)?;
    s.set_read_timeout(Some(Duration::from_secs(10)))
        .map_err(err)?;
    write!(
        s,
        "GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nConnection: close\r\n\r\n"
    )
    .map_err(err)?;
    let mut r = BufReader::new(s);
    let mut length = None;
    loop {
        let mut line = String::new();
        if r.read_line(&mut line).map_err(err)? == 0 {
            break;
        }
        let line = line.trim_end();
        if line.is_empty() {
            break;
        }
        if let Some((k, v)) = line.split_once(':') {
            if k.eq_ignore_ascii_case("content-length") {
                length = v.trim().parse::<usize>().ok();
            }
        }
    }
    let mut body = Vec::new();
    match length {
        Some(n) => {
            body.resize(n, 0);
            r.read_exact(&mut body).map_err(err)?;
        }
        None => {
            r.read_to_end(&mut body).map_err(err)?;
        }
    }
    Ok(String::from_utf8_lossy(&body).into_owned())
}

/// Standard base64 (with padding) to bytes.
fn decode_base64(s: &str) -> Option<Vec<u8>> {
    let val = |c: u8| -> Option<u32> {
        Some(match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            _ => return None,
        } as u32)
    };
    let bytes: Vec<u8> = s.bytes().filter(|c| !c.is_ascii_whitespace()).collect();
    let mut out = Vec::with_capacity(bytes.len() / 4 * 3);
    for chunk in bytes.chunks(4) {
        let pad = chunk.iter().rev().take_while(|&&c| c == b'=').count();
        let mut n = 0u32;
        for (i, &c) in chunk.iter().enumerate() {
            let v = if c == b'=' { 0 } else { val(c)? };
            n |= v << (18 - 6 * i);
        }
        let take = chunk.len() - 1 - pad.min(chunk.len() - 1);
        out.extend_from_slice(&n.to_be_bytes()[1..1 + take]);
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::decode_base64;

    #[test]
    fn base64_decodes_with_and_without_padding() {
        assert_eq!(decode_base64("aGVsbG8=").unwrap(), b"hello");
        assert_eq!(decode_base64("aGk=").unwrap(), b"hi");
        assert_eq!(decode_base64("YWJj").unwrap(), b"abc");
        assert!(decode_base64("a$==").is_none());
    }
}
