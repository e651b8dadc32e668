"""Unit conversions at sandsteer's edges (STYLE §6: RPM, millimetres and degrees are converted
only where they come in). SI inside; foundation layer, imports only :mod:`math`.

Two forms of RPM -> rad/s exist on purpose, and each call site keeps the one it had: the product
``rpm * 2 pi / 60`` evaluated left to right (:func:`rpm_to_rad_s`) and ``rpm`` times the constant
2 pi / 60 (:data:`RAD_S_PER_RPM`) can differ in the last bit, and the G1-G6 snapshots are pinned
bit for bit to the arithmetic each site has always done. Degrees use :func:`math.radians` and
:func:`math.degrees` directly. The gravitational acceleration is the kernels' constant
(``sandsteer.kernels``); it is not repeated here, so that importing this module stays free of
Numba.
"""

import math

#: rad/s per RPM, the multiplier the simulator scales its wheel-speed arrays by.
RAD_S_PER_RPM = 2.0 * math.pi / 60.0
#: metres per millimetre.
M_PER_MM = 1e-3
#: millimetres per metre.
MM_PER_M = 1e3


def rpm_to_rad_s(rpm):
    """A spin rate [RPM] in rad/s, computed as ``rpm * 2.0 * math.pi / 60.0`` (left to right;
    not ``rpm * RAD_S_PER_RPM``, see the module docstring)."""
    return rpm * 2.0 * math.pi / 60.0


def mm_to_m(value_mm):
    """A length [mm] in metres (``value_mm * 1e-3``)."""
    return value_mm * M_PER_MM


def m_to_mm(value_m):
    """A length [m] in millimetres (``value_m * 1e3``)."""
    return value_m * MM_PER_M


#: Units a trial log's time column may be in, as factors to seconds (the CLI offers them as
#: choices; SPEC §8).
TIME_UNITS = {"s": 1.0, "ms": 1e-3}
#: Units a trial log's length columns may be in, as factors to metres.
LENGTH_UNITS = {"m": 1.0, "mm": 1e-3}
