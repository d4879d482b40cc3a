//! # dexlfd-imitation
//!
//! Learning from demonstration on any [`dexlfd_sim::GoalEnv`]: the DDPG + HER baseline and
//! DDPGfD + HER, Goal-GAIL and Goal-SGAIL (thesis chapter 4), one file per method behind the
//! [`Method`] trait, on shared plumbing: networks on the fused engine ([`fused`], [`engine`];
//! binary classifiers: [`classifier`]), normalisers, episodic replay ([`replay`]), goal
//! samplers ([`sampler`], HER `future`), goal curricula ([`curriculum`]), the actor-critic
//! ([`agent`]), the loop ([`trainer`]), run directories ([`run`], [`metrics`]). On top: the experiment layer ([`experiment`]: train or resume,
//! rollout, evaluation, comparison, sweeps) and the figures ([`figures`]).

pub mod agent;
pub mod classifier;
pub mod compare;
pub mod curriculum;
pub mod ddpg_her;
pub mod ddpgfd;
pub mod demos;
pub mod engine;
pub mod experiment;
pub mod expert;
pub mod figures;
pub mod fused;
pub mod gmm;
pub mod goal_gail;
pub mod goal_sgail;
pub mod kernel;
pub mod method;
pub mod metrics;
pub mod nets;
pub mod normalizer;
pub mod pl_cgs;
pub mod prioritised;
pub mod pses;
pub mod replay;
pub mod run;
pub mod sampler;
pub mod seeds;
pub mod trainer;

pub use method::{Builtin, Ctx, Method};
pub use metrics::EpochMetrics;
pub use trainer::{Envs, Parts, TrainConfig, TrainError, TrainState};
