//! `dexlfd view`: a recorded dataset as a rerun recording (read back with the rerun SDK in
//! .venv), a headless screenshot of the native viewer that must not be blank, runs, and bad
//! input.

#![allow(unsafe_code)] // a signal to a child process (libc); each block has its SAFETY note

mod common;

use std::path::Path;

use common::{
    assert_entities, bright_fraction, dexlfd_in, fails_with, ok, rrd_contents as contents,
};

/// A small teleop dataset: Leap Motion frames of the synthetic motion (no MediaPipe) as
/// hindsight demos (all 4 complete episodes keep the block, measured here; 3 did at the earlier joint gain).
fn dataset(d: &Path) {
    record_synthetic(d, "6", r#"{"horizon": 30}"#, &[], "ds");
}

/// `seconds` of the synthetic Leap Motion motion recorded as hindsight demos of
/// shadow-block-rotate-z with `task_config` into the dataset `out`.
fn record_synthetic(d: &Path, seconds: &str, task_config: &str, extra: &[&str], out: &str) {
    ok(dexlfd_in(
        d,
        &[
            "lmc",
            "synth",
            "--out",
            "frames.jsonl",
            "--seconds",
            seconds,
        ],
    ));
    let mut args = vec![
        "record",
        "--lmc-log",
        "frames.jsonl",
        "--task",
        "shadow-block-rotate-z",
        "--task-config",
        task_config,
        "--hindsight-goals",
        "--out",
        out,
    ];
    args.extend_from_slice(extra);
    ok(dexlfd_in(d, &args));
}

#[test]
fn a_dataset_becomes_a_recording_with_the_scene_and_the_series_and_renders() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    dataset(d);
    let o = ok(dexlfd_in(
        d,
        &[
            "view",
            "ds",
            "--episode",
            "1",
            "--save",
            "ds.rrd",
            "--screenshot",
            "shot.png",
        ],
    ));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("30 steps") && out.contains("episode 1 of 4"),
        "{out}"
    );
    let (entities, timelines, blueprint) = contents(&d.join("ds.rrd"));
    assert!(
        blueprint,
        "the default blueprint is saved with the recording"
    );
    assert_entities(
        &entities,
        &[
            "/world/robot/palm",
            "/world/robot/ffdistal",
            "/world/robot/palm/visual_0",
            "/world/human/keypoints",
            "/world/human/bones",
            "/world/block",
            "/world/goal",
            "/plots/task/reward",
            "/plots/task/success",
            "/plots/action",
            "/plots/joints/target",
            "/plots/joints/position",
            "/info",
            "/dataset/returns",
            "/dataset/goal_distance",
        ],
    );
    for t in ["step", "sim_time"] {
        assert!(
            timelines.iter().any(|x| x == t),
            "timeline {t} missing: {timelines:?}"
        );
    }
    // rerun on its own (no dexlfd): the episode file converts with the robot from
    // /robot_description, the step fields and the link transforms.
    let bin = Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/rerun");
    let st = std::process::Command::new(bin)
        .args([
            "mcap",
            "convert",
            "ds/episodes/episode_000000.mcap",
            "-o",
            "ep.rrd",
        ])
        .current_dir(d)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let (raw, _, _) = contents(&d.join("ep.rrd"));
    for e in [
        "/step",
        "/viz/tf",
        "/robot_description",
        "/shadow_hand/visual_geometries/palm/V_palm",
    ] {
        assert!(
            raw.iter().any(|x| x.starts_with(e)),
            "{e} missing from {raw:?}"
        );
    }
    // The headless viewer drew the hand: measured here, 6.5-8% of the 3D view is bright with the
    // hand and the block in it, 0.002% when the scene is empty but for a far-away speck.
    let bright = bright_fraction(&d.join("shot.png"));
    eprintln!("bright pixels in the 3D view: {:.2}%", 100.0 * bright);
    assert!(
        bright > 0.01,
        "the 3D view looks blank ({:.3}% bright)",
        100.0 * bright
    );
}

/// An episode whose block falls out of the hand: the 3D view's eye starts on the hand and the
/// block where the episode starts, so the hand fills the view instead of a speck at the edge
/// of a view framed on everything the block passed through (measured here on such an episode:
/// 6.5% of the 3D view bright with the eye set, 0.008% with rerun's default framing).
#[test]
fn a_dropped_block_episode_is_framed_on_the_hand() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A stiff hand and a slippery block: the block leaves the palm in some episodes.
    record_synthetic(
        d,
        "12",
        r#"{"position_gain": 0.1, "block_friction": 0.2, "hand_friction": 0.2}"#,
        &["--keep-failures"],
        "drop",
    );
    let index: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("drop/dataset.json")).unwrap()).unwrap();
    let failed = index["episodes"]
        .as_array()
        .unwrap()
        .iter()
        .position(|e| e["success"] == false)
        .expect("an episode whose block fell");
    ok(dexlfd_in(
        d,
        &[
            "view",
            "drop",
            "--episode",
            &failed.to_string(),
            "--save",
            "drop.rrd",
            "--screenshot",
            "drop.png",
        ],
    ));
    let bright = bright_fraction(&d.join("drop.png"));
    eprintln!("bright pixels in the 3D view: {:.2}%", 100.0 * bright);
    assert!(
        bright > 0.02,
        "the hand is not framed ({:.3}% of the 3D view bright)",
        100.0 * bright
    );
}

#[test]
fn runs_and_bad_inputs() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A run directory: learning curves.
    std::fs::create_dir_all(d.join("run")).unwrap();
    std::fs::write(
        d.join("run/metrics.csv"),
        "epoch,cycle,env_steps,updates,wall_secs,test_success,train_success,critic_loss,actor_loss,expert_buffer_size\n\
         0,0,100,40,1.0,0.1,0.0,0.5,-0.1,50\n0,1,200,80,2.0,0.2,0.1,0.4,-0.2,50\n1,0,300,120,3.0,0.5,0.2,0.3,-0.3,51\n",
    )
    .unwrap();
    let o = ok(dexlfd_in(d, &["view", "run", "--save", "run.rrd"]));
    assert!(String::from_utf8_lossy(&o.stdout).contains("5 learning curves"));
    let (entities, timelines, _) = contents(&d.join("run.rrd"));
    assert!(
        entities.iter().any(|e| e == "/curves/success/test_success"),
        "{entities:?}"
    );
    assert!(timelines.iter().any(|t| t == "epoch"));

    std::fs::write(d.join("notes.mcap"), "hello").unwrap();
    fails_with(
        dexlfd_in(d, &["view", "notes.mcap", "--save", "x.rrd"]),
        "not an MCAP file",
    );
    fails_with(
        dexlfd_in(d, &["view", "nothing", "--save", "x.rrd"]),
        "does not exist",
    );
    dataset(d);
    fails_with(
        dexlfd_in(d, &["view", "ds", "--episode", "9", "--save", "x.rrd"]),
        "the dataset has 4 episodes",
    );
    // A mesh gone, then the whole robot description.
    let meshes = d.join("ds/robot/meshes");
    let first = std::fs::read_dir(&meshes)
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    std::fs::remove_file(&first).unwrap();
    fails_with(
        dexlfd_in(d, &["view", "ds", "--save", "x.rrd"]),
        "which does not exist",
    );
    std::fs::remove_dir_all(d.join("ds/robot")).unwrap();
    fails_with(
        dexlfd_in(d, &["view", "ds", "--save", "x.rrd"]),
        "cannot read the dataset's URDF",
    );
    // A dataset from a newer dexlfd.
    let index = d.join("ds/dataset.json");
    let text = std::fs::read_to_string(&index).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["schema_version"] = serde_json::json!(99);
    std::fs::write(&index, v.to_string()).unwrap();
    fails_with(dexlfd_in(d, &["view", "ds", "--save", "x.rrd"]), "99");
}

/// `(local address, port)` of every listening TCP socket of the processes whose command line
/// contains `needle` (hex addresses as /proc/net/tcp{,6} writes them).
fn listening_sockets(needle: &str) -> Vec<(String, u16)> {
    let mut inodes = std::collections::HashSet::new();
    for p in std::fs::read_dir("/proc").unwrap().flatten() {
        let cmd = std::fs::read(p.path().join("cmdline")).unwrap_or_default();
        if !String::from_utf8_lossy(&cmd).contains(needle) {
            continue;
        }
        let Ok(fds) = std::fs::read_dir(p.path().join("fd")) else {
            continue;
        };
        for fd in fds.flatten() {
            let link = std::fs::read_link(fd.path()).unwrap_or_default();
            let l = link.to_string_lossy();
            if let Some(i) = l.strip_prefix("socket:[").and_then(|x| x.strip_suffix(']')) {
                inodes.insert(i.to_string());
            }
        }
    }
    let mut out = Vec::new();
    for table in ["/proc/net/tcp", "/proc/net/tcp6"] {
        for line in std::fs::read_to_string(table)
            .unwrap_or_default()
            .lines()
            .skip(1)
        {
            let f: Vec<&str> = line.split_whitespace().collect();
            // local_address, state (0A = LISTEN), inode.
            if f.len() > 9 && f[3] == "0A" && inodes.contains(f[9]) {
                let (addr, port) = f[1].split_once(':').unwrap();
                out.push((addr.to_string(), u16::from_str_radix(port, 16).unwrap()));
            }
        }
    }
    out
}

/// Loopback as /proc/net/tcp{,6} write it: 127.0.0.1, ::1, ::ffff:127.0.0.1.
fn is_loopback(hex: &str) -> bool {
    matches!(
        hex,
        "0100007F" | "00000000000000000000000001000000" | "0000000000000000FFFF00000100007F"
    )
}

#[test]
fn the_web_viewer_listens_on_this_machine_only() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    ok(dexlfd_in(
        d,
        &[
            "dataset",
            "synth",
            "--out",
            "ds",
            "--episodes",
            "1",
            "--steps",
            "3",
        ],
    ));
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_dexlfd"))
        .current_dir(d)
        .env("DEXLFD_DATA_DIR", d)
        .args(["view", "ds", "--web"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let needle = format!("dexlfd-view-{}.rrd", child.id());
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    let mut socks = Vec::new();
    while std::time::Instant::now() < deadline {
        socks = listening_sockets(&needle);
        if socks.len() >= 2 {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(200));
    }
    // Stop the viewer (and the dexlfd waiting on it).
    for p in std::fs::read_dir("/proc").unwrap().flatten() {
        let cmd = std::fs::read(p.path().join("cmdline")).unwrap_or_default();
        if String::from_utf8_lossy(&cmd).contains(&needle) {
            if let Ok(pid) = p.file_name().to_string_lossy().parse::<i32>() {
                // SAFETY: kill(2) takes plain integers and touches no memory of this process.
                unsafe { libc::kill(pid, libc::SIGKILL) };
            }
        }
    }
    let _ = child.kill();
    let _ = child.wait();
    assert!(
        socks.len() >= 2,
        "the web viewer and its gRPC server listen: {socks:?}"
    );
    assert!(
        socks.iter().all(|(a, _)| is_loopback(a)),
        "every listening socket is on loopback: {socks:?}"
    );
}
