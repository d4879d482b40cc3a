//! `dexlfd teleop --console`: the operator console (`dexlfd_teleop::console`) over the page's
//! camera or a named source, with the embedded rerun web viewer.

use anyhow::{bail, Context as _};

use super::session::with_tee;
use super::session_options::tracker_config;
use super::teleop::{named_source, TeleopArgs};

/// A free port on `bind`.
fn free_port(bind: &str) -> anyhow::Result<u16> {
    Ok(std::net::TcpListener::bind((bind, 0))?.local_addr()?.port())
}

/// The rerun web viewer the console embeds, killed with it.
struct WebViewer(std::process::Child);

impl Drop for WebViewer {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// `--console`: the operator console over the browser's camera or a named source.
pub(super) fn console(mut a: TeleopArgs) -> anyhow::Result<()> {
    use dexlfd_teleop::console::{browser_frames, ConsoleConfig, ConsoleSource, Frames};
    use dexlfd_teleop::session::Boundaries;
    if a.session.hindsight_goals {
        bail!("--console records goal-directed episodes (the operator aims at the task's target): drop --hindsight-goals");
    }
    a.session.boundaries = Boundaries::Markers;
    // A taken port is said before MediaPipe and the viewer start.
    if a.console_port != 0 {
        std::net::TcpListener::bind((a.bind.as_str(), a.console_port)).with_context(|| {
            format!(
                "the operator console cannot listen on {}:{} (--console-port to choose another, 0: any free one)",
                a.bind, a.console_port
            )
        })?;
    }
    let name = a.source.clone().unwrap_or_else(|| "browser".into());
    let frames = if name == "browser" {
        browser_frames(&tracker_config(&a.session), a.session.retarget.handedness)?
    } else {
        Frames::Source(named_source(&name, &a)?)
    };
    // The embedded viewer: rerun's web viewer and its gRPC proxy, which the live view feeds.
    let (viewer, view) = if a.no_viewer {
        (None, None)
    } else {
        let (web, grpc) = (free_port(&a.bind)?, free_port(&a.bind)?);
        let child = super::view::rerun_command(&a.bind)?
            .args(["--serve-web", "--port", &grpc.to_string()])
            .args(["--web-viewer-port", &web.to_string()])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .context("starting the rerun web viewer")?;
        let guard = WebViewer(child);
        std::thread::sleep(std::time::Duration::from_millis(1500));
        let rec = dexlfd_viewer::RecordingStream::new(
            dexlfd_viewer::APP_ID,
            dexlfd_viewer::Sink::Connect(Some(format!("rerun+http://{}:{grpc}/proxy", a.bind))),
            false,
        )?;
        (Some((guard, web, grpc)), Some(rec))
    };
    let mut source = ConsoleSource::start(
        frames,
        ConsoleConfig {
            bind: a.bind.clone(),
            port: a.console_port,
            countdown_secs: a.countdown,
            episodes: a.session.episodes,
            task: a.session.task.clone(),
            viewer: viewer.as_ref().map(|(_, web, grpc)| (*web, *grpc)),
        },
    )?;
    eprintln!(
        "operator console: {} (space: start, d: discard, r: reset, q: finish)",
        source.url()
    );
    let r = with_tee(&mut source, &a.session, true, view.as_ref());
    if let Some(rec) = view {
        let _ = rec.flush();
    }
    let lat = source.latency();
    let line = |p: &dexlfd_teleop::console::Percentiles| {
        format!("p50 {:.1} ms, p95 {:.1} ms ({} frames)", p.p50, p.p95, p.n)
    };
    println!(
        "console latency: frame -> tracked {}; tracked -> stepped {}; whole loop (page) {}",
        line(&lat.tracked),
        line(&lat.stepped),
        line(&lat.whole_loop)
    );
    if a.session.json {
        println!("{}", serde_json::json!({ "console_latency": lat }));
    }
    drop(source);
    drop(viewer);
    r
}
