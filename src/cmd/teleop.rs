//! `dexlfd teleop`: a live hand (the Leap Motion service, or a webcam through MediaPipe) ->
//! demo dataset, optionally shown live in rerun; with `--console`, the operator console in a
//! browser (its camera or any source, the target, HUD and keys: `dexlfd_teleop::console`). It
//! shares its options and output with `dexlfd record` (`super::session`).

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
    pub(super) view: bool,
    /// Stream the live view to a running viewer at this gRPC URL instead
    /// (e.g. rerun+http://127.0.0.1:9876/proxy).
    #[arg(long, group = "live_view")]
    pub(super) view_connect: Option<String>,
    /// Write the live view to a recording file (.rrd) instead.
    #[arg(long, group = "live_view")]
    pub(super) view_save: Option<PathBuf>,
    /// The address the console and the viewers started here listen on (default: this machine
    /// only).
    #[arg(long, default_value = super::view::DEFAULT_BIND)]
    pub(super) bind: String,
    /// lmc (the Leap Motion service on 127.0.0.1:6437), lmc:ws://HOST:PORT/v6.json,
    /// webcam:N, or (with --console, its default) browser: the console page's camera.
    #[arg(long)]
    pub(super) source: Option<String>,
    /// Serve the operator console: a page with the scene, the target, the episode's state and
    /// keys (space: start, d: discard, r: reset, q: finish). Episodes are goal-directed and
    /// start on the space key.
    #[arg(long, group = "live_view")]
    pub(super) console: bool,
    /// The console's port (0: any free one; the address is printed).
    #[arg(long, default_value_t = 8700)]
    pub(super) console_port: u16,
    /// Seconds from the space key to the episode's start.
    #[arg(long, default_value_t = 3.0)]
    pub(super) countdown: f64,
    /// The console without its embedded rerun web viewer.
    #[arg(long)]
    pub(super) no_viewer: bool,
    /// Also write the Leap Motion frames as received to this frame log.
    #[arg(long)]
    pub(super) save_lmc: Option<PathBuf>,
    #[command(flatten)]
    pub(super) session: SessionOptions,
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

/// The source `--source` names (`browser` is the console's own camera, handled by
/// [`console`]).
pub(super) fn named_source(name: &str, a: &TeleopArgs) -> anyhow::Result<Box<dyn HandSource>> {
    let o = &a.session;
    if let Some(rest) = name.strip_prefix("webcam:") {
        let index: u32 = rest
            .parse()
            .with_context(|| format!("--source {name}: expected webcam:N"))?;
        return Ok(Box::new(VideoSource::camera(
            index,
            &tracker_config(o),
            o.retarget.handedness,
        )?));
    }
    if name == "lmc" || name.starts_with("lmc:") {
        let url = name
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
        return Ok(Box::new(s));
    }
    bail!("--source {name}: expected lmc, lmc:ws://HOST:PORT/v6.json, webcam:N or (with --console) browser");
}

pub fn teleop(a: TeleopArgs) -> anyhow::Result<()> {
    if a.console {
        return super::teleop_console::console(a);
    }
    let name = a.source.clone().unwrap_or_else(|| "lmc".into());
    if name == "browser" {
        bail!("--source browser is the console's camera: add --console");
    }
    let mut source = named_source(&name, &a)?;
    let view = live_view(&a)?;
    let r = with_tee(source.as_mut(), &a.session, true, view.as_ref());
    if let Some(rec) = view {
        let _ = rec.flush();
    }
    r
}
