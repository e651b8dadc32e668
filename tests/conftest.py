"""The order in which the test files run: the longest first.

The README's test command runs the files on every core (pytest-xdist, ``-n auto --dist loadfile``
in pyproject.toml), a whole file to one process. ``--no-loadscope-reorder`` hands the files out in
the order collected here; xdist's default order, by number of tests, put the longest files
(each with few tests: the Dask clusters, the G1-G6 runs, the report) last, so one core worked
on alone at the end. Collected by hand, each file's tests keep their order; with ``-n 0`` only
the order of the files changes."""

#: By their CPU time (measured with -n 0, the processes each file starts included), longest
#: first; every other file (each under about 10 s) follows in the order collected.
LONGEST_FIRST = (
    "tests/sweep/test_cluster.py",
    "tests/physics/test_cache_bits.py",
    "tests/report/test_report.py",
    "tests/physics/test_quadrature.py",
    "tests/regression/test_groups.py",
    "tests/physics/test_clipped_any_state.py",
    "tests/unit/test_wheels.py",
    "tests/physics/test_rover.py",
    "tests/physics/test_resolution.py",
    "tests/sweep/test_sweep_cli.py",
    "tests/sweep/test_store_safety.py",
    "tests/physics/test_rover_step.py",
    "tests/sweep/test_sweep.py",
    "tests/unit/test_cli.py",
    "tests/unit/test_simulate_cli.py",
    "tests/physics/test_kernel_vs_reference.py",
    "tests/experiments/test_experiments.py",
)


def pytest_collection_modifyitems(session, config, items):
    rank = {path: i for i, path in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.nodeid.split("::", 1)[0], len(rank)))
