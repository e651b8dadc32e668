"""Scoring physical trials with the simulation's own metrics, and grouping repeats (SPEC §7, §8).

A trial is scored in four steps: read its logs (:mod:`.logs`); optionally move it to the arc
start (:func:`align_to_arc_start`); join pose and current over their common span
(:func:`join`); score the joined trial with :func:`sandsteer.task.arc_metrics`, the function
simulations are scored with, plus E = V int I dt. Repeats of a group are then summarised as
mean +- sample standard deviation (:func:`group_table`), their error over time as a mean with
+-1 sigma band on a common time grid (:func:`group_error_bands`).
"""

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..integration import DEFAULT_INTEGRATION
from ..task import ArcTask, arc_metrics, error_along_path_m, rms_error_m

#: Spacing [m] at which a measured path is resampled before its length D is taken (SPEC §8:
#: "a fixed spacing of a few millimetres, keeping the end point"). At the study's 100 Hz and
#: about 4 cm/s the raw samples are 0.4 mm apart, and +-0.1 mm capture noise would add about
#: sigma^2 / h^2 = 6 % to the raw length; at 5 mm that is 0.04 %, while the chord of a 0.45 m
#: arc at 5 mm is shorter than the arc by h^2 / (24 R^2) = 5e-6. Simulations take the raw
#: length of their 100 Hz path (no noise to remove).
PATH_SPACING_M = 5e-3

#: How much of the start of a path fixes its initial heading when there is no yaw column [m].
HEADING_FIT_M = 0.03

#: Thresholds of the warnings a score carries (the logs are scored anyway). A shared span
#: shorter than this fraction of the pose log drops part of the path (clocks or units that
#: disagree); motion capture runs at about 100 Hz, so poses further apart than
#: SLOW_POSE_STEP_S suggest milliseconds read as seconds; the rover drives at about 4 cm/s
#: (SPEC §7), so a mean speed above FAST_SPEED_M_S suggests millimetres read as metres; a yaw
#: column more than YAW_MISMATCH_DEG off the direction the path sets out in suggests degrees
#: read as radians or a yaw about another axis (a rover slips sideways by a few degrees).
MIN_SPAN_FRACTION = 0.9
SLOW_POSE_STEP_S = 1.0
FAST_SPEED_M_S = 1.0
YAW_MISMATCH_DEG = 30.0

#: Grid of the error-over-time bands [s] (the study's 100 Hz pose rate).
BAND_STEP_S = 0.01
#: Rate at which epsilon_RMS samples a measured path [Hz] (SPEC §7: CoM positions at 100 Hz),
#: whatever the capture rate, so a log with dropouts or a faster camera weighs time alike.
SCORE_HZ = 100.0


@dataclass(frozen=True)
class JoinedTrial:
    """A trial on its common span: time_s (N,) [s] since the span's start at the pose samples,
    xy_m (N, 2) [m] (aligned or as recorded), current_time_s (K,) [s] and current_A (K,) [A]
    (None without a current log), voltage_V [V], span_s the span's (start, end) in log time,
    warnings what looks wrong with the logs (scored anyway)."""

    time_s: np.ndarray
    xy_m: np.ndarray
    current_time_s: np.ndarray | None
    current_A: np.ndarray | None
    voltage_V: float
    span_s: tuple
    warnings: tuple = ()

    @property
    def duration_s(self):
        return float(self.span_s[1] - self.span_s[0])

    def energy_J(self):
        """E = V int I dt over the span [J] by the trapezoid rule on the current samples, with
        the current interpolated at the span's ends (None without a current log)."""
        if self.current_A is None:
            return None
        return float(self.voltage_V * trapezoid(self.current_A, self.current_time_s))


def trapezoid(y, x):
    """int y dx by the trapezoid rule on samples y (N,) at increasing x (N,)."""
    y, x = np.asarray(y, dtype=float), np.asarray(x, dtype=float)
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(x)))


@dataclass(frozen=True)
class TrialScore:
    """The scores of one trial (SPEC §7, §8). eps_rms_m epsilon_RMS [m]; eps_rms_rel the
    fraction of R; distance_m D on the path resampled at path_spacing_m [m]; energy_J
    E = V int I dt [J] and e_dist_J_per_m = E / D [J/m] (None without current, None for a
    rover that did not move); duration_s the common span [s]; mean_current_A [A]; warnings
    what looks wrong with the trial (a rover that did not move, logs that barely overlap)."""

    name: str
    group: str
    strategy: str
    radius_m: float
    eps_rms_m: float
    eps_rms_rel: float
    distance_m: float
    energy_J: float | None
    e_dist_J_per_m: float | None
    duration_s: float
    mean_current_A: float | None
    completed: bool
    swept_angle_deg: float
    voltage_V: float
    aligned: bool
    path_spacing_m: float = PATH_SPACING_M
    warnings: tuple = ()

    def contract(self):
        """The keys ``sandsteer evaluate --json`` promises, then the rest."""
        keys = ("eps_rms_m", "eps_rms_rel", "distance_m", "energy_J", "e_dist_J_per_m", "duration_s")
        record = {k: getattr(self, k) for k in keys}
        for k in ("name", "group", "strategy", "radius_m", "mean_current_A", "completed", "swept_angle_deg",
                  "voltage_V", "aligned", "path_spacing_m"):
            record[k] = getattr(self, k)
        record["warnings"] = list(self.warnings)
        return record


def initial_heading_rad(xy_m, yaw_rad=None, fit_m=HEADING_FIT_M):
    """Heading [rad] of a path at its first sample: the yaw column's first value where there is
    one, else the tangent at the start of a quadratic fitted to the positions within fit_m [m]
    of the first one against their distance from it (a chord alone would lean into the turn by
    half the angle turned over fit_m, about 1.4 deg at 3 cm on a 0.6 m arc)."""
    if yaw_rad is not None:
        return float(yaw_rad[0])
    xy_m = np.asarray(xy_m, dtype=float)
    u = np.hypot(*(xy_m - xy_m[0]).T)
    near = np.flatnonzero(u <= fit_m)
    beyond = np.flatnonzero(u > fit_m)
    # stop at the first sample beyond fit_m: a path that comes back near its start is not its start
    if len(beyond):
        near = near[near < beyond[0]]
    if len(near) < 4 or u[near].max() < 0.5 * fit_m:
        raise InputError(f"cannot find the initial heading: the path moves less than {1e3 * 0.5 * fit_m:g} mm "
                         "from its start (give a yaw column)")
    basis = np.column_stack((u[near], u[near] ** 2))
    coef, *_ = np.linalg.lstsq(basis, xy_m[near] - xy_m[0], rcond=None)
    return float(math.atan2(coef[0, 1], coef[0, 0]))


def align_to_arc_start(xy_m, heading_rad):
    """(N, 2) positions moved so the first lies at the arc start (0, 0) with heading_rad [rad]
    turned to the tangent +X (SPEC §7: the run starts there); motion-capture frames are
    arbitrary."""
    xy_m = np.asarray(xy_m, dtype=float)
    c, s = math.cos(-heading_rad), math.sin(-heading_rad)
    rel = xy_m - xy_m[0]
    return np.column_stack((c * rel[:, 0] - s * rel[:, 1], s * rel[:, 0] + c * rel[:, 1]))


def join(pose, current=None, voltage_V=12.0, align_start=False):
    """The :class:`JoinedTrial` of a :class:`~.logs.PoseLog` and a :class:`~.logs.CurrentLog`
    (or None) over the span both cover, in the pose's frame or aligned to the arc start."""
    start, end = float(pose.time_s[0]), float(pose.time_s[-1])
    if current is not None:
        c0, c1 = float(current.time_s[0]), float(current.time_s[-1])
        start, end = max(start, c0), min(end, c1)
        if not end > start:
            raise InputError(f"{pose.path} and {current.path}: the logs do not overlap in time (pose "
                             f"{pose.time_s[0]:.6g}-{pose.time_s[-1]:.6g} s, current {c0:.6g}-{c1:.6g} s)")
    keep = (pose.time_s >= start) & (pose.time_s <= end)
    if keep.sum() < 2:
        shared = "" if current is None else f" shared with {current.path}"
        raise InputError(f"{pose.path}: fewer than two poses in the span{shared} ({start:.6g}-{end:.6g} s)")
    xy = pose.xy_m[keep]
    yaw = None if pose.yaw_rad is None else pose.yaw_rad[keep]
    warnings = _log_warnings(pose, current, start, end)
    if align_start:
        if yaw is not None:
            warnings += _yaw_warnings(pose.path, xy, yaw)
        try:
            xy = align_to_arc_start(xy, initial_heading_rad(xy, yaw))
        except InputError as exc:
            raise InputError(f"{pose.path}: {exc}") from None
    t = pose.time_s[keep] - start
    ct = ci = None
    if current is not None:
        inside = (current.time_s > start) & (current.time_s < end)
        ct = np.concatenate(([start], current.time_s[inside], [end]))
        ci = np.concatenate(([np.interp(start, current.time_s, current.current_A)], current.current_A[inside],
                             [np.interp(end, current.time_s, current.current_A)]))
        ct = ct - start
        mean_A = trapezoid(ci, ct) / (end - start)
        if not mean_A > 0.0:
            # the regulated supply only delivers (SPEC §6: nothing is regenerated)
            raise InputError(f"{current.path}: the mean current over the span is {mean_A:.3g} A; the supply only "
                             "delivers current, so a sensor wired the other way round or a logger that recorded "
                             "nothing is likely")
    return JoinedTrial(t, xy, ct, ci, float(voltage_V), (start, end), tuple(warnings))


def _log_warnings(pose, current, start, end):
    """What looks wrong with the clocks and units of two logs (see :data:`MIN_SPAN_FRACTION`)."""
    warnings = []
    pose_span = float(pose.time_s[-1] - pose.time_s[0])
    if current is not None and end - start < MIN_SPAN_FRACTION * pose_span:
        warnings.append(f"{current.path} covers only {end - start:.6g} s of the {pose_span:.6g} s of {pose.path}: "
                        "scored over the shared span only (clocks or time units that disagree?)")
    step = float(np.median(np.diff(pose.time_s)))
    if step > SLOW_POSE_STEP_S:
        warnings.append(f"{pose.path}: poses {step:.6g} s apart (motion capture runs at about 100 Hz): time in "
                        "ms? declare it (t [ms]) or give --time-units ms")
    keep = (pose.time_s >= start) & (pose.time_s <= end)
    xy = pose.xy_m[keep]
    speed = float(np.sum(np.hypot(*np.diff(xy, axis=0).T))) / (end - start)
    if speed > FAST_SPEED_M_S:
        warnings.append(f"{pose.path}: a mean speed of {speed:.3g} m/s (the rover drives at about 0.04 m/s): "
                        "lengths in mm? declare them (x [mm]) or give --length-units mm")
    return warnings


def _yaw_warnings(path, xy_m, yaw_rad):
    """A warning where the yaw column disagrees with the direction the path sets out in."""
    try:
        moving = initial_heading_rad(xy_m)
    except InputError:
        return []  # too short a path to tell
    off = math.degrees(abs(math.remainder(float(yaw_rad[0]) - moving, 2.0 * math.pi)))
    if off <= YAW_MISMATCH_DEG:
        return []
    return [(f"{path}: the first yaw ({float(yaw_rad[0]):.4g} rad) is {off:.0f} deg off the direction the path "
             "sets out in; --align-start used the yaw (in degrees? declare yaw [deg])")]


def score(joined, radius_m, name="trial", group="trial", strategy="fs", aligned=False,
          path_spacing_m=PATH_SPACING_M):
    """The :class:`TrialScore` of a joined trial on the arc of radius_m [m] (SPEC §7, §8):
    epsilon_RMS against the 90 deg arc from the path interpolated at :data:`SCORE_HZ` over the
    span (:func:`sandsteer.task.rms_error_m`), D on the recorded path resampled at
    path_spacing_m, E_dist = E / D, through :func:`sandsteer.task.arc_metrics`."""
    task = ArcTask(radius_m)
    energy = joined.energy_J()
    metrics = arc_metrics(task, joined.xy_m, energy_elec_J=energy, path_spacing_m=path_spacing_m)
    t = joined.time_s
    grid = t[0] + np.arange(math.floor((t[-1] - t[0]) * SCORE_HZ + 1e-9) + 1) / SCORE_HZ
    eps_m = rms_error_m(task, np.column_stack([np.interp(grid, t, joined.xy_m[:, k]) for k in (0, 1)]))
    e_dist = metrics.e_dist_elec_J_per_m
    mean_current = None if energy is None else energy / joined.voltage_V / joined.duration_s
    warnings = list(joined.warnings)
    reach_m = float(np.max(np.hypot(*(joined.xy_m - joined.xy_m[0]).T)))
    if metrics.distance_m == 0.0:
        warnings.append("the rover did not move (D = 0): E_dist is undefined (null)")
    elif reach_m < path_spacing_m:
        # a rover at rest still has a path of capture noise: D is then noise, and E/D meaningless
        warnings.append(f"the rover moved at most {1e3 * reach_m:.3g} mm from its start: D and E_dist measure "
                        "capture noise, not travel")
    return TrialScore(
        name=name, group=group, strategy=strategy, radius_m=float(radius_m), eps_rms_m=eps_m,
        eps_rms_rel=eps_m / task.radius_m, distance_m=metrics.distance_m, energy_J=energy,
        e_dist_J_per_m=None if e_dist is None or not math.isfinite(e_dist) else e_dist,
        duration_s=joined.duration_s, mean_current_A=mean_current, completed=metrics.completed,
        swept_angle_deg=math.degrees(metrics.swept_angle_rad), voltage_V=joined.voltage_V, aligned=aligned,
        path_spacing_m=float(path_spacing_m), warnings=tuple(warnings))


def error_series(joined, radius_m):
    """(time_s (N,) [s] since the span's start, distance to the nearest arc point (N,) [m]) at
    the pose samples: the tracking error over time (SPEC §7)."""
    return joined.time_s, error_along_path_m(ArcTask(radius_m), joined.xy_m)


@dataclass(frozen=True)
class EvaluatedTrial:
    """A trial, its joined logs and its score."""

    trial: object
    joined: JoinedTrial
    score: TrialScore


def evaluate_trial(trial, align_start=False):
    """Read, join and score one :class:`~.trials.Trial` (not one in the air)."""
    from .logs import read_current_log, read_pose_log

    pose = read_pose_log(trial.pose_path, trial.time_units, trial.length_units)
    current = None if trial.current_path is None else read_current_log(trial.current_path, trial.time_units)
    joined = join(pose, current, trial.voltage_V, align_start)
    try:
        scored = score(joined, trial.radius_m, trial.name, trial.group, trial.strategy, aligned=align_start)
    except InputError as exc:
        raise InputError(f"{trial.pose_path}: {exc}") from None
    return EvaluatedTrial(trial, joined, scored)


def _mean_std(values):
    values = [v for v in values if v is not None and math.isfinite(v)]
    if not values:
        return None, None
    mean = float(np.mean(values))
    return mean, (float(np.std(values, ddof=1)) if len(values) > 1 else None)


GROUP_METRICS = ("eps_rms_m", "eps_rms_rel", "distance_m", "e_dist_J_per_m", "energy_J", "duration_s")


def group_table(scores):
    """One row per group, in order of first appearance: group, strategy, radius_m, n (repeats)
    and for each of :data:`GROUP_METRICS` its mean and sample standard deviation (``_mean`` and
    ``_std``; std None for a single repeat). A group must keep one radius and one strategy."""
    groups = {}
    for s in scores:
        groups.setdefault(s.group, []).append(s)
    rows = []
    for group, members in groups.items():
        radii = {m.radius_m for m in members}
        strategies = {m.strategy for m in members}
        if len(radii) > 1 or len(strategies) > 1:
            raise InputError(f"group {group}: its trials differ in radius or strategy (repeats must share both)")
        row = {"group": group, "strategy": members[0].strategy, "radius_m": members[0].radius_m, "n": len(members)}
        for key in GROUP_METRICS:
            row[f"{key}_mean"], row[f"{key}_std"] = _mean_std([getattr(m, key) for m in members])
        rows.append(row)
    return rows


def strategy_savings(rows):
    """Per radius with both strategies: the FS-vs-DS saving (E_DS - E_FS) / E_DS of the group
    means of E_dist (the lowest-energy group of each strategy where there are several), and its
    one-sigma uncertainty from the standard errors of the two means (first order; None where a
    group has a single repeat)."""
    out = []
    for radius in sorted({r["radius_m"] for r in rows}):
        best = {}
        for strategy in ("fs", "ds"):
            cands = [r for r in rows if r["radius_m"] == radius and r["strategy"] == strategy
                     and r["e_dist_J_per_m_mean"] is not None]
            if cands:
                best[strategy] = min(cands, key=lambda r: r["e_dist_J_per_m_mean"])
        if len(best) < 2:
            continue
        fs, ds = best["fs"], best["ds"]
        e_fs, e_ds = fs["e_dist_J_per_m_mean"], ds["e_dist_J_per_m_mean"]
        saving = (e_ds - e_fs) / e_ds
        if fs["e_dist_J_per_m_std"] is None or ds["e_dist_J_per_m_std"] is None:
            sigma = None  # a single repeat has no spread to propagate
        else:
            se = [r["e_dist_J_per_m_std"] / math.sqrt(r["n"]) for r in (fs, ds)]
            sigma = (e_fs / e_ds) * math.hypot(se[0] / e_fs, se[1] / e_ds)
        out.append({"radius_m": radius, "fs_group": fs["group"], "ds_group": ds["group"],
                    "e_dist_fs_J_per_m": e_fs, "e_dist_ds_J_per_m": e_ds, "saving_rel": saving,
                    "saving_rel_std": sigma})
    return out


def group_error_bands(series, step_s=BAND_STEP_S):
    """Mean and +-1 sigma of the tracking error over time of each group's repeats.

    series: mapping group -> list of (time_s, error_m) arrays of its trials (time since each
    trial's start). Each is interpolated onto a grid of step_s [s] from 0 to the end of the
    longest; a grid time counts only the trials that reach it. Returns group -> dict of arrays
    time_s, mean_m, std_m (NaN where fewer than two trials reach), n.
    """
    out = {}
    for group, members in series.items():
        end = max(float(t[-1]) for t, _ in members)
        grid = np.arange(0.0, end + 0.5 * step_s, step_s)
        values = np.full((len(members), len(grid)), np.nan)
        for k, (t, e) in enumerate(members):
            inside = (grid >= t[0]) & (grid <= t[-1])
            values[k, inside] = np.interp(grid[inside], t, e)
        n = np.sum(np.isfinite(values), axis=0)
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = np.nanmean(np.where(n > 0, values, 0.0), axis=0)
            mean[n == 0] = np.nan
            std = np.full(len(grid), np.nan)
            several = n >= 2
            std[several] = np.nanstd(values[:, several], axis=0, ddof=1)
        out[group] = {"time_s": grid, "mean_m": mean, "std_m": std, "n": n}
    return out


def simulate_configuration(trial, rover, medium, duration_s, model="drfm", dt_s=DEFAULT_INTEGRATION.dt_s, wheels=None, sample_hz=100.0):
    """Simulate a trial's configuration (its command on its arc) from rest for duration_s [s]
    without stopping at the sector, so that the simulation covers the interval the trial's logs
    cover (SPEC §7 fixed-duration mode), its trajectory sampled at sample_hz [Hz] (at most
    1/dt_s); returns the :class:`SimulationResult`."""
    from ..rover.simulate import SimulationSettings, simulate

    settings = SimulationSettings(dt_s=dt_s, duration_s=float(duration_s), stop_at_sector=False, model=model,
                                  sample_hz=min(float(sample_hz), 1.0 / dt_s))
    return simulate(rover, medium, trial.command, ArcTask(trial.radius_m if trial.radius_m else 0.6), settings,
                    wheels=wheels, allow_out_of_range=True)
