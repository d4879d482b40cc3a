//! A trained policy's episodes as datasets: [`rollout`] keeps the successful ones until it has
//! N (demonstrations, optionally noisy: the thesis's sub-optimal RL demos), [`evaluate`] keeps
//! every test episode, successful or not, each marked in the index (`dexlfd eval`).

use std::path::{Path, PathBuf};

use rand::SeedableRng;

use super::train::{make_envs, task_config_value};
use super::Progress;
use crate::core::demos::DemoWriter;
use crate::trainer::collect;
use crate::trainer::run_dir::{self, RunConfig};
use crate::{agent::Agent, TrainError};

/// The run directory of a policy given as a run directory or its `policy.json`.
pub fn run_dir_of(policy: &Path) -> PathBuf {
    if policy.is_dir() {
        policy.to_path_buf()
    } else {
        policy.parent().map(Path::to_path_buf).unwrap_or_default()
    }
}

/// The policy of a run, with the run's configuration, checked against the task.
fn policy_and_config(policy: &Path) -> Result<(Agent, RunConfig), TrainError> {
    let dir = run_dir_of(policy);
    let cfg = run_dir::read_config(&dir).map_err(|e| {
        TrainError::Run(format!(
            "{} is not a run directory of dexlfd train ({e})",
            policy.display()
        ))
    })?;
    Ok((run_dir::load_policy(policy)?, cfg))
}

/// How to roll a policy out.
#[derive(Debug, Clone)]
pub struct RolloutOptions {
    /// Successful episodes to keep.
    pub episodes: usize,
    /// Gaussian action noise (fraction of the action range) and random-action probability.
    pub noise: f64,
    pub random_eps: f64,
    /// Give up after this many episodes in all.
    pub max_attempts: usize,
    /// First environment seed (episodes use seed, seed + 1, ...).
    pub seed: u64,
    pub workers: usize,
    /// Record the environment's camera frames too (`--render`; `gym:` tasks).
    pub render: bool,
}

/// What a rollout kept.
#[derive(Debug, Clone, PartialEq)]
pub struct RolloutSummary {
    pub kept: usize,
    pub tried: usize,
    /// Episodes in the dataset afterwards (it may have held some before).
    pub dataset_episodes: usize,
}

/// Rolls the policy out until `episodes` successes (or `max_attempts` episodes), recording
/// the successful ones into the dataset `out` (created, or appended to). What was recorded is
/// kept when the target is not reached; the summary says how far it got.
pub fn rollout(
    policy: &Path,
    out: &Path,
    o: &RolloutOptions,
    progress: &mut dyn Progress,
) -> Result<RolloutSummary, TrainError> {
    let (mut agent, cfg) = policy_and_config(policy)?;
    if !(0.0..=1.0).contains(&o.random_eps) || o.noise < 0.0 || !o.noise.is_finite() {
        return Err(TrainError::Run(
            "--noise must be >= 0 and --random-eps within [0, 1]".into(),
        ));
    }
    agent.params.noise_eps = o.noise;
    agent.params.random_eps = o.random_eps;
    let explore = o.noise > 0.0 || o.random_eps > 0.0;
    let task_config = task_config_value(&cfg.task_config)?;
    let mut envs = make_envs(&cfg.task, &task_config, o.workers)?;
    let spec = envs.spec()?;
    check_sizes(&agent, &spec, &cfg.task)?;
    let mut writer = DemoWriter::create_or_append(out, &spec, &task_config, o.render)?;
    let source = run_dir_of(policy).display().to_string();
    progress.start(o.episodes as u64, 0, "successes");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(o.seed);
    let (mut kept, mut tried) = (0usize, 0usize);
    let round = envs.len().max(1) * 4;
    while kept < o.episodes && tried < o.max_attempts {
        let n = round.min(o.max_attempts - tried);
        let seeds: Vec<u64> = (0..n as u64).map(|i| o.seed + tried as u64 + i).collect();
        let eps = collect(&agent, &mut envs, &seeds, explore, &mut rng)?;
        tried += n;
        for (s, e) in seeds.iter().zip(eps) {
            if e.success && kept < o.episodes {
                writer.write(&e, *s, "policy", &source)?;
                kept += 1;
                progress.inc();
            }
        }
    }
    progress.finish();
    Ok(RolloutSummary {
        kept,
        tried,
        dataset_episodes: writer.len(),
    })
}

fn check_sizes(agent: &Agent, spec: &dexlfd_sim::EnvSpec, task: &str) -> Result<(), TrainError> {
    if (spec.observation_dim, spec.goal_dim, spec.action_dim)
        != (agent.obs_dim, agent.goal_dim, agent.action_dim)
    {
        return Err(TrainError::Run(format!(
            "the policy's sizes do not fit task {task} any more"
        )));
    }
    Ok(())
}

/// What an evaluation recorded.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalSummary {
    pub episodes: usize,
    pub successes: usize,
}

/// Records `episodes` deterministic episodes of the run's policy (the run's own test seeds
/// first, so the first `test_episodes` are those of its evaluation) as a new dataset `out`,
/// successful or not; each episode's success is in the dataset index. `render` records the
/// environment's camera frames too (`gym:` tasks).
pub fn evaluate(
    run_dir: &Path,
    out: &Path,
    episodes: usize,
    workers: usize,
    render: bool,
    progress: &mut dyn Progress,
) -> Result<EvalSummary, TrainError> {
    if episodes == 0 {
        return Err(TrainError::Run("--episodes must be at least 1".into()));
    }
    if out.join("dataset.json").exists() {
        return Err(TrainError::Run(format!(
            "{} already holds a dataset; choose another --out",
            out.display()
        )));
    }
    let (agent, cfg) = policy_and_config(run_dir)?;
    let task_config = task_config_value(&cfg.task_config)?;
    let mut envs = make_envs(&cfg.task, &task_config, workers)?;
    let spec = envs.spec()?;
    check_sizes(&agent, &spec, &cfg.task)?;
    // The trainer's test seeds, continued past its test count.
    let seeds = crate::trainer::test_seeds(cfg.train.seed, episodes);
    let mut writer = DemoWriter::create_or_append(out, &spec, &task_config, render)?;
    let source = run_dir_of(run_dir).display().to_string();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(cfg.train.seed);
    progress.start(episodes as u64, 0, "episodes");
    let mut successes = 0;
    for chunk in seeds.chunks(envs.len().max(1) * 4) {
        for (s, e) in chunk
            .iter()
            .zip(collect(&agent, &mut envs, chunk, false, &mut rng)?)
        {
            successes += e.success as usize;
            writer.write(&e, *s, "evaluation", &source)?;
            progress.inc();
        }
    }
    progress.finish();
    Ok(EvalSummary {
        episodes,
        successes,
    })
}
