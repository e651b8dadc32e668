"""The reference arc of the task (SPEC §7), as scalar kernels: the one definition that the
compiled run loop (its sector stop and its pruning bound, :mod:`.run`) and :mod:`sandsteer.task`
(the metrics) both call.

A left (counter-clockwise) turn of radius R [m] over a sector [rad], from the origin heading
+X: centre (0, R), points (R sin s, R - R cos s) for s in [0, sector]. The swept angle of a
point (x, y) is s = atan2(x, R - y), measured about the centre from the start, in (-pi, pi].
"""

import math

import numpy as np

from .jit import jit, jit_inline


@jit_inline
def swept_angle_rad(x_m, y_m, radius_m):
    """Swept angle s = atan2(x, R - y) [rad] of the point (x, y) [m] about the arc centre
    (0, R): 0 at the start, the sector at the arc's end (SPEC §7)."""
    return math.atan2(x_m, radius_m - y_m)


@jit_inline
def arc_distance_m(x_m, y_m, radius_m, sector_rad):
    """Distance [m] from (x, y) [m] to the continuous reference arc (SPEC §7). No sampled arc
    point is nearer, so this bounds from below the distance that epsilon_RMS uses (the
    pruning bound of the run loop rests on that)."""
    s = swept_angle_rad(x_m, y_m, radius_m)
    if 0.0 <= s <= sector_rad:
        return abs(math.hypot(x_m, y_m - radius_m) - radius_m)
    d_start = math.hypot(x_m, y_m)
    d_end = math.hypot(x_m - radius_m * math.sin(sector_rad), y_m - radius_m + radius_m * math.cos(sector_rad))
    return min(d_start, d_end)


@jit
def swept_angles_rad(x_m, y_m, radius_m):
    """(n,) :func:`swept_angle_rad` of the points x_m (n,), y_m (n,) [m]."""
    out = np.empty(x_m.shape[0])
    for j in range(x_m.shape[0]):
        out[j] = swept_angle_rad(x_m[j], y_m[j], radius_m)
    return out


@jit
def arc_points_m(s_rad, radius_m):
    """(n, 2) arc points (R sin s, R - R cos s) [m] at the swept angles s_rad (n,) [rad]."""
    out = np.empty((s_rad.shape[0], 2))
    for j in range(s_rad.shape[0]):
        out[j, 0] = radius_m * math.sin(s_rad[j])
        out[j, 1] = radius_m - radius_m * math.cos(s_rad[j])
    return out
