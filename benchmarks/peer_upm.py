"""CPU cost of sandsteer against the public UPM drfm-simulation code (the peer of issue 13's goal
"≥ 100× the UPM peer per simulated second"), measured side by side in alternated rounds.

    nice -n 5 python benchmarks/peer_upm.py --peer /work/upm-peer --peer-python /work/upm-venv/bin/python \\
        [--duration 5 --rounds 3 --repeats 3]

Setting up the peer (nothing of it goes into this repository):

- a checkout of the public repository UPM-ROB-Lab/drfm-simulation (measured: commit 758a6f0),
  e.g. from a bare mirror ``git -C MIRROR worktree add --detach /work/upm-peer HEAD`` or
  ``mkdir /work/upm-peer && git -C MIRROR archive HEAD | tar -x -C /work/upm-peer``;
- its own environment with only the packages that ``run/run_single_simulation.py`` and the
  modules its ``Simulator`` imports need (numpy, numba, scipy, PyYAML, tqdm, pandas,
  matplotlib; not the rest of its requirements.txt), with the numpy and numba versions of
  sandsteer's environment so that both sides compile with the same Numba::

      python3.11 -m venv /work/upm-venv
      /work/upm-venv/bin/pip install numpy==2.4.6 numba==0.68.1 scipy PyYAML tqdm pandas matplotlib

What each side runs, for the same simulated duration (--duration, 5 s by default):

- peer: its single simulation, as ``run/run_single_simulation.py`` sets it up from
  ``run/simulation_params.json`` (its step, 1 ms, and its steering and speed ratios) and
  ``config.yaml``, with total_time = const_time = the duration, run from its repository root in a
  subprocess of its own Python. A small driver (:data:`PEER_DRIVER`, our code) imports its
  ``Simulator``, calls its public ``run_steering_optimization_simulation`` once on a few steps
  (Numba compile or cache load, file loading) and then times one call of it with
  ``time.process_time``; the files and plots the run script writes afterwards are not run. Its
  own per-step timing (``timing_data["total_step_time"]``, wall clock inside its loop) is
  reported beside it. The subprocess gets one thread for Numba/BLAS/OpenMP (its kernel is
  serial; spinning pool threads would only add to its CPU time).
- sandsteer: G3 on the default wheel (SPEC §7) in the study's fixed-duration mode, with two
  integrations given explicitly (SPEC §5 "Step size"): "study", semi-implicit Euler at 2 ms behind
  the 10 ms contact low-pass (main's default until the linearly implicit step), and "default-5ms",
  linearly implicit Euler at 5 ms on the raw contact with the Jacobian refreshed every 8 steps
  (``sandsteer.integration.DEFAULT_INTEGRATION`` where that module exists). The static
  equilibrium and kernel records are made once; each run times only the compiled time loop
  (``kernels.run.run_rover``, as ``simulate`` does) with ``time.process_time``, compile excluded.

Each round runs the peer once and each sandsteer integration --repeats times (its figure for
the round is the median of those), in that order, with the 1-minute load average
(``os.getloadavg``) read at the start of the round. The table gives the median over rounds of
CPU time per step and per simulated second, and the ratios peer / sandsteer as the median of
the per-round ratios (with their range), so that a round slowed by other work slows both sides.
"""

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src"))

import numba  # noqa: E402
import numpy as np  # noqa: E402

from sandsteer.kernels import run as krun  # noqa: E402
from sandsteer.rover.simulate import (GROUPS, Command, SimulationSettings, kernel_inputs, max_samples,  # noqa: E402
                                      prepare_wheels, static_equilibrium, warm_up_loop, STATUS_TEXT)
from sandsteer.rover.spec import RoverSpec  # noqa: E402
from sandsteer.task import ArcTask  # noqa: E402
from sandsteer.terrain.media import PRESETS  # noqa: E402

#: The sandsteer integrations compared: (dt_s, contact_filter_s, integrator, jacobian_every).
OURS = {
    "study": (0.002, 0.01, "semi-implicit", 1),
    "default-5ms": (0.005, 0.0, "linearly-implicit", 8),
}

#: Run in the peer's Python from its repository root (its Wheel reads ./config.yaml and the
#: model paths are relative). argv[1]: JSON {"duration_s", "warm_s"}. Prints one line
#: "PEER_RESULT {json}" after the peer's own output. Calls only the peer's public API.
PEER_DRIVER = r'''
import json, sys, time
sys.path.insert(0, ".")
args = json.loads(sys.argv[1])
import numpy, numba, yaml
from simulator import Simulator
from rft import RFTCalculator

with open("run/simulation_params.json", encoding="utf-8") as f:
    params = json.load(f)

def make(duration_s):
    with open("config.yaml", encoding="utf-8") as f:
        config = yaml.safe_load(f)
    radius = abs(params["turning_radius"])
    # the run script's circle for a right turn (turning_radius > 0), which its error metric uses
    centre = (radius, 0.0) if params["turning_radius"] < 0 else (-radius, 0.0)
    return Simulator(config, dt=params["dt"], total_time=duration_s, plot_mode="none",
                     target_trajectory=None, circle_center=centre, turning_radius=radius)

def run(sim, duration_s):
    return sim.run_steering_optimization_simulation(
        max_speed=params["max_speed"], accel_time=0.0, const_time=duration_s,
        left_steering_angle=params["left_steering_angle"], right_steering_angle=params["right_steering_angle"],
        beta_FR=params["beta_FR"], beta_RL=params["beta_RL"], beta_RR=params["beta_RR"],
        speed_changed=True, angle_changed=True)

c0 = time.process_time()
run(make(args["warm_s"]), args["warm_s"])
warm_cpu_s = time.process_time() - c0
sim = make(args["duration_s"])
c0, w0 = time.process_time(), time.perf_counter()
results = run(sim, args["duration_s"])
cpu_s, wall_s = time.process_time() - c0, time.perf_counter() - w0
own = sorted(results["timing_data"]["total_step_time"])
calc = RFTCalculator.get_instance()
print("PEER_RESULT " + json.dumps({
    "steps": int(sim.time_steps), "dt_s": float(sim.dt), "cpu_s": cpu_s, "wall_s": wall_s,
    "warm_cpu_s": warm_cpu_s, "own_step_median_s": own[len(own) // 2], "own_step_sum_s": sum(own),
    "triangles_left": int(calc.left_shape_matrix.shape[0]), "triangles_right": int(calc.right_shape_matrix.shape[0]),
    "distance_m": float(results["total_distance_travelled"]), "final_pose": [float(v) for v in sim.positions[-1]],
    "numpy": numpy.__version__, "numba": numba.__version__, "python": sys.version.split()[0]}))
'''

#: The peer's simulated duration for the warm-up call (compile or cache load) [s].
PEER_WARM_S = 0.02


def run_peer(peer_dir, peer_python, duration_s):
    """One timed peer run in a fresh subprocess; returns the driver's record."""
    env = dict(os.environ, NUMBA_NUM_THREADS="1", OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1",
               MKL_NUM_THREADS="1", PYTHONDONTWRITEBYTECODE="1")
    env.pop("PYTHONPATH", None)
    driver_args = json.dumps({"duration_s": duration_s, "warm_s": PEER_WARM_S})
    proc = subprocess.run([peer_python, "-c", PEER_DRIVER, driver_args], cwd=peer_dir, env=env,
                          capture_output=True, text=True)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("PEER_RESULT ")]
    if proc.returncode != 0 or not lines:
        sys.exit(f"peer run failed (exit {proc.returncode}):\n{proc.stdout[-2000:]}\n{proc.stderr[-3000:]}")
    return json.loads(lines[-1][len("PEER_RESULT "):])


def prepare_ours(duration_s):
    """Kernel records of G3 on the default wheel for each integration of :data:`OURS`, with the
    compile (or cache load) done; returns ({name: inputs}, triangles per wheel, compile seconds)."""
    rover = RoverSpec()
    wheels = prepare_wheels(rover)
    medium = PRESETS["quartz_sand"]
    radius, steer_deg, rpm = GROUPS["G3"]
    command, task = Command(steer_deg, rpm), ArcTask(radius)
    prepared, compile_s = {}, 0.0
    for name, (dt_s, filter_s, integrator, every) in OURS.items():
        settings = SimulationSettings(dt_s=dt_s, contact_filter_s=filter_s, integrator=integrator,
                                      jacobian_every=every, duration_s=duration_s, stop_at_sector=False)
        eq = static_equilibrium(rover, wheels, medium, settings.model, tuple(math.radians(a) for a in steer_deg),
                                settings.quadrature)
        sample_every = max(1, int(round(1.0 / (settings.sample_hz * dt_s))))
        inputs = kernel_inputs(rover, medium, command, task, settings, wheels, eq, duration_s, sample_every,
                               max_samples(duration_s, dt_s, sample_every))
        n_samples = int(math.ceil(duration_s / (dt_s * sample_every))) + 2
        compile_s += warm_up_loop(inputs)
        prepared[name] = (inputs, n_samples)
    return prepared, wheels[0].triangle_count, compile_s


def run_ours(inputs, n_samples):
    """One timed sandsteer time loop: (CPU seconds, steps, simulated seconds, status)."""
    samples = np.zeros((n_samples, krun.N_SAMPLE_COLUMNS))
    start = time.process_time()
    result = krun.run_rover(*inputs, samples)
    cpu_s = time.process_time() - start
    return cpu_s, int(result.steps), float(result.time_s), STATUS_TEXT[int(result.status)]


def spread(values):
    return f"{min(values):.1f}-{max(values):.1f}"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--peer", required=True, help="the peer's checkout (its repository root)")
    parser.add_argument("--peer-python", required=True, help="the Python of the peer's environment")
    parser.add_argument("--duration", type=float, default=5.0, help="simulated seconds per run [s]")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--repeats", type=int, default=3, help="sandsteer runs per integration and round")
    args = parser.parse_args()
    if not os.path.isfile(os.path.join(args.peer, "simulator.py")):
        sys.exit(f"--peer {args.peer}: no simulator.py there (give the drfm-simulation checkout's root)")
    if args.rounds < 3:
        print("note: fewer than 3 rounds; the medians are not robust")

    prepared, triangles, compile_s = prepare_ours(args.duration)
    peer_rows, ours_rows = [], {name: [] for name in OURS}
    for k in range(args.rounds):
        load = os.getloadavg()[0]
        peer = run_peer(args.peer, args.peer_python, args.duration)
        peer_rows.append((load, peer))
        line = (f"round {k + 1}: load {load:5.2f}  peer {1e6 * peer['cpu_s'] / peer['steps']:7.0f} us CPU/step "
                f"(own timing median {1e6 * peer['own_step_median_s']:.0f} us wall)")
        for name, (inputs, n_samples) in prepared.items():
            runs = [run_ours(inputs, n_samples) for _ in range(args.repeats)]
            cpu_s = statistics.median(r[0] for r in runs)
            _, steps, sim_s, status = runs[0]
            ours_rows[name].append((cpu_s, steps, sim_s, status))
            line += f"  {name} {1e6 * cpu_s / steps:5.0f} us/step ({status})"
        print(line, flush=True)

    peer = peer_rows[-1][1]
    peer_step = [p["cpu_s"] / p["steps"] for _, p in peer_rows]
    peer_sim = [p["cpu_s"] / (p["steps"] * p["dt_s"]) for _, p in peer_rows]
    print()
    print(f"peer: UPM drfm-simulation at {args.peer}, step {1e3 * peer['dt_s']:g} ms, "
          f"{peer['triangles_left']} / {peer['triangles_right']} triangles per wheel (left / right mesh), "
          f"{peer['steps']} steps per run; Python {peer['python']}, numpy {peer['numpy']}, numba {peer['numba']}; "
          f"warm-up ({PEER_WARM_S:g} s simulated, compile or cache load) {peer_rows[0][1]['warm_cpu_s']:.1f} s CPU "
          f"in round 1, not counted; its run travelled {peer['distance_m']:.3f} m")
    print(f"sandsteer: G3, default wheel, {triangles} triangles per wheel; Python {sys.version.split()[0]}, "
          f"numpy {np.__version__}, numba {numba.__version__}; compile (or cache load) {compile_s:.1f} s, not counted")
    try:
        from sandsteer.integration import DEFAULT_INTEGRATION
        print(f"sandsteer.integration.DEFAULT_INTEGRATION here: {DEFAULT_INTEGRATION}")
    except ImportError:
        print("sandsteer.integration does not exist on this checkout (default still the 2 ms semi-implicit step)")
    print(f"{args.duration:g} s simulated per run, {args.rounds} alternated rounds (sandsteer: median of "
          f"{args.repeats} runs per round); 1-min load per round: "
          + ", ".join(f"{load:.2f}" for load, _ in peer_rows) + f" on {os.cpu_count()} CPUs")
    print()
    print(f"{'':14s} {'step':>6s} {'steps':>6s} {'us CPU/step':>12s} {'ms CPU/sim s':>13s} "
          f"{'peer/this per step':>22s} {'peer/this per sim s':>22s}")
    print(f"{'peer (UPM)':14s} {1e3 * peer['dt_s']:4g}ms {peer['steps']:6d} {1e6 * statistics.median(peer_step):12.0f} "
          f"{1e3 * statistics.median(peer_sim):13.1f} {'1':>22s} {'1':>22s}")
    for name, rows in ours_rows.items():
        per_step = [cpu / steps for cpu, steps, _, _ in rows]
        per_sim = [cpu / sim_s for cpu, _, sim_s, _ in rows]
        r_step = [p / o for p, o in zip(peer_step, per_step)]
        r_sim = [p / o for p, o in zip(peer_sim, per_sim)]
        dt_ms = 1e3 * OURS[name][0]
        print(f"{name:14s} {dt_ms:4g}ms {rows[0][1]:6d} {1e6 * statistics.median(per_step):12.0f} "
              f"{1e3 * statistics.median(per_sim):13.1f} "
              f"{statistics.median(r_step):8.1f}x ({spread(r_step):>10s}) "
              f"{statistics.median(r_sim):8.1f}x ({spread(r_sim):>10s})")
    print("\nratios: median over rounds of the per-round ratio (range in brackets); issue 13's goal is >= 100x "
          "the peer per simulated second")
    own = [p["own_step_median_s"] for _, p in peer_rows]
    cpu_wall = [p["cpu_s"] / p["wall_s"] for _, p in peer_rows]
    print(f"peer's own step timing (timing_data, wall clock): median {1e6 * statistics.median(own):.0f} us per step; "
          f"its runs got {100 * min(cpu_wall):.0f}-{100 * max(cpu_wall):.0f} % of a CPU")


if __name__ == "__main__":
    main()
