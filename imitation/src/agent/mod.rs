//! The DDPG actor-critic every method shares: networks, target networks, Adam, normalisers,
//! acting with exploration. The *updates* are composed from [`steps`] in the method files
//! ([`crate::methods`]), where each method's Bellman target and losses can be read.

pub mod engine;
pub mod steps;

use std::path::Path;

use dexlfd_sim::EnvSpec;
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::agent::engine::{new_actor_critic, ActorCritic, ActorLoss, ActorStats, Role, Shapes};
use crate::core::normalizer::Normalizer;
use crate::core::replay::Batch;
use crate::nn::nets::LayerParams;

/// DDPG + HER settings shared by every method (OpenAI baselines' defaults; thesis 3.2/4.2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DdpgParams {
    /// Hidden layers of actor and critic.
    pub hidden: Vec<usize>,
    /// Adam learning rates.
    pub actor_lr: f64,
    pub critic_lr: f64,
    /// Target networks: `target <- polyak * target + (1 - polyak) * online`, once per cycle.
    pub polyak: f64,
    /// Discount; `None` gives `1 - 1 / horizon`.
    pub gamma: Option<f64>,
    /// Weight of `mean((pi / max_u)^2)` in the actor loss.
    pub action_l2: f64,
    /// Probability of a uniformly random action while exploring.
    pub random_eps: f64,
    /// Gaussian exploration noise, as a fraction of `max_u`.
    pub noise_eps: f64,
    /// Raw observations are clipped to `[-clip_obs, clip_obs]` before normalising.
    pub clip_obs: f64,
    /// Normaliser std floor and output clip.
    pub norm_eps: f64,
    pub norm_clip: f64,
    /// Transitions per gradient step.
    pub batch_size: usize,
    /// Replay capacity, transitions.
    pub buffer_size: usize,
    /// HER relabelling ratio (future strategy).
    pub replay_k: usize,
    /// Clip critic targets to `[-1 / (1 - gamma), 0]`.
    pub clip_return: bool,
    /// `engine = "fused"` in run configurations written while dexlfd had two training
    /// engines: accepted and not written again; `"burn"` is refused ([`legacy_engine`]).
    #[doc(hidden)]
    #[serde(default, skip_serializing, deserialize_with = "legacy_engine")]
    pub engine: (),
}

/// Reads the `engine` setting of older run configurations: `fused`, the one engine there is,
/// or an error that says the burn engine is gone.
fn legacy_engine<'de, D: serde::Deserializer<'de>>(d: D) -> Result<(), D::Error> {
    let name = String::deserialize(d)?;
    match name.as_str() {
        "fused" => Ok(()),
        "burn" => Err(serde::de::Error::custom(
            "engine = \"burn\": the burn training engine was removed (dexlfd after d918aaa trains \
             on the fused engine only); drop the setting, and train a run that was configured \
             for burn again",
        )),
        other => Err(serde::de::Error::custom(format!(
            "engine = \"{other}\": dexlfd has one training engine (the fused one); drop the setting"
        ))),
    }
}

impl Default for DdpgParams {
    fn default() -> Self {
        DdpgParams {
            hidden: vec![256, 256, 256],
            actor_lr: 1e-3,
            critic_lr: 1e-3,
            polyak: 0.95,
            gamma: None,
            action_l2: 1.0,
            random_eps: 0.3,
            noise_eps: 0.2,
            clip_obs: 200.0,
            norm_eps: 0.01,
            norm_clip: 5.0,
            batch_size: 256,
            buffer_size: 1_000_000,
            replay_k: 4,
            clip_return: true,
            engine: (),
        }
    }
}

/// The actor-critic with its targets, optimisers and normalisers.
pub struct Agent {
    /// The networks and their Adam states, on the run's engine.
    nets: Box<dyn ActorCritic>,
    pub o_norm: Normalizer,
    pub g_norm: Normalizer,
    pub obs_dim: usize,
    pub goal_dim: usize,
    pub action_dim: usize,
    pub max_u: f64,
    pub gamma: f64,
    pub params: DdpgParams,
}

/// `[input, hidden..., output]`: an MLP's layer sizes.
pub fn layer_sizes(input: usize, hidden: &[usize], output: usize) -> Vec<usize> {
    std::iter::once(input)
        .chain(hidden.iter().copied())
        .chain(std::iter::once(output))
        .collect()
}

/// Uniform(-1/sqrt(d_in), 1/sqrt(d_in)) weights and biases, from a seeded generator (so runs
/// are reproducible).
pub fn init_params(sizes: &[usize], rng: &mut impl Rng) -> Vec<LayerParams> {
    sizes
        .windows(2)
        .map(|w| {
            let k = 1.0 / (w[0] as f64).sqrt();
            LayerParams {
                d_in: w[0],
                d_out: w[1],
                weight: (0..w[0] * w[1])
                    .map(|_| rng.random_range(-k..k) as f32)
                    .collect(),
                bias: (0..w[1]).map(|_| rng.random_range(-k..k) as f32).collect(),
            }
        })
        .collect()
}

/// Everything needed to rebuild an agent exactly (checkpoints).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AgentState {
    pub actor: Vec<LayerParams>,
    pub critic: Vec<LayerParams>,
    pub actor_target: Vec<LayerParams>,
    pub critic_target: Vec<LayerParams>,
    pub o_norm: Normalizer,
    pub g_norm: Normalizer,
}

impl Agent {
    pub fn new(spec: &EnvSpec, params: DdpgParams, seed: u64) -> Self {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let (od, gd, ad) = (spec.observation_dim, spec.goal_dim, spec.action_dim);
        let actor_p = init_params(&layer_sizes(od + gd, &params.hidden, ad), &mut rng);
        let critic_p = init_params(&layer_sizes(od + gd + ad, &params.hidden, 1), &mut rng);
        let gamma = params
            .gamma
            .unwrap_or(1.0 - 1.0 / spec.horizon.max(1) as f64);
        let shapes = Shapes {
            x_dim: od + gd,
            action_dim: ad,
            max_u: spec.max_action,
            action_l2: params.action_l2,
        };
        Agent {
            nets: new_actor_critic(shapes, &actor_p, &critic_p),
            o_norm: Normalizer::new(od, params.norm_eps, params.norm_clip),
            g_norm: Normalizer::new(gd, params.norm_eps, params.norm_clip),
            obs_dim: od,
            goal_dim: gd,
            action_dim: ad,
            max_u: spec.max_action,
            gamma,
            params,
        }
    }

    /// Normalised `[o, g]` rows (observations and goals clipped to `clip_obs` first).
    pub fn inputs(&self, obs: &[f64], goals: &[f64]) -> Vec<f32> {
        let n = obs.len() / self.obs_dim.max(1);
        let mut v = Vec::with_capacity(n * (self.obs_dim + self.goal_dim));
        let mut o_rows = Vec::with_capacity(self.obs_dim);
        let mut g_rows = Vec::with_capacity(self.goal_dim);
        let clip = self.params.clip_obs;
        for (o, g) in obs
            .chunks_exact(self.obs_dim)
            .zip(goals.chunks_exact(self.goal_dim))
        {
            o_rows.clear();
            o_rows.extend(o.iter().map(|x| x.clamp(-clip, clip)));
            g_rows.clear();
            g_rows.extend(g.iter().map(|x| x.clamp(-clip, clip)));
            self.o_norm.normalize_into(&o_rows, &mut v);
            self.g_norm.normalize_into(&g_rows, &mut v);
        }
        v
    }

    /// `Q'(o', g, pi'(o', g))` of the target networks for rows of normalised inputs.
    pub fn target_q(&mut self, next_inputs: &[f32]) -> Vec<f32> {
        self.nets.target_q(next_inputs)
    }

    /// One Adam step of the critic on `mean((Q(x, a) - y)^2)`; returns the loss and the mean
    /// Q (both before the step).
    pub fn step_critic(&mut self, inputs: &[f32], actions: &[f64], y: &[f32]) -> (f64, f64) {
        let lr = self.params.critic_lr;
        self.nets.critic_step(inputs, actions, y, lr)
    }

    /// `Q(x, a)` per row of the last critic step, before it.
    pub fn last_q(&self) -> &[f32] {
        self.nets.last_q()
    }

    /// One Adam step of the actor on `loss` through the critic, held fixed.
    pub fn step_actor(&mut self, inputs: &[f32], loss: &ActorLoss) -> ActorStats {
        let lr = self.params.actor_lr;
        self.nets.actor_step(inputs, loss, lr)
    }

    /// Deterministic actions for rows of observations and goals.
    pub fn act_batch(&self, obs: &[f64], goals: &[f64]) -> Vec<Vec<f64>> {
        let pi = self.nets.act(&self.inputs(obs, goals));
        pi.chunks_exact(self.action_dim)
            .map(|r| r.iter().map(|&x| x as f64).collect())
            .collect()
    }

    /// Deterministic action.
    pub fn act(&self, obs: &[f64], goal: &[f64]) -> Vec<f64> {
        self.act_batch(obs, goal).pop().unwrap_or_default()
    }

    /// Exploration (baselines): `pi + N(0, noise_eps * max_u)`, clipped; with probability
    /// `random_eps` a uniformly random action instead.
    pub fn explore(&self, action: &[f64], rng: &mut impl Rng) -> Vec<f64> {
        dexlfd_sim::explore(
            action,
            self.params.noise_eps,
            self.params.random_eps,
            self.max_u,
            rng,
        )
    }

    /// Adds the observations and goals of a batch to the normalisers.
    pub fn update_normalizers(&mut self, batch: &Batch) {
        self.o_norm.update(&batch.obs);
        self.g_norm.update(&batch.goals);
    }

    /// Polyak-averages both target networks toward the online ones.
    pub fn update_targets(&mut self) {
        self.nets.update_targets(self.params.polyak);
    }

    /// One network's parameters.
    pub fn layers(&self, role: Role) -> Vec<LayerParams> {
        self.nets.layers(role)
    }

    /// Replaces one network's parameters (its Adam state stays).
    pub fn set_layers(&mut self, role: Role, layers: &[LayerParams]) {
        self.nets.set_layers(role, layers);
    }

    /// The return clip range of the critic target.
    pub fn clip_range(&self) -> (f32, f32) {
        if self.params.clip_return {
            (-(1.0 / (1.0 - self.gamma)) as f32, 0.0)
        } else {
            (f32::NEG_INFINITY, f32::INFINITY)
        }
    }

    /// Writes the Adam states of the actor and the critic into `dir` (files named by
    /// [`crate::agent::engine::optimizer_files`]).
    pub fn save_optimizers(&self, dir: &Path) -> Result<(), String> {
        self.nets.save_optimizers(dir)
    }

    /// Restores the Adam states written by [`Self::save_optimizers`].
    pub fn load_optimizers(&mut self, dir: &Path) -> Result<(), String> {
        self.nets.load_optimizers(dir)
    }

    /// Networks and normalisers (the Adam states: [`Self::save_optimizers`]).
    pub fn state(&self) -> AgentState {
        AgentState {
            actor: self.layers(Role::Actor),
            critic: self.layers(Role::Critic),
            actor_target: self.layers(Role::ActorTarget),
            critic_target: self.layers(Role::CriticTarget),
            o_norm: self.o_norm.clone(),
            g_norm: self.g_norm.clone(),
        }
    }

    pub fn load_state(&mut self, s: &AgentState) {
        self.set_layers(Role::Actor, &s.actor);
        self.set_layers(Role::Critic, &s.critic);
        self.set_layers(Role::ActorTarget, &s.actor_target);
        self.set_layers(Role::CriticTarget, &s.critic_target);
        self.o_norm = s.o_norm.clone();
        self.g_norm = s.g_norm.clone();
    }
}
