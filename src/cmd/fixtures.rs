//! `dexlfd hand-video` (the synthetic hand video fixture) and `dexlfd lmc` (Leap Motion frame
//! logs: serve one as the service would, or make one of the synthetic motion). The fixtures
//! are made by `dexlfd_teleop::synthetic`.

use std::path::PathBuf;

use clap::{Args, Subcommand};
use dexlfd_teleop::lmc::{read_lmc_log_lines, ReplayConfig, ReplayServer};
use dexlfd_teleop::synthetic::{write_hand_video_variant, write_lmc_log};
use dexlfd_teleop::tracking::{RenderConfig, VideoVariant};

use super::progress;

#[derive(Debug, Args)]
pub struct HandVideoArgs {
    /// Output video (.mp4); the ground truth goes next to it as NAME.truth.json.
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long, default_value_t = 5.0)]
    pub seconds: f64,
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// Flip the video left to right: a left hand (to check what `record` says of one).
    #[arg(long)]
    pub mirror: bool,
    /// Store the frames turned back by 90, 180 or 270 degrees with the MP4 orientation flag
    /// that turns them upright, as a phone does.
    #[arg(long, default_value_t = 0, value_parser = rotation_flag)]
    pub rotation_flag: u32,
}

fn rotation_flag(s: &str) -> Result<u32, String> {
    match s.parse::<u32>() {
        Ok(d @ (0 | 90 | 180 | 270)) => Ok(d),
        _ => Err(format!(
            "{s}: the orientation flag is 0, 90, 180 or 270 degrees"
        )),
    }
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

pub fn hand_video(a: HandVideoArgs) -> anyhow::Result<()> {
    let bar = progress(1, "rendering");
    let cfg = RenderConfig {
        fps: a.fps,
        ..RenderConfig::default()
    };
    let variant = VideoVariant {
        mirrored: a.mirror,
        rotation_flag_deg: a.rotation_flag,
    };
    let written = write_hand_video_variant(&a.out, a.seconds, &cfg, variant)?;
    bar.finish_and_clear();
    println!(
        "{} frames ({:.1} s at {} fps, {}x{}) -> {}; ground truth -> {}",
        written.frames,
        a.seconds,
        a.fps,
        cfg.width,
        cfg.height,
        a.out.display(),
        written.truth.display()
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
            let written = write_lmc_log(&out, seconds, fps)?;
            println!(
                "{} frames -> {}; ground truth -> {}",
                written.frames,
                out.display(),
                written.truth.display()
            );
            Ok(())
        }
    }
}
