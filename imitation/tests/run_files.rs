//! Run files: the `--config` TOML (one `[ddpg]` table, unknown keys refused with the valid
//! ones named) and `metrics.csv` (typed rows by column name; a bad file names its line).

use dexlfd_imitation::core::metrics::{self, EpochMetrics};
use dexlfd_imitation::trainer::run_dir::parse_train_config;

fn write(dir: &std::path::Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn one_ddpg_table_serves_every_method_and_unknown_keys_are_named() {
    let d = tempfile::tempdir().unwrap();
    let p = write(
        d.path(),
        "ok.toml",
        "method = \"goal-sgail\"\ncycles = 3\n[ddpg]\nhidden = [8]\nbatch_size = 16\n\
         [goal_gail]\ngail_weight = 0.3\n[goal_sgail]\ncapacity_factor = 4\n",
    );
    let c = parse_train_config(&p).unwrap();
    assert_eq!(
        (c.cycles, c.ddpg.hidden.clone(), c.ddpg.batch_size),
        (3, vec![8], 16)
    );
    assert_eq!(
        (
            c.tables
                .get::<dexlfd_imitation::methods::goal_gail::Config>("goal_gail")
                .unwrap()
                .gail_weight,
            c.tables
                .get::<dexlfd_imitation::methods::goal_sgail::Config>("goal_sgail")
                .unwrap()
                .capacity_factor
        ),
        (0.3, 4)
    );
    // Everything not given keeps the thesis's defaults.
    assert!(!c.tables.0.contains_key("ddpgfd"));
    assert_eq!(
        c.tables
            .get::<dexlfd_imitation::methods::ddpgfd::Config>("ddpgfd"),
        Ok(Default::default())
    );

    // The old per-method copies are refused, naming the valid keys.
    let old = write(d.path(), "old.toml", "[her.ddpg]\nhidden = [8]\n");
    let e = parse_train_config(&old).unwrap_err().to_string();
    assert!(
        e.contains("old.toml") && e.contains("`her`") && e.contains("`ddpg`"),
        "{e}"
    );
    let typo = write(d.path(), "typo.toml", "[ddpg]\nbatchsize = 8\n");
    let e = parse_train_config(&typo).unwrap_err().to_string();
    assert!(e.contains("batchsize") && e.contains("batch_size"), "{e}");
}

#[test]
fn metrics_rows_round_trip_by_name_and_bad_files_name_the_line() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("metrics.csv");
    let rows: Vec<EpochMetrics> = (1..=3)
        .map(|i| EpochMetrics {
            epoch: i,
            test_success: i as f64 / 4.0,
            q_filter_pass: 0.5,
            disc_expert_acc: 0.75,
            expert_buffer_size: 50 + i,
            ..Default::default()
        })
        .collect();
    metrics::write(&p, &rows[..2]).unwrap();
    metrics::append(&p, &rows[2]).unwrap();
    assert_eq!(metrics::read(&p).unwrap(), rows);
    let header = std::fs::read_to_string(&p).unwrap();
    assert_eq!(
        header
            .lines()
            .next()
            .unwrap()
            .split(',')
            .collect::<Vec<_>>(),
        metrics::header()
    );
    // An empty run still has a header.
    metrics::write(&p, &[]).unwrap();
    assert!(metrics::read(&p).unwrap().is_empty());

    // Older files without the newer columns read, with those columns at 0.
    let old = write(
        d.path(),
        "old.csv",
        "epoch,test_success,critic_loss\n1,0.5,0.1\n",
    );
    let r = metrics::read(&old).unwrap();
    assert_eq!(
        (r[0].epoch, r[0].test_success, r[0].q_filter_pass),
        (1, 0.5, 0.0)
    );

    // A broken row is an error with the file and the line, not a short history.
    let bad = write(
        d.path(),
        "bad.csv",
        "epoch,test_success\n1,0.5\n2,zero point six\n",
    );
    let e = metrics::read(&bad).unwrap_err().to_string();
    assert!(e.contains("bad.csv") && e.contains("line 3"), "{e}");
    let short = write(d.path(), "short.csv", "epoch,test_success\n1,0.5\n2\n");
    let e = metrics::read(&short).unwrap_err().to_string();
    assert!(e.contains("short.csv") && e.contains("line 3"), "{e}");
    let other = write(d.path(), "other.csv", "a,b\n1,2\n");
    let e = metrics::read(&other).unwrap_err().to_string();
    assert!(e.contains("not a metrics file"), "{e}");
}
