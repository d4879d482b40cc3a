//! `dexlfd env`: check, render and serve environments.

use std::path::PathBuf;

use anyhow::Context as _;
use clap::{Args, Subcommand};
use dexlfd_sim::{make, TASKS};

use super::env_output::{save_rgb_png, side_by_side};

#[derive(Debug, Args)]
pub struct EnvArgs {
    #[command(subcommand)]
    command: EnvCommand,
}

#[derive(Debug, Subcommand)]
enum EnvCommand {
    /// Runs random and zero actions: steps/s, determinism (same seed -> same trajectory) and
    /// spec sanity; on object tasks also how many objects stay under the thesis's exploration
    /// noise, the hindsight successes it leaves, and holding-still success, beside a reference
    /// task (for the Shadow block tasks Gymnasium-Robotics' MuJoCo block task).
    Check {
        #[arg(long)]
        task: String,
        /// Episodes of each kind: random actions, zero action (holding still), exploration
        /// noise (the thesis's comparisons use 20).
        #[arg(long, default_value_t = 2)]
        episodes: usize,
        /// Checks this task as well and prints its numbers beside the first's ("none": no
        /// reference; default for the Shadow block tasks: gym:HandManipulateBlockRotateZ-v1).
        #[arg(long)]
        beside: Option<String>,
        /// Task configuration as JSON (fields of the task's config; defaults otherwise).
        #[arg(long)]
        config: Option<String>,
        /// JSON: {task, steps_per_sec, deterministic, spec, checks, success_rate_random, success_rate_zero, episodes, objects_kept_exploring, relabel_success_exploring}, and {"beside": the same for the reference task} when there is one.
        #[arg(long)]
        json: bool,
    },
    /// Saves an offscreen image of the task after a reset (PyBullet tasks).
    Render {
        #[arg(long)]
        task: String,
        #[arg(long)]
        out: PathBuf,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        #[arg(long, default_value_t = 640)]
        width: usize,
        #[arg(long, default_value_t = 480)]
        height: usize,
    },
    /// Serves one environment over stdin/stdout for a worker pool (started by dexlfd itself).
    #[command(hide = true)]
    Worker,
    /// Lists the task names.
    List,
}

pub fn config_value(config: Option<&str>) -> anyhow::Result<serde_json::Value> {
    match config {
        None => Ok(serde_json::Value::Null),
        Some(t) => serde_json::from_str(t).with_context(|| format!("--config is not JSON: {t}")),
    }
}

pub fn run(args: EnvArgs) -> anyhow::Result<()> {
    match args.command {
        EnvCommand::List => {
            for t in TASKS {
                println!("{t}");
            }
        }
        EnvCommand::Worker => std::process::exit(dexlfd_sim::worker::serve_stdio()),
        EnvCommand::Render {
            task,
            out,
            seed,
            width,
            height,
        } => {
            let mut env = make(&task, &serde_json::Value::Null)?;
            env.reset(seed)?;
            let img = env.render(width, height)?;
            save_rgb_png(&out, img.width, img.height, &img.rgb)?;
            println!("{} {}x{} -> {}", task, width, height, out.display());
        }
        EnvCommand::Check {
            task,
            episodes,
            beside,
            config,
            json,
        } => {
            let cfg = config_value(config.as_deref())?;
            let mut env = make(&task, &cfg)?;
            let c = dexlfd_sim::check_env(env.as_mut(), episodes)?;
            drop(env);
            let beside = match beside.as_deref() {
                Some("none") => None,
                Some(t) => Some(t.to_string()),
                None => matches!(
                    dexlfd_sim::registry::shadow_task(&task),
                    Some(dexlfd_sim::shadow::ShadowTask::BlockRotate(_))
                )
                .then(|| REFERENCE_BLOCK_TASK.to_string()),
            };
            let reference = match &beside {
                Some(t) => {
                    let mut env = make(t, &serde_json::Value::Null)
                        .with_context(|| format!("--beside {t}"))?;
                    Some(dexlfd_sim::check_env(env.as_mut(), episodes)?)
                }
                None => None,
            };
            let n = episodes.max(1) * c.spec.horizon;
            let ok = c.ok();
            if json {
                let mut v = serde_json::to_value(&c)?;
                if let Some(r) = &reference {
                    v["beside"] = serde_json::to_value(r)?;
                }
                println!("{}", serde_json::to_string_pretty(&v)?);
            } else {
                println!(
                    "{task}: {:.0} steps/s over {n} random-action steps",
                    c.steps_per_sec
                );
                println!(
                    "  spec: observation {}, action {}, goal {}, horizon {}, dt {} s, {:?} < {}",
                    c.spec.observation_dim,
                    c.spec.action_dim,
                    c.spec.goal_dim,
                    c.spec.horizon,
                    c.spec.dt_secs,
                    c.spec.goal_distance,
                    c.spec.success_threshold
                );
                println!(
                    "  deterministic (same seed, same trajectory): {}",
                    c.deterministic
                );
                for (name, v) in &c.checks {
                    println!("  {name}: {}", if *v { "ok" } else { "FAILED" });
                }
                println!(
                    "  final-step success: random actions {:.0}%, zero action {:.0}%",
                    100.0 * c.success_rate_random,
                    100.0 * c.success_rate_zero
                );
                println!(
                    "  hindsight relabelling under exploration noise: {:.1}% of step pairs succeed",
                    100.0 * c.relabel_success_exploring
                );
                print!("{}", side_by_side(&c, reference.as_ref()));
            }
            if !ok {
                anyhow::bail!(
                    "{task}: the environment check failed: {}",
                    c.failed().join(", ")
                );
            }
        }
    }
    Ok(())
}

/// The reference for the Shadow block tasks' check: Gymnasium-Robotics' MuJoCo block task.
const REFERENCE_BLOCK_TASK: &str = "gym:HandManipulateBlockRotateZ-v1";
