"""The steering parameter space and its scrambled-Sobol design (SPEC §7, Table I).

The five control parameters of the study: alpha_1, alpha_2 the FL and FR steering angles [deg]
and alpha_3..alpha_5 the FR, RL and RR wheel-speed ratios to the FL wheel. Front steering (fs)
leaves all five free; differential steering (ds) fixes both steering angles at zero and draws
only the ratios, so its Sobol points fill a three-dimensional cube.

With the arc controller on (issue 16), gains of the rover's ``[controller]`` table may be swept
too (``--range gain_NAME LO HI``): each is one more dimension of the cube, after the
parameters, in :data:`GAINS` order, and its column is ``gain_NAME``. A space without gain
ranges is the five-parameter space it always was (the same design, the same identity).
"""

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.stats import qmc

from ..errors import InputError
from ..rover.controller import ControllerSpec

#: Column names of the five parameters, in the study's order alpha_1..alpha_5.
PARAMETERS = ("steer_fl_deg", "steer_fr_deg", "ratio_fr", "ratio_rl", "ratio_rr")
STEERING = PARAMETERS[:2]
#: Table I of the study (SPEC §7): steering 0-15 deg, speed ratios 0-1.5.
TABLE_I = {"steer_fl_deg": (0.0, 15.0), "steer_fr_deg": (0.0, 15.0), "ratio_fr": (0.0, 1.5),
           "ratio_rl": (0.0, 1.5), "ratio_rr": (0.0, 1.5)}
STRATEGIES = ("fs", "ds")
#: The [controller] gains a sweep may draw (rover.controller.ControllerSpec's names), in the
#: order they follow the parameters in the Sobol cube. Not rate_hz: the control period must be a
#: whole number of time steps, which a continuous range is not; not servo_efficiency: the servo's
#: property, not the law's (the selection would only pick the most efficient servo).
GAINS = ("k_heading", "k_cross_per_s", "soft_speed_m_s", "k_yaw_per_s", "speed_authority", "steer_rate_deg_per_s")
#: Prefix of a gain's range name (``--range gain_k_yaw_per_s 5 20``) and its results column.
GAIN_PREFIX = "gain_"
#: Largest design the store accepts (2^24 Sobol points; the study used 8,000).
MAX_SAMPLES = 1 << 24


def gain_column(name):
    """The results column of the gain ``name`` (a :data:`GAINS` name): ``gain_`` + name."""
    return GAIN_PREFIX + name


def check_gain_name(column, where="--range"):
    """The gain a range name ``gain_NAME`` sweeps (NAME), or InputError naming the gains that
    may be swept."""
    name = column[len(GAIN_PREFIX):] if column.startswith(GAIN_PREFIX) else column
    if name not in GAINS:
        why = {"rate_hz": ": the control period must stay a whole number of time steps",
               "servo_efficiency": ": the servo's efficiency is no gain of the law"}.get(name, "")
        raise InputError(f"{where}: {column!r} is not a gain that can be swept{why} (choose from "
                         f"{', '.join(gain_column(g) for g in GAINS)})")
    return name


def check_gain_range(name, lo, hi, where="range of"):
    """(lo, hi) as floats for the gain ``name`` (a :data:`GAINS` name), or InputError: both
    bounds must pass the check the rover's [controller] record applies to that gain, and lo <= hi."""
    label = f"{where} {gain_column(name)}"
    try:
        lo, hi = float(lo), float(hi)
    except (TypeError, ValueError):
        raise InputError(f"{label}: expected two numbers [lower, upper]") from None
    for bound in (lo, hi):
        try:
            ControllerSpec(**{name: bound})  # the record's own check of that gain (a convex domain: both ends suffice)
        except InputError as exc:
            raise InputError(f"{label}: {exc}") from None
    if lo > hi:
        raise InputError(f"{label}: lower bound {lo:g} above upper bound {hi:g}")
    return lo, hi


@dataclass(frozen=True)
class ParameterSpace:
    """Ranges (lower, upper) per parameter and the strategy ('fs' or 'ds'). Steering ranges
    outside 0-15 deg need ``allow_out_of_range``; ratios may not be negative; a range with
    lower == upper fixes that parameter. ``gains``: ranges of [controller] gains swept with
    them, {gain name (a :data:`GAINS` name, no prefix): (lower, upper)}, each bound in the
    domain the [controller] record accepts (empty: none swept)."""

    strategy: str = "fs"
    ranges: dict = field(default_factory=lambda: dict(TABLE_I))
    allow_out_of_range: bool = False
    gains: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.strategy not in STRATEGIES:
            raise InputError(f"unknown strategy {self.strategy!r} (choose from {', '.join(STRATEGIES)})")
        unknown = set(self.ranges) - set(PARAMETERS)
        if unknown:
            raise InputError(f"unknown parameter {min(unknown)!r} (choose from {', '.join(PARAMETERS)})")
        ranges = dict(TABLE_I)
        ranges.update(self.ranges)
        clean = {}
        for name in PARAMETERS:
            try:
                lo, hi = (float(v) for v in ranges[name])
            except (TypeError, ValueError):
                raise InputError(f"range of {name}: expected two numbers [lower, upper]") from None
            if not (math.isfinite(lo) and math.isfinite(hi)):
                raise InputError(f"range of {name}: bounds must be finite, got [{lo:g}, {hi:g}]")
            if lo > hi:
                raise InputError(f"range of {name}: lower bound {lo:g} above upper bound {hi:g}")
            if name.startswith("ratio") and lo < 0:
                raise InputError(f"range of {name}: speed ratios cannot be negative, got lower bound {lo:g}")
            if name in STEERING and not self.allow_out_of_range and (lo < 0 or hi > 15.0):
                raise InputError(f"range of {name}: [{lo:g}, {hi:g}] deg leaves 0-15 deg "
                                 "(--allow-out-of-range to permit)")
            clean[name] = (lo, hi)
        if self.strategy == "ds":
            clean.update({name: (0.0, 0.0) for name in STEERING})
        object.__setattr__(self, "ranges", clean)
        if not isinstance(self.gains, dict):
            raise InputError("gain ranges: expected a table {gain: [lower, upper]}")
        gains = {}
        for name, bounds in self.gains.items():
            name = check_gain_name(str(name), "gain ranges")
            try:
                lo, hi = bounds
            except (TypeError, ValueError):
                raise InputError(f"range of {gain_column(name)}: expected two numbers [lower, upper]") from None
            gains[name] = check_gain_range(name, lo, hi)
        # GAINS order, whatever order they were given in: the design does not depend on it
        object.__setattr__(self, "gains", {name: gains[name] for name in GAINS if name in gains})

    @property
    def free(self):
        """The parameters the Sobol points vary (both steering angles are fixed for ds)."""
        if self.strategy == "ds":
            return PARAMETERS[2:]
        return PARAMETERS

    @property
    def gain_columns(self):
        """The result columns of the swept gains (``gain_NAME``), in :data:`GAINS` order."""
        return tuple(gain_column(name) for name in self.gains)

    @property
    def columns(self):
        """A design row's values after run_id: the five parameters, then the swept gains."""
        return PARAMETERS + self.gain_columns

    @property
    def dimensions(self):
        """The Sobol cube's axes: the free parameters, then the swept gains."""
        return self.free + self.gain_columns

    def gains_of(self, values):
        """{gain name: value} of one design row ``values`` (:attr:`columns` order); {} when no
        gain is swept."""
        return {name: float(values[len(PARAMETERS) + j]) for j, name in enumerate(self.gains)}

    def to_dict(self):
        data = {"strategy": self.strategy, "ranges": {k: list(v) for k, v in self.ranges.items()},
                "allow_out_of_range": self.allow_out_of_range}
        if self.gains:  # absent when none is swept, as in every identity made before gains could be
            data["gains"] = {k: list(v) for k, v in self.gains.items()}
        return data

    @classmethod
    def from_dict(cls, data):
        return cls(data["strategy"], {k: tuple(v) for k, v in data["ranges"].items()},
                   bool(data.get("allow_out_of_range", False)),
                   {k: tuple(v) for k, v in data.get("gains", {}).items()})

    def _range(self, column):
        if column.startswith(GAIN_PREFIX):
            return self.gains[column[len(GAIN_PREFIX):]]
        return self.ranges[column]

    def scale(self, unit):
        """Map points of the unit cube (n, len(dimensions)) onto the ranges: (n, len(columns))
        values, the five parameters and then the swept gains."""
        unit = np.atleast_2d(np.asarray(unit, dtype=float))
        columns, dims = self.columns, self.dimensions
        out = np.empty((unit.shape[0], len(columns)))
        for j, name in enumerate(columns):
            lo, hi = self._range(name)
            out[:, j] = lo if name not in dims else lo + unit[:, dims.index(name)] * (hi - lo)
        return out

    def unit(self, values):
        """Inverse of :meth:`scale` for the cube's dimensions (a fixed one maps to 0)."""
        values = np.atleast_2d(np.asarray(values, dtype=float))
        columns, dims = self.columns, self.dimensions
        out = np.empty((values.shape[0], len(dims)))
        for j, name in enumerate(dims):
            lo, hi = self._range(name)
            out[:, j] = 0.0 if hi == lo else (values[:, columns.index(name)] - lo) / (hi - lo)
        return out


def sobol_design(space, samples, seed=0):
    """The sweep's design (SPEC §7, Algorithm 1): the first ``samples`` points of a scrambled
    Sobol sequence in the unit cube of the free parameters and the swept gains (drawn as the
    next power of two, so any N is balanced as far as it goes), seeded with ``seed``, mapped
    onto the ranges. Returns a DataFrame with ``run_id`` 0..N-1, the five parameter columns and
    one ``gain_NAME`` column per swept gain."""
    import pandas as pd

    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples <= 0:
        raise InputError(f"--samples must be a positive whole number, got {samples!r}")
    if samples > MAX_SAMPLES:
        raise InputError(f"--samples {samples} is more than {MAX_SAMPLES}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"--seed must be a non-negative whole number, got {seed!r}")
    sobol = qmc.Sobol(d=len(space.dimensions), scramble=True, seed=int(seed))
    unit = sobol.random_base2(max(0, math.ceil(math.log2(samples))))[:samples]
    values = space.scale(unit)
    frame = pd.DataFrame(values, columns=list(space.columns))
    frame.insert(0, "run_id", np.arange(samples, dtype=np.int64))
    return frame
