//! The environments: determinism, rewards against compute_reward, bad input, coupling,
//! the block at rest, Gymnasium-Robotics round trips.

use dexlfd_sim::shadow::{goal_rotation, RotateVariant, ShadowConfig, ShadowEnv, ShadowTask};
use dexlfd_sim::*;
use rand::{Rng, SeedableRng};

fn rollout(env: &mut dyn GoalEnv, seed: u64, steps: usize) -> Vec<Step> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0xA5A5);
    env.reset(seed).unwrap();
    let dim = env.spec().action_dim;
    (0..steps)
        .map(|_| {
            let a: Vec<f64> = (0..dim).map(|_| rng.random_range(-1.0..1.0)).collect();
            env.step(&a).unwrap()
        })
        .collect()
}

/// Every step's reward is what the pure compute_reward gives for its goals, and success agrees.
fn rewards_follow_compute_reward(steps: &[Step], env: &dyn GoalEnv) {
    for s in steps {
        assert_eq!(
            s.reward,
            env.compute_reward(&s.obs.achieved_goal, &s.obs.desired_goal)
        );
        assert_eq!(s.info.is_success, s.reward == 0.0);
    }
}

#[test]
fn point_tasks_are_deterministic_and_consistent() {
    for task in ["point-reach", "point-push"] {
        let mut a = make(task, &serde_json::Value::Null).unwrap();
        let mut b = make(task, &serde_json::Value::Null).unwrap();
        let (ra, rb) = (rollout(a.as_mut(), 3, 50), rollout(b.as_mut(), 3, 50));
        assert_eq!(ra, rb, "{task}: same seed, same episode");
        let rc = rollout(a.as_mut(), 4, 50);
        assert_ne!(ra, rc, "{task}: another seed, another episode");
        rewards_follow_compute_reward(&ra, a.as_ref());
        assert!(ra.last().unwrap().info.truncated);
        let e = a.step(&[0.0, 0.0]).unwrap_err().to_string();
        assert!(e.contains("horizon"), "{e}");
    }
}

#[test]
fn point_push_moves_the_puck_only_by_contact() {
    let mut env = make("point-push", &serde_json::Value::Null).unwrap();
    let o = env.reset(11).unwrap();
    let puck = o.achieved_goal.clone();
    // Moving away from the puck leaves it where it is.
    let away = [-(puck[0]).signum(), -(puck[1]).signum()];
    let s = env.step(&away).unwrap();
    assert_eq!(s.obs.achieved_goal, puck);
    // Driving into it pushes it.
    let mut moved = false;
    for _ in 0..40 {
        let obs = env.step(&[0.0, 0.0]).unwrap().obs;
        let d = [obs.observation[4], obs.observation[5]];
        let n = (d[0] * d[0] + d[1] * d[1]).sqrt().max(1e-9);
        let s = env.step(&[d[0] / n, d[1] / n]);
        let Ok(s) = s else { break };
        if s.obs.achieved_goal != puck {
            moved = true;
            break;
        }
    }
    assert!(moved, "the puck never moved");
}

#[test]
fn point_push_renders_a_top_view_of_point_puck_and_goal() {
    let mut env = make("point-push", &serde_json::Value::Null).unwrap();
    let o = env.reset(11).unwrap();
    let (w, h) = (210, 210);
    let img = env.render(w, h).unwrap();
    assert_eq!((img.width, img.height, img.rgb.len()), (w, h, w * h * 3));
    // The view: [-1, 1]^2 in 200 pixels, y up, centred.
    let pixel = |p: &[f64]| {
        let (x, y) = (105.0 + p[0] * 100.0, 105.0 - p[1] * 100.0);
        let i = 3 * (y as usize * w + x as usize);
        [img.rgb[i], img.rgb[i + 1], img.rgb[i + 2]]
    };
    assert_eq!(
        pixel(&o.observation[0..2]),
        [20, 20, 20],
        "the point, black"
    );
    assert_eq!(pixel(&o.achieved_goal), [40, 90, 220], "the puck, blue");
    // The goal's ring of the 0.05 threshold: red on the ring, not at the centre.
    let g = &o.desired_goal;
    assert_eq!(pixel(&[g[0] + 0.05 - 0.005, g[1]]), [220, 40, 40]);
    assert_ne!(pixel(g), [220, 40, 40]);
    // Rendering changes nothing.
    let after = env.step(&[0.5, 0.5]).unwrap();
    let mut twin = make("point-push", &serde_json::Value::Null).unwrap();
    twin.reset(11).unwrap();
    assert_eq!(twin.step(&[0.5, 0.5]).unwrap(), after);
    assert!(env.render(0, 10).is_err());
}
#[test]
fn bad_actions_and_configs_are_clear_errors() {
    let mut env = make("point-reach", &serde_json::Value::Null).unwrap();
    let e = env.step(&[0.0, 0.0]).unwrap_err().to_string();
    assert!(e.contains("before reset"), "{e}");
    env.reset(0).unwrap();
    let e = env.step(&[0.0]).unwrap_err().to_string();
    assert!(e.contains("expected an action of 2 numbers, got 1"), "{e}");
    let e = env.step(&[0.0, f64::NAN]).unwrap_err().to_string();
    assert!(e.contains("action[1] is not finite"), "{e}");
    let e = make("point-reach", &serde_json::json!({"horizon": 0}))
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("horizon"), "{e}");
    let e = make("point-reach", &serde_json::json!({"horizn": 5}))
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("horizn"), "unknown config fields are named: {e}");
    // A threshold no sampled goal can exceed would make reset loop forever: refused.
    let e = make("point-reach", &serde_json::json!({"threshold": 5.0}))
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("threshold") && e.contains("goal_range"), "{e}");
    let e = make("point-push", &serde_json::json!({"puck_range": 0.01}))
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("puck_range"), "{e}");
    let e = make("no-such-task", &serde_json::Value::Null)
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("unknown task") && e.contains("point-push"),
        "{e}"
    );
}

#[test]
fn compute_reward_batches_and_distances() {
    let env = make("point-reach", &serde_json::Value::Null).unwrap();
    let s = env.spec();
    let r = s.compute_rewards(&[0.0, 0.0, 1.0, 1.0], &[0.0, 0.01, 0.0, 0.0]);
    assert_eq!(r, vec![0.0, -1.0]);
    let rot = EnvSpec {
        goal_distance: GoalDistance::RotationAngle,
        success_threshold: 0.1,
        goal_dim: 7,
        ..s.clone()
    };
    let q = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0];
    let neg = [5.0, 5.0, 5.0, -1.0, 0.0, 0.0, 0.0];
    assert_eq!(
        rot.distance(&q, &neg),
        0.0,
        "q and -q are the same rotation; position ignored"
    );
    let half = [0.0, 0.0, 0.0, 0.5f64.sqrt(), 0.5f64.sqrt(), 0.0, 0.0];
    assert!((rot.distance(&q, &half) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
}

fn shadow(task: ShadowTask) -> ShadowEnv {
    ShadowEnv::new(task, ShadowConfig::default()).unwrap()
}

#[test]
fn shadow_block_rotate_is_deterministic_and_consistent() {
    let mut a = shadow(ShadowTask::BlockRotate(RotateVariant::Xyz));
    let mut b = shadow(ShadowTask::BlockRotate(RotateVariant::Xyz));
    assert_eq!(
        (
            a.spec().observation_dim,
            a.spec().action_dim,
            a.spec().goal_dim,
            a.spec().horizon
        ),
        (53, 20, 7, 99)
    );
    assert!((a.spec().dt_secs - 0.04).abs() < 1e-12);
    let (ra, rb) = (rollout(&mut a, 5, 30), rollout(&mut b, 5, 30));
    assert_eq!(
        ra, rb,
        "same seed, same trajectory (two scenes in one process)"
    );
    rewards_follow_compute_reward(&ra, &a);
    let rc = rollout(&mut a, 6, 5);
    assert_ne!(ra[..5], rc[..], "another seed, another episode");
    // An episode does not depend on the scene's history: after other episodes (the block
    // touched elsewhere, contacts cached), the same seed gives the same trajectory again.
    let again = rollout(&mut a, 5, 30);
    let first_diff = ra.iter().zip(&again).position(|(x, y)| x != y);
    assert_eq!(
        first_diff, None,
        "seed 5 again, after seed 6: differs from step {first_diff:?}"
    );
}

#[test]
fn the_block_stays_in_the_hand_at_the_neutral_pose() {
    let mut env = shadow(ShadowTask::BlockRotate(RotateVariant::Xyz));
    for seed in 0..3 {
        let o = env.reset(seed).unwrap();
        let start = o.achieved_goal.clone();
        let mut last = None;
        for _ in 0..99 {
            last = Some(env.step(&[0.0; 20]).unwrap());
        }
        let end = last.unwrap().obs.achieved_goal;
        let cfg = env.config();
        let (dx, dy) = (end[0] - cfg.block_x, end[1] - cfg.block_y);
        assert!(
            (dx * dx + dy * dy).sqrt() < 0.03,
            "seed {seed}: the block slid {:.3} m off the palm centre",
            (dx * dx + dy * dy).sqrt()
        );
        assert!(
            end[2] > cfg.palm_surface_z,
            "seed {seed}: the block fell ({} m)",
            end[2]
        );
        assert!(
            (end[2] - start[2]).abs() < 0.01,
            "seed {seed}: start {start:?} end {end:?}"
        );
    }
}

#[test]
fn coupled_joints_get_their_leaders_targets() {
    let mut env = shadow(ShadowTask::Reach);
    env.reset(0).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let a: Vec<f64> = (0..20).map(|_| rng.random_range(-1.0..1.0)).collect();
    env.step(&a).unwrap();
    let names = dexlfd_robot::shadow::JOINT_NAMES;
    let t = env.joint_targets();
    for (j, leader) in dexlfd_robot::shadow::COUPLED {
        let (ij, il) = (
            names.iter().position(|n| *n == j).unwrap(),
            names.iter().position(|n| *n == leader).unwrap(),
        );
        assert_eq!(t[ij], t[il], "{j} follows {leader}");
    }
    // Joint-target control: 24 targets in, the equivalent action out, and back again.
    let mut targets = env.action_to_targets(&a);
    targets[5] = 0.3; // FFJ1 differs from FFJ2: overridden by the coupling
    let (used, action) = env.targets_to_action(&targets).unwrap();
    assert_eq!(used[5], used[4]);
    for (x, y) in env.action_to_targets(&action).iter().zip(&used) {
        assert!((x - y).abs() < 1e-12);
    }
    let (step, _) = env.step_joint_targets(&used).unwrap();
    assert_eq!(step.obs.observation.len(), 55);
    let e = env.step_joint_targets(&[0.0; 20]).unwrap_err().to_string();
    assert!(e.contains("expected 24 joint targets"), "{e}");
    let mut nan = used.clone();
    nan[3] = f64::NAN;
    assert!(env
        .step_joint_targets(&nan)
        .unwrap_err()
        .to_string()
        .contains("not finite"));
}

#[test]
fn shadow_reach_goals_are_reachable_fingertip_positions() {
    let mut env = shadow(ShadowTask::Reach);
    let o = env.reset(2).unwrap();
    assert_eq!(o.desired_goal.len(), 15);
    let d = env.spec().distance(&o.achieved_goal, &o.desired_goal);
    assert!(
        d > env.spec().success_threshold,
        "a fresh goal is not already reached"
    );
    let steps = rollout(&mut env, 2, 10);
    rewards_follow_compute_reward(&steps, &env);
}

#[test]
fn rendering_gives_a_non_blank_image() {
    let mut env = shadow(ShadowTask::BlockRotate(RotateVariant::Z));
    env.reset(0).unwrap();
    let img = env.render(160, 120).unwrap();
    assert_eq!(img.rgb.len(), 160 * 120 * 3);
    let mean = img.rgb.iter().map(|&v| v as f64).sum::<f64>() / img.rgb.len() as f64;
    let var = img
        .rgb
        .iter()
        .map(|&v| (v as f64 - mean).powi(2))
        .sum::<f64>()
        / img.rgb.len() as f64;
    assert!(var > 100.0, "the image is flat (variance {var})");
}

#[test]
fn gym_fetch_reach_round_trip_and_relabelled_rewards() {
    let mut env = gym::GymEnv::new("FetchReach-v4").unwrap();
    assert_eq!(
        (
            env.spec().observation_dim,
            env.spec().action_dim,
            env.spec().goal_dim,
            env.spec().horizon
        ),
        (10, 4, 3, 50)
    );
    let ra = rollout(&mut env, 9, 20);
    let rb = rollout(&mut env, 9, 20);
    assert_eq!(ra, rb, "seeded resets are deterministic");
    rewards_follow_compute_reward(&ra, &env);
    // HER: goals relabelled with achieved goals of later steps; ours == the env's own.
    let ag: Vec<Vec<f64>> = ra.iter().map(|s| s.obs.achieved_goal.clone()).collect();
    let relabelled: Vec<Vec<f64>> = (0..ag.len())
        .map(|t| ag[(t + 3).min(ag.len() - 1)].clone())
        .collect();
    let theirs = env.env_compute_reward(&ag, &relabelled).unwrap();
    let ours: Vec<f64> = ag
        .iter()
        .zip(&relabelled)
        .map(|(a, g)| env.compute_reward(a, g))
        .collect();
    assert_eq!(ours, theirs);
    assert!(
        ours.contains(&0.0) && ours.contains(&-1.0),
        "both outcomes exercised: {ours:?}"
    );
}

#[test]
fn gym_hand_block_rotate_rewards_match_the_env() {
    let mut env = gym::GymEnv::new("HandManipulateBlockRotateXYZ-v1").unwrap();
    assert_eq!(env.spec().goal_dim, 7);
    let steps = rollout(&mut env, 1, 10);
    rewards_follow_compute_reward(&steps, &env);
    let ag: Vec<Vec<f64>> = steps.iter().map(|s| s.obs.achieved_goal.clone()).collect();
    let mut desired: Vec<Vec<f64>> = ag.iter().rev().cloned().collect();
    desired[0] = ag[0].clone();
    let theirs = env.env_compute_reward(&ag, &desired).unwrap();
    let ours: Vec<f64> = ag
        .iter()
        .zip(&desired)
        .map(|(a, g)| env.compute_reward(a, g))
        .collect();
    assert_eq!(ours, theirs);
}

/// The scene model of a gym task: a URDF our reader loads, meshes that exist, one pose per
/// non-world link; and reading poses (which runs the env's render callback) never changes the
/// simulation: two envs on one seed, one of them read after every step, stay equal bit for bit.
fn scene_model_and_poses_leave_the_simulation_alone(id: &str) {
    let cache = std::env::temp_dir().join(format!("dexlfd-scene-test-{}-{id}", std::process::id()));
    let mut env = gym::GymEnv::new(id).unwrap();
    let model = env
        .write_scene(&cache)
        .unwrap()
        .expect("gym tasks have a scene model");
    let robot = dexlfd_robot::urdf::load_urdf(&model.urdf).unwrap();
    let dir = model.urdf.parent().unwrap();
    for link in &robot.links {
        for v in &link.visuals {
            if let dexlfd_robot::Shape::Mesh { filename, .. } = &v.shape {
                assert!(dir.join(filename).is_file(), "{filename} missing");
            }
        }
    }
    // Written once: a second call finds the same entry.
    assert_eq!(env.write_scene(&cache).unwrap().unwrap(), model);
    let mut plain = gym::GymEnv::new(id).unwrap();
    let (a, b) = (env.reset(3).unwrap(), plain.reset(3).unwrap());
    assert_eq!(a, b);
    let links = robot.links.iter().filter(|l| l.name != "world").count();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    for _ in 0..10 {
        let poses = env.scene_poses().unwrap();
        assert_eq!(poses.len(), links);
        let action: Vec<f64> = (0..env.spec().action_dim)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        assert_eq!(env.step(&action).unwrap(), plain.step(&action).unwrap());
    }
    let _ = std::fs::remove_dir_all(&cache);
}

/// dexlfd's indexed joint reads (python/dexlfd_py/gym_env.py) give the observations of
/// gymnasium-robotics' own reader bit for bit: two envs, one with each, through the same seeds,
/// random actions and resets. `make` takes the choice as the task's configuration and names an
/// unknown field.
fn indexed_joint_reads_match_the_stock_reader(id: &str) {
    let stock = gym::GymConfig {
        stock_joint_reads: true,
    };
    let (mut fast, mut plain) = (
        gym::GymEnv::new(id).unwrap(),
        gym::GymEnv::with_config(id, &stock).unwrap(),
    );
    assert_eq!(
        (fast.joint_reads(), plain.joint_reads()),
        ("indexed", "stock")
    );
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    for seed in [0, 7] {
        assert_eq!(fast.reset(seed).unwrap(), plain.reset(seed).unwrap());
        for _ in 0..fast.spec().horizon {
            let action: Vec<f64> = (0..fast.spec().action_dim)
                .map(|_| rng.random_range(-1.0..1.0))
                .collect();
            assert_eq!(fast.step(&action).unwrap(), plain.step(&action).unwrap());
        }
    }
}

#[test]
fn gym_indexed_joint_reads_match_the_stock_reader() {
    indexed_joint_reads_match_the_stock_reader("FetchPush-v4");
    indexed_joint_reads_match_the_stock_reader("HandManipulateBlockRotateXYZ-v1");
    let e = make(
        "gym:FetchReach-v4",
        &serde_json::json!({"stock_joint_read": true}),
    )
    .err()
    .unwrap()
    .to_string();
    assert!(
        e.contains("stock_joint_read"),
        "unknown config fields are named: {e}"
    );
    let env = make(
        "gym:FetchReach-v4",
        &serde_json::json!({"stock_joint_reads": true}),
    );
    assert_eq!(env.unwrap().spec().observation_dim, 10);
}

#[test]
fn gym_scene_models_fetch_and_hand_egg() {
    scene_model_and_poses_leave_the_simulation_alone("FetchPush-v4");
    // The egg is an ellipsoid: a scaled sphere mesh.
    scene_model_and_poses_leave_the_simulation_alone("HandManipulateEggRotate-v1");
}

#[test]
fn relative_targets_turn_the_settled_block_about_its_own_z_axis() {
    let task = ShadowTask::BlockRotate(RotateVariant::Z);
    let r = 0.5;
    let cfg = ShadowConfig {
        relative_target_max_rad: r,
        ..ShadowConfig::default()
    };
    let mut rel = ShadowEnv::new(task, cfg.clone()).unwrap();
    let mut full = shadow(task);
    let (mut d_rel, mut d_full) = (Vec::new(), Vec::new());
    for seed in 0..8 {
        let o = rel.reset(seed).unwrap();
        let d = rel.spec().distance(&o.achieved_goal, &o.desired_goal);
        assert!(d <= r + 1e-9, "seed {seed}: target {d} rad from the start");
        // The target is the start turned about the block's own z axis: the block's z axis
        // (the palm normal once settled) is the same in both.
        let (a, g) = (
            goal_rotation(&o.achieved_goal).unwrap(),
            goal_rotation(&o.desired_goal).unwrap(),
        );
        let z = nalgebra::Vector3::z();
        assert!(((a * z) - (g * z)).norm() < 1e-9, "seed {seed}");
        assert_eq!(o.achieved_goal[..3], o.desired_goal[..3]);
        d_rel.push(d);
        let o = full.reset(seed).unwrap();
        d_full.push(full.spec().distance(&o.achieved_goal, &o.desired_goal));
    }
    assert!(
        d_full.iter().any(|&d| d > 1.0) && d_rel.iter().any(|&d| d > 0.1),
        "full-circle targets reach far, relative ones are not all trivial: {d_full:?} {d_rel:?}"
    );
    // Same seed, same start: the option only changes the target.
    let (a, b) = (rel.reset(3).unwrap(), full.reset(3).unwrap());
    assert_eq!(a.observation, b.observation);
    let bad = |c: ShadowConfig, t: ShadowTask| ShadowEnv::new(t, c).err().unwrap().to_string();
    let e = bad(cfg.clone(), ShadowTask::BlockRotate(RotateVariant::Xyz));
    assert!(e.contains("shadow-block-rotate-z only"), "{e}");
    let e = bad(
        ShadowConfig {
            relative_target_max_rad: 4.0,
            ..cfg
        },
        task,
    );
    assert!(e.contains("[0, pi]"), "{e}");
}

#[test]
fn the_block_stays_in_the_hand_under_exploration_noise() {
    // The thesis's exploration (ALGORITHMS.md): Gaussian noise of 0.2 on the action and a
    // uniformly random action 30% of the time, here around the neutral pose. Gymnasium-Robotics'
    // MuJoCo hand keeps the block under it; the PyBullet scene must too, or no goal is ever
    // reached and hindsight relabelling has nothing to learn from.
    let mut env = shadow(ShadowTask::BlockRotate(RotateVariant::Z));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    for seed in 0..4 {
        let start = env.reset(seed).unwrap().achieved_goal;
        for t in 0..99 {
            let a = explore(&[0.0; 20], 0.2, 0.3, 1.0, &mut rng);
            let end = env.step(&a).unwrap().obs.achieved_goal;
            assert!(
                end[2] > start[2] - 0.08,
                "seed {seed}, step {t}: the block left the palm ({:.3} m below its start)",
                start[2] - end[2]
            );
        }
    }
}

/// `shadow-block-thesis`'s distance is the one of the environment the thesis cites: Euler
/// angles in PyBullet's order, the achieved pitch replaced by the target's, then the angle of
/// the difference. Checked against PyBullet's own Euler conversions on random rotations.
#[test]
fn the_thesis_block_distance_ignores_pitch_as_pybullet_computes_it() {
    let env = make("point-reach", &serde_json::Value::Null).unwrap();
    let spec = EnvSpec {
        goal_distance: GoalDistance::RotationIgnoringPitch,
        success_threshold: 0.1,
        goal_dim: 7,
        ..env.spec().clone()
    };
    let pose = |q: nalgebra::UnitQuaternion<f64>| vec![0.0, 0.0, 0.0, q.w, q.i, q.j, q.k];
    let id = pose(nalgebra::UnitQuaternion::identity());
    // A pure pitch is ignored; a pure yaw or roll counts in full.
    let pitch = pose(nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.7, 0.0));
    assert!(spec.distance(&pitch, &id) < 1e-12);
    let yaw = pose(nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, 0.7));
    assert!((spec.distance(&yaw, &id) - 0.7).abs() < 1e-12);
    let roll = pose(nalgebra::UnitQuaternion::from_euler_angles(-0.4, 0.0, 0.0));
    assert!((spec.distance(&roll, &id) - 0.4).abs() < 1e-12);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let mut pairs = Vec::new();
    for _ in 0..200 {
        let mut q = || {
            let v: [f64; 4] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
            let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                v[0], v[1], v[2], v[3],
            ));
            pose(q)
        };
        let (a, b) = (q(), q());
        pairs.push((a.clone(), b.clone()));
        // The fixed target of the task, too.
        pairs.push((a, id.clone()));
    }
    let code = c"
import math, pybullet as p
def distance(a, b):
    ea = list(p.getEulerFromQuaternion([a[4], a[5], a[6], a[3]]))
    eb = p.getEulerFromQuaternion([b[4], b[5], b[6], b[3]])
    ea[1] = eb[1]
    x1, y1, z1, w1 = p.getQuaternionFromEuler(ea)
    x2, y2, z2, w2 = p.getQuaternionFromEuler(eb)
    w = w1 * w2 + x1 * x2 + y1 * y2 + z1 * z2
    return 2 * math.acos(max(-1.0, min(1.0, w)))
";
    let expected: Vec<f64> = dexlfd_python::with_python("pybullet distance", |py| {
        use pyo3::types::PyAnyMethods;
        let m =
            pyo3::types::PyModule::from_code(py, code, c"thesis_distance.py", c"thesis_distance")?;
        let f = m.getattr("distance")?;
        pairs
            .iter()
            .map(|(a, b)| f.call1((a.clone(), b.clone()))?.extract::<f64>())
            .collect()
    })
    .unwrap();
    for ((a, b), e) in pairs.iter().zip(&expected) {
        let d = spec.distance(a, b);
        assert!(
            (d - e).abs() < 1e-6,
            "{a:?} {b:?}: ours {d}, PyBullet's {e}"
        );
    }
    assert!(expected.iter().any(|&e| e > 2.0) && expected.iter().any(|&e| e < 1.0));
}

/// `shadow-block-thesis` is the task of the environment the thesis cites: its block (4 cm,
/// 0.5 kg, friction 5) starts at a random orientation 7.5 cm above the palm and falls into
/// the hand during the episode; the target is Euler (0, 0, 0) at the start position.
#[test]
fn the_thesis_block_task_drops_the_block_into_the_hand_towards_a_fixed_target() {
    let cfg = dexlfd_sim::registry::shadow_config(
        ShadowTask::BlockRotate(RotateVariant::Thesis),
        &serde_json::json!({"horizon": 40}),
    )
    .unwrap();
    assert_eq!(
        (
            cfg.block_mass_kg,
            cfg.block_friction,
            cfg.block_half_extent_m
        ),
        (0.5, 5.0, 0.02)
    );
    assert_eq!(
        (cfg.settle_steps, cfg.drop_height_m, cfg.horizon),
        (0, 0.075, 40)
    );
    let mut env =
        ShadowEnv::new(ShadowTask::BlockRotate(RotateVariant::Thesis), cfg.clone()).unwrap();
    assert_eq!(env.spec().name, "shadow-block-thesis");
    assert_eq!(
        env.spec().goal_distance,
        GoalDistance::RotationIgnoringPitch
    );
    let mut starts = Vec::new();
    for seed in 0..3 {
        let o = env.reset(seed).unwrap();
        let p = &o.achieved_goal[..3];
        assert!(
            (p[2] - (cfg.palm_surface_z + 0.075)).abs() < 1e-6,
            "seed {seed}: {p:?}"
        );
        assert_eq!(o.desired_goal[..3], o.achieved_goal[..3]);
        assert_eq!(o.desired_goal[3..], [1.0, 0.0, 0.0, 0.0]);
        starts.push(o.achieved_goal[3..].to_vec());
        let mut last = o;
        for _ in 0..40 {
            last = env.step(&[0.0; 20]).unwrap().obs;
        }
        let z = last.achieved_goal[2];
        assert!(
            z < cfg.palm_surface_z + 0.04 && env.block_in_hand() == Some(true),
            "seed {seed}: the block should have fallen into the palm (centre {:.3} m above it)",
            z - cfg.palm_surface_z
        );
    }
    assert!(
        starts[0] != starts[1] && starts[1] != starts[2],
        "random starts: {starts:?}"
    );
}
