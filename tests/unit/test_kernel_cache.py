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
