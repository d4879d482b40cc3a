//! PSES, prioritisation switching with ensembling strategy (thesis section 3.2, Algorithm 2).
//!
//! Several variants (DDPG+HER with different goal samplers: `future`, `gdp`, `mep` by
//! default) train side by side on the same seed; every `window` epochs (thesis: 2) the output
//! policy switches to the variant with the best mean test success over the previous window.
//! The first window's output is the first variant (the thesis initialises the selector with
//! one of them). The variants do not interact, so they train one after another, each an
//! ordinary run directory under `<run>/variants/<sampler>` (resumed and skipped like any run);
//! the PSES run's `metrics.csv` is then written from their histories: each row is the selected
//! variant's row, with `pses_selected`, `pses_best` and `pses_optimality` (the share of epochs
//! so far whose selected variant had the best test success of that epoch, ties counting as
//! best: thesis Table 3.2), and the compute of all variants together in `env_steps`,
//! `updates`, `wall_secs` and the per-phase timings.

use std::path::{Path, PathBuf};

use crate::core::metrics::EpochMetrics;
use crate::experiment::train::{self as exp, Continue, Outcome};
use crate::experiment::Progress;
use crate::trainer::run_dir::{self, RunConfig};
use crate::{experiment::figures, TrainError};

fn first_max(v: impl Iterator<Item = f64>) -> usize {
    let mut best = (0, f64::NEG_INFINITY);
    for (i, x) in v.enumerate() {
        if x > best.1 {
            best = (i, x);
        }
    }
    best.0
}

/// The selected variant at each epoch, from the variants' test-success curves (the common
/// epochs of all of them).
pub fn selections(curves: &[Vec<f64>], window: usize) -> Vec<usize> {
    let window = window.max(1);
    let epochs = curves.iter().map(Vec::len).min().unwrap_or(0);
    (0..epochs)
        .map(|e| {
            let w = e / window;
            if w == 0 {
                return 0;
            }
            let range = (w - 1) * window..w * window;
            first_max(
                curves
                    .iter()
                    .map(|c| c[range.clone()].iter().sum::<f64>() / window as f64),
            )
        })
        .collect()
}

/// The PSES rows from the variants' histories (module docs).
pub fn combine(variants: &[Vec<EpochMetrics>], window: usize) -> Vec<EpochMetrics> {
    let curves: Vec<Vec<f64>> = variants
        .iter()
        .map(|h| h.iter().map(|m| m.test_success).collect())
        .collect();
    let chosen = selections(&curves, window);
    let mut optimal = 0usize;
    chosen
        .iter()
        .enumerate()
        .map(|(e, &s)| {
            let best = first_max(curves.iter().map(|c| c[e]));
            optimal += (curves[s][e] >= curves[best][e]) as usize;
            let mut row = variants[s][e].clone();
            row.env_steps = variants.iter().map(|h| h[e].env_steps).sum();
            row.updates = variants.iter().map(|h| h[e].updates).sum();
            row.wall_secs = variants.iter().map(|h| h[e].wall_secs).sum();
            for (column, _) in crate::core::metrics::PHASES {
                let total = variants
                    .iter()
                    .filter_map(|h| h[e].phase_secs(column))
                    .sum();
                row.set_phase_secs(column, total);
            }
            row.disc_score_secs = variants.iter().map(|h| h[e].disc_score_secs).sum();
            row.pses_selected = s;
            row.pses_best = best;
            row.pses_optimality = optimal as f64 / (e + 1) as f64;
            row
        })
        .collect()
}

/// The directory of variant `sampler` of the PSES run in `dir`.
pub fn variant_dir(dir: &Path, sampler: &str) -> PathBuf {
    dir.join("variants").join(sampler)
}

/// Whether any variant of the PSES run in `dir` has trained.
pub fn has_started(dir: &Path) -> bool {
    std::fs::read_dir(dir.join("variants"))
        .map(|rd| rd.flatten().any(|e| exp::has_started(&e.path())))
        .unwrap_or(false)
}

/// Trains (or resumes) every variant of the PSES run in `dir`, then writes its `metrics.csv`
/// and curve.
pub fn train(
    dir: &Path,
    cfg: &RunConfig,
    opts: &Continue,
    progress: &mut dyn Progress,
) -> Result<Outcome, TrainError> {
    let p = &cfg.train.pses;
    let mut histories = Vec::new();
    let mut trained_now = 0;
    for (i, name) in p.variants.iter().enumerate() {
        let sampler = if name == "her" {
            "future"
        } else {
            name.as_str()
        };
        let vdir = variant_dir(dir, sampler);
        let mut vcfg = cfg.clone();
        vcfg.label = None;
        vcfg.train.method = "her".into();
        vcfg.train.goal_sampler = sampler.to_string();
        if !vdir.join("config.toml").is_file() {
            exp::create(&vdir, vcfg.clone())?;
        } else {
            let mut old = run_dir::read_config(&vdir)?;
            if old.train.epochs != vcfg.train.epochs {
                old.train.epochs = vcfg.train.epochs;
                run_dir::write_config(&vdir, &old)?;
            }
        }
        progress.line(&format!(
            "PSES variant {}/{}: HER + {sampler}",
            i + 1,
            p.variants.len()
        ));
        let out = exp::train(&vdir, opts, progress)?;
        trained_now = trained_now.max(out.trained_now);
        histories.push(run_dir::read_metrics(&vdir)?);
    }
    let rows = combine(&histories, p.window);
    run_dir::rewrite_metrics(dir, &rows)?;
    let title = format!(
        "PSES ({}) on {}: success rate",
        p.variants.join(", "),
        cfg.task
    );
    if !rows.is_empty() {
        figures::run_curve(dir, &title, &rows).map_err(|e| TrainError::Run(e.to_string()))?;
    }
    if let Some(last) = rows.last() {
        progress.line(&format!(
            "PSES: epoch {} output {} (test {:.2}), optimality {:.2}",
            last.epoch, p.variants[last.pses_selected], last.test_success, last.pses_optimality
        ));
    }
    Ok(Outcome {
        dir: dir.to_path_buf(),
        epochs_done: rows.len(),
        epochs: cfg.train.epochs,
        last: rows.last().cloned(),
        trained_now,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_output_follows_the_best_mean_of_the_previous_window() {
        // Variant 1 is best in epochs 1-2, variant 2 in epochs 3-4, variant 0 in 5-6.
        let curves = vec![
            vec![0.0, 0.1, 0.2, 0.2, 0.9, 0.9, 0.5],
            vec![0.5, 0.5, 0.3, 0.3, 0.4, 0.4, 0.5],
            vec![0.1, 0.2, 0.6, 0.7, 0.5, 0.5, 0.5],
        ];
        assert_eq!(selections(&curves, 2), vec![0, 0, 1, 1, 2, 2, 0]);
        assert_eq!(selections(&curves, 3), vec![0, 0, 0, 1, 1, 1, 0]);
        // A window of one epoch follows the previous epoch's best.
        assert_eq!(selections(&curves, 1), vec![0, 1, 1, 2, 2, 0, 0]);
    }

    #[test]
    fn optimality_counts_the_epochs_where_the_output_was_best() {
        let row = |t: f64| EpochMetrics {
            test_success: t,
            env_steps: 10,
            ..Default::default()
        };
        let h = |v: &[f64]| v.iter().map(|&t| row(t)).collect::<Vec<_>>();
        let variants = vec![h(&[0.0, 0.1, 0.2, 0.9]), h(&[0.5, 0.5, 0.3, 0.3])];
        let rows = combine(&variants, 2);
        // Epochs 1-2: variant 0 (not best); 3-4: variant 1 (best in epoch 3, not in 4).
        assert_eq!(
            rows.iter().map(|r| r.pses_selected).collect::<Vec<_>>(),
            vec![0, 0, 1, 1]
        );
        assert_eq!(
            rows.iter().map(|r| r.pses_best).collect::<Vec<_>>(),
            vec![1, 1, 1, 0]
        );
        assert_eq!(rows[3].pses_optimality, 0.25);
        assert_eq!(rows[2].test_success, 0.3);
        assert_eq!(rows[0].env_steps, 20);
    }
}
