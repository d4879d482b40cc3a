//! `check_env`: the conformance check every [`GoalEnv`] must pass (`dexlfd env check` prints
//! it; the test suite runs it on every registered task, the Gymnasium adapter included).
//!
//! The step protocol: `step` before `reset` and `step` after the horizon are errors (not
//! silent steps), actions of the wrong length or with non-finite entries are refused,
//! observations have the spec's sizes and are finite, rewards are the task's pure
//! `compute_reward` of the step's goals and sparse (0 / -1), episodes are truncated at the
//! horizon, and the same seed gives the same trajectory.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use serde::Serialize;

use crate::env::{EnvSpec, GoalEnv, Obs, SimError, Step};

/// What [`check_env`] found.
#[derive(Debug, Clone, Serialize)]
pub struct EnvReport {
    pub task: String,
    pub spec: EnvSpec,
    /// Random-action steps per second over the checked episodes.
    pub steps_per_sec: f64,
    /// Same seed, same trajectory.
    pub deterministic: bool,
    /// Each protocol check by name, and whether it held.
    pub checks: Vec<(String, bool)>,
    /// Final-step success of the random-action episodes, and of as many zero-action
    /// episodes (holding still; seeds 100, 101, ...).
    pub success_rate_random: f64,
    pub success_rate_zero: f64,
    /// Episodes run for each of the rates.
    pub episodes: usize,
    /// Tasks whose goal is an object pose (7 entries, position first): of the exploring
    /// episodes (below), how many end with the object no more than
    /// [`OBJECT_FALL_M`] below where it was at the reset (a block flung off a hand falls:
    /// there is no floor). `None` for other goals.
    pub objects_kept_exploring: Option<usize>,
    /// Hindsight relabelling under the thesis's exploration (ALGORITHMS.md: Gaussian noise
    /// of 0.2 on the action, a uniformly random action with probability 0.3), around the zero
    /// action: the share of step pairs `(t, t' > t)` of the random-action episodes' seeds
    /// whose relabelled reward `compute_reward(ag_t, ag_t')` is a success. Near 0, HER has
    /// almost nothing to learn from (a block flung off the hand keeps tumbling);
    /// Gymnasium-Robotics' `HandManipulateBlockRotateZ-v1` gives about 0.4.
    pub relabel_success_exploring: f64,
}

impl EnvReport {
    /// Whether every check held.
    pub fn ok(&self) -> bool {
        self.deterministic && self.checks.iter().all(|(_, v)| *v)
    }

    /// The names of the checks that failed.
    pub fn failed(&self) -> Vec<&str> {
        let mut f: Vec<&str> = self
            .checks
            .iter()
            .filter(|(_, v)| !v)
            .map(|(n, _)| n.as_str())
            .collect();
        if !self.deterministic {
            f.push("deterministic");
        }
        f
    }
}

/// How far below its start an object's centre may end an episode and still count as kept.
pub const OBJECT_FALL_M: f64 = 0.1;

/// One episode of uniformly random (or zero) actions from `seed`.
fn episode(env: &mut dyn GoalEnv, seed: u64, zero: bool) -> Result<(Vec<Step>, Obs), SimError> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed.wrapping_mul(31) + 7);
    let obs = env.reset(seed)?;
    let (dim, max) = (env.spec().action_dim, env.spec().max_action);
    let mut steps = Vec::new();
    for _ in 0..env.spec().horizon {
        let a: Vec<f64> = (0..dim)
            .map(|_| {
                if zero {
                    0.0
                } else {
                    rng.random_range(-max..=max)
                }
            })
            .collect();
        steps.push(env.step(&a)?);
    }
    Ok((steps, obs))
}

/// One episode of the thesis's exploration around the zero action (see
/// [`EnvReport::relabel_success_exploring`]); its achieved goals, from the reset on.
fn exploring_episode(env: &mut dyn GoalEnv, seed: u64) -> Result<Vec<Vec<f64>>, SimError> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed.wrapping_mul(17) + 3);
    let mut goals = vec![env.reset(seed)?.achieved_goal];
    let zeros = vec![0.0; env.spec().action_dim];
    let max = env.spec().max_action;
    for _ in 0..env.spec().horizon {
        let a = crate::explore(&zeros, 0.2, 0.3, max, &mut rng);
        goals.push(env.step(&a)?.obs.achieved_goal);
    }
    Ok(goals)
}

/// Checks `env` (freshly made: the first check steps it before any reset) over `episodes`
/// random-action episodes (seeds 0, 1, ...), `episodes` zero-action ones and `episodes`
/// exploring ones. An error of the
/// environment itself (a crashed simulator) is returned as it is; a broken rule is a failed
/// check in the report.
pub fn check_env(env: &mut dyn GoalEnv, episodes: usize) -> Result<EnvReport, SimError> {
    let spec = env.spec().clone();
    let zeros = vec![0.0; spec.action_dim];
    let mut checks: Vec<(String, bool)> = vec![(
        "step_before_reset_is_an_error".into(),
        matches!(env.step(&zeros), Err(SimError::NotReset { .. })),
    )];
    let t0 = Instant::now();
    let (mut n, mut succ) = (0usize, 0usize);
    let mut first: Option<Vec<Step>> = None;
    for e in 0..episodes.max(1) {
        let (steps, obs) = episode(env, e as u64, false)?;
        n += steps.len();
        succ += steps.last().is_some_and(|s| s.info.is_success) as usize;
        if e > 0 {
            continue;
        }
        checks.push((
            "observation_dim".into(),
            obs.observation.len() == spec.observation_dim
                && steps
                    .iter()
                    .all(|s| s.obs.observation.len() == spec.observation_dim),
        ));
        checks.push((
            "goal_dim".into(),
            obs.achieved_goal.len() == spec.goal_dim && obs.desired_goal.len() == spec.goal_dim,
        ));
        checks.push((
            "rewards_are_compute_reward".into(),
            steps
                .iter()
                .all(|s| s.reward == env.compute_reward(&s.obs.achieved_goal, &s.obs.desired_goal)),
        ));
        checks.push((
            "sparse_rewards".into(),
            steps.iter().all(|s| s.reward == 0.0 || s.reward == -1.0),
        ));
        checks.push((
            "success_matches_reward".into(),
            steps.iter().all(|s| s.info.is_success == (s.reward == 0.0)),
        ));
        checks.push((
            "truncated_at_horizon".into(),
            steps.len() == spec.horizon
                && steps.last().is_some_and(|s| s.info.truncated)
                && steps[..steps.len() - 1].iter().all(|s| !s.info.truncated),
        ));
        checks.push((
            "finite_observations".into(),
            steps.iter().all(|s| {
                s.obs
                    .observation
                    .iter()
                    .chain(&s.obs.achieved_goal)
                    .chain(&s.obs.desired_goal)
                    .all(|v| v.is_finite())
            }),
        ));
        checks.push((
            "step_after_horizon_is_an_error".into(),
            matches!(env.step(&zeros), Err(SimError::EpisodeOver { .. })),
        ));
        first = Some(steps);
    }
    let steps_per_sec = n as f64 / t0.elapsed().as_secs_f64().max(1e-12);
    env.reset(0)?;
    checks.push((
        "wrong_action_length_is_refused".into(),
        matches!(
            env.step(&vec![0.0; spec.action_dim + 1]),
            Err(SimError::ActionShape { .. })
        ),
    ));
    let mut nan = zeros.clone();
    nan[0] = f64::NAN;
    checks.push((
        "non_finite_action_is_refused".into(),
        matches!(env.step(&nan), Err(SimError::NonFiniteAction { .. })),
    ));
    let (again, _) = episode(env, 0, false)?;
    let deterministic = first.as_ref() == Some(&again);
    let mut still = 0usize;
    for e in 0..episodes.max(1) {
        let (zero, _) = episode(env, 100 + e as u64, true)?;
        still += zero.last().is_some_and(|s| s.info.is_success) as usize;
    }
    let (mut pairs, mut relabelled) = (0usize, 0usize);
    let pose_goal = spec.goal_dim == 7;
    let mut kept = 0usize;
    for e in 0..episodes.max(1) {
        let goals = exploring_episode(env, e as u64)?;
        if let (Some(first), Some(last)) = (goals.first(), goals.last()) {
            kept += (pose_goal && last[2] >= first[2] - OBJECT_FALL_M) as usize;
        }
        for (t, a) in goals.iter().enumerate() {
            for g in &goals[t + 1..] {
                pairs += 1;
                relabelled += (env.compute_reward(a, g) == 0.0) as usize;
            }
        }
    }
    Ok(EnvReport {
        task: spec.name.clone(),
        spec,
        steps_per_sec,
        deterministic,
        checks,
        success_rate_random: succ as f64 / episodes.max(1) as f64,
        success_rate_zero: still as f64 / episodes.max(1) as f64,
        episodes: episodes.max(1),
        objects_kept_exploring: pose_goal.then_some(kept),
        relabel_success_exploring: relabelled as f64 / pairs.max(1) as f64,
    })
}
