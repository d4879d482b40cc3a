//! Training speed as the Stable-Baselines3 comparison measures it (`dexlfd bench train`,
//! BENCHMARKS.md): end-to-end env steps/s over a few cycles, then gradient updates/s alone,
//! with the backend's matrix product as the anchor measured in the same process.

use std::time::Instant;

use serde::Serialize;

use crate::{Envs, TrainConfig, TrainError, TrainState};

/// What [`train_speed`] measured (the JSON of `dexlfd bench train`).
#[derive(Debug, Clone, Serialize)]
pub struct TrainBench {
    pub task: String,
    pub hidden: Vec<usize>,
    pub batch_size: usize,
    pub replay_k: usize,
    pub updates: usize,
    pub updates_per_sec: f64,
    pub env_steps: usize,
    pub end_to_end_steps_per_sec: f64,
    /// The backend's 256 x 256 x 256 f32 matrix product alone.
    pub matmul_256_gflops: f64,
}

/// DDPG + HER as the SB3 comparison runs it: one environment, networks 3 x 256, batch 256,
/// k = 4, 2 episodes then 40 updates per cycle; one thread.
pub fn train_speed(task: &str, cycles: usize, updates: usize) -> Result<TrainBench, TrainError> {
    let mut envs = Envs::Local(vec![dexlfd_sim::make(task, &serde_json::Value::Null)?]);
    let mut config = TrainConfig {
        epochs: 1,
        cycles: cycles.max(1),
        episodes_per_cycle: 2,
        batches_per_cycle: 40,
        test_episodes: 1,
        ..Default::default()
    };
    config.ddpg.hidden = vec![256, 256, 256];
    config.ddpg.batch_size = 256;
    config.ddpg.replay_k = 4;
    let mut state = TrainState::new(config.clone(), envs.spec()?, Vec::new())?;
    // End to end: collection, normaliser updates, HER sampling, updates, target updates (and
    // one test episode, counted in the time but not in the steps).
    let m = state.run_epoch(&mut envs, &mut |_, _| {})?;
    let t = Instant::now();
    state.train_batches(updates);
    let secs = t.elapsed().as_secs_f64();
    Ok(TrainBench {
        task: task.into(),
        hidden: config.ddpg.hidden.clone(),
        batch_size: 256,
        replay_k: 4,
        updates,
        updates_per_sec: updates as f64 / secs,
        env_steps: m.env_steps,
        end_to_end_steps_per_sec: m.env_steps as f64 / m.wall_secs,
        matmul_256_gflops: crate::nets::matmul_gflops(256),
    })
}
