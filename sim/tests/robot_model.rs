//! The generated Shadow hand URDF: kinematics against PyBullet and MuJoCo, the cache, and
//! the embedded Python runtime it is checked through.

use std::path::{Path, PathBuf};

use dexlfd_python::{self as python, PythonError};
use dexlfd_sim::robot::{pybullet_link_frames, shadow_model, ModelSource, RobotError};
use dexlfd_sim::robot_check::check_kinematics;

fn source(data: &Path) -> ModelSource {
    ModelSource {
        mjcf: None,
        data_dir: Some(data.to_path_buf()),
    }
}

#[test]
fn forward_kinematics_agrees_with_pybullet_and_mujoco() {
    let data = tempfile::tempdir().unwrap();
    let hand = shadow_model(&source(data.path())).unwrap();
    let c = check_kinematics(&hand, 50, 1).unwrap();
    assert!(
        c.pybullet_max_position_error_m < 1e-6,
        "URDF link frames vs PyBullet: {c:?}"
    );
    assert!(c.pybullet_max_rotation_error_rad < 1e-5, "{c:?}");
    assert!(
        c.mujoco_max_fingertip_error_m < 1e-5,
        "fingertip sites vs MuJoCo: {c:?}"
    );
    assert!(c.mujoco_max_body_error_m < 1e-5, "{c:?}");
    assert!(c.mujoco_max_body_rotation_error_rad < 1e-5, "{c:?}");
}

#[test]
fn the_urdf_references_meshes_that_exist() {
    let data = tempfile::tempdir().unwrap();
    let hand = shadow_model(&source(data.path())).unwrap();
    let text = std::fs::read_to_string(&hand.urdf).unwrap();
    let meshes: Vec<&str> = text
        .split("filename=\"")
        .skip(1)
        .filter_map(|s| s.split('"').next())
        .collect();
    assert!(
        meshes.len() >= 12,
        "visual and collision meshes: {meshes:?}"
    );
    for m in meshes {
        assert!(m.starts_with("meshes/"), "relative to the URDF: {m}");
        assert!(hand.dir.join(m).is_file(), "{m} is in the cache entry");
    }
}

/// Copies the hand's MJCF and meshes, keeping the relative layout (meshdir="../stls/hand").
fn copy_assets(mjcf: &Path, to: &Path) -> PathBuf {
    let hand_dir = mjcf.parent().unwrap();
    let assets = hand_dir.parent().unwrap();
    for sub in ["hand", "stls/hand"] {
        let src = assets.join(sub);
        let dst = to.join(sub);
        std::fs::create_dir_all(&dst).unwrap();
        for e in std::fs::read_dir(&src).unwrap() {
            let e = e.unwrap();
            if e.path().is_file() {
                std::fs::copy(e.path(), dst.join(e.file_name())).unwrap();
            }
        }
    }
    to.join("hand").join(mjcf.file_name().unwrap())
}

#[test]
fn the_cache_is_reused_and_regenerated_when_the_source_changes() {
    let data = tempfile::tempdir().unwrap();
    let assets = tempfile::tempdir().unwrap();
    let mjcf = copy_assets(&dexlfd_sim::robot::default_mjcf().unwrap(), assets.path());
    let src = ModelSource {
        mjcf: Some(mjcf.clone()),
        data_dir: Some(data.path().to_path_buf()),
    };
    let first = shadow_model(&src).unwrap();
    assert!(first.generated);
    let second = shadow_model(&src).unwrap();
    assert!(!second.generated, "same sources: cached");
    assert_eq!(first.hash, second.hash);

    // Change an included file (robot.xml): FFJ3 in the MJCF is our FFJ4.
    let robot = mjcf.parent().unwrap().join("robot.xml");
    let text = std::fs::read_to_string(&robot).unwrap();
    let changed = text.replacen(
        r#"name="robot0:FFJ3" type="hinge" pos="0 0 0" axis="0 1 0" range="-0.349 0.349""#,
        r#"name="robot0:FFJ3" type="hinge" pos="0 0 0" axis="0 1 0" range="-0.3 0.3""#,
        1,
    );
    assert_ne!(text, changed, "the fixture edit applies");
    std::fs::write(&robot, changed).unwrap();
    let third = shadow_model(&src).unwrap();
    assert!(third.generated, "changed source: regenerated");
    assert_ne!(third.hash, first.hash);
    let j = third.model.joint_id("FFJ4").unwrap();
    assert_eq!(third.model.joints[j].limits.unwrap().upper, 0.3);
}

#[test]
fn a_broken_mjcf_is_reported_with_its_file() {
    let data = tempfile::tempdir().unwrap();
    let assets = tempfile::tempdir().unwrap();
    let mjcf = copy_assets(&dexlfd_sim::robot::default_mjcf().unwrap(), assets.path());
    let robot = mjcf.parent().unwrap().join("robot.xml");
    let text = std::fs::read_to_string(&robot).unwrap();
    std::fs::write(&robot, &text[..text.len() / 2]).unwrap();
    let src = ModelSource {
        mjcf: Some(mjcf),
        data_dir: Some(data.path().to_path_buf()),
    };
    let e = shadow_model(&src).unwrap_err();
    assert!(matches!(e, RobotError::Model(_)), "{e:?}");
    let msg = e.to_string();
    assert!(
        msg.contains("robot.xml") && msg.contains("not well-formed"),
        "{msg}"
    );
}

#[test]
fn the_runtime_uses_the_project_venv_with_headless_opencv() {
    let info = python::runtime().unwrap();
    let prefix = info.prefix.canonicalize().unwrap();
    assert_eq!(
        prefix,
        info.venv.canonicalize().unwrap(),
        "sys.prefix is the venv"
    );
    let pkgs = python::check_packages(&["cv2", "numpy", "pybullet", "mujoco"]).unwrap();
    for p in &pkgs {
        let file = Path::new(&p.file).canonicalize().unwrap();
        assert!(
            file.starts_with(&prefix),
            "{} imported from {}",
            p.module,
            p.file
        );
    }
    assert!(
        pkgs[1].version.starts_with("1.26"),
        "numpy pin: {}",
        pkgs[1].version
    );
    let dists = python::installed_distributions().unwrap();
    assert!(dists.contains(&"opencv-python-headless".to_string()));
    assert!(
        !dists
            .iter()
            .any(|d| d == "opencv-contrib-python" || d == "opencv-python"),
        "a GUI OpenCV build is installed: {dists:?}"
    );
}

#[test]
fn python_exceptions_carry_the_traceback() {
    let data = tempfile::tempdir().unwrap();
    let hand = shadow_model(&source(data.path())).unwrap();
    let e = pybullet_link_frames(
        &hand.urdf,
        &["WRJ2".to_string()],
        &[vec![0.0]],
        &["no_such_link".to_string()],
    )
    .unwrap_err();
    match e {
        RobotError::Python(PythonError::Exception {
            context,
            message,
            traceback,
        }) => {
            assert!(context.contains("PyBullet"), "{context}");
            assert!(message.contains("no_such_link"), "{message}");
            assert!(traceback.contains("robot_check.py"), "{traceback}");
            assert!(traceback.contains("KeyError"), "{traceback}");
        }
        other => panic!("expected a Python exception, got {other:?}"),
    }
}

#[test]
fn missing_python_modules_say_to_run_make_setup() {
    let e = python::check_packages(&["dexlfd_no_such_module"]).unwrap_err();
    assert!(matches!(e, PythonError::Import { .. }), "{e:?}");
    let msg = e.to_string();
    assert!(
        msg.contains("dexlfd_no_such_module") && msg.contains("make setup"),
        "{msg}"
    );
}
