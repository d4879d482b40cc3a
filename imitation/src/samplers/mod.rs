//! Goal samplers: how update batches are drawn from a buffer of episodes and which goals they
//! are relabelled with (thesis chapter 3 varies this axis: HER `future`, then the density-based
//! prioritisations GDP and MEP). The trainer holds one sampler per run and every method draws
//! through it, from the agent's replay and from its demonstration buffer alike.
//!
//! The implementations: [`HerSampler`] (`future`, k = 4) here, GDP and MEP in
//! [`crate::samplers::prioritised`]. A sampler that keeps its own
//! statistics (a density model over achieved goals, say) refits them in [`GoalSampler::end_epoch`]
//! and stores them in checkpoints through [`GoalSampler::state`].

pub mod gmm;
pub mod prioritised;

use rand::RngCore;

use crate::core::metrics::EpochMetrics;
use crate::core::named::{find, sorted, Named};
use crate::core::replay::{Batch, HerSampler, ReplayBuffer};
use crate::core::tables::Tables;

/// What a goal sampler is built from: the run's tables and HER's k (`[ddpg] replay_k`).
pub struct SamplerSettings<'a> {
    pub tables: &'a Tables,
    pub replay_k: usize,
}

/// One goal sampler a run can name (`goal_sampler = "..."`, `--method her+NAME`), registered
/// by its file like a method ([`crate::methods::MethodEntry`]).
pub struct SamplerEntry {
    pub name: &'static str,
    /// The tables it reads.
    pub tables: &'static [&'static str],
    pub order: u32,
    pub build: fn(&SamplerSettings<'_>) -> Result<Box<dyn GoalSampler>, String>,
    /// Writes every field of its tables into `tables` (defaults where none was given).
    pub complete: fn(&mut Tables) -> Result<(), String>,
}

inventory::collect!(SamplerEntry);

inventory::submit! {
    SamplerEntry {
        name: "future",
        tables: &[],
        order: 0,
        build: |s| Ok(Box::new(HerSampler { replay_k: s.replay_k })),
        complete: |_| Ok(()),
    }
}

impl Named for SamplerEntry {
    fn name(&self) -> &'static str {
        self.name
    }
    fn order(&self) -> u32 {
        self.order
    }
}

/// Every registered goal sampler, in listing order.
pub fn samplers() -> Vec<&'static SamplerEntry> {
    sorted(inventory::iter::<SamplerEntry>)
}

/// The goal sampler named `name`.
pub fn sampler(name: &str) -> Result<&'static SamplerEntry, String> {
    find(&samplers(), name, "goal sampler")
}

/// Draws relabelled transitions from a buffer of episodes.
pub trait GoalSampler: Send {
    /// The name `metrics.csv` readers and the run's summary show.
    fn name(&self) -> &str;

    /// `n` transitions from `buffer`, rewards recomputed with `compute_reward(achieved,
    /// desired)` for the goals they carry. An empty buffer gives an empty batch.
    fn sample(
        &self,
        buffer: &ReplayBuffer,
        n: usize,
        compute_reward: &dyn Fn(&[f64], &[f64]) -> f64,
        rng: &mut dyn RngCore,
    ) -> Batch;

    /// `n` transitions from the agent's own replay (a prioritised sampler ranks these; the
    /// default is [`GoalSampler::sample`]).
    fn sample_replay(
        &self,
        replay: &ReplayBuffer,
        n: usize,
        compute_reward: &dyn Fn(&[f64], &[f64]) -> f64,
        rng: &mut dyn RngCore,
    ) -> Batch {
        self.sample(replay, n, compute_reward, rng)
    }

    /// Called after each cycle's episodes are in the replay, before the updates.
    fn after_collect(&mut self, _replay: &ReplayBuffer) {}

    /// Called at the end of each epoch with the agent's replay (refit a density model here).
    fn end_epoch(&mut self, _replay: &ReplayBuffer, _rng: &mut dyn RngCore) {}

    /// Fills the sampler's columns of the epoch's row (after [`GoalSampler::end_epoch`]).
    fn metrics(&self, _row: &mut EpochMetrics) {}

    /// What a checkpoint must keep to resume exactly (nothing for a stateless sampler).
    fn state(&self) -> serde_json::Value {
        serde_json::Value::Null
    }

    /// Restores what [`GoalSampler::state`] returned.
    fn load_state(&mut self, _state: &serde_json::Value) -> Result<(), String> {
        Ok(())
    }
}

impl GoalSampler for HerSampler {
    fn name(&self) -> &str {
        "her-future"
    }

    fn sample(
        &self,
        buffer: &ReplayBuffer,
        n: usize,
        compute_reward: &dyn Fn(&[f64], &[f64]) -> f64,
        rng: &mut dyn RngCore,
    ) -> Batch {
        HerSampler::sample(self, buffer.episodes(), n, compute_reward, rng)
    }
}
