//! `dexlfd expert`: scripted demonstrations (`dexlfd_imitation::experiment::expert`).

use std::path::PathBuf;

use anyhow::bail;
use clap::Args;
use dexlfd_imitation::experiment::expert;
use dexlfd_imitation::experiment::train::task_config_value;

#[derive(Debug, Args)]
pub struct ExpertArgs {
    /// The task: point-push, or gym:FetchPush-v4 (optimal and coverage demos).
    #[arg(long, default_value = "point-push")]
    task: String,
    /// optimal; suboptimal (a random action half of the time); coverage (optimal on the easiest
    /// 30% of initial-goal distances); teleop (coverage's goals, slow, noisy and wandering).
    /// FetchPush: optimal or coverage.
    #[arg(long, default_value = "optimal")]
    quality: String,
    /// Successful episodes to record.
    #[arg(long, default_value_t = 50)]
    episodes: usize,
    /// Task configuration as JSON.
    #[arg(long)]
    task_config: Option<String>,
    /// First environment seed.
    #[arg(long, default_value_t = 1_000_000)]
    seed: u64,
    #[arg(long)]
    out: PathBuf,
}

pub fn expert(a: ExpertArgs) -> anyhow::Result<()> {
    let quality: expert::Quality = a.quality.parse().map_err(anyhow::Error::msg)?;
    let config = task_config_value(a.task_config.as_deref().unwrap_or(""))?;
    let bar = super::progress(a.episodes as u64, "episodes");
    let r = expert::record_expert(
        &a.out,
        &a.task,
        a.episodes,
        quality,
        &config,
        a.seed,
        &mut || bar.inc(1),
    )?;
    bar.finish_and_clear();
    println!(
        "{}: {} scripted {} episodes (mean return {:.1}); the dataset has {} episodes",
        a.out.display(),
        r.episodes,
        a.quality,
        r.mean_return,
        r.dataset_episodes
    );
    if r.episodes < a.episodes {
        bail!(
            "the expert succeeded in only {} of {} episodes",
            r.episodes,
            a.episodes
        );
    }
    Ok(())
}
