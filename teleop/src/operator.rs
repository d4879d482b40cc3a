//! A goal-directed operator through the whole teleop pipeline: a hand source that behaves like
//! a person at the screen (thesis section 4.3.2: the demonstrators watched the hand, the block
//! and its target, and steered towards the target).
//!
//! After each reset and control step the session shows the operator the state
//! ([`HandSource::observe`]): the observation and the episode's real target, never a
//! hindsight goal. The operator decides with a policy ([`OperatorPolicy`], e.g. a trained
//! run's policy at a chosen epoch: its *skill*), turns the action into the hand's 24 joint
//! targets, and shows them as a hand image: the project's synthetic hand camera
//! ([`RenderedHandTracker`]). MediaPipe tracks that image and the session's filter and
//! retargeter drive the simulation, so the operator's intention passes through the tracking and
//! retargeting errors a person's would. Its imperfections are explicit and recorded in every
//! episode's metadata ([`OperatorSettings`]):
//! - a reaction delay: the policy acts on the state of `reaction_delay_steps` control steps
//!   ago; the pipeline adds one more (a frame shown after step `k` drives step `k + 2`), so the
//!   default 4 makes the 200 ms of a person's visual reaction at the block tasks' 40 ms step;
//! - motor noise: Gaussian noise on the normalised action;
//! - skill: which policy (an early checkpoint gives sub-optimal, easy-goal demos, as the
//!   thesis's humans gave).
//!
//! A perfect camera ([`OperatorCamera::Perfect`]) skips the renderer and MediaPipe: the
//! retargeter gets the keypoints of the pose itself (the robot's keypoint-equivalent points),
//! so a recording with it measures what the tracking costs, apart from delay, noise and
//! retargeting.
//!
//! The retargeter keeps the wrist neutral by default (`--wrist neutral`), so the policy's two
//! wrist actions reach the simulation only with `--wrist from-orientation`, which turns the
//! palm's orientation against its calibration frames into WRJ2/WRJ1.

use std::collections::VecDeque;
use std::path::Path;

use rand::SeedableRng;

use crate::keypoints::HandednessRule;
use crate::source::{HandSource, Seen, SourceError, SourceItem};
use crate::tracking::{RenderConfig, RenderedHandTracker, TrackerConfig};

/// What decides the operator's actions.
pub trait OperatorPolicy {
    /// The normalised action (in `[-1, 1]` per dimension) for an observation and the goal
    /// the operator aims at.
    fn act(&mut self, observation: &[f64], desired_goal: &[f64]) -> Vec<f64>;
    /// What the policy is (a file, a run's epoch), for metadata.
    fn describe(&self) -> String;
    /// The training epoch the policy is from, when known (the operator's skill).
    fn epoch(&self) -> Option<usize> {
        None
    }
}

/// The operator's imperfections and how it is filmed.
#[derive(Debug, Clone)]
pub struct OperatorSettings {
    /// Control steps between the state the policy sees and the step it decides for, beyond
    /// the pipeline's own one.
    pub reaction_delay_steps: usize,
    /// Standard deviation of the Gaussian noise added to each normalised action entry
    /// (clipped back into `[-1, 1]`).
    pub motor_noise: f64,
    /// Seed of the noise.
    pub seed: u64,
    /// Frames per second the hand is shown at (one per control step: `1 / dt`).
    pub fps: f64,
    pub render: RenderConfig,
    pub tracker: TrackerConfig,
    pub handedness: HandednessRule,
    /// How the operator's hand is seen.
    pub camera: OperatorCamera,
}

/// How the operator's hand reaches the retargeter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum OperatorCamera {
    /// Rendered as the synthetic hand camera's image and tracked by MediaPipe, as a person's
    /// hand on a webcam is.
    #[default]
    MediaPipe,
    /// The pose's own keypoints in the forearm's frame (so the wrist shows), exact and never
    /// lost: what a perfect tracker would give.
    Perfect,
}

impl OperatorCamera {
    pub fn name(self) -> &'static str {
        match self {
            OperatorCamera::MediaPipe => "mediapipe",
            OperatorCamera::Perfect => "perfect",
        }
    }
}

impl std::str::FromStr for OperatorCamera {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "mediapipe" => Ok(OperatorCamera::MediaPipe),
            "perfect" => Ok(OperatorCamera::Perfect),
            _ => Err(format!(
                "unknown operator camera {s:?} (mediapipe: rendered and tracked; perfect: the \
                 pose's own keypoints)"
            )),
        }
    }
}

impl OperatorSettings {
    /// The default imperfections at a control step of `dt_secs`: 4 + 1 steps of delay (200 ms
    /// at 40 ms), noise 0.05.
    pub fn new(dt_secs: f64) -> Self {
        OperatorSettings {
            reaction_delay_steps: 4,
            motor_noise: 0.05,
            seed: 0,
            fps: 1.0 / dt_secs,
            render: RenderConfig::default(),
            tracker: TrackerConfig::default(),
            handedness: HandednessRule::default(),
            camera: OperatorCamera::MediaPipe,
        }
    }
}

/// The operator's decisions without the camera: delayed states in, joint targets out. Kept
/// apart from [`OperatorSource`] so the delay and the noise can be checked on their own.
pub struct Operator {
    policy: Box<dyn OperatorPolicy>,
    settings: OperatorSettings,
    /// States seen and not yet acted on (observation, desired goal).
    seen: VecDeque<(Vec<f64>, Vec<f64>)>,
    /// The 24 joint targets the operator is showing.
    pose: Vec<f64>,
    /// The pose between episodes (the first one shown).
    rest: Vec<f64>,
    rng: rand_chacha::ChaCha8Rng,
    /// Decisions taken so far.
    pub decisions: usize,
}

impl Operator {
    /// An operator showing `rest` (24 joint targets) until its first decision and between
    /// episodes.
    pub fn new(
        policy: Box<dyn OperatorPolicy>,
        settings: OperatorSettings,
        rest: Vec<f64>,
    ) -> Self {
        let rng = rand_chacha::ChaCha8Rng::seed_from_u64(settings.seed);
        Operator {
            policy,
            settings,
            seen: VecDeque::new(),
            pose: rest.clone(),
            rest,
            rng,
            decisions: 0,
        }
    }

    /// The joint targets shown now.
    pub fn pose(&self) -> &[f64] {
        &self.pose
    }

    pub fn settings(&self) -> &OperatorSettings {
        &self.settings
    }

    /// Takes in a state; once `reaction_delay_steps` newer ones have come, decides on the
    /// oldest: its action, with motor noise, as joint targets (`to_targets`: the task's
    /// action scaling). `None` (no episode running) forgets the states not acted on and goes
    /// back to the resting pose.
    pub fn observe(
        &mut self,
        state: Option<(&[f64], &[f64])>,
        to_targets: &dyn Fn(&[f64]) -> Vec<f64>,
    ) {
        let Some((observation, goal)) = state else {
            self.seen.clear();
            self.pose = self.rest.clone();
            return;
        };
        self.seen.push_back((observation.to_vec(), goal.to_vec()));
        if self.seen.len() <= self.settings.reaction_delay_steps {
            return;
        }
        let (o, g) = self.seen.pop_front().expect("more states than the delay");
        let mut a = self.policy.act(&o, &g);
        if self.settings.motor_noise > 0.0 {
            // Gaussian noise only (no random actions), clipped into [-1, 1].
            a = dexlfd_sim::explore(&a, self.settings.motor_noise, 0.0, 1.0, &mut self.rng);
        }
        self.pose = to_targets(&a);
        self.decisions += 1;
    }

    /// The settings for episode metadata.
    pub fn metadata(&self) -> Vec<(String, String)> {
        let s = &self.settings;
        let mut m = vec![
            ("operator_policy".to_string(), self.policy.describe()),
            (
                "operator_reaction_delay_steps".into(),
                s.reaction_delay_steps.to_string(),
            ),
            (
                "operator_delay_ms".into(),
                format!("{:.0}", 1e3 * (s.reaction_delay_steps + 1) as f64 / s.fps),
            ),
            ("operator_motor_noise".into(), s.motor_noise.to_string()),
            ("operator_seed".into(), s.seed.to_string()),
            ("operator_camera".into(), s.camera.name().to_string()),
        ];
        if let Some(e) = self.policy.epoch() {
            m.push(("operator_policy_epoch".into(), e.to_string()));
        }
        m
    }
}

/// What sees the operator's hand.
enum Eye {
    Rendered(RenderedHandTracker),
    Perfect(Box<dexlfd_retarget::Retargeter>),
}

/// [`Operator`] filmed: each frame is its current pose, rendered and tracked by MediaPipe (or
/// seen by a perfect camera, [`OperatorCamera::Perfect`]). The stream ends after [`OperatorSource::MAX_IDLE_FRAMES`] frames in a row without an
/// episode (its hand is not found, so none starts).
pub struct OperatorSource {
    operator: Operator,
    eye: Eye,
    frame: usize,
    tracker_ms: f64,
    /// Frames since the last state the session showed.
    idle: usize,
}

impl OperatorSource {
    /// The operator of `policy`, filmed as the hand `model` of `urdf` (joints in
    /// `joint_names` order, the order of the 24 joint targets).
    pub fn new(
        policy: Box<dyn OperatorPolicy>,
        settings: OperatorSettings,
        pose: Vec<f64>,
        model: &dexlfd_robot::RobotModel,
        urdf: &Path,
        joint_names: &[String],
    ) -> Result<Self, SourceError> {
        let eye = match settings.camera {
            OperatorCamera::MediaPipe => Eye::Rendered(RenderedHandTracker::new(
                urdf,
                joint_names,
                &settings.render,
                &settings.tracker,
            )?),
            OperatorCamera::Perfect => Eye::Perfect(Box::new(
                dexlfd_retarget::Retargeter::new(model, Default::default())
                    .map_err(|e| SourceError::Model(e.to_string()))?,
            )),
        };
        Ok(OperatorSource {
            operator: Operator::new(policy, settings, pose),
            eye,
            frame: 0,
            tracker_ms: 0.0,
            idle: 0,
        })
    }

    /// Frames in a row without an episode after which the stream ends (10 s at 25 frames/s).
    pub const MAX_IDLE_FRAMES: usize = 250;

    /// The operator filmed as the installed Shadow hand (the model the tasks use), resting
    /// with an open hand (the synthetic fixture's first pose, where MediaPipe finds the
    /// rendered hand; the neutral pose's half-flexed fingers it may not).
    pub fn for_installed_hand(
        policy: Box<dyn OperatorPolicy>,
        settings: OperatorSettings,
    ) -> Result<Self, SourceError> {
        use dexlfd_sim::robot::{shadow_model, ModelSource};
        let hand =
            shadow_model(&ModelSource::default()).map_err(|e| SourceError::Model(e.to_string()))?;
        let kin = dexlfd_robot::Kinematics::new(&hand.model);
        let coupling = dexlfd_robot::Coupling::new(&hand.model);
        let open = crate::synthetic::hand_motion(&kin, &coupling, 1.0 / settings.fps, settings.fps);
        let rest = open.joints[0].clone();
        Self::new(
            policy,
            settings,
            rest,
            &hand.model,
            &hand.urdf,
            kin.dof_names(),
        )
    }

    pub fn operator(&self) -> &Operator {
        &self.operator
    }
}

impl HandSource for OperatorSource {
    fn next_item(&mut self) -> Result<Option<SourceItem>, SourceError> {
        if self.idle >= Self::MAX_IDLE_FRAMES {
            return Ok(None);
        }
        self.idle += 1;
        let t_secs = self.frame as f64 / self.operator.settings.fps;
        self.frame += 1;
        let frame = match &mut self.eye {
            Eye::Rendered(tracker) => {
                let f = tracker.track(self.operator.pose(), t_secs)?;
                self.tracker_ms += f.decode_ms + f.track_ms;
                f.hand_frame(self.operator.settings.handedness)
            }
            Eye::Perfect(retargeter) => {
                let points = retargeter
                    .robot_keypoints_in_root(self.operator.pose())
                    .map_err(|e| SourceError::Model(e.to_string()))?;
                crate::keypoints::HandFrame {
                    t_secs,
                    confidence: 1.0,
                    hand: Some(dexlfd_retarget::HandKeypoints {
                        points,
                        handedness: dexlfd_retarget::Handedness::Right,
                    }),
                }
            }
        };
        Ok(Some(SourceItem::Frame(frame)))
    }
    fn describe(&self) -> String {
        format!("operator:{}", self.operator.policy.describe())
    }
    fn kind(&self) -> &'static str {
        "operator"
    }
    fn fps(&self) -> Option<f64> {
        Some(self.operator.settings.fps)
    }
    fn tracker_ms(&self) -> f64 {
        self.tracker_ms
    }
    fn observe(&mut self, seen: Option<&Seen<'_>>) {
        match seen {
            Some(s) => {
                self.idle = 0;
                let env = s.env;
                self.operator
                    .observe(Some((s.observation, s.desired_goal)), &|a: &[f64]| {
                        env.action_to_targets(a)
                    })
            }
            None => self.operator.observe(None, &|_: &[f64]| Vec::new()),
        }
    }
    fn metadata(&self) -> Vec<(String, String)> {
        self.operator.metadata()
    }
}
