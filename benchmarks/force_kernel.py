"""Speed of the wheel-force kernel, this checkout against a baseline checkout, side by side.

    python benchmarks/force_kernel.py                            # this checkout alone
    python benchmarks/force_kernel.py --baseline /path/to/main   # and a checkout of main beside it

For each code, quadrature (SPEC §4 step 3) and sinkage: the mesh's triangles, those whose
stress was evaluated per call (centroid rule: the buried ones; clipped: those with a buried,
leading part), us per call and ns per evaluated triangle; and the fixed cost of a call, the wheel
held 1 mm above the sand (nothing buried; for the clipped rule, since issue 12 part 4, the one test
that no corner of the wheel reaches the sand). The kernel is called from compiled code, as the
rover loop calls it, so Python's call overhead (some microseconds) is not in the figures.

The spiral wheel at today's default resolution (2.5 mm segments, 28 slices, side rings 8
segments apart, steep chords of 0.7 segments: 12,648 triangles) and at the default before issue
12 part 3 (1.25 mm, 20 slices, 3, 0.5: 23,240), each written out so that a baseline checkout
times the same meshes (``--meshes`` picks), rolling at 6 RPM
and slip 0.2 with its centre 8 and 20 mm below the tip radius, averaged over 16 spin phases of
one lug pitch. Each code runs in
a worker process of its own (the baseline's on PYTHONPATH=BASELINE/src); the workers are asked
in turn, ROUNDS times, each answer the minimum over short samples, so that a changing load on
the machine hits both codes alike; the table gives the minimum over the rounds (us/call,
ns/triangle) and their median. One core. Compile time
(or the load from Numba's cache) is reported apart.
"""

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import time

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
PHASES = 16
SINKAGES_M = (-0.001, 0.008, 0.02)
RULES = ("centroid", "clipped")
#: the meshes timed, by name: the generator's keyword arguments
MESHES = {"default": {"segment_mm": 2.5, "slices": 28, "side_factor": 8.0, "steep_factor": 0.7},
          "old_default": {"segment_mm": 1.25, "slices": 20, "side_factor": 3.0, "steep_factor": 0.5}}
ROUNDS = 5


def worker():
    """Answer one line per request on stdin ("MESH RULE SINKAGE_M") with one JSON line."""
    import numpy as np
    from numba import njit

    from sandsteer.force import PreparedWheel, spin_rotation
    from sandsteer.geometry.wheels import SpiralWheel
    from sandsteer.kernels.wrench import new_wrench_buffer, wheel_wrench
    from sandsteer.terrain.media import PRESETS

    sand = PRESETS["quartz_sand"]
    params = sand.model_params("drfm")
    dyn = sand.dynamic_coefficient()

    @njit
    def calls(mesh, rots, centres, velocities, spins, reps, params, dyn, out):
        evaluated = 0
        for _ in range(reps):
            for k in range(rots.shape[0]):
                evaluated += wheel_wrench(*mesh, rots[k], centres[k], velocities[k], spins[k], 0.0, 0, params, dyn,
                                          out, True)
        return evaluated

    wheels = {name: PreparedWheel.from_mesh(SpiralWheel(**kwargs).mesh()) for name, kwargs in MESHES.items()}
    wheel = wheels["default"]
    omega = 6.0 * 2.0 * math.pi / 60.0
    radius = wheel.outer_radius_m
    rots = np.array([spin_rotation(2.0 * math.pi / 6 * i / PHASES) for i in range(PHASES)])
    velocities = np.tile([0.8 * omega * radius, 0.0, 0.0], (PHASES, 1))
    spins = np.tile([0.0, omega, 0.0], (PHASES, 1))
    out = new_wrench_buffer()
    start = time.perf_counter()
    for rule in RULES:
        centres = np.tile([0.0, 0.0, radius - 0.008], (PHASES, 1))
        calls(wheel.kernel_mesh_args(rule), rots, centres, velocities, spins, 1, params, dyn, out)
    print(json.dumps({"compile_s": time.perf_counter() - start}), flush=True)
    for line in sys.stdin:
        name, rule, sinkage = line.split()
        # the same centre heights on every mesh
        centres = np.tile([0.0, 0.0, radius - float(sinkage)], (PHASES, 1))
        mesh = wheels[name].kernel_mesh_args(rule)
        evaluated = calls(mesh, rots, centres, velocities, spins, 1, params, dyn, out) / PHASES
        # samples of about 0.5 ms: short enough that many of them run without being preempted
        reps = max(1, int(4000 / (evaluated + 50)))
        best = math.inf
        for _ in range(40):
            t = time.perf_counter()
            calls(mesh, rots, centres, velocities, spins, reps, params, dyn, out)
            best = min(best, (time.perf_counter() - t) / (reps * PHASES))
        print(json.dumps({"evaluated": evaluated, "s_per_call": best, "triangles": wheels[name].triangle_count}),
              flush=True)


def _start(src):
    env = dict(os.environ, PYTHONPATH=src)
    proc = subprocess.Popen([sys.executable, os.path.abspath(__file__), "--worker"], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True, env=env, cwd=ROOT)
    return proc, json.loads(proc.stdout.readline())


def _ask(proc, mesh, rule, sinkage):
    proc.stdin.write(f"{mesh} {rule} {sinkage}\n")
    proc.stdin.flush()
    return json.loads(proc.stdout.readline())


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", help="a checkout (e.g. of main) to time beside this one")
    parser.add_argument("--rounds", type=int, default=ROUNDS)
    parser.add_argument("--meshes", default=",".join(MESHES), help="meshes to time, from: " + ", ".join(MESHES))
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        worker()
        return 0
    codes = {"new": os.path.join(ROOT, "src")}
    if args.baseline:
        codes = {"old": os.path.join(args.baseline, "src"), **codes}
    workers = {}
    for name, src in codes.items():
        workers[name] = _start(src)
        print(f"{name}: {src}; compile (or cache load) {workers[name][1]['compile_s']:.2f} s", flush=True)
    meshes = args.meshes.split(",")
    best = {}
    rounds = {}
    for _ in range(args.rounds):
        for mesh in meshes:
            for rule in RULES:
                for sinkage in SINKAGES_M:
                    for name, (proc, _) in workers.items():
                        got = _ask(proc, mesh, rule, sinkage)
                        key = (name, mesh, rule, sinkage)
                        rounds.setdefault(key, []).append(got["s_per_call"])
                        if key not in best or got["s_per_call"] < best[key]["s_per_call"]:
                            best[key] = got
    for proc, _ in workers.values():
        proc.stdin.close()
        proc.wait()
    print(f"{'code':>5} {'mesh':>8} {'rule':>9} {'sinkage':>8} {'triangles':>9} {'evaluated':>9} {'us/call':>8} "
          f"{'ns/triangle':>11} {'x old':>6} {'median us':>9} {'x old':>6}")
    for mesh in meshes:
        for rule in RULES:
            for sinkage in SINKAGES_M:
                for name in codes:
                    row = best[(name, mesh, rule, sinkage)]
                    t = row["s_per_call"]
                    per = f"{t / row['evaluated'] * 1e9:>11.2f}" if row["evaluated"] else f"{'(fixed)':>11}"
                    median = statistics.median(rounds[(name, mesh, rule, sinkage)])
                    ratio = median_ratio = " " * 6
                    if "old" in codes and name == "new":
                        ratio = f"{best[('old', mesh, rule, sinkage)]['s_per_call'] / t:>6.2f}"
                        median_ratio = f"{statistics.median(rounds[('old', mesh, rule, sinkage)]) / median:>6.2f}"
                    label = "above" if sinkage < 0 else f"{sinkage * 1e3:.0f}mm"
                    print(f"{name:>5} {mesh:>8} {rule:>9} {label:>8} {row['triangles']:>9} {row['evaluated']:>9.0f} "
                          f"{t * 1e6:>8.3f} {per} {ratio} {median * 1e6:>9.3f} {median_ratio}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
