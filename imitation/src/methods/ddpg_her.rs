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
//! (`crate::agent::engine`).

use crate::agent::steps::{bellman_target, ddpg_step, UpdateStats};
use crate::agent::Agent;
use crate::core::replay::Batch;
use crate::methods::{Ctx, Method, MethodEntry};

/// DDPG + HER: no state of its own beyond the shared actor-critic; its settings are the run's
/// `[ddpg]` table.
#[derive(Debug, Clone, Copy, Default)]
pub struct DdpgHer;

inventory::submit! {
    MethodEntry {
        name: "her",
        aliases: &["ddpg-her"],
        needs_demos: false,
        tables: &[],
        order: 0,
        build: |_| Ok(Box::new(DdpgHer)),
        complete: |_| Ok(()),
    }
}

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

/// One DDPG + HER update on a sampled batch.
pub fn update(agent: &mut Agent, batch: &Batch) -> UpdateStats {
    let y = bellman_target(agent, batch, &batch.rewards);
    ddpg_step(agent, batch, &y)
}
