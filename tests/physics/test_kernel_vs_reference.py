"""The Numba kernels against the slow NumPy reference (tests/reference/numpy_model.py), on
SPEC §4's worked values, on thousands of random element states and on whole wheels."""

import dataclasses
import math

import numpy as np
import pytest

from sandsteer.force import PreparedWheel
from sandsteer.geometry.wheels import GrouserWheel, SmoothWheel, SpiralWheel
from sandsteer.kernels import stress
from sandsteer.kernels.wrench import new_wrench_buffer, wheel_wrench
from sandsteer.terrain.media import LI_GENERIC, LI_POPPY_CLOSE, PRESETS, RFT3D_COEFFICIENTS, Medium
from tests.reference import numpy_model as ref

C = 1.0 / math.sqrt(2.0)
UNIT = Medium("unit", "test", 1.0)  # zeta = 1 N/m^3, xi_n set below
DRFM_UNIT = UNIT.model_params("drfm")
RFT_UNIT = UNIT.with_scale("rft3d", 1.0).model_params("rft3d")


def test_coefficient_tables_match_the_independent_reference():
    assert np.array_equal(np.array(LI_GENERIC), ref.GENERIC_LI)
    assert np.array_equal(np.array(LI_POPPY_CLOSE), ref.POPPY_CLOSE_LI)
    assert np.array_equal(RFT3D_COEFFICIENTS, ref.RFT3D_COEFFS)


# SPEC §4.2a worked stresses sigma/zeta
DRFM_WORKED = [
    ((0, 0, -1), (0, 0, -1), (0, 0, 1.000)),
    ((1, 0, 0), (1, 0, 0), (-0.370, 0, 0.037)),
    ((C, 0, -C), (1, 0, 0), (-0.341, 0, 0.363)),
    ((1, 0, 0), (math.sqrt(3) / 2, 0.5, 0), (-0.3314, -0.0809, 0.0331)),
]
# SPEC §4.2b worked alpha/xi_n, mu_surf = 0.4
RFT_WORKED = [
    ((0, 0, -1), (0, 0, -1), (0, 0, 0.8757)),
    ((1, 0, 0), (1, 0, 0), (-0.2295, 0, 0.0887)),
    ((C, 0, -C), (1, 0, 0), (-0.3908, 0, 0.2795)),
    ((C, 0, C), (1, 0, 0), (-0.1545, 0, -0.0892)),
]


@pytest.mark.parametrize("n, v, expected", DRFM_WORKED)
def test_drfm_kernel_worked_values(n, v, expected):
    assert np.allclose(stress.drfm_stress(*n, *v, DRFM_UNIT), expected, atol=1e-4, rtol=0)


@pytest.mark.parametrize("n, v, expected", RFT_WORKED)
def test_rft3d_kernel_worked_values(n, v, expected):
    assert np.allclose(stress.rft3d_stress(*n, *v, RFT_UNIT), expected, atol=1e-4, rtol=0)


# SPEC §4.1 worked (beta, gamma) -> (alpha_x, alpha_z), generic set
LI_WORKED = [
    (0, math.pi / 2, 0, 1.000), (0, -math.pi / 2, 0, -0.250), (0, 0, 0.136, 0.375),
    (math.pi / 2, 0, 0.370, 0.037), (math.pi / 4, 0, 0.341, 0.363), (-math.pi / 4, 0, 0.165, 0.049),
    (math.pi / 4, math.pi / 2, 0.219, 0.564),
]


@pytest.mark.parametrize("beta, gamma, ax, az", LI_WORKED)
def test_li_kernel_worked_values(beta, gamma, ax, az):
    got = stress.li_alpha(math.cos(beta), math.sin(beta), math.cos(gamma), math.sin(gamma), DRFM_UNIT,
                          stress.DRFM_PARAM_LI)
    assert got == pytest.approx((ax, az), abs=1e-4)


def _random_units(rng, count):
    x = rng.normal(size=(count, 3))
    return x / np.linalg.norm(x, axis=1, keepdims=True)


def _away_from_switches(n, v):
    """Exclude states within 1e-6 of a switch of either model (tested on their own below)."""
    nz = np.abs(n[:, 2])
    horizontal_v = np.hypot(v[:, 0], v[:, 1])
    return (np.abs(nz - (1.0 - 1e-3)) > 1e-6) & (nz > 1e-6) & (horizontal_v > 1e-6) & (np.abs(np.sum(n * v, 1)) > 1e-6)


@pytest.mark.parametrize("model", ["drfm", "rft3d"])
def test_element_stress_matches_reference_on_random_states(model):
    rng = np.random.default_rng(7)
    n, v = _random_units(rng, 5000), _random_units(rng, 5000)
    # include many near-horizontal faces, where DRFM takes its plane from the motion
    n[:500] = _random_units(rng, 500) * [0.02, 0.02, 1.0]
    n[:500] /= np.linalg.norm(n[:500], axis=1, keepdims=True)
    keep = _away_from_switches(n, v)
    n, v = n[keep], v[keep]
    assert len(n) > 4500
    if model == "drfm":
        expected = ref.drfm_stress(n, v, 1.3e6)
        params = UNIT.with_scale("drfm", 1.3e6).model_params("drfm")
        fn = stress.drfm_stress
    else:
        expected = ref.rft3d_stress(n, v, 1.3e6, 0.4)
        params = UNIT.with_scale("rft3d", 1.3e6).model_params("rft3d")
        fn = stress.rft3d_stress
    got = np.array([fn(*a, *b, params) for a, b in zip(n, v)])
    scale = np.linalg.norm(expected, axis=1)[:, None] + 1e-300
    assert np.max(np.abs(got - expected) / np.maximum(scale, 1e-3 * 1.3e6)) < 1e-9


def test_drfm_horizontal_face_takes_its_plane_from_the_motion():
    # beyond the switch (|n_z| > 1 - 1e-3) the plane contains the motion: a tilt across it
    # leaves n.e2 = 0 and so gives exactly the stress of a level face
    tilted = np.array([0.0, 0.03, -1.0])
    tilted /= np.linalg.norm(tilted)
    v = (C, 0.0, -C)
    a = stress.drfm_stress(*tilted, *v, DRFM_UNIT)
    level = stress.drfm_stress(0.0, 0.0, -1.0, *v, DRFM_UNIT)
    assert a == pytest.approx(level, abs=1e-12)
    assert a == pytest.approx(tuple(ref.drfm_stress(tilted[None], np.array([v]), 1.0)[0]), abs=1e-12)
    # before the switch the plane follows the normal and the same tilt matters
    steeper = np.array([0.0, 0.05, -1.0])
    steeper /= np.linalg.norm(steeper)
    assert abs(steeper[2]) < 1 - 1e-3
    b = stress.drfm_stress(*steeper, *v, DRFM_UNIT)
    assert abs(b[1]) > 1e-3
    assert b == pytest.approx(tuple(ref.drfm_stress(steeper[None], np.array([v]), 1.0)[0]), abs=1e-12)


def test_rft3d_vertical_face_tie_rule():
    # n_z = 0 exactly takes n_d = -n (SPEC §4.2b): the second worked value, in both codes
    got = stress.rft3d_stress(1.0, 0.0, 0.0, 1.0, 0.0, 0.0, RFT_UNIT)
    want = ref.rft3d_stress(np.array([[1.0, 0, 0]]), np.array([[1.0, 0, 0]]), 1.0, 0.4)[0]
    assert got == pytest.approx(tuple(want), abs=1e-12)
    assert got[2] == pytest.approx(0.0887, abs=1e-4)


# --- whole wheels ---------------------------------------------------------------------------

WHEELS = {
    "spiral": SpiralWheel(segment_mm=3.0, slices=8),
    "spiral_single": SpiralWheel(segment_mm=3.0, slices=8, mirrored=False),
    "smooth": SmoothWheel(segment_mm=3.0),
    "grouser": GrouserWheel(segment_mm=3.0),
}


@pytest.fixture(scope="module", params=sorted(WHEELS))
def wheel(request):
    return PreparedWheel.from_mesh(WHEELS[request.param].mesh())


def _rotation(rng):
    """A random wheel orientation: spin about y, a small tilt (roll/pitch), any heading."""
    spin, roll, pitch, yaw = rng.uniform(0, 2 * math.pi), *rng.uniform(-0.2, 0.2, 2), rng.uniform(-math.pi, math.pi)

    def rx(a):
        return np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])

    def ry(a):
        return np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])

    def rz(a):
        return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])

    return rz(yaw) @ rx(roll) @ ry(pitch) @ ry(spin)


def _random_state(rng, radius):
    rot = _rotation(rng)
    centre = np.array([*rng.uniform(-1, 1, 2), radius - rng.uniform(0.001, 0.03)])
    velocity = rng.normal(scale=0.03, size=3)
    omega = rot @ np.array([0.0, rng.uniform(-1.5, 1.5), 0.0]) + rng.normal(scale=0.05, size=3)
    return rot, centre, velocity, omega


@pytest.mark.parametrize("ramp_deg", [0.0, 5.0])
@pytest.mark.parametrize("model", ["drfm", "rft3d"])
def test_whole_wheel_kernel_matches_reference(wheel, model, ramp_deg):
    rng = np.random.default_rng(11)
    medium = dataclasses.replace(PRESETS["quartz_sand"], leading_ramp_deg=ramp_deg)
    params = medium.model_params(model)
    dyn = medium.dynamic_coefficient()
    out = new_wrench_buffer()
    checked = 0
    for _ in range(40):
        rot, centre, velocity, omega = _random_state(rng, wheel.outer_radius_m)
        buried = wheel_wrench(*wheel.kernel_mesh_args("centroid"), rot, centre, velocity, omega, 0.0,
                              0 if model == "drfm" else 1, params, dyn, out)
        force, moment, n_buried = ref.wheel_wrench(
            wheel.centroids_b, wheel.normals_b, wheel.areas, rot, centre, velocity, omega, 0.0, model,
            medium.scale(model), mu_surf=medium.mu_surface, dyn_coef=dyn, leading_ramp_deg=ramp_deg)
        assert buried == n_buried
        scale = np.linalg.norm(force) + 1e-30
        assert np.max(np.abs(out[:3] - force)) <= 1e-9 * scale
        assert np.max(np.abs(out[3:] - moment)) <= 1e-9 * scale * wheel.outer_radius_m
        checked += buried > 0
    assert checked > 30  # the draw must actually bury the wheels


def test_cull_equals_full_scan_bit_for_bit(wheel):
    rng = np.random.default_rng(3)
    params = PRESETS["quartz_sand"].model_params("drfm")
    culled, full = new_wrench_buffer(), new_wrench_buffer()
    for _ in range(200):
        rot, centre, velocity, omega = _random_state(rng, wheel.outer_radius_m)
        a = wheel_wrench(*wheel.kernel_mesh_args("centroid"), rot, centre, velocity, omega, 0.0, 0, params, 1650.0, culled)
        b = wheel_wrench(*wheel.kernel_mesh_args("centroid"), rot, centre, velocity, omega, 0.0, 0, params, 1650.0, full,
                         False)
        assert a == b
        assert np.array_equal(culled, full)


def test_switch_states_on_their_own():
    """A single horizontal triangle: burial, leading and rest rules at their thresholds."""
    from sandsteer.geometry.mesh import TriMesh

    plate = TriMesh(np.array([[0, 0, 0], [0.01, 0, 0], [0, 0.01, 0]], float), np.array([[0, 2, 1]]))
    assert np.allclose(plate.normals, [[0, 0, -1]])
    wheel = PreparedWheel.from_mesh(plate)
    params = DRFM_UNIT
    out = new_wrench_buffer()
    eye = np.eye(3)

    def run(centre_z, velocity):
        return wheel_wrench(*wheel.kernel_mesh_args("centroid"), eye, np.array([0, 0, centre_z]), np.array(velocity, float),
                            np.zeros(3), 0.0, 0, params, 0.0, out), out.copy()

    # exactly at the surface: not buried
    assert run(0.0, [0, 0, -1e-3])[0] == 0
    # just below, pressing down: buried and leading
    n, w = run(-1e-3, [0, 0, -1e-3])
    assert n == 1 and w[2] == pytest.approx(1e-3 * 0.5e-4 * 0.9999975)
    # at rest (|v| < 1e-6 m/s): presses straight down, the same force
    n, w_rest = run(-1e-3, [0, 0, 0.5e-6])
    assert w_rest[2] == pytest.approx(w[2])
    # moving up: buried but not leading, no force
    n, w = run(-1e-3, [0, 0, 1e-3])
    assert n == 1 and not np.any(w)
    # moving exactly sideways: n.v = 0, below the leading threshold
    n, w = run(-1e-3, [1e-3, 0, 0])
    assert n == 1 and not np.any(w)
