//! The DDPG actor-critic every method shares: networks, target networks, Adam, normalisers,
//! acting with exploration. The *updates* live in the algorithm files (`ddpg_her.rs`, ...),
//! where each method's Bellman target and losses can be read.

use burn::optim::GradientsParams;
use burn::prelude::*;
use dexlfd_sim::EnvSpec;
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::nets::{device, tensor2, values, LayerParams, Mlp};
use crate::normalizer::Normalizer;
use crate::replay::Batch;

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
        }
    }
}

/// The actor-critic with its targets, optimisers and normalisers.
pub struct Agent {
    pub actor: Mlp,
    pub critic: Mlp,
    pub actor_target: Mlp,
    pub critic_target: Mlp,
    actor_opt: burn::optim::ModuleOptimizer,
    critic_opt: burn::optim::ModuleOptimizer,
    pub o_norm: Normalizer,
    pub g_norm: Normalizer,
    pub obs_dim: usize,
    pub goal_dim: usize,
    pub action_dim: usize,
    pub max_u: f64,
    pub gamma: f64,
    pub params: DdpgParams,
    pub device: Device,
}

/// Uniform(-1/sqrt(d_in), 1/sqrt(d_in)) weights and biases, from a seeded generator (so runs
/// are reproducible whatever burn's own generator does).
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
                weight_id: 0,
                bias_id: 0,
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
        let sizes = |i: usize, o: usize| -> Vec<usize> {
            std::iter::once(i)
                .chain(params.hidden.iter().copied())
                .chain(std::iter::once(o))
                .collect()
        };
        let dev = device();
        let actor_p = init_params(&sizes(od + gd, ad), &mut rng);
        let critic_p = init_params(&sizes(od + gd + ad, 1), &mut rng);
        let actor = Mlp::from_params(&actor_p, &dev);
        let critic = Mlp::from_params(&critic_p, &dev);
        let gamma = params
            .gamma
            .unwrap_or(1.0 - 1.0 / spec.horizon.max(1) as f64);
        Agent {
            actor_target: actor.copy(),
            critic_target: critic.copy(),
            actor,
            critic,
            actor_opt: crate::nets::adam(),
            critic_opt: crate::nets::adam(),
            o_norm: Normalizer::new(od, params.norm_eps, params.norm_clip),
            g_norm: Normalizer::new(gd, params.norm_eps, params.norm_clip),
            obs_dim: od,
            goal_dim: gd,
            action_dim: ad,
            max_u: spec.max_action,
            gamma,
            params,
            device: dev,
        }
    }

    /// Normalised `[o, g]` rows as a tensor.
    pub fn inputs(&self, obs: &[f64], goals: &[f64]) -> Tensor<2> {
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
        tensor2(v, n, self.obs_dim + self.goal_dim, &self.device)
    }

    /// `max_u * tanh(actor(inputs))`.
    pub fn policy(&self, actor: &Mlp, inputs: Tensor<2>) -> Tensor<2> {
        actor.forward(inputs).tanh() * self.max_u
    }

    /// The critic with its parameters untracked: the actor's loss goes through it without
    /// computing the critic's weight gradients (which the actor step would drop anyway).
    pub fn frozen_critic(&self) -> Mlp {
        self.critic.clone().no_grad()
    }

    /// `critic([inputs, actions / max_u])`.
    pub fn q(&self, critic: &Mlp, inputs: Tensor<2>, actions: Tensor<2>) -> Tensor<2> {
        critic.forward(Tensor::cat(vec![inputs, actions / self.max_u], 1))
    }

    /// The actions of a batch as a tensor.
    pub fn action_tensor(&self, actions: &[f64]) -> Tensor<2> {
        let n = actions.len() / self.action_dim.max(1);
        tensor2(
            actions.iter().map(|&a| a as f32).collect(),
            n,
            self.action_dim,
            &self.device,
        )
    }

    /// A column of values as a `[n, 1]` tensor.
    pub fn column(&self, v: &[f64]) -> Tensor<2> {
        tensor2(
            v.iter().map(|&x| x as f32).collect(),
            v.len(),
            1,
            &self.device,
        )
    }

    /// Deterministic actions for rows of observations and goals.
    pub fn act_batch(&self, obs: &[f64], goals: &[f64]) -> Vec<Vec<f64>> {
        let pi = values(
            self.policy(&self.actor.clone().no_grad(), self.inputs(obs, goals))
                .detach(),
        );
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
        let m = self.max_u;
        if rng.random::<f64>() < self.params.random_eps {
            return (0..self.action_dim)
                .map(|_| rng.random_range(-m..=m))
                .collect();
        }
        action
            .iter()
            .map(|a| {
                let (u1, u2): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random());
                let z = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
                (a + self.params.noise_eps * m * z).clamp(-m, m)
            })
            .collect()
    }

    /// Adds the observations and goals of a batch to the normalisers.
    pub fn update_normalizers(&mut self, batch: &Batch) {
        self.o_norm.update(&batch.obs);
        self.g_norm.update(&batch.goals);
    }

    /// One Adam step of the critic on `loss`.
    pub fn step_critic(&mut self, loss: Tensor<1>) {
        let grads = GradientsParams::from_grads(loss.backward(), &self.critic);
        let critic = std::mem::replace(&mut self.critic, Mlp { layers: vec![] });
        self.critic = self.critic_opt.step(self.params.critic_lr, critic, grads);
    }

    /// One Adam step of the actor on `loss` (gradients reaching the critic are dropped).
    pub fn step_actor(&mut self, loss: Tensor<1>) {
        let grads = GradientsParams::from_grads(loss.backward(), &self.actor);
        let actor = std::mem::replace(&mut self.actor, Mlp { layers: vec![] });
        self.actor = self.actor_opt.step(self.params.actor_lr, actor, grads);
    }

    /// Polyak-averages both target networks toward the online ones.
    pub fn update_targets(&mut self) {
        self.actor_target = self.actor_target.polyak(&self.actor, self.params.polyak);
        self.critic_target = self.critic_target.polyak(&self.critic, self.params.polyak);
    }

    /// The return clip range of the critic target.
    pub fn clip_range(&self) -> (f32, f32) {
        if self.params.clip_return {
            (-(1.0 / (1.0 - self.gamma)) as f32, 0.0)
        } else {
            (f32::NEG_INFINITY, f32::INFINITY)
        }
    }

    /// The Adam states of the actor and the critic.
    pub fn optimizer_records(
        &self,
    ) -> (burn::optim::OptimizerRecord, burn::optim::OptimizerRecord) {
        (self.actor_opt.to_record(), self.critic_opt.to_record())
    }

    /// Restores Adam states saved by [`Self::optimizer_records`] (the networks must have been
    /// restored with their parameter ids).
    pub fn load_optimizer_records(
        &mut self,
        actor: burn::optim::OptimizerRecord,
        critic: burn::optim::OptimizerRecord,
    ) {
        self.actor_opt = crate::nets::adam().load_record(actor);
        self.critic_opt = crate::nets::adam().load_record(critic);
    }

    /// Networks and normalisers (the Adam states come from [`Self::optimizer_records`]).
    pub fn state(&self) -> AgentState {
        AgentState {
            actor: self.actor.params(),
            critic: self.critic.params(),
            actor_target: self.actor_target.params(),
            critic_target: self.critic_target.params(),
            o_norm: self.o_norm.clone(),
            g_norm: self.g_norm.clone(),
        }
    }

    pub fn load_state(&mut self, s: &AgentState) {
        self.actor = Mlp::from_params(&s.actor, &self.device);
        self.critic = Mlp::from_params(&s.critic, &self.device);
        self.actor_target = Mlp::from_params(&s.actor_target, &self.device).copy();
        self.critic_target = Mlp::from_params(&s.critic_target, &self.device).copy();
        self.o_norm = s.o_norm.clone();
        self.g_norm = s.g_norm.clone();
    }
}
