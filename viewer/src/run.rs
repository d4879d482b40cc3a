//! A run's learning curves from its `metrics.csv`, and its evaluation episodes.
use super::*;
use std::path::Path;

/// Learning curves from a run's metrics.csv, one point per row, on the timelines `epoch`,
/// `cycle` (cycles counted over the whole run) and `wall_time`.
pub(super) fn log_run(rec: &RecordingStream, dir: &Path) -> Result<Summary, ViewerError> {
    let file = dir.join("metrics.csv");
    // The trainer's own reader: typed rows by column name (a file that does not parse names
    // its line).
    let history = dexlfd_imitation::core::metrics::read(&file).map_err(|e| ViewerError::Input {
        path: file.clone(),
        message: e.to_string(),
    })?;
    // The columns the file has (older files lack some; the typed rows hold them at 0).
    let header: Vec<String> = std::fs::read_to_string(&file)
        .unwrap_or_default()
        .lines()
        .next()
        .unwrap_or_default()
        .split(',')
        .map(|h| h.trim().to_string())
        .collect();
    // Each row by column name, once.
    let by_name: Vec<serde_json::Value> = history
        .iter()
        .map(|m| serde_json::to_value(m).unwrap_or_default())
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
    for name in &header {
        let Some(g) = group(name) else { continue };
        curves += 1;
        rec.log_static(
            format!("curves/{g}/{name}"),
            Arch::new("SeriesLines").with("names", vec![name.to_string()]),
        )?;
        for (m, row) in history.iter().zip(&by_name) {
            let v = row.get(name).and_then(|x| x.as_f64()).unwrap_or(f64::NAN);
            if !v.is_finite() {
                continue;
            }
            rec.set_duration_secs("wall_time", m.wall_secs);
            rec.set_time_sequence("epoch", m.epoch as i64);
            // `cycle` counts the cycles finished over the whole run (EpochMetrics::cycle).
            rec.set_time_sequence("cycle", m.cycle as i64);
            rec.log(format!("curves/{g}/{name}"), Arch::scalars(v))?;
        }
    }
    let config = std::fs::read_to_string(dir.join("config.toml")).unwrap_or_default();
    rec.log_static(
        "run_info",
        Arch::markdown(format!(
            "# Run {}\n\n{} rows of metrics.csv\n\n```toml\n{config}\n```\n",
            dir.display(),
            history.len()
        )),
    )?;
    Ok(Summary {
        curves,
        ..Default::default()
    })
}
