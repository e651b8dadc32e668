"""Speed of one rover simulation: G3 for 30 s of simulated time at the default integration
(linearly implicit Euler at 5 ms; ``--study-step``: the study's 2 ms semi-implicit step behind the
10 ms contact low-pass) on the default spiral wheel (the study's fixed-duration mode), on one core.

    python benchmarks/simulate.py [--segment-mm 1.0 --slices 24 --side-factor 8 --steep-factor 0.7]
        [--quadrature clipped|centroid] [--study-step] [--against-old-default ROUNDS]
    nice python benchmarks/simulate.py --overhead 3 --baseline-src /work/wt-old/src
    nice python benchmarks/simulate.py --process-setup 5 --baseline-src /work/wt-old/src

Prints the wall time, microseconds per step, the real-time factor against the study's 1.43
(30 s simulated in 21 s on an i7-12700, SPEC §7), and the split between the wheel-force
evaluation and the rest of the step (an estimate that subtracts two large numbers: ``--overhead``
measures the rest directly). The force share is measured by timing the force kernel
alone on the poses the run visited (every 100 Hz sample), in the same process, times the run's
wrench evaluations per step (more than one where the linearly implicit step refreshes its
velocity sensitivity; its probes are timed on their own mesh, by default the coarse one at a
quarter of the triangles, ``--jacobian-mesh run`` the run's own as before). ``--against-old-default ROUNDS`` instead times the run, alternated round
by round in this process, on the wheel and quadrature given (by default today's) and on the
defaults before issue 12 part 3 (the 23,240-triangle wheel, the centroid rule), and prints the
wall times, the triangles evaluated per wheel and step, and the ratio of the medians.

``--overhead ROUNDS [--baseline-src DIR]`` measures what a run costs outside the wheel-force
kernel (issue 13 lever 3), for this checkout and, alternated round by round, for the baseline
checkout whose ``src`` folder is DIR (e.g. /work/wt-old/src, today's main), each in worker
processes that stay up over the rounds (so compilation is paid once and is not timed):

* us per step outside the kernel: G3 for 30 s with ``kernels.wrench.wheel_wrench`` replaced by a
  function of the same signature that writes a constant wrench (each wheel carries a quarter of
  the weight, nothing else) and evaluates nothing; what remains is the loop, the rover step, the
  Jacobian's refresh and its solve, the motors, the stop rules, sampling and pruning, and the calls
  into the kernel with their arguments (the run goes the whole 30 s: the rover stands, wheels
  turning), at the default integration and at the study's 2 ms step;
* per-run set-up: ``simulate()`` of a one-step G3 run minus its loop's wall time (static
  equilibrium, records, post-processing of one sample), as a sweep worker pays it per run with
  the wheels prepared once;
* G3 for 30 s at the defaults: the loop's wall time (``wall_time_s``), and the whole
  ``simulate()`` call, whose excess over the loop adds the post-processing of 3,001 samples
  (``wheel_states``, ``arc_metrics``).

Each figure is the minimum over the repeats within a round, then the median over rounds; the
ratio this / baseline is the median of the per-round ratios. ``uptime`` is printed before and
after: on a shared machine only the ratios compare.

``--process-setup ROUNDS [--baseline-src DIR]`` measures what each ``sandsteer simulate`` process
and each sweep worker pays once, alternated round by round in the same way but in fresh processes
(Numba's cache warmed first, its loading included): the default wheel's mesh build (minimum of
5 in one process), the wheels' preparation as ``simulate()`` does it (``prepare_wheels`` and the
Jacobian probes' ``probe_wheels``, minimum of 3), and the wall time of a whole
``sandsteer simulate --group G3 --duration 0.005 --json`` process (minimum of 2).
"""

import argparse
import dataclasses
import inspect
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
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


def null_wrench_kernel(mass_kg):
    """A compiled stand-in for ``kernels.wrench.wheel_wrench`` with its parameters (read from
    the kernel, so that it follows a changed signature): it writes a constant wrench, a quarter
    of the rover's weight upwards, and evaluates no triangle."""
    from numba import njit

    from sandsteer.kernels import wrench

    names = list(inspect.signature(wrench.wheel_wrench.py_func).parameters.values())
    params = ", ".join(p.name if p.default is inspect.Parameter.empty else f"{p.name}={p.default!r}" for p in names)
    source = (f"def null_wrench({params}):\n    for r in range(6):\n        out[r] = 0.0\n"
              f"    out[2] = {0.25 * mass_kg * 9.81!r}\n    return 0\n")
    namespace = {}
    exec(source, namespace)  # noqa: S102 - a benchmark's generated stand-in, from our own signature
    return njit(namespace["null_wrench"])


def _g3_run(rover, wheels, duration_s, integration, stop_at_sector=False):
    radius, steer, rpm = GROUPS["G3"]
    settings = SimulationSettings(duration_s=duration_s, stop_at_sector=stop_at_sector,
                                  **dataclasses.asdict(integration))
    start = time.perf_counter()
    s = simulate(rover, PRESETS["quartz_sand"], Command(steer, rpm), ArcTask(radius), settings, wheels=wheels).summary
    return s, time.perf_counter() - start


def overhead_child(kind):
    """A worker of ``--overhead``: answers one JSON request a line on stdin with one JSON line
    on stdout. ``kind`` "null" replaces the wheel kernel (see :func:`null_wrench_kernel`; the
    parent gives this process a Numba cache folder of its own, so that no compiled code of the
    real kernel is loaded and none of the stand-in is stored where the real one lives)."""
    rover = RoverSpec()
    if kind == "null":
        from sandsteer.kernels import rover as kernel_rover

        kernel_rover.wheel_wrench = null_wrench_kernel(rover.mass_kg)
    wheels = prepare_wheels(rover)
    # compile (or load) everything the requests use before the first one
    _g3_run(rover, wheels, 0.05, DEFAULT_INTEGRATION)
    _g3_run(rover, wheels, 0.05, STUDY_INTEGRATION)
    print(json.dumps({"ready": True}), flush=True)
    for line in sys.stdin:
        request = json.loads(line)
        what, repeats = request["what"], request["repeats"]
        out = []
        for _ in range(repeats):
            if what in ("null", "null-study"):
                s, _ = _g3_run(rover, wheels, 30.0, DEFAULT_INTEGRATION if what == "null" else STUDY_INTEGRATION)
                out.append({"us_per_step": 1e6 * s["wall_time_s"] / s["steps"], "status": s["status"]})
            elif what == "setup":
                s, total = _g3_run(rover, wheels, DEFAULT_INTEGRATION.dt_s, DEFAULT_INTEGRATION)
                out.append({"setup_ms": 1e3 * (total - s["wall_time_s"]), "status": s["status"]})
            else:  # "full"
                s, total = _g3_run(rover, wheels, 30.0, DEFAULT_INTEGRATION)
                out.append({"wall_s": s["wall_time_s"], "total_s": total, "status": s["status"],
                            "outside_loop_ms": 1e3 * (total - s["wall_time_s"])})
        print(json.dumps(out), flush=True)


#: What ``--overhead`` measures: (request, repeats per round, the figure, its label, unit scale).
OVERHEAD_FIGURES = (
    ("null", 5, "us_per_step", "us/step outside the kernel, default 5 ms step", 1.0),
    ("null-study", 3, "us_per_step", "us/step outside the kernel, study 2 ms step", 1.0),
    ("setup", 5, "setup_ms", "per-run set-up, one-step G3 run [ms]", 1.0),
    ("full", 1, "wall_s", "G3 30 s, loop wall [s]", 1.0),
    ("full", 1, "total_s", "G3 30 s, whole simulate() [s]", 1.0),
    ("full", 1, "outside_loop_ms", "G3 30 s, simulate() outside the loop [ms]", 1.0),
)


def _uptime():
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True, check=False).stdout.strip()
    except OSError:
        return "(uptime not available)"


def _start_child(kind, src, cache_dir):
    env = dict(os.environ)
    if src is not None:
        env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    child = subprocess.Popen([sys.executable, os.path.abspath(__file__), "--overhead-child", kind], env=env,
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    return child


def _ask(child, what, repeats):
    child.stdin.write(json.dumps({"what": what, "repeats": repeats}) + "\n")
    child.stdin.flush()
    line = child.stdout.readline()
    if not line:
        raise RuntimeError(f"a benchmark worker ended while measuring {what}")
    return json.loads(line)


def overhead(rounds, baseline_src):
    """``--overhead``: the figures of :data:`OVERHEAD_FIGURES` for this checkout and the
    baseline, alternated round by round (baseline first), in long-lived worker processes."""
    this_src = os.path.dirname(os.path.dirname(os.path.abspath(sys.modules["sandsteer"].__file__)))
    sources = {"this": this_src}
    if baseline_src:
        sources = {"baseline": os.path.abspath(baseline_src), "this": this_src}
    scratch = tempfile.mkdtemp(prefix="sandsteer-overhead-")
    children = {}
    try:
        for name, src in sources.items():
            # the baseline keeps its compiled code out of its checkout (which may be read-only)
            real_cache = os.path.join(scratch, f"{name}-real") if name == "baseline" else None
            children[name, "real"] = _start_child("real", src, real_cache)
            children[name, "null"] = _start_child("null", src, os.path.join(scratch, f"{name}-null"))
        for child in children.values():
            if not json.loads(child.stdout.readline() or "{}").get("ready"):
                raise RuntimeError("a benchmark worker failed to start (see its error above)")
        print("checkouts: " + ", ".join(f"{n} {s}" for n, s in sources.items()))
        print(f"before: {_uptime()}", flush=True)
        results = {(name, label): [] for name in sources for *_, label, _ in OVERHEAD_FIGURES}
        statuses = set()
        for k in range(rounds):
            for name in sources:
                answers = {}
                for what, repeats, *_ in OVERHEAD_FIGURES:
                    if what not in answers:
                        answers[what] = _ask(children[name, "null" if what.startswith("null") else "real"], what,
                                             repeats)
                for what, _, key, label, scale in OVERHEAD_FIGURES:
                    results[name, label].append(scale * min(a[key] for a in answers[what]))
                    statuses.update(f"{what}: {a['status']}" for a in answers[what])
                print(f"round {k + 1} {name:>8}: " + ", ".join(
                    f"{results[name, label][-1]:.4g}" for *_, label, _ in OVERHEAD_FIGURES), flush=True)
        print(f"after: {_uptime()}")
        print(f"run statuses: {'; '.join(sorted(statuses))}")
        _print_medians(results, sources, [label for *_, label, _ in OVERHEAD_FIGURES], rounds, 48)
    finally:
        for child in children.values():
            if child.stdin:
                child.stdin.close()
            child.wait()
        shutil.rmtree(scratch, ignore_errors=True)


def process_setup_child():
    """A worker of ``--process-setup``: prints the mesh build and wheel preparation times [ms]."""
    rover = RoverSpec()
    mesh_ms, prepare_ms = [], []
    for _ in range(5):
        start = time.perf_counter()
        rover.wheel.mesh()
        mesh_ms.append(1e3 * (time.perf_counter() - start))
    for _ in range(3):
        start = time.perf_counter()
        probe_wheels(rover, prepare_wheels(rover), DEFAULT_INTEGRATION.jacobian_mesh)
        prepare_ms.append(1e3 * (time.perf_counter() - start))
    print(json.dumps({"mesh_ms": min(mesh_ms), "prepare_ms": min(prepare_ms)}), flush=True)


#: The command whose whole process ``--process-setup`` times: one 5 ms step of G3, no files.
SETUP_COMMAND = ["simulate", "--group", "G3", "--duration", "0.005", "--json"]


def _fresh(src, cache_dir, args):
    """Run ``args`` in a fresh interpreter on checkout ``src``; (wall [s], stdout)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    start = time.perf_counter()
    done = subprocess.run([sys.executable, *args], env=env, capture_output=True, text=True, check=True)
    return time.perf_counter() - start, done.stdout


def process_setup(rounds, baseline_src):
    """``--process-setup``: the per-process set-up for this checkout and the baseline, alternated
    round by round (baseline first), each figure in fresh processes."""
    this_src = os.path.dirname(os.path.dirname(os.path.abspath(sys.modules["sandsteer"].__file__)))
    sources = {"baseline": os.path.abspath(baseline_src), "this": this_src} if baseline_src else {"this": this_src}
    scratch = tempfile.mkdtemp(prefix="sandsteer-setup-")
    cli = ["-c", "import sys; from sandsteer.cli import main; sys.exit(main(sys.argv[1:]))", *SETUP_COMMAND]
    labels = ("default wheel mesh build [ms]", "prepare_wheels + probe_wheels [ms]",
              "whole `sandsteer simulate` one-step G3 process [s]")
    try:
        caches = {name: (os.path.join(scratch, name) if name == "baseline" else None) for name in sources}
        for name, src in sources.items():
            # untimed: the first run compiles, the second stamps a new cache folder with the
            # kernels' sources (kernels.tie_cache_to_sources, which empties an unstamped one)
            # and compiles again, the third loads
            for _ in range(3):
                _fresh(src, caches[name], cli)
        print("checkouts: " + ", ".join(f"{n} {s}" for n, s in sources.items()))
        print(f"before: {_uptime()}", flush=True)
        results = {(name, label): [] for name in sources for label in labels}
        for k in range(rounds):
            for name, src in sources.items():
                _, out = _fresh(src, caches[name], [os.path.abspath(__file__), "--process-setup-child"])
                child = json.loads(out)
                wall_s = min(_fresh(src, caches[name], cli)[0] for _ in range(2))
                for label, value in zip(labels, (child["mesh_ms"], child["prepare_ms"], wall_s)):
                    results[name, label].append(value)
                print(f"round {k + 1} {name:>8}: " + ", ".join(f"{results[name, label][-1]:.4g}" for label in labels),
                      flush=True)
        print(f"after: {_uptime()}")
        _print_medians(results, sources, labels, rounds, 52)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def _print_medians(results, sources, labels, rounds, width):
    """The table of medians over the rounds per figure and checkout, with this / baseline."""
    print(f"medians over {rounds} alternated rounds (each the minimum of its repeats):")
    print(f"{'figure':{width}s}" + "".join(f"{n:>12s}" for n in sources)
          + (f"{'this/base':>12s}" if len(sources) > 1 else ""))
    for label in labels:
        row = f"{label:{width}s}" + "".join(f"{statistics.median(results[n, label]):12.4g}" for n in sources)
        if len(sources) > 1:
            ratio = statistics.median(a / b for a, b in zip(results["this", label], results["baseline", label]))
            row += f"{ratio:11.3f}x"
        print(row)


def main():
    if len(sys.argv) == 3 and sys.argv[1] == "--overhead-child":
        overhead_child(sys.argv[2])
        return
    if sys.argv[1:] == ["--process-setup-child"]:
        process_setup_child()
        return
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
    parser.add_argument("--overhead", type=int, metavar="ROUNDS",
                        help="the cost outside the wheel kernel and the per-run set-up, for ROUNDS rounds")
    parser.add_argument("--process-setup", type=int, metavar="ROUNDS",
                        help="what each simulate process and sweep worker pays once, for ROUNDS rounds")
    parser.add_argument("--baseline-src", metavar="DIR",
                        help="with --overhead or --process-setup: alternate with the checkout whose src folder is DIR")
    args = parser.parse_args()
    if args.overhead:
        overhead(args.overhead, args.baseline_src)
        return
    if args.process_setup:
        process_setup(args.process_setup, args.baseline_src)
        return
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
