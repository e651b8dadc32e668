"""Speed of one rover simulation: G3 for 30 s of simulated time at the default integration
(linearly implicit Euler at 5 ms; ``--study-step``: the study's 2 ms semi-implicit step behind the
10 ms contact low-pass) on the default spiral wheel (the study's fixed-duration mode), on one core.

    python benchmarks/simulate.py [--segment-mm 1.0 --slices 24] [--study-step]

Prints the wall time, microseconds per step, the real-time factor against the study's 1.43
(30 s simulated in 21 s on an i7-12700, SPEC §7), and the split between the wheel-force
evaluation and the rest of the step. The force share is measured by timing the force kernel
alone on the poses the run visited (every 100 Hz sample), in the same process, times the run's
wrench evaluations per step (more than one where the linearly implicit step refreshes its
velocity sensitivity; its probes are timed on their own mesh, by default the coarse one at a
quarter of the triangles, ``--jacobian-mesh run`` the run's own as before).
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


def force_time_per_step(rover, wheels, result, command):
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
    _evaluate(wheels[0].kernel_mesh_args(), wheels[1].kernel_mesh_args(), *arrays, sides[:4], params, dyn, out)
    start = time.perf_counter()
    _evaluate(wheels[0].kernel_mesh_args(), wheels[1].kernel_mesh_args(), *arrays, sides, params, dyn, out)
    return (time.perf_counter() - start) / len(sides) * 4


@njit
def _evaluate(left, right, rots, centres, v_centres, omegas, sides, params, dyn, out):
    """The force kernel on each recorded pose, in compiled code (no Python call overhead)."""
    for k in range(sides.shape[0]):
        if sides[k] == 0:
            wheel_wrench(*left, rots[k], centres[k], v_centres[k], omegas[k], 0.0, 0, params, dyn, out, True)
        else:
            wheel_wrench(*right, rots[k], centres[k], v_centres[k], omegas[k], 0.0, 0, params, dyn, out, True)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--segment-mm", type=float, default=SpiralWheel.segment_mm)
    parser.add_argument("--slices", type=int, default=SpiralWheel.slices)
    parser.add_argument("--study-step", action="store_true", help="the study's integration instead of the default")
    parser.add_argument("--jacobian-mesh", choices=JACOBIAN_MESHES,
                        help="the Jacobian probes' mesh (default: the default integration's)")
    args = parser.parse_args()
    rover = RoverSpec(wheel=SpiralWheel(segment_mm=args.segment_mm, slices=args.slices))
    wheels = prepare_wheels(rover)
    radius, steer, rpm = GROUPS["G3"]
    command = Command(steer, rpm)
    integration = STUDY_INTEGRATION if args.study_step else DEFAULT_INTEGRATION
    if args.jacobian_mesh:
        integration = dataclasses.replace(integration, jacobian_mesh=args.jacobian_mesh)
    settings = SimulationSettings(duration_s=30.0, stop_at_sector=False, **dataclasses.asdict(integration))
    result = simulate(rover, PRESETS["quartz_sand"], command, ArcTask(radius), settings, wheels=wheels)
    s = result.summary
    wall, steps = s["wall_time_s"], s["steps"]
    per_step = wall / steps
    own = s["wrench_evaluations"] - s["jacobian_evaluations"]
    probes, apart = probe_wheels(rover, wheels, integration.jacobian_mesh)
    if not apart:
        own += s["jacobian_evaluations"]
    force = force_time_per_step(rover, wheels, result, command) * own / steps
    if apart and s["jacobian_evaluations"]:
        force += force_time_per_step(rover, probes, result, command) * s["jacobian_evaluations"] / steps
    print(f"wheel: spiral, {wheels[0].triangle_count} triangles per wheel (segment {args.segment_mm} mm, "
          f"{args.slices} slices); status {s['status']}")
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
