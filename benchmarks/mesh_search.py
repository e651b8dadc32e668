"""Search the spiral wheel's resolution family for the leanest mesh that meets SPEC §3's
wheel-level criteria with a given quadrature (default clipped): each candidate against one fixed
reference mesh (default the 23,240-triangle wheel of before issue 12 part 3 refined 9x: 0.417 mm
segments, 60 slices, 199,432 triangles), with the criteria and
measures of ``mesh_convergence.py`` (pitch means within 1 %, each of N phases within 2 %, at 4,
8, 12, 20 mm rolling and 8 mm skidding; at 2 mm the means within 1 % of the 8 mm values). For
each candidate it prints the triangles and what they cost at 8 and 20 mm rolling: buried
(centroid below the surface) and evaluated by the clipped rule (with a buried, leading part),
means over the phases.

    nice python benchmarks/mesh_search.py SEG,SLICES,SIDE,STEEP [...] [--ref SEG,SLICES,SIDE,STEEP]
        [--phases N] [--quadrature clipped|centroid]

A candidate is segment_mm, slices, side_factor, steep_factor (see ``SpiralWheel``).
"""

import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from mesh_convergence import STATES, errors, passes, table  # noqa: E402

from sandsteer.force import PreparedWheel, WheelState, evaluate_wrench  # noqa: E402
from sandsteer.geometry.wheels import SpiralWheel  # noqa: E402
from sandsteer.terrain.media import PRESETS  # noqa: E402

#: the reference of the search: the 23,240-triangle wheel (1.25 mm, 20 slices) with 3x the
#: slices and a third of the segment
REFERENCE = "0.41667,60,3,0.5"


def wheel_of(spec):
    seg, slices, side, steep = spec.split(",")
    return SpiralWheel(segment_mm=float(seg), slices=int(slices), side_factor=float(side), steep_factor=float(steep))


def cost(wheel, medium, phases, sinkage_m):
    """(buried, evaluated) triangles rolling at ``sinkage_m`` (6 RPM, slip 0.2), phase means."""
    omega = 6.0 * 2.0 * math.pi / 60.0
    pitch = 2.0 * math.pi / 6
    counts = np.zeros(2)
    for k in range(phases):
        state = WheelState(pitch * k / phases, 0.06 - sinkage_m, (0.8 * omega * 0.06, 0.0, 0.0), omega)
        counts += [evaluate_wrench(wheel, state, medium, quadrature=q).buried_triangles for q in ("centroid", "clipped")]
    return counts / phases


COMPONENTS = ("F_x", "F_y", "F_z", "M_y", "M_z")


def worst(got, ref):
    """The state and component of the largest single-phase error (2 mm left out), as text."""
    best = (0.0, "")
    for i, (sinkage, side) in enumerate(STATES[1:], start=1):
        comps = [0, 1, 2, 3, 4] if side else [0, 2, 3]
        scale = np.abs(ref[i].mean(axis=0)[comps])
        err = np.max(np.abs(got[i][:, comps] - ref[i][:, comps]) / scale, axis=0)
        j = int(np.argmax(err))
        if err[j] > best[0]:
            best = (err[j], f"{COMPONENTS[comps[j]]} at {sinkage * 1e3:g} mm{' skid' if side else ''}")
    return best[1]


def main(specs, ref_spec, phases, quadrature):
    medium = PRESETS["quartz_sand"]
    ref_gen = wheel_of(ref_spec)
    ref_wheel = PreparedWheel.from_mesh(ref_gen.mesh(allow_large=True))
    ref = table(ref_wheel, medium, "clipped", phases)
    print(f"reference {ref_gen}: clipped, {ref_wheel.triangle_count} triangles; theta0 "
          f"{medium.leading_ramp_deg:g} deg; {phases} phases; candidates {quadrature}")
    print(f"{'candidate':>22} {'tris':>6} {'bur8':>5} {'ev8':>5} {'bur20':>5} {'ev20':>5} " + " ".join(
        f"{f'{s * 1e3:g}mm' + ('sk' if side else ''):>11}" for s, side in STATES) + "  (mean % / worst phase %)")
    for spec in specs:
        gen = wheel_of(spec)
        wheel = PreparedWheel.from_mesh(gen.mesh())
        got = table(wheel, medium, quadrature, phases)
        errs = errors(got, ref)
        (b8, e8), (b20, e20) = cost(wheel, medium, phases, 0.008), cost(wheel, medium, phases, 0.020)
        ratio = ref_wheel.triangle_count / wheel.triangle_count
        verdict = ("passes" if passes(errs) else "fails") + (f" (reference only {ratio:.1f}x)" if ratio < 8 else "")
        cells = [f"{100 * m:4.2f}/{100 * p:4.2f}" for m, p in errs]
        print(f"{spec:>22} {wheel.triangle_count:6d} {b8:5.0f} {e8:5.0f} {b20:5.0f} {e20:5.0f} "
              + " ".join(f"{c:>11}" for c in cells) + "  " + verdict + "; worst " + worst(got, ref), flush=True)


if __name__ == "__main__":
    argv = sys.argv[1:]

    def option(name, default, kind=str):
        return kind(argv[argv.index(name) + 1]) if name in argv else default

    skip = {i + 1 for i, a in enumerate(argv) if a.startswith("--")}
    default = SpiralWheel()
    specs = [a for i, a in enumerate(argv) if i not in skip and not a.startswith("--")] or [
        f"{default.segment_mm:g},{default.slices},{default.side_factor:g},{default.steep_factor:g}"]
    main(specs, option("--ref", REFERENCE), int(option("--phases", 16)), option("--quadrature", "clipped"))
