"""What every run of a sweep shares, and one run as a result row (SPEC §7, Algorithm 1).

A :class:`RunContext` is built once per process (meshes prepared, kernels loaded) and runs the
design's rows one by one. Runs are independent and deterministic: the same design gives the
same rows whatever the process or the number of workers. A pool worker process holds one
context in a module global, set up by :func:`worker_init` and used by :func:`worker_batch`.
"""

import numpy as np

from ..rover.simulate import prepare_wheels, simulate
from .config import SweepConfig
from .space import ParameterSpace
#: Columns of a result row (the contract of DIR/results/), after the five parameters and the
#: swept gains (``gain_NAME``, only where a sweep sweeps gains).
RESULT_COLUMNS = ("status", "completed", "eps_rms_m", "eps_rms_rel", "e_dist_elec_J_per_m", "e_dist_mech_J_per_m",
                  "distance_m", "sim_time_s", "wall_time_s", "steps", "swept_angle_deg", "energy_elec_J",
                  "energy_mech_J", "initial_sinkage_m")


class RunContext:
    """What every run of a sweep shares, built once per process: meshes, task, settings."""

    def __init__(self, config, wheels=None):
        self.config = config
        self.wheels = prepare_wheels(config.rover) if wheels is None else wheels
        self.task = config.task()
        self.settings = config.settings()

    def run(self, run_id, params):
        """One simulation of the design row ``run_id`` with ``params`` (``space.columns``
        order: the five parameters, then the swept gains), as a result row, the gains it ran
        with in their ``gain_NAME`` columns. Never raises: a run that cannot be done is a row
        with the reason."""
        params = [float(v) for v in np.asarray(params, dtype=float)]
        row = {"run_id": int(run_id)}
        row.update(zip(self.config.space.columns, params))
        try:
            command = self.config.command(params)
            result = simulate(self.config.rover_for(params), self.config.medium, command, self.task, self.settings,
                              wheels=self.wheels, allow_out_of_range=self.config.space.allow_out_of_range)
            s = result.summary
            for key in RESULT_COLUMNS:
                value = s[key]
                row[key] = float("nan") if value is None else value
        except Exception as exc:  # noqa: BLE001 - a run never takes the sweep down: it is recorded with its reason
            row = failed_row(run_id, params, f"{type(exc).__name__}: {exc}", self.config.space.columns)
        row["completed"] = bool(row["completed"])
        row["steps"] = int(row["steps"])
        return row

    def run_batch(self, batch):
        return [self.run(run_id, params) for run_id, params in batch]


_CONTEXT = None


def worker_init(identity):
    """A pool worker's set-up (run by :func:`.lifeline.start` once the worker is tied to its
    parent): the RunContext of the sweep ``identity`` (SweepConfig.identity()) describes."""
    global _CONTEXT
    _CONTEXT = RunContext(SweepConfig.from_identity(identity))


def worker_batch(batch):
    """The result rows of ``batch`` ((run_id, params) pairs) in a pool worker."""
    return _CONTEXT.run_batch(batch)


def run_columns(identity):
    """The values of a design row of the sweep ``identity`` (after run_id): the five parameters,
    then the swept gains' ``gain_NAME`` columns."""
    return ParameterSpace.from_dict(identity["space"]).columns


WORKER_DIED = "the worker process running it died"


def failed_row(run_id, params, reason, columns):
    """The result row of a run that could not be done, with the reason in its status; ``params``
    in the order of ``columns`` (the sweep's ``space.columns``, :func:`run_columns`), one each."""
    if len(params) != len(columns):
        raise ValueError(f"failed_row: {len(params)} parameters for the {len(columns)} columns {tuple(columns)}")
    row = {"run_id": int(run_id)}
    row.update({name: float(v) for name, v in zip(columns, params)})
    row.update({key: float("nan") for key in RESULT_COLUMNS})
    row.update(status=f"failed: {' '.join(str(reason).split())}", completed=False, steps=0)
    return row

