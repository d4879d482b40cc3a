//! One session of `dexlfd record` or `dexlfd teleop` run into a dataset, with a progress bar
//! and a summary (their options: `super::session_options`).

use dexlfd_teleop::recording::Recording;
use dexlfd_teleop::session::{Event, SessionStats};
use dexlfd_teleop::source::{HandSource, Tee};
use dexlfd_viewer::LiveView;

use super::progress;
use super::session_options::{recording_settings, SessionOptions};

/// Runs one session of `source` into the dataset `o.out`, with a progress bar (`live`:
/// status lines instead) and a summary.
pub(super) fn run_session(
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
