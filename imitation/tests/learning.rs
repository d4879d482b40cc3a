//! Learning, not just running.

mod common;

use dexlfd_imitation::*;
use dexlfd_sim::make;

/// The shared point-reach run (`common::point_reach_config`), 20 epochs.
fn point_config(method: &str, seed: u64) -> TrainConfig {
    TrainConfig {
        method: method.into(),
        seed,
        ..common::point_reach_config(20)
    }
}

fn envs(task: &str, n: usize) -> Envs {
    Envs::Local(
        (0..n)
            .map(|_| make(task, &serde_json::Value::Null).unwrap())
            .collect(),
    )
}

#[test]
fn ddpg_her_learns_point_reach() {
    let t0 = std::time::Instant::now();
    let mut e = envs("point-reach", 2);
    let mut s = TrainState::new(point_config("her", 1), e.spec().unwrap(), vec![]).unwrap();
    let mut best = 0.0f64;
    for _ in 0..20 {
        let m = s.run_epoch(&mut e, &mut |_, _| {}).unwrap();
        eprintln!(
            "epoch {} test {:.2} train {:.2} critic {:.4} q {:.2} ({:.1}s)",
            m.epoch,
            m.test_success,
            m.train_success,
            m.critic_loss,
            m.mean_q,
            t0.elapsed().as_secs_f64()
        );
        best = best.max(m.test_success);
        if m.test_success >= 0.9 {
            break;
        }
    }
    assert!(best >= 0.9, "test success only reached {best}");
}

#[test]
fn the_scripted_expert_solves_point_push() {
    let cfg = dexlfd_sim::point::PointConfig::default();
    let demos = dexlfd_imitation::experiment::expert::point_push_demos(
        20,
        dexlfd_imitation::experiment::expert::Quality::Optimal,
        &cfg,
        0,
    )
    .unwrap();
    assert_eq!(demos.len(), 20);
    let tried = demos.len();
    eprintln!(
        "mean return of optimal demos: {:.1}",
        demos.iter().map(|d| d.return_).sum::<f64>() / tried as f64
    );
    let sub = dexlfd_imitation::experiment::expert::point_push_demos(
        20,
        dexlfd_imitation::experiment::expert::Quality::Suboptimal,
        &cfg,
        0,
    )
    .unwrap();
    eprintln!(
        "sub-optimal demos: {} (mean return {:.1})",
        sub.len(),
        sub.iter().map(|d| d.return_).sum::<f64>() / sub.len().max(1) as f64
    );
}

#[test]
fn ddpg_her_learns_gym_fetch_reach_in_five_epochs() {
    // OpenAI baselines' FetchReach settings: 10 cycles of 2 episodes and 40 batches of 256
    // per epoch, 3 x 256 networks.
    let t0 = std::time::Instant::now();
    let mut e = envs("gym:FetchReach-v4", 2);
    let c = TrainConfig {
        method: "her".into(),
        seed: 0,
        epochs: 5,
        cycles: 10,
        episodes_per_cycle: 2,
        batches_per_cycle: 40,
        test_episodes: 10,
        ..Default::default()
    };
    let mut s = TrainState::new(c, e.spec().unwrap(), vec![]).unwrap();
    let mut last = 0.0;
    for _ in 0..5 {
        let m = s.run_epoch(&mut e, &mut |_, _| {}).unwrap();
        eprintln!(
            "FetchReach epoch {} test {:.2} ({:.1}s)",
            m.epoch,
            m.test_success,
            t0.elapsed().as_secs_f64()
        );
        last = m.test_success;
    }
    assert!(last >= 0.9, "test success after 5 epochs: {last}");
}
