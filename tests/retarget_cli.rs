//! End-to-end: `dexlfd retarget` and `dexlfd bench retarget` on project-made keypoint files.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use dexlfd_retarget::hand::{HandKeypoints, Handedness, LITTLE_MCP};
use dexlfd_retarget::{RetargetConfig, Retargeter};
use dexlfd_robot::shadow;
use dexlfd_teleop::keypoints::{HandFrame, LogWriter};
use npyz::WriterBuilder as _;

fn dexlfd(args: &[&str], data: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dexlfd"))
        .args(args)
        .env("DEXLFD_DATA_DIR", data)
        .output()
        .expect("the dexlfd binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Keypoints of the robot itself (scaled by 1/1.2) along a smooth joint trajectory, as
/// MediaPipe would label an unmirrored right hand ("Left"); frames 10..13 have no hand.
type Keypoints = [[f64; 3]; 21];

fn synthetic_frames(n: usize) -> (Vec<Option<Keypoints>>, Vec<Vec<f64>>) {
    let mjcf = dexlfd_sim::robot::default_mjcf().unwrap();
    let model = shadow::load_shadow_mjcf(&mjcf).unwrap().model;
    let mut r = Retargeter::new(&model, RetargetConfig::default()).unwrap();
    let c = r.coupling().clone();
    let lo: Vec<f64> = c
        .actuated_full_indices()
        .iter()
        .map(|&f| r.kinematics().lower()[f])
        .collect();
    let hi: Vec<f64> = c
        .actuated_full_indices()
        .iter()
        .map(|&f| r.kinematics().upper()[f])
        .collect();
    let neutral = c.expand(
        &lo.iter()
            .zip(&hi)
            .map(|(l, h)| 0.0f64.clamp(*l, *h))
            .collect::<Vec<_>>(),
    );
    let little = r.robot_keypoints(&neutral).unwrap()[LITTLE_MCP];
    let mut frames = Vec::new();
    let mut truth = Vec::new();
    for i in 0..n {
        let s = i as f64 / n as f64;
        let act: Vec<f64> = lo
            .iter()
            .zip(&hi)
            .map(|(l, h)| l + (0.3 + 0.4 * s) * (h - l))
            .collect();
        let q = c.expand(&act);
        let mut k = r.robot_keypoints(&q).unwrap();
        k[LITTLE_MCP] = little;
        frames.push((!(10..13).contains(&i)).then(|| k.map(|p| [p.x / 1.2, p.y / 1.2, p.z / 1.2])));
        truth.push(q);
    }
    (frames, truth)
}

fn write_npz(path: &Path, frames: &[Option<Keypoints>], with_landmarks: bool) {
    let mut npz = dexlfd_teleop::npz::NpzWriter::create(path).unwrap();
    let n = frames.len() as u64;
    if with_landmarks {
        let data: Vec<f32> = frames
            .iter()
            .flat_map(|f| {
                f.unwrap_or([[0.0; 3]; 21])
                    .into_iter()
                    .flatten()
                    .map(|v| v as f32)
            })
            .collect();
        let mut w = npz
            .array::<f32>("world_landmarks")
            .unwrap()
            .default_dtype()
            .shape(&[n, 21, 3])
            .begin_nd()
            .unwrap();
        w.extend(data).unwrap();
        w.finish().unwrap();
    }
    let mut w = npz
        .array::<bool>("detected")
        .unwrap()
        .default_dtype()
        .shape(&[n])
        .begin_nd()
        .unwrap();
    w.extend(frames.iter().map(|f| f.is_some())).unwrap();
    w.finish().unwrap();
    let mut w = npz
        .array::<String>("handedness")
        .unwrap()
        .dtype(npyz::DType::Plain("<U4".parse().unwrap()))
        .shape(&[n])
        .begin_nd()
        .unwrap();
    w.extend(frames.iter().map(|_| "Left".to_string())).unwrap();
    w.finish().unwrap();
    let mut w = npz
        .array::<f64>("fps")
        .unwrap()
        .default_dtype()
        .shape(&[])
        .begin_nd()
        .unwrap();
    w.extend([30.0]).unwrap();
    w.finish().unwrap();
    npz.finish().unwrap();
}

fn fixture(dir: &Path) -> (PathBuf, Vec<Vec<f64>>) {
    let (frames, truth) = synthetic_frames(40);
    let path = dir.join("hand.npz");
    write_npz(&path, &frames, true);
    (path, truth)
}

#[test]
fn retarget_npz_to_csv_tracks_the_ground_truth() {
    let dir = tempfile::tempdir().unwrap();
    let (npz, truth) = fixture(dir.path());
    let out = dir.path().join("joints.csv");
    let o = dexlfd(
        &[
            "retarget",
            "--keypoints",
            npz.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--filter",
            "none",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        header[..6],
        [
            "t_secs",
            "detected",
            "held",
            "converged",
            "iterations",
            "loss"
        ]
    );
    assert_eq!(header[6..], shadow::JOINT_NAMES);
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(
        rows.len(),
        40,
        "one row per frame; missing hands hold the last solution"
    );
    for (i, row) in rows.iter().enumerate() {
        let missing = (10..13).contains(&i);
        assert_eq!(row[1], if missing { 0.0 } else { 1.0 });
        assert_eq!(row[2], if missing { 1.0 } else { 0.0 }, "held over the gap");
        // Finger joints (the wrist stays neutral) follow the trajectory the keypoints came from.
        if !missing {
            for j in [4usize, 8, 12, 17] {
                assert!(
                    (row[6 + j] - truth[i][j]).abs() < 0.05,
                    "frame {i} joint {}: {} vs {}",
                    shadow::JOINT_NAMES[j],
                    row[6 + j],
                    truth[i][j]
                );
            }
        }
    }
}

#[test]
fn retarget_to_npz_is_readable_by_numpy() {
    let dir = tempfile::tempdir().unwrap();
    let (npz, _) = fixture(dir.path());
    let out = dir.path().join("joints.npz");
    let o = dexlfd(
        &[
            "retarget",
            "--keypoints",
            npz.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--method",
            "dexpilot",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let py = std::env::var("PYO3_PYTHON").unwrap_or_else(|_| "python3".into());
    let check = Command::new(py)
        .arg("-c")
        .arg("import sys, numpy as np; d = np.load(sys.argv[1]); print(d['joints'].shape, d['action'].shape, list(d['joint_names'][:2]), bool(np.isfinite(d['joints']).all()))")
        .arg(&out)
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&check.stdout);
    assert_eq!(
        said.trim(),
        "(40, 24) (40, 20) ['WRJ2', 'WRJ1'] True",
        "{}",
        String::from_utf8_lossy(&check.stderr)
    );
}

#[test]
fn retarget_reads_keypoint_logs() {
    let dir = tempfile::tempdir().unwrap();
    let (frames, _) = synthetic_frames(20);
    let log = dir.path().join("hand.keypoints.jsonl");
    let mut w = LogWriter::create(&log, "synthetic", Some(30.0)).unwrap();
    for (i, f) in frames.iter().enumerate() {
        let hand = f.map(|pts| HandKeypoints {
            points: pts.map(|p| nalgebra::Vector3::new(p[0], p[1], p[2])),
            handedness: Handedness::Right,
        });
        w.write(&HandFrame {
            t_secs: i as f64 / 30.0,
            confidence: 1.0,
            hand,
        })
        .unwrap();
    }
    w.finish().unwrap();
    let out = dir.path().join("j.csv");
    let o = dexlfd(
        &[
            "retarget",
            "--keypoints",
            log.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(&out).unwrap().lines().count(), 21);
}

#[test]
fn bad_keypoint_files_get_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("j.csv");
    let run = |input: &Path| {
        dexlfd(
            &[
                "retarget",
                "--keypoints",
                input.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ],
            dir.path(),
        )
    };
    let o = run(&dir.path().join("absent.npz"));
    assert!(
        !o.status.success() && stderr(&o).contains("absent.npz"),
        "{}",
        stderr(&o)
    );

    let (frames, _) = synthetic_frames(5);
    let no_lm = dir.path().join("no_landmarks.npz");
    write_npz(&no_lm, &frames, false);
    let o = run(&no_lm);
    assert!(
        stderr(&o).contains("world_landmarks") && stderr(&o).contains("missing"),
        "{}",
        stderr(&o)
    );

    let empty = dir.path().join("no_hand.npz");
    write_npz(&empty, &vec![None; 5], true);
    let o = run(&empty);
    assert!(
        stderr(&o).contains("no frame has a detected hand"),
        "{}",
        stderr(&o)
    );

    let corrupt = dir.path().join("corrupt.npz");
    std::fs::write(&corrupt, b"PK\x03\x04 not really a zip").unwrap();
    let o = run(&corrupt);
    assert!(
        !o.status.success() && stderr(&o).contains("corrupt.npz"),
        "{}",
        stderr(&o)
    );
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));

    let (npz, _) = fixture(dir.path());
    let o = dexlfd(
        &[
            "retarget",
            "--keypoints",
            npz.to_str().unwrap(),
            "--out",
            "x.txt",
        ],
        dir.path(),
    );
    assert!(stderr(&o).contains(".csv or .npz"), "{}", stderr(&o));
}

#[test]
fn bench_retarget_reports_time_and_tip_error() {
    let dir = tempfile::tempdir().unwrap();
    let (npz, _) = fixture(dir.path());
    let o = dexlfd(
        &[
            "bench",
            "retarget",
            "--debug-build",
            "--keypoints",
            npz.to_str().unwrap(),
            "--repeat",
            "1",
            "--json",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let rows = v.as_array().unwrap();
    assert_eq!(rows.len(), 2);
    for r in rows {
        assert_eq!(r["frames"], 37);
        assert!(r["median_us"].as_f64().unwrap() > 0.0);
    }
    assert_eq!(rows[0]["method"], "vector");
    assert_eq!(rows[1]["method"], "dexpilot");
    // The keypoints are the robot's own, scaled by 1/1.2: vector retargeting matches the tip
    // vectors; DexPilot deliberately closes thumb-finger gaps under 3 cm (pinch projection).
    let err = |i: usize| rows[i]["tip_vector_error_mm"].as_f64().unwrap();
    assert!(err(0) < 0.5, "{}", rows[0]);
    assert!(err(1) < 5.0, "{}", rows[1]);
}
