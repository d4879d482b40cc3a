//! `dexlfd sweep --engine ray`: the sweep's runs as Ray tasks, one per run.
//!
//! The runs are planned and their directories prepared exactly as for the local pool
//! ([`super::prepare`]: finished runs skipped, started runs resumed, unreadable ones left alone);
//! then this process becomes a Ray driver. Its embedded interpreter starts on `.venv-ray`
//! (Ray only, pinned in `python/requirements-ray.txt`; none of the simulators), connects to
//! the cluster at `--address` or starts a local instance on 127.0.0.1 for the duration, and
//! submits each run as a task asking for the sweep file's `[resources]`. Each task runs
//! `dexlfd train --resume --epochs E --out RUN` in the sweep's working directory, so the run
//! directories must be on storage every node sees, at the same path (as must the binary and
//! its `.venv`). Ctrl-C (or SIGTERM) cancels the submitted runs: each task stops its trainer
//! and the finished epochs stay; running the sweep again resumes them.

#![allow(unsafe_code)] // a libc call on the Ray driver's process; each block has its SAFETY note

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use dexlfd_python::{import_module, with_python, Module};
use pyo3::prelude::*;

use super::slurm::absolute;
use super::{failure, pool_status, prepare, PlannedRun, PoolSummary, Resources};
use crate::core::error::TrainError;
use crate::experiment::Progress;

const RAY_SWEEP: Module = Module {
    name: "dexlfd_ray_sweep",
    file: "python/dexlfd_py/ray_sweep.py",
    code: include_str!("../../../../python/dexlfd_py/ray_sweep.py"),
};

/// Where Ray is: `$DEXLFD_RAY_VENV`, else `.venv-ray` beside the checkout's `.venv`.
pub const RAY_VENV_ENV: &str = "DEXLFD_RAY_VENV";

/// How to reach Ray.
pub struct RayOptions {
    /// A running cluster (`HOST:PORT` of its head, or `auto` on one of its nodes);
    /// `None` starts a local instance on 127.0.0.1.
    pub address: Option<String>,
    /// Runs at the same time on the local instance (it gets `parallel x cpus` CPUs).
    pub parallel: usize,
}

fn ray_venv() -> Result<PathBuf, TrainError> {
    let venv = dexlfd_python::side_venv(RAY_VENV_ENV, ".venv-ray")
        .map_err(dexlfd_python::PythonError::from)?;
    if !venv.join("pyvenv.cfg").is_file() {
        return Err(TrainError::Run(format!(
            "Ray is not installed at {}: `make ray` installs the pinned Ray there (or set {RAY_VENV_ENV} to a Python 3.11 venv made from python/requirements-ray.txt)",
            venv.display()
        )));
    }
    Ok(venv)
}

static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    STOP.store(true, Ordering::SeqCst);
}

/// Ctrl-C and SIGTERM set [`STOP`] from now on (installed after Ray's own start-up, which
/// may set handlers of its own).
fn catch_stop_signals() {
    let handler = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
    // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
    unsafe {
        libc::signal(libc::SIGINT, handler);
        libc::signal(libc::SIGTERM, handler);
    }
}

/// Runs the unfinished runs of `runs` on Ray; the same summary as the local pool's.
pub fn run_pool(
    runs: &[PlannedRun],
    epochs: usize,
    exe: &Path,
    resources: &Resources,
    opts: &RayOptions,
    progress: &mut dyn Progress,
) -> Result<PoolSummary, TrainError> {
    let (todo, mut summary) = prepare(runs, epochs)?;
    if todo.is_empty() {
        return Ok(summary);
    }
    let venv = ray_venv()?;
    dexlfd_python::use_venv(&venv)?;
    let cwd = std::env::current_dir()
        .map_err(|e| TrainError::Run(format!("reading the working directory: {e}")))?;
    // The trainers see the sweep's own dexlfd settings (data directory, venv), not Ray's.
    let env: BTreeMap<String, String> = std::env::vars()
        .filter(|(k, _)| k.starts_with("DEXLFD_") && k != RAY_VENV_ENV)
        .collect();
    let where_ = opts
        .address
        .clone()
        .unwrap_or_else(|| "a local Ray instance on 127.0.0.1".into());
    let local_cpus = (opts.parallel.max(1) as u32) * resources.cpus;
    let sweep: Py<PyAny> = with_python(&format!("connecting to {where_}"), |py| {
        let m = import_module(py, &RAY_SWEEP)?;
        let s = m.getattr("Sweep")?.call1((
            opts.address.clone(),
            local_cpus,
            resources.cpus,
            resources.gpus,
            resources.memory_mb,
            cwd.display().to_string(),
            env,
        ))?;
        Ok(s.unbind())
    })?;
    catch_stop_signals();
    let cluster_cpus: f64 = with_python("reading the Ray cluster's resources", |py| {
        sweep.bind(py).call_method0("cluster_cpus")?.extract()
    })?;
    eprintln!(
        "ray: connected to {where_} ({cluster_cpus} CPUs; {} per run)",
        resources.cpus
    );
    let exe = exe.display().to_string();
    let epochs_s = epochs.to_string();
    with_python("submitting the runs to Ray", |py| {
        let s = sweep.bind(py);
        for (i, r) in todo.iter().enumerate() {
            let dir = absolute(&r.dir, &cwd).display().to_string();
            let argv = [
                exe.as_str(),
                "train",
                "--resume",
                "--epochs",
                &epochs_s,
                "--out",
                &dir,
            ];
            s.call_method1("submit", (i, argv.to_vec(), &dir))?;
        }
        Ok(())
    })?;
    progress.start(todo.len() as u64, 0, "runs");
    let mut ended = 0;
    let mut failures = Vec::new();
    while ended < todo.len() {
        if STOP.load(Ordering::SeqCst) {
            progress.finish();
            let cancelled: Vec<usize> = with_python("cancelling the Ray tasks", |py| {
                let c = sweep.bind(py).call_method1("cancel", (45.0,))?.extract()?;
                sweep.bind(py).call_method0("close")?;
                Ok(c)
            })?;
            let names: Vec<String> = cancelled
                .iter()
                .map(|&i| todo[i].dir.display().to_string())
                .collect();
            return Err(TrainError::Run(format!(
                "cancelled: {} unfinished runs stopped ({} ended before); their finished epochs are kept, and running the sweep again resumes them:\n  {}",
                names.len(),
                ended,
                names.join("\n  ")
            )));
        }
        let (done, started): (Vec<(usize, bool, String, String)>, usize) =
            with_python("waiting for the Ray tasks", |py| {
                sweep.bind(py).call_method1("poll", (0.5,))?.extract()
            })?;
        for (i, ok, why, tail) in done {
            ended += 1;
            progress.inc();
            if !ok {
                failures.push(failure(&todo[i].dir, &why, &tail));
            }
        }
        progress.status(&pool_status(started.saturating_sub(ended), failures.len()));
    }
    progress.finish();
    with_python("disconnecting from Ray", |py| {
        sweep.bind(py).call_method0("close")?;
        Ok(())
    })?;
    summary.failures = failures;
    Ok(summary)
}
