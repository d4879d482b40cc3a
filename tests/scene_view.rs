//! The Gymnasium-Robotics scenes in rerun (#22): a FetchPush and a
//! HandManipulateBlockRotateXYZ episode recorded through the `gym:` adapter carry the scene
//! model (robot, table, object, target) and every link's pose per step; `dexlfd view` shows
//! them with the goals at true scale and a blueprint without the joint panel; rerun's own MCAP
//! reader finds the same geometry; a dataset recorded before scene models still opens, with a
//! note; and a real hand video recorded into the MuJoCo Shadow hand (teleop over `TeleopEnv`).

mod common;

use std::collections::BTreeSet;
use std::path::Path;
use std::process::{Command, Output};

use common::{assert_entities, bright_fraction, ok, rrd_contents};

/// `dexlfd` in `dir`, with its data directory (the scene cache) there too.
fn dexlfd(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dexlfd"))
        .args(args)
        .current_dir(dir)
        .env("DEXLFD_DATA_DIR", dir.join("data"))
        .output()
        .unwrap()
}

/// The links of a URDF, and those of them with visuals.
fn urdf_links(urdf: &Path) -> (BTreeSet<String>, BTreeSet<String>) {
    let text = std::fs::read_to_string(urdf).unwrap();
    let (mut all, mut visible) = (BTreeSet::new(), BTreeSet::new());
    for t in text.split("<link name=\"").skip(1) {
        let name = t.split('"').next().unwrap().to_string();
        if t.split("</link>").next().unwrap().contains("<visual") {
            visible.insert(name.clone());
        }
        all.insert(name);
    }
    (all, visible)
}

/// Checks the dataset `ds` of `task`: its scene model, the per-step transforms of every link
/// (with `moving` among those that change after the reset), the recording `dexlfd view` makes
/// (with the `expected` entities), the screenshot, and rerun's own conversion of the episode.
fn check_scene(dir: &Path, ds: &str, task_id: &str, moving: &[&str], expected: &[&str]) {
    let d = dir.join(ds);
    let urdf = d.join("robot/scene.urdf");
    assert!(urdf.is_file(), "{ds}: no scene model in robot/");
    let (links, visible) = urdf_links(&urdf);
    // Cached once in the data directory, like the Shadow hand's model.
    let cached: Vec<_> = std::fs::read_dir(dir.join("data/scene"))
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with(task_id))
        .collect();
    assert_eq!(cached.len(), 1, "one cache entry of {task_id}");

    let ep = d.join("episodes/episode_000000.mcap");
    let (episode, viz) = dexlfd_datasets::read_episode_with_viz(&ep).unwrap();
    assert_eq!(viz.len(), episode.steps.len());
    let first: BTreeSet<String> = viz[0].transforms.iter().map(|t| t.child.clone()).collect();
    let expect: BTreeSet<String> = links.iter().filter(|l| *l != "world").cloned().collect();
    assert_eq!(first, expect, "{ds}: step 0 poses every link of the scene");
    assert!(viz[0].transforms.iter().all(|t| t.parent == "world"));
    for m in moving {
        let later = viz[1..]
            .iter()
            .filter(|f| f.transforms.iter().any(|t| t.child == *m))
            .count();
        assert!(later > 0, "{ds}: {m} never moves after the reset");
    }
    assert!(viz
        .iter()
        .all(|f| f.achieved_goal.is_some() && f.desired_goal.is_some()));

    ok(dexlfd(
        dir,
        &[
            "view",
            ds,
            "--save",
            &format!("{ds}.rrd"),
            "--screenshot",
            &format!("{ds}.png"),
        ],
    ));
    let (entities, _, blueprint) = rrd_contents(&dir.join(format!("{ds}.rrd")));
    assert!(blueprint);
    for l in &visible {
        if l != "world" {
            let e = format!("/world/robot/{l}/visual_0");
            assert!(entities.contains(&e), "{e} missing from {entities:?}");
        }
    }
    assert_entities(&entities, expected);
    assert!(
        !entities.iter().any(|e| e.starts_with("/plots/joints")),
        "a task without joint targets has no joint series"
    );
    let bright = bright_fraction(&dir.join(format!("{ds}.png")));
    eprintln!("{ds}: bright pixels in the 3D view: {:.1}%", 100.0 * bright);
    assert!(
        bright > 0.03,
        "{ds}: the scene fills too little of the view ({:.2}% bright)",
        100.0 * bright
    );

    // rerun on its own: the episode file's /robot_description gives the same links.
    let bin = Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/rerun");
    let st = Command::new(bin)
        .args(["mcap", "convert"])
        .arg(&ep)
        .arg("-o")
        .arg(dir.join(format!("{ds}-raw.rrd")))
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let (raw, _, _) = rrd_contents(&dir.join(format!("{ds}-raw.rrd")));
    let robot = format!("/{}", task_id);
    for l in &visible {
        let e = format!("{robot}/visual_geometries/{l}/");
        assert!(
            raw.iter().any(|x| x.starts_with(&e)),
            "{e} missing from rerun's conversion: {raw:?}"
        );
    }
    for e in ["/viz/tf", "/viz/achieved_goal", "/viz/desired_goal"] {
        assert!(raw.iter().any(|x| x == e), "{e} missing from {raw:?}");
    }
}

#[test]
fn fetchpush_scene() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    ok(dexlfd(
        dir,
        &[
            "expert",
            "--task",
            "gym:FetchPush-v4",
            "--episodes",
            "1",
            "--out",
            "fetch",
        ],
    ));
    check_scene(
        dir,
        "fetch",
        "FetchPush-v4",
        &["object0", "robot0_gripper_link"],
        &[
            "/world/robot/table0/visual_0",
            "/world/achieved",
            "/world/desired",
            "/world/desired/threshold",
            "/plots/goal/distance",
            "/plots/goal/height",
        ],
    );
    let ep =
        dexlfd_datasets::read_episode(&dir.join("fetch/episodes/episode_000000.mcap")).unwrap();
    assert_eq!(
        ep.meta.extra.get("goal_threshold_m").map(String::as_str),
        Some("0.05"),
        "FetchPush's distance_threshold goes with the episode"
    );
}

#[test]
fn hand_block_scene() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    std::fs::write(
        dir.join("train.toml"),
        "cycles = 1\nepisodes_per_cycle = 1\nbatches_per_cycle = 1\ntest_episodes = 1\n\
         [ddpg]\nhidden = [16]\nbatch_size = 16\n",
    )
    .unwrap();
    ok(dexlfd(
        dir,
        &[
            "train",
            "--task",
            "gym:HandManipulateBlockRotateXYZ-v1",
            "--epochs",
            "1",
            "--config",
            "train.toml",
            "--out",
            "run",
        ],
    ));
    ok(dexlfd(
        dir,
        &[
            "eval",
            "run",
            "--episodes",
            "1",
            "--out",
            "hand",
            "--render",
        ],
    ));
    check_scene(
        dir,
        "hand",
        "HandManipulateBlockRotateXYZ-v1",
        &["object", "robot0_ffdistal"],
        &[
            "/world/robot/target/visual_0",
            "/world/robot/robot0_palm/visual_0",
            "/world/achieved",
            "/world/desired",
            "/plots/goal/distance",
            "/plots/goal/angle",
            "/camera",
        ],
    );
    // --render: the env's own camera, one JPEG frame per step, of the recorded size.
    let (episode, viz) =
        dexlfd_datasets::read_episode_with_viz(&dir.join("hand/episodes/episode_000000.mcap"))
            .unwrap();
    assert_camera_frames(&viz, episode.steps.len());
}

/// Every step has a distinct JPEG camera frame of 320 x 240.
fn assert_camera_frames(viz: &[dexlfd_datasets::VizFrame], steps: usize) {
    let frames: Vec<_> = viz.iter().filter_map(|f| f.image.as_ref()).collect();
    assert_eq!(frames.len(), steps, "one camera frame per step");
    for f in &frames {
        assert_eq!(f.format, "jpeg");
        assert_eq!(jpeg_size(&f.data), Some((320, 240)));
    }
    assert!(
        frames.windows(2).any(|w| w[0].data != w[1].data),
        "the camera frames change over the episode"
    );
}

/// Width and height from a JPEG's start-of-frame marker.
fn jpeg_size(data: &[u8]) -> Option<(u16, u16)> {
    let mut i = 2;
    while i + 9 < data.len() {
        if data[i] != 0xFF {
            return None;
        }
        let marker = data[i + 1];
        let len = u16::from_be_bytes([data[i + 2], data[i + 3]]) as usize;
        if matches!(marker, 0xC0..=0xC2) {
            let h = u16::from_be_bytes([data[i + 5], data[i + 6]]);
            let w = u16::from_be_bytes([data[i + 7], data[i + 8]]);
            return Some((w, h));
        }
        i += 2 + len;
    }
    None
}

#[test]
fn record_render_stores_the_pybullet_camera_and_bad_render_requests_fail() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    ok(dexlfd(
        dir,
        &["lmc", "synth", "--out", "frames.jsonl", "--seconds", "2"],
    ));
    ok(dexlfd(
        dir,
        &[
            "record",
            "--lmc-log",
            "frames.jsonl",
            "--task",
            "shadow-block-rotate-z",
            "--task-config",
            r#"{"horizon": 20}"#,
            "--hindsight-goals",
            "--keep-failures",
            "--render",
            "--out",
            "ds",
        ],
    ));
    let (episode, viz) =
        dexlfd_datasets::read_episode_with_viz(&dir.join("ds/episodes/episode_000000.mcap"))
            .unwrap();
    assert_camera_frames(&viz, episode.steps.len());
    ok(dexlfd(dir, &["view", "ds", "--save", "ds.rrd"]));
    let (entities, _, _) = rrd_contents(&dir.join("ds.rrd"));
    assert!(entities.iter().any(|e| e == "/camera"), "{entities:?}");

    // A task without a renderer says so before recording anything.
    std::fs::write(
        dir.join("train.toml"),
        "cycles = 1\nepisodes_per_cycle = 1\nbatches_per_cycle = 1\ntest_episodes = 1\n",
    )
    .unwrap();
    ok(dexlfd(
        dir,
        &[
            "train",
            "--task",
            "point-reach",
            "--epochs",
            "1",
            "--config",
            "train.toml",
            "--out",
            "pr",
        ],
    ));
    let o = dexlfd(
        dir,
        &["eval", "pr", "--episodes", "1", "--render", "--out", "ev"],
    );
    common::fails_with(
        o,
        "--render: camera frames are recorded for the Gymnasium-Robotics tasks",
    );
    assert!(!dir.join("ev/dataset.json").exists(), "nothing is written");
}

#[test]
fn a_dataset_without_a_scene_model_opens_with_a_note() {
    use dexlfd_datasets::{
        DatasetIndex, DatasetWriter, Dims, EpisodeHeader, EpisodeMeta, GoalDistance, StepRecord,
    };
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    // As dexlfd wrote gym episodes before scene models: no robot/, no /viz channels.
    let index = DatasetIndex::new(
        "gym:FetchPush-v4",
        Dims {
            observation: 25,
            action: 4,
            goal: 3,
        },
        GoalDistance::Euclidean,
        0.04,
        serde_json::Value::Null,
    );
    let mut w = DatasetWriter::create(&dir.join("old"), index, None).unwrap();
    let meta = EpisodeMeta::default();
    let mut e = w
        .begin_episode(EpisodeHeader {
            task: "gym:FetchPush-v4".into(),
            dt_secs: 0.04,
            t0_ns: 0,
            meta: meta.clone(),
            urdf: None,
            env_config_json: None,
        })
        .unwrap();
    for k in 0..3u32 {
        e.write_step(
            &StepRecord {
                step: k,
                sim_time: 0.04 * k as f64,
                observation: vec![0.0; 25],
                action: if k == 0 { vec![] } else { vec![0.0; 4] },
                achieved_goal: vec![1.3, 0.7, 0.42 + 0.01 * k as f64],
                desired_goal: vec![1.2, 0.8, 0.42],
                reward: -1.0,
                ..Default::default()
            },
            None,
        )
        .unwrap();
    }
    let summary = e.finish().unwrap();
    w.commit(&summary, &meta).unwrap();

    let o = ok(dexlfd(dir, &["view", "old", "--save", "old.rrd"]));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("the scene is unavailable") && out.contains("0 scene links"),
        "{out}"
    );
    let (entities, _, _) = rrd_contents(&dir.join("old.rrd"));
    assert_entities(
        &entities,
        &[
            "/world/achieved",
            "/world/desired",
            "/plots/goal/distance",
            "/info",
        ],
    );
}

/// A real hand video recorded into Gymnasium-Robotics' MuJoCo Shadow hand
/// (`record --task gym:HandManipulateBlockRotateZ-v1`, through `TeleopEnv`): a valid dataset
/// whose episodes carry the scene model and every link's pose per step, whose hand follows the
/// retargeted joint targets through the env's own actuators, and whose goals are the hindsight
/// ones asked for; `dexlfd view` shows the hand and the block.
#[test]
fn a_hand_video_records_demos_in_the_gym_shadow_hand() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let video = root.join("../shared/data/human_hand_video.mp4");
    if !video.is_file() {
        eprintln!("skipped: {} not found", video.display());
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let task = "gym:HandManipulateBlockRotateZ-v1";
    let o = ok(dexlfd(
        dir,
        &[
            "record",
            "--video",
            video.to_str().unwrap(),
            "--task",
            task,
            "--hindsight-goals",
            "--out",
            "hand",
        ],
    ));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("hand in 100.0%"), "{out}");
    ok(dexlfd(dir, &["dataset", "validate", "hand"]));
    let index = dexlfd_datasets::DatasetIndex::read(&dir.join("hand")).unwrap();
    assert_eq!(index.task, task);
    assert!(index.episodes.len() >= 3, "{out}");

    let urdf = dir.join("hand/robot/scene.urdf");
    assert!(urdf.is_file(), "no scene model in robot/");
    let (links, _) = urdf_links(&urdf);
    let (episode, viz) =
        dexlfd_datasets::read_episode_with_viz(&dir.join("hand/episodes/episode_000000.mcap"))
            .unwrap();
    assert_eq!(viz.len(), episode.steps.len());
    let expect: BTreeSet<String> = links.iter().filter(|l| *l != "world").cloned().collect();
    // Step 0 poses every link; later steps the links that moved.
    let first: BTreeSet<String> = viz[0].transforms.iter().map(|t| t.child.clone()).collect();
    assert_eq!(first, expect, "step 0 poses every link of the scene");
    for f in &viz {
        assert!(f
            .transforms
            .iter()
            .all(|t| t.parent == "world" && expect.contains(&t.child)));
        assert!(f.achieved_goal.is_some() && f.desired_goal.is_some());
    }
    for link in ["object", "robot0_ffdistal", "robot0_thdistal"] {
        let later = viz[1..]
            .iter()
            .filter(|f| f.transforms.iter().any(|t| t.child == link))
            .count();
        assert!(
            later > viz.len() / 2,
            "{link} moved in {later} of {} steps",
            viz.len()
        );
    }

    // The env's hand follows the retargeted targets: 24 joints in the retargeter's layout, the
    // positions within a few degrees of the targets once the hand has caught up.
    let steps = &episode.steps;
    assert!(steps
        .iter()
        .all(|s| s.joint_targets.len() == 24 && s.joint_positions.len() == 24));
    let moved = steps
        .windows(2)
        .filter(|w| w[0].joint_targets != w[1].joint_targets)
        .count();
    assert!(
        moved > steps.len() / 2,
        "the targets moved in {moved} of {} steps",
        steps.len()
    );
    let (mut err, mut n) = (0.0, 0);
    for w in steps[10..].windows(2) {
        for (p, t) in w[1].joint_positions.iter().zip(&w[0].joint_targets) {
            err += f64::from((p - t).abs());
            n += 1;
        }
    }
    let mean = err / n as f64;
    eprintln!("mean |position - previous target| = {mean:.3} rad");
    assert!(
        mean < 0.1,
        "the hand does not follow its targets: {mean:.3} rad on average"
    );

    // Hindsight goals: every step's goal is the final achieved one, and the episode ends there.
    let last = steps.last().unwrap();
    assert!(steps.iter().all(|s| s.desired_goal == last.achieved_goal));
    assert!(last.success);

    ok(dexlfd(
        dir,
        &[
            "view",
            "hand",
            "--save",
            "hand.rrd",
            "--screenshot",
            "hand.png",
        ],
    ));
    let (entities, _, _) = rrd_contents(&dir.join("hand.rrd"));
    assert_entities(
        &entities,
        &[
            "/world/robot/object/visual_0",
            "/world/robot/robot0_ffdistal/visual_0",
            "/world/achieved",
            "/world/desired",
        ],
    );
    let bright = bright_fraction(&dir.join("hand.png"));
    assert!(
        bright > 0.03,
        "the scene fills too little of the view ({:.2}%)",
        100.0 * bright
    );
}
