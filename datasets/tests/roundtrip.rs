//! Write -> read -> compare, over random episodes; schema and version checks.

mod common;

use std::collections::BTreeMap;
use std::path::Path;

use dexlfd_datasets::*;
use proptest::prelude::*;

fn arb_step(k: u32, obs: usize, act: usize, goal: usize) -> impl Strategy<Value = StepRecord> {
    let v = |n: usize| prop::collection::vec(-1e3f64..1e3, n);
    let v32 = |n: usize| prop::collection::vec(-1e3f32..1e3, n);
    (
        prop::option::of(v32(63)),
        v32(24),
        v32(24),
        v(act),
        v(obs),
        v(goal),
        v(goal),
        -1.0f64..=0.0,
        any::<bool>(),
        any::<bool>(),
    )
        .prop_map(
            move |(kp, jt, jp, a, o, ag, dg, r, success, truncated)| StepRecord {
                step: k,
                sim_time: 0.04 * k as f64,
                human_keypoints: kp,
                joint_targets: jt,
                joint_positions: jp,
                action: if k == 0 { vec![] } else { a },
                observation: o,
                achieved_goal: ag,
                desired_goal: dg,
                reward: if k == 0 { 0.0 } else { r },
                success,
                terminated: false,
                truncated,
            },
        )
}

fn arb_episode() -> impl Strategy<Value = Vec<StepRecord>> {
    (0usize..12, 1usize..30, 1usize..8, 1usize..8).prop_flat_map(|(t, obs, act, goal)| {
        (0..=t as u32)
            .map(|k| arb_step(k, obs, act, goal))
            .collect::<Vec<_>>()
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, .. ProptestConfig::default() })]

    #[test]
    fn episodes_round_trip(steps in arb_episode(), seed in any::<u64>(), extra in prop::collection::btree_map("[a-z]{1,8}", "[ -~]{0,20}", 0..4)) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("e.mcap");
        let mut header = common::header(seed);
        header.meta.extra = extra.into_iter().filter(|(k, _)| !["seed", "task", "steps", "success", "return"].contains(&k.as_str())).collect();
        let mut w = EpisodeWriter::create(&path, header.clone()).unwrap();
        for s in &steps {
            w.write_step(s, Some(&common::viz(s.step))).unwrap();
        }
        let summary = w.finish().unwrap();
        prop_assert!(!partial_path(&path).exists(), "renamed on finish");
        let ep = read_episode(&path).unwrap();
        prop_assert_eq!(&ep.steps, &steps);
        prop_assert_eq!(&ep.meta, &header.meta);
        prop_assert_eq!(ep.task.as_str(), "test-task");
        prop_assert_eq!(ep.urdf.as_deref(), Some(common::URDF));
        prop_assert_eq!(ep.env_config_json.as_deref(), header.env_config_json.as_deref());
        let ret: f64 = steps.iter().skip(1).map(|s| s.reward).sum();
        prop_assert_eq!(summary.steps, steps.len() - 1);
        prop_assert!((ep.return_ - ret).abs() < 1e-9 && (summary.return_ - ret).abs() < 1e-9);
        prop_assert_eq!(ep.success, steps.last().unwrap().success);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, .. ProptestConfig::default() })]

    /// The hand-written encoder and decoder of `dexlfd.v1.Step` agree with prost's.
    #[test]
    fn fast_step_codec_matches_prost(steps in arb_episode()) {
        use prost::Message as _;
        for s in &steps {
            let mut ours = Vec::new();
            s.encode_to(&mut ours);
            prop_assert_eq!(&ours, &s.to_proto().encode_to_vec());
            prop_assert_eq!(&episode::decode_step(&ours).unwrap(), s);
            prop_assert_eq!(&episode::decode_step_generic(&ours).unwrap(), s);
        }
    }
}

#[test]
fn arrays_line_actions_up_with_the_observations_they_follow() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("e.mcap");
    common::write_episode(&path, 5);
    let a = read_episode(&path).unwrap().to_arrays().unwrap();
    assert_eq!((a.obs_dim, a.action_dim, a.goal_dim, a.len()), (6, 3, 3, 5));
    assert_eq!(a.observations.len(), 6 * 6, "T + 1 observations");
    assert_eq!(a.actions.len(), 5 * 3);
    assert_eq!(a.rewards, vec![-1.0; 5]);
    // Observation t of the fixture is i + t.
    assert_eq!(a.observations[6 * 2], 2.0);
    let fast = episode::read_episode_arrays(&path).unwrap();
    assert_eq!(fast, a, "the allocation-free reader gives the same arrays");
}

fn write_raw(path: &Path, metadata: BTreeMap<String, String>, step_schema: &str) {
    let mut w = mcap::Writer::new(std::io::BufWriter::new(
        std::fs::File::create(path).unwrap(),
    ))
    .unwrap();
    let sid = w
        .add_schema(
            step_schema,
            "protobuf",
            &schema::descriptor_set_for("dexlfd.v1.Step"),
        )
        .unwrap();
    let ch = w
        .add_channel(sid, "/step", "protobuf", &BTreeMap::new())
        .unwrap();
    let hdr = mcap::records::MessageHeader {
        channel_id: ch,
        sequence: 0,
        log_time: 0,
        publish_time: 0,
    };
    w.write_to_known_channel(&hdr, &[]).unwrap();
    w.write_metadata(&mcap::records::Metadata {
        name: "episode".into(),
        metadata,
    })
    .unwrap();
    w.finish().unwrap();
}

#[test]
fn newer_or_unknown_schemas_are_refused_with_the_file_named() {
    let dir = tempfile::tempdir().unwrap();
    let newer = dir.path().join("newer.mcap");
    let meta = |v: &str| {
        BTreeMap::from([
            ("schema_version".to_string(), v.to_string()),
            ("steps".into(), "0".into()),
        ])
    };
    write_raw(&newer, meta("99"), "dexlfd.v1.Step");
    let e = read_episode(&newer).unwrap_err();
    assert!(
        matches!(e, DatasetError::NewerSchema { found: 99, .. }),
        "{e}"
    );
    assert!(
        e.to_string().contains("newer.mcap") && e.to_string().contains("upgrade"),
        "{e}"
    );

    let other = dir.path().join("other.mcap");
    write_raw(&other, meta("1"), "acme.Step");
    let e = read_episode(&other).unwrap_err();
    assert!(matches!(e, DatasetError::UnknownSchema { .. }), "{e}");
    assert!(e.to_string().contains("acme.Step"), "{e}");

    let garbled = dir.path().join("garbled.mcap");
    write_raw(&garbled, meta("one"), "dexlfd.v1.Step");
    let e = read_episode(&garbled).unwrap_err().to_string();
    assert!(
        e.contains("garbled.mcap") && e.contains("schema_version"),
        "{e}"
    );

    // dataset.json of a newer version.
    let ds = dir.path().join("ds");
    std::fs::create_dir(&ds).unwrap();
    std::fs::write(
        ds.join("dataset.json"),
        r#"{"format":"dexlfd-dataset","schema_version":7,"task":"t","episodes":[]}"#,
    )
    .unwrap();
    let e = DatasetReader::open(&ds).unwrap_err();
    assert!(
        matches!(e, DatasetError::NewerSchema { found: 7, .. }),
        "{e}"
    );
    std::fs::write(
        ds.join("dataset.json"),
        r#"{"format":"something-else","schema_version":1}"#,
    )
    .unwrap();
    let e = DatasetReader::open(&ds).unwrap_err().to_string();
    assert!(e.contains("dataset.json") && e.contains("format"), "{e}");
}

#[test]
fn viewer_channels_and_camera_frames_read_back_as_written() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("e.mcap");
    let steps = 5;
    common::write_episode(&path, steps);
    let frames = read_episode_viz(&path).unwrap();
    assert_eq!(frames.len(), steps as usize + 1);
    for (k, f) in frames.iter().enumerate() {
        let want = common::viz(k as u32);
        // Step 0 carries every transform; later steps only the ones that changed.
        if k == 0 {
            assert_eq!(f.transforms, want.transforms);
        } else {
            assert!(
                f.transforms.iter().all(|t| t.child == "finger"),
                "{:?}",
                f.transforms
            );
        }
        assert_eq!(f.keypoints, want.keypoints);
        assert_eq!(f.achieved_goal, want.achieved_goal);
        assert_eq!(f.desired_goal, want.desired_goal);
        assert_eq!(f.image, want.image, "camera frame of step {k}");
        assert_eq!(f.image.is_some(), k % 2 == 0);
    }
    let jpeg = frames[0].image.as_ref().unwrap();
    assert_eq!(jpeg.format, "jpeg");
    assert_eq!(&jpeg.data[..2], &[0xFF, 0xD8], "a JPEG starts with SOI");
    assert!(
        CameraImage::jpeg(4, 2, &[0; 5]).is_err(),
        "a frame of the wrong size is refused"
    );
}
