//! A sweep's runs as shell command lines (`dexlfd sweep --list`) and as a Slurm job array
//! (`dexlfd sweep --engine slurm --emit FILE`).

use std::path::{Path, PathBuf};

use super::{train_command, PlannedRun, SweepFile};
use crate::core::error::TrainError;

/// `s` as one shell word.
pub fn shell_quote(s: &str) -> String {
    if s.chars()
        .all(|c| c.is_ascii_alphanumeric() || "-_./:=@".contains(c))
    {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

/// `--list`: one self-contained `dexlfd train` command line per run.
pub fn list_lines(runs: &[PlannedRun], exe: &Path) -> Vec<String> {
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
pub fn slurm_script(
    config: &Path,
    f: &SweepFile,
    runs: &[PlannedRun],
    exe: &Path,
    parallel: Option<usize>,
) -> Result<(String, PathBuf), TrainError> {
    let cwd = std::env::current_dir()
        .map_err(|e| TrainError::Run(format!("reading the working directory: {e}")))?;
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
pub fn absolute(p: &Path, cwd: &Path) -> PathBuf {
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        cwd.join(p)
    }
}
