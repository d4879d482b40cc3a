//! Goal-GAIL (Ding et al. 2019, "Goal-conditioned imitation learning"; thesis 4.1.4).
//!
//! The diff from `ddpg_her.rs`: a discriminator `D(o, g, a)` (a logit; MLP 4 x 256 in the
//! thesis experiments) is trained each cycle for `disc_batches` batches of `disc_batch_size`
//! on expert transitions (HER-relabelled, label 1) against agent transitions (label 0) with the
//! binary cross-entropy of thesis eq. 4.3; the critic's reward is recomputed at sample time as
//! `r = (1 - w) r_env + w sigmoid(D(o, g, a))` (eq. 4.7, `w = delta_GAIL`), and each batch mixes
//! expert and agent samples with the expert ratio `alpha` (eq. 4.6). The critic target is
//! DDPG's with the mixed reward, clipped to the mixed return range
//! `[-(1 - w) / (1 - gamma), w / (1 - gamma)]`.
//!
//! Options the reference code has: the additive mixing rule `r = r_env + w clip(D)` (a
//! documented deviation of that code from eq. 4.7) and Gaussian input noise on the
//! discriminator's inputs; both are off by default. The reference's gradient penalty is not
//! implemented (it needs second-order gradients through burn's autodiff).

use burn::prelude::*;
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::agent::{init_params, Agent, DdpgParams};
use crate::ddpg_her::{bellman_target_within, ddpg_step, UpdateStats};
use crate::nets::{scalar, tensor2, values, Mlp};
use crate::replay::Batch;

/// How the discriminator reward enters the critic's reward.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "rule")]
pub enum RewardMix {
    /// `(1 - w) r_env + w sigmoid(D)` (thesis eq. 4.7).
    Convex,
    /// `r_env + w clip(D, -clip, clip)` (the Goal-GAIL reference code).
    Additive { clip: f64 },
}

/// Goal-GAIL settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    pub ddpg: DdpgParams,
    /// Expert fraction of each actor-critic batch, alpha (thesis: 0.3; 0.5 for teleop demos).
    pub expert_ratio: f64,
    /// GAIL reward weight w = delta_GAIL (thesis: 0.1; 0.3 for teleop demos).
    pub gail_weight: f64,
    pub reward_mix: RewardMix,
    /// Discriminator hidden layers (thesis experiments: 4 x 256).
    pub disc_hidden: Vec<usize>,
    pub disc_lr: f64,
    /// Discriminator batches per cycle and their size (half expert, half agent).
    pub disc_batches: usize,
    pub disc_batch_size: usize,
    /// Std of Gaussian noise added to the discriminator's (normalised) inputs; 0 = off.
    pub disc_input_noise: f64,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            ddpg: DdpgParams::default(),
            expert_ratio: 0.3,
            gail_weight: 0.1,
            reward_mix: RewardMix::Convex,
            disc_hidden: vec![256, 256, 256, 256],
            disc_lr: 1e-3,
            disc_batches: 40,
            disc_batch_size: 512,
            disc_input_noise: 0.0,
        }
    }
}

/// The discriminator and its optimiser.
pub struct Discriminator {
    pub net: Mlp,
    opt: burn::optim::ModuleOptimizer,
    lr: f64,
    noise: f64,
    rng: rand_chacha::ChaCha8Rng,
}

impl Discriminator {
    pub fn new(agent: &Agent, cfg: &Config, seed: u64) -> Self {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0xD15C);
        let d_in = agent.obs_dim + agent.goal_dim + agent.action_dim;
        let sizes: Vec<usize> = std::iter::once(d_in)
            .chain(cfg.disc_hidden.iter().copied())
            .chain(std::iter::once(1))
            .collect();
        let net = Mlp::from_params(&init_params(&sizes, &mut rng), &agent.device);
        Discriminator {
            net,
            opt: crate::nets::adam(),
            lr: cfg.disc_lr,
            noise: cfg.disc_input_noise,
            rng,
        }
    }

    /// Parameters and noise generator (checkpoints).
    pub fn state(&self) -> (Vec<crate::nets::LayerParams>, rand_chacha::ChaCha8Rng) {
        (self.net.params(), self.rng.clone())
    }

    pub fn load_state(&mut self, s: &(Vec<crate::nets::LayerParams>, rand_chacha::ChaCha8Rng)) {
        let device = crate::nets::device();
        self.net = Mlp::from_params(&s.0, &device);
        self.rng = s.1.clone();
    }

    pub fn optimizer_record(&self) -> burn::optim::OptimizerRecord {
        self.opt.to_record()
    }

    pub fn load_optimizer_record(&mut self, r: burn::optim::OptimizerRecord) {
        self.opt = crate::nets::adam().load_record(r);
    }

    /// `[o, g, a / max_u]`, normalised like the actor-critic's inputs.
    fn inputs(&self, agent: &Agent, b: &Batch) -> Tensor<2> {
        Tensor::cat(
            vec![
                agent.inputs(&b.obs, &b.goals),
                agent.action_tensor(&b.actions) / agent.max_u,
            ],
            1,
        )
    }

    /// Logits for the rows of a batch (no gradient).
    pub fn logits(&self, agent: &Agent, b: &Batch) -> Vec<f32> {
        values(
            self.net
                .clone()
                .no_grad()
                .forward(self.inputs(agent, b))
                .detach(),
        )
    }

    /// One step of the thesis's eq. 4.3: `mean softplus(-D(expert)) + mean softplus(D(agent))`,
    /// the binary cross-entropy with expert = 1, agent = 0. Returns the loss.
    pub fn train_step(&mut self, agent: &Agent, expert: &Batch, policy: &Batch) -> f64 {
        let mut xe = self.inputs(agent, expert);
        let mut xa = self.inputs(agent, policy);
        if self.noise > 0.0 {
            xe = xe.clone() + self.gaussian(xe.dims(), &agent.device);
            xa = xa.clone() + self.gaussian(xa.dims(), &agent.device);
        }
        let de = self.net.forward(xe);
        let da = self.net.forward(xa);
        let loss = burn::tensor::activation::softplus(de.neg(), 1.0).mean()
            + burn::tensor::activation::softplus(da, 1.0).mean();
        let value = scalar(&loss);
        let grads = burn::optim::GradientsParams::from_grads(loss.backward(), &self.net);
        let net = std::mem::replace(&mut self.net, Mlp { layers: vec![] });
        self.net = self.opt.step(self.lr, net, grads);
        value
    }

    fn gaussian(&mut self, dims: [usize; 2], device: &Device) -> Tensor<2> {
        let n = dims[0] * dims[1];
        let v = (0..n)
            .map(|_| {
                let (u1, u2): (f64, f64) =
                    (self.rng.random::<f64>().max(1e-300), self.rng.random());
                ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos() * self.noise) as f32
            })
            .collect();
        tensor2(v, dims[0], dims[1], device)
    }
}

fn sigmoid(x: f32) -> f64 {
    1.0 / (1.0 + (-(x as f64)).exp())
}

/// The mixed rewards of a batch.
pub fn mixed_rewards(cfg: &Config, logits: &[f32], env_rewards: &[f64]) -> Vec<f64> {
    let w = cfg.gail_weight;
    env_rewards
        .iter()
        .zip(logits)
        .map(|(&r, &d)| match cfg.reward_mix {
            RewardMix::Convex => (1.0 - w) * r + w * sigmoid(d),
            RewardMix::Additive { clip } => r + w * (d as f64).clamp(-clip, clip),
        })
        .collect()
}

/// The return range of the mixed reward.
pub fn clip_range(agent: &Agent, cfg: &Config) -> (f32, f32) {
    let h = 1.0 / (1.0 - agent.gamma);
    let w = cfg.gail_weight;
    match cfg.reward_mix {
        RewardMix::Convex => ((-(1.0 - w) * h) as f32, (w * h) as f32),
        RewardMix::Additive { clip } => ((-(1.0 + w * clip) * h) as f32, (w * clip * h) as f32),
    }
}

/// One actor-critic update on a mixed batch (agent rows then expert rows) with GAIL rewards.
pub fn update(
    agent: &mut Agent,
    cfg: &Config,
    disc: &Discriminator,
    agent_batch: Batch,
    expert: Batch,
) -> UpdateStats {
    let mut batch = agent_batch;
    batch.extend(expert);
    let rewards = mixed_rewards(cfg, &disc.logits(agent, &batch), &batch.rewards);

    // Bellman target with the mixed reward, clipped to its return range.
    let y = bellman_target_within(
        agent,
        &batch,
        agent.column(&rewards),
        clip_range(agent, cfg),
    );
    ddpg_step(agent, &batch, y)
}
