"""Continuity of the wheel wrench (issue 12, SPEC §4 step 3), two measures:

1. in the direction of motion, against the leading ramp's theta_0: the change of each
   component of F (of M) between slip angle 0 and +-0.01 deg, relative to |F| (to |M|), for
   the default smooth and spiral wheels, locked (10 mm/s, no spin) and rolling (6 RPM, slip
   0.2), at 8, 14 and 20 mm, at spin 0 (``sandsteer force``'s default) and over four spin phases
   of a pitch; split into its even part (W(+a) + W(-a))/2 - W(0), the jump a switch makes, and
   its odd part (W(+a) - W(-a))/2, the wheel's smooth lateral response, which is linear in the
   slip angle whatever theta_0;
2. in time: the largest change of F_z over one 2 ms step of the spiral wheel rolling at 6 RPM
   (slip 0.2) at 8 and 20 mm, over a lug pitch, for both quadratures.

    python benchmarks/force_continuity.py [THETA0_DEG ...] [--quadrature clipped]
"""

import dataclasses
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from sandsteer.force import PreparedWheel, WheelState, evaluate_wrench  # noqa: E402
from sandsteer.geometry.wheels import SmoothWheel, SpiralWheel  # noqa: E402
from sandsteer.terrain.media import PRESETS  # noqa: E402

SLIP_ANGLE_DEG = 0.01
SINKAGES_MM = (8.0, 14.0, 20.0)
PHASES = 4
RPM = 6.0
STEP_S = 0.002


def motion(wheel, rolling):
    """(spin rate [rad/s], forward speed [m/s]) of the locked or rolling wheel."""
    if rolling:
        omega = RPM * 2.0 * math.pi / 60.0
        return omega, 0.8 * omega * wheel.outer_radius_m
    return 0.0, 0.010


def slip_angle_change(wheel, medium, sinkage_m, rolling, spin_rad, quadrature="centroid"):
    """Relative changes (even F, even M, odd F, odd M, total F, total M) of the wrench between
    slip angle 0 and +-0.01 deg at one state: the largest component over |F| or |M|."""
    omega, vx = motion(wheel, rolling)
    w = []
    for sign in (0.0, 1.0, -1.0):
        vy = sign * vx * math.tan(math.radians(SLIP_ANGLE_DEG))
        state = WheelState.from_sinkage(wheel, sinkage_m, spin_rad, omega, (vx, vy, 0.0))
        r = evaluate_wrench(wheel, state, medium, quadrature=quadrature)
        w.append(np.r_[r.force_N, r.moment_Nm])
    base, plus, minus = w
    norms = np.linalg.norm(base[:3]), np.linalg.norm(base[3:])

    def rel(d):
        return np.abs(d[:3]).max() / norms[0], np.abs(d[3:]).max() / norms[1]

    total = np.maximum(rel(plus - base), rel(minus - base))
    return np.r_[rel((plus + minus) / 2 - base), rel((plus - minus) / 2), total]


def slip_angle_table(thetas, quadrature="centroid"):
    wheels = {"smooth": (SmoothWheel(), 2.0 * math.pi / 64), "spiral": (SpiralWheel(), 2.0 * math.pi / 6)}
    prepared = {name: (PreparedWheel.from_mesh(g.mesh()), pitch) for name, (g, pitch) in wheels.items()}
    print(f"1. {quadrature} rule: largest change of a component between slip angle 0 and +-{SLIP_ANGLE_DEG} deg, "
          f"% of |F| / % of |M|, worst of {', '.join(f'{s:g}' for s in SINKAGES_MM)} mm")
    print(f"{'theta0':>6} {'wheel':>15} {'total, spin 0':>16} {'jump, spin 0':>16} {'lateral, spin 0':>16} "
          f"{'total, 4 phases':>16} {'jump, 4 phases':>16}")
    for theta in thetas:
        medium = dataclasses.replace(PRESETS["quartz_sand"], leading_ramp_deg=theta)
        for name, (wheel, pitch) in prepared.items():
            for rolling in (False, True):
                spin0 = np.max([slip_angle_change(wheel, medium, s * 1e-3, rolling, 0.0, quadrature)
                                for s in SINKAGES_MM], axis=0)
                phases = np.max([slip_angle_change(wheel, medium, s * 1e-3, rolling, pitch * k / PHASES, quadrature)
                                 for s in SINKAGES_MM for k in range(PHASES)], axis=0)
                cells = [spin0[4:6], spin0[0:2], spin0[2:4], phases[4:6], phases[0:2]]
                label = f"{name} {'rolling' if rolling else 'locked'}"
                print(f"{theta:6.3g} {label:>15} " + " ".join(f"{100 * c[0]:7.3f}/{100 * c[1]:7.3f}" for c in cells),
                      flush=True)


def step_change(wheel, medium, sinkage_m, quadrature):
    """Largest |F_z(phi + omega dt) - F_z(phi)| / F_z over a lug pitch of spin, the centre held
    at the tip radius minus the sinkage."""
    omega = RPM * 2.0 * math.pi / 60.0
    steps = int(math.ceil(2.0 * math.pi / 6 / (omega * STEP_S))) + 1
    fz = []
    for k in range(steps):
        state = WheelState.rolling(wheel, 0.0, RPM, 0.2, k * omega * STEP_S)
        state = dataclasses.replace(state, centre_z_m=wheel.outer_radius_m - sinkage_m)
        fz.append(evaluate_wrench(wheel, state, medium, quadrature=quadrature).force_N[2])
    fz = np.array(fz)
    return np.max(np.abs(np.diff(fz)) / np.abs(fz[:-1]))


def step_table(theta):
    medium = dataclasses.replace(PRESETS["quartz_sand"], leading_ramp_deg=theta)
    wheel = PreparedWheel.from_mesh(SpiralWheel().mesh())
    print(f"2. spiral wheel at {RPM:g} RPM, slip 0.2, theta0 {theta:g} deg: largest F_z change over one "
          f"{STEP_S * 1e3:g} ms step, % of F_z")
    for quadrature in ("centroid", "clipped"):
        print(f"{quadrature:>9} " + " ".join(f"{s:g} mm {100 * step_change(wheel, medium, s * 1e-3, quadrature):6.3f}"
                                             for s in (8.0, 20.0)), flush=True)


if __name__ == "__main__":
    argv = sys.argv[1:]
    quad = argv[argv.index("--quadrature") + 1] if "--quadrature" in argv else "centroid"
    thetas = [float(a) for a in argv if a.replace(".", "", 1).isdigit()] or [0.0, 2.0, 4.0, 5.0, 6.0, 8.0]
    slip_angle_table(thetas, quad)
    step_table(thetas[-1])
