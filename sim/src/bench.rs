//! Environment speed (`dexlfd bench env`): zero-action steps/s in process, against a plain
//! Python loop over the same scene (Shadow and gym tasks; for gym tasks also over the env as
//! gymnasium-robotics ships it), and through 1 and 2 worker processes.

use std::time::Instant;

use serde::Serialize;

use crate::env::{GoalEnv, SimError};

/// What [`env_speed`] measured (`dexlfd bench env`).
#[derive(Debug, Clone, Serialize)]
pub struct EnvSpeed {
    pub task: String,
    pub steps: usize,
    pub dexlfd_steps_per_sec: f64,
    pub python_loop_steps_per_sec: Option<f64>,
    pub overhead_pct: Option<f64>,
    /// `gym:` tasks: a plain Python loop over the env as gymnasium-robotics ships it (its own
    /// joint reads, [`crate::gym::GymConfig::stock_joint_reads`]), the env other tools step;
    /// the loop above runs dexlfd's env, with the indexed joint reads.
    pub stock_python_loop_steps_per_sec: Option<f64>,
    pub workers_1_steps_per_sec: f64,
    pub workers_2_steps_per_sec: f64,
    pub speedup_2_workers: f64,
}

/// Zero-action steps/s of an env, resetting at the horizon.
pub fn env_rate(env: &mut dyn GoalEnv, steps: usize) -> Result<f64, SimError> {
    env.reset(0)?;
    let a = vec![0.0; env.spec().action_dim];
    let t0 = Instant::now();
    let mut t = 0;
    for _ in 0..steps {
        if t == env.spec().horizon {
            env.reset(0)?;
            t = 0;
        }
        env.step(&a)?;
        t += 1;
    }
    Ok(steps as f64 / t0.elapsed().as_secs_f64())
}

/// Untimed rounds before a pool's rate is measured.
const WARMUP_ROUNDS: usize = 100;

/// Zero-action steps/s through a pool of `workers` worker processes (after
/// [`WARMUP_ROUNDS`] untimed rounds).
pub fn pool_rate(task: &str, workers: usize, steps: usize) -> Result<f64, SimError> {
    let cmd = crate::worker::WorkerCommand::locate()?;
    let mut pool = crate::worker::WorkerPool::spawn(cmd, task, &serde_json::Value::Null, workers)?;
    let seeds: Vec<u64> = (0..workers as u64).collect();
    pool.reset(&seeds)?;
    let a = vec![vec![0.0; pool.spec().action_dim]; workers];
    let horizon = pool.spec().horizon;
    let rounds = steps / workers;
    let mut t = 0;
    let mut run = |pool: &mut crate::worker::WorkerPool, n: usize| -> Result<(), SimError> {
        for _ in 0..n {
            if t == horizon {
                pool.reset(&seeds)?;
                t = 0;
            }
            pool.step(&a)?;
            t += 1;
        }
        Ok(())
    };
    // Fresh worker processes start slow (their interpreter's and the physics engine's first
    // steps); the in-process env they are compared with is warm from the measurements before
    // it. Untimed warm-up steps first, as a training run's workers are warm for all but its
    // first seconds.
    run(&mut pool, WARMUP_ROUNDS)?;
    let t0 = Instant::now();
    run(&mut pool, rounds)?;
    Ok((rounds * workers) as f64 / t0.elapsed().as_secs_f64())
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Each rate is the median of three measurements, the in-process and plain-Python ones
/// interleaved so that a slow moment of the machine does not favour either.
pub fn env_speed(task: &str, steps: usize) -> Result<EnvSpeed, SimError> {
    let (mut d, mut p, mut stock) = (Vec::new(), Vec::new(), Vec::new());
    if let Some(t) = crate::registry::shadow_task(task) {
        let mut env = crate::shadow::ShadowEnv::new(t, Default::default())?;
        for _ in 0..3 {
            p.push(env.python_loop_rate(steps)?);
            d.push(env_rate(&mut env, steps)?);
        }
    } else if let Some(id) = task.strip_prefix("gym:") {
        let mut env = crate::gym::GymEnv::new(id)?;
        let stock_config = crate::gym::GymConfig {
            stock_joint_reads: true,
        };
        let mut stock_env = crate::gym::GymEnv::with_config(id, &stock_config)?;
        for _ in 0..3 {
            stock.push(stock_env.python_loop_rate(steps)?);
            p.push(env.python_loop_rate(steps)?);
            d.push(env_rate(&mut env, steps)?);
        }
    } else {
        let mut env = crate::make(task, &serde_json::Value::Null)?;
        for _ in 0..3 {
            d.push(env_rate(env.as_mut(), steps)?);
        }
    }
    let (mut w1, mut w2) = (Vec::new(), Vec::new());
    for _ in 0..3 {
        w1.push(pool_rate(task, 1, steps)?);
        w2.push(pool_rate(task, 2, steps)?);
    }
    let (dexlfd, w1, w2) = (median(d), median(w1), median(w2));
    let python = (!p.is_empty()).then(|| median(p));
    let stock = (!stock.is_empty()).then(|| median(stock));
    Ok(EnvSpeed {
        task: task.into(),
        steps,
        dexlfd_steps_per_sec: dexlfd,
        python_loop_steps_per_sec: python,
        overhead_pct: python.map(|p| 100.0 * (p / dexlfd - 1.0)),
        stock_python_loop_steps_per_sec: stock,
        workers_1_steps_per_sec: w1,
        workers_2_steps_per_sec: w2,
        speedup_2_workers: w2 / w1,
    })
}
