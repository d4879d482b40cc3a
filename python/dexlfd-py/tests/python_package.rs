//! Runs the `dexlfd` Python package's tests (`python/dexlfd-py/pytests`, pytest) on the
//! extension module of this build: the package is staged in a temporary directory with the
//! module beside it, and the tests compare it with the `dexlfd` CLI of the same build.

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

#[test]
fn the_python_package_passes_its_pytest_suite() {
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
    let stage = tempfile::tempdir().unwrap();
    let pkg = stage.path().join("dexlfd");
    copy_dir(&repo().join("python/dexlfd-py/python/dexlfd"), &pkg);
    std::fs::copy(&module, pkg.join("_native.so")).unwrap();
    let python = repo().join(".venv/bin/python");
    let out = Command::new(&python)
        .args([
            "-m",
            "pytest",
            "-q",
            "-p",
            "no:cacheprovider",
            "-W",
            "ignore::UserWarning",
        ])
        .arg(repo().join("python/dexlfd-py/pytests"))
        .current_dir(stage.path())
        .env("PYTHONPATH", stage.path())
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .env("DEXLFD_BIN", &cli)
        .env("DEXLFD_SHARED_DATA", repo().join("../shared/data"))
        .output()
        .unwrap_or_else(|e| panic!("{} cannot run ({e}); run `make setup`", python.display()));
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    eprintln!("{text}");
    assert!(out.status.success(), "pytest failed:\n{text}");
    assert!(text.contains(" passed"), "{text}");
    assert!(
        !text.contains(" skipped"),
        "every test must run here:\n{text}"
    );
}
