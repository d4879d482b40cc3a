//! `dexlfd sweep`: tasks x methods x seeds x demo sets as `dexlfd train` runs, resumable, then
//! compared per task (the planner, the local pool, the Ray and Slurm engines and the comparison
//! are `dexlfd_imitation::experiment::sweep`). Three engines run the same plan:
//!
//! - `--engine local` (the default): a pool of `dexlfd train` processes on this machine, at
//!   most one per core;
//! - `--engine ray [--address ADDR]`: one Ray task per run (`experiment::sweep::ray`), on a running
//!   cluster or a local instance started on 127.0.0.1 for the duration;
//! - `--engine slurm --emit FILE`: a job-array script, one array index per run, for `sbatch`.
//!
//! Each run is an ordinary run directory, `<out>/<task>/<label>-s<seed>`:
//! `dexlfd sweep --config F --list` prints one self-contained `dexlfd train` command line per
//! run, and `dexlfd sweep --config F --compare-only` writes the comparisons once they are done.

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{bail, Context as _};
use clap::{Args, ValueEnum};
use dexlfd_imitation::experiment::compare::markdown;
use dexlfd_imitation::experiment::sweep::ray::{self, RayOptions};
use dexlfd_imitation::experiment::sweep::{compare_tasks, plan, run_pool, slurm, SweepFile};

use super::Bar;

/// Where the runs train.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Engine {
    /// A pool of trainer processes on this machine.
    Local,
    /// One Ray task per run (a running cluster with --address, else a local instance).
    Ray,
    /// A Slurm job-array script (--emit FILE), one array index per run.
    Slurm,
}

#[derive(Debug, Args)]
pub struct SweepArgs {
    /// The sweep file (TOML; its keys are in docs/TRAINING.md, "Sweeps").
    #[arg(long)]
    config: PathBuf,
    /// Where the runs train.
    #[arg(long, value_enum, default_value_t = Engine::Local)]
    engine: Engine,
    /// Runs at the same time (default: the number of cores). With --engine ray, the size of
    /// the local instance (a cluster at --address runs as many as its CPUs allow); with
    /// --engine slurm, the array's limit of running tasks (none by default).
    #[arg(long)]
    parallel: Option<usize>,
    /// --engine ray: the cluster (its head's HOST:PORT, or `auto` on one of its nodes).
    /// Default: a local Ray instance on 127.0.0.1 for the duration of the sweep.
    #[arg(long)]
    address: Option<String>,
    /// --engine slurm: where to write the job-array script.
    #[arg(long)]
    emit: Option<PathBuf>,
    /// Print one `dexlfd train` command per run (for a cluster's array job) and stop.
    #[arg(long)]
    list: bool,
    /// Only write the comparisons of the finished runs.
    #[arg(long)]
    compare_only: bool,
}

pub fn run(a: SweepArgs) -> anyhow::Result<()> {
    let f = SweepFile::read(&a.config)?;
    let base = a.config.parent().map(Path::to_path_buf).unwrap_or_default();
    let runs = plan(&f, &base)?;
    let exe = std::env::current_exe().context("locating the dexlfd binary")?;
    if a.address.is_some() && a.engine != Engine::Ray {
        bail!("--address belongs to --engine ray");
    }
    if a.emit.is_some() != (a.engine == Engine::Slurm) && !a.list && !a.compare_only {
        bail!("--engine slurm writes a job-array script: give it --emit FILE (and --emit only with --engine slurm)");
    }
    if a.list {
        for line in slurm::list_lines(&runs, &exe) {
            println!("{line}");
        }
        return Ok(());
    }
    if a.engine == Engine::Slurm && !a.compare_only {
        let path = a
            .emit
            .as_ref()
            .context("--engine slurm needs --emit FILE")?;
        let (script, logs) = slurm::slurm_script(&a.config, &f, &runs, &exe, a.parallel)?;
        // Slurm opens each task's output file before the script runs: the folder must exist.
        std::fs::create_dir_all(&logs).with_context(|| format!("creating {}", logs.display()))?;
        std::fs::write(path, script).with_context(|| format!("writing {}", path.display()))?;
        eprintln!(
            "{}: a Slurm array of {} runs; submit it with `sbatch {}`, then write the comparisons with `dexlfd sweep --config {} --compare-only`",
            path.display(),
            runs.len(),
            path.display(),
            a.config.display()
        );
        return Ok(());
    }
    if !a.compare_only {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let parallel = a.parallel.unwrap_or(cores).max(1);
        let unfinished = runs
            .iter()
            .filter(|r| {
                dexlfd_imitation::experiment::sweep::finished_epochs(&r.dir)
                    .is_ok_and(|n| n < f.epochs)
            })
            .count();
        let how = match a.engine {
            Engine::Ray => "on Ray".to_string(),
            _ => format!("{parallel} at a time"),
        };
        eprintln!(
            "sweep: {} runs, {} finished (skipped), {unfinished} to run, {how}; logs in each run's train.log",
            runs.len(),
            runs.len() - unfinished,
        );
        let s = match a.engine {
            Engine::Ray => ray::run_pool(
                &runs,
                f.epochs,
                &exe,
                &f.resources,
                &RayOptions {
                    address: a.address.clone(),
                    parallel,
                },
                &mut Bar::new(),
            )?,
            _ => {
                let epochs = f.epochs.to_string();
                let trainer = |dir: &Path| {
                    let mut c = Command::new(&exe);
                    c.args(["train", "--resume", "--epochs", &epochs, "--out"])
                        .arg(dir);
                    c
                };
                run_pool(&runs, f.epochs, parallel, &trainer, &mut Bar::new())?
            }
        };
        for u in &s.unreadable {
            eprintln!("skipped: {u}");
        }
        if !s.failures.is_empty() {
            bail!(
                "{} runs failed (the finished ones are kept; run the sweep again to retry):\n  {}",
                s.failures.len(),
                s.failures.join("\n  ")
            );
        }
        if !s.unreadable.is_empty() {
            bail!(
                "{} runs have a metrics.csv that cannot be read and were skipped (nothing in them was changed): repair or move them, then run the sweep again",
                s.unreadable.len()
            );
        }
    }
    let (reports, empty) = compare_tasks(&f, &base, &runs)?;
    for task in empty {
        eprintln!("{task}: no finished run to compare");
    }
    for (_, out, report) in reports {
        for w in &report.warnings {
            eprintln!("warning: {w}");
        }
        print!("{}", markdown(&report));
        println!(
            "\n{}: curves.png/.svg, stages.md, stages.csv, comparison.json",
            out.display()
        );
    }
    Ok(())
}
