"""What the executors share: how the pending runs are cut into batches, and how many workers.

An executor runs a sweep's pending runs somewhere and stores them as they come back. Its
interface, the same for every executor: ``run(context, store, pending, bar)`` simulates the
``pending`` (run_id, params) rows with ``context`` (a :class:`~sandsteer.sweep.context.RunContext`),
writes each finished batch into ``store`` as it comes back and advances ``bar`` (a
:class:`~sandsteer.sweep.progress.Progress`, or None); ``close()`` releases what it holds, and
it is a context manager that closes on leaving.
"""

import os

import numpy as np

from ...errors import InputError


def batches_of(pending, workers):
    """Consecutive design rows in batches: large enough that scheduling costs nothing next to
    a run (>= 0.1 s each), small enough that an interrupt loses few runs and every worker
    stays busy to the end."""
    size = int(np.clip(len(pending) // (workers * 8), 1, 8))
    return [pending[i:i + size] for i in range(0, len(pending), size)]


def default_workers():
    """Every core this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def check_workers(workers):
    """``workers`` as a whole number of at least 1, or None (every core)."""
    if workers is None:
        return None
    if isinstance(workers, bool) or int(workers) != workers or workers < 1:
        raise InputError(f"--workers must be at least 1, got {workers}")
    return int(workers)
