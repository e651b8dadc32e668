"""Reading and checking the CSV logs of a physical trial (SPEC §8).

A *pose log* has a header row and columns ``t``, ``x``, ``y`` and optionally ``yaw`` and
``z`` (motion capture, about 100 Hz); a *current log* has ``t`` and ``current`` (the total
supply current, about 1,000 Hz). Units are declared in the header, as ``t [ms]``, ``t (ms)``
or ``t_ms`` (time s|ms, lengths m|mm, yaw rad|deg, current A|mA), or by the caller (the
``--time-units`` and ``--length-units`` flags); without either, s, m, rad and A. A header unit
that contradicts the caller's is an error. Everything is converted to SI here, once.

Every problem is one :class:`InputError` naming the file and, for a row, its 1-based line
number in the file (the header is line 1): ``pose.csv line 57: time not increasing (12.34
after 12.35)``.
"""

import csv
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..limits import check_file_size
from ..units import LENGTH_UNITS, TIME_UNITS

ANGLE_UNITS = {"rad": 1.0, "deg": math.pi / 180.0}
CURRENT_UNITS = {"a": 1.0, "ma": 1e-3}

# column -> (accepted header names, unit table, kind of unit the caller may set)
_POSE_COLUMNS = {
    "t": (("t", "time"), TIME_UNITS, "time"),
    "x": (("x",), LENGTH_UNITS, "length"),
    "y": (("y",), LENGTH_UNITS, "length"),
    "yaw": (("yaw", "heading"), ANGLE_UNITS, None),
    "z": (("z",), LENGTH_UNITS, "length"),
}
_CURRENT_COLUMNS = {
    "t": (("t", "time"), TIME_UNITS, "time"),
    "current": (("current", "i"), CURRENT_UNITS, None),
}
_HEADER = re.compile(r"^\s*([a-z]+)\s*(?:\[\s*([a-z]+)\s*\]|\(\s*([a-z]+)\s*\)|_([a-z]+))?\s*$")


def _frozen(array):
    array = np.ascontiguousarray(array, dtype=float)
    array.setflags(write=False)
    return array


@dataclass(frozen=True)
class PoseLog:
    """A pose log in SI: time_s (N,) [s] strictly increasing; xy_m (N, 2) horizontal position
    [m] in the capture frame; yaw_rad (N,) heading [rad] or None; z_m (N,) [m] or None;
    line (N,) the 1-based line of each row in the file; path the file (for messages)."""

    path: str
    time_s: np.ndarray
    xy_m: np.ndarray
    yaw_rad: np.ndarray | None = None
    z_m: np.ndarray | None = None
    line: np.ndarray | None = None

    def __post_init__(self):
        object.__setattr__(self, "time_s", _frozen(self.time_s))
        object.__setattr__(self, "xy_m", _frozen(self.xy_m))
        for name in ("yaw_rad", "z_m"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, _frozen(getattr(self, name)))
        if self.line is None:
            object.__setattr__(self, "line", np.arange(2, len(self.time_s) + 2))
        if self.xy_m.shape != (len(self.time_s), 2):
            raise InputError(f"{self.path}: positions must be (N, 2) beside N times")


@dataclass(frozen=True)
class CurrentLog:
    """A current log in SI: time_s (N,) [s] strictly increasing; current_A (N,) total supply
    current [A]; line (N,) the 1-based line of each row; path the file."""

    path: str
    time_s: np.ndarray
    current_A: np.ndarray
    line: np.ndarray | None = None

    def __post_init__(self):
        object.__setattr__(self, "time_s", _frozen(self.time_s))
        object.__setattr__(self, "current_A", _frozen(self.current_A))
        if self.line is None:
            object.__setattr__(self, "line", np.arange(2, len(self.time_s) + 2))


def read_pose_log(path, time_units=None, length_units=None):
    """The :class:`PoseLog` in CSV file ``path``; ``time_units`` s|ms and ``length_units`` m|mm
    (None: the header's, else s and m)."""
    columns, lines = _read_columns(path, _POSE_COLUMNS, ("t", "x", "y"),
                                   {"time": time_units, "length": length_units})
    xy = np.column_stack((columns["x"], columns["y"]))
    return PoseLog(str(path), columns["t"], xy, columns.get("yaw"), columns.get("z"), lines)


def read_current_log(path, time_units=None):
    """The :class:`CurrentLog` in CSV file ``path``; ``time_units`` s|ms (None: the header's,
    else s); the current in A unless the header says ``current [mA]``."""
    columns, lines = _read_columns(path, _CURRENT_COLUMNS, ("t", "current"), {"time": time_units})
    return CurrentLog(str(path), columns["t"], columns["current"], lines)


def _check_unit_flag(kind, value, table):
    if value is not None and value not in table:
        raise InputError(f"unknown {kind} unit {value!r} (choose from {', '.join(table)})")


def _parse_header(path, names, spec, caller_units):
    """column -> (index in the file, factor to SI)."""
    found = {}
    for index, raw in enumerate(names):
        match = _HEADER.match(str(raw).lower())
        if not match:
            continue  # not a column sandsteer reads (marker ids, quality flags): ignored
        name, unit = match.group(1), match.group(2) or match.group(3) or match.group(4)
        column = next((c for c, (aliases, _, _) in spec.items() if name in aliases), None)
        if column is None:
            continue  # extra columns (markers, quality flags) are allowed and ignored
        if column in found:
            raise InputError(f"{path} line 1: column {column!r} appears twice")
        _, table, kind = spec[column]
        caller = caller_units.get(kind) if kind else None
        if unit is not None and unit not in table:
            raise InputError(f"{path} line 1: unknown unit {unit!r} for column {raw!r} "
                             f"(known: {', '.join(table)})")
        if unit is not None and caller is not None and unit != caller:
            raise InputError(f"{path} line 1: column {raw!r} is in {unit} but {caller} was given for {kind}")
        found[column] = (index, table[unit or caller or next(iter(table))])
    return found


def _read_columns(path, spec, required, caller_units):
    import pandas as pd

    for kind, value in caller_units.items():
        _check_unit_flag(kind, value, TIME_UNITS if kind == "time" else LENGTH_UNITS)
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{path}: is a folder, not a log file")
    check_file_size(path, "log", "log")
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise InputError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError, ValueError) as exc:  # ValueError: a NUL in the path
        raise InputError(f"{path}: cannot be read ({exc})") from None
    if not text.strip():
        raise InputError(f"{path}: empty file (a header row and data rows are needed)")
    from io import StringIO

    try:
        frame = pd.read_csv(StringIO(text), dtype=str, keep_default_na=False, skip_blank_lines=False)
    except pd.errors.ParserError as exc:
        found = re.search(r"line (\d+)", str(exc))
        where = f" line {found.group(1)}" if found else ""
        raise InputError(f"{path}{where}: not a well-formed CSV row ({str(exc).splitlines()[-1].strip()})") from None
    # trailing blank lines are not rows
    blank = frame.apply(lambda col: col.str.strip() == "").all(axis=1).to_numpy()
    end = len(frame)
    while end > 0 and blank[end - 1]:
        end -= 1
    frame = frame.iloc[:end]
    # the header as written: pandas renames a repeated name (x, x.1), which would hide the repeat
    names = next(csv.reader([text.splitlines()[0]]))
    if len(names) != len(frame.columns):
        names = list(frame.columns)
    header = _parse_header(path, names, spec, caller_units)
    missing = [c for c in required if c not in header]
    if missing:
        hint = next((f"; the file looks {what}-separated, and sandsteer reads comma-separated CSV"
                     for sep, what in ((";", "semicolon"), ("\t", "tab")) if len(names) == 1 and sep in names[0]), "")
        # the header is not echoed: a path that names some other file (a trials file pointing
        # at a system file) must not have its first line printed
        raise InputError(f"{path} line 1: no column {missing[0]!r} among the header's {len(names)} columns "
                         f"(needed: {', '.join(required)}{hint})")
    if len(frame) == 0:
        raise InputError(f"{path}: no data rows below the header")
    lines = np.arange(2, len(frame) + 2)
    columns = {}
    for column, (index, factor) in header.items():
        raw = frame.iloc[:, index]
        values = pd.to_numeric(raw.str.strip(), errors="coerce").to_numpy(dtype=float)
        bad = np.flatnonzero(~np.isfinite(values))
        if len(bad):
            k = bad[0]
            text_value = raw.iloc[k].strip()
            what = "empty" if text_value == "" else f"not a finite number ({text_value!r})"
            raise InputError(f"{path} line {lines[k]}: {names[index]} is {what}")
        columns[column] = values * factor
    if len(frame) < 2:
        raise InputError(f"{path}: only one data row (at least two are needed)")
    t = columns["t"]
    step = np.diff(t)
    bad = np.flatnonzero(step <= 0.0)
    if len(bad):
        k = bad[0] + 1
        name = names[header["t"][0]]
        shown = frame.iloc[k, header["t"][0]].strip(), frame.iloc[k - 1, header["t"][0]].strip()
        if step[bad[0]] == 0.0:
            raise InputError(f"{path} line {lines[k]}: time repeated ({name} {shown[0]} as on line {lines[k - 1]})")
        raise InputError(f"{path} line {lines[k]}: time not increasing ({shown[0]} after {shown[1]})")
    return columns, lines
