//! The teleop loop: source -> filter -> retarget -> env (joint-target control) at the task's
//! control rate -> episode recorder.
//!
//! ## Time
//!
//! Every source frame goes through the keypoint filter and the retargeter in order (the
//! filter needs every frame). The env is stepped on its own clock: control step `k` of an
//! episode that started at source time `t0` happens at `t0 + k dt`, with the joint targets of
//! the latest frame at or before that time (sample and hold). A 30 fps video drives a
//! 25 Hz task this way without drift, and so does a 110 Hz Leap Motion.
//!
//! ## Episodes
//!
//! - [`Boundaries::Horizon`]: an episode starts at the first frame with a hand, runs the
//!   task's horizon, and the next one starts at the next frame with a hand.
//! - [`Boundaries::Markers`]: an episode starts at the first frame with a hand after each
//!   marker of the source (keypoint logs' `marker` lines) and runs the horizon; a marker that
//!   comes earlier ends it as incomplete (not written). A discard of the source (the operator
//!   console's `d` key) ends a running episode unwritten and disarms the next one.
//!
//! Episode `i` resets the env with seed `seed + i`, recorded in its metadata, so replaying the
//! same source with the same seed reproduces it.
//!
//! ## Tracking loss
//!
//! When the hand is lost (no hand, or keypoints that are not finite), the last joint targets
//! are held for up to `hold_steps` control steps; one more and the episode ends as failed
//! (`end_reason = tracking-lost`); the next frame with a tracked hand starts the next
//! episode. The source running out mid-episode ends it as incomplete.
//!
//! ## Phases
//!
//! [`Session::run`] moves through explicit phases, one source item at a time: calibrating
//! (with `calibrate_frames`) -> waiting (for a tracked hand; with markers, for a marker
//! first) -> running (an episode on a tracked hand) <-> holding (the same episode on the last
//! targets while the hand is lost) -> waiting again when the episode ends, until finished
//! (the requested episodes are complete) or the source ends.
//!
//! ## What is written
//!
//! Successful episodes (with `keep_failures`, the others too, with their `end_reason`), each
//! as soon as it ends, so a killed recording loses at most the episode in progress.
//! With `hindsight_goals` an episode's desired goal becomes the block pose it reached at its
//! last step, provided the block stayed in the hand; rewards and success are recomputed with
//! that goal and the episode is marked (`hindsight_goals = true`, `goal_source = hindsight`),
//! so training can tell these from demos of sampled goals.

use std::collections::BTreeMap;
use std::time::Instant;

use dexlfd_datasets::{
    CameraImage, DatasetError, DatasetWriter, EpisodeHeader, EpisodeMeta, Pose, StepRecord,
    Transform, VizFrame,
};
use dexlfd_retarget::{HandKeypoints, RetargetError, RetargetResult};
use dexlfd_sim::TeleopEnv;
use dexlfd_sim::{Obs, SimError, CAMERA_SIZE};

use crate::keypoints::HandFrame;
use crate::pipeline::RetargetPipeline;
use crate::source::{EpisodeEnd, HandSource, Seen, SourceError, SourceItem};

mod recorder;
mod stats;

pub use recorder::*;
pub use stats::*;

/// Where episodes start and end.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Boundaries {
    #[default]
    Horizon,
    Markers,
}

impl std::str::FromStr for Boundaries {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "horizon" => Ok(Boundaries::Horizon),
            "markers" => Ok(Boundaries::Markers),
            _ => Err(format!(
                "unknown episode boundaries '{s}' (horizon, markers)"
            )),
        }
    }
}

/// Session settings.
#[derive(Debug, Clone, PartialEq)]
pub struct SessionConfig {
    /// Episode `i` uses env seed `seed + i`.
    pub seed: u64,
    /// Stop after this many complete episodes (`None`: when the source ends).
    pub episodes: Option<usize>,
    pub boundaries: Boundaries,
    /// Write unsuccessful episodes too.
    pub keep_failures: bool,
    /// Turn each episode into a demo of the goal it reached (see the module docs).
    pub hindsight_goals: bool,
    /// Control steps the last pose is held through a tracking loss before the episode fails.
    pub hold_steps: usize,
    /// Calibrate the scale on this many frames with a hand before the first episode.
    pub calibrate_frames: Option<usize>,
    /// Who demonstrated (episode metadata).
    pub operator: String,
    /// Store the scene's camera frames (PyBullet's TinyRenderer, [`CAMERA_SIZE`], JPEG) with
    /// each step (`record --render`).
    pub render: bool,
}

impl Default for SessionConfig {
    fn default() -> Self {
        SessionConfig {
            seed: 0,
            episodes: None,
            boundaries: Boundaries::Horizon,
            keep_failures: false,
            hindsight_goals: false,
            hold_steps: 12,
            calibrate_frames: None,
            operator: String::new(),
            render: false,
        }
    }
}

/// Errors of a session. Episodes finished before the error are in the dataset.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    #[error(transparent)]
    Source(#[from] SourceError),
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    #[error(transparent)]
    Retarget(#[from] RetargetError),
    #[error("{0}")]
    Other(String),
}

struct Latest {
    result: RetargetResult,
    keypoints: Option<Vec<f64>>,
    palm_points: Option<Vec<[f64; 3]>>,
}

struct Running {
    index: usize,
    seed: u64,
    t0: f64,
    k: usize,
    steps: Vec<(StepRecord, VizFrame)>,
}

/// Where a session is between source items.
enum Phase {
    /// Gathering frames with a hand to calibrate the scale on (with `calibrate_frames`);
    /// `armed` as in `Waiting`.
    Calibrating {
        frames: Vec<HandKeypoints>,
        armed: bool,
    },
    /// No episode is running. When `armed`, the next frame with a tracked hand starts one:
    /// always with horizon boundaries, after a marker with marker boundaries.
    Waiting { armed: bool },
    /// An episode is running on a tracked hand.
    Running(Running),
    /// An episode is running on the last tracked targets: the latest frame had no usable hand.
    /// A control step more than `hold_steps` steps after the last tracked frame ends it.
    Holding(Running),
    /// The requested episodes are complete.
    Finished,
}

/// What the session loop carries from one source item to the next, besides its phase.
struct Loop {
    stats: SessionStats,
    /// The latest retargeted targets (held through tracking losses).
    latest: Option<Latest>,
    /// Source time of the last frame with a tracked hand.
    last_detected: Option<f64>,
    first_t: Option<f64>,
    next_index: usize,
    source: SourceInfo,
}

/// What each written episode's metadata says about its source.
struct SourceInfo {
    kind: &'static str,
    path: String,
    hash: String,
    /// The source's own settings ([`HandSource::metadata`]), into the metadata's `extra`.
    settings: Vec<(String, String)>,
}

/// Progress callback argument.
pub enum Event<'a> {
    /// After each source frame.
    Frame(&'a SessionStats),
    /// An episode ended: its index, whether it was written, its end reason.
    Episode {
        stats: &'a SessionStats,
        index: usize,
        written: bool,
        success: bool,
        reason: &'a str,
    },
    Notice(&'a str),
    /// A step was recorded (step 0 is the reset): for live views. With hindsight goals the
    /// desired goal here is the sampled one; the written episode has the reached one.
    Step {
        episode: usize,
        record: &'a StepRecord,
        viz: &'a VizFrame,
    },
}

/// Tells a live view about the step just recorded.
fn emit_last_step(r: &Running, on_event: &mut dyn FnMut(Event<'_>)) {
    if let Some((record, viz)) = r.steps.last() {
        on_event(Event::Step {
            episode: r.index,
            record,
            viz,
        });
    }
}

/// Counts an episode that ended before its horizon (not written) and reports it.
fn drop_incomplete(
    r: &Running,
    reason: &str,
    stats: &mut SessionStats,
    on_event: &mut dyn FnMut(Event<'_>),
) {
    stats.incomplete += 1;
    on_event(Event::Episode {
        stats,
        index: r.index,
        written: false,
        success: false,
        reason,
    });
}

/// Tells the source how an episode ended (for the operator console's count of demos kept).
fn tell_source(source: &mut dyn HandSource, e: &Event<'_>) {
    if let Event::Episode {
        index,
        written,
        success,
        reason,
        ..
    } = e
    {
        source.episode_ended(&EpisodeEnd {
            index: *index,
            written: *written,
            success: *success,
            reason,
        });
    }
}

/// One teleop session over one source into one dataset.
pub struct Session<'a> {
    env: &'a mut dyn TeleopEnv,
    pipeline: RetargetPipeline,
    ds: &'a mut DatasetWriter,
    cfg: SessionConfig,
    env_config_json: String,
    urdf: Option<String>,
}

impl<'a> Session<'a> {
    pub fn new(
        env: &'a mut dyn TeleopEnv,
        pipeline: RetargetPipeline,
        ds: &'a mut DatasetWriter,
        cfg: SessionConfig,
        env_config: &serde_json::Value,
    ) -> Result<Self, SessionError> {
        let urdf = ds.episode_urdf()?;
        Ok(Session {
            env,
            pipeline,
            ds,
            cfg,
            env_config_json: env_config.to_string(),
            urdf,
        })
    }

    /// Runs until the source ends or `episodes` episodes are complete: each source item moves
    /// the session through its [`Phase`]s (see [`Session::on_item`]).
    pub fn run(
        &mut self,
        source: &mut dyn HandSource,
        on_event: &mut dyn FnMut(Event<'_>),
    ) -> Result<SessionStats, SessionError> {
        let t_start = Instant::now();
        let mut lp = Loop {
            stats: SessionStats::default(),
            latest: None,
            last_detected: None,
            first_t: None,
            next_index: 0,
            source: SourceInfo {
                kind: source.kind(),
                path: source.describe(),
                hash: source.path().map(file_sha256).unwrap_or_default(),
                settings: source.metadata(),
            },
        };
        let armed = self.cfg.boundaries == Boundaries::Horizon;
        let mut phase = match self.cfg.calibrate_frames {
            Some(_) => Phase::Calibrating {
                frames: Vec::new(),
                armed,
            },
            None => Phase::Waiting { armed },
        };
        let dt = self.env.spec().dt_secs;
        let result = (|| -> Result<(), SessionError> {
            // The (episode, step) a closed-loop source was last shown.
            let mut shown: Option<(usize, usize)> = None;
            while !matches!(phase, Phase::Finished) {
                match &phase {
                    Phase::Running(r) | Phase::Holding(r) if shown != Some((r.index, r.k)) => {
                        shown = Some((r.index, r.k));
                        if let Some((rec, _)) = r.steps.last() {
                            source.observe(Some(&Seen {
                                episode: r.index,
                                step: rec.step as usize,
                                t_secs: r.t0 + rec.step as f64 * dt,
                                observation: &rec.observation,
                                achieved_goal: &rec.achieved_goal,
                                desired_goal: &rec.desired_goal,
                                env: &*self.env,
                            }));
                        }
                    }
                    Phase::Running(_) | Phase::Holding(_) => {}
                    _ if shown.is_some() => {
                        shown = None;
                        source.observe(None);
                    }
                    _ => {}
                }
                let t_src = Instant::now();
                let item = source.next_item()?;
                lp.stats.timing.source += t_src.elapsed().as_secs_f64();
                let Some(item) = item else { break };
                let mut tell = |e: Event<'_>| {
                    tell_source(&mut *source, &e);
                    on_event(e)
                };
                self.on_item(&mut phase, item, &mut lp, &mut tell)?;
            }
            Ok(())
        })();
        if let Phase::Running(r) | Phase::Holding(r) = &phase {
            drop_incomplete(r, "source-ended", &mut lp.stats, &mut |e| {
                tell_source(&mut *source, &e);
                on_event(e)
            });
        }
        // What the user should know about the whole stream goes into the summary's notes.
        let mut stats = lp.stats;
        stats.notices.extend(source.closing_notices());
        // A label that flickers for a frame or two is the tracker's noise; a tenth of the
        // frames is a left hand.
        if stats.frames_left_hand > 0 && stats.frames_left_hand * 10 >= stats.frames_with_hand {
            let n = format!(
                "the hand was a left hand in {} of {} frames with a hand: mirrored onto the \
                 right Shadow hand (if the tracker's label is wrong, say which hand it is with \
                 --handedness right or left)",
                stats.frames_left_hand, stats.frames_with_hand
            );
            stats.notices.push(n);
        }
        stats.timing.tracker = source.tracker_ms() * 1e-3;
        stats.timing.total = t_start.elapsed().as_secs_f64();
        result.map(|_| stats)
    }

    /// One source item: a notice is passed on; a marker ends a running episode as incomplete
    /// and arms the next; a discard ends it too and disarms; a frame first runs the control steps due before it (ending the
    /// episode at its horizon or after too long a tracking loss), then goes through the
    /// filter and the retargeter (or into the calibration), and may start an episode.
    fn on_item(
        &mut self,
        phase: &mut Phase,
        item: SourceItem,
        lp: &mut Loop,
        on_event: &mut dyn FnMut(Event<'_>),
    ) -> Result<(), SessionError> {
        let frame = match item {
            SourceItem::Notice(n) => {
                on_event(Event::Notice(&n));
                lp.stats.notices.push(n);
                return Ok(());
            }
            SourceItem::Marker { .. } => {
                *phase = match std::mem::replace(phase, Phase::Finished) {
                    Phase::Running(r) | Phase::Holding(r) => {
                        drop_incomplete(&r, "marker-before-horizon", &mut lp.stats, on_event);
                        Phase::Waiting { armed: true }
                    }
                    Phase::Calibrating { frames, .. } => Phase::Calibrating {
                        frames,
                        armed: true,
                    },
                    Phase::Waiting { .. } => Phase::Waiting { armed: true },
                    Phase::Finished => Phase::Finished,
                };
                return Ok(());
            }
            SourceItem::Discard { .. } => {
                *phase = match std::mem::replace(phase, Phase::Finished) {
                    Phase::Running(r) | Phase::Holding(r) => {
                        lp.stats.discarded += 1;
                        drop_incomplete(&r, "discarded", &mut lp.stats, on_event);
                        Phase::Waiting { armed: false }
                    }
                    Phase::Calibrating { frames, .. } => Phase::Calibrating {
                        frames,
                        armed: false,
                    },
                    Phase::Waiting { .. } => Phase::Waiting { armed: false },
                    Phase::Finished => Phase::Finished,
                };
                return Ok(());
            }
            SourceItem::Frame(f) => f,
        };
        lp.stats.frames += 1;
        let t = frame.t_secs;
        let t0 = *lp.first_t.get_or_insert(t);
        lp.stats.source_secs = t - t0;
        let holding = matches!(phase, Phase::Holding(_));
        if let Phase::Running(r) | Phase::Holding(r) = phase {
            if let Some(reason) = self.steps_before(r, t, holding, lp, on_event)? {
                let waiting = Phase::Waiting {
                    armed: self.cfg.boundaries == Boundaries::Horizon,
                };
                let (Phase::Running(r) | Phase::Holding(r)) = std::mem::replace(phase, waiting)
                else {
                    unreachable!("the phase was an episode")
                };
                self.end_episode(r, reason, &mut lp.stats, on_event, &lp.source)?;
            }
        }
        if self
            .cfg
            .episodes
            .is_some_and(|n| lp.stats.episodes_complete >= n)
        {
            if let Phase::Running(r) | Phase::Holding(r) = &*phase {
                drop_incomplete(r, "source-ended", &mut lp.stats, on_event);
            }
            *phase = Phase::Finished;
            return Ok(());
        }
        // This frame through the filter and the retargeter.
        let valid_hand = frame.hand.as_ref().filter(|h| h.validate().is_ok());
        if let Some(h) = valid_hand {
            lp.stats.frames_with_hand += 1;
            if h.handedness == dexlfd_retarget::Handedness::Left {
                lp.stats.frames_left_hand += 1;
            }
        }
        if let Phase::Calibrating { frames, armed } = phase {
            if let Some(h) = valid_hand {
                frames.push(h.clone());
            }
            if frames.len() >= self.cfg.calibrate_frames.unwrap_or(0) {
                let cal = self.pipeline.retargeter.calibrate(frames)?;
                lp.stats.calibrated_scale = Some(cal.scale);
                *phase = Phase::Waiting { armed: *armed };
            }
            on_event(Event::Frame(&lp.stats));
            return Ok(());
        }
        let fresh = self.retarget(&frame, lp);
        *phase = match std::mem::replace(phase, Phase::Finished) {
            Phase::Waiting { armed: true } if lp.last_detected == Some(t) => {
                let index = lp.next_index;
                lp.next_index += 1;
                let r = self.begin_episode(index, t, lp.latest.as_ref(), &mut lp.stats)?;
                emit_last_step(&r, on_event);
                Phase::Running(r)
            }
            Phase::Running(r) | Phase::Holding(r) if fresh => Phase::Running(r),
            Phase::Running(r) | Phase::Holding(r) => Phase::Holding(r),
            other => other,
        };
        on_event(Event::Frame(&lp.stats));
        Ok(())
    }

    /// Retargets one frame; a fresh result (a tracked hand) becomes the latest targets, a held
    /// one (no hand, or keypoints the retargeter refuses) keeps them. Returns whether it was
    /// fresh.
    fn retarget(&mut self, frame: &HandFrame, lp: &mut Loop) -> bool {
        let t_rt = Instant::now();
        let r = self.pipeline.process(frame);
        lp.stats.timing.retarget += t_rt.elapsed().as_secs_f64();
        let result = match r {
            Ok(result) => result,
            Err(_) => {
                if frame.hand.is_some() {
                    lp.stats.frames_invalid += 1;
                }
                return false;
            }
        };
        let fresh = !result.held;
        if !fresh {
            if frame.hand.is_some() {
                lp.stats.frames_invalid += 1;
            }
            if let Some(l) = lp.latest.as_mut() {
                l.result = result;
            }
            return false;
        }
        lp.last_detected = Some(frame.t_secs);
        let hand = frame.hand.as_ref().expect("a fresh result has a hand");
        let scale = self.pipeline.retargeter.config().scale;
        let palm_points = self
            .pipeline
            .retargeter
            .human_in_palm(hand)
            .ok()
            .map(|pts| pts.iter().map(|p| (p * scale).into()).collect());
        lp.latest = Some(Latest {
            result,
            keypoints: Some(hand.to_flat()),
            palm_points,
        });
        true
    }

    /// Runs the episode's control steps due strictly before source time `t` (on the latest
    /// targets; counted as held while `holding`). Returns why the episode ended, if it did:
    /// `horizon`, or `tracking-lost` when a step comes more than `hold_steps` steps after the
    /// last tracked frame.
    fn steps_before(
        &mut self,
        r: &mut Running,
        t: f64,
        holding: bool,
        lp: &mut Loop,
        on_event: &mut dyn FnMut(Event<'_>),
    ) -> Result<Option<&'static str>, SessionError> {
        let dt = self.env.spec().dt_secs;
        let horizon = self.env.spec().horizon;
        while r.t0 + r.k as f64 * dt < t - 1e-9 {
            let tau = r.t0 + r.k as f64 * dt;
            let lost = lp
                .last_detected
                .is_none_or(|ld| tau - ld > (self.cfg.hold_steps as f64 + 0.5) * dt);
            if lost {
                lp.stats.tracking_lost += 1;
                return Ok(Some("tracking-lost"));
            }
            let l = lp.latest.as_ref().expect("a frame before the first step");
            self.tick(r, l, &mut lp.stats)?;
            if holding {
                lp.stats.held_steps += 1;
            }
            emit_last_step(r, on_event);
            if r.k > horizon {
                lp.stats.episodes_complete += 1;
                return Ok(Some("horizon"));
            }
        }
        Ok(None)
    }

    fn viz(&mut self, latest: Option<&Latest>) -> Result<VizFrame, SessionError> {
        let image = if self.cfg.render {
            let (w, h) = CAMERA_SIZE;
            let img = self.env.render(w, h)?;
            Some(
                CameraImage::jpeg(img.width as u32, img.height as u32, &img.rgb).map_err(|e| {
                    SimError::Unsupported {
                        task: self.env.spec().name.clone(),
                        what: format!("its camera frame ({e})"),
                    }
                })?,
            )
        } else {
            None
        };
        let transforms = self
            .env
            .link_transforms()
            .into_iter()
            .map(|(parent, child, t)| {
                let v = t.translation.vector;
                let q = t.rotation;
                Transform {
                    parent,
                    child,
                    translation: [v.x, v.y, v.z],
                    rotation_xyzw: [q.i, q.j, q.k, q.w],
                }
            })
            .collect();
        let pose = |p: [f64; 3], q: [f64; 4]| Pose {
            frame_id: "world".into(),
            position: p,
            orientation_xyzw: q,
        };
        let block = self.env.object_pose();
        Ok(VizFrame {
            transforms,
            keypoints: latest
                .and_then(|l| l.palm_points.clone())
                .map(|p| ("palm".to_string(), p)),
            achieved_goal: block.map(|(p, q)| pose(p, q)),
            desired_goal: match (block, self.env.goal_orientation()) {
                (Some((p, _)), Some(q)) => Some(pose(p, q)),
                _ => None,
            },
            image,
        })
    }

    fn begin_episode(
        &mut self,
        index: usize,
        t0: f64,
        latest: Option<&Latest>,
        stats: &mut SessionStats,
    ) -> Result<Running, SessionError> {
        let seed = self.cfg.seed + index as u64;
        let t_env = Instant::now();
        let obs = self.env.reset(seed)?;
        stats.timing.env += t_env.elapsed().as_secs_f64();
        stats.episodes_started += 1;
        let t_rec = Instant::now();
        let step = self.record(0, &obs, Vec::new(), 0.0, latest);
        let viz = self.viz(latest)?;
        stats.timing.record += t_rec.elapsed().as_secs_f64();
        Ok(Running {
            index,
            seed,
            t0,
            k: 1,
            steps: vec![(step, viz)],
        })
    }

    fn record(
        &self,
        k: usize,
        obs: &Obs,
        action: Vec<f64>,
        reward: f64,
        latest: Option<&Latest>,
    ) -> StepRecord {
        let spec = self.env.spec();
        let f32s = |v: &[f64]| v.iter().map(|&x| x as f32).collect::<Vec<f32>>();
        StepRecord {
            step: k as u32,
            sim_time: k as f64 * spec.dt_secs,
            human_keypoints: latest.and_then(|l| l.keypoints.as_deref()).map(f32s),
            joint_targets: f32s(self.env.joint_targets()),
            joint_positions: f32s(&self.env.joint_positions()),
            action,
            observation: obs.observation.clone(),
            achieved_goal: obs.achieved_goal.clone(),
            desired_goal: obs.desired_goal.clone(),
            reward,
            success: spec.is_success(&obs.achieved_goal, &obs.desired_goal),
            truncated: k == spec.horizon,
            ..Default::default()
        }
    }

    fn tick(
        &mut self,
        r: &mut Running,
        latest: &Latest,
        stats: &mut SessionStats,
    ) -> Result<(), SessionError> {
        let t_env = Instant::now();
        let (step, action) = self.env.step_joint_targets(&latest.result.joints)?;
        stats.timing.env += t_env.elapsed().as_secs_f64();
        let t_rec = Instant::now();
        let rec = self.record(r.k, &step.obs, action, step.reward, Some(latest));
        let viz = self.viz(Some(latest))?;
        r.steps.push((rec, viz));
        stats.timing.record += t_rec.elapsed().as_secs_f64();
        stats.control_steps += 1;
        r.k += 1;
        Ok(())
    }

    fn end_episode(
        &mut self,
        mut r: Running,
        reason: &str,
        stats: &mut SessionStats,
        on_event: &mut dyn FnMut(Event<'_>),
        source: &SourceInfo,
    ) -> Result<(), SessionError> {
        let t_rec = Instant::now();
        let spec = self.env.spec().clone();
        let in_hand = self.env.object_held();
        let mut reason = reason.to_string();
        let mut goal_source = "sampled";
        if reason == "horizon" && in_hand == Some(false) {
            stats.block_dropped += 1;
            reason = "block-dropped".into();
        }
        if self.cfg.hindsight_goals && reason == "horizon" {
            let goal = r
                .steps
                .last()
                .map(|(s, _)| s.achieved_goal.clone())
                .unwrap_or_default();
            let orientation = self.env.object_pose().map(|(_, q)| q);
            for (k, (s, viz)) in r.steps.iter_mut().enumerate() {
                s.desired_goal = goal.clone();
                s.success = spec.is_success(&s.achieved_goal, &goal);
                s.reward = if k == 0 {
                    0.0
                } else {
                    spec.compute_reward(&s.achieved_goal, &goal)
                };
                if let (Some(d), Some(q)) = (viz.desired_goal.as_mut(), orientation) {
                    d.orientation_xyzw = q;
                }
            }
            goal_source = "hindsight";
        }
        let success = reason == "horizon" && r.steps.last().is_some_and(|(s, _)| s.success);
        if success {
            stats.successes += 1;
        }
        let write = success || self.cfg.keep_failures;
        if write {
            let mut extra = BTreeMap::new();
            extra.insert("start_t_secs".into(), format!("{:.4}", r.t0));
            extra.insert("end_reason".into(), reason.clone());
            extra.insert("goal_source".into(), goal_source.into());
            extra.extend(source.settings.iter().cloned());
            let meta = EpisodeMeta {
                seed: r.seed,
                source_kind: source.kind.into(),
                source_path: source.path.clone(),
                source_hash: source.hash.clone(),
                operator: self.cfg.operator.clone(),
                hindsight_goals: goal_source == "hindsight",
                extra,
            };
            let header = EpisodeHeader {
                task: spec.name.clone(),
                dt_secs: spec.dt_secs,
                t0_ns: 0,
                meta: meta.clone(),
                urdf: self.urdf.clone(),
                env_config_json: Some(self.env_config_json.clone()),
            };
            let mut w = self.ds.begin_episode(header)?;
            for (s, viz) in &r.steps {
                w.write_step(s, Some(viz))?;
            }
            let summary = w.finish()?;
            self.ds.commit(&summary, &meta)?;
            stats.written += 1;
        }
        stats.timing.record += t_rec.elapsed().as_secs_f64();
        on_event(Event::Episode {
            stats,
            index: r.index,
            written: write,
            success,
            reason: &reason,
        });
        Ok(())
    }
}

/// The frames of a source at the control times of an episode, for comparing a recording
/// with ground truth: for each `t0 + k dt` (k = 0..=steps), the index of the latest frame
/// at or before it.
pub fn frame_at_ticks(frames: &[HandFrame], t0: f64, dt: f64, steps: usize) -> Vec<usize> {
    let mut out = Vec::with_capacity(steps + 1);
    let mut j = 0;
    for k in 0..=steps {
        let tau = t0 + k as f64 * dt;
        while j + 1 < frames.len() && frames[j + 1].t_secs <= tau + 1e-9 {
            j += 1;
        }
        out.push(j);
    }
    out
}
