"""The folders a report reads, each recognised by its files and read into an immutable record.

Nothing here simulates: every number comes from a file another command stored. A folder that
cannot be read, or reads as none of the known kinds, becomes a record with a note that the
page shows in place; only a path that is not a folder at all is an :class:`InputError`.

    compare      comparison.csv (+ comparison.md), and one sweep folder r<R>_<fs|ds>/ per row
    sweep        manifest.json (optimize, select): results/, best.json, pareto.csv, optimum/
    simulation   summary.json + trajectory.parquet (simulate, and a sweep's optimum/)
    evaluation   trials.csv + groups.csv + summary.json (evaluate)
    calibration  fit.json + medium.toml (calibrate)
"""

import json
import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path

from ..errors import InputError

KINDS = ("compare", "sweep", "simulation", "evaluation", "calibration")


def kind_of(folder):
    """The kind of an existing folder by the files in it, or None when it is none of KINDS."""
    f = Path(folder)
    if (f / "comparison.csv").is_file():
        return "compare"
    if (f / "manifest.json").is_file():
        return "sweep"
    if (f / "trajectory.parquet").is_file() and (f / "summary.json").is_file():
        return "simulation"
    if (f / "trials.csv").is_file() and (f / "groups.csv").is_file():
        return "evaluation"
    if (f / "fit.json").is_file() and (f / "medium.toml").is_file():
        return "calibration"
    return None


@dataclass(frozen=True)
class Simulation:
    """A simulate folder: summary.json as stored and the trajectory columns (name -> array)."""

    path: Path
    label: str
    summary: dict
    trajectory: dict
    rover_toml: str | None = None  # summary.json's, or the sweep manifest's for a sweep's optimum/
    notes: tuple = ()

    kind = "simulation"

    @property
    def strategy(self):
        steer = self.summary.get("steer_deg") or [0.0, 0.0]
        return "ds" if all(a == 0.0 for a in steer) else "fs"


@dataclass(frozen=True)
class Sweep:
    """A sweep folder: its manifest, every stored run, best.json, pareto.csv and optimum/."""

    path: Path
    label: str
    manifest: dict
    results: object  # pandas DataFrame
    best: dict | None
    pareto: object | None
    optimum: Simulation | None
    notes: tuple = ()

    kind = "sweep"

    @property
    def identity(self):
        return self.manifest["identity"]

    @property
    def strategy(self):
        return self.identity["space"]["strategy"]

    @property
    def radius_m(self):
        return float(self.identity["radius_m"])

    @property
    def feasible(self):
        return self.best is not None and self.best.get("run_id") is not None


@dataclass(frozen=True)
class Compare:
    """A compare folder: comparison.csv and the sweeps it names."""

    path: Path
    label: str
    comparison: object  # DataFrame
    sweeps: tuple
    notes: tuple = ()

    kind = "compare"


@dataclass(frozen=True)
class Evaluation:
    """An evaluate folder: the trial and group tables, savings, error series, bands, paths."""

    path: Path
    label: str
    trials: object
    groups: object
    savings: object
    errors: object | None
    bands: object | None
    paths: object | None
    summary: dict
    notes: tuple = ()

    kind = "evaluation"


@dataclass(frozen=True)
class Calibration:
    """A calibrate folder: fit.json and the medium and rover it wrote."""

    path: Path
    label: str
    fit: dict
    medium_toml: str
    rover_toml: str | None
    notes: tuple = ()

    kind = "calibration"


@dataclass(frozen=True)
class Unknown:
    """A folder the report cannot use, with why."""

    path: Path
    label: str
    notes: tuple = field(default_factory=tuple)

    kind = "unknown"


def check_folders(paths):
    """Refuse (InputError) a path that does not exist or is not a folder; before anything runs."""
    for p in paths:
        if not Path(p).exists():
            raise InputError(f"report: {p}: no such folder")
        if not Path(p).is_dir():
            raise InputError(f"report: {p}: not a folder")


def read_sources(paths):
    """A record per folder, in the order given: duplicates (by resolved path) read once, and a
    folder that another given folder already holds (a compare's sweep, a sweep's optimum/)
    shown once, inside its holder, whose notes say so."""
    check_folders(paths)
    seen, out = set(), []
    for p in paths:
        key = Path(p).resolve()
        if key in seen:
            continue
        seen.add(key)
        out.append(read_source(p))
    return _drop_nested(out)


def _inner(source):
    """The resolved folders a record already shows: a compare's sweeps and their optima, a
    sweep's optimum/."""
    sweeps = source.sweeps if source.kind == "compare" else (source,) if source.kind == "sweep" else ()
    inner = {w.path.resolve() for w in sweeps if w is not source}
    return inner | {w.optimum.path.resolve() for w in sweeps if w.optimum is not None}


def _drop_nested(sources):
    nested = set().union(*(_inner(s) for s in sources))
    kept = [s for s in sources if s.path.resolve() not in nested]
    notes = {id(s): [] for s in kept}
    for s in sources:
        if s.path.resolve() in nested:
            holder = next(h for h in kept if s.path.resolve() in _inner(h))
            notes[id(holder)].append(f"{s.label} was given too: it is part of this folder and shown once, here")
    return [replace(s, notes=s.notes + tuple(notes[id(s)])) if notes[id(s)] else s for s in kept]


def read_source(path, label=None):
    """One folder as its record; an unreadable or unknown folder as :class:`Unknown`."""
    path = Path(path)
    label = label or str(path)
    kind = kind_of(path)
    if kind is None:
        names = sorted(e.name for e in path.iterdir())[:6]
        listing = ", ".join(names) if names else "empty"
        note = (f"not a folder that sandsteer compare, optimize, simulate, evaluate or calibrate writes "
                f"(holds: {listing}); left out of the report")
        return Unknown(path, label, (note,))
    reader = {"compare": _compare, "sweep": _sweep, "simulation": _simulation, "evaluation": _evaluation,
              "calibration": _calibration}[kind]
    try:
        return reader(path, label)
    except (InputError, OSError, ValueError, KeyError, TypeError) as exc:
        text = " ".join(str(exc).split()) or type(exc).__name__
        return Unknown(path, label, (f"looks like a {kind} folder but cannot be read ({text}); left out of the report",))


# --- readers -----------------------------------------------------------------------------------


def _json(path):
    return json.loads(Path(path).read_text(encoding="utf-8"))


def _simulation(path, label, rover_toml=None):
    import pandas as pd

    summary = _json(path / "summary.json")
    if not isinstance(summary, dict) or "eps_rms_m" not in summary or "radius_m" not in summary:
        raise InputError("summary.json is not a simulation summary")
    frame = pd.read_parquet(path / "trajectory.parquet")
    recorded = summary.get("rover_toml")  # simulate --out records it; older summaries do not
    rover_toml = rover_toml or (recorded if isinstance(recorded, str) else None)
    return Simulation(path, label, summary, {c: frame[c].to_numpy() for c in frame.columns}, rover_toml)


def _sweep(path, label):
    import pandas as pd

    from ..optimize import select as sel
    from ..sweep.store import SweepStore

    store = SweepStore.open(path)  # checks the manifest's format and hash
    results = store.results()
    notes = []
    best = _json(path / "best.json") if (path / "best.json").is_file() else None
    pareto = pd.read_csv(path / "pareto.csv") if (path / "pareto.csv").is_file() else None
    identity = store.identity
    total = store.manifest.get("runs")
    if isinstance(total, int) and 0 < len(results) < total:  # still running, or stopped
        notes.append(f"{len(results)} of {total} runs stored: the sweep has not finished (sandsteer optimize "
                     f"--out {path} resumes); its scatter and selection cover the stored runs only")
    if not len(results):
        notes.append(f"no run has finished (0 of {total}); sandsteer optimize --out {path} resumes")
    elif best is None:
        notes.append(f"no selection stored (no best.json); sandsteer select {path} writes one")
    elif best.get("run_id") is None:
        # the stored threshold filtered again (no simulation) names the most accurate run
        selection = sel.select(results, best["eps_acc_m"], best["objective"], best["allow_incomplete"])
        notes.append(sel.no_feasible_message(selection) if selection.best is None else
                     f"best.json says no run is feasible, but the stored results hold {len(selection.feasible)}; "
                     f"sandsteer select {path} selects again")
    else:
        selection = sel.select(results, best["eps_acc_m"], best["objective"], best["allow_incomplete"])
        chosen = None if selection.best is None else selection.best["run_id"]
        if chosen != best["run_id"]:
            notes.append(f"best.json names run {best['run_id']} but the stored results select run {chosen}; "
                         f"sandsteer select {path} selects again")
    optimum = None
    opt_dir = path / "optimum"
    if best is not None and best.get("run_id") is not None:
        if kind_of(opt_dir) == "simulation":
            try:
                optimum = _simulation(opt_dir, f"{label}/optimum", identity.get("rover_toml"))
            except (InputError, OSError, ValueError, KeyError) as exc:
                notes.append(f"optimum/ cannot be read ({' '.join(str(exc).split())})")
        else:
            notes.append("optimum/ is missing (selected with --no-figures or without the optimum): "
                         "no force history for it")
    return Sweep(path, label, store.manifest, results, best, pareto, optimum, tuple(notes))


def _compare(path, label):
    import pandas as pd

    frame = pd.read_csv(path / "comparison.csv")
    missing = [c for c in ("radius_m", "strategy", "e_dist_J_per_m", "saving_rel") if c not in frame.columns]
    if missing:
        raise InputError(f"comparison.csv lacks column(s) {', '.join(missing)}")
    sweeps, notes = [], []
    for radius, strategy in zip(frame["radius_m"], frame["strategy"]):
        folder = path / f"r{float(radius):.12g}_{strategy}"
        if not folder.is_dir():
            notes.append(f"{folder.name}/ is missing: the R = {float(radius):g} m {str(strategy).upper()} sweep "
                         "is not in the report beyond comparison.csv")
            continue
        source = read_source(folder, f"{label}/{folder.name}")
        if source.kind != "sweep":
            notes.extend(f"{folder.name}/: {n}" for n in source.notes)
            continue
        sweeps.append(source)
    return Compare(path, label, frame, tuple(sweeps), tuple(notes))


def _evaluation(path, label):
    import pandas as pd

    def optional(name):
        return pd.read_parquet(path / name) if (path / name).is_file() else None

    trials = pd.read_csv(path / "trials.csv")
    groups = pd.read_csv(path / "groups.csv")
    savings = pd.read_csv(path / "savings.csv") if (path / "savings.csv").is_file() else None
    summary = _json(path / "summary.json") if (path / "summary.json").is_file() else {}
    notes = [f"{name} is missing" for name in ("errors.parquet", "bands.parquet", "paths.parquet")
             if not (path / name).is_file()]
    return Evaluation(path, label, trials, groups, savings, optional("errors.parquet"), optional("bands.parquet"),
                      optional("paths.parquet"), summary, tuple(notes))


def _calibration(path, label):
    rover = path / "rover.toml"
    return Calibration(path, label, _json(path / "fit.json"), (path / "medium.toml").read_text(encoding="utf-8"),
                       rover.read_text(encoding="utf-8") if rover.is_file() else None)


# --- what the records say about the model -----------------------------------------------------


def toml_table(text):
    """A TOML text as a dict, or {} when there is none or it cannot be parsed."""
    if not text:
        return {}
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        return {}


def recorded_wheel(rover_toml):
    """The wheel table a recorded rover TOML names, with every generator parameter added since
    such records began (:data:`~sandsteer.geometry.wheels.KEYS_ADDED`) filled in at the value a
    record without it ran, so that one wheel reads the same from a manifest (which leaves those
    out) and from a run summary (which writes them); None when there is no wheel table."""
    from ..geometry.wheels import KEYS_ADDED

    wheel = toml_table(rover_toml).get("wheel")
    if not isinstance(wheel, dict):
        return None
    added = KEYS_ADDED.get(wheel.get("type", "spiral"), {})
    return {**wheel, **{k: v for k, v in added.items() if k not in wheel}}


def wheel_text(rover_toml):
    """The wheel a rover TOML names, for people: its type and parameters, or the mesh file."""
    wheel = recorded_wheel(rover_toml)
    if wheel is None:
        return None
    kind = wheel.get("type", "spiral")
    if kind == "file":
        return f"file {wheel.get('path')} ({wheel.get('mesh_units', 'm')}, axle {wheel.get('axle', 'y')})"
    params = ", ".join(f"{k} {v:g}" if isinstance(v, float) else f"{k} {v}" for k, v in wheel.items() if k != "type")
    return f"{kind} ({params})" if params else kind


def finite(value):
    """A stored number as a float, or None for a missing, NaN or infinite one."""
    if value is None or isinstance(value, bool):
        return None
    try:
        value = float(value)
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None
