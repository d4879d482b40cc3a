//! Sweeps: tasks x methods x seeds x demo sets from a sweep file, planned as run directories
//! `<out>/<task>/<label>-s<seed>` (each an ordinary [`RunConfig`]), run as a local pool of
//! training processes, then compared per task with [`super::compare::compare_runs`].
//!
//! Each run is trained by its own process (every process embeds its own Python interpreter for
//! the simulators): the pool writes the run's `config.toml` first and starts
//! `dexlfd train --resume --out DIR`, which starts a new run from its config or resumes one
//! from its checkpoint. Finished runs are skipped. The same plan maps onto a cluster one run
//! per job: [`prepare`] is where every engine starts (the CLI's Ray engine submits the runs it
//! returns as Ray tasks), and [`train_command`] gives each run's self-contained `dexlfd train`
//! arguments (`--list`, the Slurm array script).

pub mod ray;
pub mod slurm;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Mutex;

use serde::Deserialize;

use super::compare::{compare_runs, Report};
use super::train::create;
use super::Progress;
use crate::experiment::stats::Band;
use crate::trainer::run_dir::{self, RunConfig};
use crate::TrainError;

/// The sweep file (TOML). Paths are relative to the file's directory.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// Where the runs go: `<out>/<task>/<label>-s<seed>`, comparisons in `<out>/<task>/compare`.
    pub out: PathBuf,
    pub tasks: Vec<String>,
    pub methods: Vec<String>,
    pub seeds: Vec<u64>,
    pub epochs: usize,
    /// A `dexlfd train --config` TOML for every run.
    #[serde(default)]
    pub train_config: Option<PathBuf>,
    /// Task configurations (JSON text) by task name.
    #[serde(default)]
    pub task_config: BTreeMap<String, String>,
    /// Demonstration datasets by name, used by the methods that need demos (each such method
    /// runs once per demo set).
    #[serde(default)]
    pub demos: BTreeMap<String, PathBuf>,
    #[serde(default = "default_baseline")]
    pub baseline: String,
    #[serde(default = "default_stage")]
    pub stage_epochs: usize,
    /// The order runs start in: `method` (every seed of the first method first; the default)
    /// or `seed` (every method of the first seed first, so that a study cut short still
    /// compares the methods).
    #[serde(default)]
    pub order: Order,
    /// What one run needs on a cluster (`--engine ray` and `--engine slurm`).
    #[serde(default)]
    pub resources: Resources,
    /// Appended to every run's label (e.g. `-gail-weight-0` for an ablation with its own
    /// `train_config`), so that sweeps of one method with different settings or demo sets can
    /// share an `out` and one comparison.
    #[serde(default)]
    pub label_suffix: String,
}

/// The order of a sweep's runs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Order {
    #[default]
    Method,
    Seed,
}

/// The `[resources]` table: what each run asks of a cluster engine. The local pool ignores it
/// (it runs `--parallel` trainers; one thread each).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Resources {
    /// CPUs per run (Ray's `num_cpus`, Slurm's `--cpus-per-task`). The trainer uses one.
    #[serde(default = "one")]
    pub cpus: u32,
    /// GPUs per run (Ray's `num_gpus`, Slurm's `--gres=gpu:N`); the trainer does not use one.
    #[serde(default)]
    pub gpus: u32,
    /// Memory per run in MiB (Ray's `memory`, Slurm's `--mem`); unset: the engine's default.
    #[serde(default)]
    pub memory_mb: Option<u64>,
    /// Slurm only: the time limit per run (`--time`, e.g. "04:00:00").
    #[serde(default)]
    pub time: Option<String>,
    /// Slurm only: the partition (`--partition`).
    #[serde(default)]
    pub partition: Option<String>,
}

fn one() -> u32 {
    1
}

impl Default for Resources {
    fn default() -> Self {
        Resources {
            cpus: 1,
            gpus: 0,
            memory_mb: None,
            time: None,
            partition: None,
        }
    }
}

fn default_baseline() -> String {
    "her".into()
}

fn default_stage() -> usize {
    10
}

fn fail(msg: String) -> TrainError {
    TrainError::Run(msg)
}

impl SweepFile {
    /// Reads and checks a sweep file.
    pub fn read(path: &Path) -> Result<Self, TrainError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| fail(format!("reading {}: {e}", path.display())))?;
        let f: SweepFile = toml::from_str(&text)
            .map_err(|e| fail(format!("{} is not a sweep file: {e}", path.display())))?;
        if f.tasks.is_empty() || f.methods.is_empty() || f.seeds.is_empty() || f.epochs == 0 {
            return Err(fail(format!(
                "{}: tasks, methods and seeds must not be empty, epochs at least 1",
                path.display()
            )));
        }
        if f.resources.cpus == 0 {
            return Err(fail(format!(
                "{}: [resources] cpus must be at least 1",
                path.display()
            )));
        }
        Ok(f)
    }
}

/// One planned run.
#[derive(Debug, Clone)]
pub struct PlannedRun {
    pub task: String,
    pub label: String,
    pub dir: PathBuf,
    pub config: RunConfig,
    /// The `--config` file the settings came from (for [`train_command`]).
    pub train_config: Option<PathBuf>,
}

/// The runs of a sweep file; `base` is the directory relative paths start from.
pub fn plan(f: &SweepFile, base: &Path) -> Result<Vec<PlannedRun>, TrainError> {
    let rel = |p: &Path| {
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            base.join(p)
        }
    };
    let train_config = f.train_config.as_ref().map(|c| rel(c));
    let settings = match &train_config {
        Some(p) => run_dir::parse_train_config(p)?,
        None => Default::default(),
    };
    let mut runs = Vec::new();
    for task in &f.tasks {
        for m in &f.methods {
            // `method[+sampler][+curriculum]` or `pses`.
            let mut spec = settings.clone();
            spec.apply_spec(m).map_err(fail)?;
            let needs_demos = spec.needs_demos().map_err(fail)?;
            let demo_sets: Vec<(Option<&String>, Option<&PathBuf>)> = if needs_demos {
                if f.demos.is_empty() {
                    return Err(fail(format!("method {m} needs demonstrations: add a [demos] table (name = \"dataset dir\")")));
                }
                f.demos.iter().map(|(k, v)| (Some(k), Some(v))).collect()
            } else {
                vec![(None, None)]
            };
            for (name, path) in demo_sets {
                let label = match name {
                    Some(n) if f.demos.len() > 1 => format!("{}-{n}", spec.label()),
                    _ => spec.label(),
                } + &f.label_suffix;
                for &seed in &f.seeds {
                    let dir = rel(&f.out)
                        .join(task.replace([':', '/'], "_"))
                        .join(format!("{label}-s{seed}"));
                    let mut train = spec.clone();
                    train.seed = seed;
                    train.epochs = f.epochs;
                    runs.push(PlannedRun {
                        task: task.clone(),
                        label: label.clone(),
                        dir,
                        config: RunConfig {
                            task: task.clone(),
                            task_config: f.task_config.get(task).cloned().unwrap_or_default(),
                            demos: path.map(|p| rel(p)),
                            workers: 0,
                            label: Some(label.clone()),
                            train,
                        },
                        train_config: train_config.clone(),
                    });
                }
            }
        }
    }
    if f.order == Order::Seed {
        // Stable: within a seed, the methods keep their order.
        runs.sort_by_key(|r| f.seeds.iter().position(|&s| s == r.config.train.seed));
    }
    Ok(runs)
}

/// The `dexlfd train` arguments that run `r` on its own (a cluster's job per run).
pub fn train_command(r: &PlannedRun) -> Vec<String> {
    let c = &r.config;
    let mut args: Vec<String> = vec![
        "train".into(),
        "--task".into(),
        c.task.clone(),
        "--method".into(),
        c.train.method.clone(),
        "--seed".into(),
        c.train.seed.to_string(),
        "--epochs".into(),
        c.train.epochs.to_string(),
        "--label".into(),
        r.label.clone(),
        "--out".into(),
        r.dir.display().to_string(),
    ];
    if c.train.goal_sampler != "future" {
        args.extend(["--goal-sampler".into(), c.train.goal_sampler.clone()]);
    }
    if c.train.curriculum != "none" {
        args.extend(["--curriculum".into(), c.train.curriculum.clone()]);
    }
    if let Some(p) = &c.demos {
        args.extend(["--demos".into(), p.display().to_string()]);
    }
    if let Some(p) = &r.train_config {
        args.extend(["--config".into(), p.display().to_string()]);
    }
    if !c.task_config.is_empty() {
        args.extend(["--task-config".into(), c.task_config.clone()]);
    }
    args
}

/// Epochs a run directory has finished (0 without a `metrics.csv`); a `metrics.csv` that
/// cannot be read is an error naming the file and line, never "0 epochs".
pub fn finished_epochs(dir: &Path) -> Result<usize, TrainError> {
    if !dir.join("metrics.csv").exists() {
        return Ok(0);
    }
    run_dir::read_metrics(dir).map(|m| m.len())
}

/// How a pool went.
#[derive(Debug, Clone, Default)]
pub struct PoolSummary {
    pub planned: usize,
    /// Already finished, not started again.
    pub skipped: usize,
    pub ran: usize,
    /// Each failed run as [`failure`] reports it (directory, why, the end of its log).
    pub failures: Vec<String>,
    /// Runs left alone because their `metrics.csv` cannot be read (the error, naming the file
    /// and line); nothing in them is touched.
    pub unreadable: Vec<String>,
}

/// Runs the unfinished runs of `runs`, `parallel` at a time. `trainer` is the command that
/// trains a prepared run directory (the CLI gives `dexlfd train --resume --out`); its output
/// goes to the run's `train.log`. A run that fails does not stop the others.
pub fn run_pool(
    runs: &[PlannedRun],
    epochs: usize,
    parallel: usize,
    trainer: &(dyn Fn(&Path) -> Command + Sync),
    progress: &mut dyn Progress,
) -> Result<PoolSummary, TrainError> {
    let (todo, mut summary) = prepare(runs, epochs)?;
    progress.start(todo.len() as u64, 0, "runs");
    let queue = Mutex::new(todo.into_iter());
    let failures: Mutex<Vec<String>> = Mutex::new(Vec::new());
    let done: Mutex<Vec<String>> = Mutex::new(Vec::new());
    let started = std::sync::atomic::AtomicUsize::new(0);
    std::thread::scope(|s| {
        for _ in 0..parallel.max(1) {
            s.spawn(|| loop {
                let Some(r) = queue.lock().unwrap_or_else(|e| e.into_inner()).next() else {
                    break;
                };
                started.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                let log_path = r.dir.join("train.log");
                let result = std::fs::OpenOptions::new()
                    .create(true)
                    .append(true)
                    .open(&log_path)
                    .and_then(|log| {
                        trainer(&r.dir)
                            .stdin(Stdio::null())
                            .stdout(log.try_clone()?)
                            .stderr(log)
                            .status()
                    });
                let why = match result {
                    Ok(st) if st.success() => None,
                    Ok(st) => Some(format!("{st}")),
                    Err(e) => Some(e.to_string()),
                };
                if let Some(why) = why {
                    failures
                        .lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .push(failure(&r.dir, &why, &log_tail(&log_path, TAIL_LINES)));
                }
                done.lock()
                    .unwrap_or_else(|e| e.into_inner())
                    .push(r.label.clone());
            });
        }
        // Progress from this thread: one step per finished run.
        let mut seen = 0;
        loop {
            let n = done.lock().unwrap_or_else(|e| e.into_inner()).len();
            for _ in seen..n {
                progress.inc();
            }
            seen = n;
            let failed = failures.lock().unwrap_or_else(|e| e.into_inner()).len();
            let running = started.load(std::sync::atomic::Ordering::SeqCst) - n;
            progress.status(&pool_status(running, failed));
            if n == summary.ran {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(100));
        }
    });
    progress.finish();
    summary.failures = failures.into_inner().unwrap_or_else(|e| e.into_inner());
    Ok(summary)
}

/// Lines of a failed run's log shown with its failure.
pub const TAIL_LINES: usize = 15;

/// The status next to a pool's bar (every engine shows the same).
pub fn pool_status(running: usize, failed: usize) -> String {
    format!("{running} running, {failed} failed")
}

/// How a failed run is reported: its directory, why, and the end of its log.
pub fn failure(dir: &Path, why: &str, tail: &str) -> String {
    let mut s = format!("{} ({why}); the end of its train.log:", dir.display());
    if tail.trim().is_empty() {
        s.push_str(" (empty)");
    }
    for line in tail.lines() {
        s.push_str("\n      ");
        s.push_str(line);
    }
    s
}

/// The last `n` lines of a log file (a note instead when it cannot be read).
pub fn log_tail(path: &Path, n: usize) -> String {
    match std::fs::read(path) {
        Ok(bytes) => {
            let text = String::from_utf8_lossy(&bytes);
            let lines: Vec<&str> = text.lines().collect();
            lines[lines.len().saturating_sub(n)..].join("\n")
        }
        Err(e) => format!("(no log: {e})"),
    }
}

/// The runs of `runs` still to train (fewer than `epochs` epochs), each with its directory
/// prepared (a run that never trained gets the planned config), and the summary so far:
/// finished runs are skipped, runs with an unreadable `metrics.csv` are left alone. Every
/// engine starts here, so they skip and resume the same runs.
pub fn prepare(
    runs: &[PlannedRun],
    epochs: usize,
) -> Result<(Vec<&PlannedRun>, PoolSummary), TrainError> {
    let mut todo: Vec<&PlannedRun> = Vec::new();
    let mut unreadable = Vec::new();
    for r in runs {
        match finished_epochs(&r.dir) {
            Ok(n) if n < epochs => todo.push(r),
            Ok(_) => {}
            Err(e) => unreadable.push(format!("{e} (run left as it is)")),
        }
    }
    let summary = PoolSummary {
        planned: runs.len(),
        skipped: runs.len() - todo.len() - unreadable.len(),
        ran: todo.len(),
        failures: Vec::new(),
        unreadable,
    };
    for r in &todo {
        if !super::train::has_started(&r.dir) {
            create(&r.dir, r.config.clone())?;
        }
    }
    Ok((todo, summary))
}

/// One task's comparison: the task, the directory it was written to, the report.
pub type TaskReport = (String, PathBuf, Report);

/// Compares the finished runs of each task into `<out>/<task>/compare`; returns the tasks
/// compared with their reports, and the tasks with no finished run.
pub fn compare_tasks(
    f: &SweepFile,
    base: &Path,
    runs: &[PlannedRun],
) -> Result<(Vec<TaskReport>, Vec<String>), TrainError> {
    let mut tasks: Vec<&String> = runs.iter().map(|r| &r.task).collect();
    tasks.dedup();
    let (mut reports, mut empty) = (Vec::new(), Vec::new());
    for task in tasks {
        let done: Vec<PathBuf> = runs
            .iter()
            .filter(|r| &r.task == task && finished_epochs(&r.dir).is_ok_and(|n| n > 0))
            .map(|r| r.dir.clone())
            .collect();
        if done.is_empty() {
            empty.push(task.clone());
            continue;
        }
        let out = base
            .join(&f.out)
            .join(task.replace([':', '/'], "_"))
            .join("compare");
        let report = compare_runs(&done, &f.baseline, f.stage_epochs, Band::MeanStd, &out)?;
        reports.push((task.clone(), out, report));
    }
    Ok((reports, empty))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn planned(text: &str) -> Vec<(String, PathBuf)> {
        let f: SweepFile = toml::from_str(text).unwrap();
        plan(&f, Path::new("base"))
            .unwrap()
            .into_iter()
            .map(|r| (r.label, r.dir))
            .collect()
    }

    /// Labels: the method, `-<demo set>` when a sweep has several, then the file's suffix, in
    /// the run's directory name too.
    #[test]
    fn run_labels_take_the_demo_set_and_the_suffix() {
        let head = "out = \"o\"\ntasks = [\"point-push\"]\nseeds = [3]\nepochs = 1\n";
        let one = planned(&format!(
            "{head}methods = [\"her\", \"goal-gail\"]\nlabel_suffix = \"-w0\"\n[demos]\na = \"d\"\n"
        ));
        assert_eq!(
            one,
            [
                (
                    "her-w0".to_string(),
                    PathBuf::from("base/o/point-push/her-w0-s3")
                ),
                (
                    "goal-gail-w0".to_string(),
                    PathBuf::from("base/o/point-push/goal-gail-w0-s3")
                ),
            ]
        );
        let two = planned(&format!(
            "{head}methods = [\"goal-gail\"]\n[demos]\na = \"d\"\nb = \"e\"\n"
        ));
        let labels: Vec<&str> = two.iter().map(|(l, _)| l.as_str()).collect();
        assert_eq!(labels, ["goal-gail-a", "goal-gail-b"]);
    }
}
