"""Physical invariants of the wheel-sand force (SPEC §4): what must hold whatever the numbers."""

import math

import numpy as np
import pytest

from sandsteer.force import PreparedWheel, WheelState, evaluate_wrench, spin_rotation, static_sinkage
from sandsteer.geometry.mesh import TriMesh
from sandsteer.geometry.wheels import GrouserWheel, SmoothWheel, SpiralWheel
from sandsteer.kernels.wrench import new_wrench_buffer, wheel_wrench
from sandsteer.terrain.media import MODELS, PRESETS

SAND = PRESETS["quartz_sand"]
MODEL_NAMES = sorted(MODELS)


@pytest.fixture(scope="module")
def spiral():
    return PreparedWheel.from_mesh(SpiralWheel(segment_mm=2.0, slices=12).mesh())


@pytest.fixture(scope="module")
def single_sided():
    return SpiralWheel(segment_mm=2.0, slices=12, mirrored=False).mesh()


def _box(lx, ly, lz, centre=(0.0, 0.0, 0.0)):
    """A closed box (a flat plate when lz is small), outward normals."""
    import trimesh

    box = trimesh.creation.box(extents=(lx, ly, lz))
    return TriMesh.from_arrays(np.asarray(box.vertices) + centre, box.faces, "plate")


def _wrench(wheel, rot, centre, velocity, omega, model="drfm", dynamic=True, medium=SAND):
    out = new_wrench_buffer()
    buried = wheel_wrench(*wheel.kernel_mesh_args(), np.asarray(rot, float), np.asarray(centre, float),
                          np.asarray(velocity, float), np.asarray(omega, float), 0.0, MODELS[model],
                          medium.model_params(model), medium.dynamic_coefficient() if dynamic else 0.0, out)
    return out.copy(), buried


@pytest.mark.parametrize("model", MODEL_NAMES)
def test_no_force_above_the_surface(spiral, model):
    for spin in np.linspace(0, 2 * math.pi, 13):
        state = WheelState(spin, spiral.outer_radius_m + 1e-6, (0.03, 0.01, -0.02), 0.6)
        w = evaluate_wrench(spiral, state, SAND, model)
        assert w.buried_triangles == 0
        assert w.force_N == (0.0, 0.0, 0.0) and w.moment_Nm == (0.0, 0.0, 0.0)


@pytest.mark.parametrize("model", MODEL_NAMES)
def test_plate_force_is_linear_in_depth(model):
    plate = PreparedWheel.from_mesh(_box(0.05, 0.04, 0.002))
    forces = []
    for depth in (0.004, 0.008, 0.016):
        # plate pressed down, bottom face at `depth`: only the bottom leads
        state = WheelState(0.0, -depth + 0.001, (0.0, 0.0, -0.01), 0.0)
        forces.append(np.array(evaluate_wrench(plate, state, SAND, model, dynamic=False).force_N))
    assert forces[1] == pytest.approx(2 * forces[0], rel=1e-12)
    assert forces[2] == pytest.approx(4 * forces[0], rel=1e-12)
    if model == "drfm":
        # a horizontal plate pushed down carries zeta * depth * area (SPEC §4.1: alpha_z(0, pi/2) = 1)
        # times Treers' f23(1) = 0.9999975 (SPEC §4.2a.5)
        assert forces[0][2] == pytest.approx(SAND.zeta_N_per_m3 * 0.004 * 0.05 * 0.04 * 0.9999975, rel=1e-6)


MIRROR = np.diag([1.0, -1.0, 1.0])


@pytest.mark.parametrize("model", MODEL_NAMES)
def test_mirror_symmetry(single_sided, model):
    """Mirror the mesh and the motion through y = 0: the wrench mirrors (force a vector,
    moment a pseudovector)."""
    left = PreparedWheel.from_mesh(single_sided)
    right = PreparedWheel.from_mesh(single_sided.mirrored_y())
    rng = np.random.default_rng(5)
    for _ in range(20):
        spin = rng.uniform(0, 2 * math.pi)
        rot = spin_rotation(spin)
        centre = np.array([0.0, 0.0, left.outer_radius_m - rng.uniform(0.004, 0.02)])
        velocity = rng.normal(scale=0.03, size=3)
        omega = np.array([rng.normal(0, 0.05), rng.uniform(-1, 1), rng.normal(0, 0.05)])
        a, na = _wrench(left, rot, centre, velocity, omega, model)
        b, nb = _wrench(right, MIRROR @ rot @ MIRROR, MIRROR @ centre, MIRROR @ velocity, -MIRROR @ omega, model)
        assert na == nb
        scale = np.abs(a[:3]).max()
        assert b[:3] == pytest.approx(MIRROR @ a[:3], abs=1e-10 * scale)
        assert b[3:] == pytest.approx(-MIRROR @ a[3:], abs=1e-10 * scale * 0.06)


def test_chevron_wheel_rolling_straight_has_no_side_force():
    wheel = PreparedWheel.from_mesh(SpiralWheel().mesh())
    for spin in np.linspace(0, math.pi / 3, 7):
        w = evaluate_wrench(wheel, WheelState.rolling(wheel, 0.01, 6.0, 0.2, spin), SAND)
        assert abs(w.force_N[1]) < 1e-12 * abs(w.force_N[2])
        assert abs(w.moment_Nm[2]) < 1e-12 * abs(w.moment_Nm[1])


@pytest.mark.parametrize("model", MODEL_NAMES)
def test_rotation_about_the_vertical_rotates_the_wrench(spiral, model):
    rng = np.random.default_rng(9)
    for _ in range(10):
        heading = rng.uniform(-math.pi, math.pi)
        q = np.array([[math.cos(heading), -math.sin(heading), 0], [math.sin(heading), math.cos(heading), 0], [0, 0, 1]])
        rot = spin_rotation(rng.uniform(0, 2 * math.pi))
        centre = np.array([0.0, 0.0, spiral.outer_radius_m - 0.01])
        velocity = rng.normal(scale=0.03, size=3)
        omega = rot @ np.array([0, 0.6, 0]) + rng.normal(scale=0.05, size=3)
        a, _ = _wrench(spiral, rot, centre, velocity, omega, model)
        b, _ = _wrench(spiral, q @ rot, q @ centre + [0.3, -0.2, 0], q @ velocity, q @ omega, model)
        scale = np.abs(a).max()
        assert b[:3] == pytest.approx(q @ a[:3], abs=1e-10 * scale)
        assert b[3:] == pytest.approx(q @ a[3:], abs=1e-10 * scale)


@pytest.mark.parametrize("model", MODEL_NAMES)
def test_dynamic_term_scales_with_speed_squared(spiral, model):
    rot = spin_rotation(0.3)
    centre = np.array([0, 0, spiral.outer_radius_m - 0.012])
    base_v, base_w = np.array([0.03, 0.004, -0.01]), np.array([0.0, 0.7, 0.02])
    dyn = []
    for factor in (1.0, 2.0, 8.0):
        with_dyn, _ = _wrench(spiral, rot, centre, factor * base_v, factor * base_w, model, dynamic=True)
        without, _ = _wrench(spiral, rot, centre, factor * base_v, factor * base_w, model, dynamic=False)
        dyn.append(with_dyn - without)
    assert np.abs(dyn[0]).max() > 0
    assert dyn[1] == pytest.approx(4 * dyn[0], rel=1e-9)
    assert dyn[2] == pytest.approx(64 * dyn[0], rel=1e-9)
    # SPEC §4.3: at this rover's rim speed it is ~1e-4 of the quasi-static force
    quasi_static, _ = _wrench(spiral, rot, centre, base_v, base_w, model, dynamic=False)
    assert np.linalg.norm(dyn[0][:3]) < 1e-3 * np.linalg.norm(quasi_static[:3])


@pytest.mark.parametrize("generator", [SmoothWheel(), SpiralWheel(), GrouserWheel()], ids=lambda g: g.kind)
@pytest.mark.parametrize("model", MODEL_NAMES)
def test_driven_wheel_needs_positive_drive_torque(generator, model):
    wheel = PreparedWheel.from_mesh(generator.mesh())
    w = evaluate_wrench(wheel, WheelState.rolling(wheel, 0.008, 6.0, 0.2), SAND, model)
    assert w.moment_Nm[1] < 0 and w.drive_torque_Nm == -w.moment_Nm[1] > 0
    assert w.force_N[2] > 0  # sand carries the wheel


@pytest.mark.parametrize("model", MODEL_NAMES)
def test_static_sinkage_carries_the_load(model):
    wheel = PreparedWheel.from_mesh(SmoothWheel().mesh())
    load = 7.36
    sinkage = static_sinkage(wheel, load, SAND, model)
    w = evaluate_wrench(wheel, WheelState.from_sinkage(wheel, sinkage), SAND, model)
    assert w.force_N[2] == pytest.approx(load, rel=1e-6)
    # softer sand, deeper sinkage
    soft = SAND.with_scale(model, 0.5 * SAND.scale(model))
    assert static_sinkage(wheel, load, soft, model) > sinkage


def test_sinkage_of_a_smooth_wheel_against_a_hand_integral():
    """Pressed straight down (rest rule), a cylinder's tread element at angle t from the bottom
    has beta = t and gamma = pi/2; with the plate value alpha_z(beta, pi/2) integrated over the
    buried arc, F_z = zeta w R integral (cos t - cos t0) alpha_z(t) cos t... checked numerically."""
    from tests.reference.numpy_model import GENERIC_LI, li_alpha

    radius, width, depth = 0.06, 0.06, 0.006
    t0 = math.acos(1 - depth / radius)
    t = np.linspace(-t0, t0, 20001)
    ax, az = li_alpha(np.abs(t), np.full_like(t, math.pi / 2), GENERIC_LI)
    # stress on the face: alpha_z up and alpha_x opposing horizontal motion into the face; for
    # vertical motion only alpha_z contributes to F_z
    fz = SAND.zeta_N_per_m3 * 0.9999975 * width * radius * np.trapezoid(radius * (np.cos(t) - math.cos(t0)) * az, t)
    wheel = PreparedWheel.from_mesh(SmoothWheel(segment_mm=1.0, slices=2).mesh())
    w = evaluate_wrench(wheel, WheelState.from_sinkage(wheel, depth), SAND, "drfm", dynamic=False)
    assert w.force_N[2] == pytest.approx(fz, rel=5e-3)
