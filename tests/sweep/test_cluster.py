"""Sweeps on Dask clusters made of real processes on 127.0.0.1: the same table as on this
machine, and no run lost or done twice when a worker, the client or the scheduler dies.

Every process a test starts is started in a session of its own and killed with its whole
process group when the test ends, pass or fail. The tests that need only a running cluster of
separate scheduler and worker processes share one (``shared``), which is started again only
when a test left it dead (a killed scheduler); a worker a test kills is restarted by its nanny,
as on any cluster. Sweeps are small (smooth wheel, T_max 2 s)."""

import contextlib
import json
import multiprocessing.forkserver
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from sandsteer.cli import main
from sandsteer.geometry.wheels import SmoothWheel
from sandsteer.rover.spec import RoverSpec
from sandsteer.sweep.config import SweepConfig
from sandsteer.sweep.run import run_sweep
from sandsteer.sweep.store import SweepStore

BIN = Path(sys.executable).parent
ROVER = RoverSpec(wheel=SmoothWheel())
SMALL = SweepConfig(0.6, samples=8, rover=ROVER, duration_s=2.0)
CLI_SMALL = ["--radius", "0.6", "--samples", "8", "--wheel", "smooth", "--duration", "2"]
# long enough to be caught partway: 48 runs of 2 s simulated, 16 batches of 3 on two workers;
# the tests strike once the first one or two batches are stored, with some 14 batches (seconds
# of work for two cores) still to go, and fail, not pass, if the sweep has ended first
LONGER = SweepConfig(0.6, samples=48, rover=ROVER, duration_s=2.0)
CLI_LONGER = ["--radius", "0.6", "--samples", "48", "--wheel", "smooth", "--duration", "2"]
DEADLINE_S = 240.0


@contextlib.contextmanager
def forked_workers():
    """While inside, the Dask worker processes started in this process (a LocalCluster's) are
    forked from a forkserver that imports distributed and sandsteer's Dask executor once; the
    server is stopped on leaving, as its workers were."""
    import dask
    from distributed.utils import get_mp_context

    with dask.config.set({"distributed.worker.multiprocessing-method": "forkserver"}):
        get_mp_context().set_forkserver_preload(["distributed", "sandsteer.sweep.executors.dask"])
        try:
            yield
        finally:
            multiprocessing.forkserver._forkserver._stop()


def _frame(store):
    return store.results().drop(columns=["wall_time_s"])


def _raw_ids(folder):
    """Every run id in every stored part, duplicates kept."""
    return sorted(pd.read_parquet(Path(folder) / "results")["run_id"].tolist())


def _parts(folder):
    return sorted((Path(folder) / "results").glob("part-*.parquet"))


@pytest.fixture(scope="module")
def local_small(tmp_path_factory):
    return _frame(run_sweep(SMALL, tmp_path_factory.mktemp("local") / "small", workers=1, progress=False))


@pytest.fixture(scope="module")
def local_longer(tmp_path_factory):
    # one worker, in this process: the table does not depend on the number of workers
    # (tests/sweep/test_sweep.py), and no pool of processes is started for it
    return _frame(run_sweep(LONGER, tmp_path_factory.mktemp("local") / "longer", workers=1, progress=False))


def _interruptible():
    """Make sure the commands this test process starts take Ctrl-C as from a terminal. A process
    started in the background of a non-interactive shell (``.ci/run &``, nohup) begins with
    SIGINT ignored, and an ignored signal stays ignored through fork and exec: the sweep client
    would then finish every run after its SIGINT. A handled signal goes back to its default in
    the child. Set here, in the main thread, rather than in a preexec_fn, which is unsafe in a
    process with threads (the Dask clients')."""
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


class Processes:
    """Processes started for one test, each in its own session; all killed at the end."""

    def __init__(self, folder):
        self.folder = folder
        self.started = []
        _interruptible()

    def start(self, args, **kwargs):
        proc = subprocess.Popen(args, start_new_session=True, stdin=subprocess.DEVNULL, **kwargs)
        self.started.append(proc)
        return proc

    def scheduler(self, name="scheduler"):
        """A `dask scheduler` on 127.0.0.1 with a free port; returns (process, address)."""
        file = self.folder / f"{name}.json"
        proc = self.start([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", "0",
                           "--no-dashboard", "--scheduler-file", str(file)],
                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        _wait(lambda: file.exists() and file.stat().st_size > 0, "the scheduler to start", proc)
        time.sleep(0.2)  # the file is written whole, but give it a moment to be read whole
        return proc, json.loads(file.read_text())["address"]

    def workers(self, address, n=2):
        """`dask worker` with ``n`` single-threaded worker processes (under nannies, which
        restart a killed one); returns the process once all ``n`` have joined."""
        from distributed import Client

        proc = self.start([str(BIN / "dask"), "worker", address, "--nworkers", str(n), "--nthreads", "1",
                           "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        with Client(address, timeout=30, set_as_default=False) as client:
            client.wait_for_workers(n, timeout=60)
        return proc

    def sandsteer(self, args):
        return self.start([sys.executable, "-m", "sandsteer", *args], stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, text=True)

    def cluster(self):
        """A scheduler and a `dask worker` of two processes; returns (scheduler process, address)."""
        scheduler, address = self.scheduler()
        self.workers(address, 2)
        return scheduler, address

    def sweep_partway(self, where, out, batches=1):
        """`sandsteer optimize` of the longer sweep into ``out`` on ``where`` (its executor
        flags), returned once ``batches`` batches are stored."""
        cli = self.sandsteer(["optimize", *CLI_LONGER, *where, "--out", str(out)])
        _wait(lambda: (out / "results").is_dir() and len(_parts(out)) >= batches, f"{batches} stored batches", cli)
        return cli

    def kill_all(self):
        for proc in self.started:
            if proc.poll() is None:
                try:
                    os.killpg(proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
            try:
                proc.communicate(timeout=30)
            except (subprocess.TimeoutExpired, ValueError):
                pass


@pytest.fixture
def procs(tmp_path):
    p = Processes(tmp_path)
    yield p
    p.kill_all()


class SharedCluster:
    """A scheduler and a `dask worker` of two processes for the tests of this module that need
    only a running cluster. Each start is four Python processes importing distributed (the
    workers sandsteer and its kernels too, at their first sweep), so it is started once and
    again only when a test left it dead; a worker that a test killed has been restarted by its
    nanny and is waited for."""

    def __init__(self, folder):
        self.folder = folder
        self.procs = None
        self.starts = 0

    def get(self):
        """(scheduler process, address) of the cluster, running with both workers joined."""
        if self.procs is not None and self._whole():
            return self.scheduler, self.address
        if self.procs is not None:
            self.procs.kill_all()
        self.starts += 1
        folder = self.folder / f"start-{self.starts}"
        folder.mkdir()
        self.procs = Processes(folder)
        self.scheduler, self.address = self.procs.cluster()
        self.worker = self.procs.started[-1]
        return self.scheduler, self.address

    def _whole(self):
        from distributed import Client

        if self.scheduler.poll() is not None or self.worker.poll() is not None:
            return False
        try:
            with Client(self.address, timeout=10, set_as_default=False) as client:
                client.wait_for_workers(2, timeout=60)
        except (OSError, TimeoutError):
            return False
        return True

    def close(self):
        if self.procs is not None:
            self.procs.kill_all()


@pytest.fixture(scope="module")
def shared(tmp_path_factory):
    cluster = SharedCluster(tmp_path_factory.mktemp("shared-cluster"))
    yield cluster
    cluster.close()


def _wait(condition, what, proc=None, timeout_s=DEADLINE_S):
    end = time.monotonic() + timeout_s
    while not condition():
        if proc is not None and proc.poll() is not None:
            out = proc.stderr.read() if proc.stderr and not proc.stderr.closed else ""
            raise AssertionError(f"process ended (rc {proc.returncode}) while waiting for {what}: {out[-2000:]}")
        if time.monotonic() > end:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.1)


def _finish(proc, timeout_s=DEADLINE_S):
    out, err = proc.communicate(timeout=timeout_s)
    return proc.returncode, out, err


def test_a_local_cluster_of_two_processes_gives_the_local_table(local_small, tmp_path, capsys):
    """The two worker processes are forked from a forkserver that has imported distributed and
    sandsteer once, instead of each spawned to import them again (each is still a process of
    its own, as the local cluster makes them)."""
    with forked_workers():
        code = main(["optimize", *CLI_SMALL, "--cluster", "local", "--workers", "2", "--out", str(tmp_path / "s")])
    # 2 s of a 50 s arc: no run completes, so no run is feasible (exit 3), but all are stored
    assert code == 3, capsys.readouterr().err
    pd.testing.assert_frame_equal(_frame(SweepStore.open(tmp_path / "s")), local_small)
    assert _raw_ids(tmp_path / "s") == list(range(8))


def test_separate_scheduler_and_worker_processes_give_the_local_table(local_small, shared, tmp_path, capsys):
    _, address = shared.get()
    code = main(["optimize", *CLI_SMALL, "--scheduler", address, "--out", str(tmp_path / "s")])
    assert code == 3, capsys.readouterr().err
    pd.testing.assert_frame_equal(_frame(SweepStore.open(tmp_path / "s")), local_small)
    assert _raw_ids(tmp_path / "s") == list(range(8))


def test_a_worker_killed_partway_has_its_runs_redone_elsewhere(local_longer, shared, procs, tmp_path):
    from distributed import Client

    _, address = shared.get()
    out = tmp_path / "s"
    cli = procs.sweep_partway(["--scheduler", address], out)
    with Client(address, timeout=30, set_as_default=False) as client:
        pids = client.run(os.getpid)  # worker address -> pid of the worker process
        busy = [a for a, tasks in client.processing().items() if tasks]
    victim = pids[busy[0]] if busy else next(iter(pids.values()))
    stored_before = len(_raw_ids(out))
    os.kill(victim, signal.SIGKILL)
    code, _, err = _finish(cli)
    assert stored_before < 48, "the sweep ended before the worker was killed: the test proved nothing"
    assert code == 3, err  # complete, no feasible run (T_max 2 s)
    assert _raw_ids(out) == list(range(48))  # every run once: none lost, none duplicated
    frame = _frame(SweepStore.open(out))
    assert (frame["status"] == "ok").all()
    pd.testing.assert_frame_equal(frame, local_longer)


def test_a_client_killed_partway_resumes_without_redoing_finished_runs(local_longer, shared, procs, tmp_path, capsys):
    _, address = shared.get()
    out = tmp_path / "s"
    cli = procs.sweep_partway(["--scheduler", address], out, batches=2)
    os.killpg(cli.pid, signal.SIGKILL)
    cli.communicate(timeout=30)
    first = {p.name: p.read_bytes() for p in _parts(out)}
    done = _raw_ids(out)
    assert 0 < len(done) < 48, "the sweep ended before the client was killed: the test proved nothing"
    # resumed from the manifest by a new client, here in this process (the killed client was a
    # process of its own; a new one needs no start-up of its own to resume on the same cluster)
    code = main(["optimize", "--scheduler", address, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 3, err
    assert f"resuming {out}: {len(done)} of 48 runs already stored" in err
    for name, data in first.items():  # what was stored is untouched
        assert (out / "results" / name).read_bytes() == data
    new = [p for p in _parts(out) if p.name not in first]
    redone = set(pd.concat([pd.read_parquet(p) for p in new])["run_id"]) & set(done)
    assert not redone, f"finished runs redone: {sorted(redone)}"
    assert _raw_ids(out) == list(range(48))
    pd.testing.assert_frame_equal(_frame(SweepStore.open(out)), local_longer)


def test_workers_never_read_the_mesh_file_and_each_task_carries_only_its_runs(shared, tmp_path):
    """What the runs share goes to each worker once, as a plugin: the mesh file is deleted
    before any task runs, and workers see only their run ids and parameters."""
    import dataclasses

    from distributed import Client

    from sandsteer.geometry.io import FileWheel, export_stl
    from sandsteer.sweep.context import RunContext
    from sandsteer.sweep.executors import dask as sweep_dask

    mesh = tmp_path / "wheel.stl"
    export_stl(SmoothWheel().mesh(), mesh)
    config = dataclasses.replace(SMALL, rover=dataclasses.replace(ROVER, wheel=FileWheel(str(mesh))))
    design = config.design()
    store = SweepStore.create_or_resume(tmp_path / "s", config.identity(), design)
    context = RunContext(config)  # the client reads the mesh file, once
    mesh.unlink()
    values = design[["steer_fl_deg", "steer_fr_deg", "ratio_fr", "ratio_rl", "ratio_rr"]].to_numpy()
    pending = [(int(i), tuple(values[i])) for i in design["run_id"]]
    expected = pd.DataFrame(context.run_batch(pending)).drop(columns=["wall_time_s"])  # here, in this process
    submitted = []
    _, address = shared.get()  # worker processes of their own, which cannot see this process's objects
    with Client(address, timeout=30, set_as_default=False) as client:
        real_submit = client.submit

        def spy(fn, *args, **kwargs):
            submitted.append(args)
            return real_submit(fn, *args, **kwargs)

        client.submit = spy
        sweep_dask.DaskExecutor(client).run(context, store, pending, None)
    frame = _frame(store)
    assert (frame["status"] == "ok").all()
    pd.testing.assert_frame_equal(frame, expected, check_like=True)  # the same runs as in this process
    # each task carried the sweep's hash and its own runs only
    assert all(len(args) == 2 and isinstance(args[0], str) and len(args[1]) <= 8 for args in submitted)
    assert sorted(run_id for _, batch in submitted for run_id, _ in batch) == list(range(8))


def test_a_dask_cluster_gives_the_same_results(local_small, shared, tmp_path):
    """run_sweep on a scheduler's address (moved from test_sweep.py, where it started a
    LocalCluster of its own, to use the shared cluster's worker processes)."""
    _, address = shared.get()
    store = run_sweep(SMALL, tmp_path / "dask", scheduler=address, progress=False)
    pd.testing.assert_frame_equal(_frame(store), local_small)


def test_a_lost_scheduler_ends_the_sweep_in_one_line_and_a_rerun_completes_it(local_longer, shared, procs, tmp_path):
    scheduler, address = shared.get()  # the last test of the shared cluster: it kills the scheduler
    out = tmp_path / "s"
    cli = procs.sweep_partway(["--scheduler", address], out)
    os.killpg(scheduler.pid, signal.SIGKILL)
    start = time.monotonic()
    code, _, err = _finish(cli, timeout_s=120)
    assert time.monotonic() - start < 60
    assert code == 1
    lines = [line for line in err.strip().splitlines() if not line.startswith("sweep: ")]  # progress
    assert len(lines) == 1 and lines[0].startswith("sandsteer: error: lost the Dask scheduler"), err
    assert lines[0].endswith("rerun to resume")
    stored = _raw_ids(out)
    assert 0 < len(stored) < 48 and len(set(stored)) == len(stored)
    # another executor (here: this process) finishes the same sweep
    assert main(["optimize", "--workers", "1", "--out", str(out)]) == 3
    assert _raw_ids(out) == list(range(48))
    pd.testing.assert_frame_equal(_frame(SweepStore.open(out)), local_longer)


def test_ctrl_c_on_a_local_cluster_stops_cleanly_and_the_store_resumes(local_longer, procs, tmp_path):
    out = tmp_path / "s"
    # twice the longer sweep's runs: 48 short runs on two workers end within seconds, sometimes
    # before the interrupt arrived; its first 48 runs are the longer sweep's (the same design)
    cli = procs.sandsteer(["optimize", *CLI_LONGER, "--samples", "96", "--cluster", "local", "--workers", "2",
                           "--out", str(out)])
    _wait(lambda: (out / "results").is_dir() and len(_parts(out)) >= 1, "1 stored batch", cli)
    # the client holds the folder while the cluster runs: its pid in the store's lock, which is
    # the executor's no matter (test_store_safety has a second command refused by a holder with
    # a local pool)
    assert (out / ".lock").read_text().startswith(f"pid {cli.pid} ")
    os.kill(cli.pid, signal.SIGINT)
    code, _, err = _finish(cli, timeout_s=120)
    assert code == 130, err
    assert err.strip().splitlines()[-1] == "sandsteer: interrupted"
    stored = _raw_ids(out)
    assert len(set(stored)) == len(stored) and len(stored) < 96
    assert not list(out.glob(".*tmp*")) and not list((out / "results").glob(".*"))  # nothing half-written
    assert main(["optimize", "--workers", "2", "--out", str(out)]) == 3
    assert _raw_ids(out) == list(range(96))
    frame = _frame(SweepStore.open(out))
    pd.testing.assert_frame_equal(frame[frame["run_id"] < 48].reset_index(drop=True), local_longer)


def test_an_unreachable_scheduler_is_refused_in_one_line_within_a_bounded_time(tmp_path, capsys, monkeypatch):
    """The wait is the executor's connect timeout: the default is checked to be bounded, and
    the command is run with a 1 s timeout instead of waiting the default 10 s on a refused port
    (the refusal, its one line and the bound are the same; only the idle wait is shorter)."""
    from sandsteer.sweep.executors import dask as sweep_dask

    assert sweep_dask.CONNECT_TIMEOUT_S < 30.0
    monkeypatch.setattr(sweep_dask, "CONNECT_TIMEOUT_S", 1.0)
    start = time.monotonic()
    code = main(["optimize", *CLI_SMALL, "--scheduler", "tcp://127.0.0.1:9", "--out", str(tmp_path / "s")])
    elapsed = time.monotonic() - start
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("sandsteer: error: --scheduler tcp://127.0.0.1:9: cannot connect")
    assert elapsed < 30.0
    assert not (tmp_path / "s").exists()


def test_scheduler_and_cluster_together_are_a_usage_error(tmp_path, capsys):
    code = main(["optimize", *CLI_SMALL, "--scheduler", "tcp://127.0.0.1:9", "--cluster", "local",
                 "--out", str(tmp_path / "s")])
    assert code == 2
    assert "--scheduler and --cluster exclude each other" in capsys.readouterr().err
    assert not (tmp_path / "s").exists()


def test_a_run_that_raises_on_a_worker_is_recorded_with_its_reason(local_small, tmp_path, monkeypatch):
    from distributed import Client, LocalCluster

    from sandsteer.sweep import context as sweep_context
    from sandsteer.sweep.executors.dask import DaskExecutor

    real = sweep_context.simulate

    def flaky(rover, medium, command, *args, **kwargs):
        if command.steer_deg[0] == pytest.approx(local_small.loc[3, "steer_fl_deg"], abs=0):
            raise FloatingPointError("overflow in run 3")
        return real(rover, medium, command, *args, **kwargs)

    monkeypatch.setattr(sweep_context, "simulate", flaky)  # workers are threads of this process here
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=":0") as cluster, \
            Client(cluster, set_as_default=False) as client:
        store = run_sweep(SMALL, tmp_path / "s", executor=DaskExecutor(client), progress=False)
    frame = _frame(store).set_index("run_id")
    assert frame.loc[3, "status"] == "failed: FloatingPointError: overflow in run 3"
    assert frame.loc[3, "steps"] == 0 and pd.isna(frame.loc[3, "eps_rms_m"])
    others = frame.drop(index=3)
    pd.testing.assert_frame_equal(others, local_small.set_index("run_id").drop(index=3))


def _close_killing_cluster(cluster):
    """Close a LocalCluster whose workers were being killed and replaced. Its teardown can meet
    a nanny whose replacement process has not started yet, and then distributed asserts "can
    only join a started process" (seen once from a fresh clone under load); the sweep is over
    by then, and that race is distributed's, not the sweep's. Any other error is raised."""
    try:
        cluster.close()
    except AssertionError as exc:
        if "can only join a started process" not in str(exc):
            raise


def test_a_run_that_kills_every_worker_it_meets_is_found_and_recorded_as_failed(tmp_path):
    import dask
    from distributed import Client, LocalCluster

    from sandsteer.sweep.context import WORKER_DIED
    from sandsteer.sweep.executors.dask import DaskExecutor

    from . import dying_worker

    config = SweepConfig(0.6, samples=48, rover=ROVER, duration_s=0.5)  # batches of 3 on 2 workers
    deadly = 10
    steer = float(config.design().loc[deadly, "steer_fl_deg"])
    # the deadly run kills about eight workers before it is found: each replacement is forked
    # from a server that has imported distributed and sandsteer once, not spawned to import
    # them again (a worker is still a process of its own, which dies and is replaced)
    with dask.config.set({"distributed.scheduler.allowed-failures": 1,
                          "distributed.worker.multiprocessing-method": "forkserver"}):
        from distributed.utils import get_mp_context

        get_mp_context().set_forkserver_preload(["distributed", "sandsteer.sweep.executors.dask"])
        try:
            cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0")
            try:
                with Client(cluster, set_as_default=False) as client:
                    client.register_plugin(dying_worker.DeadlyRunPlugin(steer), name="deadly-run")
                    store = run_sweep(config, tmp_path / "s", executor=DaskExecutor(client), progress=False)
            finally:
                _close_killing_cluster(cluster)
        finally:
            multiprocessing.forkserver._forkserver._stop()  # the server goes with the test, as its workers did
    assert _raw_ids(tmp_path / "s") == list(range(48))
    frame = store.results().set_index("run_id")
    assert frame.loc[deadly, "status"] == f"failed: {WORKER_DIED}"
    assert (frame.drop(index=deadly)["status"] == "ok").all()


def test_the_slurm_example_runs_the_sweep_on_the_cluster_it_asks_for(local_small, procs, tmp_path):
    # dask-jobqueue's SLURMCluster stood in for by a LocalCluster that records how it was asked
    fake = tmp_path / "fake"
    fake.mkdir()
    (fake / "dask_jobqueue.py").write_text(
        "import json, os\n"
        "from distributed import LocalCluster\n"
        "class SLURMCluster(LocalCluster):\n"
        "    def __init__(self, **kwargs):\n"
        "        self.asked = kwargs\n"
        "        super().__init__(n_workers=0, threads_per_worker=1, processes=False, protocol='tcp://', dashboard_address=':0')\n"
        "    def scale(self, n=None, jobs=None, **kwargs):\n"
        "        if jobs is None:\n"
        "            return super().scale(n, **kwargs)\n"
        "        json.dump({**self.asked, 'jobs': jobs}, open(os.environ['FAKE_SLURM_LOG'], 'w'))\n"
        "        return super().scale(2)\n", encoding="utf-8")
    example = Path(__file__).parents[2] / "examples" / "slurm_sweep.py"
    env = {**os.environ, "PYTHONPATH": str(fake), "FAKE_SLURM_LOG": str(tmp_path / "asked.json")}
    proc = procs.start([sys.executable, str(example), "--jobs", "3", "--cores", "4", "--memory", "8GB",
                        "--queue", "short", "--", *CLI_SMALL, "--out", str(tmp_path / "s")],
                       env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    code, out, err = _finish(proc)
    assert code == 3, out + err[-3000:]  # sandsteer optimize's own status: complete, no feasible run
    asked = json.loads((tmp_path / "asked.json").read_text())
    assert asked["jobs"] == 3 and asked["cores"] == 4 and asked["processes"] == 4
    assert asked["memory"] == "8GB" and asked["queue"] == "short"
    pd.testing.assert_frame_equal(_frame(SweepStore.open(tmp_path / "s")), local_small)
