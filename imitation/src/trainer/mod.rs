//! The training loop shared by every method (thesis protocol): epochs of cycles; a cycle
//! collects `episodes_per_cycle` episodes across the environments with the exploring policy,
//! then runs `batches_per_cycle` updates of the method, then updates the target networks; each
//! epoch ends with `test_episodes` deterministic episodes, whose final-step success rate is the
//! reported test success.
//!
//! ```text
//! for epoch:
//!   for cycle:
//!     collect (resets through the goal curriculum) -> method.on_episode -> replay
//!     normalisers <- the new episodes; method.after_collect
//!     method.update x batches_per_cycle        target networks <- polyak; method.end_cycle
//!   evaluate -> metrics row (+ method.metrics); method.end_epoch; sampler/curriculum.end_epoch
//! ```
//!
//! What differs between methods lives in the method's own file behind [`crate::methods::Method`];
//! how batches are relabelled in [`crate::samplers`]; which goal pairs start an episode in
//! [`crate::curricula`]. The trainer only schedules.

pub mod run_dir;

use std::time::Instant;

use dexlfd_sim::worker::WorkerPool;
use dexlfd_sim::{EnvSpec, GoalEnv, Obs, SimError, Step};
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::agent::steps::UpdateStats;
use crate::agent::{Agent, DdpgParams};
use crate::core::error::TrainError;
pub use crate::core::metrics::EpochMetrics;
use crate::core::replay::{EpisodeData, HerSampler, ReplayBuffer};
use crate::core::seeds;
use crate::curricula::{AcceptAll, CurriculumSettings, GoalCurriculum, MAX_RESETS};
use crate::methods::{Ctx, Method, MethodEntry};
use crate::methods::{MethodSettings, Tables};
use crate::samplers::{GoalSampler, SamplerSettings};

/// The run's settings: the schedule (thesis protocol defaults), one set of DDPG settings, and
/// each method's own table (read only by that method).
///
/// The methods' tables are not fields here: each method reads its own from [`Tables`]
/// (`methods::registry`), so a key that neither a field nor a registered method names is
/// refused by [`TrainConfig::validate`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct TrainConfig {
    /// `her`, `ddpgfd`, `goal-gail`, `goal-sgail`, or the name of a method given to
    /// [`TrainState::with_parts`].
    pub method: String,
    pub seed: u64,
    pub epochs: usize,
    /// Cycles per epoch (thesis: 50).
    pub cycles: usize,
    /// Episodes collected per cycle, across the environments (thesis: 40).
    pub episodes_per_cycle: usize,
    /// Updates per cycle (thesis: 40).
    pub batches_per_cycle: usize,
    /// Deterministic test episodes per epoch (thesis: 100).
    pub test_episodes: usize,
    /// The actor-critic, replay and HER settings every method uses.
    pub ddpg: DdpgParams,
    /// How update batches are drawn and relabelled: `future` (HER), `gdp` or `mep` (thesis
    /// chapter 3; [`crate::samplers::prioritised`]).
    pub goal_sampler: String,
    /// Which goal pairs start training episodes: `none`, `pl-cgs-gmm` or `pl-cgs-mlp`
    /// ([`crate::curricula::pl_cgs`]).
    pub curriculum: String,
    /// `method = "pses"`: the variants and the selection window ([`crate::experiment::pses`]).
    pub pses: PsesConfig,
    /// Also keep every epoch's policy (`policies/epoch-NNN.json`, [`crate::trainer::run_dir::policy_of_epoch`]):
    /// an operator of a chosen skill for `dexlfd record --source operator:FILE`.
    pub keep_policies: bool,
    /// The parts' own tables (`[ddpgfd]`, `[goal_gail]`, `[goal_sgail]`, `[gdp]`, `[mep]`,
    /// `[pl_cgs]`, or a registered part's), read by the part that owns each.
    #[serde(flatten)]
    pub tables: Tables,
}

/// The names of the registered goal samplers (`samplers::SamplerEntry`).
pub fn goal_samplers() -> Vec<&'static str> {
    crate::samplers::samplers().iter().map(|s| s.name).collect()
}

/// The names of the registered goal curricula (`curricula::CurriculumEntry`).
pub fn curricula() -> Vec<&'static str> {
    crate::curricula::curricula()
        .iter()
        .map(|c| c.name)
        .collect()
}

/// Whether a registered part (method, goal sampler or curriculum) reads the table `name`.
pub fn owns_table(name: &str) -> bool {
    all_tables().contains(&name)
}

/// The tables of every registered part, sorted.
fn all_tables() -> Vec<&'static str> {
    let mut all: Vec<&'static str> = crate::methods::methods()
        .iter()
        .flat_map(|m| m.tables.iter().copied())
        .chain(
            crate::samplers::samplers()
                .iter()
                .flat_map(|s| s.tables.iter().copied()),
        )
        .chain(
            crate::curricula::curricula()
                .iter()
                .flat_map(|c| c.tables.iter().copied()),
        )
        .collect();
    all.sort();
    all.dedup();
    all
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            method: "her".into(),
            seed: 0,
            epochs: 50,
            cycles: 50,
            episodes_per_cycle: 40,
            batches_per_cycle: 40,
            test_episodes: 100,
            ddpg: Default::default(),
            goal_sampler: "future".into(),
            curriculum: "none".into(),
            pses: Default::default(),
            keep_policies: false,
            tables: Tables::default(),
        }
    }
}

impl TrainConfig {
    /// The settings of `method` with the defaults for everything else.
    pub fn for_method(method: &str) -> Self {
        TrainConfig {
            method: method.into(),
            ..Default::default()
        }
    }

    /// The registered method named by `method` (aliases like `gail` resolve).
    pub fn method_entry(&self) -> Result<&'static MethodEntry, String> {
        if self.is_pses() {
            return Err("pses is not a single method: it trains its [pses] variants (experiment::train runs it)".into());
        }
        crate::methods::method(&self.method)
    }

    /// Whether the run's method trains on demonstrations (false for PSES, whose variants
    /// are DDPG + HER).
    pub fn needs_demos(&self) -> Result<bool, String> {
        if self.is_pses() {
            return Ok(false);
        }
        Ok(self.method_entry()?.needs_demos)
    }

    /// Whether this is a PSES run (several variants, [`crate::experiment::pses`]).
    pub fn is_pses(&self) -> bool {
        self.method == "pses"
    }

    /// Sets the method, goal sampler and curriculum from a spec `method[+sampler][+curriculum]`
    /// (e.g. `her+gdp`, `her+pl-cgs-gmm`, `ddpgfd+mep`, `pses`); parts not named keep their
    /// values. The method's name is normalised (`gail` -> `goal-gail`).
    pub fn apply_spec(&mut self, spec: &str) -> Result<(), String> {
        let mut parts = spec.split('+').map(str::trim);
        let method = parts.next().unwrap_or_default();
        self.method = if method == "pses" {
            method.to_string()
        } else {
            crate::methods::method(method)?.name.to_string()
        };
        for p in parts {
            if goal_samplers().contains(&p) {
                self.goal_sampler = p.to_string();
            } else if curricula().contains(&p) {
                self.curriculum = p.to_string();
            } else {
                return Err(format!(
                    "'{p}' in '{spec}' is neither a goal sampler ({}) nor a curriculum ({})",
                    goal_samplers().join(", "),
                    curricula().join(", ")
                ));
            }
        }
        Ok(())
    }

    /// The run's name for comparisons: the method, then the sampler and the curriculum where
    /// they are not the defaults (`her+gdp`, `her+pl-cgs-gmm`); `pses` for PSES.
    pub fn label(&self) -> String {
        if self.is_pses() {
            return "pses".into();
        }
        let mut s = self.method.clone();
        if self.goal_sampler != "future" {
            s += &format!("+{}", self.goal_sampler);
        }
        if self.curriculum != "none" {
            s += &format!("+{}", self.curriculum);
        }
        s
    }

    /// The run's goal sampler (a registered one).
    pub fn build_sampler(&self) -> Result<Box<dyn GoalSampler>, String> {
        let entry = crate::samplers::sampler(&self.goal_sampler)?;
        (entry.build)(&SamplerSettings {
            tables: &self.tables,
            replay_k: self.ddpg.replay_k,
        })
    }

    /// The run's goal curriculum (a registered one).
    pub fn build_curriculum(&self, spec: &EnvSpec) -> Result<Box<dyn GoalCurriculum>, String> {
        let entry = crate::curricula::curriculum(&self.curriculum)?;
        (entry.build)(&CurriculumSettings {
            tables: &self.tables,
            spec,
            batches_per_cycle: self.batches_per_cycle,
            seed: self.seed,
        })
    }

    /// Writes every field of the tables the run's method, sampler and curriculum read into
    /// [`TrainConfig::tables`] (the defaults where none was given), so that a run's
    /// `config.toml` records every setting in force.
    pub fn complete_tables(&mut self) -> Result<(), String> {
        if !self.is_pses() {
            (self.method_entry()?.complete)(&mut self.tables)?;
        }
        (crate::samplers::sampler(&self.goal_sampler)?.complete)(&mut self.tables)?;
        (crate::curricula::curriculum(&self.curriculum)?.complete)(&mut self.tables)
    }

    /// Refuses settings that cannot run (zero sizes, ratios outside [0, 1]).
    pub fn validate(&self) -> Result<(), String> {
        let d = &self.ddpg;
        let positive = [
            ("epochs", self.epochs),
            ("cycles", self.cycles),
            ("episodes_per_cycle", self.episodes_per_cycle),
            ("test_episodes", self.test_episodes),
            ("ddpg.batch_size", d.batch_size),
            ("ddpg.buffer_size", d.buffer_size),
        ];
        for (name, v) in positive {
            if v == 0 {
                return Err(format!("{name} must be at least 1"));
            }
        }
        if !goal_samplers().contains(&self.goal_sampler.as_str()) {
            return Err(format!(
                "goal_sampler must be one of {}, not '{}'",
                goal_samplers().join(", "),
                self.goal_sampler
            ));
        }
        if !curricula().contains(&self.curriculum.as_str()) {
            return Err(format!(
                "curriculum must be one of {}, not '{}'",
                curricula().join(", "),
                self.curriculum
            ));
        }
        if self.is_pses() {
            let p = &self.pses;
            if p.variants.is_empty() || p.window == 0 {
                return Err(
                    "pses needs at least one variant and a window of at least 1 epoch".into(),
                );
            }
            if let Some(v) = p
                .variants
                .iter()
                .find(|v| v.as_str() != "her" && !goal_samplers().contains(&v.as_str()))
            {
                return Err(format!(
                    "pses variant '{v}' is not a goal sampler ({})",
                    goal_samplers().join(", ")
                ));
            }
        }
        self.check_keys()
    }

    /// Refuses a key that is neither a setting nor the table of a registered method, naming
    /// the valid ones (a typo in a run's TOML is an error, not a default).
    pub fn check_keys(&self) -> Result<(), String> {
        for (key, value) in &self.tables.0 {
            if value.is_table() && owns_table(key) {
                continue;
            }
            let fields: Vec<String> = match toml::Value::try_from(TrainConfig::default()) {
                Ok(toml::Value::Table(t)) => t.keys().map(|k| format!("`{k}`")).collect(),
                _ => Vec::new(),
            };
            let tables: Vec<String> = all_tables().iter().map(|t| format!("`{t}`")).collect();
            return Err(format!(
                "unknown field `{key}`, expected one of {}, or a part's table: {}",
                fields.join(", "),
                tables.join(", ")
            ));
        }
        Ok(())
    }

    /// Sets the actor/critic hidden layers and the batch size (small budgets, tests).
    pub fn set_networks(&mut self, hidden: &[usize], batch_size: usize) {
        self.ddpg.hidden = hidden.to_vec();
        self.ddpg.batch_size = batch_size;
    }
}

/// The exchangeable parts of a run: the method, the goal sampler and the goal curriculum.
pub struct Parts {
    pub method: Box<dyn Method>,
    pub sampler: Box<dyn GoalSampler>,
    pub curriculum: Box<dyn GoalCurriculum>,
}

impl Parts {
    /// A built-in method (from `config.method`) with HER `future` relabelling (k from
    /// `[ddpg]`) and no curriculum.
    pub fn builtin(config: &TrainConfig, spec: &EnvSpec) -> Result<Self, TrainError> {
        Ok(Parts {
            method: build_method(config, spec).map_err(TrainError::Run)?,
            sampler: config.build_sampler().map_err(TrainError::Run)?,
            curriculum: config.build_curriculum(spec).map_err(TrainError::Run)?,
        })
    }

    /// `method` with the default sampler and curriculum.
    pub fn with_method(method: Box<dyn Method>, config: &TrainConfig) -> Self {
        Parts {
            method,
            sampler: Box::new(HerSampler {
                replay_k: config.ddpg.replay_k,
            }),
            curriculum: Box::new(AcceptAll),
        }
    }
}

/// Environments to collect with: in process, or worker processes.
pub enum Envs {
    Local(Vec<Box<dyn GoalEnv>>),
    Workers(Box<WorkerPool>),
}

impl Envs {
    /// The task's spec; an empty set of environments is an error.
    pub fn spec(&self) -> Result<EnvSpec, TrainError> {
        if self.is_empty() {
            return Err(TrainError::Run(
                "no environments: give at least one (Envs::Local(vec![env]) or a worker pool)"
                    .into(),
            ));
        }
        Ok(match self {
            Envs::Local(v) => v[0].spec().clone(),
            Envs::Workers(p) => p.spec().clone(),
        })
    }

    pub fn len(&self) -> usize {
        match self {
            Envs::Local(v) => v.len(),
            Envs::Workers(p) => p.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn reset(&mut self, seeds: &[u64]) -> Result<Vec<Obs>, SimError> {
        match self {
            Envs::Local(v) => v.iter_mut().zip(seeds).map(|(e, &s)| e.reset(s)).collect(),
            Envs::Workers(p) => p.reset(seeds),
        }
    }

    fn step(&mut self, actions: &[Vec<f64>]) -> Result<Vec<Step>, SimError> {
        match self {
            Envs::Local(v) => v.iter_mut().zip(actions).map(|(e, a)| e.step(a)).collect(),
            Envs::Workers(p) => p.step(actions),
        }
    }
}

/// Runs `n` episodes (rounds of one per environment; the last round may use fewer) with the
/// agent's policy, exploring or not; returns the episodes and their seeds.
pub fn collect(
    agent: &Agent,
    envs: &mut Envs,
    seeds: &[u64],
    explore: bool,
    rng: &mut impl Rng,
) -> Result<Vec<EpisodeData>, TrainError> {
    collect_with(agent, envs, seeds, explore, rng, None).map(|(e, _)| e)
}

/// [`collect`] with resets through a goal curriculum: a rejected (initial, target) pair is
/// reset again with another seed, at most [`MAX_RESETS`] times. Also returns the number of
/// rejections.
pub fn collect_with(
    agent: &Agent,
    envs: &mut Envs,
    seeds: &[u64],
    explore: bool,
    rng: &mut impl Rng,
    mut curriculum: Option<&mut dyn GoalCurriculum>,
) -> Result<(Vec<EpisodeData>, usize), TrainError> {
    let spec = envs.spec()?;
    let k = envs.len();
    let mut out = Vec::with_capacity(seeds.len());
    let mut rejected = 0;
    for chunk in seeds.chunks(k) {
        // Every environment runs each round (so worker batches stay whole); extra ones are
        // dropped.
        let mut round: Vec<u64> = (0..k)
            .map(|i| chunk.get(i).copied().unwrap_or(seeds::padding(chunk[0])))
            .collect();
        let mut obs0 = envs.reset(&round)?;
        if let Some(c) = curriculum.as_deref_mut() {
            let mut pending: Vec<usize> =
                (0..chunk.len()).filter(|_| c.filters(&mut *rng)).collect();
            for attempt in 1..=MAX_RESETS {
                pending.retain(|&i| {
                    !c.accept(&obs0[i].achieved_goal, &obs0[i].desired_goal, &mut *rng)
                });
                if pending.is_empty() {
                    break;
                }
                rejected += pending.len();
                for &i in &pending {
                    round[i] = seeds::redraw(chunk[i], attempt);
                }
                // Environments reset with their unchanged seeds come back as they were.
                obs0 = envs.reset(&round)?;
            }
        }
        let mut eps: Vec<EpisodeData> = obs0.iter().map(|o| EpisodeData::start(&spec, o)).collect();
        let mut current: Vec<Obs> = obs0;
        for _ in 0..spec.horizon {
            let obs: Vec<f64> = current
                .iter()
                .flat_map(|o| o.observation.iter().copied())
                .collect();
            let goals: Vec<f64> = current
                .iter()
                .flat_map(|o| o.desired_goal.iter().copied())
                .collect();
            let mut actions = agent.act_batch(&obs, &goals);
            if explore {
                actions = actions.iter().map(|a| agent.explore(a, rng)).collect();
            }
            let steps = envs.step(&actions)?;
            for ((e, s), (a, o)) in eps.iter_mut().zip(&steps).zip(actions.iter().zip(&current)) {
                e.push_step(&o.desired_goal, a, s);
            }
            current = steps.into_iter().map(|s| s.obs).collect();
        }
        out.extend(eps.into_iter().take(chunk.len()));
    }
    Ok((out, rejected))
}

/// The first `n` test-episode seeds of a run with seed `seed` (`dexlfd eval` continues them).
pub fn test_seeds(seed: u64, n: usize) -> Vec<u64> {
    (0..n as u64)
        .map(|i| seeds::test_episode(seed, i))
        .collect()
}

/// Everything that changes during training: what a checkpoint holds.
pub struct TrainState {
    pub config: TrainConfig,
    pub spec: EnvSpec,
    pub agent: Agent,
    pub replay: ReplayBuffer,
    /// The method, with its own state (demo buffers, discriminator, R_E).
    pub method: Box<dyn Method>,
    pub sampler: Box<dyn GoalSampler>,
    pub curriculum: Box<dyn GoalCurriculum>,
    pub rng: rand_chacha::ChaCha8Rng,
    pub epoch: usize,
    pub env_steps: usize,
    pub updates: usize,
    pub wall_secs: f64,
    pub history: Vec<EpochMetrics>,
    /// Seconds the last [`TrainState::checkpoint`] took, for the next epoch's row (not kept
    /// in checkpoints: a resumed run's first row has 0).
    pub last_checkpoint_secs: f64,
}

impl TrainState {
    /// A fresh run of the built-in method `config.method` on a task with `spec`; `demos` are
    /// required by the LfD methods.
    pub fn new(
        config: TrainConfig,
        spec: EnvSpec,
        demos: Vec<EpisodeData>,
    ) -> Result<Self, TrainError> {
        let parts = Parts::builtin(&config, &spec)?;
        Self::with_parts(config, spec, parts, demos)
    }

    /// A fresh run with these parts (a method, sampler or curriculum of your own);
    /// `config.method` is set to the method's name.
    pub fn with_parts(
        mut config: TrainConfig,
        spec: EnvSpec,
        parts: Parts,
        demos: Vec<EpisodeData>,
    ) -> Result<Self, TrainError> {
        config.method = parts.method.name().to_string();
        if parts.method.needs_demos() && demos.is_empty() {
            return Err(TrainError::NoDemos {
                method: config.method.clone(),
            });
        }
        for (i, d) in demos.iter().enumerate() {
            if d.obs_dim != spec.observation_dim
                || d.goal_dim != spec.goal_dim
                || d.action_dim != spec.action_dim
            {
                return Err(TrainError::DemoMismatch(format!(
                    "demo episode {i} has observation/goal/action sizes {}/{}/{}, the task {} has {}/{}/{}",
                    d.obs_dim, d.goal_dim, d.action_dim, spec.name, spec.observation_dim, spec.goal_dim, spec.action_dim
                )));
            }
        }
        let rng_seed = seeds::trainer_rng(config.seed);
        let mut state = Self::new_empty(config, spec, parts);
        state.rng = rand_chacha::ChaCha8Rng::seed_from_u64(rng_seed);
        let demos = if state.method.needs_demos() {
            demos
        } else {
            Vec::new()
        };
        let (mut ctx, method) = state.ctx();
        method.start(&mut ctx, demos)?;
        Ok(state)
    }

    /// The state of a run before any data (a checkpoint is loaded into it; `with_parts` adds
    /// the demonstrations and the run's sampling generator).
    pub fn new_empty(config: TrainConfig, spec: EnvSpec, parts: Parts) -> Self {
        let agent = Agent::new(&spec, config.ddpg.clone(), config.seed);
        TrainState {
            replay: ReplayBuffer::new(config.ddpg.buffer_size),
            rng: rand_chacha::ChaCha8Rng::seed_from_u64(config.seed),
            spec,
            agent,
            method: parts.method,
            sampler: parts.sampler,
            curriculum: parts.curriculum,
            epoch: 0,
            env_steps: 0,
            updates: 0,
            wall_secs: 0.0,
            history: Vec::new(),
            last_checkpoint_secs: 0.0,
            config,
        }
    }

    /// The method and what it may use of the run.
    fn ctx(&mut self) -> (Ctx<'_>, &mut dyn Method) {
        (
            Ctx {
                agent: &mut self.agent,
                replay: &self.replay,
                sampler: self.sampler.as_ref(),
                spec: &self.spec,
                rng: &mut self.rng,
            },
            self.method.as_mut(),
        )
    }

    /// Seeds of the training episodes of a cycle (distinct across the run).
    fn train_seeds(&self, cycle: usize) -> Vec<u64> {
        let c = (self.epoch * self.config.cycles + cycle) as u64;
        let n = self.config.episodes_per_cycle as u64;
        (0..n)
            .map(|i| seeds::train_episode(self.config.seed, c, i, n))
            .collect()
    }

    /// Seeds of the test episodes (the same every epoch, distinct from training).
    pub fn test_seeds(&self) -> Vec<u64> {
        test_seeds(self.config.seed, self.config.test_episodes)
    }

    /// Runs one epoch (cycles + evaluation) and returns its metrics.
    pub fn run_epoch(
        &mut self,
        envs: &mut Envs,
        on_cycle: &mut dyn FnMut(usize, usize),
    ) -> Result<EpochMetrics, TrainError> {
        let t0 = Instant::now();
        let mut stats = Vec::new();
        let (mut train_success, mut train_count, mut rejected) = (0usize, 0usize, 0usize);
        let mut phase = PhaseClock::default();
        for cycle in 0..self.config.cycles {
            // Collect.
            phase.start();
            let seeds = self.train_seeds(cycle);
            let (episodes, r) = collect_with(
                &self.agent,
                envs,
                &seeds,
                true,
                &mut self.rng,
                Some(self.curriculum.as_mut()),
            )?;
            rejected += r;
            let mut fresh = ReplayBuffer::new(usize::MAX);
            for e in episodes {
                train_success += e.success as usize;
                train_count += 1;
                self.env_steps += e.len();
                self.curriculum.on_episode(&e);
                let (mut ctx, method) = self.ctx();
                method.on_episode(&mut ctx, &e);
                fresh.push(e.clone());
                self.replay.push(e);
            }
            phase.lap(Phase::Collect);
            self.sampler.after_collect(&self.replay);
            phase.lap(Phase::Fit);
            // The normalisers see HER-relabelled transitions of the new episodes (baselines).
            let (mut ctx, method) = self.ctx();
            let nb = ctx.sample(&fresh, fresh.len_transitions().max(1));
            ctx.agent.update_normalizers(&nb);
            phase.lap(Phase::Collect);
            method.after_collect(&mut ctx);
            phase.lap(Phase::Disc);
            // Updates.
            stats.extend(self.train_batches(self.config.batches_per_cycle));
            self.agent.update_targets();
            phase.lap(Phase::Update);
            let (mut ctx, method) = self.ctx();
            method.end_cycle(&mut ctx);
            phase.lap(Phase::Disc);
            self.curriculum.end_cycle(&mut self.rng);
            phase.lap(Phase::Fit);
            on_cycle(self.epoch, cycle);
        }
        // Evaluate (the task's own goals: no curriculum).
        phase.start();
        let test = collect(&self.agent, envs, &self.test_seeds(), false, &mut self.rng)?;
        phase.lap(Phase::Test);
        let test_success =
            test.iter().filter(|e| e.success).count() as f64 / test.len().max(1) as f64;
        let mean = |f: &dyn Fn(&UpdateStats) -> f64| {
            if stats.is_empty() {
                0.0
            } else {
                stats.iter().map(f).sum::<f64>() / stats.len() as f64
            }
        };
        let mut m = EpochMetrics {
            epoch: self.epoch + 1,
            cycle: (self.epoch + 1) * self.config.cycles,
            env_steps: self.env_steps,
            updates: self.updates,
            test_success,
            train_success: train_success as f64 / train_count.max(1) as f64,
            critic_loss: mean(&|s| s.critic_loss),
            actor_loss: mean(&|s| s.actor_loss),
            mean_q: mean(&|s| s.mean_q),
            bc_loss: mean(&|s| s.bc_loss),
            q_filter_pass: mean(&|s| s.q_filter_pass),
            curriculum_rejected: rejected,
            ..Default::default()
        };
        self.method.metrics(&mut m);
        self.method.end_epoch(self.epoch + 1);
        phase.start();
        self.sampler.end_epoch(&self.replay, &mut self.rng);
        self.curriculum.end_epoch(&self.replay, test_success);
        phase.lap(Phase::Fit);
        (m.collect_secs, m.update_secs, m.disc_secs) = (phase.collect, phase.update, phase.disc);
        (m.test_secs, m.fit_secs) = (phase.test, phase.fit);
        m.checkpoint_secs = std::mem::take(&mut self.last_checkpoint_secs);
        self.sampler.metrics(&mut m);
        self.curriculum.metrics(&mut m);
        self.wall_secs += t0.elapsed().as_secs_f64();
        self.epoch += 1;
        m.wall_secs = self.wall_secs;
        self.history.push(m.clone());
        Ok(m)
    }

    /// Writes the checkpoint of the epoch just run into `dir` ([`crate::trainer::run_dir::save_checkpoint`]);
    /// how long that took goes into the next epoch's row (`checkpoint_secs`), so that the rows
    /// in the checkpoint, in memory and in `metrics.csv` are the same.
    pub fn checkpoint(&mut self, dir: &std::path::Path) -> Result<(), TrainError> {
        let t = Instant::now();
        crate::trainer::run_dir::save_checkpoint(dir, self)?;
        self.last_checkpoint_secs = t.elapsed().as_secs_f64();
        Ok(())
    }

    /// `n` gradient updates of the method (each samples its own batch), without the target
    /// update; the trainer calls this once per cycle, benchmarks call it directly.
    pub fn train_batches(&mut self, n: usize) -> Vec<UpdateStats> {
        (0..n)
            .map(|_| {
                self.updates += 1;
                let (mut ctx, method) = self.ctx();
                method.update(&mut ctx)
            })
            .collect()
    }

    /// Final-step success rate of `n` deterministic episodes with fresh seeds.
    pub fn evaluate(&mut self, envs: &mut Envs, seeds: &[u64]) -> Result<f64, TrainError> {
        let eps = collect(&self.agent, envs, seeds, false, &mut self.rng)?;
        Ok(eps.iter().filter(|e| e.success).count() as f64 / eps.len().max(1) as f64)
    }
}

/// The phases of an epoch that [`PhaseClock`] times.
#[derive(Clone, Copy)]
enum Phase {
    Collect,
    Update,
    Disc,
    Test,
    Fit,
}

/// Seconds per phase of an epoch ([`crate::core::metrics::PHASES`]): each [`PhaseClock::lap`] adds
/// the time since the previous lap (or [`PhaseClock::start`]) to one phase.
#[derive(Default)]
struct PhaseClock {
    last: Option<Instant>,
    collect: f64,
    update: f64,
    disc: f64,
    test: f64,
    fit: f64,
}

impl PhaseClock {
    fn start(&mut self) {
        self.last = Some(Instant::now());
    }

    /// Adds the time since the last mark to `phase`, and marks now.
    fn lap(&mut self, phase: Phase) {
        let now = Instant::now();
        let dt = self.last.map_or(0.0, |l| (now - l).as_secs_f64());
        self.last = Some(now);
        *match phase {
            Phase::Collect => &mut self.collect,
            Phase::Update => &mut self.update,
            Phase::Disc => &mut self.disc,
            Phase::Test => &mut self.test,
            Phase::Fit => &mut self.fit,
        } += dt;
    }
}

/// The run's method (`config.method`, a registered one) with the run's settings, before any
/// data.
pub fn build_method(config: &TrainConfig, spec: &EnvSpec) -> Result<Box<dyn Method>, String> {
    let entry = config.method_entry()?;
    (entry.build)(&MethodSettings {
        tables: &config.tables,
        spec,
        seed: config.seed,
    })
}

/// PSES's settings (`[pses]` in a run's TOML).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PsesConfig {
    /// The goal sampler of each variant (`future`, `gdp`, `mep`; `her` is `future`).
    pub variants: Vec<String>,
    /// Epochs per selection window.
    pub window: usize,
}

impl Default for PsesConfig {
    fn default() -> Self {
        PsesConfig {
            variants: vec!["future".into(), "gdp".into(), "mep".into()],
            window: 2,
        }
    }
}
