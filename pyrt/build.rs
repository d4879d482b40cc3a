include!("../build/python_rpath.rs");

fn main() {
    python_rpath();
    // The checkout's own virtual environment, the last place the runtime looks for one.
    let manifest = std::env::var("CARGO_MANIFEST_DIR").unwrap_or_default();
    let venv = std::path::Path::new(&manifest).join("..").join(".venv");
    println!("cargo:rustc-env=DEXLFD_BUILD_VENV={}", venv.display());
    // The Python version libpython was built for, checked against the venv at start-up.
    let config = pyo3_build_config::get();
    println!(
        "cargo:rustc-env=DEXLFD_PYTHON_VERSION={}.{}",
        config.version().major,
        config.version().minor
    );
}
