"""Rover-level mesh convergence (SPEC §3): G3 and G6 on one spiral wheel and on the same wheel
refined K times in triangles (``sandsteer wheel --refine K``, every resolution parameter scaled
together), eps_RMS and both E_dist, and their change against the finest mesh run. SPEC §3 asks
the default to agree with a mesh of at least 8x its triangles within 1 % in eps_RMS and 0.3 % in
both E_dist; issue 12 asks G6's eps_RMS to move by no more than 1 % under any finer mesh.

    nice python benchmarks/mesh_rover.py [K ...] [--segment-mm S] [--slices N] [--side-factor F] [--steep-factor F]
        [--quadrature centroid|clipped] [--groups G3 G6] [--duration-s T]
"""

import dataclasses
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from sandsteer.geometry.wheels import SpiralWheel, refined_by_triangles  # noqa: E402
from sandsteer.rover.simulate import GROUPS, Command, SimulationSettings, prepare_wheels, simulate  # noqa: E402
from sandsteer.rover.spec import RoverSpec  # noqa: E402
from sandsteer.task import ArcTask  # noqa: E402
from sandsteer.terrain.media import PRESETS  # noqa: E402

KEYS = ("eps_rms_m", "e_dist_elec_J_per_m", "e_dist_mech_J_per_m")


def main(factors, wheel, quadrature, groups, duration_s):
    medium = PRESETS["quartz_sand"]
    settings = SimulationSettings(quadrature=quadrature, duration_s=duration_s)
    print(f"wheel {wheel}; quadrature {quadrature}; theta0 {medium.leading_ramp_deg:g} deg; duration "
          f"{duration_s if duration_s else 'default'}")
    print(f"{'group':>5} {'K':>5} {'triangles':>9} {'evaluated':>9} {'eps_RMS mm':>10} {'E_elec J/m':>10} "
          f"{'E_mech J/m':>10} {'wall s':>7}")
    rows = {}
    for group in groups:
        radius, steer, rpm = GROUPS[group]
        for factor in factors:
            gen = wheel if factor == 1 else refined_by_triangles(wheel, factor)
            rover = dataclasses.replace(RoverSpec(), wheel=gen)
            start = time.perf_counter()
            s = simulate(rover, medium, Command(steer, rpm), ArcTask(radius), settings,
                         wheels=prepare_wheels(rover)).summary
            wall = time.perf_counter() - start
            rows[group, factor] = [s[k] for k in KEYS]
            print(f"{group:>5} {factor:5g} {gen.triangle_count():9d} {s['evaluated_triangles_per_wheel_step']:9.0f} "
                  f"{1e3 * s['eps_rms_m']:10.4f} {s['e_dist_elec_J_per_m']:10.4f} {s['e_dist_mech_J_per_m']:10.5f} "
                  f"{wall:7.1f}", flush=True)
        finest = max(factors)
        for factor in factors:
            if factor != finest:
                change = [100 * (a / b - 1) for a, b in zip(rows[group, factor], rows[group, finest])]
                print(f"{group:>5} K={factor:g} against K={finest:g}: eps {change[0]:+.2f} %, E_elec "
                      f"{change[1]:+.3f} %, E_mech {change[2]:+.3f} %", flush=True)


if __name__ == "__main__":
    argv = sys.argv[1:]

    def option(name, default, kind=float):
        return kind(argv[argv.index(name) + 1]) if name in argv else default

    groups = ("G3", "G6")
    if "--groups" in argv:
        at = argv.index("--groups")
        groups = tuple(a for a in argv[at + 1:] if a.startswith("G"))
    skip = {i + 1 for i, a in enumerate(argv) if a.startswith("--")}
    factors = [float(a) for i, a in enumerate(argv)
               if i not in skip and not a.startswith("-") and not a.startswith("G")] or [1.0, 8.0]
    base = SpiralWheel()
    wheel = SpiralWheel(segment_mm=option("--segment-mm", base.segment_mm), slices=option("--slices", base.slices, int),
                        side_factor=option("--side-factor", base.side_factor),
                        steep_factor=option("--steep-factor", base.steep_factor))
    main(factors, wheel, option("--quadrature", "clipped", str), groups, option("--duration-s", None))
