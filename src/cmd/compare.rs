//! `dexlfd compare`: learning curves of several methods and the thesis's stage-improvement
//! t-tests against a baseline (protocol in `dexlfd_imitation::experiment::stats`, the report in
//! `dexlfd_imitation::experiment::compare`).

use std::path::PathBuf;

use anyhow::bail;
use clap::Args;
use dexlfd_imitation::experiment::compare::{compare_runs, markdown};
use dexlfd_imitation::experiment::stats::Band;

#[derive(Debug, Args)]
pub struct CompareArgs {
    /// Run directories of `dexlfd train`, or directories holding them (one level down).
    #[arg(required = true)]
    runs: Vec<PathBuf>,
    /// The method (or run label) the others are compared with.
    #[arg(long, default_value = "her")]
    baseline: String,
    /// Epochs per stage (thesis: 10; 5 for short tasks).
    #[arg(long, default_value_t = 10)]
    stage_epochs: usize,
    /// Band of the curves: std (mean ± std) or iqr (median, 25th-75th percentile).
    #[arg(long, default_value = "std")]
    band: String,
    /// Output directory: curves{,_env_steps,_wall}.{png,svg}, stages.md, stages.csv,
    /// comparison.json.
    #[arg(long, default_value = "compare")]
    out: PathBuf,
    /// Print the comparison as JSON: {baseline, methods: {NAME: {seeds, final_mean, stages:
    /// [{stage, mean, std, p_value, p_value_seeds, p_value_pooled, significant}]}}, warnings}.
    #[arg(long)]
    json: bool,
}

pub fn run(a: CompareArgs) -> anyhow::Result<()> {
    let kind = match a.band.as_str() {
        "std" => Band::MeanStd,
        "iqr" => Band::MedianIqr,
        b => bail!("unknown --band '{b}' (std, iqr)"),
    };
    let report = compare_runs(&a.runs, &a.baseline, a.stage_epochs, kind, &a.out)?;
    for w in &report.warnings {
        eprintln!("warning: {w}");
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", markdown(&report));
        println!(
            "\n{}: curves.png/.svg (also against env steps and wall-clock time), stages.md, stages.csv, comparison.json",
            a.out.display()
        );
    }
    Ok(())
}
