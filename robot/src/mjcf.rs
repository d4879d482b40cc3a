//! Loading a kinematic tree from MuJoCo's MJCF.
//!
//! Supported: `<include>` (paths relative to the main file), `<compiler angle meshdir
//! eulerseq autolimits>`, default classes with inheritance and `childclass`, bodies with
//! zero or one hinge/slide joint (a joint may sit off the body origin), inertials
//! (`diaginertia`/`fullinertia`), geoms (sphere, capsule, cylinder, box, mesh; `fromto`),
//! mesh and material assets, sites turned into fixed child links, and actuator `forcerange`
//! as joint effort limits. MJCF facts that matter here, from the MuJoCo XML reference:
//! quaternions are written w-first; `eulerseq` letters in lower case rotate with the frame;
//! capsule and cylinder sizes are (radius, half-length); box sizes are half extents; the
//! default angle unit is degrees unless `<compiler angle="radian">`.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};

use crate::error::ModelError;
use crate::geometry::{self, isometry};
use crate::model::{
    topological_sort, Geometry, Inertial, Joint, JointDynamics, JointKind, JointLimits, Link,
    LinkId, Mimic, RobotModel, Shape,
};
use crate::xml::{self, Element};

mod defaults;

use defaults::*;

/// How MJCF names become model names, and which sites become links.
#[derive(Debug, Clone)]
pub struct MjcfConversion {
    /// Name of the resulting robot.
    pub robot_name: String,
    /// MJCF body that becomes the root link; bodies outside its subtree are ignored.
    pub root_body: String,
    /// Prefix removed from body, geom and joint names (e.g. `robot0:`).
    pub strip_prefix: String,
    /// MJCF joint name -> model joint name; joints not listed keep their stripped name.
    pub joint_names: Vec<(String, String)>,
    /// Model joint name -> the joint it follows.
    pub mimics: Vec<(String, Mimic)>,
    /// MJCF site name -> name of a fixed child link placed at the site.
    pub site_links: Vec<(String, String)>,
    /// Mass given to site links so that simulators do not default them to 1 kg.
    pub site_link_mass_kg: f64,
}

/// A converted model and the files it came from (for cache hashing and mesh copying).
#[derive(Debug, Clone)]
pub struct MjcfModel {
    pub model: RobotModel,
    /// The main file and every included file, in the order they were read.
    pub source_files: Vec<PathBuf>,
    /// Mesh files referenced by the kept geoms (absolute or as resolved), deduplicated.
    pub mesh_files: Vec<PathBuf>,
}

/// Loads `path` (a top-level MJCF file) and converts the subtree of `conv.root_body`.
pub fn load_mjcf(path: &Path, conv: &MjcfConversion) -> Result<MjcfModel, ModelError> {
    let mut source_files = vec![path.to_path_buf()];
    let root = xml::read_file(path)?;
    if root.name != "mujoco" {
        return Err(root.error("the root element of an MJCF file must be <mujoco>"));
    }
    let base_dir = path.parent().unwrap_or(Path::new(".")).to_path_buf();
    let root = expand_includes(root, &base_dir, &mut source_files, 0)?;
    let mut conv_state = Converter::new(&root, &base_dir, conv)?;
    conv_state.run(&root)?;
    let Converter {
        links,
        joints,
        world_from_root,
        mesh_files,
        ..
    } = conv_state;
    let Some(world_from_root) = world_from_root else {
        return Err(ModelError::Model {
            path: path.to_path_buf(),
            message: format!("no <body name=\"{}\"> in <worldbody>", conv.root_body),
        });
    };
    let mut model = topological_sort(conv.robot_name.clone(), links, joints, 0, world_from_root);
    for (joint, mimic) in &conv.mimics {
        let Some(j) = model.joint_id(joint) else {
            return Err(ModelError::Model {
                path: path.to_path_buf(),
                message: format!("coupled joint '{joint}' does not exist after conversion"),
            });
        };
        model.joints[j].mimic = Some(mimic.clone());
    }
    model.validate().map_err(|message| ModelError::Model {
        path: path.to_path_buf(),
        message,
    })?;
    Ok(MjcfModel {
        model,
        source_files,
        mesh_files,
    })
}

fn expand_includes(
    mut el: Element,
    base_dir: &Path,
    files: &mut Vec<PathBuf>,
    depth: usize,
) -> Result<Element, ModelError> {
    if depth > 16 {
        return Err(el.error("<include> nested more than 16 levels (a cycle?)"));
    }
    let mut children = Vec::with_capacity(el.children.len());
    for child in std::mem::take(&mut el.children) {
        if child.name == "include" {
            let file = child.required_attr("file")?;
            let inc_path = base_dir.join(file);
            if !inc_path.exists() {
                return Err(child.error(format!(
                    "included file '{}' does not exist",
                    inc_path.display()
                )));
            }
            files.push(inc_path.clone());
            let inc = xml::read_file(&inc_path)?;
            if inc.name != "mujoco" {
                return Err(inc.error("an included MJCF file must have <mujoco> as its root"));
            }
            let inc = expand_includes(inc, base_dir, files, depth + 1)?;
            children.extend(inc.children);
        } else {
            children.push(expand_includes(child, base_dir, files, depth + 1)?);
        }
    }
    el.children = children;
    Ok(el)
}

struct MeshAsset {
    file: PathBuf,
    scale: Vector3<f64>,
}

struct Converter<'c> {
    conv: &'c MjcfConversion,
    defaults: Defaults,
    angle_to_rad: f64,
    eulerseq: String,
    autolimits: bool,
    meshes: HashMap<String, MeshAsset>,
    materials: HashMap<String, [f64; 4]>,
    effort: HashMap<String, f64>,
    links: Vec<Link>,
    joints: Vec<Joint>,
    world_from_root: Option<Isometry3<f64>>,
    mesh_files: Vec<PathBuf>,
}

/// Where a body sits: the link it belongs to and the transform from that link's frame to the
/// body frame (not identity when the body's joint is off the body origin).
#[derive(Clone, Copy)]
struct BodyPlace {
    link: LinkId,
    link_from_body: Isometry3<f64>,
}

impl<'c> Converter<'c> {
    fn new(root: &Element, base_dir: &Path, conv: &'c MjcfConversion) -> Result<Self, ModelError> {
        let defaults = Defaults::collect(root)?;
        let mut angle_to_rad = std::f64::consts::PI / 180.0;
        let mut eulerseq = "xyz".to_string();
        let mut autolimits = true;
        let mut meshdir = base_dir.to_path_buf();
        for c in root.children_named("compiler") {
            match c.attr("angle") {
                Some("radian") => angle_to_rad = 1.0,
                Some("degree") => angle_to_rad = std::f64::consts::PI / 180.0,
                Some(other) => {
                    return Err(c.error(format!(
                        "attribute 'angle': expected 'radian' or 'degree', found '{other}'"
                    )))
                }
                None => {}
            }
            if let Some(seq) = c.attr("eulerseq") {
                eulerseq = seq.to_string();
            }
            if let Some(a) = c.attr("autolimits") {
                autolimits = a == "true";
            }
            if let Some(m) = c.attr("meshdir") {
                meshdir = base_dir.join(m);
            }
        }
        let mut me = Converter {
            conv,
            defaults,
            angle_to_rad,
            eulerseq,
            autolimits,
            meshes: HashMap::new(),
            materials: HashMap::new(),
            effort: HashMap::new(),
            links: Vec::new(),
            joints: Vec::new(),
            world_from_root: None,
            mesh_files: Vec::new(),
        };
        for asset in root.children_named("asset") {
            for m in asset.children_named("mesh") {
                let file = me.get(m, "mesh", "file", "main").ok_or_else(|| {
                    m.error("mesh asset without 'file' (inline meshes are not supported)")
                })?;
                let file_path = PathBuf::from(file);
                let name = m.attr("name").map(str::to_string).unwrap_or_else(|| {
                    file_path
                        .file_stem()
                        .map(|s| s.to_string_lossy().into_owned())
                        .unwrap_or_default()
                });
                let scale = match me.get(m, "mesh", "scale", "main") {
                    Some(t) => Vector3::from_vec(m.parse_floats("scale", &t, 3)?),
                    None => Vector3::repeat(1.0),
                };
                me.meshes.insert(
                    name,
                    MeshAsset {
                        file: meshdir.join(file_path),
                        scale,
                    },
                );
            }
            for mat in asset.children_named("material") {
                if let (Some(name), Some(rgba)) = (mat.attr("name"), mat.attr("rgba")) {
                    let v = mat.parse_floats("rgba", rgba, 4)?;
                    me.materials
                        .insert(name.to_string(), [v[0], v[1], v[2], v[3]]);
                }
            }
        }
        for act in root.children_named("actuator") {
            for a in &act.children {
                if let (Some(joint), Some(fr)) = (a.attr("joint"), a.attr("forcerange")) {
                    let v = a.parse_floats("forcerange", fr, 2)?;
                    me.effort
                        .insert(joint.to_string(), v[0].abs().max(v[1].abs()));
                }
            }
        }
        Ok(me)
    }

    /// Attribute value: explicit on the element, else from its class chain.
    fn get(&self, el: &Element, kind: &str, key: &str, childclass: &str) -> Option<String> {
        if let Some(v) = el.attr(key) {
            return Some(v.to_string());
        }
        let class = el.attr("class").unwrap_or(childclass);
        self.defaults.lookup(class, kind, key).map(str::to_string)
    }

    fn check_class(&self, el: &Element) -> Result<(), ModelError> {
        if let Some(c) = el.attr("class") {
            if !self.defaults.classes.contains_key(c) {
                return Err(el.error(format!("unknown default class '{c}'")));
            }
        }
        Ok(())
    }

    fn floats_of(
        &self,
        el: &Element,
        kind: &str,
        key: &str,
        n: usize,
        cc: &str,
    ) -> Result<Option<Vec<f64>>, ModelError> {
        self.get(el, kind, key, cc)
            .map(|t| el.parse_floats(key, &t, n))
            .transpose()
    }

    fn float_of(
        &self,
        el: &Element,
        kind: &str,
        key: &str,
        cc: &str,
    ) -> Result<Option<f64>, ModelError> {
        Ok(self.floats_of(el, kind, key, 1, cc)?.map(|v| v[0]))
    }

    /// `pos` plus one of the orientation attributes.
    fn frame(&self, el: &Element, kind: &str, cc: &str) -> Result<Isometry3<f64>, ModelError> {
        let pos = self
            .floats_of(el, kind, "pos", 3, cc)?
            .unwrap_or(vec![0.0; 3]);
        let rot = self.orientation(el, kind, cc)?;
        Ok(isometry([pos[0], pos[1], pos[2]], rot))
    }

    fn orientation(
        &self,
        el: &Element,
        kind: &str,
        cc: &str,
    ) -> Result<UnitQuaternion<f64>, ModelError> {
        let given: Vec<&str> = ["quat", "axisangle", "euler", "xyaxes", "zaxis"]
            .into_iter()
            .filter(|k| el.attr(k).is_some())
            .collect();
        if given.len() > 1 {
            return Err(el.error(format!(
                "more than one orientation attribute given: {}",
                given.join(", ")
            )));
        }
        let deg = self.angle_to_rad;
        let bad = |what: &str| el.error(format!("attribute '{what}' describes no rotation"));
        if let Some(q) = self.floats_of(el, kind, "quat", 4, cc)? {
            return geometry::rotation_from_wxyz([q[0], q[1], q[2], q[3]])
                .ok_or_else(|| bad("quat"));
        }
        if let Some(a) = self.floats_of(el, kind, "axisangle", 4, cc)? {
            return geometry::rotation_from_axis_angle([a[0], a[1], a[2]], a[3] * deg)
                .ok_or_else(|| bad("axisangle"));
        }
        if let Some(e) = self.floats_of(el, kind, "euler", 3, cc)? {
            return geometry::rotation_from_euler_seq(
                [e[0] * deg, e[1] * deg, e[2] * deg],
                &self.eulerseq,
            )
            .ok_or_else(|| {
                el.error(format!(
                    "compiler eulerseq '{}' is not 3 of xyzXYZ",
                    self.eulerseq
                ))
            });
        }
        if let Some(v) = self.floats_of(el, kind, "xyaxes", 6, cc)? {
            return geometry::rotation_from_xyaxes([v[0], v[1], v[2], v[3], v[4], v[5]])
                .ok_or_else(|| bad("xyaxes"));
        }
        if let Some(v) = self.floats_of(el, kind, "zaxis", 3, cc)? {
            return geometry::rotation_from_zaxis([v[0], v[1], v[2]]).ok_or_else(|| bad("zaxis"));
        }
        Ok(UnitQuaternion::identity())
    }

    fn strip<'a>(&self, name: &'a str) -> &'a str {
        name.strip_prefix(self.conv.strip_prefix.as_str())
            .unwrap_or(name)
    }

    fn run(&mut self, root: &Element) -> Result<(), ModelError> {
        for wb in root.children_named("worldbody") {
            for body in wb.children_named("body") {
                self.find_root(body, Isometry3::identity(), "main")?;
            }
        }
        Ok(())
    }

    fn find_root(
        &mut self,
        body: &Element,
        world_from_parent: Isometry3<f64>,
        cc: &str,
    ) -> Result<(), ModelError> {
        self.check_class(body)?;
        let world_from_body = world_from_parent * self.frame(body, "body", cc)?;
        let cc = body.attr("childclass").unwrap_or(cc).to_string();
        if body.attr("name") == Some(self.conv.root_body.as_str()) {
            if self.world_from_root.is_some() {
                return Err(body.error("the root body name appears twice"));
            }
            // Joints on the root body (a floating base) are ignored: the model is fixed-base.
            self.world_from_root = Some(world_from_body);
            let name = self.strip(body.attr("name").unwrap_or("root")).to_string();
            self.links.push(Link {
                name,
                parent_joint: None,
                inertial: None,
                visuals: Vec::new(),
                collisions: Vec::new(),
            });
            let place = BodyPlace {
                link: 0,
                link_from_body: Isometry3::identity(),
            };
            return self.fill_body(body, place, &cc);
        }
        for child in body.children_named("body") {
            self.find_root(child, world_from_body, &cc)?;
        }
        Ok(())
    }

    /// Adds the body's inertial, geoms and site links to its link, then converts child bodies.
    fn fill_body(&mut self, body: &Element, place: BodyPlace, cc: &str) -> Result<(), ModelError> {
        for el in &body.children {
            self.check_class(el)?;
            match el.name.as_str() {
                "inertial" => {
                    let inertial = self.inertial(el, place.link_from_body, cc)?;
                    self.links[place.link].inertial = Some(inertial);
                }
                "geom" => self.geom(el, place, cc)?,
                "site" => self.site_link(el, place, cc)?,
                "body" => self.child_body(el, place, cc)?,
                _ => {}
            }
        }
        Ok(())
    }

    fn inertial(
        &self,
        el: &Element,
        link_from_body: Isometry3<f64>,
        cc: &str,
    ) -> Result<Inertial, ModelError> {
        let mass_kg = self
            .float_of(el, "inertial", "mass", cc)?
            .ok_or_else(|| el.error("missing attribute 'mass'"))?;
        if mass_kg < 0.0 {
            return Err(el.error(format!("attribute 'mass': {mass_kg} is negative")));
        }
        let inertia = if let Some(d) = self.floats_of(el, "inertial", "diaginertia", 3, cc)? {
            [d[0], d[1], d[2], 0.0, 0.0, 0.0]
        } else if let Some(f) = self.floats_of(el, "inertial", "fullinertia", 6, cc)? {
            [f[0], f[1], f[2], f[3], f[4], f[5]]
        } else {
            return Err(el.error("needs 'diaginertia' or 'fullinertia'"));
        };
        Ok(Inertial {
            link_from_com: link_from_body * self.frame(el, "inertial", cc)?,
            mass_kg,
            inertia,
        })
    }

    fn geom(&mut self, el: &Element, place: BodyPlace, cc: &str) -> Result<(), ModelError> {
        let kind = self
            .get(el, "geom", "type", cc)
            .unwrap_or_else(|| "sphere".into());
        let size = match self.get(el, "geom", "size", cc) {
            Some(t) => {
                let n = t.split_whitespace().count();
                if n == 0 || n > 3 {
                    return Err(el.error(format!(
                        "attribute 'size': expected 1 to 3 numbers, found \"{t}\""
                    )));
                }
                el.parse_floats("size", &t, n)?
            }
            None => Vec::new(),
        };
        let need = |i: usize| -> Result<f64, ModelError> {
            size.get(i).copied().ok_or_else(|| {
                el.error(format!(
                    "geom type '{kind}' needs at least {} size values",
                    i + 1
                ))
            })
        };
        let mut body_from_shape = self.frame(el, "geom", cc)?;
        let fromto = self.floats_of(el, "geom", "fromto", 6, cc)?;
        let mut half_len_from_fromto = None;
        if let Some(ft) = &fromto {
            let a = Vector3::new(ft[0], ft[1], ft[2]);
            let b = Vector3::new(ft[3], ft[4], ft[5]);
            let d = b - a;
            if d.norm() < 1e-12 {
                return Err(el.error("attribute 'fromto': the two points coincide"));
            }
            let rot = geometry::rotation_from_zaxis([d.x, d.y, d.z])
                .unwrap_or_else(UnitQuaternion::identity);
            let mid = (a + b) * 0.5;
            body_from_shape = isometry([mid.x, mid.y, mid.z], rot);
            half_len_from_fromto = Some(d.norm() * 0.5);
        }
        let shape = match kind.as_str() {
            "sphere" => Shape::Sphere { radius_m: need(0)? },
            "capsule" | "cylinder" => {
                let radius_m = need(0)?;
                let half = match half_len_from_fromto {
                    Some(h) => h,
                    None => need(1)?,
                };
                if kind == "capsule" {
                    Shape::Capsule {
                        radius_m,
                        length_m: 2.0 * half,
                    }
                } else {
                    Shape::Cylinder {
                        radius_m,
                        length_m: 2.0 * half,
                    }
                }
            }
            "box" => Shape::Box {
                size_m: Vector3::new(2.0 * need(0)?, 2.0 * need(1)?, 2.0 * need(2)?),
            },
            "mesh" => {
                let mesh = self
                    .get(el, "geom", "mesh", cc)
                    .ok_or_else(|| el.error("geom of type 'mesh' without attribute 'mesh'"))?;
                let asset = self
                    .meshes
                    .get(&mesh)
                    .ok_or_else(|| el.error(format!("no <mesh name=\"{mesh}\"> asset")))?;
                if !self.mesh_files.contains(&asset.file) {
                    self.mesh_files.push(asset.file.clone());
                }
                Shape::Mesh {
                    filename: asset.file.to_string_lossy().into_owned(),
                    scale: asset.scale,
                }
            }
            other => {
                return Err(el.error(format!(
                    "geom type '{other}' is not supported (sphere, capsule, cylinder, box, mesh)"
                )))
            }
        };
        let default_rgba = [0.5, 0.5, 0.5, 1.0];
        let mut rgba = match self.floats_of(el, "geom", "rgba", 4, cc)? {
            Some(v) => [v[0], v[1], v[2], v[3]],
            None => default_rgba,
        };
        if rgba == default_rgba {
            if let Some(m) = self.get(el, "geom", "material", cc) {
                if let Some(c) = self.materials.get(&m) {
                    rgba = *c;
                }
            }
        }
        let contype = self.float_of(el, "geom", "contype", cc)?.unwrap_or(1.0);
        let conaffinity = self.float_of(el, "geom", "conaffinity", cc)?.unwrap_or(1.0);
        let group = self.float_of(el, "geom", "group", cc)?.unwrap_or(0.0);
        let geometry = Geometry {
            name: el.attr("name").map(|n| self.strip(n).to_string()),
            link_from_shape: place.link_from_body * body_from_shape,
            shape,
            rgba: Some(rgba),
        };
        let link = &mut self.links[place.link];
        if group <= 2.0 {
            link.visuals.push(geometry.clone());
        }
        if contype != 0.0 || conaffinity != 0.0 {
            // Collision shapes carry no colour in URDF.
            link.collisions.push(Geometry {
                rgba: None,
                ..geometry
            });
        }
        Ok(())
    }

    fn site_link(&mut self, el: &Element, place: BodyPlace, cc: &str) -> Result<(), ModelError> {
        let Some(name) = el.attr("name") else {
            return Ok(());
        };
        let Some((_, link_name)) = self.conv.site_links.iter().find(|(s, _)| s == name) else {
            return Ok(());
        };
        let link_name = link_name.clone();
        let parent_from_joint = place.link_from_body * self.frame(el, "site", cc)?;
        let m = self.conv.site_link_mass_kg;
        let child = self.links.len();
        self.links.push(Link {
            name: link_name.clone(),
            parent_joint: Some(self.joints.len()),
            inertial: Some(Inertial {
                link_from_com: Isometry3::identity(),
                mass_kg: m,
                // A 1 mm solid sphere of that mass: 2/5 m r^2.
                inertia: [
                    0.4 * m * 1e-6,
                    0.4 * m * 1e-6,
                    0.4 * m * 1e-6,
                    0.0,
                    0.0,
                    0.0,
                ],
            }),
            visuals: Vec::new(),
            collisions: Vec::new(),
        });
        self.joints.push(Joint {
            name: format!("{link_name}_fixed"),
            kind: JointKind::Fixed,
            parent: place.link,
            child,
            parent_from_joint,
            axis: Vector3::z_axis(),
            limits: None,
            dynamics: JointDynamics::default(),
            mimic: None,
        });
        Ok(())
    }

    fn child_body(
        &mut self,
        body: &Element,
        parent: BodyPlace,
        cc: &str,
    ) -> Result<(), ModelError> {
        let parent_body_from_body = self.frame(body, "body", cc)?;
        let cc = body.attr("childclass").unwrap_or(cc).to_string();
        let cc = cc.as_str();
        let body_name = body
            .attr("name")
            .ok_or_else(|| body.error("a body inside the robot needs a name"))?;
        let mjcf_joints: Vec<&Element> = body.children_named("joint").collect();
        if mjcf_joints.len() > 1 {
            return Err(body.error(format!(
                "body '{body_name}' has {} joints; only bodies with at most one joint convert to URDF",
                mjcf_joints.len()
            )));
        }
        if body.child("freejoint").is_some() {
            return Err(body.error("a free joint inside the robot cannot be converted"));
        }
        let link_name = self.strip(body_name).to_string();
        let child = self.links.len();
        let joint_id = self.joints.len();
        self.links.push(Link {
            name: link_name.clone(),
            parent_joint: Some(joint_id),
            inertial: None,
            visuals: Vec::new(),
            collisions: Vec::new(),
        });
        let base = parent.link_from_body * parent_body_from_body;
        let (joint, jpos) = match mjcf_joints.first() {
            None => (
                Joint {
                    name: format!("{link_name}_fixed"),
                    kind: JointKind::Fixed,
                    parent: parent.link,
                    child,
                    parent_from_joint: base,
                    axis: Vector3::z_axis(),
                    limits: None,
                    dynamics: JointDynamics::default(),
                    mimic: None,
                },
                Vector3::zeros(),
            ),
            Some(j) => self.joint(j, parent.link, child, base, cc)?,
        };
        self.joints.push(joint);
        let place = BodyPlace {
            link: child,
            link_from_body: Isometry3::from_parts(
                Translation3::from(-jpos),
                UnitQuaternion::identity(),
            ),
        };
        self.fill_body(body, place, cc)
    }

    fn joint(
        &self,
        j: &Element,
        parent: LinkId,
        child: LinkId,
        parent_from_body: Isometry3<f64>,
        cc: &str,
    ) -> Result<(Joint, Vector3<f64>), ModelError> {
        self.check_class(j)?;
        let mjcf_name = j
            .attr("name")
            .ok_or_else(|| j.error("a joint inside the robot needs a name"))?;
        let name = self
            .conv
            .joint_names
            .iter()
            .find(|(m, _)| m == mjcf_name)
            .map(|(_, n)| n.clone())
            .unwrap_or_else(|| self.strip(mjcf_name).to_string());
        let jtype = self
            .get(j, "joint", "type", cc)
            .unwrap_or_else(|| "hinge".into());
        let kind = match jtype.as_str() {
            "hinge" => JointKind::Revolute,
            "slide" => JointKind::Prismatic,
            other => {
                return Err(j.error(format!(
                    "joint type '{other}' is not supported (hinge, slide)"
                )))
            }
        };
        let pos = self
            .floats_of(j, "joint", "pos", 3, cc)?
            .unwrap_or(vec![0.0; 3]);
        let axis = self
            .floats_of(j, "joint", "axis", 3, cc)?
            .unwrap_or(vec![0.0, 0.0, 1.0]);
        let axis = Vector3::new(axis[0], axis[1], axis[2]);
        if axis.norm() < 1e-12 {
            return Err(j.error("attribute 'axis' is the zero vector"));
        }
        let range = self.floats_of(j, "joint", "range", 2, cc)?;
        let limited = match self.get(j, "joint", "limited", cc).as_deref() {
            Some("true") => true,
            Some("false") => false,
            Some("auto") | None => self.autolimits && range.is_some(),
            Some(other) => {
                return Err(j.error(format!(
                    "attribute 'limited': expected true, false or auto, found '{other}'"
                )))
            }
        };
        let unit = if kind == JointKind::Revolute {
            self.angle_to_rad
        } else {
            1.0
        };
        let limits = if limited {
            let r = range.ok_or_else(|| j.error("limited joint without 'range'"))?;
            if r[0] > r[1] {
                return Err(j.error(format!(
                    "attribute 'range': lower {} is above upper {}",
                    r[0], r[1]
                )));
            }
            Some(JointLimits {
                lower: r[0] * unit,
                upper: r[1] * unit,
                effort: self.effort.get(mjcf_name).copied().unwrap_or(0.0),
                velocity: 0.0,
            })
        } else {
            None
        };
        let dynamics = JointDynamics {
            damping: self.float_of(j, "joint", "damping", cc)?.unwrap_or(0.0),
            friction: self
                .float_of(j, "joint", "frictionloss", cc)?
                .unwrap_or(0.0),
            armature: self.float_of(j, "joint", "armature", cc)?.unwrap_or(0.0),
        };
        let jpos = Vector3::new(pos[0], pos[1], pos[2]);
        let joint = Joint {
            name,
            kind,
            parent,
            child,
            parent_from_joint: parent_from_body * Translation3::from(jpos),
            axis: Unit::new_normalize(axis),
            limits,
            dynamics,
            mimic: None,
        };
        Ok((joint, jpos))
    }
}
