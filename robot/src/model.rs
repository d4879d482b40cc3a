//! The robot description: a kinematic tree stored as index arenas of links and joints.
//!
//! Frames: every link has a frame (the URDF link frame). A joint connects a parent link to a
//! child link; `parent_from_joint` places the joint frame in the parent link frame, and the
//! child link frame is the joint frame moved by the joint value along/around `axis`
//! (expressed in the joint frame). Lengths are metres, angles radians, masses kilograms.

use nalgebra::{Isometry3, Unit, Vector3};
use serde::Serialize;

/// Index of a link in [`RobotModel::links`].
pub type LinkId = usize;
/// Index of a joint in [`RobotModel::joints`].
pub type JointId = usize;

/// A kinematic tree. Links are stored parents-before-children, so a single forward pass over
/// `joints` (also stored in that order) computes every link pose.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotModel {
    /// Robot name (URDF `<robot name>`).
    pub name: String,
    /// All links; `links[0]` is the root.
    pub links: Vec<Link>,
    /// All joints, ordered so that a joint's parent link is reached before it.
    pub joints: Vec<Joint>,
    /// Pose of the root link in the world, as the source model placed it (MJCF mount pose).
    /// URDF has no such field; simulators use it as the base pose.
    pub world_from_root: Isometry3<f64>,
}

/// One rigid body.
#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    pub name: String,
    /// The joint whose child this link is (`None` for the root).
    pub parent_joint: Option<JointId>,
    pub inertial: Option<Inertial>,
    pub visuals: Vec<Geometry>,
    pub collisions: Vec<Geometry>,
}

/// Mass properties in the link frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Inertial {
    /// Centre of mass frame (its rotation holds the principal axes) in the link frame.
    pub link_from_com: Isometry3<f64>,
    pub mass_kg: f64,
    /// Inertia tensor about the centre of mass in the COM frame: ixx, iyy, izz, ixy, ixz, iyz.
    pub inertia: [f64; 6],
}

/// A visual or collision shape.
#[derive(Debug, Clone, PartialEq)]
pub struct Geometry {
    /// Name in the source model, if any.
    pub name: Option<String>,
    /// Shape frame in the link frame.
    pub link_from_shape: Isometry3<f64>,
    pub shape: Shape,
    /// Colour, linear RGBA in [0, 1].
    pub rgba: Option<[f64; 4]>,
}

/// Shape primitives. Sizes are full extents (URDF convention), not MJCF half sizes.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    Box {
        size_m: Vector3<f64>,
    },
    Sphere {
        radius_m: f64,
    },
    /// Along the shape's z axis.
    Cylinder {
        radius_m: f64,
        length_m: f64,
    },
    /// Along the shape's z axis; `length_m` is the cylinder part (without the end caps).
    Capsule {
        radius_m: f64,
        length_m: f64,
    },
    /// `filename` as written in the model (relative to the model file or absolute).
    Mesh {
        filename: String,
        scale: Vector3<f64>,
    },
}

/// Joint kinds that the retargeter and the simulators support.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum JointKind {
    Revolute,
    Prismatic,
    Fixed,
}

/// Position limits (radians or metres) and actuator limits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct JointLimits {
    pub lower: f64,
    pub upper: f64,
    /// Maximum effort (N m or N); 0 when the source gives none.
    pub effort: f64,
    /// Maximum velocity (rad/s or m/s); 0 when the source gives none.
    pub velocity: f64,
}

/// Passive dynamics from the source model.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct JointDynamics {
    pub damping: f64,
    pub friction: f64,
    pub armature: f64,
}

/// `q_this = multiplier * q_leader + offset` (URDF `<mimic>`). For the Shadow hand the distal
/// joint J1 follows J2 of the same finger.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Mimic {
    pub leader: String,
    pub multiplier: f64,
    pub offset: f64,
}

/// One joint between two links.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    pub parent: LinkId,
    pub child: LinkId,
    /// Joint frame in the parent link frame (URDF `<origin>`).
    pub parent_from_joint: Isometry3<f64>,
    /// Unit axis in the joint frame (ignored for fixed joints).
    pub axis: Unit<Vector3<f64>>,
    pub limits: Option<JointLimits>,
    pub dynamics: JointDynamics,
    pub mimic: Option<Mimic>,
}

impl Joint {
    /// Whether the joint has a degree of freedom (is not fixed).
    pub fn is_movable(&self) -> bool {
        self.kind != JointKind::Fixed
    }
}

impl RobotModel {
    /// Index of the link called `name`.
    pub fn link_id(&self, name: &str) -> Option<LinkId> {
        self.links.iter().position(|l| l.name == name)
    }

    /// Index of the joint called `name`.
    pub fn joint_id(&self, name: &str) -> Option<JointId> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Movable joints in model order: the layout of every joint-position vector.
    pub fn dof_joints(&self) -> Vec<JointId> {
        (0..self.joints.len())
            .filter(|&j| self.joints[j].is_movable())
            .collect()
    }

    /// Number of movable joints (the length of a joint-position vector).
    pub fn dof_count(&self) -> usize {
        self.joints.iter().filter(|j| j.is_movable()).count()
    }

    /// Movable joints without a mimic: the independently actuated ones.
    pub fn actuated_joints(&self) -> Vec<JointId> {
        (0..self.joints.len())
            .filter(|&j| self.joints[j].is_movable() && self.joints[j].mimic.is_none())
            .collect()
    }

    /// Chain of joints from the root down to `link` (root first).
    pub fn chain_to(&self, link: LinkId) -> Vec<JointId> {
        let mut chain = Vec::new();
        let mut cur = link;
        while let Some(j) = self.links[cur].parent_joint {
            chain.push(j);
            cur = self.joints[j].parent;
        }
        chain.reverse();
        chain
    }

    /// Leaf links (no child joints), in model order.
    pub fn leaf_links(&self) -> Vec<LinkId> {
        let mut has_child = vec![false; self.links.len()];
        for j in &self.joints {
            has_child[j.parent] = true;
        }
        (0..self.links.len()).filter(|&l| !has_child[l]).collect()
    }

    /// Checks the arena invariants: one root, every other link the child of exactly one joint,
    /// parents before children, unique names, finite numbers, ordered limits, mimic leaders
    /// that exist. Loaders call it; a model built by hand should too.
    pub fn validate(&self) -> Result<(), String> {
        if self.links.is_empty() {
            return Err("the model has no links".into());
        }
        if self.links[0].parent_joint.is_some() {
            return Err(format!(
                "root link '{}' has a parent joint",
                self.links[0].name
            ));
        }
        let mut seen = std::collections::HashSet::new();
        for l in &self.links {
            if !seen.insert(l.name.as_str()) {
                return Err(format!("duplicate link name '{}'", l.name));
            }
        }
        let mut seen = std::collections::HashSet::new();
        for (ji, j) in self.joints.iter().enumerate() {
            if !seen.insert(j.name.as_str()) {
                return Err(format!("duplicate joint name '{}'", j.name));
            }
            if j.parent >= self.links.len() || j.child >= self.links.len() {
                return Err(format!("joint '{}' refers to a missing link", j.name));
            }
            if self.links[j.child].parent_joint != Some(ji) {
                return Err(format!(
                    "link '{}' does not name joint '{}' as its parent",
                    self.links[j.child].name, j.name
                ));
            }
            if j.child <= j.parent {
                return Err(format!(
                    "joint '{}': child link '{}' is stored before its parent '{}'",
                    j.name, self.links[j.child].name, self.links[j.parent].name
                ));
            }
            if ji > 0 && self.joints[ji - 1].child > j.child {
                return Err("joints are not stored in link order".into());
            }
            let t = j.parent_from_joint.translation.vector;
            if !t.iter().all(|v| v.is_finite()) || !j.axis.iter().all(|v| v.is_finite()) {
                return Err(format!(
                    "joint '{}' has a non-finite origin or axis",
                    j.name
                ));
            }
            if let Some(lim) = j.limits {
                if !(lim.lower.is_finite() && lim.upper.is_finite() && lim.lower <= lim.upper) {
                    return Err(format!(
                        "joint '{}': limits [{}, {}] are not an ordered finite range",
                        j.name, lim.lower, lim.upper
                    ));
                }
            }
            if let Some(m) = &j.mimic {
                match self.joint_id(&m.leader) {
                    Some(l) if self.joints[l].is_movable() && self.joints[l].mimic.is_none() => {}
                    _ => {
                        return Err(format!(
                            "joint '{}' mimics '{}', which is not an actuated joint of the model",
                            j.name, m.leader
                        ))
                    }
                }
            }
        }
        for (li, l) in self.links.iter().enumerate().skip(1) {
            if l.parent_joint.is_none() {
                return Err(format!(
                    "link '{}' (#{li}) is not attached to the tree",
                    l.name
                ));
            }
        }
        Ok(())
    }
}

/// Reorders links and joints so that parents come before children (depth-first from the
/// root), fixing up every index. Used by the loaders, which meet links in file order.
pub(crate) fn topological_sort(
    name: String,
    links: Vec<Link>,
    joints: Vec<Joint>,
    root: LinkId,
    world_from_root: Isometry3<f64>,
) -> RobotModel {
    let mut children: Vec<Vec<JointId>> = vec![Vec::new(); links.len()];
    for (ji, j) in joints.iter().enumerate() {
        children[j.parent].push(ji);
    }
    let mut link_order = Vec::with_capacity(links.len());
    let mut joint_order = Vec::with_capacity(joints.len());
    let mut stack = vec![root];
    while let Some(l) = stack.pop() {
        link_order.push(l);
        for &j in children[l].iter().rev() {
            joint_order.push(j);
            stack.push(joints[j].child);
        }
    }
    // Depth-first with a stack visits children in reverse push order; joint_order was filled
    // in push order, so sort joints by the new index of their child to restore link order.
    let mut new_link = vec![usize::MAX; links.len()];
    for (new, &old) in link_order.iter().enumerate() {
        new_link[old] = new;
    }
    joint_order.sort_by_key(|&j| new_link[joints[j].child]);
    let mut new_joint = vec![usize::MAX; joints.len()];
    for (new, &old) in joint_order.iter().enumerate() {
        new_joint[old] = new;
    }
    let mut links_opt: Vec<Option<Link>> = links.into_iter().map(Some).collect();
    let mut joints_opt: Vec<Option<Joint>> = joints.into_iter().map(Some).collect();
    let links = link_order
        .iter()
        .filter_map(|&old| links_opt[old].take())
        .map(|mut l| {
            l.parent_joint = l.parent_joint.map(|j| new_joint[j]);
            l
        })
        .collect();
    let joints = joint_order
        .iter()
        .filter_map(|&old| joints_opt[old].take())
        .map(|mut j| {
            j.parent = new_link[j.parent];
            j.child = new_link[j.child];
            j
        })
        .collect();
    RobotModel {
        name,
        links,
        joints,
        world_from_root,
    }
}
