//! The block's random orientations: uniform rotations, the thesis's axis-angle draw and the
//! cube's face rotations.
use super::*;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use rand::Rng;

/// Uniform random rotation (Shoemake's method).
fn random_rotation(rng: &mut impl Rng) -> UnitQuaternion<f64> {
    let (u1, u2, u3): (f64, f64, f64) = (rng.random(), rng.random(), rng.random());
    let tau = std::f64::consts::TAU;
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    UnitQuaternion::from_quaternion(Quaternion::new(
        b * (tau * u3).cos(),
        a * (tau * u2).sin(),
        a * (tau * u2).cos(),
        b * (tau * u3).sin(),
    ))
}

/// A random axis-angle rotation as `shadowhand-gym` samples its block's start: axis uniform
/// in `[-1, 1]^3` (normalised), angle uniform in `[-pi, pi]`.
fn random_axis_angle(rng: &mut impl Rng) -> UnitQuaternion<f64> {
    let pi = std::f64::consts::PI;
    let angle = rng.random_range(-pi..pi);
    let axis = Vector3::new(
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
    );
    match nalgebra::Unit::try_new(axis, 1e-9) {
        Some(axis) => UnitQuaternion::from_axis_angle(&axis, angle),
        None => UnitQuaternion::identity(),
    }
}

/// One of the 24 rotations that map the cube's faces onto faces.
fn face_rotation(k: usize) -> UnitQuaternion<f64> {
    let half = std::f64::consts::FRAC_PI_2;
    let up = match k / 4 {
        0 => UnitQuaternion::identity(),
        1 => UnitQuaternion::from_axis_angle(&Vector3::x_axis(), half),
        2 => UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 2.0 * half),
        3 => UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -half),
        4 => UnitQuaternion::from_axis_angle(&Vector3::y_axis(), half),
        _ => UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -half),
    };
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), (k % 4) as f64 * half) * up
}

pub(super) fn sample_orientation(
    variant: RotateVariant,
    rng: &mut impl Rng,
) -> UnitQuaternion<f64> {
    let yaw = UnitQuaternion::from_axis_angle(
        &Vector3::z_axis(),
        rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
    );
    match variant {
        RotateVariant::Z => yaw,
        RotateVariant::Parallel => yaw * face_rotation(rng.random_range(0..24)),
        RotateVariant::Xyz => random_rotation(rng),
        RotateVariant::Thesis => random_axis_angle(rng),
    }
}
