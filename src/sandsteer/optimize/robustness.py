"""``sandsteer robustness``: each sweep's optimum driven on sand that is not the model's
(issue 16 part 4).

For every sweep folder given, its optimum (the run best.json names, with its parameters, and
its swept [controller] gains if the sweep swept any, as the folder's results store them) is
simulated again on each plant scale F: the same rover, controller setting ("none" or "arc", as
the sweep ran) and integration as the sweep, on the sweep's medium (or ``--plant-medium``'s)
with the force model's media scale multiplied by F (``rover.simulate.plant_medium``). A folder
with no optimum (no feasible run, or never selected) is listed as "no optimum" and everything
else is still computed. Written into the output folder:

    robustness.csv   one row per sweep and plant scale (a folder without an optimum: status
                     "no optimum", no numbers); a gain_NAME column per gain some sweep swept,
                     holding the gain each closed-loop optimum ran with
    robustness.md    the same as a table, and the saving of front over differential steering
                     1 - E_FS / E_DS at each scale where both strategies are given for a radius
                     and controller (n/a where either has no optimum)
    robustness.png   eps_RMS / R and E_dist against the plant scale, open loop beside closed
"""

import dataclasses
import json
import math
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError
from ..files import atomic_write

#: The plant scales of the issue's criterion when none are given.
DEFAULT_PLANT_SCALES = (0.7, 1.0, 1.3)
#: Columns of robustness.csv (the swept gains' gain_NAME columns follow run_id where any sweep swept one).
COLUMNS = ("sweep", "radius_m", "strategy", "controller", "run_id", "plant_scale", "status", "completed",
           "eps_rms_m", "eps_rms_rel", "e_dist_elec_J_per_m", "e_dist_mech_J_per_m", "energy_servo_J")
#: The status of a folder's rows when it has no optimum.
NO_OPTIMUM = "no optimum"


@dataclass(frozen=True)
class SweepOptimum:
    """One sweep folder's optimum: the folder, its configuration, run_id and the design row's
    values (the five parameters, then the swept gains: ``config.space.columns``). run_id and
    params are None where the folder has no optimum; ``reason`` then says why."""

    folder: Path
    config: object
    run_id: int | None
    params: tuple | None
    reason: str | None = None


def read_optimum(folder):
    """The :class:`SweepOptimum` of the sweep ``folder`` (run_id None, with the reason, when it
    has no selected optimum: no feasible run, or ``sandsteer select`` has not run);
    ``InputError`` (one line naming the folder) when it is no sweep folder, or its best.json
    cannot be read or names a run its results do not hold."""
    from ..sweep.config import SweepConfig
    from ..sweep.store import SweepStore, read_manifest

    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"robustness: {folder}: no such sweep folder")
    if read_manifest(folder) is None:
        raise InputError(f"robustness: {folder}: not a sweep folder (no manifest; sandsteer optimize --out makes one)")
    best_path = folder / "best.json"
    if not best_path.exists():
        best = None
    else:
        try:
            best = json.loads(best_path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise InputError(f"robustness: {best_path}: unreadable ({type(exc).__name__}); "
                             f"sandsteer select {folder} writes it again") from None
        if not isinstance(best, dict):
            raise InputError(f"robustness: {best_path}: not a selection (no JSON object); "
                             f"sandsteer select {folder} writes it again")
    store = SweepStore.open(folder)
    config = SweepConfig.from_manifest(store.manifest)
    if best is None:
        return SweepOptimum(folder, config, None, None, "never selected")
    if best.get("run_id") is None:
        return SweepOptimum(folder, config, None, None, "no feasible run")
    results = store.results()
    row = results[results["run_id"] == int(best["run_id"])] if len(results) else results
    if len(row) != 1:
        raise InputError(f"robustness: {folder}: best.json names run {best['run_id']}, which its results do not hold")
    params = tuple(float(row.iloc[0][name]) for name in config.space.columns)
    return SweepOptimum(folder, config, int(best["run_id"]), params)


def check_scales(scales):
    """The plant scales as floats, each finite and > 0, at least one; else ``InputError``."""
    scales = tuple(DEFAULT_PLANT_SCALES if scales is None else scales)
    if not scales or not all(isinstance(f, (int, float)) and math.isfinite(f) and f > 0 for f in scales):
        raise InputError(f"robustness: --plant-scale needs positive numbers, got {list(scales)}")
    return tuple(float(f) for f in scales)


def gain_columns(optima):
    """The gain_NAME columns of the gains any of ``optima``'s sweeps swept, in GAINS order."""
    from ..sweep.space import GAINS, gain_column

    swept = {name for opt in optima for name in opt.config.space.gains}
    return tuple(gain_column(name) for name in GAINS if name in swept)


def robustness_rows(optima, scales, plant=None):
    """One row (:data:`COLUMNS`, and :func:`gain_columns`) per optimum and plant scale: the
    optimum, with its own swept gains, simulated on the plant (``plant``, a medium, or None:
    each sweep's own, with its scale times each of ``scales``). A folder without an optimum
    gets rows of status :data:`NO_OPTIMUM` and no numbers."""
    from ..rover.simulate import plant_medium, prepare_wheels, simulate

    gains = gain_columns(optima)
    rows = []
    for opt in optima:
        config = opt.config
        head = {"sweep": str(opt.folder), "radius_m": config.radius_m, "strategy": config.space.strategy,
                "controller": config.controller, "run_id": opt.run_id}
        if opt.run_id is None:
            rows += [{**head, **dict.fromkeys(gains), "plant_scale": scale, "status": NO_OPTIMUM, "completed": None,
                      **dict.fromkeys(COLUMNS[8:])} for scale in scales]
            continue
        rover = config.rover_for(opt.params)
        wheels = prepare_wheels(rover)
        command = config.command(opt.params)
        # the gains the optimum ran with (closed loop: its swept ones, else the rover's; open loop reads none)
        ran = {g: (getattr(rover.controller, g[len("gain_"):]) if config.controller != "none" else None) for g in gains}
        # never pruned: a run on another sand is scored whole (pruning only stops a run, so the
        # optimum on the model's sand, which its sweep did not prune, is the same run bit for bit)
        settings = dataclasses.replace(config.settings(), prune_eps_m=0.0)
        for scale in scales:
            medium = plant_medium(config.medium, config.model, scale, plant)
            s = simulate(rover, medium, command, config.task(), settings, wheels=wheels,
                         allow_out_of_range=config.space.allow_out_of_range).summary
            rows.append({**head, **ran, "plant_scale": scale,
                         "status": s["status"], "completed": s["completed"], "eps_rms_m": s["eps_rms_m"],
                         "eps_rms_rel": s["eps_rms_rel"], "e_dist_elec_J_per_m": s["e_dist_elec_J_per_m"],
                         "e_dist_mech_J_per_m": s["e_dist_mech_J_per_m"], "energy_servo_J": s["energy_servo_J"]})
    return rows


def fs_over_ds_savings(rows):
    """1 - E_FS / E_DS (electrical E_dist) per radius, controller and plant scale, where both an
    fs and a ds sweep of that radius and controller are among ``rows``: a list of dicts. The
    saving is None where either energy is undefined, and then ``note`` says when it is because
    a strategy has no optimum ("no DS optimum")."""
    by_key = {}
    for r in rows:
        by_key.setdefault((r["radius_m"], r["controller"], r["plant_scale"]), {})[r["strategy"]] = r
    out = []
    for (radius, controller, scale), pair in sorted(by_key.items()):
        if "fs" in pair and "ds" in pair:
            fs, ds = pair["fs"]["e_dist_elec_J_per_m"], pair["ds"]["e_dist_elec_J_per_m"]
            saving = None if fs is None or ds is None or not ds else 1.0 - fs / ds
            missing = [k.upper() for k in ("fs", "ds") if pair[k]["status"] == NO_OPTIMUM]
            note = f"no {' or '.join(missing)} optimum" if missing else None
            out.append({"radius_m": radius, "controller": controller, "plant_scale": scale, "saving": saving,
                        "note": note})
    return out


def _cell(value, scale=1.0, fmt=".2f"):
    return "n/a" if value is None or (isinstance(value, float) and not math.isfinite(value)) else format(
        value * scale, fmt)


def robustness_markdown(rows, savings):
    """The table of robustness.md (and the FS-over-DS savings when there are any); where some
    sweep swept [controller] gains, a "gains" column: those gains as each closed-loop optimum ran
    them (its own swept values, else the rover's)."""
    gains = [k for k in (rows[0] if rows else {}) if k.startswith("gain_")]
    lines = ["| sweep | R (m) | strategy | controller | plant scale | status | eps_RMS/R (%) | E_dist elec (J/m) |"
             " servo (J) |" + (" gains |" if gains else ""), "|---|---|---|---|---|---|---|---|---|"
             + ("---|" if gains else "")]
    for r in rows:
        status = r["status"] if r["status"] == NO_OPTIMUM or r["completed"] else f"{r['status']} (incomplete)"
        swept = ", ".join(f"{k[len('gain_'):]} {r[k]:.4g}" for k in gains if r.get(k) is not None)
        lines.append(f"| {Path(r['sweep']).name} | {r['radius_m']:g} | {r['strategy'].upper()} | {r['controller']} | "
                     f"{r['plant_scale']:g} | {status} | "
                     f"{_cell(r['eps_rms_rel'], 100)} | {_cell(r['e_dist_elec_J_per_m'], 1, '.1f')} | "
                     f"{_cell(r['energy_servo_J'], 1, '.3g')} |" + (f" {swept} |" if gains else ""))
    if savings:
        lines += ["", "Saving of front over differential steering, 1 - E_FS / E_DS (electrical):", "",
                  "| R (m) | controller | plant scale | saving (%) |", "|---|---|---|---|"]
        lines += [f"| {s['radius_m']:g} | {s['controller']} | {s['plant_scale']:g} | "
                  f"{_cell(s['saving'], 100, '.1f')}{' (' + s['note'] + ')' if s.get('note') else ''} |"
                  for s in savings]
    return "\n".join(lines) + "\n"


def robustness_figure(rows):
    """eps_RMS / R and E_dist (electrical) against the plant scale, one line per sweep: open
    loop dashed, closed loop solid."""
    from ..plots import new_figure

    fig = new_figure((11, 4.5))
    ax_eps, ax_e = fig.subplots(1, 2)
    sweeps = []
    for r in rows:
        if r["sweep"] not in sweeps:
            sweeps.append(r["sweep"])
    for sweep in sweeps:
        mine = [r for r in rows if r["sweep"] == sweep]
        first = mine[0]
        label = f"R = {first['radius_m']:g} m {first['strategy'].upper()} {first['controller']} ({Path(sweep).name})"
        style = "-o" if first["controller"] != "none" else "--s"
        if first["status"] == NO_OPTIMUM:  # in the legend, with nothing to draw
            ax_e.plot([], [], style, color="lightgrey", label=f"{label}: {NO_OPTIMUM}")
            continue
        scales = [r["plant_scale"] for r in mine]
        ax_eps.plot(scales, [math.nan if r["eps_rms_rel"] is None else 100 * r["eps_rms_rel"] for r in mine], style,
                    label=label)
        ax_e.plot(scales, [math.nan if r["e_dist_elec_J_per_m"] is None else r["e_dist_elec_J_per_m"] for r in mine],
                  style, label=label)
    ax_eps.axhline(2.0, color="grey", lw=0.8, ls=":")
    ax_eps.set_xlabel("plant media scale / model's")
    ax_eps.set_ylabel("eps_RMS / R [%]")
    ax_e.set_xlabel("plant media scale / model's")
    ax_e.set_ylabel("E_dist electrical [J/m]")
    ax_eps.set_title("tracking (dotted: 2 %)")
    ax_e.set_title("energy per metre")
    ax_e.legend(fontsize=7)
    return fig


def no_optimum_line(optima):
    """One line naming the folders without an optimum (and why), or None when every one has one."""
    missing = [opt for opt in optima if opt.run_id is None]
    if not missing:
        return None
    return ("robustness: no optimum in " + ", ".join(f"{opt.folder} ({opt.reason})" for opt in missing)
            + f": listed as \"{NO_OPTIMUM}\", with no numbers and no FS-over-DS saving")


def run_robustness(folders, scales, out_dir, plant=None, say=None):
    """Read every folder's optimum (all checked before any simulation), simulate each on every
    plant scale and write the three files into ``out_dir``; returns (rows, savings, paths).
    ``say(line)``, if given, is told in one line which folders have no optimum."""
    import pandas as pd

    scales = check_scales(scales)
    if not folders:
        raise InputError("robustness: give at least one sweep folder")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError(f"robustness: --out {out}: is a file, not a folder")
    optima = [read_optimum(f) for f in folders]
    line = no_optimum_line(optima)
    if line and say:
        say(line)
    rows = robustness_rows(optima, scales, plant)
    savings = fs_over_ds_savings(rows)
    out.mkdir(parents=True, exist_ok=True)
    gains = gain_columns(optima)
    frame = pd.DataFrame(rows, columns=list(COLUMNS[:5] + gains + COLUMNS[5:]))
    text = robustness_markdown(rows, savings)
    fig = robustness_figure(rows)
    paths = [out / "robustness.csv", out / "robustness.md", out / "robustness.png"]
    atomic_write(paths[0], lambda p: frame.to_csv(p, index=False))
    atomic_write(paths[1], lambda p: Path(p).write_text(text, encoding="utf-8"))
    atomic_write(paths[2], lambda p: fig.savefig(p, format="png", dpi=110))
    return rows, savings, paths
