//! Human hand keypoints and the canonical wrist frame.
//!
//! Keypoints follow MediaPipe's order (21 points, metres): 0 wrist; 1-4 thumb (CMC, MCP, IP,
//! tip); 5-8 index (MCP, PIP, DIP, tip); 9-12 middle; 13-16 ring; 17-20 little.
//!
//! ## The canonical wrist frame
//!
//! Built from four palm landmarks of a right hand (left hands are mirrored first):
//!
//! ```text
//!                 z  (wrist -> middle MCP: along the fingers)
//!                 ^
//!     little  o   o   o  o  index          y = z × x points out of the back of the hand,
//!       MCP   ·   |      MCP               so the palm faces -y.
//!             ·   |
//!  x <--------·---o  wrist  (x: from the little MCP towards the index MCP, made
//!  (thumb side)                orthogonal to z)
//! ```
//!
//! - origin: the wrist (0);
//! - z: unit vector from the wrist to the middle-finger MCP (9);
//! - x: the component of (index MCP (5) - little MCP (17)) orthogonal to z, normalised;
//! - y = z × x.
//!
//! The Shadow hand's palm link uses the same convention (fingers along +z, the first finger
//! and thumb towards +x, palm facing -y), so vectors in this frame compare with palm-frame
//! robot vectors after one fixed rotation (see `retargeter`).
//!
//! A left hand is turned into a right hand by mirroring its points across the source
//! frame's y-z plane (x -> -x) before the frame is built; everything downstream sees right
//! hands only.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

/// Number of keypoints.
pub const KEYPOINT_COUNT: usize = 21;

/// Keypoint names in order.
pub const KEYPOINT_NAMES: [&str; KEYPOINT_COUNT] = [
    "wrist",
    "thumb_cmc",
    "thumb_mcp",
    "thumb_ip",
    "thumb_tip",
    "index_mcp",
    "index_pip",
    "index_dip",
    "index_tip",
    "middle_mcp",
    "middle_pip",
    "middle_dip",
    "middle_tip",
    "ring_mcp",
    "ring_pip",
    "ring_dip",
    "ring_tip",
    "little_mcp",
    "little_pip",
    "little_dip",
    "little_tip",
];

pub const WRIST: usize = 0;
pub const INDEX_MCP: usize = 5;
pub const MIDDLE_MCP: usize = 9;
pub const LITTLE_MCP: usize = 17;
/// Fingertips in finger order (thumb, index, middle, ring, little).
pub const TIPS: [usize; 5] = [4, 8, 12, 16, 20];
/// The middle joint of each finger: thumb IP, then the PIPs.
pub const MIDDLE_JOINTS: [usize; 5] = [3, 6, 10, 14, 18];

/// Which hand the keypoints are of.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Handedness {
    #[default]
    Right,
    Left,
}

/// One hand pose: 21 keypoints in metres in the source's frame, and which hand it is.
#[derive(Debug, Clone, PartialEq)]
pub struct HandKeypoints {
    pub points: [Vector3<f64>; KEYPOINT_COUNT],
    pub handedness: Handedness,
}

/// Why a hand pose cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HandError {
    #[error("keypoint {index} ({name}) is not finite: {value:?}")]
    NonFinite {
        index: usize,
        name: &'static str,
        value: [f64; 3],
    },
    #[error("keypoint {index} ({name}) is {distance_m:.3e} m from the origin; expected a hand in metres (under {limit_m} m)")]
    OutOfRange {
        index: usize,
        name: &'static str,
        distance_m: f64,
        limit_m: f64,
    },
    #[error("degenerate hand: {0} (the wrist frame needs distinct wrist, index, middle and little MCPs)")]
    Degenerate(&'static str),
    #[error("expected {expected} keypoint coordinates, found {found}")]
    WrongLength { expected: usize, found: usize },
}

/// Largest plausible keypoint distance from the source origin.
pub const MAX_KEYPOINT_DISTANCE_M: f64 = 100.0;

impl HandKeypoints {
    /// From 63 numbers (x0, y0, z0, x1, ...), metres.
    pub fn from_flat(flat: &[f64], handedness: Handedness) -> Result<Self, HandError> {
        if flat.len() != 3 * KEYPOINT_COUNT {
            return Err(HandError::WrongLength {
                expected: 3 * KEYPOINT_COUNT,
                found: flat.len(),
            });
        }
        let mut points = [Vector3::zeros(); KEYPOINT_COUNT];
        for (i, p) in points.iter_mut().enumerate() {
            *p = Vector3::new(flat[3 * i], flat[3 * i + 1], flat[3 * i + 2]);
        }
        Ok(HandKeypoints { points, handedness })
    }

    /// The 63 numbers, x0, y0, z0, x1, ...
    pub fn to_flat(&self) -> Vec<f64> {
        self.points.iter().flat_map(|p| [p.x, p.y, p.z]).collect()
    }

    /// Checks that every point is finite and plausibly placed.
    pub fn validate(&self) -> Result<(), HandError> {
        for (index, p) in self.points.iter().enumerate() {
            if !p.iter().all(|v| v.is_finite()) {
                return Err(HandError::NonFinite {
                    index,
                    name: KEYPOINT_NAMES[index],
                    value: [p.x, p.y, p.z],
                });
            }
            let d = p.norm();
            if d > MAX_KEYPOINT_DISTANCE_M {
                return Err(HandError::OutOfRange {
                    index,
                    name: KEYPOINT_NAMES[index],
                    distance_m: d,
                    limit_m: MAX_KEYPOINT_DISTANCE_M,
                });
            }
        }
        Ok(())
    }

    /// The points as a right hand: left hands mirrored (x -> -x), right hands unchanged.
    pub fn as_right_hand(&self) -> [Vector3<f64>; KEYPOINT_COUNT] {
        let mut pts = self.points;
        if self.handedness == Handedness::Left {
            for p in pts.iter_mut() {
                p.x = -p.x;
            }
        }
        pts
    }

    /// `source_from_wrist`: the canonical wrist frame in the source frame, of the points as a
    /// right hand (see the module docs).
    pub fn wrist_frame(&self) -> Result<Isometry3<f64>, HandError> {
        self.validate()?;
        wrist_frame_of(&self.as_right_hand())
    }

    /// The keypoints expressed in their canonical wrist frame (as a right hand).
    pub fn in_wrist_frame(&self) -> Result<[Vector3<f64>; KEYPOINT_COUNT], HandError> {
        self.validate()?;
        let pts = self.as_right_hand();
        let frame = wrist_frame_of(&pts)?;
        let inv = frame.inverse();
        let mut out = pts;
        for p in out.iter_mut() {
            *p = inv.transform_point(&(*p).into()).coords;
        }
        Ok(out)
    }
}

/// The canonical wrist frame of right-hand points (no mirroring, no validation).
pub fn wrist_frame_of(pts: &[Vector3<f64>; KEYPOINT_COUNT]) -> Result<Isometry3<f64>, HandError> {
    let wrist = pts[WRIST];
    let along = pts[MIDDLE_MCP] - wrist;
    let scale = along.norm();
    if scale < 1e-6 {
        return Err(HandError::Degenerate(
            "the wrist and the middle MCP coincide",
        ));
    }
    let z = along / scale;
    let across = pts[INDEX_MCP] - pts[LITTLE_MCP];
    let x_raw = across - z * z.dot(&across);
    let xn = x_raw.norm();
    if xn < 1e-6 || xn < 1e-3 * scale {
        return Err(HandError::Degenerate(
            "the index and little MCPs lie on the wrist-middle line",
        ));
    }
    let x = x_raw / xn;
    let y = z.cross(&x);
    let r = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    Ok(Isometry3::from_parts(
        Translation3::from(wrist),
        UnitQuaternion::from_rotation_matrix(&r),
    ))
}

/// Joint positions of one Leap Motion finger as the service reports them (millimetres, the
/// device frame): the start of the metacarpal (`carpPosition`), the MCP, PIP and DIP joints
/// and the tip of the distal bone (`btipPosition`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LeapFinger {
    pub carp_mm: Vector3<f64>,
    pub mcp_mm: Vector3<f64>,
    pub pip_mm: Vector3<f64>,
    pub dip_mm: Vector3<f64>,
    pub btip_mm: Vector3<f64>,
}

/// Converts a Leap Motion hand (wrist and five fingers, thumb first) to the 21 keypoints in
/// metres. Leap models the thumb with a zero-length metacarpal (its `carpPosition` equals its
/// `mcpPosition`) and calls the real thumb metacarpal the proximal bone, so the thumb's
/// keypoints are CMC = `mcpPosition`, MCP = `pipPosition`, IP = `dipPosition`, tip =
/// `btipPosition`; the other fingers map MCP/PIP/DIP/tip one to one.
pub fn from_leap(
    wrist_mm: Vector3<f64>,
    fingers: &[LeapFinger; 5],
    handedness: Handedness,
) -> HandKeypoints {
    let mm = 1e-3;
    let mut points = [Vector3::zeros(); KEYPOINT_COUNT];
    points[WRIST] = wrist_mm * mm;
    let t = &fingers[0];
    points[1] = t.mcp_mm * mm;
    points[2] = t.pip_mm * mm;
    points[3] = t.dip_mm * mm;
    points[4] = t.btip_mm * mm;
    for (f, finger) in fingers.iter().enumerate().skip(1) {
        let base = 1 + 4 * f;
        points[base] = finger.mcp_mm * mm;
        points[base + 1] = finger.pip_mm * mm;
        points[base + 2] = finger.dip_mm * mm;
        points[base + 3] = finger.btip_mm * mm;
    }
    HandKeypoints { points, handedness }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flat_hand() -> [Vector3<f64>; KEYPOINT_COUNT] {
        // A right hand lying in the x-z plane of the source, fingers along +z, palm facing -y.
        let mut p = [Vector3::zeros(); KEYPOINT_COUNT];
        let xs = [0.04, 0.025, 0.0, -0.02, -0.04];
        for f in 0..5 {
            for k in 0..4 {
                p[1 + 4 * f + k] = Vector3::new(xs[f], 0.0, 0.08 + 0.025 * k as f64);
            }
        }
        p[1] = Vector3::new(0.03, -0.01, 0.02);
        p
    }

    #[test]
    fn canonical_frame_of_an_axis_aligned_hand_is_identity() {
        let h = HandKeypoints {
            points: flat_hand(),
            handedness: Handedness::Right,
        };
        let f = h.wrist_frame().unwrap();
        assert!(f.translation.vector.norm() < 1e-12);
        // The middle MCP sits at x = 0, so z is exactly +z and x exactly +x.
        assert!(f.rotation.angle() < 1e-12, "{:?}", f.rotation);
    }

    #[test]
    fn frame_is_invariant_to_rigid_motion_and_mirroring_handles_left_hands() {
        let right = flat_hand();
        let motion = Isometry3::new(Vector3::new(0.3, -0.2, 1.0), Vector3::new(0.4, -1.1, 0.7));
        let moved: [Vector3<f64>; KEYPOINT_COUNT] =
            right.map(|p| motion.transform_point(&p.into()).coords);
        let a = HandKeypoints {
            points: right,
            handedness: Handedness::Right,
        };
        let b = HandKeypoints {
            points: moved,
            handedness: Handedness::Right,
        };
        let (pa, pb) = (a.in_wrist_frame().unwrap(), b.in_wrist_frame().unwrap());
        for (x, y) in pa.iter().zip(&pb) {
            assert!((x - y).norm() < 1e-12);
        }
        // A left hand is the mirror image of a right one; after mirroring they agree.
        let left: [Vector3<f64>; KEYPOINT_COUNT] = moved.map(|p| Vector3::new(-p.x, p.y, p.z));
        let c = HandKeypoints {
            points: left,
            handedness: Handedness::Left,
        };
        let pc = c.in_wrist_frame().unwrap();
        for (x, y) in pa.iter().zip(&pc) {
            assert!((x - y).norm() < 1e-12);
        }
    }

    #[test]
    fn degenerate_and_bad_hands_are_errors() {
        let same = HandKeypoints {
            points: [Vector3::new(0.1, 0.2, 0.3); 21],
            handedness: Handedness::Right,
        };
        assert!(matches!(same.wrist_frame(), Err(HandError::Degenerate(_))));
        let line = HandKeypoints {
            points: std::array::from_fn(|i| Vector3::new(0.0, 0.0, 0.01 * i as f64)),
            handedness: Handedness::Right,
        };
        assert!(matches!(line.wrist_frame(), Err(HandError::Degenerate(_))));
        let mut nan = HandKeypoints {
            points: flat_hand(),
            handedness: Handedness::Right,
        };
        nan.points[7].y = f64::NAN;
        let e = nan.wrist_frame().unwrap_err();
        assert!(e.to_string().contains("index_dip"), "{e}");
        let mut far = HandKeypoints {
            points: flat_hand(),
            handedness: Handedness::Right,
        };
        far.points[3].x = 1e9;
        assert!(matches!(
            far.wrist_frame(),
            Err(HandError::OutOfRange { .. })
        ));
    }

    #[test]
    fn leap_thumb_uses_the_proximal_bone_as_metacarpal() {
        let f = |x: f64| LeapFinger {
            carp_mm: Vector3::new(x, 0.0, 0.0),
            mcp_mm: Vector3::new(x, 0.0, 10.0),
            pip_mm: Vector3::new(x, 0.0, 20.0),
            dip_mm: Vector3::new(x, 0.0, 30.0),
            btip_mm: Vector3::new(x, 0.0, 40.0),
        };
        let fingers = [f(1.0), f(2.0), f(3.0), f(4.0), f(5.0)];
        let h = from_leap(Vector3::new(0.0, 0.0, -5.0), &fingers, Handedness::Right);
        assert_eq!(h.points[0], Vector3::new(0.0, 0.0, -0.005));
        assert_eq!(
            h.points[1],
            Vector3::new(0.001, 0.0, 0.010),
            "thumb CMC = mcpPosition"
        );
        assert_eq!(h.points[4], Vector3::new(0.001, 0.0, 0.040));
        assert_eq!(
            h.points[5],
            Vector3::new(0.002, 0.0, 0.010),
            "index MCP = mcpPosition"
        );
        assert_eq!(h.points[20], Vector3::new(0.005, 0.0, 0.040));
    }
}
