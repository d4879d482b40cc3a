//! Test fixtures: a two-link robot and synthetic episodes.

#![allow(dead_code)]

use std::path::{Path, PathBuf};

use dexlfd_datasets::*;

/// A small URDF: a base box and a finger capsule on a revolute joint about z.
pub const URDF: &str = r#"<?xml version="1.0"?>
<robot name="tiny">
  <link name="base"><visual><geometry><box size="0.1 0.1 0.02"/></geometry></visual></link>
  <link name="finger"><visual><origin xyz="0 0 0.05"/><geometry><capsule radius="0.01" length="0.08"/></geometry></visual></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="finger"/><origin xyz="0 0 0.01"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>
"#;

pub fn header(seed: u64) -> EpisodeHeader {
    EpisodeHeader {
        task: "test-task".into(),
        dt_secs: 0.04,
        t0_ns: 1_700_000_000_000_000_000,
        meta: EpisodeMeta {
            seed,
            source_kind: "synthetic".into(),
            source_path: "tests".into(),
            operator: "ci".into(),
            ..Default::default()
        },
        urdf: Some(URDF.into()),
        env_config_json: Some("{\"task\":\"test-task\"}".into()),
    }
}

pub fn step(k: u32, obs: usize, act: usize, goal: usize) -> StepRecord {
    let f = k as f64;
    StepRecord {
        step: k,
        sim_time: 0.04 * f,
        human_keypoints: (k % 5 != 3)
            .then(|| (0..63).map(|i| 0.001 * (i as f32) + f as f32).collect()),
        joint_targets: vec![0.1 * f as f32; 24],
        joint_positions: vec![0.09 * f as f32; 24],
        action: if k == 0 {
            vec![]
        } else {
            (0..act)
                .map(|i| ((i as f64) * 0.1 - 0.5).clamp(-1.0, 1.0))
                .collect()
        },
        observation: (0..obs).map(|i| i as f64 + f).collect(),
        achieved_goal: (0..goal).map(|i| 0.5 * i as f64 + 0.01 * f).collect(),
        desired_goal: (0..goal).map(|i| i as f64).collect(),
        reward: if k == 0 { 0.0 } else { -1.0 },
        success: false,
        terminated: false,
        truncated: false,
    }
}

pub fn viz(k: u32) -> VizFrame {
    let a = 0.02 * k as f64;
    VizFrame {
        transforms: vec![
            Transform {
                parent: "world".into(),
                child: "base".into(),
                translation: [0.0, 0.0, 0.1],
                rotation_xyzw: [0.0, 0.0, 0.0, 1.0],
            },
            Transform {
                parent: "base".into(),
                child: "finger".into(),
                translation: [0.0, 0.0, 0.01],
                rotation_xyzw: [0.0, 0.0, (a / 2.0).sin(), (a / 2.0).cos()],
            },
        ],
        keypoints: Some((
            "base".into(),
            (0..21).map(|i| [0.01 * i as f64, 0.0, 0.05]).collect(),
        )),
        achieved_goal: Some(Pose {
            frame_id: "world".into(),
            position: [0.1, 0.0, 0.2],
            orientation_xyzw: [0.0, 0.0, 0.0, 1.0],
        }),
        desired_goal: Some(Pose {
            frame_id: "world".into(),
            position: [0.1, 0.1, 0.2],
            orientation_xyzw: [0.0, 0.0, 0.0, 1.0],
        }),
        // A camera frame every other step (a real JPEG of a 4 x 2 gradient).
        image: k.is_multiple_of(2).then(|| {
            let rgb: Vec<u8> = (0..24).map(|i| (i * 10 + k) as u8).collect();
            dexlfd_datasets::CameraImage::jpeg(4, 2, &rgb).unwrap()
        }),
    }
}

/// Writes one synthetic episode of `steps` env steps to `path`.
pub fn write_episode(path: &Path, steps: u32) -> EpisodeSummary {
    let mut w = EpisodeWriter::create(path, header(7)).unwrap();
    for k in 0..=steps {
        w.write_step(&step(k, 6, 3, 3), Some(&viz(k))).unwrap();
    }
    w.log(1, LogLevel::Info, "hello from the test").unwrap();
    w.finish().unwrap()
}

/// The project's venv python (PYO3_PYTHON is set by .cargo/config.toml).
pub fn python() -> PathBuf {
    std::env::var_os("PYO3_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../.venv/bin/python"))
}

pub fn rerun() -> PathBuf {
    python().parent().unwrap().join("rerun")
}
