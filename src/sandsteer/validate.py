"""The number checks of sandsteer, in one place (foundation layer: imports only the standard
library and :mod:`sandsteer.errors`).

Records check their fields in their constructors with :func:`check_number` and
:func:`check_range`; the command line turns flag text into numbers with
:func:`number_from_text`. Every refusal is one line naming the value and where it was given
(``rover: mass_kg must be positive, got -1.0``). A value outside a range raises
:class:`OutOfRange`, which keeps the field, the bounds and the unit, so that the command line can
say it in the terms of the flag that gave the value (``--sinkage-mm 200: outside 0-120 mm``)
while the range itself is checked once, in the record.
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


class OutOfRange(InputError):
    """A number outside the range a record accepts. Besides the one-line message it keeps what a
    caller needs to say it in its own terms (:meth:`said_as`): ``where`` the record, ``field`` its
    name for the value, ``value``, ``low``, ``high`` and ``unit`` in the record's units,
    ``open_ends`` (low, high) True where that end is excluded, and ``note`` on where the range
    comes from."""

    def __init__(self, where, field, value, low, high, unit="", note="", open_ends=(False, False)):
        self.where, self.field, self.value = where, field, value
        self.low, self.high, self.unit, self.note, self.open_ends = low, high, unit, note, tuple(open_ends)
        super().__init__(self.said_as(f"{where}: {field}" if where else field))

    def __reduce__(self):  # raised in a worker process, it is rebuilt in the parent
        return type(self), (self.where, self.field, self.value, self.low, self.high, self.unit, self.note,
                            self.open_ends)

    def said_as(self, label, factor=1.0, unit=None):
        """The message with the value named ``label`` (a flag) and written in ``unit``, the value and
        the bounds multiplied by ``factor`` (from the record's unit to ``unit``; default the
        record's own): ``"{label} {value}: outside {low}-{high} {unit} ({note})"``, the range written
        "a to b" when it starts below zero and in interval notation where an end is open."""
        low, high = self.low * factor, self.high * factor
        open_low, open_high = self.open_ends
        if open_low or open_high:
            span = f"{'(' if open_low else '['}{low:g}, {high:g}{')' if open_high else ']'}"
        else:
            span = f"{low:g} to {high:g}" if low < 0 else f"{low:g}-{high:g}"
        unit = self.unit if unit is None else unit
        return (f"{label} {self.value * factor:g}: outside {span}" + (f" {unit}" if unit else "")
                + (f" ({self.note})" if self.note else ""))


def check_range(where, field, value, low, high, unit="", note="", open_ends=(False, False)):
    """``value`` as a float from ``low`` to ``high`` (both included unless ``open_ends`` excludes
    one), or InputError: "{where}: {field} must be a finite number, got ..." for NaN or what is not
    a real number (as :func:`check_number`), :class:`OutOfRange` for a number outside the range,
    infinities included (a conversion into the record's unit may overflow a value given far out
    of range)."""
    label = f"{where}: {field}" if where else field
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or math.isnan(value):
        raise InputError(f"{label} must be a finite number, got {value!r}")
    value = float(value)
    open_low, open_high = open_ends
    inside = (value > low if open_low else value >= low) and (value < high if open_high else value <= high)
    if not inside:
        raise OutOfRange(where, field, value, low, high, unit, note, open_ends)
    return value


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
