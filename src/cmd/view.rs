//! `dexlfd view`: an episode, a dataset or a run as a rerun recording — saved, opened in the
//! rerun viewer, served to a browser, or screenshotted headless.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use anyhow::{bail, Context as _};
use clap::Args;
use dexlfd_python::paths::find_venv;

#[derive(Debug, Args)]
pub struct ViewArgs {
    /// An episode (.mcap), a dataset directory or a run directory.
    path: PathBuf,
    /// Write the recording (.rrd) and exit; works without a display.
    #[arg(long, group = "mode")]
    save: Option<PathBuf>,
    /// Open it in the rerun viewer (the one in the project's .venv).
    #[arg(long, group = "mode")]
    spawn: bool,
    /// Serve it to a browser (rerun's web viewer) until Ctrl-C.
    #[arg(long, group = "mode")]
    web: bool,
    /// A dataset's episode to show (default: the first).
    #[arg(long)]
    episode: Option<usize>,
    /// Also take a screenshot of the native viewer, headless (PNG), of the saved recording.
    #[arg(long)]
    screenshot: Option<PathBuf>,
    /// Screenshot size, logical points.
    #[arg(long, default_value = "1280x720")]
    window_size: String,
    /// The address every viewer started here listens on (its web server and the gRPC port
    /// that accepts recordings). The default keeps them to this machine; 0.0.0.0 opens them
    /// to every network it is on.
    #[arg(long, default_value = DEFAULT_BIND)]
    bind: String,
}

/// Where the viewers dexlfd starts listen unless told otherwise: this machine only (rerun's
/// own default, 0.0.0.0, would accept connections and incoming recordings from any network).
pub const DEFAULT_BIND: &str = "127.0.0.1";

/// The rerun viewer of the project's virtual environment, listening on `bind`.
pub fn rerun_command(bind: &str) -> anyhow::Result<Command> {
    let mut c = Command::new(rerun_binary()?);
    c.args(["--bind", bind]);
    Ok(c)
}

/// The rerun viewer binary of the project's virtual environment.
pub fn rerun_binary() -> anyhow::Result<PathBuf> {
    let venv = find_venv()?;
    let bin = venv.join("bin").join("rerun");
    if !bin.is_file() {
        bail!(
            "the rerun viewer is not installed in {} (rerun-sdk 0.36.3); run `make setup`",
            venv.display()
        );
    }
    Ok(bin)
}

/// Screenshots `rrd` with the native viewer, headless (software Vulkan: Mesa lavapipe).
pub fn screenshot(rrd: &Path, png: &Path, window_size: &str, bind: &str) -> anyhow::Result<()> {
    let bin = rerun_binary()?;
    let _ = std::fs::remove_file(png);
    let mut child = rerun_command(bind)?
        .args([
            "--headless",
            "--port",
            "0",
            "--window-size",
            window_size,
            "--screenshot-to",
        ])
        .arg(png)
        .arg(rrd)
        // The viewer's notifications (the software rasteriser, the gRPC address, the file
        // being loaded) are toasts over the panels; errors still reach stderr.
        .env("RUST_LOG", "error")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .with_context(|| format!("starting {}", bin.display()))?;
    let deadline = std::time::Instant::now() + Duration::from_secs(120);
    loop {
        if let Some(status) = child.try_wait()? {
            let mut err = String::new();
            if let Some(mut e) = child.stderr.take() {
                use std::io::Read;
                let _ = e.read_to_string(&mut err);
            }
            if !status.success() || !png.is_file() {
                bail!(
                    "the headless rerun viewer did not write {} ({status}); it needs a Vulkan driver (Debian: mesa-vulkan-drivers, which `make setup` installs):\n{}",
                    png.display(),
                    err.lines().rev().take(8).collect::<Vec<_>>().into_iter().rev().collect::<Vec<_>>().join("\n")
                );
            }
            return Ok(());
        }
        if std::time::Instant::now() > deadline {
            let _ = child.kill();
            bail!("the headless rerun viewer did not finish its screenshot in 120 s");
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

pub fn run(a: ViewArgs) -> anyhow::Result<()> {
    let display =
        std::env::var_os("DISPLAY").is_some() || std::env::var_os("WAYLAND_DISPLAY").is_some();
    let spawn = a.spawn || (a.save.is_none() && !a.web && a.screenshot.is_none() && display);
    let out = match &a.save {
        Some(p) => p.clone(),
        None if spawn || a.web => {
            std::env::temp_dir().join(format!("dexlfd-view-{}.rrd", std::process::id()))
        }
        None => PathBuf::from(format!(
            "{}.rrd",
            a.path
                .file_stem()
                .unwrap_or_default()
                .to_string_lossy()
                .trim_end_matches('/')
        )),
    };
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let s = dexlfd_viewer::save_rrd(&a.path, &out, a.episode)?;
    let what = if s.curves > 0 && s.episodes > 0 {
        format!(
            "{} learning curves and evaluation episode 0 of {} ({} steps)",
            s.curves, s.episodes, s.steps
        )
    } else if s.curves > 0 {
        format!("{} learning curves", s.curves)
    } else {
        format!(
            "{} steps, {} scene links{}",
            s.steps,
            s.links,
            if s.episodes > 1 {
                format!(" (episode {} of {})", a.episode.unwrap_or(0), s.episodes)
            } else {
                String::new()
            }
        )
    };
    if let Some(n) = &s.note {
        println!("note: {n}");
    }
    if let Some(png) = &a.screenshot {
        screenshot(&out, png, &a.window_size, &a.bind)?;
        println!("screenshot -> {}", png.display());
    }
    if spawn {
        rerun_command(&a.bind)?
            .arg(&out)
            .spawn()
            .context("starting the rerun viewer")?;
        println!("{}: {what}; opened in the rerun viewer", a.path.display());
    } else if a.web {
        println!(
            "{}: {what}; serving the web viewer on {} (Ctrl-C stops)",
            a.path.display(),
            a.bind
        );
        let status = rerun_command(&a.bind)?
            .arg("--serve-web")
            .arg(&out)
            .status()?;
        if !status.success() {
            bail!("rerun --serve-web exited with {status}");
        }
    } else {
        println!(
            "{}: {what} -> {} (open with `rerun {}`)",
            a.path.display(),
            out.display(),
            out.display()
        );
    }
    Ok(())
}
