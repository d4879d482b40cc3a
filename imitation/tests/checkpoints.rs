//! Checkpoints: save -> load -> resume equals an uninterrupted run.

use dexlfd_imitation::engine::{EngineKind, Role};
use dexlfd_imitation::run::{load_checkpoint, save_checkpoint};
use dexlfd_imitation::*;
use dexlfd_sim::make;

fn config(method: Builtin, engine: EngineKind) -> TrainConfig {
    let mut c = TrainConfig {
        method: method.name().into(),
        seed: 3,
        epochs: 2,
        cycles: 3,
        episodes_per_cycle: 2,
        batches_per_cycle: 5,
        test_episodes: 4,
        ..Default::default()
    };
    c.set_networks(&[32, 32], 32);
    c.goal_gail.disc_hidden = vec![16];
    c.goal_gail.disc_batches = 2;
    c.goal_gail.disc_batch_size = 32;
    c.ddpg.engine = engine;
    c
}

fn envs() -> Envs {
    Envs::Local(
        (0..2)
            .map(|_| make("point-push", &serde_json::Value::Null).unwrap())
            .collect(),
    )
}

fn demos() -> Vec<dexlfd_imitation::replay::EpisodeData> {
    expert::point_push_demos(4, expert::Quality::Optimal, &Default::default(), 0).unwrap()
}

#[test]
fn resuming_from_a_checkpoint_equals_an_uninterrupted_run_on_the_fused_engine() {
    resume_equals_straight(EngineKind::Fused, false);
}

#[test]
fn resuming_from_a_checkpoint_equals_an_uninterrupted_run_on_the_burn_engine() {
    resume_equals_straight(EngineKind::Burn, false);
}

/// A run from before the engine setting (burn's Adam records, no `engine` in its
/// configuration) resumes on burn, exactly.
#[test]
fn a_checkpoint_from_before_the_engine_setting_resumes_on_burn() {
    resume_equals_straight(EngineKind::Burn, true);
}

fn resume_equals_straight(engine: EngineKind, forget_engine: bool) {
    for method in [Builtin::Her, Builtin::Ddpgfd, Builtin::GoalSgail] {
        let d = if method == Builtin::Her {
            vec![]
        } else {
            demos()
        };
        let mut e = envs();
        let mut straight =
            TrainState::new(config(method, engine), e.spec().unwrap(), d.clone()).unwrap();
        let a1 = straight.run_epoch(&mut e, &mut |_, _| {}).unwrap();
        let a2 = straight.run_epoch(&mut e, &mut |_, _| {}).unwrap();

        let dir = tempfile::tempdir().unwrap();
        let mut e = envs();
        let mut first = TrainState::new(config(method, engine), e.spec().unwrap(), d).unwrap();
        let b1 = first.run_epoch(&mut e, &mut |_, _| {}).unwrap();
        save_checkpoint(dir.path(), &first).unwrap();
        drop(first);
        if forget_engine {
            let p = dir.path().join("checkpoint/state.json");
            let mut v: serde_json::Value =
                serde_json::from_slice(&std::fs::read(&p).unwrap()).unwrap();
            let ddpg = v["config"]["ddpg"].as_object_mut().unwrap();
            assert!(ddpg.remove("engine").is_some());
            std::fs::write(&p, serde_json::to_vec(&v).unwrap()).unwrap();
        }
        let mut resumed = load_checkpoint(dir.path()).unwrap();
        assert_eq!(resumed.epoch, 1);
        assert_eq!(resumed.agent.engine(), engine);
        let b2 = resumed.run_epoch(&mut e, &mut |_, _| {}).unwrap();
        let strip = |m: &EpochMetrics| EpochMetrics {
            wall_secs: 0.0,
            ..m.clone()
        };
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
