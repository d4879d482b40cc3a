//! # dexlfd-viewer
//!
//! What dexlfd records, as rerun recordings (rerun 0.36) with a default blueprint:
//!
//! - an **episode** (`episode_NNNNNN.mcap`): the robot or scene from the URDF (meshes
//!   resolved; the Shadow hand, or a Gymnasium-Robotics task's MuJoCo scene) posed by the
//!   recorded link transforms (`/viz/tf`), the human keypoints as a skeleton in the palm
//!   frame, the goals at true scale ([`GoalStyle`]: the Shadow block and its goal as boxes, a
//!   position goal inside a sphere of the success threshold, pose goals as axis triads), the
//!   env's camera frames when recorded (`/camera`), time series of actions, joint targets vs
//!   joint positions (tasks with joints), goal distance and height or angle (tasks without
//!   them), reward and success, and the episode's metadata as text; timelines `step` and
//!   `sim_time`;
//! - a **dataset**: one chosen episode as above plus an overview (success rate, histograms of
//!   returns and of the goal distance d(g_init, g));
//! - a **run** (`metrics.csv`): learning curves (test and train success, losses, expert
//!   buffer, the methods' own quantities) against the `epoch`, `cycle` and `wall_time`
//!   timelines; with evaluation episodes in `RUN/eval` (`dexlfd eval`), the first one in a
//!   second tab.
//!
//! Entities: `world/robot/<link>` (transform per step; visuals below it), `world/human/...`,
//! `world/block`, `world/goal` (Shadow tasks), `world/achieved`, `world/desired` (others),
//! `camera`, `plots/...`, `info`, `dataset/...`, `curves/...`, `run_info`.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use dexlfd_datasets::{
    read_episode, read_episode_with_viz, DatasetError, DatasetIndex, Episode, StepRecord, VizFrame,
    GOAL_THRESHOLD_KEY,
};
use dexlfd_robot::model::Shape;
use dexlfd_robot::urdf::parse_urdf;
use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion};
pub mod bench;
pub mod blueprint;
pub mod stream;

pub use blueprint::{Blueprint, Eye, Part};
pub use stream::{Arch, Color, RecordingStream, Sink, Val};

/// Errors of the viewer; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum ViewerError {
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    #[error("{path}: {message}")]
    Input { path: PathBuf, message: String },
    #[error("{path}: the URDF references {mesh}, which does not exist")]
    MissingMesh { path: PathBuf, mesh: PathBuf },
    #[error("{path}: the episode is of a Shadow hand task but carries no robot description (no /robot_description, no robot/ beside it)")]
    MissingUrdf { path: PathBuf },
    #[error("rerun: {0}")]
    Rerun(String),
}

/// What a path is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Episode,
    Dataset,
    Run,
}

/// Decides what `path` is, or says what was expected.
pub fn kind_of(path: &Path) -> Result<Kind, ViewerError> {
    let input = |message: &str| ViewerError::Input {
        path: path.to_path_buf(),
        message: message.into(),
    };
    if path.is_dir() {
        if path.join("dataset.json").is_file() {
            return Ok(Kind::Dataset);
        }
        if path.join("metrics.csv").is_file() {
            return Ok(Kind::Run);
        }
        return Err(input(
            "a directory that is neither a dataset (dataset.json) nor a run (metrics.csv)",
        ));
    }
    if !path.exists() {
        return Err(input("does not exist"));
    }
    let mut magic = [0u8; 8];
    use std::io::Read;
    let n = std::fs::File::open(path)
        .and_then(|mut f| f.read(&mut magic))
        .map_err(|e| input(&e.to_string()))?;
    if n < 8 || &magic != b"\x89MCAP0\r\n" {
        return Err(input(
            "not an MCAP file (expected an episode .mcap, a dataset directory or a run directory)",
        ));
    }
    Ok(Kind::Episode)
}

/// What was logged.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Summary {
    pub episodes: usize,
    pub steps: usize,
    pub links: usize,
    pub curves: usize,
    /// What the episode tab shows besides the scene.
    pub layout: Layout,
    /// Said to the user, e.g. that a dataset has no scene model.
    pub note: Option<String>,
}

/// The episode tab's panels, chosen from what the episode holds.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Layout {
    /// Joint targets and positions (the Shadow tasks).
    pub joints: bool,
    /// Goal series: distance, and height or rotation angle (goal spaces of 2, 3 or 7 numbers).
    pub goal: bool,
    /// The environment's camera frames (`/camera`, recorded with `--render`).
    pub camera: bool,
    /// Where the 3D view's eye starts (the Shadow tasks: on the hand and the block where
    /// they start, whatever the block does later); `None`: rerun frames everything logged.
    pub eye: Option<Eye>,
}

/// The application id of every dexlfd recording (blueprints apply per application).
pub const APP_ID: &str = "dexlfd";

/// Logs `path` (episode, dataset or run) into `rec` and sends the default blueprint.
/// `episode` picks a dataset's episode (default: the first).
pub fn log_path(
    rec: &RecordingStream,
    path: &Path,
    episode: Option<usize>,
) -> Result<Summary, ViewerError> {
    match kind_of(path)? {
        Kind::Episode => {
            let s = log_episode(rec, path, None)?;
            send_blueprint(rec, episode_blueprint(false, s.layout))?;
            Ok(s)
        }
        Kind::Dataset => {
            let index = DatasetIndex::read(path)?;
            let n = index.episodes.len();
            let i = episode.unwrap_or(0);
            if n == 0 {
                return Err(ViewerError::Input {
                    path: path.to_path_buf(),
                    message: "the dataset has no episodes".into(),
                });
            }
            if i >= n {
                return Err(ViewerError::Input {
                    path: path.to_path_buf(),
                    message: format!("--episode {i}: the dataset has {n} episodes (0..{})", n - 1),
                });
            }
            log_dataset_overview(rec, path, &index)?;
            let file = path.join(&index.episodes[i].file);
            let mut s = log_episode(rec, &file, Some(path))?;
            s.episodes = n;
            send_blueprint(rec, episode_blueprint(true, s.layout))?;
            Ok(s)
        }
        Kind::Run => {
            let mut s = log_run(rec, path)?;
            // The run's evaluation episodes (`dexlfd eval`, default RUN/eval): the first one
            // in a second tab, the policy acting next to its curves.
            let eval = path.join("eval");
            let index = eval
                .join("dataset.json")
                .is_file()
                .then(|| DatasetIndex::read(&eval))
                .transpose()?;
            match index.filter(|i| !i.episodes.is_empty()) {
                Some(index) => {
                    let e = log_episode(rec, &eval.join(&index.episodes[0].file), Some(&eval))?;
                    s.episodes = index.episodes.len();
                    s.steps = e.steps;
                    s.links = e.links;
                    s.note = e.note;
                    send_blueprint(rec, run_with_eval_blueprint(e.layout))?;
                }
                None => send_blueprint(rec, run_blueprint())?,
            }
            Ok(s)
        }
    }
}

/// Sends `b` as the active and default blueprint.
fn send_blueprint(rec: &RecordingStream, b: Blueprint) -> Result<(), ViewerError> {
    b.send(rec, true, true)
}

/// 3D scene beside the time series, info below; with `overview`, a dataset tab too.
pub fn episode_blueprint(overview: bool, layout: Layout) -> Blueprint {
    let episode = episode_container(layout);
    let root = if overview {
        Part::tabs(vec![
            episode,
            Part::horizontal(vec![
                Part::view("BarChartView", "Returns", "/dataset/returns"),
                Part::view(
                    "BarChartView",
                    "Goal distance d(g_init, g)",
                    "/dataset/goal_distance",
                ),
                Part::view("TextDocumentView", "Dataset", "/dataset/info"),
            ])
            .named("Dataset"),
        ])
    } else {
        episode
    };
    Blueprint::new(root)
}

/// The episode tab: the 3D scene beside the time series (joints and goal series where the
/// episode has them), the episode's info below them.
fn episode_container(layout: Layout) -> Part {
    let mut series = Vec::new();
    if layout.joints {
        series.push(Part::view(
            "TimeSeriesView",
            "Joint targets vs positions",
            "/plots/joints",
        ));
    }
    if layout.goal {
        series.push(Part::view(
            "TimeSeriesView",
            "Goal: distance, height or angle",
            "/plots/goal",
        ));
    }
    series.push(Part::view("TimeSeriesView", "Action", "/plots/action"));
    series.push(Part::horizontal(vec![
        Part::view("TimeSeriesView", "Reward and success", "/plots/task"),
        Part::view("TextDocumentView", "Episode", "/info"),
    ]));
    let plots = Part::vertical(series);
    let scene = Part::view("Spatial3DView", "Scene", "/world").with_eye(layout.eye);
    let scene = if layout.camera {
        Part::vertical(vec![
            scene,
            Part::view("Spatial2DView", "Camera", "/camera"),
        ])
        .with_shares(vec![0.6, 0.4])
    } else {
        scene
    };
    Part::horizontal(vec![scene, plots])
        .with_shares(vec![0.55, 0.45])
        .named("Episode")
}

/// Learning curves.
pub fn run_blueprint() -> Blueprint {
    Blueprint::new(run_container())
}

/// A run's learning curves, and its evaluation episodes (`dexlfd eval`) in a second tab.
pub fn run_with_eval_blueprint(layout: Layout) -> Blueprint {
    Blueprint::new(Part::tabs(vec![run_container(), episode_container(layout)]))
}

fn run_container() -> Part {
    Part::vertical(vec![
        Part::horizontal(vec![
            Part::view("TimeSeriesView", "Success", "/curves/success"),
            Part::view("TimeSeriesView", "Losses", "/curves/loss"),
        ]),
        Part::horizontal(vec![
            Part::view("TimeSeriesView", "Expert buffer", "/curves/expert"),
            Part::view(
                "TimeSeriesView",
                "Method (discriminator accuracy, Q-filter, GAIL weight)",
                "/curves/method",
            ),
            Part::view("TextDocumentView", "Run", "/run_info"),
        ]),
    ])
    .named("Learning curves")
}

fn iso(translation: [f64; 3], xyzw: [f64; 4]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(translation[0], translation[1], translation[2]),
        UnitQuaternion::from_quaternion(Quaternion::new(xyzw[3], xyzw[0], xyzw[1], xyzw[2])),
    )
}

fn transform(t: &Isometry3<f64>) -> Arch {
    let v = t.translation.vector;
    let q = t.rotation;
    Arch::transform(
        [v.x as f32, v.y as f32, v.z as f32],
        [q.i as f32, q.j as f32, q.k as f32, q.w as f32],
    )
}

/// Accumulated `/viz/tf`: child -> (parent, parent_from_child).
#[derive(Default)]
struct Tf(HashMap<String, (String, Isometry3<f64>)>);

impl Tf {
    fn update(&mut self, frame: &VizFrame) {
        for t in &frame.transforms {
            self.0.insert(
                t.child.clone(),
                (t.parent.clone(), iso(t.translation, t.rotation_xyzw)),
            );
        }
    }

    /// world_from_frame by chaining parents up to `world` (None if the chain breaks).
    fn world_from(&self, frame: &str) -> Option<Isometry3<f64>> {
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
fn urdf_for(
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

const BONES: [(usize, usize); 21] = [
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
fn log_robot(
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

/// The live view of a teleop session: the dataset's robot once, then every step as it is
/// recorded, on a `session_step` timeline that runs across episodes (and an `episode` one).
pub struct LiveView<'a> {
    rec: &'a RecordingStream,
    logger: StepLogger,
    steps: i64,
    error: Option<String>,
    /// Steps whose 3D scene is left out before the next one is logged (see [`LiveView::log`]).
    skip: usize,
    /// Steps logged with and without their scene.
    pub scenes: usize,
    pub series_only: usize,
}

/// The live view's share of a control step, milliseconds: a step whose 3D scene took longer
/// to log is followed by as many steps without a scene as keep the average within it (a fifth
/// of a 30 Hz step).
pub const LIVE_SCENE_BUDGET_MS: f64 = 6.7;

impl<'a> LiveView<'a> {
    /// Sends the episode blueprint and logs the robot (`urdf`, whose relative meshes resolve
    /// against `urdf_path`); `env_config` is the task's configuration (for the block size).
    pub fn start(
        rec: &'a RecordingStream,
        urdf: Option<&str>,
        urdf_path: &Path,
        env_config: &serde_json::Value,
    ) -> Result<Self, ViewerError> {
        let layout = Layout {
            joints: true,
            goal: false,
            camera: false,
            eye: None,
        };
        send_blueprint(rec, episode_blueprint(false, layout))?;
        let half = block_half_extent(Some(&env_config.to_string()));
        let logger = StepLogger::new(
            rec,
            urdf.map(|u| (u, urdf_path)),
            GoalStyle::Block {
                half_extent_m: half,
            },
        )?;
        Ok(LiveView {
            rec,
            logger,
            steps: 0,
            error: None,
            skip: 0,
            scenes: 0,
            series_only: 0,
        })
    }

    /// Logs one recorded step of `episode`. A failure is kept (the first one, see
    /// [`LiveView::error`]) rather than returned: the view must not stop the recording.
    ///
    /// The view keeps up with the control loop by dropping scene frames, never steps: every
    /// step's time series are logged, and the 3D scene (about 30 rerun-sdk calls, 13-17 ms
    /// here) of as many steps as keep the average cost within [`LIVE_SCENE_BUDGET_MS`] (the
    /// recording itself is unaffected).
    pub fn log(&mut self, episode: usize, record: &StepRecord, viz: &VizFrame) {
        self.rec.set_time_sequence("session_step", self.steps);
        self.rec.set_time_sequence("episode", episode as i64);
        self.steps += 1;
        let scene = self.skip == 0;
        let t = std::time::Instant::now();
        if let Err(e) = self
            .logger
            .log_step_parts(self.rec, record.step as usize, record, Some(viz), scene)
            .and_then(|()| self.rec.send())
        {
            self.error.get_or_insert(e.to_string());
        }
        if scene {
            self.scenes += 1;
            let ms = t.elapsed().as_secs_f64() * 1e3;
            self.skip = (ms / LIVE_SCENE_BUDGET_MS).floor() as usize;
        } else {
            self.series_only += 1;
            self.skip -= 1;
        }
    }

    /// The first logging failure, if any.
    pub fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }
}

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

/// The episode's metadata as a Markdown table.
pub fn episode_markdown(title: &str, episode: &Episode) -> String {
    let mut md = format!(
        "# Episode {title}\n\n| | |\n|---|---|\n| task | {} |\n| seed | {} |\n| source | {} {} |\n| success | {} |\n| return | {:.2} |\n| steps | {} |\n| hindsight goals | {} |\n",
        episode.task,
        episode.meta.seed,
        episode.meta.source_kind,
        episode.meta.source_path,
        episode.success,
        episode.return_,
        episode.steps.len().saturating_sub(1),
        episode.meta.hindsight_goals,
    );
    for (k, v) in &episode.meta.extra {
        md.push_str(&format!("| {k} | {v} |\n"));
    }
    md
}

/// Logs one episode file (see the crate docs).
pub fn log_episode(
    rec: &RecordingStream,
    path: &Path,
    dataset: Option<&Path>,
) -> Result<Summary, ViewerError> {
    let (episode, viz) = read_episode_with_viz(path)?;
    let shadow = episode.task.starts_with("shadow");
    let robot = urdf_for(&episode, path, dataset)?;
    if shadow && robot.is_none() {
        return Err(ViewerError::MissingUrdf {
            path: path.to_path_buf(),
        });
    }
    let goal_dim = episode.steps.first().map_or(0, |s| s.desired_goal.len());
    let goals = if shadow {
        GoalStyle::Block {
            half_extent_m: block_half_extent(episode.env_config_json.as_deref()),
        }
    } else if goal_dim == 7 {
        GoalStyle::Pose { size_m: 0.08 }
    } else {
        GoalStyle::Position {
            threshold_m: episode
                .meta
                .extra
                .get(GOAL_THRESHOLD_KEY)
                .and_then(|t| t.parse().ok()),
        }
    };
    let mut logger = StepLogger::new(
        rec,
        robot.as_ref().map(|(u, p)| (u.as_str(), p.as_path())),
        goals,
    )?;
    // Gymnasium-Robotics episodes recorded before dexlfd wrote their scene models.
    let note = (episode.task.starts_with("gym:") && robot.is_none()).then(|| {
        "the scene is unavailable: this episode was recorded without a scene model (before dexlfd recorded the Gymnasium-Robotics scenes); only the goals are drawn. Record it again (dexlfd rollout, eval or expert) to see the scene".to_string()
    });
    let title = path.file_name().unwrap_or_default().to_string_lossy();
    let mut md = episode_markdown(&title, &episode);
    if let Some(n) = &note {
        md.push_str(&format!("\n> **Note:** {n}.\n"));
    }
    rec.log_static("info", Arch::markdown(md))?;
    for (k, s) in episode.steps.iter().enumerate() {
        logger.log_step(rec, k, s, viz.get(k))?;
    }
    Ok(Summary {
        episodes: 1,
        steps: episode.steps.len().saturating_sub(1),
        links: logger.link_count(),
        curves: 0,
        layout: logger.layout(),
        note,
    })
}

fn histogram(values: &[f64], bins: usize) -> (Vec<f64>, f64, f64) {
    let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (lo, hi) = if lo.is_finite() && hi > lo {
        (lo, hi)
    } else {
        (lo.min(0.0), lo.max(0.0) + 1.0)
    };
    let mut counts = vec![0.0; bins];
    for v in values {
        let b = (((v - lo) / (hi - lo)) * bins as f64).floor() as usize;
        counts[b.min(bins - 1)] += 1.0;
    }
    (counts, lo, hi)
}

/// The dataset overview: success rate, return histogram, goal-distance histogram.
fn log_dataset_overview(
    rec: &RecordingStream,
    dir: &Path,
    index: &DatasetIndex,
) -> Result<(), ViewerError> {
    let n = index.episodes.len();
    let returns: Vec<f64> = index.episodes.iter().map(|e| e.return_).collect();
    let successes = index.episodes.iter().filter(|e| e.success).count();
    let mut dist = Vec::new();
    for e in &index.episodes {
        let ep = read_episode(&dir.join(&e.file))?;
        if let (Some(first), Some(last)) = (ep.steps.first(), ep.steps.last()) {
            dist.push(
                index
                    .goal_distance
                    .distance(&first.achieved_goal, &last.desired_goal),
            );
        }
    }
    let (rh, rlo, rhi) = histogram(&returns, 10);
    let (dh, dlo, dhi) = histogram(&dist, 10);
    rec.log_static("dataset/returns", Arch::new("BarChart").with("values", rh))?;
    rec.log_static(
        "dataset/goal_distance",
        Arch::new("BarChart").with("values", dh),
    )?;
    let md = format!(
        "# Dataset {}\n\n| | |\n|---|---|\n| task | {} |\n| episodes | {n} |\n| success rate | {:.1}% |\n| mean return | {:.2} |\n| returns (10 bins) | {rlo:.2} .. {rhi:.2} |\n| d(g_init, g) (10 bins) | {dlo:.3} .. {dhi:.3} |\n",
        dir.display(),
        index.task,
        100.0 * successes as f64 / n.max(1) as f64,
        returns.iter().sum::<f64>() / n.max(1) as f64,
    );
    rec.log_static("dataset/info", Arch::markdown(md))?;
    Ok(())
}

/// Learning curves from a run's metrics.csv, one point per row, on the timelines `epoch`,
/// `cycle` (cycles counted over the whole run) and `wall_time`.
fn log_run(rec: &RecordingStream, dir: &Path) -> Result<Summary, ViewerError> {
    let file = dir.join("metrics.csv");
    let text = std::fs::read_to_string(&file).map_err(|e| ViewerError::Input {
        path: file.clone(),
        message: e.to_string(),
    })?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines
        .next()
        .ok_or_else(|| ViewerError::Input {
            path: file.clone(),
            message: "empty metrics.csv".into(),
        })?
        .split(',')
        .collect();
    let col = |name: &str| header.iter().position(|h| *h == name);
    let (Some(epoch), Some(cycle)) = (col("epoch"), col("cycle")) else {
        return Err(ViewerError::Input {
            path: file,
            message: "metrics.csv has no epoch/cycle columns".into(),
        });
    };
    let rows: Vec<Vec<f64>> = lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            l.split(',')
                .map(|v| v.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    let group = |name: &str| {
        if name.contains("success") {
            Some("success")
        } else if name.contains("loss") || name == "mean_q" {
            Some("loss")
        } else if name.starts_with("expert") {
            Some("expert")
        } else if name.ends_with("_acc") || name == "q_filter_pass" || name == "gail_weight" {
            // The methods' own quantities: discriminator accuracies, DDPGfD's Q-filter.
            Some("method")
        } else {
            None
        }
    };
    let mut curves = 0;
    for (i, name) in header.iter().enumerate() {
        let Some(g) = group(name) else { continue };
        curves += 1;
        rec.log_static(
            format!("curves/{g}/{name}"),
            Arch::new("SeriesLines").with("names", vec![name.to_string()]),
        )?;
        for r in &rows {
            if r.len() != header.len() || !r[i].is_finite() {
                continue;
            }
            rec.set_duration_secs("wall_time", r[col("wall_secs").unwrap_or(0)]);
            rec.set_time_sequence("epoch", r[epoch] as i64);
            // `cycle` counts the cycles finished over the whole run (EpochMetrics::cycle).
            rec.set_time_sequence("cycle", r[cycle] as i64);
            rec.log(format!("curves/{g}/{name}"), Arch::scalars(r[i]))?;
        }
    }
    let config = std::fs::read_to_string(dir.join("config.toml")).unwrap_or_default();
    rec.log_static(
        "run_info",
        Arch::markdown(format!(
            "# Run {}\n\n{} rows of metrics.csv\n\n```toml\n{config}\n```\n",
            dir.display(),
            rows.len()
        )),
    )?;
    Ok(Summary {
        curves,
        ..Default::default()
    })
}

/// A recording stream writing to `path` (.rrd).
pub fn save_to(path: &Path) -> Result<RecordingStream, ViewerError> {
    RecordingStream::save(APP_ID, path)
}

/// Convenience: logs `input` into a new `.rrd` at `out` and flushes it.
pub fn save_rrd(input: &Path, out: &Path, episode: Option<usize>) -> Result<Summary, ViewerError> {
    let rec = save_to(out)?;
    let s = log_path(&rec, input, episode)?;
    rec.flush()?;
    Ok(s)
}
