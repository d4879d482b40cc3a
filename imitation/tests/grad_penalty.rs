//! The discriminator's gradient penalty (Goal-GAIL reference code, after WGAN-GP): the input
//! gradient of a ReLU MLP written as a product of weights and masks, checked against finite
//! differences of the network; the penalty's weight gradient (burn's autodiff through that
//! product) checked against finite differences of the penalty; the fused engine's hand-written
//! penalty gradient checked against burn's; and what the penalty does to a trained
//! discriminator's slope, on both engines.

use dexlfd_imitation::engine::EngineKind;
use dexlfd_imitation::fused::{self, Cache, Net};
use dexlfd_imitation::goal_gail::{self, burn_penalty, Discriminator};
use dexlfd_imitation::nets::{device, tensor2, values, Mlp};
use rand::{Rng, SeedableRng};

fn random_net(sizes: &[usize], seed: u64) -> Mlp {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let params = dexlfd_imitation::agent::init_params(sizes, &mut rng);
    Mlp::from_params(&params, &device())
}

fn random_rows(rows: usize, cols: usize, seed: u64) -> Vec<f32> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..rows * cols)
        .map(|_| rng.random_range(-1.0..1.0))
        .collect()
}

fn forward(net: &Mlp, x: &[f32], rows: usize, cols: usize) -> Vec<f32> {
    values(
        net.forward(tensor2(x.to_vec(), rows, cols, &device()))
            .detach(),
    )
}

#[test]
fn input_gradient_matches_finite_differences_of_the_network() {
    let (rows, d_in) = (6, 5);
    let net = random_net(&[d_in, 16, 16, 1], 3);
    let x = random_rows(rows, d_in, 4);
    let g = values(
        net.input_gradient(tensor2(x.clone(), rows, d_in, &device()))
            .detach(),
    );
    let h = 1e-3f32;
    let mut worst = 0.0f32;
    for r in 0..rows {
        for k in 0..d_in {
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[r * d_in + k] += h;
            xm[r * d_in + k] -= h;
            let fd =
                (forward(&net, &xp, rows, d_in)[r] - forward(&net, &xm, rows, d_in)[r]) / (2.0 * h);
            let err = (fd - g[r * d_in + k]).abs() / (1e-2 + fd.abs());
            worst = worst.max(err);
        }
    }
    assert!(worst < 1e-2, "worst relative error {worst}");
    assert!(
        g.iter().any(|v| v.abs() > 1e-3),
        "a gradient that is all zero checks nothing: {g:?}"
    );
}

/// `mean (||grad_x D|| - 1)^2` of `net` on these rows, without autodiff.
fn penalty_value(net: &Mlp, xe: &[f32], xa: &[f32], u: &[f32], d_in: usize) -> f64 {
    let rows = u.len();
    let t = |v: &[f32]| tensor2(v.to_vec(), rows, d_in, &device());
    let p = burn_penalty(net, &t(xe), &t(xa), tensor2(u.to_vec(), rows, 1, &device()));
    values(p.detach().reshape([1, 1]))[0] as f64
}

/// burn's weight gradient of the penalty, one vector per layer's weight.
fn burn_penalty_grads(net: &Mlp, xe: &[f32], xa: &[f32], u: &[f32], d_in: usize) -> Vec<Vec<f32>> {
    let rows = u.len();
    let t = |v: &[f32]| tensor2(v.to_vec(), rows, d_in, &device());
    let p = burn_penalty(net, &t(xe), &t(xa), tensor2(u.to_vec(), rows, 1, &device()));
    let grads = p.backward();
    net.layers
        .iter()
        .map(|l| {
            let g = l.weight.val().grad(&grads).expect("weights get a gradient");
            g.into_data().try_to_vec::<f32>().unwrap()
        })
        .collect()
}

fn interpolation_weights(rows: usize) -> Vec<f32> {
    random_rows(rows, 1, 3)
        .iter()
        .map(|v| 0.5 * (v + 1.0))
        .collect()
}

#[test]
fn the_penalty_weight_gradient_matches_finite_differences() {
    let (rows, d_in) = (8, 4);
    let net = random_net(&[d_in, 12, 12, 1], 11);
    let (xe, xa) = (random_rows(rows, d_in, 1), random_rows(rows, d_in, 2));
    let u = interpolation_weights(rows);
    let analytic = burn_penalty_grads(&net, &xe, &xa, &u, d_in);
    let base = net.params();
    let h = 1e-3f32;
    let mut checked = 0;
    for (li, layer) in base.iter().enumerate() {
        for wi in (0..layer.weight.len()).step_by(7) {
            let at = |delta: f32| {
                let mut p = base.clone();
                p[li].weight[wi] += delta;
                penalty_value(&Mlp::from_params(&p, &device()), &xe, &xa, &u, d_in)
            };
            let fd = (at(h) - at(-h)) / (2.0 * h as f64);
            let a = analytic[li][wi] as f64;
            assert!(
                (fd - a).abs() < 2e-2 * (1e-2 + fd.abs()),
                "layer {li} weight {wi}: autodiff {a}, finite differences {fd}"
            );
            checked += 1;
        }
    }
    assert!(checked > 10);
    assert!(
        analytic.iter().flatten().any(|g| g.abs() > 1e-3),
        "the penalty must depend on the weights"
    );
}

#[test]
fn the_fused_penalty_and_its_gradient_equal_burns() {
    // Depths 1-4: the chain's top (w_L masked), middle and bottom layers all take part.
    for (k, sizes) in [
        vec![5, 1],
        vec![5, 16, 1],
        vec![5, 16, 16, 1],
        vec![5, 16, 8, 16, 1],
    ]
    .into_iter()
    .enumerate()
    {
        let (rows, d_in) = (32, sizes[0]);
        let net = random_net(&sizes, 20 + k as u64);
        let (xe, xa) = (random_rows(rows, d_in, 1), random_rows(rows, d_in, 2));
        let u = interpolation_weights(rows);
        let lambda = 10.0;
        let want = lambda * penalty_value(&net, &xe, &xa, &u, d_in);
        let want_grads = burn_penalty_grads(&net, &xe, &xa, &u, d_in);

        let fnet = Net::from_layers(&net.params());
        let x_hat: Vec<f32> = (0..rows * d_in)
            .map(|i| xe[i] * u[i / d_in] + xa[i] * (1.0 - u[i / d_in]))
            .collect();
        let mut cache = Cache::default();
        fnet.forward(&x_hat, rows, &mut cache);
        let mut grads = vec![0.0f32; fnet.params.len()];
        let got = fused::add_gradient_penalty(&fnet, &cache, lambda, &mut grads, &mut Vec::new());
        assert!(
            (got - want).abs() <= 1e-5 * want.abs().max(1.0),
            "{sizes:?}: fused penalty {got}, burn {want}"
        );
        let got_grads = fnet.with_params(grads).layers();
        let mut worst = 0.0f32;
        for (g, w) in got_grads.iter().zip(&want_grads) {
            for (a, b) in g.weight.iter().zip(w) {
                worst =
                    worst.max((a - lambda as f32 * b).abs() / (1e-3 + (lambda as f32 * b).abs()));
            }
            assert!(
                g.bias.iter().all(|&b| b == 0.0),
                "biases get no penalty gradient"
            );
        }
        assert!(
            worst < 1e-4,
            "{sizes:?}: worst relative weight-gradient difference {worst}"
        );
    }
}

/// Mean input-gradient norm of `d` on random interpolates of the two sets of rows.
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
    let net = Mlp::from_params(&d.params(), &device());
    let g = values(
        net.input_gradient(tensor2(x, rows, d_in, &device()))
            .detach(),
    );
    g.chunks(d_in)
        .map(|r| r.iter().map(|v| (v * v) as f64).sum::<f64>().sqrt())
        .sum::<f64>()
        / rows as f64
}

#[test]
fn the_penalty_holds_the_discriminator_slope_near_one_on_the_fused_engine() {
    penalty_holds_the_slope(EngineKind::Fused);
}

#[test]
fn the_penalty_holds_the_discriminator_slope_near_one_on_the_burn_engine() {
    penalty_holds_the_slope(EngineKind::Burn);
}

fn penalty_holds_the_slope(engine: EngineKind) {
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
        let mut b = dexlfd_imitation::replay::Batch {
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
        let mut d = Discriminator::with_engine(d_in, &cfg, 5, engine);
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
        "{engine:?}: slope without penalty {free:.2} ({s_free:?}), with lambda 10 {held:.2} ({s_held:?})"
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
