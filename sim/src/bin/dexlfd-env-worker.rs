//! An environment worker process (see `dexlfd_sim::worker`): JSON requests on stdin, replies
//! on stdout. Started by `WorkerPool`; not meant to be run by hand.

fn main() {
    std::process::exit(dexlfd_sim::worker::serve_stdio());
}
