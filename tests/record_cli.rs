//! `dexlfd record` end to end: the project's synthetic hand video through MediaPipe and the
//! retargeter into the PyBullet Shadow hand, checked against the video's ground truth; a Leap
//! Motion frame log, served on 127.0.0.1 and recorded live with `dexlfd teleop`; bad input;
//! what a recording says of a left hand, two hands, a rotated phone video and a directory.

mod common;

use std::path::Path;
use std::process::Output;

use common::{dexlfd_in, fails_with, ok};
use dexlfd_datasets::DatasetReader;
use dexlfd_retarget::{RetargetConfig, Retargeter};
use dexlfd_sim::robot::{shadow_model, ModelSource};
use dexlfd_teleop::lmc::{read_lmc_log_lines, ReplayConfig, ReplayServer};
use dexlfd_teleop::synthetic::HandMotion;

/// Per recorded step (k >= 1): mean palm->fingertip distance (m) between the recorded joint
/// targets and the ground truth in effect at the step's source time, and the mean absolute
/// error of the finger flexion joints (rad). Returns (mean tip error, mean joint error, steps).
fn compare_with_truth(dir: &Path, ds: &Path, truth: &HandMotion) -> (f64, f64, usize) {
    let hand = shadow_model(&ModelSource {
        data_dir: Some(dir.to_path_buf()),
        ..Default::default()
    })
    .unwrap();
    let mut rt = Retargeter::new(&hand.model, RetargetConfig::default()).unwrap();
    let flex: Vec<usize> = truth
        .joint_names
        .iter()
        .enumerate()
        .filter(|(_, n)| !n.starts_with("TH") && (n.ends_with("J3") || n.ends_with("J2")))
        .map(|(i, _)| i)
        .collect();
    let reader = DatasetReader::open(ds).unwrap();
    let (mut tip, mut joint, mut n) = (0.0, 0.0, 0usize);
    for e in 0..reader.len() {
        let ep = reader.episode(e).unwrap();
        let t0: f64 = ep.meta.extra["start_t_secs"].parse().unwrap();
        for s in ep.steps.iter().skip(1) {
            let q: Vec<f64> = s.joint_targets.iter().map(|&v| v as f64).collect();
            let truth_q = truth.at(t0 + s.sim_time);
            let a = rt.robot_tip_vectors(&q).unwrap();
            let b = rt.robot_tip_vectors(truth_q).unwrap();
            tip += a.iter().zip(&b).map(|(x, y)| (x - y).norm()).sum::<f64>() / 5.0;
            joint +=
                flex.iter().map(|&i| (q[i] - truth_q[i]).abs()).sum::<f64>() / flex.len() as f64;
            n += 1;
        }
    }
    (tip / n.max(1) as f64, joint / n.max(1) as f64, n)
}

fn stats_json(o: &Output) -> serde_json::Value {
    let out = String::from_utf8_lossy(&o.stdout);
    let line = out
        .lines()
        .rev()
        .find(|l| l.starts_with('{'))
        .expect("a JSON line");
    serde_json::from_str(line).unwrap()
}

#[test]
fn synthetic_video_through_mediapipe_matches_the_ground_truth() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(dexlfd_in(
        d,
        &["hand-video", "--out", "hand.mp4", "--seconds", "6"],
    ));
    let truth = HandMotion::read(&d.join("hand.truth.json")).unwrap();
    let o = ok(dexlfd_in(
        d,
        &[
            "record",
            "--video",
            "hand.mp4",
            "--task",
            "shadow-block-rotate-z",
            "--task-config",
            r#"{"horizon": 40}"#,
            "--calibrate",
            "10",
            "--keep-failures",
            "--save-keypoints",
            "hand.keypoints.jsonl",
            "--out",
            "ds",
            "--json",
        ],
    ));
    let stats = stats_json(&o);
    assert_eq!(stats["frames"], 180);
    let rate = stats["frames_with_hand"].as_f64().unwrap() / 180.0;
    assert!(
        rate >= 0.95,
        "MediaPipe found the hand in {rate} of the frames"
    );
    ok(dexlfd_in(d, &["dataset", "validate", "ds"]));
    let (tip, joint, n) = compare_with_truth(d, &d.join("ds"), &truth);
    eprintln!("video -> MediaPipe -> retarget: {n} steps, fingertip error {:.1} mm, flexion error {:.3} rad", tip * 1e3, joint);
    assert!(n >= 120, "{n} steps recorded");
    // Measured here: 16.6 mm and 0.117 rad (MediaPipe's depth is the main error; the same
    // poses as exact keypoints retarget to 0.1 mm, see the Leap Motion test).
    assert!(tip < 0.025, "mean fingertip error {:.1} mm", tip * 1e3);
    assert!(joint < 0.2, "mean flexion error {joint:.3} rad");

    // The keypoint log replays the session exactly.
    let o2 = ok(dexlfd_in(
        d,
        &[
            "record",
            "--keypoints",
            "hand.keypoints.jsonl",
            "--task",
            "shadow-block-rotate-z",
            "--task-config",
            r#"{"horizon": 40}"#,
            "--calibrate",
            "10",
            "--keep-failures",
            "--out",
            "replayed",
            "--json",
        ],
    ));
    assert_eq!(
        stats_json(&o2)["episodes_complete"],
        stats["episodes_complete"]
    );
    let (a, b) = (
        DatasetReader::open(&d.join("ds")).unwrap(),
        DatasetReader::open(&d.join("replayed")).unwrap(),
    );
    assert_eq!(a.len(), b.len());
    for e in 0..a.len() {
        let (x, y) = (a.episode(e).unwrap(), b.episode(e).unwrap());
        assert_eq!(x.meta.seed, y.meta.seed);
        assert_eq!(x.steps.len(), y.steps.len());
        for (s, t) in x.steps.iter().zip(&y.steps) {
            assert_eq!(
                s.joint_targets, t.joint_targets,
                "episode {e} step {}",
                s.step
            );
            assert_eq!(s.observation, t.observation, "episode {e} step {}", s.step);
        }
    }
}

#[test]
fn lmc_frames_served_on_localhost_record_live_and_from_the_log() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(dexlfd_in(
        d,
        &["lmc", "synth", "--out", "frames.jsonl", "--seconds", "4"],
    ));
    let truth = HandMotion::read(&d.join("frames.truth.json")).unwrap();
    let common = [
        "--task",
        "shadow-block-rotate-z",
        "--task-config",
        r#"{"horizon": 30}"#,
        "--keep-failures",
        "--filter",
        "none",
        "--json",
    ];
    let mut args = vec!["record", "--lmc-log", "frames.jsonl", "--out", "from_log"];
    args.extend(common);
    let o = ok(dexlfd_in(d, &args));
    assert_eq!(stats_json(&o)["frames"], 120);
    ok(dexlfd_in(d, &["dataset", "validate", "from_log"]));
    let (tip, joint, n) = compare_with_truth(d, &d.join("from_log"), &truth);
    eprintln!(
        "LMC log -> retarget: {n} steps, fingertip error {:.1} mm, flexion error {joint:.3} rad",
        tip * 1e3
    );
    assert!(n >= 90);
    // Exact keypoints of the same poses: measured 0.1 mm.
    assert!(tip < 0.002, "mean fingertip error {:.1} mm", tip * 1e3);

    // Live: the same frames from a local server speaking the service's protocol, which goes
    // away after one pass. The client reports the drop, fails to reconnect, and the episodes
    // finished before are kept.
    let lines = read_lmc_log_lines(&d.join("frames.jsonl")).unwrap();
    let server = ReplayServer::start(
        lines,
        0,
        ReplayConfig {
            fps: 60.0,
            max_connections: Some(1),
            ..Default::default()
        },
    )
    .unwrap();
    let source = format!("lmc:{}", server.url());
    let mut args = vec![
        "teleop",
        "--source",
        &source,
        "--out",
        "live",
        "--save-lmc",
        "live.jsonl",
        // The live view into a file (as --view sends it to a viewer).
        "--view-save",
        "live.rrd",
    ];
    args.extend(common);
    let o = dexlfd_in(d, &args);
    fails_with(o, "is gone");
    // The live view logged the robot, the block and the series on the session's timelines.
    let (entities, timelines, blueprint) = common::rrd_contents(&d.join("live.rrd"));
    assert!(blueprint, "the live view sends its blueprint");
    common::assert_entities(
        &entities,
        &[
            "/world/robot/palm",
            "/world/block",
            "/plots/joints/target",
            "/plots/task/reward",
        ],
    );
    for t in ["session_step", "episode", "step"] {
        assert!(
            timelines.iter().any(|x| x == t),
            "timeline {t}: {timelines:?}"
        );
    }
    assert_eq!(server.frames_sent(), 120);
    let live = DatasetReader::open(&d.join("live")).unwrap();
    let logged = DatasetReader::open(&d.join("from_log")).unwrap();
    assert_eq!(
        live.len(),
        logged.len(),
        "every episode finished before the drop is kept"
    );
    assert!(live.len() >= 3);
    for e in 0..live.len() {
        let (x, y) = (live.episode(e).unwrap(), logged.episode(e).unwrap());
        assert_eq!(x.meta.source_kind, "lmc");
        for (s, t) in x.steps.iter().zip(&y.steps) {
            assert_eq!(
                s.joint_targets, t.joint_targets,
                "live equals the log replay"
            );
        }
    }
    // What the client received is a frame log that replays like the original.
    assert_eq!(
        read_lmc_log_lines(&d.join("live.jsonl")).unwrap().len(),
        120
    );
}

#[test]
fn bad_inputs_fail_clearly() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let rec = |extra: &[&str]| {
        let mut a = vec!["record", "--task", "shadow-block-rotate-z", "--out", "ds"];
        a.extend(extra);
        dexlfd_in(d, &a)
    };
    fails_with(
        rec(&["--video", "missing.mp4"]),
        "missing.mp4 does not exist",
    );
    std::fs::create_dir(d.join("videos")).unwrap();
    fails_with(
        rec(&["--video", "videos"]),
        "videos is a directory: --video takes one video file",
    );
    std::fs::write(d.join("not_a_video.mp4"), "hello").unwrap();
    fails_with(
        rec(&["--video", "not_a_video.mp4"]),
        "OpenCV cannot open it",
    );
    fails_with(rec(&["--keypoints", "missing.jsonl"]), "missing.jsonl");
    std::fs::write(
        d.join("nohand.jsonl"),
        "{\"format\":\"dexlfd-keypoints\",\"version\":1,\"source\":\"t\",\"fps\":30.0}\n\
         {\"t\":0.0,\"detected\":false}\n{\"t\":0.033,\"detected\":false}\n",
    )
    .unwrap();
    fails_with(
        rec(&["--keypoints", "nohand.jsonl"]),
        "no hand detected in any of its 2 frames",
    );
    std::fs::write(
        d.join("garbage.jsonl"),
        "{\"timestamp\": 5, \"hands\": 3}\n",
    )
    .unwrap();
    fails_with(
        rec(&["--lmc-log", "garbage.jsonl"]),
        "'hands' is not an array",
    );
    // A task that is not a Shadow hand task (given once: `rec` adds no --task of its own
    // here).
    fails_with(
        dexlfd_in(
            d,
            &[
                "record",
                "--keypoints",
                "nohand.jsonl",
                "--task",
                "point-push",
                "--out",
                "ds",
            ],
        ),
        "--task point-push: teleop drives the Shadow hand",
    );
    let o = dexlfd_in(
        d,
        &[
            "teleop",
            "--source",
            "lmc:ws://127.0.0.1:9/v6.json",
            "--out",
            "x",
        ],
    );
    fails_with(o, "cannot connect to the Leap Motion service");
    // A video without a hand: blank white frames.
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let py = root.join(".venv/bin/python");
    let status = std::process::Command::new(py)
        .arg("-c")
        .arg(
            "import cv2, numpy as np, sys\n\
             w = cv2.VideoWriter(sys.argv[1], cv2.VideoWriter_fourcc(*'mp4v'), 30.0, (320, 240))\n\
             [w.write(np.full((240, 320, 3), 255, np.uint8)) for _ in range(15)]\n\
             w.release()",
        )
        .arg(d.join("blank.mp4"))
        .status()
        .unwrap();
    assert!(status.success());
    fails_with(
        rec(&["--video", "blank.mp4"]),
        "no hand detected in any of its 15 frames",
    );
}

/// The shared real-hand keypoints with frames 10-400 made NaN: a tracking loss of 13 s in the
/// middle of the recording.
#[test]
fn a_tracking_loss_ends_one_episode_and_the_recording_goes_on() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let shared = root.join("../shared/data/human_hand_video.mediapipe.npz");
    if !shared.is_file() {
        eprintln!("skipped: {} not found", shared.display());
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let status = std::process::Command::new(root.join(".venv/bin/python"))
        .arg("-c")
        .arg(
            "import numpy as np, sys\n\
             d = dict(np.load(sys.argv[1]))\n\
             for k in ['world_landmarks', 'image_landmarks', 'joint_pos_mano']:\n\
             \x20   a = d[k].copy(); a[10:401] = np.nan; d[k] = a\n\
             np.savez(sys.argv[2], **d)",
        )
        .arg(&shared)
        .arg(d.join("lost.npz"))
        .status()
        .unwrap();
    assert!(status.success());
    let o = ok(dexlfd_in(
        d,
        &[
            "record",
            "--keypoints",
            "lost.npz",
            "--task",
            "shadow-block-rotate-z",
            "--out",
            "ds",
        ],
    ));
    let out = String::from_utf8_lossy(&o.stdout);
    // 230 of the 621 frames have finite keypoints.
    assert!(
        out.contains("621 frames") && out.contains("hand in 37.0%"),
        "{out}"
    );
    // "...; N episodes (...)"
    let episodes: usize = out
        .split("; ")
        .find_map(|s| {
            s.split_once(" episodes (")
                .map(|(n, _)| n.trim().to_string())
        })
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no episode count in: {out}"));
    assert!(out.contains("1 tracking lost"), "{out}");
    assert!(
        episodes >= 2,
        "the 220 good frames after the loss start new episodes: {out}"
    );
}

/// The notes of a recording's summary (its `note: ` lines).
fn notes(o: &Output) -> Vec<String> {
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .filter_map(|l| l.strip_prefix("note: ").map(str::to_string))
        .collect()
}

/// What `record` tells the user of videos a new user brings: a left hand (the synthetic hand
/// video mirrored) is named as mirrored onto the right Shadow hand; a phone video's
/// orientation flag is applied, so the hand is tracked upright; two hands in view (the shared
/// real video beside its mirror image) are named, with which one the tracker followed. The
/// plain synthetic video gets none of these notes.
#[test]
fn a_recording_names_a_left_hand_two_hands_and_a_rotated_video() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let video = |name: &str, extra: &[&str]| {
        let mut a = vec!["hand-video", "--out", name, "--seconds", "3"];
        a.extend(extra);
        ok(dexlfd_in(d, &a));
    };
    let record = |name: &str| {
        ok(dexlfd_in(
            d,
            &[
                "record",
                "--video",
                name,
                "--hindsight-goals",
                "--out",
                &format!("ds-{name}"),
            ],
        ))
    };
    video("plain.mp4", &[]);
    video("left.mp4", &["--mirror"]);
    video("rotated.mp4", &["--rotation-flag", "90"]);
    let plain = record("plain.mp4");
    assert!(notes(&plain).is_empty(), "{:?}", notes(&plain));

    let left = notes(&record("left.mp4"));
    assert!(
        left.iter().any(
            |n| n.contains("left hand in") && n.contains("mirrored onto the right Shadow hand")
        ),
        "{left:?}"
    );

    let rotated = record("rotated.mp4");
    let n = notes(&rotated);
    assert!(
        n.iter()
            .any(|n| n.contains("orientation flag of 90 degrees")
                && n.contains("turned upright (480x640)")),
        "{n:?}"
    );
    // Upright, the hand is found as often as in the plain video (stored sideways without
    // the flag applied, MediaPipe would see a hand lying on its side).
    let rate = |o: &Output| -> f64 {
        let out = String::from_utf8_lossy(&o.stdout).to_string();
        let at = out.find("hand in ").unwrap() + "hand in ".len();
        out[at..].split('%').next().unwrap().parse().unwrap()
    };
    assert!(
        rate(&rotated) >= rate(&plain) - 5.0,
        "hand found in {}% of the rotated video's frames, {}% of the plain one's",
        rate(&rotated),
        rate(&plain)
    );

    // Two hands: the shared real video (a right hand) beside its mirror image, squeezed to
    // the original size, 4 s.
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let real = root.join("../shared/data/human_hand_video.mp4");
    if !real.is_file() {
        eprintln!("two hands skipped: {} not found", real.display());
        return;
    }
    let status = std::process::Command::new(root.join(".venv/bin/python"))
        .arg("-c")
        .arg(
            "import cv2, numpy as np, sys\n\
             cap = cv2.VideoCapture(sys.argv[1])\n\
             w, h = int(cap.get(3)), int(cap.get(4))\n\
             out = cv2.VideoWriter(sys.argv[2], cv2.VideoWriter_fourcc(*'mp4v'), 30.0, (w, h))\n\
             for _ in range(120):\n\
             \x20   ok, f = cap.read()\n\
             \x20   out.write(cv2.resize(np.concatenate([f, f[:, ::-1]], axis=1), (w, h)))\n\
             out.release()",
        )
        .arg(&real)
        .arg(d.join("two.mp4"))
        .status()
        .unwrap();
    assert!(status.success());
    let two = notes(&record("two.mp4"));
    assert!(
        two.iter().any(
            |n| n.contains("two hands were in view in 4 of 4 frames checked")
                && n.contains("the tracker followed one hand at a time")
        ),
        "{two:?}"
    );
}
