//! Network parameters as plain vectors (checkpoints, reference checks, engine construction),
//! and the matrix-product anchor that network updates run against.

#![allow(unsafe_code)] // gemm's raw-pointer matrix product; each block has its SAFETY note

use serde::{Deserialize, Serialize};

/// One layer's parameters: weight `[d_in, d_out]` row-major, bias `[d_out]`. (Files written
/// by the burn engine, removed after dexlfd d918aaa, also carry `weight_id` and `bias_id`;
/// they are ignored.)
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LayerParams {
    pub d_in: usize,
    pub d_out: usize,
    pub weight: Vec<f32>,
    pub bias: Vec<f32>,
}

/// Throughput of gemm's f32 matrix product (one thread, the crate the fused engine calls) on
/// `n x n` by `n x n` matrices, in GFLOP/s (median of 5 rounds): the anchor that speeds are
/// quoted against.
pub fn matmul_gflops(n: usize) -> f64 {
    let a: Vec<f32> = (0..n * n)
        .map(|i| ((i * 7919) % 1000) as f32 / 500.0 - 1.0)
        .collect();
    let b: Vec<f32> = (0..n * n)
        .map(|i| ((i * 104729) % 1000) as f32 / 500.0 - 1.0)
        .collect();
    let mut c = vec![0.0f32; n * n];
    let reps = (2e9 / (2.0 * (n * n * n) as f64)).ceil().max(1.0) as usize;
    let mut rates: Vec<f64> = (0..5)
        .map(|_| {
            let t = std::time::Instant::now();
            for _ in 0..reps {
                let (ni, nn) = (n as isize, n);
                // SAFETY: a, b and c are n x n row-major and c aliases neither input.
                unsafe {
                    gemm_f32(
                        (nn, nn, nn),
                        (c.as_mut_ptr(), 1, ni),
                        false,
                        (a.as_ptr(), 1, ni),
                        (b.as_ptr(), 1, ni),
                    );
                }
                std::hint::black_box(&mut c);
            }
            2.0 * (n * n * n * reps) as f64 / t.elapsed().as_secs_f64() / 1e9
        })
        .collect();
    rates.sort_by(f64::total_cmp);
    rates[2]
}

/// `dst = A B` (or `dst += A B` with `accumulate`) of f32 matrices given as (pointer, column
/// stride, row stride), `(m, n, k)` the sizes: gemm's f32 kernels called directly (its `gemm`
/// front end also builds the f64 and complex kernels, which nothing here uses). Like that
/// front end, a destination stored by rows is computed as the transposed product, which the
/// kernels prefer; every stride must be positive. One thread.
///
/// # Safety
/// Each matrix must lie inside its allocation at these sizes and strides, and `dst` must
/// alias neither input.
pub unsafe fn gemm_f32(
    (m, n, k): (usize, usize, usize),
    (dst, dst_cs, dst_rs): (*mut f32, isize, isize),
    accumulate: bool,
    (lhs, lhs_cs, lhs_rs): (*const f32, isize, isize),
    (rhs, rhs_cs, rhs_rs): (*const f32, isize, isize),
) {
    debug_assert!([dst_cs, dst_rs, lhs_cs, lhs_rs, rhs_cs, rhs_rs]
        .iter()
        .all(|&s| s > 0));
    let kernel = gemm_f32::gemm::f32::get_gemm_fn();
    let none = gemm_common::Parallelism::None;
    if dst_cs < dst_rs {
        // (A B)^T = B^T A^T: the destination's rows become its columns.
        kernel(
            n, m, k, dst, dst_rs, dst_cs, accumulate, rhs, rhs_rs, rhs_cs, lhs, lhs_rs, lhs_cs,
            1.0, 1.0, false, false, false, none,
        )
    } else {
        kernel(
            m, n, k, dst, dst_cs, dst_rs, accumulate, lhs, lhs_cs, lhs_rs, rhs, rhs_cs, rhs_rs,
            1.0, 1.0, false, false, false, none,
        )
    }
}
