//! `dexlfd rollout` and `dexlfd eval`: a trained policy's episodes recorded as demonstrations
//! or as an evaluation (the work itself is in `dexlfd_imitation::experiment::rollout`).

use std::path::PathBuf;

use anyhow::bail;
use clap::Args;
use dexlfd_imitation::experiment::rollout::{self, RolloutOptions};

use super::Bar;

#[derive(Debug, Args)]
pub struct RolloutArgs {
    /// A run directory (its policy.json and config.toml).
    #[arg(long)]
    policy: PathBuf,
    /// Successful episodes to record.
    #[arg(long, default_value_t = 100)]
    episodes: usize,
    /// Gaussian action noise, as a fraction of the action range (sub-optimal demos).
    #[arg(long, default_value_t = 0.0)]
    noise: f64,
    /// Probability of a uniformly random action at each step (sub-optimal demos).
    #[arg(long, default_value_t = 0.0)]
    random_eps: f64,
    /// Give up after this many episodes in all (default 20 x --episodes).
    #[arg(long)]
    max_attempts: Option<usize>,
    /// First environment seed (episodes use seed, seed + 1, ...).
    #[arg(long, default_value_t = 1_000_000)]
    seed: u64,
    /// Environment worker processes (0: in process).
    #[arg(long, default_value_t = 0)]
    workers: usize,
    /// Dataset directory (created, or appended to when it holds the same task).
    #[arg(long)]
    out: PathBuf,
    /// Also record the environment's own camera frames (320 x 240 JPEG, shown in rerun beside
    /// the 3D view; gym: tasks, rendered headless with EGL).
    #[arg(long)]
    render: bool,
}

pub fn rollout(a: RolloutArgs) -> anyhow::Result<()> {
    let o = RolloutOptions {
        episodes: a.episodes,
        noise: a.noise,
        random_eps: a.random_eps,
        max_attempts: a.max_attempts.unwrap_or(20 * a.episodes.max(1)),
        seed: a.seed,
        workers: a.workers,
        render: a.render,
    };
    let s = rollout::rollout(&a.policy, &a.out, &o, &mut Bar::new())?;
    println!(
        "{}: {} successful episodes of {} tried ({:.0}% success; noise {}, random_eps {}); the dataset has {} episodes",
        a.out.display(),
        s.kept,
        s.tried,
        100.0 * s.kept as f64 / s.tried.max(1) as f64,
        a.noise,
        a.random_eps,
        s.dataset_episodes
    );
    if s.kept < a.episodes {
        bail!("only {} of {} successful episodes in {} tries (the recorded ones are kept); train longer or lower the noise", s.kept, a.episodes, s.tried);
    }
    Ok(())
}

#[derive(Debug, Args)]
pub struct EvalArgs {
    /// A run directory of `dexlfd train`.
    run: PathBuf,
    /// Test episodes to record (the run's own test seeds first).
    #[arg(long, default_value_t = 20)]
    episodes: usize,
    /// The dataset to write (default RUN/eval).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Environment worker processes (0: in process).
    #[arg(long, default_value_t = 0)]
    workers: usize,
    /// Also record the environment's own camera frames (320 x 240 JPEG, shown in rerun beside
    /// the 3D view; gym: tasks, rendered headless with EGL).
    #[arg(long)]
    render: bool,
}

pub fn eval(a: EvalArgs) -> anyhow::Result<()> {
    let out = a.out.clone().unwrap_or_else(|| a.run.join("eval"));
    let s = rollout::evaluate(
        &a.run,
        &out,
        a.episodes,
        a.workers,
        a.render,
        &mut Bar::new(),
    )?;
    println!(
        "{}: {} test episodes of {}, {} successful ({:.0}%); view them with `dexlfd view {}`",
        out.display(),
        s.episodes,
        a.run.display(),
        s.successes,
        100.0 * s.successes as f64 / s.episodes.max(1) as f64,
        out.display()
    );
    Ok(())
}
