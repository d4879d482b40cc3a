//! The DDPG steps every method's update is made of: the clipped Bellman target, the critic's
//! regression step, the plain DDPG actor step, DDPGfD's Q-filter, and the losses an update
//! reports ([`UpdateStats`]). Each method's file (`crate::methods`) composes them into its own
//! update, where its Bellman target and losses can be read.

use serde::{Deserialize, Serialize};

use crate::agent::engine::ActorLoss;
use crate::agent::Agent;
use crate::core::replay::Batch;

/// Losses of one update, for the metrics.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct UpdateStats {
    pub critic_loss: f64,
    pub actor_loss: f64,
    pub mean_q: f64,
    /// DDPGfD: the behaviour-cloning loss and the fraction of demo samples passing the Q-filter.
    pub bc_loss: f64,
    pub q_filter_pass: f64,
}

/// The Bellman target `y = r + gamma Q'(o', g, pi'(o', g))`, clipped to the return range;
/// no gradient flows through it.
pub fn bellman_target(agent: &mut Agent, batch: &Batch, rewards: &[f64]) -> Vec<f32> {
    let range = agent.clip_range();
    bellman_target_within(agent, batch, rewards, range)
}

/// [`bellman_target`] clipped to `(lo, hi)` (Goal-GAIL's mixed rewards have their own range).
pub fn bellman_target_within(
    agent: &mut Agent,
    batch: &Batch,
    rewards: &[f64],
    (lo, hi): (f32, f32),
) -> Vec<f32> {
    let next = agent.inputs(&batch.next_obs, &batch.goals);
    let gamma = agent.gamma as f32;
    agent
        .target_q(&next)
        .iter()
        .zip(rewards)
        .map(|(&q, &r)| (r as f32 + q * gamma).clamp(lo, hi))
        .collect()
}

/// What a critic step leaves for the actor step: the batch's normalised inputs.
pub struct CriticStep {
    pub loss: f64,
    pub mean_q: f64,
    pub inputs: Vec<f32>,
}

/// One Adam step of the critic on `mean((Q(o, g, a) - y)^2)`.
pub fn critic_step(agent: &mut Agent, batch: &Batch, y: &[f32]) -> CriticStep {
    let inputs = agent.inputs(&batch.obs, &batch.goals);
    let (loss, mean_q) = agent.step_critic(&inputs, &batch.actions, y);
    CriticStep {
        loss,
        mean_q,
        inputs,
    }
}

/// A critic step on the target `y`, then the plain DDPG actor step
/// (`-mean Q(o, g, pi(o, g)) + action_l2 mean((pi/max_u)^2)` through the updated critic).
pub fn ddpg_step(agent: &mut Agent, batch: &Batch, y: &[f32]) -> UpdateStats {
    let c = critic_step(agent, batch, y);
    let a = agent.step_actor(&c.inputs, &ActorLoss::ddpg());
    UpdateStats {
        critic_loss: c.loss,
        actor_loss: a.loss,
        mean_q: c.mean_q,
        ..Default::default()
    }
}

/// The Q-filter mask (1 where `q_demo > q_pi`) for the demo rows.
pub fn q_filter_mask(q_demo: &[f32], q_pi: &[f32]) -> Vec<f32> {
    q_demo
        .iter()
        .zip(q_pi)
        .map(|(d, p)| if d > p { 1.0 } else { 0.0 })
        .collect()
}
