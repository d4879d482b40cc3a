//! Numerics against an independent reference, for every loss the fused engine trains:
//! - three DDPG updates (critic then actor, Adam) on fixed weights and fixed batches, and three
//!   DDPGfD updates (the actor's behaviour-cloning term with the Q-filter), equal the same
//!   updates computed with numpy in float64 by `python/tests/ddpg_reference.py` (hand-written
//!   backpropagation), within 1e-5;
//! - the binary classifier's loss, gradient and Adam steps, as Goal-GAIL's discriminator (with
//!   the gradient penalty) and as PL-CGS's pair classifier (without), equal numpy's float64
//!   loss, its central finite-difference gradient and the same Adam steps
//!   (`python/tests/classifier_reference.py`).

use std::path::PathBuf;

use dexlfd_imitation::agent::engine::Role;
use dexlfd_imitation::agent::{init_params, Agent, DdpgParams};
use dexlfd_imitation::core::replay::Batch;
use dexlfd_imitation::nn::classifier::Classifier;
use dexlfd_imitation::nn::nets::LayerParams;
use dexlfd_imitation::{methods::ddpg_her, methods::ddpgfd};
use dexlfd_sim::make;
use rand::{Rng, SeedableRng};
use serde_json::json;

fn python() -> PathBuf {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let py = root.join(".venv/bin/python");
    assert!(
        py.exists(),
        "{} is missing: run `make setup` (make test does)",
        py.display()
    );
    py
}

fn random_batch(rng: &mut impl Rng, n: usize, od: usize, gd: usize, ad: usize) -> Batch {
    let mut v = |k: usize, s: f64| {
        (0..k)
            .map(|_| rng.random_range(-s..s))
            .collect::<Vec<f64>>()
    };
    let obs = v(n * od, 1.5);
    let next_obs = v(n * od, 1.5);
    let goals = v(n * gd, 1.0);
    let actions = v(n * ad, 1.0);
    let rewards = v(n, 1.0)
        .into_iter()
        .map(|x| if x > 0.3 { 0.0 } else { -1.0 })
        .collect();
    Batch {
        n,
        obs_dim: od,
        goal_dim: gd,
        action_dim: ad,
        obs,
        next_obs,
        goals,
        actions,
        next_achieved: vec![0.0; n * gd],
        rewards,
        sources: vec![(0, 0, None); n],
    }
}

fn layers_json(p: &[LayerParams]) -> serde_json::Value {
    json!(p
        .iter()
        .map(|l| json!({"d_in": l.d_in, "d_out": l.d_out, "weight": l.weight, "bias": l.bias}))
        .collect::<Vec<_>>())
}

fn max_diff(ours: &[LayerParams], theirs: &serde_json::Value) -> f64 {
    let mut m: f64 = 0.0;
    for (l, t) in ours.iter().zip(theirs.as_array().unwrap()) {
        let w: Vec<f64> = serde_json::from_value(t["weight"].clone()).unwrap();
        let b: Vec<f64> = serde_json::from_value(t["bias"].clone()).unwrap();
        assert_eq!(w.len(), l.weight.len());
        assert_eq!(b.len(), l.bias.len());
        for (x, y) in l.weight.iter().zip(&w).chain(l.bias.iter().zip(&b)) {
            m = m.max((*x as f64 - y).abs());
        }
    }
    m
}

#[test]
fn three_ddpg_updates_equal_an_independent_numpy_computation() {
    three_updates_against_numpy(None);
}

#[test]
fn three_ddpgfd_updates_with_the_q_filter_equal_an_independent_numpy_computation() {
    three_updates_against_numpy(Some(ddpgfd::Config {
        expert_ratio: 0.25,
        lambda1: 0.5,
        lambda2: Some(0.05),
        q_filter: true,
    }));
}

/// Rows of each batch that are demo rows (DDPGfD): the last 16 of 64.
const DEMO_ROWS: usize = 16;

fn run_script(script: &str, input: &serde_json::Value) -> serde_json::Value {
    let dir = tempfile::tempdir().unwrap();
    let (inp, out) = (dir.path().join("in.json"), dir.path().join("out.json"));
    std::fs::write(&inp, serde_json::to_vec(input).unwrap()).unwrap();
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../python/tests")
        .join(script);
    let st = std::process::Command::new(python())
        .arg(&script)
        .arg(&inp)
        .arg(&out)
        .status()
        .unwrap();
    assert!(
        st.success(),
        "the numpy reference {} failed",
        script.display()
    );
    serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap()
}

fn three_updates_against_numpy(bc: Option<ddpgfd::Config>) {
    let spec = make("point-push", &serde_json::Value::Null)
        .unwrap()
        .spec()
        .clone();
    let (od, gd, ad) = (spec.observation_dim, spec.goal_dim, spec.action_dim);
    let params = DdpgParams {
        hidden: vec![16, 16],
        ..Default::default()
    };
    let mut agent = Agent::new(&spec, params, 11);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    // Targets differ from the online networks (as they do after a few cycles).
    let sizes = |i: usize, o: usize| vec![i, 16, 16, o];
    agent.set_layers(
        Role::ActorTarget,
        &init_params(&sizes(od + gd, ad), &mut rng),
    );
    agent.set_layers(
        Role::CriticTarget,
        &init_params(&sizes(od + gd + ad, 1), &mut rng),
    );
    // Normaliser statistics that are not the identity.
    let stats = random_batch(&mut rng, 200, od, gd, ad);
    let shifted: Vec<f64> = stats
        .obs
        .iter()
        .enumerate()
        .map(|(i, x)| 2.0 * x + (i % od) as f64 * 0.3)
        .collect();
    agent.o_norm.update(&shifted);
    agent.g_norm.update(&stats.goals);
    let batches: Vec<Batch> = (0..3)
        .map(|_| random_batch(&mut rng, 64, od, gd, ad))
        .collect();

    let (lo, hi) = agent.clip_range();
    let mut input = json!({
        "actor": layers_json(&agent.layers(Role::Actor)),
        "critic": layers_json(&agent.layers(Role::Critic)),
        "actor_target": layers_json(&agent.layers(Role::ActorTarget)),
        "critic_target": layers_json(&agent.layers(Role::CriticTarget)),
        "o_mean": agent.o_norm.mean(), "o_std": agent.o_norm.std(),
        "g_mean": agent.g_norm.mean(), "g_std": agent.g_norm.std(),
        "clip_obs": agent.params.clip_obs, "norm_clip": agent.params.norm_clip,
        "max_u": agent.max_u, "gamma": agent.gamma, "clip_lo": lo, "clip_hi": hi,
        "action_l2": agent.params.action_l2,
        "actor_lr": agent.params.actor_lr, "critic_lr": agent.params.critic_lr,
        "batches": batches.iter().map(|b| json!({
            "n": b.n, "obs": b.obs, "next_obs": b.next_obs, "goals": b.goals,
            "actions": b.actions, "rewards": b.rewards,
        })).collect::<Vec<_>>(),
    });
    if let Some(c) = &bc {
        input["bc"] = json!({
            "first": 64 - DEMO_ROWS, "rl_weight": c.lambda1, "weight": c.lambda2.unwrap(),
            "q_filter": c.q_filter,
        });
    }
    let initial = agent.layers(Role::Actor);
    let stats: Vec<dexlfd_imitation::agent::steps::UpdateStats> = batches
        .iter()
        .map(|b| match &bc {
            None => ddpg_her::update(&mut agent, b),
            Some(c) => {
                let (agent_rows, demo_rows) = split(b, b.n - DEMO_ROWS);
                ddpgfd::update(&mut agent, c, agent_rows, demo_rows)
            }
        })
        .collect();
    let reference = run_script("ddpg_reference.py", &input);

    for (i, (s, r)) in stats
        .iter()
        .zip(reference["losses"].as_array().unwrap())
        .enumerate()
    {
        let mut checks = vec![
            ("critic_loss", s.critic_loss),
            ("actor_loss", s.actor_loss),
            ("mean_q", s.mean_q),
        ];
        if bc.is_some() {
            checks.extend([("bc_loss", s.bc_loss), ("q_filter_pass", s.q_filter_pass)]);
            // The filter kept some demo rows and dropped others (so both branches count).
            assert!(
                s.q_filter_pass > 0.0 && s.q_filter_pass < 1.0,
                "update {i}: Q-filter pass {}",
                s.q_filter_pass
            );
        }
        for (name, ours) in checks {
            let theirs = r[name].as_f64().unwrap();
            assert!(
                (ours - theirs).abs() <= 1e-5 * theirs.abs().max(1.0),
                "update {i}: {name} {ours} vs numpy {theirs}"
            );
        }
    }
    let da = max_diff(&agent.layers(Role::Actor), &reference["actor"]);
    let dc = max_diff(&agent.layers(Role::Critic), &reference["critic"]);
    eprintln!(
        "{}: after 3 updates: max |actor - numpy| = {da:.2e}, max |critic - numpy| = {dc:.2e}",
        if bc.is_some() { "DDPGfD" } else { "DDPG" }
    );
    assert!(da <= 1e-5, "actor parameters differ from numpy by {da}");
    assert!(dc <= 1e-5, "critic parameters differ from numpy by {dc}");
    // The updates moved the parameters (so the comparison is not of two untouched copies).
    let moved = max_diff(&agent.layers(Role::Actor), &layers_json(&initial));
    assert!(moved > 1e-4, "the actor did not move ({moved})");
}

/// Rows `..at` and `at..` of a batch.
fn split(b: &Batch, at: usize) -> (Batch, Batch) {
    let rows = |lo: usize, hi: usize| {
        let cut = |v: &[f64], d: usize| v[lo * d..hi * d].to_vec();
        Batch {
            n: hi - lo,
            obs_dim: b.obs_dim,
            goal_dim: b.goal_dim,
            action_dim: b.action_dim,
            obs: cut(&b.obs, b.obs_dim),
            next_obs: cut(&b.next_obs, b.obs_dim),
            goals: cut(&b.goals, b.goal_dim),
            actions: cut(&b.actions, b.action_dim),
            next_achieved: cut(&b.next_achieved, b.goal_dim),
            rewards: cut(&b.rewards, 1),
            sources: b.sources[lo..hi].to_vec(),
        }
    };
    (rows(0, at), rows(at, b.n))
}

#[test]
fn the_discriminator_with_its_gradient_penalty_equals_numpy() {
    classifier_against_numpy(10.0);
}

#[test]
fn the_pl_cgs_pair_classifier_equals_numpy() {
    classifier_against_numpy(0.0);
}

/// Three steps of a 5 -> 8 -> 8 -> 1 classifier on 12 positive and 12 negative rows.
fn classifier_against_numpy(lambda: f64) {
    let (d, rows, lr) = (5, 12, 1e-3);
    let sizes = vec![d, 8, 8, 1];
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(21);
    let layers = init_params(&sizes, &mut rng);
    let mut c = Classifier::new(&layers, lr);
    let mut steps = Vec::new();
    let mut ours = Vec::new();
    for _ in 0..3 {
        let mut draw = |shift: f32| {
            (0..rows * d)
                .map(|_| rng.random_range(-1.0f32..1.0) + shift)
                .collect::<Vec<f32>>()
        };
        let (pos, neg) = (draw(0.4), draw(-0.4));
        let u: Vec<f32> = (0..rows).map(|_| rng.random::<f32>()).collect();
        let penalty = (lambda > 0.0).then_some((lambda, u.as_slice()));
        let s = c.loss_and_gradient(&pos, &neg, penalty);
        ours.push((s, c.gradient().to_vec()));
        c.step(&pos, &neg, penalty);
        steps.push(json!({"pos": pos, "neg": neg, "u": if lambda > 0.0 { u } else { vec![] }}));
    }
    let reference = run_script(
        "classifier_reference.py",
        &json!({"sizes": sizes, "lr": lr, "lambda": lambda, "layers": layers_json(&layers), "steps": steps}),
    );
    for (i, ((s, grad), r)) in ours
        .iter()
        .zip(reference["steps"].as_array().unwrap())
        .enumerate()
    {
        for (name, v) in [
            ("loss", s.loss),
            ("penalty", s.penalty),
            ("pos_acc", s.pos_acc),
            ("neg_acc", s.neg_acc),
        ] {
            let theirs = r[name].as_f64().unwrap();
            assert!(
                (v - theirs).abs() <= 1e-5 * theirs.abs().max(1.0),
                "step {i}: {name} {v} vs numpy {theirs}"
            );
        }
        let theirs: Vec<f64> = serde_json::from_value(r["grad"].clone()).unwrap();
        let scale = theirs.iter().fold(0.0f64, |m, g| m.max(g.abs()));
        let worst = grad
            .iter()
            .zip(&theirs)
            .fold(0.0f64, |m, (a, b)| m.max((*a as f64 - b).abs()));
        eprintln!("lambda {lambda}, step {i}: max |gradient - numpy| = {worst:.2e} (largest component {scale:.2e})");
        assert!(
            scale > 1e-3,
            "step {i}: the gradient is nearly zero ({scale})"
        );
        assert!(
            worst <= 1e-4 * scale.max(1.0),
            "step {i}: the gradient differs from numpy's finite differences by {worst}"
        );
        if lambda > 0.0 {
            assert!(s.penalty > 1e-3, "step {i}: the penalty is {}", s.penalty);
        }
    }
    let theirs: Vec<f64> = serde_json::from_value(reference["params"].clone()).unwrap();
    let flat: Vec<f32> = c
        .params()
        .iter()
        .flat_map(|l| l.weight.iter().chain(&l.bias).copied())
        .collect();
    let worst = flat
        .iter()
        .zip(&theirs)
        .fold(0.0f64, |m, (a, b)| m.max((*a as f64 - b).abs()));
    assert_eq!(flat.len(), theirs.len());
    assert!(
        worst <= 1e-5,
        "parameters after 3 steps differ from numpy by {worst}"
    );
}
