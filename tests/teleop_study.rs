//! The teleop study (`make reproduce-teleop`, REPRODUCTION.md) in a reduced version: the same
//! script, every stage it runs without `../shared` (demos from the synthetic hand video
//! through MediaPipe and `record --hindsight-goals`; RL demos from a HER policy trained for
//! one epoch and rolled out; the two demo sets side by side; the four methods on both sets;
//! the stage tables against HER and against Goal-GAIL on each set) at a size CI finishes in a
//! minute or two. Its targets are within 0.05 rad of the settled block and its threshold is
//! 0.5 rad (the study's variant: pi/4 and 0.1), so that a policy trained this briefly still
//! has successful episodes to roll out.
//! The study's results are in REPRODUCTION.md, not asserted here.

mod common;

use common::run_study_script;

#[test]
fn the_teleop_study_runs_every_stage() {
    const TASK: &str =
        r#"{"horizon": 20, "relative_target_max_rad": 0.05, "rotation_threshold_rad": 0.5}"#;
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
         [task_config]\nshadow-block-rotate-z = '{TASK}'\n\
         [demos]\nteleop = \"res/demos/teleop\"\nrl = \"res/demos/rl\"\n"
            .replace("{TASK}", TASK),
    )
    .unwrap();
    let (data, sweep, res) = (dir.join("data"), dir.join("sweep.toml"), dir.join("res"));
    let no_video = dir.join("no-real-video.mp4");
    let train = dir.join("train.toml");
    run_study_script(
        "reproduce-teleop.sh",
        &[
            ("DEXLFD_DATA_DIR", data.as_os_str()),
            ("SWEEP", sweep.as_os_str()),
            ("RES", res.as_os_str()),
            ("TASK_CONFIG", TASK.as_ref()),
            ("TRAIN_CONFIG", train.as_os_str()),
            ("VIDEO_SECS", "6".as_ref()),
            ("REAL_VIDEO", no_video.as_os_str()),
            ("RL_DEMO_EPOCHS", "1".as_ref()),
            ("RL_DEMO_EPISODES", "2".as_ref()),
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
    // The RL demos: the HER policy's successful rollouts, and both sets side by side.
    let rl: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(res.join("demos/rl/dataset.json")).unwrap())
            .unwrap();
    assert_eq!(rl["episodes"].as_array().unwrap().len(), 2, "{rl}");
    assert!(res.join("rl-demo-policy/policy.json").is_file());
    let demos = std::fs::read_to_string(res.join("demos_compare.txt")).unwrap();
    assert!(demos.contains("demos/teleop"), "{demos}");
    assert!(demos.contains("demos/rl"), "{demos}");
    assert!(res.join("demos_compare.png").is_file());

    // HER, and the three LfD methods on each demo set.
    let mut labels = vec!["her".to_string()];
    for m in ["ddpgfd", "goal-gail", "goal-sgail"] {
        for set in ["teleop", "rl"] {
            labels.push(format!("{m}-{set}"));
        }
    }
    for label in &labels {
        let metrics = res.join(format!("runs/shadow-block-rotate-z/{label}-s0/metrics.csv"));
        let rows = std::fs::read_to_string(&metrics).unwrap().lines().count();
        assert_eq!(
            rows,
            3,
            "{label}: a header and 2 epochs in {}",
            metrics.display()
        );
    }
    // The stage tables: every LfD run against HER, and Goal-SGAIL against Goal-GAIL on each
    // set.
    let vs_her = std::fs::read_to_string(res.join("stages-vs-her.md")).unwrap();
    for label in &labels[1..] {
        assert!(vs_her.contains(label.as_str()), "{label} missing: {vs_her}");
    }
    let vs_gail = std::fs::read_to_string(res.join("stages-vs-goal-gail.md")).unwrap();
    for set in ["teleop", "rl"] {
        assert!(
            vs_gail.contains(&format!("goal-sgail-{set}")),
            "goal-sgail-{set} missing: {vs_gail}"
        );
        assert!(res
            .join(format!(
                "runs/shadow-block-rotate-z/compare-vs-goal-gail-{set}/stages.md"
            ))
            .is_file());
    }
}

/// Goal-SGAIL's "far" rule on the study's task: C_comb defaults to a sixth of the targets'
/// range, which on the variant (targets within +-pi/4 of the settled block) is pi/12 = 0.26
/// rad instead of the full circle's 1.05 (with which re_far was 0 in every epoch of the
/// committed study), and within 3 short epochs successful episodes of the agent are added to
/// R_E as far from every episode in it. (Measured here: 2 far of 2 successes; the same run with
/// C_comb 1.047 added 1 as far and rejected 1, so the C_comb check is what tells the two apart.)
#[test]
fn goal_sgails_far_rule_fires_on_the_study_task() {
    use common::{dexlfd_in, ok};
    const TASK: &str =
        r#"{"horizon": 99, "position_gain": 0.02, "relative_target_max_rad": 0.785}"#;
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    ok(dexlfd_in(
        d,
        &["lmc", "synth", "--out", "frames.jsonl", "--seconds", "16"],
    ));
    ok(dexlfd_in(
        d,
        &[
            "record",
            "--lmc-log",
            "frames.jsonl",
            "--task",
            "shadow-block-rotate-z",
            "--task-config",
            TASK,
            "--hindsight-goals",
            "--out",
            "demos",
        ],
    ));
    std::fs::write(
        d.join("train.toml"),
        "cycles = 6\nepisodes_per_cycle = 2\nbatches_per_cycle = 4\ntest_episodes = 1\n\
         [ddpg]\nhidden = [32]\nbatch_size = 64\n\
         [goal_gail]\nexpert_ratio = 0.5\ngail_weight = 0.3\ndisc_hidden = [32]\n\
         disc_batch_size = 64\ndisc_batches_per_episode = 1.0\n",
    )
    .unwrap();
    ok(dexlfd_in(
        d,
        &[
            "train",
            "--task",
            "shadow-block-rotate-z",
            "--task-config",
            TASK,
            "--method",
            "goal-sgail",
            "--demos",
            "demos",
            "--config",
            "train.toml",
            "--epochs",
            "3",
            "--seed",
            "0",
            "--out",
            "run",
        ],
    ));
    let text = std::fs::read_to_string(d.join("run/metrics.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| {
            l.split(',')
                .map(|v| v.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    assert_eq!(rows.len(), 3);
    let far: f64 = rows.iter().map(|r| r[col("re_far")]).sum();
    let decided: f64 = rows
        .iter()
        .map(|r| r[col("re_far")] + r[col("re_better")] + r[col("re_rejected")])
        .sum();
    eprintln!("R_E over 3 epochs: {far} far of {decided} successful episodes considered");
    assert!(far > 0.0, "re_far is 0 in every epoch:\n{text}");
    // The discriminator trained at the data rate: one batch per episode, 12 per epoch.
    assert!(
        rows.iter().all(|r| r[col("disc_batches")] == 12.0),
        "{text}"
    );
    let state = std::fs::read_to_string(d.join("run/checkpoint/r_e.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&state).unwrap();
    let c = v["c_comb"].as_f64().unwrap();
    assert!((c - 2.0 * 0.785 / 6.0).abs() < 1e-9, "C_comb {c}");
}

/// The study on the thesis's own task (`make reproduce-teleop-thesis`) in a reduced version:
/// the same script and its own sweep and train files, shrunk (one seed, 2 epochs of 2 cycles,
/// nets of 16), on `shadow-block-thesis` with a 20-step horizon and a 2.8 rad threshold so
/// that a policy trained for one short epoch succeeds now and then. Every stage runs: the
/// operator's policy, the goal-directed operator set (perfect camera), the RL set, the sets side
/// by side, all five sweeps and both stage tables, the discriminator at both rates, and the
/// operator seen through MediaPipe.
#[test]
fn the_thesis_task_study_runs_every_stage() {
    const TASK: &str = r#"{"horizon": 20, "rotation_threshold_rad": 2.8}"#;
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let sweeps = dir.join("sweeps");
    std::fs::create_dir(&sweeps).unwrap();
    let checkout = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let shrink = [
        ("\"../../results/teleop/thesis/", "\"../res/"),
        ("seeds = [0, 1, 2, 3, 4]", "seeds = [0]"),
        ("seeds = [0, 1, 2]", "seeds = [0]"),
        ("epochs = 15", "epochs = 2"),
        ("stage_epochs = 5", "stage_epochs = 1"),
        ("cycles = 50", "cycles = 2"),
        ("episodes_per_cycle = 2", "episodes_per_cycle = 1"),
        ("batches_per_cycle = 40", "batches_per_cycle = 2"),
        ("test_episodes = 30", "test_episodes = 2"),
        ("hidden = [256, 256, 256]", "hidden = [16]"),
        ("batch_size = 256", "batch_size = 32"),
        ("disc_batch_size = 512", "disc_batch_size = 32"),
    ];
    let mut files = 0;
    for entry in std::fs::read_dir(checkout.join("experiments/teleop-thesis")).unwrap() {
        let path = entry.unwrap().path();
        let mut text = std::fs::read_to_string(&path).unwrap();
        for (from, to) in shrink {
            text = text.replace(from, to);
        }
        let name = path.file_name().unwrap().to_str().unwrap();
        if name.starts_with("sweep") {
            assert!(text.contains("\"../res/runs\""), "{name}: {text}");
            text += &format!("\n[task_config]\nshadow-block-thesis = '{TASK}'\n");
        }
        std::fs::write(sweeps.join(name), text).unwrap();
        files += 1;
    }
    assert_eq!(files, 9, "the study's sweep and train files");
    let res = dir.join("res");
    let no_video = dir.join("no-real-video.mp4");
    let train = sweeps.join("train.toml");
    let out = run_study_script(
        "reproduce-teleop-thesis.sh",
        &[
            ("SWEEPS", sweeps.as_os_str()),
            ("RES", res.as_os_str()),
            ("TASK_CONFIG", TASK.as_ref()),
            ("OPERATOR_TRAIN", train.as_os_str()),
            ("OPERATOR_EPOCHS", "1".as_ref()),
            ("OPERATOR_EPISODES", "6".as_ref()),
            ("OPERATOR_MP_EPISODES", "1".as_ref()),
            ("RL_DEMO_EPISODES", "2".as_ref()),
            ("D_RATE_EPOCHS", "1".as_ref()),
            ("REAL_VIDEO", no_video.as_os_str()),
        ],
    );
    assert!(out.contains("thesis-task teleop study: done"), "{out}");

    // The operator set: goal-directed (the env's own targets, no hindsight), named for it.
    let json = |p: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(res.join(p)).unwrap()).unwrap()
    };
    let operator = json("demos/operator/dataset.json");
    let episodes = operator["episodes"].as_array().unwrap();
    assert!(!episodes.is_empty(), "no operator demos: {operator}");
    assert!(
        episodes.iter().all(|e| e["hindsight_goals"] != true),
        "{operator}"
    );
    let recording = std::fs::read_to_string(res.join("recording-operator.txt")).unwrap();
    assert!(recording.contains("episodes"), "{recording}");
    assert_eq!(
        json("demos/rl/dataset.json")["episodes"]
            .as_array()
            .unwrap()
            .len(),
        2
    );
    let demos = std::fs::read_to_string(res.join("demos_compare.txt")).unwrap();
    assert!(
        demos.contains("demos/operator") && demos.contains("demos/rl"),
        "{demos}"
    );

    // Every sweep's runs, two epochs each, and both stage tables.
    let labels = [
        "her",
        "goal-gail",
        "goal-sgail",
        "ddpgfd",
        "goal-gail-gail-weight-0",
        "goal-gail-expert-ratio-0",
        "goal-gail-rl",
        "goal-sgail-rl",
    ];
    for label in labels {
        let metrics = res.join(format!("runs/shadow-block-thesis/{label}-s0/metrics.csv"));
        let text = std::fs::read_to_string(&metrics)
            .unwrap_or_else(|e| panic!("{}: {e}", metrics.display()));
        assert_eq!(text.lines().count(), 3, "{label}: a header and 2 epochs");
    }
    let vs_her = std::fs::read_to_string(res.join("stages-vs-her.md")).unwrap();
    for label in &labels[1..] {
        assert!(vs_her.contains(label), "{label} missing: {vs_her}");
    }
    assert!(vs_her.contains("detectable"), "{vs_her}");
    assert!(res.join("stages-vs-goal-gail.md").is_file());

    // The discriminator at both rates: one batch per collected episode (2 an epoch here), and
    // 40 a cycle (80).
    for (rate, batches) in [("per-episode", 2.0), ("40-per-cycle", 80.0)] {
        let text = std::fs::read_to_string(res.join(format!("d-rate/operator-{rate}/metrics.csv")))
            .unwrap();
        let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
        let col = header.iter().position(|h| *h == "disc_batches").unwrap();
        let rows: Vec<&str> = text.lines().skip(1).collect();
        assert_eq!(rows.len(), 1, "{rate}: {text}");
        let b: f64 = rows[0].split(',').nth(col).unwrap().parse().unwrap();
        assert_eq!(b, batches, "{rate}: {text}");
    }
    // The operator through MediaPipe: recorded with its failures kept.
    assert!(res.join("demos/operator-mediapipe/dataset.json").is_file());
    assert!(res.join("recording-operator-mediapipe.txt").is_file());
}
