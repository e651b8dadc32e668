"""Wheel-level convergence of the spiral wheel against a reference mesh, SPEC §3's criteria:
rolling (6 RPM, slip 0.2) at 4, 8, 12 and 20 mm and skidding at 27 deg (v_y = v_x / 2) at 8 mm,
F_x, F_z and the axle moment M_y (and F_y, M_z when skidding) averaged over a lug pitch (within
1 %) and at each of its phases (within 2 %, of the component's pitch-mean magnitude), against the
clipped rule on the default wheel refined K_ref times (``sandsteer wheel --refine``).

    nice python benchmarks/mesh_convergence.py [K ...] [--ref K_REF] [--phases N] [--ramp DEG]
"""

import dataclasses
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from sandsteer.force import PreparedWheel, WheelState, evaluate_wrench  # noqa: E402
from sandsteer.geometry.wheels import SpiralWheel, refined_by_triangles  # noqa: E402
from sandsteer.terrain.media import PRESETS  # noqa: E402

STATES = [(0.004, 0.0), (0.008, 0.0), (0.012, 0.0), (0.020, 0.0), (0.008, 0.5)]


def table(wheel, medium, quadrature, phases):
    """(state, phase, component) array of F_x, F_y, F_z, M_y, M_z."""
    omega = 6.0 * 2.0 * math.pi / 60.0
    pitch = 2.0 * math.pi / 6
    out = np.zeros((len(STATES), phases, 5))
    for i, (sinkage, side) in enumerate(STATES):
        vx = 0.8 * omega * 0.06
        for k in range(phases):
            state = WheelState(pitch * k / phases, 0.06 - sinkage, (vx, side * vx, 0.0), omega)
            w = evaluate_wrench(wheel, state, medium, quadrature=quadrature)
            out[i, k] = (w.force_N[0], w.force_N[1], w.force_N[2], w.moment_Nm[1], w.moment_Nm[2])
    return out


def main(factors, ref_factor, phases, ramp):
    medium = dataclasses.replace(PRESETS["quartz_sand"], leading_ramp_deg=ramp)
    ref_gen = refined_by_triangles(SpiralWheel(), ref_factor)
    ref_wheel = PreparedWheel.from_mesh(ref_gen.mesh())
    ref = table(ref_wheel, medium, "clipped", phases)
    print(f"reference: clipped, {ref_wheel.triangle_count} triangles; theta0 {ramp:g} deg; {phases} phases")
    print(f"{'K':>6} {'triangles':>9} {'rule':>9} " + " ".join(
        f"{f'{s * 1e3:g}mm' + (' skid' if side else ''):>16}" for s, side in STATES) + "   (mean % / worst phase %)")
    for factor in factors:
        wheel = PreparedWheel.from_mesh(refined_by_triangles(SpiralWheel(), factor).mesh())
        for quadrature in ("centroid", "clipped"):
            got = table(wheel, medium, quadrature, phases)
            cells = []
            for i, (_, side) in enumerate(STATES):
                comps = [0, 1, 2, 3, 4] if side else [0, 2, 3]
                mean_ref = ref[i].mean(axis=0)[comps]
                mean_err = np.max(np.abs(got[i].mean(axis=0)[comps] - mean_ref) / np.abs(mean_ref))
                phase_err = np.max(np.abs(got[i][:, comps] - ref[i][:, comps]) / np.abs(mean_ref))
                cells.append(f"{100 * mean_err:6.2f}/{100 * phase_err:6.2f}")
            print(f"{factor:6.3g} {wheel.triangle_count:>9} {quadrature:>9} " + " ".join(f"{c:>16}" for c in cells),
                  flush=True)


if __name__ == "__main__":
    argv = sys.argv[1:]

    def option(name, default):
        return float(argv[argv.index(name) + 1]) if name in argv else default

    skip = {i + 1 for i, a in enumerate(argv) if a.startswith("--")}
    factors = [float(a) for i, a in enumerate(argv) if i not in skip and not a.startswith("--")] or [0.125, 0.25, 1.0]
    main(factors, option("--ref", 8.0), int(option("--phases", 16)), option("--ramp", 6.0))
