//! `dexlfd compare`: learning curves of several methods and the thesis's stage-improvement
//! t-tests against a baseline (protocol in `dexlfd_imitation::compare`).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context as _};
use clap::Args;
use dexlfd_imitation::compare::{band, compare, mean_std, Band, SeedCurve, Stage};
use dexlfd_imitation::run;
use dexlfd_imitation::EpochMetrics;
use serde::Serialize;

use super::plot::{bands_png, bands_svg, BandSeries};

#[derive(Debug, Args)]
pub struct CompareArgs {
    /// Run directories of `dexlfd train`, or directories holding them (one level down).
    #[arg(required = true)]
    runs: Vec<PathBuf>,
    /// The method (or run label) the others are compared with.
    #[arg(long, default_value = "her")]
    baseline: String,
    /// Epochs per stage (thesis: 10; 5 for short tasks).
    #[arg(long, default_value_t = 10)]
    stage_epochs: usize,
    /// Band of the curves: std (mean ± std) or iqr (median, 25th-75th percentile).
    #[arg(long, default_value = "std")]
    band: String,
    /// Output directory: curves{,_env_steps,_wall}.{png,svg}, stages.md, stages.csv,
    /// comparison.json.
    #[arg(long, default_value = "compare")]
    out: PathBuf,
    /// Print the comparison as JSON: {baseline, methods: {NAME: {seeds, final_mean, stages:
    /// [{stage, mean, std, p_value, significant}]}}, warnings}.
    #[arg(long)]
    json: bool,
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

fn find_runs(paths: &[PathBuf]) -> anyhow::Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for p in paths {
        if p.join("config.toml").is_file() {
            out.push(p.clone());
            continue;
        }
        if !p.is_dir() {
            bail!("{}: not a run directory (no such directory)", p.display());
        }
        let mut found: Vec<PathBuf> = std::fs::read_dir(p)
            .with_context(|| format!("reading {}", p.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|d| d.join("config.toml").is_file())
            .collect();
        if found.is_empty() {
            bail!(
                "{}: neither a run directory (config.toml) nor a directory of runs",
                p.display()
            );
        }
        found.sort();
        out.extend(found);
    }
    Ok(out)
}

fn read_run(dir: &Path) -> anyhow::Result<Run> {
    let cfg = run::read_config(dir)?;
    let metrics = run::read_metrics(dir)?;
    if metrics.is_empty() {
        bail!("{}: no finished epoch in metrics.csv", dir.display());
    }
    Ok(Run {
        dir: dir.to_path_buf(),
        method: cfg
            .label
            .clone()
            .unwrap_or_else(|| cfg.train.method.name().to_string()),
        task: cfg.task,
        seed: cfg.train.seed,
        metrics,
    })
}

#[derive(Debug, Serialize)]
struct MethodReport {
    seeds: Vec<u64>,
    /// Mean test success over seeds at the last epoch every run of the method has.
    final_mean: f64,
    stages: Vec<Stage>,
}

#[derive(Debug, Serialize)]
struct Report {
    baseline: String,
    task: String,
    stage_epochs: usize,
    methods: BTreeMap<String, MethodReport>,
    warnings: Vec<String>,
}

fn curves(runs: &[&Run], f: impl Fn(&EpochMetrics) -> f64) -> Vec<SeedCurve> {
    runs.iter()
        .map(|r| SeedCurve {
            seed: r.seed,
            values: r.metrics.iter().map(&f).collect(),
        })
        .collect()
}

pub fn run(a: CompareArgs) -> anyhow::Result<()> {
    let kind = match a.band.as_str() {
        "std" => Band::MeanStd,
        "iqr" => Band::MedianIqr,
        b => bail!("unknown --band '{b}' (std, iqr)"),
    };
    let runs: Vec<Run> = find_runs(&a.runs)?
        .iter()
        .map(|d| read_run(d))
        .collect::<anyhow::Result<_>>()?;
    let mut warnings = Vec::new();
    let task = runs[0].task.clone();
    for r in &runs {
        if r.task != task {
            bail!(
                "{} is a run on '{}', {} on '{task}': compare runs of one task",
                r.dir.display(),
                r.task,
                runs[0].dir.display()
            );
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
            bail!("two runs of {m} with seed {}: give each seed once", w[0]);
        }
    }
    let Some(base) = groups.get(&a.baseline) else {
        bail!(
            "no run of the baseline '{}' among the runs (methods: {})",
            a.baseline,
            groups.keys().cloned().collect::<Vec<_>>().join(", ")
        );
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
        let stages = if *m == a.baseline {
            Vec::new()
        } else {
            let c = compare(&mc, &base_curves, a.stage_epochs);
            warnings.extend(
                c.warnings
                    .iter()
                    .map(|w| format!("{m} vs {}: {w}", a.baseline)),
            );
            c.stages
        };
        methods.insert(
            m.clone(),
            MethodReport {
                seeds,
                final_mean: mean_std(&final_vals).0,
                stages,
            },
        );
    }
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    // Curves against epochs, env steps and wall-clock time (x = mean over seeds per epoch).
    let band_name = if kind == Band::MeanStd {
        "mean +/- std"
    } else {
        "median, IQR"
    };
    let axes: [(&str, &str, XAxis); 3] = [
        ("curves", "epoch", |m| m.epoch as f64),
        ("curves_env_steps", "env steps", |m| m.env_steps as f64),
        ("curves_wall", "wall-clock seconds", |m| m.wall_secs),
    ];
    for (file, x_label, xf) in axes {
        let series: Vec<BandSeries> = groups
            .iter()
            .map(|(m, rs)| {
                let ys = band(&curves(rs, test), kind);
                let xs = band(&curves(rs, xf), Band::MeanStd);
                BandSeries {
                    name: m,
                    points: xs
                        .iter()
                        .zip(&ys)
                        .map(|(x, y)| (x.0, y.0, y.1, y.2))
                        .collect(),
                }
            })
            .collect();
        let title = format!("test success on {task} ({band_name} over seeds)");
        bands_png(
            &a.out.join(format!("{file}.png")),
            &title,
            x_label,
            &series,
            Some((0.0, 1.0)),
        )?;
        bands_svg(
            &a.out.join(format!("{file}.svg")),
            &title,
            x_label,
            &series,
            Some((0.0, 1.0)),
        )?;
    }
    let report = Report {
        baseline: a.baseline.clone(),
        task: task.clone(),
        stage_epochs: a.stage_epochs,
        methods,
        warnings,
    };
    let md = markdown(&report);
    std::fs::write(a.out.join("stages.md"), &md)?;
    std::fs::write(a.out.join("stages.csv"), csv(&report))?;
    std::fs::write(
        a.out.join("comparison.json"),
        serde_json::to_string_pretty(&report)?,
    )?;
    for w in &report.warnings {
        eprintln!("warning: {w}");
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{md}");
        println!(
            "\n{}: curves.png/.svg (also against env steps and wall-clock time), stages.md, stages.csv, comparison.json",
            a.out.display()
        );
    }
    Ok(())
}

fn p_text(p: Option<f64>) -> String {
    match p {
        None => "-".into(),
        Some(p) if p < 0.001 => "<0.001".into(),
        Some(p) => format!("{p:.3}"),
    }
}

fn markdown(r: &Report) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Stage improvement over {} on {} (stages of {} epochs)\n",
        r.baseline, r.task, r.stage_epochs
    );
    let _ = writeln!(
        s,
        "Improvement = test success minus the baseline's, per epoch and seed, averaged over the\nstage; mean ± std across seeds, p from a one-sample t-test (H0: mean = 0); **bold** where\nthe mean is positive and p < 0.05.\n"
    );
    let _ = writeln!(
        s,
        "| method | seeds | final success | stage | epochs | mean | std | p |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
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
                "| {m} | {seeds} | {:.3} | - | - | - | - | - |",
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
                "| {m} | {seeds} | {:.3} | {} | {}-{} | {b0}{:+.3}{b1} | {:.3} | {b0}{}{b1} |",
                mr.final_mean,
                st.stage,
                st.first_epoch,
                st.last_epoch,
                st.mean,
                st.std,
                p_text(st.p_value)
            );
        }
    }
    if !r.warnings.is_empty() {
        let _ = writeln!(s, "\nNot averaged:");
        for w in &r.warnings {
            let _ = writeln!(s, "- {w}");
        }
    }
    s
}

fn csv(r: &Report) -> String {
    let mut s = String::from(
        "method,baseline,stage,first_epoch,last_epoch,seeds,mean,std,p_value,significant\n",
    );
    for (m, mr) in &r.methods {
        for st in &mr.stages {
            let _ = writeln!(
                s,
                "{m},{},{},{},{},{},{},{},{},{}",
                r.baseline,
                st.stage,
                st.first_epoch,
                st.last_epoch,
                mr.seeds.len(),
                st.mean,
                st.std,
                st.p_value.map(|p| p.to_string()).unwrap_or_default(),
                st.significant
            );
        }
    }
    s
}
