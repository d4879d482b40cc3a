//! The Shadow hand model as the installed packages give it: [`shadow_model`] finds the MJCF of
//! the virtual environment's gymnasium-robotics and the data directory, and loads (or
//! generates) the cached URDF with [`dexlfd_robot::cache`]. Also the simulators' forward
//! kinematics of the same model (PyBullet on the URDF, MuJoCo on the MJCF), which
//! [`crate::robot_check`] compares with ours.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use dexlfd_python::paths::{data_dir, find_venv, VenvError};
use dexlfd_python::{import_module, with_python, Module, PythonError};
pub use dexlfd_robot::cache::ShadowModel;
use dexlfd_robot::cache::{self, CacheError, ModelPaths};
use dexlfd_robot::{shadow, ModelError};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use pyo3::prelude::*;

/// `python/dexlfd_py/robot_check.py`.
const ROBOT_CHECK: Module = Module {
    name: "dexlfd_robot_check",
    file: "python/dexlfd_py/robot_check.py",
    code: include_str!("../../python/dexlfd_py/robot_check.py"),
};

/// Errors of finding, generating and checking the robot model.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    #[error(transparent)]
    Venv(#[from] VenvError),
    #[error("gymnasium-robotics is not installed in {venv} (looked for {wanted}); run `make setup`, or pass the MJCF file explicitly")]
    NoMjcf { venv: PathBuf, wanted: String },
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error(transparent)]
    Cache(CacheError),
    #[error(transparent)]
    Python(#[from] PythonError),
}

impl From<CacheError> for RobotError {
    fn from(e: CacheError) -> Self {
        match e {
            CacheError::Model(m) => RobotError::Model(m),
            other => RobotError::Cache(other),
        }
    }
}

/// Where the model files come from and where the cache lives; `None` picks the installed
/// default.
#[derive(Debug, Clone, Default)]
pub struct ModelSource {
    /// The top-level MJCF; default: the Shadow hand in the venv's gymnasium-robotics.
    pub mjcf: Option<PathBuf>,
    /// The data directory; default: [`dexlfd_python::paths::data_dir`].
    pub data_dir: Option<PathBuf>,
}

/// The default MJCF: the Shadow hand of the venv's gymnasium-robotics.
pub fn default_mjcf() -> Result<PathBuf, RobotError> {
    let venv = find_venv()?;
    shadow::mjcf_in_venv(&venv).ok_or(RobotError::NoMjcf {
        venv,
        wanted: format!(
            "lib/python3.*/site-packages/{}",
            shadow::MJCF_IN_SITE_PACKAGES
        ),
    })
}

/// Loads the Shadow hand, generating (or regenerating) the cached URDF when needed.
pub fn shadow_model(source: &ModelSource) -> Result<ShadowModel, RobotError> {
    let paths = ModelPaths {
        mjcf: match &source.mjcf {
            Some(m) => m.clone(),
            None => default_mjcf()?,
        },
        data_dir: source.data_dir.clone().unwrap_or_else(data_dir),
    };
    Ok(cache::shadow_model(&paths)?)
}

/// A link frame as a simulator reports it.
pub type Frame = Isometry3<f64>;

/// URDF link frames computed by PyBullet for each joint configuration (full 24-vectors in
/// model dof order), in the URDF root frame, for the named links.
pub fn pybullet_link_frames(
    urdf_path: &Path,
    joint_names: &[String],
    configs: &[Vec<f64>],
    link_names: &[String],
) -> Result<Vec<Vec<Frame>>, RobotError> {
    let raw: Vec<Vec<Vec<f64>>> = with_python("PyBullet forward kinematics", |py| {
        let m = import_module(py, &ROBOT_CHECK)?;
        m.call_method1(
            "pybullet_link_frames",
            (
                urdf_path.to_string_lossy().into_owned(),
                joint_names.to_vec(),
                configs.to_vec(),
                link_names.to_vec(),
            ),
        )?
        .extract()
    })?;
    Ok(raw
        .into_iter()
        .map(|cfg| {
            cfg.into_iter()
                .map(|v| {
                    Isometry3::from_parts(
                        Translation3::new(v[0], v[1], v[2]),
                        UnitQuaternion::from_quaternion(Quaternion::new(v[6], v[3], v[4], v[5])),
                    )
                })
                .collect()
        })
        .collect())
}

/// MuJoCo's world frames of bodies and positions of sites, per joint configuration.
#[derive(Debug, Clone)]
pub struct MujocoFrames {
    pub bodies: Vec<Frame>,
    pub sites: Vec<Vector3<f64>>,
}

/// Runs MuJoCo's kinematics on the original MJCF; `joint_names` are MJCF joint names.
pub fn mujoco_frames(
    mjcf: &Path,
    joint_names: &[String],
    configs: &[Vec<f64>],
    body_names: &[String],
    site_names: &[String],
) -> Result<Vec<MujocoFrames>, RobotError> {
    type Raw = Vec<HashMap<String, Vec<Vec<f64>>>>;
    let raw: Raw = with_python("MuJoCo forward kinematics", |py| {
        let m = import_module(py, &ROBOT_CHECK)?;
        m.call_method1(
            "mujoco_frames",
            (
                mjcf.to_string_lossy().into_owned(),
                joint_names.to_vec(),
                configs.to_vec(),
                body_names.to_vec(),
                site_names.to_vec(),
            ),
        )?
        .extract()
    })?;
    Ok(raw
        .into_iter()
        .map(|mut r| MujocoFrames {
            bodies: r
                .remove("bodies")
                .unwrap_or_default()
                .into_iter()
                .map(|v| {
                    Isometry3::from_parts(
                        Translation3::new(v[0], v[1], v[2]),
                        UnitQuaternion::from_quaternion(Quaternion::new(v[3], v[4], v[5], v[6])),
                    )
                })
                .collect(),
            sites: r
                .remove("sites")
                .unwrap_or_default()
                .into_iter()
                .map(|v| Vector3::new(v[0], v[1], v[2]))
                .collect(),
        })
        .collect())
}
