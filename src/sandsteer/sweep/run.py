"""Running a sweep (SPEC §7, Algorithm 1): every run of the design simulated once, on the
executor chosen, into the resumable store.

The configuration is a :class:`~.config.SweepConfig`; each run is done by a
:class:`~.context.RunContext`; the executors (:mod:`.executors`) decide where. Runs are
independent and deterministic: the same design gives the same rows whatever the number of
workers.
"""

import sys

from .context import RunContext
from .executors import open_executor
from .progress import Progress
from .store import SweepStore, sweep_folder


def run_sweep(config, out_dir, workers=None, fresh=False, progress=True, scheduler=None, executor=None):
    """Simulate every run of ``config``'s design not yet in ``out_dir`` (SPEC §7, Algorithm 1)
    and return the :class:`SweepStore`. Finished batches are stored as they come, so a crash or
    Ctrl-C loses at most the runs in flight; rerunning resumes.

    Where the runs go: ``executor`` (one of :mod:`.executors`, left open for the caller to
    reuse), else the Dask cluster whose scheduler is at ``scheduler`` (``workers`` is then
    ignored: every thread of the cluster works), else ``workers`` processes on this machine
    (default: every core). The folder is locked meanwhile: a second sweep into it is refused
    (SweepError)."""
    if executor is not None:
        return _sweep(config, out_dir, fresh, progress, executor)
    with open_executor(workers, scheduler) as chosen:
        return _sweep(config, out_dir, fresh, progress, chosen)


def _sweep(config, out_dir, fresh, progress, executor):
    design = config.design()
    # one command at a time: two sweeps in one folder would each run the other's pending runs
    with sweep_folder(out_dir, fresh):
        return _sweep_locked(config, out_dir, fresh, progress, executor, design)


def _sweep_locked(config, out_dir, fresh, progress, executor, design):
    store = SweepStore.create_or_resume(out_dir, config.identity(), design, fresh=fresh)
    done = store.done_ids()
    values = design[list(config.space.columns)].to_numpy()
    pending = [(int(i), tuple(values[k])) for k, i in enumerate(design["run_id"]) if int(i) not in done]
    bar = Progress(len(design), len(design) - len(pending)) if progress else None
    if bar and done:
        print(f"sweep: resuming {store.dir}: {len(design) - len(pending)} of {len(design)} runs already stored",
              file=sys.stderr)
    if not pending:
        return store
    # the meshes are prepared here first (a fraction of a second): a wheel that cannot be
    # built is refused in one line, not in every worker
    context = RunContext(config)
    executor.run(context, store, pending, bar)
    if bar:
        bar.update(0, final=True)
    return store
