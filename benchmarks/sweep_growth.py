"""Growing a sweep (issue 13, "Growable sweeps"), checked end to end, and peak memory at two sizes.

    python benchmarks/sweep_growth.py                          # 16 -> 32 runs, cheap settings
    python benchmarks/sweep_growth.py --samples 512 --full     # the issue's 512 -> 1,024, default wheel

Runs an N-run FS sweep at R = 0.6 m into a folder, grows the same folder to 2N runs, and runs a
fresh 2N-run sweep in another folder; prints whether (1) every file the N-run sweep stored is
byte-identical after the growth, (2) the grown folder stores exactly 2N distinct runs and (3)
its table equals the fresh sweep's (every column but the wall and compile times, which are
measurements). By default the runs are cheap (the smooth wheel, T_max 2 s): they show the
mechanism, not the study's numbers; ``--full`` takes the default wheel and T_max with
``--prune`` at 0.05 R. Then the peak resident memory of an N-run and a 4N-run sweep, each in a
fresh process (parent and largest worker), to show that it does not grow with the runs.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src"))

from sandsteer.geometry.wheels import SmoothWheel  # noqa: E402
from sandsteer.rover.spec import RoverSpec  # noqa: E402
from sandsteer.sweep.config import SweepConfig  # noqa: E402
from sandsteer.sweep.executors.local import LocalExecutor  # noqa: E402
from sandsteer.sweep.run import run_sweep  # noqa: E402

#: Columns that are measurements of the machine, not results of the run.
TIMINGS = ("wall_time_s", "compile_time_s")


def config_for(samples, full):
    if full:
        return SweepConfig(0.6, samples=samples, prune_eps_m=0.03)
    return SweepConfig(0.6, samples=samples, rover=RoverSpec(wheel=SmoothWheel()), duration_s=2.0)


def _files(folder):
    return {p.relative_to(folder): p.read_bytes() for p in sorted(Path(folder).rglob("*"))
            if p.is_file() and p.name != ".lock"}


def _table(store):
    results = store.results()
    results = results.drop(columns=[c for c in TIMINGS if c in results.columns])
    return results.sort_values("run_id").reset_index(drop=True)


def growth(n, full, workers):
    with tempfile.TemporaryDirectory() as tmp:
        grown_dir, fresh_dir = os.path.join(tmp, "grown"), os.path.join(tmp, "fresh")
        executor = LocalExecutor(workers)
        start = time.perf_counter()
        run_sweep(config_for(n, full), grown_dir, progress=False, executor=executor)
        before = _files(os.path.join(grown_dir, "results"))
        grown = run_sweep(config_for(2 * n, full), grown_dir, progress=False, executor=executor)
        after = _files(os.path.join(grown_dir, "results"))
        fresh = run_sweep(config_for(2 * n, full), fresh_dir, progress=False, executor=executor)
        wall = time.perf_counter() - start
        kept = all(after.get(name) == data for name, data in before.items())
        table, fresh_table = _table(grown), _table(fresh)
        distinct = table["run_id"].nunique() == len(table) == 2 * n
        same = table.equals(fresh_table)
        settings = "default wheel, default T_max, prune 0.05 R" if full else "smooth wheel, T_max 2 s"
        print(f"growth      {n} -> {2 * n} runs ({settings}, "
              f"{workers} workers, {wall:.0f} s): the first {n} runs' {len(before)} files byte-identical: {kept}; "
              f"{len(table)} runs stored, distinct: {distinct}; equals a fresh {2 * n}-run sweep: {same}")
        return kept and distinct and same


_MEMORY = """
import json, resource, sys, tempfile
sys.path.insert(0, {src!r}); sys.path.insert(0, {here!r})
from sweep_growth import config_for
from sandsteer.sweep.executors.local import LocalExecutor
from sandsteer.sweep.run import run_sweep
with tempfile.TemporaryDirectory() as tmp:
    run_sweep(config_for({n}, {full}), tmp + "/s", progress=False, executor=LocalExecutor({workers}))
print(json.dumps([resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                  resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024]))
"""


def peak_memory_MB(n, full, workers):
    """(parent, largest worker) peak resident set [MB] of an n-run sweep in a fresh process."""
    here = os.path.dirname(os.path.abspath(__file__))
    code = _MEMORY.format(src=os.path.join(here, "..", "src"), here=here, n=n, full=full, workers=workers)
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=16, help="N: the sweep is grown from N to 2N runs")
    parser.add_argument("--full", action="store_true", help="default wheel and T_max, pruned (slow)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--skip-memory", action="store_true")
    args = parser.parse_args()
    ok = growth(args.samples, args.full, args.workers)
    if not args.skip_memory:
        for n in (args.samples, 4 * args.samples):
            parent, child = peak_memory_MB(n, args.full, args.workers)
            print(f"memory      {n} runs: peak resident parent {parent:.0f} MB, largest worker {child:.0f} MB; "
                  f"whole sweep at most {parent + args.workers * child:.0f} MB")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
