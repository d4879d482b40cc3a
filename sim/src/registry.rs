//! Environments by name.

use crate::env::{GoalEnv, SimError};
use crate::gym::{GymConfig, GymEnv};
use crate::point::{PointConfig, PointEnv, PointTask};
use crate::shadow::{RotateVariant, ShadowConfig, ShadowEnv, ShadowTask};

/// The task names `make` knows (plus `gym:<Gymnasium-Robotics id>`).
pub const TASKS: &[&str] = &[
    "point-reach",
    "point-push",
    "shadow-block-rotate-z",
    "shadow-block-rotate-parallel",
    "shadow-block-rotate-xyz",
    "shadow-block-rotate",
    "shadow-block-thesis",
    "shadow-reach",
    "gym:<id>",
];

/// The Shadow task a name stands for (`shadow-block-rotate` is the `xyz` variant).
pub fn shadow_task(name: &str) -> Option<ShadowTask> {
    Some(match name {
        "shadow-block-rotate-z" => ShadowTask::BlockRotate(RotateVariant::Z),
        "shadow-block-rotate-parallel" => ShadowTask::BlockRotate(RotateVariant::Parallel),
        "shadow-block-rotate-xyz" | "shadow-block-rotate" => {
            ShadowTask::BlockRotate(RotateVariant::Xyz)
        }
        "shadow-block-thesis" => ShadowTask::BlockRotate(RotateVariant::Thesis),
        "shadow-reach" => ShadowTask::Reach,
        _ => return None,
    })
}

pub(crate) fn parse<T: serde::de::DeserializeOwned + Default>(
    task: &str,
    config: &serde_json::Value,
) -> Result<T, SimError> {
    if config.is_null() {
        return Ok(T::default());
    }
    serde_json::from_value(config.clone()).map_err(|e| SimError::Config {
        task: task.into(),
        field: "config".into(),
        message: e.to_string(),
    })
}

/// A Shadow task's configuration: the task's own defaults ([`ShadowConfig::for_task`]) with
/// the fields `config` sets.
pub fn shadow_config(
    task: ShadowTask,
    config: &serde_json::Value,
) -> Result<ShadowConfig, SimError> {
    let mut base = serde_json::to_value(ShadowConfig::for_task(task)).expect("a config is JSON");
    match (config, &mut base) {
        (serde_json::Value::Null, _) => {}
        (serde_json::Value::Object(set), serde_json::Value::Object(fields)) => {
            fields.extend(set.iter().map(|(k, v)| (k.clone(), v.clone())));
        }
        _ => base = config.clone(),
    }
    parse::<ShadowConfig>(task.name(), &base)
}

/// Creates an environment. `config` is the task's configuration as JSON (`null` for the
/// defaults); unknown fields are an error.
pub fn make(task: &str, config: &serde_json::Value) -> Result<Box<dyn GoalEnv>, SimError> {
    if let Some(id) = task.strip_prefix("gym:") {
        return Ok(Box::new(GymEnv::with_config(
            id,
            &parse::<GymConfig>(task, config)?,
        )?));
    }
    if let Some(t) = shadow_task(task) {
        return Ok(Box::new(ShadowEnv::new(t, shadow_config(t, config)?)?));
    }
    let point = match task {
        "point-reach" => PointTask::Reach,
        "point-push" => PointTask::Push,
        _ => {
            return Err(SimError::UnknownTask {
                name: task.into(),
                known: TASKS.join(", "),
            })
        }
    };
    Ok(Box::new(PointEnv::new(
        point,
        parse::<PointConfig>(task, config)?,
    )?))
}

/// A second, in-process environment of `task` that replays recorded episodes to read the poses
/// of its scene model ([`GoalEnv::write_scene`]), for tasks that have one (`gym:`); `None`
/// for the others (the Shadow tasks record their link transforms themselves, the point tasks
/// have no scene).
pub fn scene_env(
    task: &str,
    config: &serde_json::Value,
) -> Result<Option<Box<dyn GoalEnv>>, SimError> {
    if task.starts_with("gym:") {
        return make(task, config).map(Some);
    }
    Ok(None)
}

/// Where scene models are cached: `<data dir>/scene` (next to the Shadow hand's `robot/`).
pub fn scene_cache() -> std::path::PathBuf {
    dexlfd_python::paths::data_dir().join("scene")
}
