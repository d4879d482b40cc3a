//! The retargeting objectives as residual terms for [`crate::solver`].
//!
//! Every objective is a list of *vector terms*: the robot vector between two points (a link
//! origin, or the palm origin), expressed in the palm frame, minus a target vector, times
//! `sqrt(weight)`. The three methods differ only in which terms they build per frame
//! (see `retargeter`).

use nalgebra::{Isometry3, Vector3};

use crate::solver::Residuals;
use dexlfd_robot::kinematics::{Coupling, Kinematics};
use dexlfd_robot::model::{JointKind, LinkId};

/// `sqrt_weight * (palm_R^T (p_to - p_from) - target)`, with `from = None` the palm origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VectorTerm {
    pub from: Option<LinkId>,
    pub to: LinkId,
    /// Target vector in the palm frame, metres.
    pub target_in_palm: Vector3<f64>,
    pub sqrt_weight: f64,
}

/// Residuals of a set of vector terms over the free actuated joints.
pub(crate) struct HandObjective<'a> {
    pub kin: &'a Kinematics,
    pub coupling: &'a Coupling,
    pub palm: LinkId,
    pub terms: &'a [VectorTerm],
    /// Actuated indices that are optimised (the solver's variables, in order).
    pub free: &'a [usize],
    /// For each full dof: (solver variable, multiplier) when it moves with a free variable.
    pub var_of_full: &'a [Option<(usize, f64)>],
    /// Actuated vector; free entries are overwritten from the solver's variables.
    pub q_act: &'a mut [f64],
    pub q_full: &'a mut [f64],
    pub poses: &'a mut [Isometry3<f64>],
    /// Scratch: per full dof, its axis and origin in the palm frame (free dofs only).
    pub dof_frames: &'a mut [Option<(Vector3<f64>, Vector3<f64>)>],
}

impl Residuals for HandObjective<'_> {
    fn dim(&self) -> usize {
        self.free.len()
    }

    fn terms(&self) -> usize {
        self.terms.len()
    }

    fn eval(&mut self, x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
        for (i, &a) in self.free.iter().enumerate() {
            self.q_act[a] = x[i];
        }
        self.coupling.expand_into(self.q_act, self.q_full);
        if self.kin.forward_into(self.q_full, self.poses).is_err() {
            // Non-finite variables cannot reach here (the solver clamps into finite bounds);
            // make the cost infinite rather than panic if they ever do.
            r.iter_mut().for_each(|v| *v = f64::INFINITY);
            return;
        }
        let palm_inv = self.poses[self.palm].rotation.inverse();
        let point = |l: Option<LinkId>| -> Vector3<f64> {
            match l {
                Some(l) => self.poses[l].translation.vector,
                None => self.poses[self.palm].translation.vector,
            }
        };
        for (k, t) in self.terms.iter().enumerate() {
            let v = palm_inv * (point(Some(t.to)) - point(t.from));
            let res = (v - t.target_in_palm) * t.sqrt_weight;
            r[3 * k] = res.x;
            r[3 * k + 1] = res.y;
            r[3 * k + 2] = res.z;
        }
        let Some(jac) = jac else { return };
        // Each free dof's axis and origin in the palm frame, once per evaluation:
        // d(palm_R^T p)/dq = (palm_R^T axis) x (palm_R^T (p - origin)) for a revolute joint.
        let palm_t = self.poses[self.palm].translation.vector;
        for (d, slot) in self.dof_frames.iter_mut().enumerate() {
            *slot = self.var_of_full[d].map(|_| {
                let (axis, origin) = self.kin.dof_axis_origin(self.poses, d);
                (palm_inv * axis, palm_inv * (origin - palm_t))
            });
        }
        let n = self.free.len();
        jac.iter_mut().for_each(|v| *v = 0.0);
        for (k, t) in self.terms.iter().enumerate() {
            let rows = &mut jac[3 * k * n..3 * (k + 1) * n];
            let mut add = |link: LinkId, sign: f64| {
                let p = palm_inv * (self.poses[link].translation.vector - palm_t);
                for &d in self.kin.chain_dofs(link) {
                    let (Some((var, mult)), Some((axis, origin))) =
                        (self.var_of_full[d], self.dof_frames[d])
                    else {
                        continue;
                    };
                    let col = match self.kin.dof_kind(d) {
                        JointKind::Prismatic => axis,
                        _ => axis.cross(&(p - origin)),
                    } * (sign * mult * t.sqrt_weight);
                    rows[var] += col.x;
                    rows[n + var] += col.y;
                    rows[2 * n + var] += col.z;
                }
            };
            add(t.to, 1.0);
            if let Some(f) = t.from {
                add(f, -1.0);
            }
        }
    }
}
