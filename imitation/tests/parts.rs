//! The training parts are open. A method defined here, outside the crate, registers itself
//! (`inventory::submit!` of a `MethodEntry`, with its own settings table) and is then trained
//! by name, from a run's TOML, and resumed from checkpoints, with no edit anywhere else; so
//! are a goal sampler and a goal curriculum defined here (`SamplerEntry`, `CurriculumEntry`),
//! which also train as given parts through `TrainState::with_parts`.

mod common;

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use dexlfd_imitation::agent::engine::ActorLoss;
use dexlfd_imitation::agent::steps::{bellman_target, critic_step, UpdateStats};
use dexlfd_imitation::core::replay::{Batch, ReplayBuffer};
use dexlfd_imitation::curricula::{CurriculumEntry, GoalCurriculum};
use dexlfd_imitation::samplers::{GoalSampler, SamplerEntry};
use dexlfd_imitation::trainer::run_dir::{
    load_checkpoint, load_checkpoint_with, parse_train_config, save_checkpoint,
};
use dexlfd_imitation::*;
use rand::{Rng, RngCore};

/// DDPG + HER with delayed policy updates (TD3's idea): the critic steps every update, the
/// actor every `delay`-th one. Written only against the crate's public parts.
struct DelayedActor {
    delay: usize,
    n: usize,
}

/// Its settings, the `[delayed_actor]` table of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
struct DelayedActorConfig {
    /// Critic steps per actor step.
    delay: usize,
}

impl Default for DelayedActorConfig {
    fn default() -> Self {
        DelayedActorConfig { delay: 2 }
    }
}

/// Actor steps taken by every `DelayedActor` of this test process.
static ACTOR_STEPS: AtomicUsize = AtomicUsize::new(0);

dexlfd_imitation::inventory::submit! {
    MethodEntry {
        name: "delayed-actor",
        aliases: &[],
        needs_demos: false,
        tables: &["delayed_actor"],
        order: 100,
        build: |s| {
            let c: DelayedActorConfig = s.tables.get("delayed_actor")?;
            if c.delay == 0 {
                return Err("delayed_actor.delay must be at least 1".into());
            }
            Ok(Box::new(DelayedActor { delay: c.delay, n: 0 }))
        },
        complete: |t| t.update::<DelayedActorConfig>("delayed_actor", |_| {}),
    }
}

impl Method for DelayedActor {
    fn name(&self) -> &str {
        "delayed-actor"
    }

    fn update(&mut self, ctx: &mut Ctx) -> UpdateStats {
        let batch = ctx.sample_replay(ctx.agent.params.batch_size);
        let y = bellman_target(ctx.agent, &batch, &batch.rewards);
        let c = critic_step(ctx.agent, &batch, &y);
        self.n += 1;
        let mut stats = UpdateStats {
            critic_loss: c.loss,
            mean_q: c.mean_q,
            ..Default::default()
        };
        if self.n.is_multiple_of(self.delay) {
            stats.actor_loss = ctx.agent.step_actor(&c.inputs, &ActorLoss::ddpg()).loss;
            ACTOR_STEPS.fetch_add(1, Ordering::Relaxed);
        }
        stats
    }

    fn save(&self, dir: &std::path::Path) -> Result<(), TrainError> {
        std::fs::write(dir.join("delayed_actor.txt"), self.n.to_string())
            .map_err(|e| TrainError::Run(e.to_string()))
    }

    fn load(&mut self, dir: &std::path::Path) -> Result<(), TrainError> {
        let text = std::fs::read_to_string(dir.join("delayed_actor.txt"))
            .map_err(|e| TrainError::Run(e.to_string()))?;
        self.n = text
            .trim()
            .parse()
            .map_err(|_| TrainError::Run(text.clone()))?;
        Ok(())
    }
}

use common::{point_reach_config as config, point_reach_envs as envs};

#[test]
fn a_method_defined_outside_the_crate_is_trained_by_name_and_resumed() {
    // Its name and its table, from a run's TOML like any built-in method's.
    let dir = tempfile::tempdir().unwrap();
    let toml = dir.path().join("train.toml");
    std::fs::write(
        &toml,
        "method = \"delayed-actor\"\n[delayed_actor]\ndelay = 3\n",
    )
    .unwrap();
    let parsed = parse_train_config(&toml).unwrap();
    assert_eq!(parsed.method, "delayed-actor");
    assert_eq!(
        parsed.tables.get::<DelayedActorConfig>("delayed_actor"),
        Ok(DelayedActorConfig { delay: 3 })
    );
    assert!(dexlfd_imitation::methods::methods()
        .iter()
        .any(|m| m.name == "delayed-actor"));
    // A table that no registered part owns is refused, naming the ones that exist.
    std::fs::write(
        &toml,
        "method = \"delayed-actor\"\n[delayed_actr]\ndelay = 3\n",
    )
    .unwrap();
    let err = parse_train_config(&toml).unwrap_err().to_string();
    assert!(
        err.contains("delayed_actr") && err.contains("delayed_actor"),
        "{err}"
    );

    let mut e = envs();
    let mut cfg = config(20);
    cfg.method = "delayed-actor".into();
    cfg.tables
        .set("delayed_actor", &DelayedActorConfig { delay: 2 })
        .unwrap();
    let mut s = TrainState::new(cfg, e.spec().unwrap(), vec![]).unwrap();
    let mut best = 0.0f64;
    let mut epochs = 0;
    for _ in 0..20 {
        let m = s.run_epoch(&mut e, &mut |_, _| {}).unwrap();
        eprintln!("epoch {} test {:.2}", m.epoch, m.test_success);
        best = best.max(m.test_success);
        epochs += 1;
        if best >= 0.9 {
            break;
        }
    }
    assert!(best >= 0.9, "test success only reached {best}");
    assert_eq!(ACTOR_STEPS.load(Ordering::Relaxed), s.updates / 2);

    // A checkpoint resumes by name: the next epoch is the one the run would have had.
    save_checkpoint(dir.path(), &s).unwrap();
    let going_on = s.run_epoch(&mut e, &mut |_, _| {}).unwrap();
    let mut r = load_checkpoint(dir.path()).unwrap();
    assert_eq!(r.config.method, "delayed-actor");
    assert_eq!(r.epoch, epochs);
    let resumed = r.run_epoch(&mut e, &mut |_, _| {}).unwrap();
    assert_eq!(going_on.without_timings(), resumed.without_timings());
}

/// HER with the `final` strategy: relabel with the episode's last achieved goal.
struct FinalGoal {
    p: f64,
    calls: Arc<AtomicUsize>,
}

impl GoalSampler for FinalGoal {
    fn name(&self) -> &str {
        "her-final"
    }

    fn sample(
        &self,
        buffer: &ReplayBuffer,
        n: usize,
        compute_reward: &dyn Fn(&[f64], &[f64]) -> f64,
        rng: &mut dyn RngCore,
    ) -> Batch {
        self.calls.fetch_add(1, Ordering::Relaxed);
        let eps = buffer.episodes();
        let Some(first) = eps.front() else {
            return Batch::default();
        };
        let mut b = Batch {
            n,
            obs_dim: first.obs_dim,
            goal_dim: first.goal_dim,
            action_dim: first.action_dim,
            ..Default::default()
        };
        for _ in 0..n {
            let ei = rng.random_range(0..eps.len());
            let e = &eps[ei];
            let t = rng.random_range(0..e.len());
            let (goal, src) = if rng.random::<f64>() < self.p {
                (e.achieved_at(e.len()), Some(e.len()))
            } else {
                (e.goal_at(t), None)
            };
            b.push_transition(e, ei, t, goal, src, compute_reward);
        }
        b
    }
}

/// Only goals within `max` of where the point starts; counts its decisions (checkpointed).
struct NearGoals {
    max: f64,
    seen: usize,
}

impl GoalCurriculum for NearGoals {
    fn name(&self) -> &str {
        "near-goals"
    }

    fn accept(&mut self, initial: &[f64], desired: &[f64], _: &mut dyn RngCore) -> bool {
        self.seen += 1;
        let d: f64 = initial
            .iter()
            .zip(desired)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            .sqrt();
        d < self.max
    }

    fn state(&self) -> serde_json::Value {
        serde_json::json!({ "seen": self.seen })
    }

    fn load_state(&mut self, s: &serde_json::Value) -> Result<(), String> {
        self.seen = s["seen"].as_u64().ok_or("no 'seen'")? as usize;
        Ok(())
    }
}

fn custom_parts(cfg: &TrainConfig, calls: &Arc<AtomicUsize>) -> Parts {
    Parts {
        method: dexlfd_imitation::trainer::build_method(cfg, &envs().spec().unwrap()).unwrap(),
        sampler: Box::new(FinalGoal {
            p: 0.8,
            calls: calls.clone(),
        }),
        curriculum: Box::new(NearGoals { max: 0.4, seen: 0 }),
    }
}

#[test]
fn a_sampler_and_a_curriculum_of_our_own_shape_training_and_resume() {
    let calls = Arc::new(AtomicUsize::new(0));
    let cfg = config(2);
    let mut e = envs();
    let mut s = TrainState::with_parts(
        cfg.clone(),
        e.spec().unwrap(),
        custom_parts(&cfg, &calls),
        vec![],
    )
    .unwrap();
    let m1 = s.run_epoch(&mut e, &mut |_, _| {}).unwrap();
    // Goals are uniform in [-0.8, 0.8]^2 around a start at the origin: many are farther than
    // 0.4, and every stored episode must have been accepted.
    assert!(m1.curriculum_rejected > 0, "{m1:?}");
    for ep in s.replay.episodes() {
        let (start, goal) = ep.goal_pair();
        let d = ((start[0] - goal[0]).powi(2) + (start[1] - goal[1]).powi(2)).sqrt();
        assert!(d < 0.4, "an episode with a goal {d:.2} away got through");
    }
    // Each update and each cycle's normaliser pass went through our sampler.
    assert!(calls.load(Ordering::Relaxed) >= s.updates + cfg.cycles);

    // Resume with the same parts equals going on.
    let dir = tempfile::tempdir().unwrap();
    save_checkpoint(dir.path(), &s).unwrap();
    let m2 = s.run_epoch(&mut e, &mut |_, _| {}).unwrap();
    let mut r = load_checkpoint_with(dir.path(), |c, _| Ok(custom_parts(c, &calls))).unwrap();
    assert_eq!(
        r.curriculum.state(),
        serde_json::json!({ "seen": s_seen_after_epoch_1(&m1, &cfg) })
    );
    let r2 = r.run_epoch(&mut e, &mut |_, _| {}).unwrap();
    let strip = |m: &EpochMetrics| m.without_timings();
    assert_eq!(strip(&m2), strip(&r2));
}

/// The curriculum's decisions after epoch 1: one per accepted training episode plus one per
/// rejection.
fn s_seen_after_epoch_1(m: &EpochMetrics, cfg: &TrainConfig) -> usize {
    cfg.cycles * cfg.episodes_per_cycle + m.curriculum_rejected
}

/// `[her_final]`: the share of rows relabelled with the episode's final goal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
struct FinalGoalConfig {
    p: f64,
}

impl Default for FinalGoalConfig {
    fn default() -> Self {
        FinalGoalConfig { p: 0.8 }
    }
}

/// `[near_goals]`: how far from the start a goal may be.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
struct NearGoalsConfig {
    max: f64,
}

impl Default for NearGoalsConfig {
    fn default() -> Self {
        NearGoalsConfig { max: 0.4 }
    }
}

dexlfd_imitation::inventory::submit! {
    SamplerEntry {
        name: "her-final",
        tables: &["her_final"],
        order: 100,
        build: |s| {
            let c: FinalGoalConfig = s.tables.get("her_final")?;
            Ok(Box::new(FinalGoal { p: c.p, calls: Arc::new(AtomicUsize::new(0)) }))
        },
        complete: |t| t.update::<FinalGoalConfig>("her_final", |_| {}),
    }
}

dexlfd_imitation::inventory::submit! {
    CurriculumEntry {
        name: "near-goals",
        tables: &["near_goals"],
        order: 100,
        build: |s| {
            let c: NearGoalsConfig = s.tables.get("near_goals")?;
            Ok(Box::new(NearGoals { max: c.max, seen: 0 }))
        },
        complete: |t| t.update::<NearGoalsConfig>("near_goals", |_| {}),
    }
}

#[test]
fn a_sampler_and_a_curriculum_registered_outside_the_crate_are_named_by_a_run() {
    let mut cfg = config(2);
    cfg.apply_spec("her+her-final+near-goals").unwrap();
    assert_eq!(
        (cfg.goal_sampler.as_str(), cfg.curriculum.as_str()),
        ("her-final", "near-goals")
    );
    assert_eq!(cfg.label(), "her+her-final+near-goals");
    cfg.tables
        .set("near_goals", &NearGoalsConfig { max: 0.3 })
        .unwrap();
    cfg.validate().unwrap();
    let mut e = envs();
    let mut s = TrainState::new(cfg, e.spec().unwrap(), vec![]).unwrap();
    let m1 = s.run_epoch(&mut e, &mut |_, _| {}).unwrap();
    assert!(m1.curriculum_rejected > 0, "{m1:?}");
    for ep in s.replay.episodes() {
        let (start, goal) = ep.goal_pair();
        let d = ((start[0] - goal[0]).powi(2) + (start[1] - goal[1]).powi(2)).sqrt();
        assert!(d < 0.3, "an episode with a goal {d:.2} away got through");
    }
    // Resumed by name from a checkpoint, the next epoch is the one the run would have had.
    let dir = tempfile::tempdir().unwrap();
    save_checkpoint(dir.path(), &s).unwrap();
    let going_on = s.run_epoch(&mut e, &mut |_, _| {}).unwrap();
    let mut r = load_checkpoint(dir.path()).unwrap();
    let resumed = r.run_epoch(&mut e, &mut |_, _| {}).unwrap();
    assert_eq!(going_on.without_timings(), resumed.without_timings());
}
