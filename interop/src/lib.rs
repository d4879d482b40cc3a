//! # dexlfd-interop
//!
//! dexlfd datasets to and from the formats other tools read, each through that tool's own
//! package: [`minari`] (Farama's offline-RL datasets, through the `minari` package of the
//! embedded interpreter's `.venv`) and [`lerobot`] (LeRobot datasets, written by LeRobot itself
//! in `.venv-lerobot`). `dexlfd dataset export|import --format minari|lerobot` calls these.

pub mod lerobot;
pub mod minari;
