//! Forward kinematics and analytic Jacobians over a [`RobotModel`].
//!
//! [`Kinematics`] flattens the tree into arrays once, so a forward pass is one loop over the
//! links with no allocation. Poses are `root_from_link` (the link frame in the root frame).
//! A joint-position vector has one entry per movable joint, in model order
//! ([`RobotModel::dof_joints`]); coupled (mimic) joints have their own entry there, and
//! [`Coupling`] maps between that full vector and the independently actuated subset.

use nalgebra::{DMatrix, Isometry3, Translation3, Unit, UnitQuaternion, Vector3};

use crate::error::KinematicsError;
use crate::model::{JointKind, LinkId, RobotModel};

#[derive(Debug, Clone)]
struct FlatLink {
    parent: Option<LinkId>,
    parent_from_joint: Isometry3<f64>,
    axis: Unit<Vector3<f64>>,
    kind: JointKind,
    dof: Option<usize>,
}

/// Precomputed kinematic structure of a model.
#[derive(Debug, Clone)]
pub struct Kinematics {
    links: Vec<FlatLink>,
    link_names: Vec<String>,
    dof_names: Vec<String>,
    /// For each link, the dofs on its chain from the root (root first).
    chain_dofs: Vec<Vec<usize>>,
    /// For each dof, the link the joint moves (its child link).
    dof_link: Vec<LinkId>,
    lower: Vec<f64>,
    upper: Vec<f64>,
}

impl Kinematics {
    /// Flattens `model` (which must satisfy [`RobotModel::validate`]).
    pub fn new(model: &RobotModel) -> Self {
        let mut links: Vec<FlatLink> = model
            .links
            .iter()
            .map(|_| FlatLink {
                parent: None,
                parent_from_joint: Isometry3::identity(),
                axis: Vector3::z_axis(),
                kind: JointKind::Fixed,
                dof: None,
            })
            .collect();
        let mut dof_names = Vec::new();
        let mut dof_link = Vec::new();
        let mut lower = Vec::new();
        let mut upper = Vec::new();
        for j in &model.joints {
            let dof = if j.is_movable() {
                dof_names.push(j.name.clone());
                dof_link.push(j.child);
                let (lo, hi) = j
                    .limits
                    .map(|l| (l.lower, l.upper))
                    .unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
                lower.push(lo);
                upper.push(hi);
                Some(dof_names.len() - 1)
            } else {
                None
            };
            links[j.child] = FlatLink {
                parent: Some(j.parent),
                parent_from_joint: j.parent_from_joint,
                axis: j.axis,
                kind: j.kind,
                dof,
            };
        }
        let mut chain_dofs: Vec<Vec<usize>> = vec![Vec::new(); links.len()];
        for l in 0..links.len() {
            if let Some(p) = links[l].parent {
                let mut c = chain_dofs[p].clone();
                if let Some(d) = links[l].dof {
                    c.push(d);
                }
                chain_dofs[l] = c;
            }
        }
        Kinematics {
            links,
            link_names: model.links.iter().map(|l| l.name.clone()).collect(),
            dof_names,
            chain_dofs,
            dof_link,
            lower,
            upper,
        }
    }

    /// Number of entries in a joint-position vector.
    pub fn dof_count(&self) -> usize {
        self.dof_names.len()
    }

    /// Number of links (the length of a pose vector).
    pub fn link_count(&self) -> usize {
        self.links.len()
    }

    /// Joint names in joint-vector order.
    pub fn dof_names(&self) -> &[String] {
        &self.dof_names
    }

    /// Link names in pose-vector order.
    pub fn link_names(&self) -> &[String] {
        &self.link_names
    }

    /// Index of a link by name.
    pub fn link_id(&self, name: &str) -> Result<LinkId, KinematicsError> {
        self.link_names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| KinematicsError::UnknownLink(name.to_string()))
    }

    /// Index of a dof (joint-vector entry) by joint name.
    pub fn dof_index(&self, name: &str) -> Result<usize, KinematicsError> {
        self.dof_names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| KinematicsError::UnknownJoint(name.to_string()))
    }

    /// Lower position limits per dof (`-inf` for unlimited joints).
    pub fn lower(&self) -> &[f64] {
        &self.lower
    }

    /// Upper position limits per dof (`+inf` for unlimited joints).
    pub fn upper(&self) -> &[f64] {
        &self.upper
    }

    /// Dofs that move `link` (its chain from the root).
    pub fn chain_dofs(&self, link: LinkId) -> &[usize] {
        &self.chain_dofs[link]
    }

    fn check(&self, q: &[f64]) -> Result<(), KinematicsError> {
        if q.len() != self.dof_count() {
            return Err(KinematicsError::DofMismatch {
                expected: self.dof_count(),
                found: q.len(),
            });
        }
        if let Some((index, &value)) = q.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(KinematicsError::NonFinite {
                index,
                joint: self.dof_names[index].clone(),
                value,
            });
        }
        Ok(())
    }

    /// Writes `root_from_link` for every link into `out` (length [`Self::link_count`]).
    pub fn forward_into(
        &self,
        q: &[f64],
        out: &mut [Isometry3<f64>],
    ) -> Result<(), KinematicsError> {
        self.check(q)?;
        assert_eq!(out.len(), self.links.len(), "pose buffer length");
        out[0] = Isometry3::identity();
        for (l, fl) in self.links.iter().enumerate().skip(1) {
            let parent = fl
                .parent
                .map(|p| out[p])
                .unwrap_or_else(Isometry3::identity);
            let joint_frame = parent * fl.parent_from_joint;
            out[l] = match (fl.kind, fl.dof) {
                (JointKind::Revolute, Some(d)) => {
                    joint_frame * UnitQuaternion::from_axis_angle(&fl.axis, q[d])
                }
                (JointKind::Prismatic, Some(d)) => {
                    joint_frame * Translation3::from(fl.axis.into_inner() * q[d])
                }
                _ => joint_frame,
            };
        }
        Ok(())
    }

    /// `root_from_link` for every link.
    pub fn forward(&self, q: &[f64]) -> Result<Vec<Isometry3<f64>>, KinematicsError> {
        let mut out = vec![Isometry3::identity(); self.links.len()];
        self.forward_into(q, &mut out)?;
        Ok(out)
    }

    /// Parent link of `link` (`None` for the root).
    pub fn parent_link(&self, link: LinkId) -> Option<LinkId> {
        self.links[link].parent
    }

    /// For every non-root link: (parent link, child link, `parent_from_child`), from the poses
    /// of one configuration — what a transform tree (tf, rerun) wants.
    pub fn parent_transforms(
        &self,
        poses: &[Isometry3<f64>],
    ) -> Vec<(LinkId, LinkId, Isometry3<f64>)> {
        (1..self.links.len())
            .filter_map(|l| {
                self.links[l]
                    .parent
                    .map(|p| (p, l, poses[p].inverse() * poses[l]))
            })
            .collect()
    }

    /// Axis direction and origin of dof `d`'s joint in the root frame, given the link poses.
    pub fn dof_axis_origin(
        &self,
        poses: &[Isometry3<f64>],
        d: usize,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let link = self.dof_link[d];
        let frame = &poses[link];
        (
            frame.rotation * self.links[link].axis.into_inner(),
            frame.translation.vector,
        )
    }

    /// Kind of dof `d`'s joint.
    pub fn dof_kind(&self, d: usize) -> JointKind {
        self.links[self.dof_link[d]].kind
    }

    /// Jacobian column of dof `d` for a point (in the root frame) moved by it, given the link
    /// poses of the same configuration: `axis x (point - joint origin)` for revolute joints,
    /// `axis` for prismatic ones.
    pub fn point_column(
        &self,
        poses: &[Isometry3<f64>],
        d: usize,
        point_in_root: &Vector3<f64>,
    ) -> Vector3<f64> {
        let link = self.dof_link[d];
        let frame = &poses[link];
        let axis_in_root = frame.rotation * self.links[link].axis.into_inner();
        match self.links[link].kind {
            JointKind::Revolute => axis_in_root.cross(&(point_in_root - frame.translation.vector)),
            JointKind::Prismatic => axis_in_root,
            JointKind::Fixed => Vector3::zeros(),
        }
    }

    /// Positional Jacobian (3 x dof) of a point rigidly attached to `link`, given in the root
    /// frame, at the configuration whose link poses are `poses`.
    pub fn point_jacobian(
        &self,
        poses: &[Isometry3<f64>],
        link: LinkId,
        point_in_root: &Vector3<f64>,
    ) -> DMatrix<f64> {
        let mut jac = DMatrix::zeros(3, self.dof_count());
        for &d in &self.chain_dofs[link] {
            jac.fixed_view_mut::<3, 1>(0, d)
                .copy_from(&self.point_column(poses, d, point_in_root));
        }
        jac
    }

    /// Angular-velocity Jacobian (3 x dof) of `link`, in the root frame.
    pub fn angular_jacobian(&self, poses: &[Isometry3<f64>], link: LinkId) -> DMatrix<f64> {
        let mut jac = DMatrix::zeros(3, self.dof_count());
        for &d in &self.chain_dofs[link] {
            let l = self.dof_link[d];
            if self.links[l].kind == JointKind::Revolute {
                let axis = poses[l].rotation * self.links[l].axis.into_inner();
                jac.fixed_view_mut::<3, 1>(0, d).copy_from(&axis);
            }
        }
        jac
    }
}

/// Maps between the full joint vector (every movable joint) and the actuated vector
/// (joints without a mimic): `q_full[f] = multiplier * q_act[leader] + offset` for a coupled
/// joint, `q_full[f] = q_act[a]` otherwise.
#[derive(Debug, Clone)]
pub struct Coupling {
    /// For each full dof: (actuated index, multiplier, offset).
    map: Vec<(usize, f64, f64)>,
    actuated_names: Vec<String>,
    actuated_full: Vec<usize>,
}

impl Coupling {
    /// Builds the map from the model's mimic joints.
    pub fn new(model: &RobotModel) -> Self {
        let dofs = model.dof_joints();
        let actuated = model.actuated_joints();
        let actuated_names: Vec<String> = actuated
            .iter()
            .map(|&j| model.joints[j].name.clone())
            .collect();
        let actuated_full = actuated
            .iter()
            .map(|j| dofs.iter().position(|d| d == j).unwrap_or(0))
            .collect();
        let map = dofs
            .iter()
            .map(|&j| {
                let joint = &model.joints[j];
                match &joint.mimic {
                    Some(m) => {
                        let a = actuated_names
                            .iter()
                            .position(|n| *n == m.leader)
                            .unwrap_or(0);
                        (a, m.multiplier, m.offset)
                    }
                    None => {
                        let a = actuated_names
                            .iter()
                            .position(|n| *n == joint.name)
                            .unwrap_or(0);
                        (a, 1.0, 0.0)
                    }
                }
            })
            .collect();
        Coupling {
            map,
            actuated_names,
            actuated_full,
        }
    }

    /// Length of the full vector.
    pub fn full_count(&self) -> usize {
        self.map.len()
    }

    /// Length of the actuated vector.
    pub fn actuated_count(&self) -> usize {
        self.actuated_names.len()
    }

    /// Names of the actuated joints, in actuated-vector order.
    pub fn actuated_names(&self) -> &[String] {
        &self.actuated_names
    }

    /// Full-vector index of each actuated joint.
    pub fn actuated_full_indices(&self) -> &[usize] {
        &self.actuated_full
    }

    /// Full vector from an actuated one.
    pub fn expand_into(&self, q_act: &[f64], q_full: &mut [f64]) {
        for (f, &(a, m, o)) in self.map.iter().enumerate() {
            q_full[f] = m * q_act[a] + o;
        }
    }

    /// Full vector from an actuated one.
    pub fn expand(&self, q_act: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.full_count()];
        self.expand_into(q_act, &mut out);
        out
    }

    /// Actuated entries of a full vector (coupled entries are dropped).
    pub fn actuated_of(&self, q_full: &[f64]) -> Vec<f64> {
        self.actuated_full.iter().map(|&f| q_full[f]).collect()
    }

    /// Chain rule for a Jacobian: columns per full dof -> columns per actuated dof.
    pub fn reduce_jacobian(&self, jac_full: &DMatrix<f64>) -> DMatrix<f64> {
        let mut out = DMatrix::zeros(jac_full.nrows(), self.actuated_count());
        for (f, &(a, m, _)) in self.map.iter().enumerate() {
            let col = jac_full.column(f) * m;
            let mut dst = out.column_mut(a);
            dst += col;
        }
        out
    }

    /// For each full dof: its actuated index and multiplier.
    pub fn full_to_actuated(&self, f: usize) -> (usize, f64) {
        let (a, m, _) = self.map[f];
        (a, m)
    }
}
