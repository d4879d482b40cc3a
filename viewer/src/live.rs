//! The live view of a teleoperation or a rollout: one step at a time, within the frame budget.
use super::*;
use dexlfd_datasets::{StepRecord, VizFrame};
use std::path::Path;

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
