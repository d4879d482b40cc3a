//! A run directory:
//!
//! ```text
//! runs/<name>/
//!   config.toml        the resolved configuration (task, demos, every method parameter)
//!   metrics.csv        one row per epoch (columns: the fields of `metrics::EpochMetrics`)
//!   curve.png, curve.svg   test and train success per epoch
//!   checkpoint/        the latest complete state, enough to resume exactly:
//!     state.json       progress, history, RNG state, the sampler's and curriculum's state
//!     agent.json       actor, critic, targets, normalisers
//!     actor_adam.bin, critic_adam.bin   Adam states
//!     replay.bin       the agent's replay
//!     (the method's)   e.g. demos.bin (DDPGfD); gail.json, disc.json, disc_adam.bin,
//!                      expert.bin (Goal-GAIL); r_e.json (Goal-SGAIL)
//!   policy.json        actor + normalisers + spec, for `dexlfd rollout` and `dexlfd eval`
//! ```
//!
//! A checkpoint is written into `checkpoint.tmp/` and renamed over `checkpoint/`, so a killed
//! run resumes from the last complete epoch. Checkpoints of the burn engine (Adam states in
//! `actor_opt.bin`, `critic_opt.bin`, `disc_opt.bin`; dexlfd up to d918aaa) cannot be resumed:
//! they get an error that says so ([`burn_checkpoint_message`]).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::agent::engine::{Role, BURN_OPTIMIZER_FILES, OPTIMIZER_FILES};
use crate::agent::{Agent, AgentState};
use crate::core::error::{read_json, write_json, TrainError};
use crate::core::metrics::{self, EpochMetrics};
use crate::core::normalizer::Normalizer;
use crate::core::replay::{read_episodes, write_episodes, ReplayBuffer};
use crate::nn::nets::LayerParams;
use crate::trainer::{Parts, TrainConfig, TrainState};
use dexlfd_sim::EnvSpec;

/// `config.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunConfig {
    /// Task name for `dexlfd_sim::make`.
    pub task: String,
    /// The task's configuration (JSON text; empty for the defaults).
    #[serde(default)]
    pub task_config: String,
    /// The demonstration dataset, if any.
    #[serde(default)]
    pub demos: Option<PathBuf>,
    /// Environment worker processes (0: in process).
    #[serde(default)]
    pub workers: usize,
    /// The name `dexlfd compare` groups this run under (default: the method's name), e.g. to
    /// tell one method trained on two demo sets apart.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
    pub train: TrainConfig,
}

#[derive(Debug, Serialize, Deserialize)]
struct Progress {
    epoch: usize,
    env_steps: usize,
    updates: usize,
    wall_secs: f64,
    history: Vec<EpochMetrics>,
    rng: rand_chacha::ChaCha8Rng,
    spec: EnvSpec,
    config: TrainConfig,
    #[serde(default)]
    sampler: serde_json::Value,
    #[serde(default)]
    curriculum: serde_json::Value,
}

fn err(path: &Path, e: impl std::fmt::Display) -> TrainError {
    TrainError::Run(format!("{}: {e}", path.display()))
}

/// Creates `dir` with its `config.toml` (refusing an existing run unless `resume`).
pub fn create(dir: &Path, config: &RunConfig) -> Result<(), TrainError> {
    if dir.join("config.toml").exists() {
        return Err(TrainError::Run(format!(
            "{} already holds a run; pass --resume to continue it, or choose another --out",
            dir.display()
        )));
    }
    std::fs::create_dir_all(dir).map_err(|e| err(dir, e))?;
    write_config(dir, config)?;
    rewrite_metrics(dir, &[])
}

/// (Re)writes `dir/config.toml`.
pub fn write_config(dir: &Path, config: &RunConfig) -> Result<(), TrainError> {
    let text = toml::to_string_pretty(config).map_err(|e| err(dir, e))?;
    std::fs::write(dir.join("config.toml"), text).map_err(|e| err(dir, e))
}

/// Writes `metrics.csv` anew with exactly these rows (on resume: the checkpoint's history).
pub fn rewrite_metrics(dir: &Path, rows: &[EpochMetrics]) -> Result<(), TrainError> {
    metrics::write(&dir.join("metrics.csv"), rows)
}

/// Reads `dir/config.toml`.
pub fn read_config(dir: &Path) -> Result<RunConfig, TrainError> {
    let p = dir.join("config.toml");
    let text = std::fs::read_to_string(&p).map_err(|e| err(&p, e))?;
    let c: RunConfig = toml::from_str(&text).map_err(|e| err(&p, e))?;
    c.train.check_keys().map_err(|e| err(&p, e))?;
    Ok(c)
}

/// Parses a configuration file given with `--config` (TOML, fields of [`TrainConfig`]).
pub fn parse_train_config(path: &Path) -> Result<TrainConfig, TrainError> {
    let text = std::fs::read_to_string(path).map_err(|e| err(path, e))?;
    let c: TrainConfig = toml::from_str(&text).map_err(|e| err(path, e))?;
    c.check_keys().map_err(|e| err(path, e))?;
    Ok(c)
}

/// Appends an epoch's row to `metrics.csv`.
pub fn append_metrics(dir: &Path, m: &EpochMetrics) -> Result<(), TrainError> {
    metrics::append(&dir.join("metrics.csv"), m)
}

/// Reads `metrics.csv` back (an error names the file and line of what does not parse).
pub fn read_metrics(dir: &Path) -> Result<Vec<EpochMetrics>, TrainError> {
    metrics::read(&dir.join("metrics.csv"))
}

/// Writes the checkpoint of `state` into `dir/checkpoint/` (atomically) and the policy.
pub fn save_checkpoint(dir: &Path, state: &TrainState) -> Result<(), TrainError> {
    let tmp = dir.join("checkpoint.tmp");
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp).map_err(|e| err(&tmp, e))?;
    }
    std::fs::create_dir_all(&tmp).map_err(|e| err(&tmp, e))?;
    write_json(
        &tmp.join("state.json"),
        &Progress {
            epoch: state.epoch,
            env_steps: state.env_steps,
            updates: state.updates,
            wall_secs: state.wall_secs,
            history: state.history.clone(),
            rng: state.rng.clone(),
            spec: state.spec.clone(),
            config: state.config.clone(),
            sampler: state.sampler.state(),
            curriculum: state.curriculum.state(),
        },
    )?;
    write_json(&tmp.join("agent.json"), &state.agent.state())?;
    state
        .agent
        .save_optimizers(&tmp)
        .map_err(|e| err(&tmp, e))?;
    write_episodes(&tmp.join("replay.bin"), state.replay.episodes().iter())
        .map_err(|e| err(&tmp, e))?;
    state.method.save(&tmp)?;
    let ck = dir.join("checkpoint");
    if ck.exists() {
        std::fs::remove_dir_all(&ck).map_err(|e| err(&ck, e))?;
    }
    std::fs::rename(&tmp, &ck).map_err(|e| err(&ck, e))?;
    let epoch = Some(state.epoch);
    if state.config.keep_policies {
        let p = policy_of_epoch(dir, state.epoch);
        std::fs::create_dir_all(p.parent().expect("a file in policies/"))
            .map_err(|e| err(&p, e))?;
        save_policy(&p, &state.agent, &state.spec, epoch)?;
    }
    save_policy(&dir.join("policy.json"), &state.agent, &state.spec, epoch)
}

/// Where a run that keeps its policies (`keep_policies`) has the one of `epoch`:
/// `policies/epoch-NNN.json`.
pub fn policy_of_epoch(dir: &Path, epoch: usize) -> PathBuf {
    dir.join("policies").join(format!("epoch-{epoch:03}.json"))
}

/// Rebuilds the training state of a built-in method from `dir/checkpoint/`.
pub fn load_checkpoint(dir: &Path) -> Result<TrainState, TrainError> {
    load_checkpoint_with(dir, Parts::builtin)
}

/// Rebuilds the training state from `dir/checkpoint/` with the parts `parts` makes from the
/// run's configuration (a method, sampler or curriculum of your own).
pub fn load_checkpoint_with(
    dir: &Path,
    parts: impl FnOnce(&TrainConfig, &EnvSpec) -> Result<Parts, TrainError>,
) -> Result<TrainState, TrainError> {
    let ck = dir.join("checkpoint");
    let p: Progress = read_json(&ck.join("state.json"))?;
    if !ck.join(OPTIMIZER_FILES[0]).exists() && ck.join(BURN_OPTIMIZER_FILES[0]).exists() {
        return Err(TrainError::Run(
            crate::agent::engine::burn_checkpoint_message(&ck),
        ));
    }
    let parts = parts(&p.config, &p.spec)?;
    let mut state = TrainState::new_empty(p.config.clone(), p.spec.clone(), parts);
    state
        .agent
        .load_state(&read_json::<AgentState>(&ck.join("agent.json"))?);
    state.agent.load_optimizers(&ck).map_err(|e| err(&ck, e))?;
    let mut replay = ReplayBuffer::new(state.agent.params.buffer_size);
    for e in read_episodes(&ck.join("replay.bin")).map_err(|e| err(&ck, e))? {
        replay.push(e);
    }
    state.replay = replay;
    state.method.load(&ck)?;
    state
        .sampler
        .load_state(&p.sampler)
        .map_err(|e| err(&ck.join("state.json"), e))?;
    state
        .curriculum
        .load_state(&p.curriculum)
        .map_err(|e| err(&ck.join("state.json"), e))?;
    state.rng = p.rng;
    state.epoch = p.epoch;
    state.env_steps = p.env_steps;
    state.updates = p.updates;
    state.wall_secs = p.wall_secs;
    state.history = p.history;
    Ok(state)
}

/// A trained policy on its own.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Policy {
    pub spec: EnvSpec,
    pub actor: Vec<LayerParams>,
    pub o_norm: Normalizer,
    pub g_norm: Normalizer,
    pub clip_obs: f64,
    /// Epochs trained when it was saved (absent in files of earlier versions).
    #[serde(default)]
    pub epoch: Option<usize>,
}

pub fn save_policy(
    path: &Path,
    agent: &Agent,
    spec: &EnvSpec,
    epoch: Option<usize>,
) -> Result<(), TrainError> {
    write_json(
        path,
        &Policy {
            epoch,
            spec: spec.clone(),
            actor: agent.layers(Role::Actor),
            o_norm: agent.o_norm.clone(),
            g_norm: agent.g_norm.clone(),
            clip_obs: agent.params.clip_obs,
        },
    )
}

/// Loads `policy.json` of a run (or a path to the file) into an agent that can act.
pub fn load_policy(path: &Path) -> Result<Agent, TrainError> {
    load_policy_file(path).map(|p| p.agent)
}

/// A policy file loaded: the agent that acts, the task it was trained on, and the epochs it
/// was trained (when the file says).
pub struct LoadedPolicy {
    pub agent: Agent,
    pub spec: EnvSpec,
    pub epoch: Option<usize>,
}

/// [`load_policy`], with what the file says about the policy.
pub fn load_policy_file(path: &Path) -> Result<LoadedPolicy, TrainError> {
    let file = if path.is_dir() {
        path.join("policy.json")
    } else {
        path.to_path_buf()
    };
    if !file.is_file() {
        return Err(TrainError::Run(format!(
            "{}: no policy.json (train a run first, or pass a run directory)",
            path.display()
        )));
    }
    let p: Policy = read_json(&file)?;
    let mut agent = Agent::new(
        &p.spec,
        crate::agent::DdpgParams {
            clip_obs: p.clip_obs,
            ..Default::default()
        },
        0,
    );
    agent.set_layers(Role::Actor, &p.actor);
    agent.o_norm = p.o_norm;
    agent.g_norm = p.g_norm;
    Ok(LoadedPolicy {
        agent,
        spec: p.spec,
        epoch: p.epoch,
    })
}
