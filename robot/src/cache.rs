//! The Shadow hand robot model on disk: generated once from the MJCF of the installed
//! gymnasium-robotics package, cached as a URDF with its meshes in a data directory, and
//! regenerated whenever the source files change (the cache is keyed by their hash).
//!
//! Layout of one cache entry, `<data dir>/robot/shadow_hand-<hash16>/`:
//! `shadow_hand.urdf`, `meshes/*.stl` (referenced relatively from the URDF) and `model.json`
//! (hash, source file, generator version, the MJCF mount pose). An entry is written into a
//! temporary sibling and renamed into place, so a crash never leaves a half-written model.
//!
//! This module takes explicit paths; finding the installed MJCF and the user's data directory
//! is `dexlfd_sim::robot`'s job (it knows the virtual environment).

use std::collections::HashMap;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::mjcf::MjcfModel;
use crate::{shadow, urdf, ModelError, RobotModel};

/// Bump when the generated URDF changes for the same source, to invalidate caches.
pub const GENERATOR_VERSION: u32 = 1;

/// Errors of model generation and the cache.
#[derive(Debug, thiserror::Error)]
pub enum CacheError {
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
}

/// Where the model comes from and where its cache lives.
#[derive(Debug, Clone)]
pub struct ModelPaths {
    /// The top-level MJCF (gymnasium-robotics' `hand/reach.xml`, or a copy).
    pub mjcf: PathBuf,
    /// The data directory; entries go to its `robot/` folder.
    pub data_dir: PathBuf,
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

/// Loads the Shadow hand, generating (or regenerating) the cached URDF when needed.
pub fn shadow_model(paths: &ModelPaths) -> Result<ShadowModel, CacheError> {
    let mjcf = paths.mjcf.clone();
    let converted = shadow::load_shadow_mjcf(&mjcf)?;
    let hash = source_hash(&converted)?;
    let root = paths.data_dir.join("robot");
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

fn source_hash(m: &MjcfModel) -> Result<String, CacheError> {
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

fn cache_err(path: &Path) -> impl FnOnce(std::io::Error) -> CacheError + '_ {
    move |source| CacheError::Cache {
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
) -> Result<(), CacheError> {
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
                return Err(CacheError::MeshNameClash {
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
