//! `gym:<id>`: Gymnasium-Robotics goal environments (MuJoCo) through the embedded runtime,
//! e.g. `gym:FetchReach-v4`, `gym:FetchPush-v4`, `gym:HandManipulateBlockRotateXYZ-v1`.
//!
//! The spec's goal distance and threshold are read from the environment (Fetch and HandReach:
//! Euclidean with `distance_threshold`; hand manipulation: position and rotation thresholds,
//! either ignored as the env's `target_position` / `target_rotation` say), so
//! [`EnvSpec::compute_reward`] gives what the env's own `compute_reward` gives.

use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde::{Deserialize, Serialize};

use std::path::{Path, PathBuf};

use crate::env::{
    EnvSpec, EpisodeClock, GoalDistance, GoalEnv, Image, LinkPose, Obs, SceneModel, SimError, Step,
};
use dexlfd_python::{import_module, with_python, Module};

/// `python/dexlfd_py/gym_env.py`.
const GYM: Module = Module {
    name: "dexlfd_gym",
    file: "python/dexlfd_py/gym_env.py",
    code: include_str!("../../python/dexlfd_py/gym_env.py"),
};

/// Settings of the `gym:` tasks (the task's JSON configuration; `null` for the defaults).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GymConfig {
    /// Read the robot's joints in each observation through gymnasium-robotics' own
    /// `robot_get_obs` (a name lookup per joint per step) instead of dexlfd's index arrays.
    /// Both give the same observations (`tests/envs.rs`); the stock reader takes about 40% of
    /// a FetchPush step (BENCHMARKS.md). For measuring the
    /// env as other tools step it.
    pub stock_joint_reads: bool,
}

/// A Gymnasium-Robotics environment.
pub struct GymEnv {
    spec: EnvSpec,
    env: Py<PyAny>,
    clock: EpisodeClock,
    joint_reads: String,
    /// Set by [`GymEnv::teleoperable`].
    teleop: Option<Teleop>,
}

/// What teleoperation keeps between steps.
struct Teleop {
    /// The joint targets last sent (the hand's layout).
    targets: Vec<f64>,
    /// Where the object started this episode.
    object_start: Option<[f64; 3]>,
}

/// Half the edge of Gymnasium-Robotics' block (its `object` geom, 0.025 m): the object counts
/// as held while its centre stays above two of them below where it started.
const GYM_BLOCK_HALF_EDGE_M: f64 = 0.025;

impl GymEnv {
    /// `id` without the `gym:` prefix, with the default [`GymConfig`].
    pub fn new(id: &str) -> Result<Self, SimError> {
        Self::with_config(id, &GymConfig::default())
    }

    /// `id` without the `gym:` prefix.
    pub fn with_config(id: &str, config: &GymConfig) -> Result<Self, SimError> {
        let name = format!("gym:{id}");
        let (env, facts) = with_python(&format!("creating {name}"), |py| {
            let m = import_module(py, &GYM)?;
            let env = m.getattr("GymEnv")?.call1((id, config.stock_joint_reads))?;
            let facts = env.call_method0("spec")?.cast_into::<PyDict>()?;
            let get_f = |k: &str| -> PyResult<f64> {
                facts
                    .get_item(k)?
                    .map(|v| v.extract())
                    .transpose()
                    .map(|v| v.unwrap_or(0.0))
            };
            let get_s = |k: &str| -> PyResult<String> {
                facts
                    .get_item(k)?
                    .map(|v| v.extract())
                    .transpose()
                    .map(|v| v.unwrap_or_default())
            };
            let f = GymFacts {
                observation_dim: get_f("observation_dim")? as usize,
                goal_dim: get_f("goal_dim")? as usize,
                action_dim: get_f("action_dim")? as usize,
                max_action: get_f("max_action")?,
                horizon: get_f("horizon")? as usize,
                dt_secs: get_f("dt_secs")?,
                kind: get_s("kind")?,
                distance_threshold: get_f("distance_threshold")?,
                rotation_threshold: get_f("rotation_threshold")?,
                target_position: get_s("target_position")?,
                target_rotation: get_s("target_rotation")?,
                target_range: get_f("target_range")?,
                joint_reads: get_s("joint_reads")?,
            };
            Ok((env.unbind(), f))
        })?;
        // One goal coordinate's range: Fetch's target box (2 x target_range); for hand
        // manipulation the rotation angle's 2 pi in the distance's threshold-ratio units.
        let goal_width = match facts.kind.as_str() {
            "hand_manipulate" if facts.target_rotation != "ignore" => {
                std::f64::consts::TAU / facts.rotation_threshold
            }
            "hand_manipulate" => 0.0,
            _ => 2.0 * facts.target_range,
        };
        let (goal_distance, success_threshold) = match facts.kind.as_str() {
            "hand_manipulate" => (
                GoalDistance::GymManipulate {
                    position_threshold: (facts.target_position != "ignore")
                        .then_some(facts.distance_threshold),
                    rotation_threshold: (facts.target_rotation != "ignore")
                        .then_some(facts.rotation_threshold),
                },
                1.0,
            ),
            _ => (GoalDistance::Euclidean, facts.distance_threshold),
        };
        let spec = EnvSpec {
            name,
            observation_dim: facts.observation_dim,
            action_dim: facts.action_dim,
            goal_dim: facts.goal_dim,
            horizon: facts.horizon,
            dt_secs: facts.dt_secs,
            goal_distance,
            success_threshold,
            max_action: facts.max_action,
            goal_width,
        };
        Ok(GymEnv {
            spec,
            env,
            clock: EpisodeClock::default(),
            joint_reads: facts.joint_reads,
            teleop: None,
        })
    }

    /// Makes the env teleoperable with joint targets laid out as `hand_joints` (Shadow's
    /// joint names, the retargeter's order): each actuator of the env's hand is mapped to the
    /// joint it drives. An error names what cannot be mapped (an env without the Shadow hand).
    pub fn teleoperable(&mut self, hand_joints: &[String]) -> Result<(), SimError> {
        let names = hand_joints.to_vec();
        let problems: Vec<String> = with_python(&format!("{} teleop", self.spec.name), |py| {
            self.env
                .bind(py)
                .call_method1("teleop_setup", (names,))?
                .extract()
        })?;
        if !problems.is_empty() {
            return Err(SimError::Unsupported {
                task: self.spec.name.clone(),
                what: format!(
                    "teleoperation with the Shadow hand's joints ({})",
                    problems.join(", ")
                ),
            });
        }
        self.teleop = Some(Teleop {
            targets: vec![0.0; hand_joints.len()],
            object_start: None,
        });
        Ok(())
    }

    fn teleop_ready(&self, what: &str) -> Result<(), SimError> {
        match self.teleop {
            Some(_) => Ok(()),
            None => Err(SimError::Unsupported {
                task: self.spec.name.clone(),
                what: format!("{what} before GymEnv::teleoperable"),
            }),
        }
    }

    /// The normalised action whose actuator controls are `targets` (clipped into the
    /// controls' ranges); the targets are kept as the last sent.
    pub(crate) fn targets_to_action(&mut self, targets: &[f64]) -> Result<Vec<f64>, SimError> {
        let want = self.teleop.as_ref().map_or(0, |t| t.targets.len());
        crate::env::check_joint_targets(&self.spec.name, targets, want)?;
        self.teleop_ready("targets_to_action")?;
        let t = targets.to_vec();
        let action: Vec<f64> = with_python(&format!("{} targets", self.spec.name), |py| {
            self.env
                .bind(py)
                .call_method1("targets_to_action", (t,))?
                .extract()
        })?;
        if let Some(t) = self.teleop.as_mut() {
            t.targets = targets.to_vec();
        }
        Ok(action)
    }

    pub(crate) fn action_to_targets(&self, action: &[f64]) -> Result<Vec<f64>, SimError> {
        self.teleop_ready("action_to_targets")?;
        let a = action.to_vec();
        Ok(with_python(
            &format!("{} action targets", self.spec.name),
            |py| {
                self.env
                    .bind(py)
                    .call_method1("action_to_targets", (a,))?
                    .extract()
            },
        )?)
    }

    pub(crate) fn teleop_targets(&self) -> &[f64] {
        self.teleop.as_ref().map_or(&[], |t| &t.targets)
    }

    /// The hand's joint positions in the teleop layout.
    pub fn joint_positions(&self) -> Result<Vec<f64>, SimError> {
        self.teleop_ready("joint_positions")?;
        Ok(with_python(
            &format!("{} joint positions", self.spec.name),
            |py| self.env.bind(py).call_method0("joint_positions")?.extract(),
        )?)
    }

    /// The object's pose (position, x y z w) and the goal orientation (x y z w).
    pub(crate) fn object_and_goal(&self) -> Option<([f64; 3], [f64; 4], [f64; 4])> {
        self.teleop_ready("object_and_goal").ok()?;
        with_python(&format!("{} object pose", self.spec.name), |py| {
            self.env.bind(py).call_method0("object_and_goal")?.extract()
        })
        .ok()
        .flatten()
    }

    /// Whether the object is still in the hand: its centre has not sunk more than two half
    /// edges below where it started and is within 0.1 m of it horizontally.
    pub(crate) fn object_held_now(&self) -> Option<bool> {
        let (p, _, _) = self.object_and_goal()?;
        let s = self.teleop.as_ref()?.object_start?;
        let (dx, dy) = (p[0] - s[0], p[1] - s[1]);
        Some(p[2] >= s[2] - 2.0 * GYM_BLOCK_HALF_EDGE_M && (dx * dx + dy * dy).sqrt() <= 0.1)
    }

    /// World poses of the scene model's links now (without `&mut`: reading them leaves the
    /// simulation as it was).
    pub(crate) fn scene_poses_now(&self) -> Result<Vec<LinkPose>, SimError> {
        let rows: Vec<(String, [f64; 3], [f64; 4])> =
            with_python(&format!("{} scene poses", self.spec.name), |py| {
                self.env.bind(py).call_method0("scene_poses")?.extract()
            })?;
        Ok(rows
            .into_iter()
            .map(|(link, position, orientation_xyzw)| LinkPose {
                link,
                position,
                orientation_xyzw,
            })
            .collect())
    }

    /// How the observations read the robot's joints: `indexed` (dexlfd's index arrays) or
    /// `stock` (gymnasium-robotics' own reader: asked for with
    /// [`GymConfig::stock_joint_reads`], or an env whose joints the indexed reader does not
    /// take).
    pub fn joint_reads(&self) -> &str {
        &self.joint_reads
    }

    /// Steps per second of a plain Python loop over the same environment (zero actions).
    pub fn python_loop_rate(&mut self, steps: usize) -> Result<f64, SimError> {
        let secs: f64 = with_python(&format!("{} python loop", self.spec.name), |py| {
            self.env
                .bind(py)
                .call_method1("bench", (steps, 0u64))?
                .extract()
        })?;
        self.clock.stop();
        Ok(steps as f64 / secs.max(1e-12))
    }

    /// The environment's own reward for goal pairs (rows), to check [`EnvSpec::compute_reward`].
    pub fn env_compute_reward(
        &self,
        achieved: &[Vec<f64>],
        desired: &[Vec<f64>],
    ) -> Result<Vec<f64>, SimError> {
        let (a, d) = (achieved.to_vec(), desired.to_vec());
        Ok(with_python(
            &format!("{} compute_reward", self.spec.name),
            |py| {
                self.env
                    .bind(py)
                    .call_method1("compute_reward", (a, d))?
                    .extract()
            },
        )?)
    }
}

struct GymFacts {
    observation_dim: usize,
    goal_dim: usize,
    action_dim: usize,
    max_action: f64,
    horizon: usize,
    dt_secs: f64,
    kind: String,
    distance_threshold: f64,
    rotation_threshold: f64,
    target_position: String,
    target_rotation: String,
    /// Half-width of the target box (Fetch tasks); 0 when the env has none.
    target_range: f64,
    joint_reads: String,
}

fn obs_from(v: &[Vec<f64>]) -> Obs {
    Obs {
        observation: v[0].clone(),
        achieved_goal: v[1].clone(),
        desired_goal: v[2].clone(),
    }
}

impl GoalEnv for GymEnv {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn reset(&mut self, seed: u64) -> Result<Obs, SimError> {
        let v: Vec<Vec<f64>> = with_python(&format!("{} reset", self.spec.name), |py| {
            self.env.bind(py).call_method1("reset", (seed,))?.extract()
        })?;
        self.clock.start();
        if self.teleop.is_some() {
            let start = self.object_and_goal().map(|(p, _, _)| p);
            let targets = self.joint_positions()?;
            if let Some(t) = self.teleop.as_mut() {
                t.object_start = start;
                t.targets = targets;
            }
        }
        Ok(obs_from(&v))
    }

    /// The env's own default camera (MuJoCo offscreen; headless through EGL unless
    /// `MUJOCO_GL` says otherwise); at most the model's offscreen size (480 x 480 here).
    fn render(&mut self, width: usize, height: usize) -> Result<Image, SimError> {
        let (rgb, width, height): (Vec<u8>, usize, usize) =
            with_python(&format!("{} render", self.spec.name), |py| {
                let out = self.env.bind(py).call_method1("render", (width, height))?;
                Ok((
                    out.get_item(0)?.extract()?,
                    out.get_item(1)?.extract()?,
                    out.get_item(2)?.extract()?,
                ))
            })?;
        Ok(Image { width, height, rgb })
    }

    fn write_scene(&mut self, cache: &Path) -> Result<Option<SceneModel>, SimError> {
        let root = cache.to_string_lossy().into_owned();
        let (urdf, hash): (String, String) =
            with_python(&format!("{} scene model", self.spec.name), |py| {
                let v: Vec<String> = self
                    .env
                    .bind(py)
                    .call_method1("write_scene", (root,))?
                    .extract()?;
                Ok((v[1].clone(), v[2].clone()))
            })?;
        Ok(Some(SceneModel {
            urdf: PathBuf::from(urdf),
            asset_dirs: vec!["meshes".into()],
            hash,
        }))
    }

    fn scene_poses(&mut self) -> Result<Vec<LinkPose>, SimError> {
        self.scene_poses_now()
    }

    fn step(&mut self, action: &[f64]) -> Result<Step, SimError> {
        self.clock.guard_action(&self.spec, action)?;
        let a = crate::env::clip_action(action, self.spec.max_action);
        let (o, r, success, terminated, truncated) =
            with_python(&format!("{} step", self.spec.name), |py| {
                let out = self.env.bind(py).call_method1("step", (a,))?;
                let o: Vec<Vec<f64>> = vec![
                    out.get_item(0)?.extract()?,
                    out.get_item(1)?.extract()?,
                    out.get_item(2)?.extract()?,
                ];
                Ok((
                    o,
                    out.get_item(3)?.extract::<f64>()?,
                    out.get_item(4)?.extract::<bool>()?,
                    out.get_item(5)?.extract::<bool>()?,
                    out.get_item(6)?.extract::<bool>()?,
                ))
            })?;
        // The reward and success are the protocol's (compute_reward, with the spec facts read
        // from the env); the env's own are the same function (tests/envs.rs checks it on
        // relabelled goals) and are not used. Its time limit is the horizon.
        let _ = (r, success, truncated);
        Ok(self.clock.finish(&self.spec, obs_from(&o), terminated))
    }
}

impl Drop for GymEnv {
    fn drop(&mut self) {
        let _ = with_python("closing a gym env", |py| {
            self.env.bind(py).call_method0("close")?;
            Ok(())
        });
    }
}
