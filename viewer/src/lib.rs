//! # dexlfd-viewer
//!
//! What dexlfd records, as rerun recordings (rerun 0.36) with a default blueprint:
//!
//! - an **episode** (`episode_NNNNNN.mcap`): the robot or scene from the URDF (meshes
//!   resolved; the Shadow hand, or a Gymnasium-Robotics task's MuJoCo scene) posed by the
//!   recorded link transforms (`/viz/tf`), the human keypoints as a skeleton in the palm
//!   frame, the goals at true scale ([`GoalStyle`]: the Shadow block and its goal as boxes, a
//!   position goal inside a sphere of the success threshold, pose goals as axis triads), the
//!   env's camera frames when recorded (`/camera`), time series of actions, joint targets vs
//!   joint positions (tasks with joints), goal distance and height or angle (tasks without
//!   them), reward and success, and the episode's metadata as text; timelines `step` and
//!   `sim_time`;
//! - a **dataset**: one chosen episode as above plus an overview (success rate, histograms of
//!   returns and of the goal distance d(g_init, g));
//! - a **run** (`metrics.csv`): learning curves (test and train success, losses, expert
//!   buffer, the methods' own quantities) against the `epoch`, `cycle` and `wall_time`
//!   timelines; with evaluation episodes in `RUN/eval` (`dexlfd eval`), the first one in a
//!   second tab.
//!
//! Entities: `world/robot/<link>` (transform per step; visuals below it), `world/human/...`,
//! `world/block`, `world/goal` (Shadow tasks), `world/achieved`, `world/desired` (others),
//! `camera`, `plots/...`, `info`, `dataset/...`, `curves/...`, `run_info`.

use std::path::{Path, PathBuf};

use dexlfd_datasets::{DatasetError, DatasetIndex};
pub mod bench;
pub mod blueprint;
pub mod stream;

mod dataset;
mod episode;
mod layouts;
mod live;
mod robot;
mod run;
mod step;

pub(crate) use dataset::*;
pub use episode::*;
pub use layouts::*;
pub use live::*;
pub use robot::*;
pub(crate) use run::*;
pub use step::*;

pub use blueprint::{Blueprint, Eye, Part};
pub use stream::{Arch, Color, RecordingStream, Sink, Val};

/// Errors of the viewer; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum ViewerError {
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    #[error("{path}: {message}")]
    Input { path: PathBuf, message: String },
    #[error("{path}: the URDF references {mesh}, which does not exist")]
    MissingMesh { path: PathBuf, mesh: PathBuf },
    #[error("{path}: the episode is of a Shadow hand task but carries no robot description (no /robot_description, no robot/ beside it)")]
    MissingUrdf { path: PathBuf },
    #[error("rerun: {0}")]
    Rerun(String),
}

/// What a path is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Episode,
    Dataset,
    Run,
}

/// Decides what `path` is, or says what was expected.
pub fn kind_of(path: &Path) -> Result<Kind, ViewerError> {
    let input = |message: &str| ViewerError::Input {
        path: path.to_path_buf(),
        message: message.into(),
    };
    if path.is_dir() {
        if path.join("dataset.json").is_file() {
            return Ok(Kind::Dataset);
        }
        if path.join("metrics.csv").is_file() {
            return Ok(Kind::Run);
        }
        return Err(input(
            "a directory that is neither a dataset (dataset.json) nor a run (metrics.csv)",
        ));
    }
    if !path.exists() {
        return Err(input("does not exist"));
    }
    let mut magic = [0u8; 8];
    use std::io::Read;
    let n = std::fs::File::open(path)
        .and_then(|mut f| f.read(&mut magic))
        .map_err(|e| input(&e.to_string()))?;
    if n < 8 || &magic != b"\x89MCAP0\r\n" {
        return Err(input(
            "not an MCAP file (expected an episode .mcap, a dataset directory or a run directory)",
        ));
    }
    Ok(Kind::Episode)
}

/// What was logged.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Summary {
    pub episodes: usize,
    pub steps: usize,
    pub links: usize,
    pub curves: usize,
    /// What the episode tab shows besides the scene.
    pub layout: Layout,
    /// Said to the user, e.g. that a dataset has no scene model.
    pub note: Option<String>,
}

/// The episode tab's panels, chosen from what the episode holds.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Layout {
    /// Joint targets and positions (the Shadow tasks).
    pub joints: bool,
    /// Goal series: distance, and height or rotation angle (goal spaces of 2, 3 or 7 numbers).
    pub goal: bool,
    /// The environment's camera frames (`/camera`, recorded with `--render`).
    pub camera: bool,
    /// Where the 3D view's eye starts (the Shadow tasks: on the hand and the block where
    /// they start, whatever the block does later); `None`: rerun frames everything logged.
    pub eye: Option<Eye>,
}

/// The application id of every dexlfd recording (blueprints apply per application).
pub const APP_ID: &str = "dexlfd";

/// Logs `path` (episode, dataset or run) into `rec` and sends the default blueprint.
/// `episode` picks a dataset's episode (default: the first).
pub fn log_path(
    rec: &RecordingStream,
    path: &Path,
    episode: Option<usize>,
) -> Result<Summary, ViewerError> {
    match kind_of(path)? {
        Kind::Episode => {
            let s = log_episode(rec, path, None)?;
            send_blueprint(rec, episode_blueprint(false, s.layout))?;
            Ok(s)
        }
        Kind::Dataset => {
            let index = DatasetIndex::read(path)?;
            let n = index.episodes.len();
            let i = episode.unwrap_or(0);
            if n == 0 {
                return Err(ViewerError::Input {
                    path: path.to_path_buf(),
                    message: "the dataset has no episodes".into(),
                });
            }
            if i >= n {
                return Err(ViewerError::Input {
                    path: path.to_path_buf(),
                    message: format!("--episode {i}: the dataset has {n} episodes (0..{})", n - 1),
                });
            }
            log_dataset_overview(rec, path, &index)?;
            let file = path.join(&index.episodes[i].file);
            let mut s = log_episode(rec, &file, Some(path))?;
            s.episodes = n;
            send_blueprint(rec, episode_blueprint(true, s.layout))?;
            Ok(s)
        }
        Kind::Run => {
            let mut s = log_run(rec, path)?;
            // The run's evaluation episodes (`dexlfd eval`, default RUN/eval): the first one
            // in a second tab, the policy acting next to its curves.
            let eval = path.join("eval");
            let index = eval
                .join("dataset.json")
                .is_file()
                .then(|| DatasetIndex::read(&eval))
                .transpose()?;
            match index.filter(|i| !i.episodes.is_empty()) {
                Some(index) => {
                    let e = log_episode(rec, &eval.join(&index.episodes[0].file), Some(&eval))?;
                    s.episodes = index.episodes.len();
                    s.steps = e.steps;
                    s.links = e.links;
                    s.note = e.note;
                    send_blueprint(rec, run_with_eval_blueprint(e.layout))?;
                }
                None => send_blueprint(rec, run_blueprint())?,
            }
            Ok(s)
        }
    }
}

/// A recording stream writing to `path` (.rrd).
pub fn save_to(path: &Path) -> Result<RecordingStream, ViewerError> {
    RecordingStream::save(APP_ID, path)
}

/// Convenience: logs `input` into a new `.rrd` at `out` and flushes it.
pub fn save_rrd(input: &Path, out: &Path, episode: Option<usize>) -> Result<Summary, ViewerError> {
    let rec = save_to(out)?;
    let s = log_path(&rec, input, episode)?;
    rec.flush()?;
    Ok(s)
}
