//! The teleop study (`make reproduce-teleop`, REPRODUCTION.md) in a reduced version: the same
//! script, every stage it runs without `../shared` (demos from the synthetic hand video
//! through MediaPipe and `record --hindsight-goals`, the demo sets side by side, the four
//! methods, both stage tables) at a size CI finishes in a minute or two. The RL-demo stage is
//! left out here (`RL_DEMO_EPISODES=0`: a policy trained this briefly has no successes to roll
//! out). The study's results are in REPRODUCTION.md, not asserted here.

mod common;

use common::run_study_script;

#[test]
fn the_teleop_study_runs_every_stage() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    std::fs::write(
        dir.join("train.toml"),
        "cycles = 2\nepisodes_per_cycle = 1\nbatches_per_cycle = 2\ntest_episodes = 1\n\
         [ddpg]\nhidden = [16]\nbatch_size = 32\n\
         [ddpgfd]\nexpert_ratio = 0.5\n\
         [goal_gail]\nexpert_ratio = 0.5\ngail_weight = 0.3\ndisc_hidden = [16]\n\
         disc_batches = 2\ndisc_batch_size = 32\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("sweep.toml"),
        "out = \"res/runs\"\ntasks = [\"shadow-block-rotate-z\"]\n\
         methods = [\"her\", \"ddpgfd\", \"goal-gail\", \"goal-sgail\"]\nseeds = [0]\nepochs = 2\n\
         stage_epochs = 1\norder = \"seed\"\ntrain_config = \"train.toml\"\n\
         [task_config]\nshadow-block-rotate-z = '{\"horizon\": 20}'\n\
         [demos]\nteleop = \"res/demos/teleop\"\n",
    )
    .unwrap();
    let (data, sweep, res) = (dir.join("data"), dir.join("sweep.toml"), dir.join("res"));
    let no_video = dir.join("no-real-video.mp4");
    run_study_script(
        "reproduce-teleop.sh",
        &[
            ("DEXLFD_DATA_DIR", data.as_os_str()),
            ("SWEEP", sweep.as_os_str()),
            ("RES", res.as_os_str()),
            ("TASK_CONFIG", r#"{"horizon": 20}"#.as_ref()),
            ("VIDEO_SECS", "6".as_ref()),
            ("REAL_VIDEO", no_video.as_os_str()),
            ("RL_DEMO_EPISODES", "0".as_ref()),
        ],
    );
    let res = dir.join("res");

    // What the video gave, and the teleop set made of its successful episodes.
    let recording = std::fs::read_to_string(res.join("recording.txt")).unwrap();
    assert!(recording.contains("episodes"), "{recording}");
    let index: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(res.join("demos/teleop/dataset.json")).unwrap(),
    )
    .unwrap();
    let episodes = index["episodes"].as_array().unwrap();
    assert!(
        !episodes.is_empty(),
        "the synthetic video gave no demos: {recording}"
    );
    assert!(episodes.iter().all(|e| e["hindsight_goals"] == true));
    let demos = std::fs::read_to_string(res.join("demos_compare.txt")).unwrap();
    assert!(demos.contains("demos/teleop"), "{demos}");

    // All four methods trained on the teleop demos, and both stage tables.
    for m in ["her", "ddpgfd", "goal-gail", "goal-sgail"] {
        let metrics = res.join(format!("runs/shadow-block-rotate-z/{m}-s0/metrics.csv"));
        let rows = std::fs::read_to_string(&metrics).unwrap().lines().count();
        assert_eq!(
            rows,
            3,
            "{m}: a header and 2 epochs in {}",
            metrics.display()
        );
    }
    let vs_her = std::fs::read_to_string(res.join("stages-vs-her.md")).unwrap();
    assert!(vs_her.contains("goal-sgail"), "{vs_her}");
    let vs_gail = std::fs::read_to_string(res.join("stages-vs-goal-gail.md")).unwrap();
    assert!(vs_gail.contains("goal-sgail"), "{vs_gail}");
}
