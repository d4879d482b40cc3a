//! Errors of model loading, kinematics and retargeting.

use std::path::PathBuf;

/// Why a robot model could not be loaded or converted. Every variant names the file and,
/// where there is one, the element and its line.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("cannot read robot model file {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: not well-formed XML: {message}")]
    Xml { path: PathBuf, message: String },
    #[error("{path}:{line}: <{element}>: {message}")]
    Invalid {
        path: PathBuf,
        line: u32,
        element: String,
        message: String,
    },
    #[error("{path}: {message}")]
    Model { path: PathBuf, message: String },
}

/// Errors of kinematic queries on a loaded model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KinematicsError {
    #[error("expected {expected} joint positions, got {found}")]
    DofMismatch { expected: usize, found: usize },
    #[error("joint position {index} ({joint}) is not finite: {value}")]
    NonFinite {
        index: usize,
        joint: String,
        value: f64,
    },
    #[error("no link named '{0}' in the model")]
    UnknownLink(String),
    #[error("no joint named '{0}' in the model")]
    UnknownJoint(String),
}
