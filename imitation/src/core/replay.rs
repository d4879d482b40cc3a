//! Episodic replay storage and the HER sampler.
//!
//! HER is a sampler, not an algorithm: [`HerSampler::sample`] draws transitions from whole
//! episodes and relabels goals with the `future` strategy, computing rewards with a pure
//! `compute_reward(achieved, desired)` — never an environment handle.

use std::collections::VecDeque;

use dexlfd_sim::{EnvSpec, Obs, Step};
use rand::Rng;
use serde::{Deserialize, Serialize};

/// One stored episode of `T` transitions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeData {
    pub obs_dim: usize,
    pub goal_dim: usize,
    pub action_dim: usize,
    /// (T + 1) x obs_dim.
    pub obs: Vec<f64>,
    /// (T + 1) x goal_dim.
    pub achieved: Vec<f64>,
    /// T x goal_dim: the goal when each action was taken.
    pub goals: Vec<f64>,
    /// T x action_dim.
    pub actions: Vec<f64>,
    /// Sum of the environment rewards.
    pub return_: f64,
    /// Success at the final step.
    pub success: bool,
}

impl EpisodeData {
    /// An episode of no steps yet, from the observation after a reset.
    pub fn start(spec: &EnvSpec, first: &Obs) -> Self {
        EpisodeData {
            obs_dim: spec.observation_dim,
            goal_dim: spec.goal_dim,
            action_dim: spec.action_dim,
            obs: first.observation.clone(),
            achieved: first.achieved_goal.clone(),
            goals: Vec::new(),
            actions: Vec::new(),
            return_: 0.0,
            success: false,
        }
    }

    /// Appends one step: the goal and action it was taken with, and what the env returned.
    pub fn push_step(&mut self, goal: &[f64], action: &[f64], step: &Step) {
        self.goals.extend_from_slice(goal);
        self.actions.extend_from_slice(action);
        self.obs.extend_from_slice(&step.obs.observation);
        self.achieved.extend_from_slice(&step.obs.achieved_goal);
        self.return_ += step.reward;
        self.success = step.info.is_success;
    }

    /// Transitions in the episode.
    pub fn len(&self) -> usize {
        self.actions.len() / self.action_dim.max(1)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn obs_at(&self, t: usize) -> &[f64] {
        &self.obs[t * self.obs_dim..(t + 1) * self.obs_dim]
    }

    pub fn achieved_at(&self, t: usize) -> &[f64] {
        &self.achieved[t * self.goal_dim..(t + 1) * self.goal_dim]
    }

    pub fn goal_at(&self, t: usize) -> &[f64] {
        &self.goals[t * self.goal_dim..(t + 1) * self.goal_dim]
    }

    pub fn action_at(&self, t: usize) -> &[f64] {
        &self.actions[t * self.action_dim..(t + 1) * self.action_dim]
    }

    /// The initial achieved goal and the desired goal: the episode's goal pair
    /// `(g_init, g_o)` (Goal-SGAIL).
    pub fn goal_pair(&self) -> (&[f64], &[f64]) {
        (
            self.achieved_at(0),
            self.goal_at(self.len().saturating_sub(1)),
        )
    }

    /// From a dataset episode's arrays.
    pub fn from_arrays(a: &dexlfd_datasets::EpisodeArrays) -> Self {
        EpisodeData {
            obs_dim: a.obs_dim,
            goal_dim: a.goal_dim,
            action_dim: a.action_dim,
            obs: a.observations.clone(),
            achieved: a.achieved_goals.clone(),
            goals: a.desired_goals.clone(),
            actions: a.actions.clone(),
            return_: a.rewards.iter().sum(),
            success: a.success,
        }
    }
}

/// FIFO store of whole episodes, bounded by a number of transitions.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct ReplayBuffer {
    pub capacity_transitions: usize,
    episodes: VecDeque<EpisodeData>,
    transitions: usize,
    /// Episodes dropped from the front so far: the id of the oldest stored episode.
    #[serde(default)]
    evicted: u64,
}

impl ReplayBuffer {
    pub fn new(capacity_transitions: usize) -> Self {
        ReplayBuffer {
            capacity_transitions,
            episodes: VecDeque::new(),
            transitions: 0,
            evicted: 0,
        }
    }

    /// Adds an episode, dropping the oldest ones past the capacity.
    pub fn push(&mut self, e: EpisodeData) {
        self.transitions += e.len();
        self.episodes.push_back(e);
        while self.transitions > self.capacity_transitions && self.episodes.len() > 1 {
            if let Some(old) = self.episodes.pop_front() {
                self.transitions -= old.len();
                self.evicted += 1;
            }
        }
    }

    pub fn episodes(&self) -> &VecDeque<EpisodeData> {
        &self.episodes
    }

    /// The id of the oldest stored episode (episodes are numbered in the order pushed, from 0):
    /// the episode at index `i` has id `first_id() + i`.
    pub fn first_id(&self) -> u64 {
        self.evicted
    }

    pub fn len_episodes(&self) -> usize {
        self.episodes.len()
    }

    pub fn len_transitions(&self) -> usize {
        self.transitions
    }

    pub fn is_empty(&self) -> bool {
        self.episodes.is_empty()
    }

    /// Drops the oldest episode.
    pub fn pop_oldest(&mut self) -> Option<EpisodeData> {
        let e = self.episodes.pop_front()?;
        self.transitions -= e.len();
        self.evicted += 1;
        Some(e)
    }

    /// Replaces the episode at `i`.
    pub fn replace(&mut self, i: usize, e: EpisodeData) {
        if let Some(slot) = self.episodes.get_mut(i) {
            self.transitions = self.transitions - slot.len() + e.len();
            *slot = e;
        }
    }
}

/// A batch of transitions, row-major.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Batch {
    pub n: usize,
    pub obs_dim: usize,
    pub goal_dim: usize,
    pub action_dim: usize,
    pub obs: Vec<f64>,
    pub next_obs: Vec<f64>,
    pub goals: Vec<f64>,
    pub actions: Vec<f64>,
    /// Achieved goal after the transition.
    pub next_achieved: Vec<f64>,
    /// `compute_reward(next_achieved, goal)`.
    pub rewards: Vec<f64>,
    /// For each row: (episode index, t, index of the achieved goal used as goal, if relabelled).
    pub sources: Vec<(usize, usize, Option<usize>)>,
}

impl Batch {
    /// An empty batch for `n` rows with the sizes of `e`'s transitions (rows are added with
    /// [`Batch::push_transition`]).
    pub fn shaped_like(e: &EpisodeData, n: usize) -> Batch {
        Batch {
            n,
            obs_dim: e.obs_dim,
            goal_dim: e.goal_dim,
            action_dim: e.action_dim,
            ..Default::default()
        }
    }

    /// Appends transition `t` of episode `e` (index `ei` in its buffer) with `goal` as its goal
    /// (`source`: the step of `e` whose achieved goal it is, if relabelled) and the reward
    /// `compute_reward(achieved at t + 1, goal)`. Samplers build their batches with this.
    pub fn push_transition(
        &mut self,
        e: &EpisodeData,
        ei: usize,
        t: usize,
        goal: &[f64],
        source: Option<usize>,
        compute_reward: &dyn Fn(&[f64], &[f64]) -> f64,
    ) {
        self.obs.extend_from_slice(e.obs_at(t));
        self.next_obs.extend_from_slice(e.obs_at(t + 1));
        self.goals.extend_from_slice(goal);
        self.actions.extend_from_slice(e.action_at(t));
        self.next_achieved.extend_from_slice(e.achieved_at(t + 1));
        self.rewards
            .push(compute_reward(e.achieved_at(t + 1), goal));
        self.sources.push((ei, t, source));
    }

    /// Rows of `other` appended after these.
    pub fn extend(&mut self, other: Batch) {
        self.n += other.n;
        self.obs.extend(other.obs);
        self.next_obs.extend(other.next_obs);
        self.goals.extend(other.goals);
        self.actions.extend(other.actions);
        self.next_achieved.extend(other.next_achieved);
        self.rewards.extend(other.rewards);
        self.sources.extend(other.sources);
    }
}

/// Hindsight experience replay with the `future` strategy.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HerSampler {
    /// Relabelled goals per original one: a goal is relabelled with probability
    /// `1 - 1 / (1 + replay_k)` (0.8 for k = 4).
    pub replay_k: usize,
}

impl HerSampler {
    pub fn relabel_probability(&self) -> f64 {
        1.0 - 1.0 / (1.0 + self.replay_k as f64)
    }

    /// The `future` step for transition `t` of an episode of `big_t` steps:
    /// `t + 1 + floor(U * (big_t - t))`, capped at `big_t` (one uniform draw).
    pub fn future_step(t: usize, big_t: usize, rng: &mut (impl Rng + ?Sized)) -> usize {
        let offset = (rng.random::<f64>() * (big_t - t) as f64) as usize;
        (t + 1 + offset).min(big_t)
    }

    /// `n` transitions: an episode uniformly, a step `t` uniformly; with the relabel probability
    /// the goal becomes the achieved goal at `t + 1 + floor(U * (T - t))` capped at `T` (a step
    /// at or after the transition's next state, in the same episode).
    pub fn sample(
        &self,
        episodes: &VecDeque<EpisodeData>,
        n: usize,
        compute_reward: &dyn Fn(&[f64], &[f64]) -> f64,
        rng: &mut (impl Rng + ?Sized),
    ) -> Batch {
        let Some(first) = episodes.front() else {
            return Batch::default();
        };
        let mut b = Batch::shaped_like(first, n);
        let p = self.relabel_probability();
        for _ in 0..n {
            let ei = rng.random_range(0..episodes.len());
            let e = &episodes[ei];
            let big_t = e.len();
            let t = rng.random_range(0..big_t);
            let relabel = rng.random::<f64>() < p;
            let (goal, source) = if relabel {
                let ft = Self::future_step(t, big_t, rng);
                (e.achieved_at(ft), Some(ft))
            } else {
                (e.goal_at(t), None)
            };
            b.push_transition(e, ei, t, goal, source, compute_reward);
        }
        b
    }
}

/// Writes episodes in a small binary format (little-endian): a count, then per episode its
/// three dimensions, its length, success, return, and the f64 arrays.
pub fn write_episodes<'a>(
    path: &std::path::Path,
    episodes: impl Iterator<Item = &'a EpisodeData>,
) -> std::io::Result<()> {
    use std::io::Write as _;
    let eps: Vec<&EpisodeData> = episodes.collect();
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    w.write_all(b"DXEP0001")?;
    w.write_all(&(eps.len() as u64).to_le_bytes())?;
    for e in eps {
        for v in [e.obs_dim, e.goal_dim, e.action_dim, e.len()] {
            w.write_all(&(v as u64).to_le_bytes())?;
        }
        w.write_all(&[e.success as u8])?;
        w.write_all(&e.return_.to_le_bytes())?;
        for arr in [&e.obs, &e.achieved, &e.goals, &e.actions] {
            for x in arr.iter() {
                w.write_all(&x.to_le_bytes())?;
            }
        }
    }
    w.flush()
}

/// Reads what [`write_episodes`] wrote.
pub fn read_episodes(path: &std::path::Path) -> std::io::Result<Vec<EpisodeData>> {
    let bytes = std::fs::read(path)?;
    let bad = |m: &str| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("{}: {m}", path.display()),
        )
    };
    if bytes.len() < 16 || &bytes[..8] != b"DXEP0001" {
        return Err(bad("not a dexlfd episode file"));
    }
    let mut pos = 8;
    let u64_at = |pos: &mut usize| -> std::io::Result<u64> {
        let b = bytes.get(*pos..*pos + 8).ok_or_else(|| bad("truncated"))?;
        *pos += 8;
        Ok(u64::from_le_bytes(b.try_into().unwrap_or([0; 8])))
    };
    let n = u64_at(&mut pos)? as usize;
    let mut out = Vec::with_capacity(n.min(1 << 20));
    for _ in 0..n {
        let (od, gd, ad, t) = (
            u64_at(&mut pos)? as usize,
            u64_at(&mut pos)? as usize,
            u64_at(&mut pos)? as usize,
            u64_at(&mut pos)? as usize,
        );
        let success = *bytes.get(pos).ok_or_else(|| bad("truncated"))? != 0;
        pos += 1;
        let ret = f64::from_bits(u64_at(&mut pos)?);
        let mut arr = |len: usize| -> std::io::Result<Vec<f64>> {
            let end = len
                .checked_mul(8)
                .and_then(|b| pos.checked_add(b))
                .filter(|&e| e <= bytes.len())
                .ok_or_else(|| bad("truncated"))?;
            let v = bytes[pos..end]
                .chunks_exact(8)
                .map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8])))
                .collect();
            pos = end;
            Ok(v)
        };
        let obs = arr((t + 1) * od)?;
        let achieved = arr((t + 1) * gd)?;
        let goals = arr(t * gd)?;
        let actions = arr(t * ad)?;
        out.push(EpisodeData {
            obs_dim: od,
            goal_dim: gd,
            action_dim: ad,
            obs,
            achieved,
            goals,
            actions,
            return_: ret,
            success,
        });
    }
    Ok(out)
}
