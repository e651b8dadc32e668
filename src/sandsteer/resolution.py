"""Mesh-resolution check (SPEC §3): does the wheel force change by at most 1 % when the mesh
has four times as many triangles?

The comparison holds the wheel centre at the same height for both meshes (the outer radius
minus the sinkage), so that it measures the force and not where each mesh happens to put its
lowest vertex, and averages over spin phases spread evenly over one lug pitch (single lug
phases differ far more than the mean, SPEC §3).
"""

import math
from dataclasses import dataclass

import numpy as np

from .force import PreparedWheel, WheelState, lug_period_average
from .units import rpm_to_rad_s

#: SPEC §3: the default operating point, and the tolerance.
DEFAULT_SINKAGE_M = 0.008
DEFAULT_RPM = 6.0
DEFAULT_SLIP = 0.2
TOLERANCE = 0.01
PHASES = 32


@dataclass(frozen=True)
class ResolutionCheck:
    """Relative change of the lug-period-averaged F_z and axle moment M_y at one sinkage (and
    of the side force F_y and yaw moment M_z when the wheel skids sideways)."""

    sinkage_m: float
    triangles: int
    refined_triangles: int
    force_z_N: float
    moment_y_Nm: float
    change_force_z: float
    change_moment_y: float
    change_force_y: float = 0.0
    change_moment_z: float = 0.0

    @property
    def converged(self):
        return abs(self.change_force_z) <= TOLERANCE and abs(self.change_moment_y) <= TOLERANCE


def lug_pitch_rad(generator, mesh):
    """One period of the wheel's geometry in spin angle [rad]."""
    for name in ("lugs", "grousers"):
        if hasattr(generator, name):
            return 2.0 * math.pi / getattr(generator, name)
    # a smooth wheel repeats with its profile segments
    return 2.0 * math.pi / max(1, int(round(2.0 * math.pi * mesh.outer_radius_m / (generator.segment_mm * 1e-3))))


def _averaged(generator, sinkage_m, medium, model, rpm, slip, phases, side_ratio=0.0, allow_large_mesh=False):
    mesh = generator.mesh(allow_large_mesh)
    wheel = PreparedWheel.from_mesh(mesh)
    omega = rpm_to_rad_s(rpm)
    radius = mesh.outer_radius_m
    forward = (1.0 - slip) * omega * radius
    velocity = (forward, side_ratio * forward, 0.0)

    def state_at(spin_rad):
        return WheelState(spin_rad, radius - sinkage_m, velocity, omega)

    pitch = lug_pitch_rad(generator, mesh)
    force, moment = lug_period_average(wheel, state_at, medium, model, True, pitch, phases)
    return force, moment, wheel.triangle_count


def _change(coarse, fine):
    return float(fine / coarse - 1.0) if coarse else float(np.inf)


def check_resolution(generator, medium, model="drfm", sinkages_m=(DEFAULT_SINKAGE_M,), rpm=DEFAULT_RPM,
                     slip=DEFAULT_SLIP, phases=PHASES, side_ratio=0.0, allow_large_mesh=False):
    """Compare ``generator``'s mesh with ``generator.refined()`` (4x the triangles).
    ``side_ratio`` v_y / v_x makes the wheel skid sideways, so that its flat side faces lead.
    Either mesh above MAX_TRIANGLES is refused before it is built unless ``allow_large_mesh``."""
    checks = []
    fine = generator.refined()
    for sinkage_m in sinkages_m:
        f0, m0, n0 = _averaged(generator, sinkage_m, medium, model, rpm, slip, phases, side_ratio, allow_large_mesh)
        f1, m1, n1 = _averaged(fine, sinkage_m, medium, model, rpm, slip, phases, side_ratio, allow_large_mesh)
        checks.append(ResolutionCheck(
            sinkage_m=float(sinkage_m), triangles=n0, refined_triangles=n1,
            force_z_N=float(f0[2]), moment_y_Nm=float(m0[1]),
            change_force_z=_change(f0[2], f1[2]), change_moment_y=_change(m0[1], m1[1]),
            change_force_y=_change(f0[1], f1[1]) if side_ratio else 0.0,
            change_moment_z=_change(m0[2], m1[2]) if side_ratio else 0.0,
        ))
    return checks
