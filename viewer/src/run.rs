//! A run's learning curves from its `metrics.csv`, and its evaluation episodes.
use super::*;
use std::path::Path;

/// Learning curves from a run's metrics.csv, one point per row, on the timelines `epoch`,
/// `cycle` (cycles counted over the whole run) and `wall_time`.
pub(super) fn log_run(rec: &RecordingStream, dir: &Path) -> Result<Summary, ViewerError> {
    let file = dir.join("metrics.csv");
    let text = std::fs::read_to_string(&file).map_err(|e| ViewerError::Input {
        path: file.clone(),
        message: e.to_string(),
    })?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines
        .next()
        .ok_or_else(|| ViewerError::Input {
            path: file.clone(),
            message: "empty metrics.csv".into(),
        })?
        .split(',')
        .collect();
    let col = |name: &str| header.iter().position(|h| *h == name);
    let (Some(epoch), Some(cycle)) = (col("epoch"), col("cycle")) else {
        return Err(ViewerError::Input {
            path: file,
            message: "metrics.csv has no epoch/cycle columns".into(),
        });
    };
    let rows: Vec<Vec<f64>> = lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            l.split(',')
                .map(|v| v.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    let group = |name: &str| {
        if name.contains("success") {
            Some("success")
        } else if name.contains("loss") || name == "mean_q" {
            Some("loss")
        } else if name.starts_with("expert") {
            Some("expert")
        } else if name.ends_with("_acc") || name == "q_filter_pass" || name == "gail_weight" {
            // The methods' own quantities: discriminator accuracies, DDPGfD's Q-filter.
            Some("method")
        } else {
            None
        }
    };
    let mut curves = 0;
    for (i, name) in header.iter().enumerate() {
        let Some(g) = group(name) else { continue };
        curves += 1;
        rec.log_static(
            format!("curves/{g}/{name}"),
            Arch::new("SeriesLines").with("names", vec![name.to_string()]),
        )?;
        for r in &rows {
            if r.len() != header.len() || !r[i].is_finite() {
                continue;
            }
            rec.set_duration_secs("wall_time", r[col("wall_secs").unwrap_or(0)]);
            rec.set_time_sequence("epoch", r[epoch] as i64);
            // `cycle` counts the cycles finished over the whole run (EpochMetrics::cycle).
            rec.set_time_sequence("cycle", r[cycle] as i64);
            rec.log(format!("curves/{g}/{name}"), Arch::scalars(r[i]))?;
        }
    }
    let config = std::fs::read_to_string(dir.join("config.toml")).unwrap_or_default();
    rec.log_static(
        "run_info",
        Arch::markdown(format!(
            "# Run {}\n\n{} rows of metrics.csv\n\n```toml\n{config}\n```\n",
            dir.display(),
            rows.len()
        )),
    )?;
    Ok(Summary {
        curves,
        ..Default::default()
    })
}
