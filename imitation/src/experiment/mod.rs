//! The experiment layer: what a researcher does with the trainer, as library calls (the
//! `dexlfd` subcommands only parse arguments, call these and print).
//!
//! - [`train`]: create a run directory, train it or resume it (checkpoints, `metrics.csv`,
//!   `curve.png`/`.svg`, `policy.json`).
//! - [`rollout`]: a trained policy's episodes, until N successes, as a demo dataset; or every
//!   test episode, successful or not, as an evaluation dataset (`dexlfd eval`).
//! - [`compare`]: the comparison of runs by the thesis's protocol, with its figures and tables
//!   ([`figures`]) on its statistics ([`stats`]).
//! - [`pses`]: PSES, which trains several variants and switches between them.
//! - [`expert`]: scripted experts, demos without a trained agent.
//! - [`speed`]: training speed (`dexlfd bench train`).
//! - [`sweep`]: tasks x methods x seeds x demo sets planned as run directories and run as a
//!   local process pool.

pub mod compare;
pub mod expert;
pub mod figures;
pub mod pses;
pub mod rollout;
pub mod speed;
pub mod stats;
pub mod sweep;
pub mod train;

/// How long jobs report progress; the CLI draws a progress bar, tests stay quiet.
pub trait Progress {
    /// A job of `total` steps starts with `done` of them already done.
    fn start(&mut self, _total: u64, _done: u64, _what: &str) {}
    /// One more step done.
    fn inc(&mut self) {}
    /// A line for the user (the summary of an epoch, a note).
    fn line(&mut self, _text: &str) {}
    /// A short status next to the bar.
    fn status(&mut self, _text: &str) {}
    fn finish(&mut self) {}
}

/// Reports nothing.
pub struct Quiet;

impl Progress for Quiet {}
