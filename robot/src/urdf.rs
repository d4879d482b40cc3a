//! Reading and writing URDF.
//!
//! Written: links with inertial/visual/collision (box, sphere, cylinder, mesh with scale, and
//! `<capsule radius length>`, which PyBullet reads), joints (revolute, continuous, prismatic,
//! fixed) with limits, dynamics and `<mimic>` for coupled joints. Read: the same subset, and
//! `floating` joints, read as fixed at their origin (scene models, moved by recorded transforms).
//! Numbers are written in Rust's shortest round-trip form, so write -> read is exact.

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::{Isometry3, Unit, Vector3};

use crate::error::ModelError;
use crate::geometry::{isometry, rotation_from_rpy, rpy_from_rotation};
use crate::model::{
    topological_sort, Geometry, Inertial, Joint, JointDynamics, JointKind, JointLimits, Link,
    Mimic, RobotModel, Shape,
};
use crate::xml::{self, Element};

/// Writes `model` as URDF. `mesh_filename` maps each mesh filename of the model to the string
/// written in the file (e.g. a path relative to the URDF).
pub fn to_urdf_string(model: &RobotModel, mesh_filename: &dyn Fn(&str) -> String) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "<?xml version=\"1.0\"?>");
    let _ = writeln!(s, "<robot name=\"{}\">", escape(&model.name));
    for link in &model.links {
        write_link(&mut s, link, mesh_filename);
    }
    for joint in &model.joints {
        write_joint(&mut s, model, joint);
    }
    let _ = writeln!(s, "</robot>");
    s
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn origin(iso: &Isometry3<f64>) -> String {
    let t = iso.translation.vector;
    let r = rpy_from_rotation(&iso.rotation);
    format!(
        "<origin xyz=\"{} {} {}\" rpy=\"{} {} {}\"/>",
        t.x, t.y, t.z, r[0], r[1], r[2]
    )
}

fn write_link(s: &mut String, link: &Link, mesh_filename: &dyn Fn(&str) -> String) {
    let _ = writeln!(s, "  <link name=\"{}\">", escape(&link.name));
    if let Some(i) = &link.inertial {
        let _ = writeln!(s, "    <inertial>");
        let _ = writeln!(s, "      {}", origin(&i.link_from_com));
        let _ = writeln!(s, "      <mass value=\"{}\"/>", i.mass_kg);
        let [ixx, iyy, izz, ixy, ixz, iyz] = i.inertia;
        let _ = writeln!(
            s,
            "      <inertia ixx=\"{ixx}\" ixy=\"{ixy}\" ixz=\"{ixz}\" iyy=\"{iyy}\" iyz=\"{iyz}\" izz=\"{izz}\"/>"
        );
        let _ = writeln!(s, "    </inertial>");
    }
    for (tag, geoms) in [("visual", &link.visuals), ("collision", &link.collisions)] {
        for g in geoms.iter() {
            match &g.name {
                Some(n) => {
                    let _ = writeln!(s, "    <{tag} name=\"{}\">", escape(n));
                }
                None => {
                    let _ = writeln!(s, "    <{tag}>");
                }
            }
            let _ = writeln!(s, "      {}", origin(&g.link_from_shape));
            let _ = writeln!(
                s,
                "      <geometry>{}</geometry>",
                shape_xml(&g.shape, mesh_filename)
            );
            if tag == "visual" {
                if let Some(c) = g.rgba {
                    let name = format!("{}_material", g.name.as_deref().unwrap_or(&link.name));
                    let _ = writeln!(
                        s,
                        "      <material name=\"{}\"><color rgba=\"{} {} {} {}\"/></material>",
                        escape(&name),
                        c[0],
                        c[1],
                        c[2],
                        c[3]
                    );
                }
            }
            let _ = writeln!(s, "    </{tag}>");
        }
    }
    let _ = writeln!(s, "  </link>");
}

fn shape_xml(shape: &Shape, mesh_filename: &dyn Fn(&str) -> String) -> String {
    match shape {
        Shape::Box { size_m } => format!("<box size=\"{} {} {}\"/>", size_m.x, size_m.y, size_m.z),
        Shape::Sphere { radius_m } => format!("<sphere radius=\"{radius_m}\"/>"),
        Shape::Cylinder { radius_m, length_m } => {
            format!("<cylinder radius=\"{radius_m}\" length=\"{length_m}\"/>")
        }
        Shape::Capsule { radius_m, length_m } => {
            format!("<capsule radius=\"{radius_m}\" length=\"{length_m}\"/>")
        }
        Shape::Mesh { filename, scale } => format!(
            "<mesh filename=\"{}\" scale=\"{} {} {}\"/>",
            escape(&mesh_filename(filename)),
            scale.x,
            scale.y,
            scale.z
        ),
    }
}

fn write_joint(s: &mut String, model: &RobotModel, j: &Joint) {
    let kind = match (j.kind, j.limits.is_some()) {
        (JointKind::Revolute, true) => "revolute",
        (JointKind::Revolute, false) => "continuous",
        (JointKind::Prismatic, _) => "prismatic",
        (JointKind::Fixed, _) => "fixed",
    };
    let _ = writeln!(s, "  <joint name=\"{}\" type=\"{kind}\">", escape(&j.name));
    let _ = writeln!(
        s,
        "    <parent link=\"{}\"/>",
        escape(&model.links[j.parent].name)
    );
    let _ = writeln!(
        s,
        "    <child link=\"{}\"/>",
        escape(&model.links[j.child].name)
    );
    let _ = writeln!(s, "    {}", origin(&j.parent_from_joint));
    if j.kind != JointKind::Fixed {
        let _ = writeln!(
            s,
            "    <axis xyz=\"{} {} {}\"/>",
            j.axis.x, j.axis.y, j.axis.z
        );
        if let Some(l) = j.limits {
            let _ = writeln!(
                s,
                "    <limit lower=\"{}\" upper=\"{}\" effort=\"{}\" velocity=\"{}\"/>",
                l.lower, l.upper, l.effort, l.velocity
            );
        }
        let d = j.dynamics;
        let _ = writeln!(
            s,
            "    <dynamics damping=\"{}\" friction=\"{}\"/>",
            d.damping, d.friction
        );
        if let Some(m) = &j.mimic {
            let _ = writeln!(
                s,
                "    <mimic joint=\"{}\" multiplier=\"{}\" offset=\"{}\"/>",
                escape(&m.leader),
                m.multiplier,
                m.offset
            );
        }
    }
    let _ = writeln!(s, "  </joint>");
}

/// Loads a URDF file.
pub fn load_urdf(path: &Path) -> Result<RobotModel, ModelError> {
    let root = xml::read_file(path)?;
    from_element(root, path)
}

/// Parses URDF text; `path` labels errors.
pub fn parse_urdf(text: &str, path: &Path) -> Result<RobotModel, ModelError> {
    from_element(xml::parse_str(text, path)?, path)
}

fn from_element(root: Element, path: &Path) -> Result<RobotModel, ModelError> {
    if root.name != "robot" {
        return Err(root.error("the root element of a URDF file must be <robot>"));
    }
    let name = root.attr("name").unwrap_or("robot").to_string();
    let mut links = Vec::new();
    for l in root.children_named("link") {
        links.push(read_link(l)?);
    }
    if links.is_empty() {
        return Err(root.error("the robot has no <link>"));
    }
    let mut joints = Vec::new();
    for j in root.children_named("joint") {
        let jname = j.required_attr("name")?.to_string();
        let link_ref = |tag: &str| -> Result<usize, ModelError> {
            let el = j
                .child(tag)
                .ok_or_else(|| j.error(format!("joint '{jname}' has no <{tag}>")))?;
            let lname = el.required_attr("link")?;
            links
                .iter()
                .position(|l: &Link| l.name == lname)
                .ok_or_else(|| el.error(format!("joint '{jname}': no link named '{lname}'")))
        };
        let parent = link_ref("parent")?;
        let child = link_ref("child")?;
        if links[child].parent_joint.is_some() {
            return Err(j.error(format!(
                "link '{}' is the child of two joints",
                links[child].name
            )));
        }
        links[child].parent_joint = Some(joints.len());
        let jtype = j.required_attr("type")?;
        let kind = match jtype {
            "revolute" | "continuous" => JointKind::Revolute,
            "prismatic" => JointKind::Prismatic,
            // A floating joint is read as fixed at its origin: the scene models of
            // Gymnasium-Robotics tasks hang moving bodies from `world` by one, and the
            // recorded transforms move them.
            "fixed" | "floating" => JointKind::Fixed,
            other => {
                return Err(j.error(format!(
                    "joint '{jname}': type '{other}' is not supported (revolute, continuous, prismatic, fixed, floating)"
                )))
            }
        };
        let axis = match j.child("axis") {
            Some(a) => {
                let v = a.floats("xyz", 3)?.unwrap_or(vec![1.0, 0.0, 0.0]);
                let v = Vector3::new(v[0], v[1], v[2]);
                if v.norm() < 1e-12 {
                    return Err(a.error(format!("joint '{jname}': axis is the zero vector")));
                }
                Unit::new_normalize(v)
            }
            None => Vector3::x_axis(),
        };
        let limits = match (jtype, j.child("limit")) {
            ("revolute" | "prismatic", Some(l)) => Some(JointLimits {
                lower: l.float("lower")?.unwrap_or(0.0),
                upper: l.float("upper")?.unwrap_or(0.0),
                effort: l.float("effort")?.unwrap_or(0.0),
                velocity: l.float("velocity")?.unwrap_or(0.0),
            }),
            ("revolute" | "prismatic", None) => {
                return Err(j.error(format!("joint '{jname}' of type {jtype} needs <limit>")))
            }
            _ => None,
        };
        let dynamics = match j.child("dynamics") {
            Some(d) => JointDynamics {
                damping: d.float("damping")?.unwrap_or(0.0),
                friction: d.float("friction")?.unwrap_or(0.0),
                armature: 0.0,
            },
            None => JointDynamics::default(),
        };
        let mimic = match j.child("mimic") {
            Some(m) => Some(Mimic {
                leader: m.required_attr("joint")?.to_string(),
                multiplier: m.float("multiplier")?.unwrap_or(1.0),
                offset: m.float("offset")?.unwrap_or(0.0),
            }),
            None => None,
        };
        joints.push(Joint {
            name: jname.clone(),
            kind,
            parent,
            child,
            parent_from_joint: read_origin(j)?,
            axis,
            limits,
            dynamics,
            mimic,
        });
    }
    let roots: Vec<usize> = (0..links.len())
        .filter(|&l| links[l].parent_joint.is_none())
        .collect();
    if roots.len() != 1 {
        let names: Vec<&str> = roots.iter().map(|&l| links[l].name.as_str()).collect();
        return Err(ModelError::Model {
            path: path.to_path_buf(),
            message: format!(
                "expected exactly one root link (a link that is no joint's child), found {}: {}",
                roots.len(),
                names.join(", ")
            ),
        });
    }
    let model = topological_sort(name, links, joints, roots[0], Isometry3::identity());
    if model.links.len() != root.children_named("link").count() {
        return Err(ModelError::Model {
            path: path.to_path_buf(),
            message: "the joints do not connect every link to the root (a cycle?)".into(),
        });
    }
    model.validate().map_err(|message| ModelError::Model {
        path: path.to_path_buf(),
        message,
    })?;
    Ok(model)
}

fn read_origin(el: &Element) -> Result<Isometry3<f64>, ModelError> {
    match el.child("origin") {
        None => Ok(Isometry3::identity()),
        Some(o) => {
            let xyz = o.floats("xyz", 3)?.unwrap_or(vec![0.0; 3]);
            let rpy = o.floats("rpy", 3)?.unwrap_or(vec![0.0; 3]);
            Ok(isometry(
                [xyz[0], xyz[1], xyz[2]],
                rotation_from_rpy([rpy[0], rpy[1], rpy[2]]),
            ))
        }
    }
}

fn read_link(l: &Element) -> Result<Link, ModelError> {
    let name = l.required_attr("name")?.to_string();
    let inertial = match l.child("inertial") {
        None => None,
        Some(i) => {
            let mass = i
                .child("mass")
                .ok_or_else(|| i.error(format!("link '{name}': <inertial> without <mass>")))?;
            let mass_kg = mass
                .float("value")?
                .ok_or_else(|| mass.error("missing attribute 'value'"))?;
            let inertia = match i.child("inertia") {
                Some(t) => {
                    let g = |k: &str| -> Result<f64, ModelError> { Ok(t.float(k)?.unwrap_or(0.0)) };
                    [
                        g("ixx")?,
                        g("iyy")?,
                        g("izz")?,
                        g("ixy")?,
                        g("ixz")?,
                        g("iyz")?,
                    ]
                }
                None => [0.0; 6],
            };
            Some(Inertial {
                link_from_com: read_origin(i)?,
                mass_kg,
                inertia,
            })
        }
    };
    let mut visuals = Vec::new();
    let mut collisions = Vec::new();
    for (tag, out) in [("visual", &mut visuals), ("collision", &mut collisions)] {
        for v in l.children_named(tag) {
            out.push(read_geometry(v, &name)?);
        }
    }
    Ok(Link {
        name,
        parent_joint: None,
        inertial,
        visuals,
        collisions,
    })
}

fn read_geometry(v: &Element, link: &str) -> Result<Geometry, ModelError> {
    let g = v
        .child("geometry")
        .ok_or_else(|| v.error(format!("link '{link}': <{}> without <geometry>", v.name)))?;
    let s = g
        .children
        .first()
        .ok_or_else(|| g.error(format!("link '{link}': empty <geometry>")))?;
    let req = |k: &str| -> Result<f64, ModelError> {
        s.float(k)?
            .ok_or_else(|| s.error(format!("missing attribute '{k}'")))
    };
    let shape = match s.name.as_str() {
        "box" => {
            let v = s
                .floats("size", 3)?
                .ok_or_else(|| s.error("missing attribute 'size'"))?;
            Shape::Box {
                size_m: Vector3::new(v[0], v[1], v[2]),
            }
        }
        "sphere" => Shape::Sphere {
            radius_m: req("radius")?,
        },
        "cylinder" => Shape::Cylinder {
            radius_m: req("radius")?,
            length_m: req("length")?,
        },
        "capsule" => Shape::Capsule {
            radius_m: req("radius")?,
            length_m: req("length")?,
        },
        "mesh" => {
            let scale = s.floats("scale", 3)?.unwrap_or(vec![1.0; 3]);
            Shape::Mesh {
                filename: s.required_attr("filename")?.to_string(),
                scale: Vector3::new(scale[0], scale[1], scale[2]),
            }
        }
        other => return Err(s.error(format!("link '{link}': unsupported geometry <{other}>"))),
    };
    let rgba = match v.child("material").and_then(|m| m.child("color")) {
        Some(c) => c.floats("rgba", 4)?.map(|c| [c[0], c[1], c[2], c[3]]),
        None => None,
    };
    Ok(Geometry {
        name: v.attr("name").map(str::to_string),
        link_from_shape: read_origin(v)?,
        shape,
        rgba,
    })
}
