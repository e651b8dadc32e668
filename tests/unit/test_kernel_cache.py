"""The kernels' Numba cache is tied to all kernel sources (kernels/__init__.py)."""

from sandsteer.kernels import tie_cache_to_sources


def test_a_change_to_any_kernel_source_clears_the_cache(tmp_path):
    (tmp_path / "rover.py").write_text("x = 1\n")
    (tmp_path / "wrench.py").write_text("y = 2\n")
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    entry = cache / "rover.run_rover-1.py311.nbi"

    entry.write_text("old")
    tie_cache_to_sources(tmp_path)  # no stamp yet: whatever is there is of unknown origin
    assert not entry.exists()
    entry.write_text("fresh")
    tie_cache_to_sources(tmp_path)  # same sources: kept
    assert entry.exists()
    (tmp_path / "wrench.py").write_text("y = 3\n")  # another file than the cached kernel's
    tie_cache_to_sources(tmp_path)
    assert not entry.exists()
    assert (cache / "sources.sha256").exists()


def test_sources_in_sub_folders_are_tied_too_and_only_kernel_cache_files_go(tmp_path):
    (tmp_path / "run.py").write_text("x = 1\n")
    sub = tmp_path / "extra"
    sub.mkdir()
    (sub / "helper.py").write_text("z = 1\n")
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    tie_cache_to_sources(tmp_path)
    entry = cache / "run.run_rover-1.py311.nbc"
    bytecode = cache / "run.cpython-311.pyc"  # Python's own file in the same folder
    foreign = cache / "other.f-1.py311.nbi"  # not the cache of a module of this folder
    for path in (entry, bytecode, foreign):
        path.write_text("x")
    (sub / "helper.py").write_text("z = 2\n")  # a change below the folder reaches its cache
    tie_cache_to_sources(tmp_path)
    assert not entry.exists()
    assert bytecode.exists() and foreign.exists()


def test_the_cache_folders_are_those_numba_uses(tmp_path, monkeypatch):
    """The in-tree __pycache__ and, with NUMBA_CACHE_DIR set, the folder Numba derives there."""
    from numba.core import caching, config

    from sandsteer.kernels import cache_folders

    (tmp_path / "run.py").write_text("x = 1\n")
    monkeypatch.setattr(config, "CACHE_DIR", str(tmp_path / "numba-cache"))
    folders = cache_folders(tmp_path)
    assert folders[0] == tmp_path / "__pycache__"
    expected = caching.UserProvidedCacheLocator.get_suitable_cache_subpath(str(tmp_path / "run.py"))
    assert tmp_path / "numba-cache" / expected in folders


def test_a_fresh_numba_cache_dir_is_stamped_at_import(tmp_path):
    """A NUMBA_CACHE_DIR folder that Numba made only after the import had no stamp: the next
    process cleared what the first had compiled there, and compiled everything again."""
    import os
    import subprocess
    import sys

    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    subprocess.run([sys.executable, "-c", "import sandsteer.kernels"], check=True, env=env)
    stamps = list(tmp_path.glob("*/sources.sha256"))
    assert len(stamps) == 1
    from sandsteer.kernels import sources_digest

    assert stamps[0].read_text() == sources_digest()
