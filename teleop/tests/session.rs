//! The teleop loop on recorded frames (no camera, no MediaPipe): episode boundaries, the
//! tracking-loss policy, invalid keypoints, hindsight goals and reproducible seeds; and the
//! Leap Motion client against the local replay server (reconnects).

use std::path::Path;

use dexlfd_datasets::DatasetReader;
use dexlfd_retarget::filter::FilterConfig;
use dexlfd_retarget::retargeter::InvalidFramePolicy;
use dexlfd_retarget::{HandKeypoints, RetargetConfig, Retargeter};
use dexlfd_robot::{Coupling, Kinematics};
use dexlfd_sim::robot::{shadow_model, ModelSource};
use dexlfd_sim::shadow::{RotateVariant, ShadowConfig, ShadowEnv, ShadowTask};
use dexlfd_teleop::keypoints::HandFrame;
use dexlfd_teleop::lmc::{HandChoice, LmcClient, LmcEvent, Reconnect, ReplayConfig, ReplayServer};
use dexlfd_teleop::pipeline::RetargetPipeline;
use dexlfd_teleop::session::{open_dataset, Boundaries, Session, SessionConfig, SessionStats};
use dexlfd_teleop::source::{Replay, SourceItem};
use dexlfd_teleop::synthetic::{hand_motion, human_keypoints, lmc_log_lines};

const HORIZON: usize = 20;

/// The fixture motion as exact human keypoints at 30 fps.
fn hands(seconds: f64) -> (Vec<f64>, Vec<HandKeypoints>) {
    let hand = shadow_model(&ModelSource::default()).unwrap();
    let kin = Kinematics::new(&hand.model);
    let motion = hand_motion(&kin, &Coupling::new(&hand.model), seconds, 30.0);
    let mut rt = Retargeter::new(&hand.model, RetargetConfig::default()).unwrap();
    let h = human_keypoints(&mut rt, &motion, 1.2);
    (motion.t_secs, h)
}

fn frames(t: &[f64], h: &[HandKeypoints], hand_at: impl Fn(f64) -> bool) -> Vec<SourceItem> {
    t.iter()
        .zip(h)
        .map(|(&t, h)| {
            let hand = hand_at(t).then(|| h.clone());
            SourceItem::Frame(HandFrame {
                t_secs: t,
                confidence: if hand.is_some() { 1.0 } else { 0.0 },
                hand,
            })
        })
        .collect()
}

fn run(items: Vec<SourceItem>, cfg: SessionConfig, dir: &Path) -> SessionStats {
    let hand = shadow_model(&ModelSource::default()).unwrap();
    let env_cfg = ShadowConfig {
        horizon: HORIZON,
        ..Default::default()
    };
    let mut env =
        ShadowEnv::new(ShadowTask::BlockRotate(RotateVariant::Z), env_cfg.clone()).unwrap();
    let ec = serde_json::to_value(&env_cfg).unwrap();
    let mut ds = open_dataset(dir, &mut env, &ec).unwrap();
    let rc = RetargetConfig {
        invalid_frames: InvalidFramePolicy::HoldLast,
        ..Default::default()
    };
    let pipe = RetargetPipeline::new(
        Retargeter::new(&hand.model, rc).unwrap(),
        FilterConfig::None,
    );
    let mut source = Replay::from_items(items, "keypoints", Path::new("memory"));
    let mut s = Session::new(&mut env, pipe, &mut ds, cfg, &ec).unwrap();
    s.run(&mut source, &mut |_| {}).unwrap()
}

fn reasons(dir: &Path) -> Vec<String> {
    let r = DatasetReader::open(dir).unwrap();
    (0..r.len())
        .map(|e| r.episode(e).unwrap().meta.extra["end_reason"].clone())
        .collect()
}

#[test]
fn a_short_tracking_loss_is_held_over_and_a_long_one_fails_the_episode() {
    let (t, h) = hands(4.0);
    // 0.3 s without a hand in the first episode (under the 12-step hold = 0.48 s), 1 s in a
    // later one.
    let items = frames(&t, &h, |t| {
        !(0.3..0.6).contains(&t) && !(2.0..3.0).contains(&t)
    });
    let dir = tempfile::tempdir().unwrap();
    let cfg = SessionConfig {
        keep_failures: true,
        ..Default::default()
    };
    let stats = run(items, cfg, dir.path());
    assert_eq!(stats.frames, 120);
    assert_eq!(stats.frames_with_hand, 120 - 9 - 30);
    assert_eq!(stats.tracking_lost, 1, "{stats:?}");
    // Control steps run in the holding phase: the 0.3 s loss holds the 7 steps at 0.32..0.56 s
    // (25 Hz from the first episode's start at 0 s); the 1 s loss holds those from 2.0 s up to
    // the end of the hold, about 12 (how many depends on where that episode's steps fall).
    assert!(
        (7 + 10..=7 + 13).contains(&stats.held_steps),
        "held steps {}",
        stats.held_steps
    );
    let r = reasons(dir.path());
    assert_ne!(r[0], "tracking-lost", "0.3 s of loss is held over: {r:?}");
    assert_eq!(
        r.iter().filter(|x| *x == "tracking-lost").count(),
        1,
        "{r:?}"
    );
    let reader = DatasetReader::open(dir.path()).unwrap();
    let first = reader.episode(0).unwrap();
    assert_eq!(first.steps.len(), HORIZON + 1);
    let lost = (0..reader.len())
        .map(|e| reader.episode(e).unwrap())
        .find(|e| e.meta.extra["end_reason"] == "tracking-lost")
        .unwrap();
    let start: f64 = lost.meta.extra["start_t_secs"].parse().unwrap();
    // It ends one step after the hold ran out (the hand vanished at 2.0 s).
    let end = start + (lost.steps.len() - 1) as f64 * 0.04;
    assert!((end - (2.0 + 0.48)).abs() < 0.1, "ended at {end}");
    assert!(!lost.success);
    // The next episode starts when the hand is back.
    let last = reader.episode(reader.len() - 1).unwrap();
    assert!(last.meta.extra["start_t_secs"].parse::<f64>().unwrap() >= 3.0);
}

#[test]
fn non_finite_keypoints_are_counted_and_held_over() {
    let (t, mut h) = hands(2.0);
    for k in (20..50).step_by(3) {
        h[k].points[8].x = f64::NAN;
    }
    let dir = tempfile::tempdir().unwrap();
    let cfg = SessionConfig {
        keep_failures: true,
        ..Default::default()
    };
    let stats = run(frames(&t, &h, |_| true), cfg, dir.path());
    assert_eq!(stats.frames_invalid, 10);
    assert_eq!(stats.tracking_lost, 0);
    assert!(stats.episodes_complete >= 2);
    let reader = DatasetReader::open(dir.path()).unwrap();
    for e in 0..reader.len() {
        for s in reader.episode(e).unwrap().steps {
            assert!(s.joint_targets.iter().all(|v| v.is_finite()));
            let kp = s.human_keypoints.unwrap();
            assert!(
                kp.iter().all(|v| v.is_finite()),
                "held steps record the last good hand"
            );
        }
    }
}

#[test]
fn markers_start_episodes_and_an_early_marker_ends_one_incomplete() {
    let (t, h) = hands(4.0);
    let mut items = frames(&t, &h, |_| true);
    // Markers at 0.5 s, 1.0 s (before the first episode's horizon: incomplete) and 2.5 s.
    for (at, pos) in [(2.5, 75), (1.0, 30), (0.5, 15)] {
        items.insert(pos, SourceItem::Marker { t_secs: at });
    }
    let dir = tempfile::tempdir().unwrap();
    let cfg = SessionConfig {
        keep_failures: true,
        boundaries: Boundaries::Markers,
        ..Default::default()
    };
    let stats = run(items, cfg, dir.path());
    assert_eq!(stats.episodes_started, 3);
    assert_eq!(stats.incomplete, 1);
    assert_eq!(stats.episodes_complete, 2);
    let reader = DatasetReader::open(dir.path()).unwrap();
    let starts: Vec<f64> = (0..reader.len())
        .map(|e| {
            reader.episode(e).unwrap().meta.extra["start_t_secs"]
                .parse()
                .unwrap()
        })
        .collect();
    assert_eq!(starts.len(), 2);
    assert!(
        (starts[0] - 1.0).abs() < 0.05 && (starts[1] - 2.5).abs() < 0.05,
        "{starts:?}"
    );
}

#[test]
fn a_discard_drops_the_running_episode_and_waits_for_the_next_marker() {
    let (t, h) = hands(3.5);
    let mut items = frames(&t, &h, |_| true);
    // Marker at 0.5 s, discarded at 0.9 s, before its horizon (the frames after it start
    // nothing), marker at 2.0 s.
    for (at, pos, discard) in [(2.0, 60, false), (0.9, 27, true), (0.5, 15, false)] {
        let item = if discard {
            SourceItem::Discard { t_secs: at }
        } else {
            SourceItem::Marker { t_secs: at }
        };
        items.insert(pos, item);
    }
    let dir = tempfile::tempdir().unwrap();
    let cfg = SessionConfig {
        keep_failures: true,
        boundaries: Boundaries::Markers,
        ..Default::default()
    };
    let stats = run(items, cfg, dir.path());
    assert_eq!(stats.episodes_started, 2, "{stats:?}");
    assert_eq!((stats.incomplete, stats.discarded), (1, 1));
    assert_eq!(stats.written, 1, "only the episode after the second marker");
    let reader = DatasetReader::open(dir.path()).unwrap();
    let start: f64 = reader.episode(0).unwrap().meta.extra["start_t_secs"]
        .parse()
        .unwrap();
    assert!((start - 2.0).abs() < 0.05, "{start}");
}

#[test]
fn hindsight_goals_turn_held_blocks_into_marked_demos() {
    let (t, h) = hands(6.0);
    let dir = tempfile::tempdir().unwrap();
    let cfg = SessionConfig {
        hindsight_goals: true,
        seed: 40,
        ..Default::default()
    };
    let stats = run(frames(&t, &h, |_| true), cfg, dir.path());
    assert!(stats.written >= 2, "{stats:?}");
    assert_eq!(stats.written, stats.successes);
    assert_eq!(
        stats.written + stats.block_dropped,
        stats.episodes_complete,
        "every complete episode that kept the block is a demo"
    );
    let reader = DatasetReader::open(dir.path()).unwrap();
    let mut seeds = Vec::new();
    for e in 0..reader.len() {
        let ep = reader.episode(e).unwrap();
        assert!(ep.meta.hindsight_goals);
        assert_eq!(ep.meta.extra["goal_source"], "hindsight");
        let last = ep.steps.last().unwrap();
        assert_eq!(last.desired_goal, last.achieved_goal);
        assert!(last.success && last.reward == 0.0);
        for s in &ep.steps {
            assert_eq!(s.desired_goal, last.desired_goal, "one goal per episode");
        }
        seeds.push(ep.meta.seed);
    }
    assert!(seeds
        .iter()
        .all(|&s| (40..40 + stats.episodes_started as u64).contains(&s)));

    // The same frames and seed again: the same episodes.
    let again = tempfile::tempdir().unwrap();
    let cfg = SessionConfig {
        hindsight_goals: true,
        seed: 40,
        ..Default::default()
    };
    run(frames(&t, &h, |_| true), cfg, again.path());
    let other = DatasetReader::open(again.path()).unwrap();
    assert_eq!(other.len(), reader.len());
    for e in 0..reader.len() {
        let (a, b) = (reader.episode(e).unwrap(), other.episode(e).unwrap());
        assert_eq!(a.meta.seed, b.meta.seed);
        for (x, y) in a.steps.iter().zip(&b.steps) {
            assert_eq!(x.observation, y.observation);
        }
    }
}

#[test]
fn the_lmc_client_reports_a_drop_and_reconnects() {
    let (t, h) = hands(2.0);
    let lines = lmc_log_lines(&h.iter().cloned().map(Some).collect::<Vec<_>>(), 30.0);
    assert_eq!(lines.len(), t.len());
    let server = ReplayServer::start(
        lines.clone(),
        0,
        ReplayConfig {
            fps: 200.0,
            drop_after: Some(25),
            max_connections: Some(10),
            ..Default::default()
        },
    )
    .unwrap();
    let policy = Reconnect {
        attempts: 5,
        delay: std::time::Duration::from_millis(50),
        read_timeout: std::time::Duration::from_millis(500),
    };
    let mut client = LmcClient::connect(&server.url(), HandChoice::PreferRight, policy).unwrap();
    assert!(client.service_version.starts_with("dexlfd-replay"));
    let (mut got, mut drops, mut reconnects) = (Vec::new(), 0, 0);
    loop {
        match client.next_event() {
            Ok(LmcEvent::Frame(f)) => got.push(f),
            Ok(LmcEvent::Disconnected(_)) => drops += 1,
            Ok(LmcEvent::Reconnected { .. }) => reconnects += 1,
            Err(e) => {
                assert!(e.to_string().contains("is gone"), "{e}");
                break;
            }
        }
    }
    // 60 frames in slices of 25: two mid-stream drops and the final close.
    assert_eq!(got.len(), 60);
    assert_eq!(drops, 3);
    assert_eq!(reconnects, 2);
    for (f, (&ts, hk)) in got.iter().zip(t.iter().zip(&h)) {
        assert!((f.t_secs - ts).abs() < 1e-5);
        let back = f.hand.as_ref().unwrap();
        for (a, b) in back.points.iter().zip(&hk.points) {
            assert!((a - b).norm() < 1e-9, "mm round trip");
        }
    }
}
