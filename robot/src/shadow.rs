//! The Shadow dexterous hand: canonical names and the conversion of the OpenAI/Gymnasium
//! Robotics MJCF model (`gymnasium_robotics/envs/assets/hand/`, MIT licence) into a
//! [`RobotModel`] with Shadow joint names.
//!
//! Facts used (from that MJCF and the Shadow hand documentation): the MJCF numbers the
//! joints from 0 at the fingertip (`robot0:FFJ0` is the distal joint), the Shadow
//! convention from 1 (`FFJ1`), so `robot0:XXJn` becomes `XXJ{n+1}`; on the first, middle,
//! ring and little fingers a fixed tendon couples the distal joint J1 to J2. Here J1 follows
//! J2 one to one (`<mimic multiplier="1">`), as the environments set J1's target to J2's,
//! which leaves 20 actuated joints. (The MJCF tendon `T_FFJ1c` keeps
//! `0.00705 q_J1 - 0.00805 q_J2` within ±0.001, i.e. a ratio of about 1.14; the one-to-one
//! rule is the Shadow hand's nominal coupling and the one the action space uses.)

use std::path::{Path, PathBuf};

use crate::error::ModelError;
use crate::mjcf::{load_mjcf, MjcfConversion, MjcfModel};
use crate::model::Mimic;

/// All 24 joints in joint-vector order.
pub const JOINT_NAMES: [&str; 24] = [
    "WRJ2", "WRJ1", "FFJ4", "FFJ3", "FFJ2", "FFJ1", "MFJ4", "MFJ3", "MFJ2", "MFJ1", "RFJ4", "RFJ3",
    "RFJ2", "RFJ1", "LFJ5", "LFJ4", "LFJ3", "LFJ2", "LFJ1", "THJ5", "THJ4", "THJ3", "THJ2", "THJ1",
];

/// Coupled joints and the joint each follows.
pub const COUPLED: [(&str, &str); 4] = [
    ("FFJ1", "FFJ2"),
    ("MFJ1", "MFJ2"),
    ("RFJ1", "RFJ2"),
    ("LFJ1", "LFJ2"),
];

/// Fingertip links, in MediaPipe finger order (thumb, index, middle, ring, little).
pub const FINGERTIPS: [&str; 5] = ["thtip", "fftip", "mftip", "rftip", "lftip"];

/// Name of the palm link (the robot-side hand frame).
pub const PALM: &str = "palm";

/// The model's top-level MJCF file inside a Python `site-packages` directory.
pub const MJCF_IN_SITE_PACKAGES: &str = "gymnasium_robotics/envs/assets/hand/reach.xml";

/// Half the edge of the block of the manipulation tasks, metres: the block of
/// gymnasium-robotics' `hand/manipulate_block.xml` (a 0.025 m half-size box), which the
/// PyBullet tasks, the recorder and the viewer all use.
pub const BLOCK_HALF_EXTENT_M: f64 = 0.025;

/// The conversion rules for the Gymnasium Robotics Shadow hand.
pub fn conversion() -> MjcfConversion {
    let mut joint_names = Vec::new();
    for (prefix, count) in [
        ("WR", 2),
        ("FF", 4),
        ("MF", 4),
        ("RF", 4),
        ("LF", 5),
        ("TH", 5),
    ] {
        for n in 0..count {
            joint_names.push((
                format!("robot0:{prefix}J{n}"),
                format!("{prefix}J{}", n + 1),
            ));
        }
    }
    MjcfConversion {
        robot_name: "shadow_hand".into(),
        root_body: "robot0:hand mount".into(),
        strip_prefix: "robot0:".into(),
        joint_names,
        mimics: COUPLED
            .iter()
            .map(|(j, leader)| {
                (
                    j.to_string(),
                    Mimic {
                        leader: leader.to_string(),
                        multiplier: 1.0,
                        offset: 0.0,
                    },
                )
            })
            .collect(),
        site_links: FINGERTIPS
            .iter()
            .map(|t| (format!("robot0:S_{t}"), t.to_string()))
            .collect(),
        site_link_mass_kg: 1e-4,
    }
}

/// Loads and converts the Shadow hand MJCF, checking that the result has the canonical
/// 24 joints (20 actuated) in order and the five fingertip links.
pub fn load_shadow_mjcf(path: &Path) -> Result<MjcfModel, ModelError> {
    let m = load_mjcf(path, &conversion())?;
    check_canonical(&m.model, path)?;
    Ok(m)
}

/// Checks a model (from MJCF or a cached URDF) against the canonical Shadow layout.
pub fn check_canonical(model: &crate::model::RobotModel, path: &Path) -> Result<(), ModelError> {
    let names: Vec<&str> = model
        .dof_joints()
        .into_iter()
        .map(|j| model.joints[j].name.as_str())
        .collect();
    if names != JOINT_NAMES {
        return Err(ModelError::Model {
            path: path.to_path_buf(),
            message: format!(
                "not the canonical Shadow hand: expected joints {:?}, found {:?}",
                JOINT_NAMES, names
            ),
        });
    }
    for t in FINGERTIPS.iter().chain(std::iter::once(&PALM)) {
        if model.link_id(t).is_none() {
            return Err(ModelError::Model {
                path: path.to_path_buf(),
                message: format!("not the canonical Shadow hand: no link '{t}'"),
            });
        }
    }
    let actuated = model.actuated_joints().len();
    if actuated != 20 {
        return Err(ModelError::Model {
            path: path.to_path_buf(),
            message: format!("expected 20 actuated joints, found {actuated}"),
        });
    }
    Ok(())
}

/// The Shadow hand MJCF inside a virtual environment (`<venv>/lib/python3.*/site-packages`),
/// if gymnasium-robotics is installed there.
pub fn mjcf_in_venv(venv: &Path) -> Option<PathBuf> {
    let lib = venv.join("lib");
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(&lib)
        .ok()?
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("python3"))
        })
        .collect();
    dirs.sort();
    dirs.into_iter()
        .map(|d| d.join("site-packages").join(MJCF_IN_SITE_PACKAGES))
        .find(|p| p.is_file())
}
