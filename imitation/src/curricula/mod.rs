//! Goal curricula: which (initial, target) goal pairs a training episode may start with
//! (thesis chapter 3's PL-CGS accepts or rejects the pairs an environment's reset proposes).
//!
//! When the curriculum turns a pair down, the trainer resets that environment again with
//! another seed, up to [`MAX_RESETS`] times, after which the last pair is kept (and counted).
//! Test episodes never go through the curriculum: they measure the task as it is. The
//! implementations: [`AcceptAll`] here, which draws nothing and so changes nothing, and PL-CGS
//! in [`crate::curricula::pl_cgs`].

pub mod pl_cgs;

use dexlfd_sim::EnvSpec;
use rand::RngCore;

use crate::core::named::{find, sorted, Named};
use crate::core::replay::{EpisodeData, ReplayBuffer};
use crate::core::tables::Tables;

/// What a curriculum is built from.
pub struct CurriculumSettings<'a> {
    pub tables: &'a Tables,
    pub spec: &'a EnvSpec,
    /// Updates per cycle (PL-CGS's MLP trains as often).
    pub batches_per_cycle: usize,
    pub seed: u64,
}

/// One goal curriculum a run can name (`curriculum = "..."`, `--method her+NAME`),
/// registered by its file like a method ([`crate::methods::MethodEntry`]).
pub struct CurriculumEntry {
    pub name: &'static str,
    pub tables: &'static [&'static str],
    pub order: u32,
    pub build: fn(&CurriculumSettings<'_>) -> Result<Box<dyn GoalCurriculum>, String>,
    /// Writes every field of its tables into `tables` (defaults where none was given).
    pub complete: fn(&mut Tables) -> Result<(), String>,
}

inventory::collect!(CurriculumEntry);

inventory::submit! {
    CurriculumEntry {
        name: "none",
        tables: &[],
        order: 0,
        build: |_| Ok(Box::new(AcceptAll)),
        complete: |_| Ok(()),
    }
}

impl Named for CurriculumEntry {
    fn name(&self) -> &'static str {
        self.name
    }
    fn order(&self) -> u32 {
        self.order
    }
}

/// Every registered curriculum, in listing order.
pub fn curricula() -> Vec<&'static CurriculumEntry> {
    sorted(inventory::iter::<CurriculumEntry>)
}

/// The curriculum named `name`.
pub fn curriculum(name: &str) -> Result<&'static CurriculumEntry, String> {
    find(&curricula(), name, "curriculum")
}

/// Resets per episode before a rejected pair is kept anyway.
pub const MAX_RESETS: usize = 100;

/// Accepts or rejects the goal pairs of training episodes at reset time.
pub trait GoalCurriculum: Send {
    fn name(&self) -> &str;

    /// Whether an episode may start from `initial_achieved` with `desired` as its goal.
    fn accept(&mut self, initial_achieved: &[f64], desired: &[f64], rng: &mut dyn RngCore) -> bool;

    /// Whether this training episode goes through the curriculum at all (asked once per
    /// episode, before its first reset; PL-CGS leaves a share of episodes unfiltered).
    fn filters(&mut self, _rng: &mut dyn RngCore) -> bool {
        true
    }

    /// Sees every collected training episode (e.g. to track where the agent succeeds).
    fn on_episode(&mut self, _episode: &EpisodeData) {}

    /// Called at the end of each cycle, after the updates (refit a model of goal pairs here).
    fn end_cycle(&mut self, _rng: &mut dyn RngCore) {}

    /// Fills the curriculum's columns of the epoch's row.
    fn metrics(&self, _row: &mut crate::core::metrics::EpochMetrics) {}

    /// Called at the end of each epoch with the agent's replay and the epoch's test success.
    fn end_epoch(&mut self, _replay: &ReplayBuffer, _test_success: f64) {}

    /// What a checkpoint must keep to resume exactly.
    fn state(&self) -> serde_json::Value {
        serde_json::Value::Null
    }

    fn load_state(&mut self, _state: &serde_json::Value) -> Result<(), String> {
        Ok(())
    }
}

/// Every pair is accepted (the task's own goal distribution; the thesis's chapter 4 setting).
#[derive(Debug, Clone, Copy, Default)]
pub struct AcceptAll;

impl GoalCurriculum for AcceptAll {
    fn name(&self) -> &str {
        "none"
    }

    fn accept(&mut self, _: &[f64], _: &[f64], _: &mut dyn RngCore) -> bool {
        true
    }
}
