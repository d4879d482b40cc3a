//! The goal-directed operator: its reaction delay and motor noise on their own, and the
//! whole loop (policy -> rendered hand -> MediaPipe -> retargeter -> the sim -> the policy)
//! recording goal-directed episodes; the perfect camera, through which the wrist reaches the
//! sim.

use std::path::Path;

use dexlfd_datasets::DatasetReader;
use dexlfd_retarget::filter::FilterConfig;
use dexlfd_retarget::retargeter::InvalidFramePolicy;
use dexlfd_retarget::retargeter::WristMode;
use dexlfd_retarget::{RetargetConfig, Retargeter};
use dexlfd_robot::{Coupling, Kinematics};
use dexlfd_sim::robot::{shadow_model, ModelSource};
use dexlfd_sim::shadow::{RotateVariant, ShadowConfig, ShadowEnv, ShadowTask};
use dexlfd_sim::GoalEnv;
use dexlfd_teleop::operator::{
    Operator, OperatorCamera, OperatorPolicy, OperatorSettings, OperatorSource,
};
use dexlfd_teleop::pipeline::RetargetPipeline;
use dexlfd_teleop::session::{open_dataset, Session, SessionConfig};
use dexlfd_teleop::synthetic::hand_motion;

/// A policy that plays a fixed sequence of actions, one per decision, and remembers the goals
/// it was shown.
struct Script {
    actions: Vec<Vec<f64>>,
    calls: usize,
    goals: std::rc::Rc<std::cell::RefCell<Vec<Vec<f64>>>>,
}

impl OperatorPolicy for Script {
    fn act(&mut self, _observation: &[f64], desired_goal: &[f64]) -> Vec<f64> {
        self.goals.borrow_mut().push(desired_goal.to_vec());
        let a = self.actions[self.calls.min(self.actions.len() - 1)].clone();
        self.calls += 1;
        a
    }
    fn describe(&self) -> String {
        "script".into()
    }
}

fn script(actions: Vec<Vec<f64>>) -> (Script, std::rc::Rc<std::cell::RefCell<Vec<Vec<f64>>>>) {
    let goals = std::rc::Rc::new(std::cell::RefCell::new(Vec::new()));
    (
        Script {
            actions,
            calls: 0,
            goals: goals.clone(),
        },
        goals,
    )
}

fn settings(delay: usize, noise: f64) -> OperatorSettings {
    OperatorSettings {
        reaction_delay_steps: delay,
        motor_noise: noise,
        ..OperatorSettings::new(0.04)
    }
}

/// The operator's poses over a run of states: after state `k` (observation `[k]`) it shows
/// the pose decided on state `k - delay`; the rest pose before that.
#[test]
fn a_reaction_delay_of_n_steps_shifts_the_decisions_by_n_steps() {
    let actions: Vec<Vec<f64>> = (0..30).map(|k| vec![(k as f64 / 30.0) - 0.5; 3]).collect();
    let to_targets = |a: &[f64]| a.iter().map(|v| 2.0 * v).collect::<Vec<f64>>();
    let poses = |delay: usize, noise: f64| {
        let (policy, _) = script(actions.clone());
        let mut op = Operator::new(Box::new(policy), settings(delay, noise), vec![9.0; 3]);
        let mut out = Vec::new();
        for k in 0..30 {
            op.observe(Some((&[k as f64], &[0.0])), &to_targets);
            out.push(op.pose().to_vec());
        }
        // The episode ends: back to rest, and nothing pending carries over.
        op.observe(None, &to_targets);
        assert_eq!(op.pose(), [9.0; 3]);
        op.observe(Some((&[0.0], &[0.0])), &to_targets);
        (out, op.decisions)
    };
    let (p0, d0) = poses(0, 0.0);
    assert_eq!(d0, 31, "no delay: a decision on every state");
    for n in [1, 4] {
        let (pn, dn) = poses(n, 0.0);
        assert_eq!(
            dn,
            30 - n,
            "delay {n}: the last {n} states of the episode were not acted on"
        );
        for k in 0..30 {
            if k < n {
                assert_eq!(pn[k], vec![9.0; 3], "delay {n}, state {k}: still at rest");
            } else {
                assert_eq!(pn[k], p0[k - n], "delay {n}, state {k}");
            }
        }
    }
    // Motor noise moves the poses, within the action range, reproducibly for a seed.
    let (noisy, _) = poses(0, 0.1);
    let (again, _) = poses(0, 0.1);
    assert_eq!(noisy, again);
    let moved = noisy.iter().zip(&p0).filter(|(a, b)| a != b).count();
    assert!(moved >= 28, "{moved} of 30 poses moved");
    assert!(noisy.iter().flatten().all(|v| v.abs() <= 2.0));
    let err: f64 = noisy
        .iter()
        .zip(&p0)
        .flat_map(|(a, b)| a.iter().zip(b).map(|(x, y)| (x - y).abs()))
        .sum::<f64>()
        / 90.0;
    assert!((0.05..0.4).contains(&err), "mean |noise| in targets {err}");
}

const HORIZON: usize = 40;

/// One goal-directed episode recorded through the whole pipeline with `delay`; the recorded
/// joint targets of its steps and the goals the policy was shown.
fn record(delay: usize, actions: &[Vec<f64>], dir: &Path) -> (Vec<Vec<f32>>, Vec<Vec<f64>>) {
    record_with(
        delay,
        OperatorCamera::MediaPipe,
        WristMode::Neutral,
        actions,
        dir,
    )
}

fn record_with(
    delay: usize,
    camera: OperatorCamera,
    wrist: WristMode,
    actions: &[Vec<f64>],
    dir: &Path,
) -> (Vec<Vec<f32>>, Vec<Vec<f64>>) {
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
        wrist,
        ..Default::default()
    };
    let pipe = RetargetPipeline::new(
        Retargeter::new(&hand.model, rc).unwrap(),
        FilterConfig::None,
    );
    let (policy, goals) = script(actions.to_vec());
    let mut source = OperatorSource::for_installed_hand(
        Box::new(policy),
        OperatorSettings {
            camera,
            ..settings(delay, 0.0)
        },
    )
    .unwrap();
    let cfg = SessionConfig {
        episodes: Some(1),
        keep_failures: true,
        seed: 5,
        // The operator rests with an open hand: the scale is calibrated on it, as for the
        // synthetic video.
        calibrate_frames: Some(10),
        ..Default::default()
    };
    let mut s = Session::new(&mut env, pipe, &mut ds, cfg, &ec).unwrap();
    let stats = s.run(&mut source, &mut |_| {}).unwrap();
    assert_eq!(stats.episodes_complete, 1, "{stats:?}");
    drop(s);
    let r = DatasetReader::open(dir).unwrap();
    let e = r.episode(0).unwrap();
    assert_eq!(e.meta.source_kind, "operator");
    assert_eq!(
        e.meta.extra["operator_reaction_delay_steps"],
        delay.to_string()
    );
    assert_eq!(
        e.meta.extra["operator_delay_ms"],
        format!("{}", (delay + 1) * 40)
    );
    assert_eq!(e.meta.extra["operator_camera"], camera.name());
    assert_eq!(e.meta.extra["goal_source"], "sampled");
    assert!(!e.meta.hindsight_goals);
    // Every step's keypoints came from the camera's view of the hand.
    assert!(e.steps.iter().all(|s| s.human_keypoints.is_some()));
    // The goal of the episode is the env's own target for its seed, and the one the policy
    // aimed at.
    let target = env.reset(e.meta.seed).unwrap().desired_goal;
    assert!(e.steps.iter().all(|s| s.desired_goal == target));
    let shown = goals.borrow().clone();
    assert!(!shown.is_empty() && shown.iter().all(|g| *g == target));
    let targets = e.steps.iter().map(|s| s.joint_targets.clone()).collect();
    (targets, shown)
}

/// The operator's joint targets pass through the rendered hand, MediaPipe and the retargeter
/// into the sim: a delay of N steps shifts the recorded trajectory by N steps, and the episode
/// aims at the env's own target (no hindsight).
#[test]
fn the_operator_drives_the_sim_through_mediapipe_and_its_delay_shifts_the_trajectory() {
    // The actions of the synthetic fixture's motion (poses MediaPipe finds), one per step, at
    // twice its speed (80 ms of the motion a step), so that a few steps' shift shows.
    let hand = shadow_model(&ModelSource::default()).unwrap();
    let kin = Kinematics::new(&hand.model);
    let motion = hand_motion(&kin, &Coupling::new(&hand.model), 6.0, 12.5);
    let env = ShadowEnv::new(
        ShadowTask::BlockRotate(RotateVariant::Z),
        ShadowConfig::default(),
    )
    .unwrap();
    let actions: Vec<Vec<f64>> = motion
        .joints
        .iter()
        .skip(13) // from the cupped, moving part on
        .map(|q| env.targets_to_action(q).unwrap().1)
        .collect();
    drop(env);
    let (d0, d4) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let (t0, _) = record(0, &actions, d0.path());
    let (t4, _) = record(4, &actions, d4.path());
    assert_eq!((t0.len(), t4.len()), (HORIZON + 1, HORIZON + 1));
    // Flexion joints (J3, J2 of the four fingers: indices of `kin`'s names).
    let names = kin.dof_names();
    let flex: Vec<usize> = [
        "FFJ3", "FFJ2", "MFJ3", "MFJ2", "RFJ3", "RFJ2", "LFJ3", "LFJ2",
    ]
    .iter()
    .map(|n| names.iter().position(|x| x == n).unwrap())
    .collect();
    let gap = |a: &[Vec<f32>], b: &[Vec<f32>], shift: usize| -> f64 {
        let steps = 18..=HORIZON;
        let n = steps.clone().count() * flex.len();
        steps
            .flat_map(|k| {
                flex.iter()
                    .map(move |&j| (a[k][j] - b[k - shift][j]).abs() as f64)
            })
            .sum::<f64>()
            / n as f64
    };
    // The shift that lines the delayed run up with the undelayed one best is the delay.
    // What is left at that shift is the pipeline's own frame-to-frame noise (MediaPipe's
    // video tracking and the retargeter start from their previous frame).
    let lags: Vec<f64> = (0..=8).map(|l| gap(&t4, &t0, l)).collect();
    eprintln!("mean |flexion difference| at shifts 0..=8: {lags:.4?}");
    let best = (0..lags.len())
        .min_by(|&a, &b| lags[a].total_cmp(&lags[b]))
        .unwrap();
    assert_eq!(best, 4, "delay 4 is delay 0 four steps later: {lags:.4?}");
    assert!(lags[4] < 0.5 * lags[0], "the shift matters: {lags:.4?}");
    // The fingers moved: the motion reached the sim.
    let range = |j: usize| {
        let v: Vec<f32> = t0.iter().map(|t| t[j]).collect();
        v.iter().cloned().fold(f32::MIN, f32::max) - v.iter().cloned().fold(f32::MAX, f32::min)
    };
    assert!(flex.iter().any(|&j| range(j) > 0.2), "the fingers moved");
}

/// The perfect camera hands the retargeter the pose's own keypoints in the forearm's frame:
/// with `--wrist from-orientation` the operator's wrist targets reach the sim (after the
/// pipeline's own frame), and with the neutral wrist they do not.
#[test]
fn through_the_perfect_camera_the_operators_wrist_reaches_the_sim() {
    let hand = shadow_model(&ModelSource::default()).unwrap();
    let kin = Kinematics::new(&hand.model);
    let open = hand_motion(&kin, &Coupling::new(&hand.model), 0.04, 25.0).joints[0].clone();
    let names = kin.dof_names();
    let (w2, w1) = (
        names.iter().position(|n| n == "WRJ2").unwrap(),
        names.iter().position(|n| n == "WRJ1").unwrap(),
    );
    let env = ShadowEnv::new(
        ShadowTask::BlockRotate(RotateVariant::Z),
        ShadowConfig::default(),
    )
    .unwrap();
    // The open hand with the wrist swept through its range: WRJ2 in [-0.4, 0.1], WRJ1 in
    // [-0.5, 0.4].
    let wanted: Vec<(f64, f64)> = (0..HORIZON + 1)
        .map(|k| {
            let t = k as f64 / HORIZON as f64 * std::f64::consts::TAU;
            (-0.15 + 0.25 * t.sin(), -0.05 + 0.45 * t.cos())
        })
        .collect();
    let actions: Vec<Vec<f64>> = wanted
        .iter()
        .map(|&(a, b)| {
            let mut q = open.clone();
            q[w2] = a;
            q[w1] = b;
            env.targets_to_action(&q).unwrap().1
        })
        .collect();
    drop(env);
    let (d, n) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let (t, _) = record_with(
        0,
        OperatorCamera::Perfect,
        WristMode::FromOrientation,
        &actions,
        d.path(),
    );
    // A frame shown after step k drives step k + 2 (the pipeline's own frame): row k of the
    // episode holds decision k - 2.
    for k in 2..t.len() {
        let (a, b) = wanted[k - 2];
        let got = (t[k][w2] as f64, t[k][w1] as f64);
        assert!(
            (got.0 - a).abs() < 0.02 && (got.1 - b).abs() < 0.02,
            "step {k}: the operator's wrist ({a:.3}, {b:.3}), the sim's targets ({:.3}, {:.3})",
            got.0,
            got.1
        );
    }
    let (t, _) = record_with(
        0,
        OperatorCamera::Perfect,
        WristMode::Neutral,
        &actions,
        n.path(),
    );
    // Row 0 is the env's own starting pose; from the first retargeted frame on, the wrist
    // is the retargeter's neutral.
    assert!(
        t[1..].iter().all(|q| (q[w2], q[w1]) == (0.0, 0.0)),
        "the neutral wrist stays put: {:?}",
        t.iter().map(|q| (q[w2], q[w1])).collect::<Vec<_>>()
    );
}
