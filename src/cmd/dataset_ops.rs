//! The bodies of `dexlfd dataset validate`, `stats` and `synth` (`super::dataset` parses).

use std::path::PathBuf;

use anyhow::{bail, Context as _};
use dexlfd_datasets::stats;
use dexlfd_datasets::validate::{repair, validate};
use dexlfd_datasets::DatasetReader;

use super::progress;

/// `dexlfd dataset validate [--repair]`: the report, and the repair when asked.
pub(super) fn validate_dataset(dir: PathBuf, fix: bool, json: bool) -> anyhow::Result<()> {
    let mut report = validate(&dir)?;
    let mut repaired = None;
    if fix && !report.valid {
        repaired = Some(repair(&dir)?);
        report = validate(&dir)?;
    }
    if json {
        let mut v = serde_json::to_value(&report)?;
        if let Some(r) = &repaired {
            v["repair"] = serde_json::to_value(r)?;
        }
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        if let Some(r) = &repaired {
            for f in &r.quarantined {
                println!("moved to quarantine: {f}");
            }
            for f in &r.added {
                println!("indexed: {f}");
            }
            for f in &r.dropped {
                println!("dropped from the index (no file): {f}");
            }
        }
        println!(
            "{}: {} indexed, {} finished episode files intact, {} partial -> {}",
            dir.display(),
            report.episodes,
            report.finished,
            report.partial,
            if report.valid { "valid" } else { "NOT valid" }
        );
        for p in &report.problems {
            println!("  {} [{}]: {}", p.file, p.kind, p.message);
        }
        if !report.valid && !fix {
            println!(
                "run `dexlfd dataset validate --repair {}` to fix (nothing finished is deleted)",
                dir.display()
            );
        }
    }
    if !report.valid {
        bail!(
            "{} is not a valid dataset ({} problem(s) above){}",
            dir.display(),
            report.problems.len(),
            if fix {
                ""
            } else {
                "; `dexlfd dataset validate --repair` fixes it"
            }
        );
    }
    Ok(())
}

/// `dexlfd dataset stats`: the statistics, as text, JSON or histograms.
pub(super) fn stats(
    dir: PathBuf,
    bins: usize,
    png: Option<PathBuf>,
    json: bool,
) -> anyhow::Result<()> {
    let r = DatasetReader::open(&dir)?;
    let s = stats::stats(&r, bins)?;
    if let Some(p) = &png {
        dexlfd_imitation::experiment::figures::dataset_histograms(p, &s)?;
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&s)?);
    } else {
        print!("{}", s.to_text(&dir, &r.index().goal_distance));
        if let Some(p) = &png {
            println!("histograms: {}", p.display());
        }
    }
    Ok(())
}

/// `dexlfd dataset synth`: a synthetic dataset with a progress bar.
pub(super) fn synth(
    out: PathBuf,
    episodes: usize,
    steps: u32,
    step_delay_ms: u64,
    seed: u64,
) -> anyhow::Result<()> {
    let bar = progress(episodes as u64, "episodes");
    let n = dexlfd_teleop::synth_dataset::write(
        &out,
        episodes,
        steps,
        step_delay_ms,
        seed,
        &mut || bar.inc(1),
    )
    .with_context(|| format!("dataset {}", out.display()))?;
    bar.finish_and_clear();
    println!("{n} synthetic episodes -> {}", out.display());
    Ok(())
}
