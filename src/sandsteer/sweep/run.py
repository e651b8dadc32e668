"""Running a sweep (SPEC §7, Algorithm 1): every run of the design simulated once, over every
core, into the resumable store.

A sweep is described by a :class:`SweepConfig`; its :meth:`SweepConfig.identity` (plain JSON,
rover and medium as resolved TOML) goes into the manifest, so a folder says exactly what was
run and a resumed sweep rebuilds the same configuration from it. The number of runs is not
part of the identity: the first N points of the design are the same for any longer design,
so asking a folder for more runs grows its sweep, and for fewer selects over its first ones. Runs are independent and
deterministic: the same design gives the same rows whatever the number of workers.
"""

import collections
import concurrent.futures as cf
import math
import multiprocessing
import os
import sys
import time
import tomllib
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError, SweepError
from ..force import DEFAULT_QUADRATURE
from ..rover.simulate import Command, SimulationSettings, default_duration_s, prepare_wheels, simulate
from ..rover.spec import RoverSpec, rover_from_dict
from ..task import ArcTask
from ..terrain.media import PRESETS, Medium, medium_from_dict
from . import lifeline
from .space import PARAMETERS, ParameterSpace, sobol_design
from .store import SweepStore, sweep_folder

#: Columns of a result row (the contract of DIR/results/), after the five parameters.
RESULT_COLUMNS = ("status", "completed", "eps_rms_m", "eps_rms_rel", "e_dist_elec_J_per_m", "e_dist_mech_J_per_m",
                  "distance_m", "sim_time_s", "wall_time_s", "steps", "swept_angle_deg", "energy_elec_J",
                  "energy_mech_J", "initial_sinkage_m")


@dataclass(frozen=True)
class SweepConfig:
    """Everything that decides a sweep's numbers: the arc radius [m], the parameter space and
    its design (samples: the first that many runs, seed), the rover, the medium and model, the integration (dt_s,
    duration_s = T_max or None for the default of SPEC §7), the FL reference speed [RPM], the
    dynamic term, and pruning (prune_eps_m > 0 stops runs whose eps_RMS provably exceeds it)."""

    radius_m: float
    space: ParameterSpace = field(default_factory=ParameterSpace)
    samples: int = 8000
    seed: int = 0
    rover: RoverSpec = field(default_factory=RoverSpec)
    medium: Medium = PRESETS["quartz_sand"]
    model: str = "drfm"
    dt_s: float = 0.002
    duration_s: float | None = None
    ref_rpm: float = 6.0
    dynamic: bool = True
    prune_eps_m: float = 0.0
    quadrature: str = DEFAULT_QUADRATURE

    def __post_init__(self):
        ArcTask(self.radius_m)  # validates the radius
        if isinstance(self.samples, bool) or not isinstance(self.samples, int) or self.samples <= 0:
            raise InputError(f"--samples must be a positive whole number, got {self.samples!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise InputError(f"--seed must be a non-negative whole number, got {self.seed!r}")
        if not (math.isfinite(self.ref_rpm) and self.ref_rpm > 0):
            raise InputError(f"--ref-rpm must be positive, got {self.ref_rpm:g}")
        self.settings()  # validates dt, duration, the model and the pruning threshold
        # the design's extreme commands pass the check every run's command passes, up front
        r = self.space.ranges
        ratios = tuple(r[name][1] for name in ("ratio_fr", "ratio_rl", "ratio_rr"))
        for end in (0, 1):
            steer = (r["steer_fl_deg"][end], r["steer_fr_deg"][end]) if self.space.strategy == "fs" else (0.0, 0.0)
            Command.from_ratios(steer, ratios, self.ref_rpm).check(self.rover, self.space.allow_out_of_range)
        if self.duration_s is None:  # the default T_max, the same for every run (the FL wheel runs at ref_rpm)
            default_duration_s(self.task(), Command(wheel_rpm=(self.ref_rpm,) * 4), self.rover.wheel_radius_m)

    def settings(self):
        return SimulationSettings(dt_s=self.dt_s, duration_s=self.duration_s, model=self.model,
                                  dynamic=self.dynamic, prune_eps_m=self.prune_eps_m, quadrature=self.quadrature)

    def task(self):
        return ArcTask(self.radius_m)

    def identity(self):
        """The sweep as plain JSON: what the manifest stores and the config hash covers. The
        number of runs is left out (the manifest's "runs" holds the design's length): a
        design's first runs are the same whatever its length, so one sweep may grow. The sharp
        leading rule and the centroid quadrature are written as absent keys, as in manifests made
        before either was a choice, so that those sweeps keep their hash and resume."""
        identity = {
            "radius_m": self.radius_m,
            "space": self.space.to_dict(),
            "seed": self.seed,
            "rover_toml": self.rover.to_toml(),
            "medium_toml": _manifest_medium_toml(self.medium),
            "model": self.model,
            "dt_s": self.dt_s,
            "duration_s": self.duration_s,
            "ref_rpm": self.ref_rpm,
            "dynamic": self.dynamic,
            "prune_eps_m": self.prune_eps_m,
            # a mesh file is named by its path in the rover TOML: its content decides the runs
            "wheel_file_sha256": _file_digest(self.rover.wheel.path) if self.rover.wheel.kind == "file" else None,
        }
        if self.quadrature != DEFAULT_QUADRATURE:
            identity["quadrature"] = self.quadrature
        return identity

    @classmethod
    def from_manifest(cls, manifest):
        """The configuration of a sweep folder's manifest, for all the runs of its design."""
        return cls.from_identity(manifest["identity"], samples=manifest.get("runs"))

    @classmethod
    def from_identity(cls, identity, samples=None):
        """The configuration an identity describes, for ``samples`` runs (None: the "samples"
        an older manifest's identity holds, else 1; a worker, which is handed its runs, needs
        no number)."""
        if samples is None:
            samples = identity.get("samples", 1) if isinstance(identity, dict) else 1
        try:
            rover = rover_from_dict(tomllib.loads(identity["rover_toml"]), where="manifest rover")
            medium_data = tomllib.loads(identity["medium_toml"])
            # a manifest written before the leading ramp existed ran the sharp rule
            medium_data.setdefault("leading_ramp_deg", 0.0)
            medium = medium_from_dict(medium_data, where="manifest medium")
            return cls(radius_m=identity["radius_m"], space=ParameterSpace.from_dict(identity["space"]),
                       samples=samples, seed=identity["seed"], rover=rover, medium=medium,
                       model=identity["model"], dt_s=identity["dt_s"], duration_s=identity["duration_s"],
                       ref_rpm=identity["ref_rpm"], dynamic=identity["dynamic"],
                       prune_eps_m=identity["prune_eps_m"],
                       # a manifest written before the quadrature was a choice used the centroid rule
                       quadrature=identity.get("quadrature", DEFAULT_QUADRATURE))
        except (KeyError, TypeError, AttributeError, ValueError, tomllib.TOMLDecodeError) as exc:
            raise InputError(f"sweep manifest: incomplete or malformed ({' '.join(str(exc).split())})") from None

    def design(self):
        return sobol_design(self.space, self.samples, self.seed)

    def command(self, params):
        """The command of one design row: params = the five parameters (PARAMETERS order)."""
        steer = (float(params[0]), float(params[1]))
        return Command.from_ratios(steer, tuple(float(p) for p in params[2:]), self.ref_rpm)


def _manifest_medium_toml(medium):
    """The medium's TOML as a manifest stores it: without ``leading_ramp_deg`` when it is 0 (the
    sharp rule, which :meth:`SweepConfig.from_identity` reads for a missing key)."""
    text = medium.to_toml()
    if medium.leading_ramp_deg == 0.0:
        text = text.replace("leading_ramp_deg = 0.0\n", "")
    return text


def _file_digest(path):
    import hashlib

    try:
        with open(path, "rb") as file:
            return hashlib.sha256(file.read()).hexdigest()
    except OSError as exc:
        raise InputError(f"mesh file {path}: cannot be read ({exc.strerror})") from None


class RunContext:
    """What every run of a sweep shares, built once per process: meshes, task, settings."""

    def __init__(self, config, wheels=None):
        self.config = config
        self.wheels = prepare_wheels(config.rover) if wheels is None else wheels
        self.task = config.task()
        self.settings = config.settings()

    def run(self, run_id, params):
        """One simulation of the design row ``run_id`` with ``params`` (PARAMETERS order), as
        a result row. Never raises: a run that cannot be done is a row with the reason."""
        params = [float(v) for v in np.asarray(params, dtype=float)]
        row = {"run_id": int(run_id)}
        row.update(zip(PARAMETERS, params))
        try:
            command = self.config.command(params)
            result = simulate(self.config.rover, self.config.medium, command, self.task, self.settings,
                              wheels=self.wheels, allow_out_of_range=self.config.space.allow_out_of_range)
            s = result.summary
            for key in RESULT_COLUMNS:
                value = s[key]
                row[key] = float("nan") if value is None else value
        except Exception as exc:  # noqa: BLE001 - a run never takes the sweep down: it is recorded with its reason
            row = failed_row(run_id, params, f"{type(exc).__name__}: {exc}")
        row["completed"] = bool(row["completed"])
        row["steps"] = int(row["steps"])
        return row

    def run_batch(self, batch):
        return [self.run(run_id, params) for run_id, params in batch]


_CONTEXT = None


def _worker_init(identity):
    """A worker's set-up, run by :func:`.lifeline.start` once the worker is tied to its parent."""
    global _CONTEXT
    _CONTEXT = RunContext(SweepConfig.from_identity(identity))


def _worker_batch(batch):
    return _CONTEXT.run_batch(batch)


class Progress:
    """Runs done, rate and ETA on stderr: one updating line on a terminal, a plain line every
    ``every_s`` seconds otherwise."""

    def __init__(self, total, done=0, stream=None, every_s=10.0):
        self.stream = stream or sys.stderr
        self.total = total
        self.start_done = done
        self.done = done
        self.start = time.perf_counter()
        self.last = self.start
        self.shown = None
        self.every_s = every_s
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()

    def update(self, n, final=False):
        self.done += n
        now = time.perf_counter()
        if not (final or self.tty or now - self.last >= self.every_s):
            return
        if final and self.shown == self.done and not self.tty:
            return  # the last periodic line already said it
        self.last = now
        self.shown = self.done
        new = self.done - self.start_done
        elapsed = now - self.start
        rate = new / elapsed * 60.0 if elapsed > 0 else 0.0
        left = self.total - self.done
        eta = f"{left / rate:.1f} min" if rate > 0 else "?"
        line = f"sweep: {self.done}/{self.total} runs, {rate:.1f} runs/min, ETA {eta}"
        if self.tty:
            self.stream.write("\r" + line + ("\n" if final else ""))
        else:
            self.stream.write(line + "\n")
        self.stream.flush()


def default_workers():
    """Every core this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def _batches(pending, workers):
    """Consecutive design rows in batches: large enough that scheduling costs nothing next to
    a run (>= 0.1 s each), small enough that an interrupt loses few runs and every worker
    stays busy to the end."""
    size = int(np.clip(len(pending) // (workers * 8), 1, 8))
    return [pending[i:i + size] for i in range(0, len(pending), size)]


def run_sweep(config, out_dir, workers=None, fresh=False, progress=True, scheduler=None, executor=None):
    """Simulate every run of ``config``'s design not yet in ``out_dir`` (SPEC §7, Algorithm 1)
    and return the :class:`SweepStore`. Finished batches are stored as they come, so a crash or
    Ctrl-C loses at most the runs in flight; rerunning resumes.

    Where the runs go: ``executor`` (a :class:`LocalExecutor` or
    :class:`~sandsteer.sweep.cluster.DaskExecutor`, left open for the caller to reuse), else
    the Dask cluster whose scheduler is at ``scheduler`` (``workers`` is then ignored: every
    thread of the cluster works), else ``workers`` processes on this machine (default: every
    core). The folder is locked meanwhile: a second sweep into it is refused (SweepError)."""
    if executor is not None:
        return _sweep(config, out_dir, fresh, progress, executor)
    with open_executor(workers, scheduler) as chosen:
        return _sweep(config, out_dir, fresh, progress, chosen)


def open_executor(workers=None, scheduler=None, cluster=None):
    """The executor the command-line options name: ``scheduler`` (an address) connects to a
    running Dask cluster, ``cluster="local"`` starts a Dask LocalCluster of ``workers``
    processes, otherwise ``workers`` processes on this machine. Use it as a context manager:
    leaving it closes the client and any cluster it started."""
    workers = check_workers(workers)
    if scheduler and cluster:
        raise InputError("--scheduler and --cluster exclude each other: connect to a cluster or start one")
    if scheduler or cluster:
        from .cluster import DaskExecutor

        if scheduler:
            return DaskExecutor.connect(scheduler)
        if cluster != "local":
            raise InputError(f"--cluster {cluster}: unknown (choose local, or --scheduler ADDRESS)")
        return DaskExecutor.local(workers or default_workers())
    return LocalExecutor(workers or default_workers())


def check_workers(workers):
    """``workers`` as a whole number of at least 1, or None (every core)."""
    if workers is None:
        return None
    if isinstance(workers, bool) or int(workers) != workers or workers < 1:
        raise InputError(f"--workers must be at least 1, got {workers}")
    return int(workers)


def _sweep(config, out_dir, fresh, progress, executor):
    design = config.design()
    # one command at a time: two sweeps in one folder would each run the other's pending runs
    with sweep_folder(out_dir, fresh):
        return _sweep_locked(config, out_dir, fresh, progress, executor, design)


def _sweep_locked(config, out_dir, fresh, progress, executor, design):
    store = SweepStore.create_or_resume(out_dir, config.identity(), design, fresh=fresh)
    done = store.done_ids()
    values = design[list(PARAMETERS)].to_numpy()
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


class LocalExecutor:
    """Runs on this machine: in this process for one worker, else over a pool of ``workers``
    spawned processes, each with its own RunContext (meshes prepared and kernels loaded once
    per process, not per run). The executor interface, shared with the Dask executor:
    ``run(context, store, pending, bar)`` simulates the ``pending`` (run_id, params) rows with
    ``context`` and stores each finished batch in ``store`` as it comes back."""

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
            for batch in _batches(pending, 1):
                rows = []
                try:
                    for run_id, params in batch:
                        rows.append(context.run(run_id, params))
                finally:  # Ctrl-C keeps the runs of this batch that had finished
                    store.write_batch(rows)
                if bar:
                    bar.update(len(batch))
        else:
            _run_pool(context.config, store, _batches(pending, self.workers), self.workers, bar)


def _run_pool(config, store, batches, workers, bar, batch_fn=None, init_fn=None):
    """Batches over a pool of ``workers`` spawned processes. A worker that dies (killed, out of
    memory) breaks the pool: the batches in flight are then rerun one run at a time, alone, in
    a fresh pool, so that the run that kills a worker is found and recorded as failed while
    every other run still gets done. ``batch_fn`` and ``init_fn`` replace the worker's
    functions (tests: a worker that dies on purpose)."""
    batch_fn = batch_fn or _worker_batch
    init_fn = init_fn or _worker_init
    identity = config.identity()
    context = multiprocessing.get_context("spawn")  # no fork of a process that may hold threads
    # a spawned worker unpickles its initializer before it runs it: the initializer is the
    # lightweight lifeline.start, which ties the worker to this process first and only then
    # imports the real one (named, not pickled, so that unpickling imports nothing heavy).
    # The workers are spawned by the thread that submits, which outlives the pool (Linux's
    # parent-death signal follows the spawning thread).
    initargs = (os.getpid(), f"{init_fn.__module__}:{init_fn.__qualname__}", identity)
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
                        future = pool.submit(batch_fn, suspects[0])
                        in_flight[future] = (suspects.popleft(), True)
                else:
                    while queue and len(in_flight) < 2 * workers:
                        future = pool.submit(batch_fn, queue[0])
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
                    store.write_batch([failed_row(run_id, params) for run_id, params in batch])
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


WORKER_DIED = "the worker process running it died"


def failed_row(run_id, params, reason=WORKER_DIED):
    """The result row of a run that could not be done, with the reason in its status."""
    row = {"run_id": int(run_id)}
    row.update({name: float(v) for name, v in zip(PARAMETERS, params)})
    row.update({key: float("nan") for key in RESULT_COLUMNS})
    row.update(status=f"failed: {' '.join(str(reason).split())}", completed=False, steps=0)
    return row

