"""Cost of larger time steps: wall time per simulated second of G3 (30 s simulated, the study's
fixed-duration mode, default wheel, one core) for each integration config, as a ratio against
the study's integration (2 ms, semi-implicit Euler, 10 ms contact low-pass, the default before the linearly implicit one) measured in the same run.

    nice python benchmarks/step_cost.py [--rounds 3] [--configs 5:0:li:8:coarse 5:0:li:8 5:10:semi]

Configs as in benchmarks/step_convergence.py (``dt_ms:filter_ms:integrator[:jacobian_every[:mesh]]``;
``--baseline 5:0:li:8:run --configs 5:0:li:8:coarse`` sets the Jacobian's coarse probe mesh,
the default, against probes of the run's own mesh, the default before).
The configs run in alternated rounds, baseline first in each, so that a machine shared with
other work slows them alike; each ratio is the median over rounds of the per-round ratio.
Compile time is outside the wall time (``simulate`` compiles on a one-step run first). Also
printed: sand-wrench evaluations per simulated second (four wheels each, on whichever mesh:
a coarse probe costs about a quarter of one on the run's mesh), the count that does not depend
on the machine.
"""

import argparse
import os
import statistics
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from step_convergence import parse_config, settings_for  # noqa: E402

from sandsteer.rover.simulate import GROUPS, Command, prepare_wheels, simulate  # noqa: E402
from sandsteer.rover.spec import RoverSpec  # noqa: E402
from sandsteer.task import ArcTask  # noqa: E402
from sandsteer.terrain.media import PRESETS  # noqa: E402


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--configs", nargs="+", default=["5:0:li:8:coarse", "5:0:li:8", "5:10:semi"])
    parser.add_argument("--baseline", default="2:10:semi")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--model", default="drfm")
    args = parser.parse_args()
    rover = RoverSpec()
    wheels = prepare_wheels(rover)
    radius, steer, rpm = GROUPS["G3"]
    names = [args.baseline] + args.configs
    per_s = {n: [] for n in names}
    evals = {}
    for _ in range(args.rounds):
        for name in names:
            settings = settings_for(parse_config(name), args.model, 30.0)
            s = simulate(rover, PRESETS["quartz_sand"], Command(steer, rpm), ArcTask(radius), settings,
                         wheels=wheels).summary
            per_s[name].append(s["wall_time_s"] / s["sim_time_s"])
            evals[name] = s["wrench_evaluations"] / s["sim_time_s"]
            print(f"  {name:12s} {s['status'][:12]:12s} {1e3 * per_s[name][-1]:7.1f} ms per simulated s", flush=True)
    base = per_s[args.baseline]
    print(f"G3, 30 s simulated, {wheels[0].triangle_count} triangles per wheel, model {args.model}, "
          f"{args.rounds} alternated rounds")
    print(f"{'config':12s} {'ms wall/s sim':>14s} {'vs baseline':>12s} {'evals/s':>8s} {'evals ratio':>12s}")
    for name in names:
        ratio = statistics.median(a / b for a, b in zip(per_s[name], base))
        print(f"{name:12s} {1e3 * statistics.median(per_s[name]):14.1f} {ratio:11.3f}x {evals[name]:8.0f} "
              f"{evals[name] / evals[args.baseline]:11.3f}x")


if __name__ == "__main__":
    main()
