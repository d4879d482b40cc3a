//! [`EpisodeWriter`]: one episode into one MCAP file, written as `*.mcap.partial` and
//! renamed when finished.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

use super::*;
use crate::error::DatasetError;
use crate::schema::{self, foxglove};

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

/// Writes `text` to `path` atomically (temporary sibling, fsync, rename).
pub(crate) fn write_atomic(path: &Path, text: &[u8]) -> Result<(), DatasetError> {
    let tmp = path.with_extension("tmp");
    let mut f = File::create(&tmp).map_err(DatasetError::io(&tmp))?;
    f.write_all(text)
        .and_then(|_| f.sync_all())
        .map_err(DatasetError::io(&tmp))?;
    std::fs::rename(&tmp, path).map_err(DatasetError::io(path))
}
