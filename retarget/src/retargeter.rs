//! Human hand keypoints -> Shadow hand joint targets.
//!
//! The human keypoints are put into their canonical wrist frame ([`crate::hand`]), rotated into
//! the robot palm frame by the fixed rotation `palm_from_wrist` (the canonical frame that the
//! same construction gives on the robot's own palm landmarks at its neutral pose), scaled by
//! the operator scale `s`, and matched by robot vectors in the palm frame. The finger joints
//! (18 actuated; J1 follows J2) are found by [`crate::solver`]; the wrist joints come from
//! the palm orientation relative to a calibration frame, or stay neutral.
//!
//! Objectives (each a sum of Huber-robust vector residuals plus `lambda/2 |q - q_prev|^2`):
//! - **Vector**: palm -> fingertip and palm -> middle joint (PIPs, thumb IP) of the robot
//!   against `s *` wrist -> same keypoint of the human.
//! - **DexPilot** (after Handa et al. 2020, "DexPilot"): thumb-tip -> fingertip vectors
//!   (primary), fingertip -> fingertip vectors (secondary) and palm -> fingertip vectors.
//!   When a human thumb-finger distance drops under `project_dist` the pair is *pinching*
//!   (until it rises above `escape_dist`): its robot target becomes a vector of length `eta1`
//!   with weight `pinch_weight`, so the robot closes the pinch that scaling would leave open;
//!   two fingers pinching the thumb together keep `eta2` apart with weight `separate_weight`.
//! - **Position**: palm -> fingertip positions against `wrist_offset + s *` the human ones,
//!   plain least squares (no Huber): for offline data whose keypoints are trusted.

use nalgebra::{Isometry3, Rotation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::hand::{wrist_frame_of, HandError, HandKeypoints, KEYPOINT_COUNT, MIDDLE_JOINTS, TIPS};
use crate::objective::{HandObjective, VectorTerm};
use crate::solver::{self, Workspace};
use dexlfd_robot::kinematics::{Coupling, Kinematics};
use dexlfd_robot::model::{LinkId, RobotModel};
use dexlfd_robot::{shadow, KinematicsError};

mod config;

pub use config::*;

/// Regulariser weight of a cold solve (no previous solution).
const COLD_REGULARIZATION: f64 = 1e-9;

/// One retargeted frame.
#[derive(Debug, Clone, PartialEq)]
pub struct RetargetResult {
    /// All 24 joint positions in model order (coupled joints follow their leaders), radians.
    pub joints: Vec<f64>,
    /// The 20 actuated joints normalised to [-1, 1] over their limits (the env action).
    pub action: Vec<f64>,
    /// Objective value at the solution.
    pub loss: f64,
    /// Solver iterations.
    pub iterations: usize,
    /// Whether the solver met a convergence test.
    pub converged: bool,
    /// Why the solver stopped: converged, stalled (no step accepted) or at its iteration cap.
    pub termination: crate::solver::Termination,
    /// True when this is the previous solution held over an invalid frame.
    pub held: bool,
}

/// Why a frame could not be retargeted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RetargetError {
    #[error("invalid hand keypoints: {0}")]
    Hand(#[from] HandError),
    #[error("no hand in this frame and no earlier solution to hold")]
    Missing,
    #[error("the robot model is not a Shadow hand the retargeter knows: {0}")]
    Model(String),
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
    #[error("calibration needs at least one valid frame; {0}")]
    Calibration(String),
}

/// The calibration of one operator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// Estimated scale `s`.
    pub scale: f64,
    /// Orientation of the wrist frame in the source frame (w, x, y, z) during calibration.
    pub reference_wrist_wxyz: [f64; 4],
    /// Frames used.
    pub frames: usize,
}

/// The Shadow hand's robot points matched to human keypoints.
#[derive(Debug, Clone)]
struct Landmarks {
    palm: LinkId,
    /// Per finger (thumb first): tip link and middle-joint link.
    tips: [LinkId; 5],
    middles: [LinkId; 5],
    /// The link whose origin corresponds to each human keypoint (MediaPipe order).
    keypoints: [LinkId; KEYPOINT_COUNT],
}

/// Shadow hand links whose origins correspond to the 21 human keypoints (MediaPipe order):
/// the palm origin for the wrist; thumb base, hub (MCP), distal (IP) and tip; for each
/// finger the knuckle (MCP), middle (PIP) and distal (DIP) links and the tip site.
pub const ROBOT_KEYPOINT_LINKS: [&str; KEYPOINT_COUNT] = [
    "palm",
    "thbase",
    "thhub",
    "thdistal",
    "thtip",
    "ffknuckle",
    "ffmiddle",
    "ffdistal",
    "fftip",
    "mfknuckle",
    "mfmiddle",
    "mfdistal",
    "mftip",
    "rfknuckle",
    "rfmiddle",
    "rfdistal",
    "rftip",
    "lfknuckle",
    "lfmiddle",
    "lfdistal",
    "lftip",
];

/// Turns hand keypoints into Shadow hand joint targets, frame by frame.
#[derive(Debug, Clone)]
pub struct Retargeter {
    config: RetargetConfig,
    kin: Kinematics,
    coupling: Coupling,
    marks: Landmarks,
    /// Rotation from the human canonical wrist frame to the robot palm frame.
    palm_from_wrist: UnitQuaternion<f64>,
    /// Actuated indices of the finger joints (solver variables) and of the wrist joints.
    finger_vars: Vec<usize>,
    wrist_vars: [usize; 2],
    var_of_full: Vec<Option<(usize, f64)>>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    act_lo: Vec<f64>,
    act_hi: Vec<f64>,
    neutral_act: Vec<f64>,
    // Per-frame state.
    prev_act: Option<Vec<f64>>,
    last: Option<RetargetResult>,
    pinching: [bool; 4],
    calibration: Option<Calibration>,
    // Buffers.
    terms: Vec<VectorTerm>,
    q_act: Vec<f64>,
    q_full: Vec<f64>,
    poses: Vec<Isometry3<f64>>,
    dof_frames: Vec<Option<(Vector3<f64>, Vector3<f64>)>>,
    x: Vec<f64>,
    x_ref: Vec<f64>,
    ws: Workspace,
}

fn link(kin: &Kinematics, name: &str) -> Result<LinkId, RetargetError> {
    kin.link_id(name)
        .map_err(|e| RetargetError::Model(e.to_string()))
}

impl Retargeter {
    /// A retargeter for a canonical Shadow hand model (see [`shadow::check_canonical`]).
    pub fn new(model: &RobotModel, config: RetargetConfig) -> Result<Self, RetargetError> {
        shadow::check_canonical(model, std::path::Path::new(&model.name))
            .map_err(|e| RetargetError::Model(e.to_string()))?;
        let kin = Kinematics::new(model);
        let coupling = Coupling::new(model);
        let mut keypoints = [0; KEYPOINT_COUNT];
        for (k, name) in keypoints.iter_mut().zip(ROBOT_KEYPOINT_LINKS) {
            *k = link(&kin, name)?;
        }
        let marks = Landmarks {
            palm: link(&kin, shadow::PALM)?,
            tips: TIPS.map(|t| keypoints[t]),
            middles: MIDDLE_JOINTS.map(|t| keypoints[t]),
            keypoints,
        };
        let names = coupling.actuated_names();
        let wrist_idx = |n: &str| {
            names
                .iter()
                .position(|x| x == n)
                .ok_or_else(|| RetargetError::Model(format!("no actuated joint {n}")))
        };
        let wrist_vars = [wrist_idx("WRJ2")?, wrist_idx("WRJ1")?];
        let finger_vars: Vec<usize> = (0..coupling.actuated_count())
            .filter(|a| !wrist_vars.contains(a))
            .collect();
        let var_of_full = (0..coupling.full_count())
            .map(|f| {
                let (a, m) = coupling.full_to_actuated(f);
                finger_vars.iter().position(|&v| v == a).map(|var| (var, m))
            })
            .collect();
        // Actuated limits: a leader's range intersected with what its followers allow.
        let mut act_lo = vec![f64::NEG_INFINITY; coupling.actuated_count()];
        let mut act_hi = vec![f64::INFINITY; coupling.actuated_count()];
        for f in 0..coupling.full_count() {
            let (a, m) = coupling.full_to_actuated(f);
            if m > 0.0 {
                act_lo[a] = act_lo[a].max(kin.lower()[f] / m);
                act_hi[a] = act_hi[a].min(kin.upper()[f] / m);
            }
        }
        let neutral_act: Vec<f64> = act_lo
            .iter()
            .zip(&act_hi)
            .map(|(&lo, &hi)| 0.0f64.clamp(lo, hi))
            .collect();
        let lo = finger_vars.iter().map(|&a| act_lo[a]).collect();
        let hi = finger_vars.iter().map(|&a| act_hi[a]).collect();
        let mut r = Retargeter {
            config,
            q_full: vec![0.0; coupling.full_count()],
            q_act: neutral_act.clone(),
            poses: vec![Isometry3::identity(); kin.link_count()],
            dof_frames: vec![None; coupling.full_count()],
            kin,
            coupling,
            marks,
            palm_from_wrist: UnitQuaternion::identity(),
            x: vec![0.0; finger_vars.len()],
            x_ref: vec![0.0; finger_vars.len()],
            finger_vars,
            wrist_vars,
            var_of_full,
            lo,
            hi,
            act_lo,
            act_hi,
            neutral_act,
            prev_act: None,
            last: None,
            pinching: [false; 4],
            calibration: None,
            terms: Vec::new(),
            ws: Workspace::default(),
        };
        r.palm_from_wrist = r.robot_wrist_frame()?.rotation;
        Ok(r)
    }

    /// The settings in use.
    pub fn config(&self) -> &RetargetConfig {
        &self.config
    }

    /// Changes the scale `s` (e.g. after calibrating elsewhere).
    pub fn set_scale(&mut self, scale: f64) {
        self.config.scale = scale;
    }

    /// The kinematics the retargeter uses.
    pub fn kinematics(&self) -> &Kinematics {
        &self.kin
    }

    /// The coupling between the 24 joints and the 20 actuated ones.
    pub fn coupling(&self) -> &Coupling {
        &self.coupling
    }

    /// The calibration in use, if any.
    pub fn calibration(&self) -> Option<&Calibration> {
        self.calibration.as_ref()
    }

    /// Rotation from the human canonical wrist frame to the robot palm frame.
    pub fn palm_from_wrist(&self) -> UnitQuaternion<f64> {
        self.palm_from_wrist
    }

    /// Forgets the previous frame: the next solve starts cold from the neutral pose.
    pub fn reset(&mut self) {
        self.prev_act = None;
        self.last = None;
        self.pinching = [false; 4];
    }

    /// The canonical frame of the robot's own palm landmarks at the neutral pose, in the palm
    /// frame (its rotation is `palm_from_wrist`).
    fn robot_wrist_frame(&mut self) -> Result<Isometry3<f64>, RetargetError> {
        self.coupling
            .expand_into(&self.neutral_act, &mut self.q_full);
        self.kin.forward_into(&self.q_full, &mut self.poses)?;
        let palm_inv = self.poses[self.marks.palm].inverse();
        let pts = self.marks.keypoints.map(|l| {
            palm_inv
                .transform_point(&self.poses[l].translation.vector.into())
                .coords
        });
        Ok(wrist_frame_of(&pts)?)
    }

    /// Robot points in the palm frame at a full joint vector: palm origin (index 0, the
    /// "wrist") and the 21 keypoint-equivalent points, in MediaPipe order. Useful for
    /// synthetic data and for measuring errors.
    pub fn robot_keypoints(
        &mut self,
        joints: &[f64],
    ) -> Result<[Vector3<f64>; KEYPOINT_COUNT], RetargetError> {
        self.kin.forward_into(joints, &mut self.poses)?;
        let palm_inv = self.poses[self.marks.palm].inverse();
        Ok(self.marks.keypoints.map(|l| {
            palm_inv
                .transform_point(&self.poses[l].translation.vector.into())
                .coords
        }))
    }

    /// The same 21 points in the model's root frame (the forearm's), where the wrist joints
    /// turn the palm: what a fixed camera in front of the robot hand would measure.
    pub fn robot_keypoints_in_root(
        &mut self,
        joints: &[f64],
    ) -> Result<[Vector3<f64>; KEYPOINT_COUNT], RetargetError> {
        self.kin.forward_into(joints, &mut self.poses)?;
        Ok(self
            .marks
            .keypoints
            .map(|l| self.poses[l].translation.vector))
    }

    /// Palm -> fingertip vectors of the robot (palm frame) for a full joint vector, thumb first.
    pub fn robot_tip_vectors(
        &mut self,
        joints: &[f64],
    ) -> Result<[Vector3<f64>; 5], RetargetError> {
        let k = self.robot_keypoints(joints)?;
        Ok(TIPS.map(|t| k[t]))
    }

    /// Human wrist -> keypoint vectors rotated into the palm frame (unscaled).
    pub fn human_in_palm(
        &self,
        hand: &HandKeypoints,
    ) -> Result<[Vector3<f64>; KEYPOINT_COUNT], RetargetError> {
        let pts = hand.in_wrist_frame()?;
        Ok(pts.map(|p| self.palm_from_wrist * p))
    }

    /// Mean tip-vector error (metres) of a solution against a hand: the mean over the five
    /// fingers of `|v_robot - scale * v_human|`, with `v_robot` the palm -> fingertip vectors of
    /// the robot and `v_human` the wrist -> fingertip vectors of the human hand (rotated into
    /// the palm frame), the measure of `../shared/data/README.md`.
    pub fn tip_vector_error(
        &mut self,
        hand: &HandKeypoints,
        joints: &[f64],
        scale: f64,
    ) -> Result<f64, RetargetError> {
        let human = self.human_in_palm(hand)?;
        let robot = self.robot_tip_vectors(joints)?;
        Ok(TIPS
            .iter()
            .zip(&robot)
            .map(|(&t, r)| (r - human[t] * scale).norm())
            .sum::<f64>()
            / 5.0)
    }

    /// Estimates the operator's scale from frames of an open, flat hand (fingers straight),
    /// against the robot at its neutral (open) pose: the median over frames of the ratio of
    /// the summed wrist -> fingertip and wrist -> middle-MCP lengths. Also records the wrist
    /// orientation used by [`WristMode::FromOrientation`]. Invalid frames are skipped.
    pub fn calibrate(&mut self, frames: &[HandKeypoints]) -> Result<Calibration, RetargetError> {
        let neutral = self.coupling.expand(&self.neutral_act);
        let robot = self.robot_keypoints(&neutral)?;
        let idx = [4, 8, 12, 16, 20, crate::hand::MIDDLE_MCP];
        let robot_len: f64 = idx.iter().map(|&i| robot[i].norm()).sum();
        let mut ratios = Vec::new();
        let mut quat_sum = nalgebra::Vector4::zeros();
        let mut first: Option<UnitQuaternion<f64>> = None;
        for f in frames {
            let (Ok(pts), Ok(frame)) = (f.in_wrist_frame(), f.wrist_frame()) else {
                continue;
            };
            let human_len: f64 = idx.iter().map(|&i| pts[i].norm()).sum();
            if human_len > 1e-6 {
                ratios.push(robot_len / human_len);
            }
            let q = frame.rotation;
            let r = *first.get_or_insert(q);
            // Average orientations on one hemisphere.
            let v = q.as_vector();
            quat_sum += if v.dot(r.as_vector()) < 0.0 { -v } else { *v };
        }
        if ratios.is_empty() {
            return Err(RetargetError::Calibration(format!(
                "none of the {} frames had valid keypoints",
                frames.len()
            )));
        }
        ratios.sort_by(f64::total_cmp);
        let scale = ratios[ratios.len() / 2];
        let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::from(quat_sum));
        let cal = Calibration {
            scale,
            reference_wrist_wxyz: [q.w, q.i, q.j, q.k],
            frames: ratios.len(),
        };
        self.config.scale = scale;
        self.calibration = Some(cal.clone());
        Ok(cal)
    }

    /// Uses a calibration made earlier (scale and reference wrist orientation).
    pub fn set_calibration(&mut self, cal: Calibration) {
        self.config.scale = cal.scale;
        self.calibration = Some(cal);
    }

    /// A frame without a hand: holds the last solution or errs, by policy.
    pub fn on_missing(&mut self) -> Result<RetargetResult, RetargetError> {
        self.invalid(RetargetError::Missing)
    }

    fn invalid(&mut self, err: RetargetError) -> Result<RetargetResult, RetargetError> {
        match (self.config.invalid_frames, &self.last) {
            (InvalidFramePolicy::HoldLast, Some(last)) => Ok(RetargetResult {
                held: true,
                ..last.clone()
            }),
            _ => Err(err),
        }
    }

    /// Retargets one frame, warm-started from the previous solution.
    pub fn retarget(&mut self, hand: &HandKeypoints) -> Result<RetargetResult, RetargetError> {
        let human = match self.human_in_palm(hand) {
            Ok(h) => h,
            Err(e) => return self.invalid(e),
        };
        let wrist = match (self.config.wrist, &self.calibration) {
            (WristMode::FromOrientation, Some(cal)) => match hand.wrist_frame() {
                Ok(frame) => Some(self.wrist_angles(cal, &frame.rotation)),
                Err(e) => return self.invalid(e.into()),
            },
            _ => None,
        };
        self.build_terms(&human);

        let [w2, w1] = self.wrist_vars;
        let wrist_q = match wrist {
            Some((a, b)) => [
                a.clamp(self.act_lo[w2], self.act_hi[w2]),
                b.clamp(self.act_lo[w1], self.act_hi[w1]),
            ],
            None => [self.neutral_act[w2], self.neutral_act[w1]],
        };
        let mut solver_cfg = self.config.solver;
        if self.config.method == Method::Position {
            solver_cfg.huber_delta = f64::INFINITY;
        }
        // Warm start from the previous solution; a cold start tries the neutral pose and, if
        // asked, more seeds spread through the joint ranges, and keeps the best solution.
        // With no previous solution there is nothing to stay close to: the regulariser only
        // keeps the normal equations well conditioned.
        if self.prev_act.is_none() {
            solver_cfg.regularization = solver_cfg.regularization.min(COLD_REGULARIZATION);
        }
        let seeds: Vec<Vec<f64>> = match &self.prev_act {
            Some(prev) => vec![prev.clone()],
            None => (0..self.config.cold_start_seeds.max(1))
                .map(|k| self.cold_seed(k))
                .collect(),
        };
        let mut best: Option<(solver::SolveReport, Vec<f64>)> = None;
        for start in &seeds {
            self.q_act.copy_from_slice(start);
            self.q_act[w2] = wrist_q[0];
            self.q_act[w1] = wrist_q[1];
            for (i, &a) in self.finger_vars.iter().enumerate() {
                self.x[i] = start[a];
                self.x_ref[i] = start[a];
            }
            let mut objective = HandObjective {
                kin: &self.kin,
                coupling: &self.coupling,
                palm: self.marks.palm,
                terms: &self.terms,
                free: &self.finger_vars,
                var_of_full: &self.var_of_full,
                q_act: &mut self.q_act,
                q_full: &mut self.q_full,
                poses: &mut self.poses,
                dof_frames: &mut self.dof_frames,
            };
            let report = solver::solve(
                &mut objective,
                &mut self.x,
                &self.x_ref,
                &self.lo,
                &self.hi,
                &solver_cfg,
                &mut self.ws,
            );
            if best.as_ref().is_none_or(|(b, _)| report.cost < b.cost) {
                best = Some((report, self.x.clone()));
            }
        }
        let Some((report, x)) = best else {
            return Err(RetargetError::Model("no start point".into()));
        };
        self.x.copy_from_slice(&x);
        for (i, &a) in self.finger_vars.iter().enumerate() {
            self.q_act[a] = self.x[i];
        }
        let joints = self.coupling.expand(&self.q_act);
        let action = self
            .q_act
            .iter()
            .zip(self.act_lo.iter().zip(&self.act_hi))
            .map(|(&q, (&lo, &hi))| {
                if hi > lo {
                    (2.0 * (q - lo) / (hi - lo) - 1.0).clamp(-1.0, 1.0)
                } else {
                    0.0
                }
            })
            .collect();
        let result = RetargetResult {
            joints,
            action,
            loss: report.cost,
            iterations: report.iterations,
            converged: report.converged(),
            termination: report.termination,
            held: false,
        };
        self.prev_act = Some(self.q_act.clone());
        self.last = Some(result.clone());
        Ok(result)
    }

    /// Cold-start seed `k`: the neutral pose, then fractions 1/2, 1/4, 3/4, ... of each
    /// finger joint's range.
    fn cold_seed(&self, k: usize) -> Vec<f64> {
        if k == 0 {
            return self.neutral_act.clone();
        }
        let fractions = [0.5, 0.25, 0.75, 0.125, 0.375, 0.625, 0.875];
        let f = fractions[(k - 1) % fractions.len()];
        self.act_lo
            .iter()
            .zip(&self.act_hi)
            .map(|(&lo, &hi)| lo + f * (hi - lo))
            .collect()
    }

    /// Wrist joint angles (WRJ2 about the wrist's y, WRJ1 about the palm's x) that turn the
    /// palm as the human wrist frame turned since calibration: `R = Ry(WRJ2) Rx(WRJ1)`.
    fn wrist_angles(&self, cal: &Calibration, now: &UnitQuaternion<f64>) -> (f64, f64) {
        let [w, x, y, z] = cal.reference_wrist_wxyz;
        let reference = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
        let rel = reference.inverse() * now;
        let in_palm: Rotation3<f64> =
            (self.palm_from_wrist * rel * self.palm_from_wrist.inverse()).to_rotation_matrix();
        let m = in_palm.matrix();
        let wrj1 = (-m[(1, 2)]).atan2(m[(1, 1)]);
        let wrj2 = (-m[(2, 0)]).atan2(m[(0, 0)]);
        (wrj2, wrj1)
    }

    fn build_terms(&mut self, human: &[Vector3<f64>; KEYPOINT_COUNT]) {
        let s = self.config.scale;
        let m = &self.marks;
        self.terms.clear();
        match self.config.method {
            Method::Vector => {
                let wm = self.config.middle_joint_weight.max(0.0).sqrt();
                for f in 0..5 {
                    self.terms.push(VectorTerm {
                        from: None,
                        to: m.tips[f],
                        target_in_palm: human[TIPS[f]] * s,
                        sqrt_weight: 1.0,
                    });
                    if wm > 0.0 {
                        self.terms.push(VectorTerm {
                            from: None,
                            to: m.middles[f],
                            target_in_palm: human[MIDDLE_JOINTS[f]] * s,
                            sqrt_weight: wm,
                        });
                    }
                }
            }
            Method::Position => {
                let offset = Vector3::from(self.config.wrist_offset_m);
                for f in 0..5 {
                    self.terms.push(VectorTerm {
                        from: None,
                        to: m.tips[f],
                        target_in_palm: offset + human[TIPS[f]] * s,
                        sqrt_weight: 1.0,
                    });
                }
            }
            Method::DexPilot => self.build_dexpilot_terms(human),
        }
    }

    fn build_dexpilot_terms(&mut self, human: &[Vector3<f64>; KEYPOINT_COUNT]) {
        let s = self.config.scale;
        let c = self.config.dexpilot;
        let tips = self.marks.tips;
        // Primary: thumb -> finger f (f = 1..4), with hysteresis on the pinch state.
        for f in 1..5 {
            let v = human[TIPS[f]] - human[TIPS[0]];
            let d = v.norm();
            let was = self.pinching[f - 1];
            let now = if was {
                d < c.escape_dist_m
            } else {
                d < c.project_dist_m
            };
            self.pinching[f - 1] = now;
            let (target, w) = if now && d > 1e-9 {
                (v / d * c.eta1_m, c.pinch_weight)
            } else {
                (v * s, 1.0)
            };
            self.terms.push(VectorTerm {
                from: Some(tips[0]),
                to: tips[f],
                target_in_palm: target,
                sqrt_weight: w.sqrt(),
            });
        }
        // Secondary: finger a -> finger b.
        for a in 1..5 {
            for b in (a + 1)..5 {
                let v = human[TIPS[b]] - human[TIPS[a]];
                let d = v.norm();
                let both = self.pinching[a - 1] && self.pinching[b - 1];
                let (target, w) = if both && d > 1e-9 {
                    (v / d * c.eta2_m, c.separate_weight)
                } else {
                    (v * s, 1.0)
                };
                self.terms.push(VectorTerm {
                    from: Some(tips[a]),
                    to: tips[b],
                    target_in_palm: target,
                    sqrt_weight: w.sqrt(),
                });
            }
        }
        // Palm -> fingertips.
        for f in 0..5 {
            self.terms.push(VectorTerm {
                from: None,
                to: tips[f],
                target_in_palm: human[TIPS[f]] * s,
                sqrt_weight: c.palm_weight.max(0.0).sqrt(),
            });
        }
    }

    /// Whether each thumb-finger pair (index, middle, ring, little) is pinching (DexPilot).
    pub fn pinch_state(&self) -> [bool; 4] {
        self.pinching
    }
}
