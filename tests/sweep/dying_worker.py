"""Worker functions for the test of a sweep whose worker process dies (imported by spawned
processes, so they live in a module of their own, not in a test file)."""

import os

from distributed.diagnostics.plugin import WorkerPlugin

from sandsteer.sweep.context import WORKER_DIED, failed_row
from sandsteer.sweep.space import PARAMETERS

#: The run whose worker kills itself, as a segfault or the out-of-memory killer would.
DEADLY_RUN = 5


def init(identity):
    pass


def batch(batch):
    rows = []
    for run_id, params in batch:
        if run_id == DEADLY_RUN:
            os._exit(1)
        row = failed_row(run_id, params, WORKER_DIED, PARAMETERS)  # a complete row with every result column...
        row.update(status="ok", completed=True, eps_rms_m=float(run_id), steps=1)  # ...made a fake success
        row["eps_rms_rel"] = row["eps_rms_m"] / 0.6
        rows.append(row)
    return rows


class DeadlyRunPlugin(WorkerPlugin):
    """A Dask worker plugin that makes the worker process die (``os._exit``) whenever it
    simulates the command whose FL steering is ``steer_fl_deg``."""

    def __init__(self, steer_fl_deg):
        self.steer_fl_deg = steer_fl_deg

    def setup(self, worker):
        from sandsteer.sweep import context

        real = context.simulate

        def deadly(rover, medium, command, *args, **kwargs):
            if command.steer_deg[0] == self.steer_fl_deg:
                os._exit(1)
            return real(rover, medium, command, *args, **kwargs)

        context.simulate = deadly
