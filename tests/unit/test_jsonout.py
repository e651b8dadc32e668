"""Strict JSON output (sandsteer.jsonout): every --json line and JSON file parses in a strict
reader; a non-finite number, a quantity with no value, is null."""

import json
import math

import numpy as np
import pytest

from sandsteer.jsonout import dumps


def strict_loads(text):
    def refuse(token):
        raise ValueError(f"non-standard JSON token {token}")
    return json.loads(text, parse_constant=refuse)


def test_non_finite_numbers_are_null_at_any_depth():
    record = {"a": math.nan, "b": [1.0, math.inf, (-math.inf, 2)], "c": {"d": np.float64("nan")},
              "e": np.float32("nan"), "f": np.float32(1.5), "g": np.int64(3), "h": "NaN"}
    got = strict_loads(dumps(record))
    assert got == {"a": None, "b": [1.0, None, [None, 2]], "c": {"d": None}, "e": None, "f": 1.5, "g": 3.0,
                   "h": "NaN"}


def test_finite_floats_round_trip_exactly():
    values = [0.1, 1e308, -5e-324, 2.0 / 3.0]
    assert strict_loads(dumps(values)) == values


def test_something_json_cannot_hold_is_still_an_error():
    with pytest.raises(TypeError):
        dumps({"x": object()})
