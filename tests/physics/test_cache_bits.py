"""Same bits whether the wheel kernel was compiled in this process or loaded from Numba's cache
(issue 12 part 4). A file of its own: its two processes compile the kernel into an empty cache,
the suite's slowest test, so the test runner gives it a worker of its own."""

_BITS_SCRIPT = """
from sandsteer.force import PreparedWheel, WheelState, evaluate_wrench
from sandsteer.geometry.wheels import SpiralWheel
from sandsteer.kernels.wrench import wheel_wrench
from sandsteer.terrain.media import PRESETS


def bit_lines():
    sand = PRESETS["quartz_sand"]
    wheel = PreparedWheel.from_mesh(SpiralWheel(segment_mm=4.0, slices=6).mesh())
    lines = []
    for quadrature in ("centroid", "clipped"):
        for model in ("drfm", "rft3d"):
            for sinkage_m in (0.008, 0.02):
                for spin_rad in (0.0, 0.37):
                    # rolling at 6 RPM, slip 0.2, and skidding at 27 degrees (v_y = v_x / 2)
                    rolling = WheelState.rolling(wheel, sinkage_m, 6.0, 0.2, spin_rad)
                    vx = rolling.velocity_m_s[0]
                    for state in (rolling, WheelState.from_sinkage(wheel, sinkage_m, spin_rad,
                                                                   rolling.spin_rate_rad_s, (vx, 0.5 * vx, 0.0))):
                        w = evaluate_wrench(wheel, state, sand, model, quadrature=quadrature)
                        lines.append(" ".join([quadrature, model, str(sinkage_m), str(spin_rad),
                                               str(w.buried_triangles)]
                                              + [float(c).hex() for c in w.force_N + w.moment_Nm]))
    return lines


if __name__ == "__main__":
    print(*bit_lines(), sep="\\n")
    stats = wheel_wrench.stats
    print("cache", sum(stats.cache_hits.values()), sum(stats.cache_misses.values()))
"""


def test_wrench_bits_are_the_same_compiled_or_loaded_from_the_cache(tmp_path):
    """Same bits run to run and across worker processes (issue 12 part 4): a sweep's workers load
    the kernel from Numba's cache, the first of them, or a fresh clone, compiles it. One process
    compiles the kernel into an empty cache and prints the wrench (float.hex) of states of both
    quadratures and models, at 8 and 20 mm, rolling and skidding, on a coarse spiral wheel; a
    second process loads the kernel from that cache and must print the same bits, as must this
    process (which loaded or compiled the kernel in its own cache). As functions of their own
    compiled with contraction, the clipped rule's loops once gave another last bit when loaded."""
    import os
    import subprocess
    import sys

    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba_cache"))
    runs = [subprocess.run([sys.executable, "-c", _BITS_SCRIPT], capture_output=True, text=True, check=True,
                           env=env).stdout.splitlines() for _ in range(2)]
    compiled, loaded = runs
    # the first compiled the kernel (no hit, misses), the second loaded it (hits, no miss)
    assert compiled[-1].split()[1] == "0" and compiled[-1].split()[2] != "0"
    assert loaded[-1].split()[1] != "0" and loaded[-1].split()[2] == "0"
    assert len(compiled) == 2 * 2 * 2 * 2 * 2 + 1
    assert compiled[:-1] == loaded[:-1]
    # every state is buried, and the clipped rule's wrench is not the centroid rule's
    assert all(int(line.split()[4]) > 0 for line in compiled[:-1])
    assert all(a.split()[5:] != b.split()[5:] for a, b in zip(compiled[:16], compiled[16:-1]))
    # and this process, from the same code (the script's function, not run as __main__)
    script = {"__name__": "bits"}
    exec(_BITS_SCRIPT, script)
    here = script["bit_lines"]()
    assert here == compiled[:-1]
