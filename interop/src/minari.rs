//! `dexlfd dataset export|import --format minari`: dexlfd datasets to and from Minari
//! (Farama's offline-RL dataset format), through the `minari` package of the venv
//! (`python/dexlfd_py/minari_io.py`).
//!
//! Export writes every episode's goal-env observations (a dict of `observation`,
//! `achieved_goal`, `desired_goal`; observation t carries the goal in force when action t was
//! taken), actions, rewards, terminations and truncations, with `is_success` in the infos, as
//! Minari's arrow storage. Import reads such episodes back and writes them as a dexlfd dataset
//! of the task (`DemoWriter`: rewards and successes are the task's own for the episode's goals).

use std::path::Path;

use anyhow::{bail, Context as _};
use dexlfd_datasets::{DatasetReader, EpisodeArrays};
use dexlfd_imitation::core::demos::DemoWriter;
use dexlfd_imitation::core::replay::EpisodeData;
use dexlfd_native::GYM_IDS;
use dexlfd_python::{import_module, with_python, Module};
use pyo3::prelude::*;
use pyo3::types::PyList;

use dexlfd_imitation::experiment::Progress;

const MINARI_IO: Module = Module {
    name: "dexlfd_minari_io",
    file: "python/dexlfd_py/minari_io.py",
    code: include_str!("../../python/dexlfd_py/minari_io.py"),
};

pub fn export(
    dir: &Path,
    out: &Path,
    id: Option<String>,
    progress: &mut dyn Progress,
) -> anyhow::Result<()> {
    let reader = DatasetReader::open(dir).with_context(|| format!("dataset {}", dir.display()))?;
    if reader.is_empty() {
        bail!("dataset {} has no episodes to export", dir.display());
    }
    let id = match id {
        Some(id) => id,
        None => {
            let name = std::fs::canonicalize(dir)?
                .file_name()
                .map(|n| n.to_string_lossy().replace(['_', ' ', '.'], "-"))
                .unwrap_or_else(|| "dataset".into());
            format!("dexlfd/{name}-v0")
        }
    };
    let index = reader.index();
    // The task's spec where dexlfd knows the task; else (synthetic datasets) the dataset's own
    // sizes, with unbounded actions.
    let spec = match dexlfd_sim::registry::make(&index.task, &index.env_config) {
        Ok(env) => serde_json::to_value(env.spec())?,
        Err(dexlfd_sim::env::SimError::UnknownTask { .. }) => serde_json::json!({
            "observation_dim": index.dims.observation,
            "goal_dim": index.dims.goal,
            "action_dim": index.dims.action,
            "max_action": f64::INFINITY,
        }),
        Err(e) => return Err(e).with_context(|| format!("the dataset's task {}", index.task)),
    };
    let spec = serde_json::to_string(&spec)?;
    let env_id = gym_id(&index.task);
    let config = serde_json::to_string(&index.env_config)?;
    let target = out.join(&id);
    if target.exists() {
        bail!(
            "{} exists: the Minari dataset {id} is already there (choose another --id or --out)",
            target.display()
        );
    }
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let description = format!(
        "dexlfd dataset {} ({}, {} episodes)",
        dir.display(),
        index.task,
        reader.len()
    );
    progress.start(reader.len() as u64, 0, "episodes");
    let written: String = with_python("exporting to Minari", |py| {
        let episodes = PyList::empty(py);
        for (i, ep) in reader.episodes().enumerate() {
            let ep =
                ep.map_err(|e| dexlfd_native::DatasetError::new_err(format!("episode {i}: {e}")))?;
            episodes.append(dexlfd_native::episode_dict(py, &ep)?)?;
            progress.inc();
        }
        let m = import_module(py, &MINARI_IO)?;
        m.call_method1(
            "export",
            (
                out.to_string_lossy().into_owned(),
                &id,
                &spec,
                episodes,
                &description,
                env_id,
                &index.task,
                &config,
            ),
        )?
        .extract()
    })?;
    progress.finish();
    println!(
        "{} episodes -> Minari dataset {id} in {written} (load with MINARI_DATASETS_PATH={} and minari.load_dataset(\"{id}\"))",
        reader.len(),
        out.display()
    );
    Ok(())
}

/// The Gymnasium id Minari records for a task: `import dexlfd`'s for dexlfd's tasks,
/// Gymnasium-Robotics' own for `gym:` tasks.
fn gym_id(task: &str) -> Option<String> {
    if let Some(id) = task.strip_prefix("gym:") {
        return Some(id.to_string());
    }
    GYM_IDS
        .iter()
        .find(|(_, t)| *t == task)
        .map(|(g, _)| g.to_string())
}

/// The dexlfd task of a Gymnasium id (the inverse of [`gym_id`]; Gymnasium-Robotics ids
/// become `gym:` tasks).
fn task_of(env_id: &str) -> Option<String> {
    if let Some((_, t)) = GYM_IDS.iter().find(|(g, _)| *g == env_id) {
        return Some(t.to_string());
    }
    let robotics = [
        "Fetch",
        "HandReach",
        "HandManipulate",
        "AdroitHand",
        "PointMaze",
        "AntMaze",
    ];
    robotics
        .iter()
        .any(|p| env_id.starts_with(p))
        .then(|| format!("gym:{env_id}"))
}

fn f64s(pair: &Bound<'_, PyAny>) -> PyResult<(Vec<f64>, Vec<usize>)> {
    let (buf, shape): (Vec<u8>, Vec<usize>) = pair.extract()?;
    let data = buf
        .chunks_exact(8)
        .map(|b| f64::from_le_bytes(b.try_into().unwrap()))
        .collect();
    Ok((data, shape))
}

pub fn import(
    id: &str,
    root: &Path,
    task: Option<String>,
    task_config: Option<&str>,
    out: &Path,
) -> anyhow::Result<()> {
    if out.join("dataset.json").exists() {
        bail!(
            "{} is a dataset already; import into a new folder",
            out.display()
        );
    }
    type Raw = (Option<String>, String, Vec<(EpisodeArrays, i64, i64)>);
    let (env_id, env_config, episodes): Raw = with_python("reading a Minari dataset", |py| {
        let m = import_module(py, &MINARI_IO)?;
        let (env_id, env_config, eps): (Option<String>, String, Vec<Bound<'_, PyAny>>) = m
            .call_method1("read", (root.to_string_lossy().into_owned(), id))?
            .extract()?;
        let mut out = Vec::new();
        for ep in eps {
            let get = |k: &str| ep.get_item(k).and_then(|v| f64s(&v));
            let (observations, os) = get("observations")?;
            let (achieved_goals, gs) = get("achieved_goals")?;
            let (desired_goals, _) = get("desired_goals")?;
            let (actions, a_shape) = get("actions")?;
            let (rewards, _) = get("rewards")?;
            let a = EpisodeArrays {
                obs_dim: os.get(1).copied().unwrap_or(0),
                action_dim: a_shape.get(1).copied().unwrap_or(0),
                goal_dim: gs.get(1).copied().unwrap_or(0),
                observations,
                achieved_goals,
                desired_goals,
                actions,
                rewards,
                success: false,
            };
            let seed: i64 = ep.get_item("seed")?.extract()?;
            let n: i64 = ep.get_item("id")?.extract()?;
            out.push((a, seed, n));
        }
        Ok((env_id, env_config, out))
    })?;
    let task = match (task, env_id.as_deref()) {
        (Some(t), _) => t,
        (None, Some(e)) => match task_of(e) {
            Some(t) => t,
            None => bail!("{id}: its environment {e} is not a dexlfd task; pass --task"),
        },
        (None, None) => bail!("{id} names no environment; pass --task"),
    };
    // The configuration: --task-config, else the one the dataset's environment was made with.
    let config: serde_json::Value = match task_config {
        Some(c) => serde_json::from_str(c).context("--task-config is not JSON")?,
        None => match serde_json::from_str(&env_config)? {
            serde_json::Value::Object(m) if m.is_empty() => serde_json::Value::Null,
            v => v,
        },
    };
    let env = dexlfd_sim::registry::make(&task, &config)?;
    let spec = env.spec().clone();
    drop(env);
    let mut writer = DemoWriter::create_or_append(out, &spec, &config, false)?;
    let source = format!("minari:{id}");
    for (a, seed, n) in &episodes {
        let t = a.rewards.len();
        let dims = (a.obs_dim, a.goal_dim, a.action_dim);
        let want = (spec.observation_dim, spec.goal_dim, spec.action_dim);
        if dims != want
            || a.observations.len() != (t + 1) * a.obs_dim
            || a.achieved_goals.len() != (t + 1) * a.goal_dim
            || a.desired_goals.len() != t * a.goal_dim
            || a.actions.len() != t * a.action_dim
        {
            bail!(
                "{id}: episode {n} does not fit {task} (observation, goal, action sizes {dims:?}, the task's {want:?}; {t} steps)"
            );
        }
        let mut e = EpisodeData::from_arrays(a);
        let last = t.saturating_sub(1);
        e.success = t > 0
            && spec.is_success(
                &a.achieved_goals[t * a.goal_dim..(t + 1) * a.goal_dim],
                &a.desired_goals[last * a.goal_dim..(last + 1) * a.goal_dim],
            );
        let seed = if *seed >= 0 { *seed as u64 } else { *n as u64 };
        writer.write(&e, seed, "minari", &source)?;
    }
    println!(
        "{} episodes of Minari dataset {id} -> {} ({task})",
        episodes.len(),
        out.display()
    );
    Ok(())
}
