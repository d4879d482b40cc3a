//! `dexlfd hand-video` (the synthetic hand video fixture) and `dexlfd lmc` (Leap Motion frame
//! logs: serve one as the service would, or make one of the synthetic motion). The fixtures
//! are made by `dexlfd_teleop::synthetic`.

use std::path::PathBuf;

use clap::{Args, Subcommand};
use dexlfd_teleop::lmc::{read_lmc_log_lines, ReplayConfig, ReplayServer};
use dexlfd_teleop::synthetic::{write_hand_video, write_lmc_log};
use dexlfd_teleop::tracking::RenderConfig;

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
    let written = write_hand_video(&a.out, a.seconds, &cfg)?;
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
