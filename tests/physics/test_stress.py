"""Treers' weights of the DRFM kernel (SPEC §4.2a step 5) against the exact formula.

The kernel evaluates f1 by a rational fit and f23's logarithm by a polynomial fit (both made by
benchmarks/fit_treers_weights.py); here they meet Treers' tanh/atanh expressions to 1e-12
relative on a dense grid of [0, 1], its ends included, the reference taken in 80-digit decimal
arithmetic (float64 tanh(a u - b) + tanh(b) loses every digit as u -> 0, where it cancels).
"""

import decimal
import math

import numpy as np
import pytest

from sandsteer.kernels import stress
from sandsteer.terrain.media import Medium

W = stress.drfm_weight_constants(Medium("unit", "test", 1.0).model_params("drfm"))
# 80 digits: the sums cancel to about 1e-30 of their terms at u = 1e-30, the grid's smallest
DIGITS = 80


def exact_f1(u):
    """0.440850 [tanh(3.622640 u - 1.609108) + tanh(1.609108)] / 0.832325, SPEC §4.2a.5."""
    d = decimal.Decimal
    with decimal.localcontext(prec=DIGITS):
        u, b = d(u), d("1.609108")
        tanh = [(e - 1) / (e + 1) for e in ((2 * (d("3.622640") * u - b)).exp(), (2 * b).exp())]
        return float(d("0.440850") * (tanh[0] + tanh[1]) / d("0.832325"))


def exact_f23(u):
    """1.993927 [atanh(1.611468 u - 0.973746) + atanh(0.973746)] / 5.810836, SPEC §4.2a.5."""
    d = decimal.Decimal
    with decimal.localcontext(prec=DIGITS):
        u, b = d(u), d("0.973746")
        atanh = [((1 + x) / (1 - x)).ln() / 2 for x in (d("1.611468") * u - b, b)]
        return float(d("1.993927") * (atanh[0] + atanh[1]) / d("5.810836"))


def _grid():
    # dense and uniform, both ends, and geometric towards 0 where relative error is hardest
    return np.unique(np.r_[np.linspace(0.0, 1.0, 20001), np.geomspace(1e-30, 1e-3, 300), 1.0 - np.geomspace(1e-16, 1e-3, 60)])


def test_weights_meet_the_exact_formula_to_1e12_relative():
    worst1 = worst23 = 0.0
    for u in _grid():
        f1, f23 = stress.drfm_weights(u, u, W)
        e1, e23 = exact_f1(u), exact_f23(u)
        if u == 0.0:
            assert f1 == 0.0 and f23 == 0.0
            continue
        worst1 = max(worst1, abs(f1 / e1 - 1.0))
        worst23 = max(worst23, abs(f23 / e23 - 1.0))
    assert worst1 <= 1e-12
    assert worst23 <= 1e-12


def test_weights_ends_and_sign():
    # f(1) = 1 to the six digits of Treers' constants, and the exact formula's value to 1e-12
    ends = stress.drfm_weights(1.0, 1.0, W)
    assert ends == pytest.approx((1.0, 1.0), rel=3e-6)
    assert ends == pytest.approx((exact_f1(1.0), exact_f23(1.0)), rel=1e-12)
    # rounding beyond 1 is clamped; f1 takes the sign of v1 (the lateral drag opposes it)
    assert stress.drfm_weights(1.0 + 4e-16, 1.0 + 4e-16, W) == stress.drfm_weights(1.0, 1.0, W)
    f1, f23 = stress.drfm_weights(-0.3, 0.7, W)
    assert f1 == -stress.drfm_weights(0.3, 0.7, W)[0]
    assert f1 == pytest.approx(-exact_f1(0.3), rel=1e-12) and f23 == pytest.approx(exact_f23(0.7), rel=1e-12)
    assert stress.drfm_weights(-2.0, -1.0, W) == (-stress.drfm_weights(1.0, 0.0, W)[0], 0.0)


def test_weights_are_monotonic():
    # Treers' fits increase on [0, 1]; the fitted forms must not ripple
    u = np.linspace(0.0, 1.0, 20001)
    f = np.array([stress.drfm_weights(x, x, W) for x in u])
    assert np.all(np.diff(f[:, 0]) > 0.0) and np.all(np.diff(f[:, 1]) > 0.0)


def test_decimal_reference_agrees_with_math_tanh_where_it_does_not_cancel():
    # the reference itself against the plain float64 formula, away from u = 0
    for u in (0.2, 0.5, 0.9, 1.0):
        f1 = 0.440850 * (math.tanh(3.622640 * u - 1.609108) + math.tanh(1.609108)) / 0.832325
        f23 = 1.993927 * (math.atanh(1.611468 * u - 0.973746) + math.atanh(0.973746)) / 5.810836
        assert exact_f1(u) == pytest.approx(f1, rel=1e-14)
        assert exact_f23(u) == pytest.approx(f23, rel=1e-13)


def test_drfm_stress_meets_the_reference_to_1e12():
    # the whole element (frame, Li's fit, the weights) against tests/reference's NumPy DRFM,
    # which takes atan2, cos/sin and tanh/atanh: 1e-12 of the stress's size, on random states
    # that lead (n.v > 0, as the kernel uses them), near-horizontal faces included
    from tests.reference import numpy_model as ref

    rng = np.random.default_rng(5)
    n, v = rng.normal(size=(4000, 3)), rng.normal(size=(4000, 3))
    n[:400] *= [0.02, 0.02, 1.0]
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    v *= np.sign(np.sum(n * v, axis=1))[:, None]
    # away from the horizontal-face switch (|n_z| = 1 - 1e-3), where either side is right
    keep = np.abs(np.abs(n[:, 2]) - (1.0 - 1e-3)) > 1e-6
    n, v = n[keep], v[keep]
    params = Medium("unit", "test", 1.0).with_scale("drfm", 1.3e6).model_params("drfm")
    got = np.array([stress.drfm_stress(*a, *b, params) for a, b in zip(n, v)])
    want = ref.drfm_stress(n, v, 1.3e6)
    assert np.max(np.abs(got - want) / np.linalg.norm(want, axis=1)[:, None]) <= 1e-12
