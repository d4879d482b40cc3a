//! Checks dexlfd's forward kinematics of the generated Shadow hand against PyBullet (on the
//! same URDF) and MuJoCo (on the original MJCF), over random joint configurations.

use dexlfd_robot::{shadow, Kinematics};
use rand::{Rng, SeedableRng};
use serde::Serialize;

use crate::robot::{mujoco_frames, pybullet_link_frames, RobotError, ShadowModel};

/// Largest disagreements found.
#[derive(Debug, Clone, Serialize)]
pub struct KinematicsCheck {
    pub samples: usize,
    pub seed: u64,
    /// Over every link origin and configuration, metres.
    pub pybullet_max_position_error_m: f64,
    /// Over every link frame and configuration, radians.
    pub pybullet_max_rotation_error_rad: f64,
    pub pybullet_worst_link: String,
    /// Over the five fingertip sites, metres.
    pub mujoco_max_fingertip_error_m: f64,
    /// Over every body origin of the hand, metres.
    pub mujoco_max_body_error_m: f64,
    pub mujoco_max_body_rotation_error_rad: f64,
}

/// Random configurations uniformly inside the joint limits, every joint independent
/// (coupled joints too: the check is of the kinematics, not of the coupling).
pub fn random_configurations(kin: &Kinematics, n: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            kin.lower()
                .iter()
                .zip(kin.upper())
                .map(|(&lo, &hi)| {
                    if hi > lo {
                        rng.random_range(lo..=hi)
                    } else {
                        lo
                    }
                })
                .collect()
        })
        .collect()
}

/// Compares FK with PyBullet and MuJoCo over `samples` random configurations.
pub fn check_kinematics(
    hand: &ShadowModel,
    samples: usize,
    seed: u64,
) -> Result<KinematicsCheck, RobotError> {
    let kin = Kinematics::new(&hand.model);
    let configs = random_configurations(&kin, samples, seed);
    let joint_names: Vec<String> = kin.dof_names().to_vec();
    let link_names: Vec<String> = kin.link_names().to_vec();

    let ours_all = configs
        .iter()
        .map(|q| kin.forward(q))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| {
            RobotError::Model(dexlfd_robot::ModelError::Model {
                path: hand.urdf.clone(),
                message: e.to_string(),
            })
        })?;

    let pb = pybullet_link_frames(&hand.urdf, &joint_names, &configs, &link_names)?;
    let mut pb_pos = 0.0f64;
    let mut pb_rot = 0.0f64;
    let mut worst = String::new();
    for (ours, frames) in ours_all.iter().zip(&pb) {
        for (l, theirs) in frames.iter().enumerate() {
            let dp = (ours[l].translation.vector - theirs.translation.vector).norm();
            let dr = ours[l].rotation.angle_to(&theirs.rotation);
            if dp > pb_pos {
                pb_pos = dp;
                worst = link_names[l].clone();
            }
            pb_rot = pb_rot.max(dr);
        }
    }

    let conv = shadow::conversion();
    let mjcf_joint_names: Vec<String> = joint_names
        .iter()
        .map(|n| {
            conv.joint_names
                .iter()
                .find(|(_, ours)| ours == n)
                .map(|(m, _)| m.clone())
                .unwrap_or_else(|| n.clone())
        })
        .collect();
    let tip_links: Vec<usize> = shadow::FINGERTIPS
        .iter()
        .filter_map(|t| kin.link_id(t).ok())
        .collect();
    let site_names: Vec<String> = shadow::FINGERTIPS
        .iter()
        .map(|t| format!("robot0:S_{t}"))
        .collect();
    // Every non-site link is an MJCF body of the same name with the prefix put back.
    let body_links: Vec<usize> = (0..link_names.len())
        .filter(|l| !tip_links.contains(l))
        .collect();
    let body_names: Vec<String> = body_links
        .iter()
        .map(|&l| format!("{}{}", conv.strip_prefix, link_names[l]))
        .collect();
    let mj = mujoco_frames(
        &hand.mjcf,
        &mjcf_joint_names,
        &configs,
        &body_names,
        &site_names,
    )?;
    let mut mj_tip = 0.0f64;
    let mut mj_body = 0.0f64;
    let mut mj_body_rot = 0.0f64;
    for (ours, frames) in ours_all.iter().zip(&mj) {
        for (i, &l) in tip_links.iter().enumerate() {
            let p = hand.world_from_root * ours[l];
            mj_tip = mj_tip.max((p.translation.vector - frames.sites[i]).norm());
        }
        for (i, &l) in body_links.iter().enumerate() {
            let p = hand.world_from_root * ours[l];
            mj_body =
                mj_body.max((p.translation.vector - frames.bodies[i].translation.vector).norm());
            mj_body_rot = mj_body_rot.max(p.rotation.angle_to(&frames.bodies[i].rotation));
        }
    }
    Ok(KinematicsCheck {
        samples,
        seed,
        pybullet_max_position_error_m: pb_pos,
        pybullet_max_rotation_error_rad: pb_rot,
        pybullet_worst_link: worst,
        mujoco_max_fingertip_error_m: mj_tip,
        mujoco_max_body_error_m: mj_body,
        mujoco_max_body_rotation_error_rad: mj_body_rot,
    })
}
