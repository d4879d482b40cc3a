//! `dexlfd sweep`: tasks x methods x seeds x demo sets as `dexlfd train` processes in a local
//! pool (at most one per core by default), resumable, then `dexlfd compare` per task.
//!
//! Each run is an ordinary run directory, `<out>/<task>/<label>-s<seed>`, so the same sweep
//! maps onto a cluster engine one run per job: `dexlfd sweep --config F --list` prints one
//! `dexlfd train` command line per run (a Slurm array job runs line `$SLURM_ARRAY_TASK_ID`;
//! a Ray or Kubernetes job runs one line each), and `dexlfd sweep --config F --compare-only`
//! writes the comparisons once they are done.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Mutex;

use anyhow::{bail, Context as _};
use clap::Args;
use dexlfd_imitation::{run, Method};
use serde::Deserialize;

#[derive(Debug, Args)]
pub struct SweepArgs {
    /// The sweep file (TOML; see `dexlfd sweep --help` and the README).
    #[arg(long)]
    config: PathBuf,
    /// Runs at the same time (default: the number of cores).
    #[arg(long)]
    parallel: Option<usize>,
    /// Print one `dexlfd train` command per run (for a cluster's array job) and stop.
    #[arg(long)]
    list: bool,
    /// Only write the comparisons of the finished runs.
    #[arg(long)]
    compare_only: bool,
}

/// The sweep file. Paths are relative to the file's directory.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    /// Where the runs go: `<out>/<task>/<label>-s<seed>`, comparisons in `<out>/<task>/compare`.
    out: PathBuf,
    tasks: Vec<String>,
    methods: Vec<String>,
    seeds: Vec<u64>,
    epochs: usize,
    /// A `dexlfd train --config` TOML for every run.
    #[serde(default)]
    train_config: Option<PathBuf>,
    /// Task configurations (JSON text) by task name.
    #[serde(default)]
    task_config: BTreeMap<String, String>,
    /// Demonstration datasets by name, used by the methods that need demos (each method runs
    /// once per demo set).
    #[serde(default)]
    demos: BTreeMap<String, PathBuf>,
    #[serde(default = "default_baseline")]
    baseline: String,
    #[serde(default = "default_stage")]
    stage_epochs: usize,
}

fn default_baseline() -> String {
    "her".into()
}

fn default_stage() -> usize {
    10
}

/// One planned run.
#[derive(Debug, Clone)]
struct Job {
    task: String,
    label: String,
    dir: PathBuf,
    args: Vec<String>,
}

fn plan(f: &SweepFile, base: &Path) -> anyhow::Result<Vec<Job>> {
    let rel = |p: &Path| {
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            base.join(p)
        }
    };
    let mut jobs = Vec::new();
    for task in &f.tasks {
        for m in &f.methods {
            let method: Method = m.parse().map_err(anyhow::Error::msg)?;
            let demo_sets: Vec<(Option<&String>, Option<&PathBuf>)> = if method.needs_demos() {
                if f.demos.is_empty() {
                    bail!("method {m} needs demonstrations: add a [demos] table (name = \"dataset dir\")");
                }
                f.demos.iter().map(|(k, v)| (Some(k), Some(v))).collect()
            } else {
                vec![(None, None)]
            };
            for (name, path) in demo_sets {
                let label = match name {
                    Some(n) if f.demos.len() > 1 => format!("{}-{n}", method.name()),
                    _ => method.name().to_string(),
                };
                for &seed in &f.seeds {
                    let dir = rel(&f.out)
                        .join(task.replace([':', '/'], "_"))
                        .join(format!("{label}-s{seed}"));
                    let mut args: Vec<String> = vec![
                        "train".into(),
                        "--task".into(),
                        task.clone(),
                        "--method".into(),
                        method.name().into(),
                        "--seed".into(),
                        seed.to_string(),
                        "--epochs".into(),
                        f.epochs.to_string(),
                        "--label".into(),
                        label.clone(),
                        "--out".into(),
                        dir.display().to_string(),
                    ];
                    if let Some(p) = path {
                        args.extend(["--demos".into(), rel(p).display().to_string()]);
                    }
                    if let Some(c) = &f.train_config {
                        args.extend(["--config".into(), rel(c).display().to_string()]);
                    }
                    if let Some(tc) = f.task_config.get(task) {
                        args.extend(["--task-config".into(), tc.clone()]);
                    }
                    jobs.push(Job {
                        task: task.clone(),
                        label: label.clone(),
                        dir,
                        args,
                    });
                }
            }
        }
    }
    Ok(jobs)
}

/// Epochs a run directory has finished (0 without a checkpoint).
fn finished_epochs(dir: &Path) -> usize {
    run::read_metrics(dir).map(|m| m.len()).unwrap_or(0)
}

fn shell_quote(s: &str) -> String {
    if s.chars()
        .all(|c| c.is_ascii_alphanumeric() || "-_./:=@".contains(c))
    {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

pub fn run(a: SweepArgs) -> anyhow::Result<()> {
    let text = std::fs::read_to_string(&a.config)
        .with_context(|| format!("reading {}", a.config.display()))?;
    let f: SweepFile = toml::from_str(&text)
        .with_context(|| format!("{} is not a sweep file", a.config.display()))?;
    if f.tasks.is_empty() || f.methods.is_empty() || f.seeds.is_empty() || f.epochs == 0 {
        bail!(
            "{}: tasks, methods and seeds must not be empty, epochs at least 1",
            a.config.display()
        );
    }
    let base = a.config.parent().map(Path::to_path_buf).unwrap_or_default();
    let jobs = plan(&f, &base)?;
    let exe = std::env::current_exe().context("locating the dexlfd binary")?;
    if a.list {
        for j in &jobs {
            let words: Vec<String> = j.args.iter().map(|s| shell_quote(s)).collect();
            println!(
                "{} {}",
                shell_quote(&exe.display().to_string()),
                words.join(" ")
            );
        }
        return Ok(());
    }
    if !a.compare_only {
        let todo: Vec<&Job> = jobs
            .iter()
            .filter(|j| finished_epochs(&j.dir) < f.epochs)
            .collect();
        let skipped = jobs.len() - todo.len();
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let parallel = a.parallel.unwrap_or(cores).max(1);
        eprintln!(
            "sweep: {} runs, {skipped} finished (skipped), {} to run, {parallel} at a time; logs in each run's train.log",
            jobs.len(),
            todo.len()
        );
        let bar = super::progress(todo.len() as u64, "runs");
        let queue = Mutex::new(todo.into_iter());
        let failures: Mutex<Vec<String>> = Mutex::new(Vec::new());
        std::thread::scope(|s| {
            for _ in 0..parallel {
                s.spawn(|| loop {
                    let Some(j) = queue.lock().unwrap().next() else {
                        break;
                    };
                    let mut args = j.args.clone();
                    // A started run continues from its checkpoint; one that stopped before its
                    // first checkpoint has nothing to keep and starts again.
                    if j.dir.join("config.toml").is_file() && finished_epochs(&j.dir) == 0 {
                        let _ = std::fs::remove_file(j.dir.join("config.toml"));
                    }
                    if j.dir.join("config.toml").is_file() {
                        args = vec![
                            "train".into(),
                            "--resume".into(),
                            "--epochs".into(),
                            f.epochs.to_string(),
                            "--out".into(),
                            j.dir.display().to_string(),
                        ];
                    }
                    let result = std::fs::create_dir_all(&j.dir)
                        .and_then(|_| {
                            std::fs::OpenOptions::new()
                                .create(true)
                                .append(true)
                                .open(j.dir.join("train.log"))
                        })
                        .and_then(|log| {
                            Command::new(&exe)
                                .args(&args)
                                .stdin(Stdio::null())
                                .stdout(log.try_clone()?)
                                .stderr(log)
                                .status()
                        });
                    match result {
                        Ok(st) if st.success() => {}
                        Ok(st) => failures.lock().unwrap().push(format!(
                            "{} ({st}; see {})",
                            j.dir.display(),
                            j.dir.join("train.log").display()
                        )),
                        Err(e) => failures
                            .lock()
                            .unwrap()
                            .push(format!("{}: {e}", j.dir.display())),
                    }
                    bar.inc(1);
                    bar.set_message(j.label.clone());
                });
            }
        });
        bar.finish_and_clear();
        let failures = failures.into_inner().unwrap();
        if !failures.is_empty() {
            bail!(
                "{} runs failed (the finished ones are kept; run the sweep again to retry):\n  {}",
                failures.len(),
                failures.join("\n  ")
            );
        }
    }
    // Compare per task, over the runs that finished.
    let mut tasks: Vec<&String> = jobs.iter().map(|j| &j.task).collect();
    tasks.dedup();
    for task in tasks {
        let done: Vec<PathBuf> = jobs
            .iter()
            .filter(|j| &j.task == task && finished_epochs(&j.dir) > 0)
            .map(|j| j.dir.clone())
            .collect();
        if done.is_empty() {
            eprintln!("{task}: no finished run to compare");
            continue;
        }
        let out = base
            .join(&f.out)
            .join(task.replace([':', '/'], "_"))
            .join("compare");
        let mut args = vec!["compare".to_string()];
        args.extend(done.iter().map(|d| d.display().to_string()));
        args.extend([
            "--baseline".into(),
            f.baseline.clone(),
            "--stage-epochs".into(),
            f.stage_epochs.to_string(),
            "--out".into(),
            out.display().to_string(),
        ]);
        let st = Command::new(&exe)
            .args(&args)
            .status()
            .context("running dexlfd compare")?;
        if !st.success() {
            bail!("dexlfd compare failed for {task}");
        }
    }
    Ok(())
}
