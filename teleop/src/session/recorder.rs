//! The dataset a session records into: its robot files and index, opened or resumed.
use dexlfd_datasets::{DatasetError, DatasetIndex, DatasetWriter, Dims, RobotFiles};
use dexlfd_sim::robot::ShadowModel;
use dexlfd_sim::{SceneModel, SimError, TeleopEnv};
use sha2::Digest;
use std::path::Path;

/// The dataset robot files of the generated Shadow hand model.
pub fn robot_files(hand: &ShadowModel) -> RobotFiles {
    RobotFiles {
        urdf: hand.urdf.clone(),
        asset_dirs: vec!["meshes".into()],
        hash: hand.hash.clone(),
    }
}

/// The dataset robot files of a task's model ([`TeleopEnv::model_files`]).
pub fn scene_files(m: SceneModel) -> RobotFiles {
    RobotFiles {
        urdf: m.urdf,
        asset_dirs: m.asset_dirs,
        hash: m.hash,
    }
}

/// Why a dataset could not be opened for a session.
#[derive(Debug, thiserror::Error)]
pub enum OpenError {
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    #[error("the task's model files: {0}")]
    Model(#[from] SimError),
}

/// Opens `dir` for appending, or creates a dataset for the env's task with its model files.
pub fn open_dataset(
    dir: &Path,
    env: &mut dyn TeleopEnv,
    env_config: &serde_json::Value,
) -> Result<DatasetWriter, OpenError> {
    let files = scene_files(env.model_files()?);
    let spec = env.spec();
    let distance = spec.goal_distance;
    let index = DatasetIndex::new(
        &spec.name,
        Dims {
            observation: spec.observation_dim,
            action: spec.action_dim,
            goal: spec.goal_dim,
        },
        distance,
        spec.dt_secs,
        env_config.clone(),
    );
    Ok(DatasetWriter::create_or_append(dir, index, Some(&files))?)
}

/// sha256 of a file, hex (empty when it cannot be read).
pub fn file_sha256(path: &Path) -> String {
    std::fs::read(path)
        .map(|b| hex::encode(sha2::Sha256::digest(&b)))
        .unwrap_or_default()
}
