//! # dexlfd-python
//!
//! The embedded Python runtime, shared by `dexlfd-sim` (PyBullet, MuJoCo, Gymnasium-Robotics)
//! and `dexlfd-teleop` (MediaPipe and OpenCV):
//! - [`paths`]: where the virtual environment and the data directory are;
//! - [`runtime`]: the one interpreter per process (started in exactly one place,
//!   [`runtime::runtime`]), [`with_python`], the embedded modules, typed [`PythonError`]s.
//!
//! This is the only crate whose public signatures carry pyo3 types (the closures given to
//! [`with_python`]); the crates on top of it return plain Rust values.
//!
//! ```no_run
//! # fn main() -> Result<(), dexlfd_python::PythonError> {
//! let info = dexlfd_python::runtime()?;
//! println!("Python {} from {}", info.version, info.venv.display());
//! # Ok(()) }
//! ```

pub mod paths;
pub mod runtime;

pub use paths::{data_dir, find_venv, side_venv, VenvError};
pub use runtime::{
    check_packages, import_module, installed_distributions, runtime, use_venv, with_python, Module,
    PackageInfo, PythonError, RuntimeInfo,
};
