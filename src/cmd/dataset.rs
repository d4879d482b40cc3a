//! `dexlfd dataset`: inspect, check, repair and curate MCAP demo datasets.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context as _};
use clap::{Args, Subcommand};
use dexlfd_datasets::stats::{self, EpisodeFilter};
use dexlfd_datasets::validate::{repair, validate};
use dexlfd_datasets::*;

use super::progress;

#[derive(Debug, Args)]
pub struct DatasetArgs {
    #[command(subcommand)]
    command: DatasetCommand,
}

/// The formats `dexlfd dataset export|import` write and read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Format {
    /// Minari (arrow storage).
    Minari,
    /// LeRobot (v3.0: parquet, meta/), export only.
    Lerobot,
}

#[derive(Debug, Subcommand)]
enum DatasetCommand {
    /// What dataset.json says: task, episodes, success rate, mean return.
    Info {
        dir: PathBuf,
        /// JSON: {task, episodes, success_rate, mean_return, total_steps, schema_version, robot_hash, sources}.
        #[arg(long)]
        json: bool,
    },
    /// Reads every episode and checks it against dataset.json; exits non-zero if anything is wrong.
    Validate {
        dir: PathBuf,
        /// Fix what a crash leaves: move partial and unreadable files to quarantine/, index
        /// finished episodes that dataset.json misses, drop entries without files.
        #[arg(long)]
        repair: bool,
        /// JSON: {episodes, finished, partial, valid, problems[, repair]}.
        #[arg(long)]
        json: bool,
    },
    /// Success rate, returns, lengths and the goal-distance histogram d(g_init, g_o).
    Stats {
        dir: PathBuf,
        #[arg(long, default_value_t = 10)]
        bins: usize,
        /// Also draw the goal-distance and return histograms into this PNG.
        #[arg(long)]
        png: Option<PathBuf>,
        #[arg(long)]
        json: bool,
    },
    /// Copies the episodes of several datasets (same task and dimensions) into a new one.
    Merge {
        /// The new dataset.
        #[arg(long)]
        out: PathBuf,
        inputs: Vec<PathBuf>,
    },
    /// Copies the episodes that pass the filters into a new dataset.
    Filter {
        input: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// Only successful episodes.
        #[arg(long, conflicts_with = "failed")]
        success: bool,
        /// Only failed episodes.
        #[arg(long)]
        failed: bool,
        #[arg(long)]
        min_return: Option<f64>,
        #[arg(long)]
        max_return: Option<f64>,
        /// Only episodes of this source kind (video, lmc, keypoints, policy, scripted, synthetic).
        #[arg(long)]
        source: Option<String>,
    },
    /// Writes synthetic Shadow-hand episodes (random smooth joint motion, the block-rotate
    /// layout): for trying the tools, benchmarks and tests.
    Synth {
        #[arg(long)]
        out: PathBuf,
        #[arg(long, default_value_t = 5)]
        episodes: usize,
        /// Env steps per episode.
        #[arg(long, default_value_t = 99)]
        steps: u32,
        /// Sleep between steps (to simulate a live recording).
        #[arg(long, default_value_t = 0)]
        step_delay_ms: u64,
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
    /// Writes the dataset in another format: `minari` (a Minari dataset, arrow storage, under
    /// the --out folder as Minari's datasets folder; load it with `MINARI_DATASETS_PATH=OUT`
    /// and `minari.load_dataset(ID)`), or `lerobot` (a LeRobot v3.0 dataset in the new folder
    /// --out, written by LeRobot in `.venv-lerobot` (`make lerobot`); load it with
    /// `LeRobotDataset(ID, root=OUT)`; ID defaults to `dexlfd/<out folder name>`).
    Export {
        dir: PathBuf,
        #[arg(long)]
        format: Format,
        /// Minari: the datasets folder to write into; LeRobot: the new dataset's folder.
        #[arg(long)]
        out: PathBuf,
        /// The dataset id: Minari `namespace/name-vN` (default `dexlfd/<dataset folder name>-v0`),
        /// LeRobot `user/name` (default `dexlfd/<out folder name>`).
        #[arg(long)]
        id: Option<String>,
    },
    /// Reads a dataset of another format into a new dexlfd dataset: `minari` (the episodes'
    /// goal-env observations and actions; rewards and successes are the task's own).
    Import {
        /// The dataset id in the source format.
        id: String,
        #[arg(long)]
        format: Format,
        /// The source's datasets folder (Minari: `MINARI_DATASETS_PATH`).
        #[arg(long)]
        root: PathBuf,
        /// The dexlfd task the episodes are of; default: from the source's environment
        /// (`dexlfd/...` Gymnasium ids).
        #[arg(long)]
        task: Option<String>,
        /// The task's configuration (JSON), as the episodes were made with it.
        #[arg(long)]
        task_config: Option<String>,
        /// The new dataset.
        #[arg(long)]
        out: PathBuf,
    },
}

pub fn run(args: DatasetArgs) -> anyhow::Result<()> {
    match args.command {
        DatasetCommand::Info { dir, json } => {
            let index = DatasetIndex::read(&dir)?;
            let i = stats::info(&index);
            if json {
                println!("{}", serde_json::to_string_pretty(&i)?);
            } else {
                print!("{}", i.to_text(&dir));
            }
        }
        DatasetCommand::Validate {
            dir,
            repair: fix,
            json,
        } => {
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
                    println!("run `dexlfd dataset validate --repair {}` to fix (nothing finished is deleted)", dir.display());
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
        }
        DatasetCommand::Stats {
            dir,
            bins,
            png,
            json,
        } => {
            let r = DatasetReader::open(&dir)?;
            let s = stats::stats(&r, bins)?;
            if let Some(p) = &png {
                dexlfd_imitation::figures::dataset_histograms(p, &s)?;
            }
            if json {
                println!("{}", serde_json::to_string_pretty(&s)?);
            } else {
                print!("{}", s.to_text(&dir, &r.index().goal_distance));
                if let Some(p) = &png {
                    println!("histograms: {}", p.display());
                }
            }
        }
        DatasetCommand::Merge { out, inputs } => {
            if inputs.is_empty() {
                bail!("nothing to merge: give the input dataset directories");
            }
            let refs: Vec<&Path> = inputs.iter().map(|p| p.as_path()).collect();
            let n = stats::merge(&refs, &out)?;
            println!(
                "{n} episodes from {} datasets -> {}",
                inputs.len(),
                out.display()
            );
        }
        DatasetCommand::Filter {
            input,
            out,
            success,
            failed,
            min_return,
            max_return,
            source,
        } => {
            let f = EpisodeFilter {
                success: if success {
                    Some(true)
                } else if failed {
                    Some(false)
                } else {
                    None
                },
                min_return,
                max_return,
                source_kind: source,
            };
            let n = stats::filter(&input, &out, &f)?;
            println!("{n} episodes kept -> {}", out.display());
        }
        DatasetCommand::Synth {
            out,
            episodes,
            steps,
            step_delay_ms,
            seed,
        } => {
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
        }
        DatasetCommand::Export {
            dir,
            format,
            out,
            id,
        } => match format {
            Format::Minari => super::minari::export(&dir, &out, id)?,
            Format::Lerobot => super::lerobot::export(&dir, &out, id)?,
        },
        DatasetCommand::Import {
            id,
            format,
            root,
            task,
            task_config,
            out,
        } => {
            if format != Format::Minari {
                bail!("dexlfd dataset import reads Minari datasets (--format minari); LeRobot is export only");
            }
            super::minari::import(&id, &root, task, task_config.as_deref(), &out)?
        }
    }
    Ok(())
}
