//! The robot or scene from its URDF, posed by the recorded link transforms, and the human
//! hand's skeleton.
use super::*;
use dexlfd_datasets::{DatasetIndex, Episode, VizFrame};
use dexlfd_robot::model::Shape;
use dexlfd_robot::urdf::parse_urdf;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

pub(super) fn iso(translation: [f64; 3], xyzw: [f64; 4]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(translation[0], translation[1], translation[2]),
        UnitQuaternion::from_quaternion(Quaternion::new(xyzw[3], xyzw[0], xyzw[1], xyzw[2])),
    )
}

pub(super) fn transform(t: &Isometry3<f64>) -> Arch {
    let v = t.translation.vector;
    let q = t.rotation;
    Arch::transform(
        [v.x as f32, v.y as f32, v.z as f32],
        [q.i as f32, q.j as f32, q.k as f32, q.w as f32],
    )
}

/// Accumulated `/viz/tf`: child -> (parent, parent_from_child).
#[derive(Default)]
pub(super) struct Tf(HashMap<String, (String, Isometry3<f64>)>);

impl Tf {
    pub(super) fn update(&mut self, frame: &VizFrame) {
        for t in &frame.transforms {
            self.0.insert(
                t.child.clone(),
                (t.parent.clone(), iso(t.translation, t.rotation_xyzw)),
            );
        }
    }

    /// world_from_frame by chaining parents up to `world` (None if the chain breaks).
    pub(super) fn world_from(&self, frame: &str) -> Option<Isometry3<f64>> {
        let mut out = Isometry3::identity();
        let mut cur = frame.to_string();
        for _ in 0..256 {
            if cur == "world" {
                return Some(out);
            }
            let (parent, t) = self.0.get(&cur)?;
            out = t * out;
            cur = parent.clone();
        }
        None
    }
}

/// Where an episode's URDF comes from: the dataset's robot/ copy when the episode sits in a
/// dataset, else the episode's `/robot_description`.
pub(super) fn urdf_for(
    episode: &Episode,
    path: &Path,
    dataset: Option<&Path>,
) -> Result<Option<(String, PathBuf)>, ViewerError> {
    let dataset = dataset.map(Path::to_path_buf).or_else(|| {
        path.parent()
            .and_then(Path::parent)
            .filter(|d| d.join("dataset.json").is_file())
            .map(Path::to_path_buf)
    });
    if let Some(d) = dataset {
        if let Some(r) = DatasetIndex::read(&d)?.robot {
            let file = d.join(&r.urdf);
            let text = std::fs::read_to_string(&file).map_err(|e| ViewerError::Input {
                path: file.clone(),
                message: format!("cannot read the dataset's URDF: {e}"),
            })?;
            return Ok(Some((text, file)));
        }
    }
    Ok(episode.urdf.clone().map(|u| (u, path.to_path_buf())))
}

pub(super) const BONES: [(usize, usize); 21] = [
    (0, 1),
    (1, 2),
    (2, 3),
    (3, 4),
    (0, 5),
    (5, 6),
    (6, 7),
    (7, 8),
    (5, 9),
    (9, 10),
    (10, 11),
    (11, 12),
    (9, 13),
    (13, 14),
    (14, 15),
    (15, 16),
    (13, 17),
    (0, 17),
    (17, 18),
    (18, 19),
    (19, 20),
];

/// Logs the robot's visuals once (static): meshes as Asset3D, primitives as shapes, under
/// `world/robot/<link>/visual_<i>`. Returns the model it read.
pub(super) fn log_robot(
    rec: &RecordingStream,
    urdf: &str,
    urdf_path: &Path,
) -> Result<dexlfd_robot::RobotModel, ViewerError> {
    let model = parse_urdf(urdf, urdf_path).map_err(|e| ViewerError::Input {
        path: urdf_path.to_path_buf(),
        message: format!("the robot description is not a URDF dexlfd reads: {e}"),
    })?;
    let base = urdf_path.parent().unwrap_or(Path::new("."));
    for link in &model.links {
        for (i, g) in link.visuals.iter().enumerate() {
            let ent = format!("world/robot/{}/visual_{i}", entity_part(&link.name));
            let t = g.link_from_shape;
            let color = g.rgba.map(|c| {
                Color::rgba(
                    (c[0] * 255.0) as u8,
                    (c[1] * 255.0) as u8,
                    (c[2] * 255.0) as u8,
                    (c[3] * 255.0) as u8,
                )
            });
            let v = t.translation.vector;
            let q = t.rotation;
            let (tr, rot) = (
                [v.x as f32, v.y as f32, v.z as f32],
                [q.i as f32, q.j as f32, q.k as f32, q.w as f32],
            );
            match &g.shape {
                Shape::Mesh { filename, scale } => {
                    let file = {
                        let f = PathBuf::from(filename.trim_start_matches("file://"));
                        if f.is_absolute() {
                            f
                        } else {
                            base.join(f)
                        }
                    };
                    if !file.is_file() {
                        return Err(ViewerError::MissingMesh {
                            path: urdf_path.to_path_buf(),
                            mesh: file,
                        });
                    }
                    rec.log_static(
                        ent.as_str(),
                        Arch::transform(tr, rot)
                            .with("scale", [scale.x as f32, scale.y as f32, scale.z as f32]),
                    )?;
                    let mut asset =
                        Arch::new("Asset3D").with("path", file.to_string_lossy().into_owned());
                    if let Some(c) = color {
                        asset = asset.with("albedo_factor", c);
                    }
                    rec.log_static(ent.as_str(), asset)?;
                }
                shape => {
                    rec.log_static(ent.as_str(), Arch::transform(tr, rot))?;
                    let c = color.unwrap_or(Color::rgb(180, 180, 190));
                    let arch = match shape {
                        Shape::Box { size_m } => Arch::new("Boxes3D").with(
                            "half_sizes",
                            vec![[
                                size_m.x as f32 / 2.0,
                                size_m.y as f32 / 2.0,
                                size_m.z as f32 / 2.0,
                            ]],
                        ),
                        Shape::Sphere { radius_m } => {
                            Arch::new("Ellipsoids3D").with("radii", vec![*radius_m as f32])
                        }
                        Shape::Cylinder { radius_m, length_m } => Arch::new("Cylinders3D")
                            .with("lengths", vec![*length_m as f32])
                            .with("radii", vec![*radius_m as f32]),
                        Shape::Capsule { radius_m, length_m } => Arch::new("Capsules3D")
                            .with("lengths", vec![*length_m as f32])
                            .with("radii", vec![*radius_m as f32])
                            .with("translations", vec![[0.0, 0.0, -(*length_m as f32) / 2.0]]),
                        Shape::Mesh { .. } => unreachable!("handled above"),
                    };
                    let arch = arch.with("colors", vec![c]);
                    let arch = if matches!(shape, Shape::Capsule { .. }) {
                        arch
                    } else {
                        arch.with("fill_mode", "solid")
                    };
                    rec.log_static(ent.as_str(), arch)?;
                }
            }
        }
    }
    Ok(model)
}

/// The block size from an env configuration (JSON), else the Shadow tasks' default
/// ([`dexlfd_robot::shadow::BLOCK_HALF_EXTENT_M`]).
pub fn block_half_extent(env_config: Option<&str>) -> f64 {
    env_config
        .and_then(|c| serde_json::from_str::<serde_json::Value>(c).ok())
        .and_then(|v| v.get("block_half_extent_m").and_then(|x| x.as_f64()))
        .unwrap_or(dexlfd_robot::shadow::BLOCK_HALF_EXTENT_M)
}
