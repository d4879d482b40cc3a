//! Hand sources: anything that yields timestamped [`HandFrame`]s.
//!
//! - [`VideoSource`]: a video file or camera through MediaPipe Hands (via `dexlfd-sim`'s
//!   embedded interpreter);
//! - [`LmcSource`]: the Leap Motion service, live over its WebSocket protocol;
//! - [`Replay`]: recorded frames — dexlfd keypoint logs, `.npz` keypoint arrays, Leap Motion
//!   frame logs;
//! - [`Tee`]: any source, also written to a keypoint log as it runs, so a live session can
//!   be replayed exactly.
//!
//! A source yields [`SourceItem`]s: frames (with or without a hand: a frame where the tracker
//! found no hand is kept and marked, never dropped), episode markers, and notices (a tracker
//! that disconnected and came back).

use std::collections::VecDeque;
use std::path::{Path, PathBuf};

use crate::tracking::{TrackerConfig, TrackingError, VideoTracker};
use dexlfd_retarget::Handedness;

use crate::keypoints::{
    read_log_items, read_npz, HandFrame, HandednessRule, KeypointFileError, LogWriter,
};
use crate::lmc::{read_lmc_log, HandChoice, LmcClient, LmcError, LmcEvent, Reconnect};

/// One thing a source produces.
#[derive(Debug, Clone, PartialEq)]
#[allow(clippy::large_enum_variant)] // frames are the common case; no box per frame
pub enum SourceItem {
    Frame(HandFrame),
    /// An episode boundary at this time (from a keypoint log's marker lines).
    Marker {
        t_secs: f64,
    },
    /// Something the operator should know (e.g. the tracker dropped and reconnected).
    Notice(String),
    /// The operator threw the running episode away (the console's `d` key): it ends
    /// unwritten, and no episode starts until the next marker.
    Discard {
        t_secs: f64,
    },
}

/// Errors of hand sources.
#[derive(Debug, thiserror::Error)]
pub enum SourceError {
    #[error(transparent)]
    Keypoints(#[from] KeypointFileError),
    #[error(transparent)]
    Tracking(#[from] TrackingError),
    #[error(transparent)]
    Lmc(#[from] LmcError),
    /// The operator console could not start.
    #[error("the operator console: {0}")]
    Console(String),
    /// A source that renders the hand could not load the hand model.
    #[error("the Shadow hand model: {0}")]
    Model(String),
}

/// What a closed-loop source (an operator who watches the simulation, [`crate::operator`])
/// is shown of a running episode after its reset and after each control step.
pub struct Seen<'a> {
    /// The episode's index and the step just taken (0: the reset).
    pub episode: usize,
    pub step: usize,
    /// Source time of that step, seconds.
    pub t_secs: f64,
    pub observation: &'a [f64],
    pub achieved_goal: &'a [f64],
    /// The episode's target (never a hindsight goal: those are set after the episode).
    pub desired_goal: &'a [f64],
    /// The task being teleoperated (its action scaling, joint limits, spec).
    pub env: &'a dyn dexlfd_sim::TeleopEnv,
}

/// A stream of hand frames.
pub trait HandSource {
    /// The next item, or `None` at the end of the stream.
    fn next_item(&mut self) -> Result<Option<SourceItem>, SourceError>;
    /// What this source is, for metadata and logs: `video:FILE`, `lmc:URL`, `keypoints:FILE`.
    fn describe(&self) -> String;
    /// The kind recorded in episode metadata (`video`, `lmc`, `keypoints`, `camera`).
    fn kind(&self) -> &'static str;
    /// The file behind a replayed source.
    fn path(&self) -> Option<&Path> {
        None
    }
    /// Nominal frames per second, when known.
    fn fps(&self) -> Option<f64> {
        None
    }
    /// Frames in the whole stream, when known (for progress bars).
    fn len_hint(&self) -> Option<usize> {
        None
    }
    /// Milliseconds spent inside the tracker (decoding and detection) so far.
    fn tracker_ms(&self) -> f64 {
        0.0
    }
    /// The session's state, for closed-loop sources: `Some` after an episode's reset and each
    /// of its control steps, `None` once when no episode is running any more. Open-loop
    /// sources (video, logs, a person in front of a camera) ignore it.
    fn observe(&mut self, _seen: Option<&Seen<'_>>) {}
    /// What the user should know once the stream has ended (e.g. "two hands were in view"),
    /// one line each, for the session summary.
    fn closing_notices(&mut self) -> Vec<String> {
        Vec::new()
    }
    /// Settings of the source to record in each episode's metadata (`extra`), e.g. an
    /// operator's reaction delay.
    fn metadata(&self) -> Vec<(String, String)> {
        Vec::new()
    }
    /// Told when an episode ends, written or not (the operator console counts the demos
    /// kept).
    fn episode_ended(&mut self, _ended: &EpisodeEnd<'_>) {}
}

/// How an episode ended, as [`HandSource::episode_ended`] is told.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeEnd<'a> {
    pub index: usize,
    pub written: bool,
    pub success: bool,
    /// `horizon`, `tracking-lost`, `discarded`, `marker-before-horizon`, `source-ended`, ...
    pub reason: &'a str,
}

/// A borrowed source is a source (so a [`Tee`] can wrap a `&mut dyn HandSource`).
impl<S: HandSource + ?Sized> HandSource for &mut S {
    fn next_item(&mut self) -> Result<Option<SourceItem>, SourceError> {
        (**self).next_item()
    }
    fn describe(&self) -> String {
        (**self).describe()
    }
    fn kind(&self) -> &'static str {
        (**self).kind()
    }
    fn path(&self) -> Option<&Path> {
        (**self).path()
    }
    fn fps(&self) -> Option<f64> {
        (**self).fps()
    }
    fn len_hint(&self) -> Option<usize> {
        (**self).len_hint()
    }
    fn tracker_ms(&self) -> f64 {
        (**self).tracker_ms()
    }
    fn observe(&mut self, seen: Option<&Seen<'_>>) {
        (**self).observe(seen)
    }
    fn metadata(&self) -> Vec<(String, String)> {
        (**self).metadata()
    }
    fn episode_ended(&mut self, ended: &EpisodeEnd<'_>) {
        (**self).episode_ended(ended)
    }
    fn closing_notices(&mut self) -> Vec<String> {
        (**self).closing_notices()
    }
}

/// Recorded items replayed in order.
pub struct Replay {
    items: VecDeque<SourceItem>,
    kind: &'static str,
    path: PathBuf,
    fps: Option<f64>,
    frames: usize,
}

impl Replay {
    /// A dexlfd keypoint log (`.jsonl`, with its markers) or `.npz` keypoint arrays.
    pub fn keypoints(path: &Path, rule: HandednessRule) -> Result<Self, SourceError> {
        let items: Vec<SourceItem> = match path.extension().and_then(|e| e.to_str()) {
            Some("npz") => read_npz(path, rule)?
                .into_iter()
                .map(SourceItem::Frame)
                .collect(),
            Some("jsonl") => read_log_items(path)?,
            _ => {
                return Err(KeypointFileError::UnknownType {
                    path: path.to_path_buf(),
                }
                .into())
            }
        };
        Ok(Self::from_items(items, "keypoints", path))
    }

    /// A Leap Motion frame log.
    pub fn lmc_log(path: &Path, choice: HandChoice) -> Result<Self, SourceError> {
        let items = read_lmc_log(path, choice)?
            .into_iter()
            .map(SourceItem::Frame)
            .collect();
        Ok(Self::from_items(items, "lmc-log", path))
    }

    /// Items already in memory; `kind` and `path` are what the episode metadata records.
    pub fn from_items(items: Vec<SourceItem>, kind: &'static str, path: &Path) -> Self {
        let frames: Vec<f64> = items
            .iter()
            .filter_map(|i| match i {
                SourceItem::Frame(f) => Some(f.t_secs),
                _ => None,
            })
            .collect();
        let fps = (frames.len() > 1)
            .then(|| (frames.len() - 1) as f64 / (frames[frames.len() - 1] - frames[0]))
            .filter(|f| f.is_finite() && *f > 0.0);
        Replay {
            frames: frames.len(),
            items: items.into(),
            kind,
            path: path.to_path_buf(),
            fps,
        }
    }
}

impl HandSource for Replay {
    fn next_item(&mut self) -> Result<Option<SourceItem>, SourceError> {
        Ok(self.items.pop_front())
    }
    fn describe(&self) -> String {
        format!("{}:{}", self.kind, self.path.display())
    }
    fn kind(&self) -> &'static str {
        self.kind
    }
    fn path(&self) -> Option<&Path> {
        Some(&self.path)
    }
    fn fps(&self) -> Option<f64> {
        self.fps
    }
    fn len_hint(&self) -> Option<usize> {
        Some(self.frames)
    }
}

/// A video file or camera through MediaPipe Hands.
pub struct VideoSource {
    tracker: VideoTracker,
    rule: HandednessRule,
    path: Option<PathBuf>,
    tracker_ms: f64,
}

impl VideoSource {
    pub fn file(
        path: &Path,
        cfg: &TrackerConfig,
        rule: HandednessRule,
    ) -> Result<Self, SourceError> {
        Ok(VideoSource {
            tracker: VideoTracker::open_file(path, cfg)?,
            rule,
            path: Some(path.to_path_buf()),
            tracker_ms: 0.0,
        })
    }

    /// Camera `index`. A webcam image is usually shown mirrored but captured unmirrored, so
    /// `flip` is the usual rule here too.
    pub fn camera(
        index: u32,
        cfg: &TrackerConfig,
        rule: HandednessRule,
    ) -> Result<Self, SourceError> {
        Ok(VideoSource {
            tracker: VideoTracker::open_camera(index, cfg)?,
            rule,
            path: None,
            tracker_ms: 0.0,
        })
    }
}

impl HandSource for VideoSource {
    fn next_item(&mut self) -> Result<Option<SourceItem>, SourceError> {
        let Some(f) = self.tracker.next_frame()? else {
            return Ok(None);
        };
        self.tracker_ms += f.decode_ms + f.track_ms;
        Ok(Some(SourceItem::Frame(f.hand_frame(self.rule))))
    }
    fn describe(&self) -> String {
        match &self.path {
            Some(p) => format!("video:{}", p.display()),
            None => self.tracker.name().replace(' ', ":"),
        }
    }
    fn kind(&self) -> &'static str {
        if self.path.is_some() {
            "video"
        } else {
            "camera"
        }
    }
    fn path(&self) -> Option<&Path> {
        self.path.as_deref()
    }
    fn fps(&self) -> Option<f64> {
        Some(self.tracker.info().fps)
    }
    fn len_hint(&self) -> Option<usize> {
        Some(self.tracker.info().frames).filter(|&n| n > 0)
    }
    fn tracker_ms(&self) -> f64 {
        self.tracker_ms
    }
    fn closing_notices(&mut self) -> Vec<String> {
        let mut notes = Vec::new();
        let info = self.tracker.info();
        if info.rotation_deg != 0 {
            notes.push(format!(
                "the video carries an orientation flag of {} degrees: its frames were turned \
                 upright ({}x{}) before tracking",
                info.rotation_deg, info.width, info.height
            ));
        }
        match self.tracker.survey() {
            Ok(s) if s.two_hands > 0 => {
                let side = |want: Handedness| {
                    s.followed
                        .iter()
                        .filter(|(label, _)| !label.is_empty() && self.rule.apply(label) == want)
                        .map(|(_, n)| n)
                        .sum::<usize>()
                };
                let (right, left) = (side(Handedness::Right), side(Handedness::Left));
                notes.push(format!(
                    "two hands were in view in {} of {} frames checked (every {}th): the tracker \
                     followed one hand at a time, the right one in {right} and the left one in \
                     {left} of them; keep one hand in view",
                    s.two_hands,
                    s.surveyed,
                    VideoTracker::SURVEY_EVERY
                ));
            }
            Ok(_) => {}
            Err(e) => notes.push(format!("the two-hand check failed: {e}")),
        }
        notes
    }
}

/// The Leap Motion service, live.
pub struct LmcSource {
    client: LmcClient,
}

impl LmcSource {
    pub fn connect(url: &str, choice: HandChoice, policy: Reconnect) -> Result<Self, SourceError> {
        Ok(LmcSource {
            client: LmcClient::connect(url, choice, policy)?,
        })
    }

    pub fn client_mut(&mut self) -> &mut LmcClient {
        &mut self.client
    }
}

impl HandSource for LmcSource {
    fn next_item(&mut self) -> Result<Option<SourceItem>, SourceError> {
        Ok(Some(match self.client.next_event()? {
            LmcEvent::Frame(f) => SourceItem::Frame(f),
            LmcEvent::Disconnected(why) => {
                SourceItem::Notice(format!("Leap Motion connection lost ({why}); reconnecting"))
            }
            LmcEvent::Reconnected { secs, attempts } => SourceItem::Notice(format!(
                "Leap Motion reconnected after {secs:.1} s ({attempts} attempts)"
            )),
        }))
    }
    fn describe(&self) -> String {
        format!("lmc:{}", self.client.url())
    }
    fn kind(&self) -> &'static str {
        "lmc"
    }
}

/// A source that also writes every frame and marker to a keypoint log.
pub struct Tee<S: HandSource> {
    inner: S,
    log: LogWriter,
}

impl<S: HandSource> Tee<S> {
    pub fn new(inner: S, log_path: &Path) -> Result<Self, SourceError> {
        let log = LogWriter::create(log_path, &inner.describe(), inner.fps())?;
        Ok(Tee { inner, log })
    }

    /// Syncs the log; returns the frames written.
    pub fn finish(self) -> Result<usize, SourceError> {
        Ok(self.log.finish()?)
    }
}

impl<S: HandSource> HandSource for Tee<S> {
    fn next_item(&mut self) -> Result<Option<SourceItem>, SourceError> {
        let item = self.inner.next_item()?;
        match &item {
            Some(SourceItem::Frame(f)) => self.log.write(f)?,
            // A replay of the log cannot tell a discard from a marker that came early: both
            // end the episode unwritten.
            Some(SourceItem::Marker { t_secs } | SourceItem::Discard { t_secs }) => {
                self.log.write_marker(*t_secs)?
            }
            _ => {}
        }
        Ok(item)
    }
    fn describe(&self) -> String {
        self.inner.describe()
    }
    fn kind(&self) -> &'static str {
        self.inner.kind()
    }
    fn path(&self) -> Option<&Path> {
        self.inner.path()
    }
    fn fps(&self) -> Option<f64> {
        self.inner.fps()
    }
    fn len_hint(&self) -> Option<usize> {
        self.inner.len_hint()
    }
    fn tracker_ms(&self) -> f64 {
        self.inner.tracker_ms()
    }
    fn observe(&mut self, seen: Option<&Seen<'_>>) {
        self.inner.observe(seen)
    }
    fn metadata(&self) -> Vec<(String, String)> {
        self.inner.metadata()
    }
    fn episode_ended(&mut self, ended: &EpisodeEnd<'_>) {
        self.inner.episode_ended(ended)
    }
    fn closing_notices(&mut self) -> Vec<String> {
        self.inner.closing_notices()
    }
}
