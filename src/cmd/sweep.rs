//! `dexlfd sweep`: tasks x methods x seeds x demo sets as `dexlfd train` processes in a local
//! pool (at most one per core by default), resumable, then compared per task (the planner,
//! the pool and the comparison are `dexlfd_imitation::experiment::sweep`).
//!
//! Each run is an ordinary run directory, `<out>/<task>/<label>-s<seed>`, so the same sweep
//! maps onto a cluster engine one run per job: `dexlfd sweep --config F --list` prints one
//! `dexlfd train` command line per run (a Slurm array job runs line `$SLURM_ARRAY_TASK_ID`;
//! a Ray or Kubernetes job runs one line each), and `dexlfd sweep --config F --compare-only`
//! writes the comparisons once they are done.

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{bail, Context as _};
use clap::Args;
use dexlfd_imitation::experiment::report::markdown;
use dexlfd_imitation::experiment::sweep::{
    compare_tasks, plan, run_pool, train_command, SweepFile,
};

use super::Bar;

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
    if a.list {
        for r in &runs {
            let words: Vec<String> = train_command(r).iter().map(|s| shell_quote(s)).collect();
            println!(
                "{} {}",
                shell_quote(&exe.display().to_string()),
                words.join(" ")
            );
        }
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
        eprintln!(
            "sweep: {} runs, {} finished (skipped), {unfinished} to run, {parallel} at a time; logs in each run's train.log",
            runs.len(),
            runs.len() - unfinished,
        );
        let epochs = f.epochs.to_string();
        let trainer = |dir: &Path| {
            let mut c = Command::new(&exe);
            c.args(["train", "--resume", "--epochs", &epochs, "--out"])
                .arg(dir);
            c
        };
        let s = run_pool(&runs, f.epochs, parallel, &trainer, &mut Bar::new())?;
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
