"""Sweeps on a Dask cluster (dask.distributed): the executor behind ``--scheduler ADDRESS``
and ``--cluster local``.

It has the interface of every executor (:mod:`.base`): ``run(context, store, pending, bar)``. The client (this process) submits the pending runs in batches and writes
each batch into the results store as it finishes; workers never see the output folder.
What every run of a sweep shares (the configuration and the prepared wheel meshes, a mesh
file's content included) goes to each worker once, as a worker plugin, so a task carries only
its run ids and parameters, and a worker that joins or restarts mid-sweep is set up too.

Faults: Dask reruns the tasks of a worker that dies on another worker; a task that keeps
killing workers (``KilledWorker``) is split into single runs, a single run that still does is
tried again as a suspect, one suspect in flight at a time and ``SUSPECT_TRIES`` times, so that
a run that only shared a worker with the culprit is not blamed; a suspect that kills workers
every time is recorded as failed with that reason, as on one machine. Losing the scheduler ends
the sweep with one line (exit 1); what was stored stays and rerunning resumes. So does a
cluster left with no worker for NO_WORKER_TIMEOUT_S (Dask itself would wait for one forever):
after NO_WORKER_NOTE_S a note on stderr says that the sweep is waiting, and when the wait runs
out the sweep ends in one line, every unfinished run left to a rerun, none recorded as failed.
"""

import collections
import contextlib
import logging
import sys
import threading
import time
import uuid

from distributed.diagnostics.plugin import WorkerPlugin

from ...errors import InputError, SweepError
from ..context import WORKER_DIED, RunContext, failed_row, run_columns
from .base import batches_of

#: Seconds to wait for a scheduler before giving up (an unreachable address is an input error);
#: read when :meth:`DaskExecutor.connect` is called, so that a caller (the tests of an unreachable
#: address) may set a shorter wait.
CONNECT_TIMEOUT_S = 10.0
#: Times a run that killed workers is tried again alone before it is stored as failed.
SUSPECT_TRIES = 2
#: Seconds a sweep waits while its cluster has no worker before it ends (runs stay for a rerun),
#: the seconds after which it says that it waits, and how often it looks.
NO_WORKER_TIMEOUT_S = 600.0
NO_WORKER_NOTE_S = 30.0
NO_WORKER_POLL_S = 2.0

# per worker process: the RunContext of each sweep whose plugin is installed, by config hash
_CONTEXTS = {}


class SweepPlugin(WorkerPlugin):
    """Builds a sweep's RunContext once on each worker from the configuration and the wheels
    prepared by the client (pickled by reference: this module is importable on workers)."""

    def __init__(self, digest, config, wheels):
        self.digest = digest
        self.config = config
        self.wheels = wheels

    def setup(self, worker):
        _CONTEXTS[self.digest] = RunContext(self.config, wheels=self.wheels)

    def teardown(self, worker):
        _CONTEXTS.pop(self.digest, None)


def _run_batch(digest, batch):
    """One batch on a worker, with the RunContext its sweep's plugin installed."""
    context = _CONTEXTS.get(digest)
    if context is None:
        raise RuntimeError(f"sweep {digest[:12]} is not set up on this worker (its plugin did not run)")
    return context.run_batch(batch)


@contextlib.contextmanager
def quiet_client_logs():
    """While inside, this process's Dask loggers (``distributed`` and every ``distributed.*``
    logger made so far) log only critical messages; on leaving, each has its level back. The
    client's own log (reconnect attempts, cancelled keys) would bury the one line a command
    prints; the workers and the scheduler, in their own processes, keep their logs."""
    names = ["distributed", *(name for name in logging.root.manager.loggerDict if name.startswith("distributed."))]
    levels = {name: logging.getLogger(name).level for name in names}
    for name in names:
        logging.getLogger(name).setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        for name, level in levels.items():
            logging.getLogger(name).setLevel(level)


class DaskExecutor:
    """Sweeps on the Dask cluster of ``client``. ``cluster``: a cluster this executor started
    (closed with it). ``logs``: what to leave on closing, after the client and cluster (the
    :func:`quiet_client_logs` that :meth:`connect` and :meth:`local` enter when asked). Build
    with :meth:`connect` or :meth:`local`."""

    def __init__(self, client, cluster=None, logs=None):
        self.client = client
        self.cluster = cluster
        self.logs = logs or contextlib.ExitStack()

    @classmethod
    def connect(cls, address, timeout_s=None, quiet_logs=False):
        """The cluster whose scheduler listens at ``address`` (tcp://host:port); an address
        that does not answer within ``timeout_s`` (None: :data:`CONNECT_TIMEOUT_S` as it is
        now) is refused in one line. ``quiet_logs``: the client's loggers quiet
        (:func:`quiet_client_logs`) until the executor is closed."""
        from distributed import Client

        if timeout_s is None:
            timeout_s = CONNECT_TIMEOUT_S
        logs = _logs(quiet_logs)
        try:
            client = Client(address, timeout=timeout_s, set_as_default=False)
        except (OSError, TimeoutError, ValueError, TypeError) as exc:
            logs.close()
            raise InputError(f"--scheduler {address}: cannot connect ({' '.join(str(exc).split())})") from None
        except BaseException:
            logs.close()
            raise
        return cls(client, logs=logs)

    @classmethod
    def local(cls, workers, quiet_logs=False):
        """A LocalCluster of ``workers`` processes of one thread each on this machine;
        ``quiet_logs`` as for :meth:`connect`."""
        from distributed import Client, LocalCluster

        logs = _logs(quiet_logs)
        try:
            # ":0": a free port for the HTTP server, which distributed opens on 8787 even with the
            # dashboard off (and then fails, or warns, when another cluster or test holds 8787)
            cluster = LocalCluster(n_workers=int(workers), threads_per_worker=1, processes=True,
                                   dashboard_address=":0", silence_logs=logging.ERROR)
        except BaseException:
            logs.close()
            raise
        try:
            return cls(Client(cluster, set_as_default=False), cluster, logs)
        except BaseException:
            try:
                cluster.close()
            finally:
                logs.close()
            raise

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        try:
            self.client.close()
        finally:
            try:
                if self.cluster is not None:
                    self.cluster.close()
            finally:
                self.logs.close()

    def threads(self):
        return max(1, sum(self.client.nthreads().values()))

    def run(self, context, store, pending, bar):
        """Simulate ``pending`` on the cluster, storing each batch as it finishes."""
        from distributed import as_completed
        from distributed.client import FutureCancelledError
        from distributed.scheduler import KilledWorker

        config = context.config
        digest = store.manifest["config_hash"]  # not recomputed: that would read a mesh file again
        name = f"sandsteer-sweep-{digest[:16]}"
        tag = uuid.uuid4().hex[:8]
        try:
            self.client.register_plugin(SweepPlugin(digest, config, context.wheels), name=name)
        except Exception as exc:  # noqa: BLE001 - whatever stops the workers' setup, said in one line
            raise SweepError(f"Dask workers cannot set up the sweep ({_one_line(exc)})") from None
        futures = {}  # future -> (batch, stage, tries): stage "batch", "single" or "suspect"
        suspects = collections.deque()  # (batch, tries as a suspect so far)

        def submit(batch, stage, tries=0):
            key = f"sandsteer-runs-{batch[0][0]}-{len(batch)}-{tag}-{uuid.uuid4().hex[:6]}"
            future = self.client.submit(_run_batch, digest, batch, key=key, pure=False, retries=0)
            futures[future] = (batch, stage, tries)
            return future

        def next_suspect():
            if suspects and not any(stage == "suspect" for _, stage, _ in futures.values()):
                batch, tries = suspects.popleft()
                queue.add(submit(batch, "suspect", tries + 1))

        stored = 0
        lost = False
        watch = _WorkerWatch(self.client, lambda: self.client.cancel(list(futures.copy())))
        try:
            queue = as_completed([submit(b, "batch") for b in batches_of(pending, self.threads())],
                                 loop=self.client.loop)
            for future in queue:
                batch, stage, tries = futures.pop(future)
                try:
                    rows = future.result()
                except KilledWorker:
                    # Dask blames every task that was on a worker when it died, so a run that
                    # kills workers uses up its neighbours' retries too: a batch is split into
                    # single runs; a single run is tried again as a suspect, one suspect at a
                    # time, SUSPECT_TRIES times; only a suspect that kills its worker every
                    # time is stored as failed
                    rows = None
                    if stage == "batch" and len(batch) > 1:
                        for run in batch:
                            queue.add(submit([run], "single"))
                    elif stage == "single" or tries < SUSPECT_TRIES:
                        suspects.append((batch, tries))
                    else:
                        rows = [failed_row(run_id, params, WORKER_DIED, run_columns(store.identity)) for run_id, params in batch]
                    next_suspect()
                    if rows is None:
                        continue
                except (FutureCancelledError, OSError) as exc:
                    if watch.expired.is_set():
                        raise SweepError(f"no Dask worker for {NO_WORKER_TIMEOUT_S:g} s; {stored} runs stored, "
                                         "start workers and rerun to resume") from None
                    lost = True
                    raise SweepError(f"lost the Dask scheduler ({_one_line(exc)}); {stored} runs stored, "
                                     "rerun to resume") from None
                except Exception as exc:  # noqa: BLE001 - the task itself raised on the worker
                    if stored == 0:
                        raise SweepError(f"Dask workers cannot run the sweep ({_one_line(exc)})") from None
                    rows = [failed_row(run_id, params, f"on a Dask worker: {_one_line(exc)}", run_columns(store.identity))
                            for run_id, params in batch]
                store.write_batch(rows)
                stored += len(rows)
                if bar:
                    bar.update(len(batch))
                next_suspect()
        finally:
            watch.stop()
            # Ctrl-C, a lost scheduler, an error: nothing in flight is kept; what is stored stays
            if not lost:
                _quietly(self.client.cancel, list(futures))
                _quietly(self.client.unregister_worker_plugin, name)


class _WorkerWatch:
    """A thread that looks at the cluster's workers every NO_WORKER_POLL_S: once none has been
    there for NO_WORKER_NOTE_S it says so on stderr, and after NO_WORKER_TIMEOUT_S it sets
    ``expired`` and calls ``give_up`` (which cancels what is in flight, so that the waiting
    loop wakes). A failed look (the scheduler gone) counts as no news: losing the scheduler is
    the loop's to report."""

    def __init__(self, client, give_up):
        self.client = client
        self.give_up = give_up
        self.expired = threading.Event()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._watch, name="sandsteer-worker-watch", daemon=True)
        self._thread.start()

    def _watch(self):
        since = None
        noted = False
        while not self._stop.wait(NO_WORKER_POLL_S):
            try:
                workers = len(self.client.nthreads())
            except Exception:  # noqa: BLE001 - see the class docstring
                continue
            now = time.monotonic()
            if workers:
                since, noted = None, False
                continue
            since = now if since is None else since
            if not noted and now - since >= NO_WORKER_NOTE_S:
                noted = True
                print(f"sandsteer: note: the Dask cluster has had no worker for {now - since:.0f} s; "
                      f"the sweep waits up to {NO_WORKER_TIMEOUT_S:g} s for one", file=sys.stderr)
            if now - since >= NO_WORKER_TIMEOUT_S:
                self.expired.set()
                self.give_up()
                return

    def stop(self):
        self._stop.set()
        self._thread.join(timeout=NO_WORKER_POLL_S)


def _logs(quiet):
    """An ExitStack holding :func:`quiet_client_logs` when ``quiet``, else an empty one."""
    logs = contextlib.ExitStack()
    if quiet:
        logs.enter_context(quiet_client_logs())
    return logs


def _one_line(exc):
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _quietly(fn, *args):
    try:
        fn(*args)
    except Exception as exc:  # noqa: BLE001 - best effort while leaving; the cause is already being raised
        print(f"sandsteer: note: {fn.__name__} on the Dask cluster: {_one_line(exc)}", file=sys.stderr)
