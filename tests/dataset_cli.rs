//! End-to-end: `dexlfd dataset ...`, including a recording killed with SIGKILL.

#![allow(unsafe_code)] // a signal to a child process (libc); each block has its SAFETY note

mod common;

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn dexlfd(args: &[&str], data: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dexlfd"))
        .args(args)
        .env("DEXLFD_DATA_DIR", data)
        .output()
        .expect("the dexlfd binary runs")
}

fn json(o: &Output) -> serde_json::Value {
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| {
        panic!(
            "{e}: {}\n{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        )
    })
}

fn indexed(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("dataset.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| v["episodes"].as_array().map(|a| a.len()))
        .unwrap_or(0)
}

#[test]
fn a_killed_recording_keeps_every_finished_episode() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = tmp.path().join("demos");
    let mut child = Command::new(env!("CARGO_BIN_EXE_dexlfd"))
        .args([
            "dataset",
            "synth",
            "--out",
            ds.to_str().unwrap(),
            "--episodes",
            "1000",
            "--steps",
            "20",
            "--step-delay-ms",
            "4",
        ])
        .env("DEXLFD_DATA_DIR", tmp.path())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while indexed(&ds) < 3 {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "the recorder did not get going"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    // Kill it in the middle of the next episode.
    std::thread::sleep(Duration::from_millis(30));
    // SAFETY: kill(2) takes plain integers and touches no memory of this process.
    unsafe { libc::kill(child.id() as i32, libc::SIGKILL) };
    child.wait().unwrap();

    let v = json(&dexlfd(
        &["dataset", "validate", ds.to_str().unwrap(), "--json"],
        tmp.path(),
    ));
    let (episodes, finished, partial) = (
        v["episodes"].as_u64().unwrap(),
        v["finished"].as_u64().unwrap(),
        v["partial"].as_u64().unwrap(),
    );
    assert!(episodes >= 3);
    assert!(partial <= 1, "{v}");
    // Every finished file reads back; at most the one renamed-but-not-yet-indexed is extra.
    assert!(finished == episodes || finished == episodes + 1, "{v}");
    assert_eq!(v["valid"], partial == 0 && finished == episodes, "{v}");
    let fixed = json(&dexlfd(
        &[
            "dataset",
            "validate",
            ds.to_str().unwrap(),
            "--repair",
            "--json",
        ],
        tmp.path(),
    ));
    assert_eq!(fixed["valid"], true, "{fixed}");
    assert_eq!(
        fixed["finished"].as_u64().unwrap(),
        finished,
        "repair keeps every finished episode"
    );
    let info = json(&dexlfd(
        &["dataset", "info", ds.to_str().unwrap(), "--json"],
        tmp.path(),
    ));
    assert_eq!(info["episodes"].as_u64().unwrap(), finished);
    assert_eq!(info["total_steps"].as_u64().unwrap(), 20 * finished);
}

#[test]
fn info_validate_stats_filter_merge() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = tmp.path().join("a");
    let s = |p: &Path| p.to_str().unwrap().to_string();
    assert!(dexlfd(
        &[
            "dataset",
            "synth",
            "--out",
            &s(&ds),
            "--episodes",
            "12",
            "--steps",
            "5"
        ],
        tmp.path()
    )
    .status
    .success());
    let info = json(&dexlfd(&["dataset", "info", &s(&ds), "--json"], tmp.path()));
    for key in ["episodes", "success_rate", "mean_return", "task"] {
        assert!(info.get(key).is_some(), "info lacks {key}: {info}");
    }
    assert_eq!(info["episodes"], 12);
    assert_eq!(info["task"], "synthetic-shadow");
    let v = json(&dexlfd(
        &["dataset", "validate", &s(&ds), "--json"],
        tmp.path(),
    ));
    for key in ["episodes", "finished", "partial", "valid"] {
        assert!(v.get(key).is_some(), "validate lacks {key}: {v}");
    }
    assert_eq!(v["valid"], true);

    let png = tmp.path().join("stats.png");
    let st = json(&dexlfd(
        &["dataset", "stats", &s(&ds), "--json", "--png", &s(&png)],
        tmp.path(),
    ));
    assert_eq!(st["goal_distances"].as_array().unwrap().len(), 12);
    assert_eq!(
        st["goal_distance_histogram"]["counts"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c.as_u64().unwrap())
            .sum::<u64>(),
        12
    );
    // Two histogram panels of 480 x 360.
    common::assert_figure(&png, 960, 360);

    let ok = tmp.path().join("ok");
    let o = dexlfd(
        &["dataset", "filter", &s(&ds), "--out", &s(&ok), "--success"],
        tmp.path(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let n_ok = json(&dexlfd(&["dataset", "info", &s(&ok), "--json"], tmp.path()))["episodes"]
        .as_u64()
        .unwrap();
    let rate = info["success_rate"].as_f64().unwrap();
    assert_eq!(n_ok, (rate * 12.0).round() as u64);
    let merged = tmp.path().join("m");
    let o = dexlfd(
        &["dataset", "merge", "--out", &s(&merged), &s(&ds), &s(&ok)],
        tmp.path(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        json(&dexlfd(
            &["dataset", "info", &s(&merged), "--json"],
            tmp.path()
        ))["episodes"]
            .as_u64()
            .unwrap(),
        12 + n_ok
    );
    assert_eq!(
        json(&dexlfd(
            &["dataset", "validate", &s(&merged), "--json"],
            tmp.path()
        ))["valid"],
        true
    );
}

#[test]
fn bad_dataset_paths_get_clear_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let o = dexlfd(
        &["dataset", "info", tmp.path().to_str().unwrap()],
        tmp.path(),
    );
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("not a dexlfd dataset") && e.contains(tmp.path().to_str().unwrap()),
        "{e}"
    );
    std::fs::write(tmp.path().join("dataset.json"), "{ not json").unwrap();
    let o = dexlfd(
        &["dataset", "info", tmp.path().to_str().unwrap()],
        tmp.path(),
    );
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("dataset.json") && e.contains("not JSON"), "{e}");
}

#[test]
fn an_invalid_dataset_fails_validate_with_an_error_that_names_it() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = tmp.path().join("d");
    let s = ds.to_str().unwrap();
    let o = dexlfd(
        &[
            "dataset",
            "synth",
            "--out",
            s,
            "--episodes",
            "2",
            "--steps",
            "3",
        ],
        tmp.path(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Damage one finished episode file.
    let ep = std::fs::read_dir(ds.join("episodes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|x| x == "mcap"))
        .unwrap();
    let bytes = std::fs::read(&ep).unwrap();
    std::fs::write(&ep, &bytes[..bytes.len() / 2]).unwrap();
    for args in [
        vec!["dataset", "validate", s],
        vec!["dataset", "validate", s, "--json"],
    ] {
        let o = dexlfd(&args, tmp.path());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?}: an invalid dataset fails");
        assert!(
            err.contains("is not a valid dataset") && err.contains(s) && err.contains("--repair"),
            "{args:?}: {err}"
        );
    }
}

#[test]
fn exports_without_their_venv_or_to_an_existing_folder_fail_clearly() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let ds = d.join("ds");
    let s = ds.to_str().unwrap();
    common::ok(dexlfd(
        &[
            "dataset",
            "synth",
            "--out",
            s,
            "--episodes",
            "1",
            "--steps",
            "5",
        ],
        d,
    ));
    let lr = d.join("lr");
    let o = Command::new(env!("CARGO_BIN_EXE_dexlfd"))
        .args(["dataset", "export", s, "--format", "lerobot", "--out"])
        .arg(&lr)
        .env("DEXLFD_DATA_DIR", d)
        .env("DEXLFD_LEROBOT_VENV", d.join("no-venv"))
        .output()
        .unwrap();
    common::fails_with(o, "run `make lerobot`");
    assert!(!lr.exists(), "nothing is written");
    let o = dexlfd(
        &[
            "dataset", "import", "x/y-v0", "--format", "lerobot", "--root", s, "--out", "z",
        ],
        d,
    );
    common::fails_with(o, "LeRobot is export only");
    // Minari: a second export of the same id is refused.
    let m = d.join("minari");
    let m = m.to_str().unwrap();
    common::ok(dexlfd(
        &["dataset", "export", s, "--format", "minari", "--out", m],
        d,
    ));
    let o = dexlfd(
        &["dataset", "export", s, "--format", "minari", "--out", m],
        d,
    );
    common::fails_with(o, "already there");
}
