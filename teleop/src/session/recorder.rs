//! The dataset a session records into: its robot files and index, opened or resumed.
use dexlfd_datasets::{DatasetError, DatasetIndex, DatasetWriter, Dims, RobotFiles};
use dexlfd_sim::robot::ShadowModel;
use dexlfd_sim::TeleopEnv;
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

/// Opens `dir` for appending, or creates a dataset for the env's task with the robot model.
pub fn open_dataset(
    dir: &Path,
    env: &dyn TeleopEnv,
    env_config: &serde_json::Value,
) -> Result<DatasetWriter, DatasetError> {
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
    DatasetWriter::create_or_append(dir, index, Some(&robot_files(env.hand_model())))
}

/// sha256 of a file, hex (empty when it cannot be read).
pub fn file_sha256(path: &Path) -> String {
    std::fs::read(path)
        .map(|b| hex::encode(sha2::Sha256::digest(&b)))
        .unwrap_or_default()
}
