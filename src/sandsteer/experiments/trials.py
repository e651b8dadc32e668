"""The trials file: which physical trials were driven, how, and where their logs are (SPEC §8).

A TOML file with optional defaults at the top and one ``[[trial]]`` table per trial::

    voltage_V = 12.0            # default for every trial (SPEC §8: the regulated 12 V supply)
    time_units = "s"            # for the logs: s|ms, m|mm (a header unit that contradicts them is an error)
    length_units = "mm"

    [[trial]]
    name = "g3_1"               # default: the group and a number
    group = "G3"                # repeats share a group
    radius_m = 0.6
    steer_deg = [7.0, 12.0]     # FL, FR
    rpm = [6.0, 7.2, 4.8, 7.2]  # FL, FR, RL, RR; or ratios = [FR, RL, RR] with ref_rpm (default 6)
    pose = "logs/g3_1_pose.csv"         # relative to this file
    current = "logs/g3_1_current.csv"
    static_sinkage_mm = [11.0, 11.0, 12.0, 12.0]   # optional, for calibration
    strategy = "fs"             # optional: fs|ds (default: ds when both steering angles are 0)

A trial with ``air = true`` is the rover on a stand with its wheels spinning freely: it needs
only ``current`` (and ``rpm``), is never scored on the arc, and calibrates the motors' no-load
losses (SPEC §8).
"""

from dataclasses import dataclass
from pathlib import Path

from ..config import read_toml
from ..errors import InputError
from ..rover.simulate import Command
from ..task import ArcTask
from ..units import LENGTH_UNITS, TIME_UNITS, mm_to_m
from ..validate import is_finite_number, is_positive_number

STRATEGIES = ("fs", "ds")
_TRIAL_KEYS = {"name", "group", "radius_m", "steer_deg", "rpm", "ratios", "ref_rpm", "voltage_V", "pose", "current",
               "time_units", "length_units", "static_sinkage_mm", "strategy", "air"}
_TOP_KEYS = {"voltage_V", "time_units", "length_units", "trial"}


@dataclass(frozen=True)
class Trial:
    """One physical trial: its group, the arc radius_m [m], the command driven (steering [deg],
    wheel speeds [RPM]), the supply voltage_V [V], the pose and current log files (None where
    absent), the log units (None: header or default), measured static sinkages FL FR RL RR [m]
    (None: not measured), the strategy (fs|ds; None: unknown) and whether the wheels spun in the air."""

    name: str
    group: str
    radius_m: float | None
    command: Command
    voltage_V: float = 12.0
    pose_path: Path | None = None
    current_path: Path | None = None
    time_units: str | None = None
    length_units: str | None = None
    static_sinkage_m: tuple | None = None
    strategy: str | None = "fs"
    air: bool = False

    def __post_init__(self):
        if not self.air and (self.radius_m is None or not is_positive_number(self.radius_m)):
            raise InputError(f"trial {self.name}: radius_m must be a positive number")
        if not self.air:
            try:
                ArcTask(self.radius_m)  # the range every arc accepts
            except InputError as exc:
                raise InputError(f"trial {self.name}: {str(exc).split(': ', 1)[-1]}") from None
        if not is_positive_number(self.voltage_V):
            raise InputError(f"trial {self.name}: voltage_V must be a positive number")
        if self.strategy is not None and self.strategy not in STRATEGIES:
            raise InputError(f"trial {self.name}: strategy must be one of {', '.join(STRATEGIES)}")
        if self.time_units is not None and self.time_units not in TIME_UNITS:
            raise InputError(f"trial {self.name}: unknown time unit {self.time_units!r} (choose from s, ms)")
        if self.length_units is not None and self.length_units not in LENGTH_UNITS:
            raise InputError(f"trial {self.name}: unknown length unit {self.length_units!r} (choose from m, mm)")
        if self.air and self.current_path is None:
            raise InputError(f"trial {self.name}: a trial in the air needs a current log")
        if not self.air and self.pose_path is None:
            raise InputError(f"trial {self.name}: a pose log is needed")


def infer_strategy(steer_deg):
    """ds when both front steering angles are zero (SPEC §7), else fs."""
    return "ds" if all(a == 0.0 for a in steer_deg) else "fs"


def _numbers(where, key, value, count):
    if (not isinstance(value, list) or len(value) != count
            or not all(map(is_finite_number, value))):
        raise InputError(f"{where}: {key} must be a list of {count} numbers")
    return tuple(float(v) for v in value)


def _text(where, key, value):
    if not isinstance(value, str) or not value:
        raise InputError(f"{where}: {key} must be a non-empty string")
    return value


def load_trials(path, rover=None, allow_out_of_range=False):
    """The trials of a trials file, in file order; log paths are resolved against the file's
    folder. Each trial's command is checked as ``simulate`` checks its flags
    (:meth:`Command.check` against ``rover``, default the built-in one). Every problem is one
    :class:`InputError` naming the file and the trial."""
    from ..rover.spec import RoverSpec

    path = Path(path)
    rover = rover or RoverSpec()
    data = read_toml(path, "trials file")
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise InputError(f"trials file {path}: unknown key(s) {', '.join(unknown)} (known: {', '.join(sorted(_TOP_KEYS))})")
    tables = data.get("trial")
    if not isinstance(tables, list) or not tables or not all(isinstance(t, dict) for t in tables):
        raise InputError(f"trials file {path}: no [[trial]] tables")
    defaults = {k: data[k] for k in ("voltage_V", "time_units", "length_units") if k in data}
    trials, names, counts = [], set(), {}
    for index, table in enumerate(tables, start=1):
        where = f"trials file {path} trial {index}"
        trial = _trial(where, {**defaults, **table}, path.parent, counts)
        try:
            trial.command.check(rover, allow_out_of_range)
        except InputError as exc:
            raise InputError(f"{where} ({trial.name}): {exc}") from None
        if trial.name in names:
            raise InputError(f"{where}: name {trial.name!r} used twice")
        names.add(trial.name)
        trials.append(trial)
    return trials


def _trial(where, table, folder, counts):
    unknown = sorted(set(table) - _TRIAL_KEYS)
    if unknown:
        raise InputError(f"{where}: unknown key(s) {', '.join(unknown)} (known: {', '.join(sorted(_TRIAL_KEYS))})")
    if "group" not in table:
        raise InputError(f"{where}: group is missing")
    group = _text(where, "group", table["group"])
    counts[group] = counts.get(group, 0) + 1
    name = _text(where, "name", table.get("name", f"{group}_{counts[group]}"))
    where = f"{where} ({name})"
    air = table.get("air", False)
    if not isinstance(air, bool):
        raise InputError(f"{where}: air must be true or false")
    steer = _numbers(where, "steer_deg", table.get("steer_deg", [0.0, 0.0]), 2)
    if ("rpm" in table) == ("ratios" in table):
        raise InputError(f"{where}: give the wheel speeds as rpm = [FL, FR, RL, RR] or as ratios = [FR, RL, RR]")
    if "rpm" in table:
        command = Command(steer, _numbers(where, "rpm", table["rpm"], 4))
    else:
        ref = table.get("ref_rpm", 6.0)
        if not is_positive_number(ref):
            raise InputError(f"{where}: ref_rpm must be a positive number")
        try:
            command = Command.from_ratios(steer, _numbers(where, "ratios", table["ratios"], 3), float(ref))
        except InputError as exc:
            raise InputError(f"{where}: {exc}") from None
    radius = table.get("radius_m")
    if radius is None and not air:
        raise InputError(f"{where}: radius_m is missing")
    sinkage = table.get("static_sinkage_mm")
    if sinkage is not None:
        sinkage = _numbers(where, "static_sinkage_mm", sinkage, 4)
        if any(v <= 0 for v in sinkage):
            raise InputError(f"{where}: static_sinkage_mm must be positive")
        sinkage = tuple(mm_to_m(v) for v in sinkage)
    logs = {}
    for key in ("pose", "current"):
        if key in table:
            logs[key] = folder / _text(where, key, table[key])
    strategy = table.get("strategy", infer_strategy(command.steer_deg))
    try:
        return Trial(name=name, group=group, radius_m=None if radius is None else radius, command=command,
                     voltage_V=table.get("voltage_V", 12.0), pose_path=logs.get("pose"),
                     current_path=logs.get("current"), time_units=table.get("time_units"),
                     length_units=table.get("length_units"), static_sinkage_m=sinkage, strategy=strategy, air=air)
    except InputError as exc:
        raise InputError(f"{where}: {str(exc).split(': ', 1)[-1]}") from None
