//! A dataset's overview: success rate and the histograms of returns and goal distances.
use super::*;
use dexlfd_datasets::{read_episode, DatasetIndex};
use std::path::Path;

fn histogram(values: &[f64], bins: usize) -> (Vec<f64>, f64, f64) {
    let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (lo, hi) = if lo.is_finite() && hi > lo {
        (lo, hi)
    } else {
        (lo.min(0.0), lo.max(0.0) + 1.0)
    };
    let mut counts = vec![0.0; bins];
    for v in values {
        let b = (((v - lo) / (hi - lo)) * bins as f64).floor() as usize;
        counts[b.min(bins - 1)] += 1.0;
    }
    (counts, lo, hi)
}

/// The dataset overview: success rate, return histogram, goal-distance histogram.
pub(super) fn log_dataset_overview(
    rec: &RecordingStream,
    dir: &Path,
    index: &DatasetIndex,
) -> Result<(), ViewerError> {
    let n = index.episodes.len();
    let returns: Vec<f64> = index.episodes.iter().map(|e| e.return_).collect();
    let successes = index.episodes.iter().filter(|e| e.success).count();
    let mut dist = Vec::new();
    for e in &index.episodes {
        let ep = read_episode(&dir.join(&e.file))?;
        if let (Some(first), Some(last)) = (ep.steps.first(), ep.steps.last()) {
            dist.push(
                index
                    .goal_distance
                    .distance(&first.achieved_goal, &last.desired_goal),
            );
        }
    }
    let (rh, rlo, rhi) = histogram(&returns, 10);
    let (dh, dlo, dhi) = histogram(&dist, 10);
    rec.log_static("dataset/returns", Arch::new("BarChart").with("values", rh))?;
    rec.log_static(
        "dataset/goal_distance",
        Arch::new("BarChart").with("values", dh),
    )?;
    let md = format!(
        "# Dataset {}\n\n| | |\n|---|---|\n| task | {} |\n| episodes | {n} |\n| success rate | {:.1}% |\n| mean return | {:.2} |\n| returns (10 bins) | {rlo:.2} .. {rhi:.2} |\n| d(g_init, g) (10 bins) | {dlo:.3} .. {dhi:.3} |\n",
        dir.display(),
        index.task,
        100.0 * successes as f64 / n.max(1) as f64,
        returns.iter().sum::<f64>() / n.max(1) as f64,
    );
    rec.log_static("dataset/info", Arch::markdown(md))?;
    Ok(())
}
