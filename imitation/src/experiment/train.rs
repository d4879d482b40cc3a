//! Training runs: [`create`] a run directory from a [`RunConfig`], then [`train`] it, which
//! starts it (loading the demonstrations) or resumes it from its last checkpoint, and after
//! every epoch writes the checkpoint, the `metrics.csv` row, `curve.png` and `curve.svg`.

use std::path::{Path, PathBuf};

use dexlfd_sim::worker::{WorkerCommand, WorkerPool};

use super::Progress;
use crate::core::demos::load_demos;
use crate::trainer::run_dir::{self, RunConfig};
use crate::{experiment::figures, Envs, EpochMetrics, TrainError, TrainState};

/// The environments of a run: one in this process (`workers = 0`) or worker processes.
pub fn make_envs(
    task: &str,
    config: &serde_json::Value,
    workers: usize,
) -> Result<Envs, TrainError> {
    if workers == 0 {
        return Ok(Envs::Local(vec![dexlfd_sim::make(task, config)?]));
    }
    let cmd = WorkerCommand::locate()?;
    Ok(Envs::Workers(Box::new(WorkerPool::spawn(
        cmd, task, config, workers,
    )?)))
}

/// A task configuration given as JSON text (empty: the task's defaults).
pub fn task_config_value(text: &str) -> Result<serde_json::Value, TrainError> {
    if text.trim().is_empty() {
        return Ok(serde_json::Value::Null);
    }
    serde_json::from_str(text)
        .map_err(|e| TrainError::Run(format!("task configuration is not JSON ({e}): {text}")))
}

/// `runs/<task>-<method>-s<seed>`.
pub fn default_dir(task: &str, method: &str, seed: u64) -> PathBuf {
    PathBuf::from("runs").join(format!(
        "{}-{method}-s{seed}",
        task.replace([':', '/'], "_")
    ))
}

/// Whether `dir` holds a run that has trained: a checkpoint, or a `metrics.csv` with more
/// than its header line (readable or not: a file that does not parse is still a user's run,
/// never one to take over).
pub fn has_started(dir: &Path) -> bool {
    crate::experiment::pses::has_started(dir)
        || dir.join("checkpoint").join("state.json").is_file()
        || std::fs::read_to_string(dir.join("metrics.csv"))
            .is_ok_and(|t| t.lines().filter(|l| !l.trim().is_empty()).count() > 1)
}

/// Creates the run directory `dir` with its `config.toml` (method and settings checked first).
/// A directory whose run never finished an epoch is taken over; one that has trained is
/// refused (resume it instead).
pub fn create(dir: &Path, mut cfg: RunConfig) -> Result<RunConfig, TrainError> {
    let needs_demos = if cfg.train.is_pses() {
        false
    } else {
        let m = cfg.train.method_entry().map_err(TrainError::Run)?;
        cfg.train.method = m.name.to_string();
        m.needs_demos
    };
    cfg.train.validate().map_err(TrainError::Run)?;
    cfg.train.complete_tables().map_err(TrainError::Run)?;
    task_config_value(&cfg.task_config)?;
    match (&cfg.demos, needs_demos) {
        (None, true) => {
            return Err(TrainError::Run(format!(
                "--method {} needs --demos DIR (a demonstration dataset: dexlfd expert, dexlfd rollout or a teleop recording)",
                cfg.train.method
            )))
        }
        (Some(_), false) => cfg.demos = None,
        _ => {}
    }
    if has_started(dir) {
        return Err(TrainError::Run(format!(
            "{} already holds a run; pass --resume to continue it, or choose another --out",
            dir.display()
        )));
    }
    if dir.join("config.toml").exists() {
        std::fs::remove_file(dir.join("config.toml"))
            .map_err(|e| TrainError::Run(format!("{}: {e}", dir.display())))?;
    }
    run_dir::create(dir, &cfg)?;
    Ok(cfg)
}

/// What to change when a run goes on.
#[derive(Debug, Clone, Default)]
pub struct Continue {
    /// Train to this many epochs in all (extends a finished run).
    pub epochs: Option<usize>,
    /// Environment worker processes (default: the run's own setting).
    pub workers: Option<usize>,
}

/// How a call to [`train`] ended.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub dir: PathBuf,
    /// The epochs trained in all and asked for.
    pub epochs_done: usize,
    pub epochs: usize,
    /// The last epoch's row (`None` when the run had nothing to do and no history).
    pub last: Option<EpochMetrics>,
    /// Epochs trained by this call.
    pub trained_now: usize,
}

/// The one-line summary of an epoch.
pub fn summary_line(m: &EpochMetrics, method: &str) -> String {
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
    if m.bc_loss != 0.0 {
        s += &format!(
            "  bc {:.3} (Q-filter {:.0}%)",
            m.bc_loss,
            100.0 * m.q_filter_pass
        );
    }
    if m.disc_loss != 0.0 {
        s += &format!(
            "  disc {:.3} (acc {:.2}/{:.2})",
            m.disc_loss, m.disc_expert_acc, m.disc_agent_acc
        );
    }
    if m.sampler_fit_points > 0 {
        s += &format!(
            "  density fit {} pts {:.1} s",
            m.sampler_fit_points, m.sampler_fit_secs
        );
    }
    if m.curriculum_positives > 0 || m.curriculum_rejected > 0 {
        s += &format!(
            "  curriculum: accepted {:.0}% ({} positive pairs)",
            100.0 * m.curriculum_accept_rate,
            m.curriculum_positives
        );
    }
    if m.expert_buffer_size > 0 {
        // Goal-SGAIL's expert buffer grows; the other methods' demo buffer is fixed.
        let name = if method == "goal-sgail" {
            "R_E"
        } else {
            "demos"
        };
        s += &format!("  {name} {}", m.expert_buffer_size);
    }
    s
}

/// Starts the run in `dir` (its `config.toml`, from [`create`]) or resumes it from its last
/// checkpoint, and trains it to its epochs.
pub fn train(
    dir: &Path,
    opts: &Continue,
    progress: &mut dyn Progress,
) -> Result<Outcome, TrainError> {
    let mut cfg = run_dir::read_config(dir)?;
    if let Some(n) = opts.epochs {
        if n == 0 {
            return Err(TrainError::Run("--epochs must be at least 1".into()));
        }
        if n != cfg.train.epochs {
            cfg.train.epochs = n;
            run_dir::write_config(dir, &cfg)?;
        }
    }
    if cfg.train.is_pses() {
        return crate::experiment::pses::train(dir, &cfg, opts, progress);
    }
    let task_config = task_config_value(&cfg.task_config)?;
    let mut envs = make_envs(&cfg.task, &task_config, opts.workers.unwrap_or(cfg.workers))?;
    let resuming = dir.join("checkpoint").join("state.json").is_file();
    let mut state = if resuming {
        let mut state = run_dir::load_checkpoint(dir).map_err(|e| {
            TrainError::Run(format!(
                "{}: no complete checkpoint to resume from ({e})",
                dir.display()
            ))
        })?;
        state.config.epochs = cfg.train.epochs;
        // Rows written after the checkpoint (a run killed between the two) are dropped.
        run_dir::rewrite_metrics(dir, &state.history)?;
        state
    } else {
        let spec = envs.spec()?;
        let needs = cfg.train.needs_demos().map_err(TrainError::Run)?;
        let demos = match (&cfg.demos, needs) {
            (Some(d), true) => {
                let demos = load_demos(d, &spec)?;
                progress.line(&format!(
                    "demos: {} successful episodes from {}{}",
                    demos.episodes.len(),
                    d.display(),
                    if demos.unsuccessful > 0 {
                        format!(" ({} unsuccessful left out)", demos.unsuccessful)
                    } else {
                        String::new()
                    }
                ));
                demos.episodes
            }
            _ => Vec::new(),
        };
        let state = TrainState::new(cfg.train.clone(), spec, demos)?;
        run_dir::rewrite_metrics(dir, &[])?;
        state
    };
    if envs.spec()? != state.spec {
        return Err(TrainError::Run("the task's spec changed since the run started (dimensions, horizon or goal rule); start a new run".into()));
    }
    let (epochs, cycles) = (state.config.epochs, state.config.cycles);
    let method = state.method.name().to_string();
    let mut out = Outcome {
        dir: dir.to_path_buf(),
        epochs_done: state.epoch,
        epochs,
        last: state.history.last().cloned(),
        trained_now: 0,
    };
    if state.epoch >= epochs {
        return Ok(out);
    }
    progress.line(&format!(
        "training {method} on {} (seed {}): {epochs} epochs x {cycles} cycles x {} episodes, {} batches of {} per cycle -> {}",
        cfg.task,
        state.config.seed,
        state.config.episodes_per_cycle,
        state.config.batches_per_cycle,
        state.agent.params.batch_size,
        dir.display()
    ));
    progress.start(
        (epochs * cycles) as u64,
        (state.epoch * cycles) as u64,
        "cycles",
    );
    let title = format!("{method} on {}: success rate", cfg.task);
    while state.epoch < epochs {
        let m = state.run_epoch(&mut envs, &mut |_, _| progress.inc())?;
        state.checkpoint(dir)?;
        run_dir::append_metrics(dir, &m)?;
        figures::run_curve(dir, &title, &state.history)
            .map_err(|e| TrainError::Run(e.to_string()))?;
        progress.status(&format!("test {:.2}", m.test_success));
        progress.line(&summary_line(&m, &method));
        out.last = Some(m);
        out.trained_now += 1;
    }
    progress.finish();
    out.epochs_done = state.epoch;
    Ok(out)
}

/// [`create`] then [`train`]; a run that fails before its first epoch (demos that do not fit,
/// a task that does not start) leaves nothing behind.
pub fn start(
    dir: &Path,
    cfg: RunConfig,
    opts: &Continue,
    progress: &mut dyn Progress,
) -> Result<Outcome, TrainError> {
    let existed = dir.exists();
    create(dir, cfg)?;
    let out = train(dir, opts, progress);
    if out.is_err() && !has_started(dir) {
        if existed {
            let _ = std::fs::remove_file(dir.join("config.toml"));
            let _ = std::fs::remove_file(dir.join("metrics.csv"));
        } else {
            let _ = std::fs::remove_dir_all(dir);
        }
    }
    out
}
