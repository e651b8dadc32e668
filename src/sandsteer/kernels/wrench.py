"""Wrench of the sand on one wheel: the sum over its buried, leading triangles (SPEC §4).

The triangles of a wheel are stored sorted into bins by their angle psi about the wheel's axle
(body y axis) and, within an angle, by radius band. Each bin carries the range of its
centroids' angle, radius and axial position, which bounds from below the height of any of
its centroids for a given wheel orientation. Only bins whose bound reaches below the surface
are visited, so the cost follows the number of buried triangles, not the size of the mesh.

Array conventions (all float64, SI):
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
from .stress import element_stress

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
    F_v = -lambda rho |v|^2 (n.v_hat) A v_hat. The triangle loop is written out here rather
    than in a helper: a helper taking the arrays costs reference counting on every triangle.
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
    r00, r01, r02 = rot_wb[0, 0], rot_wb[0, 1], rot_wb[0, 2]
    r10, r11, r12 = rot_wb[1, 0], rot_wb[1, 1], rot_wb[1, 2]
    vcx, vcy, vcz = v_centre_w[0], v_centre_w[1], v_centre_w[2]
    wx, wy, wz = omega_w[0], omega_w[1], omega_w[2]
    fx_sum = fy_sum = fz_sum = 0.0
    mx_sum = my_sum = mz_sum = 0.0
    buried = 0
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
            for j in range(bin_start[k], bin_start[k + 1]):
                bx = centroids_b[j, 0]
                by = centroids_b[j, 1]
                bz = centroids_b[j, 2]
                rz = gx * bx + gy * by + gz * bz
                depth = limit - rz
                if not depth > 0.0:
                    continue
                buried += 1
                rx = r00 * bx + r01 * by + r02 * bz
                ry = r10 * bx + r11 * by + r12 * bz
                vx = vcx + wy * rz - wz * ry
                vy = vcy + wz * rx - wx * rz
                vz = vcz + wx * ry - wy * rx
                speed = math.sqrt(vx * vx + vy * vy + vz * vz)
                if speed < REST_SPEED_M_S:
                    ux, uy, uz = 0.0, 0.0, -1.0
                    speed = 0.0
                else:
                    inv_speed = 1.0 / speed
                    ux, uy, uz = vx * inv_speed, vy * inv_speed, vz * inv_speed
                ax = normals_b[j, 0]
                ay = normals_b[j, 1]
                az = normals_b[j, 2]
                nx = r00 * ax + r01 * ay + r02 * az
                ny = r10 * ax + r11 * ay + r12 * az
                nz = gx * ax + gy * ay + gz * az
                n_dot_u = nx * ux + ny * uy + nz * uz
                if not n_dot_u > LEADING_THRESHOLD:
                    continue
                sx, sy, sz = element_stress(model, nx, ny, nz, ux, uy, uz, params)
                area = areas[j]
                scale = depth * area
                dyn = -dyn_coef * speed * speed * n_dot_u * area
                fx = sx * scale + dyn * ux
                fy = sy * scale + dyn * uy
                fz = sz * scale + dyn * uz
                fx_sum += fx
                fy_sum += fy
                fz_sum += fz
                mx_sum += ry * fz - rz * fy
                my_sum += rz * fx - rx * fz
                mz_sum += rx * fy - ry * fx
    out[0] = fx_sum
    out[1] = fy_sum
    out[2] = fz_sum
    out[3] = mx_sum
    out[4] = my_sum
    out[5] = mz_sum
    return buried


def new_wrench_buffer():
    """A zeroed accumulator for the kernels above: force (3) [N], moment (3) [N m]."""
    return np.zeros(WRENCH_SIZE)
