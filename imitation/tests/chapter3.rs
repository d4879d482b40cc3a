//! Thesis chapter 3 on the training parts: GDP's and MEP's priorities follow their rank rules
//! (eq. 3.2/3.3 and MEP's temperature rule) on synthetic goal pairs, PL-CGS's policy levels and
//! acceptance on known distributions, resume keeps the mixture models, and every new option
//! still learns point-reach.

mod common;

use dexlfd_imitation::core::replay::{EpisodeData, HerSampler, ReplayBuffer};
use dexlfd_imitation::curricula::pl_cgs::{policy_levels, PlCgs, PlCgsConfig, PlCgsModel};
use dexlfd_imitation::curricula::GoalCurriculum;
use dexlfd_imitation::experiment::train::{start, Continue};
use dexlfd_imitation::experiment::Quiet;
use dexlfd_imitation::samplers::prioritised::{DensitySampler, GdpConfig, MepConfig};
use dexlfd_imitation::samplers::GoalSampler;
use dexlfd_imitation::trainer::run_dir::{
    load_checkpoint, read_metrics, save_checkpoint, RunConfig,
};
use dexlfd_imitation::*;
use dexlfd_sim::{make, EnvSpec};
use rand::{Rng, SeedableRng};

/// A 1-D episode whose achieved goals are `path` (T + 1 values), goal = the last one.
fn episode(path: &[f64]) -> EpisodeData {
    let t = path.len() - 1;
    EpisodeData {
        obs_dim: 1,
        goal_dim: 1,
        action_dim: 1,
        obs: path.to_vec(),
        achieved: path.to_vec(),
        goals: vec![path[t]; t],
        actions: vec![0.0; t],
        return_: 0.0,
        success: false,
    }
}

/// 60 episodes that stay near 0 and 3 that travel to 5: rare goal pairs and trajectories.
fn replay() -> ReplayBuffer {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
    let mut r = ReplayBuffer::new(1_000_000);
    for i in 0..63 {
        let far = i % 21 == 20;
        let path: Vec<f64> = (0..=8)
            .map(|t| {
                let base = if far { 5.0 * t as f64 / 8.0 } else { 0.0 };
                base + 0.05 * (rng.random::<f64>() - 0.5)
            })
            .collect();
        r.push(episode(&path));
    }
    r
}

fn reward(a: &[f64], g: &[f64]) -> f64 {
    -(((a[0] - g[0]).abs() >= 0.1) as u8 as f64)
}

/// The probabilities a density sampler gives must be its rank rule applied to its own
/// model's scores: rank 1 for the densest unit, N for the rarest; P(rank r) = r^e / sum.
fn check_rank_rule(s: &DensitySampler, r: &ReplayBuffer, exponent: f64) {
    let model = s.model().expect("fitted");
    let mut scored = Vec::new();
    for (ei, e) in r.episodes().iter().enumerate() {
        let v = model.score_samples(&s.points(e));
        for (j, &x) in v.iter().enumerate() {
            let step = if v.len() == 1 { 0 } else { j + 1 };
            scored.push(((ei, step), x));
        }
    }
    let n = scored.len();
    let total: f64 = (1..=n).map(|k| (k as f64).powf(exponent)).sum();
    let probs = s.probabilities();
    assert_eq!(probs.len(), n);
    for (unit, p) in &probs {
        let score = scored.iter().find(|u| u.0 == *unit).unwrap().1;
        // Rank of (1 - density): 1 + the number of units denser than this one.
        let rank = 1 + scored.iter().filter(|u| u.1 > score).count();
        let want = (rank as f64).powf(exponent) / total;
        assert!((p - want).abs() < 1e-12, "unit {unit:?}: {p} vs {want}");
    }
}

#[test]
fn gdp_draws_goal_pairs_by_the_rank_of_their_rarity() {
    let r = replay();
    let her = HerSampler { replay_k: 4 };
    let mut s = DensitySampler::gdp(&GdpConfig::default(), her);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    // Before the first fit: HER.
    assert!(s.probabilities().is_empty());
    s.end_epoch(&r, &mut rng);
    check_rank_rule(&s, &r, 1.0);
    // The 3 travelling episodes hold 3 / 63 of the pairs; drawn by rank they get far more.
    let far = |ei: usize| ei % 21 == 20;
    let share: f64 = s
        .probabilities()
        .iter()
        .filter(|(u, _)| far(u.0))
        .map(|(_, p)| p)
        .sum();
    assert!(share > 0.08, "rare pairs' share {share:.3}");
    // A relabelled row's goal is the drawn pair's achieved goal, after the transition.
    let b = s.sample_replay(&r, 4000, &reward, &mut rng);
    let relabelled: Vec<_> = b.sources.iter().filter(|s| s.2.is_some()).collect();
    let p = relabelled.len() as f64 / 4000.0;
    assert!((p - 0.8).abs() < 0.03, "relabelled share {p}");
    assert!(relabelled.iter().all(|(_, t, g)| g.unwrap() > *t));
    let far_rows = relabelled.iter().filter(|(e, _, _)| far(*e)).count() as f64;
    assert!(far_rows / relabelled.len() as f64 > 0.08);
    // Other buffers (demonstrations, the normaliser pass) are plain HER.
    let plain = s.sample(&r, 2000, &reward, &mut rng);
    let plain_far = plain.sources.iter().filter(|(e, _, _)| far(*e)).count() as f64 / 2000.0;
    assert!(plain_far < 0.08, "{plain_far}");
}

#[test]
fn mep_draws_trajectories_by_rank_with_the_temperature_rule() {
    let r = replay();
    let cfg = MepConfig::default();
    let mut s = DensitySampler::mep(&cfg, HerSampler { replay_k: 4 });
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    s.end_epoch(&r, &mut rng);
    check_rank_rule(&s, &r, 1.0 / (cfg.temperature + 0.01));
    // New episodes are ranked with the current model once a cycle.
    let mut r2 = r.clone();
    r2.push(episode(&[0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]));
    s.after_collect(&r2);
    check_rank_rule(&s, &r2, 1.0 / (cfg.temperature + 0.01));
    let rarest = s
        .probabilities()
        .iter()
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap()
        .0;
    assert_eq!(rarest.0, 63, "the new far trajectory is the rarest");
}

#[test]
fn policy_levels_follow_eq_3_4_under_the_stay_assumption() {
    // g_init = 0; the object moves to 1 at step 3 and to 2 at step 6 (T = 10).
    let e = episode(&[0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 2.0, 2.0, 2.0, 2.0, 2.0]);
    let reached = |a: &[f64], g: &[f64]| (a[0] - g[0]).abs() < 0.5;
    let c = policy_levels(&e, &reached);
    // t = 1, 2: not moved (C3 = 0); t = 3..5: 8 steps from step 3 on; t = 6..10: 5 steps.
    assert_eq!(c, vec![0.0, 0.0, 0.8, 0.8, 0.8, 0.5, 0.5, 0.5, 0.5, 0.5]);
}

fn point_spec() -> EnvSpec {
    make("point-reach", &serde_json::Value::Null)
        .unwrap()
        .spec()
        .clone()
}

/// Episodes from the origin that reach a point near `(0.3, 0.3)` a third of the way in and
/// stay: their positive pairs are `(start, that point)`.
fn feed(c: &mut PlCgs, spec: &EnvSpec, n: usize, rng: &mut impl Rng) {
    let t = spec.horizon;
    for _ in 0..n {
        let target = [
            0.3 + 0.04 * rng.random::<f64>(),
            0.3 + 0.04 * rng.random::<f64>(),
        ];
        let mut achieved = vec![0.0, 0.0];
        for k in 1..=t {
            let f = (3.0 * k as f64 / t as f64).min(1.0);
            achieved.extend([target[0] * f, target[1] * f]);
        }
        let e = EpisodeData {
            obs_dim: 2,
            goal_dim: 2,
            action_dim: 2,
            obs: achieved.clone(),
            goals: vec![0.0; 2 * t],
            actions: vec![0.0; 2 * t],
            achieved,
            return_: 0.0,
            success: false,
        };
        c.on_episode(&e);
    }
}

fn accept_rate(c: &mut PlCgs, centre: [f64; 2], rng: &mut impl Rng) -> f64 {
    let n = 400;
    let ok = (0..n)
        .filter(|_| {
            let g = [
                centre[0] + 0.02 * (rng.random::<f64>() - 0.5),
                centre[1] + 0.02 * (rng.random::<f64>() - 0.5),
            ];
            c.model_accepts(&[0.0, 0.0, g[0], g[1]])
        })
        .count();
    ok as f64 / n as f64
}

#[test]
fn pl_cgs_accepts_the_pairs_of_intermediate_difficulty() {
    let spec = point_spec();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
    for kind in [PlCgsModel::Gmm, PlCgsModel::Mlp] {
        let cfg = PlCgsConfig {
            disc_batches: 300,
            ..Default::default()
        };
        let mut c = PlCgs::new(cfg.clone(), kind, &spec, 40, 0);
        // Every pair passes until the buffer is half full and a model is fitted.
        feed(&mut c, &spec, cfg.buffer_episodes / 2 - 1, &mut rng);
        c.end_cycle(&mut rng);
        assert!(!c.ready());
        assert!(c.accept(&[0.0, 0.0], &[-0.7, 0.7], &mut rng));
        feed(&mut c, &spec, cfg.buffer_episodes, &mut rng);
        c.end_cycle(&mut rng);
        assert!(c.ready() && c.positives() > 0);
        let near = accept_rate(&mut c, [0.32, 0.32], &mut rng);
        let far = accept_rate(&mut c, [-0.6, 0.6], &mut rng);
        eprintln!("{kind:?}: accepted near the positives {near:.2}, far from them {far:.2}");
        assert!(near > 0.8, "{kind:?}: {near}");
        assert!(far < 0.05, "{kind:?}: {far}");
    }
    // A quarter of the episodes is not filtered.
    let mut c = PlCgs::new(PlCgsConfig::default(), PlCgsModel::Gmm, &spec, 40, 0);
    let filtered = (0..4000).filter(|_| c.filters(&mut rng)).count() as f64 / 4000.0;
    assert!((filtered - 0.75).abs() < 0.03, "{filtered}");
}

fn config(epochs: usize) -> TrainConfig {
    let mut c = common::point_reach_config(epochs);
    c.tables
        .update(
            "pl_cgs",
            |p: &mut dexlfd_imitation::curricula::pl_cgs::PlCgsConfig| p.buffer_episodes = 20,
        )
        .unwrap();
    c
}

use common::point_reach_envs as envs;

#[test]
fn resume_keeps_the_mixture_models() {
    let mut cfg = config(3);
    cfg.apply_spec("her+gdp+pl-cgs-gmm").unwrap();
    let mut e = envs();
    let mut s = TrainState::new(cfg, e.spec().unwrap(), vec![]).unwrap();
    s.run_epoch(&mut e, &mut |_, _| {}).unwrap();
    let dir = tempfile::tempdir().unwrap();
    save_checkpoint(dir.path(), &s).unwrap();
    let going_on = s.run_epoch(&mut e, &mut |_, _| {}).unwrap();
    let mut r = load_checkpoint(dir.path()).unwrap();
    assert_eq!(r.sampler.name(), "gdp");
    assert_eq!(r.curriculum.name(), "pl-cgs-gmm");
    assert!(!r.sampler.state()["model"].is_null());
    let resumed = r.run_epoch(&mut e, &mut |_, _| {}).unwrap();
    assert!(going_on.sampler_fit_points > 0 && going_on.curriculum_positives > 0);
    let strip = |m: &EpochMetrics| m.without_timings();
    assert_eq!(strip(&going_on), strip(&resumed));
}

/// Epochs a learning run may take (HER on this configuration reaches 0.9 in 10-20).
const LEARN_EPOCHS: usize = 25;

/// Trains `spec` on point-reach until test success 0.9 (at most [`LEARN_EPOCHS`]); the best.
fn learns(spec: &str) -> f64 {
    let mut cfg = config(LEARN_EPOCHS);
    cfg.apply_spec(spec).unwrap();
    let mut e = envs();
    let mut s = TrainState::new(cfg, e.spec().unwrap(), vec![]).unwrap();
    let mut best = 0.0f64;
    for _ in 0..LEARN_EPOCHS {
        let m = s.run_epoch(&mut e, &mut |_, _| {}).unwrap();
        best = best.max(m.test_success);
        if best >= 0.9 {
            eprintln!("{spec}: {best:.2} at epoch {}", m.epoch);
            break;
        }
    }
    best
}

/// A PSES run of HER and GDP (as its two variants) through the experiment layer; its rows,
/// and the variants' rows.
fn pses_run(dir: &std::path::Path) -> (Vec<EpochMetrics>, Vec<Vec<EpochMetrics>>) {
    let mut train = config(LEARN_EPOCHS);
    train.apply_spec("pses").unwrap();
    train.pses.variants = vec!["future".into(), "gdp".into()];
    let cfg = RunConfig {
        task: "point-reach".into(),
        task_config: String::new(),
        demos: None,
        workers: 0,
        label: None,
        train,
    };
    let out = start(dir, cfg, &Continue::default(), &mut Quiet).unwrap();
    assert_eq!(out.epochs_done, LEARN_EPOCHS);
    let rows = read_metrics(dir).unwrap();
    let v: Vec<_> = ["future", "gdp"]
        .iter()
        .map(|s| read_metrics(&dir.join("variants").join(s)).unwrap())
        .collect();
    (rows, v)
}

/// GDP (as a variant of a PSES run beside HER), MEP, PL-CGS with either model, and PSES's
/// output each reach 0.9 test success on point-reach; PSES's rows are its selected variant's.
#[test]
fn every_new_option_learns_point_reach() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("pses");
    let ((rows, v), others) = std::thread::scope(|scope| {
        let pses = scope.spawn(|| pses_run(&dir));
        let rest =
            scope.spawn(|| ["her+mep", "her+pl-cgs-gmm", "her+pl-cgs-mlp"].map(|s| (s, learns(s))));
        (pses.join().unwrap(), rest.join().unwrap())
    });
    let gdp = v[1].iter().map(|r| r.test_success).fold(0.0, f64::max);
    eprintln!("her+gdp: best {gdp:.2}");
    assert!(gdp >= 0.9, "her+gdp: test success only reached {gdp}");
    for (name, best) in others {
        assert!(best >= 0.9, "{name}: test success only reached {best}");
    }
    for (e, row) in rows.iter().enumerate() {
        assert_eq!(row.test_success, v[row.pses_selected][e].test_success);
        assert_eq!(row.env_steps, v[0][e].env_steps + v[1][e].env_steps);
        assert!(row.pses_selected < 2 && row.pses_best < 2);
    }
    let best = rows.iter().map(|r| r.test_success).fold(0.0, f64::max);
    eprintln!(
        "pses: best {best:.2}, optimality {:.2}",
        rows.last().unwrap().pses_optimality
    );
    assert!(best >= 0.9, "PSES output only reached {best}");
    // Finished: a second call trains nothing and gives the same rows.
    let again =
        dexlfd_imitation::experiment::train::train(&dir, &Continue::default(), &mut Quiet).unwrap();
    assert_eq!(again.trained_now, 0);
    assert_eq!(read_metrics(&dir).unwrap(), rows);
}

#[test]
fn specs_labels_and_settings_are_checked() {
    let mut c = TrainConfig::default();
    c.apply_spec("her+mep+pl-cgs-mlp").unwrap();
    assert_eq!(
        (c.goal_sampler.as_str(), c.curriculum.as_str()),
        ("mep", "pl-cgs-mlp")
    );
    assert_eq!(c.label(), "her+mep+pl-cgs-mlp");
    assert!(c.validate().is_ok());
    c.apply_spec("gail").unwrap();
    assert_eq!(c.label(), "goal-gail+mep+pl-cgs-mlp");
    assert!(c.apply_spec("her+per").unwrap_err().contains("'per'"));
    c.apply_spec("pses").unwrap();
    assert_eq!(c.label(), "pses");
    c.pses.variants = vec!["her".into(), "gdp".into()];
    assert!(c.validate().is_ok(), "her stands for the future sampler");
    c.pses.variants = vec!["per".into()];
    assert!(c.validate().unwrap_err().contains("'per'"));
    c.pses.variants = vec!["gdp".into()];
    c.pses.window = 0;
    assert!(c.validate().is_err());
}
