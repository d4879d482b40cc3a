//! `dexlfd record`: a recorded hand (video, Leap Motion log, keypoints) -> demo dataset; the
//! options and the session it shares with `dexlfd teleop` are `super::session`, the operator
//! source `super::operator`. The recording itself is assembled by `dexlfd_teleop::recording`.

use std::path::PathBuf;

use anyhow::bail;
use clap::Args;
use dexlfd_teleop::lmc::HandChoice;
use dexlfd_teleop::source::{HandSource, Replay, VideoSource};

use super::operator::{operator_source, OperatorOptions};
use super::session::with_tee;
use super::session_options::{tracker_config, SessionOptions};

#[derive(Debug, Args)]
pub struct RecordArgs {
    /// A video file (any OpenCV decodes) through MediaPipe Hands.
    #[arg(long, group = "input")]
    video: Option<PathBuf>,
    /// A Leap Motion frame log (JSON Lines, one service frame per line).
    #[arg(long, group = "input")]
    lmc_log: Option<PathBuf>,
    /// A keypoint log (.jsonl) or MediaPipe-style .npz arrays.
    #[arg(long, group = "input")]
    keypoints: Option<PathBuf>,
    /// A goal-directed operator instead of a recorded hand: `operator:POLICY`, a trained run
    /// (its `policy.json`) or one of its kept epochs (`RUN/policies/epoch-NNN.json`, its
    /// skill). It watches the simulation and the episode's real target; its joint targets are
    /// drawn as a hand image, tracked by MediaPipe and retargeted, as a person's hand would
    /// be. No hindsight goals; needs --episodes.
    #[arg(long, group = "input")]
    source: Option<String>,
    #[command(flatten)]
    operator: OperatorOptions,
    #[command(flatten)]
    session: SessionOptions,
}

pub fn record(a: RecordArgs) -> anyhow::Result<()> {
    let o = &a.session;
    let rule = o.retarget.handedness;
    let mut source: Box<dyn HandSource> = if let Some(v) = &a.video {
        Box::new(VideoSource::file(v, &tracker_config(o), rule)?)
    } else if let Some(l) = &a.lmc_log {
        Box::new(Replay::lmc_log(l, HandChoice::PreferRight)?)
    } else if let Some(k) = &a.keypoints {
        Box::new(Replay::keypoints(k, rule)?)
    } else if let Some(spec) = &a.source {
        Box::new(operator_source(spec, &a.operator, o)?)
    } else {
        bail!(
            "record needs one input: --video FILE, --lmc-log FILE, --keypoints FILE or --source \
             operator:POLICY"
        );
    };
    with_tee(source.as_mut(), o, false, None)
}
