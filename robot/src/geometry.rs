//! Rotation conventions used by the loaders: URDF roll-pitch-yaw and MJCF orientation
//! attributes (w-first quaternions, Euler sequences, axis-angle, xyaxes, zaxis).

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, Unit, UnitQuaternion, Vector3};

/// URDF `rpy`: fixed-axis roll about x, then pitch about y, then yaw about z,
/// i.e. `R = Rz(yaw) * Ry(pitch) * Rx(roll)`.
pub fn rotation_from_rpy(rpy: [f64; 3]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2])
}

/// Inverse of [`rotation_from_rpy`].
pub fn rpy_from_rotation(q: &UnitQuaternion<f64>) -> [f64; 3] {
    let (r, p, y) = q.euler_angles();
    [r, p, y]
}

/// MJCF quaternion, written w-first (`w x y z`); normalised like MuJoCo does.
pub fn rotation_from_wxyz(q: [f64; 4]) -> Option<UnitQuaternion<f64>> {
    let quat = nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]);
    (quat.norm() > 1e-12).then(|| UnitQuaternion::from_quaternion(quat))
}

/// MJCF Euler angles with an `eulerseq` such as "xyz": a lower-case axis rotates with the
/// frame (intrinsic, post-multiplied), an upper-case axis stays fixed in the parent
/// (extrinsic, pre-multiplied). Angles in radians.
pub fn rotation_from_euler_seq(angles: [f64; 3], seq: &str) -> Option<UnitQuaternion<f64>> {
    let chars: Vec<char> = seq.chars().collect();
    if chars.len() != 3 {
        return None;
    }
    let mut r = UnitQuaternion::identity();
    for (c, &a) in chars.iter().zip(angles.iter()) {
        let axis = match c.to_ascii_lowercase() {
            'x' => Vector3::x_axis(),
            'y' => Vector3::y_axis(),
            'z' => Vector3::z_axis(),
            _ => return None,
        };
        let ri = UnitQuaternion::from_axis_angle(&axis, a);
        r = if c.is_ascii_lowercase() {
            r * ri
        } else {
            ri * r
        };
    }
    Some(r)
}

/// MJCF `axisangle`: an axis (any length > 0) and an angle in radians.
pub fn rotation_from_axis_angle(axis: [f64; 3], angle: f64) -> Option<UnitQuaternion<f64>> {
    let v = Vector3::from(axis);
    (v.norm() > 1e-12).then(|| UnitQuaternion::from_axis_angle(&Unit::new_normalize(v), angle))
}

/// MJCF `xyaxes`: the frame's x axis and (a vector in the xy plane for) its y axis.
pub fn rotation_from_xyaxes(v: [f64; 6]) -> Option<UnitQuaternion<f64>> {
    let x = Vector3::new(v[0], v[1], v[2]);
    let y0 = Vector3::new(v[3], v[4], v[5]);
    if x.norm() < 1e-12 {
        return None;
    }
    let x = x.normalize();
    let y = y0 - x * x.dot(&y0);
    if y.norm() < 1e-12 {
        return None;
    }
    let y = y.normalize();
    let z = x.cross(&y);
    let m = Matrix3::from_columns(&[x, y, z]);
    Some(UnitQuaternion::from_rotation_matrix(
        &Rotation3::from_matrix_unchecked(m),
    ))
}

/// MJCF `zaxis`: the minimal rotation taking (0, 0, 1) to the given direction.
pub fn rotation_from_zaxis(v: [f64; 3]) -> Option<UnitQuaternion<f64>> {
    let z = Vector3::from(v);
    if z.norm() < 1e-12 {
        return None;
    }
    Some(
        UnitQuaternion::rotation_between(&Vector3::z(), &z).unwrap_or_else(|| {
            // Opposite direction: any half turn about an axis orthogonal to z.
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
        }),
    )
}

/// An isometry from a translation and a rotation.
pub fn isometry(t: [f64; 3], r: UnitQuaternion<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::new(t[0], t[1], t[2]), r)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn rpy_round_trip() {
        let rpy = [0.3, -0.7, 1.9];
        let back = rpy_from_rotation(&rotation_from_rpy(rpy));
        for (a, b) in rpy.iter().zip(back) {
            assert!((a - b).abs() < 1e-12);
        }
    }

    #[test]
    fn rpy_is_fixed_axis_xyz() {
        let r = rotation_from_rpy([0.2, 0.3, 0.4]);
        let expected = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.4)
            * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.3)
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.2);
        assert!(r.angle_to(&expected) < 1e-12);
    }

    #[test]
    fn intrinsic_xyz_equals_extrinsic_zyx_reversed() {
        let a = [0.2, 0.3, 0.4];
        let intrinsic = rotation_from_euler_seq(a, "xyz").unwrap();
        let extrinsic_rev = rotation_from_euler_seq([a[2], a[1], a[0]], "ZYX").unwrap();
        // Intrinsic x-y-z is extrinsic Z-Y-X with the angles in reverse order: Rx*Ry*Rz.
        let expected = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.2)
            * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.3)
            * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.4);
        assert!(intrinsic.angle_to(&expected) < 1e-12);
        assert!(extrinsic_rev.angle_to(&expected) < 1e-12);
    }

    #[test]
    fn wxyz_is_w_first() {
        let q = rotation_from_wxyz([0.0, 0.0, 0.0, 1.0]).unwrap();
        let v = q * Vector3::x();
        assert!((v - Vector3::new(-1.0, 0.0, 0.0)).norm() < 1e-12);
        assert!(rotation_from_wxyz([0.0; 4]).is_none());
    }

    #[test]
    fn xyaxes_and_zaxis() {
        let q = rotation_from_xyaxes([0.0, 1.0, 0.0, -1.0, 0.0, 0.0]).unwrap();
        let expected = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), FRAC_PI_2);
        assert!(q.angle_to(&expected) < 1e-12);
        let z = rotation_from_zaxis([0.0, 0.0, -1.0]).unwrap();
        assert!(((z * Vector3::z()) + Vector3::z()).norm() < 1e-12);
        let z = rotation_from_zaxis([1.0, 0.0, 0.0]).unwrap();
        assert!(((z * Vector3::z()) - Vector3::x()).norm() < 1e-12);
    }
}
