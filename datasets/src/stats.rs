//! Dataset statistics (counts, success, returns, lengths, the goal-distance histogram of the
//! thesis's Fig. 4.6) and curation (filter, merge).

use std::collections::BTreeMap;
use std::path::Path;

use serde::Serialize;

use crate::dataset::{DatasetIndex, DatasetReader, DatasetWriter, EpisodeEntry};
use crate::error::DatasetError;

/// Fixed-width histogram.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Histogram {
    /// `bins + 1` edges.
    pub edges: Vec<f64>,
    pub counts: Vec<usize>,
}

impl Histogram {
    /// `bins` equal bins over `[lo, hi]` (values outside are clamped into the end bins;
    /// non-finite values are ignored).
    pub fn new(values: &[f64], bins: usize, lo: f64, hi: f64) -> Self {
        let bins = bins.max(1);
        let hi = if hi > lo { hi } else { lo + 1.0 };
        let w = (hi - lo) / bins as f64;
        let edges = (0..=bins).map(|i| lo + w * i as f64).collect();
        let mut counts = vec![0; bins];
        for &v in values.iter().filter(|v| v.is_finite()) {
            let b = (((v - lo) / w).floor().max(0.0) as usize).min(bins - 1);
            counts[b] += 1;
        }
        Histogram { edges, counts }
    }

    /// Bars of `#`, one line per bin.
    pub fn to_text(&self, width: usize) -> String {
        let max = self.counts.iter().copied().max().unwrap_or(0).max(1);
        let mut s = String::new();
        for (i, c) in self.counts.iter().enumerate() {
            let bar = "#".repeat((c * width).div_ceil(max).min(width));
            s.push_str(&format!(
                "[{:>7.3}, {:>7.3}) {:>5} {}\n",
                self.edges[i],
                self.edges[i + 1],
                c,
                bar
            ));
        }
        s
    }
}

/// `dexlfd dataset info`: what the index says.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DatasetInfo {
    pub task: String,
    pub episodes: usize,
    pub success_rate: f64,
    pub mean_return: f64,
    pub total_steps: usize,
    pub schema_version: u32,
    pub robot_hash: Option<String>,
    pub sources: BTreeMap<String, usize>,
}

impl DatasetInfo {
    /// The summary `dexlfd dataset info` prints for the dataset at `dir`.
    pub fn to_text(&self, dir: &Path) -> String {
        let mut s = format!(
            "{}: task {}, schema v{}\n  {} episodes, {} steps, success rate {:.1}%, mean return {:.2}\n",
            dir.display(),
            self.task,
            self.schema_version,
            self.episodes,
            self.total_steps,
            100.0 * self.success_rate,
            self.mean_return
        );
        for (k, n) in &self.sources {
            s += &format!("  source {k}: {n} episodes\n");
        }
        s
    }
}

fn source_kind(s: &str) -> String {
    s.split(':').next().unwrap_or("").to_string()
}

/// Summary of a dataset from its index alone (no episode is read).
pub fn info(index: &DatasetIndex) -> DatasetInfo {
    let n = index.episodes.len();
    let mut sources = BTreeMap::new();
    for e in &index.episodes {
        *sources.entry(source_kind(&e.source)).or_insert(0) += 1;
    }
    DatasetInfo {
        task: index.task.clone(),
        episodes: n,
        success_rate: if n == 0 {
            0.0
        } else {
            index.episodes.iter().filter(|e| e.success).count() as f64 / n as f64
        },
        mean_return: mean(&index.episodes.iter().map(|e| e.return_).collect::<Vec<_>>()),
        total_steps: index.episodes.iter().map(|e| e.steps).sum(),
        schema_version: index.schema_version,
        robot_hash: index.robot.as_ref().map(|r| r.hash.clone()),
        sources,
    }
}

fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        0.0
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

fn std(v: &[f64]) -> f64 {
    if v.len() < 2 {
        return 0.0;
    }
    let m = mean(v);
    (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
}

/// `dexlfd dataset stats`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DatasetStats {
    pub task: String,
    pub episodes: usize,
    pub success_rate: f64,
    pub mean_return: f64,
    pub std_return: f64,
    pub mean_steps: f64,
    pub min_steps: usize,
    pub max_steps: usize,
    /// `d(g_init, g_o)` per episode: achieved goal at the reset vs the desired goal.
    pub goal_distances: Vec<f64>,
    pub mean_goal_distance: f64,
    pub goal_distance_histogram: Histogram,
    pub return_histogram: Histogram,
}

impl DatasetStats {
    /// The summary `dexlfd dataset stats` prints for the dataset at `dir` (goal distances
    /// measured as `distance`), with a text histogram of the goal distances.
    pub fn to_text(&self, dir: &Path, distance: &impl std::fmt::Debug) -> String {
        format!(
            "{}: task {}, {} episodes\n  success rate {:.1}%\n  return {:.2} +- {:.2}\n  steps {:.1} (min {}, max {})\n  goal distance d(g_init, g_o): mean {:.3} ({:?})\n{}",
            dir.display(),
            self.task,
            self.episodes,
            100.0 * self.success_rate,
            self.mean_return,
            self.std_return,
            self.mean_steps,
            self.min_steps,
            self.max_steps,
            self.mean_goal_distance,
            distance,
            self.goal_distance_histogram.to_text(40)
        )
    }
}

/// Reads every episode and computes [`DatasetStats`] (`bins` histogram bins).
pub fn stats(reader: &DatasetReader, bins: usize) -> Result<DatasetStats, DatasetError> {
    let index = reader.index();
    let mut dists = Vec::new();
    for ep in reader.episodes() {
        let ep = ep?;
        let first = &ep.steps[0];
        let goal = ep
            .steps
            .last()
            .map(|s| &s.desired_goal)
            .unwrap_or(&first.desired_goal);
        dists.push(index.goal_distance.distance(&first.achieved_goal, goal));
    }
    let returns: Vec<f64> = index.episodes.iter().map(|e| e.return_).collect();
    let steps: Vec<usize> = index.episodes.iter().map(|e| e.steps).collect();
    let dmax = dists
        .iter()
        .copied()
        .filter(|d| d.is_finite())
        .fold(0.0, f64::max);
    let (rmin, rmax) = returns
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &r| {
            (a.min(r), b.max(r))
        });
    let i = info(index);
    Ok(DatasetStats {
        task: index.task.clone(),
        episodes: i.episodes,
        success_rate: i.success_rate,
        mean_return: i.mean_return,
        std_return: std(&returns),
        mean_steps: mean(&steps.iter().map(|&s| s as f64).collect::<Vec<_>>()),
        min_steps: steps.iter().copied().min().unwrap_or(0),
        max_steps: steps.iter().copied().max().unwrap_or(0),
        mean_goal_distance: mean(&dists),
        goal_distance_histogram: Histogram::new(&dists, bins, 0.0, dmax.max(1e-9)),
        return_histogram: Histogram::new(
            &returns,
            bins,
            if rmin.is_finite() { rmin } else { 0.0 },
            if rmax.is_finite() { rmax } else { 1.0 },
        ),
        goal_distances: dists,
    })
}

/// Which episodes `filter` keeps.
#[derive(Debug, Clone, Default)]
pub struct EpisodeFilter {
    /// Keep only successful (`Some(true)`) or failed (`Some(false)`) episodes.
    pub success: Option<bool>,
    pub min_return: Option<f64>,
    pub max_return: Option<f64>,
    /// Keep only episodes whose source kind is this (e.g. `video`, `policy`).
    pub source_kind: Option<String>,
}

impl EpisodeFilter {
    pub fn keeps(&self, e: &EpisodeEntry) -> bool {
        self.success.is_none_or(|s| e.success == s)
            && self.min_return.is_none_or(|m| e.return_ >= m)
            && self.max_return.is_none_or(|m| e.return_ <= m)
            && self
                .source_kind
                .as_ref()
                .is_none_or(|k| source_kind(&e.source) == *k)
    }
}

fn copy_into(
    out: &mut DatasetWriter,
    src_dir: &Path,
    entries: &[EpisodeEntry],
) -> Result<usize, DatasetError> {
    for e in entries {
        out.import(&src_dir.join(&e.file), e)?;
    }
    Ok(entries.len())
}

/// Copies the episodes of `src` that `filter` keeps into a new dataset `dst`. Returns how many.
pub fn filter(src: &Path, dst: &Path, filter: &EpisodeFilter) -> Result<usize, DatasetError> {
    let reader = DatasetReader::open(src)?;
    let keep: Vec<EpisodeEntry> = reader
        .index()
        .episodes
        .iter()
        .filter(|e| filter.keeps(e))
        .cloned()
        .collect();
    let mut out = DatasetWriter::create_like(dst, reader.index(), src)?;
    copy_into(&mut out, src, &keep)
}

/// Merges datasets of the same task and dimensions into a new dataset `dst`.
pub fn merge(srcs: &[&Path], dst: &Path) -> Result<usize, DatasetError> {
    let Some(first) = srcs.first() else {
        return Err(DatasetError::Incompatible {
            dir: dst.to_path_buf(),
            message: "nothing to merge".into(),
        });
    };
    let readers = srcs
        .iter()
        .map(|d| DatasetReader::open(d))
        .collect::<Result<Vec<_>, _>>()?;
    for (r, d) in readers.iter().zip(srcs) {
        let (a, b) = (readers[0].index(), r.index());
        if a.task != b.task || a.dims != b.dims {
            return Err(DatasetError::Incompatible {
                dir: d.to_path_buf(),
                message: format!(
                    "task '{}' {:?} differs from '{}' {:?} of {}",
                    b.task,
                    b.dims,
                    a.task,
                    a.dims,
                    first.display()
                ),
            });
        }
    }
    let mut out = DatasetWriter::create_like(dst, readers[0].index(), first)?;
    let mut n = 0;
    for (r, d) in readers.iter().zip(srcs) {
        n += copy_into(&mut out, d, &r.index().episodes)?;
    }
    Ok(n)
}
