//! What the discriminator's gradient penalty (Goal-GAIL reference code, after WGAN-GP) does: a
//! trained discriminator's slope between two well-separated clouds stays near 1 with lambda 10
//! and grows without it. (The penalty's value and weight gradient are checked against NumPy's
//! finite differences in `tests/reference.rs`.)

use dexlfd_imitation::methods::goal_gail::{self, Discriminator};
use rand::{Rng, SeedableRng};

fn mean_slope(d: &Discriminator, xe: &[f32], xa: &[f32], rows: usize, d_in: usize) -> f64 {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let x: Vec<f32> = (0..rows)
        .flat_map(|r| {
            let u: f32 = rng.random();
            (0..d_in)
                .map(|k| u * xe[r * d_in + k] + (1.0 - u) * xa[r * d_in + k])
                .collect::<Vec<_>>()
        })
        .collect();
    // ||grad_x D|| per row by central differences of the logits.
    let h = 1e-3f32;
    let mut norms = 0.0f64;
    for r in 0..rows {
        let row = &x[r * d_in..(r + 1) * d_in];
        let mut sq = 0.0f64;
        for k in 0..d_in {
            let (mut up, mut down) = (row.to_vec(), row.to_vec());
            up[k] += h;
            down[k] -= h;
            let g = (d.logits_of(&up)[0] - d.logits_of(&down)[0]) as f64 / (2.0 * h as f64);
            sq += g * g;
        }
        norms += sq.sqrt();
    }
    norms / rows as f64
}

#[test]
fn the_penalty_holds_the_discriminator_slope_near_one() {
    // Two well-separated clouds: without the penalty the discriminator grows as steep as it
    // likes; with lambda = 10 its slope between them stays near 1.
    use dexlfd_imitation::agent::{Agent, DdpgParams};
    let env = dexlfd_sim::make("point-reach", &serde_json::Value::Null).unwrap();
    let a = Agent::new(
        env.spec(),
        DdpgParams {
            hidden: vec![16],
            ..Default::default()
        },
        1,
    );
    let d_in = a.obs_dim + a.goal_dim + a.action_dim;
    let rows = 64;
    let batch = |sign: f64, seed: u64| {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut b = dexlfd_imitation::core::replay::Batch {
            n: rows,
            obs_dim: a.obs_dim,
            goal_dim: a.goal_dim,
            action_dim: a.action_dim,
            ..Default::default()
        };
        for _ in 0..rows {
            b.obs
                .extend((0..a.obs_dim).map(|_| rng.random_range(-0.1..0.1)));
            b.goals
                .extend((0..a.goal_dim).map(|_| rng.random_range(-0.1..0.1)));
            b.actions.push(sign * 0.8);
            b.actions.push(rng.random_range(-0.1..0.1));
            b.rewards.push(0.0);
        }
        b.next_obs = b.obs.clone();
        b
    };
    let (e, p) = (batch(1.0, 1), batch(-1.0, 2));
    let slope = |lambda: f64| {
        let cfg = goal_gail::Config {
            disc_hidden: vec![32, 32],
            grad_penalty: lambda,
            ..Default::default()
        };
        let mut d = Discriminator::new(d_in, &cfg, 5);
        let mut last = Default::default();
        for _ in 0..300 {
            last = d.train_step(&a, &e, &p);
        }
        let (xe, xp) = (d.input_rows(&a, &e), d.input_rows(&a, &p));
        (mean_slope(&d, &xe, &xp, rows, d_in), last)
    };
    let (free, s_free) = slope(0.0);
    let (held, s_held) = slope(10.0);
    eprintln!(
        "slope without penalty {free:.2} ({s_free:?}), with lambda 10 {held:.2} ({s_held:?})"
    );
    assert!(s_free.penalty == 0.0 && s_held.penalty > 0.0);
    assert!(
        (held - 1.0).abs() < 0.5,
        "with the penalty the slope between the clouds is {held:.2}, not near 1"
    );
    assert!(
        free > 2.0 * held,
        "without the penalty the slope ({free:.2}) should grow well past the held one ({held:.2})"
    );
    assert!(
        s_held.expert_acc > 0.9 && s_held.agent_acc > 0.9,
        "{s_held:?}"
    );
}
