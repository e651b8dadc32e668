"""Strict JSON for everything sandsteer prints or writes: a float that is not finite (NaN,
infinity) is a quantity with no value (the energy per metre of a rover that did not move) and
is written as null, so every reader's JSON parser takes the output (``allow_nan=False``)."""

import json
import math


def json_safe(value):
    """``value`` with every non-finite float, nested in dicts, lists and tuples, as None."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value


def _other(value):
    # numpy scalars that are not float subclasses (float32, int64): as a finite float or null
    number = float(value)
    return number if math.isfinite(number) else None


def dumps(value, indent=None):
    """Strict JSON text of ``value`` (no NaN or Infinity tokens)."""
    return json.dumps(json_safe(value), indent=indent, default=_other, allow_nan=False)
