"""The leading ramp at the rover level (SPEC §4 step 3, §3): G3 and G6 on the default spiral
wheel and on the same wheel refined (2x finer in both directions, about 4x the triangles), at
several theta_0. Prints eps_RMS and both E_dist and their change on the finer mesh.

    nice python benchmarks/ramp_rover.py [THETA0_DEG ...] [--clipped] [--groups G6 ...]
"""

import dataclasses
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from sandsteer.geometry.wheels import SpiralWheel  # noqa: E402
from sandsteer.rover.simulate import GROUPS, Command, SimulationSettings, prepare_wheels, simulate  # noqa: E402
from sandsteer.rover.spec import RoverSpec  # noqa: E402
from sandsteer.task import ArcTask  # noqa: E402
from sandsteer.terrain.media import PRESETS  # noqa: E402

KEYS = ("eps_rms_m", "e_dist_elec_J_per_m", "e_dist_mech_J_per_m")


def main(thetas, groups=("G3", "G6"), quadrature=None):
    rovers = {"default": RoverSpec(), "refined": dataclasses.replace(RoverSpec(), wheel=SpiralWheel().refined())}
    wheels = {name: prepare_wheels(rover) for name, rover in rovers.items()}
    settings = SimulationSettings() if quadrature is None else SimulationSettings(quadrature=quadrature)
    print(f"{'theta0':>6} {'group':>5} {'mesh':>8} {'eps_RMS mm':>10} {'E_elec J/m':>10} {'E_mech J/m':>10}  "
          f"change on the finer mesh (eps, elec, mech) %")
    for theta in thetas:
        medium = dataclasses.replace(PRESETS["quartz_sand"], leading_ramp_deg=theta)
        for group in groups:
            radius, steer, rpm = GROUPS[group]
            out = {}
            for name, rover in rovers.items():
                s = simulate(rover, medium, Command(steer, rpm), ArcTask(radius), settings,
                             wheels=wheels[name]).summary
                out[name] = [s[k] for k in KEYS]
                line = (f"{theta:6.3g} {group:>5} {name:>8} {1e3 * s['eps_rms_m']:10.3f} "
                        f"{s['e_dist_elec_J_per_m']:10.3f} {s['e_dist_mech_J_per_m']:10.4f}")
                if name == "refined":
                    line += "  " + " ".join(f"{100 * (b / a - 1):+.2f}" for a, b in zip(out["default"], out[name]))
                print(line, flush=True)


if __name__ == "__main__":
    argv = sys.argv[1:]
    groups = ("G3", "G6")
    if "--groups" in argv:
        at = argv.index("--groups")
        groups = tuple(argv[at + 1:])
        argv = argv[:at]
    thetas = [float(a) for a in argv if not a.startswith("--")] or [0.0, 6.0]
    main(thetas, groups, "clipped" if "--clipped" in argv else None)
