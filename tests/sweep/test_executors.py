"""The executors chosen by name, and the Dask client's loggers quiet only while asked."""

import logging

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
