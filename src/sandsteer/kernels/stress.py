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

The functions have no branches (cases are selects) and call no libm function (the weights'
exp and log are evaluated in arithmetic), so that the element loop of ``wrench`` that inlines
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
# Exact rewrites of the two sums (derivation in drfm_weights), with B = exp(2 _F1_SHIFT):
#   f1(u)  = _F1_NUM m / (m + 1 + B),  m = expm1(2 _F1_SLOPE u)
#   f23(u) = _F23_GAIN / 2 log1p(t),   t = _F23_NUM u / (1 + _F23_SHIFT - _F23_SLOPE u)
_F1_B = math.exp(2.0 * _F1_SHIFT)
_F1_NUM = _F1_GAIN * 2.0 * _F1_B / (_F1_B + 1.0)
_F1_DEN = 1.0 + _F1_B
_F23_NUM = 2.0 * _F23_SLOPE / (1.0 - _F23_SHIFT)
_F23_HALF_GAIN = 0.5 * _F23_GAIN
_F23_POLE = 1.0 + _F23_SHIFT

# Taylor coefficients a_k = 1/(k + 1)!, k = 0 .. 11, of expm1(z) / z = sum a_k z^k (|z| <= 1/4)
_EXPM1_TAYLOR = tuple(1.0 / math.factorial(k + 1) for k in range(12))
# Taylor coefficients b_k = 2/(2k + 1), k = 0 .. 9, of log((1 + s)/(1 - s)) / s = sum b_k s^(2k)
# (|s| <= 0.172)
_LOG_TAYLOR = tuple(2.0 / (2 * k + 1) for k in range(10))
_LN2 = math.log(2.0)
_SQRT_HALF = math.sqrt(0.5)

#: The constants of :func:`drfm_weights`, in the order it reads them from the parameter array
#: (from DRFM_PARAM_WEIGHTS): the 12 Taylor coefficients of expm1 (at 0), the 10 of the log ratio
#: (at 12), then the scalars below.
DRFM_WEIGHT_CONSTANTS = _EXPM1_TAYLOR + _LOG_TAYLOR + (
    2.0 * _F1_SLOPE, _F23_NUM, _F23_POLE, _F23_SLOPE, _F1_DEN, _F1_NUM, _F23_HALF_GAIN, _LN2,
    256.0 * _SQRT_HALF, 16.0 * _SQRT_HALF, 4.0 * _SQRT_HALF, 2.0 * _SQRT_HALF)
(_W_F1_RATE, _W_F23_NUM, _W_F23_POLE, _W_F23_SLOPE, _W_F1_DEN, _W_F1_NUM, _W_F23_HALF_GAIN, _W_LN2,
 _W_R256, _W_R16, _W_R4, _W_R2) = range(22, 34)
DRFM_PARAM_SIZE = DRFM_PARAM_WEIGHTS + len(DRFM_WEIGHT_CONSTANTS)
_W0 = 0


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
def _expm1_bounded(y, w):
    """exp(y) - 1 for 0 <= y <= 8, in arithmetic only (no libm call: loops calling it vectorise).

    z = y / 32 (exact) gets the 12-term Taylor polynomial, whose truncation error is below
    1e-17 relative for z <= 1/4; five doublings e^(2z) - 1 = m (m + 2) rebuild the argument.
    Against 50-digit arithmetic within 3e-15 relative over the range, also near y = 0 where
    exp(y) - 1 would cancel.
    """
    z = y * (1.0 / 32.0)
    # Estrin's scheme: the same terms as Horner's with a third of its chain of dependent
    # operations (the element loop ran 4 % faster)
    z2 = z * z
    z4 = z2 * z2
    z8 = z4 * z4
    q0 = (w[_W0 + 0] + w[_W0 + 1] * z) + (w[_W0 + 2] + w[_W0 + 3] * z) * z2
    q1 = (w[_W0 + 4] + w[_W0 + 5] * z) + (w[_W0 + 6] + w[_W0 + 7] * z) * z2
    q2 = (w[_W0 + 8] + w[_W0 + 9] * z) + (w[_W0 + 10] + w[_W0 + 11] * z) * z2
    m = z * ((q0 + q1 * z4) + q2 * z8)
    for _ in range(5):
        m = m * (m + 2.0)
    return m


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
def _log_ratio_series(s, w):
    """log((1 + s)/(1 - s)) for |s| <= 0.172: the 10-term Taylor series in s^2 (truncation
    below 3e-17, within 5e-16 relative against 50-digit arithmetic), by Estrin's scheme as in
    :func:`_expm1_bounded`."""
    t = s * s
    t2 = t * t
    t4 = t2 * t2
    t8 = t4 * t4
    q0 = (w[_W0 + 12] + w[_W0 + 13] * t) + (w[_W0 + 14] + w[_W0 + 15] * t) * t2
    q1 = (w[_W0 + 16] + w[_W0 + 17] * t) + (w[_W0 + 18] + w[_W0 + 19] * t) * t2
    return s * ((q0 + q1 * t4) + (w[_W0 + 20] + w[_W0 + 21] * t) * t8)


@jit_inline
def drfm_weight_constants(params):
    """DRFM_WEIGHT_CONSTANTS read from the DRFM parameter array, as a tuple: a loop over elements
    that reads them once before it starts holds them as loop-invariant values."""
    p = params[DRFM_PARAM_WEIGHTS:DRFM_PARAM_SIZE]
    return (p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9], p[10], p[11], p[12], p[13], p[14], p[15],
            p[16], p[17], p[18], p[19], p[20], p[21], p[22], p[23], p[24], p[25], p[26], p[27], p[28], p[29], p[30],
            p[31], p[32], p[33])


@jit_inline
def drfm_weights(u1, u23, w):
    """Treers' weights f1(|v1|) and f23(|v23|), SPEC §4.2a step 5 (inputs clamped to [0, 1]).

    Both sums are rewritten exactly so that f(0) = 0 comes out without cancellation:
    tanh a + tanh b = 2 B (W - 1) / ((W + B)(B + 1)) with W = e^(2(a + b)), B = e^(2b), and
    atanh x + atanh b = 1/2 log(y / d), y = d + n, n = 2 (x + b) / (1 - b), d = 1 - x. With
    a = 3.62264 u - b the first needs expm1(7.24528 u) (``_expm1_bounded``); for the second,
    y / d <= 340 is scaled by 2^-k into [1/sqrt 2, sqrt 2) and log(y / d) = k ln 2 +
    log((1 + s)/(1 - s)), s = (y - d)/(y + d), where y - d is taken as n itself when k = 0
    (``_log_ratio_reduced``, ``_log_ratio_series``). The two quotients share one division:
    divisions and square roots queue for one unit, which the vectorised element loop keeps
    busy. Against 50-digit arithmetic the weights are within 2e-15 relative on [0, 1] (the
    former exp/log forms were within 6e-13 for u >= 1e-3 and lost all digits near 0, where
    they cancel). ``w`` is :func:`drfm_weight_constants`.
    """
    u1 = min(max(u1, 0.0), 1.0)
    u23 = min(max(u23, 0.0), 1.0)
    m = _expm1_bounded(w[_W_F1_RATE] * u1, w)
    n = w[_W_F23_NUM] * u23
    d = w[_W_F23_POLE] - w[_W_F23_SLOPE] * u23
    k, y = _log_ratio_reduced(d + n, d, w)
    s_num = n if k == 0.0 else y - d
    s_den = y + d
    f1_den = m + w[_W_F1_DEN]
    inv = 1.0 / (f1_den * s_den)
    f1 = w[_W_F1_NUM] * m * (s_den * inv)
    f23 = w[_W_F23_HALF_GAIN] * (k * w[_W_LN2] + _log_ratio_series(s_num * (f1_den * inv), w))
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
    ``w`` is :func:`drfm_weight_constants` of ``params``.
    """
    zeta = params[DRFM_PARAM_ZETA]
    # Every case below is computed and the answer selected (no branch), so that loops over
    # elements vectorise; divisors that may vanish are swapped for 1 first, so that the
    # discarded quotients stay finite (and NUMBA_DISABLE_JIT runs raise no ZeroDivisionError).
    # A (nearly) horizontal face has no plane of its own: it takes the plane of the motion,
    # or x when the motion has no horizontal part either.
    horizontal = abs(nz) > _HORIZONTAL_FACE
    hx = vx if horizontal else nx
    hy = vy if horizontal else ny
    h = math.sqrt(hx * hx + hy * hy)
    inv_h = 1.0 / (h if h > 0.0 else 1.0)
    planeless = horizontal and not h > 0.0
    e2x = 1.0 if planeless else hx * inv_h
    e2y = 0.0 if planeless else hy * inv_h
    # e1 = e2 x z
    e1x = e2y
    e1y = -e2x
    v1 = vx * e1x + vy * e1y
    v_e2 = vx * e2x + vy * e2y  # = v23.e2, since e1 is orthogonal to e2
    v23 = math.sqrt(v_e2 * v_e2 + vz * vz)
    # beta = atan2(b, a) + pi/2 with a = n.e2, b = n.z: cos(beta) = -b/r, sin(beta) = a/r, so
    # cos 2beta = (b^2 - a^2)/r^2 and sin 2beta = -2ab/r^2 (no square root)
    n_e2 = nx * e2x + ny * e2y
    r2 = n_e2 * n_e2 + nz * nz
    # gamma = -atan2(v23.z, v23.e2); atan2(0, 0) = 0 gives gamma = 0 (its weight f23(0) is 0)
    in_plane = v23 > 0.0
    v23_or_1 = v23 if in_plane else 1.0
    # 1/r^2 and 1/v23 from one division (divisions and square roots queue for one unit)
    inv = 1.0 / (r2 * v23_or_1)
    inv_r2 = v23_or_1 * inv
    inv_v23 = r2 * inv
    cos_2b = (nz * nz - n_e2 * n_e2) * inv_r2
    sin_2b = -2.0 * n_e2 * nz * inv_r2
    cos_gamma = v_e2 * inv_v23 if in_plane else 1.0
    sin_gamma = -vz * inv_v23 if in_plane else 0.0
    alpha_x, alpha_z = li_alpha_2b(cos_2b, sin_2b, cos_gamma, sin_gamma, params[DRFM_PARAM_LI:DRFM_PARAM_RAMP])
    alpha_x *= zeta
    alpha_z *= zeta
    alpha_y = zeta * params[DRFM_PARAM_LATERAL]
    f1, f23 = drfm_weights(abs(v1), v23, w)
    sign_v1 = 1.0 if v1 > 0.0 else (-1.0 if v1 < 0.0 else 0.0)
    lateral = f1 * alpha_y * sign_v1
    sx = -f23 * alpha_x * e2x - lateral * e1x
    sy = -f23 * alpha_x * e2y - lateral * e1y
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
