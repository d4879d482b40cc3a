//! Hand keypoint streams on disk: MediaPipe-style `.npz` arrays and dexlfd's own keypoint
//! log (JSON Lines), read into [`HandFrame`]s.
//!
//! ## The keypoint log (`*.keypoints.jsonl`)
//!
//! The first line is a header, every further line one frame:
//!
//! ```text
//! {"format":"dexlfd-keypoints","version":1,"source":"video:hand.mp4","fps":30.0}
//! {"t":0.0,"detected":true,"handedness":"right","confidence":0.96,"keypoints":[x0,y0,z0, ... x20,y20,z20]}
//! {"t":0.0333,"detected":false}
//! {"t":4.0,"marker":"episode"}
//! ```
//!
//! Keypoints are the 21 MediaPipe points in metres in the source's frame (for MediaPipe, its
//! world landmarks), `handedness` is the true hand (already corrected for mirroring). Each
//! line is flushed as it is written, so a killed recording keeps every finished frame. A
//! `marker` line marks an episode boundary at its time (`dexlfd record --boundaries markers`).
//!
//! ## `.npz` keypoint arrays
//!
//! As MediaPipe's Python API produces them: `world_landmarks` (N, 21, 3) in metres, and
//! optionally `detected` (N,) bool, `handedness` (N,) MediaPipe labels ("Left"/"Right"),
//! `handedness_score` (N,), `t_secs` (N,) and `fps` (scalar, default 30). MediaPipe labels
//! assume a mirrored (selfie) image, so for ordinary camera video a "Left" label is a right
//! hand; [`HandednessRule`] says how to read them.

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use dexlfd_retarget::hand::{HandKeypoints, Handedness, KEYPOINT_COUNT};
use serde::{Deserialize, Serialize};

use crate::source::SourceItem;

/// One frame of a hand source.
#[derive(Debug, Clone, PartialEq)]
pub struct HandFrame {
    /// Time since the start of the source, seconds.
    pub t_secs: f64,
    /// The hand, or `None` when no hand was detected in this frame.
    pub hand: Option<HandKeypoints>,
    /// Detection confidence in [0, 1] (0 when there is no hand).
    pub confidence: f64,
}

/// How to turn a tracker's handedness label into the true hand.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum HandednessRule {
    /// The label assumes a mirrored image but the video is not mirrored: swap it
    /// (MediaPipe on ordinary camera video).
    #[default]
    Flip,
    /// The label is the true hand (mirrored selfie video, or trackers that report it).
    AsLabeled,
    /// Ignore the labels: always a right hand.
    Right,
    /// Ignore the labels: always a left hand.
    Left,
}

impl HandednessRule {
    /// The true hand for a label ("Left"/"Right", any case).
    pub fn apply(self, label: &str) -> Handedness {
        let labelled_left = label.trim().eq_ignore_ascii_case("left");
        match self {
            HandednessRule::Flip if labelled_left => Handedness::Right,
            HandednessRule::Flip => Handedness::Left,
            HandednessRule::AsLabeled if labelled_left => Handedness::Left,
            HandednessRule::AsLabeled => Handedness::Right,
            HandednessRule::Right => Handedness::Right,
            HandednessRule::Left => Handedness::Left,
        }
    }
}

impl std::str::FromStr for HandednessRule {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "flip" => Ok(HandednessRule::Flip),
            "as-labeled" => Ok(HandednessRule::AsLabeled),
            "right" => Ok(HandednessRule::Right),
            "left" => Ok(HandednessRule::Left),
            _ => Err(format!(
                "unknown handedness rule '{s}' (flip, as-labeled, right, left)"
            )),
        }
    }
}

/// Errors reading or writing keypoint files; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum KeypointFileError {
    #[error("cannot read {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: array '{array}': {message}")]
    Npz {
        path: PathBuf,
        array: String,
        message: String,
    },
    #[error("{path}:{line}: {message}")]
    Log {
        path: PathBuf,
        line: usize,
        message: String,
    },
    #[error("{path}: unknown keypoint file type (expected .npz or .jsonl)")]
    UnknownType { path: PathBuf },
}

/// Reads a keypoint file by its extension: `.npz` or `.jsonl`.
pub fn read_keypoints(
    path: &Path,
    rule: HandednessRule,
) -> Result<Vec<HandFrame>, KeypointFileError> {
    match path.extension().and_then(|e| e.to_str()) {
        Some("npz") => read_npz(path, rule),
        Some("jsonl") => read_log(path),
        _ => Err(KeypointFileError::UnknownType {
            path: path.to_path_buf(),
        }),
    }
}

fn npz_err(path: &Path, array: &str, message: impl Into<String>) -> KeypointFileError {
    KeypointFileError::Npz {
        path: path.to_path_buf(),
        array: array.to_string(),
        message: message.into(),
    }
}

/// An array's shape and its values as f64.
type ShapedArray = (Vec<u64>, Vec<f64>);

fn read_f64_array(
    archive: &mut crate::npz::NpzReader,
    path: &Path,
    name: &str,
) -> Result<Option<ShapedArray>, KeypointFileError> {
    let Some(arr) = archive
        .by_name(name)
        .map_err(|e| npz_err(path, name, e.to_string()))?
    else {
        return Ok(None);
    };
    let shape = arr.shape().to_vec();
    let dtype = arr.dtype().descr().trim_matches('\'').to_string();
    let data: Vec<f64> = if dtype.ends_with("f4") {
        arr.into_vec::<f32>()
            .map_err(|e| npz_err(path, name, e.to_string()))?
            .into_iter()
            .map(f64::from)
            .collect()
    } else if dtype.ends_with("f8") {
        arr.into_vec::<f64>()
            .map_err(|e| npz_err(path, name, e.to_string()))?
    } else {
        return Err(npz_err(
            path,
            name,
            format!("expected float32 or float64, found dtype {dtype}"),
        ));
    };
    Ok(Some((shape, data)))
}

/// Reads MediaPipe-style keypoint arrays (see the module docs).
pub fn read_npz(path: &Path, rule: HandednessRule) -> Result<Vec<HandFrame>, KeypointFileError> {
    let mut archive =
        crate::npz::NpzReader::open(path).map_err(|source| KeypointFileError::Io {
            path: path.to_path_buf(),
            source,
        })?;
    let (shape, world) =
        read_f64_array(&mut archive, path, "world_landmarks")?.ok_or_else(|| {
            npz_err(
                path,
                "world_landmarks",
                "missing (expected shape (N, 21, 3), metres)",
            )
        })?;
    if shape.len() != 3 || shape[1] != KEYPOINT_COUNT as u64 || shape[2] != 3 {
        return Err(npz_err(
            path,
            "world_landmarks",
            format!("expected shape (N, 21, 3), found {shape:?}"),
        ));
    }
    let n = shape[0] as usize;
    let detected: Vec<bool> = match archive
        .by_name("detected")
        .map_err(|e| npz_err(path, "detected", e.to_string()))?
    {
        Some(a) => a
            .into_vec::<bool>()
            .map_err(|e| npz_err(path, "detected", e.to_string()))?,
        None => vec![true; n],
    };
    let labels: Vec<String> = match archive
        .by_name("handedness")
        .map_err(|e| npz_err(path, "handedness", e.to_string()))?
    {
        Some(a) => a
            .into_vec::<String>()
            .map_err(|e| npz_err(path, "handedness", e.to_string()))?,
        None => vec!["Left".to_string(); n],
    };
    let scores = read_f64_array(&mut archive, path, "handedness_score")?
        .map(|(_, v)| v)
        .unwrap_or_else(|| vec![1.0; n]);
    let fps = read_f64_array(&mut archive, path, "fps")?
        .and_then(|(_, v)| v.first().copied())
        .unwrap_or(30.0);
    if !(fps.is_finite() && fps > 0.0) {
        return Err(npz_err(
            path,
            "fps",
            format!("expected a positive frame rate, found {fps}"),
        ));
    }
    let times = read_f64_array(&mut archive, path, "t_secs")?.map(|(_, v)| v);
    for (name, len) in [
        ("detected", detected.len()),
        ("handedness", labels.len()),
        ("handedness_score", scores.len()),
    ] {
        if len != n {
            return Err(npz_err(
                path,
                name,
                format!("has {len} entries for {n} frames"),
            ));
        }
    }
    if let Some(t) = &times {
        if t.len() != n {
            return Err(npz_err(
                path,
                "t_secs",
                format!("has {} entries for {n} frames", t.len()),
            ));
        }
    }
    Ok((0..n)
        .map(|i| {
            let t_secs = times.as_ref().map(|t| t[i]).unwrap_or(i as f64 / fps);
            let flat = &world[i * 63..(i + 1) * 63];
            let hand = detected[i].then(|| {
                let mut points = [nalgebra::Vector3::zeros(); KEYPOINT_COUNT];
                for (k, p) in points.iter_mut().enumerate() {
                    *p = nalgebra::Vector3::new(flat[3 * k], flat[3 * k + 1], flat[3 * k + 2]);
                }
                HandKeypoints {
                    points,
                    handedness: rule.apply(&labels[i]),
                }
            });
            HandFrame {
                t_secs,
                confidence: if hand.is_some() { scores[i] } else { 0.0 },
                hand,
            }
        })
        .collect())
}

/// Header line of a keypoint log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LogHeader {
    pub format: String,
    pub version: u32,
    /// Where the frames came from (e.g. `video:hand.mp4`, `lmc:ws://127.0.0.1:6437`).
    pub source: String,
    /// Nominal frame rate, if the source has one.
    pub fps: Option<f64>,
}

/// The `format` value of a keypoint log header.
pub const LOG_FORMAT: &str = "dexlfd-keypoints";
/// The newest log version this build reads and writes.
pub const LOG_VERSION: u32 = 1;

#[derive(Debug, Serialize, Deserialize)]
struct LogLine {
    t: f64,
    detected: bool,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    handedness: Option<Handedness>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    confidence: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    keypoints: Option<Vec<f64>>,
}

/// Reads a keypoint log (header then frames); marker lines are skipped.
pub fn read_log(path: &Path) -> Result<Vec<HandFrame>, KeypointFileError> {
    Ok(read_log_items(path)?
        .into_iter()
        .filter_map(|i| match i {
            SourceItem::Frame(f) => Some(f),
            _ => None,
        })
        .collect())
}

#[derive(Debug, Serialize, Deserialize)]
struct MarkerLine {
    t: f64,
    marker: String,
}

/// Reads a keypoint log as frames and episode markers, in file order.
pub fn read_log_items(path: &Path) -> Result<Vec<SourceItem>, KeypointFileError> {
    let text = std::fs::read_to_string(path).map_err(|source| KeypointFileError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let err = |line: usize, message: String| KeypointFileError::Log {
        path: path.to_path_buf(),
        line,
        message,
    };
    let mut frames = Vec::new();
    let lines: Vec<&str> = text.lines().collect();
    let last = lines
        .iter()
        .rposition(|l| !l.trim().is_empty())
        .unwrap_or(0);
    for (i, &line) in lines.iter().enumerate() {
        let lineno = i + 1;
        if line.trim().is_empty() {
            continue;
        }
        if lineno == 1 {
            let h: LogHeader = serde_json::from_str(line)
                .map_err(|e| err(lineno, format!("not a keypoint log header: {e}")))?;
            if h.format != LOG_FORMAT {
                return Err(err(
                    lineno,
                    format!("format is '{}', expected '{LOG_FORMAT}'", h.format),
                ));
            }
            if h.version > LOG_VERSION {
                return Err(err(lineno, format!(
                    "log version {} is newer than this dexlfd reads ({LOG_VERSION}); upgrade dexlfd",
                    h.version
                )));
            }
            continue;
        }
        if line.contains("\"marker\"") {
            if let Ok(m) = serde_json::from_str::<MarkerLine>(line) {
                if m.marker != "episode" {
                    return Err(err(
                        lineno,
                        format!("unknown marker '{}' (expected 'episode')", m.marker),
                    ));
                }
                frames.push(SourceItem::Marker { t_secs: m.t });
                continue;
            }
        }
        let l: LogLine = match serde_json::from_str(line) {
            Ok(l) => l,
            // A killed recording may leave a torn last line: keep what came before it.
            Err(_) if i == last && !line.trim_end().ends_with('}') => break,
            Err(e) => return Err(err(lineno, format!("not a keypoint frame: {e}"))),
        };
        let hand = match (l.detected, l.keypoints) {
            (true, Some(k)) => Some(
                HandKeypoints::from_flat(&k, l.handedness.unwrap_or_default())
                    .map_err(|e| err(lineno, e.to_string()))?,
            ),
            (true, None) => return Err(err(lineno, "detected frame without 'keypoints'".into())),
            (false, _) => None,
        };
        frames.push(SourceItem::Frame(HandFrame {
            t_secs: l.t,
            confidence: l
                .confidence
                .unwrap_or(if hand.is_some() { 1.0 } else { 0.0 }),
            hand,
        }));
    }
    if text.trim().is_empty() {
        return Err(err(1, "empty file (no header)".into()));
    }
    Ok(frames)
}

/// Writes a keypoint log frame by frame; every frame is flushed to the OS as it is written.
pub struct LogWriter {
    path: PathBuf,
    out: BufWriter<std::fs::File>,
    frames: usize,
}

impl LogWriter {
    /// Creates (truncates) `path` and writes the header.
    pub fn create(path: &Path, source: &str, fps: Option<f64>) -> Result<Self, KeypointFileError> {
        let io = |source| KeypointFileError::Io {
            path: path.to_path_buf(),
            source,
        };
        let file = std::fs::File::create(path).map_err(io)?;
        let mut w = LogWriter {
            path: path.to_path_buf(),
            out: BufWriter::new(file),
            frames: 0,
        };
        let header = LogHeader {
            format: LOG_FORMAT.into(),
            version: LOG_VERSION,
            source: source.into(),
            fps,
        };
        let text = serde_json::to_string(&header).unwrap_or_default();
        w.line(&text)?;
        Ok(w)
    }

    fn line(&mut self, text: &str) -> Result<(), KeypointFileError> {
        let path = &self.path;
        writeln!(self.out, "{text}")
            .and_then(|_| self.out.flush())
            .map_err(|source| KeypointFileError::Io {
                path: path.clone(),
                source,
            })
    }

    /// Appends one frame.
    pub fn write(&mut self, frame: &HandFrame) -> Result<(), KeypointFileError> {
        let line = LogLine {
            t: frame.t_secs,
            detected: frame.hand.is_some(),
            handedness: frame.hand.as_ref().map(|h| h.handedness),
            confidence: Some(frame.confidence),
            keypoints: frame.hand.as_ref().map(|h| h.to_flat()),
        };
        let text = serde_json::to_string(&line).unwrap_or_default();
        self.line(&text)?;
        self.frames += 1;
        Ok(())
    }

    /// Appends an episode marker at `t_secs`.
    pub fn write_marker(&mut self, t_secs: f64) -> Result<(), KeypointFileError> {
        let text = serde_json::to_string(&MarkerLine {
            t: t_secs,
            marker: "episode".into(),
        })
        .unwrap_or_default();
        self.line(&text)
    }

    /// Flushes and syncs; returns the number of frames written.
    pub fn finish(mut self) -> Result<usize, KeypointFileError> {
        let path = self.path.clone();
        self.out
            .flush()
            .and_then(|_| self.out.get_ref().sync_all())
            .map_err(|source| KeypointFileError::Io { path, source })?;
        Ok(self.frames)
    }
}
