//! The engine's matrix products: to [`crate::nn::kernel`] or `gemm`, on one thread or shared
//! between the workers, with the passes that follow them.

#![allow(unsafe_code)] // the products' raw-pointer entries (gemm and the kernels); each block has its SAFETY note
use super::*;
use crate::nn::kernel::{Also, Product, View};
use std::sync::atomic::Ordering;

/// `p`'s product (`dst (+)= lhs rhs` on strided views, so transposes cost nothing), then what
/// `also` asks (a ReLU mask, the right operand's column sums). With [`set_threads`] above 1,
/// a large product's output rows are split into that many blocks, the last computed on the
/// calling thread and the others on the engine's worker threads (`lhs`'s rows and the mask's
/// with it; `rhs` is shared).
pub(super) fn mm(p: Product, also: Also) {
    let threads = threads();
    let (m, n, k) = (p.m, p.n, p.k);
    if threads < 2 || m < 2 * threads || m.saturating_mul(n).saturating_mul(k) < PARALLEL_MIN_MACS {
        return mm_serial(p, also, true);
    }
    assert!(n <= p.rs, "gemm: rows of the destination overlap");
    if let Some(sums) = also.rhs_sums {
        rhs_column_sums(sums, k, p.rhs, p.accumulate);
    }
    let (relu_of, lhs, rs) = (also.relu_of, p.lhs, p.rs);
    let block = m.div_ceil(threads);
    with_workers(|scope| {
        let mut rest = p.dst;
        let mut r0 = 0;
        while r0 < m {
            let rows = block.min(m - r0);
            let last = r0 + rows == m;
            let dst = if last {
                std::mem::take(&mut rest)
            } else {
                let (mine, tail) = std::mem::take(&mut rest).split_at_mut(rows * rs);
                rest = tail;
                mine
            };
            let mine = Product {
                m: rows,
                lhs: (&lhs.0[(r0 * lhs.1).min(lhs.0.len())..], lhs.1, lhs.2),
                dst,
                ..p
            };
            let also = Also {
                relu_of: relu_of.map(|r| &r[(r0 * rs).min(r.len())..]),
                rhs_sums: None,
            };
            if last {
                mm_serial(mine, also, false);
            } else {
                scope.spawn(move |_| mm_serial(mine, also, false));
            }
            r0 += rows;
        }
    });
}

/// `sums (+)=` the column sums of the `k`-row view `rhs`, each in row order (what
/// [`column_sums`] computes for a dense row-major `rhs`).
pub(crate) fn rhs_column_sums(sums: &mut [f32], k: usize, rhs: View, add: bool) {
    let (b, brs, bcs) = rhs;
    if bcs == 1 && brs == sums.len() {
        return column_sums(sums, &b[..k * brs], add);
    }
    for (j, s) in sums.iter_mut().enumerate() {
        let mut v = if add { *s } else { 0.0 };
        for kk in 0..k {
            v += b[kk * brs + j * bcs];
        }
        *s = v;
    }
}

/// [`mm`] on the calling thread: on [`crate::nn::kernel`] when `own` and the kernel handles the
/// product (its tiles, or its narrow products of 1-4 columns), else on `gemm`, then `also`
/// in passes of its own. The blocks of a product split across threads stay on `gemm` (`own`
/// false): each worker thread would fill packing buffers of its own, the whole right operand
/// each (5 MB for a weight gradient at the thesis's batch of 5120).
pub(super) fn mm_serial(p: Product, also: Also, own: bool) {
    if let Some(sums) = also.rhs_sums.as_deref() {
        assert_eq!(sums.len(), p.n, "column sums of the wrong size");
    }
    let (m, n, k, lhs, rhs) = (p.m, p.n, p.k, p.lhs, p.rhs);
    if m == 0 || n == 0 {
        return apply_also(p, also);
    }
    let last = |rows: usize, cols: usize, rs: usize, cs: usize| (rows - 1) * rs + (cols - 1) * cs;
    assert!(
        last(m, n, p.rs, 1) < p.dst.len(),
        "gemm: destination too small"
    );
    if k == 0 {
        if !p.accumulate {
            for r in 0..m {
                p.dst[r * p.rs..r * p.rs + n].fill(0.0);
            }
        }
        return apply_also(p, also);
    }
    assert!(
        last(m, k, lhs.1, lhs.2) < lhs.0.len(),
        "gemm: lhs too small"
    );
    assert!(
        last(k, n, rhs.1, rhs.2) < rhs.0.len(),
        "gemm: rhs too small"
    );
    if own
        && OWN_KERNEL.load(Ordering::Relaxed)
        && crate::nn::kernel::handles(m, n, k, (lhs.1, lhs.2), (rhs.1, rhs.2))
    {
        // SAFETY: as for `gemm` below.
        unsafe { crate::nn::kernel::matmul(p, also) };
        return;
    }
    // SAFETY: the three views stay inside their slices (asserted above), and `dst` is borrowed
    // mutably, so it aliases neither input.
    unsafe {
        crate::nn::nets::gemm_f32(
            (m, n, k),
            (p.dst.as_mut_ptr(), 1, p.rs as isize),
            p.accumulate,
            (lhs.0.as_ptr(), lhs.2 as isize, lhs.1 as isize),
            (rhs.0.as_ptr(), rhs.2 as isize, rhs.1 as isize),
        );
    }
    apply_also(p, also);
}

/// `also` after `p`'s product, in passes of its own.
fn apply_also(p: Product, also: Also) {
    let (m, n, rs) = (p.m, p.n, p.rs);
    if let Some(r) = also.relu_of.filter(|_| m > 0 && n > 0) {
        assert!(r.len() >= (m - 1) * rs + n, "ReLU mask too small");
        for row in 0..m {
            let at = row * rs;
            relu_mask(&mut p.dst[at..at + n], &r[at..at + n]);
        }
    }
    if let Some(sums) = also.rhs_sums {
        rhs_column_sums(sums, p.k, p.rhs, p.accumulate);
    }
}
