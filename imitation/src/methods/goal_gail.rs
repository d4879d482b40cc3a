//! Goal-GAIL (Ding et al. 2019, "Goal-conditioned imitation learning"; thesis 4.1.4).
//!
//! The diff from `ddpg_her.rs`: a discriminator `D(o, g, a)` (a logit; MLP 3 x 256 as in the
//! thesis experiments) is trained each cycle for `disc_batches` batches of `disc_batch_size`
//! on expert transitions (HER-relabelled, label 1) against agent transitions (label 0) with the
//! binary cross-entropy of thesis eq. 4.3; the critic's reward is recomputed at sample time as
//! `r = (1 - w) r_env + w sigmoid(D(o, g, a))` (eq. 4.7, `w = delta_GAIL`), and each batch mixes
//! expert and agent samples with the expert ratio `alpha` (eq. 4.6). The critic target is
//! DDPG's with the mixed reward, clipped to the mixed return range
//! `[-(1 - w) / (1 - gamma), w / (1 - gamma)]`.
//!
//! The discriminator's loss carries the gradient penalty of the Goal-GAIL reference code
//! (Ding et al.'s implementation, after WGAN-GP): `lambda mean (||grad_x D(x_hat)|| - 1)^2` on
//! random interpolates `x_hat = u x_expert + (1 - u) x_agent`, `u ~ U(0, 1)` per row, lambda
//! 10. For a ReLU MLP `grad_x D` is a product of the weight matrices and the forward pass's
//! ReLU masks, an ordinary differentiable function of the weights; the fused engine
//! differentiates it by hand ([`crate::nn::fused::add_gradient_penalty`]). The discriminator is a
//! [`Classifier`] (expert rows positive, agent rows negative).
//!
//! When the discriminator trains: after the cycle's policy updates and the target networks'
//! step, as the reference code orders it (`disc_schedule = "after_updates"`, the default), or
//! before them (`"before_updates"`). Its agent samples are HER-relabelled like the policy's
//! batches (thesis section 4.2.2, `disc_agent_relabel = true`, the default) or keep the goals
//! they were collected with (the reference code, `false`); expert samples are always relabelled.
//!
//! Options the reference code has: the additive mixing rule `r = r_env + w clip(D)` (a
//! documented deviation of that code from eq. 4.7) and Gaussian input noise on the
//! discriminator's inputs; both are off by default.
//!
//! Batch sizes: the thesis's mini-batch of 5120 (section 4.2.3) is 20 MPI workers x 256, the
//! OpenAI baselines layout, each worker averaging its gradient with the others; this project
//! trains one learner, so its `batch_size` 256 is one worker's share, and the gradient is
//! noisier than the thesis's by about sqrt(20) for the same number of updates.

use std::path::Path;

use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::agent::steps::{bellman_target_within, ddpg_step, UpdateStats};
use crate::agent::{init_params, layer_sizes, Agent};
use crate::core::error::TrainError;
use crate::core::error::{read_json, write_json};
use crate::core::metrics::EpochMetrics;
use crate::core::replay::{read_episodes, write_episodes, Batch, EpisodeData};
use crate::methods::ddpgfd::demo_batch_size;
use crate::methods::goal_sgail::ExpertBuffer;
use crate::methods::{Ctx, Method, MethodEntry, MethodSettings};
use crate::nn::classifier::Classifier;
use crate::nn::nets::LayerParams;
use dexlfd_sim::EnvSpec;

/// How the discriminator reward enters the critic's reward.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "rule")]
pub enum RewardMix {
    /// `(1 - w) r_env + w sigmoid(D)` (thesis eq. 4.7).
    Convex,
    /// `r_env + w clip(D, -clip, clip)` (the Goal-GAIL reference code).
    Additive { clip: f64 },
}

/// Goal-GAIL settings (`[goal_gail]`; Goal-SGAIL uses them too; the actor-critic's are the
/// run's `[ddpg]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// Expert fraction of each actor-critic batch, alpha (thesis: 0.3; 0.5 for teleop demos).
    pub expert_ratio: f64,
    /// GAIL reward weight w = delta_GAIL (thesis: 0.1; 0.3 for teleop demos).
    pub gail_weight: f64,
    pub reward_mix: RewardMix,
    /// Discriminator hidden layers: 3 x 256, like the actor and the critic. The thesis's
    /// chapter 3 says "three fully connected hidden layers with 256 nodes" for the policy
    /// and discriminator networks, chapter 4 (section 4.2.3) "4 layers with 256 nodes per
    /// layer"; OpenAI baselines' HER, which its code builds on, has 3 hidden layers of 256.
    pub disc_hidden: Vec<usize>,
    pub disc_lr: f64,
    /// Discriminator batches per cycle and their size (half expert, half agent).
    pub disc_batches: usize,
    pub disc_batch_size: usize,
    /// Discriminator batches per collected training episode: when set, it replaces
    /// `disc_batches`, so that D trains in proportion to the data collected (thesis section
    /// 4.2.3: 40 batches of 512 per cycle of 40 episodes, i.e. 1.0; at one worker's 2 episodes
    /// a cycle that is 2 batches). Fractions carry over to later cycles.
    pub disc_batches_per_episode: Option<f64>,
    /// Std of Gaussian noise added to the discriminator's (normalised) inputs; 0 = off.
    pub disc_input_noise: f64,
    /// Gradient-penalty weight lambda (reference code: 10; 0 = off).
    pub grad_penalty: f64,
    /// When the discriminator trains in a cycle.
    pub disc_schedule: DiscSchedule,
    /// Whether the discriminator's agent samples are HER-relabelled (thesis 4.2.2) or keep
    /// their collected goals (reference code).
    pub disc_agent_relabel: bool,
}

/// When the discriminator's batches run in a cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DiscSchedule {
    /// After the policy updates and the target step (the Goal-GAIL reference code).
    AfterUpdates,
    /// After collection, before the policy updates.
    BeforeUpdates,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            expert_ratio: 0.3,
            gail_weight: 0.1,
            reward_mix: RewardMix::Convex,
            disc_hidden: vec![256, 256, 256],
            disc_lr: 1e-3,
            disc_batches: 40,
            disc_batch_size: 512,
            disc_batches_per_episode: None,
            disc_input_noise: 0.0,
            grad_penalty: 10.0,
            disc_schedule: DiscSchedule::AfterUpdates,
            disc_agent_relabel: true,
        }
    }
}

/// What one discriminator step measured.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DiscStep {
    /// Cross-entropy plus the penalty term.
    pub loss: f64,
    /// The penalty term, lambda times its mean.
    pub penalty: f64,
    pub expert_acc: f64,
    pub agent_acc: f64,
}

/// Goal-GAIL: the discriminator, the (fixed) demo buffer and the settings in force.
pub struct GoalGail {
    /// The settings in force (Goal-SGAIL may anneal the weight and the ratio).
    pub cfg: Config,
    pub disc: Discriminator,
    /// The demonstrations (Goal-SGAIL: R_E, which it grows).
    pub expert: ExpertBuffer,
    /// This epoch's discriminator steps, summed.
    epoch_disc: (DiscStep, usize),
    /// Training episodes collected since the discriminator last trained, and the batches
    /// owed but not yet run (`disc_batches_per_episode`).
    episodes_since_disc: usize,
    disc_credit: f64,
    /// This epoch's per-population sums over the policy updates.
    epoch_rows: Populations,
}

/// Sums over the agent rows and over the expert rows of the policy updates' batches: the
/// critic's Q (before its step), sigmoid(D), and the mixed reward the critic was trained on.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Populations {
    pub agent: RowSums,
    pub expert: RowSums,
    /// Seconds spent scoring the batches with the discriminator.
    pub score_secs: f64,
}

/// Sums of one population's rows.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RowSums {
    pub rows: usize,
    pub q: f64,
    pub d_prob: f64,
    pub reward: f64,
}

impl RowSums {
    fn add(&mut self, q: &[f32], logits: &[f32], rewards: &[f64]) {
        self.rows += q.len();
        self.q += q.iter().map(|&v| v as f64).sum::<f64>();
        self.d_prob += logits.iter().map(|&d| sigmoid(d)).sum::<f64>();
        self.reward += rewards.iter().sum::<f64>();
    }

    /// (mean Q, mean sigmoid(D), mean reward); zeros without rows.
    pub fn means(&self) -> (f64, f64, f64) {
        let n = self.rows.max(1) as f64;
        (self.q / n, self.d_prob / n, self.reward / n)
    }
}

impl GoalGail {
    /// For a task with these sizes; the demos come with [`Method::start`].
    pub fn new(cfg: Config, spec: &EnvSpec, seed: u64) -> Self {
        GoalGail {
            disc: Discriminator::new(
                spec.observation_dim + spec.goal_dim + spec.action_dim,
                &cfg,
                seed,
            ),
            cfg,
            expert: ExpertBuffer::new(Vec::new(), 1, 0.0),
            epoch_disc: (DiscStep::default(), 0),
            episodes_since_disc: 0,
            disc_credit: 0.0,
            epoch_rows: Populations::default(),
        }
    }

    /// The discriminator batches to run now: `disc_batches`, or the data rate's share of the
    /// episodes collected since the last time.
    fn disc_batches_now(&mut self) -> usize {
        let eps = std::mem::take(&mut self.episodes_since_disc);
        match self.cfg.disc_batches_per_episode {
            None => self.cfg.disc_batches,
            Some(rate) => {
                self.disc_credit += rate * eps as f64;
                // A small tolerance so that 0.1 x 10 episodes is one batch, not 0.999...
                let n = (self.disc_credit + 1e-9).floor().max(0.0);
                self.disc_credit -= n;
                n as usize
            }
        }
    }

    /// `disc_batches` discriminator steps, each on `disc_batch_size / 2` expert and as many
    /// agent transitions.
    pub fn train_discriminator(&mut self, ctx: &mut Ctx) {
        let half = self.cfg.disc_batch_size / 2;
        for _ in 0..self.disc_batches_now() {
            let eb = ctx.sample(&self.expert.buffer, half);
            let ab = if self.cfg.disc_agent_relabel {
                ctx.sample_replay(half)
            } else {
                let replay = ctx.replay;
                ctx.sample_unrelabelled(replay, half)
            };
            let s = self.disc.train_step(ctx.agent, &eb, &ab);
            let (sum, n) = &mut self.epoch_disc;
            sum.loss += s.loss;
            sum.penalty += s.penalty;
            sum.expert_acc += s.expert_acc;
            sum.agent_acc += s.agent_acc;
            *n += 1;
        }
    }
}

/// The settings in force, saved with a checkpoint.
#[derive(Serialize, Deserialize)]
struct GailState {
    cfg: Config,
    /// Batches owed under `disc_batches_per_episode`.
    #[serde(default)]
    disc_credit: f64,
}

inventory::submit! {
    MethodEntry {
        name: "goal-gail",
        aliases: &["gail"],
        needs_demos: true,
        tables: &["goal_gail"],
        order: 2,
        build: |s| Ok(Box::new(GoalGail::new(config(s)?, s.spec, s.seed))),
        complete: |t| t.update::<Config>("goal_gail", |_| {}),
    }
}

/// The `[goal_gail]` table, checked (Goal-SGAIL reads it too).
pub fn config(s: &MethodSettings<'_>) -> Result<Config, String> {
    let cfg: Config = s.tables.get("goal_gail")?;
    for (name, v) in [
        ("goal_gail.expert_ratio", cfg.expert_ratio),
        ("goal_gail.gail_weight", cfg.gail_weight),
    ] {
        if !(0.0..=1.0).contains(&v) {
            return Err(format!("{name} must be within [0, 1], not {v}"));
        }
    }
    Ok(cfg)
}

impl Method for GoalGail {
    fn name(&self) -> &str {
        "goal-gail"
    }

    fn needs_demos(&self) -> bool {
        true
    }

    fn on_episode(&mut self, _ctx: &mut Ctx, _episode: &EpisodeData) {
        self.episodes_since_disc += 1;
    }

    /// The demos fill the expert buffer and seed the normalisers.
    fn start(&mut self, ctx: &mut Ctx, demos: Vec<EpisodeData>) -> Result<(), TrainError> {
        self.expert = ExpertBuffer::new(demos, 1, 0.0);
        ctx.seed_normalizers(&self.expert.buffer);
        Ok(())
    }

    fn after_collect(&mut self, ctx: &mut Ctx) {
        if self.cfg.disc_schedule == DiscSchedule::BeforeUpdates {
            self.train_discriminator(ctx);
        }
    }

    fn end_cycle(&mut self, ctx: &mut Ctx) {
        if self.cfg.disc_schedule == DiscSchedule::AfterUpdates {
            self.train_discriminator(ctx);
        }
    }

    /// A batch of agent rows then `round(alpha * batch)` expert rows, then [`update`].
    fn update(&mut self, ctx: &mut Ctx) -> UpdateStats {
        let batch_size = ctx.agent.params.batch_size;
        let n_exp = demo_batch_size(batch_size, self.cfg.expert_ratio);
        let ab = ctx.sample_replay(batch_size - n_exp);
        let eb = if n_exp > 0 {
            ctx.sample(&self.expert.buffer, n_exp)
        } else {
            Batch::default()
        };
        update(
            ctx.agent,
            &self.cfg,
            &self.disc,
            ab,
            eb,
            Some(&mut self.epoch_rows),
        )
    }

    fn metrics(&mut self, row: &mut EpochMetrics) {
        let (sum, n) = std::mem::take(&mut self.epoch_disc);
        if n > 0 {
            row.disc_loss = sum.loss / n as f64;
            row.disc_grad_penalty = sum.penalty / n as f64;
            row.disc_expert_acc = sum.expert_acc / n as f64;
            row.disc_agent_acc = sum.agent_acc / n as f64;
        }
        row.disc_batches = n;
        let rows = std::mem::take(&mut self.epoch_rows);
        (row.agent_mean_q, row.agent_d_prob, row.agent_reward) = rows.agent.means();
        (row.expert_mean_q, row.expert_d_prob, row.expert_reward) = rows.expert.means();
        row.disc_score_secs = rows.score_secs;
        row.gail_weight = self.cfg.gail_weight;
        row.expert_ratio = self.cfg.expert_ratio;
        row.expert_buffer_size = self.expert.buffer.len_episodes();
        row.expert_mean_return = self.expert.mean_return();
    }

    fn save(&self, dir: &Path) -> Result<(), TrainError> {
        write_json(
            &dir.join("gail.json"),
            &GailState {
                cfg: self.cfg.clone(),
                disc_credit: self.disc_credit,
            },
        )?;
        write_json(&dir.join("disc.json"), &self.disc.state())?;
        self.disc.save_optimizer(dir).map_err(TrainError::Run)?;
        let p = dir.join("expert.bin");
        write_episodes(&p, self.expert.buffer.episodes().iter())
            .map_err(|e| TrainError::Run(format!("{}: {e}", p.display())))
    }

    fn load(&mut self, dir: &Path) -> Result<(), TrainError> {
        let s: GailState = read_json(&dir.join("gail.json"))?;
        self.cfg = s.cfg;
        self.disc_credit = s.disc_credit;
        self.disc.load_state(&read_json(&dir.join("disc.json"))?);
        self.disc.load_optimizer(dir).map_err(TrainError::Run)?;
        let p = dir.join("expert.bin");
        let eps = read_episodes(&p).map_err(|e| TrainError::Run(e.to_string()))?;
        self.expert = ExpertBuffer::new(eps, 1, 0.0);
        Ok(())
    }
}

/// The discriminator: a [`Classifier`] of expert (positive) and agent (negative) rows, with
/// its input noise and penalty settings and its own generator.
pub struct Discriminator {
    net: Classifier,
    d_in: usize,
    noise: f64,
    grad_penalty: f64,
    rng: rand_chacha::ChaCha8Rng,
}

/// The discriminator's Adam state in a checkpoint.
const DISC_ADAM: &str = "disc_adam.bin";

impl Discriminator {
    /// A discriminator of `d_in = obs + goal + action` inputs.
    pub fn new(d_in: usize, cfg: &Config, seed: u64) -> Self {
        let mut rng =
            rand_chacha::ChaCha8Rng::seed_from_u64(crate::core::seeds::discriminator_rng(seed));
        let params = init_params(&layer_sizes(d_in, &cfg.disc_hidden, 1), &mut rng);
        Discriminator {
            net: Classifier::new(&params, cfg.disc_lr),
            d_in,
            noise: cfg.disc_input_noise,
            grad_penalty: cfg.grad_penalty,
            rng,
        }
    }

    /// The network's parameters.
    pub fn params(&self) -> Vec<LayerParams> {
        self.net.params()
    }

    /// Replaces the network's parameters (the Adam state stays).
    pub fn set_params(&mut self, params: &[LayerParams]) {
        self.net.set_params(params)
    }

    /// Parameters and noise generator (checkpoints).
    pub fn state(&self) -> (Vec<LayerParams>, rand_chacha::ChaCha8Rng) {
        (self.params(), self.rng.clone())
    }

    pub fn load_state(&mut self, s: &(Vec<LayerParams>, rand_chacha::ChaCha8Rng)) {
        self.set_params(&s.0);
        self.rng = s.1.clone();
    }

    /// Writes the Adam state into `dir`.
    pub fn save_optimizer(&self, dir: &Path) -> Result<(), String> {
        self.net.save_optimizer(&dir.join(DISC_ADAM))
    }

    /// Reads what [`Self::save_optimizer`] wrote. A checkpoint of the burn engine (removed
    /// after dexlfd d918aaa) has `disc_opt.bin` instead, and is named as such.
    pub fn load_optimizer(&mut self, dir: &Path) -> Result<(), String> {
        let p = dir.join(DISC_ADAM);
        if !p.exists() && dir.join("disc_opt.bin").exists() {
            return Err(crate::agent::engine::burn_checkpoint_message(dir));
        }
        self.net.load_optimizer(&p)
    }

    /// `[o, g, a / max_u]` rows, normalised like the actor-critic's inputs.
    pub fn input_rows(&self, agent: &Agent, b: &Batch) -> Vec<f32> {
        let x = agent.inputs(&b.obs, &b.goals);
        let (xd, ad) = (agent.obs_dim + agent.goal_dim, agent.action_dim);
        let mu = agent.max_u as f32;
        let mut out = Vec::with_capacity(b.n * (xd + ad));
        for (xr, ar) in x.chunks_exact(xd).zip(b.actions.chunks_exact(ad)) {
            out.extend_from_slice(xr);
            out.extend(ar.iter().map(|&a| a as f32 / mu));
        }
        out
    }

    /// Logits for rows of discriminator inputs (no gradient).
    pub fn logits_of(&self, x: &[f32]) -> Vec<f32> {
        self.net.logits(x)
    }

    /// Logits for the rows of a batch (no gradient).
    pub fn logits(&self, agent: &Agent, b: &Batch) -> Vec<f32> {
        self.logits_of(&self.input_rows(agent, b))
    }

    /// One step of the thesis's eq. 4.3: `mean softplus(-D(expert)) + mean softplus(D(agent))`,
    /// the binary cross-entropy with expert = 1, agent = 0, plus the gradient penalty (module
    /// docs). Returns the loss, the penalty and the accuracy on each side before the step
    /// (D > 0 on expert rows, D < 0 on agent rows).
    pub fn train_step(&mut self, agent: &Agent, expert: &Batch, policy: &Batch) -> DiscStep {
        let mut xe = self.input_rows(agent, expert);
        let mut xa = self.input_rows(agent, policy);
        if self.noise > 0.0 {
            self.add_noise(&mut xe);
            self.add_noise(&mut xa);
        }
        self.train_step_rows(&xe, &xa)
    }

    /// [`Self::train_step`] on rows of discriminator inputs.
    pub fn train_step_rows(&mut self, xe: &[f32], xa: &[f32]) -> DiscStep {
        let (ne, na) = (xe.len() / self.d_in, xa.len() / self.d_in);
        let rows = ne.min(na);
        // The interpolation weights of the penalty, from the discriminator's generator.
        let u: Vec<f32> = if self.grad_penalty > 0.0 {
            (0..rows).map(|_| self.rng.random::<f32>()).collect()
        } else {
            Vec::new()
        };
        let s = self.net.step(xe, xa, Some((self.grad_penalty, &u)));
        DiscStep {
            loss: s.loss,
            penalty: s.penalty,
            expert_acc: s.pos_acc,
            agent_acc: s.neg_acc,
        }
    }

    /// Gaussian noise of std `disc_input_noise` on every element, from the generator.
    fn add_noise(&mut self, x: &mut [f32]) {
        for v in x {
            let (u1, u2): (f64, f64) = (self.rng.random::<f64>().max(1e-300), self.rng.random());
            *v +=
                ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos() * self.noise) as f32;
        }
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

/// One actor-critic update on a mixed batch (agent rows then expert rows) with GAIL rewards;
/// with `rows`, adds the agent rows' and the expert rows' Q, sigmoid(D) and reward to it.
pub fn update(
    agent: &mut Agent,
    cfg: &Config,
    disc: &Discriminator,
    agent_batch: Batch,
    expert: Batch,
    rows: Option<&mut Populations>,
) -> UpdateStats {
    let n_agent = agent_batch.n;
    let mut batch = agent_batch;
    batch.extend(expert);
    let t = std::time::Instant::now();
    let logits = disc.logits(agent, &batch);
    let score_secs = t.elapsed().as_secs_f64();
    let rewards = mixed_rewards(cfg, &logits, &batch.rewards);

    // Bellman target with the mixed reward, clipped to its return range.
    let range = clip_range(agent, cfg);
    let y = bellman_target_within(agent, &batch, &rewards, range);
    let stats = ddpg_step(agent, &batch, &y);
    if let Some(p) = rows {
        p.score_secs += score_secs;
        let q = agent.last_q();
        if q.len() == batch.n {
            p.agent
                .add(&q[..n_agent], &logits[..n_agent], &rewards[..n_agent]);
            p.expert
                .add(&q[n_agent..], &logits[n_agent..], &rewards[n_agent..]);
        }
    }
    stats
}
