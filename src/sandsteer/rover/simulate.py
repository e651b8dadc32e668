"""Simulate the rover driving a steering command on sand and score it on the arc (SPEC §5–§7).

:func:`simulate` is the one evaluation the optimiser repeats: it prepares the wheel meshes,
solves the static equilibrium, builds the kernels' records (:func:`kernel_inputs`), runs the
compiled time loop (``kernels.run.run_rover``, which steps ``kernels.rover.rover_step``) and
computes the arc metrics with :mod:`sandsteer.task`. A failed run is a result with a status, not an
exception; bad inputs raise :class:`InputError` before anything runs.
"""

import contextlib
import dataclasses
import functools
import math
import threading
import time
import weakref
from collections import namedtuple
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from ..errors import InputError
from ..force import DEFAULT_QUADRATURE, PreparedWheel, quadrature_id
from ..integration import DEFAULT_INTEGRATION, JACOBIAN_MESHES
from ..kernels import rover as kr
from ..kernels import run as krun
from ..kernels.constants import GRAVITY_M_S2
from ..kernels.wrench import new_wrench_buffer, wheel_wrench
from ..limits import MAX_DURATION_S, MAX_STEER_DEG, MAX_WHEEL_RPM
from ..task import arc_metrics
from ..terrain.media import MODELS, model_id
from ..units import RAD_S_PER_RPM
from ..validate import check_number, check_range
from .groups import GROUPS  # noqa: F401 - the study's configurations, here as before
from .controller import check_controller
from .spec import RoverSpec

RPM = RAD_S_PER_RPM  # rad/s per RPM, the simulator's multiplier form (sandsteer.units)
#: Largest relative imbalance (force over the weight, moments over weight x wheelbase or
#: track) of a solved static equilibrium that is still a starting pose. The sand force is a
#: fine staircase in depth (centroid rule), so the solver lands within about 1e-4 on soft
#: sand and 1e-10 on the default; a pose stuck at the solver's bound is off by percents.
EQUILIBRIUM_TOLERANCE = 1e-3

STATUS_TEXT = {
    krun.STATUS_OK: "ok",
    krun.STATUS_NON_FINITE: "failed: non-finite state",
    krun.STATUS_SUNK: "failed: a wheel centre sank below the surface",
    krun.STATUS_CHATTER: "failed: contact chatter detected (step-to-step rms of the vertical sand force above the limit)",
    krun.STATUS_DOMAIN: "failed: left the simulated domain",
    krun.STATUS_SPEED: "failed: speed beyond sense",
    krun.STATUS_PRUNED: "pruned",
}
#: Slack on the pruning bound: the distance to the continuous arc and the distance to the
#: nearest sampled arc point are computed by different round-offs (about 1e-16 relative).
PRUNE_SLACK = 1e-9

#: Integrators of the chassis velocity (SPEC §5), by name: today's semi-implicit Euler, and the
#: linearly implicit Euler with the diagonal of the sand wrench's velocity Jacobian (SPEC §5
#: "Step size"; see ``kernels.rover.linearly_implicit_euler``).
INTEGRATORS = {"semi-implicit": kr.INTEGRATOR_SEMI_IMPLICIT, "linearly-implicit": kr.INTEGRATOR_LINEARLY_IMPLICIT}


@dataclass(frozen=True)
class Command:
    """A steering strategy: front steering angles FL, FR [deg] (positive turns the wheel
    left) and wheel speeds FL, FR, RL, RR [RPM] (positive rolls forward)."""

    steer_deg: tuple = (0.0, 0.0)
    wheel_rpm: tuple = (6.0, 6.0, 6.0, 6.0)

    def __post_init__(self):
        steer = tuple(float(a) for a in self.steer_deg)
        rpm = tuple(float(a) for a in self.wheel_rpm)
        if len(steer) != 2 or len(rpm) != 4 or not all(map(math.isfinite, steer + rpm)):
            raise InputError("command: two finite steering angles and four finite wheel speeds are needed")
        object.__setattr__(self, "steer_deg", steer)
        object.__setattr__(self, "wheel_rpm", rpm)

    @classmethod
    def from_ratios(cls, steer_deg, ratios, ref_rpm=6.0):
        """alpha_1, alpha_2 steering; alpha_3..alpha_5 speed ratios FR, RL, RR to the FL wheel
        at ``ref_rpm`` (SPEC §6/§7)."""
        ratios = tuple(float(r) for r in ratios)
        if len(ratios) != 3 or any(not math.isfinite(r) or r < 0 for r in ratios):
            raise InputError(f"--ratios needs three non-negative numbers, got {ratios}")
        return cls(tuple(steer_deg), (ref_rpm, ref_rpm * ratios[0], ref_rpm * ratios[1], ref_rpm * ratios[2]))

    def check(self, rover, allow_out_of_range=False):
        """Refuse a command ``rover`` cannot drive: steering outside 0 to its steer limit
        (unless ``allow_out_of_range``, and never beyond +-MAX_STEER_DEG), wheel speeds beyond
        +-MAX_WHEEL_RPM. The one check of simulate's flags, sweeps and trials files."""
        for name, a in zip(("FL", "FR"), self.steer_deg):
            if not allow_out_of_range and not 0.0 <= a <= rover.steer_limit_deg:
                raise InputError(f"steering {name} {a:g} deg outside 0-{rover.steer_limit_deg:g} deg "
                                 "(--allow-out-of-range to permit)")
            if not abs(a) <= MAX_STEER_DEG:
                raise InputError(f"steering {name} {a:g} deg outside -{MAX_STEER_DEG:g}-{MAX_STEER_DEG:g} deg")
        for name, rpm in zip(("FL", "FR", "RL", "RR"), self.wheel_rpm):
            if not abs(rpm) <= MAX_WHEEL_RPM:
                raise InputError(f"wheel speed {name} {rpm:g} RPM outside -{MAX_WHEEL_RPM:g}-{MAX_WHEEL_RPM:g} RPM")


@dataclass(frozen=True)
class SimulationSettings:
    """How to integrate (SPEC §5): dt_s the step; duration_s T_max (None: twice the arc time
    at the FL wheel's rim speed, SPEC §7); stop_at_sector ends the run at sector completion;
    contact_filter_s the time constant of the one-pole low-pass on the sand wrench (0: raw
    contact, plain semi-implicit Euler); sample_hz the trajectory sampling; rest_hold_m_s the
    speed below which a rover with every wheel still is held horizontally by the sand's static
    strength (0: off; see ``kernels.rover.parked``; a turning wheel never triggers it);
    prune_eps_m, when positive, stops a run (status "pruned") as soon as its eps_RMS provably
    exceeds that value: with at most M_max samples (:func:`max_samples`, the count of a run
    that lasts to T_max), eps_RMS^2 >= sum_{j<=m} d_j^2 / M_max for the distances d_j to the
    continuous arc, which no sampled arc point undercuts; quadrature the per-triangle rule of
    SPEC §4 step 3 (``force.QUADRATURES``), static equilibrium included.
    integrator names the velocity update (:data:`INTEGRATORS`); "linearly-implicit" refreshes
    the diagonal of the wrench's velocity Jacobian every jacobian_every steps, from six extra
    wrench evaluations on the wheel mesh jacobian_mesh names (:func:`probe_wheels`: "coarse", half
    the resolution each way, seven evaluations then, "coarse-centroid" those with the centroid
    rule, :func:`probe_quadrature`; "run", the run's own), and is meant with
    contact_filter_s = 0. The integration defaults are
    :data:`DEFAULT_INTEGRATION`'s; :data:`STUDY_INTEGRATION` is the study's. The failure rules' numbers are SPEC §5's: chatter_fraction 10 % of m g
    for the step-to-step rms of the vertical sand force, judged after chatter_after_s 2 s;
    controller "none" drives the command open loop (as before the controller existed), "arc"
    closes the loop around it (``kernels.control``, the rover's [controller] gains);
    domain_m 10 m around the start; rest_hold_m_s 1 mm/s (the limits SPEC §5 gives no number
    for are named in ``kernels.run``)."""

    dt_s: float = DEFAULT_INTEGRATION.dt_s
    duration_s: float | None = None
    stop_at_sector: bool = True
    contact_filter_s: float = DEFAULT_INTEGRATION.contact_filter_s
    sample_hz: float = 100.0
    model: str = "drfm"
    dynamic: bool = True
    chatter_after_s: float = 2.0
    chatter_fraction: float = 0.1
    domain_m: float = 10.0
    rest_hold_m_s: float = 1e-3
    prune_eps_m: float = 0.0
    quadrature: str = DEFAULT_QUADRATURE
    integrator: str = DEFAULT_INTEGRATION.integrator
    jacobian_every: int = DEFAULT_INTEGRATION.jacobian_every
    jacobian_mesh: str = DEFAULT_INTEGRATION.jacobian_mesh
    controller: str = "none"

    def __post_init__(self):
        check_controller(self.controller)
        if self.integrator not in INTEGRATORS:
            raise InputError(f"unknown integrator {self.integrator!r} (choose from {', '.join(INTEGRATORS)})")
        if not (isinstance(self.jacobian_every, int) and self.jacobian_every >= 1):
            raise InputError(f"--jacobian-every must be a whole number of steps >= 1, got {self.jacobian_every!r}")
        if self.jacobian_mesh not in JACOBIAN_MESHES:
            raise InputError(f"unknown --jacobian-mesh {self.jacobian_mesh!r} "
                             f"(choose from {', '.join(JACOBIAN_MESHES)})")
        if not (math.isfinite(self.dt_s) and 0 < self.dt_s <= 0.01):
            raise InputError(f"--dt {self.dt_s:g} s: must lie in (0, 0.01] s (larger steps are unstable on sand)")
        if self.duration_s is not None and not (math.isfinite(self.duration_s) and self.duration_s > 0):
            raise InputError(f"--duration must be positive, got {self.duration_s}")
        if self.duration_s is not None and not self.duration_s <= MAX_DURATION_S:
            raise InputError(f"--duration {self.duration_s:g} s: outside (0, {MAX_DURATION_S:g}] s")
        if not (math.isfinite(self.contact_filter_s) and self.contact_filter_s >= 0):
            raise InputError("contact filter time constant must not be negative")
        if not (math.isfinite(self.prune_eps_m) and self.prune_eps_m >= 0):
            raise InputError("pruning threshold must not be negative")
        if not (math.isfinite(self.rest_hold_m_s) and self.rest_hold_m_s >= 0):
            raise InputError("rest-hold speed must not be negative")
        if not (math.isfinite(self.sample_hz) and 0 < self.sample_hz <= 1.0 / self.dt_s + 1e-9):
            raise InputError(f"--sample-hz must lie in (0, 1/dt], got {self.sample_hz:g}")
        model_id(self.model)
        quadrature_id(self.quadrature)


@dataclass(frozen=True)
class Equilibrium:
    """Static pose: CoM height [m], pitch and roll [rad], per-wheel sinkage [m] and load [N]."""

    com_z_m: float
    pitch_rad: float
    roll_rad: float
    sinkage_m: tuple
    load_N: tuple
    residual: float


@dataclass(frozen=True)
class SimulationResult:
    """A run: the sampled trajectory (column name -> array), the summary (SPEC §7 metrics
    and run facts) and the static equilibrium it started from."""

    trajectory: dict
    summary: dict
    equilibrium: Equilibrium = field(repr=False)


def _tilt(pitch, roll):
    cp, sp, cr, sr = math.cos(pitch), math.sin(pitch), math.cos(roll), math.sin(roll)
    r_y = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    r_x = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return r_y @ r_x


def _steer_rotations(steer_rad):
    out = np.tile(np.eye(3), (4, 1, 1))
    for i, d in enumerate(steer_rad):
        c, s = math.cos(d), math.sin(d)
        out[i] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    return out


def prepare_wheels(rover):
    """(left, right) prepared meshes; the right-hand wheel is the mirror image of the left,
    triangulation included (SPEC §3)."""
    mesh = rover.wheel.mesh()
    return PreparedWheel.from_mesh(mesh), PreparedWheel.from_mesh(mesh.mirrored_y())


#: The coarsest resolution the "coarse" Jacobian mesh takes: segment length [mm] and slices
#: across the width. It is the default wheel's (1.25 mm, 20 slices) at half its resolution
#: each way, a quarter of its triangles, with which G1-G6, a low-speed run and rft3d G3/G6 stay
#: within SPEC §5 (README "Simulating the rover"); coarser, the 3 mm, 8-slice test wheel's
#: probes at 6 mm and 4 slices let straight drives chatter.
COARSE_PROBE_SEGMENT_MM = 2.5
COARSE_PROBE_SLICES = 10


def coarse_probe_wheel(generator):
    """The built-in wheel ``generator`` at half its resolution each way (twice the segment
    length, half the slices: about a quarter of the triangles), but no coarser than
    :data:`COARSE_PROBE_SEGMENT_MM` and :data:`COARSE_PROBE_SLICES` and never finer than
    itself; ``generator`` itself when it is that coarse already."""
    segment_mm = min(2.0 * generator.segment_mm, max(generator.segment_mm, COARSE_PROBE_SEGMENT_MM))
    slices = max(generator.slices // 2, min(generator.slices, COARSE_PROBE_SLICES))
    slices += slices % 2  # the generators take an even count
    return dataclasses.replace(generator, segment_mm=segment_mm, slices=slices)


@functools.lru_cache(maxsize=8)
def _coarse_pair(generator):
    mesh = coarse_probe_wheel(generator).mesh()
    return PreparedWheel.from_mesh(mesh), PreparedWheel.from_mesh(mesh.mirrored_y())


def probe_wheels(rover, wheels, jacobian_mesh):
    """The (left, right) prepared meshes the linearly implicit step's Jacobian probes evaluate
    (SPEC §5 "Step size"), and whether they are apart from the run's ``wheels``: for "coarse"
    (or "coarse-centroid") and a built-in wheel finer than the floor, :func:`coarse_probe_wheel` of the rover's wheel,
    the right one its mirror image as for the run (built once per process and wheel); else (a
    wheel from a mesh file, one at the floor already, or "run") the run's own pair. The step
    stays first-order consistent with any sensitivity; a coarser mesh's only has to be close
    enough to keep the contact's damping stable (benchmarks/step_convergence.py)."""
    wheel = rover.wheel
    if jacobian_mesh.startswith("coarse") and wheel.kind != "file" and coarse_probe_wheel(wheel) != wheel:
        return _coarse_pair(wheel), True
    return wheels, False


def probe_quadrature(settings, apart):
    """The quadrature of the Jacobian's probes: the centroid rule for "coarse-centroid" probes
    apart from the run's mesh (seven evaluations of their own, so any rule is consistent with
    itself; on the default wheel it moves G3 and G6 by at most 0.007 % against the run's rule,
    README "Simulating the rover"), else the run's (probes on the run's mesh difference from
    its wrench)."""
    return "centroid" if apart and settings.jacobian_mesh == "coarse-centroid" else settings.quadrature


def _static_loads(rover, wheels, medium, model, steer_rad, pose, quadrature=DEFAULT_QUADRATURE):
    """Vertical load on each wheel [N] and the moment of the sand about the CoM [N m] for a
    rover at rest at pose (z, pitch, roll), every element pressing straight down."""
    return _static_loads_of(rover, wheels, medium, model, steer_rad, quadrature)(pose)


def _static_loads_of(rover, wheels, medium, model, steer_rad, quadrature=DEFAULT_QUADRATURE):
    """:func:`_static_loads` as a function of the pose alone, with what does not depend on the
    pose (the model's parameters, the steering rotations, the wheel centres, the kernel's mesh
    arguments) made once: the equilibrium solve calls it some forty times per run."""
    params = medium.model_params(model)
    model_id_ = MODELS[model]
    steer = _steer_rotations(tuple(steer_rad) + (0.0, 0.0))
    centres_b = rover.wheel_centres_m(steer_rad)
    mesh_args = [wheels[i % 2].kernel_mesh_args(quadrature) for i in range(4)]
    out = new_wrench_buffer()
    zero = np.zeros(3)

    def loads(pose):
        z, pitch, roll = pose
        tilt = _tilt(pitch, roll)
        forces, moment = np.empty(4), [0.0, 0.0, 0.0]
        for i in range(4):
            r = tilt @ centres_b[i]
            wheel_wrench(*mesh_args[i], tilt @ steer[i], np.array([0, 0, z]) + r, zero, zero, 0.0, model_id_, params,
                         0.0, out, True)
            forces[i] = out[2]
            f = out.tolist()
            rx, ry, rz = r.tolist()
            # r x F, written as numpy.cross computes it (each product rounded, then the difference)
            moment[0] += (ry * f[2] - rz * f[1]) + f[3]
            moment[1] += (rz * f[0] - rx * f[2]) + f[4]
            moment[2] += (rx * f[1] - ry * f[0]) + f[5]
        return forces, np.array(moment)

    return loads


def static_equilibrium(rover, wheels, medium, model="drfm", steer_rad=(0.0, 0.0), quadrature=DEFAULT_QUADRATURE):
    """Solve heave, pitch and roll so that the sand carries the weight with no net roll or
    pitch moment about the CoM, all wheels pressing straight down (SPEC §5)."""
    weight = rover.mass_kg * GRAVITY_M_S2
    loads = _static_loads_of(rover, wheels, medium, model, steer_rad, quadrature)

    def residual(pose):
        forces, moment = loads(pose)
        return [(forces.sum() - weight) / weight, moment[0] / (weight * rover.track_m),
                moment[1] / (weight * rover.wheelbase_m)]

    radius = rover.wheel_radius_m
    z0 = rover.com_height_above_axles_m + radius - 0.005
    lower, upper = [z0 - radius + 0.005, -0.3, -0.3], [z0 + 0.005, 0.3, 0.3]
    # a rover that is its own mirror image (CoM on the mid-plane, FR steered as the mirror of
    # FL) has zero roll exactly; solving for it would leave a round-off roll that yaws the rover
    symmetric = rover.com_y_m == 0.0 and steer_rad[0] == -steer_rad[1]
    # finite differences with fixed absolute steps (50 um heave, 0.5 mrad pitch and roll): a
    # step relative to the variable, SciPy's diff_step, shrinks to nothing at zero pitch or roll
    # and then meets the staircase of the centroid rule in depth as an infinite slope
    steps = np.array([5e-5, 5e-4, 5e-4])
    if symmetric:
        fun = lambda p: residual((p[0], p[1], 0.0))[::2]  # noqa: E731
        fit = least_squares(fun, [z0, 0.0], jac=_forward_jacobian(fun, steps[:2]), x_scale=[0.005, 0.01],
                            bounds=(lower[:2], upper[:2]), xtol=1e-12, ftol=1e-12)
        pose = (float(fit.x[0]), float(fit.x[1]), 0.0)
    else:
        fit = least_squares(residual, [z0, 0.0, 0.0], jac=_forward_jacobian(residual, steps), x_scale=[0.005, 0.01, 0.01],
                            bounds=(lower, upper), xtol=1e-12, ftol=1e-12)
        pose = tuple(float(v) for v in fit.x)
    forces, _ = loads(pose)
    sink = _wheel_sinkages(rover, wheels, pose, steer_rad)
    return Equilibrium(pose[0], pose[1], pose[2], tuple(map(float, sink)), tuple(map(float, forces)),
                       float(np.abs(fit.fun).max()))


def _forward_jacobian(fun, steps):
    """Jacobian of ``fun`` by forward differences with the absolute ``steps``."""
    def jac(p):
        f0 = np.asarray(fun(p), dtype=float)
        cols = []
        for k, h in enumerate(steps):
            q = np.array(p, dtype=float)
            q[k] += h
            cols.append((np.asarray(fun(q), dtype=float) - f0) / h)
        return np.column_stack(cols)
    return jac


def _wheel_sinkages(rover, wheels, pose, steer_rad):
    """Depth of each wheel's lowest mesh point below the surface [m] at pose (z, pitch, roll)."""
    z, pitch, roll = pose
    tilt = _tilt(pitch, roll)
    steer = _steer_rotations(tuple(steer_rad) + (0.0, 0.0))
    centres_b = rover.wheel_centres_m(steer_rad)
    out = []
    for i in range(4):
        mesh = wheels[i % 2].mesh
        lowest = float((mesh.vertices @ (tilt @ steer[i])[2]).min())
        out.append(-(z + (tilt @ centres_b[i])[2] + lowest))
    return np.array(out)


WHEELS = ("fl", "fr", "rl", "rr")


# the hull points of each mesh a run has used: a sweep's runs share two meshes, and the hull
# took four times 5-15 ms per run (TriMesh compares by identity, its arrays are read-only)
_HULL_POINTS = weakref.WeakKeyDictionary()


def _lowest_points(mesh):
    """The vertices a lowest point can be at: those of the convex hull (the minimum of a linear
    function over the mesh lies on it), a few hundred instead of thousands; computed once per
    mesh and process, read-only."""
    points = _HULL_POINTS.get(mesh)
    if points is None:
        from scipy.spatial import ConvexHull, QhullError

        try:
            points = mesh.vertices[ConvexHull(mesh.vertices).vertices]
        except (QhullError, ValueError):
            points = mesh.vertices
        points = np.ascontiguousarray(points, dtype=float)
        points.setflags(write=False)
        _HULL_POINTS[mesh] = points
    return points


def wheel_states(rover, wheels, steer_rad, wheel_speed_rad_s, equilibrium, trajectory):
    """Per-wheel terramechanics state at every sample of ``trajectory`` (column name -> (n,)
    arrays from the kernel: time, pose, world-frame velocities, yaw rate), from the rover
    geometry; nothing is integrated again. For wheel w in FL, FR, RL, RR (columns ``w_...``):

    * ``w_sinkage_m``: depth of the wheel's lowest mesh point below the surface z = 0 [m], the
      mesh turned by R_z(heading) R_tilt R_z(delta_w) R_y(omega_w t) as the kernel turns it
      (negative: the wheel is clear of the sand);
    * ``w_slip_ratio``: s = 1 - v_x / (omega_w r), v the wheel-centre velocity in the wheel
      frame (x the rolling direction, y the axle), r the outer radius (as ``force --slip``):
      0 rolling without slip, 1 spinning in place, negative when the wheel is dragged faster
      than its rim turns; NaN for a wheel that does not turn (omega_w r = 0);
    * ``w_slip_angle_rad``: atan2(v_y, v_x) of the same velocity [rad] (0 for a wheel at rest);
    * ``w_omega_rad_s``: the wheel's spin rate about its axle [rad/s] (prescribed).

    The wheel-centre velocity is v_c = v + omega_z e_z x r_c (roll and pitch are static), as in
    ``kernels.rover.sand_on_wheels``."""
    t, z, I_v, yaw_rate, cos_h, sin_h = _sampled_motion(trajectory)
    tilt = _tilt(equilibrium.pitch_rad, equilibrium.roll_rad)
    B_R_steer = _steer_rotations(tuple(steer_rad) + (0.0, 0.0))
    B_centres = rover.wheel_centres_m(steer_rad)
    radius = rover.wheel_radius_m
    out = {}
    for i, w in enumerate(WHEELS):
        H_r = tilt @ B_centres[i]  # the centre in the heading frame H (the world turned by the heading)
        I_rx, I_ry = cos_h * H_r[0] - sin_h * H_r[1], sin_h * H_r[0] + cos_h * H_r[1]
        I_vc = I_v + np.stack([-yaw_rate * I_ry, yaw_rate * I_rx, np.zeros_like(t)])
        H_vc = np.stack([cos_h * I_vc[0] + sin_h * I_vc[1], -sin_h * I_vc[0] + cos_h * I_vc[1], I_vc[2]])
        H_R_W = tilt @ B_R_steer[i]  # the wheel frame W in H
        W_vc = H_R_W.T @ H_vc
        omega = float(wheel_speed_rad_s[i])
        rim = omega * radius
        out[f"{w}_sinkage_m"] = -(z + H_r[2] + _lowest_below_centre(_lowest_points(wheels[i % 2].mesh),
                                                                      H_R_W[2], omega * t))
        with np.errstate(divide="ignore", invalid="ignore"):
            out[f"{w}_slip_ratio"] = 1.0 - W_vc[0] / rim if rim != 0.0 else np.full_like(t, np.nan)
        out[f"{w}_slip_angle_rad"] = np.arctan2(W_vc[1], W_vc[0])
        out[f"{w}_omega_rad_s"] = np.full_like(t, omega)
    return out


def _sampled_motion(trajectory):
    """The chassis motion of a trajectory's samples, as :func:`wheel_states` and
    :func:`wheel_states_commanded` read it: time [s], CoM height [m], world velocity (3, n)
    [m/s], yaw rate [rad/s], and the cosine and sine of the heading."""
    t = np.asarray(trajectory["time_s"], dtype=float)
    heading = np.asarray(trajectory["heading_rad"], dtype=float)
    z = np.asarray(trajectory["z_m"], dtype=float)
    I_v = np.stack([np.asarray(trajectory[k], dtype=float) for k in ("vx_m_s", "vy_m_s", "vz_m_s")])
    yaw_rate = np.asarray(trajectory["yaw_rate_rad_s"], dtype=float)
    return t, z, I_v, yaw_rate, np.cos(heading), np.sin(heading)


def wheel_states_commanded(rover, wheels, equilibrium, trajectory):
    """:func:`wheel_states` for a run whose commands change (closed loop, issue 16): the
    steering angles, wheel speeds and spin angles of every sample are the kernel's sampled ones
    (columns ``steer_fl_rad``, ``steer_fr_rad``, ``w_speed_cmd_rad_s``, ``w_spin_rad``) rather
    than one constant command; the same quantities, the same formulas, per sample."""
    t, z, I_v, yaw_rate, cos_h, sin_h = _sampled_motion(trajectory)
    tilt = _tilt(equilibrium.pitch_rad, equilibrium.roll_rad)
    pivots = rover.pivots_m()
    radius = rover.wheel_radius_m
    out = {}
    for i, w in enumerate(WHEELS):
        delta = np.asarray(trajectory[f"steer_{w}_rad"], dtype=float) if i < 2 else np.zeros_like(t)
        side = 1.0 if i % 2 == 0 else -1.0
        d = rover.pivot_offset_m if i < 2 else 0.0
        B_r = np.stack([pivots[i, 0] - np.sin(delta) * side * d, pivots[i, 1] + np.cos(delta) * side * d,
                        np.full_like(t, pivots[i, 2])])
        H_r = tilt @ B_r  # (3, n) the centre in the heading frame H
        I_rx, I_ry = cos_h * H_r[0] - sin_h * H_r[1], sin_h * H_r[0] + cos_h * H_r[1]
        I_vc = I_v + np.stack([-yaw_rate * I_ry, yaw_rate * I_rx, np.zeros_like(t)])
        H_vc = np.stack([cos_h * I_vc[0] + sin_h * I_vc[1], -sin_h * I_vc[0] + cos_h * I_vc[1], I_vc[2]])
        c, s = np.cos(delta), np.sin(delta)
        B_R_W = np.zeros((len(t), 3, 3))
        B_R_W[:, 0, 0], B_R_W[:, 0, 1], B_R_W[:, 1, 0], B_R_W[:, 1, 1], B_R_W[:, 2, 2] = c, -s, s, c, 1.0
        H_R_W = np.einsum("ab,nbc->nac", tilt, B_R_W)  # the wheel frame W in H, per sample
        W_vc = np.einsum("nba,bn->an", H_R_W, H_vc)
        omega = np.asarray(trajectory[f"{w}_speed_cmd_rad_s"], dtype=float)
        spin = np.asarray(trajectory[f"{w}_spin_rad"], dtype=float)
        a_, b_, c_ = H_R_W[:, 2, 0], H_R_W[:, 2, 1], H_R_W[:, 2, 2]
        rows = np.stack([a_ * np.cos(spin) - c_ * np.sin(spin), b_, a_ * np.sin(spin) + c_ * np.cos(spin)])
        lowest = kr.lowest_heights_m(_lowest_points(wheels[i % 2].mesh), np.ascontiguousarray(rows))
        out[f"{w}_sinkage_m"] = -(z + H_r[2] + lowest)
        rim = omega * radius
        with np.errstate(divide="ignore", invalid="ignore"):
            out[f"{w}_slip_ratio"] = np.where(rim != 0.0, 1.0 - W_vc[0] / rim, np.nan)
        out[f"{w}_slip_angle_rad"] = np.arctan2(W_vc[1], W_vc[0])
        out[f"{w}_omega_rad_s"] = omega.copy()
    return out


def _lowest_below_centre(points, H_z_of_W, spin_rad):
    """(n,) lowest height [m] of ``points`` (k, 3) (wheel frame, about the centre) relative to
    the centre, the wheel turned by R_y(spin_rad) (n,) inside a frame whose z row in H is
    ``H_z_of_W`` (3,)."""
    a, b, c = H_z_of_W
    phi = np.asarray(spin_rad, dtype=float)
    # z row of H_R_W R_y(phi)
    rows = np.stack([a * np.cos(phi) - c * np.sin(phi), np.full_like(phi, b), a * np.sin(phi) + c * np.cos(phi)])
    return kr.lowest_heights_m(points, rows)


def equilibrium_from_sinkage(rover, wheels, medium, sinkage_m, model="drfm", steer_rad=(0.0, 0.0),
                             quadrature=DEFAULT_QUADRATURE):
    """The pose that best matches measured per-wheel sinkages FL, FR, RL, RR [m] (SPEC §5:
    "or measured sinkage given"), by least squares over heave, pitch and roll; the loads are
    those the sand then carries (they need not add up to the weight). Each sinkage lies in
    [0, wheel radius), else :class:`sandsteer.validate.OutOfRange` names the wheel (field
    "FL".."RR"), before anything is computed."""
    sinkage_m = np.asarray(sinkage_m, dtype=float)
    if sinkage_m.shape != (4,) or not np.all(np.isfinite(sinkage_m)) or np.any(sinkage_m < 0):
        raise InputError("initial sinkage needs four non-negative numbers FL FR RL RR")
    for name, depth in zip(WHEELS, sinkage_m):
        check_range("initial sinkage", name.upper(), float(depth), 0.0, rover.wheel_radius_m, "m",
                    "the wheel radius", open_ends=(False, True))
    z0 = rover.com_height_above_axles_m + rover.wheel_radius_m - float(sinkage_m.mean())
    fit = least_squares(lambda p: _wheel_sinkages(rover, wheels, p, steer_rad) - sinkage_m, [z0, 0.0, 0.0],
                        x_scale=[0.005, 0.01, 0.01], diff_step=1e-6, xtol=1e-14, ftol=1e-14)
    pose = tuple(float(v) for v in fit.x)
    loads = _static_loads(rover, wheels, medium, model, steer_rad, pose, quadrature)[0]
    sink = _wheel_sinkages(rover, wheels, pose, steer_rad)
    return Equilibrium(pose[0], pose[1], pose[2], tuple(map(float, sink)), tuple(map(float, loads)),
                       float(np.abs(sink - sinkage_m).max()))


def default_duration_s(task, command, wheel_radius_m):
    """T_max: twice the time the arc takes at the FL wheel's rim speed without slip (SPEC §7),
    :meth:`ArcTask.default_t_max_s` of the command's FL speed; refused (``InputError``) when
    that wheel stands still or T_max would exceed MAX_DURATION_S."""
    if command.wheel_rpm[0] == 0.0:
        raise InputError("the front-left wheel speed is zero: give --duration")
    duration = task.default_t_max_s(abs(command.wheel_rpm[0]), wheel_radius_m)
    if not duration <= MAX_DURATION_S:
        raise InputError(f"the default T_max, {duration:.4g} s at {abs(command.wheel_rpm[0]):g} RPM on R = "
                         f"{task.radius_m:g} m, is above {MAX_DURATION_S:g} s: give --duration")
    return duration


def plant_medium(medium, model, scale=1.0, plant=None):
    """The sand the rover drives on when it is not the sand its strategy was chosen on
    (issue 16 part 3, ``--plant-scale``, ``--plant-medium``): ``plant`` (a medium, None: the
    model's ``medium``) with the force model's media scale (zeta for drfm, xi_n for rft3d)
    multiplied by ``scale`` (> 0). Scale 1 without a plant medium returns ``medium`` itself."""
    base = medium if plant is None else plant
    check_number("--plant-scale", scale, "positive")
    if scale == 1.0:
        return base
    return base.with_scale(model, scale * base.scale(model))


#: How often a ``progress`` callback of :func:`simulate` is called while the time loop runs [s].
PROGRESS_EVERY_S = 0.5


@contextlib.contextmanager
def _watching(samples, duration, progress):
    """While the block runs the time loop, call ``progress`` every PROGRESS_EVERY_S with the
    time of the latest trajectory sample. The compiled loop releases the GIL (nogil) and writes
    the samples in order, time first, so a thread can read how far it has got without the
    kernel knowing: the loop stays one call and its numbers stay bit for bit the same."""
    if progress is None:
        yield
        return
    done = threading.Event()

    def watch():
        while not done.wait(PROGRESS_EVERY_S):
            progress(float(samples[:, 0].max()), duration, False)

    watcher = threading.Thread(target=watch, daemon=True, name="sandsteer-progress")
    watcher.start()
    try:
        yield
    finally:
        done.set()
        watcher.join()


def max_samples(duration_s, dt_s, sample_every):
    """The most trajectory samples a run of T_max = ``duration_s`` can have, M_max: the kernel
    takes at most N = ceil(T_max / dt) steps (``kernels.run.step_count``),
    samples steps 0, k, 2k, ... and always the last one, so a run that ends at step n <= N has
    ceil(n / k) + 1 <= ceil(N / k) + 1 samples; a run that lasts to T_max has exactly that many.

    This is the bound pruning divides by. The sector stop ends a run early but bounds nothing
    before it happens: a rover creeping along the arc (distance 0) may reach the sector's end
    only at T_max, so no smaller count is provable while the run goes on."""
    steps = krun.step_count(duration_s, dt_s)
    return -(-steps // sample_every) + 1


#: The arguments of ``kernels.run.run_rover`` but the samples buffer, in its order: the initial
#: ``RoverState``, the mesh pair, the chassis, drive, sand and step records (kernels.rover) and
#: the loop's ``RunRules`` (kernels.run).
KernelInputs = namedtuple("KernelInputs", ("state0", "wheels", "chassis", "drive", "sand", "settings", "rules",
                                           "control"))


def kernel_inputs(rover, medium, command, task, settings, wheels, equilibrium, t_max_s, sample_every, sample_bound):
    """The kernels' records for one run (:class:`KernelInputs`): the rover at rest at the arc's
    start at the static pose ``equilibrium``, driving ``command`` on ``medium`` under
    ``settings`` until t_max_s [s], sampled every ``sample_every`` steps; sample_bound is M_max
    (:func:`max_samples`), the count the pruning bound divides by; the Jacobian's probes take
    the meshes of :func:`probe_wheels` for ``settings.jacobian_mesh``. Every field has one fixed
    type (floats as float, counts as int, arrays float64 and C-ordered), so the compiled loop
    has one specialisation (see :func:`warm_up_loop`)."""
    steer_rad = tuple(math.radians(a) for a in command.steer_deg)
    B_wheel_centre = np.ascontiguousarray(rover.wheel_centres_m(steer_rad), dtype=float)
    x0, y0, heading0 = task.start_pose()
    state0 = kr.RoverState(float(x0), float(y0), float(equilibrium.com_z_m), float(heading0), 0.0, 0.0, 0.0, 0.0,
                           (0.0, 0.0, 0.0, 0.0))
    chassis = kr.Chassis(float(rover.mass_kg), float(rover.yaw_inertia), B_wheel_centre,
                         _steer_rotations(steer_rad + (0.0, 0.0)), _tilt(equilibrium.pitch_rad, equilibrium.roll_rad),
                         float(kr.hold_reach_m(B_wheel_centre)))
    drive = kr.Drive(np.array(command.wheel_rpm) * RPM, rover.motor.kernel_params())
    sand = kr.Sand(0.0, MODELS[settings.model], np.ascontiguousarray(medium.model_params(settings.model), dtype=float),
                   float(medium.dynamic_coefficient()) if settings.dynamic else 0.0)
    probe_pair, probe_apart = probe_wheels(rover, wheels, settings.jacobian_mesh)
    step = kr.StepSettings(float(settings.dt_s), float(settings.contact_filter_s), INTEGRATORS[settings.integrator],
                           int(settings.jacobian_every), float(settings.rest_hold_m_s), bool(probe_apart))
    rules = krun.RunRules(
        float(t_max_s), int(sample_every), bool(settings.stop_at_sector), float(task.radius_m), float(task.sector_rad),
        float(settings.chatter_after_s), float(settings.chatter_fraction * rover.mass_kg * GRAVITY_M_S2),
        float(settings.domain_m),
        # the true M_max, not the buffer's length (which keeps a row to spare)
        float(settings.prune_eps_m**2 * sample_bound * (1.0 + PRUNE_SLACK)))
    probe_rule = probe_quadrature(settings, probe_apart)
    mesh_pair = kr.Wheels(wheels[0].kernel_mesh_args(settings.quadrature),
                          wheels[1].kernel_mesh_args(settings.quadrature),
                          probe_pair[0].kernel_mesh_args(probe_rule),
                          probe_pair[1].kernel_mesh_args(probe_rule))
    control = rover.controller.kernel_params(rover, task.radius_m, steer_rad, settings.dt_s,
                                             settings.controller != "none")
    return KernelInputs(state0, mesh_pair, chassis, drive, sand, step, rules, control)


# Whether this process has run the compiled loop (see warm_up_loop).
_loop_warm = False


def warm_up_loop(inputs):
    """Compile the run loop, or load it from Numba's cache, on a one-step run of ``inputs``
    (:class:`KernelInputs`), the first time a process calls it; returns the seconds that took,
    0.0 on every later call. :func:`simulate` calls it before it starts the clock of
    wall_time_s, so that wall time measures the simulation and compile_time_s the rest. One
    warm-up per process covers every run because :func:`kernel_inputs` gives each argument the
    same type every time (a caller that hands the loop other types compiles on its own call)."""
    global _loop_warm
    if _loop_warm:
        return 0.0
    start = time.perf_counter()
    short = inputs._replace(rules=inputs.rules._replace(t_max_s=inputs.settings.dt_s))
    krun.run_rover(*short, np.zeros((4, krun.N_SAMPLE_COLUMNS)))
    _loop_warm = True
    return time.perf_counter() - start


def simulate(rover, medium, command, task, settings=SimulationSettings(), wheels=None, equilibrium=None,
             allow_out_of_range=False, progress=None):
    """Run one simulation (SPEC §5–§7) and return its :class:`SimulationResult`. ``progress``,
    if given, is called as ``progress(sim_time_s, duration_s, done)`` every
    :data:`PROGRESS_EVERY_S` while the time loop runs, from another thread, and once more with
    ``done`` True when it has ended; it changes nothing in the run."""
    if not isinstance(rover, RoverSpec):
        raise TypeError("rover must be a RoverSpec")
    command.check(rover, allow_out_of_range)
    if settings.controller != "none":
        rover.controller.period_steps(settings.dt_s)  # a period that is no whole number of steps is refused first
    wheels = wheels or prepare_wheels(rover)
    steer_rad = tuple(math.radians(a) for a in command.steer_deg)
    eq = equilibrium or static_equilibrium(rover, wheels, medium, settings.model, steer_rad, settings.quadrature)
    duration = settings.duration_s or default_duration_s(task, command, rover.wheel_radius_m)
    # a pose the solver could not balance (sand too soft for the rover, the solve stopped at its
    # bound) is no starting point: the run reports it instead of starting from garbage
    unbalanced = equilibrium is None and eq.residual > EQUILIBRIUM_TOLERANCE
    dt = settings.dt_s
    sample_every = max(1, int(round(1.0 / (settings.sample_hz * dt))))
    n_samples = int(math.ceil(duration / (dt * sample_every))) + 2
    inputs = kernel_inputs(rover, medium, command, task, settings, wheels, eq, 0.0 if unbalanced else duration,
                           sample_every, max_samples(duration, dt, sample_every))
    samples = np.zeros((n_samples, krun.N_SAMPLE_COLUMNS))
    compile_time = warm_up_loop(inputs)
    start = time.perf_counter()
    with _watching(samples, duration, progress):
        result = krun.run_rover(*inputs, samples)
    wall = time.perf_counter() - start
    if progress is not None:
        progress(float(result.time_s), duration, True)
    n = int(result.samples)
    traj = {name: samples[:n, j].copy() for j, name in enumerate(krun.SAMPLE_COLUMNS)}
    traj["supply_current_A"] = traj["elec_power_W"] / rover.motor.supply_voltage_V
    if settings.controller == "none":
        traj.update(wheel_states(rover, wheels, steer_rad, np.array(command.wheel_rpm) * RPM, eq, traj))
    else:
        traj.update(wheel_states_commanded(rover, wheels, eq, traj))
    status = STATUS_TEXT[int(result.status)]
    steps = int(result.steps)
    # sand-wrench evaluations of the run (four wheels each): one per step and the last pose, and
    # the probes of each refresh of the velocity sensitivity the run used: six, seven on a mesh
    # apart from the run's (its own base for the forward differences), which are also counted
    # apart with that mesh's triangle count (the loop also takes the step it ends on and drops
    # it, kernels.run; when that step is due a refresh, its probes are not counted: the run did
    # not need them)
    evaluations = steps + 1
    probe_evaluations = 0
    if settings.integrator == "linearly-implicit":
        per_refresh = kr.JACOBIAN_PROBES + int(inputs.settings.probe_apart)
        probe_evaluations = per_refresh * -(-steps // settings.jacobian_every)
        evaluations += probe_evaluations
    if unbalanced:
        status = (f"failed: the sand cannot carry the rover at rest (static equilibrium off by "
                  f"{100 * eq.residual:.2g} % of the weight)")
    xy = np.column_stack([traj["x_m"], traj["y_m"]])
    metrics = arc_metrics(task, xy, float(result.energy_mech_J), float(result.energy_elec_J))
    summary = {
        "status": status,
        "radius_m": task.radius_m,
        "steer_deg": list(command.steer_deg),
        "wheel_rpm": list(command.wheel_rpm),
        "eps_rms_m": metrics.eps_rms_m,
        "eps_rms_rel": metrics.eps_rms_rel,
        "distance_m": metrics.distance_m,
        "e_dist_mech_J_per_m": metrics.e_dist_mech_J_per_m,
        "e_dist_elec_J_per_m": metrics.e_dist_elec_J_per_m,
        "energy_mech_J": float(result.energy_mech_J),
        "energy_elec_J": float(result.energy_elec_J),
        # the steering servos' work (in energy_mech_J) and their electrical energy (in energy_elec_J)
        "energy_servo_J": float(result.energy_servo_J),
        "energy_servo_elec_J": float(result.energy_servo_J) / rover.controller.servo_efficiency,
        "controller": settings.controller,
        "completed": bool(metrics.completed),
        "swept_angle_deg": math.degrees(metrics.swept_angle_rad),
        "sim_time_s": float(result.time_s),
        "duration_s": duration,
        "steps": steps,
        "dt_s": dt,
        "initial_sinkage_m": float(np.mean(eq.sinkage_m)),
        "initial_sinkage_per_wheel_m": list(eq.sinkage_m),
        "static_load_per_wheel_N": list(eq.load_N),
        "static_pitch_deg": math.degrees(eq.pitch_rad),
        "static_roll_deg": math.degrees(eq.roll_rad),
        "static_residual": eq.residual,
        "wall_time_s": wall,
        "compile_time_s": compile_time,
        "model": settings.model,
        "medium": medium.name,
        "leading_ramp_deg": medium.leading_ramp_deg,
        "quadrature": settings.quadrature,
        "contact_filter_s": settings.contact_filter_s,
        "rest_hold_m_s": settings.rest_hold_m_s,
        "prune_eps_m": settings.prune_eps_m,
        "integrator": settings.integrator,
        "jacobian_every": settings.jacobian_every,
        "wrench_evaluations": evaluations,
        "jacobian_mesh": settings.jacobian_mesh,
        "jacobian_evaluations": probe_evaluations,
        "jacobian_triangles_per_wheel": (probe_wheels(rover, wheels, settings.jacobian_mesh)[0][0].triangle_count
                                         if settings.integrator == "linearly-implicit" else 0),
        "jacobian_quadrature": (probe_quadrature(settings, inputs.settings.probe_apart)
                                if settings.integrator == "linearly-implicit" else None),
        "sample_hz": 1.0 / (dt * sample_every),
        "triangles_per_wheel": wheels[0].triangle_count,
        # the wheels are evaluated once per step and once more at the end: steps + 1 times
        "evaluated_triangles_per_wheel_step": float(result.evaluated) / (4.0 * (steps + 1)),
    }
    # JSON has no infinity or NaN: a quantity that does not exist (energy per metre of a rover
    # that did not move) is null
    summary = {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in summary.items()}
    return SimulationResult(traj, summary, eq)
