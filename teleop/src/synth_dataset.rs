//! Synthetic Shadow-hand episodes (`dexlfd dataset synth`): joint sines within the limits, a
//! random target orientation, every second episode marked successful, with the robot's link
//! transforms per step, so that the dataset tools and the viewer can be tried and tested
//! without a recording.

use std::path::Path;

use dexlfd_datasets::*;
use dexlfd_robot::Kinematics;
use dexlfd_sim::robot::{shadow_model, ModelSource};
use nalgebra::Isometry3;
use rand::{Rng, SeedableRng};

use crate::session::{robot_files, SessionError};

/// `(parent, child, transform)` of every link as dataset transforms, the root placed in `world`.
pub fn link_transforms(
    kin: &Kinematics,
    poses: &[Isometry3<f64>],
    world_from_root: &Isometry3<f64>,
) -> Vec<Transform> {
    let names = kin.link_names();
    let tf = |parent: &str, child: &str, t: &Isometry3<f64>| {
        let v = t.translation.vector;
        let q = t.rotation;
        Transform {
            parent: parent.to_string(),
            child: child.to_string(),
            translation: [v.x, v.y, v.z],
            rotation_xyzw: [q.i, q.j, q.k, q.w],
        }
    };
    let mut out = vec![tf("world", &names[0], world_from_root)];
    for (p, c, t) in kin.parent_transforms(poses) {
        out.push(tf(&names[p], &names[c], &t));
    }
    out
}

/// Writes `episodes` synthetic Shadow-hand episodes of `steps` steps into the dataset `out`
/// (created, or appended to), `delay_ms` apart per step (to test readers of a growing
/// dataset); `on_episode` is called after each. Returns the episodes written.
pub fn write(
    out: &Path,
    episodes: usize,
    steps: u32,
    delay_ms: u64,
    seed: u64,
    on_episode: &mut dyn FnMut(),
) -> Result<usize, SessionError> {
    let hand =
        shadow_model(&ModelSource::default()).map_err(|e| SessionError::Other(e.to_string()))?;
    let kin = Kinematics::new(&hand.model);
    let dims = Dims {
        observation: 53,
        action: 20,
        goal: 7,
    };
    let index = DatasetIndex::new(
        "synthetic-shadow",
        dims,
        GoalDistance::RotationAngle,
        0.04,
        serde_json::json!({"synthetic": true}),
    );
    let mut ds = DatasetWriter::create_or_append(out, index, Some(&robot_files(&hand)))?;
    let urdf = ds.episode_urdf()?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut poses = vec![Isometry3::identity(); kin.link_count()];
    for e in 0..episodes {
        let meta = EpisodeMeta {
            seed: seed + e as u64,
            source_kind: "synthetic".into(),
            source_path: "dexlfd dataset synth".into(),
            ..Default::default()
        };
        let header = EpisodeHeader {
            task: "synthetic-shadow".into(),
            dt_secs: 0.04,
            t0_ns: 0,
            meta: meta.clone(),
            urdf: urdf.clone(),
            env_config_json: Some("{\"synthetic\":true}".into()),
        };
        let mut w = ds.begin_episode(header)?;
        let phase: Vec<f64> = (0..24)
            .map(|_| rng.random_range(0.0..std::f64::consts::TAU))
            .collect();
        // A random target orientation: the block starts at identity.
        let start = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0];
        let axis = nalgebra::Unit::new_normalize(nalgebra::Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        ));
        let q = nalgebra::UnitQuaternion::from_axis_angle(
            &axis,
            rng.random_range(0.0..std::f64::consts::PI),
        );
        let goal = [0.0, 0.0, 0.0, q.w, q.i, q.j, q.k];
        let success = rng.random_bool(0.5);
        for k in 0..=steps {
            let t = k as f64 * 0.04;
            let q: Vec<f64> = (0..24)
                .map(|i| {
                    let (lo, hi) = (kin.lower()[i], kin.upper()[i]);
                    lo + (hi - lo) * (0.5 + 0.4 * (t * 2.0 + phase[i]).sin())
                })
                .collect();
            kin.forward_into(&q, &mut poses)
                .map_err(|e| SessionError::Other(e.to_string()))?;
            let step = StepRecord {
                step: k,
                sim_time: t,
                human_keypoints: Some((0..63).map(|i| 0.001 * i as f32).collect()),
                joint_targets: q.iter().map(|&v| v as f32).collect(),
                joint_positions: q.iter().map(|&v| v as f32).collect(),
                action: if k == 0 { vec![] } else { vec![0.0; 20] },
                observation: vec![t; 53],
                achieved_goal: start.to_vec(),
                desired_goal: goal.to_vec(),
                reward: if k == 0 || (success && k == steps) {
                    0.0
                } else {
                    -1.0
                },
                success: success && k == steps,
                ..Default::default()
            };
            let viz = VizFrame {
                transforms: link_transforms(&kin, &poses, &hand.world_from_root),
                ..Default::default()
            };
            w.write_step(&step, Some(&viz))?;
            if delay_ms > 0 {
                std::thread::sleep(std::time::Duration::from_millis(delay_ms));
            }
        }
        let summary = w.finish()?;
        ds.commit(&summary, &meta)?;
        on_episode();
    }
    Ok(episodes)
}
