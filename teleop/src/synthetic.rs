//! Test fixtures the project makes itself: a hand motion with known joint angles, rendered as
//! a video of the Shadow hand (see `crate::tracking::render_hand_video`), and Leap Motion
//! frames of the same poses.
//!
//! The motion was chosen where MediaPipe detects the rendered hand in every frame (measured
//! here): an open hand for the first half second (for calibration), then within half a second
//! a cupped hand whose fingers flex and extend on their own periods, spread, the thumb
//! abducted and moving with them; the wrist stays neutral.

use std::path::Path;

use dexlfd_retarget::{HandKeypoints, Handedness, Retargeter};
use dexlfd_robot::{Coupling, Kinematics};
use nalgebra::{Isometry3, Vector3};
use serde::{Deserialize, Serialize};

use crate::lmc::frame_json;

/// Joint angles over time, with the names of the joints (model order).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HandMotion {
    pub fps: f64,
    pub joint_names: Vec<String>,
    /// Frame times, seconds.
    pub t_secs: Vec<f64>,
    /// One row of all joints (model order, coupled joints included) per frame, radians.
    pub joints: Vec<Vec<f64>>,
}

/// Seconds of open hand at the start.
pub const OPEN_SECS: f64 = 0.5;
/// Finger flexion after the open phase, per joint (J3, J2, J1), radians: a cupped hand
/// that holds the block of the block tasks (an open hand drops it), moving within the range
/// where MediaPipe still finds the rendered hand (about 0.7 rad per joint).
pub const FLEX_MEAN: f64 = 0.45;
pub const FLEX_AMPLITUDE: f64 = 0.25;

/// The default fixture motion: `seconds` long at `fps`.
pub fn hand_motion(kin: &Kinematics, coupling: &Coupling, seconds: f64, fps: f64) -> HandMotion {
    let names = kin.dof_names().to_vec();
    let n = (seconds * fps).round() as usize;
    let (lo, hi) = (kin.lower(), kin.upper());
    let idx = |name: &str| names.iter().position(|n| n == name);
    // Per finger: flexion period (s) and phase (rad); abduction (rad).
    let fingers = [
        ("FF", 3.0, 0.0, 0.25),
        ("MF", 2.6, 0.8, 0.05),
        ("RF", 3.4, 1.6, -0.15),
        ("LF", 2.8, 2.4, -0.3),
    ];
    let mut joints = Vec::with_capacity(n);
    let mut times = Vec::with_capacity(n);
    for k in 0..n {
        let t = k as f64 / fps;
        let mut q: Vec<f64> = (0..names.len())
            .map(|i| 0.0f64.clamp(lo[i], hi[i]))
            .collect();
        // 0 while open, then up to 1 over half a second.
        let ramp = ((t - OPEN_SECS) / 0.5).clamp(0.0, 1.0);
        let wave = |period: f64, phase: f64| {
            (std::f64::consts::TAU * (t - OPEN_SECS).max(0.0) / period + phase).sin()
        };
        let mut set = |name: &str, v: f64| {
            if let Some(i) = idx(name) {
                q[i] = v.clamp(lo[i], hi[i]);
            }
        };
        for (f, period, phase, abd) in fingers {
            set(&format!("{f}J4"), abd);
            let flex = ramp * (FLEX_MEAN + FLEX_AMPLITUDE * wave(period, phase));
            for j in [3, 2, 1] {
                set(&format!("{f}J{j}"), flex);
            }
        }
        let s = ramp * (0.5 + 0.5 * wave(3.0, 0.4));
        set("THJ5", 0.3 * s);
        set("THJ4", 0.5 + 0.4 * s);
        set("THJ3", 0.0);
        set("THJ2", 0.2 * s);
        set("THJ1", -0.3 * s);
        // Coupled joints follow their leaders exactly, as the robot's can.
        let q = coupling.expand(&coupling.actuated_of(&q));
        joints.push(q);
        times.push(t);
    }
    HandMotion {
        fps,
        joint_names: names,
        t_secs: times,
        joints,
    }
}

impl HandMotion {
    /// Writes the motion as JSON (the ground truth next to a rendered video).
    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        std::fs::write(path, serde_json::to_string(self)?)
    }

    pub fn read(path: &Path) -> std::io::Result<Self> {
        let text = std::fs::read_to_string(path)?;
        serde_json::from_str(&text).map_err(std::io::Error::other)
    }

    /// The row in effect at time `t` (the latest frame at or before it).
    pub fn at(&self, t: f64) -> &[f64] {
        let i = self.t_secs.partition_point(|&x| x <= t + 1e-9).max(1) - 1;
        &self.joints[i]
    }
}

/// The ground-truth file next to a rendered video: `hand.mp4` -> `hand.truth.json`.
pub fn truth_path(video: &Path) -> std::path::PathBuf {
    video.with_extension("truth.json")
}

/// Human keypoints of each pose: the robot's keypoint-equivalent points divided by `scale`
/// (so a retargeter with that scale maps them back), placed in a Leap-like device frame
/// (hand about 20 cm above the device, fingers pointing away from the user).
pub fn human_keypoints(
    retargeter: &mut Retargeter,
    motion: &HandMotion,
    scale: f64,
) -> Vec<HandKeypoints> {
    // Palm frame -> device frame: fingers (+z palm) along -z device, palm (-y palm) facing
    // down (-y device), 0.2 m up.
    let place = Isometry3::new(
        Vector3::new(0.0, 0.2, 0.0),
        Vector3::new(std::f64::consts::FRAC_PI_2, 0.0, 0.0),
    ) * Isometry3::rotation(Vector3::new(0.0, std::f64::consts::PI, 0.0));
    motion
        .joints
        .iter()
        .map(|q| {
            let pts = retargeter
                .robot_keypoints(q)
                .expect("the motion's joint vectors fit the model");
            HandKeypoints {
                points: pts.map(|p| place.transform_point(&(p / scale).into()).coords),
                handedness: Handedness::Right,
            }
        })
        .collect()
}

/// A Leap Motion frame log (one JSON frame per line) of the motion's poses.
pub fn lmc_log_lines(hands: &[Option<HandKeypoints>], fps: f64) -> Vec<String> {
    hands
        .iter()
        .enumerate()
        .map(|(i, h)| {
            let ts = 1_000_000_000 + (i as f64 * 1e6 / fps).round() as i64;
            frame_json(i as i64 + 1, ts, h.as_ref().map(|h| (h, 0.99)))
        })
        .collect()
}

/// Errors of writing a fixture.
#[derive(Debug, thiserror::Error)]
pub enum FixtureError {
    #[error("the fixture's length and rate must be positive (got {seconds} s at {fps} fps)")]
    Length { seconds: f64, fps: f64 },
    #[error(transparent)]
    Robot(#[from] dexlfd_sim::robot::RobotError),
    #[error(transparent)]
    Tracking(#[from] crate::tracking::TrackingError),
    #[error(transparent)]
    Retarget(#[from] dexlfd_retarget::RetargetError),
    #[error("writing {}: {source}", path.display())]
    Io {
        path: std::path::PathBuf,
        #[source]
        source: std::io::Error,
    },
}

/// A fixture on disk.
#[derive(Debug, Clone)]
pub struct Fixture {
    /// Frames written.
    pub frames: usize,
    /// The ground truth beside it ([`truth_path`]).
    pub truth: std::path::PathBuf,
}

fn fixture_motion(
    seconds: f64,
    fps: f64,
) -> Result<(dexlfd_robot::ShadowModel, HandMotion), FixtureError> {
    if !(seconds > 0.0 && fps > 0.0) {
        return Err(FixtureError::Length { seconds, fps });
    }
    let hand = dexlfd_sim::robot::shadow_model(&dexlfd_sim::robot::ModelSource::default())?;
    let kin = Kinematics::new(&hand.model);
    let coupling = Coupling::new(&hand.model);
    let motion = hand_motion(&kin, &coupling, seconds, fps);
    Ok((hand, motion))
}

fn write_truth(motion: &HandMotion, of: &Path) -> Result<std::path::PathBuf, FixtureError> {
    let truth = truth_path(of);
    motion.write(&truth).map_err(|source| FixtureError::Io {
        path: truth.clone(),
        source,
    })?;
    Ok(truth)
}

/// Renders the fixture motion ([`hand_motion`], `seconds` at `cfg.fps`) as a video of the
/// installed Shadow hand to `out` (an .mp4; its folder is created), with the ground truth
/// beside it.
pub fn write_hand_video(
    out: &Path,
    seconds: f64,
    cfg: &crate::tracking::RenderConfig,
) -> Result<Fixture, FixtureError> {
    write_hand_video_variant(out, seconds, cfg, Default::default())
}

/// [`write_hand_video`] as `variant` says (mirrored, two hands, an orientation flag).
pub fn write_hand_video_variant(
    out: &Path,
    seconds: f64,
    cfg: &crate::tracking::RenderConfig,
    variant: crate::tracking::VideoVariant,
) -> Result<Fixture, FixtureError> {
    let (hand, motion) = fixture_motion(seconds, cfg.fps)?;
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| FixtureError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
    }
    let frames = crate::tracking::render_hand_video(
        &hand.urdf,
        &motion.joint_names,
        &motion.joints,
        out,
        cfg,
        variant,
    )?;
    let truth = write_truth(&motion, out)?;
    Ok(Fixture { frames, truth })
}

/// Writes the fixture motion as a Leap Motion frame log (the human keypoints that the default
/// retargeting maps back onto the poses), with the ground truth beside it.
pub fn write_lmc_log(out: &Path, seconds: f64, fps: f64) -> Result<Fixture, FixtureError> {
    let (hand, motion) = fixture_motion(seconds, fps)?;
    let mut rt = Retargeter::new(&hand.model, dexlfd_retarget::RetargetConfig::default())?;
    let scale = rt.config().scale;
    let hands: Vec<_> = human_keypoints(&mut rt, &motion, scale)
        .into_iter()
        .map(Some)
        .collect();
    let lines = lmc_log_lines(&hands, fps);
    std::fs::write(out, lines.join("\n") + "\n").map_err(|source| FixtureError::Io {
        path: out.to_path_buf(),
        source,
    })?;
    let truth = write_truth(&motion, out)?;
    Ok(Fixture {
        frames: lines.len(),
        truth,
    })
}
