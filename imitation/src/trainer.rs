//! The training loop shared by every method (thesis protocol): epochs of cycles; a cycle
//! collects `episodes_per_cycle` episodes across the environments with the exploring policy,
//! then runs `batches_per_cycle` updates of the chosen method, then updates the target
//! networks; each epoch ends with `test_episodes` deterministic episodes, whose final-step
//! success rate is the reported test success.
//!
//! ```text
//! for epoch:
//!   for cycle:
//!     collect  -> replay (+ Goal-SGAIL: R_E rules on successful episodes)
//!     for batch: sample (HER) -> update (ddpg_her / ddpgfd / goal_gail)
//!     (GAIL: discriminator batches)      target networks <- polyak
//!   evaluate -> metrics.csv, checkpoint
//! ```

use std::time::Instant;

use dexlfd_sim::worker::WorkerPool;
use dexlfd_sim::{EnvSpec, GoalDistance, GoalEnv, Obs, SimError, Step};
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::agent::{Agent, DdpgParams};
use crate::ddpg_her::{self, UpdateStats};
use crate::ddpgfd;
use crate::goal_gail::{self, Discriminator};
use crate::goal_sgail::{self, Decision, ExpertBuffer};
use crate::replay::{Batch, EpisodeData, HerSampler, ReplayBuffer};

/// Which learning method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// DDPG + HER.
    Her,
    /// DDPGfD + HER.
    Ddpgfd,
    GoalGail,
    GoalSgail,
}

impl Method {
    pub fn name(self) -> &'static str {
        match self {
            Method::Her => "her",
            Method::Ddpgfd => "ddpgfd",
            Method::GoalGail => "goal-gail",
            Method::GoalSgail => "goal-sgail",
        }
    }

    pub fn needs_demos(self) -> bool {
        self != Method::Her
    }
}

impl std::str::FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "her" | "ddpg-her" => Ok(Method::Her),
            "ddpgfd" | "ddpgfd-her" => Ok(Method::Ddpgfd),
            "goal-gail" | "gail" => Ok(Method::GoalGail),
            "goal-sgail" | "sgail" => Ok(Method::GoalSgail),
            _ => Err(format!(
                "unknown method '{s}' (her, ddpgfd, goal-gail, goal-sgail)"
            )),
        }
    }
}

/// The loop's settings (thesis protocol defaults) and the method configurations.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainConfig {
    pub method: Method,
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
    /// DDPG + HER (used by `her`; the others carry their own copy).
    pub her: ddpg_her::Config,
    pub ddpgfd: ddpgfd::Config,
    pub goal_gail: goal_gail::Config,
    pub goal_sgail: goal_sgail::Config,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            method: Method::Her,
            seed: 0,
            epochs: 50,
            cycles: 50,
            episodes_per_cycle: 40,
            batches_per_cycle: 40,
            test_episodes: 100,
            her: Default::default(),
            ddpgfd: Default::default(),
            goal_gail: Default::default(),
            goal_sgail: Default::default(),
        }
    }
}

impl TrainConfig {
    /// Refuses settings that cannot run (zero sizes, ratios outside [0, 1]).
    pub fn validate(&self) -> Result<(), String> {
        let d = self.ddpg();
        let positive = [
            ("epochs", self.epochs),
            ("cycles", self.cycles),
            ("episodes_per_cycle", self.episodes_per_cycle),
            ("test_episodes", self.test_episodes),
            ("batch_size", d.batch_size),
            ("buffer_size", d.buffer_size),
        ];
        for (name, v) in positive {
            if v == 0 {
                return Err(format!("{name} must be at least 1"));
            }
        }
        let g = gail_config(self);
        for (name, v) in [
            ("ddpgfd.expert_ratio", self.ddpgfd.expert_ratio),
            ("expert_ratio", g.expert_ratio),
            ("gail_weight", g.gail_weight),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(format!("{name} must be within [0, 1], not {v}"));
            }
        }
        Ok(())
    }

    /// The DDPG parameters of the chosen method.
    pub fn ddpg(&self) -> &DdpgParams {
        match self.method {
            Method::Her => &self.her.ddpg,
            Method::Ddpgfd => &self.ddpgfd.ddpg,
            Method::GoalGail => &self.goal_gail.ddpg,
            Method::GoalSgail => &self.goal_sgail.gail.ddpg,
        }
    }

    /// Mutable access to every method's DDPG parameters (to set one field for all).
    /// Sets every method's actor/critic hidden layers and batch size (small budgets, tests).
    pub fn set_networks(&mut self, hidden: &[usize], batch_size: usize) {
        for d in self.all_ddpg_mut() {
            d.hidden = hidden.to_vec();
            d.batch_size = batch_size;
        }
    }

    pub fn all_ddpg_mut(&mut self) -> [&mut DdpgParams; 4] {
        [
            &mut self.her.ddpg,
            &mut self.ddpgfd.ddpg,
            &mut self.goal_gail.ddpg,
            &mut self.goal_sgail.gail.ddpg,
        ]
    }
}

/// Environments to collect with: in process, or worker processes.
pub enum Envs {
    Local(Vec<Box<dyn GoalEnv>>),
    Workers(Box<WorkerPool>),
}

impl Envs {
    pub fn spec(&self) -> EnvSpec {
        match self {
            Envs::Local(v) => v[0].spec().clone(),
            Envs::Workers(p) => p.spec().clone(),
        }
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
) -> Result<Vec<EpisodeData>, SimError> {
    let spec = envs.spec();
    let k = envs.len();
    let mut out = Vec::with_capacity(seeds.len());
    for chunk in seeds.chunks(k) {
        // Every environment runs each round (so worker batches stay whole); extra ones are
        // dropped.
        let round: Vec<u64> = (0..k)
            .map(|i| chunk.get(i).copied().unwrap_or(chunk[0] ^ 0xFFFF_0000))
            .collect();
        let obs0 = envs.reset(&round)?;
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
    Ok(out)
}

/// One epoch's row of `metrics.csv`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct EpochMetrics {
    pub epoch: usize,
    pub cycle: usize,
    pub env_steps: usize,
    pub updates: usize,
    pub wall_secs: f64,
    pub test_success: f64,
    pub train_success: f64,
    pub critic_loss: f64,
    pub actor_loss: f64,
    pub disc_loss: f64,
    pub bc_loss: f64,
    pub mean_q: f64,
    pub expert_buffer_size: usize,
    pub expert_added_far: usize,
    pub expert_added_better: usize,
    pub expert_rejected: usize,
    pub expert_mean_return: f64,
}

impl EpochMetrics {
    pub const HEADER: &'static str = "epoch,cycle,env_steps,updates,wall_secs,test_success,train_success,critic_loss,actor_loss,disc_loss,bc_loss,mean_q,expert_buffer_size,expert_added_far,expert_added_better,expert_rejected,expert_mean_return";

    pub fn csv_row(&self) -> String {
        format!(
            "{},{},{},{},{:.3},{},{},{},{},{},{},{},{},{},{},{},{}",
            self.epoch,
            self.cycle,
            self.env_steps,
            self.updates,
            self.wall_secs,
            self.test_success,
            self.train_success,
            self.critic_loss,
            self.actor_loss,
            self.disc_loss,
            self.bc_loss,
            self.mean_q,
            self.expert_buffer_size,
            self.expert_added_far,
            self.expert_added_better,
            self.expert_rejected,
            self.expert_mean_return
        )
    }
}

/// Everything that changes during training: what a checkpoint holds.
pub struct TrainState {
    pub config: TrainConfig,
    pub spec: EnvSpec,
    pub agent: Agent,
    pub replay: ReplayBuffer,
    /// Fixed demonstrations (DDPGfD, Goal-GAIL) or R_E (Goal-SGAIL).
    pub expert: Option<ExpertBuffer>,
    pub disc: Option<Discriminator>,
    pub rng: rand_chacha::ChaCha8Rng,
    pub epoch: usize,
    pub env_steps: usize,
    pub updates: usize,
    pub wall_secs: f64,
    pub history: Vec<EpochMetrics>,
}

/// Why training could not start or go on.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error("method {method} needs demonstrations (--demos DIR)")]
    NoDemos { method: &'static str },
    #[error("the demonstrations do not fit the task: {0}")]
    DemoMismatch(String),
    #[error(transparent)]
    Dataset(#[from] dexlfd_datasets::DatasetError),
    #[error("{0}")]
    Run(String),
}

fn rotation_goals(spec: &EnvSpec) -> bool {
    !matches!(spec.goal_distance, GoalDistance::Euclidean)
}

impl TrainState {
    /// A fresh run of `config` on a task with `spec`; `demos` are required by the LfD methods.
    pub fn new(
        config: TrainConfig,
        spec: EnvSpec,
        demos: Vec<EpisodeData>,
    ) -> Result<Self, TrainError> {
        if config.method.needs_demos() && demos.is_empty() {
            return Err(TrainError::NoDemos {
                method: config.method.name(),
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
        let c_comb = config
            .goal_sgail
            .c_comb
            .unwrap_or(ExpertBuffer::default_c_comb(rotation_goals(&spec)));
        let factor = if config.method == Method::GoalSgail {
            config.goal_sgail.capacity_factor
        } else {
            1
        };
        let expert = (!demos.is_empty() && config.method.needs_demos())
            .then(|| ExpertBuffer::new(demos, factor, c_comb));
        let rng_seed = config.seed.wrapping_mul(0x9E37_79B9).wrapping_add(1);
        let mut state = Self::new_empty(config, spec);
        state.rng = rand_chacha::ChaCha8Rng::seed_from_u64(rng_seed);
        state.expert = expert;
        // The normalisers start from the demonstrations, if any.
        if let Some(e) = &state.expert {
            let sampler = HerSampler {
                replay_k: state.agent.params.replay_k,
            };
            let spec = state.spec.clone();
            let b = sampler.sample(
                e.buffer.episodes(),
                1000,
                &|a, d| spec.compute_reward(a, d),
                &mut state.rng,
            );
            state.agent.update_normalizers(&b);
        }
        Ok(state)
    }

    /// The state of a run before any data (a checkpoint is loaded into it; `new` adds the
    /// demonstrations and the run's sampling generator).
    pub fn new_empty(config: TrainConfig, spec: EnvSpec) -> Self {
        let agent = Agent::new(&spec, config.ddpg().clone(), config.seed);
        let disc = matches!(config.method, Method::GoalGail | Method::GoalSgail)
            .then(|| Discriminator::new(&agent, gail_config(&config), config.seed));
        TrainState {
            replay: ReplayBuffer::new(config.ddpg().buffer_size),
            rng: rand_chacha::ChaCha8Rng::seed_from_u64(config.seed),
            spec,
            agent,
            expert: None,
            disc,
            epoch: 0,
            env_steps: 0,
            updates: 0,
            wall_secs: 0.0,
            history: Vec::new(),
            config,
        }
    }

    /// Seeds of the training episodes of a cycle (distinct across the run).
    fn train_seeds(&self, cycle: usize) -> Vec<u64> {
        let base =
            (self.config.seed << 32) ^ ((self.epoch * self.config.cycles + cycle) as u64 * 1000);
        (0..self.config.episodes_per_cycle as u64)
            .map(|i| base + i)
            .collect()
    }

    /// Seeds of the test episodes (the same every epoch, distinct from training).
    pub fn test_seeds(&self) -> Vec<u64> {
        (0..self.config.test_episodes as u64)
            .map(|i| 0xC0FF_EE00_0000 + (self.config.seed << 20) + i)
            .collect()
    }

    /// Runs one epoch (cycles + evaluation) and returns its metrics.
    pub fn run_epoch(
        &mut self,
        envs: &mut Envs,
        on_cycle: &mut dyn FnMut(usize, usize),
    ) -> Result<EpochMetrics, TrainError> {
        let t0 = Instant::now();
        let spec = self.spec.clone();
        let reward = |a: &[f64], d: &[f64]| spec.compute_reward(a, d);
        let distance = |a: &[f64], d: &[f64]| spec.distance(a, d);
        let mut stats = Vec::new();
        let mut disc_losses = Vec::new();
        let mut train_success = 0usize;
        let mut train_count = 0usize;
        let sampler = HerSampler {
            replay_k: self.agent.params.replay_k,
        };
        for cycle in 0..self.config.cycles {
            // Collect.
            let seeds = self.train_seeds(cycle);
            let episodes = collect(&self.agent, envs, &seeds, true, &mut self.rng)?;
            let mut fresh = ReplayBuffer::new(usize::MAX);
            for e in episodes {
                train_success += e.success as usize;
                train_count += 1;
                self.env_steps += e.len();
                if self.config.method == Method::GoalSgail {
                    if let Some(x) = self.expert.as_mut() {
                        let _: Decision = x.consider(&e, &distance);
                    }
                }
                fresh.push(e.clone());
                self.replay.push(e);
            }
            // The normalisers see HER-relabelled transitions of the new episodes (baselines).
            let nb = sampler.sample(
                fresh.episodes(),
                fresh.len_transitions().max(1),
                &reward,
                &mut self.rng,
            );
            self.agent.update_normalizers(&nb);
            // Discriminator (Goal-GAIL, Goal-SGAIL).
            if let (Some(disc), Some(expert)) = (self.disc.as_mut(), self.expert.as_ref()) {
                let g = gail_config(&self.config);
                let half = g.disc_batch_size / 2;
                for _ in 0..g.disc_batches {
                    let eb = sampler.sample(expert.buffer.episodes(), half, &reward, &mut self.rng);
                    let ab = sampler.sample(self.replay.episodes(), half, &reward, &mut self.rng);
                    disc_losses.push(disc.train_step(&self.agent, &eb, &ab));
                }
            }
            // Updates.
            stats.extend(self.train_batches(self.config.batches_per_cycle));
            self.agent.update_targets();
            on_cycle(self.epoch, cycle);
        }
        // Evaluate.
        let test = collect(&self.agent, envs, &self.test_seeds(), false, &mut self.rng)?;
        let test_success =
            test.iter().filter(|e| e.success).count() as f64 / test.len().max(1) as f64;
        self.anneal();
        self.wall_secs += t0.elapsed().as_secs_f64();
        self.epoch += 1;
        let mean = |f: &dyn Fn(&UpdateStats) -> f64| {
            if stats.is_empty() {
                0.0
            } else {
                stats.iter().map(f).sum::<f64>() / stats.len() as f64
            }
        };
        let x = self.expert.as_ref();
        let m = EpochMetrics {
            epoch: self.epoch,
            cycle: self.epoch * self.config.cycles,
            env_steps: self.env_steps,
            updates: self.updates,
            wall_secs: self.wall_secs,
            test_success,
            train_success: train_success as f64 / train_count.max(1) as f64,
            critic_loss: mean(&|s| s.critic_loss),
            actor_loss: mean(&|s| s.actor_loss),
            disc_loss: if disc_losses.is_empty() {
                0.0
            } else {
                disc_losses.iter().sum::<f64>() / disc_losses.len() as f64
            },
            bc_loss: mean(&|s| s.bc_loss),
            mean_q: mean(&|s| s.mean_q),
            expert_buffer_size: x.map(|e| e.buffer.len_episodes()).unwrap_or(0),
            expert_added_far: x.map(|e| e.added_far).unwrap_or(0),
            expert_added_better: x.map(|e| e.added_better).unwrap_or(0),
            expert_rejected: x.map(|e| e.rejected).unwrap_or(0),
            expert_mean_return: x.map(|e| e.mean_return()).unwrap_or(0.0),
        };
        self.history.push(m.clone());
        Ok(m)
    }

    /// `n` gradient updates of the method (each samples its HER batch from the buffers), without
    /// the target update; the trainer calls this once per cycle, benchmarks call it directly.
    pub fn train_batches(&mut self, n: usize) -> Vec<UpdateStats> {
        let spec = self.spec.clone();
        let reward = |a: &[f64], d: &[f64]| spec.compute_reward(a, d);
        let sampler = HerSampler {
            replay_k: self.agent.params.replay_k,
        };
        let batch_size = self.agent.params.batch_size;
        (0..n)
            .map(|_| {
                self.updates += 1;
                self.update_once(batch_size, &sampler, &reward)
            })
            .collect()
    }

    fn update_once(
        &mut self,
        batch_size: usize,
        sampler: &HerSampler,
        reward: &dyn Fn(&[f64], &[f64]) -> f64,
    ) -> UpdateStats {
        let cfg = &self.config;
        match (cfg.method, self.expert.as_ref()) {
            (Method::Ddpgfd, Some(expert)) => {
                let n_demo = ddpgfd::demo_batch_size(batch_size, cfg.ddpgfd.expert_ratio);
                let ab = sampler.sample(
                    self.replay.episodes(),
                    batch_size - n_demo,
                    reward,
                    &mut self.rng,
                );
                let db = sampler.sample(expert.buffer.episodes(), n_demo, reward, &mut self.rng);
                ddpgfd::update(&mut self.agent, &cfg.ddpgfd, ab, db)
            }
            (Method::GoalGail | Method::GoalSgail, Some(expert)) => {
                let g = gail_config(cfg).clone();
                let n_exp = ddpgfd::demo_batch_size(batch_size, g.expert_ratio);
                let ab = sampler.sample(
                    self.replay.episodes(),
                    batch_size - n_exp,
                    reward,
                    &mut self.rng,
                );
                let eb = if n_exp > 0 {
                    sampler.sample(expert.buffer.episodes(), n_exp, reward, &mut self.rng)
                } else {
                    Batch::default()
                };
                let disc = self
                    .disc
                    .as_ref()
                    .expect("GAIL methods have a discriminator");
                goal_gail::update(&mut self.agent, &g, disc, ab, eb)
            }
            _ => {
                let b = sampler.sample(self.replay.episodes(), batch_size, reward, &mut self.rng);
                ddpg_her::update(&mut self.agent, &b)
            }
        }
    }

    /// Goal-SGAIL's optional annealing of the GAIL weight and the expert ratio.
    fn anneal(&mut self) {
        let s = &mut self.config.goal_sgail;
        if self.config.method == Method::GoalSgail
            && s.anneal_after_epoch.is_some_and(|e| self.epoch + 1 >= e)
        {
            s.gail.gail_weight *= s.anneal_factor;
            s.gail.expert_ratio *= s.anneal_factor;
        }
    }

    /// Final-step success rate of `n` deterministic episodes with fresh seeds.
    pub fn evaluate(&mut self, envs: &mut Envs, seeds: &[u64]) -> Result<f64, TrainError> {
        let eps = collect(&self.agent, envs, seeds, false, &mut self.rng)?;
        Ok(eps.iter().filter(|e| e.success).count() as f64 / eps.len().max(1) as f64)
    }
}

/// The Goal-GAIL configuration in force (Goal-SGAIL carries its own).
pub fn gail_config(c: &TrainConfig) -> &goal_gail::Config {
    if c.method == Method::GoalSgail {
        &c.goal_sgail.gail
    } else {
        &c.goal_gail
    }
}
