//! The fused engine's threads: how many, the worker pool they share, and whether the own
//! kernel takes the products it handles.
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// Threads for the fused engine's passes (1, the default: one trainer per core is what the
/// studies run; see [`set_threads`]).
static THREADS: AtomicUsize = AtomicUsize::new(1);

/// Passes (and the gradient penalty's products) below this many multiply-adds stay on one
/// thread even with [`set_threads`] above 1: splitting them costs more than it gains
/// (the threshold at which gemm itself starts threads).
pub(super) const PARALLEL_MIN_MACS: usize = 192 * 192 * 192;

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
pub(super) fn with_workers<'s>(op: impl FnOnce(&rayon::Scope<'s>)) {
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

/// Whether products the [`crate::nn::kernel`] handles go to it (the default) or all to the `gemm`
/// crate (see [`set_own_kernel`]).
pub(super) static OWN_KERNEL: AtomicBool = AtomicBool::new(true);

/// Sends the products [`crate::nn::kernel::handles`] (the weight and input gradients of hidden
/// layers at batches up to 512, and every product with 1-4 output columns) to
/// [`crate::nn::kernel`] (`true`, the default, on CPUs with AVX-512), with the ReLU masks and bias
/// gradients in its pass, or every product to the `gemm` crate with those in passes of their
/// own (`false`; what other CPUs always run): for benchmarks that compare the two. For the
/// whole process.
pub fn set_own_kernel(on: bool) {
    OWN_KERNEL.store(on, Ordering::Relaxed);
}
