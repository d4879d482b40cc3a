// Shared by the build scripts of every package whose binaries or tests embed Python
// (included with `include!`). It adds an rpath to the LIBDIR of the interpreter pyo3 builds
// against (PYO3_PYTHON, set to the project's .venv in .cargo/config.toml): without it the
// binary loads whichever libpython the loader finds first, or none.

fn python_rpath() {
    println!("cargo:rerun-if-env-changed=PYO3_PYTHON");
    let python = std::env::var("PYO3_PYTHON").unwrap_or_else(|_| "python3".to_string());
    let query = "import sysconfig; print(sysconfig.get_config_var('LIBDIR') or '')";
    match std::process::Command::new(&python).args(["-c", query]).output() {
        Ok(out) if out.status.success() => {
            let dir = String::from_utf8_lossy(&out.stdout).trim().to_string();
            if !dir.is_empty() {
                println!("cargo:rustc-link-arg=-Wl,-rpath,{dir}");
            }
        }
        _ => println!(
            "cargo:warning=cannot run {python} to find the Python LIBDIR; run `make setup` first"
        ),
    }
}
