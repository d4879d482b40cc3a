//! `dexlfd env`: check, render and serve environments.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context as _;
use clap::{Args, Subcommand};
use dexlfd_sim::{make, GoalEnv, TASKS};
use rand::{Rng, SeedableRng};
use serde::Serialize;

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
        /// JSON: {task, steps_per_sec, deterministic, spec, checks, success_rate_random, success_rate_zero}.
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

#[derive(Serialize)]
struct Check {
    task: String,
    steps_per_sec: f64,
    deterministic: bool,
    spec: dexlfd_sim::EnvSpec,
    checks: Vec<(String, bool)>,
    success_rate_random: f64,
    success_rate_zero: f64,
}

pub fn config_value(config: Option<&str>) -> anyhow::Result<serde_json::Value> {
    match config {
        None => Ok(serde_json::Value::Null),
        Some(t) => serde_json::from_str(t).with_context(|| format!("--config is not JSON: {t}")),
    }
}

fn episode(
    env: &mut dyn GoalEnv,
    seed: u64,
    zero: bool,
) -> anyhow::Result<(Vec<dexlfd_sim::Step>, dexlfd_sim::Obs)> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed.wrapping_mul(31) + 7);
    let obs = env.reset(seed)?;
    let (dim, max) = (env.spec().action_dim, env.spec().max_action);
    let mut steps = Vec::new();
    for _ in 0..env.spec().horizon {
        let a: Vec<f64> = (0..dim)
            .map(|_| {
                if zero {
                    0.0
                } else {
                    rng.random_range(-max..=max)
                }
            })
            .collect();
        steps.push(env.step(&a)?);
    }
    Ok((steps, obs))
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
            let spec = env.spec().clone();
            let mut checks: Vec<(String, bool)> = Vec::new();
            let t0 = Instant::now();
            let mut n = 0usize;
            let mut succ = 0usize;
            let mut first: Option<Vec<dexlfd_sim::Step>> = None;
            for e in 0..episodes.max(1) {
                let (steps, obs) = episode(env.as_mut(), e as u64, false)?;
                n += steps.len();
                succ += steps
                    .last()
                    .map(|s| s.info.is_success as usize)
                    .unwrap_or(0);
                if e == 0 {
                    checks.push((
                        "observation_dim".into(),
                        obs.observation.len() == spec.observation_dim,
                    ));
                    checks.push((
                        "goal_dim".into(),
                        obs.achieved_goal.len() == spec.goal_dim
                            && obs.desired_goal.len() == spec.goal_dim,
                    ));
                    checks.push((
                        "rewards_are_compute_reward".into(),
                        steps.iter().all(|s| {
                            s.reward
                                == env.compute_reward(&s.obs.achieved_goal, &s.obs.desired_goal)
                        }),
                    ));
                    checks.push((
                        "sparse_rewards".into(),
                        steps.iter().all(|s| s.reward == 0.0 || s.reward == -1.0),
                    ));
                    checks.push((
                        "truncated_at_horizon".into(),
                        steps.len() == spec.horizon
                            && steps.last().is_some_and(|s| s.info.truncated),
                    ));
                    checks.push((
                        "finite_observations".into(),
                        steps
                            .iter()
                            .all(|s| s.obs.observation.iter().all(|v| v.is_finite())),
                    ));
                    first = Some(steps);
                }
            }
            let rate = n as f64 / t0.elapsed().as_secs_f64();
            let (again, _) = episode(env.as_mut(), 0, false)?;
            let deterministic = first.as_ref() == Some(&again);
            let (zero, _) = episode(env.as_mut(), 100, true)?;
            let zero_success = zero
                .last()
                .map(|s| s.info.is_success as usize as f64)
                .unwrap_or(0.0);
            let c = Check {
                task: task.clone(),
                steps_per_sec: rate,
                deterministic,
                spec,
                checks,
                success_rate_random: succ as f64 / episodes.max(1) as f64,
                success_rate_zero: zero_success,
            };
            let ok = c.deterministic && c.checks.iter().all(|(_, v)| *v);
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
            }
            if !ok {
                anyhow::bail!("{task}: the environment check failed");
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
