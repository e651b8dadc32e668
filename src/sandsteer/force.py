"""Force of the sand on one wheel: prepared meshes, wheel states, wrenches (SPEC §4).

This is the typed layer over :mod:`sandsteer.kernels.wrench`. A :class:`PreparedWheel` holds
a mesh's triangles sorted into the angular bins the kernel culls by; a :class:`WheelState`
says where the wheel is and how it moves, in the wheel frame W (x rolling direction, y axle
to the left, z up; SPEC §1); :func:`evaluate_wrench` returns the :class:`Wrench` of the sand
on the wheel about its centre.
"""

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from .errors import InputError
from .geometry.mesh import TriMesh
from .kernels.wrench import QUADRATURE_CENTROID, QUADRATURE_CLIPPED, mesh_rows, new_wrench_buffer, wheel_wrench
from .limits import MAX_SPEED_M_S, MAX_WHEEL_RPM, SLIP_RANGE
from .terrain.media import Medium, model_id
from .terrain.surface import FlatSurface
from .units import rpm_to_rad_s
from .validate import check_number, check_range, is_positive_number

#: Angular sectors and radius bands of the cull (see kernels.wrench). 5.6 degree sectors keep
#: the partly buried edge sectors small; radius bands separate hub from tread.
PSI_BINS = 64
RHO_BAND_EDGES = (0.0, 0.6, 0.8, 0.9)

#: Quadratures of the per-triangle stress (SPEC §4 step 3, "Quadrature"): ``centroid`` counts a
#: triangle whole at its centroid's depth and motion (the reference rule, today's numbers);
#: ``clipped`` cuts each flat triangle at the surface and at n.v = 0 and takes the stress at the
#: depth-weighted centroid of what remains (exact for the depth, no switch inside a triangle).
#: The default is the clipped rule, on which the default spiral wheel meets SPEC §3 (README
#: "Wheels"); the centroid rule was the default before (:data:`QUADRATURE_BEFORE`).
QUADRATURES = {"centroid": QUADRATURE_CENTROID, "clipped": QUADRATURE_CLIPPED}
DEFAULT_QUADRATURE = "clipped"
#: The only quadrature before it was a choice, and the default until issue 12 part 3: what a
#: sweep manifest without a "quadrature" key ran.
QUADRATURE_BEFORE = "centroid"


def quadrature_id(name):
    """The kernel's id of a quadrature name; InputError for an unknown one."""
    try:
        return QUADRATURES[name]
    except (KeyError, TypeError):
        raise InputError(f"unknown quadrature {name!r} (choose from {', '.join(QUADRATURES)})") from None


@dataclass(frozen=True, eq=False)
class PreparedWheel:
    """A mesh laid out for the force kernel: triangles sorted by (angle sector, radius band)
    about the axle and, within a bin, by radius, with each bin's bounds; ``rows_b`` holds the
    centroid rule's data as rows (see ``kernels.wrench.MESH_ROWS``). Build with :meth:`from_mesh`."""

    mesh: TriMesh
    centroids_b: np.ndarray
    normals_b: np.ndarray
    areas: np.ndarray
    vertices_b: np.ndarray
    reach_b: np.ndarray
    order: np.ndarray
    bin_start: np.ndarray
    bin_bounds: np.ndarray
    bin_y: np.ndarray
    n_psi: int
    n_rho: int
    rho_max: float
    y_abs_max: float
    reach_max: float
    clip_bin_bounds: np.ndarray
    clip_bin_y: np.ndarray
    rows_b: np.ndarray

    @classmethod
    def from_mesh(cls, mesh, n_psi=PSI_BINS, rho_band_edges=RHO_BAND_EDGES):
        c = mesh.centroids
        psi = np.arctan2(c[:, 2], c[:, 0])
        rho = np.hypot(c[:, 0], c[:, 2])
        rho_max = float(rho.max())
        i_psi = np.minimum(((psi + math.pi) / (2.0 * math.pi) * n_psi).astype(np.int64), n_psi - 1)
        edges = np.asarray(rho_band_edges) * rho_max
        n_rho = len(edges)
        i_rho = np.searchsorted(edges, rho, side="right") - 1
        key = i_psi * n_rho + i_rho
        # within a bin by radius: the buried triangles of a sector, deepest at the largest radius,
        # then form one short contiguous span (kernels.wrench evaluates spans, not gathers)
        order = np.lexsort((rho, key))
        key = key[order]
        n_bins = n_psi * n_rho
        bin_start = np.searchsorted(key, np.arange(n_bins + 1)).astype(np.int64)
        bounds = np.zeros((n_bins, 8))
        bin_y = np.zeros((n_bins, 2))
        psi_s, rho_s, y_s = psi[order], rho[order], c[order, 1]
        for k in range(n_bins):
            a, b = bin_start[k], bin_start[k + 1]
            if a == b:
                continue
            lo, hi = psi_s[a:b].min(), psi_s[a:b].max()
            bounds[k] = (math.cos(lo), math.sin(lo), math.cos(hi), math.sin(hi), lo, hi,
                         rho_s[a:b].min(), rho_s[a:b].max())
            bin_y[k] = (y_s[a:b].min(), y_s[a:b].max())
        corners = np.ascontiguousarray(mesh.vertices[mesh.faces][order])
        reach = np.ascontiguousarray(np.linalg.norm(corners - c[order][:, None, :], axis=2).max(axis=1))
        # the clipped rule's bounds: the same over every corner of a bin's triangles, their angle
        # taken near their centroid's (a bin across psi = +-pi gets all angles)
        corner_psi = np.arctan2(corners[:, :, 2], corners[:, :, 0])
        corner_psi += 2.0 * math.pi * np.round((psi_s[:, None] - corner_psi) / (2.0 * math.pi))
        corner_rho = np.hypot(corners[:, :, 0], corners[:, :, 2])
        # one row more than there are bins: the bounds of every corner of the wheel (all angles),
        # so that the kernel can tell at once that no corner is buried
        clip_bounds = np.zeros((n_bins + 1, 8))
        clip_bin_y = np.zeros((n_bins + 1, 2))
        clip_bounds[n_bins] = (math.cos(-math.pi - 1.0), math.sin(-math.pi - 1.0), math.cos(math.pi + 1.0),
                               math.sin(math.pi + 1.0), -math.pi - 1.0, math.pi + 1.0, corner_rho.min(), corner_rho.max())
        clip_bin_y[n_bins] = (corners[:, :, 1].min(), corners[:, :, 1].max())
        for k in range(n_bins):
            a, b = bin_start[k], bin_start[k + 1]
            if a == b:
                continue
            lo, hi = corner_psi[a:b].min(), corner_psi[a:b].max()
            if lo < -math.pi or hi > math.pi:
                lo, hi = -math.pi - 1.0, math.pi + 1.0
            clip_bounds[k] = (math.cos(lo), math.sin(lo), math.cos(hi), math.sin(hi), lo, hi,
                              corner_rho[a:b].min(), corner_rho[a:b].max())
            clip_bin_y[k] = (corners[a:b, :, 1].min(), corners[a:b, :, 1].max())
        return cls(
            mesh=mesh,
            centroids_b=np.ascontiguousarray(c[order]),
            normals_b=np.ascontiguousarray(mesh.normals[order]),
            areas=np.ascontiguousarray(mesh.areas[order]),
            vertices_b=corners,
            reach_b=reach,
            order=order,
            bin_start=bin_start,
            bin_bounds=bounds,
            bin_y=bin_y,
            n_psi=int(n_psi),
            n_rho=int(n_rho),
            rho_max=rho_max,
            y_abs_max=float(np.abs(c[:, 1]).max()),
            reach_max=float(reach.max()),
            clip_bin_bounds=clip_bounds,
            clip_bin_y=clip_bin_y,
            rows_b=mesh_rows(c[order], mesh.normals[order], mesh.areas[order], corners),
        )

    def kernel_mesh_args(self, quadrature=DEFAULT_QUADRATURE):
        """The leading arguments of :func:`kernels.wrench.wheel_wrench`, for a quadrature by name:
        the mesh tuple carries it, so that the rover loop passes it on unchanged."""
        qid = quadrature_id(quadrature)
        # the centroid rule's cull is not lowered by the triangles' reach; the clipped rule's bins
        # are bounded over their corners
        clipped = qid == QUADRATURE_CLIPPED
        reach_max = self.reach_max if clipped else 0.0
        return (self.centroids_b, self.normals_b, self.areas, self.vertices_b, self.reach_b, self.bin_start,
                self.clip_bin_bounds if clipped else self.bin_bounds, self.clip_bin_y if clipped else self.bin_y,
                self.n_psi, self.n_rho, self.rho_max, self.y_abs_max, reach_max, qid,
                self.rows_b)

    @property
    def triangle_count(self):
        return self.mesh.triangle_count

    @property
    def outer_radius_m(self):
        return self.mesh.outer_radius_m


def spin_rotation(spin_rad):
    """R_y(phi): wheel body -> wheel frame W for spin angle phi about +y (SPEC §1)."""
    c, s = math.cos(spin_rad), math.sin(spin_rad)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


#: Largest spin rate [rad/s] of a wheel state: MAX_WHEEL_RPM as :meth:`WheelState.rolling`
#: converts it, so that a state at exactly that many RPM is accepted.
MAX_SPIN_RATE_RAD_S = rpm_to_rad_s(MAX_WHEEL_RPM)


@dataclass(frozen=True)
class WheelState:
    """Pose and motion of one wheel in its frame W, SI units.

    spin_rad the spin angle phi; centre_z_m the height of the wheel centre above the
    undisturbed surface (negative values are allowed only as deep as the surface model
    lets); velocity_m_s (3,) the centre's velocity in W; spin_rate_rad_s phi-dot (positive
    rolls forward).

    The constructor refuses a state whose force would not be finite or mean anything
    (:mod:`sandsteer.limits`): a spin rate beyond +-MAX_WHEEL_RPM, a centre-velocity component
    beyond +-MAX_SPEED_M_S, a value that is not a finite number; :meth:`from_sinkage` and
    :meth:`rolling` also refuse a sinkage beyond the mesh and a slip outside SLIP_RANGE. A value
    out of range raises :class:`sandsteer.validate.OutOfRange` naming the field (``sinkage_m``,
    ``slip``, ``rpm``, ``spin_rate_rad_s``, ``velocity_m_s x``/``y``/``z``).
    """

    spin_rad: float = 0.0
    centre_z_m: float = 0.0
    velocity_m_s: tuple = (0.0, 0.0, 0.0)
    spin_rate_rad_s: float = 0.0

    def __post_init__(self):
        where = "wheel state"
        object.__setattr__(self, "spin_rad", check_number(f"{where}: spin_rad", self.spin_rad))
        object.__setattr__(self, "centre_z_m", check_number(f"{where}: centre_z_m", self.centre_z_m))
        object.__setattr__(self, "spin_rate_rad_s", check_range(
            where, "spin_rate_rad_s", self.spin_rate_rad_s, -MAX_SPIN_RATE_RAD_S, MAX_SPIN_RATE_RAD_S, "rad/s"))
        try:
            velocity = tuple(self.velocity_m_s)
        except TypeError:
            velocity = ()
        if len(velocity) != 3:
            raise InputError(f"{where}: velocity_m_s needs three components (x, y, z), got {self.velocity_m_s!r}")
        object.__setattr__(self, "velocity_m_s", tuple(
            check_range(where, f"velocity_m_s {axis}", v, -MAX_SPEED_M_S, MAX_SPEED_M_S, "m/s")
            for axis, v in zip("xyz", velocity)))

    @classmethod
    def from_sinkage(cls, wheel, sinkage_m, spin_rad=0.0, spin_rate_rad_s=0.0, velocity_m_s=(0.0, 0.0, 0.0),
                     surface=None):
        """The state whose lowest mesh point lies ``sinkage_m`` below the surface: from 0 to the
        mesh's largest extent (a body buried deeper than it is large asks no wheel question;
        ``force --sinkage-mm 1e308`` gave an infinite force)."""
        check_range("wheel state", "sinkage_m", sinkage_m, 0.0, float(wheel.mesh.extents_m.max()), "m",
                    "the mesh's largest extent")
        surface = surface or FlatSurface()
        lowest = float((wheel.mesh.vertices @ spin_rotation(spin_rad)[2]).min())
        return cls(spin_rad, surface.height_m - sinkage_m - lowest, velocity_m_s, spin_rate_rad_s)

    @classmethod
    def rolling(cls, wheel, sinkage_m, rpm, slip, spin_rad=0.0, surface=None):
        """Rolling straight ahead at ``rpm`` (within +-MAX_WHEEL_RPM) with longitudinal slip
        s = 1 - v_x / (omega R) in SLIP_RANGE, R the outer radius."""
        # the speed in the unit given: a far-out value would overflow into rad/s (1e308 RPM is inf)
        check_range("wheel state", "rpm", rpm, -MAX_WHEEL_RPM, MAX_WHEEL_RPM, "RPM")
        check_range("wheel state", "slip", slip, *SLIP_RANGE)
        omega = rpm_to_rad_s(rpm)
        v_x = (1.0 - slip) * omega * wheel.outer_radius_m
        return cls.from_sinkage(wheel, sinkage_m, spin_rad, omega, (v_x, 0.0, 0.0), surface)


@dataclass(frozen=True)
class Wrench:
    """Force [N] and moment about the wheel centre [N m] of the sand on a wheel, in frame W;
    the drive torque [N m] the motor must supply, -moment_y (SPEC §4 step 5)."""

    force_N: tuple
    moment_Nm: tuple
    buried_triangles: int
    triangles: int

    @property
    def drive_torque_Nm(self):
        return -self.moment_Nm[1]


def evaluate_wrench(wheel, state, medium, model="drfm", dynamic=True, surface=None, cull=True,
                    quadrature=DEFAULT_QUADRATURE):
    """The wrench of the sand on ``wheel`` in ``state`` (SPEC §4).

    wheel a :class:`PreparedWheel`; medium a :class:`Medium`; model 'drfm' or 'rft3d';
    dynamic switches the dynamic term of §4.3; cull=False scans every triangle (same sum);
    quadrature one of :data:`QUADRATURES`.
    """
    if not isinstance(medium, Medium):
        raise TypeError("medium must be a Medium")
    kernel_model = model_id(model)
    surface = surface or FlatSurface()
    params = medium.model_params(model)
    dyn = medium.dynamic_coefficient() if dynamic else 0.0
    rot = spin_rotation(state.spin_rad)
    centre = np.array([0.0, 0.0, state.centre_z_m])
    velocity = np.array(state.velocity_m_s, dtype=float)
    omega = np.array([0.0, state.spin_rate_rad_s, 0.0])
    out = new_wrench_buffer()
    buried = wheel_wrench(*wheel.kernel_mesh_args(quadrature), rot, centre, velocity, omega, surface.height_m, kernel_model,
                          params, dyn, out, cull)
    return Wrench(tuple(out[:3].tolist()), tuple(out[3:6].tolist()), int(buried), wheel.triangle_count)


def lug_period_average(wheel, state_at, medium, model="drfm", dynamic=True, period_rad=2.0 * math.pi, phases=8,
                       quadrature=DEFAULT_QUADRATURE):
    """Force and moment averaged over ``phases`` spin angles evenly spread over one period
    (one lug pitch for a lugged wheel, SPEC §3). ``state_at(spin_rad)`` gives the state."""
    force = np.zeros(3)
    moment = np.zeros(3)
    for i in range(phases):
        w = evaluate_wrench(wheel, state_at(period_rad * i / phases), medium, model, dynamic,
                            quadrature=quadrature)
        force += w.force_N
        moment += w.moment_Nm
    return force / phases, moment / phases


def static_sinkage(wheel, load_N, medium, model="drfm", rpm=0.0, slip=0.2, spin_rad=0.0, dynamic=True,
                   quadrature=DEFAULT_QUADRATURE):
    """Depth of the wheel's lowest point [m] at which the sand carries a vertical load [N].

    Not spinning (rpm = 0) the wheel presses straight down (SPEC §4's rest rule); with rpm it
    rolls at that slip. Solved by Brent's method on F_z(sinkage) = load over (0, R].
    """
    if not is_positive_number(load_N):
        raise InputError(f"load must be a positive number of newtons, got {load_N!r}")

    def excess(sinkage_m):
        state = WheelState.rolling(wheel, sinkage_m, rpm, slip, spin_rad)
        return evaluate_wrench(wheel, state, medium, model, dynamic, quadrature=quadrature).force_N[2] - load_N

    deepest = wheel.outer_radius_m
    if excess(deepest) < 0:
        raise InputError(
            f"load {load_N:g} N sinks the wheel deeper than its radius ({deepest * 1e3:.1f} mm) in {medium.name}"
        )
    return brentq(excess, 0.0, deepest, xtol=1e-9, rtol=1e-12)
