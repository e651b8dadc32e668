"""Local refinement of a sweep's optimum (``--refine``): a bounded, derivative-free search.

From the best feasible sampled points, SciPy's COBYLA minimises E_dist over the free
parameters and the swept [controller] gains, if any (scaled to the unit cube, so one trust radius fits steering and ratios alike)
subject to eps_RMS <= eps_acc and the parameter bounds, with at most ``budget`` extra
simulations in all. A run that fails, is pruned or (by default) does not complete the arc
counts as violating the constraint. The result never enters the sweep's results: it is
reported on its own, with how much it saved against the best sample.
"""

import math

import numpy as np
from scipy.optimize import minimize

from ..sweep.context import RunContext
from ..sweep.space import PARAMETERS
from .select import OBJECTIVES


class _Budget(Exception):
    pass


def refine(config, starts, eps_acc_m, objective="elec", budget=200, allow_incomplete=False, context=None):
    """Refine from ``starts`` (result rows, best first) and return the report (a dict).

    Each start gets an equal share of the budget; rhobeg 0.05 of each range. The report has
    ``best_sample`` and ``refined`` (parameters, steering [deg], speeds [RPM], eps_RMS, E_dist),
    ``improvement_J_per_m`` and ``improvement_rel`` (positive: the refined point spends less),
    ``extra_simulations`` and ``budget``."""
    column = OBJECTIVES[objective]
    context = context or RunContext(config)
    space = config.space
    n_free = len(space.dimensions)
    runs = []
    stop_at = [budget]

    def simulate_unit(u):
        if len(runs) >= stop_at[0]:
            raise _Budget
        params = space.scale(np.clip(u, 0.0, 1.0))[0]
        row = context.run(-1 - len(runs), params)
        runs.append(row)
        return row

    def feasible(row):
        return (row["status"] == "ok" and (row["completed"] or allow_incomplete)
                and math.isfinite(row["eps_rms_m"]) and row["eps_rms_m"] <= eps_acc_m
                and math.isfinite(row[column]))

    best_sample = dict(starts[0]) if starts else None
    share = max(1, budget // max(1, len(starts)))
    for start in starts:
        if len(runs) >= budget:
            break
        cache = {}

        def evaluate(u, cache=cache):
            key = tuple(np.round(np.clip(u, 0.0, 1.0), 12))
            if key not in cache:
                cache[key] = simulate_unit(np.array(key))
            return cache[key]

        def energy(u):
            row = evaluate(u)
            return row[column] if math.isfinite(row[column]) else 1e6

        def margin(u):
            row = evaluate(u)
            if row["status"] != "ok" or not (row["completed"] or allow_incomplete) or not math.isfinite(row["eps_rms_m"]):
                return -1.0
            return (eps_acc_m - row["eps_rms_m"]) / eps_acc_m

        u0 = space.unit([start[name] for name in space.columns])[0]
        stop_at[0] = min(budget, len(runs) + share)
        try:
            # COBYLA wants at least n + 2 evaluations; the budget stops it wherever it stands
            minimize(energy, u0, method="COBYLA", constraints=[{"type": "ineq", "fun": margin}],
                     bounds=[(0.0, 1.0)] * n_free,
                     options={"rhobeg": 0.05, "maxiter": max(share, n_free + 2), "tol": 1e-4})
        except _Budget:
            pass
    candidates = [r for r in runs if feasible(r)]
    refined = min(candidates, key=lambda r: (r[column], r["eps_rms_m"])) if candidates else None
    report = {
        "objective": objective,
        "eps_acc_m": eps_acc_m,
        "budget": budget,
        "extra_simulations": len(runs),
        "starts": [int(s["run_id"]) for s in starts],
        "best_sample": _point(best_sample, config, column),
        "refined": _point(refined, config, column),
        "improvement_J_per_m": None,
        "improvement_rel": None,
    }
    if refined is not None and best_sample is not None and refined[column] < best_sample[column]:
        report["improvement_J_per_m"] = best_sample[column] - refined[column]
        report["improvement_rel"] = report["improvement_J_per_m"] / best_sample[column]
    elif refined is not None and best_sample is not None:
        report["improvement_J_per_m"] = 0.0
        report["improvement_rel"] = 0.0
        report["refined"] = _point(best_sample, config, column)
    return report


def _point(row, config, column):
    if row is None:
        return None
    params = [float(row[name]) for name in config.space.columns]
    command = config.command(params)
    gains = config.space.gains_of(params)
    return {
        "run_id": int(row["run_id"]) if row["run_id"] >= 0 else None,
        "parameters": dict(zip(config.space.columns, params)),
        **({"gains": gains} if gains else {}),  # as best.json has them, for a sweep of gains
        "steer_deg": list(command.steer_deg),
        "rpm": list(command.wheel_rpm),
        "ratios": params[2:len(PARAMETERS)],
        "eps_rms_m": float(row["eps_rms_m"]),
        "eps_rms_rel": float(row["eps_rms_rel"]),
        "e_dist_J_per_m": float(row[column]),
        "completed": bool(row["completed"]),
    }
