//! Helpers shared by the CLI tests.

use std::path::Path;
use std::process::{Command, Output};

/// Runs the dexlfd binary with `cwd` as working and data directory.
pub fn dexlfd_in(cwd: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dexlfd"))
        .args(args)
        .current_dir(cwd)
        .env("DEXLFD_DATA_DIR", cwd)
        .output()
        .expect("the dexlfd binary runs")
}
