//! Demonstrations in and out of MCAP datasets (`datasets/SCHEMA.md`).
//!
//! [`load_demos`] reads a dataset's successful episodes for training and refuses one recorded
//! for another task or with other vector sizes; [`DemoWriter`] records episodes (scripted
//! expert, `dexlfd rollout`) as a dataset that `dexlfd train --demos` and the viewers read.

use std::path::Path;

use dexlfd_datasets::{
    DatasetIndex, DatasetReader, DatasetWriter, Dims, EpisodeHeader, EpisodeMeta, StepRecord,
};
use dexlfd_sim::{EnvSpec, GoalDistance};

use crate::replay::EpisodeData;
use crate::trainer::TrainError;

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
pub struct DemoWriter {
    ds: DatasetWriter,
    spec: EnvSpec,
    env_config: String,
}

impl DemoWriter {
    /// Opens `dir` for appending, or creates the dataset; `env_config` is the task
    /// configuration the episodes were made with (stored in `dataset.json` and each file).
    pub fn create_or_append(
        dir: &Path,
        spec: &EnvSpec,
        env_config: &serde_json::Value,
    ) -> Result<Self, TrainError> {
        let distance = match spec.goal_distance {
            GoalDistance::Euclidean => dexlfd_datasets::GoalDistance::Euclidean,
            _ => dexlfd_datasets::GoalDistance::RotationAngle,
        };
        let index = DatasetIndex::new(
            &spec.name,
            dims(spec),
            distance,
            spec.dt_secs,
            env_config.clone(),
        );
        let ds = DatasetWriter::create_or_append(dir, index, None)?;
        Ok(DemoWriter {
            ds,
            spec: spec.clone(),
            env_config: env_config.to_string(),
        })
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
        let meta = EpisodeMeta {
            seed,
            source_kind: source_kind.into(),
            source_path: source_path.into(),
            ..Default::default()
        };
        let header = EpisodeHeader {
            task: self.spec.name.clone(),
            dt_secs: self.spec.dt_secs,
            t0_ns: 0,
            meta: meta.clone(),
            urdf: None,
            env_config_json: Some(self.env_config.clone()),
        };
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
            w.write_step(&step, None)?;
        }
        let summary = w.finish()?;
        self.ds.commit(&summary, &meta)?;
        Ok(())
    }
}
