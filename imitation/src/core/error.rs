//! The error every fallible step of training returns, and the JSON files of checkpoints that
//! name the file in theirs.

use std::path::Path;

use dexlfd_sim::SimError;
use serde::Serialize;

/// Why training could not start or go on.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error("method {method} needs demonstrations (--demos DIR)")]
    NoDemos { method: String },
    #[error("the demonstrations do not fit the task: {0}")]
    DemoMismatch(String),
    #[error(transparent)]
    Dataset(#[from] dexlfd_datasets::DatasetError),
    #[error(transparent)]
    Python(#[from] dexlfd_python::PythonError),
    #[error("{0}")]
    Run(String),
}

fn err(path: &Path, e: impl std::fmt::Display) -> TrainError {
    TrainError::Run(format!("{}: {e}", path.display()))
}

/// Writes `v` as JSON to `path` (checkpoint files; errors name the file).
pub fn write_json(path: &Path, v: &impl Serialize) -> Result<(), TrainError> {
    let text = serde_json::to_vec(v).map_err(|e| err(path, e))?;
    std::fs::write(path, text).map_err(|e| err(path, e))
}

/// Reads what [`write_json`] wrote.
pub fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, TrainError> {
    let text = std::fs::read(path).map_err(|e| err(path, e))?;
    serde_json::from_slice(&text).map_err(|e| err(path, e))
}
