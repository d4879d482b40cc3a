//! DDPG + HER, the baseline (OpenAI baselines' `her` defaults; thesis section 3.2.1).
//!
//! Per update: a batch of HER-relabelled transitions (`future`, k = 4) from the agent's replay;
//! critic regression on `y = r + gamma Q'(o', g, pi'(o', g))`, clipped to
//! `[-1/(1-gamma), 0]` (the return range of -1/0 rewards; no terminal states: goal tasks run to
//! the horizon); actor loss `-mean Q(o, g, pi(o, g)) + action_l2 mean((pi/max_u)^2)`. Target
//! networks are Polyak-averaged once per cycle (by the trainer).
//!
//! Order within an update: the critic steps first and the actor's loss then goes through the
//! just-updated critic (as Stable-Baselines3 does; baselines computes both losses before either
//! step). The critic is frozen for the actor's backward pass, so only the actor's weights get
//! gradients; the target networks run untracked. The arithmetic itself is the run's engine's
//! (`crate::engine`).

use serde::{Deserialize, Serialize};

use crate::agent::Agent;
use crate::engine::ActorLoss;
use crate::method::{Ctx, Method};
use crate::replay::Batch;

/// DDPG + HER: no state of its own beyond the shared actor-critic; its settings are the run's
/// `[ddpg]` table.
#[derive(Debug, Clone, Copy, Default)]
pub struct DdpgHer;

impl Method for DdpgHer {
    fn name(&self) -> &str {
        "her"
    }

    /// A batch from the agent's replay, then [`update`].
    fn update(&mut self, ctx: &mut Ctx) -> UpdateStats {
        let b = ctx.sample_replay(ctx.agent.params.batch_size);
        update(ctx.agent, &b)
    }
}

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

/// One DDPG + HER update on a sampled batch.
pub fn update(agent: &mut Agent, batch: &Batch) -> UpdateStats {
    let y = bellman_target(agent, batch, &batch.rewards);
    ddpg_step(agent, batch, &y)
}
