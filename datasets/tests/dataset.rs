//! Dataset directories: index updates, validation and repair, curation, corrupt input.

mod common;

use std::path::Path;

use dexlfd_datasets::stats::{self, EpisodeFilter};
use dexlfd_datasets::validate::{repair, validate};
use dexlfd_datasets::*;
use proptest::prelude::*;

fn index() -> DatasetIndex {
    DatasetIndex::new(
        "test-task",
        Dims {
            observation: 6,
            action: 3,
            goal: 3,
        },
        GoalDistance::Euclidean,
        0.04,
        serde_json::json!({"k": 1}),
    )
}

/// A dataset of `n` episodes; episode i succeeds when i is even and has return -(i+1).
fn make_dataset(dir: &Path, n: usize) -> DatasetWriter {
    let robot_src = dir.with_extension("robot");
    std::fs::create_dir_all(robot_src.join("meshes")).unwrap();
    let with_mesh = common::URDF.replace(
        "<link name=\"base\">",
        "<link name=\"base\"><visual><geometry><mesh filename=\"meshes/m.stl\"/></geometry></visual>",
    );
    std::fs::write(robot_src.join("tiny.urdf"), with_mesh).unwrap();
    std::fs::write(robot_src.join("meshes/m.stl"), "solid\nendsolid\n").unwrap();
    let robot = RobotFiles {
        urdf: robot_src.join("tiny.urdf"),
        asset_dirs: vec!["meshes".into()],
        hash: "abc".into(),
    };
    let mut ds = DatasetWriter::create(dir, index(), Some(&robot)).unwrap();
    for i in 0..n {
        write_one(&mut ds, i as u64, i % 2 == 0, -(i as f64 + 1.0));
    }
    ds
}

fn write_one(ds: &mut DatasetWriter, seed: u64, success: bool, ret: f64) {
    let mut h = common::header(seed);
    h.urdf = ds.episode_urdf().unwrap();
    let meta = h.meta.clone();
    let mut w = ds.begin_episode(h).unwrap();
    let n = (-ret) as u32;
    for k in 0..=n {
        let mut s = common::step(k, 6, 3, 3);
        s.success = success && k == n;
        w.write_step(&s, Some(&common::viz(k))).unwrap();
    }
    let summary = w.finish().unwrap();
    ds.commit(&summary, &meta).unwrap();
}

#[test]
fn the_index_tracks_every_finished_episode() {
    let dir = tempfile::tempdir().unwrap();
    let ds_dir = dir.path().join("ds");
    let ds = make_dataset(&ds_dir, 3);
    assert_eq!(ds.index().episodes.len(), 3);
    let r = DatasetReader::open(&ds_dir).unwrap();
    assert_eq!(r.len(), 3);
    assert_eq!(r.index().robot.as_ref().unwrap().urdf, "robot/tiny.urdf");
    assert!(
        ds_dir.join("robot/meshes/m.stl").is_file(),
        "robot assets copied"
    );
    let ep = r.episode(2).unwrap();
    assert_eq!(ep.meta.seed, 2);
    assert_eq!(ep.steps.len(), 4);
    assert_eq!(r.index().episodes[2].file, "episodes/episode_000002.mcap");
    // Random access reads the right file; out of range is a clear error.
    assert!(r
        .episode(3)
        .unwrap_err()
        .to_string()
        .contains("no episode 3"));
    // Episodes of a dataset show the robot with meshes resolved from the episode file.
    let abs = ds_dir.join("robot/meshes/m.stl").canonicalize().unwrap();
    assert!(
        ep.urdf
            .unwrap()
            .contains(&format!("filename=\"file://{}\"", abs.display())),
        "absolute mesh URIs in /robot_description"
    );
    let copy = std::fs::read_to_string(ds_dir.join("robot/tiny.urdf")).unwrap();
    assert!(
        copy.contains("filename=\"meshes/m.stl\""),
        "the dataset's own copy stays relative"
    );
    let report = validate(&ds_dir).unwrap();
    assert!(report.valid, "{report:?}");
    assert_eq!(
        (report.episodes, report.finished, report.partial),
        (3, 3, 0)
    );
}

#[test]
fn appending_checks_task_and_dimensions() {
    let dir = tempfile::tempdir().unwrap();
    let ds_dir = dir.path().join("ds");
    drop(make_dataset(&ds_dir, 2));
    let mut ds = DatasetWriter::append(&ds_dir, "test-task", index().dims).unwrap();
    write_one(&mut ds, 9, true, -2.0);
    assert_eq!(DatasetReader::open(&ds_dir).unwrap().len(), 3);
    let e = DatasetWriter::append(&ds_dir, "other-task", index().dims)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("other-task") && e.contains("test-task"), "{e}");
    let e = DatasetWriter::create(&ds_dir, index(), None)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("already exists"), "{e}");
}

#[test]
fn validate_reports_and_repair_fixes_what_a_crash_leaves() {
    let dir = tempfile::tempdir().unwrap();
    let ds_dir = dir.path().join("ds");
    let mut ds = make_dataset(&ds_dir, 3);
    // A crash mid-episode: an episode writer dropped without finish().
    let mut w = ds.begin_episode(common::header(42)).unwrap();
    w.write_step(&common::step(0, 6, 3, 3), None).unwrap();
    drop(w);
    // A crash between the rename and the index update: a finished file not in dataset.json.
    let unindexed = ds_dir.join("episodes/episode_000010.mcap");
    common::write_episode(&unindexed, 2);
    // A truncated finished file, and an index entry whose file was deleted.
    let bytes = std::fs::read(ds_dir.join("episodes/episode_000001.mcap")).unwrap();
    std::fs::write(
        ds_dir.join("episodes/episode_000001.mcap"),
        &bytes[..bytes.len() / 2],
    )
    .unwrap();
    std::fs::remove_file(ds_dir.join("episodes/episode_000002.mcap")).unwrap();

    let r = validate(&ds_dir).unwrap();
    assert!(!r.valid);
    assert_eq!((r.episodes, r.finished, r.partial), (3, 2, 1), "{r:?}");
    let kinds: Vec<(&str, &str)> = r
        .problems
        .iter()
        .map(|p| (p.kind.as_str(), p.file.as_str()))
        .collect();
    assert!(
        kinds.contains(&("partial", "episodes/episode_000003.mcap.partial")),
        "{kinds:?}"
    );
    assert!(
        kinds.contains(&("corrupt", "episodes/episode_000001.mcap")),
        "{kinds:?}"
    );
    assert!(
        kinds.contains(&("missing", "episodes/episode_000002.mcap")),
        "{kinds:?}"
    );
    assert!(
        kinds.contains(&("unindexed", "episodes/episode_000010.mcap")),
        "{kinds:?}"
    );
    assert!(
        DatasetReader::open(&ds_dir).is_err(),
        "the reader refuses an inconsistent dataset"
    );

    let fix = repair(&ds_dir).unwrap();
    assert_eq!(fix.added, vec!["episodes/episode_000010.mcap"]);
    assert_eq!(fix.dropped.len(), 2, "{fix:?}");
    assert_eq!(
        fix.quarantined.len(),
        2,
        "partial and corrupt files are moved, not deleted: {fix:?}"
    );
    assert!(ds_dir
        .join("quarantine/episode_000003.mcap.partial")
        .is_file());
    assert!(ds_dir.join("quarantine/episode_000001.mcap").is_file());
    let r = validate(&ds_dir).unwrap();
    assert!(r.valid, "{r:?}");
    let reader = DatasetReader::open(&ds_dir).unwrap();
    assert_eq!(reader.len(), 2);
    assert_eq!(
        reader.episode(0).unwrap().meta.seed,
        0,
        "finished data untouched"
    );
}

#[test]
fn repair_rebuilds_a_lost_index_from_the_episodes() {
    let dir = tempfile::tempdir().unwrap();
    let ds_dir = dir.path().join("ds");
    drop(make_dataset(&ds_dir, 2));
    std::fs::remove_file(ds_dir.join("dataset.json")).unwrap();
    let e = DatasetReader::open(&ds_dir).unwrap_err().to_string();
    assert!(e.contains("no dataset.json"), "{e}");
    assert!(!validate(&ds_dir).unwrap().valid);
    let fix = repair(&ds_dir).unwrap();
    assert!(fix.rebuilt_index);
    let r = DatasetReader::open(&ds_dir).unwrap();
    assert_eq!(
        (r.len(), r.index().task.as_str(), r.index().dims.observation),
        (2, "test-task", 6)
    );
}

#[test]
fn info_stats_filter_and_merge() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a");
    drop(make_dataset(&a, 4));
    let r = DatasetReader::open(&a).unwrap();
    let i = stats::info(r.index());
    assert_eq!((i.episodes, i.success_rate, i.mean_return), (4, 0.5, -2.5));
    let s = stats::stats(&r, 4).unwrap();
    assert_eq!(s.episodes, 4);
    assert_eq!((s.min_steps, s.max_steps), (1, 4));
    // d(g_init, g_o): achieved goal at the reset (0, 0.5, 1.0) vs desired (0, 1, 2).
    let d = (0.25f64 + 1.0).sqrt();
    assert!(
        s.goal_distances.iter().all(|x| (x - d).abs() < 1e-12),
        "{:?}",
        s.goal_distances
    );
    assert_eq!(s.goal_distance_histogram.counts.iter().sum::<usize>(), 4);
    assert!(s.goal_distance_histogram.to_text(20).contains('#'));

    let ok = dir.path().join("ok");
    let kept = stats::filter(
        &a,
        &ok,
        &EpisodeFilter {
            success: Some(true),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(kept, 2);
    let ok_r = DatasetReader::open(&ok).unwrap();
    assert!(ok_r.index().episodes.iter().all(|e| e.success));
    assert!(
        validate(&ok).unwrap().valid,
        "filtered copies keep their checksums"
    );
    assert!(ok.join("robot/tiny.urdf").is_file());

    let b = dir.path().join("b");
    drop(make_dataset(&b, 1));
    let m = dir.path().join("merged");
    assert_eq!(stats::merge(&[&a, &b], &m).unwrap(), 5);
    let mr = DatasetReader::open(&m).unwrap();
    assert_eq!(mr.len(), 5);
    assert_eq!(
        mr.episode(4).unwrap().meta.seed,
        0,
        "b's episode comes last"
    );

    let bad = dir.path().join("bad");
    std::fs::create_dir(&bad).unwrap();
    let mut other = index();
    other.task = "other".into();
    DatasetWriter::create(&bad, other, None).unwrap();
    let e = stats::merge(&[&a, &bad], &dir.path().join("m2"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("other") && e.contains("test-task"), "{e}");
}

#[test]
fn corrupt_files_give_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.mcap");
    common::write_episode(&good, 4);
    let bytes = std::fs::read(&good).unwrap();
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("truncated.mcap", bytes[..bytes.len() - 40].to_vec()),
        ("half.mcap", bytes[..bytes.len() / 2].to_vec()),
        ("magic.mcap", [b"NOTMCAP!".as_slice(), &bytes[8..]].concat()),
        ("empty.mcap", vec![]),
        (
            "text.mcap",
            b"hello world, not an mcap file at all".to_vec(),
        ),
    ];
    for (name, data) in cases {
        let p = dir.path().join(name);
        std::fs::write(&p, data).unwrap();
        let e = read_episode(&p).unwrap_err().to_string();
        assert!(e.contains(name), "{name}: {e}");
    }
    let e = read_episode(&dir.path().join("absent.mcap"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("absent.mcap"), "{e}");
    let e = DatasetReader::open(dir.path()).unwrap_err().to_string();
    assert!(e.contains("no dataset.json"), "{e}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, .. ProptestConfig::default() })]

    /// A stable-toolchain stand-in for the cargo-fuzz target (fuzz/): flipped bytes and
    /// truncations of a valid episode never panic the reader.
    #[test]
    fn mutated_episodes_never_panic_the_reader(flips in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 0..8), cut in prop::option::of(any::<prop::sample::Index>())) {
        let mut bytes = GOOD.with(|g| g.clone());
        for (i, b) in &flips {
            let k = i.index(bytes.len());
            bytes[k] ^= b | 1;
        }
        if let Some(c) = cut {
            bytes.truncate(c.index(bytes.len()));
        }
        let _ = episode::parse_episode(&bytes, Path::new("fuzz.mcap"));
    }
}

thread_local! {
    static GOOD: Vec<u8> = {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("e.mcap");
        common::write_episode(&p, 6);
        std::fs::read(&p).unwrap()
    };
}
