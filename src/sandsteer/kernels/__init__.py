"""Numba kernels: arrays and floats in SI units, no records, no I/O (STYLE §1).

Numba's on-disk cache (``cache=True``) checks only the file that defines a kernel, but a kernel
inlines and calls code from the other kernel files: ``run_rover`` in rover.py carries the
wrench of wrench.py inside it. After one of those files changes, a cached ``run_rover`` would
still run the old wrench. So the kernels' cache is tied to all of their sources at once: on
import, a digest of every kernel file is compared with the one stored beside the cache, and a
mismatch clears the cache before anything loads from it.
"""

import hashlib
from pathlib import Path

_HERE = Path(__file__).resolve().parent
_STAMP = "sources.sha256"


def tie_cache_to_sources(folder=_HERE):
    """Clear Numba's cache files in ``folder``/__pycache__ unless they were written for the
    very same ``*.py`` sources of ``folder`` (a SHA-256 over names and contents)."""
    folder = Path(folder)
    digest = hashlib.sha256()
    for source in sorted(folder.glob("*.py")):
        digest.update(source.name.encode())
        digest.update(source.read_bytes())
    cache = folder / "__pycache__"
    stamp = cache / _STAMP
    try:
        if stamp.exists() and stamp.read_text() == digest.hexdigest():
            return
        for stale in list(cache.glob("*.nbi")) + list(cache.glob("*.nbc")):
            stale.unlink(missing_ok=True)
        cache.mkdir(exist_ok=True)
        stamp.write_text(digest.hexdigest())
    except OSError:
        pass  # a read-only installation: Numba then caches elsewhere or not at all


tie_cache_to_sources()
