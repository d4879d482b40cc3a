//! `dexlfd teleop`: a live hand (the Leap Motion service, or a webcam through MediaPipe) ->
//! demo dataset, optionally shown live in rerun. It shares its options and output with
//! `dexlfd record` (`super::session`).

use std::path::PathBuf;

use anyhow::{bail, Context as _};
use clap::Args;
use dexlfd_teleop::lmc::{HandChoice, Reconnect};
use dexlfd_teleop::source::{HandSource, LmcSource, VideoSource};

use super::session::with_tee;
use super::session_options::{tracker_config, SessionOptions};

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

/// The live view's recording stream: a spawned viewer, a running one, or a file.
fn live_view(a: &TeleopArgs) -> anyhow::Result<Option<dexlfd_viewer::RecordingStream>> {
    use dexlfd_viewer::{RecordingStream, Sink, APP_ID};
    if let Some(path) = &a.view_save {
        return Ok(Some(RecordingStream::new(
            APP_ID,
            Sink::File(path.clone()),
            false,
        )?));
    }
    if let Some(url) = &a.view_connect {
        return Ok(Some(RecordingStream::new(
            APP_ID,
            Sink::Connect(Some(url.clone())),
            false,
        )?));
    }
    if a.view {
        super::view::rerun_command(&a.bind)?
            .spawn()
            .context("starting the rerun viewer")?;
        // Give the viewer a moment to listen; the stream buffers until it connects.
        std::thread::sleep(std::time::Duration::from_secs(2));
        return Ok(Some(RecordingStream::new(
            APP_ID,
            Sink::Connect(None),
            false,
        )?));
    }
    Ok(None)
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
        let _ = rec.flush();
    }
    r
}
