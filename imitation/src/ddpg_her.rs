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
//! gradients (`Agent::frozen_critic`); the target networks run untracked.

use burn::prelude::*;
use serde::{Deserialize, Serialize};

use crate::agent::Agent;
use crate::method::{Ctx, Method};
use crate::nets::{scalar, Mlp};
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
pub fn bellman_target(agent: &Agent, batch: &Batch, rewards: Tensor<2>) -> Tensor<2> {
    bellman_target_within(agent, batch, rewards, agent.clip_range())
}

/// [`bellman_target`] clipped to `(lo, hi)` (Goal-GAIL's mixed rewards have their own range).
/// The target networks run untracked.
pub fn bellman_target_within(
    agent: &Agent,
    batch: &Batch,
    rewards: Tensor<2>,
    (lo, hi): (f32, f32),
) -> Tensor<2> {
    let next = agent.inputs(&batch.next_obs, &batch.goals);
    let next_action = agent.policy(&agent.actor_target.clone().no_grad(), next.clone());
    let next_q = agent
        .q(&agent.critic_target.clone().no_grad(), next, next_action)
        .detach();
    (rewards + next_q * agent.gamma).clamp(lo, hi).detach()
}

/// What a critic step leaves for the actor step: the batch's inputs and actions as tensors.
pub struct CriticStep {
    pub loss: f64,
    pub mean_q: f64,
    pub inputs: Tensor<2>,
    pub actions: Tensor<2>,
}

/// One Adam step of the critic on `mean((Q(o, g, a) - y)^2)`.
pub fn critic_step(agent: &mut Agent, batch: &Batch, y: Tensor<2>) -> CriticStep {
    let inputs = agent.inputs(&batch.obs, &batch.goals);
    let actions = agent.action_tensor(&batch.actions);
    let q = agent.q(&agent.critic, inputs.clone(), actions.clone());
    let critic_loss = (q.clone() - y).powf_scalar(2.0).mean();
    let loss = scalar(&critic_loss);
    let mean_q = scalar(&q.detach().mean());
    agent.step_critic(critic_loss);
    CriticStep {
        loss,
        mean_q,
        inputs,
        actions,
    }
}

/// DDPG's actor loss `-mean Q(o, g, pi(o, g)) + action_l2 mean((pi/max_u)^2)` through the
/// frozen critic; also returns `pi` and `Q(o, g, pi)`.
pub fn actor_rl_loss(
    agent: &Agent,
    critic: &Mlp,
    inputs: Tensor<2>,
) -> (Tensor<1>, Tensor<2>, Tensor<2>) {
    let pi = agent.policy(&agent.actor, inputs.clone());
    let q_pi = agent.q(critic, inputs, pi.clone());
    let loss = q_pi.clone().mean().neg()
        + (pi.clone() / agent.max_u).powf_scalar(2.0).mean() * agent.params.action_l2;
    (loss, pi, q_pi)
}

/// A critic step on the target `y`, then the plain DDPG actor step.
pub fn ddpg_step(agent: &mut Agent, batch: &Batch, y: Tensor<2>) -> UpdateStats {
    let c = critic_step(agent, batch, y);
    let (actor_loss, _, _) = actor_rl_loss(agent, &agent.frozen_critic(), c.inputs);
    let stats_actor = scalar(&actor_loss);
    agent.step_actor(actor_loss);
    UpdateStats {
        critic_loss: c.loss,
        actor_loss: stats_actor,
        mean_q: c.mean_q,
        ..Default::default()
    }
}

/// One DDPG + HER update on a sampled batch.
pub fn update(agent: &mut Agent, batch: &Batch) -> UpdateStats {
    let y = bellman_target(agent, batch, agent.column(&batch.rewards));
    ddpg_step(agent, batch, y)
}
