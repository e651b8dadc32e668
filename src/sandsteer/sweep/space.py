"""The steering parameter space and its scrambled-Sobol design (SPEC §7, Table I).

The five control parameters of the study: alpha_1, alpha_2 the FL and FR steering angles [deg]
and alpha_3..alpha_5 the FR, RL and RR wheel-speed ratios to the FL wheel. Front steering (fs)
leaves all five free; differential steering (ds) fixes both steering angles at zero and draws
only the ratios, so its Sobol points fill a three-dimensional cube.
"""

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.stats import qmc

from ..errors import InputError

#: Column names of the five parameters, in the study's order alpha_1..alpha_5.
PARAMETERS = ("steer_fl_deg", "steer_fr_deg", "ratio_fr", "ratio_rl", "ratio_rr")
STEERING = PARAMETERS[:2]
#: Table I of the study (SPEC §7): steering 0-15 deg, speed ratios 0-1.5.
TABLE_I = {"steer_fl_deg": (0.0, 15.0), "steer_fr_deg": (0.0, 15.0), "ratio_fr": (0.0, 1.5),
           "ratio_rl": (0.0, 1.5), "ratio_rr": (0.0, 1.5)}
STRATEGIES = ("fs", "ds")
#: Largest design the store accepts (2^24 Sobol points; the study used 8,000).
MAX_SAMPLES = 1 << 24


@dataclass(frozen=True)
class ParameterSpace:
    """Ranges (lower, upper) per parameter and the strategy ('fs' or 'ds'). Steering ranges
    outside 0-15 deg need ``allow_out_of_range``; ratios may not be negative; a range with
    lower == upper fixes that parameter."""

    strategy: str = "fs"
    ranges: dict = field(default_factory=lambda: dict(TABLE_I))
    allow_out_of_range: bool = False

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

    @property
    def free(self):
        """The parameters the Sobol points vary (both steering angles are fixed for ds)."""
        if self.strategy == "ds":
            return PARAMETERS[2:]
        return PARAMETERS

    def to_dict(self):
        return {"strategy": self.strategy, "ranges": {k: list(v) for k, v in self.ranges.items()},
                "allow_out_of_range": self.allow_out_of_range}

    @classmethod
    def from_dict(cls, data):
        return cls(data["strategy"], {k: tuple(v) for k, v in data["ranges"].items()},
                   bool(data.get("allow_out_of_range", False)))

    def scale(self, unit):
        """Map points of the unit cube (n, len(free)) onto the ranges: (n, 5) parameters."""
        unit = np.atleast_2d(np.asarray(unit, dtype=float))
        out = np.empty((unit.shape[0], len(PARAMETERS)))
        free = self.free
        for j, name in enumerate(PARAMETERS):
            lo, hi = self.ranges[name]
            out[:, j] = lo if name not in free else lo + unit[:, free.index(name)] * (hi - lo)
        return out

    def unit(self, values):
        """Inverse of :meth:`scale` for the free parameters (a fixed one maps to 0)."""
        values = np.atleast_2d(np.asarray(values, dtype=float))
        out = np.empty((values.shape[0], len(self.free)))
        for j, name in enumerate(self.free):
            lo, hi = self.ranges[name]
            out[:, j] = 0.0 if hi == lo else (values[:, PARAMETERS.index(name)] - lo) / (hi - lo)
        return out


def sobol_design(space, samples, seed=0):
    """The sweep's design (SPEC §7, Algorithm 1): the first ``samples`` points of a scrambled
    Sobol sequence in the unit cube of the free parameters (drawn as the next power of two,
    so any N is balanced as far as it goes), seeded with ``seed``, mapped onto the ranges.
    Returns a DataFrame with ``run_id`` 0..N-1 and the five parameter columns."""
    import pandas as pd

    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples <= 0:
        raise InputError(f"--samples must be a positive whole number, got {samples!r}")
    if samples > MAX_SAMPLES:
        raise InputError(f"--samples {samples} is more than {MAX_SAMPLES}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"--seed must be a non-negative whole number, got {seed!r}")
    sobol = qmc.Sobol(d=len(space.free), scramble=True, seed=int(seed))
    unit = sobol.random_base2(max(0, math.ceil(math.log2(samples))))[:samples]
    values = space.scale(unit)
    frame = pd.DataFrame(values, columns=list(PARAMETERS))
    frame.insert(0, "run_id", np.arange(samples, dtype=np.int64))
    return frame
