//! # dexlfd-types
//!
//! The value types that crates on both sides of the simulator share, so that each concept has
//! one type: [`GoalDistance`], how a task compares an achieved goal with a desired one, which
//! the environments (`dexlfd-sim`) compute rewards with and datasets (`dexlfd-datasets`)
//! record and compute their statistics with.

use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// How the achieved and desired goals are compared.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case")]
#[serde(remote = "Self")]
pub enum GoalDistance {
    /// Euclidean norm of the difference of the whole goal vectors.
    #[default]
    Euclidean,
    /// Rotation angle (radians) between the quaternions in the last four entries, w first
    /// (`2 acos |<qa, qb>|`).
    RotationAngle,
    /// Position (first three entries, metres) and rotation (last four, w first): both must be
    /// within their thresholds; the distance reported is the larger ratio to its threshold.
    Pose {
        position_threshold: f64,
        rotation_threshold: f64,
    },
    /// The thesis's PyBullet block task (`shadow-block-thesis`; thesis
    /// section 4.3.1, the environment it cites, `szahlner/shadowhand-gym`): the orientations
    /// (last four entries, w first) as Euler angles in PyBullet's order (roll about x, pitch
    /// about y, yaw about z; `R = Rz Ry Rx`), the achieved pitch replaced by the desired one,
    /// and the angle `2 acos(clip(w))` of the difference of the two rotations (as that code
    /// computes it: no absolute value, which makes no difference for its target Euler (0, 0,
    /// 0), where `w >= 0`).
    RotationIgnoringPitch,
    /// Gymnasium-Robotics' hand-manipulation distance, as that code computes it: position part
    /// (first three entries) and the angle `2 acos(clip(<qa, qb>))` of the quaternion part (so a
    /// quaternion and its negation count as different); a part is ignored when its threshold
    /// is `None`. Distance: the larger ratio to its threshold.
    GymManipulate {
        position_threshold: Option<f64>,
        rotation_threshold: Option<f64>,
    },
}

impl Serialize for GoalDistance {
    /// As a table tagged by `kind` (`{"kind": "rotation_angle"}`).
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        GoalDistance::serialize(self, s)
    }
}

impl<'de> Deserialize<'de> for GoalDistance {
    /// The tagged table, or the bare name of a variant without settings (`"euclidean"`,
    /// `"rotation_angle"`: how datasets wrote it before the two types were one).
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Repr {
            Name(String),
            Tagged(#[serde(with = "GoalDistance")] GoalDistance),
        }
        match Repr::deserialize(d)? {
            Repr::Tagged(g) => Ok(g),
            Repr::Name(n) => match n.as_str() {
                "euclidean" => Ok(GoalDistance::Euclidean),
                "rotation_angle" => Ok(GoalDistance::RotationAngle),
                "rotation_ignoring_pitch" => Ok(GoalDistance::RotationIgnoringPitch),
                other => Err(serde::de::Error::custom(format!(
                    "unknown goal distance '{other}' (euclidean, rotation_angle, rotation_ignoring_pitch, or a table with kind = pose or gym_manipulate)"
                ))),
            },
        }
    }
}

impl GoalDistance {
    /// Distance between an achieved and a desired goal (infinite where a goal is too short
    /// for the comparison).
    pub fn distance(&self, achieved: &[f64], desired: &[f64]) -> f64 {
        match *self {
            GoalDistance::Euclidean => euclidean(achieved, desired),
            GoalDistance::RotationAngle => {
                if achieved.len() < 4 || desired.len() < 4 {
                    return f64::INFINITY;
                }
                quat_angle(achieved, desired)
            }
            GoalDistance::RotationIgnoringPitch => {
                if achieved.len() < 4 || desired.len() < 4 {
                    return f64::INFINITY;
                }
                rotation_ignoring_pitch(achieved, desired)
            }
            GoalDistance::Pose {
                position_threshold,
                rotation_threshold,
            } => {
                if achieved.len() < 7 || desired.len() < 7 {
                    return f64::INFINITY;
                }
                let dp = euclidean(&achieved[..3], &desired[..3]);
                let dr = quat_angle(achieved, desired);
                (dp / position_threshold).max(dr / rotation_threshold)
            }
            GoalDistance::GymManipulate {
                position_threshold,
                rotation_threshold,
            } => {
                if achieved.len() < 7 || desired.len() < 7 {
                    return f64::INFINITY;
                }
                let dp = euclidean(&achieved[..3], &desired[..3]);
                let (qa, qb) = (&achieved[3..7], &desired[3..7]);
                let w: f64 = qa.iter().zip(qb).map(|(x, y)| x * y).sum();
                let dr = 2.0 * w.clamp(-1.0, 1.0).acos();
                let p = position_threshold.map(|t| dp / t).unwrap_or(0.0);
                let r = rotation_threshold.map(|t| dr / t).unwrap_or(0.0);
                p.max(r)
            }
        }
    }
}

fn euclidean(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

fn quat_angle(a: &[f64], b: &[f64]) -> f64 {
    let (qa, qb) = (&a[a.len() - 4..], &b[b.len() - 4..]);
    let na = qa.iter().map(|v| v * v).sum::<f64>().sqrt();
    let nb = qb.iter().map(|v| v * v).sum::<f64>().sqrt();
    if na < 1e-12 || nb < 1e-12 {
        return std::f64::consts::PI;
    }
    let dot = qa.iter().zip(qb).map(|(x, y)| x * y).sum::<f64>() / (na * nb);
    2.0 * dot.abs().min(1.0).acos()
}

/// [`GoalDistance::RotationIgnoringPitch`] of two w-first quaternions.
fn rotation_ignoring_pitch(a: &[f64], b: &[f64]) -> f64 {
    use nalgebra::{Quaternion, UnitQuaternion};
    let unit = |q: &[f64]| UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]));
    let (qa, qb) = (&a[a.len() - 4..], &b[b.len() - 4..]);
    if qa.iter().chain(qb).map(|v| v * v).sum::<f64>() < 1e-12 {
        return std::f64::consts::PI;
    }
    let (roll, _, yaw) = unit(qa).euler_angles();
    let (br, pitch, by) = unit(qb).euler_angles();
    let a = UnitQuaternion::from_euler_angles(roll, pitch, yaw);
    let b = UnitQuaternion::from_euler_angles(br, pitch, by);
    let w = (a * b.conjugate()).w;
    2.0 * w.clamp(-1.0, 1.0).acos()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_written_forms_read_back_as_one_type() {
        let tagged: GoalDistance = serde_json::from_str(r#"{"kind": "rotation_angle"}"#).unwrap();
        let bare: GoalDistance = serde_json::from_str(r#""rotation_angle""#).unwrap();
        assert_eq!(tagged, GoalDistance::RotationAngle);
        assert_eq!(bare, GoalDistance::RotationAngle);
        let pose = GoalDistance::Pose {
            position_threshold: 0.01,
            rotation_threshold: 0.1,
        };
        let text = serde_json::to_string(&pose).unwrap();
        assert_eq!(
            text,
            r#"{"kind":"pose","position_threshold":0.01,"rotation_threshold":0.1}"#
        );
        assert_eq!(serde_json::from_str::<GoalDistance>(&text).unwrap(), pose);
        assert_eq!(
            serde_json::to_string(&GoalDistance::Euclidean).unwrap(),
            r#"{"kind":"euclidean"}"#
        );
        assert!(serde_json::from_str::<GoalDistance>(r#""manhattan""#).is_err());
    }

    #[test]
    fn rotation_angle_is_the_angle_between_the_last_four_entries() {
        let id = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0];
        let half = std::f64::consts::FRAC_PI_2;
        // 90 degrees about z, w first: (cos 45, 0, 0, sin 45).
        let z90 = [
            0.0,
            0.0,
            0.0,
            (half / 2.0).cos(),
            0.0,
            0.0,
            (half / 2.0).sin(),
        ];
        let d = GoalDistance::RotationAngle.distance(&id, &z90);
        assert!((d - half).abs() < 1e-12, "{d}");
        // q and -q are the same rotation.
        let neg: Vec<f64> = z90.iter().map(|v| -v).collect();
        assert!((GoalDistance::RotationAngle.distance(&neg, &z90)).abs() < 1e-6);
        assert_eq!(
            GoalDistance::RotationAngle.distance(&[1.0], &[1.0]),
            f64::INFINITY
        );
        assert!((GoalDistance::Euclidean.distance(&[0.0, 3.0], &[4.0, 0.0]) - 5.0).abs() < 1e-12);
    }
}
