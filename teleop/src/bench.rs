//! Speeds of the teleop side, for `dexlfd bench record` and `dexlfd bench retarget`: a
//! recording of videos end to end (MediaPipe, retargeting, physics, the dataset), and the
//! retargeting objectives on a keypoint file, each on the installed Shadow hand.

use std::path::{Path, PathBuf};

use dexlfd_retarget::bench::RetargetSpeed;
use serde::Serialize;

use crate::keypoints::{read_keypoints, HandednessRule, KeypointFileError};
use crate::recording::{Recording, RecordingError, RecordingSettings};
use crate::source::{SourceError, VideoSource};
use crate::synthetic::{write_hand_video, FixtureError};
use crate::tracking::{RenderConfig, TrackerConfig};

/// Errors of a benchmark.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error(transparent)]
    Fixture(#[from] FixtureError),
    #[error(transparent)]
    Source(#[from] SourceError),
    #[error(transparent)]
    Recording(#[from] RecordingError),
    #[error(transparent)]
    Keypoints(#[from] KeypointFileError),
    #[error(transparent)]
    Robot(#[from] dexlfd_sim::robot::RobotError),
    #[error(transparent)]
    Retarget(#[from] dexlfd_retarget::RetargetError),
    #[error("{}: no frame has a hand", .0.display())]
    NoHand(PathBuf),
    #[error("the benchmark's scratch folder {}: {source}", path.display())]
    Scratch {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

/// One video recorded end to end.
#[derive(Debug, Clone, Serialize)]
pub struct RecordSpeed {
    pub video: String,
    pub frames: usize,
    pub video_secs: f64,
    pub wall_secs: f64,
    pub real_time_factor: f64,
    pub frames_per_sec: f64,
    pub detection_rate: f64,
    pub episodes: usize,
    pub written: usize,
    pub tracker_ms_per_frame: f64,
    pub physics_secs: f64,
    pub overhead_pct: f64,
}

/// Records `video` into a fresh dataset at `out` as `dexlfd record --video VIDEO --out OUT
/// --hindsight-goals --calibrate 10` does, quietly.
pub fn record_video(video: &Path, out: &Path) -> Result<crate::session::SessionStats, BenchError> {
    let mut settings = RecordingSettings::new(out);
    settings.session.hindsight_goals = true;
    settings.session.calibrate_frames = Some(10);
    let mut source = VideoSource::file(video, &TrackerConfig::default(), HandednessRule::Flip)?;
    Ok(Recording::open(settings)?.run(&mut source, &mut |_| {})?)
}

/// Records the synthetic hand video (`seconds` long) and then each of `videos`, each into a
/// scratch dataset that is removed afterwards.
pub fn record_speed(seconds: f64, videos: &[PathBuf]) -> Result<Vec<RecordSpeed>, BenchError> {
    let tmp = std::env::temp_dir().join(format!("dexlfd-bench-record-{}", std::process::id()));
    let scratch = |source| BenchError::Scratch {
        path: tmp.clone(),
        source,
    };
    std::fs::create_dir_all(&tmp).map_err(scratch)?;
    let synthetic = tmp.join("synthetic_hand.mp4");
    write_hand_video(&synthetic, seconds, &RenderConfig::default())?;
    let mut out = Vec::new();
    for (i, v) in std::iter::once(&synthetic).chain(videos).enumerate() {
        let s = record_video(v, &tmp.join(format!("ds{i}")))?;
        let t = &s.timing;
        out.push(RecordSpeed {
            video: v
                .file_name()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned(),
            frames: s.frames,
            video_secs: s.source_secs,
            wall_secs: t.total,
            real_time_factor: s.source_secs / t.total.max(1e-9),
            frames_per_sec: s.frames as f64 / t.total.max(1e-9),
            detection_rate: s.detection_rate(),
            episodes: s.episodes_complete,
            written: s.written,
            tracker_ms_per_frame: 1e3 * t.tracker / s.frames.max(1) as f64,
            physics_secs: t.env,
            overhead_pct: 100.0 * t.overhead_fraction(),
        });
    }
    let _ = std::fs::remove_dir_all(&tmp);
    Ok(out)
}

/// The retargeting objectives on the hands of a keypoint file (`repeat` passes), on the
/// installed Shadow hand; also returns how many frames had a hand.
pub fn retarget_speed_on(
    keypoints: &Path,
    repeat: usize,
) -> Result<(usize, Vec<RetargetSpeed>), BenchError> {
    let frames = read_keypoints(keypoints, HandednessRule::Flip)?;
    let hands: Vec<_> = frames.iter().filter_map(|f| f.hand.clone()).collect();
    if hands.is_empty() {
        return Err(BenchError::NoHand(keypoints.to_path_buf()));
    }
    let model = dexlfd_sim::robot::shadow_model(&dexlfd_sim::robot::ModelSource::default())?;
    let speeds = dexlfd_retarget::bench::retarget_speed(&model.model, &hands, repeat)?;
    Ok((hands.len(), speeds))
}
