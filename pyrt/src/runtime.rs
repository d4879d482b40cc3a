//! The embedded Python runtime: the one place where dexlfd talks to Python.
//!
//! One interpreter per process, started on first use with the project's virtual environment
//! as if `.venv/bin/python` had been run: the venv is found by [`crate::paths::find_venv`],
//! and the interpreter is configured with that executable so that `sys.prefix` is the venv and
//! only its `site-packages` is on `sys.path`. The binary links the libpython it was built
//! against through an rpath (see `build/python_rpath.rs`), and the venv's Python version is
//! checked against it before start.
//!
//! Bridge functions (in `sim` and `teleop`) run through [`with_python`]: it takes the GIL once
//! and turns a Python exception into [`PythonError`] with the traceback attached; they convert
//! everything to plain Rust values, so no Python type appears in their public signatures. The
//! small Python modules dexlfd needs (in `python/dexlfd_py/`) are compiled into the binary by
//! the crate that uses them and imported with [`import_module`].

#![allow(unsafe_code)] // the CPython C API (pyo3::ffi) where pyo3 has no safe call; each block has its SAFETY note

use std::ffi::{CStr, CString};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use pyo3::exceptions::PyImportError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyModule};

use crate::paths::{find_venv, pyvenv_value, VenvError};

/// Errors of the Python boundary.
#[derive(Debug, Clone, thiserror::Error)]
pub enum PythonError {
    #[error(transparent)]
    Venv(#[from] VenvError),
    #[error("the virtual environment {venv} is Python {found}, but dexlfd was built against Python {expected}; recreate it with `make setup` or rebuild with `make build`")]
    VersionMismatch {
        venv: PathBuf,
        found: String,
        expected: String,
    },
    #[error(
        "the embedded Python interpreter did not start with {venv}: {message}; run `make setup`"
    )]
    Init { venv: PathBuf, message: String },
    #[error("Python module '{module}' cannot be imported from the virtual environment {venv} ({message}); run `make setup`")]
    Import {
        module: String,
        venv: PathBuf,
        message: String,
    },
    #[error("{context}: Python raised {message}\n{traceback}")]
    Exception {
        context: String,
        message: String,
        traceback: String,
    },
}

/// What the running interpreter is.
#[derive(Debug, Clone)]
pub struct RuntimeInfo {
    /// The virtual environment in use.
    pub venv: PathBuf,
    /// `sys.version`.
    pub version: String,
    /// `sys.prefix` (equal to `venv` when the venv was picked up).
    pub prefix: PathBuf,
}

static RUNTIME: OnceLock<Result<RuntimeInfo, PythonError>> = OnceLock::new();
static CHOSEN_VENV: OnceLock<PathBuf> = OnceLock::new();

/// Starts the interpreter on first call and describes it.
pub fn runtime() -> Result<&'static RuntimeInfo, PythonError> {
    RUNTIME.get_or_init(start).as_ref().map_err(Clone::clone)
}

/// Makes this process's interpreter start with `venv` instead of the one
/// [`find_venv`] finds (the sweep's Ray driver runs on `.venv-ray`, which holds Ray and none
/// of the simulators). Must come before the first [`runtime`]; later it is an error unless
/// the running interpreter already uses `venv`.
pub fn use_venv(venv: &Path) -> Result<(), PythonError> {
    let venv = venv.to_path_buf();
    let chosen = CHOSEN_VENV.get_or_init(|| venv.clone());
    let started = RUNTIME.get().and_then(|r| r.as_ref().ok()).map(|i| &i.venv);
    match started {
        Some(v) if *v != venv => Err(PythonError::Init {
            venv: venv.clone(),
            message: format!("this process's interpreter already runs on {}", v.display()),
        }),
        _ if *chosen != venv => Err(PythonError::Init {
            venv: venv.clone(),
            message: format!("this process already chose {}", chosen.display()),
        }),
        _ => Ok(()),
    }
}

fn start() -> Result<RuntimeInfo, PythonError> {
    // SAFETY: Py_IsInitialized may be called at any time, with or without the GIL.
    if unsafe { pyo3::ffi::Py_IsInitialized() } != 0 {
        return adopt_running();
    }
    let venv = match CHOSEN_VENV.get() {
        Some(v) if v.join("pyvenv.cfg").is_file() => v.clone(),
        Some(v) => {
            return Err(PythonError::Init {
                venv: v.clone(),
                message: "not a virtual environment (no pyvenv.cfg)".into(),
            })
        }
        None => find_venv()?,
    };
    let expected = env!("DEXLFD_PYTHON_VERSION");
    let found = pyvenv_value(&venv, "version")
        .or_else(|| pyvenv_value(&venv, "version_info"))
        .unwrap_or_default();
    let found_minor: String = found.split('.').take(2).collect::<Vec<_>>().join(".");
    if found_minor != expected {
        return Err(PythonError::VersionMismatch {
            venv,
            found,
            expected: expected.to_string(),
        });
    }
    let exe = venv.join("bin").join("python");
    if !exe.exists() {
        return Err(PythonError::Init {
            venv: venv.clone(),
            message: format!("{} is missing", exe.display()),
        });
    }
    initialize_with_executable(&venv, &exe)?;
    let info = Python::attach(|py| -> PyResult<(String, String)> {
        let sys = py.import("sys")?;
        // dexlfd puts the venv's site-packages first even if the interpreter was already
        // running (started by someone else) or ignored pyvenv.cfg.
        let site = py.import("site")?;
        if let Some(sp) = site_packages(&venv) {
            let path = sys.getattr("path")?.cast_into::<PyList>()?;
            let sp = sp.to_string_lossy().into_owned();
            if !path.contains(&sp)? {
                site.call_method1("addsitedir", (&sp,))?;
                path.insert(0, &sp)?;
            }
        }
        Ok((
            sys.getattr("version")?.extract()?,
            sys.getattr("prefix")?.extract()?,
        ))
    })
    .map_err(|e| PythonError::Init {
        venv: venv.clone(),
        message: e.to_string(),
    })?;
    Ok(RuntimeInfo {
        venv,
        version: info.0,
        prefix: PathBuf::from(info.1),
    })
}

/// The extension case (`import dexlfd`): the interpreter that loaded us is the one dexlfd
/// uses, with its own `sys.path`; its `sys.prefix` stands for the venv. No second interpreter
/// is ever started, and a venv chosen with [`use_venv`] must be that one.
fn adopt_running() -> Result<RuntimeInfo, PythonError> {
    let (version, prefix) = Python::attach(|py| -> PyResult<(String, String)> {
        let sys = py.import("sys")?;
        Ok((
            sys.getattr("version")?.extract()?,
            sys.getattr("prefix")?.extract()?,
        ))
    })
    .map_err(|e| PythonError::Init {
        venv: PathBuf::new(),
        message: e.to_string(),
    })?;
    let prefix = PathBuf::from(prefix);
    if let Some(chosen) = CHOSEN_VENV.get() {
        if *chosen != prefix {
            return Err(PythonError::Init {
                venv: chosen.clone(),
                message: format!(
                    "this process's interpreter already runs on {}",
                    prefix.display()
                ),
            });
        }
    }
    Ok(RuntimeInfo {
        venv: prefix.clone(),
        version,
        prefix,
    })
}

fn site_packages(venv: &Path) -> Option<PathBuf> {
    let lib = venv.join("lib");
    std::fs::read_dir(lib)
        .ok()?
        .filter_map(|e| e.ok())
        .map(|e| e.path().join("site-packages"))
        .find(|p| p.is_dir())
}

/// Starts CPython configured as `exe` (the venv's python), so the standard `pyvenv.cfg`
/// logic picks the venv's site-packages, then releases the GIL for pyo3 to take.
fn initialize_with_executable(venv: &Path, exe: &Path) -> Result<(), PythonError> {
    use pyo3::ffi;
    let init_err = |message: String| PythonError::Init {
        venv: venv.to_path_buf(),
        message,
    };
    // SAFETY: runs once (inside OnceLock) before any other use of the interpreter in this
    // process; the config struct is initialised by CPython before use and cleared after.
    unsafe {
        if ffi::Py_IsInitialized() != 0 {
            return Ok(());
        }
        let exe_c = CString::new(exe.as_os_str().as_encoded_bytes())
            .map_err(|_| init_err("the venv path contains a NUL byte".into()))?;
        let mut config = std::mem::MaybeUninit::<ffi::PyConfig>::zeroed();
        ffi::PyConfig_InitPythonConfig(config.as_mut_ptr());
        let mut config = config.assume_init();
        // Leave SIGINT to Rust, like Py_InitializeEx(0).
        config.install_signal_handlers = 0;
        let status =
            ffi::PyConfig_SetBytesString(&mut config, &mut config.executable, exe_c.as_ptr());
        if ffi::PyStatus_Exception(status) != 0 {
            ffi::PyConfig_Clear(&mut config);
            return Err(init_err(status_message(&status)));
        }
        let status =
            ffi::PyConfig_SetBytesString(&mut config, &mut config.program_name, exe_c.as_ptr());
        if ffi::PyStatus_Exception(status) != 0 {
            ffi::PyConfig_Clear(&mut config);
            return Err(init_err(status_message(&status)));
        }
        let status = ffi::Py_InitializeFromConfig(&config);
        ffi::PyConfig_Clear(&mut config);
        if ffi::PyStatus_Exception(status) != 0 {
            return Err(init_err(status_message(&status)));
        }
        ffi::PyEval_SaveThread();
    }
    Ok(())
}

fn status_message(status: &pyo3::ffi::PyStatus) -> String {
    let cstr = |p: *const std::os::raw::c_char| {
        if p.is_null() {
            String::new()
        } else {
            // SAFETY: CPython fills these with static NUL-terminated strings.
            unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
        }
    };
    format!("{} {}", cstr(status.func), cstr(status.err_msg))
        .trim()
        .to_string()
}

/// Runs `f` with the GIL held, after making sure the runtime is up; a Python exception
/// becomes [`PythonError`] labelled with `context`.
pub fn with_python<R>(
    context: &str,
    f: impl for<'py> FnOnce(Python<'py>) -> PyResult<R>,
) -> Result<R, PythonError> {
    let info = runtime()?;
    Python::attach(|py| f(py).map_err(|e| convert_error(py, e, context, &info.venv)))
}

fn convert_error(py: Python<'_>, err: PyErr, context: &str, venv: &Path) -> PythonError {
    let message = err.to_string();
    if err.is_instance_of::<PyImportError>(py) {
        let module = err
            .value(py)
            .getattr("name")
            .ok()
            .and_then(|n| n.extract::<String>().ok())
            .unwrap_or_else(|| "?".into());
        return PythonError::Import {
            module,
            venv: venv.to_path_buf(),
            message,
        };
    }
    let traceback = py
        .import("traceback")
        .and_then(|tb| tb.call_method1("format_exception", (err.value(py),)))
        .and_then(|lines| lines.extract::<Vec<String>>())
        .map(|lines| lines.concat())
        .unwrap_or_default();
    PythonError::Exception {
        context: context.to_string(),
        message,
        traceback,
    }
}

/// One of dexlfd's own Python modules (in `python/dexlfd_py/`), compiled into the binary by the
/// crate that uses it (`include_str!`) and imported on first use.
#[derive(Debug, Clone, Copy)]
pub struct Module {
    /// The import name (`dexlfd_*`), under which other embedded modules can import it.
    pub name: &'static str,
    /// The source file, relative to the repository (shown in tracebacks).
    pub file: &'static str,
    /// The source.
    pub code: &'static str,
}

/// The helpers every embedded module may import (`from dexlfd_common import ...`); imported
/// before any other.
pub const COMMON: Module = Module {
    name: "dexlfd_common",
    file: "python/dexlfd_py/common.py",
    code: include_str!("../../python/dexlfd_py/common.py"),
};

/// Imports one of dexlfd's embedded modules (once per process; later calls return the same
/// module object).
pub fn import_module<'py>(py: Python<'py>, module: &Module) -> PyResult<Bound<'py, PyModule>> {
    let modules = py
        .import("sys")?
        .getattr("modules")?
        .cast_into::<PyDict>()?;
    if let Some(m) = modules.get_item(module.name)? {
        return Ok(m.cast_into::<PyModule>()?);
    }
    if module.name != COMMON.name {
        import_module(py, &COMMON)?;
    }
    let to_c = |s: &str| CString::new(s).map_err(|e| PyImportError::new_err(e.to_string()));
    let m = PyModule::from_code(
        py,
        &to_c(module.code)?,
        &to_c(module.file)?,
        &to_c(module.name)?,
    )?;
    // Registered so that the other embedded modules can `import` it.
    modules.set_item(module.name, &m)?;
    Ok(m)
}

/// One installed Python package as the embedded interpreter sees it.
#[derive(Debug, Clone, serde::Serialize)]
pub struct PackageInfo {
    /// Import name.
    pub module: String,
    /// `__version__`, or empty when the module has none.
    pub version: String,
    /// Where it was imported from.
    pub file: String,
}

/// Imports each module and reports its version and location; the first that does not import
/// gives [`PythonError::Import`].
pub fn check_packages(modules: &[&str]) -> Result<Vec<PackageInfo>, PythonError> {
    with_python("checking the Python packages", |py| {
        modules
            .iter()
            .map(|name| {
                let m = py.import(*name)?;
                let version = m
                    .getattr("__version__")
                    .ok()
                    .and_then(|v| v.extract::<String>().ok())
                    .unwrap_or_default();
                let file = m
                    .getattr("__file__")
                    .ok()
                    .and_then(|v| v.extract::<String>().ok())
                    .unwrap_or_default();
                Ok(PackageInfo {
                    module: name.to_string(),
                    version,
                    file,
                })
            })
            .collect()
    })
}

/// Names of the installed distributions (as `importlib.metadata` lists them), lower-case.
pub fn installed_distributions() -> Result<Vec<String>, PythonError> {
    with_python("listing installed Python distributions", |py| {
        let md = py.import("importlib.metadata")?;
        let mut names = Vec::new();
        for d in md.call_method0("distributions")?.try_iter()? {
            let d = d?;
            let name: String = d.getattr("metadata")?.get_item("Name")?.extract()?;
            names.push(name.to_lowercase());
        }
        names.sort();
        names.dedup();
        Ok(names)
    })
}
