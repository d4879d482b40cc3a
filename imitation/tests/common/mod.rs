//! The point-push study's task and settings, read from its own files under
//! `experiments/point-push/`, so that the tests that check its findings run what it ran.

#![allow(dead_code)]

use std::path::PathBuf;

use dexlfd_imitation::experiment::sweep::SweepFile;
use dexlfd_imitation::{run, TrainConfig};
use dexlfd_sim::point::PointConfig;

fn study_file(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../experiments/point-push")
        .join(name)
}

/// The study's point-push configuration (its sweep file's `[task_config]`).
pub fn study_task() -> PointConfig {
    let sweep = SweepFile::read(&study_file("rl-demos.toml")).unwrap();
    serde_json::from_str(&sweep.task_config["point-push"]).unwrap()
}

/// One of the study's training settings files (`train.toml`, `train-teleop.toml`).
pub fn study_config(file: &str) -> TrainConfig {
    run::parse_train_config(&study_file(file)).unwrap()
}
