"""Sweeps on this machine: in this process for one worker, else over a pool of spawned
processes (the executor behind ``--workers N``)."""

import collections
import concurrent.futures as cf
import multiprocessing
import os
from typing import NamedTuple

from ...errors import SweepError
from .. import lifeline
from ..context import WORKER_DIED, failed_row, run_columns, worker_batch, worker_init
from .base import batches_of


class PoolWorker(NamedTuple):
    """The two functions a pool process runs: ``init(identity)`` once, when it starts (named by
    its module and name, imported by the worker), then ``batch(batch)`` -> result rows for
    each batch it is handed (pickled by reference)."""

    init: object
    batch: object


#: The pool processes of a sweep: a RunContext each, running the batches they are handed.
SWEEP_WORKER = PoolWorker(worker_init, worker_batch)


class LocalExecutor:
    """Runs on this machine: in this process for one worker, else over a pool of ``workers``
    spawned processes, each with its own RunContext (meshes prepared and kernels loaded once
    per process, not per run). The executor interface is described in :mod:`.base`."""

    def __init__(self, workers):
        self.workers = int(workers)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        pass

    def run(self, context, store, pending, bar):
        if self.workers == 1:
            for batch in batches_of(pending, 1):
                rows = []
                try:
                    for run_id, params in batch:
                        rows.append(context.run(run_id, params))
                finally:  # Ctrl-C keeps the runs of this batch that had finished
                    store.write_batch(rows)
                if bar:
                    bar.update(len(batch))
        else:
            run_pool(context.config.identity(), store, batches_of(pending, self.workers), self.workers, bar)


def run_pool(identity, store, batches, workers, bar=None, worker=SWEEP_WORKER):
    """Run ``batches`` of (run_id, params) over a pool of ``workers`` spawned processes, each
    set up with ``worker.init(identity)`` and running ``worker.batch``, and store the rows of
    each batch as it comes back. A worker that dies (killed, out of memory) breaks the pool:
    the batches in flight are then rerun one run at a time, alone, in a fresh pool, so that the
    run that kills a worker is found and recorded as failed while every other run still gets
    done. ``worker``: :data:`SWEEP_WORKER`, or a stand-in (a test's worker that dies on
    purpose)."""
    context = multiprocessing.get_context("spawn")  # no fork of a process that may hold threads
    # a spawned worker unpickles its initializer before it runs it: the initializer is the
    # lightweight lifeline.start, which ties the worker to this process first and only then
    # imports the real one (named, not pickled, so that unpickling imports nothing heavy).
    # The workers are spawned by the thread that submits, which outlives the pool (Linux's
    # parent-death signal follows the spawning thread).
    initargs = (os.getpid(), f"{worker.init.__module__}:{worker.init.__qualname__}", identity)
    queue = collections.deque(batches)
    suspects = collections.deque()
    started = False
    while queue or suspects:
        pool = cf.ProcessPoolExecutor(workers, mp_context=context, initializer=lifeline.start, initargs=initargs)
        in_flight = {}
        try:
            while queue or suspects or in_flight:
                # a batch leaves its queue only once submitted, and in_flight only once stored:
                # whatever the pool's breaking interrupts is still in one of the two
                if suspects:
                    if not in_flight:
                        future = pool.submit(worker.batch, suspects[0])
                        in_flight[future] = (suspects.popleft(), True)
                else:
                    while queue and len(in_flight) < 2 * workers:
                        future = pool.submit(worker.batch, queue[0])
                        in_flight[future] = (queue.popleft(), False)
                finished, _ = cf.wait(in_flight, return_when=cf.FIRST_COMPLETED)
                for future in finished:
                    rows = future.result()
                    batch, _ = in_flight.pop(future)
                    store.write_batch(rows)
                    started = True
                    if bar:
                        bar.update(len(batch))
        except cf.process.BrokenProcessPool as exc:
            if not started:
                # no batch has ever come back: the workers themselves cannot start
                pool.shutdown(wait=False, cancel_futures=True)
                raise SweepError(f"sweep workers fail to start ({exc}); try --workers 1") from None
            for batch, alone in in_flight.values():
                if alone:
                    columns = run_columns(identity)
                    store.write_batch([failed_row(run_id, params, WORKER_DIED, columns) for run_id, params in batch])
                    if bar:
                        bar.update(len(batch))
                else:
                    suspects.extend([run] for run in batch)
        except BaseException:
            # Ctrl-C or an error here: what is stored stays, the runs in flight are dropped
            for process in list(getattr(pool, "_processes", {}).values()):
                process.terminate()
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        pool.shutdown(wait=True)
