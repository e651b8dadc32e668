"""Steering sweeps (SPEC §7, Algorithm 1): parameter space and Sobol design (space), the
sweep's configuration (config), one run as a result row (context), running a sweep (run) on an
executor chosen by name (executors: local, dask), its progress line (progress), the resumable
results store (store) and the worker's tie to its parent (lifeline)."""
