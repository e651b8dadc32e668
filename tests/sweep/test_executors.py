"""The executors chosen by name, and the Dask client's loggers quiet only while asked."""

import logging
import time

import pytest

from sandsteer.errors import InputError
from sandsteer.sweep.executors import EXECUTORS, executor, open_executor
from sandsteer.sweep.executors.local import LocalExecutor


def test_executors_are_chosen_by_name():
    assert set(EXECUTORS) == {"local", "dask"}
    with executor("local", workers=3) as local:
        assert isinstance(local, LocalExecutor) and local.workers == 3
    with open_executor(2) as local:  # no --scheduler, no --cluster: this machine
        assert isinstance(local, LocalExecutor) and local.workers == 2
    with pytest.raises(InputError, match="unknown executor 'slurm' \\(choose from local, dask\\)"):
        executor("slurm")
    with pytest.raises(InputError, match="--workers must be at least 1"):
        executor("local", workers=0)
    with pytest.raises(InputError, match="--cluster remote: unknown"):
        open_executor(2, cluster="remote")


def test_the_dask_client_logs_are_quiet_inside_and_as_they_were_after():
    from sandsteer.sweep.executors.dask import quiet_client_logs

    client = logging.getLogger("distributed.client")
    top = logging.getLogger("distributed")
    before = (top.level, client.level)
    client.setLevel(logging.INFO)
    try:
        with quiet_client_logs():
            assert top.level == client.level == logging.CRITICAL
            assert not client.isEnabledFor(logging.ERROR)
        assert (top.level, client.level) == (before[0], logging.INFO)
        with pytest.raises(RuntimeError), quiet_client_logs():
            raise RuntimeError("the levels come back on the way out of an error too")
        assert (top.level, client.level) == (before[0], logging.INFO)
    finally:
        client.setLevel(before[1])


def test_a_cluster_left_without_workers_ends_the_sweep_in_one_line_and_loses_nothing(tmp_path, monkeypatch, capsys):
    """Dask waits for a worker forever; a sweep says after NO_WORKER_NOTE_S that it waits and
    ends after NO_WORKER_TIMEOUT_S with one line, no run recorded (as failed or otherwise), so
    that a rerun with workers does them all. The cluster here never has a worker (a scheduler
    in this process), the waits shortened."""
    from distributed import Client, LocalCluster

    from sandsteer.errors import SweepError
    from sandsteer.geometry.wheels import SmoothWheel
    from sandsteer.rover.spec import RoverSpec
    from sandsteer.sweep import executors
    from sandsteer.sweep.config import SweepConfig
    from sandsteer.sweep.executors.dask import DaskExecutor
    from sandsteer.sweep.run import run_sweep
    from sandsteer.sweep.store import SweepStore

    monkeypatch.setattr(executors.dask, "NO_WORKER_TIMEOUT_S", 1.0)
    monkeypatch.setattr(executors.dask, "NO_WORKER_NOTE_S", 0.4)
    monkeypatch.setattr(executors.dask, "NO_WORKER_POLL_S", 0.1)
    config = SweepConfig(0.6, samples=2, rover=RoverSpec(wheel=SmoothWheel()), duration_s=0.5)
    cluster = LocalCluster(n_workers=0, processes=False, dashboard_address=":0")
    with DaskExecutor(Client(cluster, set_as_default=False), cluster) as empty:
        start = time.monotonic()
        with pytest.raises(SweepError, match=r"^no Dask worker for 1 s; 0 runs stored, start workers and rerun"):
            run_sweep(config, tmp_path / "s", executor=empty, progress=False)
        assert time.monotonic() - start < 30
    assert "the Dask cluster has had no worker for" in capsys.readouterr().err
    assert SweepStore.create_or_resume(tmp_path / "s", config.identity(), config.design()).done_ids() == set()
