//! Checkpoints: save -> load -> resume equals an uninterrupted run; a checkpoint of the removed
//! burn engine gets an error that says so.

use dexlfd_imitation::agent::engine::Role;
use dexlfd_imitation::experiment::expert;
use dexlfd_imitation::trainer::run_dir::{load_checkpoint, save_checkpoint};
use dexlfd_imitation::*;
use dexlfd_sim::make;

fn config(method: &str) -> TrainConfig {
    let mut c = TrainConfig {
        method: method.into(),
        seed: 3,
        epochs: 2,
        cycles: 3,
        episodes_per_cycle: 2,
        batches_per_cycle: 5,
        test_episodes: 4,
        ..Default::default()
    };
    c.set_networks(&[32, 32], 32);
    c.tables
        .update(
            "goal_gail",
            |g: &mut dexlfd_imitation::methods::goal_gail::Config| {
                g.disc_hidden = vec![16];
                g.disc_batches = 2;
                g.disc_batch_size = 32;
            },
        )
        .unwrap();
    c
}

fn envs() -> Envs {
    Envs::Local(
        (0..2)
            .map(|_| make("point-push", &serde_json::Value::Null).unwrap())
            .collect(),
    )
}

fn demos() -> Vec<dexlfd_imitation::core::replay::EpisodeData> {
    expert::point_push_demos(4, expert::Quality::Optimal, &Default::default(), 0).unwrap()
}

/// A checkpoint's `state.json` with its configuration changed by `edit`.
fn edit_state(
    dir: &std::path::Path,
    edit: impl FnOnce(&mut serde_json::Map<String, serde_json::Value>),
) {
    let p = dir.join("checkpoint/state.json");
    let mut v: serde_json::Value = serde_json::from_slice(&std::fs::read(&p).unwrap()).unwrap();
    edit(v["config"]["ddpg"].as_object_mut().unwrap());
    std::fs::write(&p, serde_json::to_vec(&v).unwrap()).unwrap();
}

fn error_of(dir: &std::path::Path) -> String {
    match load_checkpoint(dir) {
        Ok(_) => panic!("the checkpoint loaded"),
        Err(e) => e.to_string(),
    }
}

/// Checkpoints of the burn engine (dexlfd up to d918aaa): with `engine = "burn"` in their
/// configuration, or from before that setting with burn's Adam records, they are refused with
/// a message that names the engine and the version; `engine = "fused"` (written by the same
/// versions for fused runs) still loads.
#[test]
fn a_checkpoint_of_the_burn_engine_is_refused_by_name_and_a_fused_one_with_the_old_setting_loads() {
    let mut e = envs();
    let mut state = TrainState::new(config("goal-gail"), e.spec().unwrap(), demos()).unwrap();
    state.run_epoch(&mut e, &mut |_, _| {}).unwrap();
    let dir = tempfile::tempdir().unwrap();
    save_checkpoint(dir.path(), &state).unwrap();
    let ck = dir.path().join("checkpoint");

    edit_state(dir.path(), |d| {
        d.insert("engine".into(), "fused".into());
    });
    assert_eq!(load_checkpoint(dir.path()).unwrap().epoch, 1);

    edit_state(dir.path(), |d| {
        d.insert("engine".into(), "burn".into());
    });
    let err = error_of(dir.path());
    assert!(err.contains("burn") && err.contains("d918aaa"), "{err}");

    edit_state(dir.path(), |d| {
        d.remove("engine");
    });
    for (fused, burn) in [
        ("actor_adam.bin", "actor_opt.bin"),
        ("critic_adam.bin", "critic_opt.bin"),
        ("disc_adam.bin", "disc_opt.bin"),
    ] {
        std::fs::rename(ck.join(fused), ck.join(burn)).unwrap();
    }
    let err = error_of(dir.path());
    assert!(
        err.contains("burn") && err.contains("d918aaa") && err.contains("actor_opt.bin"),
        "{err}"
    );
}

#[test]
fn resuming_from_a_checkpoint_equals_an_uninterrupted_run() {
    for method in ["her", "ddpgfd", "goal-sgail"] {
        let d = if method == "her" { vec![] } else { demos() };
        let mut e = envs();
        let mut straight = TrainState::new(config(method), e.spec().unwrap(), d.clone()).unwrap();
        let a1 = straight.run_epoch(&mut e, &mut |_, _| {}).unwrap();
        let a2 = straight.run_epoch(&mut e, &mut |_, _| {}).unwrap();

        let dir = tempfile::tempdir().unwrap();
        let mut e = envs();
        let mut first = TrainState::new(config(method), e.spec().unwrap(), d).unwrap();
        let b1 = first.run_epoch(&mut e, &mut |_, _| {}).unwrap();
        save_checkpoint(dir.path(), &first).unwrap();
        drop(first);
        let mut resumed = load_checkpoint(dir.path()).unwrap();
        assert_eq!(resumed.epoch, 1);
        let b2 = resumed.run_epoch(&mut e, &mut |_, _| {}).unwrap();
        let strip = |m: &EpochMetrics| m.without_timings();
        assert_eq!(strip(&a1), strip(&b1), "{method:?}: first epoch");
        assert_eq!(
            strip(&a2),
            strip(&b2),
            "{method:?}: the resumed epoch equals the uninterrupted one"
        );
        assert_eq!(
            straight
                .agent
                .layers(Role::Actor)
                .iter()
                .map(|p| &p.weight)
                .collect::<Vec<_>>(),
            resumed
                .agent
                .layers(Role::Actor)
                .iter()
                .map(|p| &p.weight)
                .collect::<Vec<_>>()
        );
    }
}

/// Every epoch's time is split into measured phases: the phases other than the checkpoint
/// add up to no more than the epoch's own wall time, each is there when its work was done
/// (the discriminator's only for the GAIL methods), and the checkpoint written after an
/// epoch is timed into the next epoch's row.
#[test]
fn each_epoch_records_where_its_time_went() {
    for method in ["her", "goal-gail"] {
        let d = if method == "her" { Vec::new() } else { demos() };
        let mut e = envs();
        let mut s = TrainState::new(config(method), e.spec().unwrap(), d).unwrap();
        let m = s.run_epoch(&mut e, &mut |_, _| {}).unwrap();
        let phases: f64 = dexlfd_imitation::core::metrics::PHASES
            .iter()
            .map(|(c, _)| m.phase_secs(c).unwrap())
            .sum();
        assert!(
            m.collect_secs > 0.0 && m.update_secs > 0.0 && m.test_secs > 0.0,
            "{method:?}: {m:?}"
        );
        assert!(
            phases <= m.wall_secs + 1e-9,
            "{method:?}: {phases} of {}",
            m.wall_secs
        );
        assert!(
            phases > 0.5 * m.wall_secs,
            "{method:?}: {phases} of {}",
            m.wall_secs
        );
        assert_eq!(
            m.checkpoint_secs, 0.0,
            "no checkpoint before the first epoch"
        );
        if method == "goal-gail" {
            assert!(m.disc_secs > 0.0 && m.disc_score_secs > 0.0, "{m:?}");
            assert!(m.disc_score_secs < m.update_secs, "{m:?}");
        } else {
            // HER has no per-cycle work beside its updates: only the clock's own cost.
            assert_eq!(m.disc_score_secs, 0.0);
            assert!(m.disc_secs < 0.01 * m.wall_secs, "{m:?}");
        }
        let dir = tempfile::tempdir().unwrap();
        s.checkpoint(dir.path()).unwrap();
        assert!(dir.path().join("checkpoint/state.json").exists());
        let m2 = s.run_epoch(&mut e, &mut |_, _| {}).unwrap();
        assert!(m2.checkpoint_secs > 0.0, "{m2:?}");
        assert_eq!(s.last_checkpoint_secs, 0.0, "taken by the row");
    }
}
