"""The number checks (sandsteer.validate) and unit conversions (sandsteer.units) every record
and flag uses, and the command table of the CLI."""

import argparse
import math

import pytest

from sandsteer.errors import InputError
from sandsteer.units import RAD_S_PER_RPM, m_to_mm, mm_to_m, rpm_to_rad_s
from sandsteer.validate import check_number, is_count, is_finite_number, number_from_text


@pytest.mark.parametrize("value", [True, False, "1", None, math.nan, math.inf, -math.inf, [1.0]])
def test_only_finite_real_numbers_are_numbers(value):
    assert not is_finite_number(value)
    with pytest.raises(InputError, match=r"^motor: gear_ratio must be a finite number, got "):
        check_number("motor: gear_ratio", value, "positive")


@pytest.mark.parametrize("rule, bad, good, words", [
    ("positive", [0.0, -1.0], [1e-300, 2], "must be positive"),
    ("non-negative", [-1e-300, -2], [0.0, 3], "must not be negative"),
    ("unit-interval", [0.0, 1.0000001, -0.5], [1e-9, 1.0, 0.5], "must be in \\(0, 1\\]"),
])
def test_each_rule_refuses_in_one_line_naming_the_value(rule, bad, good, words):
    for value in bad:
        with pytest.raises(InputError, match=rf"^rover: mass_kg {words}, got {value!r}$"):
            check_number("rover: mass_kg", value, rule)
    for value in good:
        assert check_number("rover: mass_kg", value, rule) == float(value)


def test_whole_numbers_are_counts_but_bools_are_not():
    assert is_count(3) and not is_count(True) and not is_count(3.0)


@pytest.mark.parametrize("text, rule, reason", [
    ("x", None, "not a number: 'x'"), ("nan", None, "not a finite number: 'nan'"),
    ("0", "positive", "must be positive: '0'"), ("-1", "non-negative", "must not be negative: '-1'"),
])
def test_flag_text_is_refused_with_its_reason(text, rule, reason):
    with pytest.raises(ValueError, match=f"^{reason}$"):
        number_from_text(text, rule)


def test_flag_text_gives_the_float_python_reads():
    assert number_from_text("1e-3", "positive") == 1e-3 and number_from_text("-0.0") == 0.0


@pytest.mark.parametrize("rpm", [6.0, -6.0, 0.1, 7.5, 600.0, 1.0 / 3.0])
def test_rpm_conversion_keeps_the_arithmetic_of_each_form(rpm):
    """rpm_to_rad_s is the left-to-right product rpm * 2 pi / 60 bit for bit, RAD_S_PER_RPM the
    constant the simulator multiplies by; the two agree to rounding (the G1-G6 snapshots are
    pinned to each site's own form)."""
    assert rpm_to_rad_s(rpm) == rpm * 2.0 * math.pi / 60.0
    assert rpm * RAD_S_PER_RPM == rpm * (2.0 * math.pi / 60.0)
    assert rpm_to_rad_s(rpm) == pytest.approx(rpm * RAD_S_PER_RPM, rel=1e-15)
    assert rpm_to_rad_s(6.0) == pytest.approx(0.6283185307179586, rel=1e-15)  # 6 RPM is 0.2 pi rad/s


def test_millimetres_and_metres():
    assert mm_to_m(8.0) == 8.0 * 1e-3 and m_to_mm(0.06) == 0.06 * 1e3


def test_the_command_table_has_one_entry_per_command():
    """The parser and the table come from the same add_parsers calls: every subcommand has one
    entry, in the order --help lists them."""
    from sandsteer.cli import build

    parser, table = build()
    (commands,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    assert list(commands.choices) == list(table) == [
        "force", "wheel", "sinkage", "simulate", "optimize", "select", "compare", "robustness", "evaluate", "calibrate",
        "report"]
