"""`dexlfd sweep --engine ray`: each planned run of a sweep is one Ray task.

The Rust side (imitation/src/experiment/sweep/ray.rs) prepares every run directory first,
exactly as the local pool does, then drives this module from the embedded interpreter of `.venv-ray`:
`Sweep(...)` connects (or starts a local instance on 127.0.0.1), `submit` queues one run,
`poll` reports the runs that ended and how many have started, `cancel` stops the rest and
`close` disconnects. Ray does the scheduling; the task only runs
`dexlfd train --resume --epochs E --out RUN` in the sweep's working directory with its output
appended to the run's `train.log`, so a run on Ray trains exactly as in the local pool.
"""

import logging
import os
import socket
import subprocess
import sys
import time

# Offline labs and CI: no usage report at start-up (read by ray.init).
os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")

import ray  # noqa: E402

# Variables a Ray worker may carry that would point the trainer's embedded interpreter at the
# wrong packages (the trainer finds its own .venv).
_PYTHON_VARS = ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")
_TAIL_LINES = 15


def _tail(path, n=_TAIL_LINES):
    try:
        with open(path, "rb") as f:
            f.seek(0, os.SEEK_END)
            f.seek(max(0, f.tell() - 16384))
            lines = f.read().decode("utf-8", "replace").splitlines()
    except OSError as e:
        return f"(no log: {e})"
    return "\n".join(lines[-n:])


@ray.remote(num_cpus=0)
class _Started:
    """Which runs have begun (the tasks report in; the driver asks)."""

    def __init__(self):
        self.started = set()

    def mark(self, index):
        self.started.add(index)

    def count(self):
        return len(self.started)


def _train(index, argv, run_dir, cwd, env, started):
    """One run: returns (index, ok, why, node, log tail). A cancelled task stops its trainer
    (SIGTERM, then SIGKILL after 30 s), so no trainer outlives the sweep."""
    started.mark.remote(index)
    node = socket.gethostname()
    log_path = os.path.join(run_dir, "train.log")
    child_env = {k: v for k, v in os.environ.items() if k not in _PYTHON_VARS}
    child_env.update(env)
    try:
        with open(log_path, "ab") as log:
            proc = subprocess.Popen(
                argv,
                cwd=cwd,
                env=child_env,
                stdin=subprocess.DEVNULL,
                stdout=log,
                stderr=subprocess.STDOUT,
            )
    except OSError as e:
        why = f"could not start {argv[0]} on node {node} (every node must see the same paths): {e}"
        return index, False, why, node, ""
    try:
        # Polled, not waited on: Ray's cancel interrupts Python code, not a blocking wait.
        while proc.poll() is None:
            time.sleep(0.2)
    except BaseException:
        proc.terminate()
        try:
            proc.wait(30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        raise
    rc = proc.returncode
    if rc == 0:
        return index, True, "", node, ""
    why = f"exit status {rc}" if rc > 0 else f"killed by signal {-rc}"
    return index, False, f"{why} on node {node}", node, _tail(log_path)


class Sweep:
    """A sweep's runs on one Ray cluster."""

    def __init__(self, address, local_cpus, cpus, gpus, memory_mb, cwd, env):
        # The workers cannot import this module (it lives in the dexlfd binary): its tasks
        # travel by value.
        ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
        self.local = not address
        if self.local:
            # "local": a new instance even when another one runs on this machine.
            ray.init(
                address="local",
                num_cpus=local_cpus,
                _node_ip_address="127.0.0.1",
                include_dashboard=False,
                log_to_driver=False,
                logging_level=logging.WARNING,
            )
        else:
            ray.init(address=address, log_to_driver=False, logging_level=logging.WARNING)
        options = {"num_cpus": cpus, "num_gpus": gpus, "max_retries": 0}
        if memory_mb:
            options["memory"] = int(memory_mb) * 1024 * 1024
        self.task = ray.remote(_train).options(**options)
        self.started = _Started.remote()
        self.cwd = cwd
        self.env = dict(env)
        self.pending = {}

    def cluster_cpus(self):
        return float(ray.cluster_resources().get("CPU", 0.0))

    def submit(self, index, argv, run_dir):
        ref = self.task.remote(index, list(argv), run_dir, self.cwd, self.env, self.started)
        self.pending[ref] = index

    def poll(self, timeout):
        """Waits up to `timeout` s; returns (the runs that ended, how many have started).
        Each ended run is (index, ok, why, log tail)."""
        ended = []
        refs = list(self.pending)
        if refs:
            ready, _ = ray.wait(refs, num_returns=len(refs), timeout=timeout)
            for ref in ready:
                index = self.pending.pop(ref)
                try:
                    _, ok, why, _, tail = ray.get(ref)
                except Exception as e:  # the worker or its node died
                    first = str(e).strip().splitlines()
                    ok, why, tail = False, f"the Ray task failed: {first[-1] if first else e}", ""
                ended.append((index, ok, why, tail))
        else:
            time.sleep(timeout)
        started = ray.get(self.started.count.remote())
        return ended, started

    def cancel(self, grace):
        """Cancels every unfinished run and waits up to `grace` s for their trainers to stop;
        returns the indices that were cancelled."""
        refs = list(self.pending)
        for ref in refs:
            try:
                ray.cancel(ref, force=False)
            except Exception:
                pass
        if refs:
            try:
                ray.wait(refs, num_returns=len(refs), timeout=grace)
            except Exception:
                pass
        cancelled = sorted(self.pending.values())
        self.pending.clear()
        return cancelled

    def close(self):
        ray.shutdown()
