//! The fused engine computes what the burn engine (the reference) computes: every method's
//! update, fed the same batches for 300 updates from the same initial weights, leaves both
//! engines' networks equal to float tolerance, with the same losses along the way (see the
//! test's docs for what the tolerance is).
//!
//! The batches are the point-push study's shapes (3 x 64 networks, batch 256, discriminator
//! batches of 512 with the gradient penalty), HER-relabelled from teleop-like demos, drawn
//! with one seeded generator per update so that both engines see identical rows.

mod common;

use std::collections::VecDeque;

use dexlfd_imitation::agent::{Agent, DdpgParams};
use dexlfd_imitation::ddpg_her::{self, UpdateStats};
use dexlfd_imitation::engine::{EngineKind, Role};
use dexlfd_imitation::goal_gail::{self, Discriminator};
use dexlfd_imitation::kernel::{self, Also, Product};
use dexlfd_imitation::nets::LayerParams;
use dexlfd_imitation::replay::{Batch, EpisodeData, HerSampler};
use dexlfd_imitation::{ddpgfd, expert};
use rand::SeedableRng;

const UPDATES: usize = 300;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Which {
    Her,
    Ddpgfd,
    GoalGail,
}

/// Everything one engine's run produced.
struct Run {
    stats: Vec<UpdateStats>,
    disc_losses: Vec<f64>,
    agent: Agent,
    disc: Discriminator,
}

/// The point-push study's task's spec.
fn spec() -> dexlfd_sim::EnvSpec {
    let task = serde_json::to_value(common::study_task()).unwrap();
    dexlfd_sim::make("point-push", &task)
        .unwrap()
        .spec()
        .clone()
}

fn run(which: Which, engine: EngineKind, perturb: bool, demos: &VecDeque<EpisodeData>) -> Run {
    let spec = spec();
    let reward = |a: &[f64], g: &[f64]| spec.compute_reward(a, g);
    let params = DdpgParams {
        hidden: vec![64, 64, 64],
        batch_size: 256,
        engine,
        ..Default::default()
    };
    let mut agent = Agent::new(&spec, params, 7);
    for e in demos {
        agent.o_norm.update(&e.obs);
        agent.g_norm.update(&e.goals);
    }
    let gail = goal_gail::Config {
        disc_hidden: vec![64, 64, 64],
        gail_weight: 0.3,
        expert_ratio: 0.5,
        ..Default::default()
    };
    let d_in = agent.obs_dim + agent.goal_dim + agent.action_dim;
    let mut disc = Discriminator::with_engine(d_in, &gail, 7, engine);
    if perturb {
        // Every initial weight scaled by 1 + 1e-6: a difference of float rounding's size.
        let scaled = |mut p: Vec<LayerParams>| {
            for l in &mut p {
                for w in l.weight.iter_mut().chain(l.bias.iter_mut()) {
                    *w *= 1.0 + 1e-6;
                }
            }
            p
        };
        for role in [
            Role::Actor,
            Role::Critic,
            Role::ActorTarget,
            Role::CriticTarget,
        ] {
            let p = scaled(agent.layers(role));
            agent.set_layers(role, &p);
        }
        disc.set_params(&scaled(disc.params()));
    }
    let fd = ddpgfd::Config {
        expert_ratio: 0.5,
        ..Default::default()
    };
    let her = HerSampler { replay_k: 4 };
    let mut stats = Vec::new();
    let mut disc_losses = Vec::new();
    for u in 0..UPDATES {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(u as u64);
        let mut sample = |n: usize| -> Batch { her.sample(demos, n, &reward, &mut rng) };
        let s = match which {
            Which::Her => ddpg_her::update(&mut agent, &sample(256)),
            Which::Ddpgfd => {
                let (a, d) = (sample(128), sample(128));
                ddpgfd::update(&mut agent, &fd, a, d)
            }
            Which::GoalGail => {
                let (a, e) = (sample(128), sample(128));
                let s = goal_gail::update(&mut agent, &gail, &disc, a, e);
                if u % 10 == 9 {
                    let (e, a) = (sample(256), sample(256));
                    disc_losses.push(disc.train_step(&agent, &e, &a).loss);
                }
                s
            }
        };
        stats.push(s);
        if u % 40 == 39 {
            agent.update_targets();
        }
    }
    Run {
        stats,
        disc_losses,
        agent,
        disc,
    }
}

/// The largest difference between two sets of layers, relative to the largest parameter.
fn max_rel_diff(a: &[LayerParams], b: &[LayerParams]) -> f64 {
    let (mut diff, mut scale) = (0.0f64, 0.0f64);
    for (x, y) in a.iter().zip(b) {
        for (p, q) in x
            .weight
            .iter()
            .zip(&y.weight)
            .chain(x.bias.iter().zip(&y.bias))
        {
            diff = diff.max((p - q).abs() as f64);
            scale = scale.max(q.abs() as f64);
        }
    }
    diff / scale.max(1e-12)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-3)
}

/// The worst relative differences between two runs: in the losses of any update, the
/// discriminator's losses, and any network at the end.
fn gaps(f: &Run, b: &Run) -> (f64, f64, Vec<(&'static str, f64)>) {
    let mut worst_loss = 0.0f64;
    for (x, y) in f.stats.iter().zip(&b.stats) {
        for (p, q) in [
            (x.critic_loss, y.critic_loss),
            (x.actor_loss, y.actor_loss),
            (x.mean_q, y.mean_q),
            (x.bc_loss, y.bc_loss),
            (x.q_filter_pass, y.q_filter_pass),
        ] {
            worst_loss = worst_loss.max(rel(p, q));
        }
    }
    let worst_disc = f
        .disc_losses
        .iter()
        .zip(&b.disc_losses)
        .map(|(&p, &q)| rel(p, q))
        .fold(0.0, f64::max);
    let nets = [
        ("actor", Role::Actor),
        ("critic", Role::Critic),
        ("actor target", Role::ActorTarget),
        ("critic target", Role::CriticTarget),
    ]
    .iter()
    .map(|&(name, role)| {
        (
            name,
            max_rel_diff(&f.agent.layers(role), &b.agent.layers(role)),
        )
    })
    .chain(std::iter::once((
        "discriminator",
        max_rel_diff(&f.disc.params(), &b.disc.params()),
    )))
    .collect();
    (worst_loss, worst_disc, nets)
}

/// What "float tolerance" means over hundreds of updates: a float-rounding-sized difference
/// (every initial weight scaled by 1 + 1e-6) between two burn runs is the control. Where the
/// training dynamics amplify such a difference (Adam turns a rounding-level gradient at a
/// barely active ReLU unit into a full-size step; which method it hits depends on the
/// batches), the engines may differ by as much as the control does, and no more; where they
/// do not, the engines must agree to 1e-4.
#[test]
fn every_method_updates_the_same_on_the_fused_and_the_burn_engine() {
    let task = common::study_task();
    let demos: VecDeque<EpisodeData> =
        expert::point_push_demos(20, expert::Quality::Teleop, &task, 1_000_000)
            .unwrap()
            .into();
    let mut failed = Vec::new();
    for which in [Which::Her, Which::Ddpgfd, Which::GoalGail] {
        let fused = run(which, EngineKind::Fused, false, &demos);
        let burn = run(which, EngineKind::Burn, false, &demos);
        let control = run(which, EngineKind::Burn, true, &demos);
        let (l, d, n) = gaps(&fused, &burn);
        let (cl, cd, cn) = gaps(&control, &burn);
        let line = format!(
            "{which:?}, {UPDATES} updates: fused vs burn: losses {l:.1e}, discriminator losses \
             {d:.1e}, networks {n:?}; control (burn, weights x (1 + 1e-6)) vs burn: losses \
             {cl:.1e}, discriminator losses {cd:.1e}, networks {cn:?}"
        );
        eprintln!("{line}");
        let within = |x: f64, control: f64| x <= 1e-4_f64.max(control);
        let nets_ok = n.iter().zip(&cn).all(|(x, c)| within(x.1, c.1));
        // The updates moved the networks far more than the engines differ.
        let moved = max_rel_diff(
            &fused.agent.layers(Role::Actor),
            &untrained_actor(&fused.agent),
        );
        if !(within(l, cl) && within(d, cd) && nets_ok) || moved < 1e-2 {
            failed.push(format!("{line}; the actor moved {moved:.1e}"));
        }
    }
    assert!(
        failed.is_empty(),
        "the engines disagree:\n{}",
        failed.join("\n")
    );
}

/// The actor's initial parameters (an agent of the same seed, untrained).
fn untrained_actor(trained: &Agent) -> Vec<LayerParams> {
    Agent::new(&spec(), trained.params.clone(), 7).layers(Role::Actor)
}

/// Layers of these sizes with weights uniform in `(-w, w)` and biases in `(-0.1, 0.1)`.
fn random_layers(sizes: &[usize], w: f32, rng: &mut impl rand::Rng) -> Vec<LayerParams> {
    sizes
        .windows(2)
        .map(|s| LayerParams {
            d_in: s[0],
            d_out: s[1],
            weight: (0..s[0] * s[1]).map(|_| rng.random_range(-w..w)).collect(),
            bias: (0..s[1]).map(|_| rng.random_range(-0.1f32..0.1)).collect(),
            weight_id: 0,
            bias_id: 0,
        })
        .collect()
}

/// The fused passes split across two and three threads (`fused::set_threads`, `dexlfd bench
/// train --threads N`) give one thread's outputs, weight gradients and input gradients to
/// float tolerance: at the thesis-scale batch of 5120 (3 x 256; a forward pass's chunks
/// shared out as the threads come free, a backward pass's blocks of rows with their weight
/// gradients added) and at 333 rows (fewer chunks than threads: one unequal piece each).
#[test]
fn fused_products_on_two_threads_match_one_thread() {
    use dexlfd_imitation::fused::{self, Cache, Net};
    use rand::Rng;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let sizes = [35usize, 256, 256, 256, 1];
    let layers = random_layers(&sizes, 0.1, &mut rng);
    let net = Net::from_layers(&layers);
    for rows in [5120, 333] {
        let x: Vec<f32> = (0..rows * sizes[0])
            .map(|_| rng.random_range(-1.0f32..1.0))
            .collect();
        let dout: Vec<f32> = (0..rows).map(|_| rng.random_range(-1.0f32..1.0)).collect();
        let pass = |threads: usize| {
            fused::set_threads(threads);
            assert_eq!(fused::threads(), threads);
            let mut cache = Cache::default();
            net.forward(&x, rows, &mut cache);
            let out = cache.output_of(&net).to_vec();
            let mut grads = vec![0.0f32; net.params.len()];
            let mut dx = Vec::new();
            net.backward(&mut cache, &dout, Some(&mut grads), Some((31..35, &mut dx)));
            fused::set_threads(1);
            (out, grads, dx)
        };
        let one = pass(1);
        let close = |a: &[f32], b: &[f32], what: &str| {
            assert_eq!(a.len(), b.len());
            let scale = a.iter().fold(0f32, |m, v| m.max(v.abs())).max(1e-6);
            let worst = a.iter().zip(b).fold(0f32, |m, (x, y)| m.max((x - y).abs()));
            assert!(
                worst <= 1e-5 * scale,
                "{what}: differs from one thread by {worst} (largest value {scale})"
            );
        };
        for threads in [2, 3] {
            let many = pass(threads);
            let at = format!("{threads} threads, {rows} rows");
            close(&one.0, &many.0, &format!("output, {at}"));
            close(&one.1, &many.1, &format!("weight gradients, {at}"));
            close(&one.2, &many.2, &format!("input gradients, {at}"));
        }
        assert!(
            one.1.iter().any(|g| *g != 0.0),
            "the backward pass gave no gradient"
        );
    }
}

/// A pass over more rows than [`fused::CHUNK_ROWS`] walks them in chunks through every layer
/// and adds up the chunks' weight gradients: its output, weight and bias gradients (written
/// over the buffer's old values) and input gradient are those of a plain loop over all rows at
/// once (f64).
#[test]
fn fused_passes_over_several_chunks_match_a_plain_loop() {
    use dexlfd_imitation::fused::{self, Cache, Net};
    use rand::Rng;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let sizes = [35usize, 64, 64, 4];
    let rows = 2 * fused::CHUNK_ROWS + 88;
    let layers = random_layers(&sizes, 0.3, &mut rng);
    let net = Net::from_layers(&layers);
    let x: Vec<f32> = (0..rows * sizes[0])
        .map(|_| rng.random_range(-1.0f32..1.0))
        .collect();
    let d_out = sizes[sizes.len() - 1];
    let dout: Vec<f32> = (0..rows * d_out)
        .map(|_| rng.random_range(-1.0f32..1.0))
        .collect();
    fused::set_threads(1);
    let mut cache = Cache::default();
    net.forward(&x, rows, &mut cache);
    let out = cache.output_of(&net).to_vec();
    // Written, not added to (what the trainers call): the buffer's old values must not stay.
    let mut grads = vec![7.0f32; net.params.len()];
    let mut dx = Vec::new();
    net.backward_fresh(&mut cache, &dout, &mut grads, Some((31..35, &mut dx)));

    // The plain loop: activations of every layer, then the chain rule back, in f64.
    let depth = layers.len();
    let mut acts: Vec<Vec<f64>> = vec![x.iter().map(|&v| v as f64).collect()];
    for (l, layer) in layers.iter().enumerate() {
        let (i, o) = (layer.d_in, layer.d_out);
        let a = &acts[l];
        let mut z = vec![0.0f64; rows * o];
        for r in 0..rows {
            for j in 0..o {
                let mut v = layer.bias[j] as f64;
                for q in 0..i {
                    v += a[r * i + q] * layer.weight[q * o + j] as f64;
                }
                z[r * o + j] = if l + 1 < depth { v.max(0.0) } else { v };
            }
        }
        acts.push(z);
    }
    let mut want_grads = vec![0.0f64; net.params.len()];
    let mut dz: Vec<f64> = dout.iter().map(|&v| v as f64).collect();
    let mut offset = net.params.len();
    let mut want_dx = Vec::new();
    for l in (0..depth).rev() {
        let layer = &layers[l];
        let (i, o) = (layer.d_in, layer.d_out);
        offset -= i * o + o;
        let a = &acts[l];
        for r in 0..rows {
            for j in 0..o {
                let g = dz[r * o + j];
                for q in 0..i {
                    want_grads[offset + q * o + j] += a[r * i + q] * g;
                }
                want_grads[offset + i * o + j] += g;
            }
        }
        let mut da = vec![0.0f64; rows * i];
        for r in 0..rows {
            for q in 0..i {
                let mut v = 0.0;
                for j in 0..o {
                    v += dz[r * o + j] * layer.weight[q * o + j] as f64;
                }
                // ReLU's mask on hidden layers (their output above 0).
                da[r * i + q] = if l == 0 || a[r * i + q] > 0.0 { v } else { 0.0 };
            }
        }
        if l == 0 {
            want_dx = (0..rows)
                .flat_map(|r| (31..35).map(move |q| (r, q)))
                .map(|(r, q)| da[r * i + q])
                .collect();
        }
        dz = da;
    }
    assert_eq!(offset, 0);
    let close = |got: &[f32], want: &[f64], what: &str| {
        assert_eq!(got.len(), want.len(), "{what}: wrong size");
        let scale = want.iter().fold(0f64, |m, v| m.max(v.abs())).max(1e-6);
        let worst = got
            .iter()
            .zip(want)
            .fold(0f64, |m, (g, w)| m.max((*g as f64 - w).abs()));
        assert!(
            worst <= 1e-5 * scale,
            "{what}: differs from the plain loop by {worst} (largest value {scale})"
        );
    };
    close(&out, &acts[depth], "output");
    close(&grads, &want_grads, "weight and bias gradients");
    close(&dx[..rows * 4], &want_dx, "input gradient");
}

/// The fused Adam keeps no subnormal moments: a parameter whose gradient turns 0 (a dead ReLU
/// unit) ends with moments of exactly 0 instead of decaying through the subnormal range, which
/// costs this CPU a microcode assist per operation (BENCHMARKS.md). Every parameter takes the
/// same steps, bit for bit, as Adam's rule without the flush.
#[test]
fn fused_adam_flushes_decayed_moments_and_keeps_the_steps() {
    use dexlfd_imitation::fused::Adam;
    let n = 3;
    let mut adam = Adam::new(n);
    let mut p = vec![0.5f32, -0.25, 1.0];
    let (mut m, mut v, mut q) = (vec![0.0f32; n], vec![0.0f32; n], p.clone());
    let (lr, mut subnormal_steps) = (1e-3f32, 0);
    for t in 1..=100_000 {
        // Parameter 0 gets a gradient throughout, 1 only in the first 10 steps, 2 never.
        let g = [
            0.1f32 * ((t % 7) as f32 - 3.0),
            if t <= 10 { 0.3 } else { 0.0 },
            0.0,
        ];
        adam.step(&mut p, &g, lr as f64);
        // The rule without the flush (fused::Adam::step's order of operations).
        let bc2 = (1.0 - 0.999f32.powi(t)).sqrt();
        let c = bc2 / (1.0 - 0.9f32.powi(t));
        for i in 0..n {
            m[i] = m[i] * 0.9 + g[i] * (1.0 - 0.9);
            v[i] = v[i] * 0.999 + g[i] * g[i] * (1.0 - 0.999);
            q[i] -= (m[i] * c / (v[i].sqrt() + 1e-8 * bc2)) * lr;
            subnormal_steps += (m[i].is_subnormal() || v[i].is_subnormal()) as usize;
        }
        for x in adam.moment_1.iter().chain(&adam.moment_2) {
            assert!(!x.is_subnormal(), "step {t}: a subnormal moment {x:e}");
        }
    }
    assert!(
        subnormal_steps > 1000,
        "the rule without the flush met no subnormals"
    );
    assert_eq!(
        (adam.moment_1[1], adam.moment_2[1]),
        (0.0, 0.0),
        "decayed moments not flushed"
    );
    assert_eq!(p, q, "the flush changed a step");
    assert_eq!(p[2], 1.0, "a parameter without gradient moved");
}

/// The fused Adam on a long buffer (the vectorised loop, AVX-512 where the CPU has it, over
/// every element but a short tail) takes the scalar rule's steps bit for bit, with gradients
/// of every sign and size, zeros included.
#[test]
fn fused_adam_on_a_long_buffer_takes_the_scalar_rule_steps() {
    use dexlfd_imitation::fused::Adam;
    use rand::Rng;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let n = 4099;
    let mut adam = Adam::new(n);
    let mut p: Vec<f32> = (0..n).map(|_| rng.random_range(-1.0f32..1.0)).collect();
    let (mut m, mut v, mut q) = (vec![0.0f32; n], vec![0.0f32; n], p.clone());
    let lr = 1e-3f32;
    for t in 1..=200 {
        let g: Vec<f32> = (0..n)
            .map(|i| match i % 5 {
                0 => 0.0,
                1 => rng.random_range(-1e-6f32..1e-6),
                _ => rng.random_range(-3.0f32..3.0),
            })
            .collect();
        adam.step(&mut p, &g, lr as f64);
        let bc2 = (1.0 - 0.999f32.powi(t)).sqrt();
        let c = bc2 / (1.0 - 0.9f32.powi(t));
        let flush = |x: f32| if x.abs() < f32::MIN_POSITIVE { 0.0 } else { x };
        for i in 0..n {
            m[i] = flush(m[i] * 0.9 + g[i] * (1.0 - 0.9));
            v[i] = flush(v[i] * 0.999 + g[i] * g[i] * (1.0 - 0.999));
            q[i] -= (m[i] * c / (v[i].sqrt() + 1e-8 * bc2)) * lr;
        }
    }
    assert_eq!(adam.moment_1, m, "first moments differ");
    assert_eq!(adam.moment_2, v, "second moments differ");
    assert_eq!(p, q, "parameters differ");
}

/// Checks [`dexlfd_imitation::kernel::matmul`] on `m x n x k` with the left operand row-major or a transposed view
/// (`lhs_layouts`: row-major first) and the right operand both ways: with and without
/// accumulation into an output whose row stride is wider than the output, each element within
/// float rounding of a plain f64 loop, and the columns past the output untouched.
fn check_product((m, n, k): (usize, usize, usize), lhs_layouts: &[bool], rng: &mut impl rand::Rng) {
    let a: Vec<f32> = (0..m * k).map(|_| rng.random_range(-1.0f32..1.0)).collect();
    let b: Vec<f32> = (0..k * n).map(|_| rng.random_range(-1.0f32..1.0)).collect();
    for &lhs_t in lhs_layouts {
        for rhs_t in [false, true] {
            let (ars, acs) = if lhs_t { (1, m) } else { (k, 1) };
            let (brs, bcs) = if rhs_t { (1, k) } else { (n, 1) };
            let name = format!(
                "A{} B{}",
                if lhs_t { "^T" } else { "" },
                if rhs_t { "^T" } else { "" }
            );
            for accumulate in [false, true] {
                let stride = n + 3;
                let before: Vec<f32> = (0..m * stride)
                    .map(|_| rng.random_range(-1.0f32..1.0))
                    .collect();
                let mut c = before.clone();
                // SAFETY: the views lie inside `a` and `b`, and `c` is another buffer.
                let p = Product {
                    m,
                    n,
                    k,
                    lhs: (&a, ars, acs),
                    rhs: (&b, brs, bcs),
                    dst: &mut c,
                    rs: stride,
                    accumulate,
                };
                unsafe { kernel::matmul(p, Also::default()) };
                for i in 0..m {
                    for j in 0..n {
                        let want: f64 = (0..k)
                            .map(|kk| a[i * ars + kk * acs] as f64 * b[kk * brs + j * bcs] as f64)
                            .sum::<f64>()
                            + if accumulate {
                                before[i * stride + j] as f64
                            } else {
                                0.0
                            };
                        let got = c[i * stride + j] as f64;
                        assert!(
                            (got - want).abs() <= 1e-5 * (k as f64).sqrt() * (1.0 + want.abs()),
                            "{name}, {m} x {n} x {k}, accumulate {accumulate}: C[{i}, {j}] = {got}, want {want}"
                        );
                    }
                    assert_eq!(
                        &c[i * stride + n..(i + 1) * stride],
                        &before[i * stride + n..(i + 1) * stride],
                        "{name}: the kernel wrote past the output's columns"
                    );
                }
            }
        }
    }
}

/// The engine's own AVX-512 product ([`dexlfd_imitation::kernel::matmul`]) computes
/// `[C +] A B` on every layout the engine gives it (row-major operands, `A` or `B` a
/// transposed view, both), at the edges of its tiles (rows not a multiple of 14, an inner
/// dimension not a multiple of 16, one step): see [`check_product`].
#[test]
fn own_kernel_matches_a_plain_loop_on_every_layout() {
    if !kernel::fits(256, 256) {
        eprintln!("no AVX-512 on this CPU: the engine runs every product on gemm");
        return;
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    for shape in [
        (256, 256, 256),
        (252, 256, 28),
        (28, 256, 256),
        (17, 64, 33),
        (100, 96, 15),
        (16, 32, 1),
    ] {
        check_product(shape, &[false, true], &mut rng);
    }
}

/// What [`dexlfd_imitation::kernel::matmul`] does besides the product, as the backward passes
/// ask: the ReLU mask of `da = dz W^T` (exactly zero where the activation is not positive,
/// untouched elsewhere) and the column sums of `dz` in `dW = a^T dz` (the bias gradient: the
/// same bits as summing the rows in order, written or added); on its tiles and its narrow
/// product.
#[test]
fn own_kernel_masks_and_sums_as_the_separate_passes_do() {
    use rand::Rng;
    if !kernel::fits(256, 256) {
        eprintln!("no AVX-512 on this CPU: the engine runs every product on gemm");
        return;
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(13);
    let mut random =
        |len: usize| -> Vec<f32> { (0..len).map(|_| rng.random_range(-1.0f32..1.0)).collect() };
    // Tiles, then the narrow product (a value layer, an action layer).
    for (m, n, k) in [(256, 256, 256), (45, 64, 19), (256, 1, 256), (70, 4, 20)] {
        // da = dz W^T (k x n view of W), masked by the activations `act` (m x n).
        let (dz, w, mut act) = (random(m * k), random(n * k), random(m * n));
        act[0] = 0.0;
        act[1] = -0.0;
        let mut plain = vec![0.0; m * n];
        let mut masked = vec![0.0; m * n];
        let da = |dst| Product {
            m,
            n,
            k,
            lhs: (&dz, k, 1),
            rhs: (&w, 1, k),
            dst,
            rs: n,
            accumulate: false,
        };
        let also = Also::relu(&act);
        // SAFETY: the views lie inside their buffers; the outputs are other buffers.
        unsafe {
            kernel::matmul(da(&mut plain), Also::default());
            kernel::matmul(da(&mut masked), also);
        }
        for ((&p, &q), &a) in plain.iter().zip(&masked).zip(&act) {
            let want = if a > 0.0 { p } else { 0.0 };
            assert_eq!(q.to_bits(), want.to_bits(), "{m} x {n} x {k}: mask of {a}");
        }
        // dW = a^T dz with dz's column sums, written and then added.
        let (a, g) = (random(k * m), random(k * n));
        for add in [false, true] {
            let before = random(n);
            let mut sums = before.clone();
            let mut dw = vec![0.0; m * n];
            let also = Also::sums(&mut sums);
            let p = Product {
                m,
                n,
                k,
                lhs: (&a, 1, m),
                rhs: (&g, n, 1),
                dst: &mut dw,
                rs: n,
                accumulate: add,
            };
            // SAFETY: as above.
            unsafe { kernel::matmul(p, also) };
            for j in 0..n {
                let mut want = if add { before[j] } else { 0.0 };
                for r in 0..k {
                    want += g[r * n + j];
                }
                assert_eq!(
                    sums[j].to_bits(),
                    want.to_bits(),
                    "{m} x {n} x {k}, add {add}: sum {j}"
                );
            }
        }
    }
}

/// The narrow products ([`dexlfd_imitation::kernel::matmul`] with 1-4 output columns: the
/// value and action layers) on both layouts of the left operand it takes and both of the
/// right one, at the edges of its blocks (rows not a multiple of 4 or 64, an inner dimension
/// not a multiple of 16, one row, one step): see [`check_product`].
#[test]
fn narrow_products_match_a_plain_loop() {
    // Taken for either layout of the right operand (row-major, or a transposed view).
    let narrow = |m, n, k, lhs| {
        kernel::handles(m, n, k, lhs, (n, 1)) && kernel::handles(m, n, k, lhs, (1, k))
    };
    if !narrow(256, 1, 256, (256, 1)) {
        eprintln!("no AVX-512 on this CPU: the engine runs every product on gemm");
        return;
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
    for n in 1..=kernel::NARROW {
        for (m, k) in [(256, 256), (70, 20), (16, 256), (130, 1), (33, 47)] {
            assert!(narrow(m, n, k, (1, m)) && narrow(m, n, k, (k, 1)));
            check_product((m, n, k), &[false, true], &mut rng);
        }
        for (m, k) in [(1, 256), (3, 9), (7, 16)] {
            // Fewer than 16 rows: only with row-major left operands (one-row forward passes).
            assert!(m == 1 || !narrow(m, n, k, (1, m)));
            check_product((m, n, k), &[false], &mut rng);
        }
    }
    assert!(!narrow(256, kernel::NARROW + 1, 256, (256, 1)));
}
