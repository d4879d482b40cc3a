//! End-to-end: `dexlfd compare` on run directories with known curves; the stage means and
//! p-values are checked against scipy's one-sample t-test in `.venv`.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use dexlfd_imitation::trainer::run_dir::{self, RunConfig};
use dexlfd_imitation::{EpochMetrics, TrainConfig};

/// Writes a run directory whose test-success curve is `curve`.
fn fake_run(dir: &Path, method: &str, seed: u64, curve: &[f64]) {
    let cfg = RunConfig {
        task: "point-push".into(),
        task_config: String::new(),
        demos: None,
        workers: 0,
        label: None,
        train: TrainConfig {
            method: method.into(),
            seed,
            epochs: curve.len(),
            ..Default::default()
        },
    };
    run_dir::create(dir, &cfg).unwrap();
    for (i, &s) in curve.iter().enumerate() {
        let m = EpochMetrics {
            epoch: i + 1,
            cycle: (i + 1) * 50,
            env_steps: (i + 1) * 1000,
            wall_secs: (i + 1) as f64 * 2.0,
            test_success: s,
            ..Default::default()
        };
        run_dir::append_metrics(dir, &m).unwrap();
    }
}

fn dexlfd(args: &[&str], cwd: &Path) -> Output {
    common::dexlfd_in(cwd, args)
}

fn python() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python")
}

/// scipy's two-sided one-sample t-test p-value of H0: mean = 0.
fn scipy_p(x: &[f64]) -> f64 {
    let list = x
        .iter()
        .map(|v| format!("{v:.17}"))
        .collect::<Vec<_>>()
        .join(",");
    let o = Command::new(python())
        .args(["-c", &format!("from scipy import stats; print(repr(float(stats.ttest_1samp([{list}], 0.0).pvalue)))")])
        .output()
        .expect(".venv's python runs (make setup)");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).trim().parse().unwrap()
}

#[test]
fn compare_gives_the_known_stage_statistics() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path();
    let epochs = 20;
    // Baseline: a slow ramp, different per seed. DDPGfD: the baseline plus a per-seed offset
    // (stage 1) that grows in stage 2; Goal-GAIL: no better than the baseline, one seed short
    // and one run cut short (reported, not averaged).
    let base = |seed: u64, e: usize| 0.02 * e as f64 + 0.01 * seed as f64;
    let lift = [[0.10, 0.30], [0.05, 0.35], [0.12, 0.25], [0.08, 0.40]];
    for seed in 0..4u64 {
        let b: Vec<f64> = (0..epochs).map(|e| base(seed, e)).collect();
        fake_run(&root.join(format!("runs/her-s{seed}")), "her", seed, &b);
        let d: Vec<f64> = (0..epochs)
            .map(|e| base(seed, e) + lift[seed as usize][e / 10])
            .collect();
        fake_run(
            &root.join(format!("runs/ddpgfd-s{seed}")),
            "ddpgfd",
            seed,
            &d,
        );
        if seed < 3 {
            let n = if seed == 2 { 15 } else { epochs };
            let g: Vec<f64> = (0..n)
                .map(|e| base(seed, e) + 0.01 * (seed as f64 - 1.0))
                .collect();
            fake_run(
                &root.join(format!("runs/gail-s{seed}")),
                "goal-gail",
                seed,
                &g,
            );
        }
    }
    let o = dexlfd(
        &[
            "compare",
            "runs",
            "--baseline",
            "her",
            "--stage-epochs",
            "10",
            "--out",
            "cmp",
            "--json",
        ],
        root,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["baseline"], "her");
    let fd = &v["methods"]["ddpgfd"];
    assert_eq!(fd["seeds"], serde_json::json!([0, 1, 2, 3]));
    let stages = fd["stages"].as_array().unwrap();
    assert_eq!(stages.len(), 2);
    for (k, st) in stages.iter().enumerate() {
        let x: Vec<f64> = lift.iter().map(|l| l[k]).collect();
        let mean = x.iter().sum::<f64>() / 4.0;
        let std = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / 3.0).sqrt();
        assert!((st["mean"].as_f64().unwrap() - mean).abs() < 1e-9, "{st}");
        assert!((st["std"].as_f64().unwrap() - std).abs() < 1e-9, "{st}");
        let p = st["p_value"].as_f64().unwrap();
        let want = scipy_p(&x);
        assert!(
            (p - want).abs() < 1e-9 * want.max(1e-3),
            "stage {}: p {p} vs scipy {want}",
            k + 1
        );
        assert_eq!(st["significant"], true);
        assert_eq!(st["p_value_seeds"], st["p_value"]);
        // The smallest effect 4 seeds detect at 5% with power 80% (scipy.stats.t.ppf(0.975,
        // 3) = 3.1824463, t.ppf(0.8, 3) = 0.9784723).
        let detectable = (3.1824463 + 0.9784723) * std / 2.0;
        assert!(
            (st["detectable"].as_f64().unwrap() - detectable).abs() < 1e-6,
            "{st}"
        );
        // Pooled: every epoch x seed improvement of the stage (here each seed's lift, 10
        // times), scipy's one-sample t-test on those 40 values.
        let pooled: Vec<f64> = x.iter().flat_map(|&v| [v; 10]).collect();
        let pp = st["p_value_pooled"].as_f64().unwrap();
        let want = scipy_p(&pooled);
        assert!(
            (pp - want).abs() <= 1e-6 * want,
            "stage {}: pooled p {pp} vs scipy {want}",
            k + 1
        );
        assert!(pp < p, "40 values give the smaller p for the same effect");
    }
    // The final mean is over seeds at the last epoch.
    let final_want = (0..4u64)
        .map(|s| base(s, epochs - 1) + lift[s as usize][1])
        .sum::<f64>()
        / 4.0;
    assert!((fd["final_mean"].as_f64().unwrap() - final_want).abs() < 1e-9);
    // Goal-GAIL: one stage (15 common epochs), not significant, mismatches reported.
    let gail = &v["methods"]["goal-gail"];
    assert_eq!(gail["seeds"], serde_json::json!([0, 1, 2]));
    let gs = gail["stages"].as_array().unwrap();
    assert_eq!(gs.len(), 1);
    assert_eq!(gs[0]["significant"], false);
    let p = gs[0]["p_value"].as_f64().unwrap();
    assert!((p - scipy_p(&[-0.01, 0.0, 0.01])).abs() < 1e-9, "{p}");
    let warnings: Vec<String> = v["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_str().unwrap().to_string())
        .collect();
    assert!(
        warnings.iter().any(|w| w.contains("baseline seed 3")),
        "{warnings:?}"
    );
    assert!(
        warnings.iter().any(|w| w.contains("first 15")),
        "{warnings:?}"
    );
    for f in [
        "curves.png",
        "curves.svg",
        "curves_env_steps.png",
        "curves_wall.svg",
        "stages.md",
        "stages.csv",
        "comparison.json",
    ] {
        assert!(root.join("cmp").join(f).is_file(), "no {f}");
    }
    for f in [
        "curves.png",
        "curves.svg",
        "curves_env_steps.png",
        "curves_wall.png",
    ] {
        common::assert_figure(&root.join("cmp").join(f), 800, 500);
    }
    let md = std::fs::read_to_string(root.join("cmp/stages.md")).unwrap();
    assert!(md.contains("| ddpgfd |") && md.contains("**"), "{md}");
    let csv = std::fs::read_to_string(root.join("cmp/stages.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 2 + 1, "{csv}");

    // The IQR band, and the clear errors.
    let o = dexlfd(&["compare", "runs", "--band", "iqr", "--out", "cmp2"], root);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = dexlfd(
        &["compare", "runs/ddpgfd-s0", "runs/gail-s0", "--out", "cmp3"],
        root,
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("baseline 'her'"),
        "{err}"
    );
    let o = dexlfd(&["compare", "nowhere"], root);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("nowhere"));
}

#[test]
fn compare_draws_goal_sgails_expert_buffer_over_the_epochs() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path();
    for seed in 0..2u64 {
        fake_run(
            &root.join(format!("runs/her-s{seed}")),
            "her",
            seed,
            &[0.1; 6],
        );
        let dir = root.join(format!("runs/sgail-s{seed}"));
        fake_run(&dir, "goal-sgail", seed, &[]);
        for i in 0..6usize {
            let size = 50 + 5 * (i + 1) + seed as usize;
            let m = EpochMetrics {
                epoch: i + 1,
                test_success: 0.2,
                re_far: 3,
                re_better: 2 + seed as usize,
                re_rejected: 7,
                re_size: size,
                re_demo_share: 50.0 / size as f64,
                re_mean_return: -10.0,
                ..Default::default()
            };
            run_dir::append_metrics(&dir, &m).unwrap();
        }
    }
    let o = dexlfd(
        &["compare", "runs", "--stage-epochs", "3", "--out", "cmp"],
        root,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["expert_buffer_size.png", "expert_buffer_demo_share.png"] {
        common::assert_figure(&root.join("cmp").join(f), 800, 500);
        assert!(root.join("cmp").join(f.replace(".png", ".svg")).is_file());
    }
    let csv = std::fs::read_to_string(root.join("cmp/expert_buffer.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines.len(),
        1 + 6,
        "only the Goal-SGAIL group has an R_E: {csv}"
    );
    assert!(
        lines[0].starts_with("method,epoch,seeds,re_far,re_better"),
        "{csv}"
    );
    // Epoch 2: sizes 60 and 61 over the two seeds, better 2 and 3.
    let row: Vec<&str> = lines[2].split(',').collect();
    assert_eq!(&row[..3], ["goal-sgail", "2", "2"]);
    assert_eq!(row[4].parse::<f64>().unwrap(), 2.5);
    assert_eq!(row[7].parse::<f64>().unwrap(), 60.5);
}

/// A GAIL run's two populations (agent and expert rows of its batches) are drawn per method
/// and written as their means over seeds; HER, whose discriminator never trained, has none.
#[test]
fn compare_draws_the_gail_populations_apart() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path();
    for seed in 0..2u64 {
        fake_run(
            &root.join(format!("runs/her-s{seed}")),
            "her",
            seed,
            &[0.1; 4],
        );
        let dir = root.join(format!("runs/gail-s{seed}"));
        fake_run(&dir, "goal-gail", seed, &[]);
        for i in 0..4usize {
            let m = EpochMetrics {
                epoch: i + 1,
                test_success: 0.2,
                disc_batches: 100,
                disc_agent_acc: 0.9,
                disc_expert_acc: 0.95,
                agent_mean_q: -1.0 - seed as f64,
                expert_mean_q: 2.0,
                agent_d_prob: 0.1,
                expert_d_prob: 0.8 + 0.1 * seed as f64,
                agent_reward: -0.5,
                expert_reward: 0.2,
                collect_secs: 2.0,
                update_secs: 4.0 + seed as f64,
                disc_secs: 3.0,
                test_secs: 0.5,
                fit_secs: 0.0,
                checkpoint_secs: 0.5,
                disc_score_secs: 1.0,
                ..Default::default()
            };
            run_dir::append_metrics(&dir, &m).unwrap();
        }
    }
    let o = dexlfd(
        &["compare", "runs", "--stage-epochs", "2", "--out", "cmp"],
        root,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "populations_q",
        "populations_d",
        "populations_reward",
        "populations_acc",
    ] {
        common::assert_figure(&root.join("cmp").join(format!("{f}.png")), 800, 500);
        assert!(root.join("cmp").join(format!("{f}.svg")).is_file());
    }
    let csv = std::fs::read_to_string(root.join("cmp/populations.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 1 + 4, "only the Goal-GAIL group: {csv}");
    assert_eq!(
        lines[0],
        "method,epoch,seeds,disc_batches,disc_agent_acc,disc_expert_acc,agent_mean_q,expert_mean_q,agent_d_prob,expert_d_prob,agent_reward,expert_reward"
    );
    let row: Vec<f64> = lines[1]
        .split(',')
        .skip(1)
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(row[..3], [1.0, 2.0, 100.0]);
    assert_eq!(row[5], -1.5, "agent Q, mean over seeds");
    assert_eq!(row[8], 0.85, "expert sigmoid(D), mean over seeds");
    // The split of an epoch's time, for the timed runs only (the HER runs predate it here).
    let md = std::fs::read_to_string(root.join("cmp/stages.md")).unwrap();
    let table = &md[md.find("## Time per epoch").expect("a time table")..];
    let gail = table
        .lines()
        .find(|l| l.starts_with("| goal-gail |"))
        .unwrap();
    assert_eq!(
        gail,
        "| goal-gail | 10.50 | 2.00 (19%) | 4.50 (43%) | 3.00 (29%) | 0.50 (5%) | 0.00 (0%) | 0.50 (5%) | 1.00 |"
    );
    assert!(!table.contains("| her |"), "{table}");
    let phases = std::fs::read_to_string(root.join("cmp/phases.csv")).unwrap();
    assert!(phases.contains("goal-gail,update_secs,4.5\n"), "{phases}");
}
