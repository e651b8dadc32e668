"""Speed of one rover simulation: G3 for 30 s of simulated time at the default integration
(linearly implicit Euler at 5 ms; ``--study-step``: the study's 2 ms semi-implicit step behind the
10 ms contact low-pass) on the default spiral wheel (the study's fixed-duration mode), on one core.

    python benchmarks/simulate.py [--segment-mm 1.0 --slices 24 --side-factor 8 --steep-factor 0.7]
        [--quadrature clipped|centroid] [--study-step] [--against-old-default ROUNDS]

Prints the wall time, microseconds per step, the real-time factor against the study's 1.43
(30 s simulated in 21 s on an i7-12700, SPEC §7), and the split between the wheel-force
evaluation and the rest of the step. The force share is measured by timing the force kernel
alone on the poses the run visited (every 100 Hz sample), in the same process, times the run's
wrench evaluations per step (more than one where the linearly implicit step refreshes its
velocity sensitivity; its probes are timed on their own mesh, by default the coarse one at a
quarter of the triangles, ``--jacobian-mesh run`` the run's own as before). ``--against-old-default ROUNDS`` instead times the run, alternated round
by round in this process, on the wheel and quadrature given (by default today's) and on the
defaults before issue 12 part 3 (the 23,240-triangle wheel, the centroid rule), and prints the
wall times, the triangles evaluated per wheel and step, and the ratio of the medians.
"""

import argparse
import dataclasses
import math
import os
import sys
import time

import numpy as np
from numba import njit

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from sandsteer.geometry.wheels import SpiralWheel  # noqa: E402
from sandsteer.integration import DEFAULT_INTEGRATION, JACOBIAN_MESHES, STUDY_INTEGRATION  # noqa: E402
from sandsteer.kernels.wrench import new_wrench_buffer, wheel_wrench  # noqa: E402
from sandsteer.rover.simulate import (GROUPS, RPM, Command, SimulationSettings, _steer_rotations,  # noqa: E402
                                      _tilt, prepare_wheels, probe_wheels, simulate)
from sandsteer.rover.spec import RoverSpec  # noqa: E402
from sandsteer.task import ArcTask  # noqa: E402
from sandsteer.terrain.media import PRESETS  # noqa: E402

STUDY_REAL_TIME_FACTOR = 30.0 / 21.0


def force_time_per_step(rover, wheels, result, command, quadrature):
    """Seconds the four wheel-force evaluations of one step take, at visited poses."""
    t = result.trajectory
    eq = result.equilibrium
    medium = PRESETS["quartz_sand"]
    params = medium.model_params("drfm")
    steer = _steer_rotations(tuple(math.radians(a) for a in command.steer_deg) + (0.0, 0.0))
    centres = rover.wheel_centres_m(tuple(math.radians(a) for a in command.steer_deg))
    tilt = _tilt(eq.pitch_rad, eq.roll_rad)
    speeds = np.array(command.wheel_rpm) * RPM
    out = new_wrench_buffer()
    rots, centres_w, v_centres, omegas, sides = [], [], [], [], []
    # wheel by wheel, pose after pose, as the run visits them (so caches see what they saw)
    for i in range(4):
        for k in range(len(t["time_s"])):
            th = t["heading_rad"][k]
            heading = np.array([[math.cos(th), -math.sin(th), 0], [math.sin(th), math.cos(th), 0], [0, 0, 1]])
            body = heading @ tilt
            com = np.array([t["x_m"][k], t["y_m"][k], t["z_m"][k]])
            v = np.array([t["vx_m_s"][k], t["vy_m_s"][k], t["vz_m_s"][k]])
            w = t["yaw_rate_rad_s"][k]
            frame = body @ steer[i]
            phi = speeds[i] * t["time_s"][k]
            spin = np.array([[math.cos(phi), 0, math.sin(phi)], [0, 1, 0], [-math.sin(phi), 0, math.cos(phi)]])
            r = body @ centres[i]
            rots.append(frame @ spin)
            centres_w.append(com + r)
            v_centres.append(v + np.array([-w * r[1], w * r[0], 0.0]))
            omegas.append(frame[:, 1] * speeds[i] + np.array([0, 0, w]))
            sides.append(i % 2)
    arrays = [np.ascontiguousarray(a) for a in (rots, centres_w, v_centres, omegas)]
    sides = np.array(sides)
    dyn = medium.dynamic_coefficient()
    left, right = (w.kernel_mesh_args(quadrature) for w in wheels)
    _evaluate(left, right, *arrays, sides[:4], params, dyn, out)
    start = time.perf_counter()
    _evaluate(left, right, *arrays, sides, params, dyn, out)
    return (time.perf_counter() - start) / len(sides) * 4


@njit
def _evaluate(left, right, rots, centres, v_centres, omegas, sides, params, dyn, out):
    """The force kernel on each recorded pose, in compiled code (no Python call overhead)."""
    for k in range(sides.shape[0]):
        if sides[k] == 0:
            wheel_wrench(*left, rots[k], centres[k], v_centres[k], omegas[k], 0.0, 0, params, dyn, out, True)
        else:
            wheel_wrench(*right, rots[k], centres[k], v_centres[k], omegas[k], 0.0, 0, params, dyn, out, True)


#: The default wheel and quadrature before issue 12 part 3.
OLD_WHEEL = SpiralWheel(segment_mm=1.25, slices=20, side_factor=3.0, steep_factor=0.5)
OLD_QUADRATURE = "centroid"


def against_old_default(rover, quadrature, integration, rounds):
    """G3 for 30 s on ``rover`` with ``quadrature`` and on the old default, alternated."""
    radius, steer, rpm = GROUPS["G3"]
    cases = {"old default": (dataclasses.replace(rover, wheel=OLD_WHEEL), OLD_QUADRATURE),
             "this": (rover, quadrature)}
    prepared = {name: prepare_wheels(r) for name, (r, _) in cases.items()}
    walls = {name: [] for name in cases}
    for k in range(rounds + 1):  # round 0 compiles (or loads the cache) and is not counted
        for name, (r, quad) in cases.items():
            settings = SimulationSettings(duration_s=30.0, stop_at_sector=False, quadrature=quad,
                                          **dataclasses.asdict(integration))
            s = simulate(r, PRESETS["quartz_sand"], Command(steer, rpm), ArcTask(radius), settings,
                         wheels=prepared[name]).summary
            if k:
                walls[name].append(s["wall_time_s"])
                print(f"round {k} {name:>12}: {prepared[name][0].triangle_count:6d} triangles, {quad:>8}, "
                      f"{s['evaluated_triangles_per_wheel_step']:6.0f} evaluated per wheel step, wall "
                      f"{s['wall_time_s']:.3f} s, {s['wall_time_s'] / s['steps'] * 1e6:.0f} us/step, status "
                      f"{s['status']}", flush=True)
    old, new = (float(np.median(walls[n])) for n in cases)
    print(f"median wall: old default {old:.3f} s (min {min(walls['old default']):.3f}), this {new:.3f} s "
          f"(min {min(walls['this']):.3f}); this / old = {new / old:.3f}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--segment-mm", type=float, default=SpiralWheel.segment_mm)
    parser.add_argument("--slices", type=int, default=SpiralWheel.slices)
    parser.add_argument("--side-factor", type=float, default=SpiralWheel.side_factor)
    parser.add_argument("--steep-factor", type=float, default=SpiralWheel.steep_factor)
    parser.add_argument("--quadrature", choices=("centroid", "clipped"), default=SimulationSettings.quadrature)
    parser.add_argument("--study-step", action="store_true", help="the study's integration instead of the default")
    parser.add_argument("--jacobian-mesh", choices=JACOBIAN_MESHES,
                        help="the Jacobian probes' mesh (default: the default integration's)")
    parser.add_argument("--against-old-default", type=int, metavar="ROUNDS",
                        help="alternate with the defaults before issue 12 part 3 for ROUNDS rounds")
    args = parser.parse_args()
    rover = RoverSpec(wheel=SpiralWheel(segment_mm=args.segment_mm, slices=args.slices, side_factor=args.side_factor,
                                        steep_factor=args.steep_factor))
    integration = STUDY_INTEGRATION if args.study_step else DEFAULT_INTEGRATION
    if args.jacobian_mesh:
        integration = dataclasses.replace(integration, jacobian_mesh=args.jacobian_mesh)
    if args.against_old_default:
        against_old_default(rover, args.quadrature, integration, args.against_old_default)
        return
    wheels = prepare_wheels(rover)
    radius, steer, rpm = GROUPS["G3"]
    command = Command(steer, rpm)
    settings = SimulationSettings(duration_s=30.0, stop_at_sector=False, quadrature=args.quadrature,
                                  **dataclasses.asdict(integration))
    result = simulate(rover, PRESETS["quartz_sand"], command, ArcTask(radius), settings, wheels=wheels)
    s = result.summary
    wall, steps = s["wall_time_s"], s["steps"]
    per_step = wall / steps
    own = s["wrench_evaluations"] - s["jacobian_evaluations"]
    probes, apart = probe_wheels(rover, wheels, integration.jacobian_mesh)
    if not apart:
        own += s["jacobian_evaluations"]
    force = force_time_per_step(rover, wheels, result, command, args.quadrature) * own / steps
    if apart and s["jacobian_evaluations"]:
        force += force_time_per_step(rover, probes, result, command, args.quadrature) * s["jacobian_evaluations"] / steps
    print(f"wheel: spiral, {wheels[0].triangle_count} triangles per wheel (segment {args.segment_mm} mm, "
          f"{args.slices} slices, side factor {args.side_factor:g}, steep factor {args.steep_factor:g}); "
          f"{args.quadrature} rule, {s['evaluated_triangles_per_wheel_step']:.0f} evaluated per wheel step; "
          f"status {s['status']}")
    print(f"integration: {integration.integrator} at {integration.dt_s * 1e3:g} ms, contact filter "
          f"{integration.contact_filter_s * 1e3:g} ms, {s['wrench_evaluations'] / steps:.3f} wrench evaluations "
          f"per step, "
          f"{s['jacobian_evaluations'] / steps:.3f} of them the Jacobian's, on {s['jacobian_triangles_per_wheel']} "
          f"triangles per wheel")
    print(f"compile (or cache load): {s['compile_time_s']:.2f} s (not in the wall time)")
    print(f"simulated {s['sim_time_s']:.1f} s in {steps} steps: wall {wall:.3f} s, {per_step * 1e6:.0f} us/step")
    rtf = s["sim_time_s"] / wall
    print(f"real-time factor {rtf:.1f} (study 1.43): {rtf / STUDY_REAL_TIME_FACTOR:.1f}x the study's; "
          f"target >= 100x")
    rest = per_step - force
    note = " (negative: within the noise of this estimate, the force is all of the step)" if rest < 0 else ""
    print(f"force evaluation {force * 1e6:.0f} us/step ({100 * force / per_step:.0f} % of the step), "
          f"rest {rest * 1e6:.0f} us/step{note}")


if __name__ == "__main__":
    main()
