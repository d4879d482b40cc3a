//! PL-CGS, policy-level-based curriculum goal selection (thesis section 3.3, Algorithms 3 and
//! 4), as a goal curriculum.
//!
//! - **Policy level of HER-expanded goal pairs.** Each collected training episode gives `T`
//!   pairs `gp_t = (g_init, g_t)`, `g_t` the achieved goal after step `t`, each labelled with
//!   `C = C1 * C2 * C3` (eq. 3.4) computed as if `g_t` were the episode's goal and the object
//!   stayed at `g_t` after step `t` (the thesis's assumption): `C1` (final step within the
//!   success threshold of the goal) is then 1; `C2`, the goal-stay ratio, is the number of
//!   steps counted back from the end that are within the threshold of `g_t`, over `T`; `C3` is
//!   1 when `g_t` is not within the threshold of `g_init` (the object moved). Within the
//!   threshold means the task's own success test.
//! - **Buffer.** Pairs with `C` in `(c_min, c_max)` = (0.1, 0.9) (eq. 3.5) are positive, the
//!   rest negative; the buffer keeps the pairs of the most recent `buffer_episodes` episodes.
//!   The thesis keeps the last 2 cycles of 40 episodes (Fetch) or 5 (hand); our cycles collect
//!   fewer episodes (one worker), so the buffer is given in episodes: 80 by default (use 200
//!   for hand tasks). Analysis starts once the buffer is half full.
//! - **Model, refitted after every cycle.** `pl-cgs-gmm`: a Bayesian Gaussian mixture of the
//!   positive pairs; a proposed pair is accepted when its log-likelihood exceeds
//!   `s_tol = gamma (s_high - s_low) + s_low` (eq. 3.6), `s_high`/`s_low` the highest and lowest
//!   log-likelihood of the positives (the thesis gives no gamma; ours is 0.5). `pl-cgs-mlp`: an
//!   MLP discriminator (3 x 256) trained to tell positives (1) from negatives (0) with the
//!   cycle's number of batches; a pair is accepted when its output exceeds 0.6.
//! - **Selection at reset.** 25% of training episodes are not filtered (the thesis's guard
//!   against a local minimum); the others are reset until the model accepts their (initial,
//!   target) pair ([`crate::curricula::MAX_RESETS`] at most). Until the first model every pair
//!   is accepted.

use std::collections::VecDeque;

use dexlfd_sim::EnvSpec;
use rand::{Rng, RngCore, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::core::metrics::EpochMetrics;
use crate::core::replay::{EpisodeData, ReplayBuffer};
use crate::curricula::{CurriculumEntry, CurriculumSettings, GoalCurriculum};
use crate::nn::classifier::Classifier;
use crate::nn::nets::LayerParams;
use crate::samplers::gmm::{BayesGmm, GmmConfig};

/// PL-CGS's settings (`[pl_cgs]` in a run's TOML).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlCgsConfig {
    /// The GOID band: a pair is positive when `c_min < C < c_max`.
    pub c_min: f64,
    pub c_max: f64,
    /// Share of training episodes that skip the curriculum.
    pub unfiltered: f64,
    /// Episodes whose goal pairs the buffer keeps.
    pub buffer_episodes: usize,
    /// GMM version: components and the tolerance factor gamma of eq. 3.6.
    pub components: usize,
    pub gamma: f64,
    /// MLP version: hidden layers, acceptance threshold, batches per cycle (0: the run's
    /// `batches_per_cycle`), batch size, learning rate.
    pub disc_hidden: Vec<usize>,
    pub disc_threshold: f64,
    pub disc_batches: usize,
    pub disc_batch_size: usize,
    pub disc_lr: f64,
}

impl Default for PlCgsConfig {
    fn default() -> Self {
        PlCgsConfig {
            c_min: 0.1,
            c_max: 0.9,
            unfiltered: 0.25,
            buffer_episodes: 80,
            components: 3,
            gamma: 0.5,
            disc_hidden: vec![256, 256, 256],
            disc_threshold: 0.6,
            disc_batches: 0,
            disc_batch_size: 256,
            disc_lr: 1e-3,
        }
    }
}

/// The `[pl_cgs]` table, checked.
fn config(s: &CurriculumSettings<'_>) -> Result<PlCgsConfig, String> {
    let pl: PlCgsConfig = s.tables.get("pl_cgs")?;
    if !(0.0..=1.0).contains(&pl.unfiltered) || pl.c_min >= pl.c_max || pl.buffer_episodes == 0 {
        return Err("pl_cgs: unfiltered must be within [0, 1], c_min below c_max, buffer_episodes at least 1".into());
    }
    Ok(pl)
}

fn build(s: &CurriculumSettings<'_>, kind: PlCgsModel) -> Result<Box<dyn GoalCurriculum>, String> {
    Ok(Box::new(PlCgs::new(
        config(s)?,
        kind,
        s.spec,
        s.batches_per_cycle,
        s.seed,
    )))
}

inventory::submit! {
    CurriculumEntry {
        name: "pl-cgs-gmm",
        tables: &["pl_cgs"],
        order: 1,
        build: |s| build(s, PlCgsModel::Gmm),
        complete: |t| t.update::<PlCgsConfig>("pl_cgs", |_| {}),
    }
}

inventory::submit! {
    CurriculumEntry {
        name: "pl-cgs-mlp",
        tables: &["pl_cgs"],
        order: 2,
        build: |s| build(s, PlCgsModel::Mlp),
        complete: |t| t.update::<PlCgsConfig>("pl_cgs", |_| {}),
    }
}

/// Which model of the positive pairs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum PlCgsModel {
    Gmm,
    Mlp,
}

/// The policy levels `C` of an episode's `T` HER-expanded goal pairs `(g_init, g_t)`,
/// `t = 1..=T` (module docs), with `reached(a, g)` the task's success test.
pub fn policy_levels(e: &EpisodeData, reached: &dyn Fn(&[f64], &[f64]) -> bool) -> Vec<f64> {
    let big_t = e.len();
    let g_init = e.achieved_at(0);
    (1..=big_t)
        .map(|t| {
            let g_t = e.achieved_at(t);
            if reached(g_t, g_init) {
                return 0.0; // C3 = 0: the object did not move away.
            }
            // Steps t..=T count as reached (the stay assumption); then back from t - 1.
            let mut stay = big_t + 1 - t;
            for j in (1..t).rev() {
                if !reached(e.achieved_at(j), g_t) {
                    break;
                }
                stay += 1;
            }
            stay as f64 / big_t as f64
        })
        .collect()
}

/// Counters of one epoch.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
struct Counts {
    episodes: usize,
    filtered: usize,
    proposed: usize,
    accepted: usize,
}

/// The `pl-cgs-mlp` model: a [`Classifier`] of positive (label 1) against negative (0)
/// goal pairs, without the gradient penalty.
fn pair_classifier(d_in: usize, hidden: &[usize], lr: f64, rng: &mut impl Rng) -> Classifier {
    let sizes: Vec<usize> = std::iter::once(d_in)
        .chain(hidden.iter().copied())
        .chain(std::iter::once(1))
        .collect();
    Classifier::new(&crate::agent::init_params(&sizes, rng), lr)
}

/// The PL-CGS curriculum (module docs).
pub struct PlCgs {
    cfg: PlCgsConfig,
    kind: PlCgsModel,
    spec: EnvSpec,
    batches: usize,
    /// Per stored episode: its positive pairs and its negative pairs (flattened).
    pairs: VecDeque<(Vec<f64>, Vec<f64>)>,
    gmm: Option<(BayesGmm, f64)>,
    disc: Option<Classifier>,
    /// The model's own generator (fits, discriminator batches).
    rng: rand_chacha::ChaCha8Rng,
    counts: Counts,
    last: Counts,
    last_loss: f64,
}

impl PlCgs {
    /// A curriculum for a task with `spec`; `batches` is the run's updates per cycle (the MLP
    /// version trains as many batches, unless `disc_batches` is set).
    pub fn new(
        cfg: PlCgsConfig,
        kind: PlCgsModel,
        spec: &EnvSpec,
        batches: usize,
        seed: u64,
    ) -> Self {
        let batches = if cfg.disc_batches > 0 {
            cfg.disc_batches
        } else {
            batches.max(1)
        };
        PlCgs {
            cfg,
            kind,
            spec: spec.clone(),
            batches,
            pairs: VecDeque::new(),
            gmm: None,
            disc: None,
            rng: rand_chacha::ChaCha8Rng::seed_from_u64(crate::core::seeds::curriculum_rng(seed)),
            counts: Counts::default(),
            last: Counts::default(),
            last_loss: 0.0,
        }
    }

    /// Whether a model is in force (before that, every pair is accepted).
    pub fn ready(&self) -> bool {
        self.gmm.is_some() || self.disc.is_some()
    }

    /// Positive pairs in the buffer.
    pub fn positives(&self) -> usize {
        let d = 2 * self.spec.goal_dim;
        self.pairs.iter().map(|p| p.0.len() / d).sum()
    }

    /// The GMM version's tolerance score `s_tol`, once fitted.
    pub fn tolerance(&self) -> Option<f64> {
        self.gmm.as_ref().map(|g| g.1)
    }

    /// Whether the current model takes the pair `[g_init, g_o]` (true before any model).
    pub fn model_accepts(&self, pair: &[f64]) -> bool {
        match (self.kind, &self.gmm, &self.disc) {
            (PlCgsModel::Gmm, Some((m, tol)), _) => m.score(pair) > *tol,
            (PlCgsModel::Mlp, _, Some(d)) => {
                let x: Vec<f32> = pair.iter().map(|&v| v as f32).collect();
                d.prob(&x) > self.cfg.disc_threshold
            }
            _ => true,
        }
    }

    fn refit(&mut self) {
        let d = 2 * self.spec.goal_dim;
        if self.pairs.len() * 2 < self.cfg.buffer_episodes {
            return;
        }
        let pos: Vec<f64> = self
            .pairs
            .iter()
            .flat_map(|p| p.0.iter().copied())
            .collect();
        match self.kind {
            PlCgsModel::Gmm => {
                let gmm = GmmConfig {
                    components: self.cfg.components,
                    ..Default::default()
                };
                // Too few or degenerate positives keep the previous model.
                if let Ok(m) = BayesGmm::fit(&pos, d, &gmm, &mut self.rng) {
                    let s = m.score_samples(&pos);
                    let lo = s.iter().copied().fold(f64::INFINITY, f64::min);
                    let hi = s.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                    let tol = self.cfg.gamma * (hi - lo) + lo;
                    self.gmm = Some((m, tol));
                }
            }
            PlCgsModel::Mlp => {
                let neg: Vec<f64> = self
                    .pairs
                    .iter()
                    .flat_map(|p| p.1.iter().copied())
                    .collect();
                let (np, nn) = (pos.len() / d, neg.len() / d);
                if np == 0 || nn == 0 {
                    return;
                }
                if self.disc.is_none() {
                    self.disc = Some(pair_classifier(
                        d,
                        &self.cfg.disc_hidden,
                        self.cfg.disc_lr,
                        &mut self.rng,
                    ));
                }
                let half = (self.cfg.disc_batch_size / 2).max(1);
                let mut loss = 0.0;
                for _ in 0..self.batches {
                    let draw = |src: &[f64], n: usize, rng: &mut rand_chacha::ChaCha8Rng| {
                        (0..half)
                            .flat_map(|_| {
                                let i = rng.random_range(0..n);
                                src[i * d..(i + 1) * d]
                                    .iter()
                                    .map(|&v| v as f32)
                                    .collect::<Vec<_>>()
                            })
                            .collect::<Vec<f32>>()
                    };
                    let p = draw(&pos, np, &mut self.rng);
                    let q = draw(&neg, nn, &mut self.rng);
                    if let Some(disc) = self.disc.as_mut() {
                        loss = disc.step(&p, &q, None).loss;
                    }
                }
                self.last_loss = loss;
            }
        }
    }
}

/// What a checkpoint keeps of PL-CGS.
#[derive(Serialize, Deserialize)]
struct Saved {
    pairs: VecDeque<(Vec<f64>, Vec<f64>)>,
    gmm: Option<(BayesGmm, f64)>,
    disc: Option<Vec<LayerParams>>,
    rng: rand_chacha::ChaCha8Rng,
    counts: Counts,
    last: Counts,
}

impl GoalCurriculum for PlCgs {
    fn name(&self) -> &str {
        match self.kind {
            PlCgsModel::Gmm => "pl-cgs-gmm",
            PlCgsModel::Mlp => "pl-cgs-mlp",
        }
    }

    fn filters(&mut self, rng: &mut dyn RngCore) -> bool {
        self.counts.episodes += 1;
        let f = rng.random::<f64>() >= self.cfg.unfiltered;
        self.counts.filtered += f as usize;
        f
    }

    fn accept(&mut self, initial: &[f64], desired: &[f64], _rng: &mut dyn RngCore) -> bool {
        let pair: Vec<f64> = initial.iter().chain(desired).copied().collect();
        let ok = self.model_accepts(&pair);
        self.counts.proposed += 1;
        self.counts.accepted += ok as usize;
        ok
    }

    fn on_episode(&mut self, e: &EpisodeData) {
        let spec = &self.spec;
        let levels = policy_levels(e, &|a, g| spec.is_success(a, g));
        let g0 = e.achieved_at(0);
        let (mut pos, mut neg) = (Vec::new(), Vec::new());
        for (k, c) in levels.iter().enumerate() {
            let side = if *c > self.cfg.c_min && *c < self.cfg.c_max {
                &mut pos
            } else {
                &mut neg
            };
            side.extend_from_slice(g0);
            side.extend_from_slice(e.achieved_at(k + 1));
        }
        self.pairs.push_back((pos, neg));
        while self.pairs.len() > self.cfg.buffer_episodes {
            self.pairs.pop_front();
        }
    }

    fn end_cycle(&mut self, _rng: &mut dyn RngCore) {
        self.refit();
    }

    fn end_epoch(&mut self, _replay: &ReplayBuffer, _test_success: f64) {
        self.last = std::mem::take(&mut self.counts);
    }

    fn metrics(&self, row: &mut EpochMetrics) {
        row.curriculum_positives = self.positives();
        row.curriculum_filtered = self.last.filtered as f64 / self.last.episodes.max(1) as f64;
        row.curriculum_accept_rate = self.last.accepted as f64 / self.last.proposed.max(1) as f64;
        if self.kind == PlCgsModel::Mlp {
            row.disc_loss = self.last_loss;
        }
    }

    fn state(&self) -> serde_json::Value {
        serde_json::to_value(Saved {
            pairs: self.pairs.clone(),
            gmm: self.gmm.clone(),
            disc: self.disc.as_ref().map(|d| d.params()),
            rng: self.rng.clone(),
            counts: self.counts,
            last: self.last,
        })
        .unwrap_or(serde_json::Value::Null)
    }

    fn load_state(&mut self, state: &serde_json::Value) -> Result<(), String> {
        if state.is_null() {
            return Ok(());
        }
        let s: Saved = serde_json::from_value(state.clone()).map_err(|e| e.to_string())?;
        self.pairs = s.pairs;
        self.gmm = s.gmm;
        // The classifier's Adam state is not kept: a resumed run restarts its moments.
        self.disc = s.disc.map(|p| Classifier::new(&p, self.cfg.disc_lr));
        self.rng = s.rng;
        self.counts = s.counts;
        self.last = s.last;
        Ok(())
    }
}
