//! End-to-end: `dexlfd env check|render|list`, `dexlfd bench env` and `dexlfd bench train`.

use std::process::{Command, Output};

fn dexlfd(args: &[&str], data: &std::path::Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dexlfd"))
        .args(args)
        .env("DEXLFD_DATA_DIR", data)
        .output()
        .expect("the dexlfd binary runs")
}

fn json(o: &Output) -> serde_json::Value {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout)
        .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&o.stdout)))
}

#[test]
fn env_check_reports_rate_determinism_and_spec() {
    let tmp = tempfile::tempdir().unwrap();
    for (task, obs) in [("point-push", 8), ("shadow-block-rotate-z", 53)] {
        let v = json(&dexlfd(
            &["env", "check", "--task", task, "--episodes", "1", "--json"],
            tmp.path(),
        ));
        for key in ["task", "steps_per_sec", "deterministic", "spec"] {
            assert!(v.get(key).is_some(), "{task}: no {key} in {v}");
        }
        assert_eq!(v["task"], task);
        assert_eq!(v["deterministic"], true);
        assert!(v["steps_per_sec"].as_f64().unwrap() > 10.0);
        assert_eq!(v["spec"]["observation_dim"], obs);
        assert!(
            v["checks"].as_array().unwrap().iter().all(|c| c[1] == true),
            "{v}"
        );
        // An object task is checked beside the MuJoCo reference, a point task alone.
        if task == "point-push" {
            assert!(v["objects_kept_exploring"].is_null() && v.get("beside").is_none());
        } else {
            assert!(v["objects_kept_exploring"].as_u64().unwrap() <= 1);
            assert_eq!(v["beside"]["task"], "gym:HandManipulateBlockRotateZ-v1");
            assert_eq!(v["beside"]["episodes"], 1);
        }
    }
}

/// The thesis's task prints the numbers that decide whether HER can learn on it, beside the
/// MuJoCo block task's.
#[test]
fn env_check_puts_the_thesis_task_beside_the_mujoco_block_task() {
    let tmp = tempfile::tempdir().unwrap();
    let o = dexlfd(
        &[
            "env",
            "check",
            "--task",
            "shadow-block-thesis",
            "--episodes",
            "1",
        ],
        tmp.path(),
    );
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let lines: Vec<&str> = out.lines().collect();
    let header = lines
        .iter()
        .position(|l| l.contains("shadow-block-thesis  gym:HandManipulateBlockRotateZ-v1"))
        .unwrap_or_else(|| panic!("no side-by-side header:\n{out}"));
    for (row, name) in [
        "objects kept under exploration noise",
        "relabelled step pairs that succeed",
        "holding still (zero action) succeeds",
    ]
    .iter()
    .enumerate()
    {
        let l = lines[header + 1 + row];
        assert!(l.contains(name), "{l}");
        // A value for each task.
        let values = l[l.find(name).unwrap() + name.len()..]
            .split_whitespace()
            .count();
        assert!(values >= 2, "{l}");
    }
    let o = dexlfd(
        &[
            "env",
            "check",
            "--task",
            "point-reach",
            "--episodes",
            "1",
            "--beside",
            "nope",
        ],
        tmp.path(),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("--beside nope"),
        "{err}"
    );
}

#[test]
fn env_render_writes_a_png() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("frame.png");
    let o = dexlfd(
        &[
            "env",
            "render",
            "--task",
            "shadow-block-rotate-xyz",
            "--out",
            out.to_str().unwrap(),
            "--width",
            "200",
            "--height",
            "150",
        ],
        tmp.path(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let bytes = std::fs::read(&out).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
}

#[test]
fn bad_tasks_and_configs_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let o = dexlfd(&["env", "check", "--task", "nope"], tmp.path());
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("unknown task 'nope'") && e.contains("shadow-block-rotate-xyz"),
        "{e}"
    );
    let o = dexlfd(
        &[
            "env",
            "check",
            "--task",
            "point-reach",
            "--config",
            "{\"threshold\": -1}",
        ],
        tmp.path(),
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("threshold"));
    let o = dexlfd(
        &[
            "env",
            "check",
            "--task",
            "point-reach",
            "--config",
            "not json",
        ],
        tmp.path(),
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("--config is not JSON"));
    let list = String::from_utf8_lossy(&dexlfd(&["env", "list"], tmp.path()).stdout).into_owned();
    assert!(list.contains("point-push") && list.contains("gym:<id>"));
}

#[test]
fn bench_env_runs_through_workers() {
    let tmp = tempfile::tempdir().unwrap();
    let v = json(&dexlfd(
        &[
            "bench",
            "env",
            "--debug-build",
            "--task",
            "point-push",
            "--steps",
            "200",
            "--json",
        ],
        tmp.path(),
    ));
    assert!(v["dexlfd_steps_per_sec"].as_f64().unwrap() > 0.0);
    assert!(v["workers_2_steps_per_sec"].as_f64().unwrap() > 0.0);
}

#[test]
fn bench_says_which_build_it_measures_and_refuses_a_debug_one() {
    // `make test` runs the release build (the one profile `make` builds): it measures and says
    // so. A debug build (`cargo test` without --release) must refuse without --debug-build.
    let tmp = tempfile::tempdir().unwrap();
    let o = dexlfd(
        &["bench", "env", "--task", "point-push", "--steps", "10"],
        tmp.path(),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    if cfg!(debug_assertions) {
        assert!(!o.status.success());
        assert!(err.contains("release builds only"), "{err}");
    } else {
        assert!(o.status.success(), "{err}");
        assert!(err.contains("dexlfd bench: release build"), "{err}");
    }
}

#[test]
fn bench_train_reports_threads_and_the_updates_share() {
    let tmp = tempfile::tempdir().unwrap();
    let small = [
        "bench",
        "train",
        "--debug-build",
        "--task",
        "point-push",
        "--hidden",
        "8",
        "--batch",
        "16",
        "--cycles",
        "1",
        "--updates",
        "5",
        "--json",
    ];
    let mut two = small.to_vec();
    two.extend(["--threads", "2"]);
    let v = json(&dexlfd(&two, tmp.path()));
    assert_eq!(v["threads"], 2);
    let share = v["update_share"].as_f64().unwrap();
    assert!(share > 0.0 && share <= 1.0, "update share {share}");
    assert!(v["updates_per_sec"].as_f64().unwrap() > 0.0);
    assert!(v["task_config"].is_null());
    // The task's configuration reaches the env and the report; a field it lacks is named.
    let mut grip = small.to_vec();
    grip.extend(["--task-config", r#"{"grip": true}"#]);
    assert_eq!(
        json(&dexlfd(&grip, tmp.path()))["task_config"]["grip"],
        true
    );
    let mut bad = small.to_vec();
    bad.extend(["--task-config", r#"{"gripp": true}"#]);
    let o = dexlfd(&bad, tmp.path());
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("gripp"), "{err}");
}
