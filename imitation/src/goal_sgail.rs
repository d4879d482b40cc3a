//! Goal-SGAIL (thesis section 4.2, the thesis's contribution): Goal-GAIL with a
//! self-adaptive expert buffer `R_E`.
//!
//! The diff from `goal_gail.rs`: `R_E` starts with the demonstrations and holds at most
//! `capacity_factor` times as many episodes (FIFO). Each new *successful* self-generated
//! episode `tau_i`, with goal pair `(g_init_i, g_o_i)` (initial achieved goal, desired goal),
//! is compared with every `tau_e` in `R_E` by
//! `d_comb = d(g_init_i, g_init_e) + d(g_o_i, g_o_e)` (the task's goal distance); with the
//! nearest `tau_e`: if `d_comb > C_comb` (1.0 for rotation goals, 0.05 for position goals) the
//! episode covers new goals and is added; otherwise it is added if its return exceeds
//! `tau_e`'s. The discriminator and the expert share of each batch come from the current
//! `R_E`; everything else is Goal-GAIL. Optionally the GAIL weight and the expert ratio decay
//! after a chosen epoch (the thesis's stated future work against the late dip below HER).

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::ddpg_her::UpdateStats;
use crate::goal_gail::{self, GoalGail};
use crate::method::{Ctx, Method};
use crate::metrics::EpochMetrics;
use crate::replay::{EpisodeData, ReplayBuffer};
use crate::run::{read_json, write_json};
use crate::trainer::TrainError;
use dexlfd_sim::{EnvSpec, GoalDistance};

/// Goal-SGAIL settings (`[goal_sgail]`: R_E's rules; the GAIL settings are `[goal_gail]`'s).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// R_E capacity as a multiple of the initial number of demonstrations.
    pub capacity_factor: usize,
    /// C_comb; `None`: 1.0 for rotation goals, 0.05 for position goals.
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
    rotation_goals: bool,
}

impl GoalSgail {
    pub fn new(cfg: Config, gail: goal_gail::Config, spec: &EnvSpec, seed: u64) -> Self {
        GoalSgail {
            cfg,
            gail: GoalGail::new(gail, spec, seed),
            rotation_goals: !matches!(spec.goal_distance, GoalDistance::Euclidean),
        }
    }
}

/// R_E's rules and counters, saved with a checkpoint (its episodes are Goal-GAIL's expert.bin).
#[derive(Serialize, Deserialize)]
struct RulesState {
    capacity_episodes: usize,
    c_comb: f64,
    added_far: usize,
    added_better: usize,
    rejected: usize,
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
            .unwrap_or(ExpertBuffer::default_c_comb(self.rotation_goals));
        self.gail.expert = ExpertBuffer::new(demos, self.cfg.capacity_factor, c_comb);
        ctx.seed_normalizers(&self.gail.expert.buffer);
        Ok(())
    }

    /// The thesis's R_E rule on each new episode.
    fn on_episode(&mut self, ctx: &mut Ctx, episode: &EpisodeData) {
        let _: Decision = self
            .gail
            .expert
            .consider(episode, &|a, b| ctx.distance(a, b));
    }

    fn after_collect(&mut self, ctx: &mut Ctx) {
        self.gail.after_collect(ctx);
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
        let x = &self.gail.expert;
        row.expert_added_far = x.added_far;
        row.expert_added_better = x.added_better;
        row.expert_rejected = x.rejected;
        row.expert_mean_return = x.mean_return();
    }

    fn save(&self, dir: &Path) -> Result<(), TrainError> {
        self.gail.save(dir)?;
        let x = &self.gail.expert;
        write_json(
            &dir.join("r_e.json"),
            &RulesState {
                capacity_episodes: x.capacity_episodes,
                c_comb: x.c_comb,
                added_far: x.added_far,
                added_better: x.added_better,
                rejected: x.rejected,
            },
        )
    }

    fn load(&mut self, dir: &Path) -> Result<(), TrainError> {
        self.gail.load(dir)?;
        let s: RulesState = read_json(&dir.join("r_e.json"))?;
        let x = &mut self.gail.expert;
        x.capacity_episodes = s.capacity_episodes;
        x.c_comb = s.c_comb;
        x.added_far = s.added_far;
        x.added_better = s.added_better;
        x.rejected = s.rejected;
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

/// The self-adaptive expert buffer with its counters.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ExpertBuffer {
    pub buffer: ReplayBuffer,
    pub capacity_episodes: usize,
    pub c_comb: f64,
    pub added_far: usize,
    pub added_better: usize,
    pub rejected: usize,
}

impl ExpertBuffer {
    /// Starts from the demonstrations.
    pub fn new(demos: Vec<EpisodeData>, capacity_factor: usize, c_comb: f64) -> Self {
        let capacity_episodes = capacity_factor.max(1) * demos.len().max(1);
        let mut buffer = ReplayBuffer::new(usize::MAX);
        for d in demos {
            buffer.push(d);
        }
        ExpertBuffer {
            buffer,
            capacity_episodes,
            c_comb,
            added_far: 0,
            added_better: 0,
            rejected: 0,
        }
    }

    /// The default C_comb for a goal distance kind.
    pub fn default_c_comb(rotation_goals: bool) -> f64 {
        if rotation_goals {
            1.0
        } else {
            0.05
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
        match decision {
            Decision::AddedFar | Decision::AddedBetter => {
                self.buffer.push(ep.clone());
                while self.buffer.len_episodes() > self.capacity_episodes {
                    self.buffer.pop_oldest();
                }
                if decision == Decision::AddedFar {
                    self.added_far += 1;
                } else {
                    self.added_better += 1;
                }
            }
            Decision::Rejected => self.rejected += 1,
            Decision::NotSuccessful => {}
        }
        decision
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
