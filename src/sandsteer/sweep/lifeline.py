"""The first thing a sweep worker process does: tie its life to its parent's.

A spawned worker imports sandsteer (NumPy, SciPy, Numba, the kernels) for seconds before it
runs anything, and a parent killed outright (SIGKILL) cannot stop it. So the pool's initializer
is :func:`start` of this module, which imports only the standard library: it asks Linux to kill
the worker when its parent dies (``prctl(PR_SET_PDEATHSIG)``), checks that the parent is still
the one that started it (it may have died before that request), imports and runs the real
initializer, and checks again. A watcher thread covers other systems. The parent's pid comes
from the parent itself: after a parent's death ``os.getppid()`` names whoever adopted the
orphan, so a worker that asked only once its imports were done took its adopter for its parent.

Before those imports it also sets the BLAS and OpenMP pools to one thread
(:data:`ONE_THREAD`), read once, when NumPy loads its BLAS: a sweep runs one worker per core,
and on a busy machine a product's extra threads made it up to 40x slower. Thread counts do not
change the results (each output of the products here is one dot product of three numbers,
whatever thread computes it; a sweep's rows are the same bits either way). Dask's nanny sets the
same variables for the workers it starts (``distributed.nanny.pre-spawn-environ``).
"""

import ctypes
import importlib
import os
import signal
import sys
import threading
import time

PR_SET_PDEATHSIG = 1  # linux/prctl.h

#: The environment a worker sets before it imports NumPy: one BLAS / OpenMP thread.
ONE_THREAD = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def start(parent_pid, init_name, *init_args):
    """Tie this process to ``parent_pid``, set :data:`ONE_THREAD`, then call the initializer
    ``init_name`` ("package.module:function") with ``init_args``."""
    # Ctrl-C is the parent's to handle (it stops the workers); a worker never prints a traceback
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    os.environ.update(ONE_THREAD)
    leave_with(parent_pid)
    module, _, name = init_name.partition(":")
    init = getattr(importlib.import_module(module), name)
    _leave_if_orphaned(parent_pid)
    init(*init_args)


def leave_with(parent_pid):
    """End this process (at once, with nothing to save: a worker's results are its parent's to
    store) when the process ``parent_pid`` that started it ends, or has ended already."""
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):
            pass  # no prctl: the watcher below still notices within a second
    _leave_if_orphaned(parent_pid)  # died before the request: no signal is coming

    def watch():
        while os.getppid() == parent_pid:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="sandsteer-lifeline").start()


def _leave_if_orphaned(parent_pid):
    if os.getppid() != parent_pid:
        os._exit(1)
