"""Speed of a sweep: runs per minute, the projected time of the study's 8,000 runs, the scaling
from 1 to 2 workers, the Dask executor against the local one, and peak memory, measured in the
same run.

    python benchmarks/sweep.py                      # 256 FS runs, R = 0.6 m, default wheel, --prune
    python benchmarks/sweep.py --samples 32 --scaling-samples 8
    python benchmarks/sweep.py --skip-sweep --skip-scaling --dask-samples 64 --repeat 2

The sweep uses the default spiral wheel and the default T_max (twice the no-slip arc time), with
pruning at eps_acc = 0.05 R unless --no-prune. Scaling runs the first --scaling-samples runs of
the same design once with 1 worker (in this process, kernels loaded first) and once with 2.
Peak memory of the main sweep: the largest resident set of the parent plus that of the largest
worker times the number of workers (an upper bound). Dask: the first --dask-samples runs of the
design on the local executor with 2 processes and on a 2-process Dask LocalCluster, alternated
--repeat times; the cluster's start is timed apart (it is paid once per session, not per sweep),
the local pool's start is inside its sweep.
"""

import argparse
import os
import resource
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from sandsteer.sweep.config import SweepConfig
from sandsteer.sweep.context import RunContext
from sandsteer.sweep.executors.local import LocalExecutor
from sandsteer.sweep.run import run_sweep


def _sweep(config, workers, executor=None):
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        store = run_sweep(config, os.path.join(tmp, "sweep"), progress=False,
                          executor=executor or LocalExecutor(workers))
        wall = time.perf_counter() - start
        results = store.results()
    return wall, results


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=256)
    parser.add_argument("--scaling-samples", type=int, default=32)
    parser.add_argument("--radius", type=float, default=0.6)
    parser.add_argument("--no-prune", action="store_true")
    parser.add_argument("--skip-sweep", action="store_true", help="skip the main sweep")
    parser.add_argument("--skip-scaling", action="store_true", help="skip the 1-to-2-worker scaling")
    parser.add_argument("--dask-samples", type=int, default=48, help="runs of the Dask comparison (0: skip it)")
    parser.add_argument("--repeat", type=int, default=1, help="alternations of local and Dask")
    args = parser.parse_args()
    prune = 0.0 if args.no_prune else 0.05 * args.radius
    config = SweepConfig(args.radius, samples=args.samples, prune_eps_m=prune)
    if not args.skip_sweep:
        _main_sweep(args, config, prune)
    if not args.skip_scaling:
        _scaling(args, config)
    if args.dask_samples:
        _dask(args, config)


def _dask(args, config):
    from dataclasses import replace

    from sandsteer.sweep.executors.dask import DaskExecutor

    small = replace(config, samples=args.dask_samples)
    start = time.perf_counter()
    with DaskExecutor.local(2) as dask:
        started = time.perf_counter() - start
        local_walls, dask_walls = [], []
        for _ in range(args.repeat):
            wall, local = _sweep(small, 2)
            local_walls.append(wall)
            wall, remote = _sweep(small, 2, executor=dask)
            dask_walls.append(wall)
            same = local.drop(columns="wall_time_s").equals(remote.drop(columns="wall_time_s"))
    n = args.dask_samples
    local_rate = n * 60.0 / min(local_walls)
    dask_rate = n * 60.0 / min(dask_walls)
    print(f"dask        first {n} runs, 2 processes, best of {args.repeat}: local executor "
          f"{min(local_walls):.1f} s = {local_rate:.1f} runs/min, Dask LocalCluster {min(dask_walls):.1f} s = "
          f"{dask_rate:.1f} runs/min -> {100.0 * dask_rate / local_rate:.0f} % of local "
          f"(cluster start {started:.1f} s, not included); same table: {same}")


def _scaling(args, config):
    from dataclasses import replace

    k = min(args.scaling_samples, args.samples)
    small = replace(config, samples=k)
    # load the compiled kernels in this process first, as any CLI run does in well under a
    # second from the cache: the 1-worker sweep runs in this process
    RunContext(replace(small, duration_s=0.01)).run(0, [0.0, 0.0, 1.0, 1.0, 1.0])
    one, _ = _sweep(small, 1)
    two, _ = _sweep(small, 2)
    print(f"scaling     first {k} runs: 1 worker {one:.1f} s, 2 workers {two:.1f} s -> {one / two:.2f}x")


def _main_sweep(args, config, prune):
    wall, results = _sweep(config, 2)
    rate = len(results) / wall * 60.0
    statuses = results["status"].value_counts().to_dict()
    steps = results["steps"].sum()
    print(f"sweep       {len(results)} FS runs at R = {args.radius:g} m, default wheel, default T_max, "
          f"prune {'off' if not prune else f'at {1e3 * prune:.0f} mm'}, 2 workers")
    print(f"            statuses {statuses}; mean simulated {results['sim_time_s'].mean():.1f} s per run")
    print(f"wall        {wall:.1f} s = {rate:.1f} runs/min; {1e6 * results['wall_time_s'].sum() / steps:.0f} us per step "
          f"inside runs; projected 8,000 runs: {8000 / rate:.0f} min ({8000 / rate / 60:.1f} h)")
    # measured before anything runs in this process: the parent of a 2-worker sweep only
    # schedules and stores
    parent = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    child = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    print(f"memory      peak resident: parent {parent:.0f} MB, largest worker {child:.0f} MB; "
          f"whole sweep at most {parent + 2 * child:.0f} MB")


if __name__ == "__main__":
    main()
