//! A dataset directory: `dataset.json` (the index), `robot/` (URDF and meshes) and
//! `episodes/episode_NNNNNN.mcap`.
//!
//! [`DatasetWriter`] rewrites `dataset.json` atomically after every finished episode, so a
//! killed recording leaves an index that lists exactly the finished episodes (at worst the one
//! episode that was renamed but not yet indexed is unlisted; `validate --repair` adds it back).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::episode::{
    read_episode, write_atomic, Episode, EpisodeHeader, EpisodeMeta, EpisodeSummary, EpisodeWriter,
};
use crate::error::DatasetError;
use crate::schema::SCHEMA_VERSION;

/// `format` of every dataset.json.
pub const DATASET_FORMAT: &str = "dexlfd-dataset";
/// Name of the index file.
pub const INDEX_FILE: &str = "dataset.json";
/// Episode subdirectory.
pub const EPISODES_DIR: &str = "episodes";
/// Robot model subdirectory.
pub const ROBOT_DIR: &str = "robot";

/// How two goals are compared: the task's own distance (`d(g_init, g_o)` statistics and the
/// like), one type with the environments' (`dexlfd_types`).
pub use dexlfd_types::GoalDistance;

/// Vector sizes of the task's steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct Dims {
    pub observation: usize,
    pub action: usize,
    pub goal: usize,
}

/// The robot model a dataset was recorded with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct RobotInfo {
    /// Hash of the robot model (the generator's source hash).
    pub hash: String,
    /// URDF path relative to the dataset directory.
    pub urdf: String,
}

/// One row of the episode table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeEntry {
    /// Path relative to the dataset directory.
    pub file: String,
    pub seed: u64,
    /// `kind:path` of the source.
    pub source: String,
    pub success: bool,
    #[serde(rename = "return")]
    pub return_: f64,
    pub steps: usize,
    pub sha256: String,
    #[serde(default)]
    pub hindsight_goals: bool,
}

/// `dataset.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DatasetIndex {
    pub format: String,
    pub schema_version: u32,
    pub task: String,
    /// Environment configuration as the recorder resolved it.
    #[serde(default)]
    pub env_config: serde_json::Value,
    #[serde(default)]
    pub dims: Dims,
    #[serde(default)]
    pub goal_distance: GoalDistance,
    /// Control step, seconds.
    #[serde(default)]
    pub dt_secs: f64,
    #[serde(default)]
    pub robot: Option<RobotInfo>,
    pub episodes: Vec<EpisodeEntry>,
}

impl DatasetIndex {
    /// A new, empty index.
    pub fn new(
        task: &str,
        dims: Dims,
        goal_distance: GoalDistance,
        dt_secs: f64,
        env_config: serde_json::Value,
    ) -> Self {
        DatasetIndex {
            format: DATASET_FORMAT.into(),
            schema_version: SCHEMA_VERSION,
            task: task.into(),
            env_config,
            dims,
            goal_distance,
            dt_secs,
            robot: None,
            episodes: Vec::new(),
        }
    }

    /// Reads `dir/dataset.json`, checking format and version.
    pub fn read(dir: &Path) -> Result<Self, DatasetError> {
        let path = dir.join(INDEX_FILE);
        if !path.is_file() {
            return Err(DatasetError::NotADataset {
                dir: dir.to_path_buf(),
            });
        }
        let text = std::fs::read_to_string(&path).map_err(DatasetError::io(&path))?;
        let value: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| DatasetError::Corrupt {
                path: path.clone(),
                message: format!("not JSON: {e}"),
            })?;
        let field_err = |field: &str, message: String| DatasetError::Field {
            path: path.clone(),
            field: field.into(),
            message,
        };
        match value.get("format").and_then(|f| f.as_str()) {
            Some(DATASET_FORMAT) => {}
            other => {
                return Err(field_err(
                    "format",
                    format!("expected \"{DATASET_FORMAT}\", found {other:?}"),
                ))
            }
        }
        let version = value
            .get("schema_version")
            .and_then(|v| v.as_u64())
            .ok_or_else(|| field_err("schema_version", "missing or not an integer".into()))?;
        if version > SCHEMA_VERSION as u64 {
            return Err(DatasetError::NewerSchema {
                path,
                found: version as u32,
                supported: SCHEMA_VERSION,
            });
        }
        serde_json::from_value(value).map_err(|e| DatasetError::Corrupt {
            path: path.clone(),
            message: e.to_string(),
        })
    }

    /// Writes `dir/dataset.json` atomically.
    pub fn write(&self, dir: &Path) -> Result<(), DatasetError> {
        let text = serde_json::to_vec_pretty(self).map_err(|e| DatasetError::Corrupt {
            path: dir.join(INDEX_FILE),
            message: e.to_string(),
        })?;
        write_atomic(&dir.join(INDEX_FILE), &text)
    }
}

/// The file name of episode `n`.
pub fn episode_file_name(n: usize) -> String {
    format!("episode_{n:06}.mcap")
}

/// Writes a dataset, one episode at a time.
pub struct DatasetWriter {
    dir: PathBuf,
    index: DatasetIndex,
    next: usize,
}

/// A robot model to copy into `robot/`.
#[derive(Debug, Clone)]
pub struct RobotFiles {
    /// The URDF; mesh paths in it are relative to its directory.
    pub urdf: PathBuf,
    /// Directories (relative to the URDF's) to copy along, e.g. `meshes`.
    pub asset_dirs: Vec<String>,
    pub hash: String,
}

impl DatasetWriter {
    /// Creates a new dataset in `dir` (which must not hold one already).
    pub fn create(
        dir: &Path,
        mut index: DatasetIndex,
        robot: Option<&RobotFiles>,
    ) -> Result<Self, DatasetError> {
        if dir.join(INDEX_FILE).exists() {
            return Err(DatasetError::Incompatible {
                dir: dir.to_path_buf(),
                message: "a dataset already exists here; use another directory or append to it"
                    .into(),
            });
        }
        let episodes = dir.join(EPISODES_DIR);
        std::fs::create_dir_all(&episodes).map_err(DatasetError::io(&episodes))?;
        if let Some(r) = robot {
            index.robot = Some(copy_robot(dir, r)?);
        }
        index.episodes.clear();
        index.write(dir)?;
        Ok(DatasetWriter {
            dir: dir.to_path_buf(),
            index,
            next: 0,
        })
    }

    /// Opens an existing dataset to append episodes; its task and dimensions must match.
    pub fn append(dir: &Path, task: &str, dims: Dims) -> Result<Self, DatasetError> {
        let index = DatasetIndex::read(dir)?;
        if index.task != task || index.dims != dims {
            return Err(DatasetError::Incompatible {
                dir: dir.to_path_buf(),
                message: format!(
                    "the dataset is for task '{}' with {:?}; cannot append episodes of '{task}' with {dims:?}",
                    index.task, index.dims
                ),
            });
        }
        let next = next_free_number(dir, &index);
        Ok(DatasetWriter {
            dir: dir.to_path_buf(),
            index,
            next,
        })
    }

    /// Opens `dir` for appending if it holds a dataset, else creates one.
    pub fn create_or_append(
        dir: &Path,
        index: DatasetIndex,
        robot: Option<&RobotFiles>,
    ) -> Result<Self, DatasetError> {
        if dir.join(INDEX_FILE).exists() {
            Self::append(dir, &index.task, index.dims)
        } else {
            Self::create(dir, index, robot)
        }
    }

    /// A new, empty dataset in `dir` with the task, dimensions, settings and robot model of
    /// the dataset `like` (in directory `like_dir`).
    pub fn create_like(
        dir: &Path,
        like: &DatasetIndex,
        like_dir: &Path,
    ) -> Result<Self, DatasetError> {
        let mut index = like.clone();
        index.episodes.clear();
        let w = Self::create(dir, index, None)?;
        if like.robot.is_some() {
            copy_dir(&like_dir.join(ROBOT_DIR), &dir.join(ROBOT_DIR))?;
        }
        Ok(w)
    }

    /// Copies a finished episode file from elsewhere into this dataset (byte for byte, so its
    /// checksum is unchanged) and indexes it with `entry`'s fields.
    pub fn import(&mut self, file: &Path, entry: &EpisodeEntry) -> Result<(), DatasetError> {
        let name = episode_file_name(self.next);
        self.next += 1;
        let dst = self.dir.join(EPISODES_DIR).join(&name);
        let partial = crate::episode::partial_path(&dst);
        std::fs::copy(file, &partial).map_err(DatasetError::io(file))?;
        std::fs::rename(&partial, &dst).map_err(DatasetError::io(&dst))?;
        self.index.episodes.push(EpisodeEntry {
            file: format!("{EPISODES_DIR}/{name}"),
            ..entry.clone()
        });
        self.index.write(&self.dir)
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    pub fn index(&self) -> &DatasetIndex {
        &self.index
    }

    /// The URDF text for `/robot_description` of this dataset's episodes, or `None` without a
    /// robot. Mesh paths are made absolute (the dataset's `robot/` directory, canonicalised):
    /// viewers resolve `/robot_description` without knowing where the file lies, and rerun
    /// 0.36 refuses relative resource paths there. The dataset's own `robot/` copy keeps
    /// relative paths, so a moved dataset still has a self-contained model.
    pub fn episode_urdf(&self) -> Result<Option<String>, DatasetError> {
        let Some(r) = &self.index.robot else {
            return Ok(None);
        };
        let path = self.dir.join(&r.urdf);
        let text = std::fs::read_to_string(&path).map_err(DatasetError::io(&path))?;
        let urdf_dir = path.parent().unwrap_or(Path::new("."));
        let abs = urdf_dir
            .canonicalize()
            .map_err(DatasetError::io(urdf_dir))?;
        Ok(Some(absolute_mesh_paths(&text, &abs)))
    }

    /// Starts the next episode file.
    pub fn begin_episode(&mut self, header: EpisodeHeader) -> Result<EpisodeWriter, DatasetError> {
        let path = self
            .dir
            .join(EPISODES_DIR)
            .join(episode_file_name(self.next));
        self.next += 1;
        EpisodeWriter::create(&path, header)
    }

    /// Records a finished episode in the index (written atomically).
    pub fn commit(
        &mut self,
        summary: &EpisodeSummary,
        meta: &EpisodeMeta,
    ) -> Result<(), DatasetError> {
        let file = summary
            .path
            .strip_prefix(&self.dir)
            .map(|p| p.to_string_lossy().into_owned())
            .unwrap_or_else(|_| summary.path.to_string_lossy().into_owned());
        self.index.episodes.push(EpisodeEntry {
            file,
            seed: meta.seed,
            source: meta.source_label(),
            success: summary.success,
            return_: summary.return_,
            steps: summary.steps,
            sha256: summary.sha256.clone(),
            hindsight_goals: meta.hindsight_goals,
        });
        self.index.write(&self.dir)
    }
}

/// Rewrites relative `filename="..."` attributes of a URDF to absolute paths under `base`.
pub fn absolute_mesh_paths(urdf: &str, base: &Path) -> String {
    let mut out = String::with_capacity(urdf.len() + 256);
    let mut rest = urdf;
    const KEY: &str = "filename=\"";
    while let Some(i) = rest.find(KEY) {
        out.push_str(&rest[..i + KEY.len()]);
        rest = &rest[i + KEY.len()..];
        let end = rest.find('"').unwrap_or(rest.len());
        let name = &rest[..end];
        if name.starts_with('/') || name.contains("://") {
            out.push_str(name);
        } else {
            out.push_str("file://");
            out.push_str(&base.join(name).to_string_lossy());
        }
        rest = &rest[end..];
    }
    out.push_str(rest);
    out
}

fn next_free_number(dir: &Path, index: &DatasetIndex) -> usize {
    let mut n = index.episodes.len();
    loop {
        let f = dir.join(EPISODES_DIR).join(episode_file_name(n));
        if !f.exists() && !crate::episode::partial_path(&f).exists() {
            return n;
        }
        n += 1;
    }
}

fn copy_dir(from: &Path, to: &Path) -> Result<(), DatasetError> {
    std::fs::create_dir_all(to).map_err(DatasetError::io(to))?;
    for e in std::fs::read_dir(from).map_err(DatasetError::io(from))? {
        let e = e.map_err(DatasetError::io(from))?;
        let (src, dst) = (e.path(), to.join(e.file_name()));
        if src.is_dir() {
            copy_dir(&src, &dst)?;
        } else {
            std::fs::copy(&src, &dst).map_err(DatasetError::io(&dst))?;
        }
    }
    Ok(())
}

fn copy_robot(dir: &Path, r: &RobotFiles) -> Result<RobotInfo, DatasetError> {
    let robot_dir = dir.join(ROBOT_DIR);
    std::fs::create_dir_all(&robot_dir).map_err(DatasetError::io(&robot_dir))?;
    let name = r
        .urdf
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "robot.urdf".into());
    std::fs::copy(&r.urdf, robot_dir.join(&name)).map_err(DatasetError::io(&r.urdf))?;
    let src_dir = r.urdf.parent().unwrap_or(Path::new("."));
    for sub in &r.asset_dirs {
        copy_dir(&src_dir.join(sub), &robot_dir.join(sub))?;
    }
    Ok(RobotInfo {
        hash: r.hash.clone(),
        urdf: format!("{ROBOT_DIR}/{name}"),
    })
}

/// Reads a dataset.
#[derive(Debug, Clone)]
pub struct DatasetReader {
    dir: PathBuf,
    index: DatasetIndex,
}

impl DatasetReader {
    /// Opens `dir`, checking the index against the episode files present.
    pub fn open(dir: &Path) -> Result<Self, DatasetError> {
        let index = DatasetIndex::read(dir)?;
        let found: Vec<String> = crate::validate::scan(dir)?
            .finished
            .iter()
            .map(|p| {
                p.strip_prefix(dir)
                    .unwrap_or(p)
                    .to_string_lossy()
                    .into_owned()
            })
            .collect();
        let all_indexed_present = index.episodes.iter().all(|e| found.contains(&e.file));
        if found.len() != index.episodes.len() || !all_indexed_present {
            return Err(DatasetError::IndexMismatch {
                dir: dir.to_path_buf(),
                indexed: index.episodes.len(),
                found: found.len(),
            });
        }
        Ok(DatasetReader {
            dir: dir.to_path_buf(),
            index,
        })
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    pub fn index(&self) -> &DatasetIndex {
        &self.index
    }

    pub fn len(&self) -> usize {
        self.index.episodes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.index.episodes.is_empty()
    }

    /// Episode `i` (random access), checked against the index.
    pub fn episode(&self, i: usize) -> Result<Episode, DatasetError> {
        let path = self.episode_path(i)?;
        let ep = read_episode(&path)?;
        self.check_steps(i, path, &ep)?;
        Ok(ep)
    }

    /// Episode `i` with what its viewer channels show at each step
    /// ([`crate::read_episode_with_viz`]: scene poses, keypoints, goals, camera frames),
    /// checked against the index as [`DatasetReader::episode`] is.
    pub fn episode_with_viz(
        &self,
        i: usize,
    ) -> Result<(Episode, Vec<crate::episode::VizFrame>), DatasetError> {
        let path = self.episode_path(i)?;
        let (ep, viz) = crate::episode::read_episode_with_viz(&path)?;
        self.check_steps(i, path, &ep)?;
        Ok((ep, viz))
    }

    fn episode_path(&self, i: usize) -> Result<PathBuf, DatasetError> {
        let entry = self
            .index
            .episodes
            .get(i)
            .ok_or_else(|| DatasetError::Field {
                path: self.dir.join(INDEX_FILE),
                field: "episodes".into(),
                message: format!("no episode {i} (the dataset has {})", self.len()),
            })?;
        Ok(self.dir.join(&entry.file))
    }

    fn check_steps(&self, i: usize, path: PathBuf, ep: &Episode) -> Result<(), DatasetError> {
        let steps = self.index.episodes[i].steps;
        if ep.steps.len() != steps + 1 {
            return Err(DatasetError::Corrupt {
                path,
                message: format!(
                    "dataset.json says {} steps, the file has {}",
                    steps,
                    ep.steps.len() - 1
                ),
            });
        }
        Ok(())
    }

    /// The learning arrays of every episode, in index order, read by `threads` threads
    /// (episodes are independent files; each thread takes every `threads`-th one).
    pub fn all_arrays(
        &self,
        threads: usize,
    ) -> Result<Vec<crate::episode::EpisodeArrays>, DatasetError> {
        let threads = threads.clamp(1, self.len().max(1));
        let files: Vec<PathBuf> = self
            .index
            .episodes
            .iter()
            .map(|e| self.dir.join(&e.file))
            .collect();
        let mut parts: Vec<Vec<(usize, Result<crate::episode::EpisodeArrays, DatasetError>)>> =
            Vec::new();
        std::thread::scope(|scope| {
            let handles: Vec<_> = (0..threads)
                .map(|t| {
                    let files = &files;
                    scope.spawn(move || {
                        (t..files.len())
                            .step_by(threads)
                            .map(|i| (i, crate::episode::read_episode_arrays(&files[i])))
                            .collect::<Vec<_>>()
                    })
                })
                .collect();
            for h in handles {
                parts.push(h.join().unwrap_or_default());
            }
        });
        let mut all: Vec<(usize, Result<_, _>)> = parts.into_iter().flatten().collect();
        all.sort_by_key(|(i, _)| *i);
        all.into_iter().map(|(_, r)| r).collect()
    }

    /// Every episode, in index order.
    pub fn episodes(&self) -> impl Iterator<Item = Result<Episode, DatasetError>> + '_ {
        (0..self.len()).map(|i| self.episode(i))
    }
}
