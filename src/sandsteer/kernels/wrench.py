"""Wrench of the sand on one wheel: the sum over its buried, leading triangles (SPEC §4).

The triangles of a wheel are stored sorted into bins by their angle psi about the wheel's axle
(body y axis) and, within an angle, by radius band. Each bin carries the range of its
centroids' angle, radius and axial position, which bounds from below the height of any of
its centroids for a given wheel orientation. Only bins whose bound reaches below the surface
are visited, so the cost follows the number of buried triangles, not the size of the mesh.

Frames (SPEC §1): a ``_b`` suffix is the wheel's own mesh frame (its "body", as force.py calls
it: the wheel frame W turned by the spin angle about the axle y_w, origin at the wheel
centre); an ``I_`` prefix is the world frame I; ``I_R_mesh`` turns mesh coordinates into I.

Array conventions (all float64, SI; the mesh arrays C-contiguous):
    centroids_b (N, 3)  triangle centroids in the wheel body frame, about the wheel centre [m]
    normals_b   (N, 3)  outward unit normals in the wheel body frame [-]
    areas       (N,)    triangle areas [m^2]
    vertices_b  (N, 3, 3) the corners of each triangle, body frame [m] (not read: rows_b has them)
    reach_b     (N,)    distance of each triangle's farthest corner from its centroid [m] (not read)
    bin_start   (K+1,)  int64 offsets: the triangles of bin k are bin_start[k]:bin_start[k+1]
    bin_bounds  (K, 8)  per bin: cos psi_lo, sin psi_lo, cos psi_hi, sin psi_hi, psi_lo,
                        psi_hi [rad], rho_min, rho_max [m]; and bin_y (K, 2) y_min, y_max [m]:
                        the ranges of the bin's centroids (centroid rule) or of all their
                        corners (clipped rule: (K + 1, 8) and (K + 1, 2), row K the ranges of
                        every corner of the wheel, its angles all of them)
    bin k = i_psi * n_rho + i_rho, i_psi over n_psi equal sectors of [-pi, pi); within a bin
                        the triangles are sorted by radius rho
    rows_b      (MESH_ROWS, M) the mesh as rows (:func:`mesh_rows`): centroid x, y, z [m], normal
                        x, y, z [-], area [m^2], the corners (9) [m]; M >= N + SPAN_PAD, the
                        padding rows are a level face of no area that the kernel never counts
"""

import math

import numpy as np

from .jit import jit, jit_fused, jit_inline, stack_empty
from .stress import (LEADING_THRESHOLD, MODEL_DRFM, MODEL_RFT3D, drfm_weight_constants, element_stress_w,
                     leading_ramp_inverse, leading_weight)

#: Below this speed an element counts as at rest and presses straight down (SPEC §4 step 2).
REST_SPEED_M_S = 1e-6
# Bounds are compared with this slack [m] so that round-off in the per-triangle depth can
# never make the cull drop a triangle that the full scan would count.
_CULL_SLACK_M = 1e-9

# Layout of the output buffer: force (3) [N], moment (3) [N m].
WRENCH_SIZE = 6


@jit_inline
def _bin_may_be_buried(k, bin_bounds, bin_y, gx, gy, gz, g_planar, psi_low, limit):
    """Lower bound test: can any centroid of bin k lie below the surface?

    With g the world up axis in body coordinates, a centroid at (rho cos psi, y, rho sin psi)
    has height c_z + rho (g_x cos psi + g_z sin psi) + g_y y; it is buried when that falls
    below z_s, i.e. when the body-frame part falls below ``limit`` = z_s - c_z. The angular
    factor is minimal at psi_low (where it is -|g_xz|) or at an end of the bin's range.
    """
    a_lo = gx * bin_bounds[k, 0] + gz * bin_bounds[k, 1]
    a_hi = gx * bin_bounds[k, 2] + gz * bin_bounds[k, 3]
    a_min = min(a_lo, a_hi)
    if bin_bounds[k, 4] <= psi_low <= bin_bounds[k, 5]:
        a_min = -g_planar
    if a_min < 0.0:
        radial = a_min * bin_bounds[k, 7]
    else:
        radial = a_min * bin_bounds[k, 6]
    axial = min(gy * bin_y[k, 0], gy * bin_y[k, 1])
    return radial + axial - _CULL_SLACK_M < limit


#: Quadratures (SPEC §4 step 3): the centroid rule, and the exact clipping of each flat triangle
#: at the surface and at n.v = 0, the leading ramp's weight integrated over what remains, with the
#: stress at its weighted centroid.
QUADRATURE_CENTROID = 0
QUADRATURE_CLIPPED = 1


# --- the clipped rule (SPEC §4 step 3, "Quadrature") ---------------------------------------
# A vertex of a clipped piece is (u, v, d, l): its barycentric coordinates lambda_1, lambda_2 in
# the triangle (lambda_0 = 1 - u - v), and the depth d and the leading function l = n.v there,
# both affine over a flat triangle of a rigid wheel, so that cutting an edge interpolates all four.


@jit_inline
def _cut(a, b, fa, fb):
    """The point of edge a-b where f (fa at a, fb at b, of opposite signs) vanishes."""
    t = fa / (fa - fb)
    return (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2]),
            a[3] + t * (b[3] - a[3]))


@jit_inline
def _split(p, q, r, fp, fq, fr):
    """Triangle p, q, r cut to where f > 0 (fp, fq, fr at its corners): (count, t1, t2), the part
    as count = 0, 1 or 2 triangles (corner tuples; unused ones repeat t1)."""
    inside = (fp > 0.0) + (fq > 0.0) + (fr > 0.0)
    if inside == 3 or inside == 0:
        return (1 if inside == 3 else 0), (p, q, r), (p, q, r)
    # x is the corner alone on its side, y and z follow it in the triangle's order
    if (fp > 0.0) != (fq > 0.0) and (fp > 0.0) != (fr > 0.0):
        x, y, z, fx, fy, fz = p, q, r, fp, fq, fr
    elif (fq > 0.0) != (fp > 0.0) and (fq > 0.0) != (fr > 0.0):
        x, y, z, fx, fy, fz = q, r, p, fq, fr, fp
    else:
        x, y, z, fx, fy, fz = r, p, q, fr, fp, fq
    a = _cut(x, y, fx, fy)
    b = _cut(x, z, fx, fz)
    if inside == 1:
        return 1, (x, a, b), (x, a, b)
    return 2, (a, y, z), (a, z, b)


@jit_inline
def _piece_moments(t):
    """Area and depth moments of piece t over the triangle's area: (|t|/|T|, int d lambda_k dA / |T|
    for k = 0, 1, 2), exact for d affine: int f g = |t|/12 (sum f sum g + sum f_i g_i) over a
    triangle with corner values f_i, g_i."""
    p, q, r = t
    frac = abs((q[0] - p[0]) * (r[1] - p[1]) - (r[0] - p[0]) * (q[1] - p[1]))
    d_sum = p[2] + q[2] + r[2]
    u_sum = p[0] + q[0] + r[0]
    v_sum = p[1] + q[1] + r[1]
    du = p[2] * p[0] + q[2] * q[0] + r[2] * r[0]
    dv = p[2] * p[1] + q[2] * q[1] + r[2] * r[1]
    k = frac / 12.0
    i1 = k * (d_sum * u_sum + du)
    i2 = k * (d_sum * v_sum + dv)
    i0 = k * (d_sum * (3.0 - u_sum - v_sum) + (d_sum - du - dv))
    return frac, i0, i1, i2


@jit_inline
def _weighted_piece_moments(t, offset, inv_full):
    """Depth moments of piece t weighted by w = (l - offset) / l_full (``inv_full`` = 1 / l_full;
    affine over the piece, from the leading function l in each corner's last slot): int w d lambda_k
    dA / |T| for k = 0, 1, 2, exact for affine w, d and lambda_k:
        int f g h = |t|/60 (S_f S_g S_h + sum_i (f_i g_i S_h + f_i h_i S_g + g_i h_i S_f)
                            + 2 sum_i f_i g_i h_i),
    S the sums of the corner values f_i, g_i, h_i."""
    p, q, r = t
    frac = abs((q[0] - p[0]) * (r[1] - p[1]) - (r[0] - p[0]) * (q[1] - p[1]))
    wp, wq, wr = (p[3] - offset) * inv_full, (q[3] - offset) * inv_full, (r[3] - offset) * inv_full
    w_sum = wp + wq + wr
    d_sum = p[2] + q[2] + r[2]
    wd_sum = wp * p[2] + wq * q[2] + wr * r[2]
    k = frac / 60.0
    # lambda_1 = u (slot 0) and lambda_2 = v (slot 1); lambda_0 = 1 - u - v from the total
    u_sum = p[0] + q[0] + r[0]
    i1 = k * (w_sum * d_sum * u_sum + wd_sum * u_sum + (wp * p[0] + wq * q[0] + wr * r[0]) * d_sum
              + (p[2] * p[0] + q[2] * q[0] + r[2] * r[0]) * w_sum
              + 2.0 * (wp * p[2] * p[0] + wq * q[2] * q[0] + wr * r[2] * r[0]))
    v_sum = p[1] + q[1] + r[1]
    i2 = k * (w_sum * d_sum * v_sum + wd_sum * v_sum + (wp * p[1] + wq * q[1] + wr * r[1]) * d_sum
              + (p[2] * p[1] + q[2] * q[1] + r[2] * r[1]) * w_sum
              + 2.0 * (wp * p[2] * p[1] + wq * q[2] * q[1] + wr * r[2] * r[1]))
    total = (frac / 12.0) * (w_sum * d_sum + wd_sum)
    return total - i1 - i2, i1, i2


@jit_inline
def _ramped_piece_moments(t, l_full):
    """:func:`_piece_moments` of a leading piece t (l > 0 on it) under the leading ramp, whose
    weight is w = min(l / l_full, 1) = l / l_full - max((l - l_full) / l_full, 0): the moments of
    l / l_full over t less those of (l - l_full) / l_full over its part beyond l = l_full. Both
    weights vanish where that part is cut off, so a corner lying on the cut costs nothing."""
    p, q, r = t
    if min(p[3], q[3], r[3]) >= l_full:
        return _piece_moments(t)
    frac = abs((q[0] - p[0]) * (r[1] - p[1]) - (r[0] - p[0]) * (q[1] - p[1]))
    inv_full = 1.0 / l_full
    i0, i1, i2 = _weighted_piece_moments(t, 0.0, inv_full)
    if max(p[3], q[3], r[3]) <= l_full:
        return frac, i0, i1, i2
    n_a, a1, a2 = _split(p, q, r, p[3] - l_full, q[3] - l_full, r[3] - l_full)
    for k in range(n_a):
        j0, j1, j2 = _weighted_piece_moments(a1 if k == 0 else a2, l_full, inv_full)
        i0 -= j0
        i1 -= j1
        i2 -= j2
    return frac, i0, i1, i2


@jit_inline
def clipped_moments(d0, d1, d2, l0, l1, l2, l_full):
    """The part of a flat triangle that is buried (d > 0) and leads (l = n.v > 0), from the depth
    d_k [m] and the leading function l_k at its corners (both affine over it), weighted by the
    leading ramp w = min(l / l_full, 1) (SPEC §4 step 3; l_full = 0 is the sharp rule, w = 1): its
    area over the triangle's, and int w d lambda_k dA / |T| [m] for the barycentric coordinates
    lambda_k, whose sum is int w d dA / |T| and whose ratios place the weighted centroid. Exact
    (SPEC §4 step 3, "Quadrature"): the triangle is cut at d = 0 into at most two triangles, each
    of them at l = 0 into at most two, and each piece integrated in closed form (on the ramp, see
    :func:`_ramped_piece_moments`)."""
    a = (0.0, 0.0, d0, l0)
    b = (1.0, 0.0, d1, l1)
    c = (0.0, 1.0, d2, l2)
    frac = i0 = i1 = i2 = 0.0
    n_d, s1, s2 = _split(a, b, c, d0, d1, d2)
    for m in range(n_d):
        p, q, r = s1 if m == 0 else s2
        n_l, t1, t2 = _split(p, q, r, p[3], q[3], r[3])
        for k in range(n_l):
            t = t1 if k == 0 else t2
            if l_full > 0.0:
                f, j0, j1, j2 = _ramped_piece_moments(t, l_full)
            else:
                f, j0, j1, j2 = _piece_moments(t)
            frac += f
            i0 += j0
            i1 += j1
            i2 += j2
    return frac, i0, i1, i2


# --- the clipped rule's cut triangles, branch-free ------------------------------------------
# clipped_moments decides case by case; the same integrals written without branches, for a
# loop over the cut triangles of a block that LLVM vectorises. A cut at f = 0 (f affine) leaves
# of a triangle either nothing, all of it, the corner triangle at the one corner on the positive
# side, or the triangle less the corner triangle at the one corner on the negative side: always
# sigma x (the corner triangle at the corner alone on its side) + tau x (the triangle), with
# (sigma, tau) = (0, 0), (0, 1), (1, 0) or (-1, 1) by the number of corners where f > 0.


@jit_inline
def _corner_cut(p, q, r, fp, fq, fr):
    """The cut of triangle p, q, r (corners (u, v, d, l): barycentric lambda_1, lambda_2, depth and
    leading function) at f = 0, f being fp, fq, fr at its corners: (sigma, tau, area, x, a, b), the
    part where f > 0 being sigma x (x, a, b) + tau x (p, q, r), x the corner alone on its side, a and
    b where f vanishes on its two edges (in the triangle's order), area = |x a b| / |p q r|."""
    ip = fp > 0.0
    iq = fq > 0.0
    ir = fr > 0.0
    n = np.float64(ip) + np.float64(iq) + np.float64(ir)
    # x is the corner alone on its side (r when none is), y and z follow it in the triangle's
    # order: picked by factors 1 and 0 (exact), without a branch, so that loops vectorise and the
    # inlined code stays one block (Numba copies an inlined function block by block, each copy
    # with all its variables: with selects this took most of the kernel's compile time)
    cp = np.float64((ip != iq) & (ip != ir))
    cq = np.float64((iq != ip) & (iq != ir))
    cr = 1.0 - cp - cq
    x = (cp * p[0] + cq * q[0] + cr * r[0], cp * p[1] + cq * q[1] + cr * r[1], cp * p[2] + cq * q[2] + cr * r[2],
         cp * p[3] + cq * q[3] + cr * r[3])
    y = (cp * q[0] + cq * r[0] + cr * p[0], cp * q[1] + cq * r[1] + cr * p[1], cp * q[2] + cq * r[2] + cr * p[2],
         cp * q[3] + cq * r[3] + cr * p[3])
    z = (cp * r[0] + cq * p[0] + cr * q[0], cp * r[1] + cq * p[1] + cr * q[1], cp * r[2] + cq * p[2] + cr * q[2],
         cp * r[3] + cq * p[3] + cr * q[3])
    fx = cp * fp + cq * fq + cr * fr
    fy = cp * fq + cq * fr + cr * fp
    fz = cp * fr + cq * fp + cr * fq
    # x lies alone on its side only when one or two corners are positive; then fx - fy, fx - fz
    # do not vanish (the others give finite numbers that sigma = 0 drops)
    mixed = np.float64((n == 1.0) | (n == 2.0))
    ty = fx / ((fx - fy) * mixed + (1.0 - mixed))
    tz = fx / ((fx - fz) * mixed + (1.0 - mixed))
    a = (x[0] + ty * (y[0] - x[0]), x[1] + ty * (y[1] - x[1]), x[2] + ty * (y[2] - x[2]), x[3] + ty * (y[3] - x[3]))
    b = (x[0] + tz * (z[0] - x[0]), x[1] + tz * (z[1] - x[1]), x[2] + tz * (z[2] - x[2]), x[3] + tz * (z[3] - x[3]))
    sigma = np.float64(n == 1.0) - np.float64(n == 2.0)
    tau = np.float64(n >= 2.0)
    return sigma, tau, ty * tz, x, a, b


@jit_inline
def _piece_integrals(p, q, r, area, inv_full):
    """Over triangle p, q, r (corners as in :func:`_corner_cut`) of ``area`` times the triangle's:
    int d, int d u, int d v and int w d, int w d u, int w d v, all over |T|, with w = l inv_full,
    exact for affine d, w and u, v (int fg = |t|/12 (S_f S_g + sum f_i g_i), int fgh = |t|/60
    (S_f S_g S_h + sum_i (f_i g_i S_h + f_i h_i S_g + g_i h_i S_f) + 2 sum f_i g_i h_i), S the sums of
    the corner values)."""
    wp, wq, wr = p[3] * inv_full, q[3] * inv_full, r[3] * inv_full
    s_d = p[2] + q[2] + r[2]
    s_u = p[0] + q[0] + r[0]
    s_v = p[1] + q[1] + r[1]
    s_w = wp + wq + wr
    du = p[2] * p[0] + q[2] * q[0] + r[2] * r[0]
    dv = p[2] * p[1] + q[2] * q[1] + r[2] * r[1]
    wdp, wdq, wdr = wp * p[2], wq * q[2], wr * r[2]
    wd = wdp + wdq + wdr
    wu = wp * p[0] + wq * q[0] + wr * r[0]
    wv = wp * p[1] + wq * q[1] + wr * r[1]
    wdu = wdp * p[0] + wdq * q[0] + wdr * r[0]
    wdv = wdp * p[1] + wdq * q[1] + wdr * r[1]
    k2 = area * (1.0 / 12.0)
    k3 = area * (1.0 / 60.0)
    sw_sd = s_w * s_d
    return (area * s_d * (1.0 / 3.0), k2 * (s_d * s_u + du), k2 * (s_d * s_v + dv), k2 * (sw_sd + wd),
            k3 * (sw_sd * s_u + wd * s_u + wu * s_d + du * s_w + 2.0 * wdu),
            k3 * (sw_sd * s_v + wd * s_v + wv * s_d + dv * s_w + 2.0 * wdv))


@jit_inline
def _leading_part(p, q, r, area, l_full, inv_full, sharp):
    """Of triangle p, q, r (``area`` times the triangle's), the part that leads (l > 0): its area
    and (int w d, int w d u, int w d v) / |T| with the leading ramp's w = min(l / l_full, 1) (1 for
    the ``sharp`` rule): int over l > 0 of w_1 d less int over l > l_full of (w_1 - 1) d, w_1 = l /
    l_full (1 and 0 for the sharp rule)."""
    s_lead, t_lead, a_lead, x, a, b = _corner_cut(p, q, r, p[3], q[3], r[3])
    s_full, t_full, a_full, xf, af, bf = _corner_cut(p, q, r, p[3] - l_full, q[3] - l_full, r[3] - l_full)
    whole = _piece_integrals(p, q, r, area, inv_full)
    corner = _piece_integrals(x, a, b, area * a_lead, inv_full)
    beyond = _piece_integrals(xf, af, bf, area * a_full, inv_full)
    frac = s_lead * (area * a_lead) + t_lead * area
    if sharp:
        # w = 1 over the leading part
        return (frac, s_lead * corner[0] + t_lead * whole[0], s_lead * corner[1] + t_lead * whole[1],
                s_lead * corner[2] + t_lead * whole[2])
    return (frac,
            (s_lead * corner[3] + t_lead * whole[3])
            - (s_full * (beyond[3] - beyond[0]) + t_full * (whole[3] - whole[0])),
            (s_lead * corner[4] + t_lead * whole[4])
            - (s_full * (beyond[4] - beyond[1]) + t_full * (whole[4] - whole[1])),
            (s_lead * corner[5] + t_lead * whole[5])
            - (s_full * (beyond[5] - beyond[2]) + t_full * (whole[5] - whole[2])))


@jit_inline
def clipped_moments_branch_free(d0, d1, d2, l0, l1, l2, l_full):
    """:func:`clipped_moments` without branches: the triangle cut at d = 0 (:func:`_corner_cut`),
    each of its two terms cut at l = 0 and l = l_full (:func:`_leading_part`)."""
    sharp = not l_full > 0.0
    inv_full = 0.0 if sharp else 1.0 / (l_full if l_full > 0.0 else 1.0)
    s_d, t_d, a_d, x, a, b = _corner_cut((0.0, 0.0, d0, l0), (1.0, 0.0, d1, l1), (0.0, 1.0, d2, l2), d0, d1, d2)
    f_t, i_t, u_t, v_t = _leading_part((0.0, 0.0, d0, l0), (1.0, 0.0, d1, l1), (0.0, 1.0, d2, l2), 1.0, l_full,
                                       inv_full, sharp)
    f_c, i_c, u_c, v_c = _leading_part(x, a, b, a_d, l_full, inv_full, sharp)
    frac = s_d * f_c + t_d * f_t
    total = s_d * i_c + t_d * i_t
    i1 = s_d * u_c + t_d * u_t
    i2 = s_d * v_c + t_d * v_t
    return frac, total - i1 - i2, i1, i2


@jit_inline
def _element_wrench(model, rx, ry, rz, nx, ny, nz, ux, uy, uz, speed, depth, area, params, ramp_inverse,
                      dyn_coef, w):
    """SPEC §4 step 4 and §4.3 for one buried element as if it led: F = w sigma d A - lambda rho
    |v|^2 (n.v_hat) A v_hat with w the leading ramp's weight of step 3 (``leading_weight``), its
    moment r x F about the wheel centre, and n.v_hat (the caller keeps F only if that exceeds
    LEADING_THRESHOLD, step 3). r = p - c [m], n, v_hat [-], speed [m/s], d [m], A [m^2]. The
    dynamic term is not weighted: it already vanishes with n.v_hat. ``w`` is
    :func:`stress.drfm_weight_constants` of params for DRFM."""
    n_dot_u = nx * ux + ny * uy + nz * uz
    sx, sy, sz = element_stress_w(model, nx, ny, nz, ux, uy, uz, params, w)
    scale = depth * area
    w = leading_weight(n_dot_u, ramp_inverse)
    dyn = -dyn_coef * speed * speed * n_dot_u * area
    fx = w * (sx * scale) + dyn * ux
    fy = w * (sy * scale) + dyn * uy
    fz = w * (sz * scale) + dyn * uz
    return fx, fy, fz, ry * fz - rz * fy, rz * fx - rx * fz, rx * fy - ry * fx, n_dot_u


# --- the centroid rule ---------------------------------------------------------------------
# The triangles of a sector (one angle bin, all its radius bands) are stored by radius, so that
# its buried ones form one short span (about 5 % longer than their number on a rolling wheel).
# The span is evaluated in place, straight from the mesh rows, in one branch-free loop that
# LLVM vectorises; the triangles in it that are not buried, or do not lead, add exactly +0.0.

#: Rows of ``rows_b``: centroid, normal, area, then (the clipped rule's) the corners b_0, b_1,
#: b_2, x, y and z of each, from _M_CORNER.
_MB_X, _MB_Y, _MB_Z, _MN_X, _MN_Y, _MN_Z, _M_AREA, _M_CORNER = 0, 1, 2, 3, 4, 5, 6, 7
MESH_ROWS = 16
#: Padding rows after the last triangle: a span is evaluated in whole groups of SPAN_STEP
#: from a multiple of 4, so that no scalar remainder loop runs (LLVM vectorises the loop 4 wide,
#: one group a pass).
SPAN_STEP = 4
SPAN_PAD = SPAN_STEP + 4
#: The sums run per position in a block of SUM_BLOCK consecutive triangles: triangle j adds to
#: the running sums of position j mod SUM_BLOCK (a vectorised, elementwise addition), and the
#: positions are added up once per call in a fixed tree. Each position sums its triangles in
#: storage order, whatever spans the cull made, so the cull equals the full scan bit for bit.
SUM_BLOCK = 128
# the per-position sums: force (3) and moment (3), each SUM_BLOCK + SPAN_STEP long (the last
# SPAN_STEP positions only ever receive the +0.0 of triangles beyond a span)
_SUM_STRIDE = SUM_BLOCK + SPAN_STEP
_SUM_SIZE = WRENCH_SIZE * _SUM_STRIDE
# the kinematics of one block (12 rows): lever arm, normal, direction of motion, speed, depth, area
_KIN_STRIDE = SUM_BLOCK + SPAN_STEP
_KIN_SIZE = 12 * _KIN_STRIDE


def mesh_rows(centroids_b, normals_b, areas, vertices_b):
    """``rows_b`` of the module docstring from centroids_b (N, 3) [m], normals_b (N, 3) [-], areas
    (N,) [m^2] and vertices_b (N, 3, 3) [m]: a C-contiguous (MESH_ROWS, N + SPAN_PAD) float64 array."""
    n = len(areas)
    rows = np.zeros((MESH_ROWS, n + SPAN_PAD))
    rows[_MB_X:_MB_Z + 1, :n] = np.asarray(centroids_b).T
    rows[_MN_X:_MN_Z + 1, :n] = np.asarray(normals_b).T
    rows[_MN_Z, n:] = -1.0
    rows[_M_AREA, :n] = areas
    rows[_M_CORNER:_M_CORNER + 9, :n] = np.asarray(vertices_b).reshape(n, 9).T
    return rows


@jit_inline
def _span_wrench(rows_b, lo, hi, sums, model, I_R_mesh, I_v_centre, I_omega, limit, params, ramp_inverse,
                 dyn_coef):
    """Add the wrench of the buried, leading triangles lo..hi-1 to the per-position ``sums``
    (see SUM_BLOCK) and return how many of them are buried. SPEC §4 steps 1-5 per triangle, as
    :func:`wheel_wrench` describes them; each block of SUM_BLOCK positions is one loop without
    branches, over whole groups of SPAN_STEP (triangles outside lo..hi-1 are computed and
    dropped: the mesh rows are padded for it)."""
    r00, r01, r02 = I_R_mesh[0, 0], I_R_mesh[0, 1], I_R_mesh[0, 2]
    r10, r11, r12 = I_R_mesh[1, 0], I_R_mesh[1, 1], I_R_mesh[1, 2]
    r20, r21, r22 = I_R_mesh[2, 0], I_R_mesh[2, 1], I_R_mesh[2, 2]
    vcx, vcy, vcz = I_v_centre[0], I_v_centre[1], I_v_centre[2]
    wx, wy, wz = I_omega[0], I_omega[1], I_omega[2]
    # one flat view, so that every load of the loop is off one pointer (LLVM then needs a
    # single overlap test against the sums to vectorise it, not one per row)
    flat = rows_b.reshape(rows_b.size)
    m = np.uint64(rows_b.shape[1])
    # read once, before the loop (see stress.DRFM_WEIGHT_CONSTANTS)
    w = drfm_weight_constants(params) if model == MODEL_DRFM else (0.0,)
    s = np.uint64(_SUM_STRIDE)
    kin = stack_empty(_KIN_SIZE)
    t = np.uint64(_KIN_STRIDE)
    buried_count = 0
    block = lo // SUM_BLOCK
    while block * SUM_BLOCK < hi:
        base = block * SUM_BLOCK
        first = (max(lo, base) - base) & ~3
        end = min(hi, base + SUM_BLOCK)
        length = (end - base - first + SPAN_STEP - 1) // SPAN_STEP * SPAN_STEP
        # unsigned: spares the negative-index test that keeps LLVM from vectorising
        j0 = np.uint64(base + first)
        k0 = np.uint64(first)
        lo_u = np.uint64(lo)
        hi_u = np.uint64(end)
        # kinematics, then stress and sums: two loops (one measured slower: it ran out of registers)
        for i in range(length):
            j = j0 + np.uint64(i)
            bx = flat[j]
            by = flat[m + j]
            bz = flat[np.uint64(2) * m + j]
            rx = r00 * bx + r01 * by + r02 * bz
            ry = r10 * bx + r11 * by + r12 * bz
            rz = r20 * bx + r21 * by + r22 * bz
            buried = (limit - rz > 0.0) & (j >= lo_u) & (j < hi_u)
            vx = vcx + wy * rz - wz * ry
            vy = vcy + wz * rx - wx * rz
            vz = vcz + wx * ry - wy * rx
            speed = math.sqrt(vx * vx + vy * vy + vz * vz)
            at_rest = speed < REST_SPEED_M_S
            inv_speed = 1.0 / (1.0 if at_rest else speed)
            ax = flat[np.uint64(3) * m + j]
            ay = flat[np.uint64(4) * m + j]
            az = flat[np.uint64(5) * m + j]
            q = np.uint64(i)
            kin[q] = rx
            kin[t + q] = ry
            kin[np.uint64(2) * t + q] = rz
            kin[np.uint64(3) * t + q] = r00 * ax + r01 * ay + r02 * az
            kin[np.uint64(4) * t + q] = r10 * ax + r11 * ay + r12 * az
            kin[np.uint64(5) * t + q] = r20 * ax + r21 * ay + r22 * az
            kin[np.uint64(6) * t + q] = 0.0 if at_rest else vx * inv_speed
            kin[np.uint64(7) * t + q] = 0.0 if at_rest else vy * inv_speed
            kin[np.uint64(8) * t + q] = -1.0 if at_rest else vz * inv_speed
            kin[np.uint64(9) * t + q] = 0.0 if at_rest else speed
            kin[np.uint64(10) * t + q] = (limit - rz) if buried else 0.0
            kin[np.uint64(11) * t + q] = flat[np.uint64(6) * m + j]
            buried_count += 1 if buried else 0
        for i in range(length):
            q = np.uint64(i)
            depth = kin[np.uint64(10) * t + q]
            fx, fy, fz, mx, my, mz, n_dot_u = _element_wrench(
                model, kin[q], kin[t + q], kin[np.uint64(2) * t + q], kin[np.uint64(3) * t + q],
                kin[np.uint64(4) * t + q], kin[np.uint64(5) * t + q], kin[np.uint64(6) * t + q],
                kin[np.uint64(7) * t + q], kin[np.uint64(8) * t + q], kin[np.uint64(9) * t + q], depth,
                kin[np.uint64(11) * t + q], params, ramp_inverse, dyn_coef, w)
            # depth 0 marks a triangle outside the span or not buried
            take = (depth > 0.0) & (n_dot_u > LEADING_THRESHOLD)
            k = k0 + q
            sums[k] += fx if take else 0.0
            sums[s + k] += fy if take else 0.0
            sums[np.uint64(2) * s + k] += fz if take else 0.0
            sums[np.uint64(3) * s + k] += mx if take else 0.0
            sums[np.uint64(4) * s + k] += my if take else 0.0
            sums[np.uint64(5) * s + k] += mz if take else 0.0
        block += 1
    return buried_count


@jit_inline
def _sum_positions(sums, out):
    """out[0:6] = the per-position sums added up, the same fixed tree for every call."""
    s = _SUM_STRIDE
    half = SUM_BLOCK // 2
    while half >= 1:
        for r in range(WRENCH_SIZE):
            for i in range(half):
                sums[r * s + i] += sums[r * s + half + i]
        half //= 2
    for r in range(WRENCH_SIZE):
        out[r] = sums[r * s]


@jit_inline
def _span_depth(rows_b, j, gx, gy, gz, limit):
    """Depth [m] of the centroid of triangle j: the same expression as in :func:`_span_wrench`."""
    return limit - (gx * rows_b[_MB_X, j] + gy * rows_b[_MB_Y, j] + gz * rows_b[_MB_Z, j])


@jit_inline
def _centroid_wrench(rows_b, bin_start, bin_bounds, bin_y, n_psi, n_rho, first, count, cull, psi_low, g_planar,
                     I_R_mesh, I_v_centre, I_omega, limit, model, params, dyn_coef, out):
    """The centroid rule (SPEC §4 step 3) over the sectors first..first+count-1 (mod n_psi):
    each sector's bins that may be buried, the span from its first to its last buried
    triangle, :func:`_span_wrench` of it. Writes out[0:6]; returns the number buried."""
    gx, gy, gz = I_R_mesh[2, 0], I_R_mesh[2, 1], I_R_mesh[2, 2]
    ramp_inverse = leading_ramp_inverse(model, params)
    sums = stack_empty(_SUM_SIZE)
    started = False
    evaluated = 0
    # ascending sectors, so that each position sums its triangles in storage order
    wrapped = first + count - n_psi
    for i_psi in range(n_psi):
        if i_psi >= wrapped and not first <= i_psi < first + count:
            continue
        a = -1
        e = -1
        for i_rho in range(n_rho):
            k = i_psi * n_rho + i_rho
            if bin_start[k] == bin_start[k + 1]:
                continue
            if cull and not _bin_may_be_buried(k, bin_bounds, bin_y, gx, gy, gz, g_planar, psi_low, limit):
                continue
            if a < 0:
                a = bin_start[k]
            e = bin_start[k + 1]
        if a < 0:
            continue
        lo = a
        while lo < e and not _span_depth(rows_b, lo, gx, gy, gz, limit) > 0.0:
            lo += 1
        if lo == e:
            continue
        hi = e
        while not _span_depth(rows_b, hi - 1, gx, gy, gz, limit) > 0.0:
            hi -= 1
        if not started:
            for r in range(_SUM_SIZE):
                sums[r] = 0.0
            started = True
        if model == MODEL_DRFM:
            evaluated += _span_wrench(rows_b, lo, hi, sums, MODEL_DRFM, I_R_mesh, I_v_centre, I_omega, limit, params,
                                      ramp_inverse, dyn_coef)
        else:
            evaluated += _span_wrench(rows_b, lo, hi, sums, MODEL_RFT3D, I_R_mesh, I_v_centre, I_omega, limit,
                                      params, ramp_inverse, dyn_coef)
    if started:
        _sum_positions(sums, out)
    return evaluated


# --- the clipped rule in spans (SPEC §4 step 3, "Quadrature") ------------------------------
# Each sector's span from its first to its last triangle with a buried corner is read in blocks
# of SUM_BLOCK, in place from the mesh rows. A branch-free loop finds each triangle's corner
# depths d_k and leading function l_k (both affine over it) and sorts it: no buried, leading part
# (most of the trailing half: dropped), wholly buried and beyond the ramp (its weighted centroid
# in closed form, in the same loop), or cut, clipped exactly apart, each kind of cut in a
# vectorised loop of its own that does only the cuts it needs: by the surface alone, every corner
# beyond the ramp (one cut at d = 0, weight 1: most cut triangles of a shallow wheel); wholly
# buried, by l = 0 or l = l_full alone (the leading cut of the whole triangle: most of a deep
# one's); by both (the general clip, :func:`clipped_moments_branch_free`). Each gives the integral
# of :func:`clipped_moments` to rounding. The triangles with a part are then appended, in storage
# order (a branch-free count of their block positions, then a copy of each), to a stream
# whose every SUM_BLOCK entries get their kinematics and stress in the branch-free loops of the
# centroid rule, entry p adding to the sums of position p mod SUM_BLOCK: the stream, and so the
# sums, do not depend on how the cull cut the spans or the spans the blocks.

# rows of a block's scratch (each _BLOCK_STRIDE long): corner depths (3) [m], leading function
# at the corners (3) [m/s], the centroid's speed squared [m^2/s^2], the class, and of the part:
# weighted centroid (3, body frame) [m], mean weighted depth [m], area over the triangle's [-]
_C_DEPTH, _C_LEAD, _C_SPEED2, _C_CLASS, _C_RX, _C_DEPTH_MEAN, _C_FRAC = 0, 3, 6, 7, 8, 11, 12
_BLOCK_STRIDE = SUM_BLOCK + SPAN_STEP
_BLOCK_SIZE = 13 * _BLOCK_STRIDE
# rows of the cut triangles' scratch (each _BLOCK_STRIDE long): their corner depths, leading
# function and speed squared as in the block (rows 0-6), area fraction and moments of the part
# (:func:`clipped_moments`), their position in the block
_K_FRAC, _K_MOMENT, _K_INDEX = 7, 8, 11
_CUT_SIZE = 12 * _BLOCK_STRIDE
# classes: no buried, leading part; wholly buried and beyond the ramp; cut by both the surface
# and the leading lines; cut by the surface alone (every corner beyond the ramp); wholly buried,
# cut by the leading lines alone
_NO_PART, _WHOLE, _CUT, _CUT_DEPTH, _CUT_LEAD = 0.0, 1.0, 2.0, 3.0, 4.0
# rows of the stream (each _STREAM_STRIDE long): weighted centroid (3), normal (3), both in the
# body frame, mean weighted depth [m] and area [m^2] of each part
_S_RX, _S_NX, _S_DEPTH, _S_AREA = 0, 3, 6, 7
_STREAM_STRIDE = SUM_BLOCK + SPAN_STEP
_STREAM_SIZE = 8 * _STREAM_STRIDE


@jit_inline
def _corner_depth_max(rows_b, j, gx, gy, gz, limit):
    """The largest corner depth [m] of triangle j: the same expressions as :func:`_corner_pass`'s."""
    c = _M_CORNER
    d0 = limit - (gx * rows_b[c, j] + gy * rows_b[c + 1, j] + gz * rows_b[c + 2, j])
    d1 = limit - (gx * rows_b[c + 3, j] + gy * rows_b[c + 4, j] + gz * rows_b[c + 5, j])
    d2 = limit - (gx * rows_b[c + 6, j] + gy * rows_b[c + 7, j] + gz * rows_b[c + 8, j])
    return max(d0, d1, d2)


@jit_inline
def _corner_pass(rows_b, start, length, hi, block, gx, gy, gz, v_b, omega_b, at_rest, limit, full2):
    """Triangles start..start+length-1 (length a multiple of SPAN_STEP, those from hi on not
    counted) into ``block``: corner depths d_k = z_s - p_z and leading function l_k = n.v, the
    centroid's speed squared (1 at rest), the class (_NO_PART, _WHOLE, or of a cut one _CUT_DEPTH,
    _CUT_LEAD or _CUT: see the section's comment), and for a wholly buried triangle beyond the
    ramp its part: all of it (area fraction 1), the depth-weighted centroid sum (S + d_k) b_k / 4S
    (S = sum d_k) and the mean depth S / 3. In the body frame l(b) = n_b.v_b + b.(n_b x omega_b)
    with v_b, omega_b the centre's velocity and the spin turned into it; ``full2`` = sin^2 theta_0
    (0: the sharp rule), so that a triangle is beyond the ramp where l_k^2 > full2 |v|^2. A wheel
    at rest passes v_b = -z (in the body frame) and omega_b = 0: l = -n_z, SPEC §4 step 2."""
    flat = rows_b.reshape(rows_b.size)
    m = np.uint64(rows_b.shape[1])
    t = np.uint64(_BLOCK_STRIDE)
    vbx, vby, vbz = v_b
    obx, oby, obz = omega_b
    j0 = np.uint64(start)
    hi_u = np.uint64(hi)
    c = np.uint64(_M_CORNER)
    for i in range(length):
        j = j0 + np.uint64(i)
        q = np.uint64(i)
        b0x = flat[c * m + j]
        b0y = flat[(c + np.uint64(1)) * m + j]
        b0z = flat[(c + np.uint64(2)) * m + j]
        b1x = flat[(c + np.uint64(3)) * m + j]
        b1y = flat[(c + np.uint64(4)) * m + j]
        b1z = flat[(c + np.uint64(5)) * m + j]
        b2x = flat[(c + np.uint64(6)) * m + j]
        b2y = flat[(c + np.uint64(7)) * m + j]
        b2z = flat[(c + np.uint64(8)) * m + j]
        nx = flat[np.uint64(3) * m + j]
        ny = flat[np.uint64(4) * m + j]
        nz = flat[np.uint64(5) * m + j]
        cx = flat[j]
        cy = flat[m + j]
        cz = flat[np.uint64(2) * m + j]
        d0 = limit - (gx * b0x + gy * b0y + gz * b0z)
        d1 = limit - (gx * b1x + gy * b1y + gz * b1z)
        d2 = limit - (gx * b2x + gy * b2y + gz * b2z)
        base = nx * vbx + ny * vby + nz * vbz
        mx = ny * obz - nz * oby
        my = nz * obx - nx * obz
        mz = nx * oby - ny * obx
        l0 = base + (b0x * mx + b0y * my + b0z * mz)
        l1 = base + (b1x * mx + b1y * my + b1z * mz)
        l2 = base + (b2x * mx + b2y * my + b2z * mz)
        ux = vbx + (oby * cz - obz * cy)
        uy = vby + (obz * cx - obx * cz)
        uz = vbz + (obx * cy - oby * cx)
        speed2 = 1.0 if at_rest else ux * ux + uy * uy + uz * uz
        d_min = min(d0, min(d1, d2))
        l_min = min(l0, min(l1, l2))
        part = (max(d0, max(d1, d2)) > 0.0) & (max(l0, max(l1, l2)) > 0.0) & (j < hi_u)
        beyond = (l_min > 0.0) & (l_min * l_min > full2 * speed2)
        whole = part & (d_min > 0.0) & beyond
        s = d0 + d1 + d2
        inv = 1.0 / (4.0 * (s if whole else 1.0))
        w0 = (s + d0) * inv
        w1 = (s + d1) * inv
        w2 = (s + d2) * inv
        block[q] = d0
        block[t + q] = d1
        block[np.uint64(2) * t + q] = d2
        block[np.uint64(3) * t + q] = l0
        block[np.uint64(4) * t + q] = l1
        block[np.uint64(5) * t + q] = l2
        block[np.uint64(_C_SPEED2) * t + q] = speed2
        block[np.uint64(_C_CLASS) * t + q] = (_WHOLE if whole else
                                              (_NO_PART if not part else (_CUT_DEPTH if beyond else
                                                                           (_CUT_LEAD if d_min > 0.0 else _CUT))))
        block[np.uint64(_C_RX) * t + q] = w0 * b0x + w1 * b1x + w2 * b2x
        block[np.uint64(_C_RX + 1) * t + q] = w0 * b0y + w1 * b1y + w2 * b2y
        block[np.uint64(_C_RX + 2) * t + q] = w0 * b0z + w1 * b1z + w2 * b2z
        block[np.uint64(_C_DEPTH_MEAN) * t + q] = s * (1.0 / 3.0)
        block[np.uint64(_C_FRAC) * t + q] = 1.0


@jit_inline
def _cut_parts(cut, n_cut, s0):
    """:func:`clipped_moments_branch_free` of the cut triangles 0..n_cut-1 of ``cut`` (see
    :func:`_clip_cut`), in one vectorised loop."""
    t = _BLOCK_STRIDE
    for k in range(n_cut):
        l_full = s0 * math.sqrt(cut[_C_SPEED2 * t + k])
        frac, i0, i1, i2 = clipped_moments_branch_free(cut[k], cut[t + k], cut[2 * t + k], cut[3 * t + k],
                                                       cut[4 * t + k], cut[5 * t + k], l_full)
        cut[_K_FRAC * t + k] = frac
        cut[_K_MOMENT * t + k] = i0
        cut[(_K_MOMENT + 1) * t + k] = i1
        cut[(_K_MOMENT + 2) * t + k] = i2


@jit_inline
def _surface_parts(cut, n_cut):
    """The part of the cut triangles 0..n_cut-1 of ``cut`` that every corner of leads beyond the
    ramp (weight 1 wherever it is buried): the triangle cut at d = 0 (:func:`_corner_cut`) and the
    depth moments of what is buried (:func:`_piece_integrals`), the integrals of
    :func:`clipped_moments` for l > l_full on the whole triangle, in one vectorised loop."""
    t = _BLOCK_STRIDE
    for k in range(n_cut):
        d0, d1, d2 = cut[k], cut[t + k], cut[2 * t + k]
        p = (0.0, 0.0, d0, 0.0)
        q = (1.0, 0.0, d1, 0.0)
        r = (0.0, 1.0, d2, 0.0)
        s_d, t_d, a_d, x, a, b = _corner_cut(p, q, r, d0, d1, d2)
        corner = _piece_integrals(x, a, b, a_d, 0.0)
        whole = _piece_integrals(p, q, r, 1.0, 0.0)
        total = s_d * corner[0] + t_d * whole[0]
        i1 = s_d * corner[1] + t_d * whole[1]
        i2 = s_d * corner[2] + t_d * whole[2]
        cut[_K_FRAC * t + k] = s_d * a_d + t_d
        cut[_K_MOMENT * t + k] = total - i1 - i2
        cut[(_K_MOMENT + 1) * t + k] = i1
        cut[(_K_MOMENT + 2) * t + k] = i2


@jit_inline
def _lead_parts(cut, n_cut, s0):
    """The part of the wholly buried cut triangles 0..n_cut-1 of ``cut``: :func:`_leading_part` of
    the whole triangle (the integrals of :func:`clipped_moments` with nothing to cut at d = 0), in
    one vectorised loop."""
    t = _BLOCK_STRIDE
    for k in range(n_cut):
        l_full = s0 * math.sqrt(cut[_C_SPEED2 * t + k])
        sharp = not l_full > 0.0
        inv_full = 0.0 if sharp else 1.0 / (l_full if l_full > 0.0 else 1.0)
        frac, total, i1, i2 = _leading_part((0.0, 0.0, cut[k], cut[3 * t + k]), (1.0, 0.0, cut[t + k], cut[4 * t + k]),
                                            (0.0, 1.0, cut[2 * t + k], cut[5 * t + k]), 1.0, l_full, inv_full, sharp)
        cut[_K_FRAC * t + k] = frac
        cut[_K_MOMENT * t + k] = total - i1 - i2
        cut[(_K_MOMENT + 1) * t + k] = i1
        cut[(_K_MOMENT + 2) * t + k] = i2


@jit_inline
def _gather_class(block, cut, length, cls):
    """Copy the corner values (rows 0-6) of the block's triangles of class ``cls`` side by side into
    ``cut``, their block positions into its row _K_INDEX; return how many."""
    t = _BLOCK_STRIDE
    n_cut = 0
    for i in range(length):
        cut[_K_INDEX * t + n_cut] = i
        n_cut += 1 if block[_C_CLASS * t + i] == cls else 0
    for k in range(n_cut):
        i = int(cut[_K_INDEX * t + k])
        for r in range(_C_SPEED2 + 1):
            cut[r * t + k] = block[r * t + i]
    return n_cut


@jit_inline
def _place_parts(rows_b, start, block, cut, n_cut):
    """Write the parts of the cut triangles 0..n_cut-1 of ``cut`` (area fraction and moments) back
    into the block: weighted centroid r* = sum mu_k b_k, mu_k = int w d lambda_k / int w d, mean
    weighted depth and area fraction, so that depth x area = int w d dA; a triangle without a part
    becomes _NO_PART."""
    t = _BLOCK_STRIDE
    c = _M_CORNER
    for k in range(n_cut):
        i = int(cut[_K_INDEX * t + k])
        frac = cut[_K_FRAC * t + k]
        i0 = cut[_K_MOMENT * t + k]
        i1 = cut[(_K_MOMENT + 1) * t + k]
        i2 = cut[(_K_MOMENT + 2) * t + k]
        moment = i0 + i1 + i2
        if not (moment > 0.0 and frac > 0.0):
            block[_C_CLASS * t + i] = _NO_PART
            continue
        j = start + i
        inv = 1.0 / moment
        mu0 = i0 * inv
        mu1 = i1 * inv
        mu2 = i2 * inv
        for a in range(3):
            block[(_C_RX + a) * t + i] = (mu0 * rows_b[c + a, j] + mu1 * rows_b[c + 3 + a, j]
                                          + mu2 * rows_b[c + 6 + a, j])
        block[_C_DEPTH_MEAN * t + i] = moment / frac
        block[_C_FRAC * t + i] = frac


@jit_inline
def _clip_cut(rows_b, start, length, block, cut, s0):
    """The part of each cut triangle of the block: those cut by the surface alone by
    :func:`_surface_parts`, the wholly buried ones by :func:`_lead_parts`, the others by
    :func:`clipped_moments_branch_free` (with the ramp's
    full-weight line at l_full = sin theta_0 |v|, |v| the centroid's speed; s0 = sin theta_0), each
    class gathered side by side into ``cut`` first so that its integrals run in a vectorised loop,
    then placed (:func:`_place_parts`)."""
    n_cut = _gather_class(block, cut, length, _CUT)
    _cut_parts(cut, n_cut, s0)
    _place_parts(rows_b, start, block, cut, n_cut)
    n_cut = _gather_class(block, cut, length, _CUT_DEPTH)
    _surface_parts(cut, n_cut)
    _place_parts(rows_b, start, block, cut, n_cut)
    n_cut = _gather_class(block, cut, length, _CUT_LEAD)
    _lead_parts(cut, n_cut, s0)
    _place_parts(rows_b, start, block, cut, n_cut)


@jit
def _stream_wrench(stream, count, sums, model, I_R_mesh, I_v_centre, I_omega, params, dyn_coef):
    """:func:`_stream_loops` for the model, each loop free of the model test. A function of its
    own (see :func:`_clipped_wrench`): :func:`_clipped_wrench` calls it from two places, and
    inlined at both, its two copies of the stress code were copied again at each."""
    if model == MODEL_DRFM:
        _stream_loops(stream, count, sums, MODEL_DRFM, I_R_mesh, I_v_centre, I_omega, params, dyn_coef)
    else:
        _stream_loops(stream, count, sums, MODEL_RFT3D, I_R_mesh, I_v_centre, I_omega, params, dyn_coef)


@jit_inline
def _stream_loops(stream, count, sums, model, I_R_mesh, I_v_centre, I_omega, params, dyn_coef):
    """Add the wrench of stream entries 0..count-1 (each a triangle's buried, leading part, whose
    depth x area is int w d dA) to the sums of their positions: SPEC §4 steps 1-2 and 4-5 and §4.3
    at each part's weighted centroid with weight 1 (the ramp is in the depth), as in
    :func:`_span_wrench`; a part whose centroid does not lead (n.v_hat <= 1e-9 there) adds +0.0.
    The entries from count to the next multiple of SPAN_STEP are made parts of no depth first."""
    r00, r01, r02 = I_R_mesh[0, 0], I_R_mesh[0, 1], I_R_mesh[0, 2]
    r10, r11, r12 = I_R_mesh[1, 0], I_R_mesh[1, 1], I_R_mesh[1, 2]
    r20, r21, r22 = I_R_mesh[2, 0], I_R_mesh[2, 1], I_R_mesh[2, 2]
    vcx, vcy, vcz = I_v_centre[0], I_v_centre[1], I_v_centre[2]
    wx, wy, wz = I_omega[0], I_omega[1], I_omega[2]
    length = (count + SPAN_STEP - 1) // SPAN_STEP * SPAN_STEP
    p = _STREAM_STRIDE
    for i in range(count, length):
        for r in range(8):
            stream[r * p + i] = 0.0
        stream[(_S_NX + 2) * p + i] = -1.0
    w = drfm_weight_constants(params) if model == MODEL_DRFM else (0.0,)
    s = np.uint64(_SUM_STRIDE)
    t = np.uint64(_KIN_STRIDE)
    p = np.uint64(_STREAM_STRIDE)
    kin = stack_empty(_KIN_SIZE)
    for i in range(length):
        q = np.uint64(i)
        bx = stream[q]
        by = stream[p + q]
        bz = stream[np.uint64(2) * p + q]
        rx = r00 * bx + r01 * by + r02 * bz
        ry = r10 * bx + r11 * by + r12 * bz
        rz = r20 * bx + r21 * by + r22 * bz
        vx = vcx + wy * rz - wz * ry
        vy = vcy + wz * rx - wx * rz
        vz = vcz + wx * ry - wy * rx
        speed = math.sqrt(vx * vx + vy * vy + vz * vz)
        at_rest = speed < REST_SPEED_M_S
        inv_speed = 1.0 / (1.0 if at_rest else speed)
        ax = stream[np.uint64(3) * p + q]
        ay = stream[np.uint64(4) * p + q]
        az = stream[np.uint64(5) * p + q]
        kin[q] = rx
        kin[t + q] = ry
        kin[np.uint64(2) * t + q] = rz
        kin[np.uint64(3) * t + q] = r00 * ax + r01 * ay + r02 * az
        kin[np.uint64(4) * t + q] = r10 * ax + r11 * ay + r12 * az
        kin[np.uint64(5) * t + q] = r20 * ax + r21 * ay + r22 * az
        kin[np.uint64(6) * t + q] = 0.0 if at_rest else vx * inv_speed
        kin[np.uint64(7) * t + q] = 0.0 if at_rest else vy * inv_speed
        kin[np.uint64(8) * t + q] = -1.0 if at_rest else vz * inv_speed
        kin[np.uint64(9) * t + q] = 0.0 if at_rest else speed
        kin[np.uint64(10) * t + q] = stream[np.uint64(6) * p + q]
        kin[np.uint64(11) * t + q] = stream[np.uint64(7) * p + q]
    for i in range(length):
        q = np.uint64(i)
        depth = kin[np.uint64(10) * t + q]
        fx, fy, fz, mx, my, mz, n_dot_u = _element_wrench(
            model, kin[q], kin[t + q], kin[np.uint64(2) * t + q], kin[np.uint64(3) * t + q],
            kin[np.uint64(4) * t + q], kin[np.uint64(5) * t + q], kin[np.uint64(6) * t + q],
            kin[np.uint64(7) * t + q], kin[np.uint64(8) * t + q], kin[np.uint64(9) * t + q], depth,
            kin[np.uint64(11) * t + q], params, 0.0, dyn_coef, w)
        take = (depth > 0.0) & (n_dot_u > LEADING_THRESHOLD)
        sums[q] += fx if take else 0.0
        sums[s + q] += fy if take else 0.0
        sums[np.uint64(2) * s + q] += fz if take else 0.0
        sums[np.uint64(3) * s + q] += mx if take else 0.0
        sums[np.uint64(4) * s + q] += my if take else 0.0
        sums[np.uint64(5) * s + q] += mz if take else 0.0


@jit
def _clipped_wrench(rows_b, bin_start, bin_bounds, bin_y, n_psi, n_rho, first, count, cull, psi_low, g_planar,
                    at_rest, I_R_mesh, I_v_centre, I_omega, limit, model, params, dyn_coef, out):
    """The clipped rule (SPEC §4 step 3, "Quadrature") over the sectors first..first+count-1 (mod
    n_psi): each sector's bins that may hold a buried corner (their bounds are over the corners),
    the span from its first to its last triangle with a buried
    corner, in blocks (:func:`_corner_pass`, :func:`_clip_cut`), the parts appended to the stream
    and evaluated SUM_BLOCK at a time (:func:`_stream_wrench`). Writes out[0:6]; returns the number
    of parts (triangles with a buried, leading part: those whose stress was evaluated).

    A function of its own, called by :func:`wheel_wrench`, not inlined into it: Numba copies an
    inlined function's code at each level it is inlined through, and with the clipped rule inside
    the kernel a cold compile of the kernel took about four times the CPU time it takes now.
    Compiled without floating-point contraction (:func:`jit`), so that it gives the same bits
    whichever compiled copy of it runs: the copy compiled on its own, in the process that compiled
    it, or the copy linked into the kernel, when the kernel is loaded from Numba's cache (as
    jit_fused functions of their own, the stream and cut loops gave another last bit there)."""
    gx, gy, gz = I_R_mesh[2, 0], I_R_mesh[2, 1], I_R_mesh[2, 2]
    ramp_inverse = leading_ramp_inverse(model, params)
    s0 = 1.0 / ramp_inverse if ramp_inverse > 0.0 else 0.0
    # the centre's velocity and the spin in the body frame (R^T); at rest, l = -n_z (see _corner_pass)
    if at_rest:
        v_b = (-gx, -gy, -gz)
        omega_b = (0.0, 0.0, 0.0)
    else:
        v_b = (I_R_mesh[0, 0] * I_v_centre[0] + I_R_mesh[1, 0] * I_v_centre[1] + I_R_mesh[2, 0] * I_v_centre[2],
               I_R_mesh[0, 1] * I_v_centre[0] + I_R_mesh[1, 1] * I_v_centre[1] + I_R_mesh[2, 1] * I_v_centre[2],
               I_R_mesh[0, 2] * I_v_centre[0] + I_R_mesh[1, 2] * I_v_centre[1] + I_R_mesh[2, 2] * I_v_centre[2])
        omega_b = (I_R_mesh[0, 0] * I_omega[0] + I_R_mesh[1, 0] * I_omega[1] + I_R_mesh[2, 0] * I_omega[2],
                   I_R_mesh[0, 1] * I_omega[0] + I_R_mesh[1, 1] * I_omega[1] + I_R_mesh[2, 1] * I_omega[2],
                   I_R_mesh[0, 2] * I_omega[0] + I_R_mesh[1, 2] * I_omega[1] + I_R_mesh[2, 2] * I_omega[2])
    sums = stack_empty(_SUM_SIZE)
    block = stack_empty(_BLOCK_SIZE)
    stream = stack_empty(_STREAM_SIZE)
    cut = stack_empty(_CUT_SIZE)
    flat = rows_b.reshape(rows_b.size)
    m = rows_b.shape[1]
    started = False
    kept = 0
    evaluated = 0
    t = _BLOCK_STRIDE
    p = _STREAM_STRIDE
    # ascending sectors, so that the stream holds the parts in storage order
    wrapped = first + count - n_psi
    for i_psi in range(n_psi):
        if i_psi >= wrapped and not first <= i_psi < first + count:
            continue
        a = -1
        e = -1
        for i_rho in range(n_rho):
            k = i_psi * n_rho + i_rho
            if bin_start[k] == bin_start[k + 1]:
                continue
            # the clipped rule's bin bounds hold for the corners (PreparedWheel.kernel_mesh_args)
            if cull and not _bin_may_be_buried(k, bin_bounds, bin_y, gx, gy, gz, g_planar, psi_low, limit):
                continue
            if a < 0:
                a = bin_start[k]
            e = bin_start[k + 1]
        if a < 0:
            continue
        lo = a
        while lo < e and not _corner_depth_max(rows_b, lo, gx, gy, gz, limit) > 0.0:
            lo += 1
        if lo == e:
            continue
        hi = e
        while not _corner_depth_max(rows_b, hi - 1, gx, gy, gz, limit) > 0.0:
            hi -= 1
        if not started:
            for r in range(_SUM_SIZE):
                sums[r] = 0.0
            started = True
        for start in range(lo, hi, SUM_BLOCK):
            length = (min(hi - start, SUM_BLOCK) + SPAN_STEP - 1) // SPAN_STEP * SPAN_STEP
            _corner_pass(rows_b, start, length, hi, block, gx, gy, gz, v_b, omega_b, at_rest, limit, s0 * s0)
            _clip_cut(rows_b, start, length, block, cut, s0)
            # append the parts to the stream, in order: their positions in the block first (a
            # branch-free count), then a copy of each, in runs that fill the stream to SUM_BLOCK
            n_part = 0
            for i in range(length):
                cut[_K_INDEX * t + n_part] = i
                n_part += 0 if block[_C_CLASS * t + i] == _NO_PART else 1
            done = 0
            while done < n_part:
                run = min(n_part - done, SUM_BLOCK - kept)
                for k in range(run):
                    i = int(cut[_K_INDEX * t + done + k])
                    j = start + i
                    q = kept + k
                    stream[_S_RX * p + q] = block[_C_RX * t + i]
                    stream[(_S_RX + 1) * p + q] = block[(_C_RX + 1) * t + i]
                    stream[(_S_RX + 2) * p + q] = block[(_C_RX + 2) * t + i]
                    stream[_S_NX * p + q] = flat[_MN_X * m + j]
                    stream[(_S_NX + 1) * p + q] = flat[_MN_Y * m + j]
                    stream[(_S_NX + 2) * p + q] = flat[_MN_Z * m + j]
                    stream[_S_DEPTH * p + q] = block[_C_DEPTH_MEAN * t + i]
                    stream[_S_AREA * p + q] = block[_C_FRAC * t + i] * flat[_M_AREA * m + j]
                done += run
                kept += run
                if kept == SUM_BLOCK:
                    _stream_wrench(stream, kept, sums, model, I_R_mesh, I_v_centre, I_omega, params, dyn_coef)
                    evaluated += kept
                    kept = 0
    if kept > 0:
        _stream_wrench(stream, kept, sums, model, I_R_mesh, I_v_centre, I_omega, params, dyn_coef)
        evaluated += kept
    if started:
        _sum_positions(sums, out)
    return evaluated


@jit_fused
def wheel_wrench(
    centroids_b, normals_b, areas, vertices_b, reach_b, bin_start, bin_bounds, bin_y, n_psi, n_rho,
    rho_max, y_abs_max, reach_max, quadrature, rows_b, I_R_mesh, I_centre, I_v_centre, I_omega, surface_z,
    model, params, dyn_coef, out, cull=True,
):
    """Force and moment of the sand on one wheel, visiting only bins that may be buried.

    Inputs: the binned mesh (module docstring) and its quadrature (``QUADRATURE_*``), I_R_mesh
    (3, 3) rotation mesh -> world I, I_centre (3,) wheel centre [m], I_v_centre (3,) its velocity
    [m/s], I_omega (3,) wheel angular velocity [rad/s], surface_z the flat sand surface height
    [m], model id and params (see ``stress``), dyn_coef = lambda rho_c [kg/m^3] (0 switches the
    dynamic term off); cull=False visits every bin (the full scan the cull must reproduce).
    Writes out[0:3] = sum F_j [N] and out[3:6] = sum (p_j - c) x F_j [N m] in the world frame,
    both overwritten; returns the number of triangles whose stress was evaluated (centroid
    rule: the buried ones; clipped: those with a buried, leading part).

    Per triangle, SPEC §4 steps 1-5: p = c + R r_b, n = R n_b, v = v_c + Omega x (p - c);
    buried when d = z_s - p_z > 0 (centroid rule), leading when n.v_hat > 1e-9; below 1e-6 m/s
    the element presses straight down; F = w sigma d A plus the dynamic term of §4.3, w the
    leading ramp's weight (1 for the sharp rule, the last slot of params, see ``stress``),
    F_v = -lambda rho |v|^2 (n.v_hat) A v_hat. The centroid rule evaluates, sector by sector,
    the span from the first to the last buried triangle of the bins that may be buried, in place
    (:func:`_centroid_wrench`); it allocates nothing. The clipped rule (:func:`_clipped_wrench`)
    reads the spans of triangles with a buried corner the same way, integrates w d over each
    one's buried, leading part and evaluates the stress only where there is one; its bins are
    bounded over their corners and its angular window lowered by the mesh's largest reach
    (reach_max; pass 0 for the centroid rule).
    """
    gx = I_R_mesh[2, 0]
    gy = I_R_mesh[2, 1]
    gz = I_R_mesh[2, 2]
    cz = I_centre[2]
    limit = surface_z - cz
    clipped = quadrature == QUADRATURE_CLIPPED
    # a corner is buried only if its centroid lies less than reach_max above the surface
    cull_limit = limit + reach_max
    g_planar = math.sqrt(gx * gx + gz * gz)
    # angular window of bins that can reach below the surface at all
    first = 0
    count = n_psi
    psi_low = math.atan2(-gz, -gx)
    if cull and g_planar > 1e-12:
        q = (cull_limit + abs(gy) * y_abs_max + _CULL_SLACK_M) / (g_planar * rho_max)
        if q <= -1.0:
            count = 0
        elif q < 1.0:
            half = math.pi - math.acos(q)
            width = 2.0 * math.pi / n_psi
            lo = int(math.floor((psi_low - half + math.pi) / width)) - 1
            hi = int(math.floor((psi_low + half + math.pi) / width)) + 1
            count = min(n_psi, hi - lo + 1)
            first = lo % n_psi
    # the rest rule of the clipped rule (see _corner_pass): no point of the wheel, all of which
    # lie within |y| + rho + reach of the centre, moves as fast as the rest speed
    far = math.sqrt((rho_max + reach_max) ** 2 + (y_abs_max + reach_max) ** 2)
    v_c = math.sqrt(I_v_centre[0] ** 2 + I_v_centre[1] ** 2 + I_v_centre[2] ** 2)
    spin = math.sqrt(I_omega[0] ** 2 + I_omega[1] ** 2 + I_omega[2] ** 2)
    at_rest = v_c + spin * far < REST_SPEED_M_S
    for r in range(WRENCH_SIZE):
        out[r] = 0.0
    # the clipped rule's last bin row bounds every corner of the wheel: nothing to visit if none
    # can be buried (a wheel above the sand costs this test, not the bins' and a call's)
    if clipped and cull and not _bin_may_be_buried(n_psi * n_rho, bin_bounds, bin_y, gx, gy, gz, g_planar, psi_low,
                                                   limit):
        return 0
    if not clipped:
        return _centroid_wrench(rows_b, bin_start, bin_bounds, bin_y, n_psi, n_rho, first, count, cull, psi_low,
                                g_planar, I_R_mesh, I_v_centre, I_omega, limit, model, params, dyn_coef, out)
    return _clipped_wrench(rows_b, bin_start, bin_bounds, bin_y, n_psi, n_rho, first, count, cull, psi_low, g_planar,
                           at_rest, I_R_mesh, I_v_centre, I_omega, limit, model, params, dyn_coef, out)


def new_wrench_buffer():
    """A zeroed accumulator for the kernels above: force (3) [N], moment (3) [N m]."""
    return np.zeros(WRENCH_SIZE)
