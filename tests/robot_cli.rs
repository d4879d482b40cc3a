//! End-to-end: `dexlfd robot` and `dexlfd doctor` as a user runs them.

use std::process::{Command, Output};

fn dexlfd(args: &[&str], data: &std::path::Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dexlfd"))
        .args(args)
        .env("DEXLFD_DATA_DIR", data)
        .output()
        .expect("the dexlfd binary runs")
}

fn json(out: &Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "stdout is not JSON ({e}): {}",
            String::from_utf8_lossy(&out.stdout)
        )
    })
}

#[test]
fn robot_info_json_lists_joints_links_and_fingertips() {
    let data = tempfile::tempdir().unwrap();
    let v = json(&dexlfd(&["robot", "info", "--json"], data.path()));
    assert_eq!(v["actuated"], 20);
    let joints = v["joints"].as_array().unwrap();
    assert_eq!(joints.len(), 24);
    assert_eq!(joints[0]["name"], "WRJ2");
    let ff1 = joints.iter().find(|j| j["name"] == "FFJ1").unwrap();
    assert_eq!(ff1["coupled_to"], "FFJ2");
    assert_eq!(ff1["lower"], 0.0);
    assert_eq!(ff1["upper"], 1.571);
    assert!(joints.iter().filter(|j| j["coupled_to"].is_null()).count() == 20);
    assert_eq!(
        v["fingertips"],
        serde_json::json!(["thtip", "fftip", "mftip", "rftip", "lftip"])
    );
    let links = v["links"].as_array().unwrap();
    assert!(links.iter().any(|l| l == "palm"));
    assert!(std::path::Path::new(v["urdf"].as_str().unwrap()).is_file());
    assert_eq!(v["generated"], true, "a fresh data dir generates the URDF");
    let again = json(&dexlfd(&["robot", "info", "--json"], data.path()));
    assert_eq!(again["generated"], false, "the second run uses the cache");
}

#[test]
fn robot_check_json_is_within_tolerance_and_stdout_is_clean() {
    let data = tempfile::tempdir().unwrap();
    let v = json(&dexlfd(
        &["robot", "check", "--samples", "10", "--json"],
        data.path(),
    ));
    assert!(v["pybullet_max_position_error_m"].as_f64().unwrap() < 1e-6);
    assert!(v["mujoco_max_fingertip_error_m"].as_f64().unwrap() < 1e-5);
}

#[test]
fn robot_info_with_a_missing_mjcf_names_the_file() {
    let data = tempfile::tempdir().unwrap();
    let out = dexlfd(
        &["robot", "info", "--mjcf", "/nonexistent/hand.xml"],
        data.path(),
    );
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("/nonexistent/hand.xml"), "{err}");
}

#[test]
fn doctor_reports_the_venv_and_packages() {
    let data = tempfile::tempdir().unwrap();
    let v = json(&dexlfd(&["doctor", "--json"], data.path()));
    let pkgs = v["packages"].as_array().unwrap();
    let version = |m: &str| {
        pkgs.iter()
            .find(|p| p["module"] == m)
            .map(|p| p["version"].as_str().unwrap().to_string())
            .unwrap()
    };
    assert_eq!(version("mediapipe"), "0.10.21");
    assert_eq!(version("mujoco"), "3.11.0");
    assert_eq!(version("rerun"), "0.36.3");
    assert!(version("cv2").starts_with("4.11.0"));
}

/// `dexlfd` runs itself again with glibc's huge-pages tunable (src/main.rs) unless
/// `DEXLFD_HUGE_PAGES=0`, where the kernel offers transparent huge pages at all.
#[test]
fn doctor_reports_huge_pages_on_by_default_and_off_when_told() {
    let data = tempfile::tempdir().unwrap();
    let run = |off: bool| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_dexlfd"));
        c.args(["doctor", "--json"])
            .env("DEXLFD_DATA_DIR", data.path())
            .env_remove("GLIBC_TUNABLES")
            .env_remove("DEXLFD_HUGE_PAGES");
        if off {
            c.env("DEXLFD_HUGE_PAGES", "0");
        }
        json(&c.output().expect("the dexlfd binary runs"))["huge_pages"].clone()
    };
    let thp = std::fs::read_to_string("/sys/kernel/mm/transparent_hugepage/enabled")
        .is_ok_and(|m| !m.contains("[never]"));
    assert_eq!(
        run(false),
        serde_json::Value::Bool(thp),
        "default (kernel offers THP: {thp})"
    );
    assert_eq!(
        run(true),
        serde_json::Value::Bool(false),
        "DEXLFD_HUGE_PAGES=0"
    );
}

#[test]
fn a_missing_venv_says_to_run_make_setup() {
    let data = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_dexlfd"))
        .args(["doctor"])
        .env("DEXLFD_DATA_DIR", data.path())
        .env("DEXLFD_VENV", "/nonexistent/venv")
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("make setup") && err.contains("/nonexistent/venv"),
        "{err}"
    );
    assert!(!err.contains("Traceback"), "{err}");
}

#[test]
fn a_venv_without_the_packages_says_to_run_make_setup() {
    let data = tempfile::tempdir().unwrap();
    let venv = data.path().join("empty-venv");
    let python = std::env::var("PYO3_PYTHON").unwrap_or_else(|_| "python3".into());
    let made = Command::new(python)
        .args(["-m", "venv", "--without-pip"])
        .arg(&venv)
        .status()
        .unwrap();
    assert!(made.success());
    let out = Command::new(env!("CARGO_BIN_EXE_dexlfd"))
        .args(["doctor"])
        .env("DEXLFD_DATA_DIR", data.path())
        .env("DEXLFD_VENV", &venv)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("cannot be imported") && err.contains("make setup"),
        "{err}"
    );
}

#[test]
fn the_binary_finds_the_venv_from_any_directory() {
    // No venv variables, and a working directory outside the checkout: the binary finds the
    // checkout's .venv through its own location (or the build-time fallback).
    let elsewhere = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_dexlfd"))
        .args(["doctor", "--json"])
        .current_dir(elsewhere.path())
        .env_remove("DEXLFD_VENV")
        .env_remove("VIRTUAL_ENV")
        .env("DEXLFD_DATA_DIR", elsewhere.path())
        .output()
        .unwrap();
    let v = json(&out);
    let venv = std::path::Path::new(v["venv"].as_str().unwrap())
        .canonicalize()
        .unwrap();
    let ours = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(".venv")
        .canonicalize()
        .unwrap();
    assert_eq!(venv, ours);
}
