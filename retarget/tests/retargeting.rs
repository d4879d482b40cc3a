//! Retargeting on the Shadow hand: ground-truth round trips, continuity, robustness.

// The Shadow hand MJCF helpers are the robot crate's test helpers.
#[path = "../../robot/tests/common/mod.rs"]
mod common;

use dexlfd_retarget::hand::{
    HandError, HandKeypoints, Handedness, KEYPOINT_COUNT, LITTLE_MCP, TIPS,
};
use dexlfd_retarget::retargeter::{InvalidFramePolicy, WristMode};
use dexlfd_retarget::{Method, RetargetConfig, RetargetError, Retargeter};
use nalgebra::{Isometry3, Rotation3, UnitQuaternion, Vector3};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};

const SCALE: f64 = 1.2;

fn retargeter(method: Method) -> Retargeter {
    let mut cfg = RetargetConfig {
        method,
        scale: SCALE,
        ..Default::default()
    };
    // Ground-truth round trips test the optimiser, not DexPilot's deliberate pinch distortion.
    cfg.dexpilot.project_dist_m = 0.0;
    cfg.dexpilot.escape_dist_m = 0.0;
    Retargeter::new(&common::shadow().model, cfg).unwrap()
}

/// A random actuated configuration inside the limits, expanded to the 24 joints.
fn random_joints(r: &Retargeter, rng: &mut impl Rng) -> Vec<f64> {
    let kin = r.kinematics();
    let c = r.coupling();
    let full_idx = c.actuated_full_indices();
    let act: Vec<f64> = full_idx
        .iter()
        .map(|&f| rng.random_range(kin.lower()[f]..=kin.upper()[f]))
        .collect();
    c.expand(&act)
}

/// Synthetic human keypoints from robot joints: the robot's keypoint-equivalent points in the
/// palm frame, divided by the scale and moved by a rigid motion. The little-finger MCP is a
/// palm landmark: the robot's LFJ5 (metacarpal cupping) moves its knuckle, so it is taken at
/// the neutral palm, like the human MCP that barely moves relative to the palm.
fn synthetic_hand(r: &mut Retargeter, joints: &[f64], motion: &Isometry3<f64>) -> HandKeypoints {
    let neutral = r.coupling().expand(&[0.0; 20]);
    let neutral = r.robot_keypoints(&clamp(r, &neutral)).unwrap();
    let mut k = r.robot_keypoints(joints).unwrap();
    k[LITTLE_MCP] = neutral[LITTLE_MCP];
    HandKeypoints {
        points: k.map(|p| motion.transform_point(&(p / SCALE).into()).coords),
        handedness: Handedness::Right,
    }
}

fn clamp(r: &Retargeter, q: &[f64]) -> Vec<f64> {
    let kin = r.kinematics();
    q.iter()
        .enumerate()
        .map(|(i, &v)| v.clamp(kin.lower()[i], kin.upper()[i]))
        .collect()
}

fn tip_error_m(r: &mut Retargeter, a: &[f64], b: &[f64]) -> f64 {
    let ta = r.robot_tip_vectors(a).unwrap();
    let tb = r.robot_tip_vectors(b).unwrap();
    ta.iter()
        .zip(&tb)
        .map(|(x, y)| (x - y).norm())
        .fold(0.0, f64::max)
}

fn assert_valid(r: &Retargeter, joints: &[f64]) {
    let kin = r.kinematics();
    for (i, &q) in joints.iter().enumerate() {
        assert!(q.is_finite(), "joint {i} is {q}");
        assert!(
            q >= kin.lower()[i] - 1e-12 && q <= kin.upper()[i] + 1e-12,
            "joint {i} = {q} outside limits"
        );
    }
    for (j, leader) in dexlfd_robot::shadow::COUPLED {
        assert_eq!(
            joints[kin.dof_index(j).unwrap()],
            joints[kin.dof_index(leader).unwrap()]
        );
    }
}

fn round_trip(method: Method) {
    let mut r = retargeter(method);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(42);
    let mut worst = 0.0f64;
    for i in 0..30 {
        let truth = random_joints(&r, &mut rng);
        let motion = Isometry3::new(
            Vector3::new(
                rng.random_range(-0.5..0.5),
                rng.random_range(-0.5..0.5),
                0.8,
            ),
            Vector3::new(
                rng.random_range(-3.0..3.0),
                rng.random_range(-3.0..3.0),
                rng.random_range(-3.0..3.0),
            ),
        );
        let hand = synthetic_hand(&mut r, &truth, &motion);
        r.reset(); // cold start every time: no warm start from the previous frame
        let out = r.retarget(&hand).unwrap();
        assert_valid(&r, &out.joints);
        let err = tip_error_m(&mut r, &out.joints, &truth);
        worst = worst.max(err);
        if std::env::var("DEXLFD_DEBUG").is_ok() {
            eprintln!(
                "{method} {i}: {:.3} mm it={} conv={} loss={:.3e}",
                err * 1e3,
                out.iterations,
                out.converged,
                out.loss
            );
        }
        assert!(
            err < 0.002,
            "{method}: sample {i}: fingertips off by {:.2} mm ({out:?})",
            err * 1e3
        );
    }
    eprintln!(
        "{method}: worst fingertip error over 30 cold solves: {:.3} mm",
        worst * 1e3
    );
}

#[test]
fn vector_retargeting_recovers_fingertips_from_ground_truth() {
    round_trip(Method::Vector);
}

#[test]
fn dexpilot_retargeting_recovers_fingertips_from_ground_truth() {
    round_trip(Method::DexPilot);
}

#[test]
fn position_retargeting_recovers_fingertips_from_ground_truth() {
    round_trip(Method::Position);
}

#[test]
fn a_smooth_trajectory_gives_a_smooth_joint_trajectory() {
    let mut r = retargeter(Method::Vector);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let (a, b) = (random_joints(&r, &mut rng), random_joints(&r, &mut rng));
    let frames = 120;
    let mut prev: Option<Vec<f64>> = None;
    let mut max_step = 0.0f64;
    let mut max_true_step = 0.0f64;
    for i in 0..=frames {
        // Smoothstep interpolation between the two poses.
        let t = i as f64 / frames as f64;
        let s = t * t * (3.0 - 2.0 * t);
        let truth: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x + s * (y - x)).collect();
        let hand = synthetic_hand(&mut r, &truth, &Isometry3::identity());
        let out = r.retarget(&hand).unwrap();
        if let Some(p) = &prev {
            let step = out
                .joints
                .iter()
                .zip(p)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max);
            max_step = max_step.max(step);
        }
        if i > 0 {
            let ds = 1.5 / frames as f64; // max of d(smoothstep)/dt is 1.5
            let true_step = a
                .iter()
                .zip(&b)
                .map(|(x, y)| (y - x).abs() * ds)
                .fold(0.0, f64::max);
            max_true_step = max_true_step.max(true_step);
        }
        prev = Some(out.joints);
    }
    assert!(
        max_step < 2.0 * max_true_step + 0.01,
        "largest per-frame joint change {max_step:.4} rad vs {max_true_step:.4} rad in the input"
    );
}

#[test]
fn warm_and_cold_solves_agree_on_a_static_pose() {
    let mut r = retargeter(Method::Vector);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    for _ in 0..5 {
        let target = random_joints(&r, &mut rng);
        let hand = synthetic_hand(&mut r, &target, &Isometry3::identity());
        r.reset();
        let cold = r.retarget(&hand).unwrap();
        // Warm: arrive from another pose, then hold the static one for a few frames.
        let other = random_joints(&r, &mut rng);
        r.reset();
        let other_hand = synthetic_hand(&mut r, &other, &Isometry3::identity());
        r.retarget(&other_hand).unwrap();
        let mut warm = r.retarget(&hand).unwrap();
        for _ in 0..3 {
            warm = r.retarget(&hand).unwrap();
        }
        let e = tip_error_m(&mut r, &cold.joints, &warm.joints);
        assert!(
            e < 5e-4,
            "warm and cold fingertips differ by {:.3} mm",
            e * 1e3
        );
    }
}

#[test]
fn dexpilot_closes_a_pinch_that_scaling_would_leave_open() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut vec_r = retargeter(Method::Vector);
    let mut cfg = RetargetConfig {
        method: Method::DexPilot,
        scale: SCALE,
        ..Default::default()
    };
    cfg.dexpilot.project_dist_m = 0.03;
    let mut dp = Retargeter::new(&common::shadow().model, cfg).unwrap();
    let base = random_joints(&vec_r, &mut rng);
    let mut hand = synthetic_hand(&mut vec_r, &base, &Isometry3::identity());
    // Move the human index tip 2 cm from the thumb tip (a pinch under project_dist).
    let thumb = hand.points[TIPS[0]];
    let toward = (hand.points[TIPS[1]] - thumb).normalize();
    hand.points[TIPS[1]] = thumb + toward * 0.02;
    let v = vec_r.retarget(&hand).unwrap();
    let d = dp.retarget(&hand).unwrap();
    assert_eq!(dp.pinch_state(), [true, false, false, false]);
    let gap = |r: &mut Retargeter, q: &[f64]| {
        let t = r.robot_tip_vectors(q).unwrap();
        (t[0] - t[1]).norm()
    };
    let (gv, gd) = (gap(&mut vec_r, &v.joints), gap(&mut dp, &d.joints));
    assert!(
        gd < 0.5 * gv,
        "DexPilot thumb-index gap {:.1} mm vs vector {:.1} mm",
        gd * 1e3,
        gv * 1e3
    );
    // Hysteresis: at 4 cm (between project 3 cm and escape 5 cm) the pinch holds.
    hand.points[TIPS[1]] = thumb + toward * 0.04;
    dp.retarget(&hand).unwrap();
    assert!(dp.pinch_state()[0]);
    hand.points[TIPS[1]] = thumb + toward * 0.06;
    dp.retarget(&hand).unwrap();
    assert!(!dp.pinch_state()[0]);
}

#[test]
fn calibration_estimates_the_operator_scale() {
    let mut r = retargeter(Method::Vector);
    let neutral = clamp(&r, &r.coupling().expand(&[0.0; 20]));
    let open = r.robot_keypoints(&neutral).unwrap();
    let frames: Vec<HandKeypoints> = (0..5)
        .map(|i| HandKeypoints {
            points: open.map(|p| {
                let m = Isometry3::new(
                    Vector3::new(0.0, 0.1 * i as f64, 0.5),
                    Vector3::new(0.1 * i as f64, 0.0, 0.2),
                );
                m.transform_point(&(p / 1.3).into()).coords
            }),
            handedness: Handedness::Right,
        })
        .chain(std::iter::once(HandKeypoints {
            points: [Vector3::repeat(f64::NAN); KEYPOINT_COUNT],
            handedness: Handedness::Right,
        }))
        .collect();
    let cal = r.calibrate(&frames).unwrap();
    assert!((cal.scale - 1.3).abs() < 1e-9, "{cal:?}");
    assert_eq!(cal.frames, 5, "the NaN frame is skipped");
    assert_eq!(r.config().scale, cal.scale);
    let bad = r.calibrate(&frames[5..]).unwrap_err();
    assert!(matches!(bad, RetargetError::Calibration(_)), "{bad}");
}

#[test]
fn wrist_joints_follow_the_palm_orientation_after_calibration() {
    let mut cfg = RetargetConfig {
        scale: SCALE,
        wrist: WristMode::FromOrientation,
        ..Default::default()
    };
    cfg.solver.max_iterations = 5;
    let mut r = Retargeter::new(&common::shadow().model, cfg).unwrap();
    let neutral = clamp(&r, &r.coupling().expand(&[0.0; 20]));
    let open = r.robot_keypoints(&neutral).unwrap();
    let base = Isometry3::new(Vector3::new(0.1, 0.0, 0.6), Vector3::new(0.3, -0.4, 1.2));
    let hand_at = |rot_in_palm: UnitQuaternion<f64>| HandKeypoints {
        points: open.map(|p| {
            base.transform_point(&(rot_in_palm * (p / SCALE)).into())
                .coords
        }),
        handedness: Handedness::Right,
    };
    // Before calibration the wrist stays neutral.
    let out = r.retarget(&hand_at(UnitQuaternion::identity())).unwrap();
    assert_eq!((out.joints[0], out.joints[1]), (0.0, 0.0));
    r.calibrate(&[hand_at(UnitQuaternion::identity())]).unwrap();
    let (wrj2, wrj1) = (0.1, -0.3);
    let turn = UnitQuaternion::from_rotation_matrix(
        &(Rotation3::from_axis_angle(&Vector3::y_axis(), wrj2)
            * Rotation3::from_axis_angle(&Vector3::x_axis(), wrj1)),
    );
    let out = r.retarget(&hand_at(turn)).unwrap();
    assert!(
        (out.joints[0] - wrj2).abs() < 1e-9 && (out.joints[1] - wrj1).abs() < 1e-9,
        "{:?}",
        &out.joints[..2]
    );
    // Beyond the limits the wrist saturates.
    let far = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 1.2);
    let out = r.retarget(&hand_at(far)).unwrap();
    assert_eq!(out.joints[0], 0.14, "WRJ2 upper limit");
}

/// A fixed camera in front of the robot hand sees the wrist joints turn the palm: keypoints in
/// the model's root frame at real WRJ2/WRJ1 angles are retargeted back to those angles (the
/// joint axes of the model, not rotations chosen by the test).
#[test]
fn wrist_joints_are_recovered_from_the_robots_own_wrist_motion() {
    let mut cfg = RetargetConfig {
        scale: 1.0,
        wrist: WristMode::FromOrientation,
        ..Default::default()
    };
    cfg.solver.max_iterations = 5;
    let mut r = Retargeter::new(&common::shadow().model, cfg).unwrap();
    let neutral = clamp(&r, &r.coupling().expand(&[0.0; 20]));
    let seen = |r: &mut Retargeter, q: &[f64]| HandKeypoints {
        points: r.robot_keypoints_in_root(q).unwrap(),
        handedness: Handedness::Right,
    };
    let open = seen(&mut r, &neutral);
    r.calibrate(&[open]).unwrap();
    for (wrj2, wrj1) in [(0.1, -0.3), (-0.4, 0.4), (0.0, -0.6)] {
        let mut q = neutral.clone();
        q[0] = wrj2;
        q[1] = wrj1;
        let hand = seen(&mut r, &q);
        let out = r.retarget(&hand).unwrap();
        assert!(
            (out.joints[0] - wrj2).abs() < 1e-6 && (out.joints[1] - wrj1).abs() < 1e-6,
            "set ({wrj2}, {wrj1}), retargeted {:?}",
            &out.joints[..2]
        );
    }
}

#[test]
fn invalid_frames_error_or_hold_by_policy() {
    let mut r = retargeter(Method::Vector);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let q = random_joints(&r, &mut rng);
    let good = synthetic_hand(&mut r, &q, &Isometry3::identity());
    let mut nan = good.clone();
    nan.points[12].z = f64::NAN;
    let same = HandKeypoints {
        points: [Vector3::new(0.1, 0.1, 0.1); KEYPOINT_COUNT],
        handedness: Handedness::Right,
    };
    assert!(matches!(
        r.retarget(&nan),
        Err(RetargetError::Hand(HandError::NonFinite { index: 12, .. }))
    ));
    assert!(matches!(
        r.retarget(&same),
        Err(RetargetError::Hand(HandError::Degenerate(_)))
    ));
    assert!(matches!(r.on_missing(), Err(RetargetError::Missing)));

    let cfg = RetargetConfig {
        invalid_frames: InvalidFramePolicy::HoldLast,
        ..Default::default()
    };
    let mut h = Retargeter::new(&common::shadow().model, cfg).unwrap();
    assert!(h.retarget(&nan).is_err(), "nothing to hold yet");
    let first = h.retarget(&good).unwrap();
    let held = h.retarget(&nan).unwrap();
    assert!(held.held && held.joints == first.joints);
    let missing = h.on_missing().unwrap();
    assert!(missing.held && missing.joints == first.joints);
}

#[test]
fn left_hands_are_mirrored_to_the_same_solution() {
    let mut r = retargeter(Method::Vector);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
    let q = random_joints(&r, &mut rng);
    let right = synthetic_hand(
        &mut r,
        &q,
        &Isometry3::new(Vector3::zeros(), Vector3::new(0.2, 0.5, -0.3)),
    );
    let left = HandKeypoints {
        points: right.points.map(|p| Vector3::new(-p.x, p.y, p.z)),
        handedness: Handedness::Left,
    };
    r.reset();
    let a = r.retarget(&right).unwrap();
    r.reset();
    let b = r.retarget(&left).unwrap();
    assert!(tip_error_m(&mut r, &a.joints, &b.joints) < 1e-9);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, .. ProptestConfig::default() })]

    /// Any finite input gives either a clear error or joints that are finite, inside the
    /// limits and coupled; never a panic or NaN.
    #[test]
    fn any_finite_input_gives_valid_joints_or_an_error(
        coords in prop::collection::vec(-0.3f64..0.3, 63),
        collapse in prop::option::of(0usize..21),
        method in prop::sample::select(vec![Method::Vector, Method::DexPilot, Method::Position]),
    ) {
        let mut r = retargeter(method);
        let mut hand = HandKeypoints::from_flat(&coords, Handedness::Right).unwrap();
        if let Some(k) = collapse {
            // Degenerate variants: every point on one keypoint.
            let p = hand.points[k];
            hand.points = [p; KEYPOINT_COUNT];
        }
        match r.retarget(&hand) {
            Ok(out) => {
                assert_valid(&r, &out.joints);
                prop_assert!(out.loss.is_finite());
                prop_assert!(out.action.iter().all(|a| (-1.0..=1.0).contains(a)));
            }
            Err(RetargetError::Hand(HandError::Degenerate(_))) => {}
            Err(e) => prop_assert!(false, "unexpected error {e}"),
        }
    }
}
