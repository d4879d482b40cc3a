//! `dexlfd._native`: the extension module behind the `dexlfd` Python package.
//!
//! It is loaded by the interpreter that imports `dexlfd`; every Python call dexlfd makes from
//! here (PyBullet, MediaPipe) goes to that interpreter (`dexlfd_python::runtime` adopts it),
//! never a second one. The module is deliberately thin: plain values in and out (lists,
//! `bytearray`s with their shapes), and the Python package (`python/dexlfd/`) turns them into
//! Gymnasium spaces and NumPy arrays. Errors become Python exceptions carrying the message the
//! CLI prints for the same failure.

use std::path::PathBuf;

use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::{PyByteArray, PyDict, PyTuple};

use dexlfd_datasets::{DatasetReader, Episode};
use dexlfd_retarget::filter::FilterConfig;
use dexlfd_retarget::retargeter::{InvalidFramePolicy, WristMode};
use dexlfd_retarget::{HandKeypoints, Handedness, Method, RetargetConfig, Retargeter};
use dexlfd_sim::env::GoalEnv;
use dexlfd_teleop::keypoints::HandFrame;
use dexlfd_teleop::pipeline::RetargetPipeline;

create_exception!(
    _native,
    DexlfdError,
    PyException,
    "Base class of dexlfd's errors."
);
create_exception!(
    _native,
    EnvError,
    DexlfdError,
    "An environment could not be made or stepped."
);
create_exception!(
    _native,
    DatasetError,
    DexlfdError,
    "A dataset could not be read."
);
create_exception!(
    _native,
    RetargetError,
    DexlfdError,
    "A hand frame could not be retargeted."
);

fn env_err(e: impl std::fmt::Display) -> PyErr {
    EnvError::new_err(e.to_string())
}

fn dataset_err(e: impl std::fmt::Display) -> PyErr {
    DatasetError::new_err(e.to_string())
}

fn retarget_err(e: impl std::fmt::Display) -> PyErr {
    RetargetError::new_err(e.to_string())
}

/// `(bytearray of little-endian f64, shape)`: the Python side views it with `np.frombuffer`.
fn f64_array<'py>(py: Python<'py>, data: &[f64], shape: &[usize]) -> PyResult<Bound<'py, PyTuple>> {
    debug_assert_eq!(data.len(), shape.iter().product::<usize>());
    let bytes: Vec<u8> = data.iter().flat_map(|x| x.to_le_bytes()).collect();
    (PyByteArray::new(py, &bytes), shape.to_vec()).into_pyobject(py)
}

fn bool_array<'py>(py: Python<'py>, data: &[bool]) -> PyResult<Bound<'py, PyTuple>> {
    let bytes: Vec<u8> = data.iter().map(|&b| b as u8).collect();
    (PyByteArray::new(py, &bytes), vec![data.len()]).into_pyobject(py)
}

/// One dexlfd task (`dexlfd_sim::registry::make`).
#[pyclass(unsendable, module = "dexlfd._native")]
struct Env {
    inner: Box<dyn GoalEnv>,
}

type ObsTuple = (Vec<f64>, Vec<f64>, Vec<f64>);

/// `(joints, action, loss, iterations, converged, held)` of one retargeted frame.
type FrameTuple = (Vec<f64>, Vec<f64>, f64, usize, bool, bool);

#[pymethods]
impl Env {
    /// `task` as `dexlfd env` names it; `config_json`: the task's configuration (JSON object).
    #[new]
    #[pyo3(signature = (task, config_json = None))]
    fn new(task: &str, config_json: Option<&str>) -> PyResult<Self> {
        let config: serde_json::Value = match config_json {
            Some(s) => serde_json::from_str(s)
                .map_err(|e| env_err(format!("{task}: the configuration is not JSON: {e}")))?,
            None => serde_json::Value::Null,
        };
        let inner = dexlfd_sim::registry::make(task, &config).map_err(env_err)?;
        Ok(Env { inner })
    }

    /// The task's spec as a JSON string (`dexlfd_sim::env::EnvSpec`).
    fn spec_json(&self) -> PyResult<String> {
        serde_json::to_string(self.inner.spec()).map_err(env_err)
    }

    /// Starts an episode: `(observation, achieved_goal, desired_goal)`.
    fn reset(&mut self, seed: u64) -> PyResult<ObsTuple> {
        let o = self.inner.reset(seed).map_err(env_err)?;
        Ok((o.observation, o.achieved_goal, o.desired_goal))
    }

    /// `((observation, achieved_goal, desired_goal), reward, is_success, terminated, truncated)`.
    fn step(&mut self, action: Vec<f64>) -> PyResult<(ObsTuple, f64, bool, bool, bool)> {
        let s = self.inner.step(&action).map_err(env_err)?;
        Ok((
            (s.obs.observation, s.obs.achieved_goal, s.obs.desired_goal),
            s.reward,
            s.info.is_success,
            s.info.terminated,
            s.info.truncated,
        ))
    }

    /// Rewards of `n` goal pairs, given as `n * goal_dim` numbers each (row-major).
    fn compute_rewards(&self, achieved: Vec<f64>, desired: Vec<f64>) -> PyResult<Vec<f64>> {
        let g = self.inner.spec().goal_dim;
        if achieved.len() != desired.len() || g == 0 || !achieved.len().is_multiple_of(g) {
            return Err(env_err(format!(
                "compute_reward: {} achieved and {} desired numbers are not pairs of {g}-number goals",
                achieved.len(),
                desired.len()
            )));
        }
        Ok(achieved
            .chunks(g)
            .zip(desired.chunks(g))
            .map(|(a, d)| self.inner.compute_reward(a, d))
            .collect())
    }

    /// An RGB image: `(bytearray, (height, width, 3))`.
    fn render<'py>(
        &mut self,
        py: Python<'py>,
        width: usize,
        height: usize,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let img = self.inner.render(width, height).map_err(env_err)?;
        (
            PyByteArray::new(py, &img.rgb),
            vec![img.height, img.width, 3],
        )
            .into_pyobject(py)
    }
}

/// A dexlfd demo dataset (`dexlfd_datasets::DatasetReader`).
#[pyclass(module = "dexlfd._native")]
struct Dataset {
    reader: DatasetReader,
}

#[pymethods]
impl Dataset {
    #[new]
    fn new(path: PathBuf) -> PyResult<Self> {
        Ok(Dataset {
            reader: DatasetReader::open(&path).map_err(dataset_err)?,
        })
    }

    fn __len__(&self) -> usize {
        self.reader.len()
    }

    /// `dataset.json` as a JSON string.
    fn index_json(&self) -> PyResult<String> {
        serde_json::to_string(self.reader.index()).map_err(dataset_err)
    }

    /// Episode `i`: a dict of arrays (`(bytearray, shape)` pairs) and metadata.
    fn episode<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyDict>> {
        if i >= self.reader.len() {
            return Err(pyo3::exceptions::PyIndexError::new_err(format!(
                "episode {i} out of range (the dataset has {})",
                self.reader.len()
            )));
        }
        let ep = self.reader.episode(i).map_err(dataset_err)?;
        episode_dict(py, &ep)
    }

    /// Episode `i`'s camera frames (`--render`), decoded: `(bytearray of RGB bytes,
    /// [steps + 1, height, width, 3])`, or `None` when the episode was recorded without them.
    fn camera<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Option<Bound<'py, PyTuple>>> {
        if i >= self.reader.len() {
            return Err(pyo3::exceptions::PyIndexError::new_err(format!(
                "episode {i} out of range (the dataset has {})",
                self.reader.len()
            )));
        }
        let (ep, viz) = self.reader.episode_with_viz(i).map_err(dataset_err)?;
        let path = &ep.path;
        let recorded = viz.iter().filter(|f| f.image.is_some()).count();
        if recorded == 0 {
            return Ok(None);
        }
        if recorded != viz.len() {
            return Err(dataset_err(format!(
                "{}: camera frames at {recorded} of {} steps",
                path.display(),
                viz.len()
            )));
        }
        let mut rgb = Vec::new();
        let mut size = None;
        for (k, f) in viz.iter().enumerate() {
            let im = f.image.as_ref().expect("counted above");
            let frame = image::load_from_memory(&im.data)
                .map_err(|e| {
                    dataset_err(format!(
                        "{}: camera frame {k} ({}): {e}",
                        path.display(),
                        im.format
                    ))
                })?
                .to_rgb8();
            let dims = frame.dimensions();
            if *size.get_or_insert(dims) != dims {
                return Err(dataset_err(format!(
                    "{}: camera frame {k} is {} x {}, the first {} x {}",
                    path.display(),
                    dims.0,
                    dims.1,
                    size.unwrap().0,
                    size.unwrap().1
                )));
            }
            rgb.extend_from_slice(frame.as_raw());
        }
        let (w, h) = size.expect("at least one frame");
        let shape = vec![viz.len(), h as usize, w as usize, 3];
        Ok(Some((PyByteArray::new(py, &rgb), shape).into_pyobject(py)?))
    }
}

pub fn episode_dict<'py>(py: Python<'py>, ep: &Episode) -> PyResult<Bound<'py, PyDict>> {
    let a = ep.to_arrays().map_err(dataset_err)?;
    let t = a.len();
    let d = PyDict::new(py);
    d.set_item(
        "observations",
        f64_array(py, &a.observations, &[t + 1, a.obs_dim])?,
    )?;
    d.set_item(
        "achieved_goals",
        f64_array(py, &a.achieved_goals, &[t + 1, a.goal_dim])?,
    )?;
    d.set_item(
        "desired_goals",
        f64_array(py, &a.desired_goals, &[t, a.goal_dim])?,
    )?;
    d.set_item("actions", f64_array(py, &a.actions, &[t, a.action_dim])?)?;
    d.set_item("rewards", f64_array(py, &a.rewards, &[t])?)?;
    let steps = &ep.steps[1..];
    d.set_item(
        "successes",
        bool_array(py, &steps.iter().map(|s| s.success).collect::<Vec<_>>())?,
    )?;
    d.set_item(
        "terminations",
        bool_array(py, &steps.iter().map(|s| s.terminated).collect::<Vec<_>>())?,
    )?;
    d.set_item(
        "truncations",
        bool_array(py, &steps.iter().map(|s| s.truncated).collect::<Vec<_>>())?,
    )?;
    d.set_item(
        "sim_time",
        f64_array(
            py,
            &ep.steps.iter().map(|s| s.sim_time).collect::<Vec<_>>(),
            &[t + 1],
        )?,
    )?;
    // Hand-side channels, where the episode has them (one row per record, reset included).
    for (name, rows) in [
        (
            "joint_targets",
            ep.steps
                .iter()
                .map(|s| &s.joint_targets)
                .collect::<Vec<_>>(),
        ),
        (
            "joint_positions",
            ep.steps.iter().map(|s| &s.joint_positions).collect(),
        ),
    ] {
        let width = rows.first().map(|r| r.len()).unwrap_or(0);
        if width > 0 && rows.iter().all(|r| r.len() == width) {
            let flat: Vec<f64> = rows
                .iter()
                .flat_map(|r| r.iter().map(|&x| f64::from(x)))
                .collect();
            d.set_item(name, f64_array(py, &flat, &[t + 1, width])?)?;
        }
    }
    if ep.steps.iter().any(|s| s.human_keypoints.is_some()) {
        // NaN where no hand was tracked.
        let flat: Vec<f64> = ep
            .steps
            .iter()
            .flat_map(|s| match &s.human_keypoints {
                Some(k) if k.len() == 63 => k.iter().map(|&x| f64::from(x)).collect::<Vec<_>>(),
                _ => vec![f64::NAN; 63],
            })
            .collect();
        d.set_item("keypoints", f64_array(py, &flat, &[t + 1, 21, 3])?)?;
    }
    let meta = PyDict::new(py);
    meta.set_item("task", &ep.task)?;
    meta.set_item("dt_secs", ep.dt_secs)?;
    meta.set_item("success", ep.success)?;
    meta.set_item("return", ep.return_)?;
    meta.set_item("seed", ep.meta.seed)?;
    meta.set_item("source_kind", &ep.meta.source_kind)?;
    meta.set_item("source_path", &ep.meta.source_path)?;
    meta.set_item("source_hash", &ep.meta.source_hash)?;
    meta.set_item("operator", &ep.meta.operator)?;
    meta.set_item("hindsight_goals", ep.meta.hindsight_goals)?;
    meta.set_item("extra", ep.meta.extra.clone())?;
    meta.set_item("env_config_json", ep.env_config_json.clone())?;
    meta.set_item("file", ep.path.to_string_lossy().into_owned())?;
    d.set_item("metadata", meta)?;
    Ok(d)
}

/// The filter -> retarget pipeline of `dexlfd retarget` and `dexlfd record`.
#[pyclass(unsendable, name = "Retargeter", module = "dexlfd._native")]
struct PyRetargeter {
    pipeline: RetargetPipeline,
    handedness: Handedness,
}

#[pymethods]
impl PyRetargeter {
    #[new]
    #[pyo3(signature = (method = "vector", scale = dexlfd_retarget::retargeter::DEFAULT_SCALE, filter = "one-euro", wrist = "neutral", hand = "right", hold_missing = true))]
    fn new(
        method: &str,
        scale: f64,
        filter: &str,
        wrist: &str,
        hand: &str,
        hold_missing: bool,
    ) -> PyResult<Self> {
        let method: Method = method.parse().map_err(retarget_err)?;
        let filter: FilterConfig = filter.parse().map_err(retarget_err)?;
        let wrist: WristMode = wrist.parse().map_err(retarget_err)?;
        let handedness = match hand {
            "right" => Handedness::Right,
            "left" => Handedness::Left,
            other => {
                return Err(retarget_err(format!(
                    "unknown hand '{other}' (right, left)"
                )))
            }
        };
        if !(scale.is_finite() && scale > 0.0) {
            return Err(retarget_err(format!(
                "the scale must be positive, not {scale}"
            )));
        }
        let hand_model =
            dexlfd_sim::robot::shadow_model(&Default::default()).map_err(retarget_err)?;
        let config = RetargetConfig {
            method,
            scale,
            wrist,
            invalid_frames: if hold_missing {
                InvalidFramePolicy::HoldLast
            } else {
                InvalidFramePolicy::Error
            },
            ..Default::default()
        };
        let retargeter = Retargeter::new(&hand_model.model, config).map_err(retarget_err)?;
        Ok(PyRetargeter {
            pipeline: RetargetPipeline::new(retargeter, filter),
            handedness,
        })
    }

    /// One frame: 63 numbers (21 keypoints x, y, z; metres) or `None` for a frame without a
    /// hand. Returns `(joints[24], action[20], loss, iterations, converged, held)`.
    #[pyo3(signature = (keypoints, t_secs))]
    fn retarget(&mut self, keypoints: Option<Vec<f64>>, t_secs: f64) -> PyResult<FrameTuple> {
        let hand = match keypoints {
            Some(k) => Some(HandKeypoints::from_flat(&k, self.handedness).map_err(retarget_err)?),
            None => None,
        };
        let frame = HandFrame {
            t_secs,
            confidence: if hand.is_some() { 1.0 } else { 0.0 },
            hand,
        };
        let r = self.pipeline.process(&frame).map_err(retarget_err)?;
        Ok((
            r.joints,
            r.action,
            r.loss,
            r.iterations,
            r.converged,
            r.held,
        ))
    }

    /// Calibrates scale and wrist reference on frames of an open, flat hand (each 63 numbers);
    /// returns `(scale, frames used)`.
    fn calibrate(&mut self, frames: Vec<Vec<f64>>) -> PyResult<(f64, usize)> {
        let hands = frames
            .iter()
            .map(|k| HandKeypoints::from_flat(k, self.handedness))
            .collect::<Result<Vec<_>, _>>()
            .map_err(retarget_err)?;
        let cal = self
            .pipeline
            .retargeter
            .calibrate(&hands)
            .map_err(retarget_err)?;
        Ok((cal.scale, cal.frames))
    }

    /// Forgets the previous solution and the filter's state (a new take).
    fn reset(&mut self) {
        self.pipeline.retargeter.reset();
        self.pipeline.filter.reset();
    }

    /// The 24 joint names in the order of `joints`.
    #[staticmethod]
    fn joint_names() -> Vec<String> {
        dexlfd_robot::shadow::JOINT_NAMES
            .iter()
            .map(|s| s.to_string())
            .collect()
    }
}

/// The Gymnasium ids `import dexlfd` registers, with their dexlfd tasks (also the ids
/// `dexlfd dataset export --format minari` records, and `import` reads back).
pub const GYM_IDS: &[(&str, &str)] = &[
    ("dexlfd/PointReach-v0", "point-reach"),
    ("dexlfd/PointPush-v0", "point-push"),
    ("dexlfd/ShadowBlockRotateZ-v0", "shadow-block-rotate-z"),
    (
        "dexlfd/ShadowBlockRotateParallel-v0",
        "shadow-block-rotate-parallel",
    ),
    ("dexlfd/ShadowBlockRotateXYZ-v0", "shadow-block-rotate-xyz"),
    ("dexlfd/ShadowBlockThesis-v0", "shadow-block-thesis"),
    ("dexlfd/ShadowReach-v0", "shadow-reach"),
];

/// [`GYM_IDS`] as `(id, task)` pairs.
#[pyfunction]
fn gym_ids() -> Vec<(String, String)> {
    GYM_IDS
        .iter()
        .map(|(g, t)| (g.to_string(), t.to_string()))
        .collect()
}

/// The task names `dexlfd` knows.
#[pyfunction]
fn tasks() -> Vec<String> {
    dexlfd_sim::registry::TASKS
        .iter()
        .map(|s| s.to_string())
        .collect()
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Env>()?;
    m.add_class::<Dataset>()?;
    m.add_class::<PyRetargeter>()?;
    m.add_function(wrap_pyfunction!(tasks, m)?)?;
    m.add_function(wrap_pyfunction!(gym_ids, m)?)?;
    m.add("DexlfdError", m.py().get_type::<DexlfdError>())?;
    m.add("EnvError", m.py().get_type::<EnvError>())?;
    m.add("DatasetError", m.py().get_type::<DatasetError>())?;
    m.add("RetargetError", m.py().get_type::<RetargetError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
