//! The operator console: live, goal-directed teleoperation from a browser.
//!
//! [`ConsoleSource`] is a [`HandSource`] that serves the operator page ([`server`]) and
//! takes its hand frames either from the page's camera (JPEG over the WebSocket, tracked
//! here by MediaPipe Hands) or from any other source (`lmc`, `webcam:N`), while the page's
//! keys start (after a countdown), discard and reset episodes. The session runs with
//! [`crate::session::Boundaries::Markers`]: a start key becomes the marker that arms the next
//! episode, a discard a [`SourceItem::Discard`]. Episodes are goal-directed: the operator
//! aims at the task's own target, shown in the page; no hindsight goal is set.
//!
//! After each frame the page gets the HUD (episode, time left, the distance to the target and
//! its threshold, live success, demos kept, the tracking state) and the latency of the
//! frame's path, which the page completes with the whole loop it measured ([`Latency`]).
//! [`browser`] drives the page in headless Chromium (the tests and `dexlfd bench console`).

pub mod browser;
pub mod server;

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use serde::Serialize;

use crate::keypoints::{HandFrame, HandednessRule};
use crate::source::{EpisodeEnd, HandSource, Seen, SourceError, SourceItem};
use crate::tracking::{ImageTracker, TrackerConfig};
use dexlfd_retarget::Handedness;
pub use server::{ConsoleServer, Inbound, Key};

/// Where the console's frames come from.
pub enum Frames {
    /// The page's camera, tracked here.
    Browser {
        tracker: Box<ImageTracker>,
        rule: HandednessRule,
    },
    /// Another source (the Leap Motion service, a local camera); the page shows and steers.
    Source(Box<dyn HandSource>),
}

/// The most the console's clock advances between two frames of the page, seconds. The page
/// sends a frame when the last one's HUD is back; a longer gap is the browser or the loop
/// stalling (a busy machine, a background tab), not the hand moving, so the simulation pauses
/// through it instead of running on held targets (and the stall is not a tracking loss). A
/// hand the tracker loses still arrives as frames without a hand.
pub const MAX_FRAME_GAP_SECS: f64 = 0.25;

/// Console settings.
#[derive(Debug, Clone)]
pub struct ConsoleConfig {
    /// The address the page is served on (loopback by default).
    pub bind: String,
    /// 0: any free port.
    pub port: u16,
    /// Seconds between the start key and the episode's start.
    pub countdown_secs: f64,
    /// Episodes of the session (`--episodes`), shown as the target.
    pub episodes: Option<usize>,
    pub task: String,
    /// The embedded rerun web viewer's ports (web page, gRPC), when one was started.
    pub viewer: Option<(u16, u16)>,
}

/// p50 and p95 of one part of the loop, milliseconds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Percentiles {
    pub p50: f64,
    pub p95: f64,
    pub n: usize,
}

impl Percentiles {
    pub fn of(xs: &[f64]) -> Self {
        if xs.is_empty() {
            return Percentiles::default();
        }
        let mut v = xs.to_vec();
        v.sort_by(f64::total_cmp);
        let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
        Percentiles {
            p50: at(0.5),
            p95: at(0.95),
            n: v.len(),
        }
    }
}

/// The latency of the console's frames, milliseconds, by part of the path:
/// - `tracked`: the frame received -> tracked (JPEG decode and MediaPipe);
/// - `stepped`: tracked -> the session is done with it (filter, retargeting, the control
///   steps due, the episode's records, the live view's logging);
/// - `whole_loop`: the page's capture of the frame -> its HUD back in the page (the above,
///   the JPEG encoding and both WebSocket hops; not the camera's own delay).
#[derive(Debug, Clone, Default, Serialize)]
pub struct Latency {
    pub tracked: Percentiles,
    pub stepped: Percentiles,
    pub whole_loop: Percentiles,
}

#[derive(Default)]
struct Samples {
    tracked: Vec<f64>,
    stepped: Vec<f64>,
    whole_loop: Vec<f64>,
}

/// The state of the episode the page shows.
#[derive(Debug, Clone, Default, Serialize)]
struct Hud {
    /// `waiting`, `countdown`, `armed` (waiting for a hand), `running`, `done`.
    phase: String,
    countdown: f64,
    episode: Option<usize>,
    step: usize,
    horizon: usize,
    time_left: f64,
    distance: Option<f64>,
    threshold: Option<f64>,
    /// The unit of the distance: `m` or `rad`.
    unit: String,
    success: bool,
    kept: usize,
    complete: usize,
    discarded: usize,
    episodes: Option<usize>,
    tracking: String,
    /// The last episode's outcome, e.g. `episode 2: success, kept`.
    last: String,
    notice: String,
    connected: bool,
}

/// The frame returned by the last `next_item`, until the session asks for the next item.
struct InFlight {
    id: Option<u32>,
    tracked_at: Instant,
}

/// The operator console as a hand source (see the module docs).
pub struct ConsoleSource {
    server: ConsoleServer,
    frames: Frames,
    cfg: ConsoleConfig,
    start: Instant,
    countdown_until: Option<Instant>,
    running: bool,
    pending: VecDeque<SourceItem>,
    in_flight: Option<InFlight>,
    hud: Hud,
    samples: Samples,
    quit: bool,
    tracker_ms: f64,
    two_hand_frames: usize,
    /// The last browser frame: when it arrived and its time on the session's clock.
    last_frame: Option<(Instant, f64)>,
    stalls: usize,
    longest_stall: f64,
}

impl ConsoleSource {
    /// Serves the page and takes frames from `frames`.
    pub fn start(frames: Frames, cfg: ConsoleConfig) -> Result<Self, SourceError> {
        let camera = matches!(frames, Frames::Browser { .. });
        let config = serde_json::json!({
            "camera": camera,
            "task": cfg.task,
            "episodes": cfg.episodes,
            "viewer": cfg.viewer.map(|(web, grpc)| serde_json::json!({"web": web, "grpc": grpc})),
        });
        let server = ConsoleServer::start(&cfg.bind, cfg.port, config).map_err(|e| {
            SourceError::Console(format!("cannot listen on {}:{}: {e}", cfg.bind, cfg.port))
        })?;
        let hud = Hud {
            phase: "waiting".into(),
            episodes: cfg.episodes,
            tracking: if camera { "no camera yet" } else { "no hand" }.into(),
            ..Hud::default()
        };
        Ok(ConsoleSource {
            server,
            frames,
            cfg,
            start: Instant::now(),
            countdown_until: None,
            running: false,
            pending: VecDeque::new(),
            in_flight: None,
            hud,
            samples: Samples::default(),
            quit: false,
            tracker_ms: 0.0,
            two_hand_frames: 0,
            last_frame: None,
            stalls: 0,
            longest_stall: 0.0,
        })
    }

    /// The page's address.
    pub fn url(&self) -> String {
        self.server.url()
    }

    /// The latency so far, by part (see [`Latency`]).
    pub fn latency(&self) -> Latency {
        Latency {
            tracked: Percentiles::of(&self.samples.tracked),
            stepped: Percentiles::of(&self.samples.stepped),
            whole_loop: Percentiles::of(&self.samples.whole_loop),
        }
    }

    /// The session's clock at wall time `at`: wall time, less the stalls (see [`MAX_FRAME_GAP_SECS`]).
    fn clock_at(&self, at: Instant) -> f64 {
        match self.last_frame {
            Some((wall, clock)) => {
                clock
                    + at.saturating_duration_since(wall)
                        .as_secs_f64()
                        .min(MAX_FRAME_GAP_SECS)
            }
            None => at.saturating_duration_since(self.start).as_secs_f64(),
        }
    }

    fn now_secs(&self) -> f64 {
        self.clock_at(Instant::now())
    }

    fn send_hud(&mut self, ack: Option<u32>) {
        if let Some(until) = self.countdown_until {
            self.hud.countdown = until
                .saturating_duration_since(Instant::now())
                .as_secs_f64();
        }
        let mut v = serde_json::to_value(&self.hud).unwrap_or_default();
        if let Some(o) = v.as_object_mut() {
            o.insert("type".into(), "hud".into());
            o.insert("ack".into(), ack.into());
            o.insert(
                "latency".into(),
                serde_json::to_value(self.latency()).unwrap_or_default(),
            );
        }
        self.server.send(&v);
    }

    /// The session is done with the frame of the last call: its latency, and the HUD (with
    /// the ack that lets the page send its next frame).
    fn finish_in_flight(&mut self) {
        if let Some(f) = self.in_flight.take() {
            if self.running {
                self.samples
                    .stepped
                    .push(f.tracked_at.elapsed().as_secs_f64() * 1e3);
            }
            self.send_hud(f.id);
        }
    }

    fn on_inbound(&mut self, m: Inbound) {
        match m {
            Inbound::Connected => {
                self.hud.connected = true;
                self.hud.notice.clear();
                self.send_hud(None);
            }
            Inbound::Closed => {
                self.hud.connected = false;
                self.pending.push_back(SourceItem::Notice(
                    "the console's page disconnected; open it again to go on (finished \
                     episodes are kept)"
                        .into(),
                ));
            }
            Inbound::PageError(e) => {
                self.hud.notice = e.clone();
                self.pending
                    .push_back(SourceItem::Notice(format!("the console's page: {e}")));
            }
            Inbound::Key(k) => self.on_key(k),
            // Frames are handled by next_item.
            Inbound::Frame(_) => {}
        }
    }

    fn on_key(&mut self, k: Key) {
        let t_secs = self.now_secs();
        match k {
            Key::Start if !self.running && self.countdown_until.is_none() => {
                self.countdown_until = Some(
                    Instant::now() + Duration::from_secs_f64(self.cfg.countdown_secs.max(0.0)),
                );
                self.hud.phase = "countdown".into();
            }
            Key::Start => {}
            Key::Discard | Key::Reset => {
                let active =
                    self.running || self.countdown_until.is_some() || self.hud.phase == "armed";
                if active {
                    self.pending.push_back(SourceItem::Discard { t_secs });
                }
                self.countdown_until = None;
                self.running = false;
                self.hud.phase = "waiting".into();
                if k == Key::Reset {
                    self.on_key(Key::Start);
                    return;
                }
            }
            Key::Quit => self.quit = true,
        }
        self.send_hud(None);
    }

    /// A tracked browser frame as a source frame, with the tracking state for the HUD.
    fn track_browser_frame(
        &mut self,
        f: server::BrowserFrame,
    ) -> Result<Option<HandFrame>, SourceError> {
        let t_secs = self.clock_at(f.received);
        if let Some((wall, _)) = self.last_frame {
            let gap = f.received.saturating_duration_since(wall).as_secs_f64();
            if gap > MAX_FRAME_GAP_SECS {
                self.stalls += 1;
                self.longest_stall = self.longest_stall.max(gap);
            }
        }
        self.last_frame = Some((f.received, t_secs));
        let Frames::Browser { tracker, rule } = &mut self.frames else {
            return Ok(None);
        };
        let rule = *rule;
        // The label MediaPipe gives the hand that the rule makes a right hand.
        let prefer = if rule.apply("Left") == Handedness::Right {
            "Left"
        } else {
            "Right"
        };
        let Some(t) = tracker.track(&f.jpeg, t_secs, prefer)? else {
            self.hud.notice = "a frame from the page was not an image".into();
            return Ok(None);
        };
        self.tracker_ms += t.frame.decode_ms + t.frame.track_ms;
        let frame = t.frame.hand_frame(rule);
        if frame.hand.is_some() && t.hands >= 2 {
            self.two_hand_frames += 1;
        }
        self.hud.tracking = tracking_state(&frame, t.hands);
        self.samples
            .tracked
            .push(f.received.elapsed().as_secs_f64() * 1e3);
        if let Some(ms) = f.previous_loop_ms {
            self.samples.whole_loop.push(ms);
        }
        self.in_flight = Some(InFlight {
            id: Some(f.id),
            tracked_at: Instant::now(),
        });
        Ok(Some(frame))
    }

    /// The countdown's end: the marker that arms the next episode.
    fn countdown_marker(&mut self) -> Option<SourceItem> {
        let until = self.countdown_until?;
        if Instant::now() < until {
            return None;
        }
        self.countdown_until = None;
        self.hud.phase = "armed".into();
        self.send_hud(None);
        Some(SourceItem::Marker {
            t_secs: self.now_secs(),
        })
    }
}

impl HandSource for ConsoleSource {
    fn next_item(&mut self) -> Result<Option<SourceItem>, SourceError> {
        self.finish_in_flight();
        loop {
            if let Some(item) = self.pending.pop_front() {
                return Ok(Some(item));
            }
            if self.quit {
                self.hud.phase = "done".into();
                self.send_hud(None);
                return Ok(None);
            }
            if let Some(m) = self.countdown_marker() {
                return Ok(Some(m));
            }
            if matches!(self.frames, Frames::Browser { .. }) {
                match self.server.recv_timeout(Duration::from_millis(50)) {
                    Some(Inbound::Frame(f)) => {
                        if let Some(frame) = self.track_browser_frame(f)? {
                            return Ok(Some(SourceItem::Frame(frame)));
                        }
                    }
                    Some(m) => self.on_inbound(m),
                    None if self.countdown_until.is_some() => self.send_hud(None),
                    None => {}
                }
                continue;
            }
            while let Some(m) = self.server.try_recv() {
                self.on_inbound(m);
            }
            if !self.pending.is_empty() || self.quit {
                continue;
            }
            let Frames::Source(inner) = &mut self.frames else {
                unreachable!("not the browser")
            };
            let item = inner.next_item()?;
            if let Some(SourceItem::Frame(f)) = &item {
                self.hud.tracking = tracking_state(f, 1);
                self.in_flight = Some(InFlight {
                    id: None,
                    tracked_at: Instant::now(),
                });
            }
            return Ok(item);
        }
    }

    fn describe(&self) -> String {
        match &self.frames {
            Frames::Browser { .. } => format!("console:browser camera at {}", self.url()),
            Frames::Source(s) => format!("console:{}", s.describe()),
        }
    }

    fn kind(&self) -> &'static str {
        match &self.frames {
            Frames::Browser { .. } => "browser-camera",
            Frames::Source(s) => s.kind(),
        }
    }

    fn tracker_ms(&self) -> f64 {
        match &self.frames {
            Frames::Browser { .. } => self.tracker_ms,
            Frames::Source(s) => s.tracker_ms(),
        }
    }

    fn observe(&mut self, seen: Option<&Seen<'_>>) {
        if let Frames::Source(s) = &mut self.frames {
            s.observe(seen);
        }
        match seen {
            Some(s) => {
                let spec = s.env.spec();
                let d = spec.distance(s.achieved_goal, s.desired_goal);
                self.running = true;
                self.hud.phase = "running".into();
                self.hud.episode = Some(s.episode);
                self.hud.step = s.step;
                self.hud.horizon = spec.horizon;
                self.hud.time_left = (spec.horizon.saturating_sub(s.step)) as f64 * spec.dt_secs;
                self.hud.distance = Some(d);
                self.hud.threshold = Some(spec.success_threshold);
                self.hud.unit = match spec.goal_distance {
                    dexlfd_sim::GoalDistance::Euclidean => "m",
                    _ => "rad",
                }
                .into();
                self.hud.success = d < spec.success_threshold;
            }
            None => {
                self.running = false;
                if self.hud.phase == "running" {
                    self.hud.phase = "waiting".into();
                }
            }
        }
    }

    fn episode_ended(&mut self, e: &EpisodeEnd<'_>) {
        if let Frames::Source(s) = &mut self.frames {
            s.episode_ended(e);
        }
        self.running = false;
        if e.reason == "discarded" {
            self.hud.discarded += 1;
        }
        if e.reason == "horizon" {
            self.hud.complete += 1;
        }
        if e.written {
            self.hud.kept += 1;
        }
        self.hud.last = format!(
            "episode {}: {} ({}){}",
            e.index,
            if e.success { "success" } else { "failure" },
            e.reason,
            if e.written { ", kept" } else { "" }
        );
        if self.hud.phase != "countdown" && self.hud.phase != "armed" {
            self.hud.phase = "waiting".into();
        }
        self.send_hud(None);
    }

    fn closing_notices(&mut self) -> Vec<String> {
        let mut n = match &mut self.frames {
            Frames::Source(s) => s.closing_notices(),
            Frames::Browser { .. } => Vec::new(),
        };
        if self.stalls > 0 {
            n.push(format!(
                "the page's frames stalled {} times (the longest {:.1} s): the simulation paused through them",
                self.stalls, self.longest_stall
            ));
        }
        if self.two_hand_frames > 0 {
            n.push(format!(
                "two hands were in view in {} frames: the console followed the right one",
                self.two_hand_frames
            ));
        }
        n
    }

    fn metadata(&self) -> Vec<(String, String)> {
        let mut m = match &self.frames {
            Frames::Source(s) => s.metadata(),
            Frames::Browser { .. } => Vec::new(),
        };
        m.push(("console".into(), "operator console (goal-directed)".into()));
        m
    }
}

impl Drop for ConsoleSource {
    fn drop(&mut self) {
        self.hud.phase = "done".into();
        self.send_hud(None);
    }
}

/// What the HUD says of a frame's hand, `hands` being how many the tracker found.
fn tracking_state(frame: &HandFrame, hands: usize) -> String {
    let Some(h) = &frame.hand else {
        return "no hand".into();
    };
    let side = match h.handedness {
        Handedness::Right => "right",
        Handedness::Left => "left",
    };
    if hands >= 2 {
        format!("two hands: using the {side} one")
    } else if h.handedness == Handedness::Left {
        "left hand: mirrored onto the right Shadow hand".into()
    } else {
        "right hand".into()
    }
}

/// The settings of the browser camera's tracker (two hands found, the right one followed).
pub fn browser_frames(cfg: &TrackerConfig, rule: HandednessRule) -> Result<Frames, SourceError> {
    Ok(Frames::Browser {
        tracker: Box::new(ImageTracker::new(cfg)?),
        rule,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_are_the_nearest_ranks() {
        let xs: Vec<f64> = (1..=100).map(f64::from).collect();
        let p = Percentiles::of(&xs);
        assert_eq!((p.p50, p.p95, p.n), (51.0, 95.0, 100));
        assert_eq!(Percentiles::of(&[]), Percentiles::default());
    }
}
