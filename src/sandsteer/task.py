"""The reference arc and the path metrics (SPEC §7), shared by simulations and experiments (§8).

The task is a left (counter-clockwise) turn of radius R over a sector (90° in the study),
starting at the origin heading +X: centre (0, R), points (R sin s, R - R cos s), s in
[0, sector]. Every metric is computed in the horizontal plane from (M, 2) positions [m]:

* epsilon_RMS = sqrt((1/M) sum |p_j - q_j|^2), q_j the nearest densely sampled arc point;
* the path length L_traj (raw for simulations, resampled at a fixed spacing for measured paths,
  so that capture noise does not inflate it, SPEC §8);
* E_dist = E_total / L_traj [J/m].

Experiment logs go through the same functions, so simulation and experiment are scored alike.
The arc's geometry itself (its points, the swept angle, the distance to the continuous arc) is
defined once, in :mod:`sandsteer.kernels.arc`, which the compiled run loop uses for its sector
stop and its pruning bound; this module calls it.
"""

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.spatial import cKDTree

from .errors import InputError
from .kernels import arc
from .limits import RADIUS_RANGE_M
from .units import RAD_S_PER_RPM
from .validate import check_number, is_finite_number

#: Spacing [m] of the dense arc samples the RMS error is measured against. SPEC §7 asks for
#: <= 1 mm. The nearest *sample* is farther than the arc itself by up to spacing/2 along the
#: arc, which for a path at distance d from the arc adds about spacing^2 / (24 |d|) to
#: epsilon_RMS (4 um at 1 mm and d = 1 cm, and up to 0.5 mm on the arc itself); at 0.1 mm that
#: is 40 nm and at most 0.05 mm, well under the ±0.1 mm motion-capture accuracy, for a cached
#: tree of at most ~16,000 points at the study's radii.
ARC_SPACING_M = 1e-4

# the arc's own end point, (R sin s, R - R cos s) read back through atan2, can come out an ulp
# short of the sector: completion allows that much (1e-12 rad is 1e-12 m of arc at R = 1 m)
_ANGLE_TOLERANCE_RAD = 1e-12

# a guard against a spacing typo allocating gigabytes
_MAX_ARC_SAMPLES = 50_000_000


@dataclass(frozen=True)
class ArcTask:
    """A left turn of radius_m [m] over sector_rad [rad] from the origin heading +X (SPEC §7).

    The swept angle s = atan2(x, R - y) is measured about the centre (0, R) from the start and
    lies in (-pi, pi], so the sector must be in (0, pi].
    """

    radius_m: float
    sector_rad: float = math.pi / 2

    def __post_init__(self):
        check_number("arc task: radius_m", self.radius_m, "positive")
        lo, hi = RADIUS_RANGE_M
        if not lo <= self.radius_m <= hi:
            raise InputError(f"arc task: radius_m {self.radius_m:g} m outside {lo:g}-{hi:g} m")
        check_number("arc task: sector_rad", self.sector_rad, "positive")
        if self.sector_rad > math.pi:
            raise InputError(f"arc task: sector_rad must be at most pi (swept angles lie in (-pi, pi]), "
                             f"got {self.sector_rad!r}")
        object.__setattr__(self, "radius_m", float(self.radius_m))
        object.__setattr__(self, "sector_rad", float(self.sector_rad))

    @property
    def centre_m(self):
        """(2,) arc centre (0, R) [m]."""
        return np.array([0.0, self.radius_m])

    @property
    def length_m(self):
        """Arc length R * sector [m]."""
        return self.radius_m * self.sector_rad

    def points(self, spacing_m=ARC_SPACING_M):
        """(M, 2) arc points (R sin s, R - R cos s) [m], s evenly spaced over [0, sector] with
        both ends included and a chord of at most spacing_m [m] between neighbours."""
        check_number("arc task: spacing_m", spacing_m, "positive")
        segments = max(1, math.ceil(self.length_m / spacing_m))
        if segments + 1 > _MAX_ARC_SAMPLES:
            raise InputError(f"arc task: spacing_m {spacing_m!r} needs {segments + 1} samples, "
                             f"more than {_MAX_ARC_SAMPLES}")
        return arc.arc_points_m(np.linspace(0.0, self.sector_rad, segments + 1), self.radius_m)

    def swept_angle(self, x, y):
        """Swept angle s = atan2(x, R - y) [rad] of positions (x, y) [m] about the arc centre,
        0 at the start and sector_rad at the arc's end (SPEC §7), ``kernels.arc.swept_angle_rad``
        of each point; broadcasts like NumPy."""
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        flat = arc.swept_angles_rad(np.ascontiguousarray(x).ravel(), np.ascontiguousarray(y).ravel(), self.radius_m)
        return flat.reshape(x.shape)[()]  # a scalar for scalar input, as NumPy gives

    def completed(self, x, y):
        """Whether positions (x, y) [m] have swept the sector: swept angle >= sector_rad (less a
        rounding allowance of 1e-12 rad)."""
        return self.swept_angle(x, y) >= self.sector_rad - _ANGLE_TOLERANCE_RAD

    def start_pose(self):
        """(x [m], y [m], heading [rad]) at the arc's start, heading along its tangent: (0, 0, 0)."""
        return (0.0, 0.0, 0.0)

    def nominal_duration_s(self, rim_speed_m_s):
        """Time [s] the arc length takes at rim_speed_m_s [m/s] without slip."""
        check_number("arc task: rim_speed_m_s", rim_speed_m_s, "positive")
        return self.length_m / float(rim_speed_m_s)

    def default_t_max_s(self, ref_rpm, wheel_radius_m):
        """Default run limit T_max [s] (SPEC §7): twice the time the arc takes at the front-left
        wheel's rim speed ref_rpm [1/min] (2 pi / 60) wheel_radius_m [m] without slip (50 s at
        6 RPM, R = 0.6 m and a 0.06 m wheel). The one definition of T_max:
        ``rover.simulate.default_duration_s`` calls it."""
        check_number("arc task: ref_rpm", ref_rpm, "positive")
        check_number("arc task: wheel_radius_m", wheel_radius_m, "positive")
        # ref_rpm times the constant 2 pi / 60, as the simulator has always scaled its speeds
        # (not ref_rpm * 2 pi / 60 left to right, which can differ in the last bit)
        rim_speed_m_s = float(ref_rpm) * RAD_S_PER_RPM * float(wheel_radius_m)
        return 2.0 * self.nominal_duration_s(rim_speed_m_s)


@dataclass(frozen=True)
class ArcMetrics:
    """The scores of one run against an :class:`ArcTask` (SPEC §7, §8).

    eps_rms_m is epsilon_RMS [m]; eps_rms_rel is epsilon_RMS / R (a fraction, 0.0645 for
    6.45 %); distance_m is L_traj [m], the raw path length, or the path resampled at
    path_spacing_m [m] when that is given (measured paths, SPEC §8); e_dist_*_J_per_m is
    E_dist [J/m] of the mechanical or electrical energy (None where that energy was not given;
    inf where the rover did not move); swept_angle_rad is the swept angle [rad] at the last
    sample, followed continuously along the path; completed says whether the sector was swept.
    """

    eps_rms_m: float
    eps_rms_rel: float
    distance_m: float
    e_dist_mech_J_per_m: float | None
    e_dist_elec_J_per_m: float | None
    completed: bool
    swept_angle_rad: float
    path_spacing_m: float | None = None


def error_along_path_m(task, xy, spacing_m=ARC_SPACING_M):
    """(M,) distance [m] of each position in xy (M, 2) [m] to the nearest arc point sampled at
    spacing_m [m] (SPEC §7): the tracking error over time."""
    xy = _path(xy, "xy")
    check_number("arc task: spacing_m", spacing_m, "positive")
    return _nearest_sample_distance_m(task, xy, float(spacing_m))


def rms_error_m(task, xy, spacing_m=ARC_SPACING_M):
    """epsilon_RMS = sqrt((1/M) sum_j |p_j - q_j|^2) [m] of positions p_j, xy (M, 2) [m],
    q_j the nearest arc point sampled at spacing_m [m] (SPEC §7). The arc is the task's
    sector only: a path beyond its end is measured to the end point."""
    distance = error_along_path_m(task, xy, spacing_m)
    return float(np.sqrt(np.mean(distance**2)))


def path_length_m(xy):
    """Length [m] of the polyline through xy (M, 2) [m]: the sum of its segment lengths."""
    xy = _path(xy, "xy")
    return float(np.sum(np.hypot(*np.diff(xy, axis=0).T)))


def resample_path(xy, spacing_m):
    """(K, 2) points [m] at arc-length spacing_m [m] along the polyline xy (M, 2) [m], from its
    first point and ending with its last (the final gap is the remainder, <= spacing_m).

    SPEC §8: the distance of a measured path is taken on this resampled path, so that capture
    noise (which adds about sigma^2 / h^2 to the length at sample spacing h) does not inflate it.
    A path of zero length gives its first and last point.
    """
    xy = _path(xy, "xy")
    check_number("arc task: spacing_m", spacing_m, "positive")
    step = np.hypot(*np.diff(xy, axis=0).T)
    # drop repeated positions (a rover at rest) so the arc-length coordinate strictly increases
    keep = np.concatenate(([True], step > 0.0))
    xy_moving = xy[keep]
    s = np.concatenate(([0.0], np.cumsum(step[step > 0.0])))
    total_m = s[-1]
    count = math.floor(total_m / spacing_m)
    if count + 2 > _MAX_ARC_SAMPLES:
        raise InputError(f"resample_path: spacing_m {spacing_m!r} needs more than {_MAX_ARC_SAMPLES} points")
    s_new = np.arange(count + 1) * float(spacing_m)
    # a last sample within rounding of the end would leave a zero-length final segment
    s_new = s_new[s_new < total_m * (1.0 - 1e-12)] if total_m > 0.0 else s_new[:1]
    resampled = np.column_stack((np.interp(s_new, s, xy_moving[:, 0]), np.interp(s_new, s, xy_moving[:, 1])))
    return np.vstack((resampled, xy[-1]))


def energy_per_distance_J_per_m(energy_J, distance_m):
    """E_dist = E_total / L_traj [J/m] (SPEC §7) of energy_J [J] over distance_m [m].

    A rover that did not move (distance 0) scores inf rather than raising, so one stuck run
    cannot stop a sweep; a negative or non-finite distance is an error.
    """
    if not is_finite_number(distance_m) or distance_m < 0:
        raise InputError(f"energy per distance: distance_m must be a finite number >= 0, got {distance_m!r}")
    if not is_finite_number(energy_J):
        raise InputError(f"energy per distance: energy_J must be a finite number, got {energy_J!r}")
    if distance_m == 0:
        return math.inf
    return float(energy_J) / float(distance_m)


def arc_metrics(task, xy, energy_mech_J=None, energy_elec_J=None, path_spacing_m=None):
    """All the scores of one run (SPEC §7, §8): positions xy (M, 2) [m] from t = 0 to the end
    of the run, the energies [J] over the same interval (None: not scored).

    path_spacing_m [m] None takes the raw path length (simulations); a value resamples the path
    at that spacing first (measured paths, SPEC §8). The run completed if the swept angle,
    followed continuously from the first sample (so a path that passes behind the centre does
    not jump from -pi to pi), reached the sector at any sample; in the default stop-at-sector
    mode that is the last sample.
    """
    xy = _path(xy, "xy")
    eps_m = rms_error_m(task, xy)
    path = xy if path_spacing_m is None else resample_path(xy, path_spacing_m)
    distance_m = path_length_m(path)
    swept_rad = np.unwrap(task.swept_angle(xy[:, 0], xy[:, 1]))
    return ArcMetrics(
        eps_rms_m=eps_m,
        eps_rms_rel=eps_m / task.radius_m,
        distance_m=distance_m,
        e_dist_mech_J_per_m=_energy_per_distance_or_none(energy_mech_J, distance_m),
        e_dist_elec_J_per_m=_energy_per_distance_or_none(energy_elec_J, distance_m),
        completed=bool(np.max(swept_rad) >= task.sector_rad - _ANGLE_TOLERANCE_RAD),
        swept_angle_rad=float(swept_rad[-1]),
        path_spacing_m=None if path_spacing_m is None else float(path_spacing_m),
    )


def _energy_per_distance_or_none(energy_J, distance_m):
    return None if energy_J is None else energy_per_distance_J_per_m(energy_J, distance_m)


@lru_cache(maxsize=32)
def _arc_samples(radius_m, sector_rad, spacing_m):
    # a sweep scores thousands of runs on the same arc: sample it once per process
    points = ArcTask(radius_m, sector_rad).points(spacing_m)
    points.setflags(write=False)
    return points


@lru_cache(maxsize=32)
def _arc_tree(radius_m, sector_rad, spacing_m):
    return cKDTree(_arc_samples(radius_m, sector_rad, spacing_m))


#: Points nearer the arc's centre than this fraction of R have their nearest arc sample looked
#: up in a k-d tree (every sample is almost equally far from them); see
#: :func:`_nearest_sample_distance_m`.
_NEAR_CENTRE = 1e-3


def _nearest_sample_distance_m(task, xy, spacing_m):
    """(M,) distance [m] of each position xy (M, 2) [m] to the nearest of the arc's samples at
    spacing_m, sqrt(dx^2 + dy^2) as the k-d tree computes it (the same bits, checked on five
    million points: tests/unit/test_task.py).

    Seen from the arc's centre, a sample's distance grows with the angle between it and the
    point, so the nearest one lies next to the point's swept angle, or is an end of the arc
    when the point is outside the sector: the two samples each side of that angle and the two
    at each end are measured, instead of a tree query that visits every sample within the
    point's distance of the arc (a 30 s run 10 cm off a 0.6 m arc: 30 ms). The margin between
    the nearest and any other sample is many orders above rounding unless the point is almost
    at the centre; those few go to the tree."""
    points = _arc_samples(task.radius_m, task.sector_rad, spacing_m)
    last = len(points) - 1
    x, y = xy[:, 0], xy[:, 1]
    nearest = np.floor(task.swept_angle(x, y) * (last / task.sector_rad))
    nearest = np.clip(np.nan_to_num(nearest), 0, last).astype(np.int64)
    ends = np.array([0, 1, last - 1, last])
    candidates = np.concatenate([nearest[:, None] + np.arange(-1, 3), np.broadcast_to(ends, (len(xy), 4))], axis=1)
    q = points[np.clip(candidates, 0, last)]
    dx = x[:, None] - q[..., 0]
    dy = y[:, None] - q[..., 1]
    distance = np.sqrt(dx * dx + dy * dy).min(axis=1)
    central = np.hypot(x, y - task.radius_m) < _NEAR_CENTRE * task.radius_m
    if central.any():
        distance[central] = _arc_tree(task.radius_m, task.sector_rad, spacing_m).query(xy[central])[0]
    return distance


def _path(xy, name):
    try:
        array = np.asarray(xy, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be an (M, 2) array of numbers") from None
    if array.ndim != 2 or array.shape[1] != 2 or array.shape[0] < 1:
        raise InputError(f"{name} must be an (M, 2) array of horizontal positions with M >= 1, "
                         f"got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise InputError(f"{name} has non-finite positions")
    return array
