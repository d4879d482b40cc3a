//! The fused MLP engine: ReLU MLPs with hand-written backward passes on one contiguous f32
//! buffer per network, for the shapes DDPG trains (a few hidden layers of 64-256, batches of
//! 128-512).
//!
//! An autodiff tensor library runs such an update as a few hundred small tensor operations,
//! each allocating its output and recording a graph node; at these sizes that overhead costs
//! more than the matrix products (burn, the engine dexlfd had beside this one until d918aaa,
//! did: BENCHMARKS.md). Here a network is `[W_1, b_1, W_2, b_2, ...]` in one `Vec<f32>` (`W_l`
//! is `[d_in, d_out]` row-major, as [`LayerParams`] holds it), its Adam moments are two more buffers of the same
//! layout, and a [`Cache`] holds the activations of the last forward pass, sized once for the
//! largest batch seen, so the passes on one thread allocate nothing up to [`CHUNK_ROWS`] rows
//! (a larger or split pass only a few lists of slices):
//!
//! - forward: `gemm` writes each layer's product `a W`, and one pass over it adds the bias
//!   and applies ReLU;
//! - backward: `dW = a^T dz` and `da = dz W^T` are products on transposed views (strides,
//!   no copies); on AVX-512 CPUs [`crate::kernel`] takes them, summing the bias gradient while
//!   it packs `dz` and applying the ReLU mask (`a > 0`) as it stores `da` (elsewhere both are a
//!   pass each after `gemm`); the input gradient can be limited to a range of input columns
//!   (the critic's action columns in the actor's step) and the weight gradients skipped (a
//!   frozen network);
//! - products with 1-4 output columns (the value and action layers) go to the kernel's
//!   narrow product on AVX-512 CPUs;
//! - a pass over more than [`CHUNK_ROWS`] rows (the thesis's batch of 5120) takes them
//!   through every layer in chunks of at most that many, the chunks' weight gradients added
//!   up, so that a chunk's activations stay in the core's L2 cache from one layer to the next;
//! - Adam (`p -= lr m c / (sqrt(v) + eps sqrt(1 - b2^t))` with `c = sqrt(1 - b2^t) / (1 -
//!   b1^t)`, epsilon 1e-8 as in baselines and PyTorch) and Polyak averaging are single loops.
//!
//! The oracle is NumPy: `tests/reference.rs` checks every loss's update (critic, actor, BC with
//! the Q-filter, the discriminator with its gradient penalty, PL-CGS's classifier) against
//! `python/tests/ddpg_reference.py`.

use std::ops::Range;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use crate::kernel::{Also, Product, View};
use crate::nets::LayerParams;

/// Threads for the fused engine's passes (1, the default: one trainer per core is what the
/// studies run; see [`set_threads`]).
static THREADS: AtomicUsize = AtomicUsize::new(1);

/// Passes (and the gradient penalty's products) below this many multiply-adds stay on one
/// thread even with [`set_threads`] above 1: splitting them costs more than it gains
/// (the threshold at which gemm itself starts threads).
const PARALLEL_MIN_MACS: usize = 192 * 192 * 192;

/// Sets the threads of the fused engine for the whole process (as `torch.set_num_threads`
/// does): 1 runs everything on the calling thread; `n` shares each large forward and
/// backward pass (at least 192^3 multiply-adds: the thesis's batch of 5120) between the
/// calling thread and `n - 1` worker threads kept for the process. A forward pass's chunks of
/// rows ([`CHUNK_ROWS`], or one piece per thread if there are fewer) go to whichever thread
/// is free next; a backward pass's rows are cut into `n` blocks, each walked in chunks on a
/// thread of its own, the blocks' weight gradients added at the end (so that they are summed
/// in the same order in every run). The gradient penalty's products are split one by one.
/// Results do not depend on it beyond float rounding. 0 is read as 1.
pub fn set_threads(n: usize) {
    THREADS.store(n.max(1), Ordering::Relaxed);
}

/// The engine's worker threads: [`set_threads`] less one (the calling thread does its share
/// of every split pass itself), started at the first split pass and kept, so a pass wakes
/// threads that are already there instead of starting and joining its own.
static WORKERS: Mutex<Option<Arc<rayon::ThreadPool>>> = Mutex::new(None);

/// Runs `op` on the calling thread with a scope whose spawned jobs run on the engine's
/// worker threads ([`WORKERS`], resized to [`set_threads`] less one if that changed);
/// returns when `op` and every job it spawned have finished.
fn with_workers<'s>(op: impl FnOnce(&rayon::Scope<'s>)) {
    let want = threads().saturating_sub(1).max(1);
    let pool = {
        let mut workers = WORKERS.lock().unwrap_or_else(|e| e.into_inner());
        match workers.as_ref() {
            Some(p) if p.current_num_threads() == want => Arc::clone(p),
            _ => {
                let p = rayon::ThreadPoolBuilder::new()
                    .num_threads(want)
                    .thread_name(|i| format!("dexlfd-fused-{i}"))
                    .build()
                    .map(Arc::new)
                    .expect("could not start the fused engine's worker threads");
                *workers = Some(Arc::clone(&p));
                p
            }
        }
    };
    pool.in_place_scope(op);
}

/// The threads set by [`set_threads`].
pub fn threads() -> usize {
    THREADS.load(Ordering::Relaxed)
}

/// Whether products the [`crate::kernel`] handles go to it (the default) or all to the `gemm`
/// crate (see [`set_own_kernel`]).
static OWN_KERNEL: AtomicBool = AtomicBool::new(true);

/// Sends the products [`crate::kernel::handles`] (the weight and input gradients of hidden
/// layers at batches up to 512, and every product with 1-4 output columns) to
/// [`crate::kernel`] (`true`, the default, on CPUs with AVX-512), with the ReLU masks and bias
/// gradients in its pass, or every product to the `gemm` crate with those in passes of their
/// own (`false`; what other CPUs always run): for benchmarks that compare the two. For the
/// whole process.
pub fn set_own_kernel(on: bool) {
    OWN_KERNEL.store(on, Ordering::Relaxed);
}

/// `p`'s product (`dst (+)= lhs rhs` on strided views, so transposes cost nothing), then what
/// `also` asks (a ReLU mask, the right operand's column sums). With [`set_threads`] above 1,
/// a large product's output rows are split into that many blocks, the last computed on the
/// calling thread and the others on the engine's worker threads (`lhs`'s rows and the mask's
/// with it; `rhs` is shared).
fn mm(p: Product, also: Also) {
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

/// [`mm`] on the calling thread: on [`crate::kernel`] when `own` and the kernel handles the
/// product (its tiles, or its narrow products of 1-4 columns), else on `gemm`, then `also`
/// in passes of its own. The blocks of a product split across threads stay on `gemm` (`own`
/// false): each worker thread would fill packing buffers of its own, the whole right operand
/// each (5 MB for a weight gradient at the thesis's batch of 5120).
fn mm_serial(p: Product, also: Also, own: bool) {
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
        && crate::kernel::handles(m, n, k, (lhs.1, lhs.2), (rhs.1, rhs.2))
    {
        // SAFETY: as for `gemm` below.
        unsafe { crate::kernel::matmul(p, also) };
        return;
    }
    // SAFETY: the three views stay inside their slices (asserted above), and `dst` is borrowed
    // mutably, so it aliases neither input.
    unsafe {
        crate::nets::gemm_f32(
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
/// [`crate::kernel`]).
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
    fn relu_mask(v: &mut [f32], a: &[f32]) {
        for (v, &x) in v.iter_mut().zip(a) {
            let keep = ((x > 0.0) as u32).wrapping_neg();
            *v = f32::from_bits(v.to_bits() & keep);
        }
    }
}

wide_fn! {
    /// `z <- z + b` on every row of `z` (rows of `b.len()`), then `max(., 0)` if `relu`.
    fn add_bias(z: &mut [f32], b: &[f32], relu: bool) {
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
    fn column_sums(gb: &mut [f32], g: &[f32], add: bool) {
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
    fn adam_step(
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
    fn polyak_step(t: &mut [f32], o: &[f32], p: f32, q: f32) {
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
/// subnormal costs this CPU a microcode assist. Measured (BENCHMARKS.md, 2026-12-17 evening):
/// Adam went from 3% of the update time to 29% after 1,200 updates. Flushing changes a step by
/// less than float rounding: with `v` below 1.2e-38, `sqrt(v)` is below 1.1e-19 against an
/// epsilon term of at least 1e-8 sqrt(1 - 0.999) = 3.2e-10, and an `m` below 1.2e-38 moves a
/// parameter by under 4e-29 lr.
#[inline(always)]
fn flush_subnormal(x: f32) -> f32 {
    let keep = ((x.abs() >= f32::MIN_POSITIVE) as u32).wrapping_neg();
    f32::from_bits(x.to_bits() & keep)
}

/// Rows a pass takes through every layer at a time, so that each layer's activations and
/// gradients of those rows stay in the core's L2 cache between layers (256 x 256 f32 is
/// 256 KB); a pass over more rows (the thesis's batch of 5120) walks them in chunks of at most
/// this many, the weight gradients of each chunk added to the first one's.
pub const CHUNK_ROWS: usize = 256;

/// The rows of each of the fewest chunks of at most `most` rows, as equal as they can be, that
/// `rows` rows split into (the last chunk may hold fewer); at least 1.
fn chunk_size(rows: usize, most: usize) -> usize {
    rows.div_ceil(rows.div_ceil(most.max(1)).max(1)).max(1)
}

/// `(first row, rows)` of the chunks of at most [`CHUNK_ROWS`] rows, as equal as they can be,
/// that a pass over `rows` rows walks (one chunk, `(0, rows)`, up to [`CHUNK_ROWS`]).
fn chunks(rows: usize) -> impl Iterator<Item = (usize, usize)> {
    let size = chunk_size(rows, CHUNK_ROWS);
    (0..rows.div_ceil(size).max(1)).map(move |c| (c * size, size.min(rows - c * size)))
}

/// Grows `v` to at least `n` elements (never shrinks, so buffers settle at the largest batch).
fn ensure(v: &mut Vec<f32>, n: usize) {
    if v.len() < n {
        v.resize(n, 0.0);
    }
}

/// A ReLU MLP (linear output) as one parameter buffer.
#[derive(Debug, Clone, PartialEq)]
pub struct Net {
    /// `[input, hidden..., output]`.
    pub sizes: Vec<usize>,
    /// `[W_1, b_1, W_2, b_2, ...]`.
    pub params: Vec<f32>,
    /// Where `W_l` starts (`b_l` follows it).
    offsets: Vec<usize>,
}

impl Net {
    /// The network with exactly these layers' parameters.
    pub fn from_layers(layers: &[LayerParams]) -> Net {
        let mut sizes = vec![layers.first().map(|l| l.d_in).unwrap_or(0)];
        let mut params = Vec::new();
        let mut offsets = Vec::new();
        for l in layers {
            assert_eq!(l.weight.len(), l.d_in * l.d_out, "weight of the wrong size");
            assert_eq!(l.bias.len(), l.d_out, "bias of the wrong size");
            offsets.push(params.len());
            params.extend_from_slice(&l.weight);
            params.extend_from_slice(&l.bias);
            sizes.push(l.d_out);
        }
        Net {
            sizes,
            params,
            offsets,
        }
    }

    /// The layers' parameters.
    pub fn layers(&self) -> Vec<LayerParams> {
        (0..self.depth())
            .map(|l| {
                let (w, b) = self.wb(l);
                LayerParams {
                    d_in: self.sizes[l],
                    d_out: self.sizes[l + 1],
                    weight: w.to_vec(),
                    bias: b.to_vec(),
                }
            })
            .collect()
    }

    /// The same shape with another parameter buffer (a gradient, to read it as layers).
    pub fn with_params(&self, params: Vec<f32>) -> Net {
        assert_eq!(params.len(), self.params.len(), "buffer of the wrong size");
        Net {
            params,
            ..self.clone()
        }
    }

    /// Layers (weight matrices).
    pub fn depth(&self) -> usize {
        self.sizes.len() - 1
    }

    pub fn d_in(&self) -> usize {
        self.sizes[0]
    }

    pub fn d_out(&self) -> usize {
        self.sizes[self.depth()]
    }

    /// Weight and bias of layer `l` (0-based).
    fn wb(&self, l: usize) -> (&[f32], &[f32]) {
        let (i, o) = (self.sizes[l], self.sizes[l + 1]);
        let w0 = self.offsets[l];
        (
            &self.params[w0..w0 + i * o],
            &self.params[w0 + i * o..w0 + i * o + o],
        )
    }

    /// Forward pass over `rows` rows of `x`; the activations stay in `cache` for
    /// [`Net::backward`], and the output is `cache.output()`. Each chunk of at most
    /// [`CHUNK_ROWS`] rows is taken through every layer in turn; with [`set_threads`] above 1
    /// and a large pass, the chunks (or one piece of rows per thread, if there are fewer) go to
    /// the calling thread and the engine's workers as they come free (the rows of a forward
    /// pass are independent, so which thread takes a chunk changes nothing).
    pub fn forward(&self, x: &[f32], rows: usize, cache: &mut Cache) {
        let d0 = self.d_in();
        assert_eq!(x.len(), rows * d0, "input of the wrong size");
        cache.acts.resize_with(self.depth() + 1, Vec::new);
        cache.rows = rows;
        for (l, a) in cache.acts.iter_mut().enumerate() {
            ensure(a, rows * self.sizes[l]);
        }
        cache.acts[0][..rows * d0].copy_from_slice(x);
        let Some(block) = self.row_block(rows) else {
            return self.forward_rows(&mut cache.acts, rows);
        };
        // Each layer's activations cut into the same pieces of rows (the chunks one thread
        // would walk, or one piece per thread if there are fewer chunks); each thread takes the
        // next piece left, so that a thread slowed down (the machine is shared) does fewer.
        let piece = chunk_size(rows, CHUNK_ROWS.min(block));
        let mut work: Vec<(usize, Vec<&mut [f32]>)> = (0..rows.div_ceil(piece))
            .map(|p| (piece.min(rows - p * piece), Vec::new()))
            .collect();
        for (l, a) in cache.acts.iter_mut().enumerate() {
            let w = self.sizes[l];
            for (p, rows_of_p) in a[..rows * w].chunks_mut(piece * w).enumerate() {
                work[p].1.push(rows_of_p);
            }
        }
        let takers = threads().min(work.len());
        let work = Mutex::new(work.into_iter());
        let take = || loop {
            // The lock is held only to take the next piece.
            let next = work.lock().unwrap_or_else(|e| e.into_inner()).next();
            let Some((n, mut acts)) = next else { break };
            self.forward_chunk(&mut acts, n);
        };
        with_workers(|scope| {
            for _ in 1..takers {
                scope.spawn(|_| take());
            }
            take();
        });
    }

    /// The size of the blocks of rows a pass over `rows` rows is split into, one per thread
    /// of [`set_threads`], or `None`: the pass runs on the calling thread (one thread, or a
    /// pass below [`PARALLEL_MIN_MACS`]).
    fn row_block(&self, rows: usize) -> Option<usize> {
        let threads = threads();
        let macs: usize = self.sizes.windows(2).map(|w| w[0] * w[1]).sum();
        let split =
            threads >= 2 && rows >= 2 * threads && rows.saturating_mul(macs) >= PARALLEL_MIN_MACS;
        split.then(|| rows.div_ceil(threads))
    }

    /// Rows `r0 .. r0 + n` of every layer's activations in `acts`.
    fn rows_of<'a>(&self, acts: &[&'a [f32]], r0: usize, n: usize) -> Vec<&'a [f32]> {
        (acts.iter().zip(&self.sizes))
            .map(|(a, &w)| &a[r0 * w..(r0 + n) * w])
            .collect()
    }

    /// [`Net::forward`] on the calling thread for `rows` rows: `acts[l]` holds (at least)
    /// those rows of layer `l`'s activations, `acts[0]` the input; more than [`CHUNK_ROWS`]
    /// rows are taken through every layer in [`chunks`].
    fn forward_rows<A: AsMut<[f32]>>(&self, acts: &mut [A], rows: usize) {
        if rows <= CHUNK_ROWS {
            return self.forward_chunk(acts, rows);
        }
        for (r0, n) in chunks(rows) {
            let mut sub: Vec<&mut [f32]> = (acts.iter_mut().zip(&self.sizes))
                .map(|(a, &w)| &mut a.as_mut()[r0 * w..(r0 + n) * w])
                .collect();
            self.forward_chunk(&mut sub, n);
        }
    }

    /// One chunk of [`Net::forward_rows`]: `acts[l]` holds (at least) those rows of layer
    /// `l`'s activations, `acts[0]` the input.
    fn forward_chunk<A: AsMut<[f32]>>(&self, acts: &mut [A], rows: usize) {
        for l in 0..self.depth() {
            let (i, o) = (self.sizes[l], self.sizes[l + 1]);
            let (w, b) = self.wb(l);
            let (done, rest) = acts.split_at_mut(l + 1);
            let (a, z) = (
                &done[l].as_mut()[..rows * i],
                &mut rest[0].as_mut()[..rows * o],
            );
            let p = Product {
                m: rows,
                n: o,
                k: i,
                dst: z,
                rs: o,
                accumulate: false,
                lhs: (a, i, 1),
                rhs: (w, o, 1),
            };
            mm_serial(p, Also::default(), true);
            // The bias, and ReLU on hidden layers, in one pass over the product.
            add_bias(z, b, l + 1 < self.depth());
        }
    }

    /// Backward pass from `dout` (`rows x d_out`, the loss's gradient at the output of the
    /// last [`Net::forward`] in `cache`). Adds the weight and bias gradients to `grads` (the
    /// parameter buffer's layout) unless it is `None`; with `dx = Some((cols, out))`, writes
    /// the gradient with respect to the input columns `cols` into `out` (`rows x cols.len()`).
    pub fn backward(
        &self,
        cache: &mut Cache,
        dout: &[f32],
        grads: Option<&mut [f32]>,
        dx: Option<(Range<usize>, &mut Vec<f32>)>,
    ) {
        self.backward_into(cache, dout, grads, dx, true)
    }

    /// [`Net::backward`] writing the gradients into `grads` instead of adding them: the same
    /// values as zeroing `grads` first, without the pass that zeroes it.
    pub fn backward_fresh(
        &self,
        cache: &mut Cache,
        dout: &[f32],
        grads: &mut [f32],
        dx: Option<(Range<usize>, &mut Vec<f32>)>,
    ) {
        self.backward_into(cache, dout, Some(grads), dx, false)
    }

    fn backward_into(
        &self,
        cache: &mut Cache,
        dout: &[f32],
        mut grads: Option<&mut [f32]>,
        dx: Option<(Range<usize>, &mut Vec<f32>)>,
        add: bool,
    ) {
        let rows = cache.rows;
        let d_out = self.d_out();
        assert_eq!(
            dout.len(),
            rows * d_out,
            "output gradient of the wrong size"
        );
        if let Some(g) = grads.as_deref() {
            assert_eq!(
                g.len(),
                self.params.len(),
                "gradient buffer of the wrong size"
            );
        }
        let Cache {
            acts,
            dz,
            da,
            blocks,
            ..
        } = cache;
        let dx = dx.map(|(cols, out)| {
            let nc = cols.len();
            ensure(out, rows * nc);
            (cols, &mut out[..rows * nc])
        });
        let Some(block) = self.row_block(rows) else {
            return self.backward_rows(acts, dout, (dz, da), grads, dx, add);
        };
        // Blocks of rows, each taken down every layer on a thread of its own (the first on the
        // calling thread, the others on the engine's workers); the first block's weight
        // gradients go into `grads`, the others' into buffers of their own, added after.
        let acts: Vec<&[f32]> = acts.iter().map(|a| &a[..]).collect();
        let others = rows.div_ceil(block) - 1;
        blocks.resize_with(others, Default::default);
        let has_grads = grads.is_some();
        with_workers(|scope| {
            let (cols, out) = dx.unzip();
            let cols = cols.unwrap_or(0..0);
            // The input gradient's rows, cut like the blocks (nothing to write without columns).
            let mut outs = out
                .filter(|_| !cols.is_empty())
                .map(|o| o.chunks_mut(block * cols.len()));
            let mut next_dx = || {
                outs.as_mut()
                    .and_then(Iterator::next)
                    .map(|o| (cols.clone(), o))
            };
            let mine = next_dx();
            for (t, b) in blocks.iter_mut().enumerate() {
                let dx = next_dx();
                self.spawn_block(scope, &acts, dout, b, (t + 1, block, rows), has_grads, dx);
            }
            let dout = &dout[..block * d_out];
            let acts = self.rows_of(&acts, 0, block);
            self.backward_rows(&acts, dout, (dz, da), grads.as_deref_mut(), mine, add);
        });
        if let Some(g) = grads {
            for b in blocks.iter() {
                for (x, y) in g.iter_mut().zip(&b.grads) {
                    *x += y;
                }
            }
        }
    }

    /// Spawns block `t` (rows `t * block ..`, of `rows`) of a split backward pass on `scope`.
    #[allow(clippy::too_many_arguments)]
    fn spawn_block<'e>(
        &'e self,
        scope: &rayon::Scope<'e>,
        acts: &[&'e [f32]],
        dout: &'e [f32],
        b: &'e mut Block,
        (t, block, rows): (usize, usize, usize),
        has_grads: bool,
        dx: Option<(Range<usize>, &'e mut [f32])>,
    ) {
        let (r0, n) = (t * block, block.min(rows - t * block));
        let acts = self.rows_of(acts, r0, n);
        let d_out = self.d_out();
        let dout = &dout[r0 * d_out..(r0 + n) * d_out];
        if has_grads {
            ensure(&mut b.grads, self.params.len());
        }
        let Block { dz, da, grads } = b;
        let grads = has_grads.then(|| &mut grads[..self.params.len()]);
        scope.spawn(move |_| self.backward_rows(&acts, dout, (dz, da), grads, dx, false));
    }

    /// [`Net::backward_into`] on the calling thread for the rows of `acts` (layer `l`'s
    /// activations of those rows; `dout` their output gradient), with `dz` and `da` as scratch;
    /// more than [`CHUNK_ROWS`] rows are taken through every layer in [`chunks`], the weight
    /// gradients of each chunk past the first added to the ones before.
    fn backward_rows<A: AsRef<[f32]>>(
        &self,
        acts: &[A],
        dout: &[f32],
        (dz, da): (&mut Vec<f32>, &mut Vec<f32>),
        mut grads: Option<&mut [f32]>,
        mut dx: Option<(Range<usize>, &mut [f32])>,
        add: bool,
    ) {
        let d_out = self.d_out();
        let rows = dout.len() / d_out;
        if rows <= CHUNK_ROWS {
            return self.backward_chunk(acts, dout, (dz, da), grads, dx, add);
        }
        let acts: Vec<&[f32]> = acts.iter().map(|a| a.as_ref()).collect();
        for (c, (r0, n)) in chunks(rows).enumerate() {
            let sub = self.rows_of(&acts, r0, n);
            let dout = &dout[r0 * d_out..(r0 + n) * d_out];
            let dx = dx.as_mut().map(|(cols, out)| {
                let nc = cols.len();
                (cols.clone(), &mut out[r0 * nc..(r0 + n) * nc])
            });
            let add = add || c > 0;
            self.backward_chunk(&sub, dout, (dz, da), grads.as_deref_mut(), dx, add);
        }
    }

    /// One chunk of [`Net::backward_rows`] (the same arguments).
    fn backward_chunk<A: AsRef<[f32]>>(
        &self,
        acts: &[A],
        dout: &[f32],
        (dz, da): (&mut Vec<f32>, &mut Vec<f32>),
        mut grads: Option<&mut [f32]>,
        mut dx: Option<(Range<usize>, &mut [f32])>,
        add: bool,
    ) {
        let rows = dout.len() / self.d_out();
        ensure(dz, dout.len());
        dz[..dout.len()].copy_from_slice(dout);
        for l in (0..self.depth()).rev() {
            let (i, o) = (self.sizes[l], self.sizes[l + 1]);
            let (w, _) = self.wb(l);
            let a = &acts[l].as_ref()[..rows * i];
            let g = &dz[..rows * o];
            if let Some(grads) = grads.as_deref_mut() {
                let w0 = self.offsets[l];
                let (gw, gb) = grads[w0..w0 + i * o + o].split_at_mut(i * o);
                // dW (+)= a^T dz: a^T is a's transposed view (row stride 1, column stride i);
                // the bias gradient is dz's column sums.
                let p = Product {
                    m: i,
                    n: o,
                    k: rows,
                    dst: gw,
                    rs: o,
                    accumulate: add,
                    lhs: (a, 1, i),
                    rhs: (g, o, 1),
                };
                mm_serial(p, Also::sums(gb), true);
            }
            // The input gradient of the `n` input columns whose rows of W are `w_rows`:
            // `dst = dz w_rows^T` (a transposed view: row stride 1, column stride o).
            let input_grad = |w_rows: &[f32], n: usize, dst: &mut [f32], also: Also| {
                let p = Product {
                    m: rows,
                    n,
                    k: o,
                    dst: &mut dst[..rows * n],
                    rs: n,
                    accumulate: false,
                    lhs: (g, o, 1),
                    rhs: (w_rows, 1, o),
                };
                mm_serial(p, also, true);
            };
            if l > 0 {
                // da = dz W^T, masked by ReLU.
                ensure(da, rows * i);
                input_grad(w, i, da, Also::relu(a));
                std::mem::swap(dz, da);
            } else if let Some((cols, out)) = dx.take() {
                // Only the rows of W^T for these input columns: W's rows `cols`.
                input_grad(
                    &w[cols.start * o..cols.end * o],
                    cols.len(),
                    out,
                    Also::default(),
                );
            }
        }
    }

    /// `self <- polyak * self + (1 - polyak) * online` (target networks).
    pub fn polyak_toward(&mut self, online: &Net, polyak: f64) {
        assert_eq!(self.params.len(), online.params.len());
        polyak_step(
            &mut self.params,
            &online.params,
            polyak as f32,
            (1.0 - polyak) as f32,
        );
    }
}

/// Activations of a forward pass and the backward pass's scratch.
#[derive(Debug, Clone, Default)]
pub struct Cache {
    rows: usize,
    /// `acts[0]` the input, `acts[l]` layer `l`'s output (after ReLU for hidden layers).
    acts: Vec<Vec<f32>>,
    dz: Vec<f32>,
    da: Vec<f32>,
    /// The scratch of a backward pass's blocks of rows past the first ([`set_threads`]).
    blocks: Vec<Block>,
}

/// One block of rows of a backward pass split across threads: its scratch and its weight
/// gradients.
#[derive(Debug, Clone, Default)]
struct Block {
    dz: Vec<f32>,
    da: Vec<f32>,
    grads: Vec<f32>,
}

impl Cache {
    /// The output of the last forward pass, `rows x d_out` exactly.
    pub fn output_of(&self, net: &Net) -> &[f32] {
        &self.acts[net.depth()][..self.rows * net.d_out()]
    }

    /// Layer `l`'s output of the last forward pass (`l` = 0: the input).
    pub fn activation(&self, net: &Net, l: usize) -> &[f32] {
        &self.acts[l][..self.rows * net.sizes[l]]
    }
}

/// Adam, betas 0.9 and 0.999, with baselines' and PyTorch's epsilon 1e-8 (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Adam {
    pub beta_1: f32,
    pub beta_2: f32,
    pub epsilon: f32,
    /// Steps taken.
    pub time: i32,
    pub moment_1: Vec<f32>,
    pub moment_2: Vec<f32>,
}

impl Adam {
    /// Fresh moments for `n` parameters; betas 0.9/0.999, epsilon 1e-8.
    pub fn new(n: usize) -> Adam {
        Adam {
            beta_1: 0.9,
            beta_2: 0.999,
            epsilon: 1e-8,
            time: 0,
            moment_1: vec![0.0; n],
            moment_2: vec![0.0; n],
        }
    }

    /// One step of `params` down `grads` with learning rate `lr`.
    pub fn step(&mut self, params: &mut [f32], grads: &[f32], lr: f64) {
        assert_eq!(
            params.len(),
            self.moment_1.len(),
            "Adam state of the wrong size"
        );
        assert_eq!(grads.len(), params.len());
        let k = self.constants(lr);
        adam_step(params, grads, &mut self.moment_1, &mut self.moment_2, k);
    }

    /// Counts a step and returns its constants for [`adam_step`]:
    /// `[b1, b2, 1 - b1, 1 - b2, c, eps sqrt(1 - b2^t), lr]`.
    fn constants(&mut self, lr: f64) -> [f32; 7] {
        self.time += 1;
        let (b1, b2) = (self.beta_1, self.beta_2);
        let bc2 = (1.0 - b2.powi(self.time)).sqrt();
        let c = bc2 / (1.0 - b1.powi(self.time));
        [b1, b2, 1.0 - b1, 1.0 - b2, c, self.epsilon * bc2, lr as f32]
    }

    /// The state as bytes: `DXADAM01`, the step count, the length, then both moments
    /// (little-endian f32).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut b = Vec::with_capacity(24 + 8 * self.moment_1.len());
        b.extend_from_slice(b"DXADAM01");
        b.extend_from_slice(&self.time.to_le_bytes());
        b.extend_from_slice(&(self.moment_1.len() as u64).to_le_bytes());
        for x in self.moment_1.iter().chain(&self.moment_2) {
            b.extend_from_slice(&x.to_le_bytes());
        }
        b
    }

    /// The state written by [`Adam::to_bytes`], for a network of `n` parameters.
    pub fn from_bytes(b: &[u8], n: usize) -> Result<Adam, String> {
        if b.len() < 20 || &b[..8] != b"DXADAM01" {
            return Err("not an Adam state of the fused engine".into());
        }
        let time = i32::from_le_bytes(b[8..12].try_into().unwrap());
        let len = u64::from_le_bytes(b[12..20].try_into().unwrap()) as usize;
        if len != n || b.len() != 20 + 8 * len {
            return Err(format!(
                "Adam state for {len} parameters ({} bytes), the network has {n}",
                b.len()
            ));
        }
        let f = |i: usize| f32::from_le_bytes(b[20 + 4 * i..24 + 4 * i].try_into().unwrap());
        Ok(Adam {
            time,
            moment_1: (0..len).map(f).collect(),
            moment_2: (len..2 * len).map(f).collect(),
            ..Adam::new(0)
        })
    }
}

/// A network with its Adam state and gradient buffer.
#[derive(Debug, Clone)]
pub struct Trained {
    pub net: Net,
    pub adam: Adam,
    pub grads: Vec<f32>,
}

impl Trained {
    pub fn new(net: Net) -> Trained {
        let n = net.params.len();
        Trained {
            net,
            adam: Adam::new(n),
            grads: vec![0.0; n],
        }
    }

    /// Clears the gradient buffer before a backward pass.
    pub fn zero_grads(&mut self) {
        self.grads.fill(0.0);
    }

    /// An Adam step on the accumulated gradients.
    pub fn step(&mut self, lr: f64) {
        self.adam.step(&mut self.net.params, &self.grads, lr);
    }
}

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
