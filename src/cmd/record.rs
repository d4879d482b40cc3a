//! `dexlfd record` (a recorded hand -> demo dataset), `dexlfd teleop` (live),
//! `dexlfd hand-video` (the synthetic hand video fixture) and `dexlfd lmc` (Leap Motion
//! frame logs: serve one as the service would, or make one from the synthetic motion).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context as _};
use clap::{Args, Subcommand};
use dexlfd_retarget::{RetargetConfig, Retargeter};
use dexlfd_sim::robot::{shadow_model, ModelSource};

use dexlfd_sim::tracking::{render_hand_video, RenderConfig, TrackerConfig};
use dexlfd_teleop::lmc::{read_lmc_log_lines, HandChoice, Reconnect, ReplayConfig, ReplayServer};
use dexlfd_teleop::recording::{Recording, RecordingSettings};
use dexlfd_teleop::session::{Boundaries, Event, SessionConfig, SessionStats};
use dexlfd_teleop::source::{HandSource, LmcSource, Replay, Tee, VideoSource};
use dexlfd_teleop::synthetic::{hand_motion, human_keypoints, lmc_log_lines, truth_path};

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
    retarget: RetargetOptions,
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
    #[command(flatten)]
    session: SessionOptions,
}

#[derive(Debug, Args)]
pub struct TeleopArgs {
    /// Show the session live in the rerun viewer (started from the project's .venv).
    #[arg(long, group = "live_view")]
    view: bool,
    /// Stream the live view to a running viewer at this gRPC URL instead
    /// (e.g. rerun+http://127.0.0.1:9876/proxy).
    #[arg(long, group = "live_view")]
    view_connect: Option<String>,
    /// Write the live view to a recording file (.rrd) instead.
    #[arg(long, group = "live_view")]
    view_save: Option<PathBuf>,
    /// The address the viewer started by --view listens on (default: this machine only).
    #[arg(long, default_value = super::view::DEFAULT_BIND)]
    bind: String,
    /// lmc (the Leap Motion service on 127.0.0.1:6437), lmc:ws://HOST:PORT/v6.json, or
    /// webcam:N.
    #[arg(long, default_value = "lmc")]
    source: String,
    /// Also write the Leap Motion frames as received to this frame log.
    #[arg(long)]
    save_lmc: Option<PathBuf>,
    #[command(flatten)]
    session: SessionOptions,
}

#[derive(Debug, Args)]
pub struct HandVideoArgs {
    /// Output video (.mp4); the ground truth goes next to it as NAME.truth.json.
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long, default_value_t = 5.0)]
    pub seconds: f64,
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
}

#[derive(Debug, Args)]
pub struct LmcArgs {
    #[command(subcommand)]
    command: LmcCommand,
}

#[derive(Debug, Subcommand)]
enum LmcCommand {
    /// Serves a frame log over WebSocket on 127.0.0.1 as the Leap Motion service would
    /// (handshake, then frames at --fps).
    Serve {
        #[arg(long)]
        log: PathBuf,
        #[arg(long, default_value_t = 6437)]
        port: u16,
        #[arg(long, default_value_t = 30.0)]
        fps: f64,
        /// Start over at the end of the log.
        #[arg(long = "loop")]
        looped: bool,
    },
    /// Writes a frame log of the synthetic hand motion (the poses of `dexlfd hand-video`), and
    /// its ground truth as NAME.truth.json.
    Synth {
        #[arg(long)]
        out: PathBuf,
        #[arg(long, default_value_t = 5.0)]
        seconds: f64,
        #[arg(long, default_value_t = 30.0)]
        fps: f64,
    },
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
        },
        out: o.out.clone(),
    })
}

fn tracker_config(o: &SessionOptions) -> TrackerConfig {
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
    view: Option<&dexlfd_viewer::rerun::RecordingStream>,
) -> anyhow::Result<SessionStats> {
    let output = if live { Output::Live } else { Output::Bar };
    run_session_inner(source, o, output, view)
}

#[derive(Clone, Copy, PartialEq)]
enum Output {
    /// A progress bar and a summary.
    Bar,
    /// Status lines per episode and a summary.
    Live,
    /// Nothing.
    Quiet,
}

fn run_session_inner(
    source: &mut dyn HandSource,
    o: &SessionOptions,
    output: Output,
    view: Option<&dexlfd_viewer::rerun::RecordingStream>,
) -> anyhow::Result<SessionStats> {
    let live = output == Output::Live;
    let mut recording = Recording::open(recording_settings(o)?)?;
    let what = source.describe();
    let bar = progress(source.len_hint().unwrap_or(0) as u64, "frames");
    if output != Output::Bar {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    if live {
        eprintln!(
            "teleop: {what} -> {} (Ctrl-C stops; finished episodes are kept)",
            o.out.display()
        );
    }
    // The live view: the robot of the dataset, then every step as it is recorded, on a
    // `session_step` timeline that runs across episodes.
    let mut live_view = match view {
        Some(rec) => {
            dexlfd_viewer::episode_blueprint(false)
                .send(
                    rec,
                    dexlfd_viewer::rerun::blueprint::BlueprintActivation::default(),
                )
                .map_err(|e| anyhow::anyhow!("rerun: {e}"))?;
            let urdf = recording.dataset().episode_urdf()?;
            let urdf_path = o.out.join("robot").join("shadow_hand.urdf");
            let logger = dexlfd_viewer::StepLogger::new(
                rec,
                urdf.as_deref().map(|u| (u, urdf_path.as_path())),
                true,
                recording
                    .env_config()
                    .get("block_half_extent_m")
                    .and_then(|v| v.as_f64())
                    .unwrap_or(0.025),
            )?;
            Some((rec, logger, 0i64))
        }
        None => None,
    };
    let mut view_error: Option<String> = None;
    let result = recording.run(source, &mut |e| match e {
        Event::Step {
            episode,
            record,
            viz,
        } => {
            if let Some((rec, logger, n)) = live_view.as_mut() {
                rec.set_time_sequence("session_step", *n);
                rec.set_time_sequence("episode", episode as i64);
                *n += 1;
                if let Err(e) = logger.log_step(rec, record.step as usize, record, Some(viz)) {
                    view_error.get_or_insert(e.to_string());
                }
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
            match output {
                Output::Live => eprintln!("{line}"),
                Output::Bar => bar.println(line),
                Output::Quiet => {}
            }
        }
        Event::Notice(n) => bar.println(format!("note: {n}")),
    });
    bar.finish_and_clear();
    if let Some(e) = view_error {
        eprintln!("note: the live view failed ({e}); the recording itself is unaffected");
    }
    let stats = result?;
    if output == Output::Quiet {
        return Ok(stats);
    }
    let t = &stats.timing;
    println!(
        "{what}: {} frames ({:.1} s), hand in {:.1}%; {} episodes ({} complete, {} successful, {} tracking lost, {} block dropped, {} incomplete) -> {} written to {}",
        stats.frames,
        stats.source_secs,
        100.0 * stats.detection_rate(),
        stats.episodes_started,
        stats.episodes_complete,
        stats.successes,
        stats.tracking_lost,
        stats.block_dropped,
        stats.incomplete,
        stats.written,
        o.out.display()
    );
    println!(
        "{:.1} frames/s, {:.2}x real time; tracker {:.1} s, physics {:.1} s, retarget {:.2} s, recording {:.2} s of {:.1} s (loop overhead {:.1}%)",
        stats.frames as f64 / t.total.max(1e-9),
        stats.source_secs / t.total.max(1e-9),
        t.tracker,
        t.env,
        t.retarget,
        t.record,
        t.total,
        100.0 * t.overhead_fraction()
    );
    if let Some(s) = stats.calibrated_scale {
        println!("calibrated scale {s:.3}");
    }
    if o.json {
        println!("{}", serde_json::to_string(&stats)?);
    }
    Ok(stats)
}

/// `dexlfd record --video VIDEO --out OUT --hindsight-goals --calibrate 10` with the other
/// defaults and no output (for `dexlfd bench record`).
pub fn record_video_quietly(video: &Path, out: &Path) -> anyhow::Result<SessionStats> {
    let mut settings = RecordingSettings::new(out);
    settings.session.hindsight_goals = true;
    settings.session.calibrate_frames = Some(10);
    let mut source = VideoSource::file(
        video,
        &TrackerConfig::default(),
        dexlfd_teleop::keypoints::HandednessRule::Flip,
    )?;
    Ok(Recording::open(settings)?.run(&mut source, &mut |_| {})?)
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
    } else {
        bail!("record needs one input: --video FILE, --lmc-log FILE or --keypoints FILE");
    };
    with_tee(source.as_mut(), o, false, None)
}

/// Runs the session, through a keypoint-log tee when asked.
fn with_tee(
    source: &mut dyn HandSource,
    o: &SessionOptions,
    live: bool,
    view: Option<&dexlfd_viewer::rerun::RecordingStream>,
) -> anyhow::Result<()> {
    match &o.save_keypoints {
        Some(path) => {
            let mut tee = Tee::new(Borrowed(source), path)?;
            let r = run_session(&mut tee, o, live, view);
            let n = tee.finish()?;
            eprintln!("{n} frames -> {}", path.display());
            r.map(|_| ())
        }
        None => run_session(source, o, live, view).map(|_| ()),
    }
}

/// The live view's recording stream: a spawned viewer, a running one, or a file.
fn live_view(a: &TeleopArgs) -> anyhow::Result<Option<dexlfd_viewer::rerun::RecordingStream>> {
    let builder = dexlfd_viewer::rerun::RecordingStreamBuilder::new(dexlfd_viewer::APP_ID);
    let rerr = |e: dexlfd_viewer::rerun::RecordingStreamError| anyhow::anyhow!("rerun: {e}");
    if let Some(path) = &a.view_save {
        return Ok(Some(builder.save(path).map_err(rerr)?));
    }
    if let Some(url) = &a.view_connect {
        return Ok(Some(builder.connect_grpc_opts(url.as_str()).map_err(rerr)?));
    }
    if a.view {
        super::view::rerun_command(&a.bind)?
            .spawn()
            .context("starting the rerun viewer")?;
        // Give the viewer a moment to listen; the stream buffers until it connects.
        std::thread::sleep(std::time::Duration::from_secs(2));
        return Ok(Some(builder.connect_grpc().map_err(rerr)?));
    }
    Ok(None)
}

/// A borrowed source as a source (for [`Tee`]).
struct Borrowed<'a>(&'a mut dyn HandSource);

impl HandSource for Borrowed<'_> {
    fn next_item(
        &mut self,
    ) -> Result<Option<dexlfd_teleop::source::SourceItem>, dexlfd_teleop::source::SourceError> {
        self.0.next_item()
    }
    fn describe(&self) -> String {
        self.0.describe()
    }
    fn kind(&self) -> &'static str {
        self.0.kind()
    }
    fn path(&self) -> Option<&Path> {
        self.0.path()
    }
    fn fps(&self) -> Option<f64> {
        self.0.fps()
    }
    fn len_hint(&self) -> Option<usize> {
        self.0.len_hint()
    }
    fn tracker_ms(&self) -> f64 {
        self.0.tracker_ms()
    }
}

pub fn teleop(a: TeleopArgs) -> anyhow::Result<()> {
    let o = &a.session;
    let mut source: Box<dyn HandSource> = if let Some(rest) = a.source.strip_prefix("webcam:") {
        let index: u32 = rest
            .parse()
            .with_context(|| format!("--source {}: expected webcam:N", a.source))?;
        Box::new(VideoSource::camera(
            index,
            &tracker_config(o),
            o.retarget.handedness,
        )?)
    } else if a.source == "lmc" || a.source.starts_with("lmc:") {
        let url = a
            .source
            .strip_prefix("lmc:")
            .unwrap_or(dexlfd_teleop::lmc::DEFAULT_URL);
        let mut s = LmcSource::connect(url, HandChoice::PreferRight, Reconnect::default())?;
        eprintln!(
            "connected to the Leap Motion service at {url} ({})",
            s.client_mut().service_version
        );
        if let Some(p) = &a.save_lmc {
            s.client_mut().record_raw(p)?;
        }
        Box::new(s)
    } else {
        bail!(
            "--source {}: expected lmc, lmc:ws://HOST:PORT/v6.json or webcam:N",
            a.source
        );
    };
    let view = live_view(&a)?;
    let r = with_tee(source.as_mut(), o, true, view.as_ref());
    if let Some(rec) = view {
        let _ = rec.flush_blocking();
    }
    r
}

pub fn hand_video(a: HandVideoArgs) -> anyhow::Result<()> {
    if a.seconds <= 0.0 || a.fps <= 0.0 {
        bail!("--seconds and --fps must be positive");
    }
    let hand = shadow_model(&ModelSource::default())?;
    let kin = dexlfd_retarget::Kinematics::new(&hand.model);
    let coupling = dexlfd_retarget::Coupling::new(&hand.model);
    let motion = hand_motion(&kin, &coupling, a.seconds, a.fps);
    if let Some(dir) = a.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let bar = progress(1, "rendering");
    let cfg = RenderConfig {
        fps: a.fps,
        ..RenderConfig::default()
    };
    let n = render_hand_video(
        &hand.urdf,
        &motion.joint_names,
        &motion.joints,
        &a.out,
        &cfg,
    )?;
    bar.finish_and_clear();
    let truth = truth_path(&a.out);
    motion
        .write(&truth)
        .with_context(|| format!("writing {}", truth.display()))?;
    println!(
        "{n} frames ({:.1} s at {} fps, {}x{}) -> {}; ground truth -> {}",
        a.seconds,
        a.fps,
        cfg.width,
        cfg.height,
        a.out.display(),
        truth.display()
    );
    Ok(())
}

pub fn lmc(a: LmcArgs) -> anyhow::Result<()> {
    match a.command {
        LmcCommand::Serve {
            log,
            port,
            fps,
            looped,
        } => {
            let frames = read_lmc_log_lines(&log)?;
            let n = frames.len();
            let server = ReplayServer::start(
                frames,
                port,
                ReplayConfig {
                    fps,
                    looped,
                    ..ReplayConfig::default()
                },
            )?;
            eprintln!(
                "serving {n} frames of {} at {}",
                log.display(),
                server.url()
            );
            server.wait();
            Ok(())
        }
        LmcCommand::Synth { out, seconds, fps } => {
            let hand = shadow_model(&ModelSource::default())?;
            let kin = dexlfd_retarget::Kinematics::new(&hand.model);
            let coupling = dexlfd_retarget::Coupling::new(&hand.model);
            let motion = hand_motion(&kin, &coupling, seconds, fps);
            let mut rt = Retargeter::new(&hand.model, RetargetConfig::default())?;
            let scale = rt.config().scale;
            let hands: Vec<_> = human_keypoints(&mut rt, &motion, scale)
                .into_iter()
                .map(Some)
                .collect();
            let lines = lmc_log_lines(&hands, fps);
            std::fs::write(&out, lines.join("\n") + "\n")
                .with_context(|| format!("writing {}", out.display()))?;
            motion.write(&truth_path(&out))?;
            println!("{} frames -> {}", lines.len(), out.display());
            Ok(())
        }
    }
}
