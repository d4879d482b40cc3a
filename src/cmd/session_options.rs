//! The options `dexlfd record` and `dexlfd teleop` share, and the recording's and the
//! tracker's settings made from them.

use std::path::PathBuf;

use anyhow::Context as _;
use clap::Args;
use dexlfd_teleop::recording::RecordingSettings;
use dexlfd_teleop::session::{Boundaries, SessionConfig};
use dexlfd_teleop::tracking::TrackerConfig;

use super::retarget::{filter_config, RetargetOptions};

/// What `record` and `teleop` share.
#[derive(Debug, Args, Clone)]
pub struct SessionOptions {
    /// Shadow task (shadow-block-rotate-z|parallel|xyz, shadow-reach).
    #[arg(long, default_value = "shadow-block-rotate-z")]
    pub(super) task: String,
    /// Task configuration as JSON (fields of the task's config).
    #[arg(long)]
    pub(super) task_config: Option<String>,
    /// Episode i uses env seed SEED + i.
    #[arg(long, default_value_t = 0)]
    pub(super) seed: u64,
    /// Stop after N complete episodes (default: when the source ends).
    #[arg(long)]
    pub(super) episodes: Option<usize>,
    /// Output dataset directory (created, or appended to when it is a dataset of the task).
    #[arg(long)]
    pub(super) out: PathBuf,
    /// Episode boundaries: horizon (back to back) or markers (from the keypoint log).
    #[arg(long, default_value = "horizon")]
    pub(super) boundaries: Boundaries,
    /// Write unsuccessful episodes too.
    #[arg(long)]
    pub(super) keep_failures: bool,
    /// Each episode's goal becomes the block orientation it reached (when the block stayed in
    /// the hand): turns any hand motion into demos, marked as such in the metadata.
    #[arg(long)]
    pub(super) hindsight_goals: bool,
    /// Tracking loss: hold the last pose for up to N control steps, then end the episode as
    /// failed.
    #[arg(long, default_value_t = 12)]
    pub(super) hold_steps: usize,
    /// Calibrate the hand scale on the first N frames with a hand (open, flat hand).
    #[arg(long)]
    pub(super) calibrate: Option<usize>,
    #[command(flatten)]
    pub(super) retarget: RetargetOptions,
    /// Keypoint filter: one-euro, low-pass or none.
    #[arg(long, default_value = "one-euro")]
    pub(super) filter: String,
    /// MediaPipe Hands model complexity (0 lite, 1 full).
    #[arg(long, default_value_t = 1)]
    pub(super) model_complexity: u8,
    /// MediaPipe minimum detection confidence.
    #[arg(long, default_value_t = 0.5)]
    pub(super) min_detection_confidence: f64,
    /// Also write every source frame to this keypoint log (.jsonl), to replay exactly.
    #[arg(long)]
    pub(super) save_keypoints: Option<PathBuf>,
    /// Who demonstrated (episode metadata).
    #[arg(long, default_value = "")]
    pub(super) operator: String,
    /// Also store the scene's camera frames (PyBullet's TinyRenderer, 320 x 240 JPEG) with
    /// each step, shown in rerun beside the 3D view.
    #[arg(long)]
    pub(super) render: bool,
    /// Print the session statistics as JSON at the end.
    #[arg(long)]
    pub(super) json: bool,
}

/// The recording's settings from the command line.
pub(super) fn recording_settings(o: &SessionOptions) -> anyhow::Result<RecordingSettings> {
    let task_config: serde_json::Value = match &o.task_config {
        Some(t) if !t.trim().is_empty() => {
            serde_json::from_str(t).with_context(|| format!("--task-config is not JSON: {t}"))?
        }
        _ => serde_json::Value::Null,
    };
    Ok(RecordingSettings {
        task: o.task.clone(),
        task_config,
        method: o.retarget.method,
        scale: o.retarget.scale,
        wrist: o.retarget.wrist,
        filter: filter_config(&o.filter)?,
        session: SessionConfig {
            seed: o.seed,
            episodes: o.episodes,
            boundaries: o.boundaries,
            keep_failures: o.keep_failures,
            hindsight_goals: o.hindsight_goals,
            hold_steps: o.hold_steps,
            calibrate_frames: o.calibrate,
            operator: o.operator.clone(),
            render: o.render,
        },
        out: o.out.clone(),
    })
}

pub(super) fn tracker_config(o: &SessionOptions) -> TrackerConfig {
    TrackerConfig {
        model_complexity: o.model_complexity,
        min_detection_confidence: o.min_detection_confidence,
        ..TrackerConfig::default()
    }
}
