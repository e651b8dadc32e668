"""Front steering against differential steering (SPEC §7): both strategies optimised per
radius, their optima side by side and the energy FS saves.

:func:`plan_comparison` resolves and checks the study's sweeps (one folder per radius and
strategy) before anything runs; :func:`compare_strategies` runs them, selects on each and
writes the comparison (comparison.md, comparison.csv, comparison.png) into the study folder,
returning it as a :class:`Comparison`. :func:`comparison_rows` and :func:`comparison_table`
build the comparison from selection records alone.
"""

import contextlib
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from ..errors import InputError
from ..files import atomic_write
from ..sweep import options as so
from ..sweep.config import SweepConfig
from ..sweep.executors import open_executor
from ..sweep.run import run_sweep
from ..sweep.space import STRATEGIES
from ..sweep.store import different_sweep, folder_lock, read_manifest, sweep_folder
from ..validate import check_number
from .outputs import runs_note, save_figure, write_selection
from .select import _fmt, _markdown, _plain, gains_text

#: The radii [m] of the study when none are given.
DEFAULT_RADII_M = (0.45, 0.6, 0.9)


def saving_rel(e_fs_J_per_m, e_ds_J_per_m):
    """The relative energy saving of FS over DS, (E_DS - E_FS) / E_DS, or None when either energy
    is undefined or E_DS is not positive (no meaningful base to compare with)."""
    e_fs, e_ds = _plain(e_fs_J_per_m), _plain(e_ds_J_per_m)
    if e_fs is None or e_ds is None or e_ds <= 0.0:
        return None
    return (e_ds - e_fs) / e_ds


COMPARISON_KEYS = ("radius_m", "strategy", "run_id", "steer_deg", "rpm", "eps_rms_m", "eps_rms_rel",
                   "e_dist_J_per_m", "objective", "feasible_runs", "total_runs", "saving_rel")


def comparison_rows(pairs):
    """Rows of the FS-vs-DS comparison (SPEC §7: optimise both strategies per radius, report both
    and the saving). ``pairs``: a sequence of ``(radius_m, fs_record, ds_record)``, the records from
    ``best_record`` (either may have run_id None: no feasible run). Returns, in input order, one dict
    per radius and strategy (FS first) with ``COMPARISON_KEYS``; ``saving_rel`` = (E_DS - E_FS) /
    E_DS on the FS row (None where not computable), None on DS rows. Raises InputError for a bad
    radius, a record whose radius disagrees, or FS and DS optimised for different objectives."""
    rows = []
    for radius_m, fs, ds in pairs:
        radius_m = check_number("radius_m", radius_m, "positive")
        if fs["objective"] != ds["objective"]:
            raise InputError(f"R = {radius_m:g} m: FS optimised {fs['objective']} energy but DS "
                             f"{ds['objective']}; compare the same objective")
        for strategy, record in zip(STRATEGIES, (fs, ds)):
            r = record.get("radius_m")
            if r is not None and not math.isclose(r, radius_m, rel_tol=1e-9):
                raise InputError(f"the {strategy.upper()} record is for R = {r:g} m, listed under R = {radius_m:g} m")
            row = {k: record.get(k) for k in COMPARISON_KEYS}
            if "gains" in record:  # a sweep of [controller] gains: the ones its optimum ran with
                row["gains"] = record["gains"]
            row.update(radius_m=radius_m, strategy=strategy, saving_rel=None)
            rows.append(row)
        rows[-2]["saving_rel"] = saving_rel(fs.get("e_dist_J_per_m"), ds.get("e_dist_J_per_m"))
    return rows


def comparison_table(rows):
    """The comparison rows (from ``comparison_rows``) as (Markdown table, DataFrame for CSV). The
    DataFrame has one column per scalar: the lists become steer_fl_deg, steer_fr_deg and
    rpm_fl..rpm_rr, and swept [controller] gains, where the sweeps swept any, gain_NAME columns
    (a "gains" column of the table); undefined values are NaN (or None for run_id)."""
    swept = []
    for r in rows:
        swept += [name for name in (r.get("gains") or {}) if name not in swept]
    header = ["R [m]", "strategy", "run", "steering FL/FR [deg]", "FL, FR, RL, RR [RPM]", "eps_RMS [mm]",
              "eps_RMS/R [%]", "E_dist [J/m]", "objective", "feasible/total", "FS saving [%]"]
    if swept:
        header.append("gains")
    lines, flat = [], []
    for r in rows:
        steer = r.get("steer_deg") or [None] * 2
        rpm = r.get("rpm") or [None] * 4
        lines.append([
            _fmt(r["radius_m"], ".2f"), r["strategy"].upper(),
            "n/a" if r.get("run_id") is None else str(r["run_id"]),
            "n/a" if r.get("steer_deg") is None else "/".join(_fmt(v, ".1f") for v in steer),
            "n/a" if r.get("rpm") is None else ", ".join(_fmt(v, ".2f") for v in rpm),
            _fmt(r.get("eps_rms_m"), ".1f", 1e3), _fmt(r.get("eps_rms_rel"), ".2f", 1e2),
            _fmt(r.get("e_dist_J_per_m"), ".1f"), str(r.get("objective")),
            f"{r.get('feasible_runs')}/{r.get('total_runs')}",
            "" if r["strategy"] != "fs" else _fmt(r.get("saving_rel"), ".1f", 1e2),
        ] + ([gains_text(r["gains"]) if r.get("gains") else "n/a"] if swept else []))
        flat.append({
            "radius_m": r["radius_m"], "strategy": r["strategy"], "run_id": r.get("run_id"),
            "steer_fl_deg": steer[0], "steer_fr_deg": steer[1],
            **{f"rpm_{w}": v for w, v in zip(("fl", "fr", "rl", "rr"), rpm)},
            **{k: r.get(k) for k in ("eps_rms_m", "eps_rms_rel", "e_dist_J_per_m", "objective",
                                     "feasible_runs", "total_runs", "saving_rel")},
            **{f"gain_{name}": (r.get("gains") or {}).get(name) for name in swept},
        })
    gain_columns = [f"gain_{name}" for name in swept]
    frame = pd.DataFrame(flat, columns=["radius_m", "strategy", "run_id", "steer_fl_deg", "steer_fr_deg",
                                        "rpm_fl", "rpm_fr", "rpm_rl", "rpm_rr", "eps_rms_m", "eps_rms_rel",
                                        "e_dist_J_per_m", "objective", "feasible_runs", "total_runs",
                                        "saving_rel", *gain_columns])
    float_columns = ["steer_fl_deg", "steer_fr_deg", "rpm_fl", "rpm_fr", "rpm_rl", "rpm_rr", "eps_rms_m",
                     "eps_rms_rel", "e_dist_J_per_m", "saving_rel", *gain_columns]
    frame[float_columns] = frame[float_columns].astype(float)
    frame["run_id"] = frame["run_id"].astype("Int64")
    return _markdown(header, lines), frame


# --- the study: a sweep per radius and strategy, selected and compared ---------------------------


@dataclass(frozen=True)
class StudySweep:
    """One sweep of the comparison: its radius [m] and strategy, its folder in the study
    folder, its configuration and selection threshold eps_acc [m], and the configuration the
    folder held before (None: a new sweep)."""

    radius_m: float
    strategy: str
    folder: Path
    config: SweepConfig
    eps_acc_m: float
    base: SweepConfig | None

    @property
    def label(self):
        return f"R = {self.radius_m:g} m, {self.strategy.upper()}"


def study_folder(out_dir, radius_m, strategy):
    """The folder of one sweep in the study folder: 0.6 -> r0.6_fs (12 significant digits, so
    near-equal radii stay apart)."""
    return Path(out_dir) / f"r{radius_m:.12g}_{strategy}"


def plan_comparison(out_dir, radii_m, opts):
    """The study's sweeps, FS then DS for each radius of ``radii_m``, resolved from ``opts``
    (the options of :func:`sandsteer.sweep.options.options_from`) over what each folder holds;
    every configuration is checked before any run starts. Raises InputError where a folder of
    ``out_dir`` holds a different sweep."""
    out = Path(out_dir)
    sweeps = []
    for radius in radii_m:
        for strategy in STRATEGIES:
            folder = study_folder(out, radius, strategy)
            manifest = read_manifest(folder) if folder.is_dir() else None
            base = SweepConfig.from_manifest(manifest) if manifest else None
            config = so.sweep_config(opts, base, radius_m=float(radius), strategy=strategy)
            key = different_sweep(manifest, config.identity()) if manifest is not None else None
            if key is not None:
                raise InputError(f"--out {out}: {folder.name} holds a different sweep ({key} differs); "
                                 "use another --out")
            sweeps.append(StudySweep(float(radius), strategy, folder, config, so.selection_eps_m(opts, config), base))
    return tuple(sweeps)


@dataclass(frozen=True)
class Comparison:
    """What :func:`compare_strategies` wrote: the comparison rows (:func:`comparison_rows`), the
    Markdown table and its DataFrame (comparison.csv), each sweep's selection record by
    (radius_m, strategy), the study folder and the files written there."""

    rows: list
    markdown: str
    table: pd.DataFrame
    records: dict
    objective: str
    out_dir: Path
    files: tuple

    @property
    def any_feasible(self):
        """True when some strategy has a feasible run at some radius."""
        return any(record["run_id"] is not None for record in self.records.values())


def _say_on_stderr(sweep, text):
    print(f"sandsteer: {sweep.label}: {text}", file=sys.stderr)


def compare_strategies(sweeps, out_dir, objective="elec", allow_incomplete=False, figures=True, refine_budget=0,
                       executor=None, executor_options=None, say=_say_on_stderr):
    """Run each sweep of ``sweeps`` (from :func:`plan_comparison`) into its folder (resuming what
    is stored), select on it (Algorithm 2 with ``objective``, ``allow_incomplete``,
    ``refine_budget``; its files as ``optimize`` writes them), and write the comparison into
    ``out_dir``: comparison.md, comparison.csv and, with ``figures``, comparison.png. The study
    folder is locked meanwhile. ``executor``: an open executor for every sweep (left open), else
    one opened from ``executor_options`` (the keywords of
    :func:`sandsteer.sweep.executors.open_executor`) after the lock is taken, closed at the end.
    ``say(sweep, text)`` is told what happens to each sweep (default: a line on stderr).
    Returns the :class:`Comparison`."""
    out = Path(out_dir)
    with folder_lock(out, create=True):  # the study folder for the whole study
        if executor is not None:
            chosen = contextlib.nullcontext(executor)
        else:
            chosen = open_executor(**(executor_options or {}))
        records = {}
        with chosen as running:
            for sweep in sweeps:
                say(sweep, str(sweep.folder))
                with sweep_folder(sweep.folder):
                    store = run_sweep(sweep.config, sweep.folder, executor=running)
                    note = runs_note(store, sweep.config, sweep.base)
                    if note:
                        say(sweep, note)
                    record, _, message = write_selection(
                        store, sweep.eps_acc_m, objective=objective, allow_incomplete=allow_incomplete,
                        figures=figures, refine_budget=refine_budget, runs=sweep.config.samples)
                if message:
                    say(sweep, message)
                records[sweep.radius_m, sweep.strategy] = record
        radii = [sweep.radius_m for sweep in sweeps if sweep.strategy == "fs"]  # as asked, in order
        rows = comparison_rows([(r, records[r, "fs"], records[r, "ds"]) for r in radii])
        markdown, frame = comparison_table(rows)
        atomic_write(out / "comparison.md", lambda p: Path(p).write_text(markdown + "\n", encoding="utf-8"))
        atomic_write(out / "comparison.csv", lambda p: frame.to_csv(p, index=False))
        files = ("comparison.md", "comparison.csv")
        if figures:
            from .figures import comparison_figure

            save_figure(comparison_figure(rows), out / "comparison.png")
            files += ("comparison.png",)
        else:  # an earlier comparison's figure would stand beside tables it no longer shows
            (out / "comparison.png").unlink(missing_ok=True)
    return Comparison(rows, markdown, frame, records, objective, out, files)
