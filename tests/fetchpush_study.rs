//! The FetchPush study (`make reproduce-fetchpush`, REPRODUCTION.md) in a reduced version: the
//! same script, every stage of it, at a size CI finishes in a minute or two: scripted demos of
//! both qualities side by side, one seed of the four methods on the coverage demos, both
//! stage tables. The study's results are in REPRODUCTION.md, not asserted here.

mod common;

use common::run_study_script;

#[test]
fn the_fetchpush_study_runs_every_stage() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    std::fs::write(
        dir.join("train.toml"),
        "cycles = 2\nepisodes_per_cycle = 1\nbatches_per_cycle = 2\ntest_episodes = 1\n\
         [ddpg]\nhidden = [16]\nbatch_size = 32\n\
         [goal_gail]\ndisc_hidden = [16]\ndisc_batches = 2\ndisc_batch_size = 32\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("sweep.toml"),
        "out = \"res/runs\"\ntasks = [\"gym:FetchPush-v4\"]\n\
         methods = [\"her\", \"ddpgfd\", \"goal-gail\", \"goal-sgail\"]\nseeds = [0]\nepochs = 2\n\
         stage_epochs = 1\norder = \"seed\"\ntrain_config = \"train.toml\"\n\
         [demos]\ncoverage = \"res/demos/coverage\"\n",
    )
    .unwrap();
    let (sweep, res) = (dir.join("sweep.toml"), dir.join("res"));
    run_study_script(
        "reproduce-fetchpush.sh",
        &[
            ("DEXLFD_DATA_DIR", dir.as_os_str()),
            ("SWEEP", sweep.as_os_str()),
            ("RES", res.as_os_str()),
            ("DEMO_EPISODES", "3".as_ref()),
        ],
    );

    // The demo sets: the coverage set's goals are the nearer ones.
    let demos = std::fs::read_to_string(dir.join("res/demos_compare.txt")).unwrap();
    let mean_distance = |set: &str| -> f64 {
        let row = demos
            .lines()
            .find(|l| l.contains(&format!("demos/{set} |")))
            .unwrap_or_else(|| panic!("no {set} row: {demos}"));
        row.trim_end_matches('|')
            .rsplit('|')
            .next()
            .unwrap()
            .trim()
            .parse()
            .unwrap()
    };
    assert!(
        mean_distance("coverage") < mean_distance("optimal"),
        "{demos}"
    );
    assert!(dir.join("res/demos_compare.png").is_file());

    // Four methods, two epochs each; both stage tables.
    let runs = dir.join("res/runs/gym_FetchPush-v4");
    for r in ["her-s0", "ddpgfd-s0", "goal-gail-s0", "goal-sgail-s0"] {
        let m = std::fs::read_to_string(runs.join(r).join("metrics.csv")).unwrap();
        assert_eq!(m.lines().count(), 3, "{r}: {m}");
    }
    let vs_her = std::fs::read_to_string(dir.join("res/stages-vs-her.md")).unwrap();
    for m in ["| ddpgfd |", "| goal-gail |", "| goal-sgail |"] {
        assert!(vs_her.contains(m), "{m}: {vs_her}");
    }
    let vs_gail = std::fs::read_to_string(dir.join("res/stages-vs-goal-gail.md")).unwrap();
    assert!(vs_gail.contains("over goal-gail"), "{vs_gail}");
    assert!(runs.join("compare/comparison.json").is_file());
    assert!(runs.join("compare-vs-goal-gail/comparison.json").is_file());
}
