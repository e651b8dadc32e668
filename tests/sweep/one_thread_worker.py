"""Worker functions for the test that a sweep's pool process runs one BLAS thread (imported by
spawned processes, so they live in a module of their own; standard library only, so that
importing this module loads no NumPy)."""

import os
import sys

#: What :func:`init` saw: NumPy already loaded?, and the thread variables then.
SEEN = {}


def init(names):
    SEEN["numpy_loaded"] = "numpy" in sys.modules
    SEEN["environ"] = {name: os.environ.get(name) for name in names}


def seen():
    return dict(SEEN)
