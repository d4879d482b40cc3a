//! `metrics.csv`: one typed row per epoch, written and read by column name with the `csv`
//! crate. The trainer fills the schedule and evaluation columns; each method fills the columns
//! of the quantities it computes (`Method::metrics`); a column a method does not compute stays
//! 0. Files written before a column existed read with that column at 0.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::core::error::TrainError;

/// One epoch's row of `metrics.csv`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct EpochMetrics {
    /// Epochs finished (1-based).
    pub epoch: usize,
    /// Cycles finished.
    pub cycle: usize,
    pub env_steps: usize,
    pub updates: usize,
    /// Training time so far (collection, updates, evaluation), seconds.
    pub wall_secs: f64,
    /// Final-step success of the deterministic test episodes.
    pub test_success: f64,
    /// Final-step success of the epoch's exploring training episodes.
    pub train_success: f64,
    /// Means over the epoch's updates.
    pub critic_loss: f64,
    pub actor_loss: f64,
    pub mean_q: f64,
    /// DDPGfD: the behaviour-cloning loss and the fraction of demo rows passing the Q-filter.
    pub bc_loss: f64,
    pub q_filter_pass: f64,
    /// Goal-GAIL, Goal-SGAIL: the discriminator's loss (cross-entropy plus the gradient
    /// penalty), the penalty term alone (lambda times its mean), and the accuracy on expert
    /// rows (D > 0) and on agent rows (D < 0), means over the epoch's discriminator batches.
    pub disc_loss: f64,
    pub disc_grad_penalty: f64,
    pub disc_expert_acc: f64,
    pub disc_agent_acc: f64,
    /// Goal-GAIL, Goal-SGAIL: the epoch's discriminator batches.
    pub disc_batches: usize,
    /// Goal-GAIL, Goal-SGAIL, per population of the policy updates' batches (the agent's own
    /// rows and the expert rows), means over the epoch: the critic's Q before its step,
    /// sigmoid(D), and the mixed reward the critic was trained on.
    pub agent_mean_q: f64,
    pub expert_mean_q: f64,
    pub agent_d_prob: f64,
    pub expert_d_prob: f64,
    pub agent_reward: f64,
    pub expert_reward: f64,
    /// Goal-GAIL, Goal-SGAIL: the GAIL reward weight and expert ratio in force (Goal-SGAIL may
    /// anneal them).
    pub gail_weight: f64,
    pub expert_ratio: f64,
    /// Episodes in the demo buffer (DDPGfD, Goal-GAIL) or in R_E (Goal-SGAIL).
    pub expert_buffer_size: usize,
    /// Mean return of the episodes in the demo buffer (or R_E).
    pub expert_mean_return: f64,
    /// Goal-SGAIL's R_E this epoch: successful episodes added because no episode in R_E has a
    /// goal pair within C_comb (`re_far`), added because they beat the nearest one's return
    /// (`re_better`), kept out (`re_rejected`), and the oldest episodes pushed out by the cap
    /// (`re_evicted`); then R_E's size, the share of it that is original demonstrations and
    /// its mean return at the epoch's end.
    pub re_far: usize,
    pub re_better: usize,
    pub re_rejected: usize,
    pub re_evicted: usize,
    pub re_size: usize,
    pub re_demo_share: f64,
    pub re_mean_return: f64,
    /// Initial/target goal pairs the goal curriculum turned down this epoch.
    pub curriculum_rejected: usize,
    /// GDP, MEP: the density fit at this epoch's end (seconds, EM iterations, points fitted).
    pub sampler_fit_secs: f64,
    pub sampler_fit_iterations: usize,
    pub sampler_fit_points: usize,
    /// PL-CGS: positive goal pairs in its buffer at the epoch's end, the share of training
    /// episodes the curriculum filtered, and the share of proposed pairs it accepted.
    pub curriculum_positives: usize,
    pub curriculum_filtered: f64,
    pub curriculum_accept_rate: f64,
    /// PSES: the variant whose policy is the output this epoch, the variant with the best test
    /// success this epoch (indices into the run's `variants`), and the share of epochs so far
    /// where the two had equal test success (optimality, thesis Table 3.2).
    pub pses_selected: usize,
    pub pses_best: usize,
    pub pses_optimality: f64,
    /// Where the epoch's time went, seconds of this epoch (measured, [`PHASES`]): collecting
    /// the training episodes (env steps, the policy's actions, the episodes into the replay
    /// and the normalisers); the policy updates, target updates included; the method's
    /// per-cycle work beside them (Goal-GAIL, Goal-SGAIL: training the discriminator); the
    /// test episodes; the goal sampler's and the curriculum's fits; writing the checkpoint
    /// before the epoch (after the previous one; 0 in a run's first row and in the first row
    /// after a resume). `disc_score_secs` is the part of
    /// `update_secs` spent scoring the batches with the discriminator (GAIL rewards).
    pub collect_secs: f64,
    pub update_secs: f64,
    pub disc_secs: f64,
    pub test_secs: f64,
    pub fit_secs: f64,
    pub checkpoint_secs: f64,
    pub disc_score_secs: f64,
}

/// The per-phase timing columns of [`EpochMetrics`] that add up to an epoch's time (with
/// `disc_score_secs` inside `update_secs`), with their labels.
pub const PHASES: [(&str, &str); 6] = [
    ("collect_secs", "collection"),
    ("update_secs", "policy updates"),
    ("disc_secs", "discriminator"),
    ("test_secs", "test episodes"),
    ("fit_secs", "goal-sampler fits"),
    ("checkpoint_secs", "checkpoint"),
];

impl EpochMetrics {
    /// A phase's seconds by its column name in [`PHASES`] (or `disc_score_secs`).
    pub fn phase_secs(&self, column: &str) -> Option<f64> {
        self.clone().phase_slot(column).copied()
    }

    /// Sets a phase's seconds by its column name (see [`Self::phase_secs`]); an unknown name
    /// is ignored.
    pub fn set_phase_secs(&mut self, column: &str, secs: f64) {
        if let Some(slot) = self.phase_slot(column) {
            *slot = secs;
        }
    }

    /// The row with every timing column (`*_secs`: the wall time, the per-phase seconds, the
    /// sampler's fit time) at 0: what two runs of one seed must agree in (straight and
    /// resumed, in process and in workers).
    pub fn without_timings(&self) -> EpochMetrics {
        let mut m = EpochMetrics {
            wall_secs: 0.0,
            sampler_fit_secs: 0.0,
            ..self.clone()
        };
        for (c, _) in PHASES.iter().chain(&[("disc_score_secs", "")]) {
            m.set_phase_secs(c, 0.0);
        }
        m
    }

    fn phase_slot(&mut self, column: &str) -> Option<&mut f64> {
        Some(match column {
            "collect_secs" => &mut self.collect_secs,
            "update_secs" => &mut self.update_secs,
            "disc_secs" => &mut self.disc_secs,
            "test_secs" => &mut self.test_secs,
            "fit_secs" => &mut self.fit_secs,
            "checkpoint_secs" => &mut self.checkpoint_secs,
            "disc_score_secs" => &mut self.disc_score_secs,
            _ => return None,
        })
    }
}

fn err(path: &Path, e: impl std::fmt::Display) -> TrainError {
    TrainError::Run(format!("{}: {e}", path.display()))
}

/// Writes `path` anew with a header and exactly these rows.
pub fn write(path: &Path, rows: &[EpochMetrics]) -> Result<(), TrainError> {
    let mut w = csv::Writer::from_path(path).map_err(|e| err(path, e))?;
    if rows.is_empty() {
        // serde writes the header with the first record; an empty file still gets one.
        w.write_record(header()).map_err(|e| err(path, e))?;
    }
    for r in rows {
        w.serialize(r).map_err(|e| err(path, e))?;
    }
    w.flush().map_err(|e| err(path, e))
}

/// The column names, in order.
pub fn header() -> Vec<String> {
    // The header serde writes for a row is the struct's field order.
    let mut w = csv::Writer::from_writer(Vec::new());
    let _ = w.serialize(EpochMetrics::default());
    let bytes = w.into_inner().unwrap_or_default();
    String::from_utf8_lossy(&bytes)
        .lines()
        .next()
        .unwrap_or_default()
        .split(',')
        .map(str::to_string)
        .collect()
}

/// Appends one row to `path` (written by [`write()`], so its header is there).
pub fn append(path: &Path, row: &EpochMetrics) -> Result<(), TrainError> {
    let f = std::fs::OpenOptions::new()
        .append(true)
        .open(path)
        .map_err(|e| err(path, e))?;
    let mut w = csv::WriterBuilder::new().has_headers(false).from_writer(f);
    w.serialize(row).map_err(|e| err(path, e))?;
    w.flush().map_err(|e| err(path, e))
}

/// Reads `path` back by column name. A file that does not parse is an error naming the file
/// and the line, never an empty history.
pub fn read(path: &Path) -> Result<Vec<EpochMetrics>, TrainError> {
    let mut r = csv::Reader::from_path(path).map_err(|e| err(path, e))?;
    let headers = r.headers().map_err(|e| err(path, e))?.clone();
    if headers.iter().all(|h| h != "epoch" && h != "test_success") {
        return Err(err(
            path,
            "line 1: not a metrics file (no epoch or test_success column)",
        ));
    }
    let mut out = Vec::new();
    for row in r.deserialize() {
        let row: EpochMetrics = row.map_err(|e| match e.position() {
            Some(p) => err(path, format!("line {}: {e}", p.line())),
            None => err(path, e),
        })?;
        out.push(row);
    }
    Ok(out)
}
