//! AVX-512 f32 matrix products for the fused engine, on one thread, through one entry,
//! [`matmul`] (taking a [`Product`]), for the products [`handles`] accepts:
//! - its tiles, for the backward passes' products with a transposed operand (`a^T dz`, a
//!   layer's weight gradient; `dz W^T`, its input gradient), at least [`MIN_ROWS`] output rows,
//!   a multiple of 32 output columns and an inner dimension of at most [`MAX_DEPTH`]; with the
//!   ReLU mask of `da` applied as the tiles are stored and the bias gradient (`dz`'s column
//!   sums) summed while `dz` is packed ([`Also`]), so neither takes a pass of its own;
//! - its narrow product, for the products with 1 to [`NARROW`] output columns (the critic's
//!   value and the actor's action layers, forward and backward, and the critic's action
//!   columns of the input gradient), which `gemm` vectorises along the output's columns, one
//!   lane of 16 in use for the value layer.
//!
//! Everything else stays on `gemm`: with both operands row-major (the forward passes of hidden
//! layers) `gemm` is as fast or faster (`dexlfd bench matmul`).
//!
//! The tiles are [`ROWS`] rows by 32 columns held in 28 registers:
//! per step of the inner dimension, two aligned loads of the right operand, one broadcast per
//! tile row and 28 fused multiply-adds. Both operands are first copied into 64-byte aligned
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
//! sum differently) by float rounding. The ReLU mask and the column sums give the same bits
//! as the separate passes. `tests/engines.rs` checks both products against a plain loop on
//! every layout and at the edges of their tiles, and the mask and sums against the passes.

#![allow(unsafe_code)] // AVX-512 intrinsics on packed, aligned buffers; each block has its SAFETY note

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

/// Products with at most this many output columns take the narrow product.
pub const NARROW: usize = 4;

/// Whether the engine sends an `m x n x k` product whose operands have these `(row stride,
/// column stride)` to [`matmul`] on this CPU (AVX-512), and so to:
/// - its tiles, when one of the operands is a transposed view or `k` is below 16 (with both
///   row-major, the forward passes, `gemm` is as fast or faster; the value layer's `da = dz w^T` has `k` = 1 and both views row-major),
///   the output's size [`fits`] and `k` is at most [`MAX_DEPTH`];
/// - its narrow product, when the output has 1 to [`NARROW`] columns (a layer of 1-4 outputs:
///   the critic's value, the actor's action, the critic's action columns of the input
///   gradient) and the left operand's rows are contiguous (`a W`, `dz W_c^T`) or, with at
///   least [`MIN_ROWS`] rows, its columns (`a^T dz`, the weight gradient of such a layer).
///   `gemm` vectorises those along the output's columns, so that a value layer uses one lane
///   of 16.
pub fn handles(m: usize, n: usize, k: usize, lhs: (usize, usize), rhs: (usize, usize)) -> bool {
    k > 0 && (tiles_take(m, n, k, lhs, rhs) || narrow_takes(m, n, lhs))
}

fn tiles_take(m: usize, n: usize, k: usize, lhs: (usize, usize), rhs: (usize, usize)) -> bool {
    (lhs.1 != 1 || rhs.1 != 1 || k < 16) && k <= MAX_DEPTH && fits(m, n)
}

fn narrow_takes(m: usize, n: usize, (lhs_rs, lhs_cs): (usize, usize)) -> bool {
    (1..=NARROW).contains(&n)
        && m > 0
        && (lhs_cs == 1 || (lhs_rs == 1 && m >= MIN_ROWS))
        && avx512()
}

/// Whether [`matmul`]'s tiles can take an `m x n` output on this CPU.
pub fn fits(m: usize, n: usize) -> bool {
    m >= MIN_ROWS && n > 0 && n.is_multiple_of(COLS) && avx512()
}

#[cfg(target_arch = "x86_64")]
use crate::nn::fused::avx512;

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

/// A strided view of a matrix: `(data, row stride, column stride)`; its transpose is the same
/// data with the strides swapped.
pub type View<'a> = (&'a [f32], usize, usize);

/// `dst (m x n, row stride rs) = [dst +] lhs (m x k) rhs (k x n)`: the engine's products.
#[derive(Debug)]
pub struct Product<'a> {
    pub m: usize,
    pub n: usize,
    pub k: usize,
    pub lhs: View<'a>,
    pub rhs: View<'a>,
    pub dst: &'a mut [f32],
    pub rs: usize,
    /// Add to `dst` instead of overwriting it.
    pub accumulate: bool,
}

/// What a product does besides `dst (+)= lhs rhs`, in the same pass (the fused engine's
/// backward steps; every field is optional, [`Also::default`] is none of them).
#[derive(Debug, Default)]
pub struct Also<'a> {
    /// Then `dst <- 0` wherever these activations (`dst`'s layout and row stride) are not
    /// positive: the ReLU mask of `da = dz W^T`, applied as each output tile is stored.
    pub relu_of: Option<&'a [f32]>,
    /// `sums (+)=` (with the product's `accumulate`) the column sums of the right operand (`n`
    /// values, each a sum over its rows in order): the bias gradient of `dW = a^T dz`, summed
    /// while `dz` is copied into panels.
    pub rhs_sums: Option<&'a mut [f32]>,
}

impl<'a> Also<'a> {
    /// Only the ReLU mask of these activations.
    pub fn relu(of: &'a [f32]) -> Also<'a> {
        Also {
            relu_of: Some(of),
            rhs_sums: None,
        }
    }

    /// Only the right operand's column sums, into `sums`.
    pub fn sums(into: &'a mut [f32]) -> Also<'a> {
        Also {
            relu_of: None,
            rhs_sums: Some(into),
        }
    }
}

thread_local! {
    /// The packed right operand and a packed tile of the left operand.
    static PACKED: RefCell<(Aligned, Aligned)> = RefCell::new(Default::default());
}

/// `dst (m x n, row stride dst_rs) = [dst +] lhs (m x k) * rhs (k x n)` with `lhs`, `rhs` as
/// `(data, row stride, column stride)`, then what `also` asks. Needs [`handles`], or for the
/// tiles at least [`fits`]`(m, n)` and `k > 0` (their other layouts, for comparisons).
///
/// The narrow product:
/// - left operand row-major (column stride 1): the right operand is first copied as its
///   transpose (`n x k`, per thread); each output value is one dot product of 16-lane partial
///   sums over the inner dimension (4 rows at a time), then summed across lanes;
/// - left operand a transposed view (row stride 1): the output is walked in blocks of 64 rows,
///   each step of the inner dimension adding a row of the left operand's view (4 loads) times
///   the right operand's `n` values (broadcasts), so every output value is one sum in order.
///
/// # Safety
/// The views must lie inside their slices (the last element of each at
/// `(rows - 1) * row stride + (cols - 1) * column stride`), `dst` must hold
/// `(m - 1) * rs + n` elements, and it must not overlap the views.
pub unsafe fn matmul(p: Product, also: Also) {
    let (m, n, k) = (p.m, p.n, p.k);
    // The narrow product where it takes the shape (at most 4 columns), else the tiles (any
    // layout: `handles` is what the engine sends them).
    let narrow_one = k > 0 && narrow_takes(m, n, (p.lhs.1, p.lhs.2));
    assert!(
        narrow_one || (k > 0 && fits(m, n)),
        "a product the kernel does not take"
    );
    if let Some(r) = also.relu_of {
        assert!(r.len() >= (m - 1) * p.rs + n, "ReLU mask too small");
    }
    if let Some(s) = also.rhs_sums.as_deref() {
        assert_eq!(s.len(), n, "column sums of the wrong size");
    }
    if narrow_one {
        // SAFETY: the caller's.
        return unsafe { narrow(p, also) };
    }
    let Product {
        lhs,
        rhs,
        dst,
        rs: dst_rs,
        accumulate,
        ..
    } = p;
    #[cfg(target_arch = "x86_64")]
    PACKED.with_borrow_mut(|(pb, pa)| {
        // One spare step of the tile buffer: the transposes store 16 values per step.
        let (pb, pa) = (pb.get(k * n), pa.get((k + 1) * ROWS + 2));
        let sums = also.rhs_sums.map(|s| (s, accumulate));
        // SAFETY: `fits` checked the CPU's features; the caller, the views.
        unsafe {
            pack_rhs(k, rhs, pb, sums);
            let out = (dst, dst_rs, accumulate, also.relu_of);
            product((m, n, k), out, lhs, pb, pa);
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

/// `pb[panel][kk][t] = rhs[kk, 32 panel + t]`; with `sums = Some((s, add))`, also
/// `s (+)= rhs`'s column sums.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn pack_rhs(
    k: usize,
    (b, brs, bcs): (&[f32], usize, usize),
    pb: &mut [f32],
    mut sums: Option<(&mut [f32], bool)>,
) {
    for (p, panel) in pb.chunks_exact_mut(k * COLS).enumerate() {
        let c0 = p * COLS;
        let done = if bcs == 1 {
            let mut sum = [_mm512_setzero_ps(); 2];
            if let Some((s, true)) = sums.as_mut() {
                sum = [0, 16].map(|h| _mm512_loadu_ps(s[c0 + h..c0 + h + 16].as_ptr()));
            }
            for (kk, row) in panel.chunks_exact_mut(COLS).enumerate() {
                let from = kk * brs + c0;
                let v = [0, 16].map(|h| _mm512_loadu_ps(b[from + h..from + h + 16].as_ptr()));
                _mm512_store_ps(row.as_mut_ptr(), v[0]);
                _mm512_store_ps(row.as_mut_ptr().add(16), v[1]);
                sum = [_mm512_add_ps(sum[0], v[0]), _mm512_add_ps(sum[1], v[1])];
            }
            if let Some((s, _)) = sums.as_mut() {
                _mm512_storeu_ps(s[c0..c0 + 16].as_mut_ptr(), sum[0]);
                _mm512_storeu_ps(s[c0 + 16..c0 + 32].as_mut_ptr(), sum[1]);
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
        if bcs != 1 {
            // The sums of a transposed view (the engine does not ask for them).
            if let Some((s, add)) = sums.as_mut() {
                let view = (&b[c0 * bcs..], brs, bcs);
                crate::nn::fused::rhs_column_sums(&mut s[c0..c0 + COLS], k, view, *add);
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
/// The tiles of `out = (dst, row stride, accumulate, ReLU mask)` for the `(m, n, k)` product
/// of `lhs` and the packed right operand `pb`; `pa` holds a tile's packed rows.
unsafe fn product(
    (m, n, k): (usize, usize, usize),
    (dst, dst_rs, accumulate, relu_of): (&mut [f32], usize, bool, Option<&[f32]>),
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
                relu: relu_of.map_or(std::ptr::null(), |r| r.as_ptr().add(r0 * dst_rs + p * COLS)),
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
    /// The ReLU mask's values at `c` (same row stride), or null.
    relu: *const f32,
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
            if !self.relu.is_null() {
                // 0 (+0.0) where the activation is not above 0, as `fused`'s ReLU mask.
                let a = self.relu.add(r * self.c_rs);
                let zero = _mm512_setzero_ps();
                let keep0 = _mm512_cmp_ps_mask::<_CMP_GT_OQ>(_mm512_loadu_ps(a), zero);
                let keep1 = _mm512_cmp_ps_mask::<_CMP_GT_OQ>(_mm512_loadu_ps(a.add(16)), zero);
                v0 = _mm512_maskz_mov_ps(keep0, v0);
                v1 = _mm512_maskz_mov_ps(keep1, v1);
            }
            _mm512_storeu_ps(c, v0);
            _mm512_storeu_ps(c.add(16), v1);
        }
    }
}

/// [`matmul`]'s narrow product (see there), checked by it.
unsafe fn narrow(p: Product, also: Also) {
    let (m, n, k, lhs, rhs, accumulate) = (p.m, p.n, p.k, p.lhs, p.rhs, p.accumulate);
    if let Some(sums) = also.rhs_sums {
        crate::nn::fused::rhs_column_sums(sums, k, rhs, accumulate);
    }
    #[cfg(target_arch = "x86_64")]
    {
        let out = (p.dst, p.rs, accumulate, also.relu_of);
        // SAFETY: `handles` checked the CPU's features; the caller, the views.
        unsafe {
            if lhs.2 == 1 {
                PACKED.with_borrow_mut(|(pb, _)| {
                    let bt = pb.get(n * k);
                    for (j, col) in bt.chunks_exact_mut(k).enumerate() {
                        for (kk, v) in col.iter_mut().enumerate() {
                            *v = rhs.0[kk * rhs.1 + j * rhs.2];
                        }
                    }
                    match n {
                        1 => dots::<1>(m, k, out, lhs, bt),
                        2 => dots::<2>(m, k, out, lhs, bt),
                        3 => dots::<3>(m, k, out, lhs, bt),
                        _ => dots::<4>(m, k, out, lhs, bt),
                    }
                })
            } else {
                match n {
                    1 => outer_sums::<1>(m, k, out, lhs, rhs),
                    2 => outer_sums::<2>(m, k, out, lhs, rhs),
                    3 => outer_sums::<3>(m, k, out, lhs, rhs),
                    _ => outer_sums::<4>(m, k, out, lhs, rhs),
                }
            }
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    unreachable!("no AVX-512 on this architecture");
}

/// `dst[at] (+)= s`, then 0 where the ReLU mask's value at `at` is not above 0 (as `fused`'s
/// mask: NaN included).
#[inline(always)]
fn put((dst, accumulate, relu_of): (&mut [f32], bool, Option<&[f32]>), at: usize, s: f32) {
    let v = if accumulate { dst[at] + s } else { s };
    let keep = relu_of.is_none_or(|r| r[at] > 0.0);
    dst[at] = if keep { v } else { 0.0 };
}

/// The mask of the first `len.min(16)` lanes.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn lanes(len: usize) -> __mmask16 {
    if len >= 16 {
        0xffff
    } else {
        ((1u32 << len) - 1) as __mmask16
    }
}

/// `out[r, j] = lhs[r, :] . bt[j, :]` for `N` columns, `lhs` with contiguous rows.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn dots<const N: usize>(
    m: usize,
    k: usize,
    (dst, dst_rs, accumulate, relu_of): (&mut [f32], usize, bool, Option<&[f32]>),
    (a, ars, _): (&[f32], usize, usize),
    bt: &[f32],
) {
    const R: usize = 4;
    let steps = k.div_ceil(16);
    for r0 in (0..m).step_by(R) {
        // Past the last row, the rows repeat the last one; their sums are not stored.
        let row: [*const f32; R] = std::array::from_fn(|rr| {
            // SAFETY: a row of the view starts inside `a` (the caller).
            unsafe { a.as_ptr().add((r0 + rr).min(m - 1) * ars) }
        });
        let mut acc = [[_mm512_setzero_ps(); N]; R];
        for s in 0..steps {
            let mask = lanes(k - 16 * s);
            // SAFETY: the masked lanes are inside row `r` (`k` values) and `bt` (`N x k`).
            let b: [__m512; N] = std::array::from_fn(|j| unsafe {
                _mm512_maskz_loadu_ps(mask, bt.as_ptr().add(j * k + 16 * s))
            });
            for (rr, acc) in acc.iter_mut().enumerate() {
                // SAFETY: the masked lanes are inside row `rr` (`k` values), which the caller's rows hold.
                let x = unsafe { _mm512_maskz_loadu_ps(mask, row[rr].add(16 * s)) };
                for j in 0..N {
                    acc[j] = _mm512_fmadd_ps(x, b[j], acc[j]);
                }
            }
        }
        for (rr, acc) in acc.iter().enumerate().take(m - r0) {
            for (j, &v) in acc.iter().enumerate() {
                let at = (r0 + rr) * dst_rs + j;
                put(
                    (&mut *dst, accumulate, relu_of),
                    at,
                    _mm512_reduce_add_ps(v),
                );
            }
        }
    }
}

/// `out[i, j] = sum_kk lhs[i, kk] rhs[kk, j]` for `N` columns, `lhs` a transposed view
/// (`lhs[i, kk]` at `i + kk * acs`): blocks of 64 output rows in `4 x N` registers.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn outer_sums<const N: usize>(
    m: usize,
    k: usize,
    (dst, dst_rs, accumulate, relu_of): (&mut [f32], usize, bool, Option<&[f32]>),
    (a, _, acs): (&[f32], usize, usize),
    (b, brs, bcs): (&[f32], usize, usize),
) {
    const V: usize = 4;
    for i0 in (0..m).step_by(16 * V) {
        let mask: [__mmask16; V] = std::array::from_fn(|v| lanes((m - i0).saturating_sub(16 * v)));
        let mut acc = [[_mm512_setzero_ps(); N]; V];
        for kk in 0..k {
            let base = a.as_ptr().wrapping_add(kk * acs + i0);
            // SAFETY: the masked lanes are rows `i0..m` of column `kk` of the view.
            let x: [__m512; V] = std::array::from_fn(|v| unsafe {
                _mm512_maskz_loadu_ps(mask[v], base.wrapping_add(16 * v))
            });
            for j in 0..N {
                let y = _mm512_set1_ps(b[kk * brs + j * bcs]);
                for v in 0..V {
                    acc[v][j] = _mm512_fmadd_ps(x[v], y, acc[v][j]);
                }
            }
        }
        let mut lane = [0.0f32; 16];
        for (v, acc) in acc.iter().enumerate() {
            let rows = (m - i0).saturating_sub(16 * v).min(16);
            for (j, &s) in acc.iter().enumerate() {
                // SAFETY: 16 values into the local array.
                unsafe { _mm512_storeu_ps(lane.as_mut_ptr(), s) };
                for (t, &s) in lane.iter().enumerate().take(rows) {
                    let at = (i0 + 16 * v + t) * dst_rs + j;
                    put((&mut *dst, accumulate, relu_of), at, s);
                }
            }
        }
    }
}
