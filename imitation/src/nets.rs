//! Network parameters as plain vectors (checkpoints, reference checks, engine construction),
//! and the matrix-product anchor that network updates run against.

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
                // SAFETY: a, b and c are n x n row-major and c aliases neither input.
                unsafe {
                    gemm::gemm(
                        n,
                        n,
                        n,
                        c.as_mut_ptr(),
                        1,
                        n as isize,
                        false,
                        a.as_ptr(),
                        1,
                        n as isize,
                        b.as_ptr(),
                        1,
                        n as isize,
                        1.0,
                        1.0,
                        false,
                        false,
                        false,
                        gemm::Parallelism::None,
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
