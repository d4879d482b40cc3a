//! A scripted expert for `point-push`, so that learning from demonstration can be tested
//! without a trained agent: it moves behind the puck (on the far side from the goal), then
//! pushes it to the goal. The `optimal` variant takes the direct route; the `suboptimal` one
//! pushes only half the time and wanders otherwise (the thesis's "sub-optimal demos").

use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use dexlfd_sim::point::{PointConfig, PointEnv, PointTask};
use dexlfd_sim::GoalEnv;

use crate::replay::EpisodeData;

/// How good the scripted demonstrations are.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Quality {
    Optimal,
    Suboptimal,
}

fn norm(v: [f64; 2]) -> f64 {
    (v[0] * v[0] + v[1] * v[1]).sqrt()
}

/// The expert's action for a point-push observation `[point, puck, puck - point, last action]`
/// and goal, with the task's step size and contact distance.
pub fn point_push_action(obs: &[f64], goal: &[f64], cfg: &PointConfig) -> [f64; 2] {
    let (p, puck) = ([obs[0], obs[1]], [obs[2], obs[3]]);
    if cfg.grip {
        // Reach the puck, then carry it: both moves straight, slowing down at the target.
        let rel = [puck[0] - p[0], puck[1] - p[1]];
        let carrying = norm(rel) < cfg.contact_distance;
        let to = if carrying {
            [goal[0] - puck[0], goal[1] - puck[1]]
        } else {
            rel
        };
        let d = norm(to);
        if d < 1e-9 {
            return [0.0, 0.0];
        }
        let speed = (d / cfg.step_size).min(1.0);
        return [to[0] / d * speed, to[1] / d * speed];
    }
    let to_goal = [goal[0] - puck[0], goal[1] - puck[1]];
    let dg = norm(to_goal);
    if dg < 0.3 * cfg.threshold {
        return [0.0, 0.0];
    }
    let dir = [to_goal[0] / dg, to_goal[1] / dg];
    // Where to stand: behind the puck on the line to the goal, a little inside contact.
    let behind = [
        puck[0] - dir[0] * 0.9 * cfg.contact_distance,
        puck[1] - dir[1] * 0.9 * cfg.contact_distance,
    ];
    let to_behind = [behind[0] - p[0], behind[1] - p[1]];
    let rel = [p[0] - puck[0], p[1] - puck[1]];
    // Behind the puck (on the far side from the goal) and close: push.
    let along = rel[0] * dir[0] + rel[1] * dir[1];
    let across = (rel[0] * dir[1] - rel[1] * dir[0]).abs();
    let target = if along < 0.0
        && across < 0.3 * cfg.contact_distance
        && norm(to_behind) < 0.5 * cfg.contact_distance
    {
        // Push: aim at the goal, slowing down near it.
        let speed = (dg / cfg.step_size).min(1.0);
        [dir[0] * speed, dir[1] * speed]
    } else {
        // Walk around the puck to the pushing spot, keeping clear of it.
        let d = norm(to_behind).max(1e-9);
        let mut a = [to_behind[0] / d, to_behind[1] / d];
        let dist_puck = norm(rel);
        if dist_puck < 1.5 * cfg.contact_distance && along > -0.5 * cfg.contact_distance {
            // Side-step around the puck instead of through it.
            let side = [-dir[1], dir[0]];
            let s = if rel[0] * side[0] + rel[1] * side[1] >= 0.0 {
                1.0
            } else {
                -1.0
            };
            a = [a[0] * 0.3 + side[0] * s, a[1] * 0.3 + side[1] * s];
            let n = norm(a).max(1e-9);
            a = [a[0] / n, a[1] / n];
        }
        let speed = (d / cfg.step_size).min(1.0);
        [a[0] * speed, a[1] * speed]
    };
    [target[0].clamp(-1.0, 1.0), target[1].clamp(-1.0, 1.0)]
}

/// Demonstration episodes from the scripted expert: `count` successful episodes (seeds
/// `seed, seed + 1, ...`; failures are skipped).
pub fn point_push_demos(
    count: usize,
    quality: Quality,
    cfg: &PointConfig,
    seed: u64,
) -> Vec<EpisodeData> {
    point_push_episodes(count, quality, cfg, seed)
        .into_iter()
        .map(|(_, e)| e)
        .collect()
}

/// [`point_push_demos`] with each episode's environment seed.
pub fn point_push_episodes(
    count: usize,
    quality: Quality,
    cfg: &PointConfig,
    seed: u64,
) -> Vec<(u64, EpisodeData)> {
    let Ok(mut env) = PointEnv::new(PointTask::Push, cfg.clone()) else {
        return Vec::new();
    };
    let spec = env.spec().clone();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x5EED);
    let mut out = Vec::new();
    let mut s = seed;
    while out.len() < count && s < seed + 20 * count as u64 + 100 {
        let Ok(o) = env.reset(s) else { break };
        s += 1;
        let mut e = EpisodeData::start(&spec, &o);
        let mut obs = o;
        for _ in 0..spec.horizon {
            let mut a = point_push_action(&obs.observation, &obs.desired_goal, cfg);
            if quality == Quality::Suboptimal && rng.random_bool(0.5) {
                a = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
            }
            let Ok(step) = env.step(&a) else { break };
            e.push_step(&obs.desired_goal, &a, &step);
            obs = step.obs;
        }
        if e.success {
            out.push((s - 1, e));
        }
    }
    out
}
