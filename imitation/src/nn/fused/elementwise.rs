//! The update's element-wise loops (bias and ReLU, bias gradients, Adam's step, Polyak
//! averaging), each compiled for SSE2 and for AVX-512 and chosen at run time.

#![allow(unsafe_code)] // an AVX-512 loop; each block has its SAFETY note

/// Defines a function whose body is compiled twice on x86-64: for the build's target (SSE2
/// unless `-C target-cpu` says more) and for AVX-512 (x86-64-v4), the one to run chosen by
/// the CPU's features at each call (a cached check). For the element-wise loops of the
/// update: the compiler vectorises them 4 lanes wide for SSE2 and 16 wide with AVX-512. Both
/// versions give the same bits: every lane computes what the scalar loop does, in the same
/// order, and Rust never contracts `a * b + c` into a fused multiply-add.
macro_rules! wide_fn {
    ($(#[$meta:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $body:block) => {
        $(#[$meta])*
        $vis fn $name($($arg: $ty),*) {
            #[inline(always)]
            fn body($($arg: $ty),*) $body
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f,avx512vl,avx512bw,avx512dq,avx2,fma")]
                fn v4($($arg: $ty),*) {
                    body($($arg),*)
                }
                if avx512() {
                    // SAFETY: the CPU has every feature `v4` is compiled for.
                    return unsafe { v4($($arg),*) };
                }
            }
            body($($arg),*)
        }
    };
}

/// Whether this CPU runs the AVX-512 versions of [`wide_fn!`]'s functions (and
/// [`crate::nn::kernel`]).
#[cfg(target_arch = "x86_64")]
#[inline]
pub(crate) fn avx512() -> bool {
    std::arch::is_x86_feature_detected!("avx512f")
        && std::arch::is_x86_feature_detected!("avx512vl")
        && std::arch::is_x86_feature_detected!("avx512bw")
        && std::arch::is_x86_feature_detected!("avx512dq")
        && std::arch::is_x86_feature_detected!("avx2")
        && std::arch::is_x86_feature_detected!("fma")
}

wide_fn! {
    /// `v <- v` where `a > 0`, else `0` (the ReLU mask of the activations `a`), without
    /// branches: the mask is about half ones and half zeros at random, which a branch
    /// mispredicts.
    pub(super) fn relu_mask(v: &mut [f32], a: &[f32]) {
        for (v, &x) in v.iter_mut().zip(a) {
            let keep = ((x > 0.0) as u32).wrapping_neg();
            *v = f32::from_bits(v.to_bits() & keep);
        }
    }
}

wide_fn! {
    /// `z <- z + b` on every row of `z` (rows of `b.len()`), then `max(., 0)` if `relu`.
    pub(super) fn add_bias(z: &mut [f32], b: &[f32], relu: bool) {
        for r in z.chunks_exact_mut(b.len()) {
            if relu {
                for (v, &b) in r.iter_mut().zip(b) {
                    *v = (*v + b).max(0.0);
                }
            } else {
                for (v, &b) in r.iter_mut().zip(b) {
                    *v += b;
                }
            }
        }
    }
}

wide_fn! {
    /// `gb (+)= the column sums of g` (rows of `gb.len()`): a bias gradient; written
    /// (starting from 0) unless `add`.
    pub(super) fn column_sums(gb: &mut [f32], g: &[f32], add: bool) {
        if !add {
            gb.fill(0.0);
        }
        for r in g.chunks_exact(gb.len()) {
            for (b, v) in gb.iter_mut().zip(r) {
                *b += v;
            }
        }
    }
}

wide_fn! {
    /// Adam's element-wise step (see [`Adam::step`] for the constants).
    pub(super) fn adam_step(
        params: &mut [f32],
        grads: &[f32],
        moment_1: &mut [f32],
        moment_2: &mut [f32],
        k: [f32; 7],
    ) {
        let [b1, b2, f1, f2, c, eps, lr] = k;
        for (((p, g), m), v) in params
            .iter_mut()
            .zip(grads)
            .zip(moment_1.iter_mut())
            .zip(moment_2.iter_mut())
        {
            *m = flush_subnormal(*m * b1 + *g * f1);
            *v = flush_subnormal(*v * b2 + *g * *g * f2);
            *p -= (*m * c / (v.sqrt() + eps)) * lr;
        }
    }
}

wide_fn! {
    /// `t <- p t + q o` element-wise (Polyak averaging with `p` = polyak, `q` = 1 - polyak).
    pub(super) fn polyak_step(t: &mut [f32], o: &[f32], p: f32, q: f32) {
        for (t, o) in t.iter_mut().zip(o) {
            *t = *t * p + *o * q;
        }
    }
}

/// `x`, or 0 where `x` is subnormal (`|x| < f32::MIN_POSITIVE`), without branches.
///
/// For Adam's moments: a parameter whose gradient stays 0 (a dead ReLU unit, an input column
/// the normaliser maps to 0) has its moments decay geometrically through the subnormal range,
/// `v` by 0.999 a step (about 16,000 steps from 1e-38 down to 0), and every operation on a
/// subnormal costs this CPU a microcode assist: without the flush, Adam's share of the update
/// time grew from 3% to 29% over 1,200 updates (BENCHMARKS.md). Flushing changes a step by
/// less than float rounding: with `v` below 1.2e-38, `sqrt(v)` is below 1.1e-19 against an
/// epsilon term of at least 1e-8 sqrt(1 - 0.999) = 3.2e-10, and an `m` below 1.2e-38 moves a
/// parameter by under 4e-29 lr.
#[inline(always)]
fn flush_subnormal(x: f32) -> f32 {
    let keep = ((x.abs() >= f32::MIN_POSITIVE) as u32).wrapping_neg();
    f32::from_bits(x.to_bits() & keep)
}
