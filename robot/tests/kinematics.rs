//! Forward kinematics, Jacobians and the URDF round trip on the Shadow hand.

mod common;

use dexlfd_robot::{shadow, urdf, Coupling, Kinematics};
use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};

fn random_q(kin: &Kinematics, rng: &mut impl Rng) -> Vec<f64> {
    kin.lower()
        .iter()
        .zip(kin.upper())
        .map(|(&lo, &hi)| rng.random_range(lo..=hi))
        .collect()
}

#[test]
fn shadow_model_has_the_canonical_layout() {
    let m = common::shadow().model;
    let kin = Kinematics::new(&m);
    assert_eq!(
        kin.dof_names(),
        shadow::JOINT_NAMES.map(String::from).as_slice()
    );
    assert_eq!(m.actuated_joints().len(), 20);
    for (j, leader) in shadow::COUPLED {
        let joint = &m.joints[m.joint_id(j).unwrap()];
        assert_eq!(joint.mimic.as_ref().unwrap().leader, leader);
    }
    // Joint limits come from the MJCF in radians (compiler angle="radian").
    let th1 = &m.joints[m.joint_id("THJ1").unwrap()];
    assert_eq!(th1.limits.unwrap().lower, -1.571);
    assert_eq!(th1.limits.unwrap().upper, 0.0);
    // Effort limits come from the position actuators' forcerange.
    let wr = &m.joints[m.joint_id("WRJ2").unwrap()];
    assert_eq!(wr.limits.unwrap().effort, 4.785);
    // Meshes are scaled to metres except the forearm, which is authored in metres.
    let palm = &m.links[m.link_id("palm").unwrap()];
    match &palm.visuals[0].shape {
        dexlfd_robot::Shape::Mesh { scale, .. } => assert_eq!(scale.x, 0.001),
        other => panic!("palm visual is {other:?}"),
    }
    // Site links get a small mass, not PyBullet's 1 kg default.
    let tip = &m.links[m.link_id("fftip").unwrap()];
    assert!(tip.inertial.as_ref().unwrap().mass_kg < 1e-3);
}

#[test]
fn point_jacobian_matches_finite_differences() {
    let m = common::shadow().model;
    let kin = Kinematics::new(&m);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let h = 1e-6;
    for _ in 0..20 {
        let q = random_q(&kin, &mut rng);
        let poses = kin.forward(&q).unwrap();
        for tip in shadow::FINGERTIPS {
            let l = kin.link_id(tip).unwrap();
            let p = poses[l].translation.vector;
            let jac = kin.point_jacobian(&poses, l, &p);
            let mut fd = DMatrix::zeros(3, kin.dof_count());
            for d in 0..kin.dof_count() {
                let mut qp = q.clone();
                let mut qm = q.clone();
                qp[d] += h;
                qm[d] -= h;
                let pp = kin.forward(&qp).unwrap()[l].translation.vector;
                let pm = kin.forward(&qm).unwrap()[l].translation.vector;
                fd.set_column(d, &((pp - pm) / (2.0 * h)));
            }
            let err = (&jac - &fd).abs().max();
            assert!(
                err < 1e-7,
                "{tip}: analytic and numeric Jacobians differ by {err}"
            );
        }
    }
}

#[test]
fn angular_jacobian_matches_finite_differences() {
    let m = common::shadow().model;
    let kin = Kinematics::new(&m);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let h = 1e-6;
    let q = random_q(&kin, &mut rng);
    let poses = kin.forward(&q).unwrap();
    let l = kin.link_id("thdistal").unwrap();
    let jac = kin.angular_jacobian(&poses, l);
    for d in 0..kin.dof_count() {
        let mut qp = q.clone();
        qp[d] += h;
        let rp = kin.forward(&qp).unwrap()[l].rotation;
        // Small rotation from the base pose, as an angular velocity in the root frame.
        let delta = rp * poses[l].rotation.inverse();
        let omega = delta.scaled_axis() / h;
        let err = (omega - jac.column(d)).norm();
        assert!(err < 1e-5, "dof {d}: angular Jacobian error {err}");
    }
}

#[test]
fn coupling_expands_and_reduces_consistently() {
    let m = common::shadow().model;
    let kin = Kinematics::new(&m);
    let c = Coupling::new(&m);
    assert_eq!((c.full_count(), c.actuated_count()), (24, 20));
    let q_act: Vec<f64> = (0..20).map(|i| 0.01 * i as f64).collect();
    let q = c.expand(&q_act);
    for (j, leader) in shadow::COUPLED {
        assert_eq!(
            q[kin.dof_index(j).unwrap()],
            q[kin.dof_index(leader).unwrap()]
        );
    }
    assert_eq!(c.actuated_of(&q), q_act);
    // d tip / d q_act by the chain rule equals finite differences through expand().
    let poses = kin.forward(&q).unwrap();
    let l = kin.link_id("mftip").unwrap();
    let p = poses[l].translation.vector;
    let jac = c.reduce_jacobian(&kin.point_jacobian(&poses, l, &p));
    let a = c.actuated_names().iter().position(|n| n == "MFJ2").unwrap();
    let h = 1e-6;
    let mut qa = q_act.clone();
    qa[a] += h;
    let pp = kin.forward(&c.expand(&qa)).unwrap()[l].translation.vector;
    let fd = (pp - p) / h;
    assert!((fd - jac.column(a)).norm() < 1e-5);
}

#[test]
fn urdf_round_trip_is_exact_for_kinematics() {
    let m = common::shadow().model;
    let text = urdf::to_urdf_string(&m, &|f| f.to_string());
    let back = urdf::parse_urdf(&text, std::path::Path::new("round_trip.urdf")).unwrap();
    assert_eq!(back.links.len(), m.links.len());
    assert_eq!(back.joints.len(), m.joints.len());
    for (a, b) in m.joints.iter().zip(&back.joints) {
        assert_eq!(a.name, b.name);
        assert_eq!(a.kind, b.kind);
        assert_eq!(a.mimic, b.mimic);
        assert_eq!(a.limits, b.limits);
        if a.is_movable() {
            assert!(
                (a.axis.into_inner() - b.axis.into_inner()).norm() < 1e-12,
                "{}",
                a.name
            );
        }
    }
    let (ka, kb) = (Kinematics::new(&m), Kinematics::new(&back));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    for _ in 0..10 {
        let q = random_q(&ka, &mut rng);
        let (pa, pb) = (ka.forward(&q).unwrap(), kb.forward(&q).unwrap());
        for (x, y) in pa.iter().zip(&pb) {
            assert!((x.translation.vector - y.translation.vector).norm() < 1e-12);
            assert!(x.rotation.angle_to(&y.rotation) < 1e-9);
        }
    }
    for (a, b) in m.links.iter().zip(&back.links) {
        assert_eq!(a.name, b.name);
        assert_eq!(a.visuals.len(), b.visuals.len());
        assert_eq!(a.collisions.len(), b.collisions.len());
        assert_eq!(
            a.inertial.as_ref().map(|i| i.mass_kg),
            b.inertial.as_ref().map(|i| i.mass_kg)
        );
    }
}

#[test]
fn forward_kinematics_rejects_bad_joint_vectors() {
    let kin = Kinematics::new(&common::shadow().model);
    let err = kin.forward(&[0.0; 3]).unwrap_err().to_string();
    assert!(err.contains("expected 24"), "{err}");
    let mut q = vec![0.0; 24];
    q[5] = f64::NAN;
    let err = kin.forward(&q).unwrap_err().to_string();
    assert!(err.contains("FFJ1") && err.contains("not finite"), "{err}");
}
