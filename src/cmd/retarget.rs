//! `dexlfd retarget`: keypoint file -> Shadow hand joint targets, offline.

use std::path::PathBuf;

use clap::Args;
use dexlfd_retarget::filter::FilterConfig;
use dexlfd_retarget::retargeter::WristMode;
use dexlfd_retarget::{Method, RetargetConfig};
use dexlfd_teleop::keypoints::HandednessRule;
use dexlfd_teleop::offline::{retarget_file, OfflineSettings};

use super::progress;

/// Shared retargeting options (also used by `dexlfd bench retarget`).
#[derive(Debug, Args, Clone)]
pub struct RetargetOptions {
    /// Objective: vector, dexpilot or position.
    #[arg(long, default_value = "vector")]
    pub method: Method,
    /// Human -> robot length scale (ignored with --calibrate).
    #[arg(long, default_value_t = dexlfd_retarget::retargeter::DEFAULT_SCALE)]
    pub scale: f64,
    /// How tracker handedness labels map to the true hand: flip (MediaPipe on ordinary,
    /// unmirrored video), as-labeled, right, left.
    #[arg(long, default_value = "flip")]
    pub handedness: HandednessRule,
    /// Wrist joints: neutral, or from-orientation (the palm's turn from its orientation in the
    /// calibration frames; needs --calibrate).
    #[arg(long, default_value = "neutral")]
    pub wrist: WristMode,
}

#[derive(Debug, Args)]
pub struct RetargetArgs {
    /// Keypoints: a MediaPipe-style .npz (world_landmarks, detected, handedness, fps) or a
    /// dexlfd keypoint log (.jsonl).
    #[arg(long)]
    keypoints: PathBuf,
    /// Output joint targets: .csv or .npz.
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    options: RetargetOptions,
    /// Keypoint filter: one-euro, low-pass or none.
    #[arg(long, default_value = "one-euro")]
    filter: String,
    /// Calibrate scale and wrist reference on the first N frames with a hand (open, flat hand).
    #[arg(long)]
    calibrate: Option<usize>,
}

pub fn filter_config(name: &str) -> anyhow::Result<FilterConfig> {
    name.parse().map_err(anyhow::Error::msg)
}

pub fn run(args: RetargetArgs) -> anyhow::Result<()> {
    let settings = OfflineSettings {
        handedness: args.options.handedness,
        retarget: RetargetConfig {
            method: args.options.method,
            scale: args.options.scale,
            wrist: args.options.wrist,
            ..Default::default()
        },
        filter: filter_config(&args.filter)?,
        calibrate: args.calibrate,
    };
    let bar = progress(0, "retargeting");
    let s = retarget_file(&args.keypoints, &args.out, &settings, &mut |i, n| {
        bar.set_length(n as u64);
        bar.set_position(i as u64);
    });
    bar.finish_and_clear();
    let s = s?;
    if let Some((scale, frames)) = s.calibration {
        eprintln!("calibrated on {frames} frames: scale {scale:.3}");
    }
    println!(
        "{} frames -> {} rows in {} ({} held over missing hands, {} before the first hand skipped); {:.1} solver iterations per frame, {} not converged",
        s.frames,
        s.rows,
        args.out.display(),
        s.held,
        s.skipped,
        s.mean_iterations,
        s.unconverged
    );
    Ok(())
}
