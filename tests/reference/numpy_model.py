"""Slow, obviously-correct NumPy reference of the wheel-sand force model (SPEC section 4).

This module exists only to check the Numba kernels in tests. It is written for
clarity, not speed: every step of SPEC section 4 is one or two vectorised NumPy
lines, in the order the SPEC lists them. SI units throughout (m, m/s, rad/s,
N, N/m^3); angles in radians.

Frames (SPEC section 1): world frame with Z up, the sand surface a horizontal
plane. Forces are those of the sand on the wheel.

Choices the SPEC leaves open, made here and documented:

* DRFM (section 4.2a, step 1): when the normal is near-vertical and the
  horizontal part of the velocity direction vanishes too (norm below
  ``_TINY_HORIZONTAL``), "any horizontal unit vector" is taken to be world X.
  For an exactly vertical normal the result does not depend on that choice; for a
  normal tilted by less than the 1e-3 threshold it does (slightly).
* Poppy-seed coefficient sets (section 4.1) are kept in the table's own unit,
  N/cm^3; with ``zeta = 1e6`` (N/m^3 per N/cm^3) ``drfm_stress`` then returns
  N/m^3. The generic set is dimensionless and is scaled by ``zeta`` [N/m^3].
* Dynamic term (section 4.3): the true speed |v| is used (zero at rest), even
  below the 1e-6 m/s rest threshold where the direction is replaced by -Z.
"""

import numpy as np

# ---------------------------------------------------------------------------
# Coefficients
# ---------------------------------------------------------------------------

#: SPEC 4.1, "generic" column (dimensionless, multiplied by zeta), in the order
#: A00, A10, B11, B01, B-11, C11, C01, C-11, D10.
GENERIC_LI = np.array([0.206, 0.169, 0.212, 0.358, 0.055, -0.124, 0.253, 0.007, 0.088])

#: SPEC 4.1, poppy seeds loosely packed [N/cm^3], same order as GENERIC_LI.
POPPY_LOOSE_LI = np.array([0.051, 0.047, 0.053, 0.083, 0.020, -0.026, 0.057, 0.000, 0.025])

#: SPEC 4.1, poppy seeds closely packed [N/cm^3], same order as GENERIC_LI.
POPPY_CLOSE_LI = np.array([0.094, 0.092, 0.092, 0.151, 0.035, -0.039, 0.086, 0.018, 0.046])

#: SPEC 4.2b table: c_{i,k}; row i-1 is f_i, column k-1 is basis term k (dimensionless).
RFT3D_COEFFS = np.array(
    [
        # k:  1         2         3         4         5         6         7         8         9        10
        #    11        12        13        14        15        16        17        18        19        20
        [0.00212, -0.02320, -0.20890, -0.43083, -0.00259, 0.48872, -0.00415, 0.07204, -0.02750, -0.08772,
         0.01992, -0.45961, 0.40799, -0.10107, -0.06576, 0.05664, -0.09269, 0.01892, 0.01033, 0.15120],
        [-0.06796, -0.10941, 0.04725, -0.06914, -0.05835, -0.65880, -0.11985, -0.25739, -0.26834, 0.02692,
         -0.00736, 0.63758, 0.08997, 0.21069, 0.04748, 0.20406, 0.18519, 0.04934, 0.13527, -0.33207],
        [-0.02634, -0.03436, 0.45256, 0.00835, 0.02553, -1.31290, -0.05532, 0.06790, -0.16404, 0.02287,
         0.02927, 0.95406, -0.00131, -0.11028, 0.01487, -0.02730, 0.10911, -0.04097, 0.07881, -0.27519],
    ]
)

_Z_HAT = np.array([0.0, 0.0, 1.0])
_X_HAT = np.array([1.0, 0.0, 0.0])

# SPEC 4.2a step 1: switch to the velocity's horizontal part when |n_z| exceeds this.
_NEAR_VERTICAL = 1.0 - 1e-3
# Below this norm a horizontal part is treated as vanished (SPEC 4.2a step 1 fallback).
_TINY_HORIZONTAL = 1e-12
# SPEC 4 step 2: slower than this [m/s] counts as at rest.
_REST_SPEED = 1e-6
# SPEC 4 step 3: leading if n.v_hat exceeds this.
_LEADING_EPS = 1e-9


def _cross(a, b):
    """The cross product of 3-vectors (or of rows of (N,3) arrays, broadcast), by the same
    products and differences as ``np.cross`` and so to the same bits. ``np.cross`` spends some
    20 us per call on moving axes, which the per-triangle loops of the clipped reference call
    tens of thousands of times per wheel."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.ndim == 1 and b.ndim == 1:
        a0, a1, a2 = a.tolist()
        b0, b1, b2 = b.tolist()
        return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack(np.broadcast_arrays(a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0), axis=-1)


def _dot(a, b):
    """Row-wise dot product of (N,3) arrays -> (N,)."""
    return np.sum(a * b, axis=-1)


# ---------------------------------------------------------------------------
# SPEC 4.1: Li, Zhang & Goldman 2013 Fourier fit
# ---------------------------------------------------------------------------


def li_alpha(beta, gamma, coeffs):
    """Li-Zhang-Goldman stress-per-depth functions, Fourier form (SPEC 4.1).

        alpha_z = A00 + A10 cos2b + B11 sin(2b+g) + B01 sin g + B-11 sin(-2b+g)
        alpha_x = C11 cos(2b+g) + C01 cos g + C-11 cos(-2b+g) + D10 sin2b

    Parameters
    ----------
    beta : (...) attack angle of the element in its vertical plane [rad]
    gamma : (...) direction of motion in that plane, +pi/2 straight down [rad];
        broadcast against ``beta``
    coeffs : (9,) A00, A10, B11, B01, B-11, C11, C01, C-11, D10 (e.g. GENERIC_LI,
        dimensionless; the poppy sets are in N/cm^3)

    Returns
    -------
    alpha_x, alpha_z : (...) horizontal drag (positive opposes motion into the
        face) and vertical lift (positive up), in the unit of ``coeffs``.
    """
    beta = np.asarray(beta, dtype=float)
    gamma = np.asarray(gamma, dtype=float)
    a00, a10, b11, b01, bm11, c11, c01, cm11, d10 = np.asarray(coeffs, dtype=float)
    alpha_z = (
        a00
        + a10 * np.cos(2.0 * beta)
        + b11 * np.sin(2.0 * beta + gamma)
        + b01 * np.sin(gamma)
        + bm11 * np.sin(-2.0 * beta + gamma)
    )
    alpha_x = (
        c11 * np.cos(2.0 * beta + gamma)
        + c01 * np.cos(gamma)
        + cm11 * np.cos(-2.0 * beta + gamma)
        + d10 * np.sin(2.0 * beta)
    )
    return alpha_x, alpha_z


# ---------------------------------------------------------------------------
# SPEC 4.2a: model "drfm"
# ---------------------------------------------------------------------------


def _treers_f1(u):
    """Treers weight for the motion across the element's vertical plane (SPEC 4.2a step 5).

    u : (N,) |v_1|, clamped to [0, 1] here [-]; returns (N,) weight, f1(0)=0, f1(1)=1.
    """
    u = np.clip(u, 0.0, 1.0)
    return 0.440850 * (np.tanh(3.622640 * u - 1.609108) + np.tanh(1.609108)) / 0.832325


def _treers_f23(u):
    """Treers weight for the motion within the element's vertical plane (SPEC 4.2a step 5).

    u : (N,) |v_23|, clamped to [0, 1] here [-]; returns (N,) weight, f23(0)=0, f23(1)=1.
    """
    u = np.clip(u, 0.0, 1.0)
    return 1.993927 * (np.arctanh(1.611468 * u - 0.973746) + np.arctanh(0.973746)) / 5.810836


def _horizontal_unit(w):
    """Horizontal part of rows of w, normalised, and its norm before normalising.

    w : (N,3) vectors; returns ((N,3) unit horizontal vectors (zeros where the
    horizontal part is below _TINY_HORIZONTAL), (N,) norms of the horizontal part).
    """
    h = w.copy()
    h[:, 2] = 0.0
    norm = np.linalg.norm(h, axis=1)
    safe = np.where(norm > _TINY_HORIZONTAL, norm, 1.0)
    unit = np.where((norm > _TINY_HORIZONTAL)[:, None], h / safe[:, None], 0.0)
    return unit, norm


def _drfm_frame(n, v):
    """Element frame (e1, e2, e3) of the DRFM plane decomposition (SPEC 4.2a step 1).

    e3 = Z; e2 = horizontal part of n normalised, or, if |n_z| > 1 - 1e-3, the
    horizontal part of v normalised, or, if that vanishes too, world X (our pick of
    "any horizontal unit vector"); e1 = e2 x e3.

    n : (N,3) outward unit normals [-]; v : (N,3) unit velocity directions [-].
    Returns e1, e2 : (N,3) unit vectors [-].
    """
    n = np.asarray(n, dtype=float).reshape(-1, 3)
    v = np.asarray(v, dtype=float).reshape(-1, 3)
    n_h, _ = _horizontal_unit(n)
    v_h, v_h_norm = _horizontal_unit(v)
    near_vertical = np.abs(n[:, 2]) > _NEAR_VERTICAL
    fallback = np.where((v_h_norm > _TINY_HORIZONTAL)[:, None], v_h, _X_HAT[None, :])
    e2 = np.where(near_vertical[:, None], fallback, n_h)
    e1 = _cross(e2, _Z_HAT[None, :])
    return e1, e2


def drfm_stress(n, v, zeta, coeffs=GENERIC_LI, lateral=None):
    """Stress per unit depth of model "drfm" (SPEC 4.2a steps 1-6).

    Plane decomposition (Treers, Cao & Stuart 2021, on Li's functions, SPEC 4.1):
      1. e3 = Z, e2 = horizontal normal (see ``_drfm_frame``), e1 = e2 x e3.
      2. v1 = v.e1, v23 = v - v1 e1.
      3. beta = atan2(n.Z, n.e2) + pi/2, gamma = -atan2(v23.Z, v23.e2).
      4. alpha_x, alpha_z = zeta * li_alpha(beta, gamma, coeffs); alpha_y = zeta * lateral.
      5. Treers weights f1(|v1|), f23(|v23|).
      6. sigma = f23 (alpha_z Z - alpha_x e2) - f1 alpha_y sign(v1) e1.

    Parameters
    ----------
    n : (N,3) outward unit normals [-]
    v : (N,3) unit velocity directions of leading elements [-]
    zeta : scale [N/m^3] (vertical stress per depth under a horizontal plate
        pushed down, for GENERIC_LI; 1e6 per N/cm^3 for the poppy sets)
    coeffs : (9,) Li coefficients, order of GENERIC_LI
    lateral : lateral drag coefficient in the unit of ``coeffs``; default
        li_alpha(0, 0, coeffs)[0], the drag of a horizontal plate dragged
        horizontally (0.136 for GENERIC_LI)

    Returns
    -------
    sigma : (N,3) stress per unit depth on the element, world frame [N/m^3]
    """
    n = np.asarray(n, dtype=float).reshape(-1, 3)
    v = np.asarray(v, dtype=float).reshape(-1, 3)
    if lateral is None:
        lateral = float(li_alpha(0.0, 0.0, coeffs)[0])

    # step 1
    e1, e2 = _drfm_frame(n, v)
    # step 2
    v1 = _dot(v, e1)
    v23 = v - v1[:, None] * e1
    # step 3
    beta = np.arctan2(n[:, 2], _dot(n, e2)) + np.pi / 2.0
    gamma = -np.arctan2(v23[:, 2], _dot(v23, e2))
    # step 4
    alpha_x, alpha_z = li_alpha(beta, gamma, coeffs)
    alpha_x = zeta * alpha_x
    alpha_z = zeta * alpha_z
    alpha_y = zeta * lateral
    # step 5
    f1 = _treers_f1(np.abs(v1))
    f23 = _treers_f23(np.linalg.norm(v23, axis=1))
    # step 6
    in_plane = alpha_z[:, None] * _Z_HAT[None, :] - alpha_x[:, None] * e2
    across = alpha_y * np.sign(v1)[:, None] * e1
    return f23[:, None] * in_plane - f1[:, None] * across


# ---------------------------------------------------------------------------
# SPEC 4.2b: model "rft3d"
# ---------------------------------------------------------------------------


def _rft3d_basis(x1, x2, x3):
    """The 20 polynomial basis terms T_k of 3D-RFT (SPEC 4.2b step 3).

    x1, x2, x3 : (N,) -v_z, -n_d,z, n_d.v [-]; returns (N,20), column k-1 = T_k.
    """
    return np.stack(
        [
            np.ones_like(x1),
            x1,
            x2,
            x3,
            x1**2,
            x2**2,
            x3**2,
            x1 * x2,
            x2 * x3,
            x3 * x1,
            x1**3,
            x2**3,
            x3**3,
            x1 * x2**2,
            x2 * x1**2,
            x2 * x3**2,
            x3 * x2**2,
            x3 * x1**2,
            x1 * x3**2,
            x1 * x2 * x3,
        ],
        axis=1,
    )


def rft3d_stress(n, v, xi_n, mu_surf, coeffs=RFT3D_COEFFS):
    """Stress per unit depth of model "rft3d" (Agarwal, Goldman & Kamrin 2023; SPEC 4.2b steps 1-6).

      1. n_d = n if n_z < 0 else -n (an exactly vertical face takes n_d = -n).
      2. x1 = -v_z, x2 = -n_d,z, x3 = n_d.v.
      3. f_i = sum_k c_ik T_k(x1, x2, x3).
      4. alpha_gen = f1 n_d + f2 v - f3 Z.
      5. s_n = alpha_gen.n, alpha_t = alpha_gen - s_n n; s_n <- -|s_n|;
         alpha_t <- -alpha_t if alpha_t.v > 0.
      6. alpha = xi_n [s_n n + min(1, mu_surf |s_n| / |alpha_t|) alpha_t]
         (a zero alpha_t stays zero).

    Parameters
    ----------
    n : (N,3) outward unit normals [-]
    v : (N,3) unit velocity directions of leading elements [-]
    xi_n : media scale [N/m^3] (SPEC 4.2b step 7, see ``rft3d_scale``)
    mu_surf : wheel-grain surface friction coefficient [-]
    coeffs : (3,20) c_ik [-]

    Returns
    -------
    alpha : (N,3) stress per unit depth on the element, world frame [N/m^3]
    """
    n = np.asarray(n, dtype=float).reshape(-1, 3)
    v = np.asarray(v, dtype=float).reshape(-1, 3)
    coeffs = np.asarray(coeffs, dtype=float)

    # step 1 (tie n_z == 0 -> n_d = -n, as the SPEC's worked values require)
    n_d = np.where((n[:, 2] < 0.0)[:, None], n, -n)
    # step 2
    x1 = -v[:, 2]
    x2 = -n_d[:, 2]
    x3 = _dot(n_d, v)
    # step 3
    f = _rft3d_basis(x1, x2, x3) @ coeffs.T  # (N,3): f1, f2, f3
    # step 4
    alpha_gen = f[:, 0:1] * n_d + f[:, 1:2] * v - f[:, 2:3] * _Z_HAT[None, :]
    # step 5
    s_n = _dot(alpha_gen, n)
    alpha_t = alpha_gen - s_n[:, None] * n
    s_n = -np.abs(s_n)
    alpha_t = np.where((_dot(alpha_t, v) > 0.0)[:, None], -alpha_t, alpha_t)
    # step 6
    t_norm = np.linalg.norm(alpha_t, axis=1)
    cap_ratio = np.where(
        t_norm > 0.0, mu_surf * np.abs(s_n) / np.where(t_norm > 0.0, t_norm, 1.0), 1.0
    )
    scale_t = np.minimum(1.0, cap_ratio)
    return xi_n * (s_n[:, None] * n + scale_t[:, None] * alpha_t)


def rft3d_scale(density_kg_m3, mu_internal, g=9.81):
    """Media scale of 3D-RFT, xi_n = rho_c g (894 mu^3 - 386 mu^2 + 89 mu) (SPEC 4.2b step 7).

    density_kg_m3 : bulk density rho_c [kg/m^3]; mu_internal : internal friction
    coefficient [-]; g : gravity [m/s^2]. Returns xi_n [N/m^3].
    """
    mu = mu_internal
    return density_kg_m3 * g * (894.0 * mu**3 - 386.0 * mu**2 + 89.0 * mu)


# ---------------------------------------------------------------------------
# SPEC 4 steps 1-5 and 4.3: one wheel's wrench
# ---------------------------------------------------------------------------


def wheel_wrench(
    centroids_b,
    normals_b,
    areas,
    R_wb,
    centre_w,
    v_centre_w,
    omega_w,
    surface_z,
    model,
    zeta_or_xi,
    mu_surf=0.4,
    coeffs=None,
    lateral=None,
    dyn_coef=0.0,
    leading_ramp_deg=0.0,
):
    """Force and moment of the sand on one wheel, summed over its triangles (SPEC 4 steps 1-5, 4.3).

      1. p_j = c + R p_b,j;  n_j = R n_b,j.
      2. v_j = v_c + Omega x (p_j - c); v_hat = v/|v|, or -Z if |v| < 1e-6 m/s.
      3. d_j = surface_z - p_j,z; contributes if d_j > 0 and n_j.v_hat > 1e-9, with the
         weight w_j = clip(n_j.v_hat / sin(theta_0), 0, 1) of the leading ramp (w_j = 1
         for theta_0 = 0, the sharp rule).
      4. F_j = w_j sigma_j d_j A_j + F_dyn,j,
         F_dyn,j = -dyn_coef |v_j|^2 (n_j.v_hat) A_j v_hat (SPEC 4.3, no depth factor;
         |v_j| the true speed).
      5. F = sum F_j, M = sum (p_j - c) x F_j.

    Parameters
    ----------
    centroids_b : (N,3) triangle centroids, wheel body frame, relative to the centre [m]
    normals_b : (N,3) outward unit normals, wheel body frame [-]
    areas : (N,) triangle areas [m^2]
    R_wb : (3,3) rotation body -> world [-]
    centre_w : (3,) wheel centre, world frame [m]
    v_centre_w : (3,) velocity of the wheel centre, world frame [m/s]
    omega_w : (3,) wheel angular velocity, world frame [rad/s]
    surface_z : height of the flat sand surface [m]
    model : 'drfm' (SPEC 4.2a) or 'rft3d' (SPEC 4.2b)
    zeta_or_xi : the model's scale, zeta or xi_n [N/m^3]
    mu_surf : surface friction coefficient for 'rft3d' [-]
    coeffs : model coefficients; None -> GENERIC_LI ('drfm') or RFT3D_COEFFS ('rft3d')
    lateral : 'drfm' lateral drag coefficient (see ``drfm_stress``)
    dyn_coef : lambda * rho_c of the dynamic term [kg/m^3]; 0 disables it
    leading_ramp_deg : theta_0 of the leading ramp [deg]; 0 is the sharp rule

    Returns
    -------
    force_w : (3,) total force of the sand on the wheel, world frame [N]
    moment_w : (3,) total moment about the wheel centre, world frame [N m]
    n_buried : number of triangles with d > 0, leading or not
    """
    centroids_b = np.asarray(centroids_b, dtype=float).reshape(-1, 3)
    normals_b = np.asarray(normals_b, dtype=float).reshape(-1, 3)
    areas = np.asarray(areas, dtype=float).reshape(-1)
    R_wb = np.asarray(R_wb, dtype=float)
    centre_w = np.asarray(centre_w, dtype=float)
    v_centre_w = np.asarray(v_centre_w, dtype=float)
    omega_w = np.asarray(omega_w, dtype=float)

    # step 1
    r_w = centroids_b @ R_wb.T  # p_j - c, world frame
    p_w = centre_w[None, :] + r_w
    n_w = normals_b @ R_wb.T
    # step 2
    vel_w = v_centre_w[None, :] + _cross(omega_w[None, :], r_w)
    speed = np.linalg.norm(vel_w, axis=1)
    moving = speed >= _REST_SPEED
    v_hat = np.where(
        moving[:, None],
        vel_w / np.where(moving, speed, 1.0)[:, None],
        -_Z_HAT[None, :],
    )
    # step 3
    depth = surface_z - p_w[:, 2]
    buried = depth > 0.0
    n_dot_v = _dot(n_w, v_hat)
    active = buried & (n_dot_v > _LEADING_EPS)
    n_buried = int(np.count_nonzero(buried))

    force_w = np.zeros(3)
    moment_w = np.zeros(3)
    if not np.any(active):
        return force_w, moment_w, n_buried

    n_a = n_w[active]
    v_a = v_hat[active]
    d_a = depth[active]
    A_a = areas[active]
    r_a = r_w[active]

    # step 4, quasi-static part
    if model == "drfm":
        c = GENERIC_LI if coeffs is None else coeffs
        sigma = drfm_stress(n_a, v_a, zeta_or_xi, coeffs=c, lateral=lateral)
    elif model == "rft3d":
        c = RFT3D_COEFFS if coeffs is None else coeffs
        sigma = rft3d_stress(n_a, v_a, zeta_or_xi, mu_surf, coeffs=c)
    else:
        raise ValueError(f"unknown model {model!r}; expected 'drfm' or 'rft3d'")
    if leading_ramp_deg == 0.0:
        weight = np.ones(len(d_a))
    else:
        weight = np.clip(n_dot_v[active] / np.sin(np.radians(leading_ramp_deg)), 0.0, 1.0)
    forces = sigma * (weight * d_a * A_a)[:, None]
    # step 4, dynamic part (SPEC 4.3)
    forces = forces - (dyn_coef * speed[active] ** 2 * n_dot_v[active] * A_a)[:, None] * v_a

    # step 5
    force_w = forces.sum(axis=0)
    moment_w = _cross(r_a, forces).sum(axis=0)
    return force_w, moment_w, n_buried


# ---------------------------------------------------------------------------
# SPEC 4 step 3, "Quadrature": the clipped rule
# ---------------------------------------------------------------------------


def _clip_polygon(points, values):
    """Sutherland-Hodgman: the part of a convex polygon where an affine function is positive.

    points : list of (3,) corners [m]; values : the function at each corner (affine along
    the edges). Returns the clipped polygon's corners and their function values.
    """
    out_p, out_f = [], []
    count = len(points)
    for i in range(count):
        p, q = points[i], points[(i + 1) % count]
        fp, fq = values[i], values[(i + 1) % count]
        if fp > 0.0:
            out_p.append(p)
            out_f.append(fp)
        if (fp > 0.0) != (fq > 0.0):
            t = fp / (fp - fq)
            out_p.append(p + t * (q - p))
            out_f.append(0.0)
    return out_p, out_f


# a rule exact for cubics on a triangle (Strang and Fix): barycentric points and weights
_CUBIC_POINTS = np.array([[1 / 3, 1 / 3, 1 / 3], [0.6, 0.2, 0.2], [0.2, 0.6, 0.2], [0.2, 0.2, 0.6]])
_CUBIC_WEIGHTS = np.array([-27 / 48, 25 / 48, 25 / 48, 25 / 48])


def clipped_part(corners_w, surface_z, lead_at, lead_full=0.0):
    """Area and weighted depth moments of the buried (depth > 0), leading (lead_at(p) > 0) part
    of one flat triangle, by clipping it at the lines and integrating fans of triangles.

    corners_w : (3,3) world corners [m]; lead_at : function of a point, affine over the
    triangle (n.v of a rigid wheel); lead_full : where the leading ramp's weight w = min(lead /
    lead_full, 1) reaches 1 (0: w = 1, the sharp rule). The part beyond lead_full is integrated
    in closed form, the ramp below it by a rule exact for cubics. Returns (area [m^2], int w d dA
    [m^3], int w d p dA [m^4]), the area that of the whole buried, leading part.
    """
    points = [np.asarray(c, dtype=float) for c in corners_w]
    points, _ = _clip_polygon(points, [surface_z - p[2] for p in points])
    if len(points) >= 3:
        points, _ = _clip_polygon(points, [lead_at(p) for p in points])
    area = sum(0.5 * np.linalg.norm(_cross(points[i] - points[0], points[i + 1] - points[0]))
               for i in range(1, len(points) - 1))
    if lead_full > 0.0 and len(points) >= 3:
        full, _ = _clip_polygon(points, [lead_at(p) - lead_full for p in points])
        ramp, _ = _clip_polygon(points, [lead_full - lead_at(p) for p in points])
    else:
        full, ramp = points, []
    moment, first = 0.0, np.zeros(3)
    for i in range(1, len(full) - 1):
        tri = [full[0], full[i], full[i + 1]]
        a = 0.5 * np.linalg.norm(_cross(tri[1] - tri[0], tri[2] - tri[0]))
        d = np.array([surface_z - p[2] for p in tri])
        moment += a * d.sum() / 3.0
        # the integral of a product of two affine functions over a triangle
        first += a / 12.0 * (d.sum() * sum(tri) + sum(di * p for di, p in zip(d, tri)))
    for i in range(1, len(ramp) - 1):
        tri = np.array([ramp[0], ramp[i], ramp[i + 1]])
        a = 0.5 * np.linalg.norm(_cross(tri[1] - tri[0], tri[2] - tri[0]))
        for bary, weight in zip(_CUBIC_POINTS, _CUBIC_WEIGHTS):
            p = bary @ tri
            wd = lead_at(p) / lead_full * (surface_z - p[2])
            moment += a * weight * wd
            first += a * weight * wd * p
    return area, moment, first


def clipped_wheel_wrench(corners_b, normals_b, R_wb, centre_w, v_centre_w, omega_w, surface_z, model, zeta_or_xi,
                         mu_surf=0.4, dyn_coef=0.0, leading_ramp_deg=0.0):
    """``wheel_wrench`` with the clipped quadrature (SPEC 4 step 3): each flat triangle is cut
    at the surface and at n.v = 0 (v = v_c + Omega x r, affine over it), and its buried,
    leading part counts with the stress and the velocity taken at that part's weighted centroid
    r*, the integral int w d dA exactly, w = min(n.v / (sin theta_0 |v_c|), 1) the leading ramp's
    weight with |v_c| the speed at the triangle's centroid (1 for the sharp rule), and the area
    of the part in the dynamic term. A wheel none of whose corners moves as fast as 1e-6 m/s
    presses straight down (n.v replaced by -n_z, |v_c| by 1).

    corners_b : (N,3,3) triangle corners, wheel body frame [m]; the rest as ``wheel_wrench``.
    Returns force_w (3,), moment_w (3,) [N, N m] and the number of triangles with a buried,
    leading part.
    """
    corners_b = np.asarray(corners_b, dtype=float)
    R_wb = np.asarray(R_wb, dtype=float)
    centre_w = np.asarray(centre_w, dtype=float)
    v_centre_w = np.asarray(v_centre_w, dtype=float)
    omega_w = np.asarray(omega_w, dtype=float)
    r_corners = corners_b @ R_wb.T  # (N,3,3) corners - c, world frame
    n_w = np.asarray(normals_b, dtype=float) @ R_wb.T
    speeds = np.linalg.norm(v_centre_w + _cross(omega_w, r_corners.reshape(-1, 3)), axis=1)
    at_rest = speeds.max() < _REST_SPEED
    lowest = (centre_w[2] + r_corners[:, :, 2]).min(axis=1)
    force_w, moment_w, touched = np.zeros(3), np.zeros(3), 0
    for j in np.flatnonzero(lowest < surface_z):
        n = n_w[j]
        if at_rest:
            def lead_at(p, n=n):
                return -n[2]
        else:
            def lead_at(p, n=n):
                return float(n @ (v_centre_w + _cross(omega_w, p - centre_w)))
        # the ramp's weight is affine in n.v with |v| taken at the triangle's centroid
        if leading_ramp_deg == 0.0:
            lead_full = 0.0
        else:
            centroid_speed = 1.0 if at_rest else np.linalg.norm(
                v_centre_w + _cross(omega_w, r_corners[j].mean(axis=0)))
            lead_full = np.sin(np.radians(leading_ramp_deg)) * centroid_speed
        area, moment, first = clipped_part(centre_w + r_corners[j], surface_z, lead_at, lead_full)
        if not (area > 0.0 and moment > 0.0):
            continue
        touched += 1
        r = first / moment - centre_w
        vel = v_centre_w + _cross(omega_w, r)
        speed = np.linalg.norm(vel)
        v_hat = vel / speed if speed >= _REST_SPEED else -_Z_HAT
        n_dot_v = float(n @ v_hat)
        if not n_dot_v > _LEADING_EPS:
            continue
        if model == "drfm":
            sigma = drfm_stress(n[None], v_hat[None], zeta_or_xi)[0]
        else:
            sigma = rft3d_stress(n[None], v_hat[None], zeta_or_xi, mu_surf)[0]
        f = sigma * moment - dyn_coef * (speed if speed >= _REST_SPEED else 0.0) ** 2 * n_dot_v * area * v_hat
        force_w += f
        moment_w += _cross(r, f)
    return force_w, moment_w, touched
