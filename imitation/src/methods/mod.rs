//! Methods as parts: the [`Method`] trait through which each algorithm owns its state (demo
//! buffers, discriminators, counters) and its hooks, and the [`registry`] every method's file
//! adds itself to.
//!
//! The trainer ([`crate::trainer`]) owns the schedule and calls the hooks in this order:
//!
//! ```text
//! new run:     start(demos)
//! each cycle:  collect episodes -> on_episode(e) for each, then e enters the replay
//!              normalisers see the new episodes
//!              after_collect()                  (e.g. the discriminator's batches)
//!              update() x batches_per_cycle     (sample, losses, optimiser steps)
//!              target networks <- polyak; end_cycle()
//! each epoch:  test episodes; end_epoch(epochs done); metrics(row)
//! checkpoint:  save(dir) / load(dir)
//! ```
//!
//! A method draws its batches through [`Ctx::sample`] (the run's goal sampler) and its random
//! numbers from [`Ctx::rng`], so that a run stays one deterministic stream. Adding a method is
//! one file: one type implementing [`Method`] and its [`MethodEntry`] (see
//! `imitation/README.md`), in this crate or in one that uses it.

pub mod ddpg_her;
pub mod ddpgfd;
pub mod goal_gail;
pub mod goal_sgail;
pub mod registry;

pub use crate::core::tables::Tables;
pub use registry::{method, methods, MethodEntry, MethodSettings};

use std::path::Path;

use dexlfd_sim::EnvSpec;
use rand::RngCore;

use crate::agent::steps::UpdateStats;
use crate::agent::Agent;
use crate::core::error::TrainError;
use crate::core::metrics::EpochMetrics;
use crate::core::replay::{Batch, EpisodeData, ReplayBuffer};
use crate::samplers::GoalSampler;

/// What a method may use of the run when one of its hooks is called.
pub struct Ctx<'a> {
    pub agent: &'a mut Agent,
    /// The agent's own episodes.
    pub replay: &'a ReplayBuffer,
    pub sampler: &'a dyn GoalSampler,
    pub spec: &'a EnvSpec,
    /// The run's generator (checkpointed with the run).
    pub rng: &'a mut dyn RngCore,
}

impl Ctx<'_> {
    /// `n` transitions from `buffer` through the run's goal sampler.
    /// Batches from the agent's own replay go to [`GoalSampler::sample_replay`] (where a
    /// prioritised sampler uses its ranks), others to [`GoalSampler::sample`].
    pub fn sample(&mut self, buffer: &ReplayBuffer, n: usize) -> Batch {
        let spec = self.spec;
        let reward = |a: &[f64], d: &[f64]| spec.compute_reward(a, d);
        if std::ptr::eq(buffer, self.replay) {
            self.sampler
                .sample_replay(buffer, n, &reward, &mut *self.rng)
        } else {
            self.sampler.sample(buffer, n, &reward, &mut *self.rng)
        }
    }

    /// `n` transitions from the agent's replay.
    pub fn sample_replay(&mut self, n: usize) -> Batch {
        let replay = self.replay;
        self.sample(replay, n)
    }

    /// `n` transitions from `buffer` with the goals they were collected with (no relabelling;
    /// rewards as stored are recomputed for those goals).
    pub fn sample_unrelabelled(&mut self, buffer: &ReplayBuffer, n: usize) -> Batch {
        let spec = self.spec;
        crate::core::replay::HerSampler { replay_k: 0 }.sample(
            buffer.episodes(),
            n,
            &|a, d| spec.compute_reward(a, d),
            &mut *self.rng,
        )
    }

    /// The task's goal distance (Euclidean, or the rotation angle).
    pub fn distance(&self, a: &[f64], b: &[f64]) -> f64 {
        self.spec.distance(a, b)
    }

    /// Seeds the normalisers from `buffer` (1000 relabelled transitions), as a run with
    /// demonstrations does before its first episode.
    pub fn seed_normalizers(&mut self, buffer: &ReplayBuffer) {
        let b = self.sample(buffer, 1000);
        self.agent.update_normalizers(&b);
    }
}

/// One learning algorithm on the shared DDPG actor-critic. Every hook but [`Method::update`]
/// does nothing by default.
pub trait Method: Send {
    /// The name runs are grouped under (`her`, `ddpgfd`, ...).
    fn name(&self) -> &str;

    /// Whether the method refuses to start without demonstrations.
    fn needs_demos(&self) -> bool {
        false
    }

    /// A fresh run begins: the demonstrations (already checked against the task), if any.
    fn start(&mut self, _ctx: &mut Ctx, _demos: Vec<EpisodeData>) -> Result<(), TrainError> {
        Ok(())
    }

    /// A collected training episode, before it enters the agent's replay.
    fn on_episode(&mut self, _ctx: &mut Ctx, _episode: &EpisodeData) {}

    /// The cycle's episodes are in the replay and the normalisers have seen them.
    fn after_collect(&mut self, _ctx: &mut Ctx) {}

    /// One gradient update (sampling its own batch); the trainer averages the stats.
    fn update(&mut self, ctx: &mut Ctx) -> UpdateStats;

    /// After the cycle's updates and the target networks' Polyak step.
    fn end_cycle(&mut self, _ctx: &mut Ctx) {}

    /// After an epoch's evaluation; `epochs_done` counts it.
    fn end_epoch(&mut self, _epochs_done: usize) {}

    /// Fills the epoch row's columns this method computes (and resets per-epoch sums).
    fn metrics(&mut self, _row: &mut EpochMetrics) {}

    /// Writes the method's state into a checkpoint directory.
    fn save(&self, _dir: &Path) -> Result<(), TrainError> {
        Ok(())
    }

    /// Restores what [`Method::save`] wrote (into a method built from the run's config).
    fn load(&mut self, _dir: &Path) -> Result<(), TrainError> {
        Ok(())
    }
}
