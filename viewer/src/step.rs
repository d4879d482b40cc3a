//! [`StepLogger`]: one recorded step's scene, goals and time series.
use super::*;
use dexlfd_datasets::{StepRecord, VizFrame};
use nalgebra::{Isometry3, Point3};
use std::path::Path;

/// Logs the steps of one episode: the robot's visuals once, then per step the link
/// transforms, the human skeleton, block and goal, and the time series. Used for episode
/// files and for live teleop sessions alike.
pub struct StepLogger {
    /// Links of the robot or scene.
    links: usize,
    /// The links with visuals (the others need no transform), and the world transform last
    /// logged for each (an unchanged one is not logged again).
    shown: Vec<(String, Option<Isometry3<f64>>)>,
    joint_names: Vec<String>,
    tf: Tf,
    goals: GoalStyle,
    goal_series: bool,
    camera: bool,
    eye: Option<Eye>,
}

/// How the achieved and desired goals are drawn, in the scene's frame and at true scale.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GoalStyle {
    /// The Shadow tasks: the block and its goal orientation as boxes of the block's size.
    Block { half_extent_m: f64 },
    /// Position goals: the achieved goal as a point, the desired goal as a point inside a
    /// translucent sphere of the success threshold's radius (when known).
    Position { threshold_m: Option<f64> },
    /// Pose goals (position and orientation): both as axis triads of `size_m`.
    Pose { size_m: f64 },
}

/// A name as one part of a rerun entity path: whitespace and the path's own special
/// characters escaped with a backslash (the Gymnasium scenes have links like "hand mount").
pub fn entity_part(name: &str) -> String {
    let mut out = String::with_capacity(name.len());
    for c in name.chars() {
        if c.is_whitespace() || matches!(c, '/' | '\\' | '[' | ']' | '{' | '}' | '"' | '#' | '*') {
            out.push('\\');
        }
        out.push(c);
    }
    out
}

/// The 3D eye of a Shadow hand scene: 0.45 m from the block's start, looking at it from the
/// side and above.
pub fn hand_eye(block: [f64; 3]) -> Eye {
    Eye {
        position: [block[0] + 0.30, block[1] - 0.30, block[2] + 0.20],
        look_target: block,
        up: [0.0, 0.0, 1.0],
    }
}

const ACHIEVED_RGB: [u8; 3] = [230, 140, 50];
const DESIRED_RGB: [u8; 3] = [60, 200, 255];

fn rgb(c: [u8; 3]) -> Color {
    Color::rgb(c[0], c[1], c[2])
}

fn f32s(v: [f64; 3]) -> [f32; 3] {
    [v[0] as f32, v[1] as f32, v[2] as f32]
}

fn quat(q: [f64; 4]) -> [f32; 4] {
    [q[0] as f32, q[1] as f32, q[2] as f32, q[3] as f32]
}

impl StepLogger {
    /// Logs the static parts: the robot or scene from `urdf` (its path resolves relative
    /// meshes), the world's up axis and the series names. `goals` says how goals are drawn.
    pub fn new(
        rec: &RecordingStream,
        robot: Option<(&str, &Path)>,
        goals: GoalStyle,
    ) -> Result<Self, ViewerError> {
        let mut links = 0;
        let mut shown = Vec::new();
        let mut joint_names: Vec<String> = Vec::new();
        if let Some((urdf, urdf_path)) = robot {
            let model = log_robot(rec, urdf, urdf_path)?;
            links = model.links.len();
            shown = model
                .links
                .iter()
                .filter(|l| !l.visuals.is_empty())
                .map(|l| (l.name.clone(), None))
                .collect();
            joint_names = dexlfd_robot::Kinematics::new(&model).dof_names().to_vec();
        }
        // World: z up (the Shadow scene and PyBullet).
        rec.log_static("world", Arch::right_hand_z_up())?;
        // One entity per series group, one instance per joint: three log calls a step instead
        // of one per joint and quantity (each rerun-sdk call costs about 0.1 ms).
        if !joint_names.is_empty() {
            for (what, color) in [("target", [230, 120, 40]), ("position", [60, 130, 220])] {
                rec.log_static(
                    format!("plots/joints/{what}"),
                    Arch::new("SeriesLines")
                        .with(
                            "names",
                            joint_names
                                .iter()
                                .map(|n| format!("{n} {what}"))
                                .collect::<Vec<_>>(),
                        )
                        .with("colors", vec![rgb(color); joint_names.len()]),
                )?;
            }
        }
        Ok(StepLogger {
            links,
            shown,
            joint_names,
            tf: Tf::default(),
            goals,
            goal_series: !matches!(goals, GoalStyle::Block { .. }),
            camera: false,
            eye: None,
        })
    }

    /// The panels this logger fills.
    pub fn layout(&self) -> Layout {
        Layout {
            joints: !self.joint_names.is_empty(),
            goal: self.goal_series,
            camera: self.camera,
            eye: self.eye,
        }
    }

    /// Robot links logged.
    pub fn link_count(&self) -> usize {
        self.links
    }

    /// Logs step `k` (on the `step` and `sim_time` timelines) with its viewer frame.
    pub fn log_step(
        &mut self,
        rec: &RecordingStream,
        k: usize,
        s: &StepRecord,
        f: Option<&VizFrame>,
    ) -> Result<(), ViewerError> {
        self.log_step_parts(rec, k, s, f, true)
    }

    /// [`Self::log_step`], with the 3D scene (robot, hand, goals) left out unless `scene`:
    /// the time series are logged either way.
    pub fn log_step_parts(
        &mut self,
        rec: &RecordingStream,
        k: usize,
        s: &StepRecord,
        f: Option<&VizFrame>,
        scene: bool,
    ) -> Result<(), ViewerError> {
        rec.set_time_sequence("step", k as i64);
        rec.set_duration_secs("sim_time", s.sim_time);
        if !scene {
            return self.log_series(rec, s);
        }
        if let Some(f) = f {
            self.log_viz(rec, f)?;
        }
        let has_goal_poses = f.is_some_and(|f| f.achieved_goal.is_some());
        if !has_goal_poses && s.achieved_goal.len() >= 2 {
            // Goal spaces without recorded poses (point tasks, HandReach's five fingertips,
            // datasets recorded before scenes): points of three numbers each, or one point
            // of two (z = 0).
            let points = |g: &[f64]| -> Vec<[f64; 3]> {
                if g.len().is_multiple_of(3) {
                    g.chunks(3).map(|c| [c[0], c[1], c[2]]).collect()
                } else {
                    vec![[g[0], g[1], g.get(2).copied().unwrap_or(0.0)]]
                }
            };
            self.log_position_goals(rec, &points(&s.achieved_goal), &points(&s.desired_goal))?;
        }
        self.log_series(rec, s)
    }

    /// The step's time series: goal distance and height or angle, action, joints, reward and
    /// success.
    fn log_series(&mut self, rec: &RecordingStream, s: &StepRecord) -> Result<(), ViewerError> {
        if self.goal_series {
            self.log_goal_series(rec, &s.achieved_goal, &s.desired_goal)?;
        }
        if !s.action.is_empty() {
            rec.log("plots/action", Arch::scalars(s.action.clone()))?;
        }
        let n = self.joint_names.len();
        if n > 0 && s.joint_targets.len() >= n && s.joint_positions.len() >= n {
            rec.log(
                "plots/joints/target",
                Arch::scalars(s.joint_targets[..n].to_vec()),
            )?;
            rec.log(
                "plots/joints/position",
                Arch::scalars(s.joint_positions[..n].to_vec()),
            )?;
        }
        rec.log("plots/task/reward", Arch::scalars(s.reward))?;
        rec.log(
            "plots/task/success",
            Arch::scalars(if s.success { 1.0 } else { 0.0 }),
        )?;
        Ok(())
    }

    fn log_viz(&mut self, rec: &RecordingStream, f: &VizFrame) -> Result<(), ViewerError> {
        self.tf.update(f);
        if let Some(img) = &f.image {
            let media = if img.format == "png" {
                "image/png"
            } else {
                "image/jpeg"
            };
            rec.log(
                "camera",
                Arch::new("EncodedImage")
                    .with("contents", Val::Bytes(img.data.clone()))
                    .with("media_type", media),
            )?;
            self.camera = true;
        }
        for (l, last) in &mut self.shown {
            if let Some(t) = self.tf.world_from(l) {
                if *last != Some(t) {
                    rec.log(format!("world/robot/{}", entity_part(l)), transform(&t))?;
                    *last = Some(t);
                }
            }
        }
        if let Some((frame, pts)) = &f.keypoints {
            if let Some(t) = self.tf.world_from(frame) {
                let world: Vec<[f32; 3]> = pts
                    .iter()
                    .map(|p| {
                        let w = t.transform_point(&Point3::new(p[0], p[1], p[2]));
                        [w.x as f32, w.y as f32, w.z as f32]
                    })
                    .collect();
                rec.log(
                    "world/human/keypoints",
                    Arch::new("Points3D")
                        .with("positions", world.clone())
                        .with("radii", vec![0.003])
                        .with("colors", vec![Color::rgb(40, 200, 120)]),
                )?;
                if world.len() == 21 {
                    let strips: Vec<Vec<[f32; 3]>> = BONES
                        .iter()
                        .map(|&(a, b)| vec![world[a], world[b]])
                        .collect();
                    rec.log(
                        "world/human/bones",
                        Arch::new("LineStrips3D")
                            .with("strips", strips)
                            .with("radii", vec![0.0012])
                            .with("colors", vec![Color::rgb(40, 200, 120)]),
                    )?;
                }
            }
        }
        let (Some(a), Some(d)) = (&f.achieved_goal, &f.desired_goal) else {
            return Ok(());
        };
        match self.goals {
            GoalStyle::Block { half_extent_m } => {
                // The eye frames the hand and the block where the episode starts (the block
                // sits on the palm), so that a block dropped far away does not widen the view.
                self.eye.get_or_insert_with(|| hand_eye(a.position));
                let h = half_extent_m as f32;
                for (ent, p, solid) in [("world/block", a, true), ("world/goal", d, false)] {
                    rec.log(
                        ent,
                        Arch::new("Boxes3D")
                            .with("centers", vec![f32s(p.position)])
                            .with("half_sizes", vec![[h, h, h]])
                            .with("quaternions", vec![quat(p.orientation_xyzw)])
                            .with(
                                "colors",
                                vec![rgb(if solid { ACHIEVED_RGB } else { DESIRED_RGB })],
                            )
                            .with("fill_mode", if solid { "solid" } else { "majorwireframe" }),
                    )?;
                }
            }
            GoalStyle::Position { .. } => {
                self.log_position_goals(rec, &[a.position], &[d.position])?
            }
            GoalStyle::Pose { size_m } => {
                for (ent, p, c) in [
                    ("world/achieved", a, ACHIEVED_RGB),
                    ("world/desired", d, DESIRED_RGB),
                ] {
                    let r = iso(p.position, p.orientation_xyzw).rotation;
                    let axes: Vec<[f32; 3]> = [
                        nalgebra::Vector3::x(),
                        nalgebra::Vector3::y(),
                        nalgebra::Vector3::z(),
                    ]
                    .iter()
                    .map(|v| {
                        let w = r * v * size_m;
                        [w.x as f32, w.y as f32, w.z as f32]
                    })
                    .collect();
                    let o = f32s(p.position);
                    rec.log(
                        ent,
                        Arch::new("Arrows3D")
                            .with("vectors", axes)
                            .with("origins", vec![o, o, o])
                            .with(
                                "colors",
                                vec![
                                    Color::rgb(220, 60, 60),
                                    Color::rgb(60, 200, 80),
                                    Color::rgb(60, 110, 230),
                                ],
                            )
                            .with("radii", vec![0.002]),
                    )?;
                    rec.log(
                        format!("{ent}/center"),
                        Arch::new("Points3D")
                            .with("positions", vec![o])
                            .with("radii", vec![0.004])
                            .with("colors", vec![rgb(c)]),
                    )?;
                }
            }
        }
        Ok(())
    }

    /// The achieved goal as points; the desired one as points, a single one inside a
    /// translucent sphere of the success threshold's radius (a threshold on several points'
    /// joint distance has no sphere to draw).
    fn log_position_goals(
        &self,
        rec: &RecordingStream,
        achieved: &[[f64; 3]],
        desired: &[[f64; 3]],
    ) -> Result<(), ViewerError> {
        for (ent, pts, c) in [
            ("world/achieved", achieved, ACHIEVED_RGB),
            ("world/desired", desired, DESIRED_RGB),
        ] {
            rec.log(
                ent,
                Arch::new("Points3D")
                    .with(
                        "positions",
                        pts.iter().map(|p| f32s(*p)).collect::<Vec<_>>(),
                    )
                    .with("radii", vec![0.008])
                    .with("colors", vec![rgb(c)]),
            )?;
        }
        if let (
            GoalStyle::Position {
                threshold_m: Some(t),
            },
            [d],
        ) = (self.goals, desired)
        {
            rec.log(
                "world/desired/threshold",
                Arch::new("Ellipsoids3D")
                    .with("centers", vec![f32s(*d)])
                    .with("radii", vec![t as f32])
                    .with("colors", vec![Color::rgba(60, 200, 255, 70)])
                    .with("fill_mode", "solid"),
            )?;
        }
        Ok(())
    }

    /// `plots/goal/distance` (of the goals' first three numbers), and `plots/goal/height`
    /// (the achieved goal's z: the object, or the gripper in FetchReach) for 3-number goals
    /// or `plots/goal/angle` (radians between the orientations) for 7-number pose goals.
    fn log_goal_series(
        &self,
        rec: &RecordingStream,
        a: &[f64],
        d: &[f64],
    ) -> Result<(), ViewerError> {
        if !matches!(a.len(), 2 | 3 | 7) || a.len() != d.len() {
            return Ok(());
        }
        let n = a.len().min(3);
        let dist = a[..n]
            .iter()
            .zip(&d[..n])
            .map(|(x, y)| (x - y) * (x - y))
            .sum::<f64>()
            .sqrt();
        rec.log("plots/goal/distance", Arch::scalars(dist))?;
        if a.len() == 3 {
            rec.log("plots/goal/height", Arch::scalars(a[2]))?;
        }
        if a.len() == 7 {
            let dot: f64 = a[3..].iter().zip(&d[3..]).map(|(x, y)| x * y).sum();
            let angle = 2.0 * dot.abs().min(1.0).acos();
            rec.log("plots/goal/angle", Arch::scalars(angle))?;
        }
        Ok(())
    }
}
