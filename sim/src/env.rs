//! The goal-conditioned environment interface every task implements.
//!
//! Observations come as `observation`, `achieved_goal`, `desired_goal` (Gymnasium-Robotics'
//! dict). Rewards are sparse: `-1` until the achieved goal is within the success threshold of
//! the desired goal, then `0`, and [`EnvSpec::compute_reward`] is a pure function of the spec,
//! so hindsight relabelling (HER) computes exactly what the env would have returned.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

pub use dexlfd_types::GoalDistance;

use crate::robot::RobotError;
use dexlfd_python::PythonError;

/// Static facts about a task.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EnvSpec {
    /// Task name as `make` accepts it.
    pub name: String,
    pub observation_dim: usize,
    pub action_dim: usize,
    pub goal_dim: usize,
    /// Steps per episode (the episode is truncated after this many).
    pub horizon: usize,
    /// Simulated seconds per step.
    pub dt_secs: f64,
    pub goal_distance: GoalDistance,
    /// Success when the distance is below this (for `Pose`, 1.0: both within their own).
    pub success_threshold: f64,
    /// Actions are in `[-max_action, max_action]` per dimension.
    pub max_action: f64,
    /// Width of the desired goals' range along one coordinate, in the goal distance's units
    /// (Fetch: the 0.3 m target box; rotation goals: 2 pi, or 2 r for targets within +-r of
    /// the start, or 2 pi / threshold where the distance is a ratio to the threshold); 0 where
    /// the task has no such box. Goal-SGAIL
    /// scales its C_comb by it.
    #[serde(default)]
    pub goal_width: f64,
}

impl EnvSpec {
    /// Distance between an achieved and a desired goal ([`GoalDistance::distance`]).
    pub fn distance(&self, achieved: &[f64], desired: &[f64]) -> f64 {
        self.goal_distance.distance(achieved, desired)
    }

    /// Whether the achieved goal counts as reaching the desired one.
    pub fn is_success(&self, achieved: &[f64], desired: &[f64]) -> bool {
        self.distance(achieved, desired) < self.success_threshold
    }

    /// Sparse reward: `0` on success, else `-1`.
    pub fn compute_reward(&self, achieved: &[f64], desired: &[f64]) -> f64 {
        if self.is_success(achieved, desired) {
            0.0
        } else {
            -1.0
        }
    }

    /// Rewards for a batch of goal pairs laid out row-major (`n x goal_dim` each).
    pub fn compute_rewards(&self, achieved: &[f64], desired: &[f64]) -> Vec<f64> {
        let g = self.goal_dim.max(1);
        achieved
            .chunks_exact(g)
            .zip(desired.chunks_exact(g))
            .map(|(a, d)| self.compute_reward(a, d))
            .collect()
    }

    /// Checks an action's length and values.
    pub fn check_action(&self, action: &[f64]) -> Result<(), SimError> {
        if action.len() != self.action_dim {
            return Err(SimError::ActionShape {
                task: self.name.clone(),
                expected: self.action_dim,
                found: action.len(),
            });
        }
        if let Some((index, &value)) = action.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(SimError::NonFiniteAction {
                task: self.name.clone(),
                index,
                value,
            });
        }
        Ok(())
    }
}

/// The step protocol every [`GoalEnv`] follows, in one place: `step` before `reset` is
/// [`SimError::NotReset`], `step` after the horizon [`SimError::EpisodeOver`], an action is
/// checked against the spec ([`EnvSpec::check_action`]), and the step's reward is the task's
/// pure [`EnvSpec::compute_reward`] of its goals (success: reward 0), truncated at the horizon.
/// `sim::check_env` checks it from outside.
#[derive(Debug, Clone, Default)]
pub struct EpisodeClock {
    started: bool,
    t: usize,
}

impl EpisodeClock {
    /// A new episode begins (after the env's own reset).
    pub fn start(&mut self) {
        self.started = true;
        self.t = 0;
    }

    /// No episode is running any more (the env's state was changed under it).
    pub fn stop(&mut self) {
        self.started = false;
    }

    /// Steps taken in this episode.
    pub fn t(&self) -> usize {
        self.t
    }

    /// The guards before a step: a running episode with steps left.
    pub fn guard(&self, spec: &EnvSpec) -> Result<(), SimError> {
        if !self.started {
            return Err(SimError::NotReset {
                task: spec.name.clone(),
            });
        }
        if self.t >= spec.horizon {
            return Err(SimError::EpisodeOver {
                task: spec.name.clone(),
                horizon: spec.horizon,
            });
        }
        Ok(())
    }

    /// [`EpisodeClock::guard`] and the action check.
    pub fn guard_action(&self, spec: &EnvSpec, action: &[f64]) -> Result<(), SimError> {
        self.guard(spec)?;
        spec.check_action(action)
    }

    /// Counts the step and makes it from the observation after it.
    pub fn finish(&mut self, spec: &EnvSpec, obs: Obs, terminated: bool) -> Step {
        self.t += 1;
        let reward = spec.compute_reward(&obs.achieved_goal, &obs.desired_goal);
        Step {
            info: StepInfo {
                is_success: reward == 0.0,
                terminated,
                truncated: self.t >= spec.horizon,
            },
            obs,
            reward,
        }
    }
}

/// One observation.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Obs {
    pub observation: Vec<f64>,
    pub achieved_goal: Vec<f64>,
    pub desired_goal: Vec<f64>,
}

/// Per-step facts besides the reward.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct StepInfo {
    pub is_success: bool,
    /// The task ended on its own (not used by the fixed-horizon tasks).
    pub terminated: bool,
    /// The horizon was reached.
    pub truncated: bool,
}

/// What `step` returns.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Step {
    pub obs: Obs,
    pub reward: f64,
    pub info: StepInfo,
}

/// The size (width, height) of the camera frames recordings store with `--render`.
pub const CAMERA_SIZE: (usize, usize) = (320, 240);

/// An RGB image.
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    pub width: usize,
    pub height: usize,
    /// Row-major, 3 bytes per pixel.
    pub rgb: Vec<u8>,
}

/// A scene's model for viewers, written by [`GoalEnv::write_scene`]: a URDF whose links are the
/// scene's bodies (robot, table, object, target), every one hanging from the link `world`.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneModel {
    /// The URDF; its mesh paths are relative to its directory.
    pub urdf: PathBuf,
    /// Folders beside the URDF that it references (`meshes`).
    pub asset_dirs: Vec<String>,
    /// Hash of the URDF and its meshes.
    pub hash: String,
}

/// The world pose of one link of a [`SceneModel`] (its parent is `world`).
#[derive(Debug, Clone, PartialEq)]
pub struct LinkPose {
    pub link: String,
    pub position: [f64; 3],
    pub orientation_xyzw: [f64; 4],
}

/// Errors of the environments.
#[derive(Debug, Clone, thiserror::Error)]
pub enum SimError {
    #[error(transparent)]
    Python(#[from] PythonError),
    #[error("robot model: {0}")]
    Robot(String),
    #[error("task {task}: expected an action of {expected} numbers, got {found}")]
    ActionShape {
        task: String,
        expected: usize,
        found: usize,
    },
    #[error("task {task}: action[{index}] is not finite ({value})")]
    NonFiniteAction {
        task: String,
        index: usize,
        value: f64,
    },
    #[error("task {task}: expected {expected} joint targets, got {found}")]
    TargetShape {
        task: String,
        expected: usize,
        found: usize,
    },
    #[error("unknown task '{name}'; known tasks: {known}")]
    UnknownTask { name: String, known: String },
    #[error("task {task}: step() before reset()")]
    NotReset { task: String },
    #[error("task {task}: the episode is over (horizon {horizon} reached); call reset()")]
    EpisodeOver { task: String, horizon: usize },
    #[error("task {task}: {what} is not supported")]
    Unsupported { task: String, what: String },
    #[error("task {task}: configuration field '{field}': {message}")]
    Config {
        task: String,
        field: String,
        message: String,
    },
    #[error("env worker {worker} ({task}) failed: {message}")]
    Worker {
        worker: usize,
        task: String,
        message: String,
    },
}

impl From<RobotError> for SimError {
    fn from(e: RobotError) -> Self {
        match e {
            RobotError::Python(p) => SimError::Python(p),
            other => SimError::Robot(other.to_string()),
        }
    }
}

/// A goal-conditioned environment.
pub trait GoalEnv: Send {
    fn spec(&self) -> &EnvSpec;

    /// Starts an episode; the same seed gives the same episode.
    fn reset(&mut self, seed: u64) -> Result<Obs, SimError>;

    /// Applies an action (`spec().action_dim` numbers in `[-max_action, max_action]`; values
    /// outside are clipped, non-finite ones are an error).
    fn step(&mut self, action: &[f64]) -> Result<Step, SimError>;

    /// The sparse reward for goal pairs, as the env computes it (pure, from the spec).
    fn compute_reward(&self, achieved: &[f64], desired: &[f64]) -> f64 {
        self.spec().compute_reward(achieved, desired)
    }

    /// An offscreen image of the scene, where the task has a renderer.
    fn render(&mut self, _width: usize, _height: usize) -> Result<Image, SimError> {
        Err(SimError::Unsupported {
            task: self.spec().name.clone(),
            what: "rendering".into(),
        })
    }

    /// Writes the scene's model for viewers into the cache folder `cache` (once per model;
    /// later calls find it there). `None` for tasks without one.
    fn write_scene(&mut self, _cache: &Path) -> Result<Option<SceneModel>, SimError> {
        Ok(None)
    }

    /// The world poses of the [`SceneModel`]'s links in the current state (after `reset` or
    /// `step`); reading them never changes the simulation. Empty without a scene model.
    fn scene_poses(&mut self) -> Result<Vec<LinkPose>, SimError> {
        Ok(Vec::new())
    }
}

/// Clips an action into `[-max, max]`.
pub fn clip_action(action: &[f64], max: f64) -> Vec<f64> {
    action.iter().map(|a| a.clamp(-max, max)).collect()
}

/// Joint targets for `task` checked before they reach a simulator: `expected` of them, all
/// finite.
pub fn check_joint_targets(task: &str, targets: &[f64], expected: usize) -> Result<(), SimError> {
    if targets.len() != expected {
        return Err(SimError::TargetShape {
            task: task.into(),
            expected,
            found: targets.len(),
        });
    }
    match targets.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        Some((index, &value)) => Err(SimError::NonFiniteAction {
            task: task.into(),
            index,
            value,
        }),
        None => Ok(()),
    }
}
