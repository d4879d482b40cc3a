//! `dexlfd train`, `dexlfd rollout` and `dexlfd expert`: learning runs, recording a policy's
//! episodes as demonstrations, and scripted demonstrations.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context as _};
use clap::Args;
use dexlfd_imitation::demos::{load_demos, DemoWriter};
use dexlfd_imitation::run::{self, RunConfig};
use dexlfd_imitation::{expert, Envs, EpochMetrics, Method, TrainConfig, TrainState};
use dexlfd_sim::{make, worker::WorkerCommand, worker::WorkerPool};

#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Task (see `dexlfd env list`), e.g. point-push, shadow-block-rotate-xyz, gym:FetchPush-v4.
    #[arg(long, required_unless_present = "resume")]
    task: Option<String>,
    /// her, ddpgfd, goal-gail or goal-sgail.
    #[arg(long, default_value = "her")]
    method: String,
    /// Demonstration dataset (required by ddpgfd, goal-gail, goal-sgail).
    #[arg(long)]
    demos: Option<PathBuf>,
    #[arg(long)]
    seed: Option<u64>,
    /// Epochs in total (with --resume: extend the run to this many).
    #[arg(long)]
    epochs: Option<usize>,
    /// TOML with fields of the training configuration (cycles, episodes_per_cycle, ...,
    /// [her.ddpg], [goal_gail], ...); flags given on the command line win.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Task configuration as JSON (fields of the task's config).
    #[arg(long)]
    task_config: Option<String>,
    /// Environment worker processes (0: one environment in this process).
    #[arg(long, default_value_t = 0)]
    workers: usize,
    /// Run directory (default runs/<task>-<method>-s<seed>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Continue the run in --out from its last checkpoint.
    #[arg(long)]
    resume: bool,
    /// The name `dexlfd compare` groups this run under (default: the method's name).
    #[arg(long)]
    label: Option<String>,
}

/// The environments of a run.
fn make_envs(task: &str, config: &serde_json::Value, workers: usize) -> anyhow::Result<Envs> {
    if workers == 0 {
        return Ok(Envs::Local(vec![make(task, config)?]));
    }
    let cmd = WorkerCommand::locate()?;
    Ok(Envs::Workers(Box::new(WorkerPool::spawn(
        cmd, task, config, workers,
    )?)))
}

fn task_config_value(text: &str) -> anyhow::Result<serde_json::Value> {
    if text.trim().is_empty() {
        return Ok(serde_json::Value::Null);
    }
    serde_json::from_str(text).with_context(|| format!("task configuration is not JSON: {text}"))
}

pub fn train(a: TrainArgs) -> anyhow::Result<()> {
    let method: Method = a.method.parse().map_err(anyhow::Error::msg)?;
    let (dir, mut state, cfg, mut envs) = if a.resume {
        let dir = a
            .out
            .clone()
            .context("--resume needs --out RUN (the run to continue)")?;
        let mut cfg = run::read_config(&dir)?;
        if let Some(t) = &a.task {
            if *t != cfg.task {
                bail!("{} is a run on '{}', not '{t}'", dir.display(), cfg.task);
            }
        }
        let mut state = run::load_checkpoint(&dir)
            .with_context(|| format!("{}: no complete checkpoint to resume from", dir.display()))?;
        if let Some(n) = a.epochs {
            state.config.epochs = n;
            cfg.train.epochs = n;
            run::write_config(&dir, &cfg)?;
        }
        // Rows written after the checkpoint (a run killed between the two) are dropped.
        run::rewrite_metrics(&dir, &state.history)?;
        let envs = make_envs(
            &cfg.task,
            &task_config_value(&cfg.task_config)?,
            a.workers.max(cfg.workers),
        )?;
        (dir, state, cfg, envs)
    } else {
        let task = a.task.clone().context("--task is required")?;
        let mut train = match &a.config {
            Some(p) => run::parse_train_config(p)?,
            None => TrainConfig::default(),
        };
        train.method = method;
        if let Some(s) = a.seed {
            train.seed = s;
        }
        if let Some(n) = a.epochs {
            train.epochs = n;
        }
        train.validate().map_err(anyhow::Error::msg)?;
        let dir = a.out.clone().unwrap_or_else(|| {
            PathBuf::from("runs").join(format!(
                "{}-{}-s{}",
                task.replace([':', '/'], "_"),
                method.name(),
                train.seed
            ))
        });
        let cfg = RunConfig {
            task: task.clone(),
            task_config: a.task_config.clone().unwrap_or_default(),
            demos: a.demos.clone(),
            workers: a.workers,
            label: a.label.clone(),
            train,
        };
        if dir.join("config.toml").exists() {
            bail!(
                "{} already holds a run; pass --resume to continue it, or choose another --out",
                dir.display()
            );
        }
        let envs = make_envs(
            &cfg.task,
            &task_config_value(&cfg.task_config)?,
            cfg.workers,
        )?;
        let spec = envs.spec();
        let demos = match (&a.demos, method.needs_demos()) {
            (Some(d), true) => {
                let demos = load_demos(d, &spec)?;
                eprintln!(
                    "demos: {} successful episodes from {}{}",
                    demos.episodes.len(),
                    d.display(),
                    if demos.unsuccessful > 0 {
                        format!(" ({} unsuccessful left out)", demos.unsuccessful)
                    } else {
                        String::new()
                    }
                );
                demos.episodes
            }
            (None, true) => bail!("--method {} needs --demos DIR (a demonstration dataset: dexlfd expert, dexlfd rollout or a teleop recording)", method.name()),
            (Some(_), false) => {
                eprintln!("note: --method her does not use demonstrations; --demos is ignored");
                Vec::new()
            }
            (None, false) => Vec::new(),
        };
        let state = TrainState::new(cfg.train.clone(), spec, demos)?;
        run::create(&dir, &cfg)?;
        (dir, state, cfg, envs)
    };
    if envs.spec() != state.spec {
        bail!("the task's spec changed since the run started (dimensions, horizon or goal rule); start a new run");
    }
    let (epochs, cycles) = (state.config.epochs, state.config.cycles);
    if state.epoch >= epochs {
        eprintln!(
            "{}: already trained {} of {} epochs (pass --epochs N to extend)",
            dir.display(),
            state.epoch,
            epochs
        );
        return Ok(());
    }
    eprintln!(
        "training {} on {} (seed {}): {} epochs x {} cycles x {} episodes, {} batches of {} per cycle -> {}",
        state.config.method.name(),
        cfg.task,
        state.config.seed,
        epochs,
        cycles,
        state.config.episodes_per_cycle,
        state.config.batches_per_cycle,
        state.agent.params.batch_size,
        dir.display()
    );
    let bar = super::progress((epochs * cycles) as u64, "cycles");
    bar.set_position((state.epoch * cycles) as u64);
    let mut last: Option<EpochMetrics> = state.history.last().cloned();
    while state.epoch < epochs {
        let m = state.run_epoch(&mut envs, &mut |_, _| bar.inc(1))?;
        run::save_checkpoint(&dir, &state)?;
        run::append_metrics(&dir, &m)?;
        curve_png(&dir, &cfg.task, state.config.method, &state.history)?;
        bar.set_message(format!("test {:.2}", m.test_success));
        if !bar.is_hidden() {
            bar.println(summary_line(&m, state.config.method));
        } else {
            eprintln!("{}", summary_line(&m, state.config.method));
        }
        last = Some(m);
    }
    bar.finish_and_clear();
    if let Some(m) = last {
        println!(
            "{}: test success {:.2} after {} epochs ({} env steps, {} updates, {:.1} s); metrics.csv, curve.png, policy.json",
            dir.display(),
            m.test_success,
            m.epoch,
            m.env_steps,
            m.updates,
            m.wall_secs
        );
    }
    Ok(())
}

fn summary_line(m: &EpochMetrics, method: Method) -> String {
    let mut s = format!(
        "epoch {:>3}  test {:.2}  train {:.2}  critic {:.4}  actor {:.3}  Q {:.2}  {:.1} s",
        m.epoch,
        m.test_success,
        m.train_success,
        m.critic_loss,
        m.actor_loss,
        m.mean_q,
        m.wall_secs
    );
    if m.disc_loss != 0.0 {
        s += &format!("  disc {:.3}", m.disc_loss);
    }
    if m.expert_buffer_size > 0 {
        // Goal-SGAIL's expert buffer grows; the other methods' demo buffer is fixed.
        let name = if method == Method::GoalSgail {
            "R_E"
        } else {
            "demos"
        };
        s += &format!("  {name} {}", m.expert_buffer_size);
    }
    s
}

fn curve_png(
    dir: &Path,
    task: &str,
    method: Method,
    history: &[EpochMetrics],
) -> anyhow::Result<()> {
    let test: Vec<(f64, f64)> = history
        .iter()
        .map(|m| (m.epoch as f64, m.test_success))
        .collect();
    let train: Vec<(f64, f64)> = history
        .iter()
        .map(|m| (m.epoch as f64, m.train_success))
        .collect();
    super::plot::curves_png(
        &dir.join("curve.png"),
        &format!("{} on {task}: success rate", method.name()),
        "epoch",
        &[("test (deterministic)", test), ("train (exploring)", train)],
        Some((0.0, 1.0)),
    )
}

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
}

pub fn rollout(a: RolloutArgs) -> anyhow::Result<()> {
    let run_dir = if a.policy.is_dir() {
        a.policy.clone()
    } else {
        a.policy.parent().map(Path::to_path_buf).unwrap_or_default()
    };
    let cfg = run::read_config(&run_dir).with_context(|| {
        format!(
            "{} is not a run directory of dexlfd train",
            a.policy.display()
        )
    })?;
    let mut agent = run::load_policy(&a.policy)?;
    if !(0.0..=1.0).contains(&a.random_eps) || a.noise < 0.0 || !a.noise.is_finite() {
        bail!("--noise must be >= 0 and --random-eps within [0, 1]");
    }
    agent.params.noise_eps = a.noise;
    agent.params.random_eps = a.random_eps;
    let explore = a.noise > 0.0 || a.random_eps > 0.0;
    let task_config = task_config_value(&cfg.task_config)?;
    let mut envs = make_envs(&cfg.task, &task_config, a.workers)?;
    let spec = envs.spec();
    if (spec.observation_dim, spec.goal_dim, spec.action_dim)
        != (agent.obs_dim, agent.goal_dim, agent.action_dim)
    {
        bail!("the policy's sizes do not fit task {} any more", cfg.task);
    }
    let mut out = DemoWriter::create_or_append(&a.out, &spec, &task_config)?;
    let max_attempts = a.max_attempts.unwrap_or(20 * a.episodes.max(1));
    let source = run_dir.display().to_string();
    let bar = super::progress(a.episodes as u64, "successes");
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(a.seed);
    let (mut kept, mut tried) = (0usize, 0usize);
    let round = envs.len().max(1) * 4;
    while kept < a.episodes && tried < max_attempts {
        let n = round.min(max_attempts - tried);
        let seeds: Vec<u64> = (0..n as u64).map(|i| a.seed + (tried as u64) + i).collect();
        let eps = dexlfd_imitation::trainer::collect(&agent, &mut envs, &seeds, explore, &mut rng)?;
        tried += n;
        for (s, e) in seeds.iter().zip(eps) {
            if e.success && kept < a.episodes {
                out.write(&e, *s, "policy", &source)?;
                kept += 1;
                bar.inc(1);
            }
        }
    }
    bar.finish_and_clear();
    println!(
        "{}: {kept} successful episodes of {tried} tried ({:.0}% success; noise {}, random_eps {}); the dataset has {} episodes",
        a.out.display(),
        100.0 * kept as f64 / tried.max(1) as f64,
        a.noise,
        a.random_eps,
        out.len()
    );
    if kept < a.episodes {
        bail!("only {kept} of {} successful episodes in {tried} tries (the recorded ones are kept); train longer or lower the noise", a.episodes);
    }
    Ok(())
}

#[derive(Debug, Args)]
pub struct ExpertArgs {
    /// The task (the scripted expert knows point-push).
    #[arg(long, default_value = "point-push")]
    task: String,
    /// optimal or suboptimal (a random action half of the time).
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
    if a.task != "point-push" {
        bail!("the scripted expert knows point-push only; record demonstrations of '{}' with dexlfd rollout (a trained policy) or a teleoperation recording", a.task);
    }
    let quality = match a.quality.as_str() {
        "optimal" => expert::Quality::Optimal,
        "suboptimal" | "sub-optimal" => expert::Quality::Suboptimal,
        q => bail!("unknown --quality '{q}' (optimal, suboptimal)"),
    };
    let config = task_config_value(a.task_config.as_deref().unwrap_or(""))?;
    let point: dexlfd_sim::point::PointConfig = if config.is_null() {
        Default::default()
    } else {
        serde_json::from_value(config.clone()).context("--task-config does not fit point-push")?
    };
    let spec = make(&a.task, &config)?.spec().clone();
    let eps = expert::point_push_episodes(a.episodes, quality, &point, a.seed);
    let mut out = DemoWriter::create_or_append(&a.out, &spec, &config)?;
    let bar = super::progress(eps.len() as u64, "episodes");
    for (seed, e) in &eps {
        out.write(
            e,
            *seed,
            "scripted",
            &format!("point-push expert ({})", a.quality),
        )?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    let mean = eps.iter().map(|(_, e)| e.return_).sum::<f64>() / eps.len().max(1) as f64;
    println!(
        "{}: {} scripted {} episodes (mean return {mean:.1}); the dataset has {} episodes",
        a.out.display(),
        eps.len(),
        a.quality,
        out.len()
    );
    if eps.len() < a.episodes {
        bail!(
            "the expert succeeded in only {} of {} episodes",
            eps.len(),
            a.episodes
        );
    }
    Ok(())
}
