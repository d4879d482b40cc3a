//! End-to-end: `dexlfd demos compare` on scripted optimal and sub-optimal point-push demos.

mod common;

use std::path::Path;
use std::process::Output;

fn dexlfd(args: &[&str], cwd: &Path) -> Output {
    common::dexlfd_in(cwd, args)
}

fn ok(o: Output) -> Vec<u8> {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    o.stdout
}

#[test]
fn demo_sets_side_by_side() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    for q in ["optimal", "suboptimal"] {
        ok(dexlfd(
            &["expert", "--quality", q, "--episodes", "12", "--out", q],
            dir,
        ));
    }
    let out = ok(dexlfd(
        &[
            "demos",
            "compare",
            "optimal",
            "suboptimal",
            "--bins",
            "8",
            "--png",
            "f.png",
            "--json",
        ],
        dir,
    ));
    let rows: serde_json::Value = serde_json::from_slice(&out).unwrap();
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), 2);
    // Each row agrees with `dataset stats` of the same dataset; the shared bins count every episode.
    for (row, q) in rows.iter().zip(["optimal", "suboptimal"]) {
        let s: serde_json::Value =
            serde_json::from_slice(&ok(dexlfd(&["dataset", "stats", q, "--json"], dir))).unwrap();
        assert_eq!(row["episodes"], 12);
        assert!(
            (row["mean_return"].as_f64().unwrap() - s["mean_return"].as_f64().unwrap()).abs()
                < 1e-12
        );
        assert!(
            (row["mean_goal_distance"].as_f64().unwrap()
                - s["mean_goal_distance"].as_f64().unwrap())
            .abs()
                < 1e-12
        );
        let counts: u64 = row["histogram"]["counts"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c.as_u64().unwrap())
            .sum();
        assert_eq!(counts, 12);
    }
    assert_eq!(
        rows[0]["histogram"]["edges"], rows[1]["histogram"]["edges"],
        "bins are shared"
    );
    // The sub-optimal expert takes longer: a lower return.
    assert!(rows[0]["mean_return"].as_f64().unwrap() > rows[1]["mean_return"].as_f64().unwrap());
    common::assert_figure(&dir.join("f.png"), 1000, 420);
    // Datasets of different tasks are refused.
    ok(dexlfd(
        &[
            "dataset",
            "synth",
            "--out",
            "hand",
            "--episodes",
            "2",
            "--steps",
            "5",
        ],
        dir,
    ));
    let o = dexlfd(&["demos", "compare", "optimal", "hand"], dir);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("one task"), "{err}");
}
