"""Where a sweep's runs go, chosen by name: ``executor("local", workers=N)`` (this machine's
cores) or ``executor("dask", scheduler=ADDRESS)`` / ``executor("dask", workers=N)`` (a Dask
cluster: a running one, or a LocalCluster started for the sweep). Every executor has the one
interface of :mod:`.base`; Dask is imported only when a Dask executor is asked for."""

from ...errors import InputError
from .base import check_workers, default_workers


def _local(workers=None, scheduler=None, quiet_logs=False):
    from .local import LocalExecutor

    if scheduler:
        raise InputError("the local executor takes no scheduler")
    return LocalExecutor(workers or default_workers())


def _dask(workers=None, scheduler=None, quiet_logs=False):
    from .dask import DaskExecutor

    if scheduler:
        return DaskExecutor.connect(scheduler, quiet_logs=quiet_logs)
    return DaskExecutor.local(workers or default_workers(), quiet_logs=quiet_logs)


#: Executor name -> factory(workers, scheduler, quiet_logs).
EXECUTORS = {"local": _local, "dask": _dask}


def executor(name, workers=None, scheduler=None, quiet_logs=False):
    """The executor ``name`` (a key of :data:`EXECUTORS`), open; use it as a context manager.
    ``workers``: processes (None: every core; for "dask", the LocalCluster's, unless
    ``scheduler``, the address of a running cluster, is given). ``quiet_logs``: the Dask
    client's loggers say only critical things while the executor is open (the command line's
    choice: their reconnect and cancel messages would bury its one line)."""
    if name not in EXECUTORS:
        raise InputError(f"unknown executor {name!r} (choose from {', '.join(EXECUTORS)})")
    return EXECUTORS[name](check_workers(workers), scheduler, quiet_logs)


def open_executor(workers=None, scheduler=None, cluster=None, quiet_logs=False):
    """The executor the command-line options name: ``scheduler`` (an address) connects to a
    running Dask cluster, ``cluster="local"`` starts a Dask LocalCluster of ``workers``
    processes, otherwise ``workers`` processes on this machine. Use it as a context manager:
    leaving it closes the client and any cluster it started."""
    workers = check_workers(workers)
    if scheduler and cluster:
        raise InputError("--scheduler and --cluster exclude each other: connect to a cluster or start one")
    if cluster and cluster != "local":
        raise InputError(f"--cluster {cluster}: unknown (choose local, or --scheduler ADDRESS)")
    name = "dask" if scheduler or cluster else "local"
    return executor(name, workers, scheduler, quiet_logs)
