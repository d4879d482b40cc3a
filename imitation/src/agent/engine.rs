//! The actor-critic's arithmetic on the fused engine ([`crate::nn::fused`]: hand-written backward
//! passes on contiguous buffers, no allocation per update), behind the [`ActorCritic`] trait
//! that the agent calls. Its oracle is the NumPy reference of `imitation/tests/reference.rs`.
//!
//! What an engine computes, for rows of normalised inputs `x = [o, g]`:
//! - the target `Q'(x', pi'(x'))` with `pi = max_u tanh(actor(x))` and
//!   `Q(x, a) = critic([x, a / max_u])`;
//! - the critic's Adam step on `mean((Q(x, a) - y)^2)`;
//! - the actor's Adam step on [`ActorLoss`] through the just-updated critic, held fixed:
//!   `rl_weight (-mean Q(x, pi) + action_l2 mean((pi / max_u)^2))`, plus optionally the
//!   behaviour-cloning term of DDPGfD, `bc_weight sum (pi - a_demo)^2` over the demo rows whose
//!   demo action the critic prefers (the Q-filter);
//! - Polyak averaging of the target networks, acting, and the parameters and Adam states for
//!   checkpoints.

use std::path::Path;

use crate::nn::fused::{Cache, Net, Trained};
use crate::nn::nets::LayerParams;

/// One of the four networks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    Actor,
    Critic,
    ActorTarget,
    CriticTarget,
}

/// DDPGfD's behaviour-cloning term on the rows `first..` of the batch.
#[derive(Debug, Clone, Copy)]
pub struct BcTerm<'a> {
    /// The first demo row.
    pub first: usize,
    /// The demo rows' actions (`(rows - first) x action_dim`).
    pub actions: &'a [f64],
    /// Its weight (DDPGfD's lambda2).
    pub weight: f64,
    /// Only rows where `Q(x, a_demo) > Q(x, pi(x))` count.
    pub q_filter: bool,
}

/// The actor's loss (module docs).
#[derive(Debug, Clone, Copy)]
pub struct ActorLoss<'a> {
    pub rl_weight: f64,
    pub bc: Option<BcTerm<'a>>,
}

impl ActorLoss<'_> {
    /// DDPG's loss alone.
    pub fn ddpg() -> ActorLoss<'static> {
        ActorLoss {
            rl_weight: 1.0,
            bc: None,
        }
    }
}

/// What an actor step measured.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ActorStats {
    pub loss: f64,
    pub bc_loss: f64,
    /// Share of the demo rows that passed the Q-filter (0 without a BC term).
    pub q_filter_pass: f64,
}

/// The sizes and constants an engine needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shapes {
    /// `obs + goal` columns of the inputs.
    pub x_dim: usize,
    pub action_dim: usize,
    pub max_u: f64,
    pub action_l2: f64,
}

/// The actor-critic's arithmetic (module docs).
pub trait ActorCritic: Send {
    /// `Q'(x', pi'(x'))` for rows of normalised next inputs.
    fn target_q(&mut self, next: &[f32]) -> Vec<f32>;
    /// One Adam step of the critic toward `y`; returns the loss and the mean Q before it.
    fn critic_step(&mut self, x: &[f32], actions: &[f64], y: &[f32], lr: f64) -> (f64, f64);
    /// One Adam step of the actor on `loss` through the (fixed) critic.
    fn actor_step(&mut self, x: &[f32], loss: &ActorLoss, lr: f64) -> ActorStats;
    /// `max_u tanh(actor(x))`, row-major.
    fn act(&self, x: &[f32]) -> Vec<f32>;
    /// `target <- polyak target + (1 - polyak) online`, both networks.
    fn update_targets(&mut self, polyak: f64);
    fn layers(&self, role: Role) -> Vec<LayerParams>;
    fn set_layers(&mut self, role: Role, layers: &[LayerParams]);
    /// Writes the Adam states into `dir`.
    fn save_optimizers(&self, dir: &Path) -> Result<(), String>;
    /// Reads what [`ActorCritic::save_optimizers`] wrote.
    fn load_optimizers(&mut self, dir: &Path) -> Result<(), String>;
    /// `Q(x, a)` per row of the last critic step, before it (diagnostics).
    fn last_q(&self) -> &[f32];
}

/// The engine with these initial actor and critic parameters (targets: copies).
pub fn new_actor_critic(
    shapes: Shapes,
    actor: &[LayerParams],
    critic: &[LayerParams],
) -> Box<dyn ActorCritic> {
    Box::new(FusedAc::new(shapes, actor, critic))
}

/// The Adam states of the actor and the critic in a checkpoint.
pub const OPTIMIZER_FILES: [&str; 2] = ["actor_adam.bin", "critic_adam.bin"];

/// What the burn engine (removed after dexlfd d918aaa) wrote instead.
pub const BURN_OPTIMIZER_FILES: [&str; 2] = ["actor_opt.bin", "critic_opt.bin"];

/// The fused engine: the four networks as [`Net`]s, Adam and gradients beside the online
/// ones, and buffers sized for the batch.
pub struct FusedAc {
    s: Shapes,
    actor: Trained,
    critic: Trained,
    actor_target: Net,
    critic_target: Net,
    /// Activations of the actor's and the critic's last forward passes.
    actor_cache: Cache,
    critic_cache: Cache,
    /// The critic's input rows `[x, a / max_u]`.
    critic_in: Vec<f32>,
    /// Output gradients and the critic's action-column gradient.
    d_out: Vec<f32>,
    d_action: Vec<f32>,
    /// The actor step's `tanh(z)`, `pi / max_u` and `dL/dpi` rows, and the batch's actions
    /// (critic step) or the demo actions (actor step) as f32.
    tanh: Vec<f32>,
    scaled: Vec<f32>,
    d_pi: Vec<f32>,
    actions: Vec<f32>,
    /// The last critic step's Q per row.
    last_q: Vec<f32>,
}

impl FusedAc {
    pub fn new(s: Shapes, actor: &[LayerParams], critic: &[LayerParams]) -> FusedAc {
        let (actor, critic) = (Net::from_layers(actor), Net::from_layers(critic));
        FusedAc {
            s,
            actor_target: actor.clone(),
            critic_target: critic.clone(),
            actor: Trained::new(actor),
            critic: Trained::new(critic),
            actor_cache: Cache::default(),
            critic_cache: Cache::default(),
            critic_in: Vec::new(),
            d_out: Vec::new(),
            d_action: Vec::new(),
            tanh: Vec::new(),
            scaled: Vec::new(),
            d_pi: Vec::new(),
            actions: Vec::new(),
            last_q: Vec::new(),
        }
    }

    /// `[x, a / max_u]` rows into `out`, with `a` the rows of `actions` (already scaled when
    /// `scale` is false).
    fn critic_rows(s: &Shapes, x: &[f32], actions: &[f32], scale: bool, out: &mut Vec<f32>) {
        out.clear();
        let mu = s.max_u as f32;
        for (xr, ar) in x
            .chunks_exact(s.x_dim)
            .zip(actions.chunks_exact(s.action_dim))
        {
            out.extend_from_slice(xr);
            if scale {
                out.extend(ar.iter().map(|a| a / mu));
            } else {
                out.extend_from_slice(ar);
            }
        }
    }
}

/// `max_u tanh(z)` in place.
fn squash(z: &mut [f32], max_u: f32) {
    for v in z {
        *v = v.tanh() * max_u;
    }
}

impl ActorCritic for FusedAc {
    fn last_q(&self) -> &[f32] {
        &self.last_q
    }

    fn target_q(&mut self, next: &[f32]) -> Vec<f32> {
        let n = next.len() / self.s.x_dim;
        self.actor_target.forward(next, n, &mut self.actor_cache);
        self.actions.clear();
        self.actions
            .extend_from_slice(self.actor_cache.output_of(&self.actor_target));
        squash(&mut self.actions, self.s.max_u as f32);
        Self::critic_rows(&self.s, next, &self.actions, true, &mut self.critic_in);
        self.critic_target
            .forward(&self.critic_in, n, &mut self.critic_cache);
        self.critic_cache.output_of(&self.critic_target).to_vec()
    }

    fn critic_step(&mut self, x: &[f32], actions: &[f64], y: &[f32], lr: f64) -> (f64, f64) {
        let n = y.len();
        self.actions.clear();
        self.actions.extend(actions.iter().map(|&v| v as f32));
        Self::critic_rows(&self.s, x, &self.actions, true, &mut self.critic_in);
        self.critic
            .net
            .forward(&self.critic_in, n, &mut self.critic_cache);
        let q = self.critic_cache.output_of(&self.critic.net);
        self.last_q.clear();
        self.last_q.extend_from_slice(q);
        self.d_out.clear();
        let (mut loss, mut sum_q) = (0.0f64, 0.0f64);
        for (&q, &y) in q.iter().zip(y) {
            let e = q - y;
            loss += (e * e) as f64;
            sum_q += q as f64;
            self.d_out.push(2.0 * e / n as f32);
        }
        self.critic.net.backward_fresh(
            &mut self.critic_cache,
            &self.d_out,
            &mut self.critic.grads,
            None,
        );
        self.critic.step(lr);
        (loss / n as f64, sum_q / n as f64)
    }

    fn actor_step(&mut self, x: &[f32], loss: &ActorLoss, lr: f64) -> ActorStats {
        let s = self.s;
        let (ad, mu) = (s.action_dim, s.max_u as f32);
        let n = x.len() / s.x_dim;
        self.actor.net.forward(x, n, &mut self.actor_cache);
        // t = tanh(z); pi = max_u t enters the critic as pi / max_u.
        let z = self.actor_cache.output_of(&self.actor.net);
        self.tanh.clear();
        self.tanh.extend(z.iter().map(|z| z.tanh()));
        self.scaled.clear();
        self.scaled.extend(self.tanh.iter().map(|t| t * mu / mu));
        Self::critic_rows(&s, x, &self.scaled, false, &mut self.critic_in);
        self.critic
            .net
            .forward(&self.critic_in, n, &mut self.critic_cache);
        let q_pi = self.critic_cache.output_of(&self.critic.net);
        let rl_w = loss.rl_weight as f32;
        let mean_q = q_pi.iter().map(|&q| q as f64).sum::<f64>() / n as f64;
        let mean_sq = self.scaled.iter().map(|&v| (v * v) as f64).sum::<f64>() / (n * ad) as f64;
        let rl = -mean_q + s.action_l2 * mean_sq;
        // The Q-filter compares with Q(x, pi) of the demo rows, before the buffers are reused.
        let q_pi_demo: Vec<f32> = match loss.bc {
            Some(bc) if bc.q_filter => q_pi[bc.first..].to_vec(),
            _ => Vec::new(),
        };
        // dL/dQ = -rl_w / n per row, back to the critic's action columns (weights frozen).
        self.d_out.clear();
        self.d_out.resize(n, -rl_w / n as f32);
        let cols = s.x_dim..s.x_dim + ad;
        self.critic.net.backward(
            &mut self.critic_cache,
            &self.d_out,
            None,
            Some((cols, &mut self.d_action)),
        );
        // dL/dpi: through a / max_u, plus the action penalty.
        let k_l2 = rl_w * s.action_l2 as f32 * 2.0 / (n * ad) as f32;
        self.d_pi.clear();
        self.d_pi.extend(
            self.d_action[..n * ad]
                .iter()
                .zip(&self.scaled)
                .map(|(&g, &sv)| g / mu + k_l2 * sv / mu),
        );
        let mut stats = ActorStats::default();
        let mut total = loss.rl_weight * rl;
        if let Some(bc) = loss.bc {
            let n_demo = n - bc.first;
            self.actions.clear();
            self.actions.extend(bc.actions.iter().map(|&v| v as f32));
            let mask: Vec<f32> = if bc.q_filter && n_demo > 0 {
                let xd = &x[bc.first * s.x_dim..];
                Self::critic_rows(&s, xd, &self.actions, true, &mut self.critic_in);
                self.critic
                    .net
                    .forward(&self.critic_in, n_demo, &mut self.critic_cache);
                let q_demo = self.critic_cache.output_of(&self.critic.net);
                crate::agent::steps::q_filter_mask(q_demo, &q_pi_demo)
            } else {
                vec![1.0; n_demo]
            };
            if n_demo > 0 {
                stats.q_filter_pass = mask.iter().sum::<f32>() as f64 / n_demo as f64;
            }
            let w = bc.weight as f32;
            let mut sum = 0.0f64;
            for (r, &m) in mask.iter().enumerate() {
                if m == 0.0 {
                    continue;
                }
                let row = bc.first + r;
                for j in 0..ad {
                    let e = self.tanh[row * ad + j] * mu - self.actions[r * ad + j];
                    sum += (e * e) as f64;
                    self.d_pi[row * ad + j] += w * 2.0 * e;
                }
            }
            stats.bc_loss = sum;
            total += bc.weight * sum;
        }
        stats.loss = total;
        // Through pi = max_u tanh(z).
        for (g, &tv) in self.d_pi.iter_mut().zip(&self.tanh) {
            *g *= mu * (1.0 - tv * tv);
        }
        self.actor.net.backward_fresh(
            &mut self.actor_cache,
            &self.d_pi,
            &mut self.actor.grads,
            None,
        );
        self.actor.step(lr);
        stats
    }

    fn act(&self, x: &[f32]) -> Vec<f32> {
        let mut cache = Cache::default();
        self.actor
            .net
            .forward(x, x.len() / self.s.x_dim, &mut cache);
        let mut pi = cache.output_of(&self.actor.net).to_vec();
        squash(&mut pi, self.s.max_u as f32);
        pi
    }

    fn update_targets(&mut self, polyak: f64) {
        self.actor_target.polyak_toward(&self.actor.net, polyak);
        self.critic_target.polyak_toward(&self.critic.net, polyak);
    }

    fn layers(&self, role: Role) -> Vec<LayerParams> {
        match role {
            Role::Actor => self.actor.net.layers(),
            Role::Critic => self.critic.net.layers(),
            Role::ActorTarget => self.actor_target.layers(),
            Role::CriticTarget => self.critic_target.layers(),
        }
    }

    fn set_layers(&mut self, role: Role, layers: &[LayerParams]) {
        let net = Net::from_layers(layers);
        match role {
            // A network of another shape (a policy file's) starts a fresh Adam state.
            Role::Actor if net.sizes == self.actor.net.sizes => self.actor.net = net,
            Role::Actor => self.actor = Trained::new(net),
            Role::Critic if net.sizes == self.critic.net.sizes => self.critic.net = net,
            Role::Critic => self.critic = Trained::new(net),
            Role::ActorTarget => self.actor_target = net,
            Role::CriticTarget => self.critic_target = net,
        }
    }

    fn save_optimizers(&self, dir: &Path) -> Result<(), String> {
        let [a, c] = OPTIMIZER_FILES;
        for (name, t) in [(a, &self.actor), (c, &self.critic)] {
            std::fs::write(dir.join(name), t.adam.to_bytes())
                .map_err(|e| format!("{name}: {e}"))?;
        }
        Ok(())
    }

    fn load_optimizers(&mut self, dir: &Path) -> Result<(), String> {
        let [a, c] = OPTIMIZER_FILES;
        for (name, t) in [(a, &mut self.actor), (c, &mut self.critic)] {
            let b = std::fs::read(dir.join(name)).map_err(|e| format!("{name}: {e}"))?;
            t.adam = crate::nn::fused::Adam::from_bytes(&b, t.net.params.len())
                .map_err(|e| format!("{name}: {e}"))?;
        }
        Ok(())
    }
}

/// The error of a checkpoint that the burn engine wrote (the run directory's docs, `crate::trainer::run_dir`).
pub fn burn_checkpoint_message(checkpoint: &Path) -> String {
    format!(
        "{}: this checkpoint was written by the burn training engine of dexlfd up to d918aaa \
         (Adam states in {} and {}), which this version removed; it cannot be resumed. Its \
         metrics.csv and policy.json stay usable; to train further, run it again from the \
         start, or resume it with dexlfd d918aaa",
        checkpoint.display(),
        BURN_OPTIMIZER_FILES[0],
        BURN_OPTIMIZER_FILES[1]
    )
}
