"""Worker functions for the test of a sweep whose worker process dies (imported by spawned
processes, so they live in a module of their own, not in a test file)."""

import os

from sandsteer.sweep.run import _died

#: The run whose worker kills itself, as a segfault or the out-of-memory killer would.
DEADLY_RUN = 5


def init(identity):
    pass


def batch(batch):
    rows = []
    for run_id, params in batch:
        if run_id == DEADLY_RUN:
            os._exit(1)
        row = _died(run_id, params)  # a complete row with every result column...
        row.update(status="ok", completed=True, eps_rms_m=float(run_id), steps=1)  # ...made a fake success
        row["eps_rms_rel"] = row["eps_rms_m"] / 0.6
        rows.append(row)
    return rows
