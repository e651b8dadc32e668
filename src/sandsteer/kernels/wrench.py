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
    vertices_b  (N, 3, 3) the corners of each triangle, body frame [m] (the clipped rule's)
    reach_b     (N,)    distance of each triangle's farthest corner from its centroid [m]
    bin_start   (K+1,)  int64 offsets: the triangles of bin k are bin_start[k]:bin_start[k+1]
    bin_bounds  (K, 8)  per bin: cos psi_lo, sin psi_lo, cos psi_hi, sin psi_hi, psi_lo,
                        psi_hi [rad], rho_min, rho_max [m]; and bin_y (K, 2) y_min, y_max [m]
    bin k = i_psi * n_rho + i_rho, i_psi over n_psi equal sectors of [-pi, pi); within a bin
                        the triangles are sorted by radius rho
    rows_b      (MESH_ROWS, M) the centroid rule's data as rows (:func:`mesh_rows`): centroid x,
                        y, z [m], normal x, y, z [-], area [m^2]; M >= N + SPAN_PAD, the padding
                        rows are a level face of no area that the kernel never counts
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


# Buried triangles are gathered into chunks of this many and each chunk is evaluated in
# branch-free passes over contiguous rows, which LLVM vectorises. With 128 the whole work
# array (26 KB) stays in the L1 cache; 256 measured 3 % slower.
CHUNK = 128
# Rows of the per-chunk work array (each CHUNK long, stored one after the other): the
# gathered body-frame centroid, normal and area and the depth (pass 1), the world-frame
# lever arm, normal, direction of motion and speed (pass 2), force and moment (pass 3).
_BX, _BY, _BZ, _AX, _AY, _AZ, _AREA, _DEPTH = 0, 1, 2, 3, 4, 5, 6, 7
_RX, _RY, _RZ, _NX, _NY, _NZ, _UX, _UY, _UZ, _SPEED = 8, 9, 10, 11, 12, 13, 14, 15, 16, 17
_FX, _FY, _FZ, _MX, _MY, _MZ = 18, 19, 20, 21, 22, 23
# the depths of a run of up to CHUNK consecutive triangles of one bin, buried or not
_SCAN = 24
# n.v_hat of each gathered triangle (pass 3): it leads when this exceeds LEADING_THRESHOLD
_N_DOT_U = 25
_ROWS = 26
_WORK_SIZE = _ROWS * CHUNK
# the clipped rule's pass 1b borrows rows that are free until passes 2 and 3 fill them: the
# body-frame corners (9 rows from _RX), their depths and leading function (from _FX)
_CORNERS = _RX
_CORNER_DEPTH = _FX
_CORNER_LEAD = _FX + 3

#: Quadratures (SPEC §4 step 3): the centroid rule, and the exact clipping of each flat triangle
#: at the surface and at n.v = 0, the leading ramp's weight integrated over what remains, with the
#: stress at its weighted centroid.
QUADRATURE_CENTROID = 0
QUADRATURE_CLIPPED = 1


@jit
def _chunk_wrench(count, index, work, centroids_b, normals_b, areas, vertices_b, quadrature, limit, at_rest,
                  I_R_mesh, I_v_centre, I_omega, model, params, dyn_coef, out):
    """Add to out[0:6] the force and moment of the ``count`` gathered triangles ``index[:count]``
    (their centroid depths in the depth row of ``work``), summed in the order given.

    Returns the number of triangles whose stress was evaluated. Pass 1 gathers each triangle's
    data into contiguous rows (for the clipped rule, pass 1b replaces its centroid, depth and
    area by those of its buried leading part and drops the triangles without one, see
    :func:`_chunk_clip`); passes 2 and 3 are SPEC §4 steps 1-2 and 4 and §4.3 (see
    :func:`wheel_wrench`) for every triangle, written as selects so that LLVM vectorises them;
    pass 4 sums in order the triangles that lead (step 3), so the result does not depend on how
    the triangles were split into chunks. A triangle that does not lead adds exactly 0 (the sums
    start at +0.0 and never become -0.0, so adding zeros leaves them as they are, bit for bit).
    """
    for i in range(count):
        j = index[i]
        work[_BX * CHUNK + i] = centroids_b[j, 0]
        work[_BY * CHUNK + i] = centroids_b[j, 1]
        work[_BZ * CHUNK + i] = centroids_b[j, 2]
        work[_AX * CHUNK + i] = normals_b[j, 0]
        work[_AY * CHUNK + i] = normals_b[j, 1]
        work[_AZ * CHUNK + i] = normals_b[j, 2]
        work[_AREA * CHUNK + i] = areas[j]
    ramp_inverse = leading_ramp_inverse(model, params)
    if quadrature == QUADRATURE_CLIPPED:
        count = _chunk_clip(count, index, work, vertices_b, limit, at_rest, I_R_mesh, I_v_centre, I_omega,
                            ramp_inverse)
        # the clipped rule has integrated the ramp's weight into each row's depth
        ramp_inverse = 0.0
    # kinematics and forces in two loops: fused into one they measured 15 % slower
    _chunk_kinematics(count, work, I_R_mesh, I_v_centre, I_omega)
    # one loop per model, each free of the model test
    if model == MODEL_DRFM:
        _chunk_forces(count, work, MODEL_DRFM, params, ramp_inverse, dyn_coef)
    else:
        _chunk_forces(count, work, MODEL_RFT3D, params, ramp_inverse, dyn_coef)
    # six running sums side by side (each alone would wait on its own last addition); the
    # leading test is applied here, not in the vectorised loop, where code that runs only
    # for leading elements made LLVM gather the model parameters lane by lane
    fx, fy, fz, mx, my, mz = out[0], out[1], out[2], out[3], out[4], out[5]
    for i in range(count):
        leading = work[_N_DOT_U * CHUNK + i] > LEADING_THRESHOLD
        fx += work[_FX * CHUNK + i] if leading else 0.0
        fy += work[_FY * CHUNK + i] if leading else 0.0
        fz += work[_FZ * CHUNK + i] if leading else 0.0
        mx += work[_MX * CHUNK + i] if leading else 0.0
        my += work[_MY * CHUNK + i] if leading else 0.0
        mz += work[_MZ * CHUNK + i] if leading else 0.0
    out[0], out[1], out[2], out[3], out[4], out[5] = fx, fy, fz, mx, my, mz
    return count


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


@jit_inline
def _chunk_clip(count, index, work, vertices_b, limit, at_rest, I_R_mesh, I_v_centre, I_omega, ramp_inverse):
    """Pass 1b of the clipped rule: of rows 0..count-1, those with a buried, leading part are
    moved, in order, to the first rows (their number is returned), the centroid row becoming the
    body-frame weighted centroid r* = sum mu_k b_k of that part, the depth row its weighted mean
    depth and the area row its area, so that depth x area = int w d dA exactly, w the leading
    ramp's weight (SPEC §4 step 3), and the passes that follow evaluate the stress at r* with
    weight 1 (the caller passes them the sharp rule).

    The ramp's weight w = clamp(n.v / (sin theta_0 |v|), 0, 1) is taken with |v| the speed at
    the triangle's centroid, so that it is affine in l = n.v between l = 0 and l_full = sin theta_0
    |v| (``ramp_inverse`` = 1 / sin theta_0; 0 is the sharp rule, l_full = 0); the triangle is cut
    there too and w d integrated exactly on the ramp (:func:`clipped_moments`). A weight taken at
    one point instead slows the rule from second order to about first.

    The leading function l = n.v is affine over the triangle of a rigid wheel: with n, v_c and
    Omega turned into the body frame, l(b) = n.v_c + b.(R^T (n x Omega)). A wheel all of whose
    points move slower than the rest speed (``at_rest``) presses straight down (SPEC §4 step 2):
    then l = -n_z over the whole triangle. (The rest rule is the wheel's, not the corner's: a
    corner slower than 1e-6 m/s beside faster ones lies micrometres from the instantaneous
    axis; there the ramp's |v| is 1 and l = n.v_hat.) The first loop treats every triangle as
    wholly buried and leading with weight 1 (mu_k = (S + d_k) / 4S with S the sum of the corner
    depths); the second clips, in scalar code, only the triangles cut by the surface or by l =
    l_full; the third keeps those with a part.
    """
    s0 = 1.0 / ramp_inverse if ramp_inverse > 0.0 else 0.0
    r00, r01, r02 = I_R_mesh[0, 0], I_R_mesh[0, 1], I_R_mesh[0, 2]
    r10, r11, r12 = I_R_mesh[1, 0], I_R_mesh[1, 1], I_R_mesh[1, 2]
    r20, r21, r22 = I_R_mesh[2, 0], I_R_mesh[2, 1], I_R_mesh[2, 2]
    vcx, vcy, vcz = I_v_centre[0], I_v_centre[1], I_v_centre[2]
    wx, wy, wz = I_omega[0], I_omega[1], I_omega[2]
    for i in range(count):
        j = index[i]
        ax = work[_AX * CHUNK + i]
        ay = work[_AY * CHUNK + i]
        az = work[_AZ * CHUNK + i]
        nx = r00 * ax + r01 * ay + r02 * az
        ny = r10 * ax + r11 * ay + r12 * az
        nz = r20 * ax + r21 * ay + r22 * az
        # m = n x Omega in the world frame, then R^T m
        mx = ny * wz - nz * wy
        my = nz * wx - nx * wz
        mz = nx * wy - ny * wx
        mbx = r00 * mx + r10 * my + r20 * mz
        mby = r01 * mx + r11 * my + r21 * mz
        mbz = r02 * mx + r12 * my + r22 * mz
        base = nx * vcx + ny * vcy + nz * vcz
        d_sum = 0.0
        for k in range(3):
            bx = vertices_b[j, k, 0]
            by = vertices_b[j, k, 1]
            bz = vertices_b[j, k, 2]
            work[(_CORNERS + 3 * k) * CHUNK + i] = bx
            work[(_CORNERS + 3 * k + 1) * CHUNK + i] = by
            work[(_CORNERS + 3 * k + 2) * CHUNK + i] = bz
            d = limit - (r20 * bx + r21 * by + r22 * bz)
            lead = -nz if at_rest else base + (bx * mbx + by * mby + bz * mbz)
            work[(_CORNER_DEPTH + k) * CHUNK + i] = d
            work[(_CORNER_LEAD + k) * CHUNK + i] = lead
            d_sum += d
        work[_DEPTH * CHUNK + i] = 1.0  # area fraction
        for k in range(3):
            work[(_BX + k) * CHUNK + i] = (d_sum + work[(_CORNER_DEPTH + k) * CHUNK + i]) * (1.0 / 12.0)
    for i in range(count):
        d0 = work[_CORNER_DEPTH * CHUNK + i]
        d1 = work[(_CORNER_DEPTH + 1) * CHUNK + i]
        d2 = work[(_CORNER_DEPTH + 2) * CHUNK + i]
        l0 = work[_CORNER_LEAD * CHUNK + i]
        l1 = work[(_CORNER_LEAD + 1) * CHUNK + i]
        l2 = work[(_CORNER_LEAD + 2) * CHUNK + i]
        # the centroid's speed sets the ramp's full-weight line l = l_full
        l_full = 0.0
        if s0 > 0.0:
            speed = 1.0
            if not at_rest:
                cx = (work[_CORNERS * CHUNK + i] + work[(_CORNERS + 3) * CHUNK + i]
                      + work[(_CORNERS + 6) * CHUNK + i]) * (1.0 / 3.0)
                cy = (work[(_CORNERS + 1) * CHUNK + i] + work[(_CORNERS + 4) * CHUNK + i]
                      + work[(_CORNERS + 7) * CHUNK + i]) * (1.0 / 3.0)
                cz = (work[(_CORNERS + 2) * CHUNK + i] + work[(_CORNERS + 5) * CHUNK + i]
                      + work[(_CORNERS + 8) * CHUNK + i]) * (1.0 / 3.0)
                rx = r00 * cx + r01 * cy + r02 * cz
                ry = r10 * cx + r11 * cy + r12 * cz
                rz = r20 * cx + r21 * cy + r22 * cz
                vx = vcx + wy * rz - wz * ry
                vy = vcy + wz * rx - wx * rz
                vz = vcz + wx * ry - wy * rx
                speed = math.sqrt(vx * vx + vy * vy + vz * vz)
            l_full = s0 * speed
        if min(d0, d1, d2) > 0.0 and min(l0, l1, l2) > l_full:
            continue
        frac, i0, i1, i2 = clipped_moments(d0, d1, d2, l0, l1, l2, l_full)
        work[_DEPTH * CHUNK + i] = frac
        work[_BX * CHUNK + i] = i0
        work[_BY * CHUNK + i] = i1
        work[_BZ * CHUNK + i] = i2
    # keep, in order, only the triangles with a buried, leading part: the passes that follow
    # (the stress) run for those alone, about half the buried ones on a rolling wheel
    kept = 0
    for i in range(count):
        frac = work[_DEPTH * CHUNK + i]
        i0 = work[_BX * CHUNK + i]
        i1 = work[_BY * CHUNK + i]
        i2 = work[_BZ * CHUNK + i]
        moment = i0 + i1 + i2
        if not (moment > 0.0 and frac > 0.0):
            continue
        inv = 1.0 / moment
        mu0 = i0 * inv
        mu1 = i1 * inv
        mu2 = i2 * inv
        # kept <= i: every row written here at kept has been read already
        for a in range(3):
            work[(_BX + a) * CHUNK + kept] = (mu0 * work[(_CORNERS + a) * CHUNK + i]
                                              + mu1 * work[(_CORNERS + 3 + a) * CHUNK + i]
                                              + mu2 * work[(_CORNERS + 6 + a) * CHUNK + i])
            work[(_AX + a) * CHUNK + kept] = work[(_AX + a) * CHUNK + i]
        work[_DEPTH * CHUNK + kept] = moment / frac
        work[_AREA * CHUNK + kept] = frac * work[_AREA * CHUNK + i]
        kept += 1
    return kept


@jit_inline
def _chunk_kinematics(count, work, I_R_mesh, I_v_centre, I_omega):
    """SPEC §4 steps 1-2 for rows 0..count-1: p - c = R r_b, n = R n_b, v = v_c + Omega x (p - c),
    its direction (-z below the rest speed, where the speed is taken as 0) and speed."""
    r00, r01, r02 = I_R_mesh[0, 0], I_R_mesh[0, 1], I_R_mesh[0, 2]
    r10, r11, r12 = I_R_mesh[1, 0], I_R_mesh[1, 1], I_R_mesh[1, 2]
    r20, r21, r22 = I_R_mesh[2, 0], I_R_mesh[2, 1], I_R_mesh[2, 2]
    vcx, vcy, vcz = I_v_centre[0], I_v_centre[1], I_v_centre[2]
    wx, wy, wz = I_omega[0], I_omega[1], I_omega[2]
    for i in range(count):
        bx = work[_BX * CHUNK + i]
        by = work[_BY * CHUNK + i]
        bz = work[_BZ * CHUNK + i]
        rx = r00 * bx + r01 * by + r02 * bz
        ry = r10 * bx + r11 * by + r12 * bz
        rz = r20 * bx + r21 * by + r22 * bz
        vx = vcx + wy * rz - wz * ry
        vy = vcy + wz * rx - wx * rz
        vz = vcz + wx * ry - wy * rx
        speed = math.sqrt(vx * vx + vy * vy + vz * vz)
        at_rest = speed < REST_SPEED_M_S
        inv_speed = 1.0 / (1.0 if at_rest else speed)
        ax = work[_AX * CHUNK + i]
        ay = work[_AY * CHUNK + i]
        az = work[_AZ * CHUNK + i]
        work[_RX * CHUNK + i] = rx
        work[_RY * CHUNK + i] = ry
        work[_RZ * CHUNK + i] = rz
        work[_NX * CHUNK + i] = r00 * ax + r01 * ay + r02 * az
        work[_NY * CHUNK + i] = r10 * ax + r11 * ay + r12 * az
        work[_NZ * CHUNK + i] = r20 * ax + r21 * ay + r22 * az
        work[_UX * CHUNK + i] = 0.0 if at_rest else vx * inv_speed
        work[_UY * CHUNK + i] = 0.0 if at_rest else vy * inv_speed
        work[_UZ * CHUNK + i] = -1.0 if at_rest else vz * inv_speed
        work[_SPEED * CHUNK + i] = 0.0 if at_rest else speed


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


@jit_inline
def _chunk_forces(count, work, model, params, ramp_inverse, dyn_coef):
    """:func:`_element_wrench` of rows 0..count-1 of ``work``, into its force, moment and n.v_hat
    rows."""
    # read once, before the loop (see stress.DRFM_WEIGHT_CONSTANTS)
    w = drfm_weight_constants(params) if model == MODEL_DRFM else (0.0,)
    for i in range(count):
        fx, fy, fz, mx, my, mz, n_dot_u = _element_wrench(
            model, work[_RX * CHUNK + i], work[_RY * CHUNK + i], work[_RZ * CHUNK + i], work[_NX * CHUNK + i],
            work[_NY * CHUNK + i], work[_NZ * CHUNK + i], work[_UX * CHUNK + i], work[_UY * CHUNK + i],
            work[_UZ * CHUNK + i], work[_SPEED * CHUNK + i], work[_DEPTH * CHUNK + i], work[_AREA * CHUNK + i],
            params, ramp_inverse, dyn_coef, w)
        work[_FX * CHUNK + i] = fx
        work[_FY * CHUNK + i] = fy
        work[_FZ * CHUNK + i] = fz
        work[_MX * CHUNK + i] = mx
        work[_MY * CHUNK + i] = my
        work[_MZ * CHUNK + i] = mz
        work[_N_DOT_U * CHUNK + i] = n_dot_u


@jit_inline
def _run_depths(centroids_flat, first, length, gx, gy, gz, limit, work):
    """Depths d = z_s - p_z [m] of triangles first..first+length-1 (length <= CHUNK) into the
    scan row of ``work``. Its own loop, so that it vectorises; unsigned indices spare the
    negative-index test that would keep LLVM from bounding the accesses."""
    base = np.uint64(3 * first)
    for i in range(length):
        j = base + np.uint64(3 * i)
        work[_SCAN * CHUNK + i] = limit - (gx * centroids_flat[j] + gy * centroids_flat[j + np.uint64(1)]
                                           + gz * centroids_flat[j + np.uint64(2)])


# --- the centroid rule ---------------------------------------------------------------------
# The triangles of a sector (one angle bin, all its radius bands) are stored by radius, so that
# its buried ones form one short span (about 5 % longer than their number on a rolling wheel).
# The span is evaluated in place, straight from the mesh rows, in one branch-free loop that
# LLVM vectorises; the triangles in it that are not buried, or do not lead, add exactly +0.0.

#: Rows of ``rows_b``.
_MB_X, _MB_Y, _MB_Z, _MN_X, _MN_Y, _MN_Z, _M_AREA = 0, 1, 2, 3, 4, 5, 6
MESH_ROWS = 7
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


def mesh_rows(centroids_b, normals_b, areas):
    """``rows_b`` of the module docstring from centroids_b (N, 3) [m], normals_b (N, 3) [-] and
    areas (N,) [m^2]: a C-contiguous (MESH_ROWS, N + SPAN_PAD) float64 array."""
    n = len(areas)
    rows = np.zeros((MESH_ROWS, n + SPAN_PAD))
    rows[_MB_X:_MB_Z + 1, :n] = np.asarray(centroids_b).T
    rows[_MN_X:_MN_Z + 1, :n] = np.asarray(normals_b).T
    rows[_MN_Z, n:] = -1.0
    rows[_M_AREA, :n] = areas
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
    (:func:`_centroid_wrench`); it allocates nothing. The clipped rule collects instead, in
    storage order, into chunks that :func:`_chunk_wrench` evaluates, every triangle
    whose centroid lies less than its reach (the farthest corner from the centroid, reach_b)
    above the surface, integrates w d over its buried, leading part (:func:`_chunk_clip`) and
    evaluates the stress only where there is one; its cull
    bounds are lowered by the mesh's largest reach (reach_max; pass 0 for the centroid rule).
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
    # the rest rule of the clipped rule (see _chunk_clip): no point of the wheel, all of which
    # lie within |y| + rho + reach of the centre, moves as fast as the rest speed
    far = math.sqrt((rho_max + reach_max) ** 2 + (y_abs_max + reach_max) ** 2)
    v_c = math.sqrt(I_v_centre[0] ** 2 + I_v_centre[1] ** 2 + I_v_centre[2] ** 2)
    spin = math.sqrt(I_omega[0] ** 2 + I_omega[1] ** 2 + I_omega[2] ** 2)
    at_rest = v_c + spin * far < REST_SPEED_M_S
    for r in range(WRENCH_SIZE):
        out[r] = 0.0
    if not clipped:
        return _centroid_wrench(rows_b, bin_start, bin_bounds, bin_y, n_psi, n_rho, first, count, cull, psi_low,
                                g_planar, I_R_mesh, I_v_centre, I_omega, limit, model, params, dyn_coef, out)
    index = np.empty(CHUNK, dtype=np.int64)
    centroids_flat = centroids_b.reshape(centroids_b.size)  # a view: x, y, z of triangle j at 3j
    work = stack_empty(_WORK_SIZE)
    evaluated = 0
    gathered = np.int64(0)  # not a literal 0, which would compile a second _chunk_wrench
    # visit the window in ascending bin order, so that the sum runs in storage order and
    # equals the full scan bit for bit
    wrapped = first + count - n_psi
    for i_psi in range(n_psi):
        if i_psi >= wrapped and not first <= i_psi < first + count:
            continue
        for i_rho in range(n_rho):
            k = i_psi * n_rho + i_rho
            if bin_start[k] == bin_start[k + 1]:
                continue
            if cull and not _bin_may_be_buried(k, bin_bounds, bin_y, gx, gy, gz, g_planar, psi_low, cull_limit):
                continue
            for run in range(bin_start[k], bin_start[k + 1], CHUNK):
                run_length = min(CHUNK, bin_start[k + 1] - run)
                _run_depths(centroids_flat, run, run_length, gx, gy, gz, limit, work)
                for i in range(run_length):
                    depth = work[_SCAN * CHUNK + i]
                    # a branch, not a branch-free append: buried triangles come in runs, so it
                    # is well predicted, and it skips the stores for the rest (measured faster)
                    if clipped:
                        if not depth + reach_b[run + i] > 0.0:
                            continue
                    elif not depth > 0.0:
                        continue
                    index[gathered] = run + i
                    work[_DEPTH * CHUNK + gathered] = depth
                    gathered += 1
                    if gathered == CHUNK:
                        evaluated += _chunk_wrench(gathered, index, work, centroids_b, normals_b, areas, vertices_b,
                                                   quadrature, limit, at_rest, I_R_mesh, I_v_centre, I_omega, model,
                                                   params, dyn_coef, out)
                        gathered = np.int64(0)
    evaluated += _chunk_wrench(gathered, index, work, centroids_b, normals_b, areas, vertices_b, quadrature, limit,
                               at_rest, I_R_mesh, I_v_centre, I_omega, model, params, dyn_coef, out)
    return evaluated


def new_wrench_buffer():
    """A zeroed accumulator for the kernels above: force (3) [N], moment (3) [N m]."""
    return np.zeros(WRENCH_SIZE)
