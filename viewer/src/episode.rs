//! An episode file as a recording: its steps and its metadata as text.
use super::*;
use dexlfd_datasets::{read_episode_with_viz, Episode, GOAL_THRESHOLD_KEY};
use std::path::Path;

/// The episode's metadata as a Markdown table.
pub fn episode_markdown(title: &str, episode: &Episode) -> String {
    let mut md = format!(
        "# Episode {title}\n\n| | |\n|---|---|\n| task | {} |\n| seed | {} |\n| source | {} {} |\n| success | {} |\n| return | {:.2} |\n| steps | {} |\n| hindsight goals | {} |\n",
        episode.task,
        episode.meta.seed,
        episode.meta.source_kind,
        episode.meta.source_path,
        episode.success,
        episode.return_,
        episode.steps.len().saturating_sub(1),
        episode.meta.hindsight_goals,
    );
    for (k, v) in &episode.meta.extra {
        md.push_str(&format!("| {k} | {v} |\n"));
    }
    md
}

/// Logs one episode file (see the crate docs).
pub fn log_episode(
    rec: &RecordingStream,
    path: &Path,
    dataset: Option<&Path>,
) -> Result<Summary, ViewerError> {
    let (episode, viz) = read_episode_with_viz(path)?;
    let shadow = episode.task.starts_with("shadow");
    let robot = urdf_for(&episode, path, dataset)?;
    if shadow && robot.is_none() {
        return Err(ViewerError::MissingUrdf {
            path: path.to_path_buf(),
        });
    }
    let goal_dim = episode.steps.first().map_or(0, |s| s.desired_goal.len());
    let goals = if shadow {
        GoalStyle::Block {
            half_extent_m: block_half_extent(episode.env_config_json.as_deref()),
        }
    } else if goal_dim == 7 {
        GoalStyle::Pose { size_m: 0.08 }
    } else {
        GoalStyle::Position {
            threshold_m: episode
                .meta
                .extra
                .get(GOAL_THRESHOLD_KEY)
                .and_then(|t| t.parse().ok()),
        }
    };
    let mut logger = StepLogger::new(
        rec,
        robot.as_ref().map(|(u, p)| (u.as_str(), p.as_path())),
        goals,
    )?;
    // Gymnasium-Robotics episodes recorded before dexlfd wrote their scene models.
    let note = (episode.task.starts_with("gym:") && robot.is_none()).then(|| {
        "the scene is unavailable: this episode was recorded without a scene model (before dexlfd recorded the Gymnasium-Robotics scenes); only the goals are drawn. Record it again (dexlfd rollout, eval or expert) to see the scene".to_string()
    });
    let title = path.file_name().unwrap_or_default().to_string_lossy();
    let mut md = episode_markdown(&title, &episode);
    if let Some(n) = &note {
        md.push_str(&format!("\n> **Note:** {n}.\n"));
    }
    rec.log_static("info", Arch::markdown(md))?;
    for (k, s) in episode.steps.iter().enumerate() {
        logger.log_step(rec, k, s, viz.get(k))?;
    }
    Ok(Summary {
        episodes: 1,
        steps: episode.steps.len().saturating_sub(1),
        links: logger.link_count(),
        curves: 0,
        layout: logger.layout(),
        note,
    })
}
