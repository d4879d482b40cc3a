//! `dexlfd dataset`: inspect, check, repair and curate MCAP demo datasets.

use std::path::Path;

use anyhow::bail;
use clap::Args;
use dexlfd_datasets::stats::{self, EpisodeFilter};
use dexlfd_datasets::*;

use dexlfd_interop::{lerobot, minari};

use super::dataset_args::{DatasetCommand, Format};
use super::{dataset_ops, Bar};

#[derive(Debug, Args)]
pub struct DatasetArgs {
    #[command(subcommand)]
    command: DatasetCommand,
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
        } => dataset_ops::validate_dataset(dir, fix, json)?,
        DatasetCommand::Stats {
            dir,
            bins,
            png,
            json,
        } => dataset_ops::stats(dir, bins, png, json)?,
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
        } => dataset_ops::synth(out, episodes, steps, step_delay_ms, seed)?,
        DatasetCommand::Export {
            dir,
            format,
            out,
            id,
        } => match format {
            Format::Minari => minari::export(&dir, &out, id, &mut Bar::new())?,
            Format::Lerobot => lerobot::export(&dir, &out, id, &mut Bar::new())?,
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
            minari::import(&id, &root, task, task_config.as_deref(), &out)?
        }
    }
    Ok(())
}
