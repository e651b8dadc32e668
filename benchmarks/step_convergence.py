"""Convergence of larger time steps (SPEC §5 "Step size"): each run against the same run at
dt = 0.25 ms with no contact remedy, and its cost against today's default (2 ms + 10 ms
low-pass) measured in the same process.

    nice python benchmarks/step_convergence.py --cases G3 G6 --models drfm \\
        --configs 2:10:semi 5:10:semi 5:0:li:8:run 5:0:li:8:coarse [--refs /tmp/step_refs.json] \\
        [--baseline ''] [--json rows.jsonl]
    python benchmarks/step_convergence.py --table rows.jsonl    # the rows as a Markdown table

A config is ``dt_ms:filter_ms:integrator[:jacobian_every[:jacobian_mesh]]`` (integrator
``semi``: semi-implicit Euler; ``li``: the linearly implicit Euler of
``kernels.rover.linearly_implicit_euler``; jacobian_mesh ``run`` (the default of this script,
the run's own mesh) or ``coarse`` (the wheel at a quarter of its triangles,
``rover.simulate.probe_wheels``, the simulator's default) for the Jacobian's probes). Reference runs (about 140,000 steps each on the
default wheel) are computed once and cached in the --refs file, keyed by case, model and wheel
(not by the code: a cache made before a change of the model is stale; give another file).
SPEC §5 asks for eps_RMS within 1 % and both E_dist within 0.3 % of the reference; the table
marks a deviation beyond that with '!'. Cost: wall time per simulated second relative to the
baseline config run once per case in the same process (noisy on a shared machine; see
benchmarks/step_cost.py for alternated rounds), and sand-wrench evaluations per simulated
second (four wheels each, on whichever mesh; the baseline makes 500).
"""

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src"))

from sandsteer.geometry.wheels import SpiralWheel  # noqa: E402
from sandsteer.rover.simulate import GROUPS, Command, SimulationSettings, prepare_wheels, simulate  # noqa: E402
from sandsteer.rover.spec import RoverSpec  # noqa: E402
from sandsteer.task import ArcTask  # noqa: E402
from sandsteer.terrain.media import PRESETS  # noqa: E402

#: radius [m], command, duration [s] (None: the default T_max, stopping at the sector).
CASES = {g: (r, Command(s, rpm), None) for g, (r, s, rpm) in GROUPS.items()}
# slow wheels, where the sensitivity k m g / |v| grows (SPEC §5): a sweep's ratios near 0.1
CASES["LS1"] = (0.6, Command.from_ratios((0.0, 0.0), (1.2, 0.1, 1.1)), 20.0)  # rear-left at 0.6 RPM
CASES["LS2"] = (0.6, Command.from_ratios((7.0, 12.0), (0.1, 0.1, 0.1)), 20.0)  # three wheels at 0.6 RPM
KEYS = ("eps_rms_m", "e_dist_elec_J_per_m", "e_dist_mech_J_per_m")
TOLERANCE = {"eps_rms_m": 0.01, "e_dist_elec_J_per_m": 0.003, "e_dist_mech_J_per_m": 0.003}
WHEELS = {"default": RoverSpec(), "coarse": RoverSpec(wheel=SpiralWheel(segment_mm=3.0, slices=8))}


def parse_config(text):
    parts = text.split(":")
    dt_ms, filter_ms, integrator = float(parts[0]), float(parts[1]), parts[2]
    every = int(parts[3]) if len(parts) > 3 else 1
    mesh = parts[4] if len(parts) > 4 else "run"
    return dt_ms, filter_ms, integrator, every, mesh


def settings_for(config, model, duration):
    dt_ms, filter_ms, integrator, every, mesh = config
    extra = {"integrator": "semi-implicit", "jacobian_every": 1}
    if integrator != "semi":
        extra = {"integrator": {"li": "linearly-implicit"}.get(integrator, integrator), "jacobian_every": every,
                 "jacobian_mesh": mesh}
    return SimulationSettings(dt_s=dt_ms * 1e-3, contact_filter_s=filter_ms * 1e-3, model=model,
                              duration_s=duration, stop_at_sector=duration is None, **extra)


def run(rover, wheels, case, settings):
    radius, command, _ = CASES[case]
    start = time.perf_counter()
    s = simulate(rover, PRESETS["quartz_sand"], command, ArcTask(radius), settings, wheels=wheels).summary
    s["wall_total_s"] = time.perf_counter() - start
    return s


def markdown_table(rows):
    """A Markdown table of --json rows: one line per case and model, one column per config
    (in the order first seen), each cell eps_RMS / E_dist electrical / E_dist mechanical
    deviation in % ('!' beyond SPEC §5's tolerance; "chatter" etc. for a failed run); the last
    line the wrench evaluations per simulated second. A config measured twice keeps its last row."""
    configs, runs, cells, evals = [], [], {}, {}
    for r in rows:
        run_name = f"{r['case']} {r['model']}"
        configs += [r["config"]] if r["config"] not in configs else []
        runs += [run_name] if run_name not in runs else []
        if r["status"] != "ok":
            cells[run_name, r["config"]] = r["status"].split(":")[-1].strip().split()[-1]
        else:
            cells[run_name, r["config"]] = " / ".join(
                f"{100 * r['dev'][k]:+.2f}" + ("!" if not abs(r["dev"][k]) <= TOLERANCE[k] else "") for k in KEYS)
            evals[r["config"]] = r["evals_per_s"]
    lines = ["| run | " + " | ".join(configs) + " |", "|---" * (len(configs) + 1) + "|"]
    lines += [f"| {n} | " + " | ".join(cells.get((n, c), "") for c in configs) + " |" for n in runs]
    lines.append("| wrench evaluations per simulated s | " + " | ".join(f"{evals.get(c, float('nan')):.0f}"
                                                                       for c in configs) + " |")
    return "\n".join(lines)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="+", default=["G3", "G6"])
    parser.add_argument("--models", nargs="+", default=["drfm"])
    parser.add_argument("--wheel", choices=sorted(WHEELS), default="default")
    parser.add_argument("--configs", nargs="*", default=[])
    parser.add_argument("--baseline", default="2:10:semi", help="cost reference config ('' for none)")
    parser.add_argument("--refs", default="/tmp/step_refs.json")
    parser.add_argument("--ref-dt-ms", type=float, default=0.25,
                        help="step of the reference runs (SPEC §5: 0.25 ms; smaller where that one chatters)")
    parser.add_argument("--json", help="append every row as a JSON line to this file")
    parser.add_argument("--table", metavar="JSONL", help="print the rows of a --json file as a Markdown table and exit")
    args = parser.parse_args()
    if args.table:
        print(markdown_table([json.loads(line) for line in open(args.table) if line.strip()]))
        return
    rover = WHEELS[args.wheel]
    wheels = prepare_wheels(rover)
    refs = json.loads(open(args.refs).read()) if os.path.exists(args.refs) else {}
    base_config = parse_config(args.baseline) if args.baseline else None
    for model in args.models:
        for case in args.cases:
            duration = CASES[case][2]
            key = f"{case}/{model}/{args.wheel}" + ("" if args.ref_dt_ms == 0.25 else f"/{args.ref_dt_ms:g}ms")
            if key not in refs:
                ref_settings = SimulationSettings(dt_s=args.ref_dt_ms * 1e-3, contact_filter_s=0.0, integrator="semi-implicit",
                                                  jacobian_every=1, model=model, duration_s=duration,
                                                  stop_at_sector=duration is None)
                s = run(rover, wheels, case, ref_settings)
                refs[key] = {k: s[k] for k in KEYS + ("status", "sim_time_s", "steps", "wall_time_s", "completed")}
                current = json.loads(open(args.refs).read()) if os.path.exists(args.refs) else {}
                current[key] = refs[key]
                with open(args.refs, "w") as f:
                    f.write(json.dumps(current, indent=1))
                print(f"reference {key}: {refs[key]}", flush=True)
            ref = refs[key]
            b = run(rover, wheels, case, settings_for(base_config, model, duration)) if args.configs and base_config else None
            for text in args.configs:
                config = parse_config(text)
                s = run(rover, wheels, case, settings_for(config, model, duration))
                devs = {k: (s[k] / ref[k] - 1.0) if s[k] is not None and ref[k] else float("nan") for k in KEYS}
                marks = {k: "!" if not abs(devs[k]) <= TOLERANCE[k] else " " for k in KEYS}
                cost = (s["wall_time_s"] / s["sim_time_s"]) / (b["wall_time_s"] / b["sim_time_s"]) if b else float("nan")
                evals = s.get("wrench_evaluations", s["steps"]) / s["sim_time_s"]
                print(f"{key:22s} {text:18s} {s['status'][:14]:14s} "
                      + " ".join(f"{k.split('_')[0] if k == 'eps_rms_m' else k[7:11]} {100 * devs[k]:+7.3f}%{marks[k]}"
                                 for k in KEYS)
                      + f"  cost {cost:.3f}x  evals/s {evals:.0f}  steps {s['steps']}", flush=True)
                if args.json:
                    with open(args.json, "a") as f:
                        f.write(json.dumps({"case": case, "model": model, "wheel": args.wheel, "config": text,
                                            "status": s["status"], "dev": devs, "cost": cost, "evals_per_s": evals,
                                            "steps": s["steps"], "ref_status": ref["status"]}) + "\n")


if __name__ == "__main__":
    main()
