//! Keypoint files: the log round trip, torn lines from killed recordings, bad input.

use dexlfd_retarget::hand::{HandKeypoints, Handedness};
use dexlfd_teleop::keypoints::{read_keypoints, read_log, HandFrame, HandednessRule, LogWriter};
use nalgebra::Vector3;

fn frame(i: usize) -> HandFrame {
    let hand = (i % 3 != 2).then(|| HandKeypoints {
        points: std::array::from_fn(|k| Vector3::new(0.01 * k as f64, 0.001 * i as f64, -0.02)),
        handedness: if i.is_multiple_of(2) {
            Handedness::Right
        } else {
            Handedness::Left
        },
    });
    HandFrame {
        t_secs: i as f64 / 30.0,
        confidence: if hand.is_some() { 0.9 } else { 0.0 },
        hand,
    }
}

#[test]
fn a_log_reads_back_what_was_written() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("a.keypoints.jsonl");
    let mut w = LogWriter::create(&path, "test", Some(30.0)).unwrap();
    let frames: Vec<HandFrame> = (0..10).map(frame).collect();
    for f in &frames {
        w.write(f).unwrap();
    }
    assert_eq!(w.finish().unwrap(), 10);
    let back = read_keypoints(&path, HandednessRule::Flip).unwrap();
    assert_eq!(
        back, frames,
        "the log is lossless (and handedness is stored as the true hand)"
    );
}

#[test]
fn a_killed_recording_keeps_every_finished_frame() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("k.keypoints.jsonl");
    let mut w = LogWriter::create(&path, "test", None).unwrap();
    for i in 0..5 {
        w.write(&frame(i)).unwrap();
    }
    drop(w);
    // Simulate a kill in the middle of writing the sixth line.
    let mut text = std::fs::read_to_string(&path).unwrap();
    text.push_str("{\"t\":0.2,\"detected\":true,\"keypoi");
    std::fs::write(&path, text).unwrap();
    let back = read_log(&path).unwrap();
    assert_eq!(back.len(), 5);
}

#[test]
fn bad_logs_name_the_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.jsonl");
    std::fs::write(&path, "{\"format\":\"dexlfd-keypoints\",\"version\":1,\"source\":\"x\",\"fps\":null}\nnot json\n{\"t\":1,\"detected\":false}\n").unwrap();
    let e = read_log(&path).unwrap_err().to_string();
    assert!(
        e.contains("bad.jsonl:2") && e.contains("not a keypoint frame"),
        "{e}"
    );
    std::fs::write(
        &path,
        "{\"format\":\"dexlfd-keypoints\",\"version\":99,\"source\":\"x\"}\n",
    )
    .unwrap();
    let e = read_log(&path).unwrap_err().to_string();
    assert!(e.contains("version 99") && e.contains("upgrade"), "{e}");
    std::fs::write(&path, "{\"format\":\"dexlfd-keypoints\",\"version\":1,\"source\":\"x\"}\n{\"t\":0,\"detected\":true,\"keypoints\":[1,2,3]}\n").unwrap();
    let e = read_log(&path).unwrap_err().to_string();
    assert!(
        e.contains("bad.jsonl:2") && e.contains("expected 63"),
        "{e}"
    );
    std::fs::write(&path, "").unwrap();
    assert!(read_log(&path)
        .unwrap_err()
        .to_string()
        .contains("empty file"));
    let e = read_keypoints(&dir.path().join("missing.npz"), HandednessRule::Flip)
        .unwrap_err()
        .to_string();
    assert!(e.contains("missing.npz"), "{e}");
    let e = read_keypoints(&dir.path().join("x.txt"), HandednessRule::Flip)
        .unwrap_err()
        .to_string();
    assert!(e.contains("unknown keypoint file type"), "{e}");
}

#[test]
fn mediapipe_labels_are_flipped_for_unmirrored_video() {
    assert_eq!(HandednessRule::Flip.apply("Left"), Handedness::Right);
    assert_eq!(HandednessRule::Flip.apply("Right"), Handedness::Left);
    assert_eq!(HandednessRule::AsLabeled.apply("left"), Handedness::Left);
    assert_eq!(HandednessRule::Right.apply("Left"), Handedness::Right);
}
