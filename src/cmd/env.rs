//! `dexlfd env`: check, render and serve environments.

use std::path::PathBuf;

use anyhow::Context as _;
use clap::{Args, Subcommand};
use dexlfd_sim::{make, TASKS};

#[derive(Debug, Args)]
pub struct EnvArgs {
    #[command(subcommand)]
    command: EnvCommand,
}

#[derive(Debug, Subcommand)]
enum EnvCommand {
    /// Runs random and zero actions: steps/s, determinism (same seed -> same trajectory) and
    /// spec sanity.
    Check {
        #[arg(long)]
        task: String,
        /// Random-action episodes.
        #[arg(long, default_value_t = 2)]
        episodes: usize,
        /// Task configuration as JSON (fields of the task's config; defaults otherwise).
        #[arg(long)]
        config: Option<String>,
        /// JSON: {task, steps_per_sec, deterministic, spec, checks, success_rate_random, success_rate_zero, relabel_success_exploring}.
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
            config,
            json,
        } => {
            let cfg = config_value(config.as_deref())?;
            let mut env = make(&task, &cfg)?;
            let c = dexlfd_sim::check_env(env.as_mut(), episodes)?;
            let n = episodes.max(1) * c.spec.horizon;
            let ok = c.ok();
            if json {
                println!("{}", serde_json::to_string_pretty(&c)?);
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

/// An RGB image (8 bits per channel, row-major) as a PNG file.
fn save_rgb_png(
    path: &std::path::Path,
    width: usize,
    height: usize,
    rgb: &[u8],
) -> anyhow::Result<()> {
    use anyhow::Context as _;
    let f = std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut e = png::Encoder::new(std::io::BufWriter::new(f), width as u32, height as u32);
    e.set_color(png::ColorType::Rgb);
    e.set_depth(png::BitDepth::Eight);
    let mut w = e
        .write_header()
        .with_context(|| format!("writing {}", path.display()))?;
    w.write_image_data(rgb)
        .with_context(|| format!("writing {}", path.display()))
}
