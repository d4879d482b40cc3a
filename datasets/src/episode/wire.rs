//! The fast reader of the protobuf wire format of `dexlfd.v1.Step`, with prost's generic
//! decoder as its fallback.

use prost::Message as _;

use super::*;
use crate::schema::dexlfd::v1 as pb;

/// What the fast `dexlfd.v1.Step` reader reports: scalar fields, and packed-double fields as
/// their raw little-endian bytes.
pub(super) trait StepSink {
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
pub(super) fn walk_step(buf: &[u8], sink: &mut impl StepSink) -> Option<()> {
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

pub(super) fn le_doubles(bytes: &[u8]) -> impl Iterator<Item = f64> + '_ {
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

/// The generic (prost) decoder, for comparison.
pub fn decode_step_generic(buf: &[u8]) -> Result<StepRecord, prost::DecodeError> {
    pb::Step::decode(buf).map(StepRecord::from_proto)
}
