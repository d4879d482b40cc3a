//! `dexlfd demos compare`: several demonstration datasets side by side (thesis Fig. 4.6): the
//! distribution of the goal distance d(g_init, g_o) each covers and their mean returns.

use std::path::PathBuf;

use anyhow::bail;
use clap::{Args, Subcommand};
use dexlfd_datasets::stats;
use dexlfd_datasets::DatasetReader;
use serde::Serialize;

#[derive(Debug, Args)]
pub struct DemosArgs {
    #[command(subcommand)]
    command: DemosCommand,
}

#[derive(Debug, Subcommand)]
enum DemosCommand {
    /// Goal-distance histograms and mean returns of several datasets of one task.
    Compare {
        /// Dataset directories.
        #[arg(required = true)]
        datasets: Vec<PathBuf>,
        /// Histogram bins (shared by all datasets).
        #[arg(long, default_value_t = 20)]
        bins: usize,
        /// The figure (.png or .svg).
        #[arg(long, default_value = "demos_compare.png")]
        png: PathBuf,
        /// JSON: a list of {dataset, task, episodes, success_rate, mean_return, std_return,
        /// mean_goal_distance, histogram: {edges, counts}}.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Debug, Serialize)]
struct Row {
    dataset: String,
    task: String,
    episodes: usize,
    success_rate: f64,
    mean_return: f64,
    std_return: f64,
    mean_goal_distance: f64,
    histogram: stats::Histogram,
}

pub fn run(a: DemosArgs) -> anyhow::Result<()> {
    let DemosCommand::Compare {
        datasets,
        bins,
        png,
        json,
    } = a.command;
    let mut all = Vec::new();
    for d in &datasets {
        let reader = DatasetReader::open(d)?;
        let s = stats::stats(&reader, bins.max(1))?;
        all.push((
            d.display().to_string(),
            format!("{:?}", reader.index().goal_distance),
            s,
        ));
    }
    let (task, rule) = (all[0].2.task.clone(), all[0].1.clone());
    for (name, r, s) in &all {
        if s.task != task || *r != rule {
            bail!(
                "{name} holds demonstrations of '{}', {} of '{task}': compare datasets of one task",
                s.task,
                all[0].0
            );
        }
    }
    // Shared bins from 0 to the largest finite distance.
    let top = all
        .iter()
        .flat_map(|(_, _, s)| s.goal_distances.iter().copied())
        .filter(|d| d.is_finite())
        .fold(0.0, f64::max)
        .max(1e-9);
    let rows: Vec<Row> = all
        .iter()
        .map(|(name, _, s)| Row {
            dataset: name.clone(),
            task: s.task.clone(),
            episodes: s.episodes,
            success_rate: s.success_rate,
            mean_return: s.mean_return,
            std_return: s.std_return,
            mean_goal_distance: s.mean_goal_distance,
            histogram: stats::Histogram::new(&s.goal_distances, bins.max(1), 0.0, top),
        })
        .collect();
    let shares: Vec<(String, Vec<f64>)> = rows
        .iter()
        .map(|r| {
            let n = r.histogram.counts.iter().sum::<usize>().max(1) as f64;
            (
                r.dataset.clone(),
                r.histogram.counts.iter().map(|&c| c as f64 / n).collect(),
            )
        })
        .collect();
    let returns: Vec<(String, f64, f64)> = rows
        .iter()
        .map(|r| (r.dataset.clone(), r.mean_return, r.std_return))
        .collect();
    dexlfd_imitation::experiment::figures::demo_sets(
        &png,
        &rows[0].histogram.edges,
        &shares,
        &returns,
    )?;
    if json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    } else {
        println!("demonstrations of {task}:");
        println!("| dataset | episodes | success | mean return | std | mean d(g_init, g_o) |");
        println!("|---|---|---|---|---|---|");
        for r in &rows {
            println!(
                "| {} | {} | {:.0}% | {:.2} | {:.2} | {:.3} |",
                r.dataset,
                r.episodes,
                100.0 * r.success_rate,
                r.mean_return,
                r.std_return,
                r.mean_goal_distance
            );
        }
        println!("figure: {}", png.display());
    }
    Ok(())
}
