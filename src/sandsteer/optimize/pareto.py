"""The Pareto front of a sweep's runs in (eps_RMS, E_dist), both minimised (SPEC §7)."""

import math

import numpy as np

from .select import _check_columns, _eligible, objective_column


def pareto_front(results, objective="elec", allow_incomplete=False):
    """The runs not dominated in (eps_RMS, objective), both minimised, among those with status
    "ok", completed (unless ``allow_incomplete``) and finite values; sorted by eps_RMS, then the
    objective, then run_id. A run dominates another when it is no worse in both and better in one,
    so runs at the very same point do not dominate each other: all of them are kept.

    Sort then sweep, O(n log n): in eps_RMS order a run is on the front when its objective is
    below every earlier run's; runs repeating a point share the verdict of the first of them."""
    column = objective_column(objective)
    _check_columns(results)
    ranked = results[_eligible(results, column, allow_incomplete)]
    ranked = ranked.sort_values(["eps_rms_m", column, "run_id"], kind="mergesort").reset_index(drop=True)
    eps = ranked["eps_rms_m"].to_numpy(dtype=float)
    energy = ranked[column].to_numpy(dtype=float)
    lowest_before = np.concatenate(([math.inf], np.minimum.accumulate(energy)[:-1]))
    below = energy < lowest_before
    # identical points are consecutive after the sort; each group takes its first member's verdict
    first = np.ones(len(ranked), dtype=bool)
    first[1:] = (eps[1:] != eps[:-1]) | (energy[1:] != energy[:-1])
    keep = below[np.flatnonzero(first)[np.cumsum(first) - 1]] if len(ranked) else below
    return ranked[keep].reset_index(drop=True)
