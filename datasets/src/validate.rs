//! Checking a dataset directory against its index, and repairing what a crash can leave:
//! partial episode files, finished files the index does not list, entries without files.
//! Repair never deletes data: partial and unreadable files are moved to `quarantine/`.

use std::path::{Path, PathBuf};

use serde::Serialize;
use sha2::{Digest, Sha256};

use crate::dataset::{DatasetIndex, Dims, EpisodeEntry, GoalDistance, EPISODES_DIR, INDEX_FILE};
use crate::episode::parse_episode;
use crate::error::DatasetError;

/// Subdirectory where repair moves files it cannot keep in the dataset.
pub const QUARANTINE_DIR: &str = "quarantine";

/// Episode files present on disk.
#[derive(Debug, Clone, Default)]
pub struct Scan {
    /// `episodes/*.mcap`, sorted.
    pub finished: Vec<PathBuf>,
    /// `episodes/*.mcap.partial`, sorted.
    pub partial: Vec<PathBuf>,
}

/// Lists the episode files of `dir`.
pub fn scan(dir: &Path) -> Result<Scan, DatasetError> {
    let ep = dir.join(EPISODES_DIR);
    let mut s = Scan::default();
    if !ep.is_dir() {
        return Ok(s);
    }
    for e in std::fs::read_dir(&ep).map_err(DatasetError::io(&ep))? {
        let p = e.map_err(DatasetError::io(&ep))?.path();
        let name = p
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        if name.ends_with(".mcap.partial") {
            s.partial.push(p);
        } else if name.ends_with(".mcap") {
            s.finished.push(p);
        }
    }
    s.finished.sort();
    s.partial.sort();
    Ok(s)
}

/// One thing wrong.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Problem {
    /// Path relative to the dataset directory.
    pub file: String,
    /// `partial`, `unindexed`, `missing`, `corrupt`, `checksum`, `index`.
    pub kind: String,
    pub message: String,
}

/// What `validate` found. `episodes` counts index entries, `finished` the finished episode files
/// that read back intact, `partial` the unfinished ones.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ValidationReport {
    pub episodes: usize,
    pub finished: usize,
    pub partial: usize,
    pub valid: bool,
    pub problems: Vec<Problem>,
}

fn rel(dir: &Path, p: &Path) -> String {
    p.strip_prefix(dir)
        .unwrap_or(p)
        .to_string_lossy()
        .into_owned()
}

/// Checks every episode file (reads it fully) against the index.
pub fn validate(dir: &Path) -> Result<ValidationReport, DatasetError> {
    let files = scan(dir)?;
    let mut problems = Vec::new();
    let index = match DatasetIndex::read(dir) {
        Ok(i) => Some(i),
        Err(DatasetError::NotADataset { .. })
            if !files.finished.is_empty() || !files.partial.is_empty() =>
        {
            problems.push(Problem {
                file: INDEX_FILE.into(),
                kind: "index".into(),
                message: "dataset.json is missing; `--repair` rebuilds it from the episode files"
                    .into(),
            });
            None
        }
        Err(e @ DatasetError::Corrupt { .. }) => {
            problems.push(Problem {
                file: INDEX_FILE.into(),
                kind: "index".into(),
                message: format!("{e}; `--repair` rebuilds it from the episode files"),
            });
            None
        }
        Err(e) => return Err(e),
    };
    for p in &files.partial {
        problems.push(Problem {
            file: rel(dir, p),
            kind: "partial".into(),
            message: "unfinished episode (the recording stopped while writing it)".into(),
        });
    }
    let mut intact = 0;
    for p in &files.finished {
        let name = rel(dir, p);
        let bytes = std::fs::read(p).map_err(DatasetError::io(p))?;
        if let Err(e) = parse_episode(&bytes, p) {
            problems.push(Problem {
                file: name,
                kind: "corrupt".into(),
                message: e.to_string(),
            });
            continue;
        }
        intact += 1;
        if let Some(index) = &index {
            match index.episodes.iter().find(|e| e.file == name) {
                None => problems.push(Problem {
                    file: name,
                    kind: "unindexed".into(),
                    message: "a finished episode that dataset.json does not list".into(),
                }),
                Some(entry) => {
                    let sha = hex::encode(Sha256::digest(&bytes));
                    if sha != entry.sha256 {
                        problems.push(Problem {
                            file: name,
                            kind: "checksum".into(),
                            message: format!(
                                "sha256 {sha} differs from dataset.json's {}",
                                entry.sha256
                            ),
                        });
                    }
                }
            }
        }
    }
    if let Some(index) = &index {
        for e in &index.episodes {
            if !dir.join(&e.file).is_file() {
                problems.push(Problem {
                    file: e.file.clone(),
                    kind: "missing".into(),
                    message: "listed in dataset.json but not on disk".into(),
                });
            }
        }
    }
    Ok(ValidationReport {
        episodes: index.as_ref().map(|i| i.episodes.len()).unwrap_or(0),
        finished: intact,
        partial: files.partial.len(),
        valid: problems.is_empty(),
        problems,
    })
}

/// What `repair` changed.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct RepairReport {
    /// Files moved to `quarantine/` (partial or unreadable episodes).
    pub quarantined: Vec<String>,
    /// Finished episodes added to the index.
    pub added: Vec<String>,
    /// Index entries dropped because their file is gone.
    pub dropped: Vec<String>,
    /// Index entries whose checksum was updated to the file's.
    pub rehashed: Vec<String>,
    /// The index was rebuilt from the episode files.
    pub rebuilt_index: bool,
}

fn quarantine(dir: &Path, p: &Path) -> Result<String, DatasetError> {
    let q = dir.join(QUARANTINE_DIR);
    std::fs::create_dir_all(&q).map_err(DatasetError::io(&q))?;
    let name = p.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    let mut dst = q.join(&name);
    let mut k = 1;
    while dst.exists() {
        let mut n = name.clone();
        n.push(format!(".{k}"));
        dst = q.join(n);
        k += 1;
    }
    std::fs::rename(p, &dst).map_err(DatasetError::io(p))?;
    Ok(rel(dir, &dst))
}

/// Makes the directory consistent again (see the module docs) and rewrites the index.
pub fn repair(dir: &Path) -> Result<RepairReport, DatasetError> {
    let files = scan(dir)?;
    let mut report = RepairReport::default();
    for p in &files.partial {
        report.quarantined.push(quarantine(dir, p)?);
    }
    let mut good = Vec::new();
    for p in &files.finished {
        let bytes = std::fs::read(p).map_err(DatasetError::io(p))?;
        match parse_episode(&bytes, p) {
            Ok(ep) => good.push((rel(dir, p), hex::encode(Sha256::digest(&bytes)), ep)),
            Err(_) => report.quarantined.push(quarantine(dir, p)?),
        }
    }
    let mut index = match DatasetIndex::read(dir) {
        Ok(i) => i,
        Err(DatasetError::NotADataset { .. } | DatasetError::Corrupt { .. }) => {
            let Some((_, _, first)) = good.first() else {
                return Err(DatasetError::NotADataset {
                    dir: dir.to_path_buf(),
                });
            };
            report.rebuilt_index = true;
            let s = first.steps.get(1).or(first.steps.first());
            let dims = Dims {
                observation: first.steps[0].observation.len(),
                action: s.map(|s| s.action.len()).unwrap_or(0),
                goal: first.steps[0].achieved_goal.len(),
            };
            let env = first
                .env_config_json
                .as_deref()
                .and_then(|t| serde_json::from_str(t).ok())
                .unwrap_or(serde_json::Value::Null);
            DatasetIndex::new(
                &first.task,
                dims,
                GoalDistance::default(),
                first.dt_secs,
                env,
            )
        }
        Err(e) => return Err(e),
    };
    let before: Vec<String> = index.episodes.iter().map(|e| e.file.clone()).collect();
    index.episodes.retain(|e| {
        let keep = good.iter().any(|(f, _, _)| *f == e.file);
        if !keep {
            report.dropped.push(e.file.clone());
        }
        keep
    });
    for (file, sha, ep) in &good {
        match index.episodes.iter_mut().find(|e| e.file == *file) {
            Some(entry) => {
                if entry.sha256 != *sha {
                    entry.sha256 = sha.clone();
                    report.rehashed.push(file.clone());
                }
            }
            None => {
                index.episodes.push(EpisodeEntry {
                    file: file.clone(),
                    seed: ep.meta.seed,
                    source: ep.meta.source_label(),
                    success: ep.success,
                    return_: ep.return_,
                    steps: ep.steps.len() - 1,
                    sha256: sha.clone(),
                    hindsight_goals: ep.meta.hindsight_goals,
                });
                if !before.contains(file) {
                    report.added.push(file.clone());
                }
            }
        }
    }
    index.episodes.sort_by(|a, b| a.file.cmp(&b.file));
    index.write(dir)?;
    Ok(report)
}
