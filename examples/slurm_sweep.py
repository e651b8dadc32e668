"""A sandsteer sweep on a SLURM cluster, with the Dask workers started by dask-jobqueue.

    pip install "sandsteer[slurm]"      # once, into an environment every node can see
    python examples/slurm_sweep.py --jobs 8 --cores 16 --memory 32GB --walltime 04:00:00 -- \\
        --radius 0.6 --samples 8000 --prune --out sweeps/r060

Run it on a node that can submit jobs (the login node, or inside a small job of its own).
Everything after ``--`` goes to ``sandsteer optimize``. The script starts a Dask scheduler
here and asks SLURM for ``--jobs`` jobs of ``--cores`` worker processes each, one thread per
process, since the simulation is single-threaded. It then runs the sweep through
``--scheduler``. Workers join as their jobs start, and the runs wait in the scheduler until
then. The results are written here, by the client: the worker nodes need sandsteer installed
but not the output folder. Stop the script (Ctrl-C) or lose a job, and the store stays
consistent; run it again and it resumes.
"""

import argparse
import subprocess
import sys


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    ours, rest = (argv[:argv.index("--")], argv[argv.index("--") + 1:]) if "--" in argv else (argv, [])
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                     epilog="arguments after -- go to sandsteer optimize")
    parser.add_argument("--jobs", type=int, default=4, help="SLURM jobs to start (default 4)")
    parser.add_argument("--cores", type=int, default=16, help="cores per job, one worker process each (default 16)")
    parser.add_argument("--memory", default="32GB", help="memory per job (default 32GB; a worker needs < 0.5 GB)")
    parser.add_argument("--walltime", default="04:00:00", help="time limit per job (default 04:00:00)")
    parser.add_argument("--queue", help="SLURM partition")
    parser.add_argument("--account", help="SLURM account")
    parser.add_argument("--interface", help="network interface the workers reach the scheduler on (e.g. ib0)")
    args = parser.parse_args(ours)
    if not rest:
        parser.error("give the sweep after --, e.g. -- --radius 0.6 --out sweeps/r060")
    try:
        from dask_jobqueue import SLURMCluster
    except ImportError:
        print("slurm_sweep: needs dask-jobqueue (pip install 'sandsteer[slurm]')", file=sys.stderr)
        return 2
    cluster = SLURMCluster(cores=args.cores, processes=args.cores, memory=args.memory, walltime=args.walltime,
                           queue=args.queue, account=args.account, interface=args.interface,
                           python=sys.executable, scheduler_options={"dashboard_address": None})
    try:
        cluster.scale(jobs=args.jobs)
        command = [sys.executable, "-m", "sandsteer", "optimize", "--scheduler", cluster.scheduler_address, *rest]
        return subprocess.call(command)
    except KeyboardInterrupt:
        return 130
    finally:
        try:
            cluster.close()
        except Exception as exc:  # noqa: BLE001 - the sweep's status matters more than a failed cleanup
            print(f"slurm_sweep: closing the cluster: {type(exc).__name__}: {exc}", file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
