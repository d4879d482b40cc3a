//! Learning from demonstration, under the thesis's settings, does what the point-push study
//! (REPRODUCTION.md, "point-push") found, on seeds the study did not use (5, 6, 7; the study
//! ran 0-4).
//!
//! The task, the demos and the settings are the study's: point-push with the magnetic gripper
//! (`{"grip": true, "threshold": 0.1, "horizon": 50, "goal_range": 0.6}`), 50 scripted demos
//! (seed 1000000) of the optimal and the teleop-like quality, `experiments/point-push/
//! train.toml` (GAIL weight 0.1, expert ratio 0.3, 40 discriminator batches of 512 per cycle
//! with the gradient penalty, 3 x 64 networks) and `train-teleop.toml` (GAIL weight 0.3,
//! expert ratio 0.5) for the teleop-like demos. Each run is as long as its claims need (24 or
//! 36 of the study's 48 epochs: its stages 1-3, where it separates the methods). The claims,
//! their margins and the study's values (mean over seeds 0-4) are in `CLAIMS`; a margin is
//! about three standard errors of a 3-seed mean below the study's value (the study's per-seed
//! std: 0.05-0.09).

mod common;

use std::sync::Mutex;

use dexlfd_imitation::core::replay::EpisodeData;
use dexlfd_imitation::experiment::expert;
use dexlfd_imitation::*;
use dexlfd_sim::make;
use dexlfd_sim::point::PointConfig;

const SEEDS: [u64; 3] = [5, 6, 7];

fn task() -> PointConfig {
    common::study_task()
}

/// A method and the demos it learns from.
type Setup = (&'static str, Demos);

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Demos {
    None,
    Optimal,
    Teleop,
}

/// Test-success curve of one run of `epochs` epochs.
fn run(
    method: &str,
    demos: Demos,
    seed: u64,
    epochs: usize,
    sets: &[Vec<EpisodeData>; 2],
) -> Vec<f64> {
    let cfg = serde_json::to_value(task()).unwrap();
    let mut envs = Envs::Local(vec![make("point-push", &cfg).unwrap()]);
    let (mut c, d) = match demos {
        Demos::None => (common::study_config("train.toml"), Vec::new()),
        Demos::Optimal => (common::study_config("train.toml"), sets[0].clone()),
        Demos::Teleop => (common::study_config("train-teleop.toml"), sets[1].clone()),
    };
    c.method = method.into();
    c.seed = seed;
    c.epochs = epochs;
    let mut s = TrainState::new(c, envs.spec().unwrap(), d).unwrap();
    (0..epochs)
        .map(|_| s.run_epoch(&mut envs, &mut |_, _| {}).unwrap().test_success)
        .collect()
}

/// A claim: `method` (with `demos`) minus `baseline` (with `base_demos`), test success
/// averaged over `epochs` (1-based, inclusive) and the three seeds, is above `margin`.
struct Claim {
    what: &'static str,
    method: Setup,
    baseline: Setup,
    epochs: (usize, usize),
    /// The study's mean over seeds 0-4 for the same epochs, for the message.
    study: f64,
    margin: f64,
}

const CLAIMS: [Claim; 4] = [
    Claim {
        what: "DDPGfD+HER learns far faster than HER from optimal demos (stages 1-2)",
        method: ("ddpgfd", Demos::Optimal),
        baseline: ("her", Demos::None),
        epochs: (1, 24),
        study: 0.484,
        margin: 0.3,
    },
    Claim {
        what: "Goal-SGAIL beats HER in stage 2 with optimal demos",
        method: ("goal-sgail", Demos::Optimal),
        baseline: ("her", Demos::None),
        epochs: (13, 24),
        study: 0.239,
        margin: 0.08,
    },
    Claim {
        what: "Goal-SGAIL beats HER in stage 2 with teleop-like demos",
        method: ("goal-sgail", Demos::Teleop),
        baseline: ("her", Demos::None),
        epochs: (13, 24),
        study: 0.224,
        margin: 0.1,
    },
    Claim {
        what: "Goal-SGAIL beats Goal-GAIL in stage 3 with teleop-like demos (thesis Table 4.3)",
        method: ("goal-sgail", Demos::Teleop),
        baseline: ("goal-gail", Demos::Teleop),
        epochs: (25, 36),
        study: 0.172,
        margin: 0.07,
    },
];

#[test]
fn each_lfd_claim_of_the_point_push_study_holds_on_new_seeds() {
    let sets = [
        expert::point_push_demos(50, expert::Quality::Optimal, &task(), 1_000_000).unwrap(),
        expert::point_push_demos(50, expert::Quality::Teleop, &task(), 1_000_000).unwrap(),
    ];
    assert!(sets.iter().all(|s| s.len() == 50));
    let mut configs: Vec<Setup> = Vec::new();
    for c in &CLAIMS {
        for m in [c.method, c.baseline] {
            if !configs.contains(&m) {
                configs.push(m);
            }
        }
    }
    // Each configuration runs as long as the claims on it need.
    let epochs = |m: Setup| {
        CLAIMS
            .iter()
            .filter(|c| c.method == m || c.baseline == m)
            .map(|c| c.epochs.1)
            .max()
            .unwrap_or(0)
    };
    let jobs: Mutex<Vec<(Setup, u64)>> = Mutex::new(
        configs
            .iter()
            .flat_map(|&m| SEEDS.map(|s| (m, s)))
            .collect(),
    );
    let results: Mutex<Vec<(Setup, u64, Vec<f64>)>> = Mutex::new(Vec::new());
    // Two runs at a time (one thread each).
    std::thread::scope(|scope| {
        for _ in 0..2 {
            scope.spawn(|| loop {
                let Some((m, s)) = jobs.lock().unwrap().pop() else {
                    break;
                };
                let curve = run(m.0, m.1, s, epochs(m), &sets);
                results.lock().unwrap().push((m, s, curve));
            });
        }
    });
    let results = results.into_inner().unwrap();
    let mean_over = |m: Setup, (a, b): (usize, usize)| -> Vec<(u64, f64)> {
        let mut v: Vec<(u64, f64)> = results
            .iter()
            .filter(|r| r.0 == m)
            .map(|r| (r.1, r.2[a - 1..b].iter().sum::<f64>() / (b + 1 - a) as f64))
            .collect();
        v.sort_by_key(|x| x.0);
        v
    };
    let mut failed = Vec::new();
    for c in &CLAIMS {
        let m = mean_over(c.method, c.epochs);
        let b = mean_over(c.baseline, c.epochs);
        let per_seed: Vec<f64> = m.iter().zip(&b).map(|(x, y)| x.1 - y.1).collect();
        let diff = per_seed.iter().sum::<f64>() / per_seed.len() as f64;
        let line = format!(
            "{}: {diff:+.3} (seeds {per_seed:+.2?}; study {:+.3}; needs > {:+.3})",
            c.what, c.study, c.margin
        );
        eprintln!("{line}");
        if diff <= c.margin {
            failed.push(line);
        }
    }
    assert!(
        failed.is_empty(),
        "claims that did not hold:\n{}",
        failed.join("\n")
    );
}
