"""Selection of the optimum from a sweep's results (SPEC §7, the study's Algorithm 2) and the
study's table of optima.

A results table has one row per run: ``run_id``, the five parameters alpha_1..alpha_5
(``steer_fl_deg``, ``steer_fr_deg``, ``ratio_fr``, ``ratio_rl``, ``ratio_rr``), ``status`` ("ok",
"pruned" or "failed: <reason>"), ``completed`` (the sector was swept), ``eps_rms_m``,
``eps_rms_rel`` (a fraction of R), ``e_dist_elec_J_per_m`` and ``e_dist_mech_J_per_m`` (NaN where
undefined). Everything here is SI; millimetres, per cent and RPM appear only in the tables and
messages written for people.
"""

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..errors import InputError
from ..sweep.space import GAIN_PREFIX, PARAMETERS
from ..validate import check_number

#: Objective name -> results column minimised by the selection.
OBJECTIVES = {"elec": "e_dist_elec_J_per_m", "mech": "e_dist_mech_J_per_m"}
REQUIRED_COLUMNS = ("run_id", *PARAMETERS, "status", "completed", "eps_rms_m", "eps_rms_rel",
                    *OBJECTIVES.values())
#: best_record keys that describe the chosen run; None when no run is feasible.
RUN_KEYS = ("run_id", "steer_deg", "rpm", "ratios", "eps_rms_m", "eps_rms_rel", "e_dist_J_per_m",
            "e_dist_elec_J_per_m", "e_dist_mech_J_per_m")


# --- validation and small conversions ----------------------------------------------------------


def objective_column(objective):
    """The results column an objective name minimises (:data:`OBJECTIVES`); InputError for an
    unknown name (the one check of an objective, which SelectionChoice and the functions here use)."""
    try:
        return OBJECTIVES[objective]
    except (KeyError, TypeError):
        raise InputError(f"unknown objective {objective!r} (choose from {', '.join(OBJECTIVES)})") from None


def _check_columns(results):
    if not isinstance(results, pd.DataFrame):
        raise InputError(f"results must be a table (pandas DataFrame), got {type(results).__name__}")
    missing = [c for c in REQUIRED_COLUMNS if c not in results.columns]
    if missing:
        raise InputError(f"results table lacks column(s) {', '.join(missing)}")


def _plain(value):
    """A JSON-ready Python value: numpy scalars unwrapped, NaN, infinities and NA as None."""
    if value is None or value is pd.NA or value is pd.NaT:
        return None
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _row_dict(frame, i=0):
    """Row ``i`` of ``frame`` as a dict of plain values (see ``_plain``)."""
    return {k: _plain(v) for k, v in frame.iloc[i].items()}


def _finite(series):
    """Boolean mask of the finite entries of a numeric column (NaN, inf and None are not)."""
    values = pd.to_numeric(series, errors="coerce").to_numpy(dtype=float)
    return pd.Series(np.isfinite(values), index=series.index)


def _ok(results):
    return results["status"].eq("ok")


def _completed(results):
    # eq(True) rather than astype(bool): a missing (NaN) flag is not a completed run
    return results["completed"].eq(True)


def _eligible(results, objective_column, allow_incomplete):
    """Runs that may compete at all: status ok, completed (unless allowed), finite eps_RMS and
    objective."""
    mask = _ok(results) & _finite(results["eps_rms_m"]) & _finite(results[objective_column])
    if not allow_incomplete:
        mask &= _completed(results)
    return mask


def _rank(frame, objective_column):
    """``frame`` sorted by the objective, then eps_RMS, then run_id (all ascending), so equal
    energies go to the more accurate run and full ties to the lower run_id; a fresh index."""
    return frame.sort_values([objective_column, "eps_rms_m", "run_id"], kind="mergesort").reset_index(drop=True)


# --- Algorithm 2 -------------------------------------------------------------------------------


def feasible_runs(results, eps_acc_m, allow_incomplete=False, objective="elec"):
    """The feasible runs of ``results`` (SPEC §7, Algorithm 2): status "ok", completed (unless
    ``allow_incomplete``), a finite eps_RMS <= ``eps_acc_m`` [m] and a finite objective
    (``OBJECTIVES[objective]``). Returns them as a DataFrame in the table's order, index kept.
    Raises InputError for a non-positive or non-finite ``eps_acc_m``, an unknown objective or a
    table without the required columns."""
    eps_acc_m = check_number("eps_acc_m", eps_acc_m, "positive")
    column = objective_column(objective)
    _check_columns(results)
    mask = _eligible(results, column, allow_incomplete)
    mask &= pd.to_numeric(results["eps_rms_m"], errors="coerce").le(eps_acc_m)
    return results[mask].copy()


@dataclass(frozen=True)
class Selection:
    """The outcome of Algorithm 2 on one results table.

    ``best``: the optimum's row as a dict of plain Python values (non-finite numbers as None), or
    None when no run is feasible. ``feasible``: the feasible runs, best first. ``total_runs``: rows
    in the table. ``most_accurate``: the row with the smallest finite eps_RMS among status-"ok"
    runs, completed or not (the one a user would look at when nothing is feasible), or None.
    """

    best: dict | None
    feasible: pd.DataFrame
    total_runs: int
    eps_acc_m: float
    objective: str
    allow_incomplete: bool
    most_accurate: dict | None

    @property
    def objective_column(self):
        return OBJECTIVES[self.objective]


def select(results, eps_acc_m, objective="elec", allow_incomplete=False):
    """Algorithm 2 of the study (SPEC §7): keep the runs with eps_RMS <= ``eps_acc_m`` [m] that
    finished with status "ok" and (unless ``allow_incomplete``) swept the sector, with a finite
    objective; sort them by the objective [J/m] ascending; the first is the optimum. Ties go to
    the smaller eps_RMS, then to the smaller run_id, so the choice does not depend on row order.
    Raises InputError as ``feasible_runs`` does."""
    feasible = feasible_runs(results, eps_acc_m, allow_incomplete, objective)
    ranked = _rank(feasible, OBJECTIVES[objective])
    candidates = results[_ok(results) & _finite(results["eps_rms_m"])]
    candidates = candidates.sort_values(["eps_rms_m", "run_id"], kind="mergesort")
    return Selection(
        best=_row_dict(ranked) if len(ranked) else None,
        feasible=ranked,
        total_runs=len(results),
        eps_acc_m=float(eps_acc_m),
        objective=objective,
        allow_incomplete=bool(allow_incomplete),
        most_accurate=_row_dict(candidates) if len(candidates) else None,
    )


def run_values(row, ref_rpm=6.0):
    """Steering [deg] (FL, FR), wheel speeds [RPM] (FL, FR, RL, RR) and speed ratios (FR, RL, RR)
    of a results row: the FL wheel turns at ``ref_rpm``, the others at their ratio times it
    (SPEC §7, alpha_3..alpha_5)."""
    ratios = [float(row["ratio_fr"]), float(row["ratio_rl"]), float(row["ratio_rr"])]
    return {
        "steer_deg": [float(row["steer_fl_deg"]), float(row["steer_fr_deg"])],
        "rpm": [float(ref_rpm)] + [r * float(ref_rpm) for r in ratios],
        "ratios": ratios,
    }


def run_gains(row):
    """{gain name: value} of the swept [controller] gains in a results row (its ``gain_NAME``
    columns; issue 16), {} for a sweep that swept none."""
    return {k[len(GAIN_PREFIX):]: float(v) for k, v in row.items() if k.startswith(GAIN_PREFIX)}


def gains_text(gains):
    """The swept gains of an optimum for people: "k_yaw_per_s 12.3, k_heading 0.85"."""
    return ", ".join(f"{name} {value:.4g}" for name, value in gains.items())


def best_record(selection, ref_rpm=6.0, radius_m=None):
    """The optimum as written to best.json: JSON-serialisable, None for anything undefined (no
    NaN). Keys: run_id, steer_deg [FL, FR] [deg], rpm [FL, FR, RL, RR], ratios [FR, RL, RR],
    eps_rms_m, eps_rms_rel (fraction of R), e_dist_J_per_m (the objective's value),
    e_dist_elec_J_per_m, e_dist_mech_J_per_m, objective, feasible_runs, total_runs, eps_acc_m,
    radius_m, allow_incomplete; where the sweep swept [controller] gains (``gain_NAME``
    columns), also ``gains``: {name: value} the optimum ran with. With no feasible run the
    run-specific keys (``RUN_KEYS``, and gains) are None and feasible_runs is 0. ``ref_rpm`` is
    the FL wheel speed the ratios multiply."""
    ref_rpm = check_number("ref_rpm", ref_rpm, "positive")
    if radius_m is not None:
        radius_m = check_number("radius_m", radius_m, "positive")
    record = dict.fromkeys(RUN_KEYS)
    best = selection.best
    if best is not None:
        record.update(run_values(best, ref_rpm))
        record["run_id"] = int(best["run_id"])
        for key in ("eps_rms_m", "eps_rms_rel", *OBJECTIVES.values()):
            record[key] = _plain(best.get(key))
        record["e_dist_J_per_m"] = record[selection.objective_column]
    if any(str(c).startswith(GAIN_PREFIX) for c in selection.feasible.columns):
        record["gains"] = run_gains(best) if best is not None else None
    record.update(
        objective=selection.objective,
        feasible_runs=len(selection.feasible),
        total_runs=int(selection.total_runs),
        eps_acc_m=float(selection.eps_acc_m),
        radius_m=radius_m,
        allow_incomplete=bool(selection.allow_incomplete),
    )
    return record


def _mm(length_m):
    """A length [m] written in millimetres for a message: one decimal, more digits below 1 mm."""
    mm = 1e3 * length_m
    return f"{mm:.1f}" if abs(mm) >= 1.0 else f"{mm:.3g}"


def no_feasible_message(selection):
    """One line for a selection with no feasible run: the threshold, how many runs were tried,
    and the most accurate status-"ok" run (with why it did not qualify when its eps_RMS did).
    Raises ValueError for a selection that has an optimum."""
    if selection.best is not None:
        raise ValueError("the selection has a feasible run")
    conditions = "status ok" if selection.allow_incomplete else "completed, status ok"
    head = (f"no feasible run: none of {selection.total_runs} runs has eps_RMS <= "
            f"{_mm(selection.eps_acc_m)} mm ({conditions})")
    acc = selection.most_accurate
    if acc is None:
        return f"{head}; no run finished with status ok"
    why = []
    if not selection.allow_incomplete and acc.get("completed") is not True:
        why.append("not completed")
    if _plain(acc.get(selection.objective_column)) is None:
        why.append(f"{selection.objective} E_dist undefined")
    reason = f", {', '.join(why)}" if why else ""
    return f"{head}; the most accurate has eps_RMS {_mm(acc['eps_rms_m'])} mm (run {acc['run_id']}{reason})"


# --- tables for reports ------------------------------------------------------------------------


def _fmt(value, spec, scale=1.0):
    value = _plain(value)
    return "n/a" if value is None else format(scale * value, spec)


def _markdown(header, lines):
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(cells) + " |" for cells in lines]
    return "\n".join(out) + "\n"


def _normalised(row, ref_rpm, radius_m):
    """A best_record-style dict from either a best_record dict (has "rpm") or a results row."""
    row = dict(row)
    if "rpm" not in row and row.get("run_id") is not None:
        row.update(run_values(row, ref_rpm))
    if row.get("radius_m") is None:
        row["radius_m"] = radius_m
    if _plain(row.get("eps_rms_rel")) is None and _plain(row.get("eps_rms_m")) is not None and row["radius_m"]:
        row["eps_rms_rel"] = row["eps_rms_m"] / row["radius_m"]
    return row


def study_table(rows, ref_rpm=6.0, radius_m=None):
    """A Markdown table in the study's format (SPEC §7): label, steering FL/FR [deg], wheel speeds
    FL, FR, RL, RR [RPM], eps_RMS [mm], eps_RMS/R [%], E_dist electrical and mechanical [J/m].

    ``rows``: a list of dicts, each either a best_record dict (it has "rpm" and "steer_deg") or a
    results row (``Selection.best``, a record of ``Selection.feasible``), whose speeds are its
    ratios times ``ref_rpm``. An optional "label" key names the row (the label column appears when
    any row has one); a row with run_id None (no feasible run) shows n/a. ``radius_m`` fills in the
    radius where a row has none; eps_RMS/R is the row's own, or eps_RMS / R when it has none and R
    is known. An R [m] column appears when any row has a radius."""
    ref_rpm = check_number("ref_rpm", ref_rpm, "positive")
    if radius_m is not None:
        radius_m = check_number("radius_m", radius_m, "positive")
    rows = [_normalised(r, ref_rpm, radius_m) for r in rows]
    labels = any(r.get("label") is not None for r in rows)
    radii = any(r.get("radius_m") is not None for r in rows)
    header = (["label"] if labels else []) + (["R [m]"] if radii else []) + [
        "steering FL [deg]", "steering FR [deg]", "FL [RPM]", "FR [RPM]", "RL [RPM]", "RR [RPM]",
        "eps_RMS [mm]", "eps_RMS/R [%]", "E_dist elec [J/m]", "E_dist mech [J/m]"]
    lines = []
    for r in rows:
        steer = r.get("steer_deg") or [None] * 2
        rpm = r.get("rpm") or [None] * 4
        cells = ([str(r.get("label") or "")] if labels else []) + ([_fmt(r.get("radius_m"), ".2f")] if radii else [])
        cells += [_fmt(v, ".1f") for v in steer] + [_fmt(v, ".2f") for v in rpm]
        cells += [_fmt(r.get("eps_rms_m"), ".1f", 1e3), _fmt(r.get("eps_rms_rel"), ".2f", 1e2),
                  _fmt(r.get("e_dist_elec_J_per_m"), ".1f"), _fmt(r.get("e_dist_mech_J_per_m"), ".2f")]
        lines.append(cells)
    return _markdown(header, lines)
