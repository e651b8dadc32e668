"""Speed of the wheel-force kernel: ns per buried triangle, us per wheel evaluation, and the
speed-up over the NumPy reference and over the full scan, measured in the same run.

    python benchmarks/force_kernel.py                 # from the repository root
    python benchmarks/force_kernel.py --quadratures   # only the second table

The second table sets the two quadratures (SPEC §4 step 3) side by side in the same run, timed
alternately: triangles evaluated per call, us per call and ns per evaluated triangle, and the
clipped rule's cost over the centroid rule's per call and per triangle.

Default spiral wheel at its default resolution and at 4x the triangles, rolling at 6 RPM and
slip 0.2 with its centre 2, 8 and 20 mm below the tip radius, averaged over 16 spin phases of
one lug pitch. One core (the kernel is single-threaded). Compile time is reported apart.
"""

import math
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from sandsteer.force import PreparedWheel, spin_rotation  # noqa: E402
from sandsteer.geometry.wheels import SpiralWheel  # noqa: E402
from sandsteer.kernels.wrench import new_wrench_buffer, wheel_wrench  # noqa: E402
from sandsteer.terrain.media import PRESETS  # noqa: E402
from tests.reference import numpy_model as ref  # noqa: E402

PHASES = 16
SAND = PRESETS["quartz_sand"]
PARAMS = SAND.model_params("drfm")
DYN = SAND.dynamic_coefficient()


def _states(wheel, sinkage_m):
    omega = 6.0 * 2.0 * math.pi / 60.0
    radius = wheel.outer_radius_m
    velocity = np.array([0.8 * omega * radius, 0.0, 0.0])
    spin_rate = np.array([0.0, omega, 0.0])
    centre = np.array([0.0, 0.0, radius - sinkage_m])
    return [(spin_rotation(2.0 * math.pi / 6 * i / PHASES), centre, velocity, spin_rate) for i in range(PHASES)]


def _time(fn, min_seconds=0.3):
    """Best-of-5 mean seconds per call, each sample running for at least ``min_seconds``/5."""
    calls = 1
    while True:
        start = time.perf_counter()
        for _ in range(calls):
            fn()
        elapsed = time.perf_counter() - start
        if elapsed > min_seconds / 5:
            break
        calls *= 2
    best = elapsed / calls
    for _ in range(4):
        start = time.perf_counter()
        for _ in range(calls):
            fn()
        best = min(best, (time.perf_counter() - start) / calls)
    return best


def main():
    out = new_wrench_buffer()
    wheels = {"default": SpiralWheel(), "4x": SpiralWheel().refined()}
    compile_start = time.perf_counter()
    warm = PreparedWheel.from_mesh(SpiralWheel(segment_mm=4.0, slices=4).mesh())
    for rot, centre, v, w in _states(warm, 0.008)[:1]:
        wheel_wrench(*warm.kernel_mesh_args(), rot, centre, v, w, 0.0, 0, PARAMS, DYN, out)
        wheel_wrench(*warm.kernel_mesh_args(), rot, centre, v, w, 0.0, 0, PARAMS, DYN, out, False)
    print(f"compile (or load from cache): {time.perf_counter() - compile_start:.2f} s")
    print(f"{'mesh':>8} {'triangles':>9} {'sinkage':>8} {'buried':>7} {'us/eval':>8} {'ns/buried':>9} "
          f"{'full scan us':>12} {'x full':>7} {'numpy us':>9} {'x numpy':>8}")
    for label, generator in wheels.items():
        wheel = PreparedWheel.from_mesh(generator.mesh())
        args = wheel.kernel_mesh_args()
        for sinkage in (0.002, 0.008, 0.02):
            states = _states(wheel, sinkage)
            buried = np.mean([wheel_wrench(*args, *s, 0.0, 0, PARAMS, DYN, out) for s in states])

            def culled():
                for s in states:
                    wheel_wrench(*args, *s, 0.0, 0, PARAMS, DYN, out)

            def full():
                for s in states:
                    wheel_wrench(*args, *s, 0.0, 0, PARAMS, DYN, out, False)

            def reference():
                for s in states[:2]:
                    ref.wheel_wrench(wheel.centroids_b, wheel.normals_b, wheel.areas, *s, 0.0, "drfm",
                                     SAND.zeta_N_per_m3, dyn_coef=DYN)

            t_cull = _time(culled) / len(states)
            t_full = _time(full) / len(states)
            t_ref = _time(reference, 1.0) / 2
            print(f"{label:>8} {wheel.triangle_count:>9} {sinkage * 1e3:>6.0f}mm {buried:>7.0f} {t_cull * 1e6:>8.2f} "
                  f"{t_cull / buried * 1e9:>9.2f} {t_full * 1e6:>12.1f} {t_full / t_cull:>7.1f} {t_ref * 1e6:>9.0f} "
                  f"{t_ref / t_cull:>8.0f}")


def quadrature_table():
    out = new_wrench_buffer()
    wheels = {"default": SpiralWheel(), "4x": SpiralWheel().refined()}
    warm = PreparedWheel.from_mesh(SpiralWheel(segment_mm=4.0, slices=4).mesh())
    for rule in ("centroid", "clipped"):
        for rot, centre, v, w in _states(warm, 0.008)[:1]:
            wheel_wrench(*warm.kernel_mesh_args(rule), rot, centre, v, w, 0.0, 0, PARAMS, DYN, out)
    print(f"{'mesh':>8} {'triangles':>9} {'sinkage':>8} {'rule':>9} {'evaluated':>9} {'us/call':>8} "
          f"{'ns/triangle':>11} {'x call':>7} {'x triangle':>10}")
    for label, generator in wheels.items():
        wheel = PreparedWheel.from_mesh(generator.mesh())
        for sinkage in (0.008, 0.02):
            states = _states(wheel, sinkage)
            rows = {}
            for rule in ("centroid", "clipped"):
                args = wheel.kernel_mesh_args(rule)
                rows[rule] = [np.mean([wheel_wrench(*args, *s, 0.0, 0, PARAMS, DYN, out) for s in states]), []]
            # alternate the two rules, so that a changing load on the machine hits both alike
            for _ in range(3):
                for rule in ("centroid", "clipped"):
                    args = wheel.kernel_mesh_args(rule)

                    def calls(args=args):
                        for s in states:
                            wheel_wrench(*args, *s, 0.0, 0, PARAMS, DYN, out)

                    rows[rule][1].append(_time(calls, 0.2) / len(states))
            base_call = min(rows["centroid"][1])
            base_tri = base_call / rows["centroid"][0]
            for rule, (evaluated, times) in rows.items():
                t = min(times)
                print(f"{label:>8} {wheel.triangle_count:>9} {sinkage * 1e3:>6.0f}mm {rule:>9} {evaluated:>9.0f} "
                      f"{t * 1e6:>8.2f} {t / evaluated * 1e9:>11.2f} {t / base_call:>7.2f} "
                      f"{t / evaluated / base_tri:>10.2f}", flush=True)


if __name__ == "__main__":
    if "--quadratures" not in sys.argv:
        main()
    quadrature_table()
