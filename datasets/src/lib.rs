//! # dexlfd-datasets
//!
//! The on-disk format of demonstrations and evaluation episodes: one MCAP file per episode
//! (protobuf `dexlfd.v1.Step` on `/step`, Foxglove viewer channels, the URDF on
//! `/robot_description`), gathered in a dataset directory with an atomically updated
//! `dataset.json`. The schema and its versioning rules are in `datasets/SCHEMA.md`.
//!
//! ```no_run
//! use dexlfd_datasets::*;
//! # fn main() -> Result<(), DatasetError> {
//! let dir = std::path::Path::new("demos");
//! let index = DatasetIndex::new("point-reach", Dims { observation: 4, action: 2, goal: 2 },
//!     GoalDistance::Euclidean, 0.04, serde_json::Value::Null);
//! let mut ds = DatasetWriter::create(dir, index, None)?;
//! let meta = EpisodeMeta { seed: 1, source_kind: "scripted".into(), ..Default::default() };
//! let header = EpisodeHeader { task: "point-reach".into(), dt_secs: 0.04, t0_ns: 0,
//!     meta: meta.clone(), urdf: None, env_config_json: None };
//! let mut ep = ds.begin_episode(header)?;
//! ep.write_step(&StepRecord { step: 0, observation: vec![0.0; 4], achieved_goal: vec![0.0; 2],
//!     desired_goal: vec![1.0; 2], ..Default::default() }, None)?;
//! let summary = ep.finish()?;
//! ds.commit(&summary, &meta)?;
//! let back = DatasetReader::open(dir)?.episode(0)?;
//! assert_eq!(back.steps.len(), 1);
//! # Ok(()) }
//! ```

pub mod dataset;
pub mod episode;
pub use episode::partial_path;
pub mod error;
pub mod schema;
pub mod stats;
pub mod validate;

pub use dataset::{
    DatasetIndex, DatasetReader, DatasetWriter, Dims, EpisodeEntry, GoalDistance, RobotFiles,
    RobotInfo,
};
pub use episode::{
    read_episode, read_episode_viz, read_episode_with_viz, CameraImage, Episode, EpisodeArrays,
    EpisodeHeader, EpisodeMeta, EpisodeSummary, EpisodeWriter, LogLevel, Pose, StepRecord,
    Transform, VizFrame, GOAL_THRESHOLD_KEY,
};
pub use error::DatasetError;
