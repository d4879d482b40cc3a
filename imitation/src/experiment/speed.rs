//! Training speed as the Stable-Baselines3 comparison measures it (`dexlfd bench train`,
//! BENCHMARKS.md): end-to-end env steps/s over a few cycles, then gradient updates/s alone,
//! with gemm's matrix product as the anchor measured in the same process.

use std::time::Instant;

use serde::Serialize;

use crate::{Envs, TrainConfig, TrainError, TrainState};

/// What [`train_speed`] measured (the JSON of `dexlfd bench train`).
#[derive(Debug, Clone, Serialize)]
pub struct TrainBench {
    pub task: String,
    /// The task's configuration (`null`: its defaults).
    pub task_config: serde_json::Value,
    pub hidden: Vec<usize>,
    pub batch_size: usize,
    pub replay_k: usize,
    pub updates: usize,
    /// Threads of the fused engine's passes ([`crate::nn::fused::set_threads`]).
    pub threads: usize,
    pub updates_per_sec: f64,
    pub env_steps: usize,
    pub end_to_end_steps_per_sec: f64,
    /// The share of the end-to-end time the updates take, at `updates_per_sec`; the rest is
    /// collection (env steps, the policy's forward passes), HER sampling and the test
    /// episode. Overlapping collection with the updates on a second core could speed the
    /// end-to-end rate up by at most `1 / max(share, 1 - share)`.
    pub update_share: f64,
    /// The backend's 256 x 256 x 256 f32 matrix product alone.
    pub matmul_256_gflops: f64,
    /// Matrix-product work of one update (both networks' forward and backward passes and the
    /// target networks' forward passes), GFLOP.
    pub gflop_per_update: f64,
    /// `updates_per_sec * gflop_per_update`: the update's rate of useful work.
    pub update_gflops: f64,
    /// The updates/s at which the update's products would run at `matmul_256_gflops`.
    pub ceiling_updates_per_sec: f64,
}

/// Multiply-add work (`2 rows d_in d_out` per layer) of one DDPG update: the target actor and
/// critic forward; the critic's forward, weight gradients and input gradients (none for the
/// first layer); the actor's forward, the critic's forward and input gradients back to the
/// actions, and the actor's weight and input gradients (none for its first layer).
pub fn update_flops(sizes_actor: &[usize], sizes_critic: &[usize], rows: usize) -> f64 {
    let f = |s: &[usize]| s.windows(2).map(|w| (w[0] * w[1]) as f64).sum::<f64>();
    let first = |s: &[usize]| (s[0] * s[1]) as f64;
    let (a, c) = (f(sizes_actor), f(sizes_critic));
    let fwd = a + c + c + a + c;
    let weight_grads = c + a;
    let input_grads = (c - first(sizes_critic)) + c + (a - first(sizes_actor));
    2.0 * rows as f64 * (fwd + weight_grads + input_grads)
}

/// What [`train_speed`] runs.
#[derive(Debug, Clone)]
pub struct SpeedRun {
    pub task: String,
    /// The task's configuration as [`dexlfd_sim::make`] takes it (`null`: its defaults).
    pub task_config: serde_json::Value,
    /// Cycles of the end-to-end part.
    pub cycles: usize,
    /// Updates of the updates/s part.
    pub updates: usize,
    pub hidden: Vec<usize>,
    pub batch: usize,
    /// Threads of the fused engine's passes.
    pub threads: usize,
}

/// DDPG + HER as the SB3 comparison runs it: one environment, networks 3 x 256 (or `hidden`),
/// batch 256 (or `batch`; the thesis's is 5120), k = 4, 2 episodes then 40 updates per cycle;
/// the fused engine's passes on `threads` threads.
pub fn train_speed(run: &SpeedRun) -> Result<TrainBench, TrainError> {
    let SpeedRun {
        ref task,
        ref task_config,
        cycles,
        updates,
        ref hidden,
        batch,
        threads,
    } = *run;
    crate::nn::fused::set_threads(threads);
    let mut envs = Envs::Local(vec![dexlfd_sim::make(task, task_config)?]);
    let mut config = TrainConfig {
        epochs: 1,
        cycles: cycles.max(1),
        episodes_per_cycle: 2,
        batches_per_cycle: 40,
        // No test episodes: the Stable-Baselines3 side runs none.
        test_episodes: 0,
        ..Default::default()
    };
    config.ddpg.hidden = hidden.to_vec();
    config.ddpg.batch_size = batch;
    config.ddpg.replay_k = 4;
    let spec = envs.spec()?;
    let mut state = TrainState::new(config.clone(), spec.clone(), Vec::new())?;
    // End to end: collection, normaliser updates, HER sampling, updates, target updates.
    let m = state.run_epoch(&mut envs, &mut |_, _| {})?;
    let t = Instant::now();
    state.train_batches(updates);
    let secs = t.elapsed().as_secs_f64();
    let x = spec.observation_dim + spec.goal_dim;
    let (ad, sizes) = (spec.action_dim, crate::agent::layer_sizes);
    let gflop = update_flops(&sizes(x, hidden, ad), &sizes(x + ad, hidden, 1), batch) / 1e9;
    let matmul = crate::nn::nets::matmul_gflops(256);
    let updates_per_sec = updates as f64 / secs;
    let update_share = (m.updates as f64 / updates_per_sec / m.wall_secs).min(1.0);
    Ok(TrainBench {
        task: task.clone(),
        task_config: task_config.clone(),
        hidden: config.ddpg.hidden.clone(),
        batch_size: batch,
        replay_k: 4,
        updates,
        threads: crate::nn::fused::threads(),
        updates_per_sec,
        env_steps: m.env_steps,
        end_to_end_steps_per_sec: m.env_steps as f64 / m.wall_secs,
        update_share,
        matmul_256_gflops: matmul,
        gflop_per_update: gflop,
        update_gflops: updates_per_sec * gflop,
        ceiling_updates_per_sec: matmul / gflop,
    })
}
