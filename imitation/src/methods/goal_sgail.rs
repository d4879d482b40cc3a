//! Goal-SGAIL (thesis section 4.2, the thesis's contribution): Goal-GAIL with a
//! self-adaptive expert buffer `R_E`.
//!
//! The diff from `goal_gail.rs`: `R_E` starts with the demonstrations and holds at most
//! `capacity_factor` times as many episodes (FIFO). Each new *successful* self-generated
//! episode `tau_i`, with goal pair `(g_init_i, g_o_i)` (initial achieved goal, desired goal),
//! is compared with every `tau_e` in `R_E` by
//! `d_comb = d(g_init_i, g_init_e) + d(g_o_i, g_o_e)` (the task's goal distance); with the
//! nearest `tau_e`: if `d_comb > C_comb` the episode covers new goals and is added; otherwise
//! it is added if its return exceeds `tau_e`'s.
//!
//! C_comb is in the task's own units: the thesis set 0.05 for Fetch's 0.3 m target box and
//! 1.0 for rotation goals (section 4.2.3). By default it is a sixth of one goal coordinate's
//! range ([`C_COMB_FRACTION`] of `EnvSpec::goal_width`), which gives back 0.05 on Fetch and
//! 1.05 on rotations, and 0.2 on a point task with goals in [-0.6, 0.6]^2 instead of Fetch's
//! 0.05, which would count almost every success there as "far".
//!
//! The discriminator and the expert share of each batch come from the current
//! `R_E`; everything else is Goal-GAIL. Optionally the GAIL weight and the expert ratio decay
//! after a chosen epoch (the thesis's stated future work against the late dip below HER).

use std::collections::VecDeque;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::agent::steps::UpdateStats;
use crate::core::error::TrainError;
use crate::core::error::{read_json, write_json};
use crate::core::metrics::EpochMetrics;
use crate::core::replay::{EpisodeData, ReplayBuffer};
use crate::methods::goal_gail::{self, GoalGail};
use crate::methods::{Ctx, Method, MethodEntry};
use dexlfd_sim::EnvSpec;

/// Goal-SGAIL settings (`[goal_sgail]`: R_E's rules; the GAIL settings are `[goal_gail]`'s).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// R_E capacity as a multiple of the initial number of demonstrations.
    pub capacity_factor: usize,
    /// C_comb, in the task's goal-distance units; `None`: [`C_COMB_FRACTION`] of one goal
    /// coordinate's range (Fetch 0.05, rotation goals 1.05, point-push 0.27 at its default
    /// 0.8 goal range), see [`ExpertBuffer::default_c_comb`].
    pub c_comb: Option<f64>,
    /// From this epoch on, multiply the GAIL weight and the expert ratio by `anneal_factor`
    /// each epoch (`None`: no annealing, as in the thesis).
    pub anneal_after_epoch: Option<usize>,
    pub anneal_factor: f64,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            capacity_factor: 10,
            c_comb: None,
            anneal_after_epoch: None,
            anneal_factor: 0.9,
        }
    }
}

/// Goal-SGAIL: Goal-GAIL whose expert buffer is R_E.
pub struct GoalSgail {
    pub cfg: Config,
    /// Goal-GAIL, with R_E as its expert buffer.
    pub gail: GoalGail,
}

impl GoalSgail {
    pub fn new(cfg: Config, gail: goal_gail::Config, spec: &EnvSpec, seed: u64) -> Self {
        GoalSgail {
            cfg,
            gail: GoalGail::new(gail, spec, seed),
        }
    }
}

/// R_E's rules and counters, saved with a checkpoint (its episodes are Goal-GAIL's expert.bin).
#[derive(Serialize, Deserialize)]
struct RulesState {
    capacity_episodes: usize,
    c_comb: f64,
    total: Counts,
    epoch: Counts,
    is_demo: VecDeque<bool>,
}

inventory::submit! {
    MethodEntry {
        name: "goal-sgail",
        aliases: &["sgail"],
        needs_demos: true,
        tables: &["goal_sgail", "goal_gail"],
        order: 3,
        build: |s| {
            let gail = goal_gail::config(s)?;
            Ok(Box::new(GoalSgail::new(s.tables.get("goal_sgail")?, gail, s.spec, s.seed)))
        },
        complete: |t| {
            t.update::<Config>("goal_sgail", |_| {})?;
            t.update::<goal_gail::Config>("goal_gail", |_| {})
        },
    }
}

impl Method for GoalSgail {
    fn name(&self) -> &str {
        "goal-sgail"
    }

    fn needs_demos(&self) -> bool {
        true
    }

    /// R_E starts as the demos, capped at `capacity_factor` times their number.
    fn start(&mut self, ctx: &mut Ctx, demos: Vec<EpisodeData>) -> Result<(), TrainError> {
        let c_comb = self
            .cfg
            .c_comb
            .unwrap_or_else(|| ExpertBuffer::default_c_comb(ctx.spec));
        self.gail.expert = ExpertBuffer::new(demos, self.cfg.capacity_factor, c_comb);
        ctx.seed_normalizers(&self.gail.expert.buffer);
        Ok(())
    }

    /// The thesis's R_E rule on each new episode.
    fn on_episode(&mut self, ctx: &mut Ctx, episode: &EpisodeData) {
        self.gail.on_episode(ctx, episode);
        let _: Decision = self
            .gail
            .expert
            .consider(episode, &|a, b| ctx.distance(a, b));
    }

    fn after_collect(&mut self, ctx: &mut Ctx) {
        self.gail.after_collect(ctx);
    }

    fn end_cycle(&mut self, ctx: &mut Ctx) {
        self.gail.end_cycle(ctx);
    }

    fn update(&mut self, ctx: &mut Ctx) -> UpdateStats {
        self.gail.update(ctx)
    }

    /// The optional annealing of the GAIL weight and the expert ratio.
    fn end_epoch(&mut self, epochs_done: usize) {
        if self
            .cfg
            .anneal_after_epoch
            .is_some_and(|e| epochs_done >= e)
        {
            self.gail.cfg.gail_weight *= self.cfg.anneal_factor;
            self.gail.cfg.expert_ratio *= self.cfg.anneal_factor;
        }
    }

    fn metrics(&mut self, row: &mut EpochMetrics) {
        self.gail.metrics(row);
        let x = &mut self.gail.expert;
        let c = x.take_epoch_counts();
        row.re_far = c.far;
        row.re_better = c.better;
        row.re_rejected = c.rejected;
        row.re_evicted = c.evicted;
        row.re_size = x.buffer.len_episodes();
        row.re_demo_share = x.demo_share();
        row.re_mean_return = x.mean_return();
    }

    fn save(&self, dir: &Path) -> Result<(), TrainError> {
        self.gail.save(dir)?;
        let x = &self.gail.expert;
        write_json(
            &dir.join("r_e.json"),
            &RulesState {
                capacity_episodes: x.capacity_episodes,
                c_comb: x.c_comb,
                total: x.total,
                epoch: x.epoch,
                is_demo: x.is_demo.clone(),
            },
        )
    }

    fn load(&mut self, dir: &Path) -> Result<(), TrainError> {
        self.gail.load(dir)?;
        let s: RulesState = read_json(&dir.join("r_e.json"))?;
        let x = &mut self.gail.expert;
        x.capacity_episodes = s.capacity_episodes;
        x.c_comb = s.c_comb;
        x.total = s.total;
        x.epoch = s.epoch;
        if s.is_demo.len() != x.buffer.len_episodes() {
            return Err(TrainError::Run(format!(
                "{}: R_E has {} episodes in expert.bin but {} origin flags",
                dir.join("r_e.json").display(),
                x.buffer.len_episodes(),
                s.is_demo.len()
            )));
        }
        x.is_demo = s.is_demo;
        Ok(())
    }
}

/// What R_E did with an episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Decision {
    /// Not successful: never considered.
    NotSuccessful,
    /// Added: no expert episode has a goal pair within C_comb.
    AddedFar,
    /// Added: a near expert episode exists and this one has a higher return.
    AddedBetter,
    /// Kept out: a near expert episode is at least as good.
    Rejected,
}

/// R_E's decisions, counted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Counts {
    pub far: usize,
    pub better: usize,
    pub rejected: usize,
    /// Oldest episodes pushed out by the cap.
    pub evicted: usize,
}

/// The fraction of one goal coordinate's range that C_comb is by default: the thesis's values
/// come back from it (Fetch: 0.3 m / 6 = 0.05; rotation goals: 2 pi / 6 = 1.05 for the
/// thesis's 1.0).
pub const C_COMB_FRACTION: f64 = 1.0 / 6.0;

/// The self-adaptive expert buffer with its counters.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ExpertBuffer {
    pub buffer: ReplayBuffer,
    /// Whether each episode of `buffer` (oldest first) is an original demonstration.
    pub is_demo: VecDeque<bool>,
    pub capacity_episodes: usize,
    pub c_comb: f64,
    /// Since the run began.
    pub total: Counts,
    /// Since the last [`ExpertBuffer::take_epoch_counts`].
    pub epoch: Counts,
}

impl ExpertBuffer {
    /// Starts from the demonstrations.
    pub fn new(demos: Vec<EpisodeData>, capacity_factor: usize, c_comb: f64) -> Self {
        let capacity_episodes = capacity_factor.max(1) * demos.len().max(1);
        let mut buffer = ReplayBuffer::new(usize::MAX);
        let is_demo = demos.iter().map(|_| true).collect();
        for d in demos {
            buffer.push(d);
        }
        ExpertBuffer {
            buffer,
            is_demo,
            capacity_episodes,
            c_comb,
            total: Counts::default(),
            epoch: Counts::default(),
        }
    }

    /// The default C_comb of a task: [`C_COMB_FRACTION`] of one goal coordinate's range
    /// (`EnvSpec::goal_width`), or the success threshold where the task declares no range.
    pub fn default_c_comb(spec: &EnvSpec) -> f64 {
        if spec.goal_width > 0.0 {
            C_COMB_FRACTION * spec.goal_width
        } else {
            spec.success_threshold
        }
    }

    /// Applies the thesis's rule to one episode (see the module docs).
    pub fn consider(
        &mut self,
        ep: &EpisodeData,
        distance: &dyn Fn(&[f64], &[f64]) -> f64,
    ) -> Decision {
        if !ep.success {
            return Decision::NotSuccessful;
        }
        let (gi, go) = ep.goal_pair();
        let nearest = self
            .buffer
            .episodes()
            .iter()
            .map(|e| {
                let (ei, eo) = e.goal_pair();
                (distance(gi, ei) + distance(go, eo), e.return_)
            })
            .min_by(|a, b| a.0.total_cmp(&b.0));
        let decision = match nearest {
            None => Decision::AddedFar,
            Some((d, _)) if d > self.c_comb => Decision::AddedFar,
            Some((_, ret)) if ep.return_ > ret => Decision::AddedBetter,
            Some(_) => Decision::Rejected,
        };
        let mut count = |f: fn(&mut Counts) -> &mut usize| {
            *f(&mut self.total) += 1;
            *f(&mut self.epoch) += 1;
        };
        match decision {
            Decision::AddedFar => count(|c| &mut c.far),
            Decision::AddedBetter => count(|c| &mut c.better),
            Decision::Rejected => count(|c| &mut c.rejected),
            Decision::NotSuccessful => {}
        }
        if matches!(decision, Decision::AddedFar | Decision::AddedBetter) {
            self.buffer.push(ep.clone());
            self.is_demo.push_back(false);
            while self.buffer.len_episodes() > self.capacity_episodes {
                self.buffer.pop_oldest();
                self.is_demo.pop_front();
                count(|c| &mut c.evicted);
            }
        }
        decision
    }

    /// This epoch's counts, and a fresh count for the next.
    pub fn take_epoch_counts(&mut self) -> Counts {
        std::mem::take(&mut self.epoch)
    }

    /// The share of R_E's episodes that are original demonstrations.
    pub fn demo_share(&self) -> f64 {
        let n = self.is_demo.len();
        if n == 0 {
            0.0
        } else {
            self.is_demo.iter().filter(|&&d| d).count() as f64 / n as f64
        }
    }

    /// Mean return of the episodes in R_E.
    pub fn mean_return(&self) -> f64 {
        let e = self.buffer.episodes();
        if e.is_empty() {
            0.0
        } else {
            e.iter().map(|x| x.return_).sum::<f64>() / e.len() as f64
        }
    }
}
