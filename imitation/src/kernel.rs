//! An AVX-512 f32 matrix product for the fused engine's backward passes: the products with a
//! transposed operand (`a^T dz`, a layer's weight gradient; `dz W^T`, its input gradient),
//! at least [`MIN_ROWS`] output rows, a multiple of 32 output columns and an inner dimension
//! of at most [`MAX_DEPTH`], on one thread.
//! Everything else stays on `gemm`: with both operands row-major (the forward passes) `gemm`
//! was as fast or faster, and a narrow output layer or a one-row forward pass while
//! collecting would cost more to pack than to multiply ([`handles`]; BENCHMARKS.md,
//! 2026-12-18, second session).
//!
//! The output is computed in tiles of [`ROWS`] rows by 32 columns held in 28 registers: per
//! step of the inner dimension, two aligned loads of the right operand, one broadcast per tile
//! row and 28 fused multiply-adds. Both operands are first copied into 64-byte aligned
//! buffers kept per thread (they only grow):
//! - the right operand into panels of 32 columns, `[panel][k][32]`: a plain copy of rows when
//!   it is row-major, 16 x 16 register transposes when it is a transposed view (`W^T`);
//! - each tile's rows of the left operand into `[k][14]`, so that every broadcast is at a
//!   fixed offset from one pointer: a masked copy of 14 adjacent values per step when it is a
//!   transposed view (`a^T`), 16 x 16 transposes when it is row-major (`dz`).
//!
//! A tile's packed rows (14 KB at `k` = 256) stay in L1 while the tile walks across the
//! panels. Each output element is one sum over the inner dimension in order, with fused
//! multiply-adds, so results are deterministic; they differ from `gemm`'s (which blocks the
//! sum differently) by float rounding. `tests/engines.rs` checks the kernel against a plain
//! loop on every layout and at the edges of its tiles.

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::*;
use std::cell::RefCell;

/// Rows of an output tile.
pub const ROWS: usize = 14;

/// Columns of an output tile (two AVX-512 registers of f32).
pub const COLS: usize = 32;

/// Products with fewer output rows stay on `gemm`: packing the right operand would cost
/// more than the product.
pub const MIN_ROWS: usize = 16;

/// Products with a longer inner dimension stay on `gemm`, which splits it into blocks: a tile's
/// packed rows (`k x 14` values) would no longer fit in L1.
pub const MAX_DEPTH: usize = 512;

/// Whether the engine sends an `m x n x k` product with these column strides of its operands
/// to [`matmul`] on this CPU: one of the operands must be a transposed view (with both
/// row-major, the forward passes, `gemm` was as fast or faster: BENCHMARKS.md, 2026-12-18,
/// second session) and `k` at most [`MAX_DEPTH`].
pub fn handles(m: usize, n: usize, k: usize, lhs_cs: usize, rhs_cs: usize) -> bool {
    (lhs_cs != 1 || rhs_cs != 1) && k <= MAX_DEPTH && fits(m, n)
}

/// Whether [`matmul`] can take an `m x n` product on this CPU.
pub fn fits(m: usize, n: usize) -> bool {
    m >= MIN_ROWS && n > 0 && n.is_multiple_of(COLS) && avx512()
}

#[cfg(target_arch = "x86_64")]
use crate::fused::avx512;

#[cfg(not(target_arch = "x86_64"))]
fn avx512() -> bool {
    false
}

/// A growable f32 buffer whose working part starts on a 64-byte boundary.
#[derive(Default)]
struct Aligned(Vec<f32>);

impl Aligned {
    /// `n` elements starting at a multiple of 64 bytes (contents unspecified).
    fn get(&mut self, n: usize) -> &mut [f32] {
        if self.0.len() < n + 16 {
            self.0.resize(n + 16, 0.0);
        }
        let skip = self.0.as_ptr().align_offset(64).min(16);
        &mut self.0[skip..skip + n]
    }
}

thread_local! {
    /// The packed right operand and a packed tile of the left operand.
    static PACKED: RefCell<(Aligned, Aligned)> = RefCell::new(Default::default());
}

/// `dst (m x n, row stride dst_rs) = [dst +] lhs (m x k) * rhs (k x n)` with `lhs`, `rhs` as
/// `(data, row stride, column stride)`. Needs [`fits`]`(m, n)` and `k > 0`.
///
/// # Safety
/// The views must lie inside their slices (the last element of each at
/// `(rows - 1) * row stride + (cols - 1) * column stride`), `dst` must hold
/// `(m - 1) * dst_rs + n` elements, and it must not overlap the views.
#[allow(clippy::too_many_arguments)]
pub unsafe fn matmul(
    m: usize,
    n: usize,
    k: usize,
    dst: &mut [f32],
    dst_rs: usize,
    accumulate: bool,
    lhs: (&[f32], usize, usize),
    rhs: (&[f32], usize, usize),
) {
    assert!(fits(m, n) && k > 0);
    #[cfg(target_arch = "x86_64")]
    PACKED.with_borrow_mut(|(pb, pa)| {
        // One spare step of the tile buffer: the transposes store 16 values per step.
        let (pb, pa) = (pb.get(k * n), pa.get((k + 1) * ROWS + 2));
        // SAFETY: `fits` checked the CPU's features; the caller, the views.
        unsafe {
            pack_rhs(k, rhs, pb);
            product((m, n, k), (dst, dst_rs, accumulate), lhs, pb, pa);
        }
    });
    #[cfg(not(target_arch = "x86_64"))]
    unreachable!("no AVX-512 on this architecture");
}

/// `out[j] = column j of the 16 x 16 block whose rows are `rows``.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[inline]
fn transpose16(rows: &[__m512; 16]) -> [__m512; 16] {
    let r = rows;
    // t: pairs of rows interleaved: per 128-bit lane [a0 b0 a1 b1], [a2 b2 a3 b3].
    let mut t = [_mm512_setzero_ps(); 16];
    for p in 0..8 {
        t[2 * p] = _mm512_unpacklo_ps(r[2 * p], r[2 * p + 1]);
        t[2 * p + 1] = _mm512_unpackhi_ps(r[2 * p], r[2 * p + 1]);
    }
    // u[4q + c] (c < 4): rows 4q..4q+4 of columns c, c + 4, c + 8, c + 12 (one per lane).
    let mut u = [_mm512_setzero_ps(); 16];
    for q in 0..4 {
        let t0 = _mm512_castps_pd(t[4 * q]);
        let t1 = _mm512_castps_pd(t[4 * q + 1]);
        let t2 = _mm512_castps_pd(t[4 * q + 2]);
        let t3 = _mm512_castps_pd(t[4 * q + 3]);
        u[4 * q] = _mm512_castpd_ps(_mm512_unpacklo_pd(t0, t2));
        u[4 * q + 1] = _mm512_castpd_ps(_mm512_unpackhi_pd(t0, t2));
        u[4 * q + 2] = _mm512_castpd_ps(_mm512_unpacklo_pd(t1, t3));
        u[4 * q + 3] = _mm512_castpd_ps(_mm512_unpackhi_pd(t1, t3));
    }
    let mut out = [_mm512_setzero_ps(); 16];
    for c in 0..4 {
        // v0: [rows 0-3 col c, rows 0-3 col c+8, rows 4-7 col c, rows 4-7 col c+8]; v1 the
        // same for columns c+4, c+12; v2, v3 for rows 8-15.
        let v0 = _mm512_shuffle_f32x4::<0x88>(u[c], u[4 + c]);
        let v1 = _mm512_shuffle_f32x4::<0xDD>(u[c], u[4 + c]);
        let v2 = _mm512_shuffle_f32x4::<0x88>(u[8 + c], u[12 + c]);
        let v3 = _mm512_shuffle_f32x4::<0xDD>(u[8 + c], u[12 + c]);
        out[c] = _mm512_shuffle_f32x4::<0x88>(v0, v2);
        out[c + 8] = _mm512_shuffle_f32x4::<0xDD>(v0, v2);
        out[c + 4] = _mm512_shuffle_f32x4::<0x88>(v1, v3);
        out[c + 12] = _mm512_shuffle_f32x4::<0xDD>(v1, v3);
    }
    out
}

/// Transposes a block of `rows` (at most 16) rows of 16 values, row `r` at
/// `src[r * src_stride..]`: value `j` of every row goes to `dst[j * dst_stride..][..16]`, in row
/// order, rows past `rows` as zeros (16 values are stored for each `j`).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn transpose_into(src: &[f32], src_stride: usize, rows: usize, dst: &mut [f32], dst_stride: usize) {
    let mut v = [_mm512_setzero_ps(); 16];
    for (r, v) in v.iter_mut().enumerate().take(rows) {
        let at = r * src_stride;
        // SAFETY: 16 values from `at`, inside `src` (the slice checks the range).
        *v = unsafe { _mm512_loadu_ps(src[at..at + 16].as_ptr()) };
    }
    for (j, col) in transpose16(&v).iter().enumerate() {
        let at = j * dst_stride;
        // SAFETY: as above, in `dst`.
        unsafe { _mm512_storeu_ps(dst[at..at + 16].as_mut_ptr(), *col) };
    }
}

/// `pb[panel][kk][t] = rhs[kk, 32 panel + t]`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn pack_rhs(k: usize, (b, brs, bcs): (&[f32], usize, usize), pb: &mut [f32]) {
    for (p, panel) in pb.chunks_exact_mut(k * COLS).enumerate() {
        let c0 = p * COLS;
        let done = if bcs == 1 {
            for (kk, row) in panel.chunks_exact_mut(COLS).enumerate() {
                let from = kk * brs + c0;
                row.copy_from_slice(&b[from..from + COLS]);
            }
            k
        } else if brs == 1 {
            // Columns of the view are contiguous: 16 x 16 blocks (16 columns, 16 steps).
            let blocks = k / 16;
            for half in 0..2 {
                for kb in 0..blocks {
                    let src = &b[(c0 + 16 * half) * bcs + 16 * kb..];
                    let dst = &mut panel[16 * kb * COLS + 16 * half..];
                    transpose_into(src, bcs, 16, dst, COLS);
                }
            }
            16 * blocks
        } else {
            0
        };
        for kk in done..k {
            for t in 0..COLS {
                panel[kk * COLS + t] = b[kk * brs + (c0 + t) * bcs];
            }
        }
    }
}

/// `pa[kk * 14 + r] = lhs[r0 + r, kk]` for the tile's `rows` rows.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn pack_tile(
    k: usize,
    r0: usize,
    rows: usize,
    (a, ars, acs): (&[f32], usize, usize),
    pa: &mut [f32],
) {
    let done = if acs == 1 {
        // Rows of the view are contiguous: 16 steps of every row, transposed in registers;
        // each step's 14 values are stored as 16, the next step's store overwriting the 2
        // extra.
        let blocks = k / 16;
        for kb in 0..blocks {
            let src = &a[r0 * ars + 16 * kb..];
            transpose_into(src, ars, rows, &mut pa[16 * kb * ROWS..], ROWS);
        }
        16 * blocks
    } else if ars == 1 {
        // Columns of the view are contiguous (`a^T`): the tile's values of each step are
        // adjacent; a masked load reads only those.
        let mask = ((1u32 << rows) - 1) as __mmask16;
        for kk in 0..k {
            let from = r0 + kk * acs;
            let v = _mm512_maskz_loadu_ps(mask, a[from..from + rows].as_ptr());
            let at = kk * ROWS;
            _mm512_storeu_ps(pa[at..at + 16].as_mut_ptr(), v);
        }
        k
    } else {
        0
    };
    for kk in done..k {
        for r in 0..rows {
            pa[kk * ROWS + r] = a[(r0 + r) * ars + kk * acs];
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
/// The tiles of `out = (dst, row stride, accumulate)` for the `(m, n, k)` product of `lhs`
/// and the packed right operand `pb`; `pa` holds a tile's packed rows.
unsafe fn product(
    (m, n, k): (usize, usize, usize),
    (dst, dst_rs, accumulate): (&mut [f32], usize, bool),
    lhs: (&[f32], usize, usize),
    pb: &[f32],
    pa: &mut [f32],
) {
    let c = dst.as_mut_ptr();
    let mut r0 = 0;
    while r0 < m {
        let rows = ROWS.min(m - r0);
        pack_tile(k, r0, rows, lhs, pa);
        for p in 0..n / COLS {
            let t = Tile {
                k,
                a: pa.as_ptr(),
                b: pb.as_ptr().add(p * k * COLS),
                c: c.add(r0 * dst_rs + p * COLS),
                c_rs: dst_rs,
                accumulate,
            };
            match rows {
                14 => t.run::<14>(),
                13 => t.run::<13>(),
                12 => t.run::<12>(),
                11 => t.run::<11>(),
                10 => t.run::<10>(),
                9 => t.run::<9>(),
                8 => t.run::<8>(),
                7 => t.run::<7>(),
                6 => t.run::<6>(),
                5 => t.run::<5>(),
                4 => t.run::<4>(),
                3 => t.run::<3>(),
                2 => t.run::<2>(),
                _ => t.run::<1>(),
            }
        }
        r0 += rows;
    }
}

/// One output tile: `a` a packed tile (`[k][14]`), `b` a packed panel (`[k][32]`).
#[cfg(target_arch = "x86_64")]
struct Tile {
    k: usize,
    a: *const f32,
    b: *const f32,
    c: *mut f32,
    c_rs: usize,
    accumulate: bool,
}

#[cfg(target_arch = "x86_64")]
impl Tile {
    /// `R` rows by 32 columns: `c (+)= sum_kk a[kk, :R] b[kk, :]`.
    #[target_feature(enable = "avx512f")]
    #[inline]
    unsafe fn run<const R: usize>(&self) {
        let mut lo = [_mm512_setzero_ps(); R];
        let mut hi = [_mm512_setzero_ps(); R];
        let (mut ak, mut bk) = (self.a, self.b);
        for _ in 0..self.k {
            let b0 = _mm512_load_ps(bk);
            let b1 = _mm512_load_ps(bk.add(16));
            for r in 0..R {
                let x = _mm512_set1_ps(*ak.add(r));
                lo[r] = _mm512_fmadd_ps(x, b0, lo[r]);
                hi[r] = _mm512_fmadd_ps(x, b1, hi[r]);
            }
            ak = ak.add(ROWS);
            bk = bk.add(COLS);
        }
        for r in 0..R {
            let c = self.c.add(r * self.c_rs);
            let (mut v0, mut v1) = (lo[r], hi[r]);
            if self.accumulate {
                v0 = _mm512_add_ps(_mm512_loadu_ps(c), v0);
                v1 = _mm512_add_ps(_mm512_loadu_ps(c.add(16)), v1);
            }
            _mm512_storeu_ps(c, v0);
            _mm512_storeu_ps(c.add(16), v1);
        }
    }
}
