//! A rerun recording stream over the rerun-sdk Python package of the virtual environment
//! (`python/dexlfd_py/viewer.py`, through [`dexlfd_python`]).
//!
//! The viewer decides what to log in Rust; each call here appends a plain command (a time, an
//! archetype as its rerun-sdk class name and keyword arguments, a blueprint) to a buffer, and
//! the buffer crosses into Python in batches: when it is full, at [`RecordingStream::flush`]
//! (the live view flushes once per step) and when the stream is dropped. A stream that
//! writes a file keeps the temporal scalars and transforms of each entity as columns until it
//! is flushed (module docs of `viewer.py`).

use std::path::Path;
use std::sync::Mutex;

use dexlfd_python::{import_module, with_python, Module, PythonError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList, PyTuple};

use crate::ViewerError;

/// `python/dexlfd_py/viewer.py`.
const VIEWER: Module = Module {
    name: "dexlfd_viewer",
    file: "python/dexlfd_py/viewer.py",
    code: include_str!("../../python/dexlfd_py/viewer.py"),
};

/// Commands buffered before they cross into Python.
const BATCH: usize = 4096;

/// A value of an archetype's keyword argument.
#[derive(Debug, Clone, PartialEq)]
pub enum Val {
    F(f64),
    I(i64),
    S(String),
    B(bool),
    Bytes(Vec<u8>),
    List(Vec<Val>),
}

macro_rules! val_from {
    ($($t:ty => $v:ident as $c:ty),*) => {$(
        impl From<$t> for Val {
            fn from(x: $t) -> Val {
                Val::$v(x as $c)
            }
        }
    )*};
}
val_from!(f64 => F as f64, f32 => F as f64, i64 => I as i64, i32 => I as i64, u8 => I as i64, usize => I as i64);

impl From<bool> for Val {
    fn from(x: bool) -> Val {
        Val::B(x)
    }
}

impl From<&str> for Val {
    fn from(x: &str) -> Val {
        Val::S(x.to_string())
    }
}

impl From<String> for Val {
    fn from(x: String) -> Val {
        Val::S(x)
    }
}

impl<T: Into<Val>> From<Vec<T>> for Val {
    fn from(x: Vec<T>) -> Val {
        Val::List(x.into_iter().map(Into::into).collect())
    }
}

impl<T: Into<Val>, const N: usize> From<[T; N]> for Val {
    fn from(x: [T; N]) -> Val {
        Val::List(x.into_iter().map(Into::into).collect())
    }
}

impl Val {
    fn to_py<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        Ok(match self {
            Val::F(x) => x.into_pyobject(py)?.into_any(),
            Val::I(x) => x.into_pyobject(py)?.into_any(),
            Val::S(x) => x.into_pyobject(py)?.into_any(),
            Val::B(x) => x.into_pyobject(py)?.to_owned().into_any(),
            Val::Bytes(x) => PyBytes::new(py, x).into_any(),
            Val::List(x) => {
                let items = x
                    .iter()
                    .map(|v| v.to_py(py))
                    .collect::<PyResult<Vec<_>>>()?;
                PyList::new(py, items)?.into_any()
            }
        })
    }
}

/// An RGBA colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Color(pub [u8; 4]);

impl Color {
    pub fn rgb(r: u8, g: u8, b: u8) -> Color {
        Color([r, g, b, 255])
    }

    pub fn rgba(r: u8, g: u8, b: u8, a: u8) -> Color {
        Color([r, g, b, a])
    }
}

impl From<Color> for Val {
    fn from(c: Color) -> Val {
        c.0.into()
    }
}

/// An archetype: its rerun-sdk class (`Boxes3D`, `Scalars`, ...) and keyword arguments, as
/// `rr.<kind>(**fields)` takes them.
#[derive(Debug, Clone, PartialEq)]
pub struct Arch {
    pub kind: &'static str,
    pub fields: Vec<(&'static str, Val)>,
}

impl Arch {
    pub fn new(kind: &'static str) -> Arch {
        Arch {
            kind,
            fields: Vec::new(),
        }
    }

    /// The keyword argument `field`.
    pub fn with(mut self, field: &'static str, v: impl Into<Val>) -> Arch {
        self.fields.push((field, v.into()));
        self
    }

    /// One scalar, or several (one series each) in one entity.
    pub fn scalars(values: impl Into<Val>) -> Arch {
        let v = match values.into() {
            l @ Val::List(_) => l,
            one => Val::List(vec![one]),
        };
        Arch::new("Scalars").with("scalars", v)
    }

    /// A rigid transform: translation and rotation (quaternion x, y, z, w).
    pub fn transform(translation: [f32; 3], xyzw: [f32; 4]) -> Arch {
        Arch::new("Transform3D")
            .with("translation", translation)
            .with("quaternion", xyzw)
    }

    /// A Markdown text document.
    pub fn markdown(text: impl Into<String>) -> Arch {
        Arch::new("TextDocument")
            .with("text", text.into())
            .with("media_type", "text/markdown")
    }

    /// The world's axes: right-handed, z up.
    pub fn right_hand_z_up() -> Arch {
        Arch::new("ViewCoordinates.RIGHT_HAND_Z_UP")
    }
}

#[derive(Debug, Clone)]
enum Cmd {
    Seq(String, i64),
    Dur(String, f64),
    Log {
        entity: String,
        is_static: bool,
        arch: Arch,
    },
    Blueprint {
        json: String,
        make_active: bool,
        make_default: bool,
    },
}

impl Cmd {
    fn to_py<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        Ok(match self {
            Cmd::Seq(t, v) => ("seq", t, *v).into_pyobject(py)?.into_any(),
            Cmd::Dur(t, v) => ("dur", t, *v).into_pyobject(py)?.into_any(),
            Cmd::Log {
                entity,
                is_static,
                arch,
            } => {
                let fields = PyDict::new(py);
                for (k, v) in &arch.fields {
                    fields.set_item(k, v.to_py(py)?)?;
                }
                let items: [Bound<'py, PyAny>; 5] = [
                    "log".into_pyobject(py)?.into_any(),
                    entity.into_pyobject(py)?.into_any(),
                    is_static.into_pyobject(py)?.to_owned().into_any(),
                    arch.kind.into_pyobject(py)?.into_any(),
                    fields.into_any(),
                ];
                PyTuple::new(py, items)?.into_any()
            }
            Cmd::Blueprint {
                json,
                make_active,
                make_default,
            } => ("blueprint", json, *make_active, *make_default)
                .into_pyobject(py)?
                .into_any(),
        })
    }
}

/// Where a stream's data goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Sink {
    /// An `.rrd` file.
    File(std::path::PathBuf),
    /// A running viewer's gRPC address (`None`: rerun's default, 127.0.0.1:9876).
    Connect(Option<String>),
}

struct Inner {
    py: Py<PyAny>,
    pending: Vec<Cmd>,
}

/// A recording stream (module docs). Methods take `&self`, as rerun's own streams do.
pub struct RecordingStream {
    inner: Mutex<Inner>,
}

fn python(e: PythonError) -> ViewerError {
    ViewerError::Rerun(e.to_string())
}

impl RecordingStream {
    /// A stream of application `app_id` into `sink`. With `columns`, temporal scalars and
    /// transforms are kept and sent as columns at each flush (for a recording written
    /// whole, not for a live view that flushes every step).
    pub fn new(app_id: &str, sink: Sink, columns: bool) -> Result<RecordingStream, ViewerError> {
        let (kind, target) = match &sink {
            Sink::File(p) => ("save", Some(p.to_string_lossy().into_owned())),
            Sink::Connect(url) => ("connect", url.clone()),
        };
        let py = with_python("opening a rerun recording stream", |py| {
            let m = import_module(py, &VIEWER)?;
            Ok(m.getattr("Stream")?
                .call1((app_id, kind, target, columns))?
                .unbind())
        })
        .map_err(python)?;
        Ok(RecordingStream {
            inner: Mutex::new(Inner {
                py,
                pending: Vec::with_capacity(BATCH),
            }),
        })
    }

    /// A stream writing to `path` (.rrd).
    pub fn save(app_id: &str, path: &Path) -> Result<RecordingStream, ViewerError> {
        Self::new(app_id, Sink::File(path.to_path_buf()), true)
    }

    /// Buffers `cmd`; a full buffer is sent unless `may_send` is false (a time command only
    /// buffers, so that a failure to send is always returned by a log or a flush).
    fn push(&self, cmd: Cmd, may_send: bool) -> Result<(), ViewerError> {
        let mut inner = self.inner.lock().unwrap_or_else(|e| e.into_inner());
        inner.pending.push(cmd);
        if may_send && inner.pending.len() >= BATCH {
            Self::send_batch(&mut inner)?;
        }
        Ok(())
    }

    fn send_batch(inner: &mut Inner) -> Result<(), ViewerError> {
        if inner.pending.is_empty() {
            return Ok(());
        }
        let cmds = std::mem::take(&mut inner.pending);
        let stream = &inner.py;
        with_python("logging to rerun", |py| {
            let items = cmds
                .iter()
                .map(|c| c.to_py(py))
                .collect::<PyResult<Vec<_>>>()?;
            stream
                .bind(py)
                .call_method1("apply", (PyList::new(py, items)?,))?;
            Ok(())
        })
        .map_err(python)
    }

    /// The time on a sequence timeline, for what is logged next.
    pub fn set_time_sequence(&self, timeline: &str, value: i64) {
        let _ = self.push(Cmd::Seq(timeline.to_string(), value), false);
    }

    /// The time on a duration timeline, in seconds.
    pub fn set_duration_secs(&self, timeline: &str, secs: f64) {
        let _ = self.push(Cmd::Dur(timeline.to_string(), secs), false);
    }

    /// Logs `arch` at `entity` at the current time.
    pub fn log(&self, entity: impl Into<String>, arch: Arch) -> Result<(), ViewerError> {
        self.push(
            Cmd::Log {
                entity: entity.into(),
                is_static: false,
                arch,
            },
            true,
        )
    }

    /// Logs `arch` at `entity` for all times.
    pub fn log_static(&self, entity: impl Into<String>, arch: Arch) -> Result<(), ViewerError> {
        self.push(
            Cmd::Log {
                entity: entity.into(),
                is_static: true,
                arch,
            },
            true,
        )
    }

    /// Sends a blueprint (`crate::blueprint`, as JSON).
    pub fn send_blueprint(
        &self,
        json: String,
        make_active: bool,
        make_default: bool,
    ) -> Result<(), ViewerError> {
        self.push(
            Cmd::Blueprint {
                json,
                make_active,
                make_default,
            },
            true,
        )
    }

    /// Hands everything buffered to the rerun-sdk stream, which sends it on in the background
    /// (the live view does this every step; [`Self::flush`] also waits for the sink).
    pub fn send(&self) -> Result<(), ViewerError> {
        let mut inner = self.inner.lock().unwrap_or_else(|e| e.into_inner());
        Self::send_batch(&mut inner)
    }

    /// Sends everything buffered into the recording and flushes it to its sink, waiting until
    /// the sink has everything (a file is complete).
    pub fn flush(&self) -> Result<(), ViewerError> {
        let mut inner = self.inner.lock().unwrap_or_else(|e| e.into_inner());
        Self::send_batch(&mut inner)?;
        let stream = &inner.py;
        with_python("flushing the rerun recording", |py| {
            stream.bind(py).call_method0("flush")?;
            Ok(())
        })
        .map_err(python)
    }
}

impl Drop for RecordingStream {
    fn drop(&mut self) {
        let _ = self.flush();
    }
}
