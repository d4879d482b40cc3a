//! The point-push study's task and settings, read from its own files under
//! `experiments/point-push/`, so that the tests that check its findings run what it ran.

#![allow(dead_code)]

use std::path::PathBuf;

use dexlfd_imitation::experiment::sweep::SweepFile;
use dexlfd_imitation::{trainer::run_dir, Envs, TrainConfig};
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
    run_dir::parse_train_config(&study_file(file)).unwrap()
}

/// The small point-reach run of the parts and chapter 3 tests: seed 1, 10 cycles of 4
/// episodes and 40 updates, 20 test episodes, 2 x 64 networks, batch 128.
pub fn point_reach_config(epochs: usize) -> TrainConfig {
    let mut c = TrainConfig {
        seed: 1,
        epochs,
        cycles: 10,
        episodes_per_cycle: 4,
        batches_per_cycle: 40,
        test_episodes: 20,
        ..Default::default()
    };
    c.set_networks(&[64, 64], 128);
    c
}

/// Two in-process point-reach environments.
pub fn point_reach_envs() -> Envs {
    Envs::Local(
        (0..2)
            .map(|_| dexlfd_sim::make("point-reach", &serde_json::Value::Null).unwrap())
            .collect(),
    )
}
