//! The ground floor: what every other room uses and that uses no other room. The error of
//! training ([`error`]), episodic replay ([`replay`]), observation normalisers
//! ([`normalizer`]), the `metrics.csv` row ([`metrics`]), every seed a run derives
//! ([`seeds`]), demonstrations in and out of MCAP datasets ([`demos`]) and the settings
//! tables the parts own ([`tables`]).

pub mod demos;
pub mod error;
pub mod metrics;
pub mod named;
pub mod normalizer;
pub mod replay;
pub mod seeds;
pub mod tables;
