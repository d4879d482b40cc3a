//! The density-based prioritisations of thesis chapter 3 as goal samplers: GDP (goal
//! density-based hindsight experience prioritisation, section 3.2, Algorithm 1) and MEP
//! (maximum entropy-regularised prioritisation, Zhao et al. 2019, the thesis's comparison).
//!
//! Both fit a variational Bayesian Gaussian mixture ([`crate::samplers::gmm`]) once per epoch to what the
//! agent's replay holds, and draw the transitions of update batches with probabilities that
//! grow with the rank of rarity:
//!
//! - **GDP** models the goal pairs `(g_0, g'_i)` (initial achieved goal, achieved goal after step
//!   `i`) of every step of every episode. Pair `i` is drawn with probability
//!   `rank(1 - rho_bar_i) / sum rank` (eq. 3.3, the rarest pair has rank N; the normalisation of
//!   eq. 3.2 keeps the order of the densities, so the ranks of the log-likelihoods are the same),
//!   then a transition `t` uniformly from the steps before it (`t < i`), relabelled with `g'_i`.
//! - **MEP** models whole achieved-goal trajectories, flattened (`(T + 1) x goal_dim` values).
//!   Episode `j` is drawn with probability proportional to `rank_j^(1 / (temperature + 0.01))`
//!   (rarest = highest rank; temperature 1), then a step uniformly and HER `future` relabelling.
//!
//! What is the same as HER, so that only the prioritisation differs from the baseline: a share
//! `1 / (1 + k)` of each batch keeps its original goal (episode and step uniform), and batches
//! from other buffers (the demonstrations, the normaliser pass) are plain HER `future`. Before
//! the first fit (the first epoch) both sample as HER does.
//!
//! Between fits, the episodes collected in each cycle are scored with the current model and
//! ranked with the rest ([`GoalSampler::after_collect`]). A fit uses at most `max_fit_points`
//! points (a uniform subsample beyond that; every point is still scored). A checkpoint keeps
//! the model; the scores are recomputed from it on resume, which gives the same ranks.

use std::collections::VecDeque;
use std::time::Instant;

use rand::{Rng, RngCore};
use serde::{Deserialize, Serialize};

use crate::core::metrics::EpochMetrics;
use crate::core::replay::{Batch, EpisodeData, HerSampler, ReplayBuffer};
use crate::samplers::gmm::{BayesGmm, GmmConfig};
use crate::samplers::{GoalSampler, SamplerEntry};

/// GDP's settings (`[gdp]` in a run's TOML).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GdpConfig {
    /// Mixture components (the thesis does not give GDP's; 3 as for MEP).
    pub components: usize,
    /// Most goal pairs one fit sees (a uniform subsample beyond).
    pub max_fit_points: usize,
}

impl Default for GdpConfig {
    fn default() -> Self {
        GdpConfig {
            components: 3,
            max_fit_points: 100_000,
        }
    }
}

/// MEP's settings (`[mep]` in a run's TOML).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MepConfig {
    pub components: usize,
    /// Rank temperature: probabilities follow `rank^(1 / (temperature + 0.01))`.
    pub temperature: f64,
    /// Most trajectories one fit sees.
    pub max_fit_points: usize,
}

impl Default for MepConfig {
    fn default() -> Self {
        MepConfig {
            components: 3,
            temperature: 1.0,
            max_fit_points: 20_000,
        }
    }
}

/// What is modelled: GDP's goal pairs or MEP's trajectories.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Unit {
    GoalPairs,
    Trajectories,
}

/// Draw probabilities over the ranked units of the replay, as a cumulative table.
#[derive(Debug, Clone, Default)]
struct Table {
    /// (episode index in the replay, step i; 0 for trajectories), rarest last.
    units: Vec<(u32, u32)>,
    cumulative: Vec<f64>,
}

impl Table {
    fn draw(&self, rng: &mut dyn RngCore) -> (usize, usize) {
        let total = *self.cumulative.last().unwrap_or(&0.0);
        let u = rng.random::<f64>() * total;
        let k = self
            .cumulative
            .partition_point(|&c| c <= u)
            .min(self.units.len() - 1);
        (self.units[k].0 as usize, self.units[k].1 as usize)
    }
}

/// A density-prioritised goal sampler: GDP or MEP.
pub struct DensitySampler {
    unit: Unit,
    her: HerSampler,
    gmm: GmmConfig,
    max_fit_points: usize,
    /// Rank exponent: 1 for GDP, `1 / (temperature + 0.01)` for MEP.
    exponent: f64,
    model: Option<BayesGmm>,
    /// Scores of the replay's episodes from id `first_id` on (one per unit).
    first_id: u64,
    scores: VecDeque<Vec<f64>>,
    table: Option<Table>,
    /// The last fit: seconds, iterations, points.
    last_fit: (f64, usize, usize),
}

inventory::submit! {
    SamplerEntry {
        name: "gdp",
        tables: &["gdp"],
        order: 1,
        build: |s| {
            let her = HerSampler { replay_k: s.replay_k };
            Ok(Box::new(DensitySampler::gdp(&s.tables.get("gdp")?, her)))
        },
        complete: |t| t.update::<GdpConfig>("gdp", |_| {}),
    }
}

inventory::submit! {
    SamplerEntry {
        name: "mep",
        tables: &["mep"],
        order: 2,
        build: |s| {
            let her = HerSampler { replay_k: s.replay_k };
            Ok(Box::new(DensitySampler::mep(&s.tables.get("mep")?, her)))
        },
        complete: |t| t.update::<MepConfig>("mep", |_| {}),
    }
}

impl DensitySampler {
    pub fn gdp(cfg: &GdpConfig, her: HerSampler) -> Self {
        Self::new(
            Unit::GoalPairs,
            her,
            cfg.components,
            cfg.max_fit_points,
            1.0,
        )
    }

    pub fn mep(cfg: &MepConfig, her: HerSampler) -> Self {
        let exponent = 1.0 / (cfg.temperature + 0.01);
        Self::new(
            Unit::Trajectories,
            her,
            cfg.components,
            cfg.max_fit_points,
            exponent,
        )
    }

    fn new(unit: Unit, her: HerSampler, components: usize, max_fit: usize, exponent: f64) -> Self {
        DensitySampler {
            unit,
            her,
            gmm: GmmConfig {
                components,
                ..Default::default()
            },
            max_fit_points: max_fit.max(components),
            exponent,
            model: None,
            first_id: 0,
            scores: VecDeque::new(),
            table: None,
            last_fit: (0.0, 0, 0),
        }
    }

    /// The fitted model, if any.
    pub fn model(&self) -> Option<&BayesGmm> {
        self.model.as_ref()
    }

    /// The probability of drawing each unit of the replay (episode index, step), for tests and
    /// figures; empty before the first fit.
    pub fn probabilities(&self) -> Vec<((usize, usize), f64)> {
        let Some(t) = &self.table else {
            return Vec::new();
        };
        let total = t.cumulative.last().copied().unwrap_or(1.0);
        let mut prev = 0.0;
        t.units
            .iter()
            .zip(&t.cumulative)
            .map(|(&(e, i), &c)| {
                let p = (c - prev) / total;
                prev = c;
                ((e as usize, i as usize), p)
            })
            .collect()
    }

    /// The modelled points of one episode: GDP's pairs `[g_0, g'_i]` for `i = 1..=T`, or
    /// MEP's flattened trajectory.
    pub fn points(&self, e: &EpisodeData) -> Vec<f64> {
        match self.unit {
            Unit::GoalPairs => {
                let g0 = e.achieved_at(0);
                (1..=e.len())
                    .flat_map(|i| g0.iter().chain(e.achieved_at(i)).copied())
                    .collect()
            }
            Unit::Trajectories => e.achieved.clone(),
        }
    }

    fn dim(&self, e: &EpisodeData) -> usize {
        match self.unit {
            Unit::GoalPairs => 2 * e.goal_dim,
            Unit::Trajectories => e.achieved.len(),
        }
    }

    /// Brings the scores in line with the replay (drops evicted episodes, scores new ones) and
    /// ranks everything.
    fn refresh(&mut self, replay: &ReplayBuffer) {
        let Some(model) = &self.model else {
            return;
        };
        let first = replay.first_id();
        let stale = first < self.first_id
            || self.first_id + (self.scores.len() as u64) < first
            || self.scores.is_empty();
        if stale {
            self.scores.clear();
            self.first_id = first;
        }
        while self.first_id < first {
            self.scores.pop_front();
            self.first_id += 1;
        }
        let known = self.scores.len();
        for e in replay.episodes().iter().skip(known) {
            let pts = self.points(e);
            let s = if self.dim(e) == model.dim {
                model.score_samples(&pts)
            } else {
                vec![f64::NEG_INFINITY; pts.len() / self.dim(e).max(1)]
            };
            self.scores.push_back(s);
        }
        // Rank: densest first (rank 1), rarest last (rank N).
        let mut units: Vec<(f64, u32, u32)> = Vec::new();
        for (ei, s) in self.scores.iter().enumerate() {
            for (j, &v) in s.iter().enumerate() {
                let step = match self.unit {
                    Unit::GoalPairs => j as u32 + 1,
                    Unit::Trajectories => 0,
                };
                units.push((v, ei as u32, step));
            }
        }
        units.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
        let mut acc = 0.0;
        let cumulative = (1..=units.len())
            .map(|r| {
                acc += if self.exponent == 1.0 {
                    r as f64
                } else {
                    (r as f64).powf(self.exponent)
                };
                acc
            })
            .collect();
        self.table = Some(Table {
            units: units.into_iter().map(|(_, e, i)| (e, i)).collect(),
            cumulative,
        });
    }

    /// Fits the model to the replay (a subsample of at most `max_fit_points` units).
    fn fit(&mut self, replay: &ReplayBuffer, rng: &mut dyn RngCore) {
        let Some(first) = replay.episodes().front() else {
            return;
        };
        let t0 = Instant::now();
        let dim = self.dim(first);
        let mut all = Vec::new();
        for e in replay.episodes() {
            if self.dim(e) == dim {
                all.extend(self.points(e));
            }
        }
        let n = all.len() / dim;
        let x = if n > self.max_fit_points {
            // A uniform subsample without replacement (partial Fisher-Yates on the indices).
            let mut idx: Vec<usize> = (0..n).collect();
            for i in 0..self.max_fit_points {
                let j = rng.random_range(i..n);
                idx.swap(i, j);
            }
            let mut chosen = idx[..self.max_fit_points].to_vec();
            chosen.sort_unstable();
            chosen
                .iter()
                .flat_map(|&i| all[i * dim..(i + 1) * dim].iter().copied())
                .collect()
        } else {
            all
        };
        // A fit that fails (too few or degenerate points) keeps the previous model.
        if let Ok(m) = BayesGmm::fit(&x, dim, &self.gmm, rng) {
            self.last_fit = (t0.elapsed().as_secs_f64(), m.iterations, x.len() / dim);
            self.model = Some(m);
            self.scores.clear();
            self.refresh(replay);
        }
    }
}

impl GoalSampler for DensitySampler {
    fn name(&self) -> &str {
        match self.unit {
            Unit::GoalPairs => "gdp",
            Unit::Trajectories => "mep",
        }
    }

    fn sample(
        &self,
        buffer: &ReplayBuffer,
        n: usize,
        compute_reward: &dyn Fn(&[f64], &[f64]) -> f64,
        rng: &mut dyn RngCore,
    ) -> Batch {
        self.her.sample(buffer.episodes(), n, compute_reward, rng)
    }

    fn sample_replay(
        &self,
        replay: &ReplayBuffer,
        n: usize,
        compute_reward: &dyn Fn(&[f64], &[f64]) -> f64,
        rng: &mut dyn RngCore,
    ) -> Batch {
        let episodes = replay.episodes();
        let Some(table) = self.table.as_ref().filter(|t| !t.units.is_empty()) else {
            return self.sample(replay, n, compute_reward, rng);
        };
        let Some(front) = episodes.front() else {
            return Batch::default();
        };
        let mut b = Batch::shaped_like(front, n);
        let p = self.her.relabel_probability();
        for _ in 0..n {
            if rng.random::<f64>() >= p {
                // The original goal, as in HER.
                let ei = rng.random_range(0..episodes.len());
                let e = &episodes[ei];
                let t = rng.random_range(0..e.len());
                b.push_transition(e, ei, t, e.goal_at(t), None, compute_reward);
                continue;
            }
            let (ei, i) = table.draw(rng);
            let e = &episodes[ei.min(episodes.len() - 1)];
            let big_t = e.len();
            let (t, g) = match self.unit {
                // A transition before the drawn achieved goal, relabelled with it.
                Unit::GoalPairs => {
                    let i = i.clamp(1, big_t);
                    (rng.random_range(0..i), i)
                }
                // A step uniformly, then HER future.
                Unit::Trajectories => {
                    let t = rng.random_range(0..big_t);
                    (t, HerSampler::future_step(t, big_t, rng))
                }
            };
            b.push_transition(e, ei, t, e.achieved_at(g), Some(g), compute_reward);
        }
        b
    }

    fn after_collect(&mut self, replay: &ReplayBuffer) {
        self.refresh(replay);
    }

    fn end_epoch(&mut self, replay: &ReplayBuffer, rng: &mut dyn RngCore) {
        self.fit(replay, rng);
    }

    fn metrics(&self, row: &mut EpochMetrics) {
        row.sampler_fit_secs = self.last_fit.0;
        row.sampler_fit_iterations = self.last_fit.1;
        row.sampler_fit_points = self.last_fit.2;
    }

    fn state(&self) -> serde_json::Value {
        serde_json::json!({ "model": self.model, "last_fit": self.last_fit })
    }

    fn load_state(&mut self, state: &serde_json::Value) -> Result<(), String> {
        if state.is_null() {
            return Ok(());
        }
        self.model = serde_json::from_value(state["model"].clone()).map_err(|e| e.to_string())?;
        self.last_fit =
            serde_json::from_value(state["last_fit"].clone()).map_err(|e| e.to_string())?;
        self.scores.clear();
        self.table = None;
        Ok(())
    }
}
