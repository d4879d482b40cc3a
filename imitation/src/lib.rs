//! # dexlfd-imitation
//!
//! Learning from demonstration on any [`dexlfd_sim::GoalEnv`]: the DDPG + HER baseline and
//! DDPGfD + HER, Goal-GAIL and Goal-SGAIL (thesis chapter 4), one file per method behind the
//! [`Method`] trait, and the goal samplers and curricula of chapter 3.
//!
//! The crate is a building of rooms, each using only the rooms below it (`make check-deps`
//! checks this, `scripts/check-deps.sh`):
//!
//! | room | what it holds |
//! |---|---|
//! | [`experiment`] | runs created, trained, resumed and rolled out; PSES; sweeps; comparison, statistics and figures |
//! | [`trainer`] | the training loop, its settings ([`TrainConfig`]) and the run directory |
//! | [`methods`] | the [`Method`] trait and one file per method |
//! | [`curricula`] | goal curricula (PL-CGS) |
//! | [`samplers`] | goal samplers: HER `future`, GDP, MEP and their Gaussian mixture |
//! | [`agent`] | the DDPG actor-critic, its engine and the update steps every method shares |
//! | [`nn`] | the fused MLP engine, network parameters, binary classifiers |
//! | [`core`] | the error, replay, normalisers, `metrics.csv`, seeds, demonstrations |

pub mod agent;
pub mod core;
pub mod curricula;
pub mod experiment;
pub mod methods;
pub mod nn;
pub mod samplers;
pub mod trainer;

/// Methods register themselves with `dexlfd_imitation::inventory::submit!` (a
/// [`MethodEntry`]), here or in a crate that uses this one.
pub use inventory;

pub use crate::core::error::TrainError;
pub use crate::core::metrics::EpochMetrics;
pub use methods::{Ctx, Method, MethodEntry, MethodSettings, Tables};
pub use trainer::{Envs, Parts, TrainConfig, TrainState};
