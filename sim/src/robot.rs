//! The Shadow hand robot model on disk: generated once from the MJCF in the installed
//! gymnasium-robotics package, cached as a URDF with its meshes in the data directory, and
//! regenerated whenever the source files change (the cache is keyed by their hash).
//!
//! Layout of one cache entry, `<data dir>/robot/shadow_hand-<hash16>/`:
//! `shadow_hand.urdf`, `meshes/*.stl` (referenced relatively from the URDF) and `model.json`
//! (hash, source file, generator version, the MJCF mount pose).

use std::collections::HashMap;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use dexlfd_retarget::mjcf::MjcfModel;
use dexlfd_retarget::{shadow, urdf, ModelError, RobotModel};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::paths::{data_dir, find_venv, VenvError};
use pyo3::prelude::*;

use crate::python::{embedded_module, with_python, PythonError};

/// Bump when the generated URDF changes for the same source, to invalidate caches.
pub const GENERATOR_VERSION: u32 = 1;

/// Errors of robot model generation and checking.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    #[error(transparent)]
    Venv(#[from] VenvError),
    #[error("gymnasium-robotics is not installed in {venv} (looked for {wanted}); run `make setup`, or pass the MJCF file explicitly")]
    NoMjcf { venv: PathBuf, wanted: String },
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error("cannot write the robot model cache at {path}: {source}")]
    Cache {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("two different meshes are both called {name}: {first} and {second}")]
    MeshNameClash {
        name: String,
        first: PathBuf,
        second: PathBuf,
    },
    #[error(transparent)]
    Python(#[from] PythonError),
}

/// Where the model files come from and where the cache lives.
#[derive(Debug, Clone, Default)]
pub struct ModelSource {
    /// The top-level MJCF; default: the Shadow hand in the venv's gymnasium-robotics.
    pub mjcf: Option<PathBuf>,
    /// The data directory; default: [`crate::paths::data_dir`].
    pub data_dir: Option<PathBuf>,
}

/// `model.json` of a cache entry.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ModelMeta {
    pub hash: String,
    pub generator_version: u32,
    pub source_mjcf: PathBuf,
    /// Pose of the URDF root in the MJCF world: x, y, z, qw, qx, qy, qz.
    pub world_from_root: [f64; 7],
}

/// The generated Shadow hand model.
#[derive(Debug, Clone)]
pub struct ShadowModel {
    /// The cache entry directory.
    pub dir: PathBuf,
    /// The URDF inside it.
    pub urdf: PathBuf,
    /// The MJCF it was generated from.
    pub mjcf: PathBuf,
    /// Hash of the sources (and generator version).
    pub hash: String,
    /// The model as read back from the URDF (root at identity).
    pub model: RobotModel,
    /// Where the MJCF places the URDF root in its world.
    pub world_from_root: Isometry3<f64>,
    /// Whether this call generated the files (false: they were cached).
    pub generated: bool,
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
    let mjcf = match &source.mjcf {
        Some(m) => m.clone(),
        None => default_mjcf()?,
    };
    let converted = shadow::load_shadow_mjcf(&mjcf)?;
    let hash = source_hash(&converted)?;
    let root = source
        .data_dir
        .clone()
        .unwrap_or_else(data_dir)
        .join("robot");
    let dir = root.join(format!("shadow_hand-{}", &hash[..16]));
    let urdf_path = dir.join("shadow_hand.urdf");
    let meta_path = dir.join("model.json");
    let cached = std::fs::read_to_string(&meta_path)
        .ok()
        .and_then(|t| serde_json::from_str::<ModelMeta>(&t).ok())
        .is_some_and(|m| m.hash == hash && urdf_path.is_file());
    if !cached {
        write_cache_entry(&converted, &mjcf, &hash, &root, &dir)?;
    }
    let model = urdf::load_urdf(&urdf_path)?;
    shadow::check_canonical(&model, &urdf_path)?;
    Ok(ShadowModel {
        dir,
        urdf: urdf_path,
        mjcf,
        hash,
        model,
        world_from_root: converted.model.world_from_root,
        generated: !cached,
    })
}

fn source_hash(m: &MjcfModel) -> Result<String, RobotError> {
    let mut h = Sha256::new();
    h.update(format!("dexlfd-shadow-urdf-v{GENERATOR_VERSION}\n").as_bytes());
    for f in m.source_files.iter().chain(m.mesh_files.iter()) {
        let bytes = std::fs::read(f).map_err(|source| ModelError::Io {
            path: f.clone(),
            source,
        })?;
        h.update(
            f.file_name()
                .map(|n| n.as_encoded_bytes())
                .unwrap_or_default(),
        );
        h.update((bytes.len() as u64).to_le_bytes());
        h.update(&bytes);
    }
    Ok(hex::encode(h.finalize()))
}

fn cache_err(path: &Path) -> impl FnOnce(std::io::Error) -> RobotError + '_ {
    move |source| RobotError::Cache {
        path: path.to_path_buf(),
        source,
    }
}

/// Writes the entry into a temporary sibling directory and renames it into place, so a
/// crash never leaves a half-written model that looks complete.
fn write_cache_entry(
    m: &MjcfModel,
    mjcf: &Path,
    hash: &str,
    root: &Path,
    dir: &Path,
) -> Result<(), RobotError> {
    std::fs::create_dir_all(root).map_err(cache_err(root))?;
    let tmp = root.join(format!(".tmp-{}-{}", &hash[..16], std::process::id()));
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp).map_err(cache_err(&tmp))?;
    }
    let meshes = tmp.join("meshes");
    std::fs::create_dir_all(&meshes).map_err(cache_err(&meshes))?;
    let mut by_name: HashMap<String, PathBuf> = HashMap::new();
    for f in &m.mesh_files {
        let name = f
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        if let Some(first) = by_name.get(&name) {
            if first != f {
                return Err(RobotError::MeshNameClash {
                    name,
                    first: first.clone(),
                    second: f.clone(),
                });
            }
            continue;
        }
        let dst = meshes.join(&name);
        std::fs::copy(f, &dst).map_err(cache_err(&dst))?;
        by_name.insert(name, f.clone());
    }
    let text = urdf::to_urdf_string(&m.model, &|filename| {
        let name = Path::new(filename)
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        format!("meshes/{name}")
    });
    let urdf_path = tmp.join("shadow_hand.urdf");
    std::fs::write(&urdf_path, text).map_err(cache_err(&urdf_path))?;
    let w = m.model.world_from_root;
    let t = w.translation.vector;
    let q = w.rotation.into_inner();
    let meta = ModelMeta {
        hash: hash.to_string(),
        generator_version: GENERATOR_VERSION,
        source_mjcf: mjcf.to_path_buf(),
        world_from_root: [t.x, t.y, t.z, q.w, q.i, q.j, q.k],
    };
    let meta_path = tmp.join("model.json");
    let mut f = std::fs::File::create(&meta_path).map_err(cache_err(&meta_path))?;
    let json = serde_json::to_string_pretty(&meta).unwrap_or_default();
    f.write_all(json.as_bytes())
        .and_then(|_| f.sync_all())
        .map_err(cache_err(&meta_path))?;
    if dir.exists() {
        std::fs::remove_dir_all(dir).map_err(cache_err(dir))?;
    }
    match std::fs::rename(&tmp, dir) {
        Ok(()) => Ok(()),
        // Another process finished the same entry first: theirs is as good as ours.
        Err(_) if dir.join("model.json").is_file() => {
            let _ = std::fs::remove_dir_all(&tmp);
            Ok(())
        }
        Err(e) => Err(cache_err(dir)(e)),
    }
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
        let m = embedded_module(py, "dexlfd_robot_check")?;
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
        let m = embedded_module(py, "dexlfd_robot_check")?;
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
