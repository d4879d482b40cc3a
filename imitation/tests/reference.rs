//! Numerics against an independent reference: three DDPG updates (critic then actor, Adam) on
//! fixed weights and fixed batches equal the same updates computed with numpy in float64 by
//! `python/tests/ddpg_reference.py` (hand-written backpropagation), within 1e-5.

use std::path::PathBuf;

use dexlfd_imitation::agent::{init_params, Agent, DdpgParams};
use dexlfd_imitation::ddpg_her;
use dexlfd_imitation::engine::{EngineKind, Role};
use dexlfd_imitation::nets::LayerParams;
use dexlfd_imitation::replay::Batch;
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
fn three_ddpg_updates_equal_an_independent_numpy_computation_on_the_fused_engine() {
    three_updates_against_numpy(EngineKind::Fused);
}

#[test]
fn three_ddpg_updates_equal_an_independent_numpy_computation_on_the_burn_engine() {
    three_updates_against_numpy(EngineKind::Burn);
}

fn three_updates_against_numpy(engine: EngineKind) {
    let spec = make("point-push", &serde_json::Value::Null)
        .unwrap()
        .spec()
        .clone();
    let (od, gd, ad) = (spec.observation_dim, spec.goal_dim, spec.action_dim);
    let params = DdpgParams {
        hidden: vec![16, 16],
        engine,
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
    let input = json!({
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
    let initial = agent.layers(Role::Actor);
    let stats: Vec<ddpg_her::UpdateStats> = batches
        .iter()
        .map(|b| ddpg_her::update(&mut agent, b))
        .collect();

    let dir = tempfile::tempdir().unwrap();
    let (inp, out) = (dir.path().join("in.json"), dir.path().join("out.json"));
    std::fs::write(&inp, serde_json::to_vec(&input).unwrap()).unwrap();
    let script =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../python/tests/ddpg_reference.py");
    let st = std::process::Command::new(python())
        .arg(&script)
        .arg(&inp)
        .arg(&out)
        .status()
        .unwrap();
    assert!(st.success(), "the numpy reference failed");
    let reference: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();

    for (i, (s, r)) in stats
        .iter()
        .zip(reference["losses"].as_array().unwrap())
        .enumerate()
    {
        for (name, ours) in [
            ("critic_loss", s.critic_loss),
            ("actor_loss", s.actor_loss),
            ("mean_q", s.mean_q),
        ] {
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
        "{engine:?}: after 3 updates: max |actor - numpy| = {da:.2e}, max |critic - numpy| = {dc:.2e}"
    );
    assert!(da <= 1e-5, "actor parameters differ from numpy by {da}");
    assert!(dc <= 1e-5, "critic parameters differ from numpy by {dc}");
    // The updates moved the parameters (so the comparison is not of two untouched copies).
    let moved = max_diff(&agent.layers(Role::Actor), &layers_json(&initial));
    assert!(moved > 1e-4, "the actor did not move ({moved})");
}
