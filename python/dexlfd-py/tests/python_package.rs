//! Runs the `dexlfd` Python package's tests (`python/dexlfd-py/pytests`, pytest) on the
//! extension module of this build: the package is staged in a temporary directory with the
//! module beside it, and the tests compare it with the `dexlfd` CLI of the same build. Two
//! more checks run in `.venv-lerobot` (torch, LeRobot and Stable-Baselines3; `make test`
//! creates it while the workspace builds): SB3's HER on a dexlfd env, and LeRobot reading the
//! CLI's LeRobot exports back.

use std::path::{Path, PathBuf};
use std::process::Command;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// This test's directory, `target/<profile>/deps/`: the test build leaves the extension module
/// there (a `cargo build` also copies it one level up).
fn deps_dir() -> PathBuf {
    std::env::current_exe()
        .unwrap()
        .parent()
        .unwrap()
        .to_path_buf()
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let name = e.file_name();
        if e.file_type().unwrap().is_dir() {
            if name != "__pycache__" {
                copy_dir(&e.path(), &to.join(&name));
            }
        } else if !name.to_string_lossy().ends_with(".so") {
            std::fs::copy(e.path(), to.join(&name)).unwrap();
        }
    }
}

/// The package staged with this build's extension module, and the CLI of the same build.
struct Staged {
    dir: tempfile::TempDir,
    cli: PathBuf,
}

fn stage() -> Staged {
    let deps = deps_dir();
    let module = deps.join("libdexlfd_native.so");
    let cli = deps.parent().unwrap().join("dexlfd");
    for f in [&module, &cli] {
        assert!(
            f.is_file(),
            "{} is missing: build the workspace (`cargo nextest run --workspace` builds both)",
            f.display()
        );
    }
    let dir = tempfile::tempdir().unwrap();
    let pkg = dir.path().join("dexlfd");
    copy_dir(&repo().join("python/dexlfd-py/python/dexlfd"), &pkg);
    std::fs::copy(&module, pkg.join("_native.so")).unwrap();
    Staged { dir, cli }
}

impl Staged {
    /// Runs `python ARGS` with the staged package first on the path; stdout and stderr.
    fn python(&self, python: &Path, args: &[&std::ffi::OsStr], hint: &str) -> (bool, String) {
        let out = Command::new(python)
            .args(args)
            .current_dir(self.dir.path())
            .env("PYTHONPATH", self.dir.path())
            .env("PYTHONDONTWRITEBYTECODE", "1")
            .env("DEXLFD_BIN", &self.cli)
            .env("DEXLFD_SHARED_DATA", repo().join("../shared/data"))
            .output()
            .unwrap_or_else(|e| panic!("{} cannot run ({e}); {hint}", python.display()));
        let text = format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        eprintln!("{text}");
        (out.status.success(), text)
    }
}

/// `.venv-lerobot`'s interpreter (`DEXLFD_LEROBOT_VENV` overrides the folder, as for the CLI).
fn torch_python() -> PathBuf {
    let venv = std::env::var_os("DEXLFD_LEROBOT_VENV")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo().join(".venv-lerobot"));
    let python = venv.join("bin/python");
    assert!(
        python.is_file(),
        "{} is missing: run `make lerobot` (make test creates it)",
        python.display()
    );
    python
}

fn pytests(file: &str) -> std::ffi::OsString {
    repo()
        .join("python/dexlfd-py/pytests")
        .join(file)
        .into_os_string()
}

#[test]
fn the_python_package_passes_its_pytest_suite() {
    let staged = stage();
    let python = repo().join(".venv/bin/python");
    let suite = repo().join("python/dexlfd-py/pytests").into_os_string();
    let args: Vec<&std::ffi::OsStr> = [
        "-m",
        "pytest",
        "-q",
        "-p",
        "no:cacheprovider",
        "-W",
        "ignore::UserWarning",
    ]
    .iter()
    .map(std::ffi::OsStr::new)
    .chain([suite.as_os_str()])
    .collect();
    let (ok, text) = staged.python(&python, &args, "run `make setup`");
    assert!(ok, "pytest failed:\n{text}");
    assert!(text.contains(" passed"), "{text}");
    assert!(
        !text.contains(" skipped"),
        "every test must run here:\n{text}"
    );
}

#[test]
fn stable_baselines3_her_trains_on_a_dexlfd_goal_env() {
    let staged = stage();
    let script = pytests("sb3_her.py");
    let (ok, text) = staged.python(
        &torch_python(),
        &[script.as_os_str(), "500".as_ref()],
        "run `make lerobot`",
    );
    assert!(ok, "SB3's HER on dexlfd/PointReach-v0 failed:\n{text}");
    assert!(text.contains("SB3 DDPG+HER trained 500 steps"), "{text}");
}

#[test]
fn lerobot_reads_back_the_exports_of_a_demo_set_and_a_teleop_recording() {
    let staged = stage();
    let script = pytests("lerobot_check.py");
    let (ok, text) = staged.python(
        &torch_python(),
        &[script.as_os_str(), staged.cli.as_os_str()],
        "run `make lerobot`",
    );
    assert!(ok, "LeRobot's check of the export failed:\n{text}");
    assert!(text.contains("LeRobotDataset read back"), "{text}");
    assert!(
        text.contains("video frames of a teleop recording match"),
        "{text}"
    );
}
