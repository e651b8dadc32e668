"""Issue 16's robustness measurement (README, "Closed-loop arc following"): per radius, strategy
and controller one Sobol sweep of the same size, its optimum selected, then ``sandsteer
robustness`` on the FS and DS optima of each radius and controller at every plant scale.

    python benchmarks/robustness.py [--samples 32] [--radii 0.45 0.6 0.9] [--scales 0.7 1.0 1.3]
        [--strategies fs ds] [--controllers arc none] [--jobs 2] [--out robust-runs]
        [-- EXTRA SWEEP FLAGS ...]

Each sweep: ``optimize --samples N --prune --eps-acc-rel 0.1 --workers 1 --controller C``
(pruned at 10 % of R), then selected at 2 % of R (closed loop) or 5 % (open loop), else at the
next looser threshold (5 %, 10 %: ``select`` keeps the previous, looser selection when none is
feasible); ``--jobs`` sweeps run at a time. Then per radius and controller ``robustness`` of
the FS and DS folders together (which gives the FS-over-DS saving) into OUT/robust_rR_C/, and
all rows in OUT/robustness_all.csv. A folder that resumes is not run again, so a stopped
measurement continues. Flags after ``--`` go to every ``optimize`` (a smoke run: ``--
--wheel smooth --duration 2``). The README's table is ``--samples 32`` with the defaults (the
shell scripts this replaces took 26 minutes for its twelve sweeps, two at a time, at load 1-2);
each step prints its wall time and the machine's load.
"""

import argparse
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

#: The selection thresholds (fractions of R) tried in turn, tightest first.
THRESHOLDS = {"arc": ("0.02", "0.05"), "none": ("0.05", "0.1")}


def sandsteer(*args):
    """Run ``python -m sandsteer ARGS``; (exit status, wall seconds, last line of stderr)."""
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "sandsteer", *map(str, args)], capture_output=True, text=True)
    lines = done.stderr.strip().splitlines()
    return done.returncode, time.perf_counter() - start, lines[-1] if lines else ""


def load():
    return f"load {os.getloadavg()[0]:.1f}"


def sweep(out, radius, strategy, controller, samples, extra):
    folder = out / f"r{radius}_{strategy}_{controller}"
    code, wall, last = sandsteer("optimize", "--radius", radius, "--strategy", strategy, "--samples", samples,
                                 "--prune", "--eps-acc-rel", "0.1", "--workers", "1", "--controller", controller,
                                 "--no-figures", "--out", folder, *extra)
    if code not in (0, 3):
        sys.exit(f"optimize {folder}: exit {code}: {last}")
    chosen = "0.1" if code == 0 else None
    for rel in THRESHOLDS[controller]:
        if sandsteer("select", folder, "--eps-acc-rel", rel, "--no-figures")[0] == 0:
            chosen = rel
            break
    print(f"sweep {folder.name}: {wall:.0f} s wall ({load()}), optimum at eps_acc "
          f"{'none' if chosen is None else f'{100 * float(chosen):g} % of R'}", flush=True)
    return folder


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    extra = argv[argv.index("--") + 1:] if "--" in argv else []
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--samples", type=int, default=32)
    p.add_argument("--radii", nargs="+", default=["0.45", "0.6", "0.9"])
    p.add_argument("--scales", nargs="+", default=["0.7", "1.0", "1.3"])
    p.add_argument("--strategies", nargs="+", choices=("fs", "ds"), default=["fs", "ds"])
    p.add_argument("--controllers", nargs="+", choices=("arc", "none"), default=["arc", "none"])
    p.add_argument("--jobs", type=int, default=2, help="sweeps at a time (each on one worker)")
    p.add_argument("--out", type=Path, default=Path("robust-runs"))
    args = p.parse_args(argv[:argv.index("--")] if "--" in argv else argv)
    args.out.mkdir(parents=True, exist_ok=True)
    print(f"robustness: {args.samples} samples, R {' '.join(args.radii)} m, scales {' '.join(args.scales)}, "
          f"into {args.out} ({load()})", flush=True)
    plan = [(r, s, c) for r in args.radii for c in args.controllers for s in args.strategies]
    with ThreadPoolExecutor(args.jobs) as pool:
        folders = dict(zip(plan, pool.map(lambda key: sweep(args.out, *key, args.samples, extra), plan)))
    import pandas as pd

    tables = []
    for radius in args.radii:
        for controller in args.controllers:
            out = args.out / f"robust_r{radius}_{controller}"
            dirs = [folders[radius, s, controller] for s in args.strategies]
            code, wall, last = sandsteer("robustness", *dirs, "--plant-scale", *args.scales, "--out", out)
            if code not in (0, 3):
                sys.exit(f"robustness {out}: exit {code}: {last}")
            print(f"robustness R {radius} {controller}: {wall:.0f} s wall ({load()})", flush=True)
            print((out / "robustness.md").read_text(encoding="utf-8"), flush=True)
            tables.append(pd.read_csv(out / "robustness.csv"))
    pd.concat(tables, ignore_index=True).to_csv(args.out / "robustness_all.csv", index=False)
    print(f"written {args.out / 'robustness_all.csv'}")


if __name__ == "__main__":
    main()
