//! The comparison of training runs by the thesis's protocol (Kuang 2023, Tables 3.1 and
//! 4.1-4.3; statistics in [`crate::experiment::stats`]): runs grouped by method (or label), learning
//! curves against epochs, env steps and wall-clock time, and stage-improvement t-tests against
//! a baseline, written as figures (PNG and SVG), `stages.md`, `stages.csv` and
//! `comparison.json`; with Goal-SGAIL runs also its expert buffer over the epochs
//! (`expert_buffer_size`, `expert_buffer_demo_share`, `expert_buffer.csv`); with Goal-GAIL or
//! Goal-SGAIL runs the two populations of their batches, agent and expert rows (`populations_*`
//! figures and `populations.csv`: Q, sigmoid(D), mixed reward, D's accuracy per side); and
//! where the runs' epochs were timed, the split of an epoch's time by phase (`stages.md`'s
//! "Time per epoch", `phases.csv`).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::core::metrics::PHASES;
use crate::experiment::figures::{self, Axes};
use crate::experiment::stats::{band, compare, mean_std, Band, SeedCurve, Stage};
use crate::{trainer::run_dir, EpochMetrics, TrainError};

fn fail(msg: String) -> TrainError {
    TrainError::Run(msg)
}

/// What a curve's x value is, per epoch row.
type XAxis = fn(&EpochMetrics) -> f64;

/// One run, read back.
struct Run {
    dir: PathBuf,
    /// The run's label, or its method's name.
    method: String,
    task: String,
    seed: u64,
    metrics: Vec<EpochMetrics>,
}

/// The run directories among `paths` (each a run, or a directory of runs one level down).
pub fn find_runs(paths: &[PathBuf]) -> Result<Vec<PathBuf>, TrainError> {
    let mut out = Vec::new();
    for p in paths {
        if p.join("config.toml").is_file() {
            out.push(p.clone());
            continue;
        }
        if !p.is_dir() {
            return Err(fail(format!(
                "{}: not a run directory (no such directory)",
                p.display()
            )));
        }
        let mut found: Vec<PathBuf> = std::fs::read_dir(p)
            .map_err(|e| fail(format!("reading {}: {e}", p.display())))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|d| d.join("config.toml").is_file())
            .collect();
        if found.is_empty() {
            return Err(fail(format!(
                "{}: neither a run directory (config.toml) nor a directory of runs",
                p.display()
            )));
        }
        found.sort();
        out.extend(found);
    }
    Ok(out)
}

fn read_run(dir: &Path) -> Result<Run, TrainError> {
    let cfg = run_dir::read_config(dir)?;
    let metrics = run_dir::read_metrics(dir)?;
    if metrics.is_empty() {
        return Err(fail(format!(
            "{}: no finished epoch in metrics.csv",
            dir.display()
        )));
    }
    Ok(Run {
        dir: dir.to_path_buf(),
        method: cfg.label.clone().unwrap_or_else(|| cfg.train.label()),
        task: cfg.task,
        seed: cfg.train.seed,
        metrics,
    })
}

#[derive(Debug, Serialize)]
pub struct MethodReport {
    pub seeds: Vec<u64>,
    /// Mean test success over seeds at the last epoch every run of the method has.
    pub final_mean: f64,
    pub stages: Vec<Stage>,
    /// Where an epoch's time went: per timing column of `metrics.csv` ([`PHASES`] and
    /// `disc_score_secs`), the mean seconds per epoch over the runs' epochs that were timed
    /// (rows written before the columns existed, all zero, are left out); empty when none was.
    pub epoch_secs: BTreeMap<String, f64>,
}

#[derive(Debug, Serialize)]
pub struct Report {
    pub baseline: String,
    pub task: String,
    pub stage_epochs: usize,
    pub methods: BTreeMap<String, MethodReport>,
    pub warnings: Vec<String>,
}

fn curves(runs: &[&Run], f: impl Fn(&EpochMetrics) -> f64) -> Vec<SeedCurve> {
    runs.iter()
        .map(|r| SeedCurve {
            seed: r.seed,
            values: r.metrics.iter().map(&f).collect(),
        })
        .collect()
}

/// Compares the runs under `paths` with `baseline` and writes the figures and tables into
/// `out` (see the module docs); returns the report.
pub fn compare_runs(
    paths: &[PathBuf],
    baseline: &str,
    stage_epochs: usize,
    kind: Band,
    out: &Path,
) -> Result<Report, TrainError> {
    if stage_epochs == 0 {
        return Err(fail("--stage-epochs must be at least 1".into()));
    }
    let runs: Vec<Run> = find_runs(paths)?
        .iter()
        .map(|d| read_run(d))
        .collect::<Result<_, TrainError>>()?;
    let mut warnings = Vec::new();
    let task = runs[0].task.clone();
    for r in &runs {
        if r.task != task {
            return Err(fail(format!(
                "{} is a run on '{}', {} on '{task}': compare runs of one task",
                r.dir.display(),
                r.task,
                runs[0].dir.display()
            )));
        }
    }
    let mut groups: BTreeMap<String, Vec<&Run>> = BTreeMap::new();
    for r in &runs {
        groups.entry(r.method.clone()).or_default().push(r);
    }
    for (m, rs) in &groups {
        let mut seeds: Vec<u64> = rs.iter().map(|r| r.seed).collect();
        seeds.sort();
        if let Some(w) = seeds.windows(2).find(|w| w[0] == w[1]) {
            return Err(fail(format!(
                "two runs of {m} with seed {}: give each seed once",
                w[0]
            )));
        }
    }
    let Some(base) = groups.get(baseline) else {
        return Err(fail(format!(
            "no run of the baseline '{baseline}' among the runs (methods: {})",
            groups.keys().cloned().collect::<Vec<_>>().join(", ")
        )));
    };
    let test = |r: &EpochMetrics| r.test_success;
    let base_curves = curves(base, test);
    let mut methods = BTreeMap::new();
    for (m, rs) in &groups {
        let mc = curves(rs, test);
        let epochs = mc.iter().map(|c| c.values.len()).min().unwrap_or(0);
        let final_vals: Vec<f64> = mc.iter().map(|c| c.values[epochs - 1]).collect();
        let seeds: Vec<u64> = {
            let mut s: Vec<u64> = mc.iter().map(|c| c.seed).collect();
            s.sort();
            s
        };
        let stages = if m == baseline {
            Vec::new()
        } else {
            let c = compare(&mc, &base_curves, stage_epochs);
            warnings.extend(c.warnings.iter().map(|w| format!("{m} vs {baseline}: {w}")));
            c.stages
        };
        methods.insert(
            m.clone(),
            MethodReport {
                seeds,
                final_mean: mean_std(&final_vals).0,
                stages,
                epoch_secs: epoch_secs(rs),
            },
        );
    }
    std::fs::create_dir_all(out).map_err(|e| fail(format!("creating {}: {e}", out.display())))?;
    // Curves against epochs, env steps and wall-clock time (x = mean over seeds per epoch).
    let band_name = if kind == Band::MeanStd {
        "mean ± std"
    } else {
        "median, IQR"
    };
    let axes: [(&str, &str, XAxis); 3] = [
        ("curves", "epoch", |m| m.epoch as f64),
        ("curves_env_steps", "env steps", |m| m.env_steps as f64),
        ("curves_wall", "wall-clock seconds", |m| m.wall_secs),
    ];
    for (file, x_label, xf) in axes {
        let series: Vec<figures::Band> = groups
            .iter()
            .map(|(m, rs)| group_band(m, rs, test, xf, kind))
            .collect();
        let axes = Axes {
            title: format!("test success on {task} ({band_name} over seeds)"),
            x_label: x_label.into(),
            y_label: "test success rate".into(),
            y_range: Some((0.0, 1.0)),
        };
        save_bands(out, file, &axes, &series)?;
    }
    expert_buffer_figures(&groups, &task, out)?;
    population_figures(&groups, &task, out)?;
    let report = Report {
        baseline: baseline.to_string(),
        task: task.clone(),
        stage_epochs,
        methods,
        warnings,
    };
    let write = |name: &str, text: String| {
        let p = out.join(name);
        std::fs::write(&p, text).map_err(|e| fail(format!("{}: {e}", p.display())))
    };
    write("stages.md", markdown(&report))?;
    write("stages.csv", csv(&report))?;
    write("phases.csv", phases_csv(&report))?;
    write(
        "comparison.json",
        serde_json::to_string_pretty(&report).map_err(|e| fail(e.to_string()))?,
    )?;
    Ok(report)
}

/// [`MethodReport::epoch_secs`] of a group's runs.
fn epoch_secs(runs: &[&Run]) -> BTreeMap<String, f64> {
    let timed: Vec<&EpochMetrics> = runs
        .iter()
        .flat_map(|r| &r.metrics)
        .filter(|m| {
            PHASES
                .iter()
                .any(|(c, _)| m.phase_secs(c).unwrap_or(0.0) > 0.0)
        })
        .collect();
    if timed.is_empty() {
        return BTreeMap::new();
    }
    PHASES
        .iter()
        .map(|(c, _)| *c)
        .chain(["disc_score_secs"])
        .map(|c| {
            let total: f64 = timed.iter().filter_map(|m| m.phase_secs(c)).sum();
            (c.to_string(), total / timed.len() as f64)
        })
        .collect()
}

/// One group's band of `y` (centre and spread over seeds per epoch) against the seeds' mean
/// of `x`.
fn group_band(
    name: &str,
    runs: &[&Run],
    y: impl Fn(&EpochMetrics) -> f64,
    x: impl Fn(&EpochMetrics) -> f64,
    kind: Band,
) -> figures::Band {
    let ys = band(&curves(runs, y), kind);
    let xs = band(&curves(runs, x), Band::MeanStd);
    figures::Band {
        name: format!("{name} ({} seeds)", runs.len()),
        points: xs
            .iter()
            .zip(&ys)
            .map(|(x, y)| (x.0, y.0, y.1, y.2))
            .collect(),
    }
}

/// Goal-SGAIL's R_E over the epochs, for the groups that have one: its size and the share of
/// original demos in it (`expert_buffer_size`, `expert_buffer_demo_share`, mean ± std over
/// seeds), and `expert_buffer.csv` with every `re_*` column's mean over seeds per epoch.
fn expert_buffer_figures(
    groups: &BTreeMap<String, Vec<&Run>>,
    task: &str,
    out: &Path,
) -> Result<(), TrainError> {
    let with_re: Vec<(&String, &Vec<&Run>)> = groups
        .iter()
        .filter(|(_, rs)| rs.iter().any(|r| r.metrics.iter().any(|m| m.re_size > 0)))
        .collect();
    if with_re.is_empty() {
        return Ok(());
    }
    let epoch = |m: &EpochMetrics| m.epoch as f64;
    type Col = fn(&EpochMetrics) -> f64;
    /// File name, y label, column, y range.
    type Fig = (&'static str, &'static str, Col, Option<(f64, f64)>);
    let figs: [Fig; 2] = [
        (
            "expert_buffer_size",
            "episodes in R_E",
            |m| m.re_size as f64,
            None,
        ),
        (
            "expert_buffer_demo_share",
            "share of original demos in R_E",
            |m| m.re_demo_share,
            Some((0.0, 1.0)),
        ),
    ];
    for (file, y_label, col, y_range) in figs {
        let series: Vec<figures::Band> = with_re
            .iter()
            .map(|(m, rs)| group_band(m, rs, col, epoch, Band::MeanStd))
            .collect();
        let axes = Axes {
            title: format!("Goal-SGAIL's expert buffer R_E on {task} (mean ± std over seeds)"),
            x_label: "epoch".into(),
            y_label: y_label.into(),
            y_range,
        };
        save_bands(out, file, &axes, &series)?;
    }
    let cols: [NamedCol; 7] = [
        ("re_far", |m| m.re_far as f64),
        ("re_better", |m| m.re_better as f64),
        ("re_rejected", |m| m.re_rejected as f64),
        ("re_evicted", |m| m.re_evicted as f64),
        ("re_size", |m| m.re_size as f64),
        ("re_demo_share", |m| m.re_demo_share),
        ("re_mean_return", |m| m.re_mean_return),
    ];
    write_column_means(&with_re, &cols, &out.join("expert_buffer.csv"))
}

/// `out/file.png` and `out/file.svg`: `series` as bands on `axes`.
fn save_bands(
    out: &Path,
    file: &str,
    axes: &Axes,
    series: &[figures::Band],
) -> Result<(), TrainError> {
    for ext in ["png", "svg"] {
        figures::bands(&out.join(format!("{file}.{ext}")), axes, series)
            .map_err(|e| fail(e.to_string()))?;
    }
    Ok(())
}

/// A column of `metrics.csv`, by name and as a function of the row.
type NamedCol = (&'static str, fn(&EpochMetrics) -> f64);

/// `path` as CSV: per group and epoch, the seeds' mean of each of `cols`.
fn write_column_means(
    groups: &[(&String, &Vec<&Run>)],
    cols: &[NamedCol],
    path: &Path,
) -> Result<(), TrainError> {
    let mut text = String::from("method,epoch,seeds");
    for (c, _) in cols {
        text += &format!(",{c}");
    }
    text.push('\n');
    for (m, rs) in groups {
        let per_col: Vec<Vec<(f64, f64, f64)>> = cols
            .iter()
            .map(|(_, f)| band(&curves(rs, *f), Band::MeanStd))
            .collect();
        for e in 0..per_col[0].len() {
            text += &format!("{m},{},{}", e + 1, rs.len());
            for c in &per_col {
                text += &format!(",{:.4}", c[e].0);
            }
            text.push('\n');
        }
    }
    std::fs::write(path, text).map_err(|e| fail(format!("{}: {e}", path.display())))
}

/// The GAIL methods' two populations over the epochs, for the groups whose discriminator
/// trained: the critic's Q, sigmoid(D) and the mixed reward on the agent's own rows and on the
/// expert rows of the policy updates, and D's accuracy on each side (`populations_q`,
/// `populations_d`, `populations_reward`, `populations_acc`; mean ± std over seeds), and
/// `populations.csv` with those columns' means over seeds per epoch.
fn population_figures(
    groups: &BTreeMap<String, Vec<&Run>>,
    task: &str,
    out: &Path,
) -> Result<(), TrainError> {
    let gail: Vec<(&String, &Vec<&Run>)> = groups
        .iter()
        .filter(|(_, rs)| {
            rs.iter()
                .any(|r| r.metrics.iter().any(|m| m.disc_batches > 0))
        })
        .collect();
    if gail.is_empty() {
        return Ok(());
    }
    let epoch = |m: &EpochMetrics| m.epoch as f64;
    type Col = fn(&EpochMetrics) -> f64;
    /// File name, y label, the agent rows' and the expert rows' column, y range.
    type Fig = (&'static str, &'static str, Col, Col, Option<(f64, f64)>);
    let figs: [Fig; 4] = [
        (
            "populations_q",
            "mean Q",
            |m| m.agent_mean_q,
            |m| m.expert_mean_q,
            None,
        ),
        (
            "populations_d",
            "mean sigmoid(D)",
            |m| m.agent_d_prob,
            |m| m.expert_d_prob,
            Some((0.0, 1.0)),
        ),
        (
            "populations_reward",
            "mean mixed reward",
            |m| m.agent_reward,
            |m| m.expert_reward,
            None,
        ),
        (
            "populations_acc",
            "discriminator accuracy",
            |m| m.disc_agent_acc,
            |m| m.disc_expert_acc,
            Some((0.0, 1.0)),
        ),
    ];
    for (file, y_label, agent, expert, y_range) in figs {
        let mut series = Vec::new();
        for (m, rs) in &gail {
            for (who, col) in [("agent rows", agent), ("expert rows", expert)] {
                let mut b = group_band(m, rs, col, epoch, Band::MeanStd);
                b.name = format!("{m}, {who} ({} seeds)", rs.len());
                series.push(b);
            }
        }
        let axes = Axes {
            title: format!("{y_label} on agent and expert rows, {task} (mean ± std over seeds)"),
            x_label: "epoch".into(),
            y_label: y_label.into(),
            y_range,
        };
        save_bands(out, file, &axes, &series)?;
    }
    let cols: [NamedCol; 9] = [
        ("disc_batches", |m| m.disc_batches as f64),
        ("disc_agent_acc", |m| m.disc_agent_acc),
        ("disc_expert_acc", |m| m.disc_expert_acc),
        ("agent_mean_q", |m| m.agent_mean_q),
        ("expert_mean_q", |m| m.expert_mean_q),
        ("agent_d_prob", |m| m.agent_d_prob),
        ("expert_d_prob", |m| m.expert_d_prob),
        ("agent_reward", |m| m.agent_reward),
        ("expert_reward", |m| m.expert_reward),
    ];
    write_column_means(&gail, &cols, &out.join("populations.csv"))
}

fn p_text(p: Option<f64>) -> String {
    match p {
        None => "-".into(),
        Some(p) if p < 0.001 => "<0.001".into(),
        Some(p) => format!("{p:.3}"),
    }
}

/// The stage table as Markdown (what `dexlfd compare` prints).
pub fn markdown(r: &Report) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Stage improvement over {} on {} (stages of {} epochs)\n",
        r.baseline, r.task, r.stage_epochs
    );
    let _ = writeln!(
        s,
        "Improvement = test success minus the baseline's, per epoch and seed, averaged over the\nstage; mean ± std across seeds; p (seeds): one-sample t-test of the per-seed stage means\n(H0: mean = 0); p (pooled): the same test on every epoch x seed improvement of the stage;\n**bold** where the mean is positive and p (seeds) < 0.05; detectable: the smallest mean\nimprovement the seeds test would find (5%, power 80%) at the stage's seed std.\n"
    );
    let _ = writeln!(
        s,
        "| method | seeds | final success | stage | epochs | mean | std | p (seeds) | p (pooled) | detectable |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|");
    for (m, mr) in &r.methods {
        let seeds = mr
            .seeds
            .iter()
            .map(|x| x.to_string())
            .collect::<Vec<_>>()
            .join(",");
        if mr.stages.is_empty() {
            let _ = writeln!(
                s,
                "| {m} | {seeds} | {:.3} | - | - | - | - | - | - | - |",
                mr.final_mean
            );
        }
        for st in &mr.stages {
            let (b0, b1) = if st.significant {
                ("**", "**")
            } else {
                ("", "")
            };
            let _ = writeln!(
                s,
                "| {m} | {seeds} | {:.3} | {} | {}-{} | {b0}{:+.3}{b1} | {:.3} | {b0}{}{b1} | {} | {} |",
                mr.final_mean,
                st.stage,
                st.first_epoch,
                st.last_epoch,
                st.mean,
                st.std,
                p_text(st.p_value_seeds),
                p_text(st.p_value_pooled),
                st.detectable
                    .map(|d| format!("{d:.3}"))
                    .unwrap_or_else(|| "-".into())
            );
        }
    }
    s += &phase_table(r);
    if !r.warnings.is_empty() {
        let _ = writeln!(s, "\nNot averaged:");
        for w in &r.warnings {
            let _ = writeln!(s, "- {w}");
        }
    }
    s
}

/// The per-phase split of an epoch's time, one row per method (empty when no run was timed).
fn phase_table(r: &Report) -> String {
    let timed: Vec<(&String, &MethodReport)> = r
        .methods
        .iter()
        .filter(|(_, mr)| !mr.epoch_secs.is_empty())
        .collect();
    if timed.is_empty() {
        return String::new();
    }
    let mut s = String::from(
        "\n## Time per epoch\n\nMean seconds per epoch over the runs' timed epochs (`metrics.csv`'s \
         per-phase columns), and each phase's share of their sum; the discriminator's scoring \
         of the policy batches is part of the policy updates.\n\n| method | epoch (s) |",
    );
    for (_, label) in PHASES {
        let _ = write!(s, " {label} |");
    }
    s += " of which D scoring |\n|---|---|";
    s += &"---|".repeat(PHASES.len() + 1);
    s.push('\n');
    for (m, mr) in timed {
        let secs = |c: &str| mr.epoch_secs.get(c).copied().unwrap_or(0.0);
        let total: f64 = PHASES.iter().map(|(c, _)| secs(c)).sum();
        let _ = write!(s, "| {m} | {total:.2} |");
        for (c, _) in PHASES {
            let _ = write!(
                s,
                " {:.2} ({:.0}%) |",
                secs(c),
                100.0 * secs(c) / total.max(1e-12)
            );
        }
        let _ = writeln!(s, " {:.2} |", secs("disc_score_secs"));
    }
    s
}

/// The per-phase seconds per epoch as CSV, one row per method and column.
pub fn phases_csv(r: &Report) -> String {
    let mut s = String::from("method,column,secs_per_epoch\n");
    for (m, mr) in &r.methods {
        for (c, v) in &mr.epoch_secs {
            let _ = writeln!(s, "{m},{c},{v}");
        }
    }
    s
}

/// The stage table as CSV, one row per method and stage.
pub fn csv(r: &Report) -> String {
    let mut s = String::from(
        "method,baseline,stage,first_epoch,last_epoch,seeds,mean,std,p_value_seeds,p_value_pooled,significant,detectable\n",
    );
    for (m, mr) in &r.methods {
        for st in &mr.stages {
            let _ = writeln!(
                s,
                "{m},{},{},{},{},{},{},{},{},{},{},{}",
                r.baseline,
                st.stage,
                st.first_epoch,
                st.last_epoch,
                mr.seeds.len(),
                st.mean,
                st.std,
                st.p_value_seeds.map(|p| p.to_string()).unwrap_or_default(),
                st.p_value_pooled.map(|p| p.to_string()).unwrap_or_default(),
                st.significant,
                st.detectable.map(|d| d.to_string()).unwrap_or_default()
            );
        }
    }
    s
}
