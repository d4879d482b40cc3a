//! Test helpers: the Shadow hand MJCF from the checkout's virtual environment.

use std::path::{Path, PathBuf};

use dexlfd_robot::{mjcf::MjcfModel, shadow};

/// The Shadow hand MJCF of gymnasium-robotics in the checkout's `.venv` (made by `make setup`,
/// which `make test` runs first).
pub fn shadow_mjcf() -> PathBuf {
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    let venv = std::env::var_os("DEXLFD_VENV")
        .map(PathBuf::from)
        .unwrap_or_else(|| manifest.join("..").join(".venv"));
    shadow::mjcf_in_venv(&venv).unwrap_or_else(|| {
        panic!(
            "gymnasium-robotics is not installed in {}: run `make setup` (make test does)",
            venv.display()
        )
    })
}

#[allow(dead_code)]
pub fn shadow() -> MjcfModel {
    shadow::load_shadow_mjcf(&shadow_mjcf()).expect("the Shadow hand MJCF converts")
}
