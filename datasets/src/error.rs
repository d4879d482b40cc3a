//! Errors of the datasets crate. Every variant names the file it is about.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: not a readable MCAP file: {message}")]
    Mcap { path: PathBuf, message: String },
    #[error("{path}: {message}")]
    Corrupt { path: PathBuf, message: String },
    #[error("{path}: schema version {found} is newer than this dexlfd reads ({supported}); upgrade dexlfd")]
    NewerSchema {
        path: PathBuf,
        found: u32,
        supported: u32,
    },
    #[error("{path}: unknown schema '{found}' (expected {expected})")]
    UnknownSchema {
        path: PathBuf,
        found: String,
        expected: String,
    },
    #[error("{path}: field '{field}': {message}")]
    Field {
        path: PathBuf,
        field: String,
        message: String,
    },
    #[error("{dir}: not a dexlfd dataset (no dataset.json); create one with `dexlfd record` or pass a dataset directory")]
    NotADataset { dir: PathBuf },
    #[error("{dir}: dataset.json ({indexed} episodes) disagrees with the {found} episode files present; run `dexlfd dataset validate --repair {dir}`")]
    IndexMismatch {
        dir: PathBuf,
        indexed: usize,
        found: usize,
    },
    #[error("{dir}: {message}")]
    Incompatible { dir: PathBuf, message: String },
}

impl DatasetError {
    pub(crate) fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.into();
        move |source| DatasetError::Io { path, source }
    }

    pub(crate) fn mcap(path: impl Into<PathBuf>) -> impl FnOnce(mcap::McapError) -> Self {
        let path = path.into();
        move |e| DatasetError::Mcap {
            path,
            message: e.to_string(),
        }
    }
}
