//! The PyBullet Shadow hand tasks (thesis section 4.3.1): `shadow-block-rotate` in three
//! variants, the thesis's own block task `shadow-block-thesis`, and `shadow-reach`.
//!
//! The hand is dexlfd's generated URDF, fixed at the mount pose of the Gymnasium-Robotics
//! MJCF (palm up). PyBullet (through the embedded runtime) builds the scene and steps the
//! physics; everything else is here: goal sampling, observations, rewards.
//!
//! **Actions** are the 20 actuated joint targets normalised to `[-1, 1]`:
//! `q_target = centre + a * half_range` per joint (Gymnasium-Robotics' absolute control;
//! `a = 0` is the middle of every range, the *neutral pose*); J1 of the first, middle, ring and
//! little fingers gets J2's target (the coupling). **Joint-target control** (teleop):
//! [`ShadowEnv::step_joint_targets`] takes 24 targets in radians, clamps them into the limits,
//! replaces each J1 target by its J2 target, and records the equivalent normalised action.
//!
//! `shadow-block-rotate-{z,parallel,xyz}`: a 5 cm block (567 kg/m^3, as in the MJCF) lies in
//! the palm at a random initial orientation; the target orientation is random about z (`z`),
//! random about z composed with one of the 24 face-aligned rotations (`parallel`), or uniform
//! (`xyz`). Success: rotation angle to the target under 0.1 rad. 99 steps of 0.04 s.
//! Observation (53): 20 actuated joint positions, 20 velocities, block position (3),
//! orientation (w, x, y, z), linear and angular velocity. Goals (7): block position and
//! orientation (w, x, y, z); the distance compares orientations only.
//!
//! `shadow-block-thesis`: the task of the PyBullet environment the thesis cites for its
//! teleoperation study ([121], `szahlner/shadowhand-gym`, read for its facts): the block
//! (4 cm, 0.5 kg, friction 5) starts at a random axis-angle orientation (axis uniform in
//! `[-1, 1]^3`, angle uniform in `[-pi, pi]`) 7.5 cm above the palm and falls into the hand
//! during the episode (no settling); the target is fixed, Euler (0, 0, 0); the distance
//! ignores the pitch ([`GoalDistance::RotationIgnoringPitch`]); success under the thesis's
//! 0.1 rad (that environment's own default is 0.05). Observations and goals as above. The
//! hand stays on this crate's mount (the Gymnasium-Robotics MJCF's, palm up): that
//! environment mounts its own URDF, whose frames differ from ours.
//!
//! `shadow-reach`: move the five fingertips to the positions they have in a random joint
//! configuration. Goal (15): fingertip positions in the world. Success: Euclidean norm of the
//! 15-vector difference under `reach_threshold_m`. Observation (55): joint positions,
//! velocities, achieved goal. 50 steps.

use std::path::PathBuf;

use dexlfd_robot::{shadow, Coupling, Kinematics, RobotModel};
use nalgebra::{Isometry3, Quaternion, UnitQuaternion, Vector3};
use pyo3::prelude::*;
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::env::{
    clip_action, EnvSpec, EpisodeClock, GoalDistance, GoalEnv, Image, Obs, SimError, Step,
};
use dexlfd_python::{import_module, with_python, Module};

/// `python/dexlfd_py/shadow_scene.py`.
const SHADOW_SCENE: Module = Module {
    name: "dexlfd_shadow_scene",
    file: "python/dexlfd_py/shadow_scene.py",
    code: include_str!("../../python/dexlfd_py/shadow_scene.py"),
};
use crate::robot::{shadow_model, ModelSource, ShadowModel};

mod orientation;

use orientation::*;

/// Which orientations the block task samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RotateVariant {
    Z,
    Parallel,
    Xyz,
    /// `shadow-block-thesis`: random axis-angle start dropped from above, fixed target.
    Thesis,
}

/// Which Shadow task.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShadowTask {
    BlockRotate(RotateVariant),
    Reach,
}

impl ShadowTask {
    pub fn name(self) -> &'static str {
        match self {
            ShadowTask::BlockRotate(RotateVariant::Z) => "shadow-block-rotate-z",
            ShadowTask::BlockRotate(RotateVariant::Parallel) => "shadow-block-rotate-parallel",
            ShadowTask::BlockRotate(RotateVariant::Xyz) => "shadow-block-rotate-xyz",
            ShadowTask::BlockRotate(RotateVariant::Thesis) => "shadow-block-thesis",
            ShadowTask::Reach => "shadow-reach",
        }
    }
}

/// Physics and task settings, with the defaults documented per field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ShadowConfig {
    /// Half the block's edge, metres (default: the MJCF block,
    /// [`shadow::BLOCK_HALF_EXTENT_M`]).
    pub block_half_extent_m: f64,
    /// Block mass, kg (567 kg/m^3 x 0.05^3, the MJCF's density).
    pub block_mass_kg: f64,
    /// Coulomb friction of the block and of the hand (MuJoCo's default sliding friction: 1).
    pub block_friction: f64,
    pub hand_friction: f64,
    /// Torsional and rolling friction of the block (MuJoCo's defaults: 0.005, 0.0001).
    pub block_spinning_friction: f64,
    pub block_rolling_friction: f64,
    /// Physics step, seconds, and physics steps per control step (10 x 0.004 = 0.04 s).
    pub timestep_secs: f64,
    pub substeps: usize,
    /// Constraint solver iterations per physics step.
    pub solver_iterations: usize,
    /// PyBullet position-motor gains (dimensionless) and joint damping (N m s/rad).
    /// `position_gain` 0.02 is the largest gain (of 0.01-0.1 tried) at which the thesis's
    /// exploration noise (Gaussian 0.2, 30% random actions) leaves the block in the palm in 20
    /// of 20 episodes of 99 steps, as Gymnasium-Robotics' MuJoCo hand does (20 of 20); a
    /// joint's response to a new target is then somewhat slower than the MJCF actuators' (first
    /// finger's MCP joint: 26%, 48%, 65% of the way after 1, 2, 3 steps, MuJoCo 33%, 66%,
    /// 82%). At the earlier 0.1 the block left the palm in 20 of 20 such episodes, after 12-37
    /// steps (REPRODUCTION.md, "teleop").
    pub position_gain: f64,
    pub velocity_gain: f64,
    pub joint_damping: f64,
    /// Control steps per episode (block: 99, reach: 50 when left at 0).
    pub horizon: usize,
    /// Control steps the block settles at the neutral pose before an episode starts
    /// (`shadow-block-thesis`: 0, the block falls during the episode).
    pub settle_steps: usize,
    /// Height of the block's centre above the palm surface when it is placed, metres; 0 (the
    /// default): its lowest corner 1 mm above the palm. `shadow-block-thesis`: 0.075.
    pub drop_height_m: f64,
    /// Block-rotate success threshold, radians (thesis: 0.1).
    pub rotation_threshold_rad: f64,
    /// `shadow-block-rotate-z` only. 0 (the default): the target yaw is uniform over the full
    /// circle and independent of the start, as in Gymnasium-Robotics' `RotateZ`; the block
    /// settles tilted by the palm (about 0.15-0.3 rad), so success needs it levelled as well as
    /// turned. `r > 0`: the target is the settled block turned about its own z axis (the palm
    /// normal) by an angle uniform in `[-r, r]`, so only the turn is asked for and `r` sets how
    /// far (a narrower goal range; REPRODUCTION.md, "teleop").
    pub relative_target_max_rad: f64,
    /// Reach success threshold on the 15-dim fingertip difference, metres.
    pub reach_threshold_m: f64,
    /// Where the block is dropped in the world: x, y of the palm centre and the height of
    /// the palm surface (the MJCF's block start is (1, 0.87, 0.2)).
    pub block_x: f64,
    pub block_y: f64,
    pub palm_surface_z: f64,
    /// Robot model source (default: the venv's gymnasium-robotics Shadow hand).
    pub mjcf: Option<PathBuf>,
    pub data_dir: Option<PathBuf>,
}

impl Default for ShadowConfig {
    fn default() -> Self {
        ShadowConfig {
            block_half_extent_m: shadow::BLOCK_HALF_EXTENT_M,
            block_mass_kg: 567.0 * 0.05 * 0.05 * 0.05,
            block_friction: 1.0,
            hand_friction: 1.0,
            block_spinning_friction: 0.005,
            block_rolling_friction: 0.0001,
            timestep_secs: 0.004,
            substeps: 10,
            solver_iterations: 30,
            position_gain: 0.02,
            velocity_gain: 1.0,
            joint_damping: 0.1,
            horizon: 0,
            settle_steps: 10,
            drop_height_m: 0.0,
            rotation_threshold_rad: 0.1,
            relative_target_max_rad: 0.0,
            reach_threshold_m: 0.02,
            block_x: 1.0,
            block_y: 0.87,
            palm_surface_z: 0.150,
            mjcf: None,
            data_dir: None,
        }
    }
}

impl ShadowConfig {
    /// The task's defaults: [`ShadowConfig::default`], except for `shadow-block-thesis`'s
    /// block (4 cm, 0.5 kg, friction 5), dropped 7.5 cm above the palm without settling.
    pub fn for_task(task: ShadowTask) -> Self {
        let base = ShadowConfig::default();
        match task {
            ShadowTask::BlockRotate(RotateVariant::Thesis) => ShadowConfig {
                block_half_extent_m: 0.02,
                block_mass_kg: 0.5,
                block_friction: 5.0,
                settle_steps: 0,
                drop_height_m: 0.075,
                ..base
            },
            _ => base,
        }
    }
}

/// A PyBullet Shadow hand task.
pub struct ShadowEnv {
    task: ShadowTask,
    cfg: ShadowConfig,
    spec: EnvSpec,
    model: ShadowModel,
    kin: Kinematics,
    coupling: Coupling,
    /// Actuated limits (from the leaders' ranges).
    lo: Vec<f64>,
    hi: Vec<f64>,
    tips: Vec<usize>,
    scene: Py<PyAny>,
    state: Vec<f64>,
    targets: Vec<f64>,
    /// The neutral pose's joint targets ([`neutral_targets`]), what every reset starts from.
    neutral: Vec<f64>,
    desired: Vec<f64>,
    clock: EpisodeClock,
}

fn config_err(task: ShadowTask, field: &str, message: &str) -> SimError {
    SimError::Config {
        task: task.name().into(),
        field: field.into(),
        message: message.into(),
    }
}

impl ShadowEnv {
    /// Builds the scene (generating the robot model if needed).
    pub fn new(task: ShadowTask, mut cfg: ShadowConfig) -> Result<Self, SimError> {
        if cfg.horizon == 0 {
            cfg.horizon = match task {
                ShadowTask::BlockRotate(_) => 99,
                ShadowTask::Reach => 50,
            };
        }
        if cfg.substeps == 0 || cfg.timestep_secs.is_nan() || cfg.timestep_secs <= 0.0 {
            return Err(config_err(
                task,
                "substeps/timestep_secs",
                "must be positive",
            ));
        }
        if cfg.drop_height_m.is_nan() || cfg.drop_height_m < 0.0 {
            return Err(config_err(task, "drop_height_m", "must be 0 or positive"));
        }
        if !(cfg.block_half_extent_m > 0.0 && cfg.block_mass_kg > 0.0) {
            return Err(config_err(
                task,
                "block_half_extent_m/block_mass_kg",
                "must be positive",
            ));
        }
        let r = cfg.relative_target_max_rad;
        if !(0.0..=std::f64::consts::PI).contains(&r) {
            return Err(config_err(
                task,
                "relative_target_max_rad",
                "must be in [0, pi] (0: the full-circle target of Gymnasium-Robotics' RotateZ)",
            ));
        }
        if r > 0.0 && task != ShadowTask::BlockRotate(RotateVariant::Z) {
            return Err(config_err(
                task,
                "relative_target_max_rad",
                "applies to shadow-block-rotate-z only",
            ));
        }
        let model = shadow_model(&ModelSource {
            mjcf: cfg.mjcf.clone(),
            data_dir: cfg.data_dir.clone(),
        })?;
        let kin = Kinematics::new(&model.model);
        let coupling = Coupling::new(&model.model);
        let full = coupling.actuated_full_indices();
        let lo: Vec<f64> = full.iter().map(|&f| kin.lower()[f]).collect();
        let hi: Vec<f64> = full.iter().map(|&f| kin.upper()[f]).collect();
        let tips = shadow::FINGERTIPS
            .iter()
            .map(|t| kin.link_id(t))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| SimError::Robot(e.to_string()))?;
        let dt = cfg.timestep_secs * cfg.substeps as f64;
        let spec = match task {
            ShadowTask::BlockRotate(v) => EnvSpec {
                name: task.name().into(),
                observation_dim: 53,
                action_dim: 20,
                goal_dim: 7,
                horizon: cfg.horizon,
                dt_secs: dt,
                goal_distance: if v == RotateVariant::Thesis {
                    GoalDistance::RotationIgnoringPitch
                } else {
                    GoalDistance::RotationAngle
                },
                success_threshold: cfg.rotation_threshold_rad,
                max_action: 1.0,
                // The targets' range: the full circle, or [-r, r] about the settled block's
                // own z axis (`relative_target_max_rad`); Goal-SGAIL scales C_comb by it. The
                // thesis task's target is fixed, its starts cover the full circle: the
                // thesis's own C_comb for it (1.0) is what the full circle gives.
                goal_width: if cfg.relative_target_max_rad > 0.0 {
                    2.0 * cfg.relative_target_max_rad
                } else {
                    std::f64::consts::TAU
                },
            },
            ShadowTask::Reach => EnvSpec {
                name: task.name().into(),
                observation_dim: 55,
                action_dim: 20,
                goal_dim: 15,
                horizon: cfg.horizon,
                dt_secs: dt,
                goal_distance: GoalDistance::Euclidean,
                success_threshold: cfg.reach_threshold_m,
                max_action: 1.0,
                goal_width: 0.0,
            },
        };
        let scene = make_scene(task, &cfg, &model)?;
        let neutral = neutral_targets(&model.model);
        Ok(ShadowEnv {
            task,
            cfg,
            spec,
            model,
            kin,
            coupling,
            lo,
            hi,
            tips,
            scene,
            state: Vec::new(),
            targets: neutral.clone(),
            neutral,
            desired: Vec::new(),
            clock: EpisodeClock::default(),
        })
    }

    /// The robot model in use.
    pub fn robot(&self) -> &RobotModel {
        &self.model.model
    }

    /// The generated model files (URDF path, hash, mount pose).
    pub fn model_files(&self) -> &ShadowModel {
        &self.model
    }

    /// Kinematics of the hand (for link transforms and the like).
    pub fn kinematics(&self) -> &Kinematics {
        &self.kin
    }

    pub fn config(&self) -> &ShadowConfig {
        &self.cfg
    }

    /// The 24 measured joint positions, radians.
    pub fn joint_positions(&self) -> Vec<f64> {
        self.state
            .get(..24)
            .map(<[f64]>::to_vec)
            .unwrap_or_default()
    }

    /// The 24 joint targets last sent, radians.
    pub fn joint_targets(&self) -> &[f64] {
        &self.targets
    }

    /// The block pose (position, orientation x, y, z, w), if the task has a block.
    pub fn block_pose(&self) -> Option<([f64; 3], [f64; 4])> {
        match self.task {
            ShadowTask::BlockRotate(_) if self.state.len() >= 61 => {
                let s = &self.state[48..];
                Some(([s[0], s[1], s[2]], [s[3], s[4], s[5], s[6]]))
            }
            _ => None,
        }
    }

    /// Whether the block is still in the hand: its centre has not sunk more than one block
    /// edge below the palm surface and is within 0.1 m (horizontally) of where it was
    /// dropped. `None` for tasks without a block.
    pub fn block_in_hand(&self) -> Option<bool> {
        let (p, _) = self.block_pose()?;
        let h = self.cfg.block_half_extent_m;
        let dx = p[0] - self.cfg.block_x;
        let dy = p[1] - self.cfg.block_y;
        Some(p[2] >= self.cfg.palm_surface_z - 2.0 * h && (dx * dx + dy * dy).sqrt() <= 0.1)
    }

    /// The target orientation (x, y, z, w) of the block task.
    pub fn target_orientation(&self) -> Option<[f64; 4]> {
        match self.task {
            ShadowTask::BlockRotate(_) if self.desired.len() == 7 => Some([
                self.desired[4],
                self.desired[5],
                self.desired[6],
                self.desired[3],
            ]),
            _ => None,
        }
    }

    /// Normalised action -> the 24 joint targets (coupling applied).
    pub fn action_to_targets(&self, action: &[f64]) -> Vec<f64> {
        let a = clip_action(action, 1.0);
        let act: Vec<f64> = a
            .iter()
            .zip(self.lo.iter().zip(&self.hi))
            .map(|(a, (l, h))| 0.5 * (l + h) + a * 0.5 * (h - l))
            .collect();
        self.coupling.expand(&act)
    }

    /// 24 joint targets -> (the targets actually used, the equivalent normalised action):
    /// clamped into the limits, each J1 replaced by its J2.
    pub fn targets_to_action(&self, targets: &[f64]) -> Result<(Vec<f64>, Vec<f64>), SimError> {
        crate::env::check_joint_targets(&self.spec.name, targets, self.coupling.full_count())?;
        let act: Vec<f64> = self
            .coupling
            .actuated_of(targets)
            .iter()
            .zip(self.lo.iter().zip(&self.hi))
            .map(|(q, (l, h))| q.clamp(*l, *h))
            .collect();
        let action = act
            .iter()
            .zip(self.lo.iter().zip(&self.hi))
            .map(|(q, (l, h))| {
                if h > l {
                    2.0 * (q - l) / (h - l) - 1.0
                } else {
                    0.0
                }
            })
            .collect();
        Ok((self.coupling.expand(&act), action))
    }

    /// Steps with 24 joint targets (teleop). Returns the step and the normalised action that
    /// was applied.
    pub fn step_joint_targets(&mut self, targets: &[f64]) -> Result<(Step, Vec<f64>), SimError> {
        let (targets, action) = self.targets_to_action(targets)?;
        let step = self.advance(targets)?;
        Ok((step, action))
    }

    /// Steps per second of a plain Python loop over this env's PyBullet scene (the same
    /// physics work as [`GoalEnv::step`], without dexlfd around it), after a reset.
    pub fn python_loop_rate(&mut self, steps: usize) -> Result<f64, SimError> {
        self.reset(0)?;
        let (targets, substeps) = (self.targets.clone(), self.cfg.substeps);
        let secs: f64 = self.call_scene("python loop", move |s| {
            s.call_method1("bench", (targets, substeps, steps))
        })?;
        Ok(steps as f64 / secs.max(1e-12))
    }

    /// Every link's transform from its parent (root placed at the mount pose), for viewers:
    /// `(parent, child, parent_from_child)`, the first from `world`.
    pub fn link_transforms(&self) -> Vec<(String, String, Isometry3<f64>)> {
        let q = self.joint_positions();
        let Ok(poses) = self.kin.forward(&q) else {
            return Vec::new();
        };
        let names = self.kin.link_names();
        let mut out = vec![(
            "world".to_string(),
            names[0].clone(),
            self.model.world_from_root,
        )];
        for (p, c, t) in self.kin.parent_transforms(&poses) {
            out.push((names[p].clone(), names[c].clone(), t));
        }
        out
    }

    fn call_scene<R>(
        &self,
        what: &str,
        f: impl for<'py> FnOnce(&Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>>,
    ) -> Result<R, SimError>
    where
        R: for<'py> pyo3::conversion::FromPyObjectOwned<'py>,
    {
        let r = with_python(&format!("{} {what}", self.spec.name), |py| {
            let scene = self.scene.bind(py);
            f(scene)?.extract::<R>().map_err(Into::into)
        })?;
        Ok(r)
    }

    fn advance(&mut self, targets: Vec<f64>) -> Result<Step, SimError> {
        self.clock.guard(&self.spec)?;
        let substeps = self.cfg.substeps;
        let t2 = targets.clone();
        self.state = self.call_scene("step", move |s| {
            s.call_method1("step", (t2, substeps))?;
            s.call_method0("state")
        })?;
        self.targets = targets;
        Ok(self.clock.finish(&self.spec, self.obs(), false))
    }

    fn fingertips_world(&self, q: &[f64]) -> Vec<f64> {
        let Ok(poses) = self.kin.forward(q) else {
            return vec![f64::NAN; 15];
        };
        self.tips
            .iter()
            .flat_map(|&l| {
                let p = (self.model.world_from_root * poses[l]).translation.vector;
                [p.x, p.y, p.z]
            })
            .collect()
    }

    fn obs(&self) -> Obs {
        let full = self.coupling.actuated_full_indices();
        let q = &self.state[..24];
        let qd = &self.state[24..48];
        let mut o: Vec<f64> = full
            .iter()
            .map(|&f| q[f])
            .chain(full.iter().map(|&f| qd[f]))
            .collect();
        let achieved = match self.task {
            ShadowTask::BlockRotate(_) => {
                let s = &self.state[48..61];
                // PyBullet quaternions are x, y, z, w; goals are w first (Gymnasium-Robotics).
                let pose = vec![s[0], s[1], s[2], s[6], s[3], s[4], s[5]];
                o.extend_from_slice(&pose);
                o.extend_from_slice(&s[7..13]);
                pose
            }
            ShadowTask::Reach => {
                let tips = self.fingertips_world(q);
                o.extend_from_slice(&tips);
                tips
            }
        };
        Obs {
            observation: o,
            achieved_goal: achieved,
            desired_goal: self.desired.clone(),
        }
    }
}

/// The 24 joint targets of the neutral pose of `model` (the zero action: the middle of every
/// actuated joint's range, each J1 at its J2's target), as [`ShadowEnv`] resets to.
pub fn neutral_targets(model: &RobotModel) -> Vec<f64> {
    let kin = Kinematics::new(model);
    let coupling = Coupling::new(model);
    let mid: Vec<f64> = coupling
        .actuated_full_indices()
        .iter()
        .map(|&f| 0.5 * (kin.lower()[f] + kin.upper()[f]))
        .collect();
    coupling.expand(&mid)
}

fn make_scene(
    task: ShadowTask,
    cfg: &ShadowConfig,
    model: &ShadowModel,
) -> Result<Py<PyAny>, SimError> {
    let names: Vec<String> = shadow::JOINT_NAMES.iter().map(|s| s.to_string()).collect();
    let effort: Vec<f64> = model
        .model
        .dof_joints()
        .iter()
        .map(|&j| {
            model.model.joints[j]
                .limits
                .map(|l| l.effort)
                .filter(|e| *e > 0.0)
                .unwrap_or(1.0)
        })
        .collect();
    let t = model.world_from_root.translation.vector;
    let r = model.world_from_root.rotation;
    let urdf = model.urdf.to_string_lossy().into_owned();
    let block = matches!(task, ShadowTask::BlockRotate(_));
    let scene = with_python(&format!("{} scene", task.name()), |py| {
        let m = import_module(py, &SHADOW_SCENE)?;
        let c = pyo3::types::PyDict::new(py);
        c.set_item("timestep", cfg.timestep_secs)?;
        c.set_item("solver_iterations", cfg.solver_iterations)?;
        c.set_item("joint_damping", cfg.joint_damping)?;
        c.set_item("hand_friction", cfg.hand_friction)?;
        c.set_item("max_forces", effort.clone())?;
        c.set_item("position_gains", vec![cfg.position_gain; 24])?;
        c.set_item("velocity_gains", vec![cfg.velocity_gain; 24])?;
        if block {
            c.set_item("block_half_extents_m", vec![cfg.block_half_extent_m; 3])?;
            c.set_item("block_mass_kg", cfg.block_mass_kg)?;
            c.set_item("block_friction", cfg.block_friction)?;
            c.set_item("block_spinning_friction", cfg.block_spinning_friction)?;
            c.set_item("block_rolling_friction", cfg.block_rolling_friction)?;
        }
        let s = m.getattr("ShadowScene")?.call1((
            urdf,
            names,
            vec![t.x, t.y, t.z],
            vec![r.i, r.j, r.k, r.w],
            c,
        ))?;
        Ok(s.unbind())
    })?;
    Ok(scene)
}

impl GoalEnv for ShadowEnv {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn reset(&mut self, seed: u64) -> Result<Obs, SimError> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let neutral = self.neutral.clone();
        let (block_pos, block_orn) = match self.task {
            ShadowTask::BlockRotate(v) => {
                let q = sample_orientation(v, &mut rng);
                let m = q.to_rotation_matrix();
                // Lowest corner just above the palm surface, or the centre dropped from
                // `drop_height_m`.
                let h = self.cfg.block_half_extent_m;
                let extent_z = h * (m[(2, 0)].abs() + m[(2, 1)].abs() + m[(2, 2)].abs());
                let z = if self.cfg.drop_height_m > 0.0 {
                    self.cfg.drop_height_m
                } else {
                    extent_z + 0.001
                };
                (
                    [
                        self.cfg.block_x,
                        self.cfg.block_y,
                        self.cfg.palm_surface_z + z,
                    ],
                    [q.i, q.j, q.k, q.w],
                )
            }
            ShadowTask::Reach => ([0.0; 3], [0.0, 0.0, 0.0, 1.0]),
        };
        let (n2, bp, bo) = (neutral.clone(), block_pos.to_vec(), block_orn.to_vec());
        let substeps = self.cfg.substeps;
        let settle = if matches!(self.task, ShadowTask::BlockRotate(_)) {
            self.cfg.settle_steps
        } else {
            0
        };
        self.state = self.call_scene("reset", move |s| {
            s.call_method1("reset", (n2.clone(), n2.clone(), bp, bo))?;
            for _ in 0..settle {
                s.call_method1("step", (n2.clone(), substeps))?;
            }
            s.call_method0("state")
        })?;
        self.targets = neutral;
        self.desired = match self.task {
            ShadowTask::BlockRotate(v) => {
                let r = self.cfg.relative_target_max_rad;
                let target = if v == RotateVariant::Thesis {
                    // Euler (0, 0, 0).
                    UnitQuaternion::identity()
                } else if r > 0.0 {
                    let (_, [x, y, z, w]) = self.block_pose().expect("a block task has a block");
                    let settled = UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z));
                    let turn = rng.random_range(-r..=r);
                    settled * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), turn)
                } else {
                    sample_orientation(v, &mut rng)
                };
                let p = &self.state[48..51];
                vec![p[0], p[1], p[2], target.w, target.i, target.j, target.k]
            }
            ShadowTask::Reach => {
                let act: Vec<f64> = self
                    .lo
                    .iter()
                    .zip(&self.hi)
                    .map(|(l, h)| if h > l { rng.random_range(*l..*h) } else { *l })
                    .collect();
                let q = self.coupling.expand(&act);
                self.fingertips_world(&q)
            }
        };
        self.clock.start();
        Ok(self.obs())
    }

    fn step(&mut self, action: &[f64]) -> Result<Step, SimError> {
        // `advance` holds the episode guards (shared with `step_joint_targets`).
        self.spec.check_action(action)?;
        let targets = self.action_to_targets(action);
        self.advance(targets)
    }

    fn render(&mut self, width: usize, height: usize) -> Result<Image, SimError> {
        let target = [self.cfg.block_x, self.cfg.block_y, self.cfg.palm_surface_z];
        let eye = [target[0] + 0.2, target[1] - 0.22, target[2] + 0.2];
        let rgb: Vec<u8> = self.call_scene("render", move |s| {
            s.call_method1(
                "render",
                (
                    width,
                    height,
                    eye.to_vec(),
                    target.to_vec(),
                    vec![0.0, 0.0, 1.0],
                    50.0,
                ),
            )
        })?;
        Ok(Image { width, height, rgb })
    }
}

impl Drop for ShadowEnv {
    fn drop(&mut self) {
        let _ = with_python("closing the PyBullet scene", |py| {
            self.scene.bind(py).call_method0("close")?;
            Ok(())
        });
    }
}

/// Rotation from a target-orientation goal vector (w, x, y, z in entries 3..7).
pub fn goal_rotation(goal: &[f64]) -> Option<UnitQuaternion<f64>> {
    (goal.len() >= 7).then(|| {
        UnitQuaternion::from_quaternion(Quaternion::new(goal[3], goal[4], goal[5], goal[6]))
    })
}
