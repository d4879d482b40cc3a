//! Tasks a hand can be teleoperated in: what a teleop session needs of a task beyond
//! [`GoalEnv`] (stepping with the retargeter's joint targets, the object and its goal, the
//! hand's links for the viewer). The PyBullet Shadow tasks implement it ([`ShadowEnv`]), and
//! `dexlfd_teleop::session::Session` drives any implementation.

use nalgebra::Isometry3;

use crate::env::{GoalEnv, SimError, Step};
use crate::robot::ShadowModel;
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

    /// The hand model's files (URDF, meshes, hash), which a dataset keeps for its viewer.
    fn hand_model(&self) -> &ShadowModel;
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
    fn hand_model(&self) -> &ShadowModel {
        self.model_files()
    }
}
