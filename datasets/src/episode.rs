//! One episode as one MCAP file: [`EpisodeWriter`] and [`read_episode`].
//!
//! Channels (see SCHEMA.md): `/step` (`dexlfd.v1.Step`, one per env step including the reset),
//! `/viz/tf` (`foxglove.FrameTransforms`), `/viz/keypoints` (`foxglove.PosesInFrame`),
//! `/viz/achieved_goal` and `/viz/desired_goal` (`foxglove.PoseInFrame`), `/log`
//! (`foxglove.Log`), `/robot_description` (ROS 2 `std_msgs/msg/String`, the URDF). A metadata
//! record `episode` and attachments (`robot.urdf`, `env_config.json`) complete the file.
//! `log_time = t0 + step * dt`. The file is written as `*.mcap.partial` and renamed by
//! [`EpisodeWriter::finish`], so a killed writer never leaves a file that looks finished.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use prost::Message as _;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::error::DatasetError;
use crate::schema::{self, dexlfd::v1 as pb, foxglove};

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

    fn from_proto(p: pb::Step) -> Self {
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

/// The partial-file name of an episode file.
pub fn partial_path(final_path: &Path) -> PathBuf {
    let mut s = final_path.as_os_str().to_owned();
    s.push(".partial");
    PathBuf::from(s)
}

struct Channels {
    step: u16,
    tf: u16,
    keypoints: u16,
    achieved: u16,
    desired: u16,
    log: u16,
    robot: Option<u16>,
    /// `/camera/image`, added with the first frame.
    camera: Option<u16>,
}

/// Writes one episode; see the module docs.
pub struct EpisodeWriter {
    final_path: PathBuf,
    partial: PathBuf,
    writer: Option<mcap::Writer<HashingFile>>,
    channels: Channels,
    header: EpisodeHeader,
    sequence: u32,
    steps: usize,
    return_: f64,
    last_success: bool,
    last_transforms: Vec<Transform>,
    buf: Vec<u8>,
    durable: bool,
    deferred: Vec<(u16, u64, usize, usize)>,
    deferred_bytes: Vec<u8>,
}

/// The episode file being written: buffered, hashed on the fly, forward-only.
struct HashingFile {
    out: BufWriter<File>,
    hash: Sha256,
    pos: u64,
}

impl HashingFile {
    fn new(file: File) -> Self {
        HashingFile {
            out: BufWriter::with_capacity(1 << 16, file),
            hash: Sha256::new(),
            pos: 0,
        }
    }
}

impl Write for HashingFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.out.write(buf)?;
        self.hash.update(&buf[..n]);
        self.pos += n as u64;
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}

impl std::io::Seek for HashingFile {
    /// Only reports the position: the MCAP writer runs with seeking disabled.
    fn seek(&mut self, to: std::io::SeekFrom) -> std::io::Result<u64> {
        match to {
            std::io::SeekFrom::Current(0) => Ok(self.pos),
            std::io::SeekFrom::Start(p) if p == self.pos => Ok(self.pos),
            _ => Err(std::io::Error::new(
                std::io::ErrorKind::Unsupported,
                "episode files are written forwards only",
            )),
        }
    }
}

fn timestamp(ns: u64) -> prost_types::Timestamp {
    prost_types::Timestamp {
        seconds: (ns / 1_000_000_000) as i64,
        nanos: (ns % 1_000_000_000) as i32,
    }
}

fn vec3(v: [f64; 3]) -> foxglove::Vector3 {
    foxglove::Vector3 {
        x: v[0],
        y: v[1],
        z: v[2],
    }
}

fn quat(q: [f64; 4]) -> foxglove::Quaternion {
    foxglove::Quaternion {
        x: q[0],
        y: q[1],
        z: q[2],
        w: q[3],
    }
}

fn pose(p: &Pose) -> foxglove::Pose {
    foxglove::Pose {
        position: Some(vec3(p.position)),
        orientation: Some(quat(p.orientation_xyzw)),
    }
}

/// Adds `topic` with the protobuf `schema` (its self-contained descriptor set).
fn protobuf_channel<W: std::io::Write + std::io::Seek>(
    w: &mut mcap::Writer<W>,
    topic: &str,
    schema: &str,
) -> Result<u16, mcap::McapError> {
    let sid = w.add_schema(schema, "protobuf", &schema::descriptor_set_for(schema))?;
    w.add_channel(sid, topic, "protobuf", &BTreeMap::new())
}

impl EpisodeWriter {
    /// Starts `final_path` (written as `final_path.partial` until [`Self::finish`]).
    pub fn create(final_path: &Path, header: EpisodeHeader) -> Result<Self, DatasetError> {
        let partial = partial_path(final_path);
        let file = File::create(&partial).map_err(DatasetError::io(&partial))?;
        let opts = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            // Level 1 compresses these float streams almost as well as the default 3 at twice
            // the speed; inline compression (no worker threads) suits one episode at a time.
            .compression_level(1)
            .compression_threads(0)
            // Written strictly forwards, so the file's sha256 is computed as it is written.
            .disable_seeking(true)
            .profile("")
            .library(format!("dexlfd-datasets {}", env!("CARGO_PKG_VERSION")))
            .chunk_size(Some(512 * 1024));
        let mut w = opts
            .create(HashingFile::new(file))
            .map_err(DatasetError::mcap(&partial))?;
        let channels = (|| -> Result<Channels, mcap::McapError> {
            let step = protobuf_channel(&mut w, "/step", "dexlfd.v1.Step")?;
            let tf = protobuf_channel(&mut w, "/viz/tf", "foxglove.FrameTransforms")?;
            let keypoints = protobuf_channel(&mut w, "/viz/keypoints", "foxglove.PosesInFrame")?;
            let achieved = protobuf_channel(&mut w, "/viz/achieved_goal", "foxglove.PoseInFrame")?;
            let desired = protobuf_channel(&mut w, "/viz/desired_goal", "foxglove.PoseInFrame")?;
            let log = protobuf_channel(&mut w, "/log", "foxglove.Log")?;
            let robot = match &header.urdf {
                Some(_) => {
                    let sid = w.add_schema(
                        "std_msgs/msg/String",
                        "ros2msg",
                        schema::ROS2_STRING_SCHEMA.as_bytes(),
                    )?;
                    Some(w.add_channel(sid, "/robot_description", "cdr", &BTreeMap::new())?)
                }
                None => None,
            };
            Ok(Channels {
                step,
                tf,
                keypoints,
                achieved,
                desired,
                log,
                robot,
                camera: None,
            })
        })()
        .map_err(DatasetError::mcap(&partial))?;
        let mut me = EpisodeWriter {
            final_path: final_path.to_path_buf(),
            partial,
            writer: Some(w),
            channels,
            header,
            sequence: 0,
            steps: 0,
            return_: 0.0,
            last_success: false,
            last_transforms: Vec::new(),
            buf: Vec::with_capacity(4096),
            durable: true,
            deferred: Vec::new(),
            deferred_bytes: Vec::new(),
        };
        if let (Some(ch), Some(urdf)) = (me.channels.robot, me.header.urdf.clone()) {
            let data = schema::cdr_string(&urdf);
            me.put(ch, me.header.t0_ns, &data)?;
        }
        Ok(me)
    }

    /// The MCAP writer, until [`Self::finish`] takes it.
    fn open_writer(&mut self) -> Result<&mut mcap::Writer<HashingFile>, DatasetError> {
        self.writer.as_mut().ok_or_else(|| DatasetError::Corrupt {
            path: self.partial.clone(),
            message: "writer already finished".into(),
        })
    }

    fn put(&mut self, channel: u16, log_time: u64, data: &[u8]) -> Result<(), DatasetError> {
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: self.sequence,
            log_time,
            publish_time: log_time,
        };
        self.sequence += 1;
        let w = self.open_writer()?;
        w.write_to_known_channel(&header, data)
            .map_err(DatasetError::mcap(&self.partial))
    }

    /// Viewer channels are kept in memory and written after the steps, in chunks of their own,
    /// so that readers of `/step` (training) skip them without inflating them.
    fn defer(&mut self, channel: u16, log_time: u64, data: &[u8]) {
        let start = self.deferred_bytes.len();
        self.deferred_bytes.extend_from_slice(data);
        self.deferred
            .push((channel, log_time, start, self.deferred_bytes.len()));
    }

    fn defer_message(&mut self, channel: u16, log_time: u64, m: &impl prost::Message) {
        let start = self.deferred_bytes.len();
        // Encoding into a Vec cannot fail.
        let _ = m.encode(&mut self.deferred_bytes);
        self.deferred
            .push((channel, log_time, start, self.deferred_bytes.len()));
    }

    fn log_time(&self, step: u32) -> u64 {
        self.header.t0_ns + (step as f64 * self.header.dt_secs * 1e9).round() as u64
    }

    /// Appends a step (and, if given, what the viewer shows at it).
    pub fn write_step(
        &mut self,
        step: &StepRecord,
        viz: Option<&VizFrame>,
    ) -> Result<(), DatasetError> {
        let t = self.log_time(step.step);
        let mut buf = std::mem::take(&mut self.buf);
        buf.clear();
        step.encode_to(&mut buf);
        let r = self.put(self.channels.step, t, &buf);
        self.buf = buf;
        r?;
        if step.step > 0 {
            self.steps += 1;
            self.return_ += step.reward;
        }
        self.last_success = step.success;
        let Some(viz) = viz else { return Ok(()) };
        let stamp = timestamp(t);
        // Only transforms that changed since they were last sent (fixed joints go out once).
        let last = &self.last_transforms;
        let changed: Vec<&Transform> = viz
            .transforms
            .iter()
            .enumerate()
            .filter(|(i, tr)| {
                let prev = match last.get(*i) {
                    Some(p) if p.child == tr.child => Some(p),
                    _ => last.iter().find(|p| p.child == tr.child),
                };
                prev != Some(tr)
            })
            .map(|(_, tr)| tr)
            .collect();
        if !changed.is_empty() {
            let mut buf = std::mem::take(&mut self.buf);
            buf.clear();
            schema::encode_frame_transforms(t, changed.iter().copied(), &mut buf);
            self.defer(self.channels.tf, t, &buf);
            self.buf = buf;
        }
        if self.last_transforms.len() == viz.transforms.len()
            && self
                .last_transforms
                .iter()
                .zip(&viz.transforms)
                .all(|(a, b)| a.child == b.child && a.parent == b.parent)
        {
            for (a, b) in self.last_transforms.iter_mut().zip(&viz.transforms) {
                a.translation = b.translation;
                a.rotation_xyzw = b.rotation_xyzw;
            }
        } else {
            self.last_transforms = viz.transforms.clone();
        }
        if let Some((frame, pts)) = &viz.keypoints {
            let m = foxglove::PosesInFrame {
                timestamp: Some(stamp),
                frame_id: frame.clone(),
                poses: pts
                    .iter()
                    .map(|p| foxglove::Pose {
                        position: Some(vec3(*p)),
                        orientation: Some(quat([0.0, 0.0, 0.0, 1.0])),
                    })
                    .collect(),
            };
            self.defer_message(self.channels.keypoints, t, &m);
        }
        if let Some(img) = &viz.image {
            let ch = match self.channels.camera {
                Some(ch) => ch,
                None => {
                    let w = self.open_writer()?;
                    let ch = protobuf_channel(w, "/camera/image", "foxglove.CompressedImage")
                        .map_err(DatasetError::mcap(&self.partial))?;
                    self.channels.camera = Some(ch);
                    ch
                }
            };
            let m = foxglove::CompressedImage {
                timestamp: Some(stamp),
                frame_id: "camera".into(),
                data: img.data.clone(),
                format: img.format.clone(),
            };
            self.defer_message(ch, t, &m);
        }
        for (pose_opt, ch) in [
            (&viz.achieved_goal, self.channels.achieved),
            (&viz.desired_goal, self.channels.desired),
        ] {
            if let Some(p) = pose_opt {
                let m = foxglove::PoseInFrame {
                    timestamp: Some(stamp),
                    frame_id: p.frame_id.clone(),
                    pose: Some(pose(p)),
                };
                self.defer_message(ch, t, &m);
            }
        }
        Ok(())
    }

    /// Appends a `/log` message at the time of `step`.
    pub fn log(&mut self, step: u32, level: LogLevel, message: &str) -> Result<(), DatasetError> {
        let t = self.log_time(step);
        let level = match level {
            LogLevel::Debug => foxglove::log::Level::Debug,
            LogLevel::Info => foxglove::log::Level::Info,
            LogLevel::Warning => foxglove::log::Level::Warning,
            LogLevel::Error => foxglove::log::Level::Error,
        };
        let m = foxglove::Log {
            timestamp: Some(timestamp(t)),
            level: level as i32,
            message: message.to_string(),
            name: "dexlfd".into(),
            file: String::new(),
            line: 0,
        };
        self.defer_message(self.channels.log, t, &m);
        Ok(())
    }

    /// Whether `finish` fsyncs the file and its directory (default true): finished episodes
    /// then survive a power loss, not only a killed process. Costs about a millisecond per
    /// episode here.
    pub fn set_durable(&mut self, durable: bool) {
        self.durable = durable;
    }

    /// Env steps written so far (not counting the reset).
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Writes the metadata record and attachments, closes the file, renames it into place and
    /// reports what was written.
    pub fn finish(mut self) -> Result<EpisodeSummary, DatasetError> {
        let mut meta: BTreeMap<String, String> = self.header.meta.extra.clone();
        let m = &self.header.meta;
        for (k, v) in [
            ("schema_version", schema::SCHEMA_VERSION.to_string()),
            ("task", self.header.task.clone()),
            ("dt_secs", self.header.dt_secs.to_string()),
            ("seed", m.seed.to_string()),
            ("source_kind", m.source_kind.clone()),
            ("source_path", m.source_path.clone()),
            ("source_hash", m.source_hash.clone()),
            ("operator", m.operator.clone()),
            ("hindsight_goals", m.hindsight_goals.to_string()),
            ("success", self.last_success.to_string()),
            ("return", self.return_.to_string()),
            ("steps", self.steps.to_string()),
        ] {
            meta.insert(k.to_string(), v);
        }
        let mut w = self.writer.take().ok_or_else(|| DatasetError::Corrupt {
            path: self.partial.clone(),
            message: "writer already finished".into(),
        })?;
        let t_end = self.log_time(self.steps as u32);
        let attach = |w: &mut mcap::Writer<_>, name: &str, media: &str, data: &str| {
            w.attach(&mcap::Attachment {
                log_time: t_end,
                create_time: t_end,
                name: name.into(),
                media_type: media.into(),
                data: std::borrow::Cow::Borrowed(data.as_bytes()),
            })
        };
        let deferred = std::mem::take(&mut self.deferred);
        let deferred_bytes = std::mem::take(&mut self.deferred_bytes);
        let mut sequence = self.sequence;
        (|| -> Result<(), mcap::McapError> {
            // End the steps' chunk; the viewer channels follow in chunks of their own.
            w.flush()?;
            for (channel, log_time, a, b) in deferred {
                let header = mcap::records::MessageHeader {
                    channel_id: channel,
                    sequence,
                    log_time,
                    publish_time: log_time,
                };
                sequence += 1;
                w.write_to_known_channel(&header, &deferred_bytes[a..b])?;
            }
            w.write_metadata(&mcap::records::Metadata {
                name: "episode".into(),
                metadata: meta,
            })?;
            if let Some(urdf) = &self.header.urdf {
                attach(&mut w, "robot.urdf", "application/xml", urdf)?;
            }
            if let Some(cfg) = &self.header.env_config_json {
                attach(&mut w, "env_config.json", "application/json", cfg)?;
            }
            w.finish()?;
            Ok(())
        })()
        .map_err(DatasetError::mcap(&self.partial))?;
        let HashingFile { out, hash, pos } = w.into_inner();
        let file = out.into_inner().map_err(|e| DatasetError::Io {
            path: self.partial.clone(),
            source: e.into_error(),
        })?;
        if self.durable {
            file.sync_all().map_err(DatasetError::io(&self.partial))?;
        }
        drop(file);
        std::fs::rename(&self.partial, &self.final_path)
            .map_err(DatasetError::io(&self.final_path))?;
        if self.durable {
            // Make the rename itself durable.
            if let Some(Ok(d)) = self.final_path.parent().map(File::open) {
                let _ = d.sync_all();
            }
        }
        Ok(EpisodeSummary {
            path: self.final_path.clone(),
            steps: self.steps,
            return_: self.return_,
            success: self.last_success,
            sha256: hex::encode(hash.finalize()),
            bytes: pos,
        })
    }

    /// Gives up on the episode: the partial file is removed.
    pub fn abort(mut self) -> Result<(), DatasetError> {
        self.writer = None;
        std::fs::remove_file(&self.partial).map_err(DatasetError::io(&self.partial))
    }
}

impl Drop for EpisodeWriter {
    fn drop(&mut self) {
        // Dropped without finish(): flush what there is so the partial file holds the
        // finished chunks, but never rename it.
        if let Some(w) = self.writer.as_mut() {
            let _ = w.flush();
        }
    }
}

/// An episode read back.
#[derive(Debug, Clone, PartialEq)]
pub struct Episode {
    pub path: PathBuf,
    pub task: String,
    pub dt_secs: f64,
    pub meta: EpisodeMeta,
    /// From the metadata record.
    pub success: bool,
    #[doc(alias = "return")]
    pub return_: f64,
    pub steps: Vec<StepRecord>,
    pub urdf: Option<String>,
    pub env_config_json: Option<String>,
}

/// Reads and checks one episode file.
pub fn read_episode(path: &Path) -> Result<Episode, DatasetError> {
    let data = std::fs::read(path).map_err(DatasetError::io(path))?;
    parse_episode(&data, path)
}

fn corrupt(path: &Path, message: impl Into<String>) -> DatasetError {
    DatasetError::Corrupt {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// Largest chunk a reader inflates, and the largest ratio to its compressed size: a corrupt
/// chunk header must not make the decompressor allocate what it claims.
const MAX_CHUNK_BYTES: u64 = 1 << 30;
const MAX_CHUNK_RATIO: u64 = 4096;

/// Receives each message: channel id and payload.
type MessageFn<'f> = dyn FnMut(u16, &[u8]) -> Result<(), DatasetError> + 'f;

thread_local! {
    /// One zstd decompression context per thread, reused across chunks and files.
    static ZSTD: std::cell::RefCell<Option<zstd::bulk::Decompressor<'static>>> = const { std::cell::RefCell::new(None) };
}

/// Calls `f(channel_id, payload)` for every message, in file order. Chunks are inflated here,
/// with their declared size bounded and their CRC checked before any record inside is parsed,
/// so a corrupt file is an error, never an absurd allocation.
fn for_each_message(
    data: &[u8],
    path: &Path,
    wanted: Option<(&mcap::Summary, &[u16])>,
    mut f: impl FnMut(u16, &[u8]) -> Result<(), DatasetError>,
) -> Result<(), DatasetError> {
    use mcap::records::Record;
    let inner_records = |buf: &[u8], f: &mut MessageFn| -> Result<(), DatasetError> {
        for r in mcap::read::LinearReader::sans_magic(buf) {
            if let Record::Message { header, data } = r.map_err(DatasetError::mcap(path))? {
                f(header.channel_id, &data)?;
            }
        }
        Ok(())
    };
    // With chunk indexes, visit only the chunks that hold one of the wanted channels.
    let mut records: Vec<Record> = Vec::new();
    let indexed = wanted.filter(|(s, _)| !s.chunk_indexes.is_empty());
    if let Some((summary, channels)) = indexed {
        for ci in &summary.chunk_indexes {
            if !channels
                .iter()
                .any(|c| ci.message_index_offsets.contains_key(c))
            {
                continue;
            }
            let start = ci.chunk_start_offset as usize;
            let end = start
                .checked_add(ci.chunk_length as usize)
                .filter(|&e| e <= data.len() && ci.chunk_length >= 9);
            let Some(end) = end else {
                return Err(corrupt(path, "a chunk index points outside the file"));
            };
            let (op, body) = (data[start], &data[start + 9..end]);
            records.push(mcap::read::parse_record(op, body).map_err(DatasetError::mcap(path))?);
        }
    } else {
        for r in mcap::read::LinearReader::new(data).map_err(DatasetError::mcap(path))? {
            records.push(r.map_err(DatasetError::mcap(path))?);
        }
    }
    for r in records {
        match r {
            Record::Chunk { header, data: body } => {
                let limit = MAX_CHUNK_BYTES.min(MAX_CHUNK_RATIO * body.len() as u64 + (1 << 20));
                if header.uncompressed_size > limit {
                    return Err(corrupt(
                        path,
                        format!(
                            "a chunk declares {} uncompressed bytes for {} compressed ones",
                            header.uncompressed_size,
                            body.len()
                        ),
                    ));
                }
                let buf = match header.compression.as_str() {
                    "zstd" => ZSTD
                        .with(|z| {
                            let mut z = z.borrow_mut();
                            if z.is_none() {
                                *z = zstd::bulk::Decompressor::new().ok();
                            }
                            match z.as_mut() {
                                Some(d) => d.decompress(&body, header.uncompressed_size as usize),
                                None => {
                                    zstd::bulk::decompress(&body, header.uncompressed_size as usize)
                                }
                            }
                        })
                        .map_err(|e| {
                            corrupt(path, format!("a zstd chunk does not decompress: {e}"))
                        })?,
                    "" => body.into_owned(),
                    other => {
                        return Err(corrupt(
                            path,
                            format!("chunk compression '{other}' is not supported (zstd or none)"),
                        ))
                    }
                };
                if buf.len() as u64 != header.uncompressed_size {
                    return Err(corrupt(
                        path,
                        format!(
                            "a chunk inflates to {} bytes, not the declared {}",
                            buf.len(),
                            header.uncompressed_size
                        ),
                    ));
                }
                if header.uncompressed_crc != 0 && crc32fast::hash(&buf) != header.uncompressed_crc
                {
                    return Err(corrupt(path, "a chunk fails its CRC check"));
                }
                inner_records(&buf, &mut f)?;
            }
            Record::Message { header, data } => f(header.channel_id, &data)?,
            _ => {}
        }
    }
    Ok(())
}

/// What every reader checks first: the summary, the `episode` metadata (schema version) and
/// the `/step` channel's schema.
struct Header {
    summary: mcap::Summary,
    meta_map: BTreeMap<String, String>,
    step_id: u16,
}

fn read_header(data: &[u8], path: &Path) -> Result<Header, DatasetError> {
    const MAGIC: &[u8] = b"\x89MCAP0\r\n";
    if data.len() < 2 * MAGIC.len() || &data[..MAGIC.len()] != MAGIC {
        return Err(corrupt(
            path,
            "does not start with the MCAP magic bytes (not an MCAP file)",
        ));
    }
    if &data[data.len() - MAGIC.len()..] != MAGIC {
        return Err(corrupt(
            path,
            "does not end with the MCAP magic bytes (truncated: the file was not finished)",
        ));
    }
    let summary = mcap::Summary::read(data)
        .map_err(DatasetError::mcap(path))?
        .ok_or_else(|| corrupt(path, "no summary section (the file was not finished)"))?;
    let mut meta_map: Option<BTreeMap<String, String>> = None;
    for idx in &summary.metadata_indexes {
        if idx.name == "episode" {
            let m = mcap::read::metadata(data, idx).map_err(DatasetError::mcap(path))?;
            meta_map = Some(m.metadata);
        }
    }
    let meta_map = meta_map.ok_or_else(|| corrupt(path, "no 'episode' metadata record"))?;
    let version_text = meta_map.get("schema_version").cloned().unwrap_or_default();
    let version: u32 = version_text.parse().map_err(|_| DatasetError::Field {
        path: path.to_path_buf(),
        field: "episode.schema_version".into(),
        message: format!("expected an integer, found '{version_text}'"),
    })?;
    if version > schema::SCHEMA_VERSION {
        return Err(DatasetError::NewerSchema {
            path: path.to_path_buf(),
            found: version,
            supported: schema::SCHEMA_VERSION,
        });
    }
    let step_channel = summary
        .channels
        .values()
        .find(|c| c.topic == "/step")
        .ok_or_else(|| corrupt(path, "no /step channel"))?;
    let schema_name = step_channel
        .schema
        .as_ref()
        .map(|s| s.name.clone())
        .unwrap_or_default();
    if schema_name != "dexlfd.v1.Step" {
        return Err(DatasetError::UnknownSchema {
            path: path.to_path_buf(),
            found: schema_name,
            expected: "dexlfd.v1.Step".into(),
        });
    }
    let step_id = step_channel.id;
    Ok(Header {
        summary,
        meta_map,
        step_id,
    })
}

/// Parses episode bytes; `path` labels errors. Never panics on bad input.
pub fn parse_episode(data: &[u8], path: &Path) -> Result<Episode, DatasetError> {
    let Header {
        summary,
        meta_map,
        step_id,
    } = read_header(data, path)?;
    let field = |k: &str| meta_map.get(k).cloned().unwrap_or_default();
    let robot_id = summary
        .channels
        .values()
        .find(|c| c.topic == "/robot_description")
        .map(|c| c.id);
    let mut steps = Vec::new();
    let mut urdf = None;
    let channels: Vec<u16> = std::iter::once(step_id).chain(robot_id).collect();
    for_each_message(
        data,
        path,
        Some((&summary, &channels)),
        |channel, payload| {
            if channel == step_id {
                let s = decode_step(payload)
                    .map_err(|e| corrupt(path, format!("/step message {}: {e}", steps.len())))?;
                steps.push(s);
            } else if Some(channel) == robot_id && urdf.is_none() {
                urdf = schema::parse_cdr_string(payload);
            }
            Ok(())
        },
    )?;
    let mut env_config_json = None;
    for idx in &summary.attachment_indexes {
        if idx.name == "env_config.json" {
            let a = mcap::read::attachment(data, idx).map_err(DatasetError::mcap(path))?;
            env_config_json = String::from_utf8(a.data.into_owned()).ok();
        }
    }
    let parse_f = |k: &str| field(k).parse::<f64>().unwrap_or(f64::NAN);
    let known = [
        "schema_version",
        "task",
        "dt_secs",
        "seed",
        "source_kind",
        "source_path",
        "source_hash",
        "operator",
        "hindsight_goals",
        "success",
        "return",
        "steps",
    ];
    let meta = EpisodeMeta {
        seed: field("seed").parse().unwrap_or(0),
        source_kind: field("source_kind"),
        source_path: field("source_path"),
        source_hash: field("source_hash"),
        operator: field("operator"),
        hindsight_goals: field("hindsight_goals") == "true",
        extra: meta_map
            .iter()
            .filter(|(k, _)| !known.contains(&k.as_str()))
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect(),
    };
    let declared_steps: usize = field("steps").parse().unwrap_or(usize::MAX);
    if steps.is_empty() || declared_steps != steps.len() - 1 {
        return Err(corrupt(
            path,
            format!(
                "metadata says {} steps, the file has {} /step messages",
                field("steps"),
                steps.len()
            ),
        ));
    }
    Ok(Episode {
        path: path.to_path_buf(),
        task: field("task"),
        dt_secs: parse_f("dt_secs"),
        meta,
        success: field("success") == "true",
        return_: parse_f("return"),
        steps,
        urdf,
        env_config_json,
    })
}

/// What the fast `dexlfd.v1.Step` reader reports: scalar fields, and packed-double fields as
/// their raw little-endian bytes.
trait StepSink {
    fn scalar(&mut self, field: u64, value: f64);
    fn flag(&mut self, field: u64, value: u64);
    fn doubles(&mut self, field: u64, le_bytes: &[u8]);
    fn floats(&mut self, _field: u64, _le_bytes: &[u8]) {}
}

fn varint(buf: &[u8], pos: &mut usize) -> Option<u64> {
    let mut v = 0u64;
    for shift in (0..64).step_by(7) {
        let b = *buf.get(*pos)?;
        *pos += 1;
        v |= ((b & 0x7f) as u64) << shift;
        if b < 0x80 {
            return Some(v);
        }
    }
    None
}

/// Walks the protobuf wire format of one `dexlfd.v1.Step`. Returns `None` on anything it does
/// not expect (another wire type, an unknown field, a truncated value); callers then fall back
/// to prost's generic decoder, so this stays correct for additive schema changes.
fn walk_step(buf: &[u8], sink: &mut impl StepSink) -> Option<()> {
    let mut pos = 0;
    while pos < buf.len() {
        let key = varint(buf, &mut pos)?;
        let (field, wire) = (key >> 3, key & 7);
        match (field, wire) {
            (1 | 10..=12 | 14, 0) => sink.flag(field, varint(buf, &mut pos)?),
            (2 | 9, 1) => {
                let b = buf.get(pos..pos + 8)?;
                pos += 8;
                sink.scalar(field, f64::from_le_bytes(b.try_into().ok()?));
            }
            (5..=8, 2) => {
                let len = varint(buf, &mut pos)? as usize;
                let end = pos
                    .checked_add(len)
                    .filter(|&e| e <= buf.len() && len.is_multiple_of(8))?;
                sink.doubles(field, &buf[pos..end]);
                pos = end;
            }
            (3 | 4 | 13, 2) => {
                let len = varint(buf, &mut pos)? as usize;
                let end = pos
                    .checked_add(len)
                    .filter(|&e| e <= buf.len() && len.is_multiple_of(4))?;
                sink.floats(field, &buf[pos..end]);
                pos = end;
            }
            _ => return None,
        }
    }
    Some(())
}

fn le_doubles(bytes: &[u8]) -> impl Iterator<Item = f64> + '_ {
    bytes
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
}

struct RecordSink {
    s: StepRecord,
    keypoints: Vec<f32>,
    detected: bool,
}

impl StepSink for RecordSink {
    fn scalar(&mut self, field: u64, v: f64) {
        match field {
            2 => self.s.sim_time = v,
            _ => self.s.reward = v,
        }
    }
    fn flag(&mut self, field: u64, v: u64) {
        match field {
            1 => self.s.step = v as u32,
            10 => self.s.success = v != 0,
            11 => self.s.terminated = v != 0,
            12 => self.s.truncated = v != 0,
            _ => self.detected = v != 0,
        }
    }
    fn doubles(&mut self, field: u64, b: &[u8]) {
        let v: Vec<f64> = le_doubles(b).collect();
        match field {
            5 => self.s.action = v,
            6 => self.s.observation = v,
            7 => self.s.achieved_goal = v,
            _ => self.s.desired_goal = v,
        }
    }
    fn floats(&mut self, field: u64, b: &[u8]) {
        let v: Vec<f32> = b
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        match field {
            3 => self.keypoints = v,
            4 => self.s.joint_targets = v,
            _ => self.s.joint_positions = v,
        }
    }
}

/// Decodes a `dexlfd.v1.Step` into a [`StepRecord`] with the fast reader (vectors of their
/// exact size), falling back to prost for anything unexpected. The tests compare the two.
pub fn decode_step(buf: &[u8]) -> Result<StepRecord, prost::DecodeError> {
    let mut sink = RecordSink {
        s: StepRecord::default(),
        keypoints: Vec::new(),
        detected: false,
    };
    match walk_step(buf, &mut sink) {
        Some(()) => {
            let mut s = sink.s;
            s.human_keypoints = sink.detected.then_some(sink.keypoints);
            Ok(s)
        }
        None => pb::Step::decode(buf).map(StepRecord::from_proto),
    }
}

/// The learning fields of one step, borrowed from the message bytes.
#[derive(Default)]
struct LearningSlices<'b> {
    step: u64,
    reward: f64,
    action: &'b [u8],
    observation: &'b [u8],
    achieved_goal: &'b [u8],
    desired_goal: &'b [u8],
    success: bool,
}

impl<'b> LearningSlices<'b> {
    fn walk(buf: &'b [u8]) -> Option<Self> {
        // The sink cannot hold borrows of `buf` through the trait, so collect offsets.
        struct Offsets {
            fields: [(usize, usize); 4],
            step: u64,
            reward: f64,
            success: bool,
            base: usize,
        }
        impl StepSink for Offsets {
            fn scalar(&mut self, field: u64, v: f64) {
                if field == 9 {
                    self.reward = v;
                }
            }
            fn flag(&mut self, field: u64, v: u64) {
                match field {
                    1 => self.step = v,
                    10 => self.success = v != 0,
                    _ => {}
                }
            }
            fn doubles(&mut self, field: u64, b: &[u8]) {
                let slot = match field {
                    5 => 0,
                    6 => 1,
                    7 => 2,
                    8 => 3,
                    _ => return,
                };
                let start = b.as_ptr() as usize - self.base;
                self.fields[slot] = (start, start + b.len());
            }
        }
        let mut o = Offsets {
            fields: [(0, 0); 4],
            step: 0,
            reward: 0.0,
            success: false,
            base: buf.as_ptr() as usize,
        };
        walk_step(buf, &mut o)?;
        let f = |i: usize| &buf[o.fields[i].0..o.fields[i].1];
        Some(LearningSlices {
            step: o.step,
            reward: o.reward,
            action: f(0),
            observation: f(1),
            achieved_goal: f(2),
            desired_goal: f(3),
            success: o.success,
        })
    }
}

/// Reads the learning arrays of an episode file directly (no per-step allocation): the fast
/// path for training. Same checks as [`read_episode`].
pub fn read_episode_arrays(path: &Path) -> Result<EpisodeArrays, DatasetError> {
    let data = std::fs::read(path).map_err(DatasetError::io(path))?;
    parse_episode_arrays(&data, path)
}

/// [`read_episode_arrays`] on bytes in memory.
pub fn parse_episode_arrays(data: &[u8], path: &Path) -> Result<EpisodeArrays, DatasetError> {
    let Header {
        summary,
        meta_map,
        step_id,
    } = read_header(data, path)?;
    let steps: usize = meta_map
        .get("steps")
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    let mut a = EpisodeArrays {
        success: meta_map
            .get("success")
            .map(|s| s == "true")
            .unwrap_or(false),
        ..Default::default()
    };
    let mut k = 0usize;
    for_each_message(
        data,
        path,
        Some((&summary, &[step_id])),
        |channel, payload| {
            if channel != step_id {
                return Ok(());
            }
            let owned;
            let sl = match LearningSlices::walk(payload) {
                Some(sl) => sl,
                None => {
                    // Unexpected wire layout: decode generically, then re-encode the fields we need.
                    owned = decode_step_generic(payload)
                        .map_err(|e| corrupt(path, format!("/step message {k}: {e}")))?;
                    return push_arrays(&mut a, k, &owned, path).map(|_| k += 1);
                }
            };
            let dims = |b: &[u8]| b.len() / 8;
            if k == 0 {
                a.obs_dim = dims(sl.observation);
                a.goal_dim = dims(sl.achieved_goal);
                a.observations.reserve((steps + 1) * a.obs_dim);
                a.achieved_goals.reserve((steps + 1) * a.goal_dim);
            }
            if k == 1 {
                a.action_dim = dims(sl.action);
                a.actions.reserve(steps * a.action_dim);
                a.desired_goals.reserve(steps * a.goal_dim);
                a.rewards.reserve(steps);
            }
            let check = |field: &str, want: usize, b: &[u8]| {
                if dims(b) == want {
                    Ok(())
                } else {
                    Err(DatasetError::Field {
                        path: path.to_path_buf(),
                        field: format!("step {k}.{field}"),
                        message: format!(
                            "expected {want} values (as at the first step), found {}",
                            dims(b)
                        ),
                    })
                }
            };
            check("observation", a.obs_dim, sl.observation)?;
            check("achieved_goal", a.goal_dim, sl.achieved_goal)?;
            a.observations.extend(le_doubles(sl.observation));
            a.achieved_goals.extend(le_doubles(sl.achieved_goal));
            if k > 0 {
                check("action", a.action_dim, sl.action)?;
                check("desired_goal", a.goal_dim, sl.desired_goal)?;
                a.actions.extend(le_doubles(sl.action));
                a.desired_goals.extend(le_doubles(sl.desired_goal));
                a.rewards.push(sl.reward);
            }
            let _ = (sl.step, sl.success);
            k += 1;
            Ok(())
        },
    )?;
    if k == 0 || k != steps + 1 {
        return Err(corrupt(
            path,
            format!("metadata says {steps} steps, the file has {k} /step messages"),
        ));
    }
    Ok(a)
}

fn push_arrays(
    a: &mut EpisodeArrays,
    k: usize,
    s: &StepRecord,
    path: &Path,
) -> Result<(), DatasetError> {
    if k == 0 {
        a.obs_dim = s.observation.len();
        a.goal_dim = s.achieved_goal.len();
    }
    if k == 1 {
        a.action_dim = s.action.len();
    }
    if s.observation.len() != a.obs_dim
        || s.achieved_goal.len() != a.goal_dim
        || (k > 0 && (s.action.len() != a.action_dim || s.desired_goal.len() != a.goal_dim))
    {
        return Err(DatasetError::Field {
            path: path.to_path_buf(),
            field: format!("step {k}"),
            message: "vector sizes differ from the first step's".into(),
        });
    }
    a.observations.extend_from_slice(&s.observation);
    a.achieved_goals.extend_from_slice(&s.achieved_goal);
    if k > 0 {
        a.actions.extend_from_slice(&s.action);
        a.desired_goals.extend_from_slice(&s.desired_goal);
        a.rewards.push(s.reward);
    }
    Ok(())
}

/// The generic (prost) decoder, for comparison.
pub fn decode_step_generic(buf: &[u8]) -> Result<StepRecord, prost::DecodeError> {
    pb::Step::decode(buf).map(StepRecord::from_proto)
}

/// Flattens an episode for learning: `T + 1` observations and achieved goals (reset included),
/// `T` actions, desired goals (the goal in force at each step), rewards.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EpisodeArrays {
    pub obs_dim: usize,
    pub action_dim: usize,
    pub goal_dim: usize,
    /// (T + 1) x obs_dim, row-major.
    pub observations: Vec<f64>,
    /// (T + 1) x goal_dim.
    pub achieved_goals: Vec<f64>,
    /// T x goal_dim: the desired goal when each action was taken.
    pub desired_goals: Vec<f64>,
    /// T x action_dim: action t was applied after observation t.
    pub actions: Vec<f64>,
    /// T.
    pub rewards: Vec<f64>,
    pub success: bool,
}

impl EpisodeArrays {
    /// Number of transitions T.
    pub fn len(&self) -> usize {
        self.rewards.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }
}

impl Episode {
    /// The flat arrays of [`EpisodeArrays`]; steps must agree in their dimensions.
    pub fn to_arrays(&self) -> Result<EpisodeArrays, DatasetError> {
        let first = self
            .steps
            .first()
            .ok_or_else(|| corrupt(&self.path, "empty episode"))?;
        let (od, gd) = (first.observation.len(), first.achieved_goal.len());
        let ad = self.steps.get(1).map(|s| s.action.len()).unwrap_or(0);
        let mut a = EpisodeArrays {
            obs_dim: od,
            action_dim: ad,
            goal_dim: gd,
            success: self.success,
            ..Default::default()
        };
        for (k, s) in self.steps.iter().enumerate() {
            let dim_err = |field: &str, want: usize, got: usize| DatasetError::Field {
                path: self.path.clone(),
                field: format!("step {k}.{field}"),
                message: format!("expected {want} values (as at the first step), found {got}"),
            };
            if s.observation.len() != od {
                return Err(dim_err("observation", od, s.observation.len()));
            }
            if s.achieved_goal.len() != gd {
                return Err(dim_err("achieved_goal", gd, s.achieved_goal.len()));
            }
            a.observations.extend_from_slice(&s.observation);
            a.achieved_goals.extend_from_slice(&s.achieved_goal);
            if k > 0 {
                if s.action.len() != ad {
                    return Err(dim_err("action", ad, s.action.len()));
                }
                if s.desired_goal.len() != gd {
                    return Err(dim_err("desired_goal", gd, s.desired_goal.len()));
                }
                a.actions.extend_from_slice(&s.action);
                a.desired_goals.extend_from_slice(&s.desired_goal);
                a.rewards.push(s.reward);
            }
        }
        Ok(a)
    }
}

/// Writes `text` to `path` atomically (temporary sibling, fsync, rename).
pub(crate) fn write_atomic(path: &Path, text: &[u8]) -> Result<(), DatasetError> {
    let tmp = path.with_extension("tmp");
    let mut f = File::create(&tmp).map_err(DatasetError::io(&tmp))?;
    f.write_all(text)
        .and_then(|_| f.sync_all())
        .map_err(DatasetError::io(&tmp))?;
    std::fs::rename(&tmp, path).map_err(DatasetError::io(path))
}

/// The viewer channels of an episode, one [`VizFrame`] per step (index = step), decoded from
/// `/viz/tf`, `/viz/keypoints`, `/viz/achieved_goal` and `/viz/desired_goal`. A step's
/// `transforms` holds only what that step's message carried (the writer skips transforms
/// identical to the last ones sent): accumulate them to get every link.
pub fn read_episode_viz(path: &Path) -> Result<Vec<VizFrame>, DatasetError> {
    Ok(read_episode_with_viz(path)?.1)
}

/// [`read_episode`] and [`read_episode_viz`] from one read of the file.
pub fn read_episode_with_viz(path: &Path) -> Result<(Episode, Vec<VizFrame>), DatasetError> {
    let data = std::fs::read(path).map_err(DatasetError::io(path))?;
    let episode = parse_episode(&data, path)?;
    let Header { summary, .. } = read_header(&data, path)?;
    let topic_id = |t: &str| {
        summary
            .channels
            .values()
            .find(|c| c.topic == t)
            .map(|c| c.id)
    };
    let (tf, kp, ach, des, cam) = (
        topic_id("/viz/tf"),
        topic_id("/viz/keypoints"),
        topic_id("/viz/achieved_goal"),
        topic_id("/viz/desired_goal"),
        topic_id("/camera/image"),
    );
    let channels: Vec<u16> = [tf, kp, ach, des, cam].into_iter().flatten().collect();
    let ns = |t: &Option<prost_types::Timestamp>| {
        t.as_ref()
            .map(|t| t.seconds as i128 * 1_000_000_000 + t.nanos as i128)
            .unwrap_or(0)
    };
    let v3 = |v: &Option<foxglove::Vector3>| v.as_ref().map_or([0.0; 3], |v| [v.x, v.y, v.z]);
    let q4 = |q: &Option<foxglove::Quaternion>| {
        q.as_ref()
            .map_or([0.0, 0.0, 0.0, 1.0], |q| [q.x, q.y, q.z, q.w])
    };
    // (stamp, channel, decoded) first; steps come from the stamps (t0 = the first stamp).
    let mut items: Vec<(i128, u16, VizFrame)> = Vec::new();
    for_each_message(&data, path, Some((&summary, &channels)), |ch, payload| {
        // The chunks visited also hold other channels' messages (e.g. `/log`).
        if !channels.contains(&ch) {
            return Ok(());
        }
        let bad = |e: prost::DecodeError| corrupt(path, format!("viewer channel {ch}: {e}"));
        let mut f = VizFrame::default();
        let stamp;
        if Some(ch) == tf {
            let m = foxglove::FrameTransforms::decode(payload).map_err(bad)?;
            stamp = m.transforms.first().map_or(0, |t| ns(&t.timestamp));
            f.transforms = m
                .transforms
                .iter()
                .map(|t| Transform {
                    parent: t.parent_frame_id.clone(),
                    child: t.child_frame_id.clone(),
                    translation: v3(&t.translation),
                    rotation_xyzw: q4(&t.rotation),
                })
                .collect();
        } else if Some(ch) == cam {
            let m = foxglove::CompressedImage::decode(payload).map_err(bad)?;
            stamp = ns(&m.timestamp);
            f.image = Some(CameraImage {
                format: m.format,
                data: m.data,
            });
        } else if Some(ch) == kp {
            let m = foxglove::PosesInFrame::decode(payload).map_err(bad)?;
            stamp = ns(&m.timestamp);
            f.keypoints = Some((
                m.frame_id.clone(),
                m.poses.iter().map(|p| v3(&p.position)).collect(),
            ));
        } else {
            let m = foxglove::PoseInFrame::decode(payload).map_err(bad)?;
            stamp = ns(&m.timestamp);
            let pose = m.pose.as_ref().map(|p| Pose {
                frame_id: m.frame_id.clone(),
                position: v3(&p.position),
                orientation_xyzw: q4(&p.orientation),
            });
            if Some(ch) == ach {
                f.achieved_goal = pose;
            } else {
                f.desired_goal = pose;
            }
        }
        items.push((stamp, ch, f));
        Ok(())
    })?;
    let mut frames = vec![VizFrame::default(); episode.steps.len()];
    let t0 = items.iter().map(|i| i.0).min().unwrap_or(0);
    let dt_ns = (episode.dt_secs * 1e9).max(1.0);
    for (stamp, _, f) in items {
        let k = (((stamp - t0) as f64) / dt_ns).round() as usize;
        let Some(slot) = frames.get_mut(k) else {
            continue;
        };
        slot.transforms.extend(f.transforms);
        if f.keypoints.is_some() {
            slot.keypoints = f.keypoints;
        }
        if f.achieved_goal.is_some() {
            slot.achieved_goal = f.achieved_goal;
        }
        if f.desired_goal.is_some() {
            slot.desired_goal = f.desired_goal;
        }
        if f.image.is_some() {
            slot.image = f.image;
        }
    }
    Ok((episode, frames))
}
