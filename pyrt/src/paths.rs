//! Where dexlfd finds its Python virtual environment and keeps its data.

use std::path::{Path, PathBuf};

/// Environment variable naming the virtual environment to use.
pub const VENV_ENV: &str = "DEXLFD_VENV";
/// Environment variable naming the data directory (robot model cache and the like).
pub const DATA_DIR_ENV: &str = "DEXLFD_DATA_DIR";

/// The virtual environment could not be found or is incomplete.
#[derive(Debug, Clone, thiserror::Error)]
#[error("{message}; run `make setup` in the dexlfd checkout (or set {VENV_ENV} to a venv made from python/requirements.txt)")]
pub struct VenvError {
    pub message: String,
}

fn is_venv(dir: &Path) -> bool {
    dir.join("pyvenv.cfg").is_file()
}

fn ancestors_venv(start: &Path) -> Option<PathBuf> {
    start
        .ancestors()
        .map(|d| d.join(".venv"))
        .find(|v| is_venv(v))
}

/// The virtual environment of one optional tool kept out of `.venv`'s pins (Ray, LeRobot):
/// `$env_var` if set, else `name` beside the project's `.venv` ([`find_venv`]). Whether it
/// is installed is the caller's to check (each names its own `make` target).
pub fn side_venv(env_var: &str, name: &str) -> Result<PathBuf, VenvError> {
    if let Some(v) = std::env::var_os(env_var) {
        return Ok(PathBuf::from(v));
    }
    let main = find_venv()?;
    Ok(main.parent().unwrap_or(Path::new(".")).join(name))
}

/// Finds the virtual environment, in this order: `$DEXLFD_VENV`; `$VIRTUAL_ENV`; a `.venv`
/// in the current directory or one of its parents; a `.venv` beside or above the running
/// executable (so `target/release/dexlfd` finds the checkout's); the checkout the binary
/// was built in.
pub fn find_venv() -> Result<PathBuf, VenvError> {
    if let Some(v) = std::env::var_os(VENV_ENV) {
        let v = PathBuf::from(v);
        return if is_venv(&v) {
            Ok(v)
        } else {
            Err(VenvError {
                message: format!(
                    "{VENV_ENV}={} is not a virtual environment (no pyvenv.cfg)",
                    v.display()
                ),
            })
        };
    }
    let mut candidates = Vec::new();
    if let Some(v) = std::env::var_os("VIRTUAL_ENV") {
        candidates.push(PathBuf::from(v));
    }
    if let Ok(cwd) = std::env::current_dir() {
        if let Some(v) = ancestors_venv(&cwd) {
            candidates.push(v);
        }
    }
    if let Ok(exe) = std::env::current_exe() {
        if let Some(v) = exe.parent().and_then(ancestors_venv) {
            candidates.push(v);
        }
    }
    candidates.push(PathBuf::from(env!("DEXLFD_BUILD_VENV")));
    for c in &candidates {
        if is_venv(c) {
            return Ok(c.canonicalize().unwrap_or_else(|_| c.clone()));
        }
    }
    Err(VenvError {
        message: format!(
            "no Python virtual environment found (looked for .venv above the current directory and the executable, and at {})",
            env!("DEXLFD_BUILD_VENV")
        ),
    })
}

/// The data directory: `$DEXLFD_DATA_DIR`, else `$XDG_DATA_HOME/dexlfd`, else
/// `~/.local/share/dexlfd`, else `.dexlfd` in the current directory.
pub fn data_dir() -> PathBuf {
    if let Some(d) = std::env::var_os(DATA_DIR_ENV) {
        return PathBuf::from(d);
    }
    if let Some(d) = std::env::var_os("XDG_DATA_HOME") {
        return PathBuf::from(d).join("dexlfd");
    }
    if let Some(h) = std::env::var_os("HOME") {
        return PathBuf::from(h).join(".local/share/dexlfd");
    }
    PathBuf::from(".dexlfd")
}

/// Reads `key = value` from a venv's `pyvenv.cfg`.
pub fn pyvenv_value(venv: &Path, key: &str) -> Option<String> {
    let text = std::fs::read_to_string(venv.join("pyvenv.cfg")).ok()?;
    text.lines().find_map(|l| {
        let (k, v) = l.split_once('=')?;
        (k.trim() == key).then(|| v.trim().to_string())
    })
}
