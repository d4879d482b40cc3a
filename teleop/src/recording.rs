//! A recording assembled in one place: task + retargeting settings + keypoint filter + session
//! rules + dataset, opened by [`Recording::open`] and run on any [`HandSource`] by
//! [`Recording::run`]. `dexlfd record`, `dexlfd teleop` and `dexlfd bench record` all go through
//! it; a live view is the caller's (it sees every step through the session's events).

use std::path::{Path, PathBuf};

use dexlfd_datasets::DatasetWriter;
use dexlfd_retarget::filter::FilterConfig;
use dexlfd_retarget::retargeter::{InvalidFramePolicy, WristMode};
use dexlfd_retarget::{Method, RetargetConfig, Retargeter};
use dexlfd_sim::robot::{shadow_model, ModelSource};
use dexlfd_sim::teleop_env::{is_teleop_task, make_teleop};
use dexlfd_sim::{SimError, TeleopEnv};

use crate::pipeline::RetargetPipeline;
use crate::session::{
    open_dataset, Event, OpenError, Session, SessionConfig, SessionError, SessionStats,
};
use crate::source::HandSource;

/// Everything a recording needs besides its source; the defaults are `dexlfd record`'s.
#[derive(Debug, Clone)]
pub struct RecordingSettings {
    /// A Shadow task (shadow-block-rotate-z|parallel|xyz, shadow-reach).
    pub task: String,
    /// The task's configuration (fields of `ShadowConfig`); `Null` for the defaults.
    pub task_config: serde_json::Value,
    pub method: Method,
    /// Hand-to-robot scale.
    pub scale: f64,
    /// The wrist joints: neutral, or from the palm's orientation against the calibration's.
    pub wrist: WristMode,
    pub filter: FilterConfig,
    pub session: SessionConfig,
    /// The dataset directory (created, or appended to when it is a dataset of the task).
    pub out: PathBuf,
}

impl RecordingSettings {
    /// `dexlfd record`'s defaults, into `out`.
    pub fn new(out: impl Into<PathBuf>) -> Self {
        let r = RetargetConfig::default();
        RecordingSettings {
            task: "shadow-block-rotate-z".into(),
            task_config: serde_json::Value::Null,
            method: r.method,
            scale: r.scale,
            wrist: r.wrist,
            filter: FilterConfig::OneEuro(Default::default()),
            session: SessionConfig::default(),
            out: out.into(),
        }
    }
}

/// Why a recording could not be opened or did not record.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    #[error(
        "--task {0}: teleop drives the Shadow hand; use one of shadow-block-rotate-z, \
         shadow-block-rotate-parallel, shadow-block-rotate-xyz, shadow-block-thesis, shadow-reach, \
         or a Gymnasium-Robotics hand task (gym:HandManipulateBlockRotateZ-v1 and the other \
         gym:HandManipulate* tasks)"
    )]
    NotShadow(String),
    #[error("--task-config for {task}: {message}")]
    TaskConfig { task: String, message: String },
    #[error("the Shadow hand model: {0}")]
    Model(String),
    #[error("dataset {}: {source}", out.display())]
    Dataset {
        out: PathBuf,
        source: dexlfd_datasets::DatasetError,
    },
    #[error(transparent)]
    Session(#[from] SessionError),
    /// The session failed midway; what it finished is in the dataset.
    #[error("{what}: stopped; the {kept} episodes finished before the error are in {}: {source}", out.display())]
    Stopped {
        what: String,
        kept: usize,
        out: PathBuf,
        source: Box<SessionError>,
    },
    #[error("{0}: the source has no frames")]
    NoFrames(String),
    #[error("{what}: no hand detected in any of its {frames} frames (nothing recorded)")]
    NoHand { what: String, frames: usize },
}

/// An opened recording: the env, the pipeline and the dataset, ready to run.
pub struct Recording {
    /// The task, behind the trait the session drives (the PyBullet Shadow tasks so far).
    env: Box<dyn TeleopEnv>,
    env_config: serde_json::Value,
    pipeline: Option<RetargetPipeline>,
    ds: DatasetWriter,
    session: SessionConfig,
    out: PathBuf,
}

impl Recording {
    /// Makes the task's env, the retargeting pipeline and opens (or creates) the dataset.
    pub fn open(s: RecordingSettings) -> Result<Self, RecordingError> {
        let hand = shadow_model(&ModelSource::default())
            .map_err(|e| RecordingError::Model(e.to_string()))?;
        let joints: Vec<String> = hand
            .model
            .dof_joints()
            .into_iter()
            .map(|j| hand.model.joints[j].name.clone())
            .collect();
        let (mut env, env_config) =
            make_teleop(&s.task, &s.task_config, &joints).map_err(|e| match e {
                SimError::Config { message, .. } => RecordingError::TaskConfig {
                    task: s.task.clone(),
                    message,
                },
                SimError::Unsupported { .. } if !is_teleop_task(&s.task) => {
                    RecordingError::NotShadow(s.task.clone())
                }
                e => RecordingError::Session(SessionError::from(e)),
            })?;
        let config = RetargetConfig {
            method: s.method,
            scale: s.scale,
            wrist: s.wrist,
            invalid_frames: InvalidFramePolicy::HoldLast,
            ..Default::default()
        };
        let retargeter = Retargeter::new(&hand.model, config).map_err(SessionError::from)?;
        let pipeline = RetargetPipeline::new(retargeter, s.filter);
        let ds = open_dataset(&s.out, env.as_mut(), &env_config).map_err(|e| match e {
            OpenError::Dataset(source) => RecordingError::Dataset {
                out: s.out.clone(),
                source,
            },
            OpenError::Model(e) => RecordingError::Session(SessionError::from(e)),
        })?;
        Ok(Recording {
            env,
            env_config,
            pipeline: Some(pipeline),
            ds,
            session: s.session,
            out: s.out,
        })
    }

    /// The task configuration in force (all fields), as the dataset records it.
    pub fn env_config(&self) -> &serde_json::Value {
        &self.env_config
    }

    /// The dataset being written (its robot files, for a live view).
    pub fn dataset(&self) -> &DatasetWriter {
        &self.ds
    }

    pub fn out(&self) -> &Path {
        &self.out
    }

    /// Runs the source through the session until it ends (or the episode count is reached).
    /// A recording that fails midway keeps every finished episode and says how many; a source
    /// without frames or without a hand in any frame is an error. Runs once.
    pub fn run(
        &mut self,
        source: &mut dyn HandSource,
        on_event: &mut dyn FnMut(Event<'_>),
    ) -> Result<SessionStats, RecordingError> {
        let pipeline = self
            .pipeline
            .take()
            .ok_or_else(|| SessionError::Other("a recording runs once".into()))?;
        let before = self.ds.index().episodes.len();
        let what = source.describe();
        let mut session = Session::new(
            self.env.as_mut(),
            pipeline,
            &mut self.ds,
            self.session.clone(),
            &self.env_config,
        )?;
        let result = session.run(source, on_event);
        drop(session);
        let stats = result.map_err(|source| RecordingError::Stopped {
            what: what.clone(),
            kept: self.ds.index().episodes.len() - before,
            out: self.out.clone(),
            source: Box::new(source),
        })?;
        if stats.frames == 0 {
            return Err(RecordingError::NoFrames(what));
        }
        if stats.frames_with_hand == 0 {
            return Err(RecordingError::NoHand {
                what,
                frames: stats.frames,
            });
        }
        Ok(stats)
    }
}
