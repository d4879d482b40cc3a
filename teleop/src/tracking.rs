//! Hand tracking and hand video through the embedded interpreter: MediaPipe Hands (0.10.21,
//! the legacy `solutions.hands` API in video mode) on frames that OpenCV decodes from a file
//! or a camera, and the project's synthetic hand video (the Shadow hand rendered by PyBullet
//! at known joint angles, for end-to-end tests against ground truth).
//!
//! Python only decodes, detects and draws (`python/dexlfd_py/hand_video.py`); no Python type
//! leaves this module.

use std::path::{Path, PathBuf};

use pyo3::prelude::*;
use pyo3::types::PyDict;

use dexlfd_python::{import_module, with_python, Module, PythonError};

/// `python/dexlfd_py/hand_video.py`: MediaPipe and OpenCV on video, and the PyBullet renderer.
const HAND_VIDEO: Module = Module {
    name: "dexlfd_hand_video",
    file: "python/dexlfd_py/hand_video.py",
    code: include_str!("../../python/dexlfd_py/hand_video.py"),
};

/// MediaPipe Hands settings (its own defaults except `max_num_hands`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrackerConfig {
    /// 0 (lite) or 1 (full).
    pub model_complexity: u8,
    pub min_detection_confidence: f64,
    pub min_tracking_confidence: f64,
    /// Hands detected per frame; the first one is used.
    pub max_num_hands: usize,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        TrackerConfig {
            model_complexity: 1,
            min_detection_confidence: 0.5,
            min_tracking_confidence: 0.5,
            max_num_hands: 1,
        }
    }
}

/// Errors of video sources.
#[derive(Debug, Clone, thiserror::Error)]
pub enum TrackingError {
    #[error(transparent)]
    Python(#[from] PythonError),
    #[error("video file {path} does not exist")]
    Missing { path: PathBuf },
    #[error("{path} is a directory: --video takes one video file (record each of its videos in turn, e.g. `for f in {path}/*.mp4; do dexlfd record --video \"$f\" ...; done`)")]
    Directory { path: PathBuf },
    #[error("{source_name}: OpenCV cannot open it (not a video, an unsupported codec, or no such camera)")]
    Unreadable { source_name: String },
    #[error("tracker settings: {0}")]
    Config(String),
}

/// What the source says about itself.
#[derive(Debug, Clone, PartialEq)]
pub struct VideoInfo {
    /// Frames per second (30 when the container does not say).
    pub fps: f64,
    /// Frame count (0 for cameras and containers that do not say).
    pub frames: usize,
    /// Width and height of the upright frame (after the file's orientation flag).
    pub width: usize,
    pub height: usize,
    /// The file's orientation flag in degrees (0, 90, 180, 270), applied to every frame.
    pub rotation_deg: u32,
}

/// The two-hand survey of a video (every [`VideoTracker::SURVEY_EVERY`]-th frame through a
/// second detector that finds up to two hands).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct HandSurvey {
    pub surveyed: usize,
    /// Surveyed frames with two hands in view.
    pub two_hands: usize,
    /// Of those, the tracker's label of the hand it followed ("" when it found none), with
    /// the frame count.
    pub followed: Vec<(String, usize)>,
}

/// One decoded and tracked frame.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackedFrame {
    /// Seconds from the first frame (frame index / fps for files, the clock for cameras).
    pub t_secs: f64,
    /// MediaPipe world landmarks (21 x 3, metres, origin near the hand's centre), empty
    /// when no hand was detected.
    pub world: Vec<f64>,
    /// Image landmarks (21 x 3: x, y normalised to the image, z relative depth), empty
    /// without a hand.
    pub image: Vec<f64>,
    /// MediaPipe's handedness label ("Left"/"Right", for a mirrored image) and its score.
    pub label: String,
    pub score: f64,
    /// Milliseconds spent decoding the frame and running MediaPipe on it.
    pub decode_ms: f64,
    pub track_ms: f64,
}

impl TrackedFrame {
    pub fn detected(&self) -> bool {
        !self.world.is_empty()
    }
}

/// A video file or camera with MediaPipe Hands on every frame.
pub struct VideoTracker {
    obj: Py<PyAny>,
    info: VideoInfo,
    name: String,
}

impl VideoTracker {
    /// Opens a video file (anything OpenCV decodes: mp4, avi, gif, ...).
    pub fn open_file(path: &Path, cfg: &TrackerConfig) -> Result<Self, TrackingError> {
        if path.is_dir() {
            return Err(TrackingError::Directory {
                path: path.to_path_buf(),
            });
        }
        if !path.is_file() {
            return Err(TrackingError::Missing {
                path: path.to_path_buf(),
            });
        }
        Self::open(&path.to_string_lossy(), false, cfg)
    }

    /// Opens camera number `index` (live).
    pub fn open_camera(index: u32, cfg: &TrackerConfig) -> Result<Self, TrackingError> {
        Self::open(&index.to_string(), true, cfg)
    }

    fn open(source: &str, camera: bool, cfg: &TrackerConfig) -> Result<Self, TrackingError> {
        cfg.validate()?;
        let name = if camera {
            format!("camera {source}")
        } else {
            source.to_string()
        };
        let cfg = cfg.clone();
        let src = source.to_string();
        let (obj, info) = with_python("opening the video with MediaPipe Hands", move |py| {
            let m = import_module(py, &HAND_VIDEO)?;
            let obj = m.getattr("VideoTracker")?.call1((
                src,
                camera,
                cfg.model_complexity,
                cfg.min_detection_confidence,
                cfg.min_tracking_confidence,
                cfg.max_num_hands.max(1),
            ))?;
            let info = obj.call_method0("info")?.cast_into::<PyDict>()?;
            let opened: bool = info
                .get_item("opened")?
                .map_or(Ok(false), |v| v.extract())?;
            let info = if opened {
                let get = |k: &str| -> PyResult<f64> {
                    info.get_item(k)?.map_or(Ok(0.0), |v| v.extract())
                };
                Some(VideoInfo {
                    fps: get("fps")?,
                    frames: get("frames")? as usize,
                    width: get("width")? as usize,
                    height: get("height")? as usize,
                    rotation_deg: get("rotation")? as u32,
                })
            } else {
                obj.call_method0("close")?;
                None
            };
            Ok((obj.unbind(), info))
        })?;
        let Some(info) = info else {
            return Err(TrackingError::Unreadable { source_name: name });
        };
        Ok(VideoTracker { obj, info, name })
    }

    pub fn info(&self) -> &VideoInfo {
        &self.info
    }

    /// The file name or "camera N".
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Frames between two-hand surveys (`hand_video.VideoTracker.SURVEY_EVERY`).
    pub const SURVEY_EVERY: usize = 30;

    /// The two-hand survey of the frames read so far.
    pub fn survey(&self) -> Result<HandSurvey, TrackingError> {
        let (surveyed, two_hands, followed): (usize, usize, Vec<(String, usize)>) =
            with_python("reading the two-hand survey", |py| {
                let d = self
                    .obj
                    .bind(py)
                    .call_method0("survey")?
                    .cast_into::<PyDict>()?;
                let get =
                    |k: &str| -> PyResult<usize> { d.get_item(k)?.map_or(Ok(0), |v| v.extract()) };
                let followed: Vec<(String, usize)> = match d.get_item("followed")? {
                    Some(f) => f
                        .cast_into::<PyDict>()?
                        .iter()
                        .map(|(k, v)| Ok((k.extract()?, v.extract()?)))
                        .collect::<PyResult<_>>()?,
                    None => Vec::new(),
                };
                Ok((get("surveyed")?, get("two_hands")?, followed))
            })?;
        Ok(HandSurvey {
            surveyed,
            two_hands,
            followed,
        })
    }

    /// The next frame, or `None` at the end of the video.
    pub fn next_frame(&mut self) -> Result<Option<TrackedFrame>, TrackingError> {
        let raw: Option<RawFrame> = with_python("tracking a video frame", |py| {
            self.obj.bind(py).call_method0("next")?.extract()
        })?;
        Ok(raw.map(TrackedFrame::from_raw))
    }
}

/// A tracked frame as `hand_video.py` returns it: (t, detected, world, image, label, score,
/// decode_ms, track_ms).
type RawFrame = (f64, bool, Vec<f64>, Vec<f64>, String, f64, f64, f64);

impl TrackedFrame {
    /// This frame as a source's [`HandFrame`]: MediaPipe's world landmarks as the keypoints,
    /// with the hand `rule` makes of its label; a malformed frame (MediaPipe's landmarks are
    /// finite when present) is marked as "no hand" rather than stopping a recording.
    pub fn hand_frame(
        &self,
        rule: crate::keypoints::HandednessRule,
    ) -> crate::keypoints::HandFrame {
        let hand = if self.detected() {
            dexlfd_retarget::HandKeypoints::from_flat(&self.world, rule.apply(&self.label)).ok()
        } else {
            None
        };
        crate::keypoints::HandFrame {
            t_secs: self.t_secs,
            confidence: if hand.is_some() { self.score } else { 0.0 },
            hand,
        }
    }

    fn from_raw((t_secs, _, world, image, label, score, decode_ms, track_ms): RawFrame) -> Self {
        TrackedFrame {
            t_secs,
            world,
            image,
            label,
            score,
            decode_ms,
            track_ms,
        }
    }
}

impl TrackerConfig {
    /// The settings MediaPipe accepts, or a clear error.
    pub fn validate(&self) -> Result<(), TrackingError> {
        if self.model_complexity > 1 {
            return Err(TrackingError::Config(format!(
                "model_complexity must be 0 or 1, not {}",
                self.model_complexity
            )));
        }
        for (name, v) in [
            ("min_detection_confidence", self.min_detection_confidence),
            ("min_tracking_confidence", self.min_tracking_confidence),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(TrackingError::Config(format!(
                    "{name} must be in [0, 1], not {v}"
                )));
            }
        }
        Ok(())
    }
}

/// A hand drawn at given joint configurations (the synthetic hand camera of
/// [`render_hand_video`], [`RenderConfig`]) and tracked by MediaPipe Hands frame by frame, as
/// a camera frame of a person's hand would be: what dexlfd's goal-directed operator
/// (`crate::operator`) shows the tracker.
pub struct RenderedHandTracker {
    obj: Py<PyAny>,
}

impl RenderedHandTracker {
    /// The hand of `urdf` with its joints in `joint_names` order.
    pub fn new(
        urdf: &Path,
        joint_names: &[String],
        render: &RenderConfig,
        cfg: &TrackerConfig,
    ) -> Result<Self, TrackingError> {
        cfg.validate()?;
        let urdf = urdf.to_string_lossy().into_owned();
        let names = joint_names.to_vec();
        let (r, cfg) = (render.clone(), cfg.clone());
        let obj = with_python("starting the rendered hand's tracker", move |py| {
            let m = import_module(py, &HAND_VIDEO)?;
            let renderer = (
                urdf,
                names,
                r.width,
                r.height,
                r.distance_m,
                r.fov_deg,
                r.skin_rgba.to_vec(),
                r.yaw_deg,
                r.pitch_deg,
            );
            let obj = m.getattr("RenderedHandTracker")?.call1((
                renderer,
                cfg.model_complexity,
                cfg.min_detection_confidence,
                cfg.min_tracking_confidence,
                cfg.max_num_hands.max(1),
            ))?;
            Ok(obj.unbind())
        })?;
        Ok(RenderedHandTracker { obj })
    }

    /// The hand at configuration `q`, rendered as the frame at `t_secs` and tracked.
    pub fn track(&mut self, q: &[f64], t_secs: f64) -> Result<TrackedFrame, TrackingError> {
        let q = q.to_vec();
        let raw: RawFrame = with_python("tracking the rendered hand", |py| {
            self.obj
                .bind(py)
                .call_method1("track", (q, t_secs))?
                .extract()
        })?;
        Ok(TrackedFrame::from_raw(raw))
    }
}

impl Drop for RenderedHandTracker {
    fn drop(&mut self) {
        let _ = with_python("closing the rendered hand's tracker", |py| {
            self.obj.bind(py).call_method0("close")?;
            Ok(())
        });
    }
}

impl Drop for VideoTracker {
    fn drop(&mut self) {
        let _ = with_python("closing the video", |py| {
            self.obj.bind(py).call_method0("close")?;
            Ok(())
        });
    }
}

/// MediaPipe Hands on encoded images that arrive one at a time (the operator console's
/// browser camera): up to two hands per image, following the one with a given label.
pub struct ImageTracker {
    obj: Py<PyAny>,
}

/// One image through [`ImageTracker::track`]: the tracked hand and how many hands were in it.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackedImage {
    pub frame: TrackedFrame,
    pub hands: usize,
}

impl ImageTracker {
    pub fn new(cfg: &TrackerConfig) -> Result<Self, TrackingError> {
        cfg.validate()?;
        let cfg = cfg.clone();
        let obj = with_python("starting MediaPipe Hands for the console", move |py| {
            let m = import_module(py, &HAND_VIDEO)?;
            let obj = m.getattr("ImageTracker")?.call1((
                cfg.model_complexity,
                cfg.min_detection_confidence,
                cfg.min_tracking_confidence,
            ))?;
            Ok(obj.unbind())
        })?;
        Ok(ImageTracker { obj })
    }

    /// Tracks one encoded image (JPEG, PNG) taken at `t_secs`; with two hands in it, follows
    /// the one MediaPipe labels `prefer_label`. `None`: the bytes are not an image.
    pub fn track(
        &mut self,
        image: &[u8],
        t_secs: f64,
        prefer_label: &str,
    ) -> Result<Option<TrackedImage>, TrackingError> {
        type Raw = (f64, bool, Vec<f64>, Vec<f64>, String, f64, f64, f64, usize);
        let raw: Option<Raw> = with_python("tracking a console frame", |py| {
            let bytes = pyo3::types::PyBytes::new(py, image);
            self.obj
                .bind(py)
                .call_method1("track", (bytes, t_secs, prefer_label))?
                .extract()
        })?;
        Ok(raw.map(|(t, d, w, i, l, s, dm, tm, hands)| TrackedImage {
            frame: TrackedFrame::from_raw((t, d, w, i, l, s, dm, tm)),
            hands,
        }))
    }
}

impl Drop for ImageTracker {
    fn drop(&mut self) {
        let _ = with_python("closing the console's tracker", |py| {
            self.obj.bind(py).call_method0("close")?;
            Ok(())
        });
    }
}

/// Writes the first `max_frames` frames of `video`, scaled to `width` x `height`, as a
/// YUV4MPEG2 file (what Chromium's fake camera plays). Returns the frames written and the
/// frame rate.
pub fn write_y4m(
    video: &Path,
    out: &Path,
    width: usize,
    height: usize,
    max_frames: usize,
) -> Result<(usize, f64), TrackingError> {
    if !video.is_file() {
        return Err(TrackingError::Missing {
            path: video.to_path_buf(),
        });
    }
    let (src, dst) = (
        video.to_string_lossy().into_owned(),
        out.to_string_lossy().into_owned(),
    );
    let (n, fps): (usize, f64) = with_python("writing the y4m video", move |py| {
        let m = import_module(py, &HAND_VIDEO)?;
        m.getattr("write_y4m")?
            .call1((src, dst, width, height, max_frames))?
            .extract()
    })?;
    if n == 0 {
        return Err(TrackingError::Unreadable {
            source_name: video.display().to_string(),
        });
    }
    Ok((n, fps))
}

/// How the synthetic hand video is filmed. The defaults are where MediaPipe was measured to
/// detect the rendered Shadow hand reliably: small in frame (1.2 m away at a 45 degree field
/// of view, 640 x 480), skin-coloured, on white, seen from above the little-finger side.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderConfig {
    pub fps: f64,
    pub width: usize,
    pub height: usize,
    pub distance_m: f64,
    pub fov_deg: f64,
    pub skin_rgba: [f64; 4],
    /// The camera turned about the vertical axis from straight at the palm (positive: towards
    /// the world's +x, the thumb side) and raised, degrees. Flexion straight towards the
    /// camera is what MediaPipe's monocular depth gets worst: measured here on the fixture
    /// motion, the fingertip error after retargeting is 52 mm straight on, 34 mm raised 40
    /// degrees and 17 mm at the default (-40, 40).
    pub yaw_deg: f64,
    pub pitch_deg: f64,
}

impl Default for RenderConfig {
    fn default() -> Self {
        RenderConfig {
            fps: 30.0,
            width: 640,
            height: 480,
            distance_m: 1.2,
            fov_deg: 45.0,
            skin_rgba: [0.87, 0.67, 0.55, 1.0],
            yaw_deg: -40.0,
            pitch_deg: 40.0,
        }
    }
}

/// How a rendered test video differs from the plain one: what `dexlfd record` must notice.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct VideoVariant {
    /// Flipped left to right: a left hand.
    pub mirrored: bool,
    /// 90, 180 or 270: the frames stored turned back by this angle, with the MP4 orientation
    /// flag that turns them upright (as a phone writes a video held upright); 0: none.
    pub rotation_flag_deg: u32,
}

/// Renders the hand of `urdf` at each configuration of `frames` (joint values in
/// `joint_names` order), palm towards the camera, and writes an mp4 to `out`, as `variant`
/// says. Returns the number of frames written.
pub fn render_hand_video(
    urdf: &Path,
    joint_names: &[String],
    frames: &[Vec<f64>],
    out: &Path,
    cfg: &RenderConfig,
    variant: VideoVariant,
) -> Result<usize, TrackingError> {
    let urdf = urdf.to_string_lossy().into_owned();
    let out_s = out.to_string_lossy().into_owned();
    let names = joint_names.to_vec();
    let frames = frames.to_vec();
    let cfg = cfg.clone();
    let n: usize = with_python("rendering the synthetic hand video", move |py| {
        let m = import_module(py, &HAND_VIDEO)?;
        let kwargs = PyDict::new(py);
        kwargs.set_item("mirrored", variant.mirrored)?;
        kwargs.set_item("rotation_flag", variant.rotation_flag_deg)?;
        m.getattr("render_hand_video")?
            .call(
                (
                    urdf,
                    names,
                    frames,
                    out_s,
                    cfg.fps,
                    cfg.width,
                    cfg.height,
                    cfg.distance_m,
                    cfg.fov_deg,
                    cfg.skin_rgba.to_vec(),
                    cfg.yaw_deg,
                    cfg.pitch_deg,
                ),
                Some(&kwargs),
            )?
            .extract()
    })?;
    Ok(n)
}
