//! The official Python MCAP reader and the rerun CLI (both from .venv) read what we write.

mod common;

use std::process::Command;

#[test]
fn the_python_mcap_reader_decodes_every_channel() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("e.mcap");
    common::write_episode(&path, 8);
    let script = r#"
import sys, collections
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory
counts = collections.Counter()
with open(sys.argv[1], "rb") as f:
    reader = make_reader(f, decoder_factories=[DecoderFactory()])
    summary = reader.get_summary()
    meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    attachments = sorted(a.name for a in reader.iter_attachments())
    f.seek(0)
    for schema, channel, message in reader.iter_messages():
        counts[channel.topic] += 1
    f.seek(0)
    tf_children = set()
    steps = []
    for schema, channel, message, decoded in reader.iter_decoded_messages(topics=["/step", "/viz/tf", "/log", "/viz/keypoints", "/viz/achieved_goal", "/viz/desired_goal"]):
        if channel.topic == "/step":
            steps.append((decoded.step, len(decoded.joint_targets), len(decoded.observation), decoded.hand_detected))
        if channel.topic == "/viz/tf":
            tf_children.update(t.child_frame_id for t in decoded.transforms)
        if channel.topic == "/viz/keypoints":
            assert len(decoded.poses) == 21, len(decoded.poses)
        if channel.topic == "/log":
            assert decoded.message == "hello from the test", decoded.message
        if channel.topic == "/camera/image":
            assert decoded.format == "jpeg" and decoded.data[:2] == b"\xff\xd8", decoded.format
    f.seek(0)
    for schema, channel, message in reader.iter_messages(topics=["/robot_description"]):
        assert schema.encoding == "ros2msg" and channel.message_encoding == "cdr"
        assert b"<robot name=\"tiny\">" in message.data
print(dict(sorted(counts.items())))
print(steps[0], steps[-1], len(steps))
print(sorted(tf_children))
print(meta["episode"]["steps"], meta["episode"]["seed"], meta["episode"]["schema_version"])
print(attachments)
print(summary.statistics.message_count, len(summary.chunk_indexes) > 0)
"#;
    let out = Command::new(common::python())
        .arg("-c")
        .arg(script)
        .arg(&path)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}\n{}",
        stdout,
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(
        lines[0],
        "{'/camera/image': 5, '/log': 1, '/robot_description': 1, '/step': 9, '/viz/achieved_goal': 9, '/viz/desired_goal': 9, '/viz/keypoints': 9, '/viz/tf': 9}"
    );
    assert_eq!(
        lines[1], "(0, 24, 6, True) (8, 24, 6, False) 9",
        "step 8 of the fixture has no hand"
    );
    assert_eq!(lines[2], "['base', 'finger']");
    assert_eq!(lines[3], "8 7 1");
    assert_eq!(lines[4], "['env_config.json', 'robot.urdf']");
    assert_eq!(
        lines[5], "52 True",
        "summary section with statistics and chunk indexes"
    );
}

#[test]
fn rerun_accepts_the_file_and_finds_steps_transforms_and_the_robot() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("e.mcap");
    common::write_episode(&path, 8);
    let rerun = common::rerun();
    let check = Command::new(&rerun)
        .args(["mcap", "check"])
        .arg(&path)
        .output()
        .unwrap();
    assert!(
        check.status.success(),
        "{}",
        String::from_utf8_lossy(&check.stderr)
    );
    let rrd = dir.path().join("e.rrd");
    let conv = Command::new(&rerun)
        .args(["mcap", "convert"])
        .arg(&path)
        .arg("-o")
        .arg(&rrd)
        .output()
        .unwrap();
    assert!(
        conv.status.success(),
        "{}",
        String::from_utf8_lossy(&conv.stderr)
    );
    let print = Command::new(&rerun)
        .args(["rrd", "print"])
        .arg(&rrd)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&print.stdout);
    assert!(
        print.status.success(),
        "{}",
        String::from_utf8_lossy(&print.stderr)
    );
    let line = |needle: &str| {
        text.lines()
            .find(|l| l.contains(needle))
            .map(str::to_string)
    };
    let step = line("- /step - data columns: [dexlfd.v1.Step:message]")
        .unwrap_or_else(|| panic!("no decoded /step in:\n{text}"));
    assert!(step.contains("with 9 rows"), "{step}");
    let tf = line("- /viz/tf - data columns: [Transform3D:child_frame")
        .unwrap_or_else(|| panic!("no Transform3D in:\n{text}"));
    assert!(tf.contains("Transform3D:translation"), "{tf}");
    assert!(
        line("/tiny/visual_geometries/finger/visual_0 - data columns: [Capsules3D").is_some(),
        "URDF geometry:\n{text}"
    );
    assert!(
        line("- /viz/keypoints - data columns: [CoordinateFrame:frame InstancePoses3D").is_some(),
        "{text}"
    );
    assert!(line("- /log - data columns: [TextLog").is_some(), "{text}");
}
