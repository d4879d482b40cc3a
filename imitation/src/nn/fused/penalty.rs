//! The discriminator's numerics: softplus, the sigmoid and the gradient penalty.
use super::*;
use crate::nn::kernel::{Also, Product};

/// `log(1 + exp(x))` without overflow.
pub fn softplus(x: f32) -> f32 {
    if x > 0.0 {
        x + (-x).exp().ln_1p()
    } else {
        x.exp().ln_1p()
    }
}

/// `1 / (1 + exp(-x))`.
pub fn sigmoid(x: f32) -> f32 {
    if x >= 0.0 {
        1.0 / (1.0 + (-x).exp())
    } else {
        let e = x.exp();
        e / (1.0 + e)
    }
}

/// The gradient penalty `lambda mean_r (||grad_x D(x_r)|| - 1)^2` of a ReLU MLP with one
/// output, and its weight gradient, with the ReLU masks of the forward pass at `x` held
/// constant (they are piecewise constant in the weights): `grad_x D = W_1 M_1 W_2 M_2
/// ... w_L`. `cache` must hold the forward pass at `x`; `scratch` holds the chain's
/// intermediates. Adds the weight gradient (biases get none) to `grads`; returns the penalty.
pub fn add_gradient_penalty(
    net: &Net,
    cache: &Cache,
    lambda: f64,
    grads: &mut [f32],
    scratch: &mut Vec<Vec<f32>>,
) -> f64 {
    let rows = cache.rows;
    let depth = net.depth();
    assert_eq!(
        net.d_out(),
        1,
        "the gradient penalty needs a network with one output"
    );
    if rows == 0 {
        return 0.0;
    }
    // s[l] (l = depth-1 .. 1): the chain at layer l's output, masked; s[0]: grad_x D.
    scratch.resize_with(depth, Vec::new);
    let mask = |l: usize| cache.activation(net, l);
    {
        let d = net.sizes[depth - 1];
        let (w, _) = net.wb(depth - 1);
        ensure(&mut scratch[depth - 1], rows * d);
        let s = &mut scratch[depth - 1][..rows * d];
        if depth - 1 == 0 {
            for r in s.chunks_exact_mut(d) {
                r.copy_from_slice(w);
            }
        } else {
            for (r, m) in s.chunks_exact_mut(d).zip(mask(depth - 1).chunks_exact(d)) {
                for ((v, &wj), &mj) in r.iter_mut().zip(w).zip(m) {
                    *v = if mj > 0.0 { wj } else { 0.0 };
                }
            }
        }
    }
    for l in (0..depth - 1).rev() {
        // s[l] = s[l+1] W_{l+1}^T, masked by layer l's output unless l = 0.
        let (i, o) = (net.sizes[l], net.sizes[l + 1]);
        let (w, _) = net.wb(l);
        let (lo, hi) = scratch.split_at_mut(l + 1);
        ensure(&mut lo[l], rows * i);
        let t = &mut lo[l][..rows * i];
        let also = Also {
            relu_of: (l > 0).then(|| mask(l)),
            rhs_sums: None,
        };
        mm(
            Product {
                m: rows,
                n: i,
                k: o,
                dst: t,
                rs: i,
                accumulate: false,
                lhs: (&hi[0][..rows * o], o, 1),
                rhs: (w, 1, o),
            },
            also,
        );
    }
    // The penalty and its gradient with respect to s[0] = grad_x D, in place.
    let d0 = net.sizes[0];
    let mut total = 0.0f64;
    let mut dg = std::mem::take(&mut scratch[0]);
    for r in dg[..rows * d0].chunks_exact_mut(d0) {
        let norm = (r.iter().map(|v| v * v).sum::<f32>() + 1e-12).sqrt();
        total += ((norm - 1.0) as f64).powi(2);
        let k = (lambda as f32) * 2.0 * (norm - 1.0) / norm / rows as f32;
        for v in r.iter_mut() {
            *v *= k;
        }
    }
    // Back down the chain: t_l = s_{l+1} W_{l+1}^T gives dW += dt^T s, ds = dt W.
    let mut d_cur = dg;
    for l in 0..depth - 1 {
        let (i, o) = (net.sizes[l], net.sizes[l + 1]);
        let w0 = net.offsets[l];
        let (w, _) = net.wb(l);
        let s = &scratch[l + 1][..rows * o];
        mm(
            Product {
                m: i,
                n: o,
                k: rows,
                dst: &mut grads[w0..w0 + i * o],
                rs: o,
                accumulate: true,
                lhs: (&d_cur[..rows * i], 1, i),
                rhs: (s, o, 1),
            },
            Also::default(),
        );
        let mut ds = std::mem::take(&mut scratch[l + 1]);
        // s_{l+1} was masked by layer l+1's output (the top one, w_L, by layer depth-1's).
        let also = Also::relu(mask(l + 1));
        mm(
            Product {
                m: rows,
                n: o,
                k: i,
                dst: &mut ds[..rows * o],
                rs: o,
                accumulate: false,
                lhs: (&d_cur[..rows * i], i, 1),
                rhs: (w, o, 1),
            },
            also,
        );
        scratch[l] = d_cur;
        d_cur = ds;
    }
    // The top: s_{depth-1} = w_L (broadcast) masked, so dw_L = sum over rows of the masked ds.
    let d = net.sizes[depth - 1];
    let w0 = net.offsets[depth - 1];
    for r in d_cur[..rows * d].chunks_exact(d) {
        for (g, v) in grads[w0..w0 + d].iter_mut().zip(r) {
            *g += v;
        }
    }
    scratch[depth - 1] = d_cur;
    lambda * total / rows as f64
}
