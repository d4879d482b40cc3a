//! Tasks a hand can be teleoperated in: what a teleop session needs of a task beyond
//! [`GoalEnv`] (stepping with the retargeter's joint targets, the object and its goal, the
//! hand's links for the viewer). The PyBullet Shadow tasks implement it ([`ShadowEnv`]), as do
//! Gymnasium-Robotics' Shadow hand tasks (`gym:HandManipulate*`, [`GymEnv`] once
//! [`GymEnv::teleoperable`]), and `dexlfd_teleop::session::Session` drives any of them.

use nalgebra::Isometry3;

use nalgebra::{Quaternion, Translation3, UnitQuaternion};

use crate::env::{GoalEnv, SceneModel, SimError, Step};
use crate::gym::GymEnv;
use crate::registry::{parse, scene_cache, shadow_config, shadow_task};
use crate::shadow::ShadowEnv;

/// A goal task driven by a hand's joint targets.
pub trait TeleopEnv: GoalEnv {
    /// Steps with joint targets (radians, the hand model's joint order, as the retargeter
    /// writes them). Returns the step and the normalised action that was applied (the
    /// targets clamped into the limits, coupled joints as the actuators drive them).
    fn step_joint_targets(&mut self, targets: &[f64]) -> Result<(Step, Vec<f64>), SimError>;

    /// The joint targets a normalised action means (for an operator that decides in the
    /// task's action space and moves a hand).
    fn action_to_targets(&self, action: &[f64]) -> Vec<f64>;

    /// The joint targets last sent, radians.
    fn joint_targets(&self) -> &[f64];

    /// The measured joint positions, radians.
    fn joint_positions(&self) -> Vec<f64>;

    /// The object's pose (position, orientation x, y, z, w), for tasks with an object.
    fn object_pose(&self) -> Option<([f64; 3], [f64; 4])>;

    /// Whether the object is still held; `None` for tasks without an object.
    fn object_held(&self) -> Option<bool>;

    /// The goal orientation (x, y, z, w) of the object, where the goal is one.
    fn goal_orientation(&self) -> Option<[f64; 4]>;

    /// Every link's transform from its parent, the first from `world`:
    /// `(parent, child, parent_from_child)`.
    fn link_transforms(&self) -> Vec<(String, String, Isometry3<f64>)>;

    /// The model files whose links [`TeleopEnv::link_transforms`] names (URDF, meshes, hash),
    /// which a dataset keeps for its viewer: the hand's, or the whole scene's.
    fn model_files(&mut self) -> Result<SceneModel, SimError>;
}

/// The Gymnasium-Robotics id of a `gym:HandManipulate*` task (the ones with the Shadow hand).
fn gym_hand_task(task: &str) -> Option<&str> {
    task.strip_prefix("gym:")
        .filter(|id| id.starts_with("HandManipulate"))
}

/// Whether [`make_teleop`] makes `task`: a `shadow-` task or a Gymnasium-Robotics
/// `HandManipulate` task.
pub fn is_teleop_task(task: &str) -> bool {
    shadow_task(task).is_some() || gym_hand_task(task).is_some()
}

/// A task to teleoperate, with its configuration in force (every field, as datasets record
/// it). `hand_joints` are the retargeter's joints in its order, the layout of the joint
/// targets the task will be stepped with.
pub fn make_teleop(
    task: &str,
    config: &serde_json::Value,
    hand_joints: &[String],
) -> Result<(Box<dyn TeleopEnv>, serde_json::Value), SimError> {
    if let Some(t) = shadow_task(task) {
        let cfg = shadow_config(t, config)?;
        let value = config_value(task, &cfg)?;
        return Ok((Box::new(ShadowEnv::new(t, cfg)?), value));
    }
    if let Some(id) = gym_hand_task(task) {
        let cfg = parse::<crate::gym::GymConfig>(task, config)?;
        let value = config_value(task, &cfg)?;
        let mut env = GymEnv::with_config(id, &cfg)?;
        env.teleoperable(hand_joints)?;
        return Ok((Box::new(env), value));
    }
    Err(SimError::Unsupported {
        task: task.into(),
        what:
            "teleoperation (the hand tasks: shadow-block-rotate-z, shadow-block-rotate-parallel, \
               shadow-block-rotate-xyz, shadow-block-thesis, shadow-reach, gym:HandManipulate*)"
                .into(),
    })
}

/// A task configuration as the JSON a dataset records.
fn config_value(task: &str, config: &impl serde::Serialize) -> Result<serde_json::Value, SimError> {
    serde_json::to_value(config).map_err(|e| SimError::Config {
        task: task.into(),
        field: "config".into(),
        message: e.to_string(),
    })
}

impl TeleopEnv for ShadowEnv {
    fn step_joint_targets(&mut self, targets: &[f64]) -> Result<(Step, Vec<f64>), SimError> {
        ShadowEnv::step_joint_targets(self, targets)
    }
    fn action_to_targets(&self, action: &[f64]) -> Vec<f64> {
        ShadowEnv::action_to_targets(self, action)
    }
    fn joint_targets(&self) -> &[f64] {
        ShadowEnv::joint_targets(self)
    }
    fn joint_positions(&self) -> Vec<f64> {
        ShadowEnv::joint_positions(self)
    }
    fn object_pose(&self) -> Option<([f64; 3], [f64; 4])> {
        self.block_pose()
    }
    fn object_held(&self) -> Option<bool> {
        self.block_in_hand()
    }
    fn goal_orientation(&self) -> Option<[f64; 4]> {
        self.target_orientation()
    }
    fn link_transforms(&self) -> Vec<(String, String, Isometry3<f64>)> {
        ShadowEnv::link_transforms(self)
    }
    fn model_files(&mut self) -> Result<SceneModel, SimError> {
        let m = ShadowEnv::model_files(self);
        Ok(SceneModel {
            urdf: m.urdf.clone(),
            asset_dirs: vec!["meshes".into()],
            hash: m.hash.clone(),
        })
    }
}

/// Gymnasium-Robotics' Shadow hand, driven through its actuators' absolute position controls
/// (`python/dexlfd_py/gym_env.py`, `teleop_setup`). Its links are the scene model's
/// ([`GoalEnv::write_scene`]), each placed from `world`.
impl TeleopEnv for GymEnv {
    fn step_joint_targets(&mut self, targets: &[f64]) -> Result<(Step, Vec<f64>), SimError> {
        let action = self.targets_to_action(targets)?;
        let step = GoalEnv::step(self, &action)?;
        Ok((step, action))
    }
    fn action_to_targets(&self, action: &[f64]) -> Vec<f64> {
        GymEnv::action_to_targets(self, action).unwrap_or_default()
    }
    fn joint_targets(&self) -> &[f64] {
        self.teleop_targets()
    }
    fn joint_positions(&self) -> Vec<f64> {
        GymEnv::joint_positions(self).unwrap_or_default()
    }
    fn object_pose(&self) -> Option<([f64; 3], [f64; 4])> {
        self.object_and_goal().map(|(p, q, _)| (p, q))
    }
    fn object_held(&self) -> Option<bool> {
        self.object_held_now()
    }
    fn goal_orientation(&self) -> Option<[f64; 4]> {
        self.object_and_goal().map(|(_, _, g)| g)
    }
    fn link_transforms(&self) -> Vec<(String, String, Isometry3<f64>)> {
        self.scene_poses_now()
            .unwrap_or_default()
            .into_iter()
            .map(|p| {
                let [x, y, z, w] = p.orientation_xyzw;
                let t = Translation3::new(p.position[0], p.position[1], p.position[2]);
                let r = UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z));
                ("world".to_string(), p.link, Isometry3::from_parts(t, r))
            })
            .collect()
    }
    fn model_files(&mut self) -> Result<SceneModel, SimError> {
        let cache = scene_cache();
        GoalEnv::write_scene(self, &cache)?.ok_or_else(|| SimError::Unsupported {
            task: self.spec().name.clone(),
            what: "a scene model".into(),
        })
    }
}
