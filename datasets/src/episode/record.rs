//! What one episode holds: its metadata, header, steps, viewer frames and summary.

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::schema::dexlfd::v1 as pb;

/// Where an episode's actions came from, and bookkeeping about it.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct EpisodeMeta {
    /// Environment seed of the episode (a replay with it reproduces the episode).
    pub seed: u64,
    /// `video`, `lmc`, `keypoints`, `policy`, `scripted`, `synthetic`, ...
    pub source_kind: String,
    /// The source file or address (video, log, run directory).
    pub source_path: String,
    /// sha256 of the source file, when it is a file.
    pub source_hash: String,
    /// Who demonstrated (free text).
    pub operator: String,
    /// The desired goal was set afterwards to what the episode achieved (hindsight goals).
    pub hindsight_goals: bool,
    /// Anything else, kept as strings.
    pub extra: BTreeMap<String, String>,
}

impl EpisodeMeta {
    /// `kind:path` for the dataset index (`video:hand.mp4`); a path that already starts with
    /// its kind (a source that describes itself as `operator:...`) is not prefixed twice.
    pub fn source_label(&self) -> String {
        let kind = &self.source_kind;
        match self.source_path.strip_prefix(kind.as_str()) {
            Some(rest) if rest.starts_with(':') => self.source_path.clone(),
            _ => format!("{kind}:{}", self.source_path),
        }
    }
}

/// The [`EpisodeMeta::extra`] key of a position goal's success threshold (metres), which
/// viewers draw as a sphere of that radius around the desired goal.
pub const GOAL_THRESHOLD_KEY: &str = "goal_threshold_m";

/// What a new episode file needs to know up front.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeHeader {
    /// Task name (e.g. `shadow-block-rotate-xyz`).
    pub task: String,
    /// Control step, seconds.
    pub dt_secs: f64,
    /// `log_time` of step 0, nanoseconds since the Unix epoch.
    pub t0_ns: u64,
    pub meta: EpisodeMeta,
    /// URDF for `/robot_description` and the `robot.urdf` attachment (mesh paths as the viewer
    /// should resolve them).
    pub urdf: Option<String>,
    /// Environment configuration, JSON, attached as `env_config.json`.
    pub env_config_json: Option<String>,
}

/// One step as dexlfd code sees it (the plain form of `dexlfd.v1.Step`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StepRecord {
    pub step: u32,
    pub sim_time: f64,
    /// 63 numbers (21 keypoints x, y, z; metres) when a hand was tracked, else `None`.
    /// Stored as float32, like the other sensor-side fields.
    pub human_keypoints: Option<Vec<f32>>,
    /// The 24 joint targets, radians (float32).
    pub joint_targets: Vec<f32>,
    /// The 24 measured joint positions, radians (float32).
    pub joint_positions: Vec<f32>,
    pub action: Vec<f64>,
    pub observation: Vec<f64>,
    pub achieved_goal: Vec<f64>,
    pub desired_goal: Vec<f64>,
    pub reward: f64,
    pub success: bool,
    pub terminated: bool,
    pub truncated: bool,
}

impl StepRecord {
    /// Appends the protobuf encoding of this step to `out`, byte for byte what prost writes
    /// for the equivalent `dexlfd.v1.Step` (fields in number order, packed doubles, default
    /// values omitted), without building the message (no copies of the vectors).
    pub fn encode_to(&self, out: &mut Vec<u8>) {
        fn varint(out: &mut Vec<u8>, mut v: u64) {
            while v >= 0x80 {
                out.push((v as u8) | 0x80);
                v >>= 7;
            }
            out.push(v as u8);
        }
        fn packed(out: &mut Vec<u8>, field: u64, v: &[f64]) {
            if v.is_empty() {
                return;
            }
            varint(out, field << 3 | 2);
            varint(out, 8 * v.len() as u64);
            for x in v {
                out.extend_from_slice(&x.to_le_bytes());
            }
        }
        fn packed32(out: &mut Vec<u8>, field: u64, v: &[f32]) {
            if v.is_empty() {
                return;
            }
            varint(out, field << 3 | 2);
            varint(out, 4 * v.len() as u64);
            for x in v {
                out.extend_from_slice(&x.to_le_bytes());
            }
        }
        fn double(out: &mut Vec<u8>, field: u64, v: f64) {
            if v != 0.0 {
                varint(out, field << 3 | 1);
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
        fn flag(out: &mut Vec<u8>, field: u64, v: u64) {
            if v != 0 {
                varint(out, field << 3);
                varint(out, v);
            }
        }
        flag(out, 1, self.step as u64);
        double(out, 2, self.sim_time);
        packed32(out, 3, self.human_keypoints.as_deref().unwrap_or(&[]));
        packed32(out, 4, &self.joint_targets);
        packed(out, 5, &self.action);
        packed(out, 6, &self.observation);
        packed(out, 7, &self.achieved_goal);
        packed(out, 8, &self.desired_goal);
        double(out, 9, self.reward);
        flag(out, 10, self.success as u64);
        flag(out, 11, self.terminated as u64);
        flag(out, 12, self.truncated as u64);
        packed32(out, 13, &self.joint_positions);
        flag(out, 14, self.human_keypoints.is_some() as u64);
    }

    /// The prost message of this step (tests compare its encoding with [`Self::encode_to`]).
    pub fn to_proto(&self) -> pb::Step {
        pb::Step {
            step: self.step,
            sim_time: self.sim_time,
            human_keypoints: self.human_keypoints.clone().unwrap_or_default(),
            joint_targets: self.joint_targets.clone(),
            action: self.action.clone(),
            observation: self.observation.clone(),
            achieved_goal: self.achieved_goal.clone(),
            desired_goal: self.desired_goal.clone(),
            reward: self.reward,
            success: self.success,
            terminated: self.terminated,
            truncated: self.truncated,
            joint_positions: self.joint_positions.clone(),
            hand_detected: self.human_keypoints.is_some(),
        }
    }

    pub(super) fn from_proto(p: pb::Step) -> Self {
        StepRecord {
            step: p.step,
            sim_time: p.sim_time,
            human_keypoints: p.hand_detected.then_some(p.human_keypoints),
            joint_targets: p.joint_targets,
            joint_positions: p.joint_positions,
            action: p.action,
            observation: p.observation,
            achieved_goal: p.achieved_goal,
            desired_goal: p.desired_goal,
            reward: p.reward,
            success: p.success,
            terminated: p.terminated,
            truncated: p.truncated,
        }
    }
}

/// A rigid transform between two named frames (`child` expressed in `parent`).
#[derive(Debug, Clone, PartialEq)]
pub struct Transform {
    pub parent: String,
    pub child: String,
    pub translation: [f64; 3],
    /// x, y, z, w.
    pub rotation_xyzw: [f64; 4],
}

/// A pose in a named frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Pose {
    pub frame_id: String,
    pub position: [f64; 3],
    /// x, y, z, w.
    pub orientation_xyzw: [f64; 4],
}

/// What the viewer channels show at one step; computed by the caller, who has the kinematics.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct VizFrame {
    /// Link transforms (`/viz/tf`). Transforms identical to the last ones sent are skipped.
    pub transforms: Vec<Transform>,
    /// Human keypoints in a frame of the robot (`/viz/keypoints`), e.g. aligned to the palm.
    pub keypoints: Option<(String, Vec<[f64; 3]>)>,
    pub achieved_goal: Option<Pose>,
    pub desired_goal: Option<Pose>,
    /// The environment's own camera frame (`/camera/image`, `foxglove.CompressedImage`).
    pub image: Option<CameraImage>,
}

/// A compressed camera frame.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CameraImage {
    /// `jpeg` or `png`.
    pub format: String,
    pub data: Vec<u8>,
}

impl CameraImage {
    /// An RGB frame (row-major, 3 bytes per pixel) as JPEG of quality 90.
    pub fn jpeg(width: u32, height: u32, rgb: &[u8]) -> Result<Self, String> {
        if rgb.len() != width as usize * height as usize * 3 {
            return Err(format!(
                "an RGB frame of {width} x {height} needs {} bytes, got {}",
                width as usize * height as usize * 3,
                rgb.len()
            ));
        }
        let mut data = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut data, 90)
            .encode(rgb, width, height, image::ColorType::Rgb8)
            .map_err(|e| e.to_string())?;
        Ok(CameraImage {
            format: "jpeg".into(),
            data,
        })
    }
}

/// Severity of a `/log` message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LogLevel {
    Debug,
    Info,
    Warning,
    Error,
}

/// What [`EpisodeWriter::finish`] reports.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeSummary {
    pub path: PathBuf,
    /// Env steps (Step messages minus the reset).
    pub steps: usize,
    /// Sum of rewards of steps 1..=T.
    #[serde(rename = "return")]
    pub return_: f64,
    /// Success flag of the last step.
    pub success: bool,
    pub sha256: String,
    pub bytes: u64,
}
