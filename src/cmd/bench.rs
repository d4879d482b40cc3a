//! `dexlfd bench`: benchmarks that need real data or the whole stack.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::bail;
use clap::{Args, Subcommand};
use dexlfd_retarget::{Method, RetargetConfig, Retargeter};
use dexlfd_sim::robot::{shadow_model, ModelSource};
use dexlfd_teleop::keypoints::{read_keypoints, HandednessRule};
use serde::Serialize;

#[derive(Debug, Args)]
pub struct BenchArgs {
    #[command(subcommand)]
    command: BenchCommand,
}

#[derive(Debug, Subcommand)]
enum BenchCommand {
    /// Retargeting time per frame and tip-vector error on recorded keypoints.
    Retarget {
        /// Keypoints (.npz or .jsonl); default ../shared/data/human_hand_video.mediapipe.npz.
        #[arg(long)]
        keypoints: Option<PathBuf>,
        /// Passes over the frames (timings pool all passes; each pass starts cold).
        #[arg(long, default_value_t = 3)]
        repeat: usize,
        /// Print JSON: a list of {method, frames, median_us, p95_us, tip_vector_error_mm}.
        #[arg(long)]
        json: bool,
    },
}

/// The shared real-hand recording, relative to the project root.
pub const SHARED_KEYPOINTS: &str = "../shared/data/human_hand_video.mediapipe.npz";

#[derive(Debug, Serialize)]
struct RetargetBench {
    method: String,
    frames: usize,
    median_us: f64,
    p95_us: f64,
    tip_vector_error_mm: f64,
    mean_iterations: f64,
    converged_fraction: f64,
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i]
}

pub fn run(args: BenchArgs) -> anyhow::Result<()> {
    match args.command {
        BenchCommand::Retarget {
            keypoints,
            repeat,
            json,
        } => {
            let path = match keypoints {
                Some(p) => p,
                None => {
                    let p = PathBuf::from(SHARED_KEYPOINTS);
                    if !p.is_file() {
                        eprintln!("skipping the retargeting benchmark: {SHARED_KEYPOINTS} not found (run from the project root with ../shared beside it, or pass --keypoints)");
                        if json {
                            println!("[]");
                        }
                        return Ok(());
                    }
                    p
                }
            };
            let frames = read_keypoints(&path, HandednessRule::Flip)?;
            let hands: Vec<_> = frames.iter().filter_map(|f| f.hand.clone()).collect();
            if hands.is_empty() {
                bail!("{}: no frame has a hand", path.display());
            }
            let model = shadow_model(&ModelSource::default())?;
            let mut results = Vec::new();
            for method in [Method::Vector, Method::DexPilot] {
                let config = RetargetConfig {
                    method,
                    scale: 1.2,
                    ..Default::default()
                };
                let mut r = Retargeter::new(&model.model, config)?;
                let mut times_us = Vec::with_capacity(hands.len() * repeat);
                let mut err_sum = 0.0;
                let mut iters = 0usize;
                let mut converged = 0usize;
                for pass in 0..repeat.max(1) {
                    r.reset();
                    for h in &hands {
                        let t0 = Instant::now();
                        let out = r.retarget(h)?;
                        times_us.push(t0.elapsed().as_secs_f64() * 1e6);
                        if pass == 0 {
                            err_sum += r.tip_vector_error(h, &out.joints, 1.2)?;
                            iters += out.iterations;
                            converged += out.converged as usize;
                        }
                    }
                }
                times_us.sort_by(f64::total_cmp);
                results.push(RetargetBench {
                    method: method.to_string(),
                    frames: hands.len(),
                    median_us: percentile(&times_us, 0.5),
                    p95_us: percentile(&times_us, 0.95),
                    tip_vector_error_mm: err_sum / hands.len() as f64 * 1e3,
                    mean_iterations: iters as f64 / hands.len() as f64,
                    converged_fraction: converged as f64 / hands.len() as f64,
                });
            }
            if json {
                println!("{}", serde_json::to_string_pretty(&results)?);
            } else {
                println!(
                    "{} ({} frames with a hand, {} passes)",
                    path.display(),
                    hands.len(),
                    repeat
                );
                println!(
                    "{:<9} {:>10} {:>10} {:>14} {:>8} {:>10}",
                    "method", "median us", "p95 us", "tip err (mm)", "iters", "converged"
                );
                for b in &results {
                    println!(
                        "{:<9} {:>10.1} {:>10.1} {:>14.2} {:>8.1} {:>9.1}%",
                        b.method,
                        b.median_us,
                        b.p95_us,
                        b.tip_vector_error_mm,
                        b.mean_iterations,
                        100.0 * b.converged_fraction
                    );
                }
                println!("reference (dex-retargeting 0.5.0, same data, ../shared/data/README.md): vector 4.7 ms / 16.6 mm, DexPilot 9.4 ms / 15.3 mm");
            }
            Ok(())
        }
    }
}
