"""Fits behind the Treers weights of kernels/stress.py (SPEC §4.2a step 5); prints the constants.

    python benchmarks/fit_treers_weights.py

f1(u) = 0.440850 [tanh(3.622640 u - 1.609108) + tanh(1.609108)] / 0.832325 on u in [0, 1]:
a rational u P(u) / Q(u), P of degree 8 and Q of degree 6 in u. tanh's poles lie 0.43 from
the interval (u = 0.444 +- 0.434i and beyond), so a polynomial would need degree ~35; Q takes
over the three nearest pole pairs. The coefficients come from a linearised least-squares fit
of the relative error (Sanathanan-Koerner: each pass divides by the previous Q) with Lawson's
reweighting towards the minimax fit, in the Chebyshev basis on 3000 Chebyshev points, then
converted to powers of u and scaled so that Q(0) = 1.

f23 needs a logarithm (its atanh has a branch point at u = -0.0163, just outside [0, 1]);
stress.py reduces its argument to log((1 + s)/(1 - s)) with |s| <= 3 - 2 sqrt 2, and this
fits g(t) = log((1 + s)/(1 - s)) / s, t = s^2 in [0, (3 - 2 sqrt 2)^2], by a polynomial of
degree 5: Chebyshev interpolation (near-minimax), converted to powers of t.

The maximum relative errors printed are those of the fitted forms in float64 against float64
evaluations of exact rewrites (expm1, log1p); tests/physics/test_stress.py checks the kernel
against 80-digit decimal arithmetic.
"""

import math

import numpy as np
from numpy.polynomial import Chebyshev, Polynomial
from numpy.polynomial import chebyshev as cheb

F1_GAIN = 0.440850 / 0.832325
F1_SLOPE = 3.622640
F1_SHIFT = 1.609108
F1_DEGREES = (8, 6)
LOG_DEGREE = 5
POINTS = 3000
PASSES = 300
LAWSON_FROM = 10


def f1_over_u(u):
    """f1(u) / u by the cancellation-free rewrite of stress.py (its limit at u = 0)."""
    b = math.exp(2.0 * F1_SHIFT)
    num = F1_GAIN * 2.0 * b / (b + 1.0)
    u = np.asarray(u, float)
    m = np.expm1(2.0 * F1_SLOPE * u)
    safe = np.where(u > 0.0, u, 1.0)
    return np.where(u > 0.0, num * m / (m + 1.0 + b) / safe, num * 2.0 * F1_SLOPE / (1.0 + b))


def fit_f1(p, q):
    """(P, Q) coefficients in powers of u, Q[0] = 1, and the largest relative error found."""
    x = np.cos(np.pi * (np.arange(POINTS) + 0.5) / POINTS)
    f = f1_over_u((x + 1.0) / 2.0)
    vp, vq = cheb.chebvander(x, p), cheb.chebvander(x, q)
    q_prev = np.ones(POINTS)
    lawson = np.full(POINTS, 1.0 / POINTS)
    u_dense = np.linspace(0.0, 1.0, 200001)
    f_dense = f1_over_u(u_dense)
    best = None
    for step in range(PASSES):
        # rows: (f Q - P) / (f Q_prev), Q's constant Chebyshev coefficient fixed at 1
        a = np.hstack([vp, -f[:, None] * vq[:, 1:]])
        w = np.sqrt(lawson) / (q_prev * f)
        scale = np.linalg.norm(a * w[:, None], axis=0)
        c = np.linalg.lstsq(a * w[:, None] / scale, f * w, rcond=None)[0] / scale
        pc, qc = c[:p + 1], np.r_[1.0, c[p + 1:]]
        q_prev = np.abs(cheb.chebval(x, qc))
        err = (cheb.chebval(x, pc) / cheb.chebval(x, qc) - f) / f
        if step >= LAWSON_FROM:
            lawson = lawson * np.abs(err)
            lawson /= lawson.sum()
        pu = Chebyshev(pc, domain=[0, 1]).convert(kind=Polynomial).coef
        qu = Chebyshev(qc, domain=[0, 1]).convert(kind=Polynomial).coef
        pu, qu = pu / qu[0], qu / qu[0]
        qd = np.polynomial.polynomial.polyval(u_dense, qu)
        if np.any(qd <= 0.0):
            continue
        e = np.max(np.abs(np.polynomial.polynomial.polyval(u_dense, pu) / qd / f_dense - 1.0))
        if best is None or e < best[2]:
            best = (pu, qu, e)
    return best


def log_ratio_over_s(t):
    """log((1 + s)/(1 - s)) / s with s = sqrt(t) (2 at t = 0)."""
    s = np.sqrt(np.asarray(t, float))
    safe = np.where(s > 0.0, s, 1.0)
    return np.where(s > 0.0, np.log1p(2.0 * s / (1.0 - s)) / safe, 2.0)


def fit_log(degree):
    """Coefficients in powers of t and the largest relative error on a dense grid."""
    top = (3.0 - 2.0 * math.sqrt(2.0)) ** 2
    c = Chebyshev.interpolate(log_ratio_over_s, degree, domain=[0, top]).convert(kind=Polynomial).coef
    t = np.linspace(0.0, top, 100001)
    series = sum(2.0 * t ** k / (2 * k + 1) for k in range(30))
    return c, np.max(np.abs(np.polynomial.polynomial.polyval(t, c) / series - 1.0))


def main():
    pu, qu, e1 = fit_f1(*F1_DEGREES)
    lc, e23 = fit_log(LOG_DEGREE)
    print(f"# f1 = u P(u) / Q(u), P degree {F1_DEGREES[0]}, Q degree {F1_DEGREES[1]}: max rel. error {e1:.2e}")
    print("_F1_P = (" + ", ".join(repr(float(c)) for c in pu) + ")")
    print("_F1_Q = (" + ", ".join(repr(float(c)) for c in qu[1:]) + ")  # from u^1; Q(0) = 1")
    print(f"# log((1 + s)/(1 - s)) / s = L(s^2), degree {LOG_DEGREE}: max rel. error {e23:.2e}")
    print("_LOG_L = (" + ", ".join(repr(float(c)) for c in lc) + ")")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
