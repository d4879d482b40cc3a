//! The flattened episode for learning ([`EpisodeArrays`]), read straight from the message
//! bytes.

use std::path::Path;

use super::*;
use crate::error::DatasetError;

/// The learning fields of one step, borrowed from the message bytes.
#[derive(Default)]
struct LearningSlices<'b> {
    step: u64,
    reward: f64,
    action: &'b [u8],
    observation: &'b [u8],
    achieved_goal: &'b [u8],
    desired_goal: &'b [u8],
    success: bool,
}

impl<'b> LearningSlices<'b> {
    fn walk(buf: &'b [u8]) -> Option<Self> {
        // The sink cannot hold borrows of `buf` through the trait, so collect offsets.
        struct Offsets {
            fields: [(usize, usize); 4],
            step: u64,
            reward: f64,
            success: bool,
            base: usize,
        }
        impl StepSink for Offsets {
            fn scalar(&mut self, field: u64, v: f64) {
                if field == 9 {
                    self.reward = v;
                }
            }
            fn flag(&mut self, field: u64, v: u64) {
                match field {
                    1 => self.step = v,
                    10 => self.success = v != 0,
                    _ => {}
                }
            }
            fn doubles(&mut self, field: u64, b: &[u8]) {
                let slot = match field {
                    5 => 0,
                    6 => 1,
                    7 => 2,
                    8 => 3,
                    _ => return,
                };
                let start = b.as_ptr() as usize - self.base;
                self.fields[slot] = (start, start + b.len());
            }
        }
        let mut o = Offsets {
            fields: [(0, 0); 4],
            step: 0,
            reward: 0.0,
            success: false,
            base: buf.as_ptr() as usize,
        };
        walk_step(buf, &mut o)?;
        let f = |i: usize| &buf[o.fields[i].0..o.fields[i].1];
        Some(LearningSlices {
            step: o.step,
            reward: o.reward,
            action: f(0),
            observation: f(1),
            achieved_goal: f(2),
            desired_goal: f(3),
            success: o.success,
        })
    }
}

/// Reads the learning arrays of an episode file directly (no per-step allocation): the fast
/// path for training. Same checks as [`read_episode`].
pub fn read_episode_arrays(path: &Path) -> Result<EpisodeArrays, DatasetError> {
    let data = std::fs::read(path).map_err(DatasetError::io(path))?;
    parse_episode_arrays(&data, path)
}

/// [`read_episode_arrays`] on bytes in memory.
pub fn parse_episode_arrays(data: &[u8], path: &Path) -> Result<EpisodeArrays, DatasetError> {
    let Header {
        summary,
        meta_map,
        step_id,
    } = read_header(data, path)?;
    let steps: usize = meta_map
        .get("steps")
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    let mut a = EpisodeArrays {
        success: meta_map
            .get("success")
            .map(|s| s == "true")
            .unwrap_or(false),
        ..Default::default()
    };
    let mut k = 0usize;
    for_each_message(
        data,
        path,
        Some((&summary, &[step_id])),
        |channel, payload| {
            if channel != step_id {
                return Ok(());
            }
            let owned;
            let sl = match LearningSlices::walk(payload) {
                Some(sl) => sl,
                None => {
                    // Unexpected wire layout: decode generically, then re-encode the fields we need.
                    owned = decode_step_generic(payload)
                        .map_err(|e| corrupt(path, format!("/step message {k}: {e}")))?;
                    return push_arrays(&mut a, k, &owned, path).map(|_| k += 1);
                }
            };
            let dims = |b: &[u8]| b.len() / 8;
            if k == 0 {
                a.obs_dim = dims(sl.observation);
                a.goal_dim = dims(sl.achieved_goal);
                a.observations.reserve((steps + 1) * a.obs_dim);
                a.achieved_goals.reserve((steps + 1) * a.goal_dim);
            }
            if k == 1 {
                a.action_dim = dims(sl.action);
                a.actions.reserve(steps * a.action_dim);
                a.desired_goals.reserve(steps * a.goal_dim);
                a.rewards.reserve(steps);
            }
            let check = |field: &str, want: usize, b: &[u8]| {
                if dims(b) == want {
                    Ok(())
                } else {
                    Err(DatasetError::Field {
                        path: path.to_path_buf(),
                        field: format!("step {k}.{field}"),
                        message: format!(
                            "expected {want} values (as at the first step), found {}",
                            dims(b)
                        ),
                    })
                }
            };
            check("observation", a.obs_dim, sl.observation)?;
            check("achieved_goal", a.goal_dim, sl.achieved_goal)?;
            a.observations.extend(le_doubles(sl.observation));
            a.achieved_goals.extend(le_doubles(sl.achieved_goal));
            if k > 0 {
                check("action", a.action_dim, sl.action)?;
                check("desired_goal", a.goal_dim, sl.desired_goal)?;
                a.actions.extend(le_doubles(sl.action));
                a.desired_goals.extend(le_doubles(sl.desired_goal));
                a.rewards.push(sl.reward);
            }
            let _ = (sl.step, sl.success);
            k += 1;
            Ok(())
        },
    )?;
    if k == 0 || k != steps + 1 {
        return Err(corrupt(
            path,
            format!("metadata says {steps} steps, the file has {k} /step messages"),
        ));
    }
    Ok(a)
}

fn push_arrays(
    a: &mut EpisodeArrays,
    k: usize,
    s: &StepRecord,
    path: &Path,
) -> Result<(), DatasetError> {
    if k == 0 {
        a.obs_dim = s.observation.len();
        a.goal_dim = s.achieved_goal.len();
    }
    if k == 1 {
        a.action_dim = s.action.len();
    }
    if s.observation.len() != a.obs_dim
        || s.achieved_goal.len() != a.goal_dim
        || (k > 0 && (s.action.len() != a.action_dim || s.desired_goal.len() != a.goal_dim))
    {
        return Err(DatasetError::Field {
            path: path.to_path_buf(),
            field: format!("step {k}"),
            message: "vector sizes differ from the first step's".into(),
        });
    }
    a.observations.extend_from_slice(&s.observation);
    a.achieved_goals.extend_from_slice(&s.achieved_goal);
    if k > 0 {
        a.actions.extend_from_slice(&s.action);
        a.desired_goals.extend_from_slice(&s.desired_goal);
        a.rewards.push(s.reward);
    }
    Ok(())
}

/// Flattens an episode for learning: `T + 1` observations and achieved goals (reset included),
/// `T` actions, desired goals (the goal in force at each step), rewards.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EpisodeArrays {
    pub obs_dim: usize,
    pub action_dim: usize,
    pub goal_dim: usize,
    /// (T + 1) x obs_dim, row-major.
    pub observations: Vec<f64>,
    /// (T + 1) x goal_dim.
    pub achieved_goals: Vec<f64>,
    /// T x goal_dim: the desired goal when each action was taken.
    pub desired_goals: Vec<f64>,
    /// T x action_dim: action t was applied after observation t.
    pub actions: Vec<f64>,
    /// T.
    pub rewards: Vec<f64>,
    pub success: bool,
}

impl EpisodeArrays {
    /// Number of transitions T.
    pub fn len(&self) -> usize {
        self.rewards.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }
}

impl Episode {
    /// The flat arrays of [`EpisodeArrays`]; steps must agree in their dimensions.
    pub fn to_arrays(&self) -> Result<EpisodeArrays, DatasetError> {
        let first = self
            .steps
            .first()
            .ok_or_else(|| corrupt(&self.path, "empty episode"))?;
        let (od, gd) = (first.observation.len(), first.achieved_goal.len());
        let ad = self.steps.get(1).map(|s| s.action.len()).unwrap_or(0);
        let mut a = EpisodeArrays {
            obs_dim: od,
            action_dim: ad,
            goal_dim: gd,
            success: self.success,
            ..Default::default()
        };
        for (k, s) in self.steps.iter().enumerate() {
            let dim_err = |field: &str, want: usize, got: usize| DatasetError::Field {
                path: self.path.clone(),
                field: format!("step {k}.{field}"),
                message: format!("expected {want} values (as at the first step), found {got}"),
            };
            if s.observation.len() != od {
                return Err(dim_err("observation", od, s.observation.len()));
            }
            if s.achieved_goal.len() != gd {
                return Err(dim_err("achieved_goal", gd, s.achieved_goal.len()));
            }
            a.observations.extend_from_slice(&s.observation);
            a.achieved_goals.extend_from_slice(&s.achieved_goal);
            if k > 0 {
                if s.action.len() != ad {
                    return Err(dim_err("action", ad, s.action.len()));
                }
                if s.desired_goal.len() != gd {
                    return Err(dim_err("desired_goal", gd, s.desired_goal.len()));
                }
                a.actions.extend_from_slice(&s.action);
                a.desired_goals.extend_from_slice(&s.desired_goal);
                a.rewards.push(s.reward);
            }
        }
        Ok(a)
    }
}
