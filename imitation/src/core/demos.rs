//! Demonstrations in and out of MCAP datasets (`datasets/SCHEMA.md`).
//!
//! [`load_demos`] reads a dataset's successful episodes for training and refuses one recorded
//! for another task or with other vector sizes; [`DemoWriter`] records episodes (scripted
//! expert, `dexlfd rollout`) as a dataset that `dexlfd train --demos` and the viewers read.

use std::path::Path;

use dexlfd_datasets::{
    CameraImage, DatasetIndex, DatasetReader, DatasetWriter, Dims, EpisodeHeader, EpisodeMeta,
    Pose, RobotFiles, StepRecord, Transform, VizFrame, GOAL_THRESHOLD_KEY,
};
use dexlfd_sim::{EnvSpec, GoalDistance, GoalEnv, CAMERA_SIZE};

use crate::core::error::TrainError;
use crate::core::replay::EpisodeData;

/// Demonstrations read from a dataset.
#[derive(Debug, Clone)]
pub struct Demos {
    /// The successful episodes, in index order.
    pub episodes: Vec<EpisodeData>,
    /// Episodes left out because they did not succeed.
    pub unsuccessful: usize,
}

/// Reads the successful episodes of the dataset in `dir` for a run on a task with `spec`.
///
/// Errors (nothing is trained on a partial read): no dataset, a dataset of another task or
/// with other observation/goal/action sizes, an episode that does not read, non-finite
/// values, or no successful episode at all.
pub fn load_demos(dir: &Path, spec: &EnvSpec) -> Result<Demos, TrainError> {
    let reader = DatasetReader::open(dir)?;
    let index = reader.index();
    if index.task != spec.name {
        return Err(TrainError::DemoMismatch(format!(
            "{} holds demonstrations of task '{}', the run is on '{}'",
            dir.display(),
            index.task,
            spec.name
        )));
    }
    let want = dims(spec);
    if index.dims != want {
        return Err(TrainError::DemoMismatch(format!(
            "{} has observation/goal/action sizes {}/{}/{}, task {} has {}/{}/{}",
            dir.display(),
            index.dims.observation,
            index.dims.goal,
            index.dims.action,
            spec.name,
            want.observation,
            want.goal,
            want.action
        )));
    }
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get().min(4));
    let mut episodes = Vec::new();
    let mut unsuccessful = 0;
    for (i, a) in reader.all_arrays(threads)?.iter().enumerate() {
        let file = &index.episodes[i].file;
        if a.obs_dim != want.observation || a.goal_dim != want.goal || a.action_dim != want.action {
            return Err(TrainError::DemoMismatch(format!(
                "{file}: steps of sizes {}/{}/{} in a dataset of {}/{}/{}",
                a.obs_dim, a.goal_dim, a.action_dim, want.observation, want.goal, want.action
            )));
        }
        let finite = [
            &a.observations,
            &a.achieved_goals,
            &a.desired_goals,
            &a.actions,
        ]
        .iter()
        .all(|v| v.iter().all(|x| x.is_finite()));
        if !finite {
            return Err(TrainError::DemoMismatch(format!(
                "{file}: non-finite values in the episode (repair or filter the dataset)"
            )));
        }
        if a.is_empty() {
            continue;
        }
        if a.success {
            episodes.push(EpisodeData::from_arrays(a));
        } else {
            unsuccessful += 1;
        }
    }
    if episodes.is_empty() {
        return Err(TrainError::DemoMismatch(format!(
            "{} has no successful episode ({} unsuccessful)",
            dir.display(),
            unsuccessful
        )));
    }
    Ok(Demos {
        episodes,
        unsuccessful,
    })
}

fn dims(spec: &EnvSpec) -> Dims {
    Dims {
        observation: spec.observation_dim,
        action: spec.action_dim,
        goal: spec.goal_dim,
    }
}

/// Records episodes of a task as a dataset (appending to one of the same task and sizes).
///
/// For tasks with a scene model (`gym:`), the model goes into the dataset's `robot/` and each
/// episode is replayed in a second, in-process environment (same seed, same actions) to record
/// every link's world pose per step on `/viz/tf`, with the achieved and desired goals as poses,
/// so viewers show the scene. A replay that does not reproduce the recorded observations
/// exactly leaves that episode without scene poses, with a warning; its data is written
/// either way.
pub struct DemoWriter {
    ds: DatasetWriter,
    spec: EnvSpec,
    env_config: String,
    scene: Option<Box<dyn GoalEnv>>,
    urdf: Option<String>,
    /// `goal_threshold_m` in each episode's metadata (position goals with a scene).
    threshold: Option<f64>,
    /// Camera frames of this size are recorded too (`--render`).
    camera: Option<(usize, usize)>,
}

impl DemoWriter {
    /// Opens `dir` for appending, or creates the dataset; `env_config` is the task
    /// configuration the episodes were made with (stored in `dataset.json` and each file).
    /// `render` records the environment's own camera frames too ([`CAMERA_SIZE`], JPEG, on
    /// `/camera/image`) from the scene replay; one frame is rendered here, so a task or machine
    /// that cannot render is reported before anything is written.
    pub fn create_or_append(
        dir: &Path,
        spec: &EnvSpec,
        env_config: &serde_json::Value,
        render: bool,
    ) -> Result<Self, TrainError> {
        let distance = spec.goal_distance;
        let index = DatasetIndex::new(
            &spec.name,
            dims(spec),
            distance,
            spec.dt_secs,
            env_config.clone(),
        );
        let existing = dir
            .join("dataset.json")
            .exists()
            .then(|| DatasetIndex::read(dir))
            .transpose()?;
        // Appending keeps the dataset as it is: with its scene model, or without one.
        let mut scene = match &existing {
            Some(i) if i.robot.is_none() => None,
            _ => dexlfd_sim::registry::scene_env(&spec.name, env_config)?,
        };
        let camera = match (render, scene.as_mut()) {
            (false, _) => None,
            (true, None) => {
                return Err(TrainError::Run(format!(
                    "--render: camera frames are recorded for the Gymnasium-Robotics tasks (gym:...), in a new dataset or one with their scene model; {} has none here",
                    spec.name
                )))
            }
            (true, Some(env)) => {
                env.reset(0)?;
                env.render(CAMERA_SIZE.0, CAMERA_SIZE.1)?;
                Some(CAMERA_SIZE)
            }
        };
        let robot = match (&existing, scene.as_mut()) {
            (None, Some(env)) => env
                .write_scene(&dexlfd_sim::registry::scene_cache())?
                .map(|m| RobotFiles {
                    urdf: m.urdf,
                    asset_dirs: m.asset_dirs,
                    hash: m.hash,
                }),
            _ => None,
        };
        let ds = DatasetWriter::create_or_append(dir, index, robot.as_ref())?;
        let urdf = ds.episode_urdf()?;
        if urdf.is_none() {
            scene = None;
        }
        let threshold = (scene.is_some() && spec.goal_distance == GoalDistance::Euclidean)
            .then_some(spec.success_threshold);
        Ok(DemoWriter {
            ds,
            spec: spec.clone(),
            env_config: env_config.to_string(),
            scene,
            urdf,
            threshold,
            camera,
        })
    }

    /// The viewer frames of `e` (one per step, step 0 the reset) from its replay, or `None`
    /// (with a warning) when the replay does not reproduce the recording.
    fn replay_scene(
        &mut self,
        e: &EpisodeData,
        seed: u64,
    ) -> Result<Option<Vec<VizFrame>>, TrainError> {
        let Some(env) = self.scene.as_mut() else {
            return Ok(None);
        };
        let goal_dim = self.spec.goal_dim;
        let mut frames = Vec::with_capacity(e.len() + 1);
        let mut obs = env.reset(seed)?;
        for k in 0..=e.len() {
            let (o, a) = (e.obs_at(k), e.achieved_at(k));
            if obs.observation != o || obs.achieved_goal != a {
                let diff = obs
                    .observation
                    .iter()
                    .zip(o)
                    .chain(obs.achieved_goal.iter().zip(a))
                    .map(|(x, y)| (x - y).abs())
                    .fold(0.0, f64::max);
                eprintln!(
                    "warning: the replay of the episode with seed {seed} differs from its recording at step {k} (largest difference {diff:.3e}); it is written without scene poses"
                );
                return Ok(None);
            }
            let goal = e.goal_at(k.saturating_sub(1).min(e.len().saturating_sub(1)));
            let mut frame = scene_frame(env.scene_poses()?, a, goal, goal_dim);
            if let Some((w, h)) = self.camera {
                let img = env.render(w, h)?;
                frame.image = Some(
                    CameraImage::jpeg(img.width as u32, img.height as u32, &img.rgb)
                        .map_err(TrainError::Run)?,
                );
            }
            frames.push(frame);
            if k < e.len() {
                obs = env.step(e.action_at(k))?.obs;
            }
        }
        Ok(Some(frames))
    }

    /// Episodes in the dataset so far.
    pub fn len(&self) -> usize {
        self.ds.index().episodes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Writes one episode (step 0 = the reset, then one step per transition) and indexes it.
    pub fn write(
        &mut self,
        e: &EpisodeData,
        seed: u64,
        source_kind: &str,
        source_path: &str,
    ) -> Result<(), TrainError> {
        if e.is_empty() {
            return Err(TrainError::Run(
                "an episode without steps cannot be recorded".into(),
            ));
        }
        let mut meta = EpisodeMeta {
            seed,
            source_kind: source_kind.into(),
            source_path: source_path.into(),
            ..Default::default()
        };
        if let Some(t) = self.threshold {
            meta.extra.insert(GOAL_THRESHOLD_KEY.into(), format!("{t}"));
        }
        let header = EpisodeHeader {
            task: self.spec.name.clone(),
            dt_secs: self.spec.dt_secs,
            t0_ns: 0,
            meta: meta.clone(),
            urdf: self.urdf.clone(),
            env_config_json: Some(self.env_config.clone()),
        };
        let frames = self.replay_scene(e, seed)?;
        let mut w = self.ds.begin_episode(header)?;
        let t_len = e.len();
        for k in 0..=t_len {
            let goal = e.goal_at(k.saturating_sub(1).min(t_len.saturating_sub(1)));
            let achieved = e.achieved_at(k);
            let (reward, success) = if k == 0 {
                (0.0, self.spec.is_success(achieved, goal))
            } else {
                (
                    self.spec.compute_reward(achieved, goal),
                    self.spec.is_success(achieved, goal),
                )
            };
            let step = StepRecord {
                step: k as u32,
                sim_time: k as f64 * self.spec.dt_secs,
                action: if k == 0 {
                    Vec::new()
                } else {
                    e.action_at(k - 1).to_vec()
                },
                observation: e.obs_at(k).to_vec(),
                achieved_goal: achieved.to_vec(),
                desired_goal: goal.to_vec(),
                reward,
                success,
                truncated: k == t_len,
                ..Default::default()
            };
            w.write_step(&step, frames.as_ref().map(|f| &f[k]))?;
        }
        let summary = w.finish()?;
        self.ds.commit(&summary, &meta)?;
        Ok(())
    }
}

/// A goal as a pose in `world`: 3 numbers are a position; 7 are a position and a quaternion
/// w, x, y, z (Gymnasium-Robotics' hand tasks).
fn goal_pose(g: &[f64], goal_dim: usize) -> Option<Pose> {
    let orientation_xyzw = match goal_dim {
        3 => [0.0, 0.0, 0.0, 1.0],
        7 => [g[4], g[5], g[6], g[3]],
        _ => return None,
    };
    Some(Pose {
        frame_id: "world".into(),
        position: [g[0], g[1], g[2]],
        orientation_xyzw,
    })
}

fn scene_frame(
    poses: Vec<dexlfd_sim::LinkPose>,
    achieved: &[f64],
    desired: &[f64],
    goal_dim: usize,
) -> VizFrame {
    // A pose goal is drawn where the env shows it: its `target` body (the hand tasks put it
    // beside the object when the goal's position is ignored).
    let target = (goal_dim == 7)
        .then(|| poses.iter().find(|p| p.link == "target"))
        .flatten()
        .map(|p| Pose {
            frame_id: "world".into(),
            position: p.position,
            orientation_xyzw: p.orientation_xyzw,
        });
    VizFrame {
        transforms: poses
            .into_iter()
            .map(|p| Transform {
                parent: "world".into(),
                child: p.link,
                translation: p.position,
                rotation_xyzw: p.orientation_xyzw,
            })
            .collect(),
        keypoints: None,
        achieved_goal: goal_pose(achieved, goal_dim),
        desired_goal: target.or_else(|| goal_pose(desired, goal_dim)),
        image: None,
    }
}
