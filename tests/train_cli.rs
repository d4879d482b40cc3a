//! End-to-end: `dexlfd expert`, `dexlfd train` (new run, resume, refusals) and `dexlfd rollout`.

mod common;

use std::path::Path;
use std::process::{Command, Output};

fn ok(o: Output) -> Output {
    assert!(
        o.status.success(),
        "failed:\n{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

fn fails_with(o: Output, needle: &str) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success(),
        "expected a failure mentioning {needle:?}"
    );
    assert!(
        err.contains(needle),
        "stderr does not mention {needle:?}:\n{err}"
    );
}

fn episodes_in(dataset: &Path) -> usize {
    let t = std::fs::read_to_string(dataset.join("dataset.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&t).unwrap();
    v["episodes"].as_array().unwrap().len()
}

/// Rows of metrics.csv, as (epoch, env_steps).
fn metrics(run: &Path) -> Vec<(u64, u64)> {
    let t = std::fs::read_to_string(run.join("metrics.csv")).unwrap();
    let mut lines = t.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (e, s) = (col("epoch"), col("env_steps"));
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[e].parse().unwrap(), f[s].parse().unwrap())
        })
        .collect()
}

const PUSH: &str = r#"{"grip":true,"horizon":20,"threshold":0.1,"goal_range":0.6}"#;
const SMALL: &str =
    "cycles = 2\nepisodes_per_cycle = 2\nbatches_per_cycle = 4\ntest_episodes = 4\n\
                     [ddpg]\nhidden = [16, 16]\nbatch_size = 32\n";

#[test]
fn expert_train_resume_rollout() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    std::fs::write(dir.join("small.toml"), SMALL).unwrap();
    // A command line (words without spaces), run with the temporary directory as the working
    // directory, so the paths in it are relative to that.
    let sh = |line: &str| {
        let words: Vec<&str> = line.split_whitespace().collect();
        let o = Command::new(env!("CARGO_BIN_EXE_dexlfd"))
            .args(&words)
            .current_dir(dir)
            .env("DEXLFD_DATA_DIR", dir)
            .output()
            .expect("the dexlfd binary runs");
        o
    };

    // Scripted demonstrations; a valid dataset.
    ok(sh(&format!(
        "expert --episodes 6 --task-config {PUSH} --out demos"
    )));
    assert_eq!(episodes_in(&dir.join("demos")), 6);
    ok(sh("dataset validate demos"));

    // One epoch of DDPGfD.
    let train = format!(
        "train --task point-push --task-config {PUSH} --method ddpgfd --demos demos \
         --config small.toml --seed 3 --out run"
    );
    ok(sh(&format!("{train} --epochs 1")));
    let run = dir.join("run");
    for f in [
        "config.toml",
        "metrics.csv",
        "curve.png",
        "curve.svg",
        "policy.json",
    ] {
        assert!(run.join(f).is_file(), "the run has no {f}");
    }
    common::assert_figure(&run.join("curve.png"), 800, 500);
    common::assert_figure(&run.join("curve.svg"), 800, 500);
    let config = std::fs::read_to_string(run.join("config.toml")).unwrap();
    assert!(
        config.contains("ddpgfd") && config.contains("seed = 3"),
        "{config}"
    );
    assert_eq!(metrics(&run), vec![(1, 2 * 2 * 20)]);

    // A second start on the same directory is refused; --resume extends it.
    fails_with(sh(&format!("{train} --epochs 1")), "--resume");
    ok(sh("train --resume --out run --epochs 2"));
    assert_eq!(metrics(&run), vec![(1, 80), (2, 160)]);

    // The policy's test episodes as a dataset, successful or not: valid, and rerun opens it.
    let o = ok(sh("eval run --episodes 5 --out ev"));
    assert!(String::from_utf8_lossy(&o.stdout).contains("5 test episodes"));
    assert_eq!(episodes_in(&dir.join("ev")), 5);
    ok(sh("dataset validate ev"));
    ok(sh("view ev --save ev.rrd"));
    assert!(dir.join("ev.rrd").metadata().unwrap().len() > 1000);
    fails_with(
        sh("eval run --episodes 5 --out ev"),
        "already holds a dataset",
    );

    // Demonstrations must be given, and must fit the task; unknown methods are named.
    fails_with(
        sh("train --task point-push --method goal-gail --out x"),
        "needs --demos",
    );
    fails_with(
        sh("train --task point-reach --method ddpgfd --demos demos --out y"),
        "point-push",
    );
    assert!(
        !dir.join("y/config.toml").exists(),
        "a refused run left a run behind"
    );
    fails_with(sh("train --task point-push --method bc --out z"), "bc");

    // Rollout: on a task where nearly every episode succeeds, exactly --episodes are recorded.
    let reach = |threshold: &str, out: &str| {
        format!(
            "train --task point-reach --task-config {{\"threshold\":{threshold}}} \
             --config small.toml --epochs 1 --out {out}"
        )
    };
    ok(sh(&reach("0.79", "easy")));
    ok(sh(
        "rollout --policy easy --episodes 5 --noise 0.2 --out rl",
    ));
    assert_eq!(episodes_in(&dir.join("rl")), 5);
    ok(sh("dataset validate rl"));
    // ... and a shortfall is an error that says so.
    ok(sh(&reach("1e-9", "hard")));
    fails_with(
        sh("rollout --policy hard --episodes 2 --max-attempts 8 --out none"),
        "only 0 of 2",
    );
}

#[test]
fn training_in_a_worker_process_equals_training_in_process() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    std::fs::write(dir.join("small.toml"), SMALL).unwrap();
    for (workers, out) in [("0", "local"), ("1", "pool")] {
        let o = Command::new(env!("CARGO_BIN_EXE_dexlfd"))
            .args([
                "train",
                "--task",
                "point-push",
                "--task-config",
                PUSH,
                "--config",
                "small.toml",
                "--epochs",
                "2",
                "--seed",
                "5",
                "--workers",
                workers,
                "--out",
                out,
            ])
            .current_dir(dir)
            .env("DEXLFD_DATA_DIR", dir)
            .output()
            .unwrap();
        ok(o);
    }
    // One environment in this process or one in a worker process: every column but the
    // wall-clock time is the same (same episodes, same updates). With N workers the
    // environments step in lockstep and exploration noise is drawn in another order, so runs
    // are reproducible for the same seed and the same --workers.
    assert_eq!(metrics(&dir.join("local")).len(), 2, "two epochs");
    common::assert_same_metrics(&dir.join("local"), &dir.join("pool"));
}

#[test]
fn unknown_samplers_curricula_and_stray_pses_flags_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let run = |args: &[&str]| common::dexlfd_in(tmp.path(), args);
    fails_with(
        run(&["train", "--task", "point-reach", "--goal-sampler", "per"]),
        "goal_sampler must be one of future, gdp, mep",
    );
    fails_with(
        run(&["train", "--task", "point-reach", "--curriculum", "goid"]),
        "curriculum must be one of none, pl-cgs-gmm, pl-cgs-mlp",
    );
    fails_with(
        run(&["train", "--task", "point-reach", "--window", "3"]),
        "--variants and --window belong to --method pses",
    );
    fails_with(
        run(&[
            "train",
            "--task",
            "point-reach",
            "--method",
            "pses",
            "--variants",
            "future,per",
        ]),
        "pses variant 'per' is not a goal sampler",
    );
    // Nothing was left behind by the refusals.
    assert!(!tmp.path().join("runs").exists());
}
