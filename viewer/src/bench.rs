//! How fast the viewer logs (`dexlfd bench view`, BENCHMARKS.md): an episode written to an
//! `.rrd` (read, logged, flushed), and the live view's cost per step (a recorded step logged
//! and flushed to the stream, as `dexlfd teleop --view` does at the control rate): per step,
//! per step with its 3D scene, and the share of steps whose scene it kept.

use std::path::Path;
use std::time::Instant;

use dexlfd_datasets::{read_episode_with_viz, DatasetIndex};
use serde::Serialize;

use crate::{save_rrd, LiveView, RecordingStream, Sink, ViewerError, APP_ID};

/// What [`bench_view`] measured.
#[derive(Debug, Clone, Serialize)]
pub struct ViewBench {
    /// Steps of the episode.
    pub steps: usize,
    /// Episode -> `.rrd`, seconds: the median of the rounds, and each round.
    pub episode_to_rrd_secs: f64,
    pub episode_to_rrd_rounds: Vec<f64>,
    /// The live view's logging per step, milliseconds: median and 95th percentile over every
    /// step of every round.
    pub live_step_ms_median: f64,
    pub live_step_ms_p95: f64,
    /// The share of a 30 Hz control step (33.3 ms) the live view takes on average.
    pub live_share_of_30hz: f64,
    /// The live view's mean cost per step, milliseconds, and the share of steps whose 3D
    /// scene it logged (it drops scene frames to stay within
    /// [`crate::LIVE_SCENE_BUDGET_MS`]), and its scene's median cost.
    pub live_step_ms_mean: f64,
    pub live_scene_share: f64,
    pub live_scene_ms_median: f64,
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Times episode `episode` of the dataset `dir`, `rounds` times each way; the recordings go
/// to `scratch`.
pub fn bench_view(
    dir: &Path,
    episode: usize,
    rounds: usize,
    scratch: &Path,
) -> Result<ViewBench, ViewerError> {
    let index = DatasetIndex::read(dir)?;
    let entry = index
        .episodes
        .get(episode)
        .ok_or_else(|| ViewerError::Input {
            path: dir.to_path_buf(),
            message: format!(
                "no episode {episode} (the dataset has {})",
                index.episodes.len()
            ),
        })?;
    let file = dir.join(&entry.file);
    let (ep, viz) = read_episode_with_viz(&file)?;
    let robot = index.robot.as_ref().map(|r| dir.join(&r.urdf));
    let urdf = robot
        .as_ref()
        .map(std::fs::read_to_string)
        .transpose()
        .map_err(|e| ViewerError::Input {
            path: dir.to_path_buf(),
            message: format!("cannot read the dataset's URDF: {e}"),
        })?;
    let mut files = Vec::new();
    let mut steps_ms = Vec::new();
    let mut scene_ms = Vec::new();
    let (mut scenes, mut logged) = (0usize, 0usize);
    for r in 0..rounds.max(1) {
        let out = scratch.join(format!("episode-{r}.rrd"));
        let t = Instant::now();
        save_rrd(dir, &out, Some(episode))?;
        files.push(t.elapsed().as_secs_f64());

        let live = scratch.join(format!("live-{r}.rrd"));
        let rec = RecordingStream::new(APP_ID, Sink::File(live), false)?;
        let mut view = LiveView::start(
            &rec,
            urdf.as_deref(),
            robot.as_deref().unwrap_or(dir),
            &serde_json::Value::Null,
        )?;
        rec.flush()?;
        for (s, f) in ep.steps.iter().zip(&viz) {
            let before = view.scenes;
            let t = Instant::now();
            view.log(0, s, f);
            let ms = t.elapsed().as_secs_f64() * 1e3;
            steps_ms.push(ms);
            if view.scenes > before {
                scene_ms.push(ms);
            }
        }
        scenes += view.scenes;
        logged += view.scenes + view.series_only;
        if let Some(e) = view.error() {
            return Err(ViewerError::Rerun(e.to_string()));
        }
    }
    let mut sorted = steps_ms.clone();
    sorted.sort_by(f64::total_cmp);
    let p95 = sorted[(sorted.len() * 95 / 100).min(sorted.len() - 1)];
    let mean = steps_ms.iter().sum::<f64>() / steps_ms.len().max(1) as f64;
    let live = median(&mut steps_ms);
    Ok(ViewBench {
        steps: ep.steps.len(),
        episode_to_rrd_rounds: files.clone(),
        episode_to_rrd_secs: median(&mut files),
        live_step_ms_median: live,
        live_step_ms_p95: p95,
        live_share_of_30hz: mean / (1e3 / 30.0),
        live_step_ms_mean: mean,
        live_scene_share: scenes as f64 / logged.max(1) as f64,
        live_scene_ms_median: median(&mut scene_ms),
    })
}
