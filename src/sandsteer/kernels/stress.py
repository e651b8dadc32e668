"""Per-element stresses of the two resistive-force models (SPEC §4.1–4.3).

Scalar functions only: one element, floats in, floats out, SI units. Directions are unit
vectors in the world frame I (z up). A stress here is the force per unit area per unit depth
[N/m^3] that the sand exerts on a buried, leading element; the caller multiplies by the depth
d [m] and the area A [m^2].

Model parameters travel in one float64 array whose layout is fixed by the ``*_PARAM_*``
indices below, so that a kernel takes only arrays and floats. One slot, in both models, is
the leading ramp of SPEC §4 step 3 as 1/sin(theta_0) (0: the sharp rule), read by
:func:`leading_ramp_inverse`; carrying it there, with the medium's other numbers, lets it reach
the per-wheel kernel through every caller (the rover loop included) without a new argument.
The DRFM array ends with the numerical constants of Treers' weights (:data:`DRFM_WEIGHT_CONSTANTS`,
the same for every medium): read from the array, they are loop-invariant loads that the
vectorised element loop keeps in place, where some forty literal constants were each
re-materialised on every pass (two instructions a use, a quarter of the loop).

The functions have no branches (cases are selects) and call no libm function (Treers' f1 is a
rational fit, f23's logarithm is evaluated in arithmetic), so that the element loop of ``wrench`` that inlines
them vectorises. They use only correctly rounded IEEE operations: the same bits on every
run, and LLVM's vectorised lanes give the bits of the scalar code.
"""

import math

from .jit import jit_inline

#: Model identifiers (the upper layer maps names to these).
MODEL_DRFM = 0
MODEL_RFT3D = 1

# drfm parameter layout: [zeta, lateral, A00, A10, B11, B01, B-11, C11, C01, C-11, D10, 1/sin theta_0,
# the weight constants (DRFM_WEIGHT_CONSTANTS)]
DRFM_PARAM_ZETA = 0
DRFM_PARAM_LATERAL = 1
DRFM_PARAM_LI = 2
DRFM_PARAM_RAMP = 11
DRFM_PARAM_WEIGHTS = 12

# rft3d parameter layout: [xi_n, mu_surf, c_1k (20), c_2k (20), c_3k (20), 1/sin theta_0]
RFT3D_PARAM_XI = 0
RFT3D_PARAM_MU_SURF = 1
RFT3D_PARAM_C = 2
RFT3D_PARAM_RAMP = 62
RFT3D_PARAM_SIZE = 63
# where the coefficients of f2 and f3 start
_RFT3D_C2 = RFT3D_PARAM_C + 20
_RFT3D_C3 = RFT3D_PARAM_C + 40
_RFT3D_END = RFT3D_PARAM_C + 60

#: An element leads when n.v_hat exceeds this (SPEC §4 step 3, the sharp rule).
LEADING_THRESHOLD = 1e-9

#: Below this |n_z| deficit the element's vertical plane is taken from the motion (SPEC §4.2a.1).
_HORIZONTAL_FACE = 1.0 - 1e-3

# Treers et al. (RA-L 2021) weight fits, SPEC §4.2a step 5: f(0) = 0, f(1) = 1, written as
#   f1(u)  = _F1_GAIN  [tanh(_F1_SLOPE u - _F1_SHIFT) + tanh(_F1_SHIFT)]
#   f23(u) = _F23_GAIN [atanh(_F23_SLOPE u - _F23_SHIFT) + atanh(_F23_SHIFT)]
_F1_GAIN = 0.440850 / 0.832325
_F1_SLOPE = 3.622640
_F1_SHIFT = 1.609108
_F23_GAIN = 1.993927 / 5.810836
_F23_SLOPE = 1.611468
_F23_SHIFT = 0.973746
# f23 rewritten exactly (derivation in drfm_weights): f23(u) = _F23_GAIN / 2 log(y / d) with
# y = d + _F23_NUM u, d = 1 + _F23_SHIFT - _F23_SLOPE u
_F23_NUM = 2.0 * _F23_SLOPE / (1.0 - _F23_SHIFT)
_F23_HALF_GAIN = 0.5 * _F23_GAIN
_F23_POLE = 1.0 + _F23_SHIFT

# f1(u) = u P(u) / Q(u) on [0, 1], P of degree 8 and Q of degree 6 (Q(0) = 1): a rational fit of
# the relative error, made and printed by benchmarks/fit_treers_weights.py (linearised least
# squares with Lawson's reweighting towards the minimax fit). Within 1.2e-14 relative of f1 on
# [0, 1]; a polynomial would need degree ~35 (tanh has poles 0.43 from the interval), the exact
# form an expm1 (a 12-term series and five doublings: 22 more operations than this).
_F1_P = (0.28401475065174087, 0.11743753654202849, 0.5168228762563686, 0.19931938423381906, 0.1980229549121201,
         0.05856506462112311, 0.01694077983423399, 0.0015458336642945238, -0.00038635992460390973)
_F1_Q = (-2.930307556496022, 4.8115806830414085, -3.574113246596134, 2.4836225645553958, -0.6377282838047816,
         0.23922946399730777)  # from u^1
# log((1 + s)/(1 - s)) / s = L(s^2) for |s| <= 3 - 2 sqrt 2, L of degree 5 (Chebyshev
# interpolation, the same script): within 2.8e-14 relative, where the Taylor series needed 10
# terms. Stored times _F23_HALF_GAIN, f23's gain, so that f23 = k (gain ln 2) + s L'(s^2).
_LOG_L = (1.9999999999999458, 0.6666666667969944, 0.39999994876821837, 0.28572166593617393, 0.2217425955872445,
          0.19607677323476227)
_SQRT_HALF = math.sqrt(0.5)

#: The medium-independent constants of :func:`drfm_stress_w`, stored in the DRFM parameter array
#: from DRFM_PARAM_WEIGHTS in this order: P (9, at 0), Q from u^1 (6, at 9), L times f23's gain
#: (6, at 15), then the scalars below.
DRFM_WEIGHT_CONSTANTS = _F1_P + _F1_Q + tuple(_F23_HALF_GAIN * c for c in _LOG_L) + (
    _F23_NUM, _F23_POLE, _F23_SLOPE, _F23_HALF_GAIN * math.log(2.0),
    256.0 * _SQRT_HALF, 16.0 * _SQRT_HALF, 4.0 * _SQRT_HALF, 2.0 * _SQRT_HALF)
_W_P, _W_Q, _W_L = 0, 9, 15
(_W_F23_NUM, _W_F23_POLE, _W_F23_SLOPE, _W_F23_LN2, _W_R256, _W_R16, _W_R4, _W_R2) = range(21, 29)
DRFM_PARAM_SIZE = DRFM_PARAM_WEIGHTS + len(DRFM_WEIGHT_CONSTANTS)
# after them, drfm_weight_constants appends Li's coefficients merged and scaled (see _li_merged)
_W_LI = len(DRFM_WEIGHT_CONSTANTS)


@jit_inline
def li_alpha(cos_beta, sin_beta, cos_gamma, sin_gamma, params, first):
    """Li, Zhang & Goldman (Science 2013) Fourier fit of the 2D stresses, SPEC §4.1.

    alpha_z = A00 + A10 cos2b + B11 sin(2b+g) + B01 sin g + B-11 sin(-2b+g)
    alpha_x = C11 cos(2b+g) + C01 cos g + C-11 cos(-2b+g) + D10 sin2b

    Takes cos/sin of the attack angle beta and of the motion angle gamma (so no trigonometric
    call is needed) and the nine coefficients ``params[first:first+9]`` in the order
    A00, A10, B11, B01, B-11, C11, C01, C-11, D10. Returns (alpha_x, alpha_z) in the units of
    the coefficients; alpha_z > 0 is upward, alpha_x > 0 opposes horizontal motion into the face.
    """
    return li_alpha_2b(cos_beta * cos_beta - sin_beta * sin_beta, 2.0 * sin_beta * cos_beta, cos_gamma,
                       sin_gamma, params[first:first + 9])


@jit_inline
def li_alpha_2b(cos_2b, sin_2b, cos_gamma, sin_gamma, c):
    """:func:`li_alpha` from cos 2beta and sin 2beta (all it needs of beta), with c the nine
    coefficients."""
    # the +-2b pairs expanded and merged, e.g. B11 sin(2b+g) + B-11 sin(-2b+g) =
    # (B11 + B-11) cos2b sin g + (B11 - B-11) sin2b cos g: two products fewer per pair
    alpha_z = (
        c[0]
        + c[1] * cos_2b
        + c[3] * sin_gamma
        + (c[2] + c[4]) * (cos_2b * sin_gamma)
        + (c[2] - c[4]) * (sin_2b * cos_gamma)
    )
    alpha_x = (
        c[6] * cos_gamma
        + c[8] * sin_2b
        + (c[5] + c[7]) * (cos_2b * cos_gamma)
        + (c[7] - c[5]) * (sin_2b * sin_gamma)
    )
    return alpha_x, alpha_z


@jit_inline
def _li_merged(c, zeta):
    """Li's nine coefficients ``c`` (A00, A10, B11, B01, B-11, C11, C01, C-11, D10) merged as
    :func:`li_alpha_2b` uses them and scaled by zeta, in the order
    :func:`_li_alpha_merged` reads them."""
    return (zeta * c[0], zeta * c[1], zeta * c[3], zeta * (c[2] + c[4]), zeta * (c[2] - c[4]), zeta * c[6],
            zeta * c[8], zeta * (c[5] + c[7]), zeta * (c[7] - c[5]))


@jit_inline
def _li_alpha_merged(cos_2b, sin_2b, cos_gamma, sin_gamma, w):
    """:func:`li_alpha_2b` with the coefficients of :func:`_li_merged` from ``w[_W_LI:]``: the
    same sums, with the merging and scaling done once per call rather than per element."""
    alpha_z = (
        w[_W_LI + 0]
        + w[_W_LI + 1] * cos_2b
        + w[_W_LI + 2] * sin_gamma
        + w[_W_LI + 3] * (cos_2b * sin_gamma)
        + w[_W_LI + 4] * (sin_2b * cos_gamma)
    )
    alpha_x = (
        w[_W_LI + 5] * cos_gamma
        + w[_W_LI + 6] * sin_2b
        + w[_W_LI + 7] * (cos_2b * cos_gamma)
        + w[_W_LI + 8] * (sin_2b * sin_gamma)
    )
    return alpha_x, alpha_z


@jit_inline
def _f1_rational(u, w):
    """(P(u), Q(u)) of the fit f1(u) = u P(u) / Q(u) (see _F1_P), by Horner's scheme: measured
    faster than Estrin's here (fewer operations; the element loop's passes are independent, so
    the longer chain overlaps with other work)."""
    p = ((((((((w[_W_P + 8] * u + w[_W_P + 7]) * u + w[_W_P + 6]) * u + w[_W_P + 5]) * u + w[_W_P + 4]) * u
             + w[_W_P + 3]) * u + w[_W_P + 2]) * u + w[_W_P + 1]) * u + w[_W_P + 0])
    q = ((((((w[_W_Q + 5] * u + w[_W_Q + 4]) * u + w[_W_Q + 3]) * u + w[_W_Q + 2]) * u + w[_W_Q + 1]) * u
          + w[_W_Q + 0]) * u + 1.0)
    return p, q


@jit_inline
def _log_ratio_reduced(y, d, w):
    """For y >= d > 0 with y / d < 2^15: (k, y') with y / d = 2^k y' / d and y' / d in
    [1/sqrt 2, sqrt 2), by four selects on comparisons (no division; 2^-k scalings are exact)."""
    k = 0.0
    big = y >= w[_W_R256] * d
    y = y * (1.0 / 256.0) if big else y
    k = k + 8.0 if big else k
    big = y >= w[_W_R16] * d
    y = y * (1.0 / 16.0) if big else y
    k = k + 4.0 if big else k
    big = y >= w[_W_R4] * d
    y = y * 0.25 if big else y
    k = k + 2.0 if big else k
    big = y >= w[_W_R2] * d
    y = y * 0.5 if big else y
    k = k + 1.0 if big else k
    return k, y


@jit_inline
def _log_ratio_fit(s, w):
    """f23's gain times log((1 + s)/(1 - s)) for |s| <= 3 - 2 sqrt 2: s L'(s^2) with the
    degree-5 fit L' (see _LOG_L)."""
    t = s * s
    t2 = t * t
    return s * ((w[_W_L + 0] + w[_W_L + 1] * t)
                + ((w[_W_L + 2] + w[_W_L + 3] * t) + (w[_W_L + 4] + w[_W_L + 5] * t) * t2) * t2)


@jit_inline
def drfm_weight_constants(params):
    """The loop-invariant constants of :func:`drfm_stress_w`, read and derived from the DRFM
    parameter array once, as a tuple: DRFM_WEIGHT_CONSTANTS, then Li's coefficients merged and
    scaled by zeta (:func:`_li_merged`), then zeta times the lateral coefficient. A loop over
    elements that reads them before it starts holds them as loop-invariant values."""
    p = params[DRFM_PARAM_WEIGHTS:DRFM_PARAM_SIZE]
    zeta = params[DRFM_PARAM_ZETA]
    return (p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9], p[10], p[11], p[12], p[13], p[14], p[15],
            p[16], p[17], p[18], p[19], p[20], p[21], p[22], p[23], p[24], p[25], p[26], p[27], p[28]) + _li_merged(
                params[DRFM_PARAM_LI:DRFM_PARAM_RAMP], zeta) + (zeta * params[DRFM_PARAM_LATERAL],)


@jit_inline
def drfm_weights(v1, u23, w):
    """Treers' weights, SPEC §4.2a step 5: (sign(v1) f1(|v1|), f23(u23)), with v1 clamped to
    [-1, 1] and u23 to [0, 1] (rounding can exceed 1). f1 carries the sign of v1, the only way
    DRFM uses it (sigma's lateral term is f1 sign(v1)).

    f1 is the rational fit u P(u) / Q(u) (_F1_P). f23 is rewritten exactly:
    atanh x + atanh b = 1/2 log(y / d), y = d + n, n = 2 (x + b) / (1 - b), d = 1 - x, so that
    f23(0) = 0 comes out without cancellation; y / d <= 340 is scaled by 2^-k into
    [1/sqrt 2, sqrt 2) and log(y / d) = k ln 2 + log((1 + s)/(1 - s)), s = (y - d)/(y + d),
    where y - d is taken as n itself when k = 0 (``_log_ratio_reduced``) and the last log is the
    fit L (``_log_ratio_fit``). The two quotients, Q's and s's, share one division: divisions
    and square roots queue for one unit, which the vectorised element loop keeps busy. Both
    weights are within 1e-13 relative of the exact formula on [0, 1] (tests/physics/test_stress.py,
    against 80-digit arithmetic). ``w`` is :func:`drfm_weight_constants`.
    """
    v1 = min(max(v1, -1.0), 1.0)
    u1 = abs(v1)
    u23 = min(max(u23, 0.0), 1.0)
    p, q = _f1_rational(u1, w)
    n = w[_W_F23_NUM] * u23
    d = w[_W_F23_POLE] - w[_W_F23_SLOPE] * u23
    k, y = _log_ratio_reduced(d + n, d, w)
    s_num = n if k == 0.0 else y - d
    s_den = y + d
    inv = 1.0 / (q * s_den)
    f1 = v1 * p * (s_den * inv)
    f23 = k * w[_W_F23_LN2] + _log_ratio_fit(s_num * (q * inv), w)
    return f1, f23


@jit_inline
def drfm_stress(nx, ny, nz, vx, vy, vz, params):
    """DRFM stress per unit depth sigma [N/m^3] on one element, SPEC §4.2a: see
    :func:`drfm_stress_w`."""
    return drfm_stress_w(nx, ny, nz, vx, vy, vz, params, drfm_weight_constants(params))


@jit_inline
def drfm_stress_w(nx, ny, nz, vx, vy, vz, params, w):
    """DRFM stress per unit depth sigma [N/m^3] on one element, SPEC §4.2a.

    (nx, ny, nz) outward unit normal, (vx, vy, vz) unit direction of motion, world frame.
    The element's vertical plane has in-plane horizontal axis e2 (the horizontal part of the
    normal) and normal e1 = e2 x z. Motion within the plane gets Li's lift and drag with
    beta = atan2(n.z, n.e2) + pi/2 and gamma = -atan2(v23.z, v23.e2); motion across it a
    lateral drag; each is weighted by Treers' f(u) of its share of the motion (Treers, Cao &
    Stuart, RA-L 2021):  sigma = f23 (alpha_z z - alpha_x e2) - f1 alpha_y sign(v1) e1.
    ``w`` is :func:`drfm_weight_constants` of ``params``, which holds all that is read of it.
    """
    # Every case below is computed and the answer selected (no branch), so that loops over
    # elements vectorise; divisors that may vanish are swapped for 1 first, so that the
    # discarded quotients stay finite (and NUMBA_DISABLE_JIT runs raise no ZeroDivisionError).
    # A (nearly) horizontal face has no plane of its own: it takes the plane of the motion,
    # or x when the motion has no horizontal part either.
    horizontal = abs(nz) > _HORIZONTAL_FACE
    hx = vx if horizontal else nx
    hy = vy if horizontal else ny
    h2 = hx * hx + hy * hy
    planeless = horizontal and not h2 > 0.0
    hx = 1.0 if planeless else hx
    hy = 0.0 if planeless else hy
    h2 = 1.0 if planeless else h2
    # Everything is first taken along the unnormalised H = (hx, hy) = h e2, e1 = e2 x z:
    #   v1 = c / h, v23 = |v - v1 e1| = q / h, with c = v x H . z, q = sqrt((v.H)^2 + v_z^2 h^2);
    # beta = atan2(b, a) + pi/2 with a = n.e2, b = n_z gives cos 2beta = (b^2 - a^2)/r^2 and
    # sin 2beta = -2ab/r^2 (no square root), with r^2 h^2 = m = (n.H)^2 + n_z^2 h^2; and
    # gamma = -atan2(v23.z, v23.e2) has cos gamma = v.H / q, sin gamma = -v_z h / q. The two
    # square roots are independent, and 1/h, 1/m and 1/q come from one division (divisions
    # and square roots queue for one unit, and a chain of them is the element's longest).
    h = math.sqrt(h2)
    v_h = vx * hx + vy * hy
    n_h = nx * hx + ny * hy
    c = vx * hy - vy * hx
    q = math.sqrt(v_h * v_h + (vz * vz) * h2)
    m = n_h * n_h + (nz * nz) * h2
    # gamma = 0 where the motion has no part in the plane (atan2(0, 0); its weight f23(0) is 0)
    in_plane = q > 0.0
    q_or_1 = q if in_plane else 1.0
    inv = 1.0 / (h * m * q_or_1)
    inv_h = (m * q_or_1) * inv
    inv_m = (h * q_or_1) * inv
    inv_q = (h * m) * inv
    e2x = hx * inv_h
    e2y = hy * inv_h
    # e1 = e2 x z
    e1x = e2y
    e1y = -e2x
    v1 = c * inv_h
    v23 = q * inv_h
    cos_2b = ((nz * nz) * h2 - n_h * n_h) * inv_m
    sin_2b = -2.0 * n_h * (nz * h) * inv_m
    cos_gamma = v_h * inv_q if in_plane else 1.0
    sin_gamma = -vz * (h * inv_q) if in_plane else 0.0
    # alpha_x, alpha_z of Li times zeta
    alpha_x, alpha_z = _li_alpha_merged(cos_2b, sin_2b, cos_gamma, sin_gamma, w)
    # f1 carries sign(v1)
    f1, f23 = drfm_weights(v1, v23, w)
    lateral = f1 * w[_W_LI + 9]
    drag = f23 * alpha_x
    sx = -drag * e2x - lateral * e1x
    sy = -drag * e2y - lateral * e1y
    sz = f23 * alpha_z
    return sx, sy, sz


@jit_inline
def _rft3d_basis(x1, x2, x3):
    """The basis T_k(x1, x2, x3), k = 1..19, of Agarwal et al. (PNAS 2023), SPEC §4.2b.3
    (T_0 = 1 is left out), formed once for the three fits."""
    x11 = x1 * x1
    x22 = x2 * x2
    x33 = x3 * x3
    x12 = x1 * x2
    return (x1, x2, x3, x11, x22, x33, x12, x2 * x3, x3 * x1, x11 * x1, x22 * x2, x33 * x3,
            x1 * x22, x2 * x11, x2 * x33, x3 * x22, x3 * x11, x1 * x33, x12 * x3)


@jit_inline
def _rft3d_fit(c, t):
    """Polynomial fit f = sum_k c[k] T_k of Agarwal et al. (PNAS 2023), SPEC §4.2b.3, with the
    20 coefficients c and t = T_1..T_19 from :func:`_rft3d_basis`."""
    return (
        c[0]
        + c[1] * t[0]
        + c[2] * t[1]
        + c[3] * t[2]
        + c[4] * t[3]
        + c[5] * t[4]
        + c[6] * t[5]
        + c[7] * t[6]
        + c[8] * t[7]
        + c[9] * t[8]
        + c[10] * t[9]
        + c[11] * t[10]
        + c[12] * t[11]
        + c[13] * t[12]
        + c[14] * t[13]
        + c[15] * t[14]
        + c[16] * t[15]
        + c[17] * t[16]
        + c[18] * t[17]
        + c[19] * t[18]
    )


@jit_inline
def rft3d_stress(nx, ny, nz, vx, vy, vz, params):
    """3D-RFT stress per unit depth alpha [N/m^3] on one element, SPEC §4.2b.

    Agarwal, Goldman & Kamrin (PNAS 2023) in frame-free form: with n_d the downward-facing
    normal of the element's plane (n if n_z < 0, else -n: exactly vertical faces take -n),
    x1 = -v_z, x2 = -n_d,z, x3 = n_d.v, alpha_gen = f1 n_d + f2 v - f3 z. Its normal part
    about the outward normal n is forced compressive, its tangential part made to oppose the
    motion and capped by surface friction mu_surf: alpha = xi_n [s_n n + min(1, mu|s_n|/|a_t|) a_t].
    """
    xi_n = params[RFT3D_PARAM_XI]
    mu_surf = params[RFT3D_PARAM_MU_SURF]
    # selects, not branches, so that loops over elements vectorise; the flips are exact
    flip = 1.0 if nz < 0.0 else -1.0
    dx = flip * nx
    dy = flip * ny
    dz = flip * nz
    x1 = -vz
    x2 = -dz
    x3 = dx * vx + dy * vy + dz * vz
    t = _rft3d_basis(x1, x2, x3)
    f1 = _rft3d_fit(params[RFT3D_PARAM_C:_RFT3D_C2], t)
    f2 = _rft3d_fit(params[_RFT3D_C2:_RFT3D_C3], t)
    f3 = _rft3d_fit(params[_RFT3D_C3:_RFT3D_END], t)
    gx = f1 * dx + f2 * vx
    gy = f1 * dy + f2 * vy
    gz = f1 * dz + f2 * vz - f3
    s_n = gx * nx + gy * ny + gz * nz
    tx = gx - s_n * nx
    ty = gy - s_n * ny
    tz = gz - s_n * nz
    s_n = -abs(s_n)
    t_flip = -1.0 if tx * vx + ty * vy + tz * vz > 0.0 else 1.0
    tx = t_flip * tx
    ty = t_flip * ty
    tz = t_flip * tz
    t_norm = math.sqrt(tx * tx + ty * ty + tz * tz)
    capped = min(1.0, mu_surf * abs(s_n) / (t_norm if t_norm > 0.0 else 1.0))
    cap = capped if t_norm > 0.0 else 1.0
    return (
        xi_n * (s_n * nx + cap * tx),
        xi_n * (s_n * ny + cap * ty),
        xi_n * (s_n * nz + cap * tz),
    )


@jit_inline
def leading_ramp_inverse(model, params):
    """1/sin(theta_0) [-] of the leading ramp (SPEC §4 step 3) in ``params``; 0 is the sharp rule."""
    if model == MODEL_DRFM:
        return params[DRFM_PARAM_RAMP]
    return params[RFT3D_PARAM_RAMP]


@jit_inline
def leading_weight(n_dot_u, ramp_inverse):
    """Weight w of an element's quasi-static stress, SPEC §4 step 3 ("Leading ramp").

    n_dot_u = n.v_hat [-]; ramp_inverse = 1/sin(theta_0). With theta_0 > 0, w = clamp(n.v_hat
    / sin theta_0, 0, 1): a face leading by less than theta_0 counts in proportion, one parallel
    to its motion counts nothing, and the wrench is continuous in the direction of motion. With
    ramp_inverse = 0 it is the sharp rule of Treers and Agarwal, w = 1 if n.v_hat > 1e-9 else 0,
    and w = 1.0 leaves the stress bit for bit as it was.
    """
    sharp = 1.0 if n_dot_u > LEADING_THRESHOLD else 0.0
    ramp = min(max(n_dot_u * ramp_inverse, 0.0), 1.0)
    return sharp if ramp_inverse == 0.0 else ramp


@jit_inline
def element_stress(model, nx, ny, nz, vx, vy, vz, params):
    """Stress per unit depth [N/m^3] of the chosen model (``MODEL_DRFM`` or ``MODEL_RFT3D``)."""
    if model == MODEL_DRFM:
        return drfm_stress(nx, ny, nz, vx, vy, vz, params)
    return rft3d_stress(nx, ny, nz, vx, vy, vz, params)


@jit_inline
def element_stress_w(model, nx, ny, nz, vx, vy, vz, params, w):
    """:func:`element_stress` with ``w`` = :func:`drfm_weight_constants` read beforehand (any
    tuple for RFT3D, which has no such constants)."""
    if model == MODEL_DRFM:
        return drfm_stress_w(nx, ny, nz, vx, vy, vz, params, w)
    return rft3d_stress(nx, ny, nz, vx, vy, vz, params)
