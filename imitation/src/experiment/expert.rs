//! Scripted experts for `point-push` and `gym:FetchPush-v4`, so that learning from
//! demonstration can be tested without a trained agent: each moves behind the puck (on the far
//! side from the goal), then pushes it to the goal. The demo qualities ([`Quality`]) stand in for the thesis's demo
//! sources (chapter 4): a fully trained agent (optimal), a semi-trained one (good on the easy
//! goals only: coverage) and a human teleoperator (easy goals, slow and wandering: teleop).

use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use dexlfd_sim::point::{PointConfig, PointEnv, PointTask};
use dexlfd_sim::{GoalEnv, Obs, SimError};

use crate::core::replay::EpisodeData;

/// How good the scripted demonstrations are.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Quality {
    /// The direct route, goals as the task samples them.
    Optimal,
    /// A random action half of the time.
    Suboptimal,
    /// The direct route, but only on the easiest [`EASY_SHARE`] of initial-goal distances
    /// (`|goal - puck at reset|`), like a semi-trained agent's successes (thesis 4.2).
    Coverage,
    /// Coverage's goals, driven like a hesitant teleoperator: idle (a small drift) on a
    /// [`TELEOP_IDLE`] share of steps, noisy otherwise, with bursts of wandering (the thesis's human demos returned
    /// -76 against the RL demos' -15 on its block task; these are 4-5x worse than optimal).
    Teleop,
}

/// The share of resets (easiest initial-goal distances first) that coverage and teleop demos
/// are drawn from.
pub const EASY_SHARE: f64 = 0.3;
/// Teleop demos: the probability that a step is idle.
pub const TELEOP_IDLE: f64 = 0.7;
/// Teleop demos: per-step probability of starting to wander, and the wander's length range.
const WANDER_P: f64 = 0.15;
const WANDER_STEPS: std::ops::Range<usize> = 2..6;

impl Quality {
    /// The name `--quality` takes and the episode metadata records.
    pub fn name(self) -> &'static str {
        match self {
            Quality::Optimal => "optimal",
            Quality::Suboptimal => "suboptimal",
            Quality::Coverage => "coverage",
            Quality::Teleop => "teleop",
        }
    }
}

impl std::str::FromStr for Quality {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "optimal" => Ok(Quality::Optimal),
            "suboptimal" | "sub-optimal" => Ok(Quality::Suboptimal),
            "coverage" => Ok(Quality::Coverage),
            "teleop" => Ok(Quality::Teleop),
            q => Err(format!(
                "unknown demo quality '{q}' (optimal, suboptimal, coverage, teleop)"
            )),
        }
    }
}

/// The initial-goal distance `|goal - puck|` at a reset: how far the puck must travel.
fn initial_goal_distance(obs: &[f64], goal: &[f64]) -> f64 {
    norm([goal[0] - obs[2], goal[1] - obs[3]])
}

/// The [`EASY_SHARE`] quantile of the initial-goal distance over 1000 resets (seeds from
/// `seed`): coverage demos keep the resets at or below it.
pub fn easy_distance(env: &mut PointEnv, seed: u64) -> Result<f64, SimError> {
    easy_quantile(env, seed, |o| {
        initial_goal_distance(&o.observation, &o.desired_goal)
    })
}

/// The [`EASY_SHARE`] quantile of `distance` over 1000 resets of `env` (seeds from `seed`).
fn easy_quantile(
    env: &mut dyn GoalEnv,
    seed: u64,
    distance: fn(&Obs) -> f64,
) -> Result<f64, SimError> {
    let mut d = (0..1000u64)
        .map(|i| env.reset(seed.wrapping_add(i)).map(|o| distance(&o)))
        .collect::<Result<Vec<f64>, _>>()?;
    d.sort_by(f64::total_cmp);
    Ok(d[(EASY_SHARE * d.len() as f64) as usize])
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
/// `seed, seed + 1, ...`; failures and, for coverage and teleop, resets beyond the easy
/// distance are skipped). Fewer than `count` when the expert fails too often.
pub fn point_push_demos(
    count: usize,
    quality: Quality,
    cfg: &PointConfig,
    seed: u64,
) -> Result<Vec<EpisodeData>, SimError> {
    Ok(point_push_episodes(count, quality, cfg, seed)?
        .into_iter()
        .map(|(_, e)| e)
        .collect())
}

/// [`point_push_demos`] with each episode's environment seed. An invalid task config is an
/// error.
pub fn point_push_episodes(
    count: usize,
    quality: Quality,
    cfg: &PointConfig,
    seed: u64,
) -> Result<Vec<(u64, EpisodeData)>, SimError> {
    let mut env = PointEnv::new(PointTask::Push, cfg.clone())?;
    let spec = env.spec().clone();
    let easy = match quality {
        Quality::Coverage | Quality::Teleop => Some(easy_distance(&mut env, seed)?),
        Quality::Optimal | Quality::Suboptimal => None,
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(crate::core::seeds::expert_rng(seed));
    let mut out = Vec::new();
    let mut s = seed;
    let tries = if easy.is_some() { 60 } else { 20 };
    while out.len() < count && s < seed + tries * count as u64 + 100 {
        let o = env.reset(s)?;
        s += 1;
        if easy.is_some_and(|d| initial_goal_distance(&o.observation, &o.desired_goal) > d) {
            continue;
        }
        let mut e = EpisodeData::start(&spec, &o);
        let mut obs = o;
        let mut wander: (usize, [f64; 2]) = (0, [0.0; 2]);
        for _ in 0..spec.horizon {
            let mut a = point_push_action(&obs.observation, &obs.desired_goal, cfg);
            match quality {
                Quality::Suboptimal if rng.random_bool(0.5) => {
                    a = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
                }
                Quality::Teleop => {
                    if wander.0 == 0 && rng.random_bool(WANDER_P) {
                        let th = rng.random_range(0.0..std::f64::consts::TAU);
                        wander = (rng.random_range(WANDER_STEPS), [th.cos(), th.sin()]);
                    }
                    let noise = |r: &mut rand_chacha::ChaCha8Rng| r.random_range(-0.1..0.1);
                    let scale = if rng.random_bool(TELEOP_IDLE) {
                        0.0
                    } else {
                        1.0
                    };
                    a = if wander.0 > 0 {
                        wander.0 -= 1;
                        [0.5 * wander.1[0], 0.5 * wander.1[1]]
                    } else {
                        [
                            (scale * a[0] + noise(&mut rng)).clamp(-1.0, 1.0),
                            (scale * a[1] + noise(&mut rng)).clamp(-1.0, 1.0),
                        ]
                    };
                }
                _ => {}
            }
            let step = env.step(&a)?;
            e.push_step(&obs.desired_goal, &a, &step);
            obs = step.obs;
        }
        if e.success {
            out.push((s - 1, e));
        }
    }
    Ok(out)
}

/// The FetchPush task of Gymnasium-Robotics the FetchPush expert drives.
pub const FETCH_PUSH: &str = "gym:FetchPush-v4";

/// FetchPush moves the gripper's mocap by `action * FETCH_STEP` metres per step.
const FETCH_STEP: f64 = 0.05;

/// The FetchPush expert's action for an observation (`grip_pos`, `object_pos`, ... as
/// Gymnasium-Robotics' Fetch tasks lay it out) and goal: travel (gain 1, 6 cm above the puck)
/// to 6 cm behind the puck on its line to the goal, go down to the puck's height, then push
/// through the puck towards the goal at a gain of 0.3 (a faster push lets the puck slide past
/// the goal); stop within 1.5 cm of it. Measured: 200 of the 202 resets of seeds 1000-1201
/// succeed, mean return -14.8 over the 50 steps.
pub fn fetch_push_action(obs: &[f64], goal: &[f64]) -> [f64; 4] {
    let (grip, obj) = ([obs[0], obs[1], obs[2]], [obs[3], obs[4], obs[5]]);
    let d = [goal[0] - obj[0], goal[1] - obj[1]];
    let dist = norm(d);
    if dist < 0.015 {
        return [0.0; 4];
    }
    let u = [d[0] / dist, d[1] / dist];
    let rel = [grip[0] - obj[0], grip[1] - obj[1]];
    let along = rel[0] * u[0] + rel[1] * u[1];
    let across = (rel[0] * u[1] - rel[1] * u[0]).abs();
    let behind = [obj[0] - u[0] * 0.06, obj[1] - u[1] * 0.06];
    let low = obj[2];
    let (target, gain) = if along < -0.02 && across < 0.02 && grip[2] < low + 0.015 {
        let reach = dist.min(0.05);
        ([obj[0] + u[0] * reach, obj[1] + u[1] * reach, low], 0.3)
    } else if norm([grip[0] - behind[0], grip[1] - behind[1]]) < 0.012 {
        ([behind[0], behind[1], low], 1.0)
    } else {
        // Travel above the puck's top, never lower than the gripper already is near it.
        let z = if norm(rel) < 0.1 {
            grip[2].max(low + 0.06)
        } else {
            low + 0.06
        };
        ([behind[0], behind[1], z], 1.0)
    };
    let a = |i: usize| ((target[i] - grip[i]) / FETCH_STEP * gain).clamp(-1.0, 1.0);
    [a(0), a(1), a(2), 0.0]
}

/// FetchPush demonstrations from the scripted expert: `count` successful episodes of
/// `quality` (optimal: the task's goals; coverage: only resets in the easiest [`EASY_SHARE`] of
/// initial-goal distances, as a semi-trained agent's successes), seeds from `seed`, with each
/// episode's environment seed.
pub fn fetch_push_episodes(
    env: &mut dyn GoalEnv,
    count: usize,
    quality: Quality,
    seed: u64,
) -> Result<Vec<(u64, EpisodeData)>, crate::TrainError> {
    let spec = env.spec().clone();
    let easy = match quality {
        Quality::Optimal => None,
        Quality::Coverage => Some(easy_quantile(env, seed, fetch_goal_distance)?),
        _ => return Err(fetch_quality_error(quality)),
    };
    let mut out = Vec::new();
    let mut s = seed;
    let tries = if easy.is_some() { 60 } else { 20 };
    while out.len() < count && s < seed + tries * count as u64 + 100 {
        let o = env.reset(s)?;
        s += 1;
        if easy.is_some_and(|d| fetch_goal_distance(&o) > d) {
            continue;
        }
        let mut e = EpisodeData::start(&spec, &o);
        let mut obs = o;
        for _ in 0..spec.horizon {
            let a = fetch_push_action(&obs.observation, &obs.desired_goal);
            let step = env.step(&a)?;
            e.push_step(&obs.desired_goal, &a, &step);
            obs = step.obs;
        }
        if e.success {
            out.push((s - 1, e));
        }
    }
    Ok(out)
}

/// The puck's distance to the goal in the table plane.
fn fetch_goal_distance(o: &Obs) -> f64 {
    norm([
        o.desired_goal[0] - o.achieved_goal[0],
        o.desired_goal[1] - o.achieved_goal[1],
    ])
}

fn fetch_quality_error(quality: Quality) -> crate::TrainError {
    crate::TrainError::Run(format!(
        "the FetchPush expert records optimal or coverage demos, not {}",
        quality.name()
    ))
}

/// What [`record_expert`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct ExpertRecording {
    /// Episodes written this time (fewer than asked when the expert failed too often).
    pub episodes: usize,
    pub mean_return: f64,
    /// Episodes in the dataset now.
    pub dataset_episodes: usize,
}

/// Records `count` successful scripted episodes of `task` (`point-push` or [`FETCH_PUSH`]) of
/// `quality` (seeds from `seed`) into the dataset `out` (created, or appended to when it holds
/// the same task), with the task configuration `config` (JSON; `Null` for the defaults).
/// `on_episode` is called after each episode is written.
pub fn record_expert(
    out: &std::path::Path,
    task: &str,
    count: usize,
    quality: Quality,
    config: &serde_json::Value,
    seed: u64,
    on_episode: &mut dyn FnMut(),
) -> Result<ExpertRecording, crate::TrainError> {
    if task == FETCH_PUSH {
        if !matches!(quality, Quality::Optimal | Quality::Coverage) {
            return Err(fetch_quality_error(quality));
        }
        let mut env = dexlfd_sim::registry::make(task, config)?;
        let spec = env.spec().clone();
        let eps = fetch_push_episodes(env.as_mut(), count, quality, seed)?;
        return write_demos(out, &spec, config, &eps, quality, "FetchPush", on_episode);
    }
    if task != "point-push" {
        return Err(crate::TrainError::Run(format!(
            "the scripted experts know point-push and {FETCH_PUSH}; record demonstrations of '{task}' with dexlfd rollout (a trained policy) or a teleoperation recording"
        )));
    }
    let point: PointConfig = if config.is_null() {
        PointConfig::default()
    } else {
        serde_json::from_value(config.clone()).map_err(|e| {
            crate::TrainError::Run(format!(
                "the task configuration does not fit point-push: {e}"
            ))
        })?
    };
    let spec = PointEnv::new(PointTask::Push, point.clone())?
        .spec()
        .clone();
    let eps = point_push_episodes(count, quality, &point, seed)?;
    write_demos(out, &spec, config, &eps, quality, "point-push", on_episode)
}

fn write_demos(
    out: &std::path::Path,
    spec: &dexlfd_sim::EnvSpec,
    config: &serde_json::Value,
    eps: &[(u64, EpisodeData)],
    quality: Quality,
    expert: &str,
    on_episode: &mut dyn FnMut(),
) -> Result<ExpertRecording, crate::TrainError> {
    let mut writer = crate::core::demos::DemoWriter::create_or_append(out, spec, config, false)?;
    for (s, e) in eps {
        writer.write(
            e,
            *s,
            "scripted",
            &format!("{expert} expert ({})", quality.name()),
        )?;
        on_episode();
    }
    Ok(ExpertRecording {
        episodes: eps.len(),
        mean_return: eps.iter().map(|(_, e)| e.return_).sum::<f64>() / eps.len().max(1) as f64,
        dataset_episodes: writer.len(),
    })
}
