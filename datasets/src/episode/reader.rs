//! Reading an episode file back: the MCAP records, the checks, the steps and the viewer
//! channels.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use prost::Message as _;

use super::*;
use crate::error::DatasetError;
use crate::schema::{self, foxglove};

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

pub(super) fn corrupt(path: &Path, message: impl Into<String>) -> DatasetError {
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
pub(super) fn for_each_message(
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
pub(super) struct Header {
    pub(super) summary: mcap::Summary,
    pub(super) meta_map: BTreeMap<String, String>,
    pub(super) step_id: u16,
}

pub(super) fn read_header(data: &[u8], path: &Path) -> Result<Header, DatasetError> {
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
