//! The fused engine's building blocks against plain loops: products on several threads, passes
//! over several chunks, Adam's long-buffer path, the AVX-512 kernel on every layout, and the
//! narrow products. (Its losses are checked against NumPy in `tests/reference.rs`.)

#![allow(unsafe_code)] // the kernels' raw-pointer entry, called as the engine calls it; each block has its SAFETY note

use dexlfd_imitation::nn::kernel::{self, Also, Product};
use dexlfd_imitation::nn::nets::LayerParams;
use rand::SeedableRng;

/// Layers of these sizes with weights uniform in `(-w, w)` and biases in `(-0.1, 0.1)`.
fn random_layers(sizes: &[usize], w: f32, rng: &mut impl rand::Rng) -> Vec<LayerParams> {
    sizes
        .windows(2)
        .map(|s| LayerParams {
            d_in: s[0],
            d_out: s[1],
            weight: (0..s[0] * s[1]).map(|_| rng.random_range(-w..w)).collect(),
            bias: (0..s[1]).map(|_| rng.random_range(-0.1f32..0.1)).collect(),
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
    use dexlfd_imitation::nn::fused::{self, Cache, Net};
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
    use dexlfd_imitation::nn::fused::{self, Cache, Net};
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
    use dexlfd_imitation::nn::fused::Adam;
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
    use dexlfd_imitation::nn::fused::Adam;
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

/// Checks [`dexlfd_imitation::nn::kernel::matmul`] on `m x n x k` with the left operand row-major or a transposed view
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
                // SAFETY: `p` describes `a`, `b` and `c` with their own row strides and sizes, as `kernel::handles` requires.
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

/// The engine's own AVX-512 product ([`dexlfd_imitation::nn::kernel::matmul`]) computes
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

/// What [`dexlfd_imitation::nn::kernel::matmul`] does besides the product, as the backward passes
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

/// The narrow products ([`dexlfd_imitation::nn::kernel::matmul`] with 1-4 output columns: the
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
