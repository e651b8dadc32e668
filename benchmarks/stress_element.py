"""Cost of one element's stress (SPEC §4.2a, §4.2b), this checkout against git revisions, side by side.

    python benchmarks/stress_element.py              # against main
    python benchmarks/stress_element.py main 955ba15 # against each revision named

kernels/stress.py of each revision (with its jit.py) is loaded from ``git show`` into a temporary
package, and each model's stress is called in a loop over 1,024 random leading states (n.v > 0),
compiled as the wheel kernel is (contraction allowed) and vectorised as its element loop is.
The versions are timed in turn, 60 samples of 20 passes each, and each figure is the minimum:
ns per element and the ratio to the first revision. The wheel kernel adds the kinematics, the
sums and the cull to this (benchmarks/force_kernel.py times the whole). This loop's 3D-RFT
stress does not vectorise (it reads its 60 coefficients from params inside the loop, beside
eight other arrays), where the wheel kernel's does: compare its 3D-RFT figures between
revisions only.
"""

import importlib
import math
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from numba import njit

from sandsteer.terrain.media import PRESETS

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
ELEMENTS = 1024
SAMPLES = 60
PASSES = 20


def _load(tmp, label, revision):
    """stress.py of ``revision`` (None: this checkout) as module ``label``.stress."""
    folder = os.path.join(tmp, label)
    os.makedirs(folder)
    for name in ("stress.py", "jit.py"):
        path = f"src/sandsteer/kernels/{name}"
        if revision is None:
            text = open(os.path.join(ROOT, path)).read()
        else:
            text = subprocess.run(["git", "-C", ROOT, "show", f"{revision}:{path}"], check=True, capture_output=True,
                                  text=True).stdout
        with open(os.path.join(folder, name), "w") as f:
            f.write(text)
    open(os.path.join(folder, "__init__.py"), "w").close()
    return importlib.import_module(f"{label}.stress")


def _loop(stress, model):
    """A compiled loop adding each element's stress into ``out``, and the model's parameters."""
    medium = PRESETS["quartz_sand"]
    if model == "drfm":
        # the parameter array of that revision: the medium's numbers, then its own constants
        params = np.empty(stress.DRFM_PARAM_SIZE)
        params[:stress.DRFM_PARAM_WEIGHTS] = medium.model_params("drfm")[:stress.DRFM_PARAM_WEIGHTS]
        params[stress.DRFM_PARAM_WEIGHTS:] = stress.DRFM_WEIGHT_CONSTANTS
        constants, element = stress.drfm_weight_constants, stress.drfm_stress_w
    else:
        params = medium.model_params("rft3d")

        def constants(params):
            return (0.0,)

        constants = njit(inline="always")(constants)
        rft3d = stress.rft3d_stress

        def element(nx, ny, nz, vx, vy, vz, params, w):
            return rft3d(nx, ny, nz, vx, vy, vz, params)

        element = njit(inline="always")(element)

    @njit(fastmath={"contract"}, nogil=True, error_model="numpy")
    def loop(nx, ny, nz, vx, vy, vz, params, out, passes):
        w = constants(params)
        for _ in range(passes):
            for i in range(nx.shape[0]):
                sx, sy, sz = element(nx[i], ny[i], nz[i], vx[i], vy[i], vz[i], params, w)
                out[0, i] += sx
                out[1, i] += sy
                out[2, i] += sz

    return loop, params


def main(argv=None):
    revisions = (sys.argv[1:] if argv is None else argv) or ["main"]
    rng = np.random.default_rng(1)
    n, v = rng.normal(size=(ELEMENTS, 3)), rng.normal(size=(ELEMENTS, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    v *= np.sign(np.sum(n * v, axis=1))[:, None]
    columns = [np.ascontiguousarray(a) for a in (*n.T, *v.T)]
    out = np.zeros((3, ELEMENTS))
    with tempfile.TemporaryDirectory() as tmp:
        sys.path.insert(0, tmp)
        codes = {f"{r}": _load(tmp, f"rev{i}", r) for i, r in enumerate(revisions)}
        codes["this"] = _load(tmp, "this", None)
        for model in ("drfm", "rft3d"):
            loops = {name: _loop(stress, model) for name, stress in codes.items()}
            for loop, params in loops.values():
                loop(*columns, params, out, 1)
            best = dict.fromkeys(loops, math.inf)
            for _ in range(SAMPLES):
                for name, (loop, params) in loops.items():
                    t = time.perf_counter()
                    loop(*columns, params, out, PASSES)
                    best[name] = min(best[name], (time.perf_counter() - t) / (PASSES * ELEMENTS))
            first = best[revisions[0]]
            for name, t in best.items():
                print(f"{model:>6} {name:>10} {t * 1e9:8.2f} ns/element  x{first / t:5.2f} vs {revisions[0]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
