"""Wheel-level convergence of the spiral wheel against a reference mesh, SPEC §3's criteria:
rolling (6 RPM, slip 0.2) at 4, 8, 12 and 20 mm and skidding at 27 deg (v_y = v_x / 2) at 8 mm,
F_x, F_z and the axle moment M_y (and F_y, M_z when skidding) averaged over a lug pitch (within
1 %) and at each of its phases (within 2 %, of the component's pitch-mean magnitude), and at 2 mm
the pitch means within 1 % of the 8 mm values; against the clipped rule on the base wheel refined
K_ref times (``sandsteer wheel --refine``). The base wheel is the default spiral wheel or the one
the options give; the meshes checked are it refined K times.

    nice python benchmarks/mesh_convergence.py [K ...] [--ref K_REF] [--phases N] [--ramp DEG]
        [--segment-mm S] [--slices N] [--side-factor F] [--steep-factor F]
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

STATES = [(0.002, 0.0), (0.004, 0.0), (0.008, 0.0), (0.012, 0.0), (0.020, 0.0), (0.008, 0.5)]
#: the state whose pitch means judge the 2 mm ones (SPEC §3)
SHALLOW, JUDGE = 0, 2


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


def errors(got, ref):
    """Per state, (worst pitch-mean error, worst phase error) as fractions, SPEC §3's measures."""
    out = []
    for i, (_, side) in enumerate(STATES):
        comps = [0, 1, 2, 3, 4] if side else [0, 2, 3]
        mean_ref = ref[i].mean(axis=0)[comps]
        scale = np.abs(ref[JUDGE].mean(axis=0)[comps]) if i == SHALLOW else np.abs(mean_ref)
        mean_err = np.max(np.abs(got[i].mean(axis=0)[comps] - mean_ref) / scale)
        phase_err = np.max(np.abs(got[i][:, comps] - ref[i][:, comps]) / scale)
        out.append((mean_err, phase_err))
    return out


def passes(errs):
    """SPEC §3: pitch means within 1 %, each phase within 2 % (at 2 mm the means alone)."""
    return all(m <= 0.01 and (i == SHALLOW or p <= 0.02) for i, (m, p) in enumerate(errs))


def main(factors, ref_factor, phases, ramp, base):
    medium = dataclasses.replace(PRESETS["quartz_sand"], leading_ramp_deg=ramp)
    ref_gen = refined_by_triangles(base, ref_factor)
    ref_wheel = PreparedWheel.from_mesh(ref_gen.mesh(allow_large=True))
    ref = table(ref_wheel, medium, "clipped", phases)
    print(f"base {base}")
    print(f"reference: clipped, K = {ref_factor:g}, {ref_wheel.triangle_count} triangles; theta0 {ramp:g} deg; "
          f"{phases} phases; 2 mm judged against the 8 mm pitch means")
    print(f"{'K':>6} {'triangles':>9} {'rule':>9} " + " ".join(
        f"{f'{s * 1e3:g}mm' + (' skid' if side else ''):>14}" for s, side in STATES) + "  (mean % / worst phase %)")
    for factor in factors:
        wheel = PreparedWheel.from_mesh(refined_by_triangles(base, factor).mesh())
        for quadrature in ("centroid", "clipped"):
            errs = errors(table(wheel, medium, quadrature, phases), ref)
            cells = [f"{100 * m:5.2f}/{100 * p:5.2f}" for m, p in errs]
            ratio = ref_wheel.triangle_count / wheel.triangle_count
            verdict = ("passes" if passes(errs) else "fails") + (f" (reference only {ratio:.1f}x)" if ratio < 8 else "")
            print(f"{factor:6.3g} {wheel.triangle_count:>9} {quadrature:>9} " + " ".join(f"{c:>14}" for c in cells)
                  + "  " + verdict, flush=True)


if __name__ == "__main__":
    argv = sys.argv[1:]

    def option(name, default, kind=float):
        return kind(argv[argv.index(name) + 1]) if name in argv else default

    skip = {i + 1 for i, a in enumerate(argv) if a.startswith("--")}
    factors = [float(a) for i, a in enumerate(argv) if i not in skip and not a.startswith("--")] or [0.125, 0.25, 1.0]
    default = SpiralWheel()
    base = SpiralWheel(segment_mm=option("--segment-mm", default.segment_mm),
                       slices=option("--slices", default.slices, int),
                       side_factor=option("--side-factor", default.side_factor),
                       steep_factor=option("--steep-factor", default.steep_factor))
    main(factors, option("--ref", 8.0), int(option("--phases", 16)), option("--ramp", 6.0), base)
