//! `dexlfd sweep`: tasks x methods x seeds x demo sets as `dexlfd train` runs, resumable, then
//! compared per task (the planner, the local pool and the comparison are
//! `dexlfd_imitation::experiment::sweep`). Three engines run the same plan:
//!
//! - `--engine local` (the default): a pool of `dexlfd train` processes on this machine, at
//!   most one per core;
//! - `--engine ray [--address ADDR]`: one Ray task per run (`sweep_ray.rs`), on a running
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
use dexlfd_imitation::experiment::report::markdown;
use dexlfd_imitation::experiment::sweep::{
    compare_tasks, plan, run_pool, train_command, PlannedRun, SweepFile,
};

use super::sweep_ray::{self, RayOptions};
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
        for line in list_lines(&runs, &exe) {
            println!("{line}");
        }
        return Ok(());
    }
    if a.engine == Engine::Slurm && !a.compare_only {
        let path = a
            .emit
            .as_ref()
            .context("--engine slurm needs --emit FILE")?;
        let (script, logs) = slurm_script(&a.config, &f, &runs, &exe, a.parallel)?;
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
            Engine::Ray => sweep_ray::run_pool(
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

/// `--list`: one self-contained `dexlfd train` command line per run.
fn list_lines(runs: &[PlannedRun], exe: &Path) -> Vec<String> {
    runs.iter()
        .map(|r| {
            let words: Vec<String> = train_command(r).iter().map(|s| shell_quote(s)).collect();
            format!(
                "{} {}",
                shell_quote(&exe.display().to_string()),
                words.join(" ")
            )
        })
        .collect()
}

/// The Slurm job-array script: array index `i` runs line `i` of `--list` verbatim, in the
/// directory the sweep was planned from, with its output appended to the run's `train.log`;
/// a run whose directory already holds a run (a requeued or repeated index) is resumed
/// instead (`dexlfd train --resume`), so the array can be submitted again after a failure.
fn slurm_script(
    config: &Path,
    f: &SweepFile,
    runs: &[PlannedRun],
    exe: &Path,
    parallel: Option<usize>,
) -> anyhow::Result<(String, PathBuf)> {
    let cwd = std::env::current_dir().context("reading the working directory")?;
    let r = &f.resources;
    let throttle = parallel.map(|p| format!("%{p}")).unwrap_or_default();
    // Beside the runs: `<out>/slurm`, with `out` relative to the sweep file.
    let base = config.parent().unwrap_or(Path::new(""));
    let logs = absolute(&base.join(&f.out).join("slurm"), &cwd);
    let mut s = String::new();
    s.push_str("#!/bin/bash\n");
    s.push_str(&format!(
        "# The runs of {} as a Slurm job array (written by `dexlfd sweep --engine slurm --emit`).\n\
         # Submit: sbatch THIS_FILE. Afterwards: dexlfd sweep --config {} --compare-only\n\
         # Every node must see this directory, the binary and its .venv at the same paths.\n",
        config.display(),
        config.display()
    ));
    s.push_str("#SBATCH --job-name=dexlfd-sweep\n");
    s.push_str(&format!(
        "#SBATCH --array=0-{}{throttle}\n",
        runs.len().saturating_sub(1)
    ));
    s.push_str(&format!("#SBATCH --cpus-per-task={}\n", r.cpus));
    if r.gpus > 0 {
        s.push_str(&format!("#SBATCH --gres=gpu:{}\n", r.gpus));
    }
    if let Some(m) = r.memory_mb {
        s.push_str(&format!("#SBATCH --mem={m}M\n"));
    }
    if let Some(t) = &r.time {
        s.push_str(&format!("#SBATCH --time={t}\n"));
    }
    if let Some(p) = &r.partition {
        s.push_str(&format!("#SBATCH --partition={p}\n"));
    }
    s.push_str(&format!(
        "#SBATCH --chdir={}\n#SBATCH --output={}/%A_%a.out\n",
        cwd.display(),
        logs.display()
    ));
    s.push_str("set -euo pipefail\n\n");
    s.push_str(&format!(
        "# run DIR COMMAND...: COMMAND, or a resume of DIR when it already holds a run.\n\
         run() {{\n\
         \x20 local dir=$1; shift\n\
         \x20 mkdir -p \"$dir\"\n\
         \x20 if [ -f \"$dir/config.toml\" ]; then\n\
         \x20   set -- {} train --resume --epochs {} --out \"$dir\"\n\
         \x20 fi\n\
         \x20 echo \"array task $SLURM_ARRAY_TASK_ID on $(hostname): $*\"\n\
         \x20 exec \"$@\" >> \"$dir/train.log\" 2>&1\n\
         }}\n\n",
        shell_quote(&exe.display().to_string()),
        f.epochs
    ));
    s.push_str("case \"${SLURM_ARRAY_TASK_ID:?submit this script with sbatch}\" in\n");
    for (i, (run, line)) in runs.iter().zip(list_lines(runs, exe)).enumerate() {
        s.push_str(&format!(
            "{i}) run {} {line} ;;\n",
            shell_quote(&run.dir.display().to_string())
        ));
    }
    s.push_str(&format!(
        "*) echo \"no run for array index $SLURM_ARRAY_TASK_ID (0-{})\" >&2; exit 2 ;;\nesac\n",
        runs.len().saturating_sub(1)
    ));
    Ok((s, logs))
}

/// `p` from `cwd` when it is relative.
pub(super) fn absolute(p: &Path, cwd: &Path) -> PathBuf {
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        cwd.join(p)
    }
}
