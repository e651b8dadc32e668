"""Wrench of the sand on one wheel: the sum over its buried, leading triangles (SPEC §4).

The triangles of a wheel are stored sorted into bins by their angle psi about the wheel's axle
(body y axis) and, within an angle, by radius band. Each bin carries the range of its
centroids' angle, radius and axial position, which bounds from below the height of any of
its centroids for a given wheel orientation. Only bins whose bound reaches below the surface
are visited, so the cost follows the number of buried triangles, not the size of the mesh.

Array conventions (all float64, SI; the mesh arrays C-contiguous):
    centroids_b (N, 3)  triangle centroids in the wheel body frame, about the wheel centre [m]
    normals_b   (N, 3)  outward unit normals in the wheel body frame [-]
    areas       (N,)    triangle areas [m^2]
    bin_start   (K+1,)  int64 offsets: the triangles of bin k are bin_start[k]:bin_start[k+1]
    bin_bounds  (K, 8)  per bin: cos psi_lo, sin psi_lo, cos psi_hi, sin psi_hi, psi_lo,
                        psi_hi [rad], rho_min, rho_max [m]; and bin_y (K, 2) y_min, y_max [m]
    bin k = i_psi * n_rho + i_rho, i_psi over n_psi equal sectors of [-pi, pi).
"""

import math

import numpy as np

from .jit import jit, jit_inline
from .stress import MODEL_DRFM, MODEL_RFT3D, element_stress

#: Below this speed an element counts as at rest and presses straight down (SPEC §4 step 2).
REST_SPEED_M_S = 1e-6
#: An element leads when n.v_hat exceeds this (SPEC §4 step 3).
LEADING_THRESHOLD = 1e-9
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


@jit
def _chunk_wrench(count, index, work, centroids_b, normals_b, areas, rot_wb, v_centre_w, omega_w,
                  model, params, dyn_coef, out):
    """Add to out[0:6] the force and moment of the ``count`` buried triangles ``index[:count]``
    (their depths in the depth row of ``work``), summed in the order given.

    Pass 1 gathers each triangle's data into contiguous rows; passes 2 and 3 are SPEC §4
    steps 1-2 and 4 and §4.3 (see :func:`wheel_wrench`) for every triangle, written as
    selects so that LLVM vectorises them; pass 4 sums in order the triangles that lead
    (step 3), so the result does not depend on how the triangles were split into chunks. A
    triangle that does not lead adds exactly 0 (the sums start at +0.0 and never become -0.0,
    so adding zeros leaves them as they are, bit for bit).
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
    # kinematics and forces in two loops: fused into one they measured 15 % slower
    _chunk_kinematics(count, work, rot_wb, v_centre_w, omega_w)
    # one loop per model, each free of the model test
    if model == MODEL_DRFM:
        _chunk_forces(count, work, MODEL_DRFM, params, dyn_coef)
    else:
        _chunk_forces(count, work, MODEL_RFT3D, params, dyn_coef)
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


@jit_inline
def _chunk_kinematics(count, work, rot_wb, v_centre_w, omega_w):
    """SPEC §4 steps 1-2 for rows 0..count-1: p - c = R r_b, n = R n_b, v = v_c + Omega x (p - c),
    its direction (-z below the rest speed, where the speed is taken as 0) and speed."""
    r00, r01, r02 = rot_wb[0, 0], rot_wb[0, 1], rot_wb[0, 2]
    r10, r11, r12 = rot_wb[1, 0], rot_wb[1, 1], rot_wb[1, 2]
    r20, r21, r22 = rot_wb[2, 0], rot_wb[2, 1], rot_wb[2, 2]
    vcx, vcy, vcz = v_centre_w[0], v_centre_w[1], v_centre_w[2]
    wx, wy, wz = omega_w[0], omega_w[1], omega_w[2]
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
def _element_wrench(model, rx, ry, rz, nx, ny, nz, ux, uy, uz, speed, depth, area, params, dyn_coef):
    """SPEC §4 step 4 and §4.3 for one buried element as if it led: F = sigma d A - lambda rho
    |v|^2 (n.v_hat) A v_hat, its moment r x F about the wheel centre, and n.v_hat (the caller
    keeps F only if that exceeds LEADING_THRESHOLD, step 3). r = p - c [m], n, v_hat [-],
    speed [m/s], d [m], A [m^2]."""
    n_dot_u = nx * ux + ny * uy + nz * uz
    sx, sy, sz = element_stress(model, nx, ny, nz, ux, uy, uz, params)
    scale = depth * area
    dyn = -dyn_coef * speed * speed * n_dot_u * area
    fx = sx * scale + dyn * ux
    fy = sy * scale + dyn * uy
    fz = sz * scale + dyn * uz
    return fx, fy, fz, ry * fz - rz * fy, rz * fx - rx * fz, rx * fy - ry * fx, n_dot_u


@jit_inline
def _chunk_forces(count, work, model, params, dyn_coef):
    """:func:`_element_wrench` of rows 0..count-1 of ``work``, into its force, moment and n.v_hat
    rows."""
    for i in range(count):
        fx, fy, fz, mx, my, mz, n_dot_u = _element_wrench(
            model, work[_RX * CHUNK + i], work[_RY * CHUNK + i], work[_RZ * CHUNK + i], work[_NX * CHUNK + i],
            work[_NY * CHUNK + i], work[_NZ * CHUNK + i], work[_UX * CHUNK + i], work[_UY * CHUNK + i],
            work[_UZ * CHUNK + i], work[_SPEED * CHUNK + i], work[_DEPTH * CHUNK + i], work[_AREA * CHUNK + i],
            params, dyn_coef)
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


@jit
def wheel_wrench(
    centroids_b, normals_b, areas, bin_start, bin_bounds, bin_y, n_psi, n_rho,
    rho_max, y_abs_max, rot_wb, centre_w, v_centre_w, omega_w, surface_z,
    model, params, dyn_coef, out, cull=True,
):
    """Force and moment of the sand on one wheel, visiting only bins that may be buried.

    Inputs: the binned mesh (module docstring), rot_wb (3, 3) rotation body -> world, centre_w
    (3,) wheel centre [m], v_centre_w (3,) its velocity [m/s], omega_w (3,) wheel angular
    velocity [rad/s], surface_z the flat sand surface height [m], model id and params (see
    ``stress``), dyn_coef = lambda rho_c [kg/m^3] (0 switches the dynamic term off); cull=False
    visits every bin (the full scan the cull must reproduce).
    Writes out[0:3] = sum F_j [N] and out[3:6] = sum (p_j - c) x F_j [N m] in the world frame,
    both overwritten; returns the number of buried triangles.

    Per triangle, SPEC §4 steps 1-5: p = c + R r_b, n = R n_b, v = v_c + Omega x (p - c);
    buried when d = z_s - p_z > 0 (centroid rule), leading when n.v_hat > 1e-9; below 1e-6 m/s
    the element presses straight down; F = sigma d A plus the dynamic term of §4.3,
    F_v = -lambda rho |v|^2 (n.v_hat) A v_hat. Here the burial test runs over the visited
    bins and collects the buried triangles, in storage order, into chunks that
    :func:`_chunk_wrench` evaluates and adds up.
    """
    gx = rot_wb[2, 0]
    gy = rot_wb[2, 1]
    gz = rot_wb[2, 2]
    cz = centre_w[2]
    limit = surface_z - cz
    g_planar = math.sqrt(gx * gx + gz * gz)
    # angular window of bins that can reach below the surface at all
    first = 0
    count = n_psi
    psi_low = math.atan2(-gz, -gx)
    if cull and g_planar > 1e-12:
        q = (limit + abs(gy) * y_abs_max + _CULL_SLACK_M) / (g_planar * rho_max)
        if q <= -1.0:
            count = 0
        elif q < 1.0:
            half = math.pi - math.acos(q)
            width = 2.0 * math.pi / n_psi
            lo = int(math.floor((psi_low - half + math.pi) / width)) - 1
            hi = int(math.floor((psi_low + half + math.pi) / width)) + 1
            count = min(n_psi, hi - lo + 1)
            first = lo % n_psi
    for r in range(WRENCH_SIZE):
        out[r] = 0.0
    index = np.empty(CHUNK, dtype=np.int64)
    centroids_flat = centroids_b.reshape(centroids_b.size)  # a view: x, y, z of triangle j at 3j
    work = np.empty(_ROWS * CHUNK)
    buried = 0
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
            if cull and not _bin_may_be_buried(k, bin_bounds, bin_y, gx, gy, gz, g_planar, psi_low, limit):
                continue
            for run in range(bin_start[k], bin_start[k + 1], CHUNK):
                run_length = min(CHUNK, bin_start[k + 1] - run)
                _run_depths(centroids_flat, run, run_length, gx, gy, gz, limit, work)
                for i in range(run_length):
                    depth = work[_SCAN * CHUNK + i]
                    # a branch, not a branch-free append: buried triangles come in runs, so it
                    # is well predicted, and it skips the stores for the rest (measured faster)
                    if not depth > 0.0:
                        continue
                    index[gathered] = run + i
                    work[_DEPTH * CHUNK + gathered] = depth
                    gathered += 1
                    if gathered == CHUNK:
                        _chunk_wrench(gathered, index, work, centroids_b, normals_b, areas, rot_wb, v_centre_w,
                                      omega_w, model, params, dyn_coef, out)
                        buried += gathered
                        gathered = np.int64(0)
    _chunk_wrench(gathered, index, work, centroids_b, normals_b, areas, rot_wb, v_centre_w, omega_w, model,
                  params, dyn_coef, out)
    return buried + gathered


def new_wrench_buffer():
    """A zeroed accumulator for the kernels above: force (3) [N], moment (3) [N m]."""
    return np.zeros(WRENCH_SIZE)
