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
//!   no copies); on AVX-512 CPUs [`crate::nn::kernel`] takes them, summing the bias gradient while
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
use std::sync::Mutex;

use crate::nn::kernel::{Also, Product};
use crate::nn::nets::LayerParams;

mod adam;
mod elementwise;
mod matmul;
mod penalty;
mod threads;

pub use adam::*;
pub(crate) use elementwise::*;
pub(crate) use matmul::*;
pub use penalty::*;
pub use threads::*;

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
