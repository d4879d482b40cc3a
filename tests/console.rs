//! The operator console in a real browser: `dexlfd teleop --console` served on loopback,
//! opened by headless Chromium (Debian's package) whose camera is a .y4m made from the shared
//! hand video; episodes started, discarded and ended with the keys; the dataset, the
//! keypoints against the offline `record` of the same frames, a screenshot and the socket
//! checked.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use common::{dexlfd_in, ok};
use dexlfd_datasets::DatasetReader;
use dexlfd_teleop::console::browser::{chromium_binary, Browser, BrowserOptions, ConsoleProcess};
use dexlfd_teleop::keypoints::{read_log, read_npz, HandFrame, HandednessRule};

/// Writes the first `frames` frames of `video` at 640 x 360 as a y4m (the project's own
/// `hand_video.write_y4m`, in the venv's Python).
fn write_y4m(root: &Path, video: &Path, out: &Path, frames: usize) {
    let code = "import sys; sys.path.insert(0, sys.argv[1])\n\
                import common; sys.modules['dexlfd_common'] = common\n\
                from hand_video import write_y4m\n\
                n, fps = write_y4m(sys.argv[2], sys.argv[3], 640, 360, int(sys.argv[4]))\n\
                assert n > 0, 'no frames'";
    let st = Command::new(root.join(".venv/bin/python"))
        .arg("-c")
        .arg(code)
        .arg(root.join("python/dexlfd_py"))
        .arg(video)
        .arg(out)
        .arg(frames.to_string())
        .status()
        .unwrap();
    assert!(st.success());
}

/// The nearest offline frame's mean keypoint distance (m) for each console frame with a hand.
fn nearest_distances(console: &[HandFrame], offline: &[HandFrame]) -> Vec<f64> {
    let off: Vec<_> = offline.iter().filter_map(|f| f.hand.as_ref()).collect();
    console
        .iter()
        .filter_map(|f| f.hand.as_ref())
        .map(|h| {
            off.iter()
                .map(|o| {
                    h.points
                        .iter()
                        .zip(o.points.iter())
                        .map(|(a, b)| (a - b).norm())
                        .sum::<f64>()
                        / h.points.len() as f64
                })
                .fold(f64::INFINITY, f64::min)
        })
        .collect()
}

/// Waits for `cond` over the page's state `s` (fails with the page's state).
fn wait(b: &mut Browser, cond: &str) {
    b.wait_console(cond, Duration::from_secs(90)).unwrap();
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The shared hand video as a y4m in `d` (`None`: the shared data is not there).
fn camera_video(d: &Path, frames: usize) -> Option<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let video = root.join("../shared/data/human_hand_video.mp4");
    if !video.is_file() {
        eprintln!("skipped: {} not found", video.display());
        return None;
    }
    assert!(
        chromium_binary().is_some(),
        "no Chromium: `make test` installs Debian's chromium (make chromium)"
    );
    let y4m = d.join("hand.y4m");
    write_y4m(root, &video, &y4m, frames);
    Some(y4m)
}

/// A running `dexlfd teleop --console` in `d`.
struct Console(ConsoleProcess);

impl Console {
    /// Starts the console on any free port with `args` after the common ones.
    fn start(d: &Path, args: &[&str]) -> Console {
        let mut cmd = ConsoleProcess::command(Path::new(env!("CARGO_BIN_EXE_dexlfd")));
        cmd.args(["--task", "shadow-block-rotate-z", "--keep-failures"])
            .args(args)
            .current_dir(d)
            .env("DEXLFD_DATA_DIR", d);
        Console(ConsoleProcess::spawn(cmd, true).unwrap())
    }

    fn url(&self) -> &str {
        self.0.url()
    }

    /// Opens the page in headless Chromium with `y4m` as its camera; waits for tracked frames.
    fn open(&self, y4m: &Path, window: (u32, u32)) -> Browser {
        let mut b = Browser::launch(
            self.url(),
            &BrowserOptions {
                fake_video: Some(y4m.to_path_buf()),
                window,
            },
        )
        .unwrap();
        wait(&mut b, "s.acks > 10 && s.hud.tracking.includes('hand')");
        b
    }

    /// Waits for the session to end by itself; its stdout.
    fn finish(self) -> String {
        self.0.finish(Duration::from_secs(90)).unwrap()
    }
}

fn press(b: &mut Browser, key: &str) {
    b.press_on_page(key).unwrap();
}

#[test]
fn the_console_records_goal_directed_episodes_from_a_browser_camera() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let Some(y4m) = camera_video(d, 150) else {
        return;
    };
    // The offline recording of the same frames: the keypoints to compare with.
    let off_log = d.join("offline.jsonl");
    ok(dexlfd_in(
        d,
        &[
            "record",
            "--video",
            y4m.to_str().unwrap(),
            "--out",
            "offline",
            "--keep-failures",
            "--save-keypoints",
            off_log.to_str().unwrap(),
        ],
    ));

    // The console without its viewer (the next test shows it: software WebGL beside the
    // session on this machine's two cores slows the page's camera to a few frames a second):
    // 2 episodes to complete, failures kept (the video's hand does not aim at the target).
    let con_log = d.join("console.jsonl");
    let con = Console::start(
        d,
        &[
            "--episodes",
            "2",
            "--no-viewer",
            "--operator",
            "console-test",
            "--out",
            "console",
            "--save-keypoints",
            con_log.to_str().unwrap(),
        ],
    );
    assert!(con.url().starts_with("http://127.0.0.1:"), "{}", con.url());
    let port: u16 = con
        .url()
        .trim_end_matches('/')
        .rsplit(':')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    // Listening on loopback only: the one listening socket on the port is 127.0.0.1's.
    let listening = std::fs::read_to_string("/proc/net/tcp").unwrap();
    let ours: Vec<&str> = listening
        .lines()
        .filter(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            f.len() > 3 && f[1].ends_with(&format!(":{port:04X}")) && f[3] == "0A"
        })
        .collect();
    assert_eq!(ours.len(), 1, "{ours:?}");
    assert!(ours[0]
        .split_whitespace()
        .nth(1)
        .unwrap()
        .starts_with("0100007F:"));

    let mut b = con.open(&y4m, (1280, 720));
    assert_eq!(b.eval("window.consoleState.hud.phase").unwrap(), "waiting");
    // Episode 0: started with space, then discarded with d.
    press(&mut b, " ");
    wait(&mut b, "s.hud.phase === 'running'");
    wait(&mut b, "s.hud.step > 5");
    press(&mut b, "d");
    wait(&mut b, "s.hud.discarded === 1");
    assert_eq!(b.eval("window.consoleState.hud.kept").unwrap(), 0);
    // Episode 1: started, then reset with r (discarded, and counted down again: episode 2
    // starts by itself).
    press(&mut b, " ");
    wait(
        &mut b,
        "s.hud.phase === 'running' && s.hud.episode === 1 && s.hud.step > 5",
    );
    press(&mut b, "r");
    wait(&mut b, "s.hud.discarded === 2");
    wait(&mut b, "s.hud.phase === 'running' && s.hud.episode === 2");
    wait(&mut b, "s.hud.complete === 1");
    // Episode 3 runs to the horizon too.
    press(&mut b, " ");
    wait(&mut b, "s.hud.phase === 'running'");
    wait(&mut b, "s.hud.complete === 2");
    let stdout = con.finish();
    drop(b);
    assert!(stdout.contains("2 of them discarded"), "{stdout}");

    // The dataset: two valid goal-directed episodes from the browser camera.
    ok(dexlfd_in(d, &["dataset", "validate", "console"]));
    let ds = DatasetReader::open(&d.join("console")).unwrap();
    assert_eq!(ds.len(), 2);
    for e in 0..ds.len() {
        let ep = ds.episode(e).unwrap();
        assert_eq!(ep.meta.source_kind, "browser-camera");
        assert_eq!(ep.meta.operator, "console-test");
        assert!(!ep.meta.hindsight_goals);
        assert!(ep.steps.len() > 50, "{}", ep.steps.len());
    }

    // The console's keypoints are the offline record's of the same frames, within what
    // MediaPipe's own output changes between neighbouring frames (the p95 of the offline
    // run's frame-to-frame change): the console's frames are JPEG, and MediaPipe's video mode
    // carries state from the frame tracked before, which for the console is several video
    // frames back. The control: the same distance to frames the console never saw (the
    // video's last 150, from the shared MediaPipe output) must be beyond that tolerance.
    let off = read_log(&off_log).unwrap();
    let con = read_log(&con_log).unwrap();
    let mean_dist = |a: &HandFrame, b: &HandFrame| -> Option<f64> {
        let (a, b) = (a.hand.as_ref()?, b.hand.as_ref()?);
        Some(
            a.points
                .iter()
                .zip(b.points.iter())
                .map(|(p, q)| (p - q).norm())
                .sum::<f64>()
                / 21.0,
        )
    };
    let mut steps: Vec<f64> = off
        .windows(2)
        .filter_map(|w| mean_dist(&w[0], &w[1]))
        .collect();
    steps.sort_by(f64::total_cmp);
    let tolerance = steps[steps.len() * 95 / 100];
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let all = read_npz(
        &root.join("../shared/data/human_hand_video.mediapipe.npz"),
        HandednessRule::Flip,
    )
    .unwrap();
    let unseen = &all[all.len() - 150..];
    let near = nearest_distances(&con, &off);
    // Enough frames for a median (the page sends 3 to 11 a second here, by the load).
    assert!(
        near.len() >= 20,
        "{} console frames with a hand",
        near.len()
    );
    let near_median = median(near);
    let control = median(nearest_distances(&con, unseen));
    eprintln!(
        "console keypoints: median {:.2} mm from the nearest offline frame of the same frames, {:.2} mm from frames it never saw; tolerance (offline frame to frame, p95) {:.2} mm",
        1e3 * near_median,
        1e3 * control,
        1e3 * tolerance
    );
    assert!(control > tolerance, "the control does not discriminate");
    assert!(
        3.0 * near_median < control,
        "the console's keypoints are not clearly closer to the frames it was shown"
    );
    assert!(
        near_median <= tolerance,
        "median {near_median} m from the offline frames, tolerance {tolerance} m"
    );

    // The latency was measured over the whole loop.
    let lat_line = stdout
        .lines()
        .find(|l| l.contains("console_latency"))
        .unwrap();
    let lat: serde_json::Value = serde_json::from_str(lat_line).unwrap();
    assert!(lat["console_latency"]["whole_loop"]["n"].as_u64().unwrap() >= 20);
}

#[test]
fn the_console_page_shows_the_scene_and_the_hud() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let Some(y4m) = camera_video(d, 150) else {
        return;
    };
    let con = Console::start(d, &["--episodes", "2", "--out", "console"]);
    let mut b = con.open(&y4m, (1280, 720));
    assert!(b
        .eval("!!document.getElementById('viewer')")
        .unwrap()
        .as_bool()
        .unwrap());
    press(&mut b, " ");
    wait(&mut b, "s.hud.phase === 'running'");
    wait(&mut b, "s.hud.complete === 1");
    // Software WebGL keeps the viewer seconds behind the session: let it catch up, between
    // episodes, then finish the session early with q.
    std::thread::sleep(Duration::from_secs(6));
    let shot = d.join("console.png");
    b.screenshot(&shot).unwrap();
    let last = b
        .eval("document.getElementById('last').textContent")
        .unwrap();
    assert!(
        last.as_str().unwrap().contains("episode 0"),
        "the HUD's last episode: {last}"
    );
    press(&mut b, "q");
    let stdout = con.finish();
    drop(b);
    assert!(stdout.contains("1 written"), "{stdout}");
    if let Some(keep) = std::env::var_os("DEXLFD_CONSOLE_SCREENSHOT") {
        std::fs::copy(&shot, keep).unwrap();
    }
    // The screenshot: the hand drawn in the viewer's scene (its white and grey mesh: bright
    // pixels, which the empty scene's dark gradient and grid lines do not have) and the HUD's
    // text in the panel.
    let img = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&shot).unwrap()));
    let mut reader = img.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    let (w, h) = (info.width as usize, info.height as usize);
    let ch = info.color_type.samples();
    let px = |x: usize, y: usize| {
        let i = (y * w + x) * ch;
        (buf[i], buf[i + 1], buf[i + 2])
    };
    let scene_bright = (60..h - 40)
        .flat_map(|y| (0..w * 38 / 100).map(move |x| (x, y)))
        .filter(|&(x, y)| {
            let (r, g, b) = px(x, y);
            r > 170 && g > 170 && b > 170
        })
        .count();
    let mut panel = std::collections::HashSet::new();
    for y in (0..h).step_by(2) {
        for x in (w - 360..w).step_by(2) {
            let (r, g, b) = px(x, y);
            panel.insert((r >> 3, g >> 3, b >> 3));
        }
    }
    eprintln!(
        "screenshot: {scene_bright} bright pixels in the scene, {} colours in the panel",
        panel.len()
    );
    assert!(
        scene_bright > 300,
        "no hand in the viewer's scene ({scene_bright} bright pixels)"
    );
    assert!(
        panel.len() > 50,
        "the panel looks blank ({} colours)",
        panel.len()
    );
}

#[test]
fn the_console_steers_a_leap_motion_session() {
    use dexlfd_teleop::lmc::{read_lmc_log_lines, ReplayConfig, ReplayServer};
    assert!(
        chromium_binary().is_some(),
        "no Chromium: `make test` installs Debian's chromium (make chromium)"
    );
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(dexlfd_in(
        d,
        &["lmc", "synth", "--out", "frames.jsonl", "--seconds", "20"],
    ));
    // The Leap Motion service: the frames on 127.0.0.1, looped.
    let server = ReplayServer::start(
        read_lmc_log_lines(&d.join("frames.jsonl")).unwrap(),
        0,
        ReplayConfig {
            fps: 60.0,
            looped: true,
            ..Default::default()
        },
    )
    .unwrap();
    let source = format!("lmc:{}", server.url());
    let con = Console::start(
        d,
        &[
            "--source",
            &source,
            "--task-config",
            r#"{"horizon": 30}"#,
            "--episodes",
            "1",
            "--no-viewer",
            "--out",
            "lmc",
        ],
    );
    // No camera: the page only shows and steers.
    let mut b = Browser::launch(con.url(), &BrowserOptions::default()).unwrap();
    wait(
        &mut b,
        "s.hud.connected && s.hud.tracking === 'right hand' && s.camera === 'off'",
    );
    press(&mut b, " ");
    wait(&mut b, "s.hud.phase === 'running'");
    wait(&mut b, "s.hud.complete === 1");
    con.finish();
    drop(b);
    let ds = DatasetReader::open(&d.join("lmc")).unwrap();
    assert_eq!(ds.len(), 1);
    let ep = ds.episode(0).unwrap();
    assert_eq!(ep.meta.source_kind, "lmc");
    assert!(
        ep.meta.source_path.starts_with("console:lmc:"),
        "{}",
        ep.meta.source_path
    );
    assert_eq!(ep.steps.len(), 31);
}

#[test]
fn bad_console_settings_get_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A taken port is said before anything starts.
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = taken.local_addr().unwrap().port().to_string();
    let o = dexlfd_in(
        d,
        &["teleop", "--console", "--console-port", &port, "--out", "x"],
    );
    common::fails_with(o, "cannot listen on 127.0.0.1");
    common::fails_with(
        dexlfd_in(d, &["teleop", "--source", "browser", "--out", "x"]),
        "add --console",
    );
    common::fails_with(
        dexlfd_in(
            d,
            &["teleop", "--console", "--hindsight-goals", "--out", "x"],
        ),
        "goal-directed",
    );
    assert!(!d.join("x").exists(), "nothing was written");
}
