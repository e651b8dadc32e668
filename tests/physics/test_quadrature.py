"""The clipped quadrature of SPEC §4 step 3: exact on one triangle, the kernel against the NumPy
reference (tests/reference/numpy_model.py), the cull against the full scan, and the same integral
as the centroid rule in the limit of fine meshes."""

import dataclasses
import math

import numpy as np
import pytest

from sandsteer.force import PreparedWheel, WheelState, evaluate_wrench, lug_period_average
from sandsteer.geometry.mesh import TriMesh
from sandsteer.geometry.wheels import SmoothWheel, SpiralWheel
from sandsteer.kernels import stress
from sandsteer.kernels.wrench import clipped_moments, clipped_moments_branch_free, new_wrench_buffer, wheel_wrench
from sandsteer.terrain.media import PRESETS, Medium
from tests.physics.test_kernel_vs_reference import WHEELS, _random_state
from tests.reference import numpy_model as ref

SAND = PRESETS["quartz_sand"]


def test_clipped_moments_of_simple_cuts():
    # wholly inside: all of the area, the depth-weighted centroid (S + d_k) / 4S
    frac, *i = clipped_moments(1.0, 2.0, 3.0, 1.0, 1.0, 1.0, 0.0)
    assert frac == 1.0 and sum(i) == pytest.approx(2.0, rel=1e-15)
    assert np.array(i) / sum(i) == pytest.approx([7 / 24, 8 / 24, 9 / 24], rel=1e-15)
    # one corner buried, the edges cut halfway: a quarter of the area, mean depth 1/3 there
    frac, *i = clipped_moments(1.0, -1.0, -1.0, 1.0, 1.0, 1.0, 0.0)
    assert frac == pytest.approx(0.25, rel=1e-15) and sum(i) == pytest.approx(0.25 / 3, rel=1e-15)
    # nothing buried, or nothing leading
    assert clipped_moments(-1.0, -2.0, 0.0, 1.0, 1.0, 1.0, 0.0) == (0.0, 0.0, 0.0, 0.0)
    assert clipped_moments(1.0, 2.0, 3.0, -1.0, 0.0, -2.0, 0.0) == (0.0, 0.0, 0.0, 0.0)
    # the order of the corners does not matter
    a = np.array(clipped_moments(0.3, -0.2, 0.5, 1.0, -0.4, 0.2, 0.0))
    b = np.array(clipped_moments(-0.2, 0.5, 0.3, -0.4, 0.2, 1.0, 0.0))
    assert a[0] == pytest.approx(b[0], rel=1e-14)
    assert a[1:] == pytest.approx(b[[3, 1, 2]], rel=1e-14)


def test_clipped_moments_on_the_ramp():
    """The leading ramp's weight w = min(l / l_full, 1), l affine: with l = 2 lambda_1 and l_full
    = 1 (w = 1 beyond lambda_1 = 1/2), by hand int w dA / |T| = int_0^1 min(2u, 1) 2 (1 - u) du
    = 7/12 at unit depth, and int w lambda_1 dA / |T| = int_0^1 u min(2u, 1) 2 (1 - u) du = 13/48."""
    frac, *i = clipped_moments(1.0, 1.0, 1.0, 0.0, 2.0, 0.0, 1.0)
    assert frac == pytest.approx(1.0, rel=1e-15)
    assert sum(i) == pytest.approx(7 / 12, rel=1e-14)
    assert i[1] == pytest.approx(13 / 48, rel=1e-14)
    # symmetric in corners 0 and 2, which l does not tell apart
    assert i[0] == pytest.approx(i[2], rel=1e-14)
    # beyond the ramp everywhere, the sharp rule; a corner on the full-weight line costs nothing
    assert clipped_moments(0.3, 0.2, 0.5, 2.0, 3.0, 4.0, 1.0) == pytest.approx(
        clipped_moments(0.3, 0.2, 0.5, 2.0, 3.0, 4.0, 0.0), rel=1e-14)
    assert clipped_moments(0.3, 0.2, 0.5, 1.0, 3.0, 4.0, 1.0) == pytest.approx(
        clipped_moments(0.3, 0.2, 0.5, 1.0, 3.0, 4.0, 0.0), rel=1e-14)
    # wholly on the ramp, with l = l_full / 2 everywhere: half the weight, the same centroid
    half = np.array(clipped_moments(0.3, 0.2, 0.5, 0.5, 0.5, 0.5, 1.0))
    whole = np.array(clipped_moments(0.3, 0.2, 0.5, 0.5, 0.5, 0.5, 0.0))
    assert half[0] == whole[0] and half[1:] == pytest.approx(0.5 * whole[1:], rel=1e-14)


def test_branch_free_clip_equals_the_case_by_case_one():
    """The kernel integrates cut triangles without branches (clipped_moments_branch_free); it must
    give clipped_moments' part on random corners and on the ties: a corner on the surface, on the
    line n.v = 0 or on the ramp's full-weight line, two cuts through one corner, nothing or all
    inside."""
    rng = np.random.default_rng(21)
    cases = [(*rng.normal(size=6), l_full) for l_full in (0.0, 0.05, 0.3, 2.0) for _ in range(500)]
    cases += [(*np.abs(rng.normal(size=3)), *rng.normal(size=3), 0.3) for _ in range(300)]
    cases += [(0.0, 1.0, 2.0, 1.0, -1.0, 0.5, 0.0), (0.0, 1.0, 2.0, 0.0, 1.0, 0.5, 0.3),
              (1.0, 1.0, 1.0, 0.3, 1.0, 0.0, 0.3), (0.0, -1.0, 1.0, 0.0, 1.0, -1.0, 0.0),
              (0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.5), (1.0, 2.0, 3.0, 0.3, 0.3, 0.3, 0.3),
              (-1.0, -1.0, -1.0, 1.0, 1.0, 1.0, 0.0), (1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 0.1),
              (0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 0.0), (1.0, 2.0, 0.5, -1.0, -2.0, 0.0, 0.2)]
    for case in cases:
        want = np.array(clipped_moments(*case))
        got = np.array(clipped_moments_branch_free(*case))
        depth = max(abs(c) for c in case[:3])
        assert got[0] == pytest.approx(want[0], abs=1e-14), case
        # the ramp's moments subtract the part beyond l_full from the ramp over all that leads,
        # losing up to max(l) / l_full of the digits (within 1e-15 for the wheel's |l| <= |v|)
        spread = 1.0 if case[6] == 0.0 else max(1.0, max(abs(c) for c in case[3:6]) / case[6])
        assert np.abs(got[1:] - want[1:]).max() <= 1e-14 * spread * depth, case
    assert clipped_moments_branch_free(-1.0, -2.0, 0.0, 1.0, 1.0, 1.0, 0.3) == (0.0, 0.0, 0.0, 0.0)
    assert clipped_moments_branch_free(1.0, 2.0, 3.0, -1.0, 0.0, -2.0, 0.3)[0] == 0.0


def test_clipped_rule_is_exact_on_one_triangle():
    """A vertical triangle in the x-z plane, corners (0, -H), (L, -H), (0, H), half buried, swept
    sideways (along its normal) by v = v_c + Omega x r with Omega about z, so that n.v = 0 cuts it at
    x = x0. Its buried, leading part {z < 0, x > x0} has, by hand,
        int d dA = 5/12 L H^2 - 1/2 x0 H^2,  int d x dA = 17/96 L^2 H^2 - 1/4 x0^2 H^2,
        int d z dA = -(7/24 L H^3 - 1/3 x0 H^3),
    and, the motion being the same direction wherever the part leads, its force is sigma int d dA
    acting at the depth-weighted centroid."""
    big_l, big_h, x0 = 0.02, 0.01, 0.004
    corners = np.array([[0.0, 0.0, -big_h], [big_l, 0.0, -big_h], [0.0, 0.0, big_h]])
    # faces (0, 2, 1) wind to the normal (0, +1, 0); a single triangle is no closed wheel
    plate = TriMesh(corners, np.array([[0, 2, 1]]))
    assert np.allclose(plate.normals, [[0.0, 1.0, 0.0]])
    wheel = PreparedWheel.from_mesh(plate)
    omega_z = 2.0
    v_centre = np.array([0.0, -omega_z * x0, 0.0])  # n.v = omega_z (x - x0)
    omega = np.array([0.0, 0.0, omega_z])
    # the sharp rule: the ramp's weight, 1 here wherever the part leads, is taken with |v| at
    # the centroid (test_clipped_moments_on_the_ramp), which lies near this field's axis
    medium = Medium("unit", "test", 1.0e6, leading_ramp_deg=0.0)
    params = medium.model_params("drfm")
    out = new_wrench_buffer()
    touched = wheel_wrench(*wheel.kernel_mesh_args("clipped"), np.eye(3), np.zeros(3), v_centre, omega, 0.0,
                           stress.MODEL_DRFM, params, 0.0, out)
    assert touched == 1
    integral = 5 / 12 * big_l * big_h**2 - 0.5 * x0 * big_h**2
    x_bar = (17 / 96 * big_l**2 * big_h**2 - 0.25 * x0**2 * big_h**2) / integral
    z_bar = -(7 / 24 * big_l * big_h**3 - x0 * big_h**3 / 3) / integral
    sigma = np.array(stress.drfm_stress(0.0, 1.0, 0.0, 0.0, 1.0, 0.0, params))
    assert out[:3] == pytest.approx(sigma * integral, rel=1e-12)
    assert out[3:] == pytest.approx(np.cross([x_bar, 0.0, z_bar], sigma * integral), rel=1e-12)
    # the reference clips and integrates its own way
    f, m, _ = ref.clipped_wheel_wrench(wheel.vertices_b, wheel.normals_b, np.eye(3), np.zeros(3), v_centre, omega,
                                       0.0, "drfm", 1.0e6)
    assert f == pytest.approx(sigma * integral, rel=1e-12)
    # the centroid rule sees the centroid (L/3, -H/3) buried and leading, and the whole triangle
    touched = wheel_wrench(*wheel.kernel_mesh_args("centroid"), np.eye(3), np.zeros(3), v_centre, omega, 0.0,
                           stress.MODEL_DRFM, params, 0.0, out)
    assert out[:3] == pytest.approx(sigma * big_l * big_h * (big_h / 3), rel=1e-12)


@pytest.fixture(scope="module", params=sorted(WHEELS))
def wheel(request):
    return PreparedWheel.from_mesh(WHEELS[request.param].mesh())


@pytest.mark.parametrize("ramp_deg", [0.0, 5.0])
@pytest.mark.parametrize("model", ["drfm", "rft3d"])
def test_clipped_kernel_matches_reference(wheel, model, ramp_deg):
    rng = np.random.default_rng(13)
    medium = dataclasses.replace(SAND, leading_ramp_deg=ramp_deg)
    params = medium.model_params(model)
    dyn = medium.dynamic_coefficient()
    out = new_wrench_buffer()
    checked = 0
    for _ in range(12):
        rot, centre, velocity, omega = _random_state(rng, wheel.outer_radius_m)
        evaluated = wheel_wrench(*wheel.kernel_mesh_args("clipped"), rot, centre, velocity, omega, 0.0,
                                 0 if model == "drfm" else 1, params, dyn, out)
        force, moment, touched = ref.clipped_wheel_wrench(
            wheel.vertices_b, wheel.normals_b, rot, centre, velocity, omega, 0.0, model, medium.scale(model),
            mu_surf=medium.mu_surface, dyn_coef=dyn, leading_ramp_deg=ramp_deg)
        # the kernel evaluates the stress of the triangles with a buried, leading part alone
        assert evaluated == touched
        scale = np.linalg.norm(force) + 1e-30
        assert np.max(np.abs(out[:3] - force)) <= 1e-12 * scale
        assert np.max(np.abs(out[3:] - moment)) <= 1e-12 * scale * wheel.outer_radius_m
        checked += touched > 0
    assert checked > 8


def test_clipped_cull_equals_full_scan_bit_for_bit(wheel):
    rng = np.random.default_rng(3)
    params = SAND.model_params("drfm")
    culled, full = new_wrench_buffer(), new_wrench_buffer()
    for _ in range(100):
        rot, centre, velocity, omega = _random_state(rng, wheel.outer_radius_m)
        args = (rot, centre, velocity, omega, 0.0, 0, params, 1650.0)
        a = wheel_wrench(*wheel.kernel_mesh_args("clipped"), *args, culled)
        b = wheel_wrench(*wheel.kernel_mesh_args("clipped"), *args, full, False)
        assert a == b
        assert np.array_equal(culled, full)


def test_clipped_rule_at_rest_presses_straight_down():
    """A wheel at rest: every element presses straight down (SPEC §4 step 2), so both rules see
    the same downward-facing surface; the clipped one cuts it exactly at the surface."""
    wheel = PreparedWheel.from_mesh(SmoothWheel().mesh())
    state = WheelState.from_sinkage(wheel, 0.01)
    a = evaluate_wrench(wheel, state, SAND, quadrature="clipped")
    b = evaluate_wrench(wheel, state, SAND)
    assert a.force_N[2] > 0
    assert a.force_N[2] == pytest.approx(b.force_N[2], rel=0.02)


def test_quadratures_converge_to_the_same_integral():
    """SPEC §4 step 3: any rule converges to the same integral. A spiral wheel rolling at 8 and
    14 mm (6 RPM, slip 0.2), F_x, F_z and the axle moment averaged over a lug pitch, on a coarse
    mesh (2,880 triangles) and on meshes 2, 4 and 8 times finer in both directions (135,116).
    Measured with the default leading ramp (% from the clipped rule on the finest mesh, worst
    component, 8 / 14 mm): clipped 3.9 / 3.9, 0.98 / 1.10, 0.19 / 0.25; centroid 5.9 / 5.0,
    2.3 / 2.1, 0.31 / 0.30, 0.04 / 0.07. The clipped rule converges at second order (the error
    a quarter per halving: the faceting of the curved flanks), as with the sharp rule (3.9 / 4.0,
    0.95 / 1.07, 0.19 / 0.25), because it integrates the ramp's weight over each triangle; taken
    at one point per triangle, the weight slowed it to about first order (2.6 / 2.4, 1.3 / 0.96,
    0.58 / 0.38)."""
    coarse = SpiralWheel(segment_mm=4.0, slices=6)
    pitch = 2.0 * math.pi / coarse.lugs
    results = {}
    for factor in (1, 2, 4, 8):
        wheel = PreparedWheel.from_mesh(coarse.refined(factor).mesh() if factor > 1 else coarse.mesh())
        for sinkage in (0.008, 0.014):
            def state_at(spin, wheel=wheel, sinkage=sinkage):
                # the same centre height on every mesh: the force, not where a mesh puts its lowest point
                s = WheelState.rolling(wheel, 0.0, 6.0, 0.2, spin)
                return dataclasses.replace(s, centre_z_m=coarse.tip_radius_m - sinkage)

            for rule in ("centroid", "clipped"):
                f, m = lug_period_average(wheel, state_at, SAND, period_rad=pitch, phases=8, quadrature=rule)
                results[rule, factor, sinkage] = np.array([f[0], f[2], m[1]])
    for sinkage in (0.008, 0.014):
        limit = results["clipped", 8, sinkage]

        def error(rule, factor, sinkage=sinkage, limit=limit):
            return np.max(np.abs(results[rule, factor, sinkage] - limit) / np.abs(limit))

        # the two rules meet on the finest mesh...
        assert error("centroid", 8) < 0.003
        # ...each on its way there as the mesh is refined, the clipped rule at second order
        assert error("clipped", 2) < 0.35 * error("clipped", 1)
        assert error("clipped", 4) < 0.35 * error("clipped", 2)
        assert error("centroid", 1) > error("centroid", 2) > error("centroid", 4)
        assert error("centroid", 4) < 0.2 * error("centroid", 1)
