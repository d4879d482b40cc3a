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
use rerun::blueprint::{BarChartView, ContainerLike};
use rerun::blueprint::{
    Blueprint, BlueprintActivation, BlueprintPanel, Horizontal, SelectionPanel, Spatial2DView,
    Spatial3DView, Tabs, TextDocumentView, TimePanel, TimeSeriesView, Vertical,
};
use rerun::RecordingStream;

/// The rerun SDK this crate logs with (0.36.3), for callers that make their own streams.
pub use rerun;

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

fn rr<E: std::fmt::Display>(e: E) -> ViewerError {
    ViewerError::Rerun(e.to_string())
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
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Layout {
    /// Joint targets and positions (the Shadow tasks).
    pub joints: bool,
    /// Goal series: distance, and height or rotation angle (goal spaces of 2, 3 or 7 numbers).
    pub goal: bool,
    /// The environment's camera frames (`/camera`, recorded with `--render`).
    pub camera: bool,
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
            episode_blueprint(false, s.layout)
                .send(rec, activation())
                .map_err(rr)?;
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
            episode_blueprint(true, s.layout)
                .send(rec, activation())
                .map_err(rr)?;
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
                    run_with_eval_blueprint(e.layout)
                        .send(rec, activation())
                        .map_err(rr)?;
                }
                None => run_blueprint().send(rec, activation()).map_err(rr)?,
            }
            Ok(s)
        }
    }
}

fn activation() -> BlueprintActivation {
    BlueprintActivation {
        make_active: true,
        make_default: true,
    }
}

/// 3D scene beside the time series, info below; with `overview`, a dataset tab too.
pub fn episode_blueprint(overview: bool, layout: Layout) -> Blueprint {
    let episode = episode_container(layout);
    let root: ContainerLike = if overview {
        Tabs::new([
            episode,
            Horizontal::new([
                BarChartView::new("Returns")
                    .with_origin("/dataset/returns")
                    .into(),
                BarChartView::new("Goal distance d(g_init, g)")
                    .with_origin("/dataset/goal_distance")
                    .into(),
                TextDocumentView::new("Dataset")
                    .with_origin("/dataset/info")
                    .into(),
            ])
            .with_name("Dataset")
            .into(),
        ])
        .into()
    } else {
        episode
    };
    with_quiet_panels(Blueprint::new(root))
}

/// The episode tab: the 3D scene beside the time series (joints and goal series where the
/// episode has them), the episode's info below them.
fn episode_container(layout: Layout) -> ContainerLike {
    let mut series: Vec<ContainerLike> = Vec::new();
    if layout.joints {
        series.push(
            TimeSeriesView::new("Joint targets vs positions")
                .with_origin("/plots/joints")
                .into(),
        );
    }
    if layout.goal {
        series.push(
            TimeSeriesView::new("Goal: distance, height or angle")
                .with_origin("/plots/goal")
                .into(),
        );
    }
    series.push(
        TimeSeriesView::new("Action")
            .with_origin("/plots/action")
            .into(),
    );
    series.push(
        Horizontal::new([
            TimeSeriesView::new("Reward and success")
                .with_origin("/plots/task")
                .into(),
            TextDocumentView::new("Episode").with_origin("/info").into(),
        ])
        .into(),
    );
    let plots = Vertical::new(series);
    let scene: ContainerLike = if layout.camera {
        Vertical::new([
            Spatial3DView::new("Scene").with_origin("/world").into(),
            Spatial2DView::new("Camera").with_origin("/camera").into(),
        ])
        .with_row_shares([0.6, 0.4])
        .into()
    } else {
        Spatial3DView::new("Scene").with_origin("/world").into()
    };
    Horizontal::new([scene, plots.into()])
        .with_column_shares([0.55, 0.45])
        .with_name("Episode")
        .into()
}

/// Learning curves.
pub fn run_blueprint() -> Blueprint {
    with_quiet_panels(Blueprint::new(run_container()))
}

/// A run's learning curves, and its evaluation episodes (`dexlfd eval`) in a second tab.
pub fn run_with_eval_blueprint(layout: Layout) -> Blueprint {
    with_quiet_panels(Blueprint::new(Tabs::new([
        run_container(),
        episode_container(layout),
    ])))
}

fn run_container() -> ContainerLike {
    Vertical::new([
        Horizontal::new([
            TimeSeriesView::new("Success")
                .with_origin("/curves/success")
                .into(),
            TimeSeriesView::new("Losses")
                .with_origin("/curves/loss")
                .into(),
        ])
        .into(),
        Horizontal::new([
            TimeSeriesView::new("Expert buffer")
                .with_origin("/curves/expert")
                .into(),
            TimeSeriesView::new("Method (discriminator accuracy, Q-filter, GAIL weight)")
                .with_origin("/curves/method")
                .into(),
            TextDocumentView::new("Run").with_origin("/run_info").into(),
        ])
        .into(),
    ])
    .with_name("Learning curves")
    .into()
}

fn with_quiet_panels(b: Blueprint) -> Blueprint {
    use rerun::blueprint::components::PanelState;
    b.with_blueprint_panel(BlueprintPanel::from_state(PanelState::Collapsed))
        .with_selection_panel(SelectionPanel::from_state(PanelState::Collapsed))
        .with_time_panel(TimePanel::new().with_state(PanelState::Collapsed))
}

fn iso(translation: [f64; 3], xyzw: [f64; 4]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(translation[0], translation[1], translation[2]),
        UnitQuaternion::from_quaternion(Quaternion::new(xyzw[3], xyzw[0], xyzw[1], xyzw[2])),
    )
}

fn transform(t: &Isometry3<f64>) -> rerun::Transform3D {
    let v = t.translation.vector;
    let q = t.rotation;
    rerun::Transform3D::from_translation_rotation(
        [v.x as f32, v.y as f32, v.z as f32],
        rerun::Quaternion::from_xyzw([q.i as f32, q.j as f32, q.k as f32, q.w as f32]),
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
            let ent = format!("world/robot/{}/visual_{i}", link.name);
            let t = g.link_from_shape;
            let color = g.rgba.map(|c| {
                rerun::Color::from_unmultiplied_rgba(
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
                rerun::Quaternion::from_xyzw([q.i as f32, q.j as f32, q.k as f32, q.w as f32]),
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
                        &rerun::Transform3D::from_translation_rotation_scale(
                            tr,
                            rot,
                            [scale.x as f32, scale.y as f32, scale.z as f32],
                        ),
                    )
                    .map_err(rr)?;
                    let mut asset =
                        rerun::Asset3D::from_file_path(&file).map_err(|e| ViewerError::Input {
                            path: file.clone(),
                            message: e.to_string(),
                        })?;
                    if let Some(c) = color {
                        asset = asset.with_albedo_factor(*c);
                    }
                    rec.log_static(ent.as_str(), &asset).map_err(rr)?;
                }
                shape => {
                    rec.log_static(
                        ent.as_str(),
                        &rerun::Transform3D::from_translation_rotation(tr, rot),
                    )
                    .map_err(rr)?;
                    let c = color.unwrap_or(rerun::Color::from_rgb(180, 180, 190));
                    match shape {
                        Shape::Box { size_m } => rec.log_static(
                            ent.as_str(),
                            &rerun::Boxes3D::from_half_sizes([[
                                size_m.x as f32 / 2.0,
                                size_m.y as f32 / 2.0,
                                size_m.z as f32 / 2.0,
                            ]])
                            .with_colors([c])
                            .with_fill_mode(rerun::FillMode::Solid),
                        ),
                        Shape::Sphere { radius_m } => rec.log_static(
                            ent.as_str(),
                            &rerun::Ellipsoids3D::from_radii([*radius_m as f32])
                                .with_colors([c])
                                .with_fill_mode(rerun::FillMode::Solid),
                        ),
                        Shape::Cylinder { radius_m, length_m } => rec.log_static(
                            ent.as_str(),
                            &rerun::Cylinders3D::from_lengths_and_radii(
                                [*length_m as f32],
                                [*radius_m as f32],
                            )
                            .with_colors([c])
                            .with_fill_mode(rerun::FillMode::Solid),
                        ),
                        Shape::Capsule { radius_m, length_m } => rec.log_static(
                            ent.as_str(),
                            &rerun::Capsules3D::from_lengths_and_radii(
                                [*length_m as f32],
                                [*radius_m as f32],
                            )
                            .with_translations([[0.0, 0.0, -(*length_m as f32) / 2.0]])
                            .with_colors([c]),
                        ),
                        Shape::Mesh { .. } => unreachable!("handled above"),
                    }
                    .map_err(rr)?;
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
}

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
        };
        episode_blueprint(false, layout)
            .send(rec, rerun::blueprint::BlueprintActivation::default())
            .map_err(rr)?;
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
        })
    }

    /// Logs one recorded step of `episode`. A failure is kept (the first one, see
    /// [`LiveView::error`]) rather than returned: the view must not stop the recording.
    pub fn log(&mut self, episode: usize, record: &StepRecord, viz: &VizFrame) {
        self.rec.set_time_sequence("session_step", self.steps);
        self.rec.set_time_sequence("episode", episode as i64);
        self.steps += 1;
        if let Err(e) = self
            .logger
            .log_step(self.rec, record.step as usize, record, Some(viz))
        {
            self.error.get_or_insert(e.to_string());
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
    links: Vec<String>,
    joint_names: Vec<String>,
    tf: Tf,
    goals: GoalStyle,
    goal_series: bool,
    camera: bool,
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

const ACHIEVED_RGB: [u8; 3] = [230, 140, 50];
const DESIRED_RGB: [u8; 3] = [60, 200, 255];

fn rgb(c: [u8; 3]) -> rerun::Color {
    rerun::Color::from_rgb(c[0], c[1], c[2])
}

fn f32s(v: [f64; 3]) -> [f32; 3] {
    [v[0] as f32, v[1] as f32, v[2] as f32]
}

fn quat(q: [f64; 4]) -> rerun::Quaternion {
    rerun::Quaternion::from_xyzw([q[0] as f32, q[1] as f32, q[2] as f32, q[3] as f32])
}

impl StepLogger {
    /// Logs the static parts: the robot or scene from `urdf` (its path resolves relative
    /// meshes), the world's up axis and the series names. `goals` says how goals are drawn.
    pub fn new(
        rec: &RecordingStream,
        robot: Option<(&str, &Path)>,
        goals: GoalStyle,
    ) -> Result<Self, ViewerError> {
        let mut links = Vec::new();
        let mut joint_names: Vec<String> = Vec::new();
        if let Some((urdf, urdf_path)) = robot {
            let model = log_robot(rec, urdf, urdf_path)?;
            links = model.links.iter().map(|l| l.name.clone()).collect();
            joint_names = dexlfd_robot::Kinematics::new(&model).dof_names().to_vec();
        }
        // World: z up (the Shadow scene and PyBullet).
        rec.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())
            .map_err(rr)?;
        for n in &joint_names {
            for (what, color) in [("target", [230, 120, 40]), ("position", [60, 130, 220])] {
                rec.log_static(
                    format!("plots/joints/{n}/{what}"),
                    &rerun::SeriesLines::new()
                        .with_names([format!("{n} {what}")])
                        .with_colors([rerun::Color::from_rgb(color[0], color[1], color[2])]),
                )
                .map_err(rr)?;
            }
        }
        Ok(StepLogger {
            links,
            joint_names,
            tf: Tf::default(),
            goals,
            goal_series: !matches!(goals, GoalStyle::Block { .. }),
            camera: false,
        })
    }

    /// The panels this logger fills.
    pub fn layout(&self) -> Layout {
        Layout {
            joints: !self.joint_names.is_empty(),
            goal: self.goal_series,
            camera: self.camera,
        }
    }

    /// Robot links logged.
    pub fn link_count(&self) -> usize {
        self.links.len()
    }

    /// Logs step `k` (on the `step` and `sim_time` timelines) with its viewer frame.
    pub fn log_step(
        &mut self,
        rec: &RecordingStream,
        k: usize,
        s: &StepRecord,
        f: Option<&VizFrame>,
    ) -> Result<(), ViewerError> {
        rec.set_time_sequence("step", k as i64);
        rec.set_duration_secs("sim_time", s.sim_time);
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
        if self.goal_series {
            self.log_goal_series(rec, &s.achieved_goal, &s.desired_goal)?;
        }
        for (i, a) in s.action.iter().enumerate() {
            rec.log(format!("plots/action/{i}"), &rerun::Scalars::single(*a))
                .map_err(rr)?;
        }
        for (i, n) in self.joint_names.iter().enumerate() {
            if let (Some(t), Some(q)) = (s.joint_targets.get(i), s.joint_positions.get(i)) {
                rec.log(
                    format!("plots/joints/{n}/target"),
                    &rerun::Scalars::single(*t as f64),
                )
                .map_err(rr)?;
                rec.log(
                    format!("plots/joints/{n}/position"),
                    &rerun::Scalars::single(*q as f64),
                )
                .map_err(rr)?;
            }
        }
        rec.log("plots/task/reward", &rerun::Scalars::single(s.reward))
            .map_err(rr)?;
        rec.log(
            "plots/task/success",
            &rerun::Scalars::single(if s.success { 1.0 } else { 0.0 }),
        )
        .map_err(rr)?;
        Ok(())
    }

    fn log_viz(&mut self, rec: &RecordingStream, f: &VizFrame) -> Result<(), ViewerError> {
        self.tf.update(f);
        if let Some(img) = &f.image {
            let media = if img.format == "png" {
                rerun::MediaType::png()
            } else {
                rerun::MediaType::jpeg()
            };
            rec.log(
                "camera",
                &rerun::EncodedImage::from_file_contents(img.data.clone()).with_media_type(media),
            )
            .map_err(rr)?;
            self.camera = true;
        }
        for l in &self.links {
            if let Some(t) = self.tf.world_from(l) {
                rec.log(format!("world/robot/{l}"), &transform(&t))
                    .map_err(rr)?;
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
                    &rerun::Points3D::new(world.clone())
                        .with_radii([0.003])
                        .with_colors([rerun::Color::from_rgb(40, 200, 120)]),
                )
                .map_err(rr)?;
                if world.len() == 21 {
                    let strips: Vec<Vec<[f32; 3]>> = BONES
                        .iter()
                        .map(|&(a, b)| vec![world[a], world[b]])
                        .collect();
                    rec.log(
                        "world/human/bones",
                        &rerun::LineStrips3D::new(strips)
                            .with_radii([0.0012])
                            .with_colors([rerun::Color::from_rgb(40, 200, 120)]),
                    )
                    .map_err(rr)?;
                }
            }
        }
        let (Some(a), Some(d)) = (&f.achieved_goal, &f.desired_goal) else {
            return Ok(());
        };
        match self.goals {
            GoalStyle::Block { half_extent_m } => {
                let h = half_extent_m as f32;
                for (ent, p, solid) in [("world/block", a, true), ("world/goal", d, false)] {
                    rec.log(
                        ent,
                        &rerun::Boxes3D::from_centers_and_half_sizes(
                            [f32s(p.position)],
                            [[h, h, h]],
                        )
                        .with_quaternions([quat(p.orientation_xyzw)])
                        .with_colors([rgb(if solid { ACHIEVED_RGB } else { DESIRED_RGB })])
                        .with_fill_mode(if solid {
                            rerun::FillMode::Solid
                        } else {
                            rerun::FillMode::MajorWireframe
                        }),
                    )
                    .map_err(rr)?;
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
                        &rerun::Arrows3D::from_vectors(axes)
                            .with_origins([o, o, o])
                            .with_colors([
                                rerun::Color::from_rgb(220, 60, 60),
                                rerun::Color::from_rgb(60, 200, 80),
                                rerun::Color::from_rgb(60, 110, 230),
                            ])
                            .with_radii([0.002]),
                    )
                    .map_err(rr)?;
                    rec.log(
                        format!("{ent}/center"),
                        &rerun::Points3D::new([o])
                            .with_radii([0.004])
                            .with_colors([rgb(c)]),
                    )
                    .map_err(rr)?;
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
                &rerun::Points3D::new(pts.iter().map(|p| f32s(*p)))
                    .with_radii([0.008])
                    .with_colors([rgb(c)]),
            )
            .map_err(rr)?;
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
                &rerun::Ellipsoids3D::from_centers_and_radii([f32s(*d)], [t as f32])
                    .with_colors([rerun::Color::from_unmultiplied_rgba(60, 200, 255, 70)])
                    .with_fill_mode(rerun::FillMode::Solid),
            )
            .map_err(rr)?;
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
        rec.log("plots/goal/distance", &rerun::Scalars::single(dist))
            .map_err(rr)?;
        if a.len() == 3 {
            rec.log("plots/goal/height", &rerun::Scalars::single(a[2]))
                .map_err(rr)?;
        }
        if a.len() == 7 {
            let dot: f64 = a[3..].iter().zip(&d[3..]).map(|(x, y)| x * y).sum();
            let angle = 2.0 * dot.abs().min(1.0).acos();
            rec.log("plots/goal/angle", &rerun::Scalars::single(angle))
                .map_err(rr)?;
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
    rec.log_static("info", &rerun::TextDocument::from_markdown(md))
        .map_err(rr)?;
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
    rec.log_static("dataset/returns", &rerun::BarChart::new(rh))
        .map_err(rr)?;
    rec.log_static("dataset/goal_distance", &rerun::BarChart::new(dh))
        .map_err(rr)?;
    let md = format!(
        "# Dataset {}\n\n| | |\n|---|---|\n| task | {} |\n| episodes | {n} |\n| success rate | {:.1}% |\n| mean return | {:.2} |\n| returns (10 bins) | {rlo:.2} .. {rhi:.2} |\n| d(g_init, g) (10 bins) | {dlo:.3} .. {dhi:.3} |\n",
        dir.display(),
        index.task,
        100.0 * successes as f64 / n.max(1) as f64,
        returns.iter().sum::<f64>() / n.max(1) as f64,
    );
    rec.log_static("dataset/info", &rerun::TextDocument::from_markdown(md))
        .map_err(rr)?;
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
    let cycles = rows
        .iter()
        .map(|r| r[cycle])
        .fold(0.0f64, f64::max)
        .max(0.0)
        + 1.0;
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
            &rerun::SeriesLines::new().with_names([name.to_string()]),
        )
        .map_err(rr)?;
        for r in &rows {
            if r.len() != header.len() || !r[i].is_finite() {
                continue;
            }
            rec.set_duration_secs("wall_time", r[col("wall_secs").unwrap_or(0)]);
            rec.set_time_sequence("epoch", r[epoch] as i64);
            rec.set_time_sequence("cycle", (r[epoch] * cycles + r[cycle]) as i64);
            rec.log(format!("curves/{g}/{name}"), &rerun::Scalars::single(r[i]))
                .map_err(rr)?;
        }
    }
    let config = std::fs::read_to_string(dir.join("config.toml")).unwrap_or_default();
    rec.log_static(
        "run_info",
        &rerun::TextDocument::from_markdown(format!(
            "# Run {}\n\n{} rows of metrics.csv\n\n```toml\n{config}\n```\n",
            dir.display(),
            rows.len()
        )),
    )
    .map_err(rr)?;
    Ok(Summary {
        curves,
        ..Default::default()
    })
}

/// A recording stream writing to `path` (.rrd).
pub fn save_to(path: &Path) -> Result<RecordingStream, ViewerError> {
    rerun::RecordingStreamBuilder::new(APP_ID)
        .save(path)
        .map_err(rr)
}

/// Convenience: logs `input` into a new `.rrd` at `out` and flushes it.
pub fn save_rrd(input: &Path, out: &Path, episode: Option<usize>) -> Result<Summary, ViewerError> {
    let rec = save_to(out)?;
    let s = log_path(&rec, input, episode)?;
    rec.flush_blocking().map_err(rr)?;
    Ok(s)
}
