//! `dexlfd record`: a recorded hand (video, Leap Motion log, keypoints) -> demo dataset, and
//! the options and output it shares with `dexlfd teleop` (`super::teleop`). The recording
//! itself is assembled by `dexlfd_teleop::recording`.

use std::path::PathBuf;

use anyhow::{bail, Context as _};
use clap::Args;
use dexlfd_teleop::lmc::HandChoice;
use dexlfd_teleop::operator::{OperatorCamera, OperatorPolicy, OperatorSettings, OperatorSource};
use dexlfd_teleop::recording::{Recording, RecordingSettings};
use dexlfd_teleop::session::{Boundaries, Event, SessionConfig, SessionStats};
use dexlfd_teleop::source::{HandSource, Replay, Tee, VideoSource};
use dexlfd_teleop::tracking::TrackerConfig;
use dexlfd_viewer::LiveView;

use super::progress;
use super::retarget::{filter_config, RetargetOptions};

/// What `record` and `teleop` share.
#[derive(Debug, Args, Clone)]
pub struct SessionOptions {
    /// Shadow task (shadow-block-rotate-z|parallel|xyz, shadow-reach).
    #[arg(long, default_value = "shadow-block-rotate-z")]
    task: String,
    /// Task configuration as JSON (fields of the task's config).
    #[arg(long)]
    task_config: Option<String>,
    /// Episode i uses env seed SEED + i.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Stop after N complete episodes (default: when the source ends).
    #[arg(long)]
    episodes: Option<usize>,
    /// Output dataset directory (created, or appended to when it is a dataset of the task).
    #[arg(long)]
    out: PathBuf,
    /// Episode boundaries: horizon (back to back) or markers (from the keypoint log).
    #[arg(long, default_value = "horizon")]
    boundaries: Boundaries,
    /// Write unsuccessful episodes too.
    #[arg(long)]
    keep_failures: bool,
    /// Each episode's goal becomes the block orientation it reached (when the block stayed in
    /// the hand): turns any hand motion into demos, marked as such in the metadata.
    #[arg(long)]
    hindsight_goals: bool,
    /// Tracking loss: hold the last pose for up to N control steps, then end the episode as
    /// failed.
    #[arg(long, default_value_t = 12)]
    hold_steps: usize,
    /// Calibrate the hand scale on the first N frames with a hand (open, flat hand).
    #[arg(long)]
    calibrate: Option<usize>,
    #[command(flatten)]
    pub(super) retarget: RetargetOptions,
    /// Keypoint filter: one-euro, low-pass or none.
    #[arg(long, default_value = "one-euro")]
    filter: String,
    /// MediaPipe Hands model complexity (0 lite, 1 full).
    #[arg(long, default_value_t = 1)]
    model_complexity: u8,
    /// MediaPipe minimum detection confidence.
    #[arg(long, default_value_t = 0.5)]
    min_detection_confidence: f64,
    /// Also write every source frame to this keypoint log (.jsonl), to replay exactly.
    #[arg(long)]
    save_keypoints: Option<PathBuf>,
    /// Who demonstrated (episode metadata).
    #[arg(long, default_value = "")]
    operator: String,
    /// Also store the scene's camera frames (PyBullet's TinyRenderer, 320 x 240 JPEG) with
    /// each step, shown in rerun beside the 3D view.
    #[arg(long)]
    render: bool,
    /// Print the session statistics as JSON at the end.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
pub struct RecordArgs {
    /// A video file (any OpenCV decodes) through MediaPipe Hands.
    #[arg(long, group = "input")]
    video: Option<PathBuf>,
    /// A Leap Motion frame log (JSON Lines, one service frame per line).
    #[arg(long, group = "input")]
    lmc_log: Option<PathBuf>,
    /// A keypoint log (.jsonl) or MediaPipe-style .npz arrays.
    #[arg(long, group = "input")]
    keypoints: Option<PathBuf>,
    /// A goal-directed operator instead of a recorded hand: `operator:POLICY`, a trained run
    /// (its `policy.json`) or one of its kept epochs (`RUN/policies/epoch-NNN.json`, its
    /// skill). It watches the simulation and the episode's real target; its joint targets are
    /// drawn as a hand image, tracked by MediaPipe and retargeted, as a person's hand would
    /// be. No hindsight goals; needs --episodes.
    #[arg(long, group = "input")]
    source: Option<String>,
    #[command(flatten)]
    operator: OperatorOptions,
    #[command(flatten)]
    session: SessionOptions,
}

/// The goal-directed operator's imperfections (`--source operator:POLICY`), recorded in each
/// episode's metadata.
#[derive(Debug, Args, Clone)]
pub struct OperatorOptions {
    /// Control steps between the state the operator acts on and the step it decides for,
    /// beyond the pipeline's own one (4 + 1 = 200 ms at the block tasks' 40 ms step).
    #[arg(long, default_value_t = 4)]
    reaction_delay_steps: usize,
    /// Standard deviation of the Gaussian noise on the operator's normalised actions.
    #[arg(long, default_value_t = 0.05)]
    motor_noise: f64,
    /// Seed of the operator's noise (default: --seed).
    #[arg(long)]
    operator_seed: Option<u64>,
    /// How the operator's hand is seen: `mediapipe` (rendered as the synthetic hand camera
    /// and tracked, as a webcam sees a person) or `perfect` (the pose's own keypoints, to
    /// measure what the tracking costs).
    #[arg(long, default_value = "mediapipe")]
    operator_camera: OperatorCamera,
}

/// A trained run's policy as the operator's decisions.
struct RunPolicy {
    agent: dexlfd_imitation::agent::Agent,
    path: PathBuf,
    epoch: Option<usize>,
}

impl OperatorPolicy for RunPolicy {
    fn act(&mut self, observation: &[f64], desired_goal: &[f64]) -> Vec<f64> {
        self.agent.act(observation, desired_goal)
    }
    fn describe(&self) -> String {
        self.path.display().to_string()
    }
    fn epoch(&self) -> Option<usize> {
        self.epoch
    }
}

/// The operator of `--source operator:POLICY`.
fn operator_source(
    spec: &str,
    a: &OperatorOptions,
    o: &SessionOptions,
) -> anyhow::Result<OperatorSource> {
    let Some(path) = spec.strip_prefix("operator:") else {
        bail!(
            "--source {spec}: record takes --source operator:POLICY (a run directory or a policy \
             file); for a video, a Leap Motion log or keypoints use --video, --lmc-log or --keypoints"
        );
    };
    if o.hindsight_goals {
        bail!(
            "--source operator: records goal-directed episodes; --hindsight-goals does not apply"
        );
    }
    if o.episodes.is_none() {
        bail!("--source operator: never ends on its own; say how many episodes with --episodes N");
    }
    let path = PathBuf::from(path);
    let dexlfd_imitation::run::LoadedPolicy { agent, spec, epoch } =
        dexlfd_imitation::run::load_policy_file(&path)
            .with_context(|| format!("--source operator:{}", path.display()))?;
    if spec.name != o.task {
        bail!(
            "--source operator:{}: the policy was trained on {}, not on --task {}",
            path.display(),
            spec.name,
            o.task
        );
    }
    if !(a.motor_noise >= 0.0 && a.motor_noise.is_finite()) {
        bail!("--motor-noise must be 0 or positive, not {}", a.motor_noise);
    }
    let tracker = tracker_config(o);
    let settings = OperatorSettings {
        reaction_delay_steps: a.reaction_delay_steps,
        motor_noise: a.motor_noise,
        seed: a.operator_seed.unwrap_or(o.seed),
        tracker,
        handedness: o.retarget.handedness,
        camera: a.operator_camera,
        ..OperatorSettings::new(spec.dt_secs)
    };
    Ok(OperatorSource::for_installed_hand(
        Box::new(RunPolicy { agent, path, epoch }),
        settings,
    )?)
}

/// The recording's settings from the command line.
fn recording_settings(o: &SessionOptions) -> anyhow::Result<RecordingSettings> {
    let task_config: serde_json::Value = match &o.task_config {
        Some(t) if !t.trim().is_empty() => {
            serde_json::from_str(t).with_context(|| format!("--task-config is not JSON: {t}"))?
        }
        _ => serde_json::Value::Null,
    };
    Ok(RecordingSettings {
        task: o.task.clone(),
        task_config,
        method: o.retarget.method,
        scale: o.retarget.scale,
        wrist: o.retarget.wrist,
        filter: filter_config(&o.filter)?,
        session: SessionConfig {
            seed: o.seed,
            episodes: o.episodes,
            boundaries: o.boundaries,
            keep_failures: o.keep_failures,
            hindsight_goals: o.hindsight_goals,
            hold_steps: o.hold_steps,
            calibrate_frames: o.calibrate,
            operator: o.operator.clone(),
            render: o.render,
        },
        out: o.out.clone(),
    })
}

pub(super) fn tracker_config(o: &SessionOptions) -> TrackerConfig {
    TrackerConfig {
        model_complexity: o.model_complexity,
        min_detection_confidence: o.min_detection_confidence,
        ..TrackerConfig::default()
    }
}

/// Runs one session of `source` into the dataset `o.out`, with a progress bar (`live`:
/// status lines instead) and a summary.
fn run_session(
    source: &mut dyn HandSource,
    o: &SessionOptions,
    live: bool,
    view: Option<&dexlfd_viewer::RecordingStream>,
) -> anyhow::Result<SessionStats> {
    let mut recording = Recording::open(recording_settings(o)?)?;
    let what = source.describe();
    let bar = progress(source.len_hint().unwrap_or(0) as u64, "frames");
    if live {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    if live {
        eprintln!(
            "teleop: {what} -> {} (Ctrl-C stops; finished episodes are kept)",
            o.out.display()
        );
    }
    let mut live_view = match view {
        Some(rec) => {
            let urdf = recording.dataset().episode_urdf()?;
            let urdf_path = o.out.join("robot").join("shadow_hand.urdf");
            Some(LiveView::start(
                rec,
                urdf.as_deref(),
                &urdf_path,
                recording.env_config(),
            )?)
        }
        None => None,
    };
    let result = recording.run(source, &mut |e| match e {
        Event::Step {
            episode,
            record,
            viz,
        } => {
            if let Some(v) = live_view.as_mut() {
                v.log(episode, record, viz);
            }
        }
        Event::Frame(s) => {
            bar.set_position(s.frames as u64);
            bar.set_message(format!("ep {} ok {}", s.episodes_complete, s.successes));
        }
        Event::Episode {
            stats,
            index,
            written,
            success,
            reason,
        } => {
            let line = format!(
                "episode {index}: {} ({reason}){}; {} written so far",
                if success { "success" } else { "failure" },
                if written { ", written" } else { "" },
                stats.written
            );
            if live {
                eprintln!("{line}");
            } else {
                bar.println(line);
            }
        }
        Event::Notice(n) => bar.println(format!("note: {n}")),
    });
    bar.finish_and_clear();
    if let Some(e) = live_view.as_ref().and_then(|v| v.error()) {
        eprintln!("note: the live view failed ({e}); the recording itself is unaffected");
    }
    let stats = result?;
    println!("{}", stats.summary(&what, &o.out));
    if o.json {
        println!("{}", serde_json::to_string(&stats)?);
    }
    Ok(stats)
}

pub fn record(a: RecordArgs) -> anyhow::Result<()> {
    let o = &a.session;
    let rule = o.retarget.handedness;
    let mut source: Box<dyn HandSource> = if let Some(v) = &a.video {
        Box::new(VideoSource::file(v, &tracker_config(o), rule)?)
    } else if let Some(l) = &a.lmc_log {
        Box::new(Replay::lmc_log(l, HandChoice::PreferRight)?)
    } else if let Some(k) = &a.keypoints {
        Box::new(Replay::keypoints(k, rule)?)
    } else if let Some(spec) = &a.source {
        Box::new(operator_source(spec, &a.operator, o)?)
    } else {
        bail!(
            "record needs one input: --video FILE, --lmc-log FILE, --keypoints FILE or --source \
             operator:POLICY"
        );
    };
    with_tee(source.as_mut(), o, false, None)
}

/// Runs the session, through a keypoint-log tee when asked.
pub(super) fn with_tee(
    source: &mut dyn HandSource,
    o: &SessionOptions,
    live: bool,
    view: Option<&dexlfd_viewer::RecordingStream>,
) -> anyhow::Result<()> {
    match &o.save_keypoints {
        Some(path) => {
            let mut tee = Tee::new(source, path)?;
            let r = run_session(&mut tee, o, live, view);
            let n = tee.finish()?;
            eprintln!("{n} frames -> {}", path.display());
            r.map(|_| ())
        }
        None => run_session(source, o, live, view).map(|_| ()),
    }
}
