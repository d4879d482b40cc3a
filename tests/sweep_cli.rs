//! End-to-end: `dexlfd sweep` runs every run of a sweep file, skips finished ones when run
//! again, resumes a run that was cut short, and writes the comparison.

mod common;

use std::path::Path;
use std::process::Output;

fn dexlfd(args: &[&str], cwd: &Path) -> Output {
    common::dexlfd_in(cwd, args)
}

fn ok(o: Output) -> String {
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(
        o.status.success(),
        "{}\n{err}",
        String::from_utf8_lossy(&o.stdout)
    );
    err
}

const PUSH: &str = r#"{"grip":true,"horizon":20,"threshold":0.1,"goal_range":0.6}"#;

#[test]
fn sweep_runs_skips_resumes_and_compares() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    ok(dexlfd(
        &[
            "expert",
            "--episodes",
            "5",
            "--task-config",
            PUSH,
            "--out",
            "demos",
        ],
        dir,
    ));
    std::fs::write(
        dir.join("small.toml"),
        "cycles = 2\nepisodes_per_cycle = 2\nbatches_per_cycle = 3\ntest_episodes = 3\n\
         [ddpg]\nhidden = [8]\nbatch_size = 16\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("sweep.toml"),
        format!(
            "out = \"sw\"\ntasks = [\"point-push\"]\nmethods = [\"her\", \"ddpgfd\"]\nseeds = [0, 1]\n\
             epochs = 2\ntrain_config = \"small.toml\"\nstage_epochs = 1\n\
             [task_config]\n\"point-push\" = '{PUSH}'\n[demos]\noptimal = \"demos\"\n"
        ),
    )
    .unwrap();
    let list = dexlfd(&["sweep", "--config", "sweep.toml", "--list"], dir);
    let list = String::from_utf8_lossy(&list.stdout).to_string();
    assert_eq!(list.lines().count(), 4, "{list}");
    assert!(
        list.lines()
            .all(|l| l.contains(" train --task point-push ")),
        "{list}"
    );

    // One run started by hand and stopped after 1 of its 2 epochs: the sweep resumes it.
    let by_hand = "train --task point-push --method ddpgfd --demos demos --config small.toml \
                   --seed 1 --label ddpgfd --epochs 1 --out sw/point-push/ddpgfd-s1";
    let mut args: Vec<&str> = by_hand.split_whitespace().collect();
    args.extend(["--task-config", PUSH]);
    ok(dexlfd(&args, dir));
    let partial = dir.join("sw/point-push/ddpgfd-s1/metrics.csv");
    let first_epoch = std::fs::read_to_string(&partial).unwrap();

    let err = ok(dexlfd(
        &["sweep", "--config", "sweep.toml", "--parallel", "2"],
        dir,
    ));
    assert!(
        err.contains("4 runs, 0 finished (skipped), 4 to run"),
        "{err}"
    );
    let runs = dir.join("sw/point-push");
    for r in ["her-s0", "her-s1", "ddpgfd-s0", "ddpgfd-s1"] {
        let m = std::fs::read_to_string(runs.join(r).join("metrics.csv")).unwrap();
        assert_eq!(m.lines().count(), 3, "{r}: {m}");
    }
    let cmp: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(runs.join("compare/comparison.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(cmp["methods"]["ddpgfd"]["seeds"], serde_json::json!([0, 1]));
    assert_eq!(
        cmp["methods"]["ddpgfd"]["stages"].as_array().unwrap().len(),
        2
    );

    // Again: nothing to run, nothing rewritten.
    let before = std::fs::read_to_string(runs.join("her-s0/metrics.csv")).unwrap();
    let err = ok(dexlfd(&["sweep", "--config", "sweep.toml"], dir));
    assert!(err.contains("4 finished (skipped), 0 to run"), "{err}");
    assert_eq!(
        std::fs::read_to_string(runs.join("her-s0/metrics.csv")).unwrap(),
        before
    );
    let resumed = std::fs::read_to_string(&partial).unwrap();
    assert!(
        resumed.starts_with(&first_epoch),
        "the stopped run was restarted, not resumed"
    );
    assert_eq!(resumed.lines().count(), 3);

    // A bad sweep file is named.
    std::fs::write(
        dir.join("bad.toml"),
        "out = \"x\"\ntasks = []\nmethods = [\"her\"]\nseeds = [0]\nepochs = 1\n",
    )
    .unwrap();
    let o = dexlfd(&["sweep", "--config", "bad.toml"], dir);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("bad.toml"));
}

#[test]
fn a_run_with_an_unreadable_metrics_file_is_reported_and_left_alone() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    std::fs::write(
        dir.join("sweep.toml"),
        format!(
            "out = \"sw\"\ntasks = [\"point-push\"]\nmethods = [\"her\"]\nseeds = [0, 1]\n\
             epochs = 1\ntrain_config = \"small.toml\"\n[task_config]\n\"point-push\" = '{PUSH}'\n"
        ),
    )
    .unwrap();
    std::fs::write(
        dir.join("small.toml"),
        "cycles = 1\nepisodes_per_cycle = 2\nbatches_per_cycle = 2\ntest_episodes = 2\n\
         [ddpg]\nhidden = [8]\nbatch_size = 16\n",
    )
    .unwrap();
    // A user's run whose metrics.csv was damaged (a hand edit, a full disk).
    let run = dir.join("sw/point-push/her-s0");
    std::fs::create_dir_all(&run).unwrap();
    let config = "# the user's own run\n";
    let metrics = "epoch,test_success\n1,0.5\n2,not-a-number\n";
    std::fs::write(run.join("config.toml"), config).unwrap();
    std::fs::write(run.join("metrics.csv"), metrics).unwrap();
    let o = dexlfd(&["sweep", "--config", "sweep.toml", "--parallel", "1"], dir);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success(),
        "an unreadable run is not a finished one: {err}"
    );
    assert!(
        err.contains("her-s0") && err.contains("metrics.csv") && err.contains("line 3"),
        "the file and line are named: {err}"
    );
    assert_eq!(
        std::fs::read_to_string(run.join("config.toml")).unwrap(),
        config
    );
    assert_eq!(
        std::fs::read_to_string(run.join("metrics.csv")).unwrap(),
        metrics
    );
    // The other seed ran.
    let other = std::fs::read_to_string(dir.join("sw/point-push/her-s1/metrics.csv")).unwrap();
    assert_eq!(other.lines().count(), 2, "{other}");
}

#[test]
fn sweep_methods_name_samplers_curricula_and_pses() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    std::fs::write(
        dir.join("sweep.toml"),
        "out = \"sw\"\ntasks = [\"point-reach\"]\n\
         methods = [\"her\", \"her+gdp\", \"her+mep\", \"her+pl-cgs-gmm\", \"pses\"]\n\
         seeds = [0]\nepochs = 2\n",
    )
    .unwrap();
    let list = ok_stdout(dexlfd(&["sweep", "--config", "sweep.toml", "--list"], dir));
    let lines: Vec<&str> = list.lines().collect();
    assert_eq!(lines.len(), 5, "{list}");
    for (line, (dir_name, flags)) in lines.iter().zip([
        ("her-s0", ""),
        ("her+gdp-s0", "--goal-sampler gdp"),
        ("her+mep-s0", "--goal-sampler mep"),
        ("her+pl-cgs-gmm-s0", "--curriculum pl-cgs-gmm"),
        ("pses-s0", "--method pses"),
    ]) {
        assert!(line.contains(&format!("point-reach/{dir_name}")), "{line}");
        assert!(line.contains(flags), "{line}");
    }
    // A part that is neither a sampler nor a curriculum is named.
    std::fs::write(
        dir.join("bad.toml"),
        "out = \"x\"\ntasks = [\"point-reach\"]\nmethods = [\"her+gpd\"]\nseeds = [0]\nepochs = 1\n",
    )
    .unwrap();
    let o = dexlfd(&["sweep", "--config", "bad.toml", "--list"], dir);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("'gpd'") && err.contains("future, gdp, mep"),
        "{err}"
    );
}

fn ok_stdout(o: Output) -> String {
    ok(o.clone());
    String::from_utf8_lossy(&o.stdout).to_string()
}

#[test]
fn seed_order_starts_every_method_of_a_seed_first() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let sweep = |order: &str| {
        format!(
            "out = \"sw\"\ntasks = [\"point-reach\"]\nmethods = [\"her\", \"her+gdp\"]\n\
             seeds = [3, 1]\nepochs = 1\n{order}"
        )
    };
    let runs = |file: &str| -> Vec<String> {
        ok_stdout(dexlfd(&["sweep", "--config", file, "--list"], dir))
            .lines()
            .map(|l| {
                let out = l.split(" --out ").nth(1).unwrap();
                out.split_whitespace()
                    .next()
                    .unwrap()
                    .trim_matches('\'')
                    .to_string()
            })
            .collect()
    };
    std::fs::write(dir.join("method.toml"), sweep("")).unwrap();
    std::fs::write(dir.join("seed.toml"), sweep("order = \"seed\"\n")).unwrap();
    let by = |names: &[&str]| -> Vec<String> {
        names
            .iter()
            .map(|n| format!("sw/point-reach/{n}"))
            .collect()
    };
    assert_eq!(
        runs("method.toml"),
        by(&["her-s3", "her-s1", "her+gdp-s3", "her+gdp-s1"])
    );
    assert_eq!(
        runs("seed.toml"),
        by(&["her-s3", "her+gdp-s3", "her-s1", "her+gdp-s1"])
    );
    std::fs::write(dir.join("bad.toml"), sweep("order = \"task\"\n")).unwrap();
    let o = dexlfd(&["sweep", "--config", "bad.toml", "--list"], dir);
    assert!(
        !o.status.success()
            && String::from_utf8_lossy(&o.stderr).contains("unknown variant `task`"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}
