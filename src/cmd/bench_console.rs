//! `dexlfd bench console`: the operator console's loop in headless Chromium with a video as
//! its camera, beside the offline `record` of the same frames, in one run.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use anyhow::{bail, Context as _};
use dexlfd_teleop::console::browser::{Browser, BrowserOptions, ConsoleProcess};
use dexlfd_teleop::tracking::write_y4m;
use serde_json::Value;

/// The last line of `stdout` that parses as a JSON object with `key`.
fn json_line(stdout: &str, key: &str) -> Option<Value> {
    stdout
        .lines()
        .rev()
        .filter_map(|l| serde_json::from_str::<Value>(l).ok())
        .find(|v| v.get(key).is_some())
}

pub fn run(
    video: &Path,
    frames: usize,
    episodes: usize,
    viewer: bool,
    json: bool,
) -> anyhow::Result<()> {
    if !video.is_file() {
        bail!(
            "{} not found (run from the project root with ../shared beside it, or pass --video)",
            video.display()
        );
    }
    let exe = std::env::current_exe()?;
    let dir = tempfile::tempdir()?;
    let d = dir.path();
    let y4m = d.join("camera.y4m");
    let (n, _fps) = write_y4m(video, &y4m, 640, 360, frames)?;

    // The offline record of the same frames: its cost per frame (MediaPipe, retargeting,
    // physics, the recording), the anchor of this run.
    let off = Command::new(&exe)
        .args(["record", "--video"])
        .arg(&y4m)
        .args(["--out", "offline", "--keep-failures", "--json"])
        .current_dir(d)
        .stderr(Stdio::null())
        .output()?;
    if !off.status.success() {
        bail!("the offline record failed");
    }
    let stats = json_line(&String::from_utf8_lossy(&off.stdout), "timing")
        .context("the offline record's statistics")?;
    let off_frames = stats["frames"].as_f64().unwrap_or(0.0).max(1.0);
    let offline_ms = 1e3 * stats["timing"]["total"].as_f64().unwrap_or(0.0) / off_frames;
    let offline_tracker_ms = 1e3 * stats["timing"]["tracker"].as_f64().unwrap_or(0.0) / off_frames;

    // The console: the page's camera plays the same frames, looped.
    let mut cmd = ConsoleProcess::command(&exe);
    cmd.args(["--keep-failures", "--out", "console"])
        .args(["--episodes", &episodes.to_string()])
        .args(if viewer { None } else { Some("--no-viewer") })
        .current_dir(d);
    let console = ConsoleProcess::spawn(cmd, false)?;
    let url = console.url().to_string();
    let long = Duration::from_secs(120);
    let mut b = Browser::launch(
        &url,
        &BrowserOptions {
            fake_video: Some(y4m.clone()),
            ..BrowserOptions::default()
        },
    )?;
    b.wait_console("s.acks > 10", long)?;
    let t0 = std::time::Instant::now();
    for k in 1..=episodes {
        b.press_on_page(" ")?;
        b.wait_console("s.hud.phase === 'running'", long)?;
        b.wait_console(&format!("s.hud.complete === {k}"), long)?;
    }
    let secs = t0.elapsed().as_secs_f64();
    let acks = b.eval("window.consoleState.acks")?.as_f64().unwrap_or(0.0);
    let stdout = console.finish(long)?;
    drop(b);
    let lat = json_line(&stdout, "console_latency").context("the console's latency line")?
        ["console_latency"]
        .clone();
    let row = serde_json::json!({
        "frames": n,
        "viewer": viewer,
        "offline_ms_per_frame": offline_ms,
        "offline_tracker_ms_per_frame": offline_tracker_ms,
        "control_step_ms": 40.0,
        "console_frames": acks,
        "console_frames_per_sec": acks / secs.max(1e-9),
        "latency": lat,
    });
    if json {
        println!("{}", serde_json::to_string_pretty(&row)?);
        return Ok(());
    }
    let p = |part: &str| {
        format!(
            "p50 {:.1} ms, p95 {:.1} ms",
            lat[part]["p50"].as_f64().unwrap_or(f64::NAN),
            lat[part]["p95"].as_f64().unwrap_or(f64::NAN)
        )
    };
    println!(
        "offline record of the same {n} frames: {offline_ms:.1} ms/frame (MediaPipe + decode {offline_tracker_ms:.1})"
    );
    println!(
        "console{}: {acks:.0} frames in {secs:.1} s ({:.1}/s); frame -> tracked {}; tracked -> stepped {}; whole loop {}",
        if viewer { " with the viewer" } else { "" },
        acks / secs.max(1e-9),
        p("tracked"),
        p("stepped"),
        p("whole_loop")
    );
    println!("target: tracked -> stepped within one control step (40 ms at 25 Hz)");
    Ok(())
}
