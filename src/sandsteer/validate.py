"""The number checks of sandsteer, in one place (foundation layer: imports only the standard
library and :mod:`sandsteer.errors`).

Records check their fields in their constructors with :func:`check_number`; the command line
turns flag text into numbers with :func:`number_from_text`. Every refusal is one line naming the
value and where it was given (``rover: mass_kg must be positive, got -1.0``).
"""

import math
import numbers

from .errors import InputError

#: What each rule of :func:`check_number` accepts, as the refusal says it.
RULES = {
    None: "",
    "positive": "must be positive",
    "non-negative": "must not be negative",
    "unit-interval": "must be in (0, 1]",
}


def is_finite_number(value):
    """True for a finite real number that is not a bool (True is not a length)."""
    return not isinstance(value, bool) and isinstance(value, numbers.Real) and math.isfinite(value)


def is_positive_number(value):
    """True for a finite real number above zero that is not a bool."""
    return is_finite_number(value) and value > 0


def is_count(value):
    """True for a whole number that is not a bool."""
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def _accepts(rule, value):
    if rule == "positive":
        return value > 0.0
    if rule == "non-negative":
        return value >= 0.0
    if rule == "unit-interval":
        return 0.0 < value <= 1.0
    return True


def check_number(label, value, rule=None):
    """``value`` as a float, or InputError: "{label} must be a finite number, got ..." when it
    is not a finite real number, "{label} {RULES[rule]}, got ..." when it breaks ``rule``
    (None, "positive", "non-negative" or "unit-interval"). ``label`` names the value and where
    it was given, e.g. ``"rover: mass_kg"``."""
    if not is_finite_number(value):
        raise InputError(f"{label} must be a finite number, got {value!r}")
    if not _accepts(rule, float(value)):
        raise InputError(f"{label} {RULES[rule]}, got {value!r}")
    return float(value)


def number_from_text(text, rule=None):
    """The number a flag's ``text`` gives, or ValueError with the one-line reason (not a number,
    not finite, or against ``rule`` as in :func:`check_number`)."""
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise ValueError(f"not a finite number: {text!r}")
    if not _accepts(rule, value):
        raise ValueError(f"{RULES[rule]}: {text!r}")
    return value
