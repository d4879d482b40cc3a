//! The point-push demo qualities of the point-push study (REPRODUCTION.md): coverage demos
//! keep to the easy goals, teleop demos are far worse by return, and a bad task config is an
//! error rather than an empty list.

mod common;

use dexlfd_imitation::experiment::expert::{self, easy_distance, Quality};
use dexlfd_sim::point::{PointConfig, PointEnv, PointTask};

/// The study's task (`experiments/point-push/rl-demos.toml`).
fn task() -> PointConfig {
    common::study_task()
}

fn mean_return(d: &[dexlfd_imitation::core::replay::EpisodeData]) -> f64 {
    d.iter().map(|e| e.return_).sum::<f64>() / d.len() as f64
}

fn initial_goal_distance(e: &dexlfd_imitation::core::replay::EpisodeData) -> f64 {
    let (gi, go) = e.goal_pair();
    ((gi[0] - go[0]).powi(2) + (gi[1] - go[1]).powi(2)).sqrt()
}

#[test]
fn coverage_and_teleop_demos_keep_to_the_easy_goals_and_teleop_is_4_to_5x_worse() {
    let seed = 1_000_000;
    let opt = expert::point_push_demos(50, Quality::Optimal, &task(), seed).unwrap();
    let cov = expert::point_push_demos(50, Quality::Coverage, &task(), seed).unwrap();
    let tel = expert::point_push_demos(50, Quality::Teleop, &task(), seed).unwrap();
    eprintln!("demos: {} {} {}", opt.len(), cov.len(), tel.len());
    assert_eq!((opt.len(), cov.len(), tel.len()), (50, 50, 50));
    let mut env = PointEnv::new(PointTask::Push, task()).unwrap();
    let easy = easy_distance(&mut env, seed).unwrap();
    let far = |d: &[dexlfd_imitation::core::replay::EpisodeData]| {
        d.iter().map(initial_goal_distance).fold(0.0, f64::max)
    };
    let (ro, rc, rt) = (mean_return(&opt), mean_return(&cov), mean_return(&tel));
    eprintln!(
        "easy distance {easy:.3}; farthest goal: optimal {:.3}, coverage {:.3}, teleop {:.3}; \
         mean return: optimal {ro:.1}, coverage {rc:.1}, teleop {rt:.1} ({:.1}x optimal)",
        far(&opt),
        far(&cov),
        far(&tel),
        rt / ro
    );
    assert!(far(&cov) <= easy + 1e-12 && far(&tel) <= easy + 1e-12);
    assert!(
        far(&opt) > 2.0 * easy,
        "optimal demos cover the whole goal range"
    );
    assert!(rc > ro, "easy goals take fewer steps");
    assert!(
        (4.0..=5.0).contains(&(rt / ro)),
        "teleop {rt:.1} vs optimal {ro:.1}"
    );
}

#[test]
fn a_bad_task_config_is_an_error_not_an_empty_list() {
    let bad = PointConfig {
        threshold: 2.0,
        ..task()
    };
    let e = expert::point_push_episodes(5, Quality::Optimal, &bad, 0).unwrap_err();
    assert!(e.to_string().contains("threshold"), "{e}");
}
