"""Numba kernels: arrays, floats and named records of them, in SI units, no I/O (STYLE §1).

Layout, lowest first (each module imports only math, numpy, numba and the ones above it):

    constants  GRAVITY_M_S2 (SPEC §5), the one definition the package uses
    jit        the one place that sets how kernels are compiled
    stress     per-element stresses of the force models (SPEC §4.1, §4.2)
    wrench     the sand's wrench on one wheel, a sum over its buried triangles (SPEC §4)
    motor      the DC gear-motor model and the drive's powers (SPEC §6)
    arc        the reference arc: swept angle, distance, points (SPEC §7)
    rover      rover_step: one step of SPEC §5 (wheel wrenches, motors, contact low-pass,
               integrator) on named records
    control    the closed-loop arc controller (issue 16): Stanley steering and the yaw-rate
               integral on the wheel speeds, with the steering's range and rate limits
    run        run_rover: the time loop (stop rules, sampling, pruning, energy sums)

Compiled code lives only here. Numba's on-disk cache (``cache=True``) checks only the file that
defines a kernel, but a kernel inlines and calls code from the other kernel files: ``run_rover``
in run.py carries ``rover_step`` of rover.py and the wrench of wrench.py inside it, so after one
of those files changes a cached ``run_rover`` would still run the old code. The cache is
therefore tied to every source of this package at once (:func:`tie_cache_to_sources`): when
this package is imported, before any kernel can load from the cache, a SHA-256 over the names
and contents of every ``*.py`` under ``kernels/`` (sub-folders included) is compared with the
one stored in each cache folder of the package, and a folder whose stamp differs loses the
cache files of this package's modules. Only that is deleted: files named after a module of
``kernels/`` with Numba's cache suffixes, in the folders where Numba caches this package (its
``__pycache__`` folders, and the folder under ``NUMBA_CACHE_DIR`` or the user-wide cache that
Numba uses when those are not writable). A jitted function placed outside ``kernels/`` would
escape the tie, and could run stale code of a kernel it calls; the layering test keeps Numba
inside ``kernels/``.
"""

import hashlib
import os
from pathlib import Path

from .constants import GRAVITY_M_S2  # noqa: F401 - the package's one gravity, re-exported

_HERE = Path(__file__).resolve().parent
_STAMP = "sources.sha256"
_CACHE_SUFFIXES = (".nbi", ".nbc")


def kernel_sources(folder=_HERE):
    """Every ``*.py`` file under ``folder``, sub-folders included, in a fixed order: all the
    code a kernel of this package can call."""
    folder = Path(folder)
    return sorted(p for p in folder.rglob("*.py") if "__pycache__" not in p.relative_to(folder).parts)


def sources_digest(folder=_HERE):
    """SHA-256 (hex) over the relative paths and contents of :func:`kernel_sources`."""
    folder = Path(folder)
    digest = hashlib.sha256()
    for source in kernel_sources(folder):
        digest.update(source.relative_to(folder).as_posix().encode())
        digest.update(b"\0")
        digest.update(source.read_bytes())
    return digest.hexdigest()


def cache_folders(folder=_HERE):
    """The folders where Numba may cache kernels defined under ``folder``: each source folder's
    ``__pycache__``, and for each the folder Numba derives under ``NUMBA_CACHE_DIR`` (when set)
    and under its user-wide cache (used when ``__pycache__`` is not writable)."""
    folder = Path(folder)
    source_dirs = sorted({p.parent for p in kernel_sources(folder)} | {folder})
    out = [d / "__pycache__" for d in source_dirs]
    out.extend(_numba_side_caches(source_dirs))
    return out


def _numba_side_caches(source_dirs):
    # Numba's own naming of a source folder's cache outside the tree (numba.core.caching:
    # UserProvidedCacheLocator, UserWideCacheLocator); internal, so a Numba that names it
    # otherwise leaves only the in-tree folders tied
    try:
        from numba.core import caching, config

        subpath = caching._CacheLocator.get_suitable_cache_subpath
        bases = [Path(caching.AppDirs(appname="numba", appauthor=False).user_cache_dir)]
    except (ImportError, AttributeError):
        return []
    if config.CACHE_DIR:
        bases.insert(0, Path(os.path.abspath(config.CACHE_DIR)))
    return [base / subpath(str(d / "__init__.py")) for base in bases for d in source_dirs]


def tie_cache_to_sources(folder=_HERE):
    """Clear the Numba cache files of ``folder``'s modules in every folder of
    :func:`cache_folders` whose stamp is not :func:`sources_digest` of ``folder``, then write
    the stamp there. Files of other names, and folders that do not exist, are left alone."""
    folder = Path(folder)
    digest = sources_digest(folder)
    stems = {p.stem for p in kernel_sources(folder)}
    for cache in cache_folders(folder):
        stamp = cache / _STAMP
        try:
            if not cache.is_dir() or (stamp.exists() and stamp.read_text() == digest):
                continue
            for entry in cache.iterdir():
                if entry.suffix in _CACHE_SUFFIXES and entry.name.split(".", 1)[0] in stems:
                    entry.unlink(missing_ok=True)
            stamp.write_text(digest)
        except OSError:
            pass  # a read-only cache: Numba cannot write there either


def _ensure_tree_cache(folder=_HERE):
    # the in-tree cache folder, and NUMBA_CACHE_DIR's when that is set, exist from the first
    # import on, so that their stamp is written before Numba fills them (a folder Numba made
    # after the import had no stamp, and the next process cleared what the first had compiled)
    folders = [Path(folder) / "__pycache__"]
    try:
        from numba.core import config

        if config.CACHE_DIR:
            base = Path(os.path.abspath(config.CACHE_DIR))
            source_dirs = sorted({p.parent for p in kernel_sources(folder)} | {Path(folder)})
            folders += [c for c in _numba_side_caches(source_dirs) if base in c.parents]
    except ImportError:
        pass
    for cache in folders:
        try:
            cache.mkdir(parents=True, exist_ok=True)
        except OSError:
            pass


_ensure_tree_cache()
tie_cache_to_sources()
