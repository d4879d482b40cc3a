//! The rules of the plumbing, one at a time: HER relabelling, critic-target clipping, the
//! Q-filter, the discriminator's labels and the reward mixing, and Goal-SGAIL's buffer rules.

use std::collections::VecDeque;

use dexlfd_imitation::agent::steps::bellman_target;
use dexlfd_imitation::agent::steps::q_filter_mask;
use dexlfd_imitation::agent::{Agent, DdpgParams};
use dexlfd_imitation::core::replay::{EpisodeData, HerSampler};
use dexlfd_imitation::methods::ddpgfd::demo_batch_size;
use dexlfd_imitation::methods::goal_gail::{
    self, clip_range, mixed_rewards, Discriminator, RewardMix,
};
use dexlfd_imitation::methods::goal_sgail::{Decision, ExpertBuffer};
use dexlfd_sim::make;
use proptest::prelude::*;
use rand::{Rng, SeedableRng};

/// An episode of `t` steps whose values encode (episode, step) so rows can be traced back.
fn episode(id: usize, t: usize, od: usize, gd: usize, ad: usize) -> EpisodeData {
    let v = |step: usize, k: usize| (id * 1000 + step) as f64 + k as f64 * 0.01;
    EpisodeData {
        obs_dim: od,
        goal_dim: gd,
        action_dim: ad,
        obs: (0..=t)
            .flat_map(|s| (0..od).map(move |k| v(s, k)))
            .collect(),
        achieved: (0..=t)
            .flat_map(|s| (0..gd).map(move |k| v(s, k) + 0.5))
            .collect(),
        goals: (0..t)
            .flat_map(|s| (0..gd).map(move |k| -v(s, k)))
            .collect(),
        actions: (0..t)
            .flat_map(|s| (0..ad).map(move |k| v(s, k) + 0.25))
            .collect(),
        return_: -(t as f64),
        success: false,
    }
}

fn reward(a: &[f64], g: &[f64]) -> f64 {
    let d: f64 = a.iter().zip(g).map(|(x, y)| (x - y).powi(2)).sum();
    if d.sqrt() < 0.3 {
        0.0
    } else {
        -1.0
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn her_rows_come_from_one_transition_with_a_future_or_original_goal(
        lens in prop::collection::vec(1usize..12, 1..5),
        od in 1usize..4, gd in 1usize..3, ad in 1usize..3,
        k in 0usize..6, seed in any::<u64>(),
    ) {
        let eps: VecDeque<EpisodeData> =
            lens.iter().enumerate().map(|(i, &t)| episode(i, t, od, gd, ad)).collect();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let b = HerSampler { replay_k: k }.sample(&eps, 64, &reward, &mut rng);
        prop_assert_eq!(b.n, 64);
        prop_assert_eq!(b.sources.len(), 64);
        for (row, &(ei, t, src)) in b.sources.iter().enumerate() {
            let e = &eps[ei];
            prop_assert!(t < e.len());
            prop_assert_eq!(&b.obs[row * od..(row + 1) * od], e.obs_at(t));
            prop_assert_eq!(&b.next_obs[row * od..(row + 1) * od], e.obs_at(t + 1));
            prop_assert_eq!(&b.actions[row * ad..(row + 1) * ad], e.action_at(t));
            prop_assert_eq!(&b.next_achieved[row * gd..(row + 1) * gd], e.achieved_at(t + 1));
            let goal = &b.goals[row * gd..(row + 1) * gd];
            match src {
                Some(ft) => {
                    prop_assert!(k > 0, "k = 0 never relabels");
                    prop_assert!(ft > t && ft <= e.len(), "future goal index {} for t = {}", ft, t);
                    prop_assert_eq!(goal, e.achieved_at(ft));
                }
                None => prop_assert_eq!(goal, e.goal_at(t)),
            }
            // The reward is recomputed for the (possibly new) goal.
            prop_assert_eq!(b.rewards[row], reward(e.achieved_at(t + 1), goal));
        }
    }
}

#[test]
fn her_relabels_the_expected_fraction() {
    let eps: VecDeque<EpisodeData> = (0..4).map(|i| episode(i, 20, 2, 2, 1)).collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    for k in [1usize, 4, 8] {
        let s = HerSampler { replay_k: k };
        let b = s.sample(&eps, 20_000, &reward, &mut rng);
        let frac = b.sources.iter().filter(|r| r.2.is_some()).count() as f64 / b.n as f64;
        let want = 1.0 - 1.0 / (1.0 + k as f64);
        assert!(
            (frac - want).abs() < 0.015,
            "k = {k}: relabelled {frac:.3}, want {want:.3}"
        );
    }
    // A relabelled goal reached at the very next state earns the success reward.
    let b = HerSampler { replay_k: 4 }.sample(
        &eps,
        5000,
        &|a, g| if a == g { 0.0 } else { -1.0 },
        &mut rng,
    );
    for (i, &(_, t, src)) in b.sources.iter().enumerate() {
        assert_eq!(b.rewards[i] == 0.0, src == Some(t + 1), "row {i}");
    }
}

fn agent(clip_return: bool) -> (Agent, dexlfd_sim::env::EnvSpec) {
    let env = make("point-reach", &serde_json::Value::Null).unwrap();
    let spec = env.spec().clone();
    let params = DdpgParams {
        hidden: vec![16, 16],
        clip_return,
        ..Default::default()
    };
    (Agent::new(&spec, params, 3), spec)
}

fn point_batch(n: usize) -> dexlfd_imitation::core::replay::Batch {
    let eps: VecDeque<EpisodeData> = (0..3).map(|i| episode(i, 10, 4, 2, 2)).collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    HerSampler { replay_k: 4 }.sample(&eps, n, &reward, &mut rng)
}

#[test]
fn critic_targets_are_clipped_to_the_return_range() {
    let (mut a, _) = agent(true);
    let (lo, hi) = a.clip_range();
    assert_eq!(hi, 0.0);
    assert!(
        (lo as f64 + 1.0 / (1.0 - a.gamma)).abs() < 1e-4,
        "lo {lo}, gamma {}",
        a.gamma
    );
    let b = point_batch(32);
    for (r, want) in [(100.0, hi), (-1e4, lo)] {
        let y = bellman_target(&mut a, &b, &[r; 32]);
        assert!(y.iter().all(|&v| v == want), "reward {r}: {y:?}");
    }
    // Inside the range nothing is clipped: y = r + gamma Q', and unclipped agents pass 100 on.
    let y_mid = bellman_target(&mut a, &b, &[-5.0; 32]);
    assert!(y_mid.iter().all(|&v| v > lo && v < hi), "{y_mid:?}");
    let (mut u, _) = agent(false);
    let y = bellman_target(&mut u, &b, &[100.0; 32]);
    assert!(y.iter().all(|&v| v > 50.0), "{y:?}");
}

#[test]
fn q_filter_keeps_demo_rows_whose_action_beats_the_policy() {
    assert_eq!(
        q_filter_mask(&[1.0, 2.0, 3.0, -1.0], &[2.0, 2.0, 1.0, -2.0]),
        vec![0.0, 0.0, 1.0, 1.0]
    );
    assert_eq!(demo_batch_size(256, 0.3), 77);
    assert_eq!(demo_batch_size(256, 0.0), 0);
    assert_eq!(demo_batch_size(10, 1.5), 10);
}

#[test]
fn reward_mixing_follows_eq_4_7_and_stays_in_the_clip_range() {
    let (a, _) = agent(true);
    let cfg = goal_gail::Config {
        gail_weight: 0.1,
        ..Default::default()
    };
    let r = mixed_rewards(&cfg, &[0.0, 50.0, -50.0, 0.0], &[-1.0, -1.0, 0.0, 0.0]);
    let want = [-0.9 + 0.05, -0.9 + 0.1, 0.0, 0.05];
    for (x, w) in r.iter().zip(want) {
        assert!((x - w).abs() < 1e-9, "{r:?} vs {want:?}");
    }
    let (lo, hi) = clip_range(&a, &cfg);
    let h = 1.0 / (1.0 - a.gamma);
    for x in &r {
        assert!(x * h >= lo as f64 - 1e-4 && x * h <= hi as f64 + 1e-4);
    }
    let add = goal_gail::Config {
        gail_weight: 0.1,
        reward_mix: RewardMix::Additive { clip: 2.0 },
        ..Default::default()
    };
    let r = mixed_rewards(&add, &[1.0, 50.0, -50.0], &[-1.0, 0.0, 0.0]);
    assert_eq!(r, vec![-1.0 + 0.1, 0.2, -0.2]);
}

#[test]
fn the_discriminator_labels_expert_1_and_agent_0() {
    let (a, _) = agent(true);
    let cfg = goal_gail::Config {
        disc_hidden: vec![32, 32],
        disc_lr: 1e-3,
        // The penalty bounds the logits' slope; this test is about the labels alone.
        grad_penalty: 0.0,
        ..Default::default()
    };
    let mut d = Discriminator::new(a.obs_dim + a.goal_dim + a.action_dim, &cfg, 5);
    // Expert and agent rows differ only in the action: +0.5 vs -0.5 on the first component.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
    let mut batch = |sign: f64| {
        let mut b = point_batch(64);
        for r in 0..b.n {
            b.actions[r * 2] = sign * 0.5;
            b.actions[r * 2 + 1] = rng.random_range(-1.0..1.0);
        }
        b
    };
    let (e, p) = (batch(1.0), batch(-1.0));
    let s0 = d.train_step(&a, &e, &p);
    let first = s0.loss;
    let mut last = s0;
    for _ in 0..200 {
        last = d.train_step(&a, &e, &p);
    }
    // The accuracies are measured before each step: after 200 steps both sides are right.
    assert_eq!((last.expert_acc, last.agent_acc), (1.0, 1.0), "{last:?}");
    let last = last.loss;
    assert!(
        (first - 2.0 * 2f64.ln()).abs() < 0.3,
        "untrained loss {first} is near 2 ln 2"
    );
    assert!(last < 0.1 * first, "loss {first} -> {last}");
    let (le, lp) = (d.logits(&a, &batch(1.0)), d.logits(&a, &batch(-1.0)));
    assert!(le.iter().all(|&x| x > 0.0), "expert logits {le:?}");
    assert!(lp.iter().all(|&x| x < 0.0), "agent logits {lp:?}");
}

fn reach(start: [f64; 2], goal: [f64; 2], ret: f64, success: bool) -> EpisodeData {
    EpisodeData {
        obs_dim: 1,
        goal_dim: 2,
        action_dim: 1,
        obs: vec![0.0; 3],
        achieved: vec![start[0], start[1], 0.0, 0.0, goal[0], goal[1]],
        goals: vec![goal[0], goal[1], goal[0], goal[1]],
        actions: vec![0.0; 2],
        return_: ret,
        success,
    }
}

#[test]
fn sgail_buffer_adds_far_or_better_episodes_and_keeps_its_cap() {
    let euclid = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let demos = vec![
        reach([0.0, 0.0], [1.0, 0.0], -5.0, true),
        reach([0.0, 0.0], [0.0, 1.0], -5.0, true),
    ];
    let mut x = ExpertBuffer::new(demos, 2, 0.05);
    assert_eq!(x.capacity_episodes, 4);
    // Unsuccessful: never considered.
    assert_eq!(
        x.consider(&reach([0.0, 0.0], [5.0, 5.0], 0.0, false), &euclid),
        Decision::NotSuccessful
    );
    // Near a demo's goal pair (d_comb = 0.03 <= C_comb): compared by return.
    assert_eq!(
        x.consider(&reach([0.0, 0.01], [1.0, 0.02], -6.0, true), &euclid),
        Decision::Rejected
    );
    assert_eq!(
        x.consider(&reach([0.0, 0.01], [1.0, 0.02], -5.0, true), &euclid),
        Decision::Rejected
    );
    assert_eq!(
        x.consider(&reach([0.0, 0.01], [1.0, 0.02], -4.0, true), &euclid),
        Decision::AddedBetter
    );
    // Just beyond C_comb (0.06 > 0.05): new goals, added whatever the return.
    assert_eq!(
        x.consider(&reach([0.0, 0.03], [0.0, 1.03], -50.0, true), &euclid),
        Decision::AddedFar
    );
    assert_eq!((x.total.better, x.total.far, x.total.rejected), (1, 1, 2));
    assert_eq!(x.total.evicted, 0);
    assert_eq!(x.demo_share(), 0.5);
    assert_eq!(x.buffer.len_episodes(), 4);
    // FIFO at the cap: the oldest (the first demo) goes first.
    assert_eq!(
        x.consider(&reach([3.0, 3.0], [-3.0, 0.0], -9.0, true), &euclid),
        Decision::AddedFar
    );
    assert_eq!(x.buffer.len_episodes(), 4);
    assert_eq!(x.total.evicted, 1);
    assert_eq!(x.demo_share(), 0.25, "one of the two demos is left");
    let epoch = x.take_epoch_counts();
    assert_eq!(
        (epoch.far, epoch.better, epoch.rejected, epoch.evicted),
        (2, 1, 2, 1)
    );
    assert_eq!(x.epoch, Default::default(), "counts restart each epoch");
    let goals: Vec<&[f64]> = x
        .buffer
        .episodes()
        .iter()
        .map(|e| e.goal_pair().1)
        .collect();
    assert_eq!(
        goals,
        vec![&[0.0, 1.0][..], &[1.0, 0.02], &[0.0, 1.03], &[-3.0, 0.0]]
    );
    // With the first demo gone, the added better episode is the near one to compare with.
    assert_eq!(
        x.consider(&reach([0.0, 0.0], [1.0, 0.0], -4.5, true), &euclid),
        Decision::Rejected
    );
    assert_eq!(
        x.consider(&reach([0.0, 0.0], [1.0, 0.0], -3.0, true), &euclid),
        Decision::AddedBetter
    );
}

#[test]
fn c_comb_defaults_to_a_sixth_of_the_goal_range_in_the_tasks_units() {
    let env = make("point-push", &serde_json::json!({"goal_range": 0.6})).unwrap();
    let push = env.spec().clone();
    assert!((ExpertBuffer::default_c_comb(&push) - 0.2).abs() < 1e-12);
    // The thesis's values (section 4.2.3): Fetch's 0.3 m target box gives 0.05; rotation
    // goals (2 pi) give 1.05 for its 1.0.
    let fetch = dexlfd_sim::env::EnvSpec {
        goal_width: 0.3,
        ..push.clone()
    };
    assert!((ExpertBuffer::default_c_comb(&fetch) - 0.05).abs() < 1e-12);
    let rot = dexlfd_sim::env::EnvSpec {
        goal_distance: dexlfd_sim::GoalDistance::RotationAngle,
        goal_width: std::f64::consts::TAU,
        ..push.clone()
    };
    assert!((ExpertBuffer::default_c_comb(&rot) - 1.047).abs() < 1e-3);
    // No goal box declared: the success threshold.
    let none = dexlfd_sim::env::EnvSpec {
        goal_width: 0.0,
        ..push
    };
    assert_eq!(ExpertBuffer::default_c_comb(&none), none.success_threshold);
}

#[test]
fn goal_sgail_logs_its_buffer_each_epoch_and_the_counts_add_up() {
    use dexlfd_imitation::{Envs, TrainConfig, TrainState};
    // point-reach with a wide threshold, so that exploring episodes often succeed; demos
    // from a scripted move-to-goal policy.
    let cfg = serde_json::json!({"threshold": 0.25, "horizon": 20, "goal_range": 0.6});
    let mut env = make("point-reach", &cfg).unwrap();
    let demos = move_to_goal_demos(&mut *env, 100..110);
    assert!(demos.iter().all(|e| e.success));
    let mut envs = Envs::Local(vec![env]);
    let mut c = TrainConfig {
        method: "goal-sgail".into(),
        seed: 3,
        epochs: 4,
        cycles: 4,
        episodes_per_cycle: 4,
        batches_per_cycle: 4,
        test_episodes: 4,
        ..Default::default()
    };
    c.set_networks(&[32], 64);
    c.tables
        .update(
            "goal_gail",
            |g: &mut dexlfd_imitation::methods::goal_gail::Config| {
                g.disc_hidden = vec![32];
                g.disc_batches = 2;
                g.disc_batch_size = 64;
            },
        )
        .unwrap();
    c.tables
        .update(
            "goal_sgail",
            |g: &mut dexlfd_imitation::methods::goal_sgail::Config| {
                g.capacity_factor = 2;
                // A large C_comb: every success is compared by return with its nearest demo.
                g.c_comb = Some(10.0);
            },
        )
        .unwrap();
    let mut s = TrainState::new(c, envs.spec().unwrap(), demos).unwrap();
    let rows: Vec<_> = (0..4)
        .map(|_| s.run_epoch(&mut envs, &mut |_, _| {}).unwrap())
        .collect();
    let mut size = 10usize;
    for r in &rows {
        size = size + r.re_far + r.re_better - r.re_evicted;
        assert_eq!(r.re_size, size, "{r:?}");
        assert!(r.re_size <= 20);
        assert!((0.0..=1.0).contains(&r.re_demo_share));
        assert!(r.re_mean_return <= 0.0 && r.re_mean_return > -20.0, "{r:?}");
        assert_eq!(r.re_far, 0, "with C_comb 10 nothing is far");
        assert!(r.disc_grad_penalty > 0.0, "{r:?}");
    }
    let decided: usize = rows.iter().map(|r| r.re_better + r.re_rejected).sum();
    assert!(decided > 0, "some successes reached R_E's rule: {rows:?}");
}

/// Episodes of point-reach from the given reset seeds, driven by a scripted move-to-goal
/// policy.
fn move_to_goal_demos(
    env: &mut dyn dexlfd_sim::GoalEnv,
    seeds: std::ops::Range<u64>,
) -> Vec<EpisodeData> {
    let spec = env.spec().clone();
    seeds
        .map(|seed| {
            let mut o = env.reset(seed).unwrap();
            let mut e = EpisodeData::start(&spec, &o);
            for _ in 0..spec.horizon {
                let a: Vec<f64> = (0..2)
                    .map(|k| ((o.desired_goal[k] - o.observation[k]) / 0.1).clamp(-1.0, 1.0))
                    .collect();
                let step = env.step(&a).unwrap();
                e.push_step(&o.desired_goal, &a, &step);
                o = step.obs;
            }
            e
        })
        .collect()
}

/// The discriminator at the data rate (`disc_batches_per_episode`): a cycle of 4 episodes at
/// 0.75 batches per episode trains 3 batches, 12 per epoch of 4 cycles, whatever
/// `disc_batches` says; at 0.1, 4 cycles of 4 episodes owe 1.6 batches, so one runs and the
/// fraction carries over (two in the next epoch). The epoch row also holds the two
/// populations of the policy updates' batches, apart: trained without the gradient penalty at
/// 3 batches per episode, D scores the expert rows above the agent rows, which then earn the
/// larger mixed reward (and the critic values them higher).
#[test]
fn the_discriminator_trains_at_the_data_rate_and_the_populations_are_logged_apart() {
    use dexlfd_imitation::{Envs, TrainConfig, TrainState};
    let cfg = serde_json::json!({"threshold": 0.25, "horizon": 20, "goal_range": 0.6});
    let mut env = make("point-reach", &cfg).unwrap();
    let demos = move_to_goal_demos(&mut *env, 200..206);
    let run = |rate: f64, epochs: usize, penalty: f64| {
        let mut envs = Envs::Local(vec![make("point-reach", &cfg).unwrap()]);
        let mut c = TrainConfig {
            method: "goal-gail".into(),
            seed: 4,
            epochs,
            cycles: 4,
            episodes_per_cycle: 4,
            batches_per_cycle: 4,
            test_episodes: 2,
            ..Default::default()
        };
        c.set_networks(&[32], 64);
        c.tables
            .update(
                "goal_gail",
                |g: &mut dexlfd_imitation::methods::goal_gail::Config| {
                    g.disc_hidden = vec![32];
                    g.disc_batches = 40;
                    g.disc_batch_size = 64;
                    g.disc_batches_per_episode = Some(rate);
                    g.grad_penalty = penalty;
                },
            )
            .unwrap();
        let mut s = TrainState::new(c, envs.spec().unwrap(), demos.clone()).unwrap();
        (0..epochs)
            .map(|_| s.run_epoch(&mut envs, &mut |_, _| {}).unwrap())
            .collect::<Vec<_>>()
    };
    for r in run(0.75, 4, 10.0) {
        assert_eq!(r.disc_batches, 12, "{r:?}");
        assert!(r.agent_d_prob > 0.0 && r.agent_d_prob < 1.0, "{r:?}");
        assert!(r.expert_mean_q != 0.0 && r.agent_mean_q != 0.0, "{r:?}");
    }
    let rows = run(3.0, 4, 0.0);
    let last = rows.last().unwrap();
    eprintln!(
        "after 4 epochs: sigmoid(D) agent {:.3} expert {:.3}; reward agent {:.3} expert {:.3}; Q agent {:.3} expert {:.3}",
        last.agent_d_prob, last.expert_d_prob, last.agent_reward, last.expert_reward,
        last.agent_mean_q, last.expert_mean_q
    );
    assert_eq!(last.disc_batches, 48);
    assert!(
        last.expert_d_prob > last.agent_d_prob + 0.1,
        "D scores the expert rows higher: {last:?}"
    );
    assert!(last.expert_reward > last.agent_reward, "{last:?}");
    let slow = run(0.1, 2, 10.0);
    assert_eq!(
        slow.iter().map(|r| r.disc_batches).collect::<Vec<_>>(),
        vec![1, 2],
        "1.6 batches owed after epoch 1, 3.2 after epoch 2"
    );
}

/// A Goal-GAIL method (demos: 3 episodes) and a replay of 3 episodes on point-reach's sizes;
/// `f` gets the method and a `Ctx` over that replay.
fn with_gail(
    schedule: goal_gail::DiscSchedule,
    f: impl FnOnce(&mut goal_gail::GoalGail, &mut dexlfd_imitation::methods::Ctx),
) {
    use dexlfd_imitation::methods::{Ctx, Method};
    let (mut a, spec) = agent(true);
    let cfg = goal_gail::Config {
        disc_hidden: vec![16],
        disc_batches: 2,
        disc_batch_size: 16,
        disc_schedule: schedule,
        ..Default::default()
    };
    let mut g = goal_gail::GoalGail::new(cfg, &spec, 1);
    let mut replay = dexlfd_imitation::core::replay::ReplayBuffer::new(usize::MAX);
    for i in 0..3 {
        replay.push(episode(i, 10, 4, 2, 2));
    }
    let sampler = HerSampler { replay_k: 4 };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let mut ctx = Ctx {
        agent: &mut a,
        replay: &replay,
        sampler: &sampler,
        spec: &spec,
        rng: &mut rng,
    };
    g.start(
        &mut ctx,
        (10..13).map(|i| episode(i, 10, 4, 2, 2)).collect(),
    )
    .unwrap();
    f(&mut g, &mut ctx);
}

#[test]
fn the_discriminator_trains_after_the_policy_updates_unless_told_before() {
    use dexlfd_imitation::methods::Method;
    for schedule in [
        goal_gail::DiscSchedule::AfterUpdates,
        goal_gail::DiscSchedule::BeforeUpdates,
    ] {
        with_gail(schedule, |g, ctx| {
            let p0 = g.disc.params();
            g.after_collect(ctx);
            let p1 = g.disc.params();
            g.end_cycle(ctx);
            let p2 = g.disc.params();
            let after = schedule == goal_gail::DiscSchedule::AfterUpdates;
            assert_eq!(p0 == p1, after, "{schedule:?}: trained after collection?");
            assert_eq!(
                p1 == p2,
                !after,
                "{schedule:?}: trained at the cycle's end?"
            );
        });
    }
}

#[test]
fn unrelabelled_agent_samples_keep_their_collected_goals() {
    with_gail(goal_gail::DiscSchedule::AfterUpdates, |_, ctx| {
        let replay = ctx.replay;
        let plain = ctx.sample_unrelabelled(replay, 400);
        assert!(plain.sources.iter().all(|s| s.2.is_none()));
        // The goal of each row is the one stored with that transition (see `episode`).
        for (r, &(e, t, _)) in plain.sources.iter().enumerate() {
            let want = replay.episodes()[e].goals[t * 2];
            assert_eq!(plain.goals[r * 2], want);
        }
        let her = ctx.sample_replay(400);
        let relabelled = her.sources.iter().filter(|s| s.2.is_some()).count();
        assert!(
            relabelled > 250,
            "HER relabels about 80%: {relabelled} of 400"
        );
    });
}

#[test]
fn an_empty_set_of_environments_is_an_error_not_a_panic() {
    use dexlfd_imitation::{Envs, TrainConfig, TrainState};
    let mut none = Envs::Local(vec![]);
    let e = none.spec().unwrap_err();
    assert!(e.to_string().contains("no environments"), "{e}");
    let (a, spec) = agent(true);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let e = dexlfd_imitation::trainer::collect(&a, &mut none, &[1, 2], true, &mut rng).unwrap_err();
    assert!(e.to_string().contains("no environments"), "{e}");
    let mut s = TrainState::new(
        TrainConfig {
            cycles: 1,
            ..Default::default()
        },
        spec,
        vec![],
    )
    .unwrap();
    let e = s.run_epoch(&mut none, &mut |_, _| {}).unwrap_err();
    assert!(e.to_string().contains("no environments"), "{e}");
}
