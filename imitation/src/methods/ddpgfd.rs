//! DDPGfD + HER (Nair et al. 2018, "Overcoming exploration in reinforcement learning with
//! demonstrations"; the `bc_loss` path of OpenAI baselines' her; thesis 4.1.2).
//!
//! The diff from `ddpg_her.rs`: a second, fixed demo buffer, also sampled with HER; each batch
//! is `batch - demo_batch` agent samples plus `demo_batch` demo samples (`demo_batch =
//! round(alpha * batch)`); the actor loss becomes
//! `lambda1 * (-mean Q + action_l2 term) + lambda2 * BC`, with BC the summed squared error
//! between `pi(o, g)` and the demo action over the demo samples where the critic prefers the
//! demo action (`Q(o, g, a_demo) > Q(o, g, pi(o, g))`, the Q-filter). The critic target is
//! DDPG's, computed on the whole mixed batch.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::agent::engine::{ActorLoss, BcTerm};
use crate::agent::steps::{bellman_target, critic_step, UpdateStats};
use crate::agent::Agent;
use crate::core::error::TrainError;
use crate::core::metrics::EpochMetrics;
use crate::core::replay::{read_episodes, write_episodes, Batch, EpisodeData, ReplayBuffer};
use crate::methods::{Ctx, Method, MethodEntry};

/// DDPGfD settings (`[ddpgfd]`; the actor-critic's are the run's `[ddpg]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// Fraction of each batch drawn from the demonstrations (thesis: 0.3; 0.5 for teleop).
    pub expert_ratio: f64,
    /// Weight of the RL part of the actor loss (reference: 0.001).
    pub lambda1: f64,
    /// Weight of the BC part; `None` gives `1 / demo_batch` (reference).
    pub lambda2: Option<f64>,
    /// Apply BC only where the critic prefers the demo action.
    pub q_filter: bool,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            expert_ratio: 0.3,
            lambda1: 0.001,
            lambda2: None,
            q_filter: true,
        }
    }
}

/// DDPGfD + HER: the fixed demo buffer beside the agent's replay.
pub struct Ddpgfd {
    pub cfg: Config,
    pub demos: ReplayBuffer,
}

impl Ddpgfd {
    pub fn new(cfg: Config) -> Self {
        Ddpgfd {
            cfg,
            demos: ReplayBuffer::new(usize::MAX),
        }
    }
}

inventory::submit! {
    MethodEntry {
        name: "ddpgfd",
        aliases: &["ddpgfd-her"],
        needs_demos: true,
        tables: &["ddpgfd"],
        order: 1,
        build: |s| {
            let cfg: Config = s.tables.get("ddpgfd")?;
            if !(0.0..=1.0).contains(&cfg.expert_ratio) {
                return Err(format!(
                    "ddpgfd.expert_ratio must be within [0, 1], not {}",
                    cfg.expert_ratio
                ));
            }
            Ok(Box::new(Ddpgfd::new(cfg)))
        },
        complete: |t| t.update::<Config>("ddpgfd", |_| {}),
    }
}

impl Method for Ddpgfd {
    fn name(&self) -> &str {
        "ddpgfd"
    }

    fn needs_demos(&self) -> bool {
        true
    }

    /// The demos fill the demo buffer and seed the normalisers.
    fn start(&mut self, ctx: &mut Ctx, demos: Vec<EpisodeData>) -> Result<(), TrainError> {
        for d in demos {
            self.demos.push(d);
        }
        ctx.seed_normalizers(&self.demos);
        Ok(())
    }

    /// `batch - demo_batch` agent rows, then `demo_batch` demo rows, then [`update`].
    fn update(&mut self, ctx: &mut Ctx) -> UpdateStats {
        let batch_size = ctx.agent.params.batch_size;
        let n_demo = demo_batch_size(batch_size, self.cfg.expert_ratio);
        let ab = ctx.sample_replay(batch_size - n_demo);
        let db = ctx.sample(&self.demos, n_demo);
        update(ctx.agent, &self.cfg, ab, db)
    }

    fn metrics(&mut self, row: &mut EpochMetrics) {
        row.expert_buffer_size = self.demos.len_episodes();
        row.expert_ratio = self.cfg.expert_ratio;
    }

    fn save(&self, dir: &Path) -> Result<(), TrainError> {
        let p = dir.join("demos.bin");
        write_episodes(&p, self.demos.episodes().iter())
            .map_err(|e| TrainError::Run(format!("{}: {e}", p.display())))
    }

    fn load(&mut self, dir: &Path) -> Result<(), TrainError> {
        let p = dir.join("demos.bin");
        self.demos = ReplayBuffer::new(usize::MAX);
        for e in read_episodes(&p).map_err(|e| TrainError::Run(e.to_string()))? {
            self.demos.push(e);
        }
        Ok(())
    }
}

/// Demo samples in a batch of `batch` for this ratio.
pub fn demo_batch_size(batch: usize, ratio: f64) -> usize {
    ((batch as f64 * ratio).round() as usize).min(batch)
}

/// One update on `agent_batch` rows followed by `demo` rows (the batches are concatenated).
pub fn update(agent: &mut Agent, cfg: &Config, agent_batch: Batch, demo: Batch) -> UpdateStats {
    let n_demo = demo.n;
    let mut batch = agent_batch;
    batch.extend(demo);
    let n = batch.n;

    // Critic: the DDPG target on the whole batch.
    let y = bellman_target(agent, &batch, &batch.rewards);
    let c = critic_step(agent, &batch, &y);

    // Actor: RL term on every row, behaviour cloning on the demo rows that pass the Q-filter.
    let first = n - n_demo;
    let loss = ActorLoss {
        rl_weight: cfg.lambda1,
        bc: Some(BcTerm {
            first,
            actions: &batch.actions[first * agent.action_dim..],
            weight: cfg.lambda2.unwrap_or(1.0 / n_demo.max(1) as f64),
            q_filter: cfg.q_filter,
        }),
    };
    let a = agent.step_actor(&c.inputs, &loss);
    UpdateStats {
        critic_loss: c.loss,
        actor_loss: a.loss,
        mean_q: c.mean_q,
        bc_loss: a.bc_loss,
        q_filter_pass: a.q_filter_pass,
    }
}
