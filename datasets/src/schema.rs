//! The message schemas of an episode file: `dexlfd.v1.Step` and the Foxglove schemas of the
//! viewer channels (protobuf, compiled from `datasets/proto/` at build time), and the ROS 2
//! `std_msgs/msg/String` of `/robot_description`.

use prost::Message as _;
use prost_types::{FileDescriptorProto, FileDescriptorSet};

/// Generated `dexlfd.v1` types.
pub mod dexlfd {
    pub mod v1 {
        include!(concat!(env!("OUT_DIR"), "/dexlfd.v1.rs"));
    }
}

/// Generated Foxglove schema types.
pub mod foxglove {
    include!(concat!(env!("OUT_DIR"), "/foxglove.rs"));
}

/// The schema version this build writes; readers refuse newer ones (see SCHEMA.md).
pub const SCHEMA_VERSION: u32 = 1;

/// Every compiled schema file, as one FileDescriptorSet.
const DESCRIPTORS: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/descriptors.bin"));

/// The serialized FileDescriptorSet for one message type: the file that declares it and every
/// file it imports, as MCAP's protobuf profile wants in a schema record. Computed once per
/// type and process.
pub fn descriptor_set_for(full_name: &str) -> Vec<u8> {
    static CACHE: std::sync::Mutex<Vec<(String, Vec<u8>)>> = std::sync::Mutex::new(Vec::new());
    let mut cache = CACHE.lock().unwrap_or_else(|p| p.into_inner());
    if let Some((_, b)) = cache.iter().find(|(n, _)| n == full_name) {
        return b.clone();
    }
    let b = build_descriptor_set(full_name);
    cache.push((full_name.to_string(), b.clone()));
    b
}

fn build_descriptor_set(full_name: &str) -> Vec<u8> {
    let all = FileDescriptorSet::decode(DESCRIPTORS).unwrap_or_default();
    let (package, message) = full_name.rsplit_once('.').unwrap_or(("", full_name));
    let Some(root) = all
        .file
        .iter()
        .find(|f| f.package() == package && f.message_type.iter().any(|m| m.name() == message))
    else {
        return Vec::new();
    };
    let mut wanted: Vec<&FileDescriptorProto> = Vec::new();
    let mut stack = vec![root];
    while let Some(f) = stack.pop() {
        if wanted.iter().any(|w| w.name() == f.name()) {
            continue;
        }
        wanted.push(f);
        for dep in &f.dependency {
            if let Some(d) = all.file.iter().find(|x| x.name() == dep) {
                stack.push(d);
            }
        }
    }
    // Dependencies first, as descriptor pools like them.
    wanted.reverse();
    FileDescriptorSet {
        file: wanted.into_iter().cloned().collect(),
    }
    .encode_to_vec()
}

fn varint(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

fn put_double(out: &mut Vec<u8>, field: u64, v: f64) {
    if v != 0.0 {
        varint(out, field << 3 | 1);
        out.extend_from_slice(&v.to_le_bytes());
    }
}

fn put_bytes(out: &mut Vec<u8>, field: u64, b: &[u8]) {
    varint(out, field << 3 | 2);
    varint(out, b.len() as u64);
    out.extend_from_slice(b);
}

/// `foxglove.FrameTransforms` with every transform stamped `t_ns`, encoded directly (the
/// same bytes prost writes for the generated message, without building it; a test compares).
pub fn encode_frame_transforms<'a>(
    t_ns: u64,
    transforms: impl Iterator<Item = &'a crate::episode::Transform>,
    out: &mut Vec<u8>,
) {
    let mut stamp = Vec::with_capacity(12);
    let (secs, nanos) = (t_ns / 1_000_000_000, t_ns % 1_000_000_000);
    if secs != 0 {
        varint(&mut stamp, 1 << 3);
        varint(&mut stamp, secs);
    }
    if nanos != 0 {
        varint(&mut stamp, 2 << 3);
        varint(&mut stamp, nanos);
    }
    let mut one = Vec::with_capacity(128);
    let mut inner = Vec::with_capacity(40);
    for tr in transforms {
        one.clear();
        put_bytes(&mut one, 1, &stamp);
        if !tr.parent.is_empty() {
            put_bytes(&mut one, 2, tr.parent.as_bytes());
        }
        if !tr.child.is_empty() {
            put_bytes(&mut one, 3, tr.child.as_bytes());
        }
        inner.clear();
        for (i, v) in tr.translation.iter().enumerate() {
            put_double(&mut inner, i as u64 + 1, *v);
        }
        put_bytes(&mut one, 4, &inner);
        inner.clear();
        for (i, v) in tr.rotation_xyzw.iter().enumerate() {
            put_double(&mut inner, i as u64 + 1, *v);
        }
        put_bytes(&mut one, 5, &inner);
        put_bytes(out, 1, &one);
    }
}

/// `std_msgs/msg/String` in ROS 2's message definition language.
pub const ROS2_STRING_SCHEMA: &str = "string data\n";

/// A ROS 2 `std_msgs/msg/String` in CDR (little-endian encapsulation): what rerun and Foxglove
/// read from `/robot_description`.
pub fn cdr_string(text: &str) -> Vec<u8> {
    let mut out = Vec::with_capacity(text.len() + 9);
    out.extend_from_slice(&[0x00, 0x01, 0x00, 0x00]);
    out.extend_from_slice(&((text.len() + 1) as u32).to_le_bytes());
    out.extend_from_slice(text.as_bytes());
    out.push(0);
    out
}

/// Inverse of [`cdr_string`]; `None` for anything else.
pub fn parse_cdr_string(data: &[u8]) -> Option<String> {
    if data.len() < 8 || data[..2] != [0x00, 0x01] {
        return None;
    }
    let len = u32::from_le_bytes(data[4..8].try_into().ok()?) as usize;
    let body = data.get(8..8 + len)?;
    let body = body.strip_suffix(&[0]).unwrap_or(body);
    String::from_utf8(body.to_vec()).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn descriptor_sets_are_self_contained() {
        for name in [
            "dexlfd.v1.Step",
            "foxglove.FrameTransforms",
            "foxglove.PoseInFrame",
            "foxglove.PosesInFrame",
            "foxglove.Log",
        ] {
            let fds = FileDescriptorSet::decode(descriptor_set_for(name).as_slice()).unwrap();
            assert!(!fds.file.is_empty(), "{name}");
            let names: Vec<&str> = fds.file.iter().map(|f| f.name()).collect();
            for f in &fds.file {
                for d in &f.dependency {
                    assert!(
                        names.contains(&d.as_str()),
                        "{name}: {d} missing from {names:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn hand_encoded_transforms_match_prost() {
        let trs = [
            crate::episode::Transform {
                parent: "world".into(),
                child: "palm".into(),
                translation: [0.1, 0.0, -2.5],
                rotation_xyzw: [0.0, 0.6, 0.0, 0.8],
            },
            crate::episode::Transform {
                parent: "palm".into(),
                child: "tip".into(),
                translation: [0.0; 3],
                rotation_xyzw: [0.0, 0.0, 0.0, 1.0],
            },
        ];
        for t_ns in [0u64, 5, 3_000_000_000, 1_700_000_000_123_456_789] {
            let mut ours = Vec::new();
            encode_frame_transforms(t_ns, trs.iter(), &mut ours);
            let theirs = foxglove::FrameTransforms {
                transforms: trs
                    .iter()
                    .map(|t| foxglove::FrameTransform {
                        timestamp: Some(prost_types::Timestamp {
                            seconds: (t_ns / 1_000_000_000) as i64,
                            nanos: (t_ns % 1_000_000_000) as i32,
                        }),
                        parent_frame_id: t.parent.clone(),
                        child_frame_id: t.child.clone(),
                        translation: Some(foxglove::Vector3 {
                            x: t.translation[0],
                            y: t.translation[1],
                            z: t.translation[2],
                        }),
                        rotation: Some(foxglove::Quaternion {
                            x: t.rotation_xyzw[0],
                            y: t.rotation_xyzw[1],
                            z: t.rotation_xyzw[2],
                            w: t.rotation_xyzw[3],
                        }),
                    })
                    .collect(),
            }
            .encode_to_vec();
            assert_eq!(ours, theirs, "t = {t_ns}");
        }
    }

    #[test]
    fn cdr_string_round_trip() {
        let s = "<robot name=\"x\"/>";
        let b = cdr_string(s);
        assert_eq!(&b[4..8], &((s.len() + 1) as u32).to_le_bytes());
        assert_eq!(parse_cdr_string(&b).as_deref(), Some(s));
        assert_eq!(parse_cdr_string(b"junk"), None);
    }
}
