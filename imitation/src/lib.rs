//! # dexlfd-imitation
//!
//! Learning from demonstration on any [`dexlfd_sim::GoalEnv`]: the DDPG + HER baseline and
//! DDPGfD + HER, Goal-GAIL and Goal-SGAIL (thesis chapter 4), one file per method, on shared
//! plumbing: networks on burn ([`nets`]), normalisers, episodic replay and the HER sampler
//! ([`replay`]), the actor-critic ([`agent`]), the loop ([`trainer`]).

pub mod agent;
pub mod compare;
pub mod ddpg_her;
pub mod ddpgfd;
pub mod demos;
pub mod expert;
pub mod goal_gail;
pub mod goal_sgail;
pub mod nets;
pub mod normalizer;
pub mod replay;
pub mod run;
pub mod trainer;

pub use trainer::{Envs, EpochMetrics, Method, TrainConfig, TrainError, TrainState};
