"""The one place that sets how sandsteer's kernels are compiled.

Every kernel is decorated with :func:`jit`; no kernel repeats Numba keyword arguments.
``cache=True`` keeps compiled machine code next to the sources, so a CLI call pays the
compilation once per installation rather than once per process. Setting the standard
``NUMBA_DISABLE_JIT=1`` runs every kernel as plain Python (tooling only: same physics).
"""

from numba import njit

#: Options shared by every compiled kernel. ``fastmath`` stays off so that results are
#: bit-reproducible and comparable to the NumPy reference at 1e-9 relative.
JIT_OPTIONS = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}


def jit(function):
    """Compile ``function`` with :data:`JIT_OPTIONS`."""
    return njit(**JIT_OPTIONS)(function)


def jit_inline(function):
    """Compile a small helper that is inlined into its callers at Numba's IR level: a real
    call would pass (and reference-count) every array argument on every triangle."""
    return njit(inline="always", **JIT_OPTIONS)(function)
